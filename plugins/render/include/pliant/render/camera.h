// Pinhole camera in the OpenCV convention of the recording format (spec/recording-v1.md).
//
// Frames: the camera frame C looks along its +z, with +x to the right of the image and +y down
// it. W is the world frame (right-handed, +z up). The pose is X_WC = world_from_camera, the 4x4
// rigid transform that maps camera coordinates to world coordinates: p_W = X_WC * p_C (this is
// the row-major `world_from_camera` matrix of the recording manifest).
//
// Pixels: a point p_C = (x, y, z), z > 0, projects to
//     u = fx * x / z + cx,    v = fy * y / z + cy      (pixels)
// where (u, v) = (0, 0) is the *centre* of the top-left pixel, u grows to the right (columns),
// v grows down (rows). Pixel (i, j) of an image (column i, row j) covers u in [i - 0.5, i + 0.5)
// and v in [j - 0.5, j + 0.5). So the centre of a W x H image is ((W - 1) / 2, (H - 1) / 2),
// e.g. cx = 319.5 for W = 640, exactly as OpenCV calibration reports it.
//
// Units: metres for lengths, pixels for intrinsics, radians for angles.
#pragma once

#include <Eigen/Geometry>

#include "pliant/core/error.h"

namespace pliant::render {

/// Pinhole intrinsics in pixels. `width` x `height` is the image size in pixels.
struct Intrinsics {
  double fx = 0.0;  ///< focal length along u, pixels (> 0)
  double fy = 0.0;  ///< focal length along v, pixels (> 0)
  double cx = 0.0;  ///< principal point u, pixels (OpenCV: pixel centres are integers)
  double cy = 0.0;  ///< principal point v, pixels
  int width = 0;    ///< image width, pixels (> 0)
  int height = 0;   ///< image height, pixels (> 0)

  /// Square pixels, principal point at the image centre ((W-1)/2, (H-1)/2), and the given
  /// vertical field of view `fov_y` (radians, in (0, pi)).
  static Intrinsics FromVerticalFov(int width, int height, double fov_y);
};

/// Throws core::InputError (at `where`) unless the intrinsics are usable: fx, fy > 0 and finite,
/// cx, cy finite, width, height in [1, 16384].
void ValidateIntrinsics(const Intrinsics& k, const core::SourceLocation& where = {});

/// Near and far clipping distances along the camera's +z, metres. Geometry with z outside
/// [near, far] is clipped. They only bound what is drawn: depth images are eye-space z,
/// independent of near/far (see renderer.h).
struct ClipRange {
  double near = 0.01;
  double far = 100.0;
};

/// A pinhole camera: intrinsics, pose X_WC and clip range.
class Camera {
 public:
  /// Throws core::InputError for bad intrinsics, a non-rigid pose (rotation not orthonormal
  /// with det +1 to 1e-6) or a bad clip range (0 < near < far, finite).
  Camera(const Intrinsics& intrinsics, const Eigen::Isometry3d& X_WC, ClipRange clip = {},
         const core::SourceLocation& where = {});

  /// A camera at `eye_W` looking at `target_W`; `up_W` is the world direction that appears up
  /// in the image (the camera's -y lies in the plane of the view direction and `up_W`).
  /// Throws if eye == target or up is parallel to the view direction.
  static Camera LookAt(const Intrinsics& intrinsics, const Eigen::Vector3d& eye_W,
                       const Eigen::Vector3d& target_W,
                       const Eigen::Vector3d& up_W = Eigen::Vector3d::UnitZ(), ClipRange clip = {},
                       const core::SourceLocation& where = {});

  /// From the row-major 4x4 `world_from_camera` matrix of a recording manifest.
  static Camera FromWorldFromCamera(const Intrinsics& intrinsics, const Eigen::Matrix4d& X_WC,
                                    ClipRange clip = {}, const core::SourceLocation& where = {});

  const Intrinsics& intrinsics() const { return intrinsics_; }
  const Eigen::Isometry3d& X_WC() const { return X_WC_; }
  Eigen::Isometry3d X_CW() const { return X_WC_.inverse(); }
  const ClipRange& clip() const { return clip_; }
  int width() const { return intrinsics_.width; }
  int height() const { return intrinsics_.height; }

  /// (u, v) of a camera-frame point with z > 0 (no clipping, no bounds check).
  Eigen::Vector2d Project(const Eigen::Vector3d& p_C) const;
  /// (u, v) of a world point; see Project.
  Eigen::Vector2d ProjectWorld(const Eigen::Vector3d& p_W) const { return Project(X_CW() * p_W); }
  /// The camera-frame point at pixel (u, v) and depth z (metres along +z).
  Eigen::Vector3d Unproject(const Eigen::Vector2d& uv, double z) const;

  /// The OpenGL clip-from-camera matrix P for camera-frame points (OpenCV axes, not GL's).
  /// With clip = P * (x, y, z, 1) and NDC = clip.xyz / clip.w (clip.w = z):
  ///   x_ndc = 2 (u + 0.5) / W - 1,   y_ndc = 2 (v + 0.5) / H - 1,
  ///   z_ndc = ((f + n) z - 2 f n) / ((f - n) z)   (-1 at z = near, +1 at z = far).
  /// So GL window x = u + 0.5 and window y = v + 0.5: GL's pixel centres (i + 0.5) land on
  /// OpenCV's integer pixel centres, and GL row j is image row v = j (the renderer reads rows in
  /// that order, so image row 0 is the top of the picture; no flip is needed). The price is a
  /// mirrored winding in window space, which is harmless because nothing is back-face culled.
  Eigen::Matrix4d ClipFromCamera() const;

 private:
  Intrinsics intrinsics_;
  Eigen::Isometry3d X_WC_;
  ClipRange clip_;
};

}  // namespace pliant::render
