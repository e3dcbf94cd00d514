// Synthetic recordings: FEM equilibria (fem), a virtual RGB-D camera (render) with Kinect-like
// noise, a random misregistration, and the truth beside the recording. See synth.h.
#include "pliant/calibration/synth.h"

#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>

#include "pliant/calibration/press_simulation.h"
#include "pliant/core/atomic_file.h"
#include "pliant/core/error.h"
#include "pliant/fem/cylinder_mesh.h"
#include "pliant/fem/mass.h"
#include "pliant/fem/mesh_io.h"
#include "pliant/fem/mesh_refine.h"
#include "pliant/fem/mesh_topology.h"
#include "pliant/fem/soft_body.h"
#include "pliant/fem/static_newton.h"
#include "pliant/render/camera.h"
#include "pliant/render/depth_cloud.h"
#include "recording_json_lines.h"

namespace pliant::calibration {

namespace fs = std::filesystem;
using core::InputError;
using core::SourceLocation;
using core::StrCat;
using nlohmann::json;

void ValidateSynthOptions(const SynthOptions& o, const SourceLocation& where) {
  auto check = [&](bool ok, const char* name, double value, const char* range) {
    PLIANT_CHECK_INPUT(ok && std::isfinite(value), where, name, " = ", value, " must be ", range);
  };
  check(o.young_modulus > 0, "young_modulus", o.young_modulus, "> 0 (Pa)");
  check(o.poisson_ratio > -1 && o.poisson_ratio < 0.5, "poisson_ratio", o.poisson_ratio,
        "in (-1, 0.5)");
  check(o.radius > 0, "radius", o.radius, "> 0 (m)");
  check(o.height > 0, "height", o.height, "> 0 (m)");
  check(o.element_size > 0 && o.element_size <= std::max(o.radius, o.height), "element_size",
        o.element_size, "in (0, max(radius, height)] (m)");
  check(o.density > 0, "density", o.density, "> 0 (kg/m^3)");
  check(o.penalty_stiffness > 0, "penalty_stiffness", o.penalty_stiffness, "> 0 (N/m)");
  PLIANT_CHECK_INPUT(!o.forces.empty(), where, "forces: at least one frame is needed");
  for (double f : o.forces) check(f >= 0, "forces[]", f, ">= 0 (N, pressing down)");
  check(o.camera_distance > 0.1, "camera_distance", o.camera_distance, "> 0.1 (m)");
  check(o.elevation_deg > 0 && o.elevation_deg < 90, "elevation_deg", o.elevation_deg,
        "in (0, 90) (deg)");
  check(std::isfinite(o.azimuth_deg), "azimuth_deg", o.azimuth_deg, "finite (deg)");
  check(o.noise_at_0_6m >= 0, "noise_at_0_6m", o.noise_at_0_6m, ">= 0 (m)");
  check(o.noise_floor >= 0, "noise_floor", o.noise_floor, ">= 0 (m)");
  check(o.quantisation >= 0 && o.quantisation < 0.05, "quantisation", o.quantisation,
        "in [0, 0.05) (m)");
  check(o.outlier_fraction >= 0 && o.outlier_fraction <= 0.5, "outlier_fraction",
        o.outlier_fraction, "in [0, 0.5]");
  check(o.table_margin >= 0, "table_margin", o.table_margin, ">= 0 (m)");
  check(o.stride >= 1 && o.stride <= 64, "stride", o.stride, "in [1, 64]");
  check(o.element_order == 1 || o.element_order == 2, "element_order", o.element_order,
        "1 (linear) or 2 (quadratic)");
  check(o.element_order == 1 || o.method != fem::FemMethod::kLarge, "element_order",
        o.element_order, "1 with method large (quadratic elements take small, polar, svd)");
  check(o.misregistration_mm >= 0 && o.misregistration_mm <= 50, "misregistration_mm",
        o.misregistration_mm, "in [0, 50] (mm)");
  check(o.misregistration_deg >= 0 && o.misregistration_deg <= 30, "misregistration_deg",
        o.misregistration_deg, "in [0, 30] (deg)");
  check(o.markers >= 0 && o.markers <= 1000, "markers", o.markers, "in [0, 1000]");
  check(o.marker_sigma >= 0, "marker_sigma", o.marker_sigma, ">= 0 (m)");
  check(std::isfinite(o.load_target.x()) && std::isfinite(o.load_target.y()), "load_target",
        o.load_target.x(), "finite");
}

namespace {

// Vertex nearest `p` in the xy plane among those whose z is within 1e-6 m of `z`.
int NearestAtHeight(const std::vector<Vec3>& points, double z, const Eigen::Vector2d& p,
                    int exclude = -1) {
  int best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  for (int i = 0; i < static_cast<int>(points.size()); ++i) {
    if (i == exclude || std::abs(points[i].z() - z) > 1e-6) continue;
    const double d = (points[i].head<2>() - p).squaredNorm();
    if (d < best_d) {
      best_d = d;
      best = i;
    }
  }
  return best;
}

render::Vertices ToVertices(const Eigen::VectorXd& x) {
  const int n = static_cast<int>(x.size() / 3);
  render::Vertices v(n, 3);
  for (int i = 0; i < n; ++i) v.row(i) = x.segment<3>(3 * i).transpose();
  return v;
}

}  // namespace

VirtualCamera CameraOf(const SynthOptions& o) {
  VirtualCamera c;
  c.distance = o.camera_distance;
  c.elevation_deg = o.elevation_deg;
  c.azimuth_deg = o.azimuth_deg;
  c.noise_at_0_6m = o.noise_at_0_6m;
  c.noise_floor = o.noise_floor;
  c.quantisation = o.quantisation;
  c.outlier_fraction = o.outlier_fraction;
  c.table_margin = o.table_margin;
  c.stride = o.stride;
  return c;
}

namespace {

render::Camera LookAtTarget(const VirtualCamera& c, const Vec3& target) {
  const double el = c.elevation_deg * M_PI / 180, az = c.azimuth_deg * M_PI / 180;
  const Vec3 eye = target + c.distance * Vec3(std::cos(el) * std::cos(az),
                                              std::cos(el) * std::sin(az), std::sin(el));
  render::Intrinsics intr;
  intr.fx = intr.fy = 525.0;
  intr.cx = 319.5;
  intr.cy = 239.5;
  intr.width = 640;
  intr.height = 480;
  return render::Camera::LookAt(intr, eye, target);
}

}  // namespace

CameraInfo PlaceVirtualCamera(const VirtualCamera& c, const Vec3& target) {
  const render::Camera camera = LookAtTarget(c, target);
  const render::Intrinsics& intr = camera.intrinsics();
  CameraInfo cam;
  cam.width = intr.width;
  cam.height = intr.height;
  cam.fx = intr.fx;
  cam.fy = intr.fy;
  cam.cx = intr.cx;
  cam.cy = intr.cy;
  cam.X_WC = camera.X_WC();
  return cam;
}

Eigen::Isometry3d DrawMisregistration(double millimetres, double degrees, SynthRandom* random) {
  SynthRandom& r = *random;
  const Vec3 axis = Vec3(r.Gauss(), r.Gauss(), r.Gauss()).normalized();
  const Vec3 dir = Vec3(r.Gauss(), r.Gauss(), r.Gauss()).normalized();
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(degrees * M_PI / 180, axis).toRotationMatrix();
  X.translation() = dir * millimetres * 1e-3;
  return X;
}

CloudCounts RenderNoisyCloud(const VirtualCamera& c, const Vec3& target,
                             const render::Vertices& vertices, const render::Triangles& triangles,
                             const Eigen::AlignedBox3d& rest_box,
                             const Eigen::Isometry3d& X_cloud_world, SynthRandom* random,
                             render::Renderer* renderer, std::vector<Vec3>* cloud) {
  SynthRandom& rng = *random;
  const double z0 = rest_box.min().z();
  const render::Camera camera = LookAtTarget(c, target);
  render::Scene scene;
  render::SupportPlane table;
  table.point_W = Vec3(target.x(), target.y(), z0);
  table.half_size = 0.5;
  scene.planes.push_back(table);
  scene.surfaces.emplace_back(vertices, triangles);
  const double k = c.noise_at_0_6m / (0.6 * 0.6);
  const Eigen::AlignedBox2d footprint(
      rest_box.min().head<2>() - Eigen::Vector2d::Constant(c.table_margin),
      rest_box.max().head<2>() + Eigen::Vector2d::Constant(c.table_margin));

  render::DepthImage depth = renderer->RenderDepth(scene, camera);
  const render::DepthImage clean = depth;
  std::vector<char> is_outlier(depth.metres.size(), 0);
  for (std::size_t p = 0; p < depth.metres.size(); ++p) {
    double z = depth.metres[p];
    if (z <= 0) continue;
    z += (k * z * z + c.noise_floor) * rng.Gauss();
    if (c.quantisation > 0) z = c.quantisation * std::round(z / c.quantisation);
    if (rng.Uniform() < c.outlier_fraction) {
      z += (rng.Uniform() < 0.5 ? -1 : 1) * (0.01 + 0.07 * rng.Uniform());
      is_outlier[p] = 1;
    }
    depth.metres[p] = static_cast<float>(std::max(z, 0.05));
  }
  const render::Vertices noisy = render::DepthToPoints(depth, camera, true, c.stride);
  const render::Vertices exact = render::DepthToPoints(clean, camera, true, c.stride);
  // Pixel order is the same in both (same mask, row-major, same stride).
  std::vector<std::size_t> pixel;
  for (int j = 0; j < depth.height; j += c.stride)
    for (int i = 0; i < depth.width; i += c.stride)
      if (clean.at(i, j) > 0) pixel.push_back(static_cast<std::size_t>(j) * depth.width + i);
  PLIANT_ASSERT(pixel.size() == static_cast<std::size_t>(exact.rows()));
  CloudCounts counts;
  const std::size_t before = cloud->size();
  for (Eigen::Index r = 0; r < exact.rows(); ++r) {
    const Vec3 p_true = exact.row(r).transpose();
    const bool on_object = p_true.z() > z0 + 1e-4;
    if (!on_object && !footprint.contains(p_true.head<2>())) continue;
    cloud->push_back(X_cloud_world * Vec3(noisy.row(r).transpose()));
    counts.object_points += on_object;
    counts.table_points += !on_object;
    counts.outliers += is_outlier[pixel[r]];
  }
  counts.points = static_cast<int>(cloud->size() - before);
  return counts;
}

SynthResult MakeSyntheticRecording(const SynthOptions& o) {
  ValidateSynthOptions(o, {"synth options"});
  SynthResult result;
  result.options = o;
  SynthRandom rng(o.seed);

  // Mesh.
  fem::TetMesh mesh;
  if (o.mesh_file) {
    mesh = fem::LoadTetMesh(*o.mesh_file);
  } else {
    fem::CylinderMeshSpec spec;
    spec.radius = o.radius;
    spec.height = o.height;
    spec.element_size = o.element_size;
    mesh = fem::MakeCylinderMesh(spec, {"synth options"});
  }
  Eigen::AlignedBox3d box;
  for (const Vec3& p : mesh.points) box.extend(p);
  const double z0 = box.min().z(), z1 = box.max().z();
  const Vec3 centre = box.center();

  // Body: material, mass, the table, the 3-2-1 in-plane supports.
  fem::TetFemParameters fem_params;
  fem_params.young_modulus = o.young_modulus;
  fem_params.poisson_ratio = o.poisson_ratio;
  fem_params.method = o.method;
  fem_params.law = o.material;
  // The simulated mesh: the recording's, or its quadratic promotion (same vertex numbers).
  const fem::TetMesh sim_mesh = o.element_order == 2 ? fem::QuadraticTetMesh(mesh) : mesh;
  fem::SoftBody body(sim_mesh, fem_params, fem::LumpedMassFromDensity(sim_mesh, o.density));
  const Vec3 g(0, 0, -9.81);
  body.SetGravity(g, o.gravity);
  fem::PenaltyPlane plane;
  plane.normal = Vec3::UnitZ();
  plane.offset = z0;
  plane.stiffness = o.penalty_stiffness;
  body.SetPlane(plane);
  const int a = NearestAtHeight(mesh.points, z0, centre.head<2>());
  const int b = NearestAtHeight(mesh.points, z0,
                                Eigen::Vector2d(box.max().x(), centre.y()), a);
  PLIANT_CHECK_INPUT(a >= 0 && b >= 0, (SourceLocation{"synth options"}),
                     "the mesh needs two vertices on its base (z = min z) for the 3-2-1 supports");
  result.fixed_dofs = {3 * a + 0, 3 * a + 1, 3 * b + 1};
  body.AddFixedDofs(result.fixed_dofs);
  result.load_node = NearestAtHeight(mesh.points, z1, o.load_target.head<2>());
  PLIANT_CHECK_INPUT(result.load_node >= 0, (SourceLocation{"synth options"}),
                     "the mesh has no top vertex to load");

  fem::StaticNewtonOptions newton;
  newton.max_iterations = 50;
  fem::StaticNewtonSolver solver(body, newton);
  fem::SoftBodyState state = body.RestState();
  double total_mass = 0;
  for (int i = 0; i < body.num_nodes(); ++i) total_mass += body.mass()(3 * i);

  // Camera: the boundary surface of the simulated mesh, drawn with the table.
  const VirtualCamera camera = CameraOf(o);
  const std::vector<fem::Triangle> surface = fem::SurfaceTriangles(sim_mesh);
  render::Triangles tris(surface.size(), 3);
  for (std::size_t i = 0; i < surface.size(); ++i)
    tris.row(i) << surface[i][0], surface[i][1], surface[i][2];
  render::Renderer renderer;

  // Misregistration, one per recording.
  result.X_cloud_world = DrawMisregistration(o.misregistration_mm, o.misregistration_deg, &rng);

  Recording& rec = result.recording;
  rec.description = StrCat("pliant synth: E = ", o.young_modulus, " Pa, nu = ", o.poisson_ratio,
                           ", seed ", o.seed);
  rec.mesh = mesh;
  rec.gravity = g;
  rec.support = Support{Vec3(centre.x(), centre.y(), z0), Vec3::UnitZ()};
  const std::vector<int> base_nodes =
      NodesOnSupport(sim_mesh, *rec.support, std::max(1e-6, 1e-4 * box.diagonal().norm()));
  rec.camera = PlaceVirtualCamera(camera, centre);

  // Markers: random boundary vertices of the recording's mesh.
  const std::vector<int> vertices = fem::BoundaryVertices(fem::ExtractBoundary(mesh).triangles);
  std::vector<int> marker_nodes;
  for (int m = 0; m < o.markers && !vertices.empty(); ++m) {
    const std::size_t pick =
        static_cast<std::size_t>(rng.Uniform() * vertices.size()) % vertices.size();
    marker_nodes.push_back(vertices[pick]);
  }

  int loaded = 0;
  for (std::size_t fi = 0; fi < o.forces.size(); ++fi) {
    const double force = o.forces[fi];
    SynthFrameTruth truth;
    truth.name = force == 0 ? (fi == 0 ? std::string("rest") : StrCat("rest-", fi))
                            : StrCat("press-", ++loaded);
    truth.force = force;
    std::vector<fem::PointForce> loads;
    if (force > 0) loads.push_back({result.load_node, Vec3(0, 0, -force)});
    body.SetPointForces(loads);
    if (body.ExternalLoad().squaredNorm() == 0) {
      // No load and no weight: the rest shape is the equilibrium (f = 0 there exactly); Newton's
      // relative tolerance has no scale to work with.
      state = body.RestState();
      truth.newton_status = "converged";
    } else {
      const fem::NewtonReport report = solver.Solve(state);  // warm start: previous frame
      truth.newton_status = std::string(fem::NewtonStatusName(report.status));
      truth.newton_iterations = report.iterations;
    }
    Eigen::VectorXd f(body.num_dofs());
    body.ComputeForce(state.x, f);
    truth.inverted_elements = body.fem_data().num_inverted;
    // The St Venant-Kirchhoff energy depends on F^T F only: an equilibrium with inverted
    // elements lies on its spurious branch, and the calibration refuses such states.
    PLIANT_CHECK_INPUT(o.material != fem::MaterialLaw::kStVenantKirchhoff ||
                           truth.inverted_elements == 0,
                       (SourceLocation{"synth options"}), "frame '", truth.name, "' (", force,
                       " N): the St Venant-Kirchhoff truth has ", truth.inverted_elements,
                       " inverted elements (the law's spurious branch under a point load); "
                       "lower the forces or raise young_modulus");
    truth.contact_force = body.contact_force();
    const Vec3 weight = o.gravity ? Vec3(total_mass * g) : Vec3::Zero();
    truth.support_reaction = -(Vec3(0, 0, -force) + weight + truth.contact_force);
    // The anchors fix the in-plane rigid motion, which a frictionless table leaves free, at two
    // arbitrary nodes: the recorded shape is in the base's gauge, as the calibration's model.
    std::vector<Vec3> gauged(body.num_nodes());
    for (int i = 0; i < body.num_nodes(); ++i) gauged[i] = state.x.segment<3>(3 * i);
    RemoveInPlaneRigidMotion(sim_mesh.points, base_nodes, Vec3::UnitZ(), &gauged);
    Eigen::VectorXd shown(body.num_dofs());
    for (int i = 0; i < body.num_nodes(); ++i) shown.segment<3>(3 * i) = gauged[i];
    truth.load_displacement =
        shown.segment<3>(3 * result.load_node) - mesh.points[result.load_node];
    for (int i = 0; i < body.num_nodes(); ++i)
      truth.max_displacement =
          std::max(truth.max_displacement, (shown.segment<3>(3 * i) - sim_mesh.points[i]).norm());
    result.positions.push_back(shown);

    // Depth image of this equilibrium, then the camera's noise.
    Frame frame;
    frame.name = truth.name;
    frame.time = 10.0 * fi;
    const CloudCounts counts = RenderNoisyCloud(camera, centre, ToVertices(shown), tris, box,
                                                result.X_cloud_world, &rng, &renderer,
                                                &frame.cloud);
    truth.points = counts.points;
    truth.object_points = counts.object_points;
    truth.table_points = counts.table_points;
    truth.outliers = counts.outliers;
    PLIANT_CHECK_INPUT(!frame.cloud.empty(), (SourceLocation{"synth options"}),
                       "the camera sees nothing of the object (check camera_distance, elevation)");
    if (force > 0) {
      PointLoad load;
      load.node = result.load_node;
      load.node_tag = mesh.node_tags.empty() ? result.load_node + 1 : mesh.node_tags[result.load_node];
      load.point = mesh.points[result.load_node];
      load.force = Vec3(0, 0, -force);
      frame.loads.push_back(load);
    }
    for (int node : marker_nodes) {
      Marker m;
      m.node = node;
      m.node_tag = mesh.node_tags.empty() ? node + 1 : mesh.node_tags[node];
      m.position = shown.segment<3>(3 * node) +
                   o.marker_sigma * Vec3(rng.Gauss(), rng.Gauss(), rng.Gauss());
      frame.markers.push_back(m);
    }
    rec.frames.push_back(std::move(frame));
    result.frames.push_back(truth);
  }
  return result;
}

namespace {

json Vec(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

}  // namespace

fs::path WriteSyntheticRecording(const SynthResult& r, const fs::path& dir_in) {
  const fs::path dir = dir_in.has_filename() ? dir_in : dir_in.parent_path();
  WriteRecording(r.recording, dir, true);
  const SynthOptions& o = r.options;
  json t;
  t["format"] = "pliant.truth/1";
  t["generator"] = "pliant synth (fem StaticNewtonSolver + render RenderDepth)";
  t["recording"] = dir.filename().string();
  t["seed"] = o.seed;
  t["material"] = {{"E", o.young_modulus},
                   {"nu", o.poisson_ratio},
                   {"method", std::string(fem::FemMethodName(o.method))},
                   {"law", std::string(fem::MaterialLawName(o.material))},
                   {"element_order", o.element_order},
                   {"density", o.density},
                   {"gravity_on", o.gravity}};
  t["support"] = {{"type", "frictionless penalty plane z = min z"},
                  {"penalty_stiffness_N_per_m_per_node", o.penalty_stiffness},
                  {"in_plane_supports", "3-2-1: x, y of the base-centre node, y of a second base node"},
                  {"fixed_dofs", r.fixed_dofs}};
  const fem::TetMesh& mesh = r.recording.mesh;
  t["mesh"] = {{"source", o.mesh_file ? o.mesh_file->string() : std::string("gmsh cylinder")},
               {"radius", o.radius},
               {"height", o.height},
               {"element_size", o.element_size},
               {"nodes", mesh.points.size()},
               {"elements", mesh.tetrahedra.size()}};
  const long tag = mesh.node_tags.empty() ? r.load_node + 1 : mesh.node_tags[r.load_node];
  t["load"] = {{"node", tag}, {"index", r.load_node}, {"point", Vec(mesh.points[r.load_node])},
               {"direction", Vec(-Vec3::UnitZ())}, {"forces_N", o.forces}};
  t["noise"] = {{"model", "sigma(z) = k z^2 + floor along the ray, z camera depth"},
                {"k_per_m", o.noise_at_0_6m / 0.36},
                {"sigma_at_0_6m", o.noise_at_0_6m},
                {"floor_m", o.noise_floor},
                {"quantisation_m", o.quantisation},
                {"outlier_fraction", o.outlier_fraction},
                {"outliers", "depth shifted along the ray by +-U(1, 8) cm"},
                {"marker_sigma_m_per_axis", o.marker_sigma},
                {"markers_frame", "true world frame (not misregistered)"}};
  json M = json::array();
  const Eigen::Matrix4d X = r.X_cloud_world.matrix();
  for (int i = 0; i < 4; ++i) M.push_back({X(i, 0), X(i, 1), X(i, 2), X(i, 3)});
  const Eigen::AngleAxisd aa(r.X_cloud_world.linear());
  t["misregistration"] = {{"matrix", M},
                          {"applies_to", "clouds only: x_cloud = R x_world + t (about the world origin)"},
                          {"rotation_axis", Vec(aa.axis())},
                          {"rotation_deg", aa.angle() * 180 / M_PI},
                          {"translation_m", Vec(r.X_cloud_world.translation())}};
  t["camera"] = {{"distance_m", o.camera_distance},
                 {"elevation_deg", o.elevation_deg},
                 {"azimuth_deg", o.azimuth_deg},
                 {"stride", o.stride},
                 {"table_margin_m", o.table_margin}};
  json frames = json::array();
  for (const SynthFrameTruth& f : r.frames)
    frames.push_back({{"name", f.name},
                      {"force_N", f.force},
                      {"newton_status", f.newton_status},
                      {"inverted_elements", f.inverted_elements},
                      {"newton_iterations", f.newton_iterations},
                      {"contact_force_N", Vec(f.contact_force)},
                      {"support_reaction_N", Vec(f.support_reaction)},
                      {"load_point_displacement_m", Vec(f.load_displacement)},
                      {"max_displacement_m", f.max_displacement},
                      {"cloud", {{"points", f.points},
                                 {"object_points", f.object_points},
                                 {"table_points", f.table_points},
                                 {"outliers", f.outliers}}}});
  t["frames"] = frames;
  const fs::path truth_file = dir.string() + ".truth.json";
  core::WriteFileAtomically(truth_file.string(), t.dump(1) + "\n");
  return truth_file;
}

void ReadSynthConfig(const fs::path& path, SynthOptions* o) {
  const std::string file = path.string();
  std::ifstream in(path, std::ios::binary);
  PLIANT_CHECK_INPUT(in.good(), (SourceLocation{file, 0}), "cannot read the synth configuration");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    const auto* pe = dynamic_cast<const json::parse_error*>(&e);
    throw InputError({file, pe ? internal::JsonLines::LineOfByte(text, pe->byte ? pe->byte - 1 : 0) : 0},
                     StrCat("not valid JSON: ", e.what()));
  }
  PLIANT_CHECK_INPUT(j.is_object(), (SourceLocation{file, 1}), "expected a JSON object of options");
  const internal::JsonLines lines(text);
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& key = it.key();
    const json& v = it.value();
    const SourceLocation where{file, lines.Line("/" + key)};
    auto number = [&]() {
      PLIANT_CHECK_INPUT(v.is_number(), where, key, ": expected a number");
      return v.get<double>();
    };
    auto integer = [&]() {
      PLIANT_CHECK_INPUT(v.is_number_integer(), where, key, ": expected an integer");
      return v.get<long long>();
    };
    if (key == "mesh_file") {
      PLIANT_CHECK_INPUT(v.is_string(), where, key, ": expected a string");
      fs::path p = v.get<std::string>();
      if (p.is_relative()) p = path.parent_path() / p;
      o->mesh_file = p;
    } else if (key == "method") {
      PLIANT_CHECK_INPUT(v.is_string(), where, key, ": expected a string");
      try {
        o->method = fem::ParseFemMethod(v.get<std::string>());
      } catch (const InputError& e) {
        throw InputError(where, StrCat(key, ": ", e.message()));
      }
    } else if (key == "material") {
      PLIANT_CHECK_INPUT(v.is_string(), where, key, ": expected a string");
      try {
        o->material = fem::ParseMaterialLaw(v.get<std::string>());
      } catch (const InputError& e) {
        throw InputError(where, StrCat(key, ": ", e.message()));
      }
    } else if (key == "gravity") {
      PLIANT_CHECK_INPUT(v.is_boolean(), where, key, ": expected true or false");
      o->gravity = v.get<bool>();
    } else if (key == "forces") {
      PLIANT_CHECK_INPUT(v.is_array(), where, key, ": expected an array of numbers (N)");
      o->forces.clear();
      for (const json& f : v) {
        PLIANT_CHECK_INPUT(f.is_number(), where, key, ": expected an array of numbers (N)");
        o->forces.push_back(f.get<double>());
      }
    } else if (key == "load_target") {
      PLIANT_CHECK_INPUT(v.is_array() && v.size() == 2 && v[0].is_number() && v[1].is_number(),
                         where, key, ": expected [x, y] (m)");
      o->load_target = Vec3(v[0].get<double>(), v[1].get<double>(), 0);
    } else if (key == "seed") {
      const long long s = integer();
      PLIANT_CHECK_INPUT(s >= 0 && s <= 0xffffffffLL, where, key, ": must be in [0, 2^32)");
      o->seed = static_cast<unsigned>(s);
    } else if (key == "stride") {
      o->stride = static_cast<int>(integer());
    } else if (key == "markers") {
      o->markers = static_cast<int>(integer());
    } else if (key == "element_order") {
      o->element_order = static_cast<int>(integer());
    } else {
      static const std::pair<const char*, double SynthOptions::*> kNumbers[] = {
          {"radius", &SynthOptions::radius},
          {"height", &SynthOptions::height},
          {"element_size", &SynthOptions::element_size},
          {"young_modulus", &SynthOptions::young_modulus},
          {"poisson_ratio", &SynthOptions::poisson_ratio},
          {"density", &SynthOptions::density},
          {"penalty_stiffness", &SynthOptions::penalty_stiffness},
          {"camera_distance", &SynthOptions::camera_distance},
          {"elevation_deg", &SynthOptions::elevation_deg},
          {"azimuth_deg", &SynthOptions::azimuth_deg},
          {"noise_at_0_6m", &SynthOptions::noise_at_0_6m},
          {"noise_floor", &SynthOptions::noise_floor},
          {"quantisation", &SynthOptions::quantisation},
          {"outlier_fraction", &SynthOptions::outlier_fraction},
          {"table_margin", &SynthOptions::table_margin},
          {"misregistration_mm", &SynthOptions::misregistration_mm},
          {"misregistration_deg", &SynthOptions::misregistration_deg},
          {"marker_sigma", &SynthOptions::marker_sigma}};
      bool found = false;
      for (const auto& [name, member] : kNumbers)
        if (key == name) {
          o->*member = number();
          found = true;
        }
      PLIANT_CHECK_INPUT(found, where, key, ": unknown synth option");
    }
  }
  ValidateSynthOptions(*o, {file, 0});
}

}  // namespace pliant::calibration
