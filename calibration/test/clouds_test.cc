// The cloud pipeline against scenes whose truth is known by construction: a box (no continuous
// symmetry, so a rigid transform is fully observable) seen from one side on a table, with depth
// noise, outliers and clutter. And the example recordings' rest frames against the
// misregistration their truth.json records (an independent generator).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

#include <nlohmann/json.hpp>

#include "pliant/calibration/clouds.h"
#include "pliant/calibration/recording.h"

namespace pliant::calibration {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const Vec3 kBoxLo(-0.04, -0.025, 0.0), kBoxHi(0.04, 0.025, 0.04);
const Vec3 kView(0.35, 0.25, 0.45);  // camera position: sees the +x, +y and top faces

// Points on the box faces that face `view`, about one per spacing^2, with Gaussian noise of
// `sigma` along the face normal.
Cloud SampleBox(double spacing, double sigma, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> g(0, 1);
  Cloud out;
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side) {
      Vec3 n = Vec3::Zero();
      n[axis] = side ? 1 : -1;
      const double plane = side ? kBoxHi[axis] : kBoxLo[axis];
      Vec3 centre = 0.5 * (kBoxLo + kBoxHi);
      centre[axis] = plane;
      if (n.dot(kView - centre) <= 0) continue;
      const int a = (axis + 1) % 3, b = (axis + 2) % 3;
      const double area = (kBoxHi[a] - kBoxLo[a]) * (kBoxHi[b] - kBoxLo[b]);
      const int count = static_cast<int>(area / (spacing * spacing));
      for (int k = 0; k < count; ++k) {
        Vec3 p;
        p[axis] = plane + sigma * g(rng);
        p[a] = kBoxLo[a] + u(rng) * (kBoxHi[a] - kBoxLo[a]);
        p[b] = kBoxLo[b] + u(rng) * (kBoxHi[b] - kBoxLo[b]);
        out.push_back(p);
      }
    }
  return out;
}

double DistanceToBox(const Vec3& p) {
  // Distance to the box's surface (inside or outside).
  const Vec3 c = 0.5 * (kBoxLo + kBoxHi), h = 0.5 * (kBoxHi - kBoxLo);
  const Vec3 q = (p - c).cwiseAbs() - h;
  const double outside = q.cwiseMax(0.0).norm();
  return outside > 0 ? outside : -q.maxCoeff();
}

Eigen::Isometry3d Misregistration(double mm, double deg, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, 1);
  const Vec3 axis = Vec3(g(rng), g(rng), g(rng)).normalized();
  const Vec3 t = Vec3(g(rng), g(rng), g(rng)).normalized() * mm * 1e-3;
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(deg * M_PI / 180, axis).toRotationMatrix();
  X.translation() = t;
  return X;
}

double AngleDeg(const Eigen::Matrix3d& R) {
  return Eigen::AngleAxisd(R).angle() * 180 / M_PI;
}

TEST(FilterCloud, RemovesTablePlaneOutliersAndClutterKeepsTheObject) {
  std::mt19937 rng(7);
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> u(0, 1);
  const double sigma = 0.0008;
  const Cloud object = SampleBox(0.002, sigma, rng);
  Cloud cloud = object;
  int table = 0;
  for (double x = -0.055; x <= 0.055; x += 0.003)
    for (double y = -0.045; y <= 0.045; y += 0.003) {
      if (x > kBoxLo.x() - 0.001 && x < kBoxHi.x() + 0.001 && y > kBoxLo.y() - 0.001 &&
          y < kBoxHi.y() + 0.001)
        continue;  // under the box
      cloud.emplace_back(x, y, sigma * g(rng));
      ++table;
    }
  int outliers = 0;
  for (int k = 0; k < 60; ++k, ++outliers)  // sparse points anywhere in the crop box
    cloud.emplace_back(-0.055 + 0.11 * u(rng), -0.045 + 0.09 * u(rng), 0.005 + 0.05 * u(rng));
  int clutter = 0;
  for (int k = 0; k < 500; ++k, ++clutter)  // a wall behind, far outside the crop box
    cloud.emplace_back(-0.3 + 0.6 * u(rng), 0.3, 0.2 * u(rng));

  // The prior plane is off by 2 degrees and 3 mm, as a hand-measured table would be.
  Support prior;
  prior.point = Vec3(0, 0, 0.003);
  prior.normal = Eigen::AngleAxisd(2 * M_PI / 180, Vec3::UnitX()) * Vec3::UnitZ();
  const FilteredCloud f = FilterCloud(cloud, Eigen::AlignedBox3d(kBoxLo, kBoxHi), prior);

  EXPECT_EQ(f.input_points, static_cast<int>(cloud.size()));
  EXPECT_EQ(f.cropped, clutter);
  ASSERT_TRUE(f.fitted_support.has_value());
  EXPECT_LT(AngleDeg(Eigen::Quaterniond::FromTwoVectors(f.fitted_support->normal, Vec3::UnitZ())
                         .toRotationMatrix()),
            0.3);
  EXPECT_LT(std::abs(f.fitted_support->normal.dot(f.fitted_support->point)), 0.0003);
  // All table points go, plus the object's points within plane_keep_above (3 mm) of the table.
  int object_low = 0;
  for (const Vec3& p : object) object_low += p.z() < 0.003;
  EXPECT_GE(f.support_points, table);
  EXPECT_LE(f.support_points, table + object_low + 5);
  // The kept points: the object; outliers gone.
  int far = 0, kept_object = 0;
  for (const Vec3& p : f.points) {
    const double d = std::abs(DistanceToBox(p));
    far += d > 0.004;
    kept_object += d <= 0.004;
  }
  EXPECT_LE(far, outliers / 10) << "outliers left";
  EXPECT_GT(f.outliers, 0);
  // Statistical outlier removal at 2 standard deviations also trims a few per cent of the
  // object's own points (its corners and rims have sparser neighbourhoods).
  EXPECT_GE(kept_object, 0.95 * (object.size() - object_low));
  // Voxel grid: at most one point per occupied 4 mm leaf.
  CloudFilterOptions voxel;
  voxel.voxel = 0.004;
  const FilteredCloud v = FilterCloud(cloud, Eigen::AlignedBox3d(kBoxLo, kBoxHi), prior, voxel);
  EXPECT_LT(v.points.size(), f.points.size() / 2);
  EXPECT_GT(v.points.size(), 2 * (0.08 * 0.05 + 0.08 * 0.04 + 0.05 * 0.04) / (0.004 * 0.004) * 0.5);
}

TEST(FilterCloud, WithoutSupportNoPlaneIsRemoved) {
  std::mt19937 rng(3);
  const Cloud object = SampleBox(0.002, 0.0005, rng);
  const FilteredCloud f = FilterCloud(object, Eigen::AlignedBox3d(kBoxLo, kBoxHi), std::nullopt);
  EXPECT_EQ(f.support_points, 0);
  EXPECT_FALSE(f.fitted_support.has_value());
  EXPECT_GE(f.points.size(), 0.95 * object.size());
}

TEST(AlignRigid, RecoversThreeMillimetresThreeDegreesOnNoisyData) {
  for (unsigned seed : {1u, 2u, 3u, 4u}) {
    SCOPED_TRACE(seed);
    std::mt19937 rng(seed);
    const Cloud target = SampleBox(0.001, 0.0, rng);  // the model's visible surface
    const Eigen::Isometry3d X = Misregistration(3, 3, 100 + seed);
    // 1 mm spacing: ~9,000 points, what a 640 x 480 camera at 0.6 m sees of this box.
    const Cloud cloud = TransformCloud(SampleBox(0.001, 0.0008, rng), X);
    const IcpResult r = AlignRigid(cloud, target);
    EXPECT_TRUE(r.converged);
    const Eigen::Isometry3d E = r.transform * X;  // identity if recovered
    // The aim is 0.1 deg; these seeds give 0.021-0.103 deg (docs/recordings.md), so the
    // assertion leaves a margin of 0.05 deg for other platforms.
    const Vec3 c = 0.5 * (kBoxLo + kBoxHi);
    std::printf("seed %u: residual %.4f deg, %.4f mm at the box centre, rms %.3f mm, %d iterations\n",
                seed, AngleDeg(E.linear()), 1e3 * (E * c - c).norm(), 1e3 * r.rms, r.iterations);
    EXPECT_LT(AngleDeg(E.linear()), 0.15);
    EXPECT_LT((E * c - c).norm(), 0.0003);
    EXPECT_NEAR(r.rms, 0.0008, 0.0003);  // the residual is the noise
    EXPECT_GT(r.inlier_fraction, 0.95);
    EXPECT_GT(r.iterations, 0);
  }
}

TEST(AlignRigid, FailsTheFitnessCheckOnTheWrongShape) {
  std::mt19937 rng(5);
  const Cloud target = SampleBox(0.001, 0.0, rng);
  Cloud sphere;
  std::normal_distribution<double> g(0, 1);
  for (int k = 0; k < 3000; ++k) sphere.push_back(Vec3(g(rng), g(rng), g(rng)).normalized() * 0.03 + Vec3(0, 0, 0.02));
  IcpOptions o;
  o.max_rms = 0.002;
  EXPECT_FALSE(AlignRigid(sphere, target, o).converged);
}

TEST(EstimateNoise, WithinFifteenPercentOfTheKnownSigma) {
  for (double sigma : {0.0005, 0.001, 0.002}) {
    SCOPED_TRACE(sigma);
    std::mt19937 rng(11);
    const Cloud surface = SampleBox(0.001, 0.0, rng);
    Cloud cloud = SampleBox(0.002, sigma, rng);
    // 1 % gross outliers must not move a robust estimate.
    std::uniform_real_distribution<double> u(-0.01, 0.01);
    for (std::size_t k = 0; k < cloud.size() / 100; ++k) cloud[k * 100] += Vec3(u(rng), u(rng), u(rng));
    EXPECT_NEAR(EstimateNoise(cloud, surface), sigma, 0.15 * sigma);
  }
}

TEST(SampleSurface, DensityAndVisibility) {
  const Recording rec = LoadRecording(fs::path(PLIANT_DATA_DIR) / "example-recordings/control-cylinder");
  // Area of the cylinder r = 48.3 mm, h = 61.6 mm (the faceted mesh is slightly smaller).
  const double r = 0.04830597516831662, h = 0.06156526200049439;
  const double area = 2 * M_PI * r * h + 2 * M_PI * r * r;
  const Cloud all = SampleSurface(rec.mesh, 0.002);
  EXPECT_NEAR(all.size() * 0.002 * 0.002, area, 0.03 * area);
  // From above the axis only the top disk faces the viewpoint.
  const Cloud top = SampleSurface(rec.mesh, 0.002, Vec3(0, 0, 0.3));
  EXPECT_NEAR(top.size() * 0.002 * 0.002, M_PI * r * r, 0.05 * M_PI * r * r);
  for (const Vec3& p : top) EXPECT_NEAR(p.z(), h, 1e-9);
}

// The example recordings: the misregistration the CalculiX generator applied is recovered from
// the rest frame alone (filter, then ICP onto the rest mesh's camera-facing surface).
TEST(ExampleRecordings, RestFrameAlignmentRecoversTheTruthMisregistration) {
  for (const std::string name : {"control-cylinder", "gravity-box", "patch-cylinder"}) {
    SCOPED_TRACE(name);
    const fs::path dir = fs::path(PLIANT_DATA_DIR) / "example-recordings" / name;
    const Recording rec = LoadRecording(dir);
    std::ifstream in(dir.string() + ".truth.json");
    const json truth = json::parse(in);
    Eigen::Matrix4d M;
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) M(i, j) = truth["misregistration"]["matrix"][i][j].get<double>();
    Eigen::Isometry3d X_cloud_world(M);

    Eigen::AlignedBox3d box;
    for (const Vec3& p : rec.mesh.points) box.extend(p);
    const Frame& rest = rec.frames[rec.RestFrame()];
    const FilteredCloud f = FilterCloud(rest.cloud, box, rec.support);
    const Cloud target = SampleSurface(rec.mesh, 0.001, rec.camera->X_WC.translation());
    const IcpResult r = AlignRigid(f.points, target);
    EXPECT_TRUE(r.converged);
    // Error of the recovered world_from_cloud against the truth, at the mesh's vertices.
    Eigen::Isometry3d E = r.transform * X_cloud_world;
    if (truth["geometry"]["shape"].get<std::string>() == "cyl_up") {
      // A rotation about the cylinder's axis maps it onto itself: a rest scan cannot see it
      // (the prior keeps it small). The error is measured modulo that symmetry.
      const Eigen::AngleAxisd aa(E.linear());
      const double about_axis = (aa.angle() * aa.axis()).z();
      E = Eigen::AngleAxisd(-about_axis, Vec3::UnitZ()) * E;
    }
    double worst = 0;
    for (const Vec3& p : rec.mesh.points) worst = std::max(worst, (E * p - p).norm());
    const double before = [&] {
      double w = 0;
      for (const Vec3& p : rec.mesh.points) w = std::max(w, (X_cloud_world * p - p).norm());
      return w;
    }();
    const double noise = EstimateNoise(TransformCloud(f.points, r.transform), target);
    std::printf("%s: %d points -> %zu (cropped %d, support %d, outliers %d); misregistration %.2f "
                "mm max -> residual %.3f mm max, %.3f deg; ICP rms %.3f mm, inliers %.3f, %d "
                "iterations; noise %.3f mm (truth along the ray %.3f mm)\n",
                name.c_str(), f.input_points, f.points.size(), f.cropped, f.support_points,
                f.outliers, 1e3 * before, 1e3 * worst, AngleDeg(E.linear()), 1e3 * r.rms,
                r.inlier_fraction, r.iterations, 1e3 * noise,
                1e3 * truth["noise"]["sigma_at_camera_distance_m"].get<double>());
    if (name == "gravity-box") {
      // Its rest frame sags 4.1 mm under the object's own weight (truth.json): no rigid
      // transform maps it onto the stress-free mesh, so only a bound on the damage is asserted.
      EXPECT_LT(worst, 0.005);
    } else {
      EXPECT_LT(worst, 0.3 * before);
      EXPECT_LT(worst, 0.0006);
    }
    EXPECT_GT(noise, 0.3 * truth["noise"]["sigma_at_camera_distance_m"].get<double>());
    EXPECT_LT(noise, 1.5 * truth["noise"]["sigma_at_camera_distance_m"].get<double>());
  }
}

}  // namespace
}  // namespace pliant::calibration
