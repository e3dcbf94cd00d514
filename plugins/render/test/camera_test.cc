#include "pliant/render/camera.h"

#include <gtest/gtest.h>

namespace pliant::render {
namespace {

Intrinsics MakeIntrinsics() {
  Intrinsics k;
  k.fx = 525.0;
  k.fy = 510.0;
  k.cx = 300.25;
  k.cy = 250.75;
  k.width = 640;
  k.height = 480;
  return k;
}

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(RenderCamera, ClipMatrixAgreesWithPinholeProjection) {
  const Camera camera(MakeIntrinsics(), Eigen::Isometry3d::Identity(), {0.05, 20.0});
  const Eigen::Matrix4d P = camera.ClipFromCamera();
  for (const Eigen::Vector3d& p : {Eigen::Vector3d(0.1, -0.2, 1.3), Eigen::Vector3d(-0.4, 0.3, 0.7),
                                   Eigen::Vector3d(0.0, 0.0, 5.0)}) {
    const Eigen::Vector4d clip = P * p.homogeneous();
    EXPECT_DOUBLE_EQ(clip.w(), p.z());
    const Eigen::Vector3d ndc = clip.head<3>() / clip.w();
    // GL window coordinates, and OpenCV pixels = window - 0.5 (pixel centres at integers).
    const double u = (ndc.x() + 1.0) / 2.0 * 640 - 0.5;
    const double v = (ndc.y() + 1.0) / 2.0 * 480 - 0.5;
    const Eigen::Vector2d uv = camera.Project(p);
    EXPECT_NEAR(u, uv.x(), 1e-9);
    EXPECT_NEAR(v, uv.y(), 1e-9);
    EXPECT_NEAR(uv.x(), 525.0 * p.x() / p.z() + 300.25, 1e-12);
  }
  // Near maps to -1, far to +1.
  const Eigen::Vector4d at_near = P * Eigen::Vector4d(0, 0, 0.05, 1);
  const Eigen::Vector4d at_far = P * Eigen::Vector4d(0, 0, 20.0, 1);
  EXPECT_NEAR(at_near.z() / at_near.w(), -1.0, 1e-12);
  EXPECT_NEAR(at_far.z() / at_far.w(), 1.0, 1e-12);
}

TEST(RenderCamera, UnprojectInvertsProject) {
  const Camera camera(MakeIntrinsics(), Eigen::Isometry3d::Identity());
  const Eigen::Vector3d p(0.12, -0.07, 0.9);
  EXPECT_TRUE(camera.Unproject(camera.Project(p), p.z()).isApprox(p, 1e-12));
}

TEST(RenderCamera, LookAtPointsOpticalAxisAtTargetWithUpUp) {
  const Eigen::Vector3d eye(1.0, 0.5, 0.8), target(0.0, 0.0, 0.1);
  const Camera camera = Camera::LookAt(MakeIntrinsics(), eye, target);
  const Eigen::Vector2d c = camera.ProjectWorld(target);
  EXPECT_NEAR(c.x(), 300.25, 1e-9);
  EXPECT_NEAR(c.y(), 250.75, 1e-9);
  // A point above the target (world +z) appears higher in the image (smaller v).
  EXPECT_LT(camera.ProjectWorld(target + Eigen::Vector3d(0, 0, 0.1)).y(), c.y() - 1.0);
  // Rigid, right-handed, z along the view direction.
  const Eigen::Matrix3d R = camera.X_WC().linear();
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  EXPECT_TRUE(R.col(2).isApprox((target - eye).normalized(), 1e-12));
  EXPECT_TRUE(camera.X_WC().translation().isApprox(eye));
}

TEST(RenderCamera, LookAtAlongWorldXHasRightAsMinusY) {
  // Looking along +x with z up: image right is world -y, image down is world -z.
  const Camera camera =
      Camera::LookAt(MakeIntrinsics(), Eigen::Vector3d::Zero(), Eigen::Vector3d(1, 0, 0));
  EXPECT_TRUE(camera.X_WC().linear().col(0).isApprox(Eigen::Vector3d(0, -1, 0)));
  EXPECT_TRUE(camera.X_WC().linear().col(1).isApprox(Eigen::Vector3d(0, 0, -1)));
}

TEST(RenderCamera, WorldFromCameraMatrixIsThePose) {
  Eigen::Matrix4d X = Eigen::Matrix4d::Identity();
  X.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).matrix();
  X.topRightCorner<3, 1>() << 0.1, 0.2, 0.3;
  const Camera camera = Camera::FromWorldFromCamera(MakeIntrinsics(), X);
  // The camera's origin is at the translation, its +z axis along the third column.
  const Eigen::Vector3d p_W = X.topRightCorner<3, 1>() + 2.0 * X.block<3, 1>(0, 2);
  const Eigen::Vector2d uv = camera.ProjectWorld(p_W);
  EXPECT_NEAR(uv.x(), 300.25, 1e-9);
  EXPECT_NEAR(uv.y(), 250.75, 1e-9);
}

TEST(RenderCamera, FromVerticalFov) {
  const Intrinsics k = Intrinsics::FromVerticalFov(640, 480, M_PI / 2);
  EXPECT_NEAR(k.fy, 240.0, 1e-9);
  EXPECT_EQ(k.fx, k.fy);
  EXPECT_EQ(k.cx, 319.5);
  EXPECT_EQ(k.cy, 239.5);
}

TEST(RenderCamera, BadInputsGiveClearErrors) {
  Intrinsics k = MakeIntrinsics();
  k.fx = 0.0;
  EXPECT_NE(ErrorOf([&] {
              Camera(k, Eigen::Isometry3d::Identity());
            }).find("fx = 0 must be a positive focal length"),
            std::string::npos);
  k = MakeIntrinsics();
  k.fy = -3;
  EXPECT_NE(ErrorOf([&] { ValidateIntrinsics(k); }).find("fy = -3"), std::string::npos);
  k = MakeIntrinsics();
  k.width = 0;
  EXPECT_NE(ErrorOf([&] {
              ValidateIntrinsics(k, {"scene.xml", 12});
            }).find("scene.xml:12: error: Camera: image size 0x480"),
            std::string::npos);
  k = MakeIntrinsics();
  k.cx = std::nan("");
  EXPECT_NE(ErrorOf([&] { ValidateIntrinsics(k); }).find("principal point"), std::string::npos);
  Eigen::Isometry3d scaled = Eigen::Isometry3d::Identity();
  scaled.linear() *= 2.0;
  EXPECT_NE(ErrorOf([&] { Camera(MakeIntrinsics(), scaled); }).find("orthonormal"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] {
              Camera(MakeIntrinsics(), Eigen::Isometry3d::Identity(), {0.0, 1.0});
            }).find("0 < near < far"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] {
              Camera::LookAt(MakeIntrinsics(), Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 1));
            }).find("not parallel"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] {
              Camera::LookAt(MakeIntrinsics(), Eigen::Vector3d::Ones(), Eigen::Vector3d::Ones());
            }).find("distinct"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { Intrinsics::FromVerticalFov(64, 48, 0.0); }).find("field of view"),
            std::string::npos);
}

}  // namespace
}  // namespace pliant::render
