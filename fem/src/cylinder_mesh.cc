#include "pliant/fem/cylinder_mesh.h"

#include <gmsh.h>

#include <cmath>
#include <mutex>
#include <numbers>
#include <stdexcept>
#include <string>
#include <unordered_map>

#include "pliant/fem/mesh_topology.h"

namespace pliant::fem {
namespace {

std::mutex& GmshMutex() {
  static std::mutex mutex;
  return mutex;
}

// Initialised on first use, finalised by the destructor at exit. Constructed after libgmsh's own
// statics, so destroyed before them.
struct GmshSession {
  GmshSession() {
    gmsh::initialize(0, nullptr, /*readConfigFiles=*/false);
    gmsh::option::setNumber("General.Terminal", 0);
    gmsh::option::setNumber("General.Verbosity", 1);  // errors only
  }
  ~GmshSession() { gmsh::finalize(); }
  GmshSession(const GmshSession&) = delete;
  GmshSession& operator=(const GmshSession&) = delete;
};

}  // namespace

void RunWithGmsh(const std::function<void()>& fn) {
  std::lock_guard<std::mutex> lock(GmshMutex());
  static GmshSession session;  // thread-safe one-time initialisation (C++11 magic statics)
  try {
    fn();
  } catch (const core::InputError&) {
    throw;
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string("gmsh: ") + e.what());
  } catch (const std::string& e) {
    throw std::runtime_error("gmsh: " + e);
  } catch (...) {
    throw std::runtime_error("gmsh: unknown error");
  }
}

TetMesh MakeCylinderMesh(const CylinderMeshSpec& spec, const core::SourceLocation& where) {
  PLIANT_CHECK_INPUT(spec.radius > 0.0 && std::isfinite(spec.radius), where,
                     "cylinder radius = ", spec.radius, " m must be > 0");
  PLIANT_CHECK_INPUT(spec.height > 0.0 && std::isfinite(spec.height), where,
                     "cylinder height = ", spec.height, " m must be > 0");
  PLIANT_CHECK_INPUT(spec.element_size > 0.0 && std::isfinite(spec.element_size), where,
                     "cylinder element_size = ", spec.element_size, " m must be > 0");
  // A Delaunay mesh of edge h has about 6 V / h^3 tetrahedra (volume of a regular tet ~ h^3/8.5).
  const double volume = std::numbers::pi * spec.radius * spec.radius * spec.height;
  const double estimate = 6.0 * volume / std::pow(spec.element_size, 3);
  PLIANT_CHECK_INPUT(estimate < 2e6, where, "cylinder element_size = ", spec.element_size,
                     " m would give about ", static_cast<long>(estimate),
                     " tetrahedra (limit 2e6): use a larger element_size");

  TetMesh mesh;
  RunWithGmsh([&] {
    gmsh::model::add("pliant_cylinder");
    struct Remove {
      ~Remove() { gmsh::model::remove(); }
    } remove_model;
    // Every option that influences the result is set here, so that earlier Gmsh use in the
    // process cannot change the mesh.
    gmsh::option::setNumber("General.NumThreads", 1);
    gmsh::option::setNumber("Mesh.MaxNumThreads1D", 1);
    gmsh::option::setNumber("Mesh.MaxNumThreads2D", 1);
    gmsh::option::setNumber("Mesh.MaxNumThreads3D", 1);
    gmsh::option::setNumber("Mesh.RandomSeed", 1);
    gmsh::option::setNumber("Mesh.Algorithm", 6);    // Frontal-Delaunay
    gmsh::option::setNumber("Mesh.Algorithm3D", 1);  // Delaunay
    gmsh::option::setNumber("Mesh.ElementOrder", 1);
    gmsh::option::setNumber("Mesh.Optimize", spec.optimize ? 1 : 0);
    gmsh::option::setNumber("Mesh.OptimizeNetgen", 0);
    gmsh::option::setNumber("Mesh.MeshSizeFromPoints", 0);
    gmsh::option::setNumber("Mesh.MeshSizeFromCurvature", 0);
    gmsh::option::setNumber("Mesh.MeshSizeExtendFromBoundary", 1);
    gmsh::option::setNumber("Mesh.MeshSizeFactor", 1.0);
    gmsh::option::setNumber("Mesh.MeshSizeMin", spec.element_size);
    gmsh::option::setNumber("Mesh.MeshSizeMax", spec.element_size);
    gmsh::model::occ::addCylinder(0, 0, 0, 0, 0, spec.height, spec.radius);
    gmsh::model::occ::synchronize();
    gmsh::model::mesh::generate(3);

    std::vector<std::size_t> node_tags;
    std::vector<double> coords, params;
    gmsh::model::mesh::getNodes(node_tags, coords, params, -1, -1, /*includeBoundary=*/false,
                                /*returnParametricCoord=*/false);
    std::unordered_map<std::size_t, int> index;
    mesh.points.reserve(node_tags.size());
    for (std::size_t i = 0; i < node_tags.size(); ++i) {
      index.emplace(node_tags[i], static_cast<int>(i));
      mesh.points.emplace_back(coords[3 * i], coords[3 * i + 1], coords[3 * i + 2]);
      mesh.node_tags.push_back(static_cast<long>(node_tags[i]));
    }
    std::vector<std::size_t> element_tags, element_nodes;
    gmsh::model::mesh::getElementsByType(4, element_tags, element_nodes);
    mesh.tetrahedra.reserve(element_tags.size());
    for (std::size_t e = 0; e < element_tags.size(); ++e) {
      Tetra t;
      for (int k = 0; k < 4; ++k) t[k] = index.at(element_nodes[4 * e + k]);
      mesh.tetrahedra.push_back(t);
    }
  });
  PLIANT_ASSERT(!mesh.tetrahedra.empty(), "Gmsh produced no tetrahedra");
  // Keep only nodes of tetrahedra (a free node would make the stiffness matrix singular).
  std::vector<int> remap(mesh.points.size(), -1);
  for (const Tetra& t : mesh.tetrahedra) {
    for (int v : t) remap[v] = 0;
  }
  int kept = 0;
  for (size_t v = 0; v < remap.size(); ++v) {
    if (remap[v] < 0) continue;
    mesh.points[kept] = mesh.points[v];
    mesh.node_tags[kept] = mesh.node_tags[v];
    remap[v] = kept++;
  }
  mesh.points.resize(kept);
  mesh.node_tags.resize(kept);
  for (Tetra& t : mesh.tetrahedra) {
    for (int& v : t) v = remap[v];
  }
  for (size_t t = 0; t < mesh.tetrahedra.size(); ++t) {
    // Gmsh orients its tetrahedra positively; keep that an invariant rather than trusting it.
    PLIANT_ASSERT(SignedVolume(mesh, static_cast<int>(t)) > 0.0, "Gmsh tetrahedron ", t,
                  " is inverted");
  }
  mesh.triangles = ExtractBoundary(mesh).triangles;
  return mesh;
}

}  // namespace pliant::fem
