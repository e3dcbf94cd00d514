// Fuzzes the PLY point-cloud reader of recordings (calibration/src/ply.cc): any bytes may be
// refused with core::InputError, nothing may crash, hang, over-read or leak. The reader takes a
// path, so each input goes through one scratch file in the temp folder.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "pliant/calibration/recording.h"
#include "pliant/core/error.h"

namespace {
const std::filesystem::path& ScratchFile() {
  static const std::filesystem::path file = [] {
    auto d = std::filesystem::temp_directory_path() / "pliant_fuzz_ply";
    std::filesystem::create_directories(d);
    return d / "cloud.ply";
  }();
  return file;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  {
    std::ofstream out(ScratchFile(), std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  try {
    const pliant::calibration::Cloud cloud = pliant::calibration::ReadPlyCloud(ScratchFile());
    // The reader's contract: a cloud it returns is non-empty and finite.
    if (cloud.empty()) std::abort();
    for (const auto& p : cloud)
      if (!p.allFinite()) std::abort();
  } catch (const pliant::core::InputError&) {
    // refused with a message: fine
  }
  return 0;
}
