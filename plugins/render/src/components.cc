#include "pliant/render/components.h"

#include <cstdio>
#include <filesystem>

#include "pliant/core/registry.h"
#include "pliant/render/image_io.h"
#include "pliant/render/mesh_loader.h"

namespace pliant::render {

Scene BuildScene(core::Node& root, const Color& background) {
  Scene scene;
  scene.background = background;
  root.ForEachComponent([&](core::Component& c) {
    if (!c.valid()) return;
    if (const auto* model = dynamic_cast<const VisualModel*>(&c)) model->AddTo(scene);
  });
  return scene;
}

namespace components {
namespace {

Color ToColor(const Vec3& c) { return c.cast<float>(); }

ColorMap ToColorMap(ColorMapChoice choice) {
  switch (choice) {
    case ColorMapChoice::viridis:
      return ColorMap::kViridis;
    case ColorMapChoice::jet:
      return ColorMap::kJet;
    case ColorMapChoice::gray:
      return ColorMap::kGray;
  }
  return ColorMap::kViridis;
}

Vertices ToVertices(std::span<const Eigen::Vector3d> points) {
  Vertices v(Eigen::Index(points.size()), 3);
  for (std::size_t i = 0; i < points.size(); ++i) v.row(Eigen::Index(i)) = points[i].transpose();
  return v;
}

Vertices ToVertices(const std::vector<Vec3>& points) {
  return ToVertices(std::span<const Eigen::Vector3d>(points.data(), points.size()));
}

}  // namespace

// ---------------------------------------------------------------------------- Camera

void Camera::Init() {
  const core::SourceLocation where = location();
  const std::string me = Describe();
  PLIANT_CHECK_INPUT((fx() > 0.0) == (fy() > 0.0), fx.is_set() ? fx.location() : where, me,
                     ": give both fx and fy (pixels), or neither to use fovY");
  PLIANT_CHECK_INPUT(principalPoint().empty() || principalPoint().size() == 2,
                     principalPoint.location(), me, ": principalPoint has ",
                     principalPoint().size(), " numbers, expected 2 (cx cy) or none");
  PLIANT_CHECK_INPUT(worldFromCamera().empty() || worldFromCamera().size() == 16,
                     worldFromCamera.location(), me, ": worldFromCamera has ",
                     worldFromCamera().size(), " numbers, expected 16 (row-major 4x4) or none");
  PLIANT_CHECK_INPUT(far() > near(), far.location(), me, ": far = ", far(),
                     " must be greater than near = ", near());
  try {
    camera_ = ToCamera();
  } catch (const core::InputError& e) {
    // Re-anchor the camera module's message at this component's element.
    throw core::InputError(where, me + ": " + e.message());
  }
}

render::Camera Camera::ToCamera(int new_width, int new_height) const {
  Intrinsics k;
  k.width = width();
  k.height = height();
  if (fx() > 0.0) {
    k.fx = fx();
    k.fy = fy();
  } else {
    k.fy = 0.5 * height() / std::tan(0.5 * fovY() * M_PI / 180.0);
    k.fx = k.fy;
  }
  if (principalPoint().size() == 2) {
    k.cx = principalPoint()[0];
    k.cy = principalPoint()[1];
  } else {
    k.cx = 0.5 * (width() - 1);
    k.cy = 0.5 * (height() - 1);
  }
  if (new_width > 0 && new_height > 0 && (new_width != k.width || new_height != k.height)) {
    // Same framing at another resolution: pixel edges (u + 0.5) scale with the image.
    const double sx = double(new_width) / k.width, sy = double(new_height) / k.height;
    k.fx *= sx;
    k.fy *= sy;
    k.cx = (k.cx + 0.5) * sx - 0.5;
    k.cy = (k.cy + 0.5) * sy - 0.5;
    k.width = new_width;
    k.height = new_height;
  }
  const ClipRange clip{near(), far()};
  if (worldFromCamera().size() == 16) {
    Eigen::Matrix4d X;
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) X(r, c) = worldFromCamera()[4 * r + c];
    }
    return render::Camera::FromWorldFromCamera(k, X, clip, worldFromCamera.location());
  }
  return render::Camera::LookAt(k, position(), lookAt(), up(), clip, position.location());
}

// ---------------------------------------------------------------------------- VisualSurface

void VisualSurface::Init() {
  PLIANT_CHECK_INPUT(range().empty() || (range().size() == 2 && range()[0] < range()[1]),
                     range.location(), Describe(),
                     ": range must be empty (automatic) or 'min max'"
                     " with min < max");
}

void VisualSurface::BwdInit() {
  // After every Init (a solver may fill its state in Init or, earlier in this node, BwdInit),
  // so the state's initial positions are in place to check against and to measure from.
  const auto points = state->CurrentPositions();
  const std::size_t n = points.size();
  for (std::size_t t = 0; t < triangles().size(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const int index = triangles()[t][k];
      PLIANT_CHECK_INPUT(index >= 0 && std::size_t(index) < n, triangles.location(), Describe(),
                         ": triangle ", t, " has index ", index, ", but the state has ", n,
                         " points");
    }
  }
  PLIANT_CHECK_INPUT(colorBy() != ColorBy::scalars || scalars().size() == n,
                     scalars.is_set() ? scalars.location() : location(), Describe(),
                     ": colorBy = scalars needs one value per state point (", n, "), got ",
                     scalars().size());
  initial_.assign(points.begin(), points.end());
}

void VisualSurface::AddTo(Scene& scene) const {
  const auto points = state->CurrentPositions();
  Triangles f(Eigen::Index(triangles().size()), 3);
  for (std::size_t t = 0; t < triangles().size(); ++t) {
    for (int k = 0; k < 3; ++k) f(Eigen::Index(t), k) = triangles()[t][k];
  }
  TriangleSurface surface(ToVertices(points), std::move(f), ToColor(color()), location());
  if (colorBy() != ColorBy::none) {
    Eigen::VectorXd values(Eigen::Index(points.size()));
    if (colorBy() == ColorBy::displacement) {
      PLIANT_CHECK_INPUT(initial_.size() == points.size(), location(), Describe(),
                         ": the state had ", initial_.size(), " points at init, now ",
                         points.size());
      for (std::size_t i = 0; i < points.size(); ++i) {
        values[Eigen::Index(i)] = (points[i] - initial_[i]).norm();
      }
    } else {
      PLIANT_CHECK_INPUT(scalars().size() == points.size(), scalars.location(), Describe(),
                         ": scalars has ", scalars().size(), " values for ", points.size(),
                         " points");
      for (std::size_t i = 0; i < points.size(); ++i) values[Eigen::Index(i)] = scalars()[i];
    }
    values *= scalarScale();
    const ScalarRange r =
        range().size() == 2 ? ScalarRange::Fixed(range()[0], range()[1]) : ScalarRange::Auto();
    surface.SetScalarField(std::move(values), ToColorMap(colorMap()), r, showLegend(),
                           legendTitle());
  }
  scene.surfaces.push_back(std::move(surface));
}

// ---------------------------------------------------------------------------- simple models

void VisualPoints::AddTo(Scene& scene) const {
  PointCloud cloud;
  cloud.points = state ? ToVertices(state->CurrentPositions()) : ToVertices(points());
  cloud.color = ToColor(color());
  cloud.point_size_px = float(pointSize());
  scene.clouds.push_back(std::move(cloud));
}

void VisualMarkers::AddTo(Scene& scene) const {
  for (const Vec3& p : positions()) scene.spheres.push_back({p, radius(), ToColor(color())});
}

void VisualArrows::Init() {
  PLIANT_CHECK_INPUT(points().size() == forces().size(), forces.location(), Describe(),
                     ": expected one force per point (", points().size(), "), got ",
                     forces().size());
}

void VisualArrows::AddTo(Scene& scene) const {
  PLIANT_CHECK_INPUT(points().size() == forces().size(), forces.location(), Describe(),
                     ": expected one force per point (", points().size(), "), got ",
                     forces().size());
  for (std::size_t i = 0; i < points().size(); ++i) {
    if (forces()[i].norm() == 0.0) continue;  // no force, no arrow
    scene.arrows.push_back(Arrow::ForForce(points()[i], forces()[i], metresPerNewton(),
                                           shaftRadius(), ToColor(color())));
  }
}

void VisualMesh::Init() {
  namespace fs = std::filesystem;
  fs::path path(filename());
  if (path.is_relative() && !filename.location().file.empty()) {
    path = fs::path(filename.location().file).parent_path() / path;
  }
  try {
    mesh_ = std::make_shared<const TriangleMesh>(LoadTriangleMesh(path.string(), scale()));
  } catch (const core::InputError& e) {
    throw core::InputError(filename.location(), Describe() + ": " + e.what());
  }
  if (!linkPositions().empty()) Pose();  // check the link index now, not at the first picture
}

Eigen::Isometry3d VisualMesh::Pose() const {
  Eigen::Isometry3d X_LB = Eigen::Isometry3d::Identity();
  const double angle = rotation().norm();
  if (angle > 0.0) X_LB.linear() = Eigen::AngleAxisd(angle, rotation() / angle).toRotationMatrix();
  X_LB.translation() = translation();
  if (linkPositions().empty()) return X_LB;
  const std::size_t k = std::size_t(link());
  PLIANT_CHECK_INPUT(
      k < linkPositions().size() && linkRotations().size() == 9 * linkPositions().size(),
      link.is_set() ? link.location() : location(), Describe(), ": link ", k,
      " needs linkPositions with more than ", k, " points (got ", linkPositions().size(),
      ") and 9 rotation numbers per link (got ", linkRotations().size(), ")");
  Eigen::Isometry3d X_WL = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) X_WL.linear()(r, c) = linkRotations()[9 * k + 3 * r + c];
  }
  X_WL.translation() = linkPositions()[k];
  return X_WL * X_LB;
}

void VisualMesh::AddTo(Scene& scene) const {
  MeshInstance instance;
  instance.mesh = mesh_;
  instance.X_WB = Pose();
  instance.color = ToColor(color());
  scene.meshes.push_back(std::move(instance));
}

void VisualPlane::Init() {
  PLIANT_CHECK_INPUT(normal().norm() > 1e-12, normal.location(), Describe(),
                     ": normal must be nonzero");
  PLIANT_CHECK_INPUT(halfSize() / cellSize() <= 1000.0, cellSize.location(), Describe(),
                     ": halfSize / cellSize = ", halfSize() / cellSize(),
                     " would draw more than 2000 cells a side");
}

void VisualPlane::AddTo(Scene& scene) const {
  SupportPlane plane;
  plane.point_W = point();
  plane.normal_W = normal().normalized();
  plane.half_size = halfSize();
  plane.cell_size = cellSize();
  scene.planes.push_back(plane);
}

// ---------------------------------------------------------------------------- Snapshot

Camera* Snapshot::ResolveCamera() const {
  if (camera) return camera.get();
  const std::vector<Camera*> cameras = node()->root()->Collect<Camera>();
  PLIANT_CHECK_INPUT(cameras.size() == 1, location(), Describe(), ": ",
                     cameras.empty()
                         ? "the scene has no Camera; add one"
                         : "the scene has several cameras; choose one with camera=\"@...\"",
                     "");
  return cameras.front();
}

void Snapshot::Init() {
  PLIANT_CHECK_INPUT((width() == 0) == (height() == 0), width.location(), Describe(),
                     ": give both width and height, or neither");
  PLIANT_CHECK_INPUT(every() > 0 || !filename().empty(), filename.location(), Describe(),
                     ": filename must not be empty when every = 0");
  ResolveCamera();  // fail at init, not after the first step
  try {
    if (!renderer_) renderer_ = std::make_unique<Renderer>();
  } catch (const RenderError& e) {
    throw core::InputError(location(), Describe() + ": " + e.what());
  }
  steps_seen_ = 0;
  wrote_final_ = false;
}

void Snapshot::WriteNow(const std::string& path) {
  namespace fs = std::filesystem;
  Camera* source = ResolveCamera();
  const render::Camera cam = source->ToCamera(width(), height());
  const Scene scene = BuildScene(*node()->root(), ToColor(source->background()));
  if (fs::path(path).has_parent_path()) fs::create_directories(fs::path(path).parent_path());
  WritePng(path, renderer_->RenderColor(scene, cam));
  if (depth() != DepthOutput::none) {
    const DepthImage d = renderer_->RenderDepth(scene, cam);
    fs::path depth_path(path);
    if (depth() == DepthOutput::png16) {
      depth_path.replace_extension(".depth.png");
      WriteDepthPngMillimetres(depth_path.string(), d);
    } else {
      depth_path.replace_extension(".depth.pfm");
      WritePfm(depth_path.string(), d);
    }
  }
  written.set(written() + 1);
}

void Snapshot::OnEndStep(const core::StepContext& context) {
  ++steps_seen_;
  if (every() == 0 || steps_seen_ % every() != 0) return;
  char stem[32];
  std::snprintf(stem, sizeof(stem), "_%06lld.png", static_cast<long long>(steps_seen_));
  const std::string base = name().empty() ? "snapshot" : name();
  try {
    WriteNow((std::filesystem::path(directory()) / (base + stem)).string());
  } catch (const std::exception& e) {
    SetInvalid(e.what());  // never throw from the step loop
  }
}

void Snapshot::Cleanup() {
  if (every() != 0 || steps_seen_ == 0 || wrote_final_ || !valid()) return;
  wrote_final_ = true;
  try {
    WriteNow(filename());
  } catch (const std::exception& e) {
    SetInvalid(e.what());
  }
}

PLIANT_REGISTER_COMPONENT(Camera, "Visual",
                          "Pinhole camera (OpenCV convention) for snapshots and depth images");
PLIANT_REGISTER_COMPONENT(VisualSurface, "Visual",
                          "Surface over a state's points: smooth normals, optional colour map");
PLIANT_REGISTER_COMPONENT(VisualPoints, "Visual", "Point cloud drawn as coloured squares");
PLIANT_REGISTER_COMPONENT(VisualMarkers, "Visual", "Spheres marking targets or control points");
PLIANT_REGISTER_COMPONENT(VisualArrows, "Visual", "Forces drawn as arrows ending at their points");
PLIANT_REGISTER_COMPONENT(VisualMesh, "Visual", "Rigid triangle mesh file (assimp) at a pose");
PLIANT_REGISTER_COMPONENT(VisualPlane, "Visual", "Support plane drawn as a checkerboard");
PLIANT_REGISTER_COMPONENT(Snapshot, "Visual",
                          "Writes PNG snapshots (and depth) of the scene while it runs");

}  // namespace components
}  // namespace pliant::render
