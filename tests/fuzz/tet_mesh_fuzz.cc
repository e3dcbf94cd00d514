// Fuzzes a tetrahedral mesh reader, built once per format: gmsh_mesh_fuzz (MSH 2.2 and 4.1,
// ASCII and binary) and vtk_mesh_fuzz (legacy VTK, ASCII, 1.0-4.2 and 5.1), chosen by
// PLIANT_FUZZ_VTK. Any bytes may be refused with core::InputError; nothing may crash, hang,
// over-read or leak, and a mesh it returns is valid (finite nodes, tetrahedra indexing them).
#include <cstdlib>

#include "fuzz_util.h"
#include "pliant/core/error.h"
#include "pliant/fem/mesh_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
#ifdef PLIANT_FUZZ_VTK
    const auto mesh = pliant::fem::ParseVtkMesh(pliant::fuzz::AsText(data, size), "fuzz.vtk");
#else
    const auto mesh = pliant::fem::ParseGmshMesh(pliant::fuzz::AsText(data, size), "fuzz.msh");
#endif
    const long n = static_cast<long>(mesh.points.size());
    for (const auto& p : mesh.points)
      if (!p.allFinite()) std::abort();
    for (const auto& t : mesh.tetrahedra)
      for (int a = 0; a < 4; ++a)
        if (t[a] < 0 || t[a] >= n) std::abort();
  } catch (const pliant::core::InputError&) {
    // refused with a message: fine
  }
  return 0;
}
