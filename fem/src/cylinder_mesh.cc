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

namespace {

// Meshes the solid that `build` adds to a fresh OpenCASCADE model (sizes between size_min and
// size_max; `build` may add a size callback), with every option that influences the result
// set here. Returns positive tetrahedra over the nodes they use, and the boundary.
TetMesh MeshSolid(const char* name, double size_min, double size_max, bool optimize,
                  const std::function<void()>& build) {
  TetMesh mesh;
  RunWithGmsh([&] {
    gmsh::model::add(name);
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
    gmsh::option::setNumber("Mesh.Optimize", optimize ? 1 : 0);
    gmsh::option::setNumber("Mesh.OptimizeNetgen", 0);
    gmsh::option::setNumber("Mesh.MeshSizeFromPoints", 0);
    gmsh::option::setNumber("Mesh.MeshSizeFromCurvature", 0);
    gmsh::option::setNumber("Mesh.MeshSizeExtendFromBoundary", 1);
    gmsh::option::setNumber("Mesh.MeshSizeFactor", 1.0);
    gmsh::option::setNumber("Mesh.MeshSizeMin", size_min);
    gmsh::option::setNumber("Mesh.MeshSizeMax", size_max);
    build();
    gmsh::model::occ::synchronize();
    gmsh::model::mesh::generate(3);
    gmsh::model::mesh::removeSizeCallback();  // a later mesh must not inherit it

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

}  // namespace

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

  return MeshSolid("pliant_cylinder", spec.element_size, spec.element_size, spec.optimize, [&] {
    gmsh::model::occ::addCylinder(0, 0, 0, 0, 0, spec.height, spec.radius);
  });
}

TetMesh MakeBoxMesh(const BoxMeshSpec& spec, const core::SourceLocation& where) {
  const Vec3 size = spec.max - spec.min;
  PLIANT_CHECK_INPUT(size.allFinite() && (size.array() > 0).all(), where,
                     "box: max must exceed min on every axis (size ", size.transpose(), " m)");
  PLIANT_CHECK_INPUT(spec.element_size > 0.0 && std::isfinite(spec.element_size), where,
                     "box element_size = ", spec.element_size, " m must be > 0");
  const bool refine = spec.refine_size > 0;
  PLIANT_CHECK_INPUT(!refine || (spec.refine_size <= spec.element_size && spec.refine_radius >= 0 &&
                                 spec.growth > 0 && spec.refine_point.allFinite()),
                     where, "box refinement: refine_size = ", spec.refine_size,
                     " m must not exceed element_size, refine_radius = ", spec.refine_radius,
                     " m must be >= 0 and growth = ", spec.growth, " > 0");
  // Element count: the uniform part, plus the refined ball and its graded shell, integrated.
  double estimate = 6.0 * size.prod() / std::pow(spec.element_size, 3);
  if (refine) {
    const int kSteps = 200;
    const double r_end =
        spec.refine_radius + (spec.element_size - spec.refine_size) / spec.growth;
    for (int i = 0; i < kSteps; ++i) {
      const double r = (i + 0.5) * r_end / kSteps;
      const double h = std::min(spec.element_size,
                                spec.refine_size + spec.growth * std::max(0.0, r - spec.refine_radius));
      estimate += 6.0 * 4 * std::numbers::pi * r * r * (r_end / kSteps) / std::pow(h, 3);
    }
  }
  PLIANT_CHECK_INPUT(estimate < 2e6, where, "box: the sizes would give about ",
                     static_cast<long>(estimate), " tetrahedra (limit 2e6)");
  const double size_min = refine ? spec.refine_size : spec.element_size;
  return MeshSolid("pliant_box", size_min, spec.element_size, spec.optimize, [&] {
    gmsh::model::occ::addBox(spec.min.x(), spec.min.y(), spec.min.z(), size.x(), size.y(),
                             size.z());
    if (refine) {
      const BoxMeshSpec s = spec;
      gmsh::model::mesh::setSizeCallback([s](int, int, double x, double y, double z) {
        const double d = (Vec3(x, y, z) - s.refine_point).norm();
        return std::min(s.element_size,
                        s.refine_size + s.growth * std::max(0.0, d - s.refine_radius));
      });
    }
  });
}

}  // namespace pliant::fem
