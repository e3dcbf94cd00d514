#include "pliant/render/camera.h"

#include <cmath>

namespace pliant::render {

Intrinsics Intrinsics::FromVerticalFov(int width, int height, double fov_y) {
  PLIANT_CHECK_INPUT(std::isfinite(fov_y) && fov_y > 0.0 && fov_y < M_PI, core::SourceLocation{},
                     "Intrinsics: vertical field of view = ", fov_y, " rad must be in (0, pi)");
  PLIANT_CHECK_INPUT(width > 0 && height > 0, core::SourceLocation{}, "Intrinsics: image size ",
                     width, "x", height, " must be positive");
  Intrinsics k;
  k.width = width;
  k.height = height;
  k.fy = 0.5 * height / std::tan(0.5 * fov_y);
  k.fx = k.fy;
  k.cx = 0.5 * (width - 1);
  k.cy = 0.5 * (height - 1);
  return k;
}

void ValidateIntrinsics(const Intrinsics& k, const core::SourceLocation& where) {
  PLIANT_CHECK_INPUT(std::isfinite(k.fx) && k.fx > 0.0, where, "Camera: fx = ", k.fx,
                     " must be a positive focal length in pixels");
  PLIANT_CHECK_INPUT(std::isfinite(k.fy) && k.fy > 0.0, where, "Camera: fy = ", k.fy,
                     " must be a positive focal length in pixels");
  PLIANT_CHECK_INPUT(std::isfinite(k.cx) && std::isfinite(k.cy), where,
                     "Camera: principal point (cx, cy) = (", k.cx, ", ", k.cy, ") must be finite");
  PLIANT_CHECK_INPUT(k.width >= 1 && k.height >= 1 && k.width <= 16384 && k.height <= 16384, where,
                     "Camera: image size ", k.width, "x", k.height,
                     " must be between 1x1 and 16384x16384 pixels");
}

namespace {

void ValidatePose(const Eigen::Isometry3d& X_WC, const core::SourceLocation& where) {
  const Eigen::Matrix3d R = X_WC.linear();
  PLIANT_CHECK_INPUT(X_WC.matrix().allFinite(), where, "Camera: pose has non-finite entries");
  const double orthogonality = (R.transpose() * R - Eigen::Matrix3d::Identity()).norm();
  PLIANT_CHECK_INPUT(
      orthogonality < 1e-6 && R.determinant() > 0.0, where,
      "Camera: pose rotation must be orthonormal with determinant +1 (|R^T R - I| = ",
      orthogonality, ", det R = ", R.determinant(), ")");
}

}  // namespace

Camera::Camera(const Intrinsics& intrinsics, const Eigen::Isometry3d& X_WC, ClipRange clip,
               const core::SourceLocation& where)
    : intrinsics_(intrinsics), X_WC_(X_WC), clip_(clip) {
  ValidateIntrinsics(intrinsics, where);
  ValidatePose(X_WC, where);
  PLIANT_CHECK_INPUT(std::isfinite(clip.near) && std::isfinite(clip.far) && clip.near > 0.0 &&
                         clip.far > clip.near,
                     where, "Camera: clip range near = ", clip.near, ", far = ", clip.far,
                     " must satisfy 0 < near < far");
}

Camera Camera::LookAt(const Intrinsics& intrinsics, const Eigen::Vector3d& eye_W,
                      const Eigen::Vector3d& target_W, const Eigen::Vector3d& up_W, ClipRange clip,
                      const core::SourceLocation& where) {
  const Eigen::Vector3d forward = target_W - eye_W;
  PLIANT_CHECK_INPUT(forward.allFinite() && forward.norm() > 1e-12, where,
                     "Camera: look-at eye and target must be distinct finite points");
  const Eigen::Vector3d z = forward.normalized();
  const Eigen::Vector3d right = z.cross(up_W);
  PLIANT_CHECK_INPUT(up_W.allFinite() && right.norm() > 1e-9 * up_W.norm() && up_W.norm() > 0,
                     where, "Camera: look-at up vector (", up_W.transpose(),
                     ") must be nonzero and not parallel to the view direction");
  const Eigen::Vector3d x = right.normalized();
  const Eigen::Vector3d y = z.cross(x);  // points down in the image
  Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();
  X_WC.linear().col(0) = x;
  X_WC.linear().col(1) = y;
  X_WC.linear().col(2) = z;
  X_WC.translation() = eye_W;
  return Camera(intrinsics, X_WC, clip, where);
}

Camera Camera::FromWorldFromCamera(const Intrinsics& intrinsics, const Eigen::Matrix4d& X_WC,
                                   ClipRange clip, const core::SourceLocation& where) {
  PLIANT_CHECK_INPUT(X_WC.allFinite() && X_WC.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1)),
                     where, "Camera: world_from_camera last row must be [0, 0, 0, 1]");
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.matrix() = X_WC;
  return Camera(intrinsics, pose, clip, where);
}

Eigen::Vector2d Camera::Project(const Eigen::Vector3d& p_C) const {
  const Intrinsics& k = intrinsics_;
  return {k.fx * p_C.x() / p_C.z() + k.cx, k.fy * p_C.y() / p_C.z() + k.cy};
}

Eigen::Vector3d Camera::Unproject(const Eigen::Vector2d& uv, double z) const {
  const Intrinsics& k = intrinsics_;
  return {(uv.x() - k.cx) / k.fx * z, (uv.y() - k.cy) / k.fy * z, z};
}

Eigen::Matrix4d Camera::ClipFromCamera() const {
  const Intrinsics& k = intrinsics_;
  const double w = k.width, h = k.height, n = clip_.near, f = clip_.far;
  Eigen::Matrix4d P = Eigen::Matrix4d::Zero();
  // x_ndc * z = (2 fx / W) x + (2 (cx + 0.5) / W - 1) z, likewise for y; clip.w = z.
  P(0, 0) = 2.0 * k.fx / w;
  P(0, 2) = 2.0 * (k.cx + 0.5) / w - 1.0;
  P(1, 1) = 2.0 * k.fy / h;
  P(1, 2) = 2.0 * (k.cy + 0.5) / h - 1.0;
  P(2, 2) = (f + n) / (f - n);
  P(2, 3) = -2.0 * f * n / (f - n);
  P(3, 2) = 1.0;
  return P;
}

}  // namespace pliant::render
