// Fuzzes the waypoint CSV reader of TargetTrajectory: any bytes may be refused with
// core::InputError; nothing may crash, hang or leak, and waypoints it returns satisfy their
// contract (strictly increasing finite times, K finite points each) and interpolate.
#include <cmath>
#include <cstdlib>

#include "fuzz_util.h"
#include "pliant/core/error.h"
#include "pliant/inverse/trajectory.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::filesystem::path file = pliant::fuzz::ScratchDir("csv") / "waypoints.csv";
  pliant::fuzz::WriteBytes(file, pliant::fuzz::AsText(data, size));
  try {
    const pliant::inverse::Waypoints w = pliant::inverse::ReadWaypointsCsv(file.string());
    if (w.times.empty() || w.times.size() != w.points.size()) std::abort();
    const std::size_t k = w.points[0].size();
    for (std::size_t j = 0; j < w.times.size(); ++j) {
      if (!std::isfinite(w.times[j]) || (j > 0 && !(w.times[j] > w.times[j - 1]))) std::abort();
      if (w.points[j].size() != k) std::abort();
      for (const auto& p : w.points[j])
        if (!p.allFinite()) std::abort();
    }
    const auto mid = pliant::inverse::Interpolate(w, 0.5 * (w.times.front() + w.times.back()));
    if (mid.size() != k) std::abort();
  } catch (const pliant::core::InputError&) {
    // refused with a message: fine
  }
  return 0;
}
