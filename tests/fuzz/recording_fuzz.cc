// Fuzzes the whole recording reader (LoadRecording) on a small recording directory: a mesh of
// two tetrahedra and two clouds written once per process, and the fuzzed bytes as its
// recording.json. Any manifest may be refused with core::InputError; nothing may crash, hang or
// leak, and a recording it returns is consistent (node indices inside the mesh, finite numbers).
#include <cstdlib>

#include "fuzz_util.h"
#include "pliant/calibration/recording.h"
#include "pliant/core/error.h"
#include "pliant/fem/mesh_io.h"

namespace {

const std::filesystem::path& RecordingDir() {
  static const std::filesystem::path dir = [] {
    const auto d = pliant::fuzz::ScratchDir("recording");
    pliant::fuzz::WriteBytes(d / "object.msh",
                             "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n5\n10 0 0 0\n20 1 0 0\n"
                             "30 0 1 0\n40 0 0 1\n50 1 1 1\n$EndNodes\n$Elements\n2\n"
                             "1 4 2 8 1 10 20 30 40\n2 4 2 8 1 20 30 40 50\n$EndElements\n");
    const pliant::calibration::Cloud cloud = {{0.1, 0.1, 0.9}, {0.5, 0.5, 0.6}, {0.2, 0.7, 0.3}};
    pliant::calibration::WritePlyCloud(d / "rest.ply", cloud, /*binary=*/false);
    pliant::calibration::WritePlyCloud(d / "press.ply", cloud, /*binary=*/true);
    return d;
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path& dir = RecordingDir();
  pliant::fuzz::WriteBytes(dir / "recording.json", pliant::fuzz::AsText(data, size));
  try {
    const pliant::calibration::Recording rec = pliant::calibration::LoadRecording(dir);
    const int n = static_cast<int>(rec.mesh.points.size());
    if (rec.frames.empty() || !rec.gravity.allFinite()) std::abort();
    for (const auto& f : rec.frames) {
      for (const auto& l : f.loads)
        if (l.node < 0 || l.node >= n || !l.force.allFinite()) std::abort();
      for (const auto& m : f.markers)
        if (m.node < 0 || m.node >= n || !m.position.allFinite()) std::abort();
    }
  } catch (const pliant::core::InputError&) {
    // refused with a message: fine
  }
  return 0;
}
