// Scene components of the render plugin (`<RequiredPlugin name="render"/>`): a camera, the
// visual models, and a Snapshot component that writes pictures while `pliant run` steps the
// scene. XML tags are the class names below; attributes are the field names.
//
//   <RequiredPlugin name="render"/>
//   <Camera name="front" width="640" height="480" fovY="45" position="0.4 -0.4 0.3"
//           lookAt="0.1 0 0.05"/>
//   <Node name="beam">
//     <SomeFemObject name="fem" .../>
//     <VisualSurface state="@fem" triangles="..." colorBy="displacement" scalarScale="1000"/>
//   </Node>
//   <VisualPlane point="0 0 0" normal="0 0 1"/>
//   <Snapshot camera="@front" every="10" directory="snapshots"/>
//
// Units: metres, newtons, radians unless a field says otherwise (fovY is in degrees, the
// intrinsics in pixels, colours RGB in [0, 1]).
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pliant/core/component.h"
#include "pliant/core/node.h"
#include "pliant/render/camera.h"
#include "pliant/render/image.h"
#include "pliant/render/renderer.h"
#include "pliant/render/scene.h"

namespace pliant::render {

/// What a visual-model component contributes to a render::Scene.
class VisualModel {
 public:
  virtual ~VisualModel() = default;
  /// Appends this component's drawables (current positions) to `scene`. Throws
  /// core::InputError when linked data became inconsistent (e.g. sizes that no longer match).
  virtual void AddTo(Scene& scene) const = 0;
};

/// Every valid VisualModel of the subtree, in tree order, drawn into one Scene with the given
/// background.
Scene BuildScene(core::Node& root, const Color& background = Color(1.0f, 1.0f, 1.0f));

namespace components {

using core::FieldKind;
using core::IndexTuples;
using core::Vec3;

PLIANT_ENUM(ColorBy, none, displacement, scalars);
PLIANT_ENUM(ColorMapChoice, viridis, jet, gray);
PLIANT_ENUM(DepthOutput, none, png16, pfm);

/// A pinhole camera (OpenCV convention, see camera.h): intrinsics in pixels, and a pose either
/// as the recording's row-major `worldFromCamera` matrix or as position / lookAt / up.
class Camera final : public core::Component {
 public:
  PLIANT_FIELD(int, width, 640, "px", "Image width", .min = 1.0, .max = 16384.0);
  PLIANT_FIELD(int, height, 480, "px", "Image height", .min = 1.0, .max = 16384.0);
  PLIANT_FIELD(double, fx, 0.0, "px", "Focal length along u; 0: from fovY (square pixels)",
               .min = 0.0);
  PLIANT_FIELD(double, fy, 0.0, "px", "Focal length along v; 0: from fovY (square pixels)",
               .min = 0.0);
  PLIANT_FIELD(std::vector<double>, principalPoint, {}, "px",
               "cx cy (pixel centres are integers); empty: the image centre ((W-1)/2, (H-1)/2)");
  PLIANT_FIELD(double, fovY, 45.0, "deg", "Vertical field of view, used when fx and fy are 0",
               .min = 0.0, .max = 180.0, .min_open = true, .max_open = true);
  PLIANT_FIELD(std::vector<double>, worldFromCamera, {}, "m",
               "Pose X_WC as 16 numbers, row-major 4x4 (as in recording.json); empty: use "
               "position, lookAt and up");
  PLIANT_FIELD(Vec3, position, Vec3(0.5, -0.5, 0.4), "m", "Camera centre (look-at form)");
  PLIANT_FIELD(Vec3, lookAt, Vec3(0.0, 0.0, 0.0), "m", "Point on the optical axis (look-at form)");
  PLIANT_FIELD(Vec3, up, Vec3(0.0, 0.0, 1.0), "", "World direction shown up (look-at form)");
  PLIANT_FIELD(double, near, 0.01, "m", "Near clipping distance", .min = 0.0, .min_open = true);
  PLIANT_FIELD(double, far, 100.0, "m", "Far clipping distance", .min = 0.0, .min_open = true);
  PLIANT_FIELD(Vec3, background, Vec3(1.0, 1.0, 1.0), "", "Background colour, RGB in [0, 1]",
               .min = 0.0, .max = 1.0);

  void Init() override;
  void Reinit() override { Init(); }
  /// The camera; with `width`, `height` > 0, the same view at another resolution (focal
  /// lengths and principal point scaled so the picture keeps its framing).
  render::Camera ToCamera(int width = 0, int height = 0) const;

 private:
  std::optional<render::Camera> camera_;
};

/// The boundary surface of a deformable object: triangles over the points of a state
/// container (e.g. an FEM object's nodes), with smooth normals that follow the deformation.
class VisualSurface final : public core::Component, public VisualModel {
 public:
  PLIANT_LINK(core::StateContainer, state, "Whose points the triangles index", .required = true);
  PLIANT_FIELD(IndexTuples<3>, triangles, {}, "",
               "Surface triangles, 0-based indices into the state's points, counter-clockwise "
               "seen from outside",
               .required = true);
  PLIANT_FIELD(Vec3, color, Vec3(0.75, 0.55, 0.35), "", "Colour when colorBy = none, RGB",
               .min = 0.0, .max = 1.0);
  PLIANT_FIELD(ColorBy, colorBy, ColorBy::none, "",
               "none; displacement: |x - x_init| per point; scalars: the scalars field");
  PLIANT_FIELD(std::vector<double>, scalars, {}, "",
               "One value per state point (link it, e.g. @../fem.vonMises), for colorBy = scalars");
  PLIANT_FIELD(double, scalarScale, 1.0, "",
               "Factor applied to the coloured value (e.g. 1000 to show metres as mm)");
  PLIANT_FIELD(ColorMapChoice, colorMap, ColorMapChoice::viridis, "", "Colour map");
  PLIANT_FIELD(std::vector<double>, range, {}, "",
               "min max of the colour map (after scalarScale); empty: automatic");
  PLIANT_FIELD(bool, showLegend, true, "", "Paint the colour legend");
  PLIANT_FIELD(std::string, legendTitle, "", "", "Text above the legend, e.g. '|u| (mm)'");

  void Init() override;
  void BwdInit() override;
  void AddTo(Scene& scene) const override;

 private:
  std::vector<Vec3> initial_;
};

/// Points, e.g. a scanned or synthetic cloud; from a state container if linked, else `points`.
class VisualPoints final : public core::Component, public VisualModel {
 public:
  PLIANT_LINK(core::StateContainer, state, "Draw this container's points instead of `points`");
  PLIANT_FIELD(std::vector<Vec3>, points, {}, "m", "Point positions");
  PLIANT_FIELD(Vec3, color, Vec3(0.1, 0.4, 0.9), "", "Colour, RGB", .min = 0.0, .max = 1.0);
  PLIANT_FIELD(double, pointSize, 3.0, "px", "Side of each point's square", .min = 0.0, .max = 64.0,
               .min_open = true);
  void AddTo(Scene& scene) const override;
};

/// Spheres at given positions (targets, control points, tracked markers).
class VisualMarkers final : public core::Component, public VisualModel {
 public:
  PLIANT_FIELD(std::vector<Vec3>, positions, {}, "m", "Marker centres");
  PLIANT_FIELD(double, radius, 0.004, "m", "Sphere radius", .min = 0.0, .min_open = true);
  PLIANT_FIELD(Vec3, color, Vec3(0.9, 0.15, 0.15), "", "Colour, RGB", .min = 0.0, .max = 1.0);
  void AddTo(Scene& scene) const override;
};

/// Forces as arrows whose tips touch the points they act on.
class VisualArrows final : public core::Component, public VisualModel {
 public:
  PLIANT_FIELD(std::vector<Vec3>, points, {}, "m", "Where each force acts");
  PLIANT_FIELD(std::vector<Vec3>, forces, {}, "N", "One force per point, world frame");
  PLIANT_FIELD(double, metresPerNewton, 0.02, "m/N", "Arrow length per newton", .min = 0.0,
               .min_open = true);
  PLIANT_FIELD(double, shaftRadius, 0.002, "m", "Arrow shaft radius", .min = 0.0, .min_open = true);
  PLIANT_FIELD(Vec3, color, Vec3(0.95, 0.75, 0.1), "", "Colour, RGB", .min = 0.0, .max = 1.0);
  void Init() override;
  void AddTo(Scene& scene) const override;
};

/// A rigid triangle mesh file (hand link, fixture) loaded through assimp, at a pose. The pose
/// is X_WB = X_WL * X_LB: X_LB from translation / rotation (the visual's origin in its link),
/// and X_WL the pose of link `link` taken from linkPositions / linkRotations when those are set
/// (link them to a kinematic model's outputs, e.g. @../hand.linkPositions), else identity.
class VisualMesh final : public core::Component, public VisualModel {
 public:
  PLIANT_FIELD(std::string, filename, "", "",
               "Mesh file (STL, OBJ, PLY, DAE, glTF...), relative to the scene file",
               .required = true);
  PLIANT_FIELD(double, scale, 1.0, "", "Factor to metres (0.001 for a file in millimetres)",
               .min = 0.0, .min_open = true);
  PLIANT_FIELD(Vec3, translation, Vec3(0.0, 0.0, 0.0), "m",
               "p_LB: mesh origin in its link frame (the world if no link poses are given)");
  PLIANT_FIELD(Vec3, rotation, Vec3(0.0, 0.0, 0.0), "rad",
               "R_LB as a rotation vector (axis times angle)");
  PLIANT_FIELD(std::vector<Vec3>, linkPositions, {}, "m",
               "Origins p_WL of a kinematic model's links (link it); empty: no link");
  PLIANT_FIELD(std::vector<double>, linkRotations, {}, "",
               "Rotations R_WL of the same links, 9 numbers per link, row-major (link it)");
  PLIANT_FIELD(int, link, 0, "", "Which link of linkPositions / linkRotations carries the mesh",
               .min = 0.0);
  PLIANT_FIELD(Vec3, color, Vec3(0.6, 0.62, 0.66), "", "Colour, RGB", .min = 0.0, .max = 1.0);
  void Init() override;
  void AddTo(Scene& scene) const override;
  /// X_WB now (throws core::InputError if the link poses do not have link `link`).
  Eigen::Isometry3d Pose() const;

 private:
  std::shared_ptr<const TriangleMesh> mesh_;
};

/// The rigid support (table), drawn as a checkerboard square.
class VisualPlane final : public core::Component, public VisualModel {
 public:
  PLIANT_FIELD(Vec3, point, Vec3(0.0, 0.0, 0.0), "m", "A point of the plane (the square's centre)");
  PLIANT_FIELD(Vec3, normal, Vec3(0.0, 0.0, 1.0), "", "Normal, towards the object");
  PLIANT_FIELD(double, halfSize, 0.3, "m", "Half the side of the drawn square", .min = 0.0,
               .min_open = true);
  PLIANT_FIELD(double, cellSize, 0.05, "m", "Side of a checkerboard cell", .min = 0.0,
               .min_open = true);
  void Init() override;
  void AddTo(Scene& scene) const override;
};

/// Writes pictures of the scene while it runs: after every `every` steps into `directory`, or
/// (every = 0) once, after the last step, to `filename`. Optionally the depth image as well.
class Snapshot final : public core::Component {
 public:
  PLIANT_LINK(Camera, camera, "The camera; may be omitted when the scene has exactly one Camera");
  PLIANT_FIELD(std::string, filename, "snapshot.png", "",
               "Output PNG when every = 0 (relative to the working directory)");
  PLIANT_FIELD(int, every, 0, "steps", "Write after every K steps; 0: only after the last step",
               .min = 0.0);
  PLIANT_FIELD(std::string, directory, "snapshots", "",
               "Folder for every > 0; files are <name>_<step>.png with 6-digit step numbers");
  PLIANT_FIELD(int, width, 0, "px", "Override the camera's width (0: the camera's)", .min = 0.0);
  PLIANT_FIELD(int, height, 0, "px", "Override the camera's height (0: the camera's)", .min = 0.0);
  PLIANT_FIELD(DepthOutput, depth, DepthOutput::none, "",
               "Also write depth: png16 (millimetres) or pfm (float metres), beside the PNG");
  PLIANT_FIELD(int, written, 0, "", "Output: number of pictures written",
               .kind = FieldKind::kOutput);

  void Init() override;
  void OnEndStep(const core::StepContext& context) override;
  void Cleanup() override;
  /// Renders the scene now and writes `path` (and depth beside it if asked).
  void WriteNow(const std::string& path);

 private:
  Camera* ResolveCamera() const;
  std::unique_ptr<Renderer> renderer_;
  bool wrote_final_ = false;
  std::int64_t steps_seen_ = 0;
};

}  // namespace components
}  // namespace pliant::render
