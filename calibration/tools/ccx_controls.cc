// pliant_ccx_controls: makes CalculiX controls (ccx_control.h), DIR/ctrl-NN/ and
// DIR/ctrl-NN.truth.json for NN = 01..count. A control whose truth file exists is skipped.
//
//   pliant_ccx_controls --out DIR [--count 20] [--seed 1] [--only K] [--keep-work] [--quiet]
//
// Control K's seed is 1000 seed + K. Exit codes: 0 done, 1 a control could not be made (the
// others are still made), 2 bad options.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>

#include <CLI/CLI.hpp>

#include "ccx_control.h"

namespace fs = std::filesystem;
using pliant::calibration::ccx::Control;
using pliant::calibration::ccx::ControlSpec;

int main(int argc, char** argv) {
  CLI::App app{"Makes CalculiX controls: recordings with a C3D10 NLGEOM truth (docs/recordings.md)"};
  std::string out;
  int count = 20, only = 0;
  long long seed = 1;
  bool keep_work = false, quiet = false;
  app.add_option("--out", out, "Output directory (one ctrl-NN recording and truth per control)")
      ->required();
  app.add_option("--count", count, "Number of controls")->check(CLI::Range(1, 999));
  app.add_option("--seed", seed, "Base seed: control K draws from 1000 seed + K")
      ->check(CLI::Range(0LL, 4000000LL));
  app.add_option("--only", only, "Make only control K (1..count)")->check(CLI::PositiveNumber);
  app.add_flag("--keep-work", keep_work, "Keep the Gmsh and CalculiX files (DIR/work/ctrl-NN)");
  app.add_flag("--quiet", quiet, "No progress lines");
  try {
    app.parse(argc, argv);
    if (only > count) throw CLI::ValidationError("--only", "must be in [1, --count]");
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (!pliant::calibration::ccx::ToolsAvailable()) {
    std::fprintf(stderr, "pliant_ccx_controls: error: ccx and gmsh must be on the PATH\n");
    return 1;
  }
  int failed = 0;
  for (int k = 1; k <= count; ++k) {
    if (only != 0 && k != only) continue;
    char name[32];
    std::snprintf(name, sizeof name, "ctrl-%02d", k);
    const fs::path dir = fs::path(out) / name;
    const fs::path truth = fs::path(out) / (std::string(name) + ".truth.json");
    if (fs::exists(truth)) {
      if (!quiet) std::printf("%s: present, skipped\n", name);
      continue;
    }
    const fs::path work = fs::path(out) / "work" / name;
    try {
      const ControlSpec spec =
          pliant::calibration::ccx::DrawControlSpec(static_cast<unsigned>(1000 * seed + k));
      fs::remove_all(work);
      const Control c = pliant::calibration::ccx::MakeControl(spec, work);
      pliant::calibration::ccx::WriteControl(c, dir);
      if (!keep_work) fs::remove_all(work);
      if (!quiet) {
        std::printf("%s: %-9s E %7.0f Pa nu %.3f  coarse %zu nodes, fine %d C3D10 nodes, %d frames, "
                    "F %.3g N, strain p99 %.3f max %.3f, %d retries, ccx %.1f s, total %.1f s\n",
                    name, pliant::calibration::ccx::ShapeName(spec.shape).c_str(),
                    spec.young_modulus, spec.poisson_ratio, c.recording.mesh.points.size(),
                    c.fine_nodes, spec.loaded_frames, c.max_force, c.frames.back().strain_p99,
                    c.frames.back().strain_max, c.load_scale_retries, c.ccx_seconds, c.seconds);
        std::fflush(stdout);
      }
    } catch (const std::exception& e) {
      std::fprintf(stderr, "pliant_ccx_controls: error: %s: %s\n", name, e.what());
      ++failed;
    }
  }
  if (fs::exists(fs::path(out) / "work") && fs::is_empty(fs::path(out) / "work"))
    fs::remove(fs::path(out) / "work");
  return failed == 0 ? 0 : 1;
}
