// Synthetic recordings: the physics against an analytic solution (a column under its own weight
// on a frictionless table), equilibrium and linear scaling, the rendered clouds against the
// simulated surface (exact without noise, within the noise with it), the write/load round trip,
// the misregistration recovered by AlignRigid, and the configuration's error messages.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <fstream>

#include <nlohmann/json.hpp>

#include "pliant/calibration/clouds.h"
#include "pliant/calibration/recording.h"
#include "pliant/calibration/residuals.h"
#include "pliant/calibration/synth.h"
#include "pliant/core/error.h"
#include "pliant/fem/mesh_topology.h"

namespace pliant::calibration {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

fs::path TempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() /
                       ("pliant_synth_test_" + std::to_string(::getpid())) / name;
  fs::remove_all(dir);
  fs::create_directories(dir.parent_path());
  return dir;
}

// Exact distance from p to triangle (a, b, c): the library's closest point, itself checked
// against brute force in residuals_test.
double PointTriangleDistance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  return (p - ClosestPointOnTriangle(p, a, b, c)).norm();
}

double DistanceToSurface(const Vec3& p, const Eigen::VectorXd& x,
                         const std::vector<fem::Triangle>& triangles) {
  double best = std::numeric_limits<double>::infinity();
  for (const fem::Triangle& t : triangles)
    best = std::min(best, PointTriangleDistance(p, x.segment<3>(3 * t[0]), x.segment<3>(3 * t[1]),
                                                x.segment<3>(3 * t[2])));
  return best;
}

// The mean vertical displacement of the top face's vertices in frame 0 (m, negative down),
// and how many there are.
double MeanTopDisplacement(const SynthResult& r, double height, int* count) {
  const fem::TetMesh& mesh = r.recording.mesh;
  double sum = 0;
  *count = 0;
  for (std::size_t i = 0; i < mesh.points.size(); ++i)
    if (std::abs(mesh.points[i].z() - height) < 1e-9) {
      sum += r.positions[0](3 * i + 2) - mesh.points[i].z();
      ++*count;
    }
  return *count > 0 ? sum / *count : 0.0;
}

// A column under its own weight only (`small` method, a stiff table).
SynthOptions Column(double element_size, double nu) {
  SynthOptions o;
  o.element_size = element_size;
  o.young_modulus = 50000;
  o.poisson_ratio = nu;
  o.method = fem::FemMethod::kSmall;
  o.gravity = true;
  o.density = 1000;
  o.penalty_stiffness = 1e7;  // penetration ~ 3 N / (1e7 N/m x ~150 nodes): nanometres
  o.forces = {0.0};
  o.outlier_fraction = 0;
  return o;
}

SynthOptions Small() {
  SynthOptions o;
  o.element_size = 0.01;
  o.forces = {0.0, 0.2, 0.4};
  o.seed = 3;
  return o;
}

TEST(Synth, ColumnUnderItsOwnWeightMatchesTheAnalyticSag) {
  // A free-standing column on a frictionless table, its weight only: sigma_zz = rho g (h - z),
  // the other stresses vanish, so the top sinks by rho g h^2 / (2 E) exactly (linear elasticity).
  const SynthOptions o = Column(0.006, 0.35);
  const SynthResult r = MakeSyntheticRecording(o);
  const double expected = o.density * 9.81 * o.height * o.height / (2 * o.young_modulus);
  int n = 0;
  const double sag = -MeanTopDisplacement(r, o.height, &n);
  ASSERT_GT(n, 10);
  EXPECT_NEAR(sag, expected, 0.02 * expected);
  const fem::TetMesh& mesh = r.recording.mesh;
  EXPECT_EQ(r.frames[0].newton_status, "converged");
  // The table carries the weight; the 3-2-1 supports carry nothing.
  double volume = 0;
  for (double v : fem::TetVolumes(mesh)) volume += v;
  EXPECT_NEAR(r.frames[0].contact_force.z(), o.density * volume * 9.81, 1e-6);
  EXPECT_LT(r.frames[0].support_reaction.norm(), 1e-6);
}

// element_order 2: the truth on quadratic tetrahedra, the recording's mesh still linear. The
// column under its weight sags as the analytic solution says (HRZ masses, 10-node elements);
// under the press load the quadratic truth sags more than the linear elements on the same mesh
// would (they lock): data a linear fit cannot reproduce.
TEST(Synth, QuadraticTruthOnTheLinearMeshHandedOver) {
  SynthOptions o = Column(0.012, 0.42);
  o.element_order = 2;
  const SynthResult r = MakeSyntheticRecording(o);
  const fem::TetMesh& mesh = r.recording.mesh;
  EXPECT_TRUE(mesh.edge_nodes.empty()) << "the recording hands over the linear mesh";
  ASSERT_GT(r.positions[0].size(), 3 * static_cast<Eigen::Index>(mesh.points.size()));
  const double expected = o.density * 9.81 * o.height * o.height / (2 * o.young_modulus);
  int n = 0;
  const double sag = -MeanTopDisplacement(r, o.height, &n);
  ASSERT_GT(n, 5);
  EXPECT_NEAR(sag, expected, 0.02 * expected);
  // The press: the load point sinks further on quadratic elements than on linear ones.
  o.gravity = false;
  o.forces = {0.0, 0.2};
  o.method = fem::FemMethod::kPolar;
  const SynthResult quadratic = MakeSyntheticRecording(o);
  o.element_order = 1;
  const SynthResult linear = MakeSyntheticRecording(o);
  const int node = quadratic.load_node;
  ASSERT_EQ(node, linear.load_node);
  const double dq = mesh.points[node].z() - quadratic.positions[1](3 * node + 2);
  const double dl = mesh.points[node].z() - linear.positions[1](3 * node + 2);
  EXPECT_GT(dq, 1.2 * dl) << "quadratic " << dq << " m, linear " << dl << " m";
  o.element_order = 3;
  EXPECT_THROW(MakeSyntheticRecording(o), core::InputError);
}

TEST(Synth, EquilibriumAndLinearScaling) {
  SynthOptions o = Small();
  o.forces = {0.0, 0.02, 0.04};
  o.young_modulus = 20000;
  const SynthResult a = MakeSyntheticRecording(o);
  o.young_modulus = 40000;
  const SynthResult b = MakeSyntheticRecording(o);
  for (std::size_t f = 0; f < a.frames.size(); ++f) {
    EXPECT_EQ(a.frames[f].newton_status, "converged");
    // The table balances the load; the in-plane supports carry nothing.
    EXPECT_NEAR(a.frames[f].contact_force.z(), a.frames[f].force, 1e-6 * (1 + a.frames[f].force));
    EXPECT_LT(a.frames[f].support_reaction.norm(), 1e-6);
  }
  // No load, no weight: the rest frame is the rest shape.
  EXPECT_LT(a.frames[0].max_displacement, 1e-9);
  const double u1 = a.frames[1].load_displacement.z(), u2 = a.frames[2].load_displacement.z();
  EXPECT_LT(u1, 0);
  // Small strains: displacement proportional to F and to 1/E.
  EXPECT_NEAR(u2 / u1, 2.0, 0.02);
  EXPECT_NEAR(u1 / b.frames[1].load_displacement.z(), 2.0, 0.02);
}

// The St Venant-Kirchhoff truth: the same small-strain response as the corotated one, and a
// press that sinks further at the strains of a firm press (the law softens in compression).
TEST(Synth, StVenantKirchhoffTruthSoftensUnderAFirmPress) {
  SynthOptions o = Small();
  o.young_modulus = 4000;
  o.forces = {0.0, 0.001, 0.3};
  const SynthResult corotated = MakeSyntheticRecording(o);
  o.material = fem::MaterialLaw::kStVenantKirchhoff;
  const SynthResult svk = MakeSyntheticRecording(o);
  for (std::size_t f = 1; f < svk.frames.size(); ++f)
    ASSERT_EQ(svk.frames[f].newton_status, "converged") << f;
  const double light = svk.frames[1].load_displacement.z() /
                       corotated.frames[1].load_displacement.z();
  const double firm = svk.frames[2].load_displacement.z() /
                      corotated.frames[2].load_displacement.z();
  EXPECT_NEAR(light, 1.0, 2e-3);
  std::printf("sag ratio St Venant-Kirchhoff / corotated: %.4f at 1 mN, %.4f at 0.3 N\n", light, firm);
  EXPECT_GT(firm, 1.1) << "measured 1.31";
  EXPECT_EQ(svk.frames[2].inverted_elements, 0);
  // A point load that turns an element inside out: no truth.
  o.forces = {0.0, 3.0};
  try {
    MakeSyntheticRecording(o);
    ADD_FAILURE() << "an inverted St Venant-Kirchhoff truth was made";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("frame 'press-1' (3 N): the St Venant-Kirchhoff truth has"),
              std::string::npos)
        << e.what();
  }
}

TEST(Synth, NoiseFreeCloudsLieExactlyOnTheSimulatedSurface) {
  SynthOptions o = Small();
  o.noise_at_0_6m = 0;
  o.quantisation = 0;
  o.outlier_fraction = 0;
  o.stride = 3;
  const SynthResult r = MakeSyntheticRecording(o);
  const fem::BoundarySurface boundary = fem::ExtractBoundary(r.recording.mesh);
  const Eigen::Isometry3d X_world_cloud = r.X_cloud_world.inverse();
  for (std::size_t f = 0; f < r.recording.frames.size(); ++f) {
    SCOPED_TRACE(f);
    const Cloud& cloud = r.recording.frames[f].cloud;
    ASSERT_GT(r.frames[f].object_points, 500);
    ASSERT_GT(r.frames[f].table_points, 500);
    double worst = 0;
    int object = 0, table = 0;
    for (std::size_t i = 0; i < cloud.size(); i += 7) {
      const Vec3 p = X_world_cloud * cloud[i];
      if (std::abs(p.z()) < 1e-5) {
        ++table;
        continue;
      }
      ++object;
      worst = std::max(worst, DistanceToSurface(p, r.positions[f], boundary.triangles));
    }
    EXPECT_GT(object, 50);
    EXPECT_GT(table, 50);
    EXPECT_LT(worst, 1e-5);  // float32 depth at 0.6 m, plus the plane's raster
  }
}

TEST(Synth, NoisyCloudsLieOnTheSurfaceWithinTheNoise) {
  SynthOptions o = Small();
  o.noise_at_0_6m = 0.001;
  const SynthResult r = MakeSyntheticRecording(o);
  const Eigen::Isometry3d X_world_cloud = r.X_cloud_world.inverse();
  const std::size_t f = 2;
  Cloud object;
  for (const Vec3& q : r.recording.frames[f].cloud) {
    const Vec3 p = X_world_cloud * q;
    if (p.z() > 0.005) object.push_back(p);
  }
  fem::TetMesh deformed = r.recording.mesh;
  for (std::size_t i = 0; i < deformed.points.size(); ++i) deformed.points[i] = r.positions[f].segment<3>(3 * i);
  const double sigma = EstimateNoise(object, SampleSurface(deformed, 0.0007));
  // Depth noise along the ray (1 mm at 0.6 m, ~0.9 mm at the object) seen along the normal,
  // plus 1 mm quantisation (0.29 mm): between 0.3 and 1.2 times the ray sigma.
  EXPECT_GT(sigma, 0.3 * o.noise_at_0_6m);
  EXPECT_LT(sigma, 1.2 * o.noise_at_0_6m);
  std::printf("noise 1 mm at 0.6 m along the ray -> %.3f mm along the normal\n", 1e3 * sigma);
  // Outliers are in the cloud, about the requested fraction.
  const double fraction = static_cast<double>(r.frames[f].outliers) / r.frames[f].points;
  EXPECT_NEAR(fraction, o.outlier_fraction, 0.5 * o.outlier_fraction);
}

TEST(Synth, WritesARecordingThatLoadsBackAndATruthBesideIt) {
  const SynthResult r = MakeSyntheticRecording(Small());
  const fs::path dir = TempDir("small");
  const fs::path truth_file = WriteSyntheticRecording(r, dir);
  EXPECT_EQ(truth_file, fs::path(dir.string() + ".truth.json"));
  EXPECT_FALSE(fs::exists(dir / "truth.json"));
  const Recording rec = LoadRecording(dir);
  ASSERT_EQ(rec.frames.size(), 3u);
  EXPECT_EQ(rec.RestFrame(), 0);
  EXPECT_EQ(rec.frames[0].name, "rest");
  EXPECT_EQ(rec.frames[2].name, "press-2");
  ASSERT_EQ(rec.frames[2].loads.size(), 1u);
  EXPECT_EQ(rec.frames[2].loads[0].node, r.load_node);
  EXPECT_EQ(rec.frames[2].loads[0].force, Vec3(0, 0, -0.4));
  EXPECT_EQ(rec.frames[1].cloud, r.recording.frames[1].cloud);
  EXPECT_EQ(rec.frames[1].markers.size(), 3u);
  EXPECT_EQ(rec.mesh.points, r.recording.mesh.points);
  std::ifstream in(truth_file);
  const json t = json::parse(in);
  EXPECT_EQ(t["material"]["E"].get<double>(), 7489);
  EXPECT_EQ(t["seed"].get<unsigned>(), 3u);
  EXPECT_EQ(t["frames"].size(), 3u);
  Eigen::Matrix4d M;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) M(i, j) = t["misregistration"]["matrix"][i][j].get<double>();
  EXPECT_LT((M - r.X_cloud_world.matrix()).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_NEAR(t["misregistration"]["rotation_deg"].get<double>(), 2.0, 1e-9);
  EXPECT_NEAR(r.X_cloud_world.translation().norm(), 0.003, 1e-12);
  // Deterministic: the same options give the same clouds.
  EXPECT_EQ(MakeSyntheticRecording(Small()).recording.frames[1].cloud, r.recording.frames[1].cloud);
}

TEST(Synth, MisregistrationInTheTruthIsWhatAlignRigidRecovers) {
  for (unsigned seed : {5u, 6u}) {
    SCOPED_TRACE(seed);
    SynthOptions o = Small();
    o.seed = seed;
    o.forces = {0.0};
    const SynthResult r = MakeSyntheticRecording(o);
    const Recording& rec = r.recording;
    Eigen::AlignedBox3d box;
    for (const Vec3& p : rec.mesh.points) box.extend(p);
    const FilteredCloud f = FilterCloud(rec.frames[0].cloud, box, rec.support);
    const IcpResult icp =
        AlignRigid(f.points, SampleSurface(rec.mesh, 0.001, rec.camera->X_WC.translation()));
    EXPECT_TRUE(icp.converged) << "rms " << icp.rms << " inliers " << icp.inlier_fraction
                               << " iterations " << icp.iterations << " points " << f.points.size();
    Eigen::Isometry3d E = icp.transform * r.X_cloud_world;
    // Modulo the cylinder's symmetry (rotation about its axis, invisible in a rest scan).
    const Eigen::AngleAxisd aa(E.linear());
    E = Eigen::AngleAxisd(-(aa.angle() * aa.axis()).z(), Vec3::UnitZ()) * E;
    double worst = 0;
    for (const Vec3& p : rec.mesh.points) worst = std::max(worst, (E * p - p).norm());
    EXPECT_LT(worst, 0.0003) << "misregistration 3 mm / 2 deg";
  }
}

TEST(SynthConfig, ReadsOptionsAndRefusesBadOnes) {
  const fs::path dir = TempDir("config");
  fs::create_directories(dir);
  const fs::path file = dir / "synth.json";
  auto write = [&](const std::string& text) {
    std::ofstream out(file);
    out << text;
  };
  write("{\n \"young_modulus\": 5000,\n \"forces\": [0, 0.1],\n \"method\": \"small\",\n \"seed\": 9,\n"
        " \"material\": \"stvenant_kirchhoff\"\n}\n");
  SynthOptions o;
  ReadSynthConfig(file, &o);
  EXPECT_EQ(o.young_modulus, 5000);
  EXPECT_EQ(o.forces, (std::vector<double>{0, 0.1}));
  EXPECT_EQ(o.method, fem::FemMethod::kSmall);
  EXPECT_EQ(o.seed, 9u);
  EXPECT_EQ(o.material, fem::MaterialLaw::kStVenantKirchhoff);
  auto error = [&](const std::string& text) {
    write(text);
    SynthOptions x;
    try {
      ReadSynthConfig(file, &x);
    } catch (const core::InputError& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_EQ(error("{\n \"youngModulus\": 5000\n}"),
            file.string() + ":2: error: youngModulus: unknown synth option");
  EXPECT_EQ(error("{\n \"seed\": 1,\n \"poisson_ratio\": \"0.3\"\n}"),
            file.string() + ":3: error: poisson_ratio: expected a number");
  EXPECT_EQ(error("{\n \"poisson_ratio\": 0.5\n}"),
            file.string() + ": error: poisson_ratio = 0.5 must be in (-1, 0.5)");
  EXPECT_EQ(error("{\n \"forces\": [0, -1]\n}"),
            file.string() + ": error: forces[] = -1 must be >= 0 (N, pressing down)");
  EXPECT_EQ(error("{\n \"method\": \"fast\"\n}").rfind(file.string() + ":2: error: method: ", 0), 0u);
  EXPECT_EQ(error("{\n \"seed\": 1,\n \"material\": \"rubber\"\n}"),
            file.string() +
                ":3: error: material: material = 'rubber' is not one of corotated, "
                "stvenant_kirchhoff");
  EXPECT_NE(error("{\n \"seed\": 1,,\n}").find(file.string() + ":2: error: not valid JSON"),
            std::string::npos);
}

}  // namespace
}  // namespace pliant::calibration
