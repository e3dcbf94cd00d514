// CalculiX controls (calibration/tools/ccx_control.h): one small control, made by Gmsh and
// CalculiX, checked for its physics and its recording. Runs ccx (~10 s): PLIANT_SLOW_TESTS=1,
// and skipped without ccx or gmsh.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <limits>

#include <nlohmann/json.hpp>

#include "ccx_control.h"
#include "pliant/calibration/residuals.h"
#include "pliant/fem/mesh_topology.h"

namespace pliant::calibration::ccx {
namespace {

namespace fs = std::filesystem;

// Exact distance from p to triangle (a, b, c): the library's closest point, itself checked
// against brute force in residuals_test.
double PointTriangleDistance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  return (p - ClosestPointOnTriangle(p, a, b, c)).norm();
}

TEST(CcxControls, SmallControlBalancesAndLoads) {
  if (std::getenv("PLIANT_SLOW_TESTS") == nullptr) GTEST_SKIP() << "set PLIANT_SLOW_TESTS=1";
  if (!ToolsAvailable()) GTEST_SKIP() << "ccx or gmsh not on the PATH";
  ControlSpec spec = DrawControlSpec(7);
  spec.shape = Shape::kUprightCylinder;
  spec.radius = 0.03;
  spec.height = 0.04;
  spec.coarse_edge = 0.014;
  spec.fine_edge = 0.007;
  spec.loaded_frames = 2;
  spec.load_target = Vec3(0.008, 0.004, spec.height);
  // Tilted: the in-plane supports react the horizontal part, which the balance must include.
  spec.load_direction = Vec3(0.3, -0.2, -1).normalized();
  const fs::path root = fs::path(PLIANT_BINARY_DIR) / "calibration_test_tmp" / "ccx_controls";
  fs::remove_all(root);
  const Control c = MakeControl(spec, root / "work");
  const fs::path truth_file = WriteControl(c, root / "ctrl-01");
  ASSERT_TRUE(fs::exists(truth_file));

  // Force balance: the supports' total reaction is minus the applied load, in every frame.
  ASSERT_EQ(c.frames.size(), 3u);
  for (const ControlFrame& f : c.frames) {
    if (f.force == 0) continue;
    EXPECT_GT(f.force, 0);
    EXPECT_LT((f.reaction + f.force * spec.load_direction).norm(), 1e-4 * f.force) << f.name;
    EXPECT_GT(f.max_displacement, 1e-5) << f.name;
    EXPECT_GT(f.strain_p99, 0) << f.name;
    EXPECT_LT(f.strain_p99, 0.1) << f.name;
  }
  EXPECT_GT(c.frames[2].max_displacement, 1.5 * c.frames[1].max_displacement);
  EXPECT_GT(c.footprint_area, 0.4 * M_PI * 1e-4);

  // The recording reads back unchanged, with the coarse mesh, not the fine one.
  const Recording rec = LoadRecording(root / "ctrl-01");
  ASSERT_EQ(rec.frames.size(), 3u);
  EXPECT_EQ(rec.mesh.points.size(), c.recording.mesh.points.size());
  EXPECT_NE(rec.mesh.points.size(), c.fine.points.size());
  EXPECT_LT(rec.mesh.tetrahedra.size(), c.fine.tetrahedra.size());
  EXPECT_GT(c.coarse_median_edge, 1.2 * c.fine_median_edge);
  EXPECT_GT(c.fine.tetrahedra.size(), 2 * rec.mesh.tetrahedra.size());
  for (size_t i = 0; i < rec.frames.size(); ++i) {
    const Frame& a = rec.frames[i];
    const Frame& b = c.recording.frames[i];
    EXPECT_EQ(a.name, b.name);
    ASSERT_EQ(a.cloud.size(), b.cloud.size());
    for (size_t p = 0; p < a.cloud.size(); p += 97) EXPECT_EQ(a.cloud[p], b.cloud[p]);
    ASSERT_EQ(a.loads.size(), b.loads.size());
    for (size_t l = 0; l < a.loads.size(); ++l) {
      EXPECT_EQ(a.loads[l].node, c.load_node);
      EXPECT_EQ(a.loads[l].force, b.loads[l].force);
      EXPECT_EQ(a.loads[l].point, c.recording.mesh.points[c.load_node]);
    }
    EXPECT_EQ(a.markers.size(), 3u);
  }

  // The truth file says what was simulated.
  std::ifstream in(truth_file);
  const nlohmann::json t = nlohmann::json::parse(in);
  EXPECT_EQ(t["format"], "pliant.truth/1");
  EXPECT_EQ(t["material"]["E"].get<double>(), spec.young_modulus);
  EXPECT_EQ(t["meshes"]["fine"]["type"], "C3D10");
  EXPECT_EQ(t["frames"].size(), 3u);
  EXPECT_GT(t["summary"]["ccx_seconds"].get<double>(), 0);

  // The rest cloud lies on the rest surface within the noise (misregistration undone; object
  // points only, outliers are the 0.5 % tail).
  const Frame& rest = rec.frames[0];
  const Eigen::Isometry3d X_world_cloud = c.X_cloud_world.inverse();
  const std::vector<fem::Triangle> surface = fem::ExtractBoundary(c.fine).triangles;
  std::vector<double> d;
  for (size_t p = 0; p < rest.cloud.size(); p += 7) {
    const Vec3 x = X_world_cloud * rest.cloud[p];
    if (x.z() < 0.003) continue;  // the table
    double best = std::numeric_limits<double>::infinity();
    for (const fem::Triangle& tr : surface)
      best = std::min(best, PointTriangleDistance(x, c.fine.points[tr[0]], c.fine.points[tr[1]],
                                                  c.fine.points[tr[2]]));
    d.push_back(best);
  }
  ASSERT_GT(d.size(), 100u);
  std::sort(d.begin(), d.end());
  const double sigma = 0.0012 * spec.camera.distance * spec.camera.distance + 0.0003;
  EXPECT_LT(d[d.size() / 2], sigma) << "median distance to the rest surface";
  EXPECT_LT(d[static_cast<size_t>(0.9 * d.size())], 3 * sigma);
}

TEST(CcxControls, DrawnSpecsStayInTheirRanges) {
  for (unsigned seed = 1001; seed <= 1040; ++seed) {
    const ControlSpec s = DrawControlSpec(seed);
    EXPECT_GE(s.young_modulus, 2e3);
    EXPECT_LE(s.young_modulus, 30e3);
    EXPECT_GE(s.poisson_ratio, 0.05);
    EXPECT_LE(s.poisson_ratio, 0.45);
    EXPECT_GE(s.coarse_edge, 0.008);
    EXPECT_LE(s.coarse_edge, 0.014);
    EXPECT_LT(s.fine_edge, s.coarse_edge);
    EXPECT_GE(s.loaded_frames, 3);
    EXPECT_LE(s.loaded_frames, 6);
    EXPECT_NEAR(s.load_direction.norm(), 1, 1e-12);
    EXPECT_LE(std::acos(-s.load_direction.z()), 30.0001 * M_PI / 180);
    EXPECT_GE(s.camera.distance, 0.5);
    EXPECT_LE(s.camera.distance, 0.8);
  }
}

}  // namespace
}  // namespace pliant::calibration::ccx
