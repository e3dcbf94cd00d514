// CalculiX controls: Gmsh meshes, a CalculiX C3D10 NLGEOM truth, calibration's virtual camera.
// See ccx_control.h.
#include "ccx_control.h"

#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

#include <Eigen/Eigenvalues>
#include <nlohmann/json.hpp>

#include "calculix.h"
#include "pliant/calibration/press_simulation.h"
#include "pliant/core/atomic_file.h"
#include "pliant/fem/mesh_io.h"
#include "pliant/fem/mesh_topology.h"

namespace pliant::calibration::ccx {

namespace fs = std::filesystem;
namespace calculix = fem::calculix;
using nlohmann::json;

namespace {

constexpr double kStripAngle = 20 * M_PI / 180;  // lying cylinder: half-angle of the flat base
// Lying cylinder: the largest angle of the load point from the highest line. Its lever arm
// r sin(psi) stays within a third of the base strip's half-width r sin(kStripAngle) (the
// middle third: a rigid strip pressed there stays in contact over its whole width), so that
// the object stands on the table without tipping onto its curved side.
constexpr double kMaxLoadAngle = 6 * M_PI / 180;
// Table contact: the downward-facing boundary nodes up to this fraction of the object's height
// above the table get a gap (a lying cylinder's curved side next to its base strip can come
// down onto the table).
constexpr double kContactBand = 0.2;
constexpr double kDeg = M_PI / 180;

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::string Num(double x) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}

void Run(const std::string& command, const fs::path& log, const std::string& what) {
  const int status = std::system((command + " > '" + log.string() + "' 2>&1").c_str());
  if (status == -1 || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::ifstream in(log);
    std::stringstream text;
    text << in.rdbuf();
    throw std::runtime_error(what + " failed (" + command + "):\n" + text.str().substr(0, 3000));
  }
}

// The rest shape as Gmsh OpenCASCADE geometry, base on z = 0.
std::string Geometry(const ControlSpec& s) {
  std::ostringstream g;
  g << "SetFactory(\"OpenCASCADE\");\n";
  switch (s.shape) {
    case Shape::kUprightCylinder:
      g << "Cylinder(1) = {0, 0, 0, 0, 0, " << Num(s.height) << ", " << Num(s.radius) << "};\n";
      break;
    case Shape::kBox:
      g << "Box(1) = {" << Num(-s.box.x() / 2) << ", " << Num(-s.box.y() / 2) << ", 0, "
        << Num(s.box.x()) << ", " << Num(s.box.y()) << ", " << Num(s.box.z()) << "};\n";
      break;
    case Shape::kLyingCylinder: {
      const double zc = s.radius * std::cos(kStripAngle), l = s.height, r = s.radius;
      g << "Cylinder(1) = {" << Num(-l / 2) << ", 0, " << Num(zc) << ", " << Num(l) << ", 0, 0, "
        << Num(r) << "};\n"
        << "Box(2) = {" << Num(-l) << ", " << Num(-2 * r) << ", 0, " << Num(2 * l) << ", "
        << Num(4 * r) << ", " << Num(4 * r) << "};\n"
        << "BooleanIntersection(3) = { Volume{1}; Delete; }{ Volume{2}; Delete; };\n";
      break;
    }
  }
  return g.str();
}

fem::TetMesh MeshWithGmsh(const ControlSpec& s, double edge, const fs::path& dir,
                          const std::string& name, double* seconds) {
  const auto t0 = std::chrono::steady_clock::now();
  fs::create_directories(dir);
  const fs::path geo = dir / (name + ".geo"), msh = dir / (name + ".msh");
  {
    std::ofstream out(geo);
    out << Geometry(s) << "Mesh.CharacteristicLengthMin = " << Num(0.8 * edge) << ";\n"
        << "Mesh.CharacteristicLengthMax = " << Num(edge) << ";\n"
        << "Mesh.Algorithm3D = 1;\nMesh.Optimize = 1;\nMesh.RandomSeed = " << s.seed << ";\n";
  }
  Run("gmsh -3 -nt 1 -format msh22 '" + geo.string() + "' -o '" + msh.string() + "'",
      dir / (name + ".gmsh.log"), "gmsh");
  fem::TetMesh mesh = fem::LoadGmshMesh(msh);
  mesh.triangles.clear();
  *seconds += Seconds(t0);
  return mesh;
}

double MedianEdge(const fem::TetMesh& m) {
  std::vector<double> len;
  for (const auto& e : calculix::MidEdges(m)) len.push_back((m.points[e[0]] - m.points[e[1]]).norm());
  std::nth_element(len.begin(), len.begin() + len.size() / 2, len.end());
  return len[len.size() / 2];
}

// The fine mesh's mid-edge numbering (calculix::MidEdges order).
struct EdgeIndex {
  explicit EdgeIndex(const fem::TetMesh& m) : edges(calculix::MidEdges(m)), n(m.points.size()) {
    for (size_t e = 0; e < edges.size(); ++e) index[Key(edges[e][0], edges[e][1])] = e;
  }
  long long Key(int a, int b) const {
    return static_cast<long long>(std::min(a, b)) * static_cast<long long>(n) + std::max(a, b);
  }
  int operator()(int a, int b) const { return static_cast<int>(index.at(Key(a, b))); }
  std::vector<std::array<int, 2>> edges;
  size_t n;
  std::unordered_map<long long, size_t> index;
};

// Gradients of the barycentric coordinates of a tetrahedron (rows 0..3).
Eigen::Matrix<double, 4, 3> BarycentricGradients(const fem::TetMesh& m, const fem::Tetra& t) {
  Eigen::Matrix3d J;
  for (int k = 0; k < 3; ++k) J.col(k) = m.points[t[k + 1]] - m.points[t[0]];
  const Eigen::Matrix3d Jinv = J.inverse();
  Eigen::Matrix<double, 4, 3> g;
  g.bottomRows<3>() = Jinv;
  g.row(0) = -Jinv.colwise().sum();
  return g;
}

// Max |principal value| of each element's strain at its centroid: Green-Lagrange
// E = (H + H^T + H^T H) / 2 (linear: without H^T H), H = grad u of the C3D10 field. At the
// centroid the corner shape functions have zero gradient; each mid-edge node's is
// grad(lambda_i) + grad(lambda_j).
std::vector<double> ElementStrains(const fem::TetMesh& m, const EdgeIndex& edges,
                                   const std::vector<Vec3>& u_mid, bool green_lagrange) {
  std::vector<double> out;
  out.reserve(m.tetrahedra.size());
  for (const fem::Tetra& t : m.tetrahedra) {
    const Eigen::Matrix<double, 4, 3> g = BarycentricGradients(m, t);
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    for (int a = 0; a < 4; ++a)
      for (int b = a + 1; b < 4; ++b)
        H += u_mid[edges(t[a], t[b])] * (g.row(a) + g.row(b));
    Eigen::Matrix3d E = 0.5 * (H + H.transpose());
    if (green_lagrange) E += 0.5 * H.transpose() * H;
    const Eigen::Vector3d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(E).eigenvalues();
    out.push_back(ev.cwiseAbs().maxCoeff());
  }
  return out;
}

double Quantile(std::vector<double> v, double q) {
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * v.size()));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

// The fine tetrahedron containing p (largest smallest barycentric coordinate, so a point just
// outside the faceted fine surface takes the nearest element) and p's barycentric coordinates.
std::pair<int, Eigen::Vector4d> Locate(const fem::TetMesh& m, const Vec3& p) {
  int best = -1;
  double best_min = -std::numeric_limits<double>::infinity();
  Eigen::Vector4d best_l;
  for (int i = 0; i < static_cast<int>(m.tetrahedra.size()); ++i) {
    const fem::Tetra& t = m.tetrahedra[i];
    Eigen::Matrix3d J;
    for (int k = 0; k < 3; ++k) J.col(k) = m.points[t[k + 1]] - m.points[t[0]];
    const Vec3 x = J.partialPivLu().solve(p - m.points[t[0]]);
    const Eigen::Vector4d l(1 - x.sum(), x.x(), x.y(), x.z());
    if (l.minCoeff() > best_min) {
      best_min = l.minCoeff();
      best = i;
      best_l = l;
    }
  }
  return {best, best_l};
}

// Quadratic (C3D10) interpolation of the displacement in tetrahedron `tet` at barycentric `l`.
Vec3 Interpolate(const fem::TetMesh& m, const EdgeIndex& edges, int tet, const Eigen::Vector4d& l,
                 const std::vector<Vec3>& u, const std::vector<Vec3>& u_mid) {
  const fem::Tetra& t = m.tetrahedra[tet];
  Vec3 x = Vec3::Zero();
  for (int a = 0; a < 4; ++a) x += l[a] * (2 * l[a] - 1) * u[t[a]];
  for (int a = 0; a < 4; ++a)
    for (int b = a + 1; b < 4; ++b) x += 4 * l[a] * l[b] * u_mid[edges(t[a], t[b])];
  return x;
}

std::vector<calculix::Traction> Footprint(const Control& c, const fem::BoundarySurface& boundary,
                                          const Vec3& point, const Vec3& direction, double force) {
  const fem::TetMesh& m = c.fine;
  double area = 0;
  std::vector<calculix::Traction> out;
  for (const fem::Triangle& t : boundary.triangles) {
    const Vec3 a = m.points[t[0]], b = m.points[t[1]], cc = m.points[t[2]];
    const Vec3 n = (b - a).cross(cc - a);
    if ((((a + b + cc) / 3) - point).norm() > c.spec.footprint_radius) continue;
    if (-n.normalized().dot(direction) < 0.2) continue;  // faces away from the indenter
    area += 0.5 * n.norm();
    out.push_back({t, Vec3::Zero()});
  }
  for (calculix::Traction& tr : out) tr.traction = force * direction / area;
  return out;
}

void WriteStl(const fem::TetMesh& m, const fs::path& file) {
  std::ofstream out(file);
  out << "solid object\n";
  for (const fem::Triangle& t : fem::ExtractBoundary(m).triangles) {
    const Vec3 n = (m.points[t[1]] - m.points[t[0]]).cross(m.points[t[2]] - m.points[t[0]]).normalized();
    out << " facet normal " << Num(n.x()) << " " << Num(n.y()) << " " << Num(n.z())
        << "\n  outer loop\n";
    for (int v : t) {
      const Vec3& p = m.points[v];
      out << "   vertex " << Num(p.x()) << " " << Num(p.y()) << " " << Num(p.z()) << "\n";
    }
    out << "  endloop\n endfacet\n";
  }
  out << "endsolid object\n";
}

}  // namespace

std::string ShapeName(Shape s) {
  switch (s) {
    case Shape::kUprightCylinder:
      return "cyl_up";
    case Shape::kLyingCylinder:
      return "cyl_lying";
    case Shape::kBox:
      return "box";
  }
  return "?";
}

bool ToolsAvailable() {
  return std::system("command -v ccx > /dev/null 2>&1 && command -v gmsh > /dev/null 2>&1") == 0;
}

ControlSpec DrawControlSpec(unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  auto uniform = [&](double a, double b) { return a + (b - a) * u01(rng); };
  ControlSpec s;
  s.seed = seed;
  s.shape = static_cast<Shape>(std::min(2, static_cast<int>(3 * u01(rng))));
  // Sizes 5-16 cm in each dimension, redrawn above 1.5 l (CalculiX time and the calibration's).
  for (int tries = 0; tries < 100; ++tries) {
    s.radius = uniform(0.025, 0.08);
    s.height = uniform(0.05, 0.16);
    s.box = Vec3(uniform(0.05, 0.16), uniform(0.05, 0.16), uniform(0.05, 0.16));
    const double v = s.shape == Shape::kBox ? s.box.prod() : M_PI * s.radius * s.radius * s.height;
    if (v <= 1.5e-3) break;
  }
  s.young_modulus = std::exp(uniform(std::log(2e3), std::log(30e3)));
  s.poisson_ratio = uniform(0.05, 0.45);
  const double volume =
      s.shape == Shape::kBox ? s.box.prod() : M_PI * s.radius * s.radius * s.height;
  // Coarse edge 8-14 mm, at least what keeps the coarse mesh near 5000 tetrahedra (a regular
  // tetrahedron of edge h has volume h^3 / (6 sqrt 2)); the fine C3D10 edge 0.75 of it (its
  // node spacing, half the edge, 0.375 of the coarse edge; about 2.4 times the elements), at
  // least what keeps the fine mesh near 10000 elements (CalculiX time).
  s.coarse_edge = std::clamp(std::max(uniform(0.008, 0.014), std::cbrt(8.49 * volume / 5000)),
                             0.008, 0.014);
  s.fine_edge = std::max(0.75 * s.coarse_edge, std::cbrt(8.49 * volume / 10000));
  s.footprint_radius = 0.01;
  // The load point: on the top, from the centre to a footprint radius from the edge; a lying
  // cylinder's on its curved top, up to 35 deg from the highest line.
  const double margin = 1.3 * s.footprint_radius;
  const double phi = uniform(0, 2 * M_PI), reach = u01(rng);
  switch (s.shape) {
    case Shape::kUprightCylinder: {
      const double rho = reach * std::max(0.0, s.radius - margin);
      s.load_target = Vec3(rho * std::cos(phi), rho * std::sin(phi), s.height);
      break;
    }
    case Shape::kBox:
      s.load_target = Vec3(reach * std::cos(phi) * std::max(0.0, s.box.x() / 2 - margin),
                           reach * std::sin(phi) * std::max(0.0, s.box.y() / 2 - margin), s.box.z());
      break;
    case Shape::kLyingCylinder: {
      const double psi = uniform(-1, 1) * kMaxLoadAngle;
      const double x = uniform(-1, 1) * std::max(0.0, s.height / 2 - margin);
      const double zc = s.radius * std::cos(kStripAngle);
      s.load_target = Vec3(x, s.radius * std::sin(psi), zc + s.radius * std::cos(psi));
      break;
    }
  }
  // Vertical loads only: a frictionless table reacts no force along itself, so an in-plane
  // load component would be carried by the 3-2-1 point supports alone, a singular support no
  // real table has (the spec still takes any direction, for tests of the harness).
  s.loaded_frames = 3 + std::min(3, static_cast<int>(4 * u01(rng)));
  s.target_strain_p99 = uniform(0.03, 0.06);
  s.camera.distance = uniform(0.5, 0.8);
  s.camera.elevation_deg = uniform(25, 55);
  s.camera.azimuth_deg = uniform(0, 360);
  s.camera.noise_at_0_6m = 0.0012 * 0.36;
  s.camera.noise_floor = 0.0003;
  s.camera.quantisation = 0.001;
  s.camera.outlier_fraction = 0.005;
  s.camera.table_margin = 0.03;
  s.misregistration_mm = uniform(1.0, 2.0);
  s.misregistration_deg = uniform(0.6, 1.4);
  return s;
}

Control MakeControl(const ControlSpec& s, const fs::path& work_dir) {
  const auto t_start = std::chrono::steady_clock::now();
  Control c;
  c.spec = s;
  fs::create_directories(work_dir);
  const fem::TetMesh coarse = MeshWithGmsh(s, s.coarse_edge, work_dir, "coarse", &c.gmsh_seconds);
  c.fine = MeshWithGmsh(s, s.fine_edge, work_dir, "fine", &c.gmsh_seconds);
  const fem::TetMesh& fine = c.fine;
  const EdgeIndex edges(fine);
  const int nv = static_cast<int>(fine.points.size());
  c.fine_nodes = nv + static_cast<int>(edges.edges.size());
  c.coarse_median_edge = MedianEdge(coarse);
  c.fine_median_edge = MedianEdge(fine);
  Eigen::AlignedBox3d box;
  for (const Vec3& p : fine.points) box.extend(p);
  const Vec3 centre = box.center();

  // The reported load vertex: the coarse boundary vertex nearest the target (on the top face
  // for upright cylinders and boxes).
  const std::vector<int> coarse_boundary =
      fem::BoundaryVertices(fem::ExtractBoundary(coarse).triangles);
  double best = std::numeric_limits<double>::infinity();
  for (int v : coarse_boundary) {
    const Vec3& p = coarse.points[v];
    if (s.shape != Shape::kLyingCylinder && std::abs(p.z() - s.load_target.z()) > 1e-6) continue;
    if ((p - s.load_target).norm() < best) best = (p - s.load_target).norm(), c.load_node = v;
  }
  if (!std::isfinite(best)) throw std::runtime_error("ccx control: no coarse vertex to load");
  const Vec3 load_point = coarse.points[c.load_node];

  // Support: the table z = 0 under the downward-facing boundary nodes near it (unilateral),
  // 3-2-1 in plane on base nodes.
  for (int v = 0; v < nv; ++v)
    if (std::abs(fine.points[v].z()) < 1e-7) c.support_nodes.push_back(v);
  {
    std::vector<char> down(nv, 0);
    for (const fem::Triangle& t : fem::ExtractBoundary(fine).triangles) {
      const Vec3 n = (fine.points[t[1]] - fine.points[t[0]]).cross(fine.points[t[2]] - fine.points[t[0]]);
      if (n.normalized().z() < -0.05)
        for (int v : t) down[v] = 1;
    }
    for (int v = 0; v < nv; ++v)
      if (down[v] && fine.points[v].z() <= kContactBand * box.max().z()) c.table_nodes.push_back(v);
  }
  if (c.support_nodes.size() < 3) throw std::runtime_error("ccx control: no base on z = 0");
  auto nearest_base = [&](const Eigen::Vector2d& q, int exclude) {
    int n = -1;
    double d = std::numeric_limits<double>::infinity();
    for (int v : c.support_nodes) {
      const double dv = (fine.points[v].head<2>() - q).norm();
      if (v != exclude && dv < d) d = dv, n = v;
    }
    return n;
  };
  double x_max = -1;
  for (int v : c.support_nodes) x_max = std::max(x_max, fine.points[v].x());
  const int a = nearest_base(centre.head<2>(), -1);
  const int b = nearest_base(Eigen::Vector2d(x_max, centre.y()), a);
  c.in_plane_dofs = {{a, 0}, {a, 1}, {b, 1}};

  calculix::Problem problem;
  problem.mesh = fine;
  problem.element = calculix::Element::kC3D10;
  problem.young_modulus = s.young_modulus;
  problem.poisson_ratio = s.poisson_ratio;
  for (const auto& d : c.in_plane_dofs) problem.fixed_dofs.push_back(d);
  // Per node, a table stiffness of 1e4 E h: the nodes sink into it by 1e-4 of the elastic
  // displacement scale of their neighbourhood.
  problem.table.points = c.table_nodes;
  problem.table.stiffness = 1e4 * s.young_modulus * c.fine_median_edge;
  problem.print_reactions = true;

  const fem::BoundarySurface boundary = fem::ExtractBoundary(fine);
  const std::vector<calculix::Traction> unit =
      Footprint(c, boundary, load_point, s.load_direction, 1.0);
  c.footprint_triangles = static_cast<int>(unit.size());
  for (const calculix::Traction& t : unit) {
    const fem::Triangle& tr = t.triangle;
    c.footprint_area += 0.5 * (fine.points[tr[1]] - fine.points[tr[0]])
                                  .cross(fine.points[tr[2]] - fine.points[tr[0]])
                                  .norm();
  }
  const double disc = M_PI * s.footprint_radius * s.footprint_radius;
  if (c.footprint_area < 0.4 * disc)
    throw std::runtime_error("ccx control: the load footprint is " +
                             std::to_string(c.footprint_area / disc) + " of its disc");

  // Scale: a linear run under 1 N gives the strain per newton.
  {
    const auto t0 = std::chrono::steady_clock::now();
    calculix::Problem linear = problem;  // a strain scale only: the base held, no contact
    linear.table = {};
    for (int v : c.support_nodes) linear.fixed_dofs.push_back({v, 2});
    linear.tractions = unit;
    const calculix::Result r = calculix::RunCalculix(linear, work_dir / "ccx-unit");
    c.ccx_seconds += Seconds(t0);
    const std::vector<double> e = ElementStrains(fine, edges, r.mid_edge_displacements, false);
    c.unit_strain_p99 = Quantile(e, 0.99);
    c.unit_strain_max = *std::max_element(e.begin(), e.end());
  }
  c.max_force = std::min(s.target_strain_p99 / c.unit_strain_p99, s.max_strain_cap / c.unit_strain_max);

  // The truth: one NLGEOM step per loaded frame; the loads cut by 0.6 when a step fails.
  calculix::Result truth;
  for (;;) {
    problem.steps.clear();
    for (int k = 1; k <= s.loaded_frames; ++k) {
      calculix::LoadStep step;
      for (calculix::Traction t : unit) {
        t.traction *= c.max_force * k / s.loaded_frames;
        step.tractions.push_back(t);
      }
      problem.steps.push_back(step);
    }
    problem.nlgeom = true;
    // Each step is a small part of the load: one increment, cut by ccx when it does not converge.
    problem.initial_increment = 1.0;
    problem.max_increment = 1.0;
    problem.min_increment = 0.01;
    const auto t0 = std::chrono::steady_clock::now();
    try {
      truth = calculix::RunCalculix(problem, work_dir / "ccx-truth");
      c.ccx_seconds += Seconds(t0);
      break;
    } catch (const std::runtime_error& e) {
      c.ccx_seconds += Seconds(t0);
      if (c.load_scale_retries >= 3) throw;
      ++c.load_scale_retries;
      const std::string what = e.what();
      c.retry_reasons.push_back(what.substr(0, what.find('\n')));
      c.max_force *= 0.6;
    }
  }

  // The in-plane gauge: the 3-2-1 set fixes the free in-plane rigid motion of the frictionless
  // table at two nodes; the recording's shapes are in the base's least-squares gauge instead
  // (RemoveInPlaneRigidMotion, as calibration's press model reports its shapes).
  {
    std::vector<Vec3> rest(fine.points);
    for (const auto& e : edges.edges) rest.push_back(0.5 * (fine.points[e[0]] + fine.points[e[1]]));
    std::vector<int> base;
    for (int v = 0; v < static_cast<int>(rest.size()); ++v)
      if (std::abs(rest[v].z()) < 1e-7) base.push_back(v);
    for (calculix::StepResult& step : truth.steps) {
      std::vector<Vec3> x(rest);
      for (int v = 0; v < nv; ++v) x[v] += step.displacements[v];
      for (size_t e = 0; e < edges.edges.size(); ++e) x[nv + e] += step.mid_edge_displacements[e];
      RemoveInPlaneRigidMotion(rest, base, Vec3::UnitZ(), &x);
      for (int v = 0; v < nv; ++v) step.displacements[v] = x[v] - rest[v];
      for (size_t e = 0; e < edges.edges.size(); ++e)
        step.mid_edge_displacements[e] = x[nv + e] - rest[nv + e];
    }
  }

  // Recording.
  Recording& rec = c.recording;
  rec.description = "CalculiX control " + ShapeName(s.shape) + " (seed " + std::to_string(s.seed) +
                    "): C3D10 NLGEOM truth on a finer mesh, virtual RGB-D camera";
  rec.mesh = coarse;
  rec.gravity = Vec3(0, 0, -9.81);
  rec.support = Support{Vec3(centre.x(), centre.y(), 0.0), Vec3::UnitZ()};
  rec.camera = PlaceVirtualCamera(s.camera, centre);
  WriteStl(coarse, work_dir / "object.stl");
  rec.surface_file = work_dir / "object.stl";

  SynthRandom random(s.seed ^ 0x5eedc0deu);
  c.X_cloud_world = DrawMisregistration(s.misregistration_mm, s.misregistration_deg, &random);
  for (int m = 0; m < s.markers && !coarse_boundary.empty(); ++m) {
    const size_t pick = static_cast<size_t>(random.Uniform() * coarse_boundary.size()) %
                        coarse_boundary.size();
    c.marker_nodes.push_back(coarse_boundary[pick]);
  }
  std::vector<std::pair<int, Eigen::Vector4d>> marker_at;
  for (int node : c.marker_nodes) marker_at.push_back(Locate(fine, coarse.points[node]));
  const auto load_at = Locate(fine, load_point);

  // The rendered surface: each 6-node boundary face as 4 triangles, over the surface's nodes.
  std::unordered_map<int, int> compact;  // fine node (corner v, mid-edge nv + e) -> vertex
  std::vector<int> surface_nodes;
  auto vertex = [&](int node) {
    auto [it, inserted] = compact.try_emplace(node, static_cast<int>(surface_nodes.size()));
    if (inserted) surface_nodes.push_back(node);
    return it->second;
  };
  std::vector<std::array<int, 3>> tri;
  for (const fem::Triangle& t : boundary.triangles) {
    const int c0 = vertex(t[0]), c1 = vertex(t[1]), c2 = vertex(t[2]);
    const int m01 = vertex(nv + edges(t[0], t[1])), m12 = vertex(nv + edges(t[1], t[2])),
              m20 = vertex(nv + edges(t[2], t[0]));
    tri.push_back({c0, m01, m20});
    tri.push_back({m01, c1, m12});
    tri.push_back({m20, m12, c2});
    tri.push_back({m01, m12, m20});
  }
  render::Triangles triangles(tri.size(), 3);
  for (size_t i = 0; i < tri.size(); ++i) triangles.row(i) << tri[i][0], tri[i][1], tri[i][2];
  auto rest_of = [&](int node) {
    if (node < nv) return fine.points[node];
    const auto& e = edges.edges[node - nv];
    return Vec3(0.5 * (fine.points[e[0]] + fine.points[e[1]]));
  };
  render::Renderer renderer;

  const std::vector<Vec3> zero_corner(nv, Vec3::Zero()), zero_mid(edges.edges.size(), Vec3::Zero());
  for (int k = 0; k <= s.loaded_frames; ++k) {
    const std::vector<Vec3>& u = k == 0 ? zero_corner : truth.steps[k - 1].displacements;
    const std::vector<Vec3>& um = k == 0 ? zero_mid : truth.steps[k - 1].mid_edge_displacements;
    ControlFrame f;
    f.name = k == 0 ? "rest" : "press-" + std::to_string(k);
    f.force = c.max_force * k / s.loaded_frames;
    if (k > 0) {
      f.reaction = truth.steps[k - 1].reaction;
      f.increments = truth.steps[k - 1].increments;
      const double imbalance = (f.reaction + f.force * s.load_direction).norm();
      if (imbalance > 1e-3 * f.force + 1e-9)
        throw std::runtime_error("ccx control: the reaction does not balance the load (" +
                                 std::to_string(imbalance) + " N)");
      const std::vector<double> e = ElementStrains(fine, edges, um, true);
      f.strain_p99 = Quantile(e, 0.99);
      f.strain_max = *std::max_element(e.begin(), e.end());
    }
    for (const Vec3& d : u) f.max_displacement = std::max(f.max_displacement, d.norm());
    for (const Vec3& d : um) f.max_displacement = std::max(f.max_displacement, d.norm());
    f.load_displacement = Interpolate(fine, edges, load_at.first, load_at.second, u, um);

    render::Vertices x(surface_nodes.size(), 3);
    for (size_t i = 0; i < surface_nodes.size(); ++i) {
      const int node = surface_nodes[i];
      x.row(i) = (rest_of(node) + (node < nv ? u[node] : um[node - nv])).transpose();
    }
    Frame frame;
    frame.name = f.name;
    frame.time = 10.0 * k;
    f.cloud = RenderNoisyCloud(s.camera, centre, x, triangles, box, c.X_cloud_world, &random,
                               &renderer, &frame.cloud);
    if (frame.cloud.empty()) throw std::runtime_error("ccx control: empty cloud in " + f.name);
    if (f.cloud.object_points < 500)
      throw std::runtime_error("ccx control: the object is hardly visible in " + f.name + " (" +
                               std::to_string(f.cloud.object_points) + " points)");
    if (k > 0) {
      PointLoad load;
      load.node = c.load_node;
      load.node_tag = coarse.node_tags.empty() ? c.load_node + 1 : coarse.node_tags[c.load_node];
      load.point = load_point;
      load.force = f.force * s.load_direction;
      frame.loads.push_back(load);
    }
    for (size_t m = 0; m < c.marker_nodes.size(); ++m) {
      Marker marker;
      marker.node = c.marker_nodes[m];
      marker.node_tag = coarse.node_tags.empty() ? marker.node + 1 : coarse.node_tags[marker.node];
      marker.position = coarse.points[marker.node] +
                        Interpolate(fine, edges, marker_at[m].first, marker_at[m].second, u, um) +
                        s.marker_sigma * Vec3(random.Gauss(), random.Gauss(), random.Gauss());
      frame.markers.push_back(marker);
    }
    rec.frames.push_back(std::move(frame));
    c.frames.push_back(f);
  }
  c.seconds = Seconds(t_start);
  return c;
}

namespace {

json Vec(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

}  // namespace

fs::path WriteControl(const Control& c, const fs::path& dir_in) {
  const fs::path dir = dir_in.has_filename() ? dir_in : dir_in.parent_path();
  const fs::path truth_file = dir.string() + ".truth.json";
  fs::remove(truth_file);
  WriteRecording(c.recording, dir, true);
  const ControlSpec& s = c.spec;
  const fem::TetMesh& coarse = c.recording.mesh;
  Eigen::AlignedBox3d box;
  for (const Vec3& p : coarse.points) box.extend(p);
  json t;
  t["format"] = "pliant.truth/1";
  t["recording"] = dir.filename().string();
  t["seed"] = s.seed;
  json geometry = {{"shape", ShapeName(s.shape)},
                   {"bbox", {Vec(box.min()), Vec(box.max())}},
                   {"load_point", Vec(coarse.points[c.load_node])}};
  switch (s.shape) {
    case Shape::kUprightCylinder:
      geometry["radius"] = s.radius;
      geometry["height"] = s.height;
      geometry["axis"] = "z";
      break;
    case Shape::kLyingCylinder:
      geometry["radius"] = s.radius;
      geometry["length"] = s.height;
      geometry["axis"] = "x";
      geometry["axis_height"] = s.radius * std::cos(kStripAngle);
      geometry["base_strip_half_width"] = s.radius * std::sin(kStripAngle);
      break;
    case Shape::kBox:
      geometry["size"] = Vec(s.box);
      break;
  }
  t["geometry"] = geometry;
  t["material"] = {{"E", s.young_modulus},
                   {"nu", s.poisson_ratio},
                   {"model", "linear elastic (*ELASTIC), NLGEOM (St Venant-Kirchhoff)"},
                   {"density", nullptr},
                   {"gravity_on", false}};
  json in_plane = json::array();
  for (const auto& [v, d] : c.in_plane_dofs) in_plane.push_back({{"fine_node", v + 1}, {"axis", d}});
  t["support"] = {
      {"model",
       "frictionless unilateral table z = 0 (CalculiX GAPUNI per node), 3-2-1 in-plane set on "
       "base nodes; shapes in the base's least-squares in-plane gauge"},
      {"base_nodes_fine", c.support_nodes.size()},
      {"table_nodes_fine", c.table_nodes.size()},
      {"table_stiffness_N_per_m", 1e4 * s.young_modulus * c.fine_median_edge},
      {"in_plane_dofs", in_plane}};
  json forces = json::array();
  for (const ControlFrame& f : c.frames)
    if (f.force > 0) forces.push_back(f.force);
  const long tag = coarse.node_tags.empty() ? c.load_node + 1 : coarse.node_tags[c.load_node];
  json retries = json::array();
  for (const std::string& r : c.retry_reasons) retries.push_back(r);
  t["load"] = {{"node_coarse", tag},
               {"point", Vec(coarse.points[c.load_node])},
               {"direction", Vec(s.load_direction)},
               {"tilt_deg", std::acos(std::clamp(-s.load_direction.z(), -1.0, 1.0)) / kDeg},
               {"truth_distribution", "uniform traction over the fine surface within r of the point"},
               {"point_footprint_radius_m", s.footprint_radius},
               {"footprint_triangles_fine", c.footprint_triangles},
               {"footprint_area_m2", c.footprint_area},
               {"forces_N", forces},
               {"target_strain_p99_linear_estimate", s.target_strain_p99},
               {"max_strain_cap_linear_estimate", s.max_strain_cap},
               {"unit_load_linear_strain", {{"p99", c.unit_strain_p99}, {"max", c.unit_strain_max}}},
               {"load_scale_retries", c.load_scale_retries},
               {"retry_reasons", retries}};
  json M = json::array();
  const Eigen::Matrix4d X = c.X_cloud_world.matrix();
  for (int i = 0; i < 4; ++i) M.push_back({X(i, 0), X(i, 1), X(i, 2), X(i, 3)});
  const Eigen::AngleAxisd aa(c.X_cloud_world.linear());
  t["misregistration"] = {{"matrix", M},
                          {"applies_to", "clouds only: x_cloud = R x_world + t (about the world origin)"},
                          {"rotation_axis", Vec(aa.axis())},
                          {"rotation_deg", aa.angle() / kDeg},
                          {"translation_m", Vec(c.X_cloud_world.translation())}};
  const double k = s.camera.noise_at_0_6m / 0.36;
  t["noise"] = {{"depth_sigma", "k z^2 + floor along the ray (z = depth)"},
                {"k_per_m", k},
                {"floor_m", s.camera.noise_floor},
                {"depth_quantisation_m", s.camera.quantisation},
                {"outlier_fraction", s.camera.outlier_fraction},
                {"outliers", "depth shifted along the ray by +-U(1,8) cm"},
                {"marker_sigma_m_per_axis", s.marker_sigma},
                {"markers_frame", "true world frame (not misregistered)"},
                {"sigma_at_camera_distance_m",
                 k * s.camera.distance * s.camera.distance + s.camera.noise_floor}};
  json X_WC = json::array();
  const Eigen::Matrix4d C = c.recording.camera->X_WC.matrix();
  for (int i = 0; i < 4; ++i) X_WC.push_back({C(i, 0), C(i, 1), C(i, 2), C(i, 3)});
  t["camera"] = {{"world_from_camera_true", X_WC},
                 {"distance_m", s.camera.distance},
                 {"elevation_deg", s.camera.elevation_deg},
                 {"azimuth_deg", s.camera.azimuth_deg},
                 {"table_margin_m", s.camera.table_margin}};
  json markers = json::array();
  for (int m : c.marker_nodes) markers.push_back(coarse.node_tags.empty() ? m + 1 : coarse.node_tags[m]);
  t["markers"] = {{"coarse_nodes", markers}};
  t["meshes"] = {{"fine", {{"type", "C3D10"},
                           {"nodes", c.fine_nodes},
                           {"corner_nodes", c.fine.points.size()},
                           {"elements", c.fine.tetrahedra.size()},
                           {"target_edge_m", s.fine_edge},
                           {"median_edge_m", c.fine_median_edge}}},
                 {"coarse", {{"type", "tet4"},
                             {"nodes", coarse.points.size()},
                             {"elements", coarse.tetrahedra.size()},
                             {"target_edge_m", s.coarse_edge},
                             {"median_edge_m", c.coarse_median_edge}}}};
  json frames = json::array();
  for (const ControlFrame& f : c.frames)
    frames.push_back({{"name", f.name},
                      {"time", c.recording.frames[frames.size()].time},
                      {"force_N", f.force},
                      {"force_vector_N", Vec(f.force * s.load_direction)},
                      {"reaction_N", Vec(f.reaction)},
                      {"ccx_increments", f.increments},
                      {"max_displacement_m", f.max_displacement},
                      {"load_point_displacement_m", Vec(f.load_displacement)},
                      {"strain_p99_green_lagrange", f.strain_p99},
                      {"strain_max_green_lagrange", f.strain_max},
                      {"cloud", {{"points", f.cloud.points},
                                 {"object_points", f.cloud.object_points},
                                 {"table_points", f.cloud.table_points},
                                 {"outliers", f.cloud.outliers}}}});
  t["frames"] = frames;
  t["summary"] = {{"ccx_seconds", c.ccx_seconds},
                  {"gmsh_seconds", c.gmsh_seconds},
                  {"generation_seconds", c.seconds}};
  t["generator"] =
      "pliant_ccx_controls: CalculiX 2.20 (C3D10, NLGEOM) truth with Gmsh meshes and "
      "calibration's VirtualCamera";
  core::WriteFileAtomically(truth_file.string(), t.dump(1) + "\n");
  return truth_file;
}

}  // namespace pliant::calibration::ccx
