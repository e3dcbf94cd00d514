// The press simulation through the engine equals a direct fem::StaticNewtonSolver run on the
// same model, follows parameter changes made with Scene::SetField (keeping the symbolic
// analysis), and the disc load is the consistent lumping of a uniform traction.
#include "pliant/calibration/press_simulation.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "pliant/calibration/components.h"
#include "pliant/fem/mechanics_components.h"
#include "pliant/fem/mesh_io.h"
#include "pliant/fem/mesh_topology.h"
#include "pliant/fem/regular_grid.h"
#include "pliant/fem/soft_body.h"
#include "pliant/fem/static_newton.h"

namespace pliant::calibration {
namespace {

const bool kPluginPath = setenv("PLIANT_PLUGIN_PATH", PLIANT_BINARY_DIR "/lib", 1) == 0;

constexpr double kInvertingLoad = 3.0;  // N on one node of a 2000 Pa box

// A 6 x 4 x 5 cm box of tetrahedra standing on z = 0, loaded at a top node.
Recording MakeBoxRecording(const std::filesystem::path& dir, double force) {
  std::filesystem::create_directories(dir);
  Recording r;
  r.dir = dir;
  r.mesh = fem::MakeRegularGridTetMesh({7, 5, 6}, {-0.03, -0.02, 0}, {0.03, 0.02, 0.05});
  r.mesh_file = dir / "object.msh";
  fem::WriteGmshMesh(r.mesh, r.mesh_file);
  r.support = Support{};
  r.gravity = {0, 0, -9.81};
  Frame rest;
  rest.name = "rest";
  Frame press;
  press.name = "press";
  PointLoad l;
  // top node nearest (0.01, 0, 0.05)
  double best = 1e9;
  for (int i = 0; i < static_cast<int>(r.mesh.points.size()); ++i) {
    const double d = (r.mesh.points[i] - Eigen::Vector3d(0.01, 0, 0.05)).norm();
    if (d < best) best = d, l.node = i;
  }
  l.node_tag = l.node + 1;
  l.point = r.mesh.points[l.node];
  l.force = {0, 0, -force};
  press.loads = {l};
  r.frames = {rest, press};
  return r;
}

std::vector<Eigen::Vector3d> DirectSolve(const Recording& r, const SupportAnchors& a, double e,
                                         double nu, const std::vector<fem::PointForce>& loads,
                                         double stiffness, bool gauge = true) {
  fem::TetFemParameters p;
  p.young_modulus = e;
  p.poisson_ratio = nu;
  p.method = fem::FemMethod::kSvd;
  fem::SoftBody body(r.mesh, p, Eigen::VectorXd::Constant(r.mesh.points.size(), 1e-3));
  std::vector<int> dofs;
  for (int k = 0; k < 3; ++k) {
    if (a.anchor_axes[k] != 0) dofs.push_back(3 * a.anchor + k);
    if (a.spin_axes[k] != 0) dofs.push_back(3 * a.spin + k);
  }
  body.AddFixedDofs(dofs);
  body.SetPointForces(loads);
  body.SetPlane(fem::PenaltyPlane{Eigen::Vector3d::UnitZ(), 0.0, stiffness});
  fem::StaticNewtonOptions o;
  o.force_tolerance = 1e-11;
  o.displacement_tolerance = 1e-11;
  fem::StaticNewtonSolver solver(body, o);
  fem::SoftBodyState s = body.RestState();
  const fem::NewtonReport rep = solver.Solve(s);
  EXPECT_EQ(rep.status, fem::NewtonStatus::kConverged);
  std::vector<Eigen::Vector3d> x(r.mesh.points.size());
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = s.x.segment<3>(3 * i);
  // In the gauge PressSimulation reports.
  if (gauge)
    RemoveInPlaneRigidMotion(r.mesh.points, NodesOnSupport(r.mesh, *r.support, 1e-9),
                           Eigen::Vector3d::UnitZ(), &x);
  return x;
}

double MaxDifference(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
  double worst = 0;
  for (std::size_t i = 0; i < a.size(); ++i) worst = std::max(worst, (a[i] - b[i]).norm());
  return worst;
}

class PressSimulationTest : public ::testing::Test {
 protected:
  std::filesystem::path dir_ =
      std::filesystem::path(PLIANT_BINARY_DIR) / "calibration_test_tmp" / "press_sim";
};

TEST_F(PressSimulationTest, EqualsADirectNewtonSolveAndFollowsSetField) {
  const Recording r = MakeBoxRecording(dir_, 0.2);
  PressSimulation sim(r, {1}, DefaultPressTemplate(), "press.xml", dir_.string(),
                      DefaultFitParameters());
  core::Scene& scene = sim.scene(0);
  scene.SetField("object/solver.forceTolerance", "1e-11");
  scene.SetField("object/solver.displacementTolerance", "1e-11");
  const double stiffness = 1e5;  // the template's table
  Eigen::VectorXd v(2);
  v << 5000, 0.3;
  sim.SetParameters(v);
  auto out = sim.Simulate();
  ASSERT_EQ(out.size(), 1u);
  EXPECT_TRUE(out[0].ok) << out[0].status;
  auto* spread = scene.Find<DiscLoad>("object/spread");
  ASSERT_NE(spread, nullptr);
  std::vector<fem::PointForce> loads;
  for (std::size_t k = 0; k < spread->indices.value().size(); ++k)
    loads.push_back({spread->indices.value()[k], spread->forces.value()[k]});
  EXPECT_GT(loads.size(), 1u);  // spread over the 1 cm disc
  const auto direct = DirectSolve(r, sim.anchors(), 5000, 0.3, loads, stiffness);
  const double sag = (direct[r.frames[1].loads[0].node] - r.mesh.points[r.frames[1].loads[0].node]).norm();
  EXPECT_GT(sag, 1e-3);  // it did deform (mm)
  EXPECT_LT(MaxDifference(out[0].positions, direct), 1e-9 * 0.05 + 1e-6 * sag);

  // A new modulus and Poisson ratio through the scene's fields: same as a direct solve.
  v << 12000, 0.45;
  sim.SetParameters(v);
  out = sim.Simulate();
  EXPECT_TRUE(out[0].ok);
  EXPECT_LT(MaxDifference(out[0].positions, DirectSolve(r, sim.anchors(), 12000, 0.45, loads,
                                                         stiffness)),
            1e-6 * sag);
  auto* solver = scene.Find<CalibrationSolver>("object/solver");
  // The first Step saw the new displacementTolerance (a rebuild) with 5000, 0.3; the second
  // change is of the material alone, applied in place (and equal to the direct solve above).
  EXPECT_EQ(solver->rebuilds.value(), 1);
  EXPECT_EQ(solver->materialUpdates.value(), 1);
  EXPECT_EQ(solver->analyses.value(), 1);   // the symbolic analysis was kept
  // Warm start: solving again without a change needs (almost) no Newton iteration.
  out = sim.Simulate();
  EXPECT_LE(out[0].newton_iterations, 1);
}

// A point load far beyond the law's range: the St Venant-Kirchhoff body finds an equilibrium on
// its inverted branch (measured: 108 elements inverted), which the solver refuses as no state of
// the object; the corotated polar body under the same load reaches an equilibrium that stands.
TEST_F(PressSimulationTest, AStVenantKirchhoffEquilibriumWithInvertedElementsIsRefused) {
  const Recording r = MakeBoxRecording(dir_, kInvertingLoad);
  for (const char* law : {"stvenant_kirchhoff", "corotated"}) {
    PressSimulation sim(r, {1}, DefaultPressTemplate(), "press.xml", dir_.string(),
                        DefaultFitParameters(),
                        {{"object/spread.radius", "0"}, {"object/fem.material", law},
                         {"object/solver.maxIterations", "200"}});
    Eigen::VectorXd v(2);
    v << 2000, 0.3;
    sim.SetParameters(v);
    const auto out = sim.Simulate();
    const auto* fem = sim.scene(0).Find<fem::TetrahedronFEMForceField>("object/fem");
    std::printf("%s: status %s, %d inverted, %d Newton iterations\n", law, out[0].status.c_str(),
                fem->invertedElements.value(), out[0].newton_iterations);
    if (std::string(law) == "stvenant_kirchhoff") {
      EXPECT_EQ(out[0].status, "inverted_elements");
      EXPECT_FALSE(out[0].ok);
      EXPECT_GT(fem->invertedElements.value(), 0);
    } else {
      EXPECT_TRUE(out[0].ok) << out[0].status;
    }
  }
}

// On a frictionless table the equilibrium is unique up to an in-plane rigid motion, which the
// anchors fix where they are; in the base's gauge the shape does not depend on them.
TEST_F(PressSimulationTest, ReportedShapeDoesNotDependOnTheAnchors) {
  const Recording r = MakeBoxRecording(dir_, 0.2);
  PressSimulation sim(r, {1}, DefaultPressTemplate(), "press.xml", dir_.string(),
                      DefaultFitParameters());
  sim.scene(0).SetField("object/solver.forceTolerance", "1e-11");
  sim.scene(0).SetField("object/solver.displacementTolerance", "1e-11");
  Eigen::VectorXd v(2);
  v << 5000, 0.3;
  sim.SetParameters(v);
  const auto out = sim.Simulate();
  ASSERT_TRUE(out[0].ok) << out[0].status;
  auto* spread = sim.scene(0).Find<DiscLoad>("object/spread");
  std::vector<fem::PointForce> loads;
  for (std::size_t k = 0; k < spread->indices.value().size(); ++k)
    loads.push_back({spread->indices.value()[k], spread->forces.value()[k]});
  // Other anchors: a base corner holds x and y, the opposite corner along y holds x.
  SupportAnchors corner;
  const std::vector<int> base = NodesOnSupport(r.mesh, *r.support, 1e-9);
  corner.anchor = base.front();
  corner.spin = base.back();
  corner.anchor_axes = {1, 1, 0};
  corner.spin_axes = {1, 0, 0};
  ASSERT_GT(std::abs(r.mesh.points[corner.spin].y() - r.mesh.points[corner.anchor].y()), 0.03);
  const int node = r.frames[1].loads[0].node;
  const double sag = (out[0].positions[node] - r.mesh.points[node]).norm();
  const auto direct = DirectSolve(r, corner, 5000, 0.3, loads, 1e5);
  const auto raw_corner = DirectSolve(r, corner, 5000, 0.3, loads, 1e5, false);
  const auto raw_centre = DirectSolve(r, sim.anchors(), 5000, 0.3, loads, 1e5, false);
  // The gauge is defined on displacements (a small-rotation one): what is left is of second
  // order, the anchorings' relative rotation times the displacement.
  const double ungauged = MaxDifference(raw_corner, raw_centre);
  EXPECT_GT(ungauged, 1e-5);
  EXPECT_LT(MaxDifference(out[0].positions, direct), 0.05 * ungauged);
  // The base of the reported shape has no mean in-plane displacement nor mean rotation.
  Eigen::Vector3d c = Eigen::Vector3d::Zero(), mean = Eigen::Vector3d::Zero();
  for (int i : base) c += r.mesh.points[i] / base.size();
  double spin = 0, inertia = 0;
  for (int i : base) {
    const Eigen::Vector3d u = out[0].positions[i] - r.mesh.points[i];
    const Eigen::Vector3d arm = Eigen::Vector3d::UnitZ().cross(r.mesh.points[i] - c);
    mean += u / base.size();
    spin += arm.dot(u);
    inertia += arm.squaredNorm();
  }
  EXPECT_LT(mean.head<2>().norm(), 1e-12);
  EXPECT_LT(std::abs(spin / inertia), 1e-5);  // rad: second order (1e-3 of the anchorings' 3e-3)
  // Any in-plane rigid motion of a shape is removed exactly (the exact rotation, not its
  // linearisation).
  std::vector<Eigen::Vector3d> raw = direct;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(1e-3, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  for (auto& x : raw) x = R * x + Eigen::Vector3d(2e-4, -1e-4, 0);
  RemoveInPlaneRigidMotion(r.mesh.points, base, Eigen::Vector3d::UnitZ(), &raw);
  EXPECT_LT(MaxDifference(raw, direct), 2e-3 * sag);  // second order: 1e-3 rad x sag
}

TEST_F(PressSimulationTest, AnyNumericFieldCanBeFitted) {
  const Recording r = MakeBoxRecording(dir_, 0.2);
  // The load radius is a scene field as well: a point load (radius 0) sags deeper.
  std::vector<FitParameter> fit = {ParseFitParameter("object/spread.radius:0:0.02:lin", {})};
  PressSimulation sim(r, {1}, DefaultPressTemplate(), "press.xml", dir_.string(), fit);
  const int node = r.frames[1].loads[0].node;
  Eigen::VectorXd v(1);
  v << 0.0;
  sim.SetParameters(v);
  const double point = r.mesh.points[node].z() - sim.Simulate()[0].positions[node].z();
  v << 0.015;
  sim.SetParameters(v);
  const double disc = r.mesh.points[node].z() - sim.Simulate()[0].positions[node].z();
  EXPECT_GT(point, 1.2 * disc);
}

TEST_F(PressSimulationTest, BadFitFieldsAreRefused) {
  const Recording r = MakeBoxRecording(dir_, 0.2);
  auto expect_error = [&](const std::string& spec, const std::string& text) {
    try {
      PressSimulation sim(r, {1}, DefaultPressTemplate(), "press.xml", dir_.string(),
                          {ParseFitParameter(spec, {"--fit"})});
      ADD_FAILURE() << spec << " was accepted";
    } catch (const core::InputError& e) {
      EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
      EXPECT_EQ(std::string(e.what()).rfind("--fit: error: ", 0), 0u) << e.what();
    }
  };
  expect_error("object/fem.youngModulu:1:2", "not a field of the scene press.xml");
  expect_error("object/nothing.youngModulus", "not a field of the scene");
  expect_error("object/fem.method:0:1", "is a enum");
  expect_error("object/fem.poissonRatio:0:0.5", "leave the field's range (> -1, < 0.5)");
  expect_error("object/fem.youngModulus:-1:100:lin", "leave the field's range (> 0)");
  expect_error("object/solver.status:0:1", "is a string field");
  expect_error("object/fem.youngModulus:2:1", "must be below the upper bound");
  expect_error("object/fem.youngModulus:0:1:log", "a log scale needs a lower bound > 0");
  expect_error("object/fem.youngModulus:1:x", "upper bound 'x' is not a finite number");
  expect_error("object/fem.youngModulus:1:2:cubic", "scale 'cubic' must be log or lin");
  expect_error("object/mass.massDensity", "no default bounds for field 'massDensity'");
  expect_error("youngModulus", "expected path.field");
}

// Top face of a flat grid: the disc's forces sum to F, their centroid is the centre, only the
// top face is loaded, and the nodal loads are the consistent ones of a uniform traction:
// Sum_i f_i |x_i - c|^2 reproduces the disc's polar moment F r^2 / 2 to the interpolation
// error, on a fine grid (5 mm) and on a coarse one (16.7 mm) whose disc holds no node but c.
void CheckDisc(int cells, double expected_min_nodes) {
  const fem::TetMesh mesh =
      fem::MakeRegularGridTetMesh({cells + 1, cells + 1, 3}, {-0.05, -0.05, 0}, {0.05, 0.05, 0.01});
  const auto boundary = fem::ExtractBoundary(mesh).triangles;
  auto scene = core::Scene::LoadString(R"(<Node name="root">
      <RequiredPlugin name="calibration"/>
      <DiscLoad name="d" radius="0.01"/></Node>)");
  auto* d = scene->Find<DiscLoad>("d");
  d->position.set(mesh.points);
  d->triangles.set(boundary);
  int centre = -1;
  for (int i = 0; i < static_cast<int>(mesh.points.size()); ++i)
    if ((mesh.points[i] - Eigen::Vector3d(0, 0, 0.01)).norm() < 1e-9) centre = i;
  ASSERT_GE(centre, 0);
  d->nodes.set({centre});
  const double force = 2.0, r = 0.01;
  d->loads.set({Eigen::Vector3d(0, 0, -force)});
  scene->Init();
  Eigen::Vector3d total = Eigen::Vector3d::Zero(), moment = Eigen::Vector3d::Zero();
  double polar = 0;
  const double h = 0.1 / cells;
  for (std::size_t k = 0; k < d->indices.value().size(); ++k) {
    const Eigen::Vector3d& p = mesh.points[d->indices.value()[k]];
    EXPECT_LE((p - mesh.points[centre]).norm(), r + 1.5 * h);  // a triangle the disc cuts
    EXPECT_NEAR(p.z(), 0.01, 1e-12);  // only the top face (normals within 60 degrees)
    total += d->forces.value()[k];
    moment += (p - mesh.points[centre]).cross(d->forces.value()[k]);
    polar += (p - mesh.points[centre]).squaredNorm() * d->forces.value()[k].norm();
  }
  EXPECT_GE(d->indices.value().size(), expected_min_nodes);
  EXPECT_LT((total - Eigen::Vector3d(0, 0, -force)).norm(), 1e-12);
  // The centroid within 1 % of the radius (the sub-triangle quadrature).
  EXPECT_LT(moment.norm(), 0.01 * force * r);
  // Linear interpolation of |x - c|^2 on the grid's right triangles (legs h) overestimates it
  // by h^2 / 3 per unit area; the cut triangles add some more.
  EXPECT_GT(polar, 0.98 * force * r * r / 2);
  EXPECT_LT(polar, force * (r * r / 2) * (1 + 0.8 * h * h / (r * r)));
  // radius 0: the point load itself.
  scene->SetField("d.radius", "0");
  ASSERT_EQ(d->indices.value().size(), 1u);
  EXPECT_EQ(d->indices.value()[0], centre);
}

TEST(DiscLoad, IsTheConsistentLoadOfAUniformTractionOnAFineGrid) { CheckDisc(20, 9); }

TEST(DiscLoad, SpreadsOverTheCutTrianglesOfACoarseGrid) {
  // 16.7 mm cells: no node but the centre within the 1 cm disc, yet the load is spread.
  CheckDisc(6, 4);
}

TEST(PressTemplate, BuiltInTemplateIsTheDataFile) {
  std::ifstream in(std::string(PLIANT_SOURCE_DIR) + "/calibration/data/press.xml");
  std::stringstream s;
  s << in.rdbuf();
  EXPECT_EQ(s.str(), std::string(DefaultPressTemplate()).substr(1));
}

TEST(FitParameter, UnitMapsAreInverse) {
  const FitParameter e = ParseFitParameter("object/fem.youngModulus", {});
  EXPECT_EQ(e.scale, ParameterScale::kLog);
  EXPECT_NEAR(e.FromUnit(0.5), std::sqrt(100 * 1e7), 1e-6);
  EXPECT_NEAR(e.ToUnit(e.FromUnit(0.3)), 0.3, 1e-14);
  const FitParameter nu = ParseFitParameter("object/fem.poissonRatio", {});
  EXPECT_NEAR(nu.FromUnit(0.5), 0.245, 1e-15);
}

}  // namespace
}  // namespace pliant::calibration
