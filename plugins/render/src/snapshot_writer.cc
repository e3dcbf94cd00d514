// The render plugin's answer to `pliant run --snapshot`: a core::SnapshotWriter, registered
// with core when the plugin is loaded, that draws every visual model from a Camera.
#include <filesystem>

#include "pliant/core/scene.h"
#include "pliant/core/snapshot.h"
#include "pliant/render/components.h"
#include "pliant/render/image_io.h"

namespace pliant::render {
namespace {

class RenderSnapshotWriter final : public core::SnapshotWriter {
 public:
  void Write(core::Scene& scene, const std::string& png_path,
             const core::SnapshotOptions& options) override {
    components::Camera* source = nullptr;
    if (!options.camera.empty()) {
      source = scene.Find<components::Camera>(options.camera);
      PLIANT_CHECK_INPUT(source != nullptr, core::SourceLocation{"--camera"}, "'",
                         options.camera, "' is not a Camera of ", scene.file());
    } else {
      const auto cameras = scene.root()->Collect<components::Camera>();
      PLIANT_CHECK_INPUT(cameras.size() == 1, core::SourceLocation{"--snapshot"}, scene.file(),
                         cameras.empty() ? " has no Camera: add one (render plugin)"
                                         : " has several cameras: choose one with --camera");
      source = cameras.front();
    }
    const render::Camera camera = source->ToCamera(options.width, options.height);
    const Scene drawn = BuildScene(*scene.root(), source->background().cast<float>());
    if (!renderer_) {
      try {
        renderer_ = std::make_unique<Renderer>();
      } catch (const RenderError& e) {
        throw core::InputError({"--snapshot"}, e.what());
      }
    }
    const auto parent = std::filesystem::path(png_path).parent_path();
    if (!parent.empty()) std::filesystem::create_directories(parent);
    WritePng(png_path, renderer_->RenderColor(drawn, camera));
  }

 private:
  std::unique_ptr<Renderer> renderer_;
};

const bool kRegistered = [] {
  core::RegisterSnapshotWriter([]() -> std::unique_ptr<core::SnapshotWriter> {
    return std::make_unique<RenderSnapshotWriter>();
  });
  return true;
}();

}  // namespace
}  // namespace pliant::render
