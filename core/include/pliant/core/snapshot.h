// The hook through which `pliant run --snapshot` renders a scene without the runner linking a
// renderer: a rendering plugin (plugins/render) registers a SnapshotWriter factory when it is
// loaded; the runner loads that plugin on demand and asks for a writer.
#pragma once

#include <memory>
#include <string>

namespace pliant::core {

class Scene;

struct SnapshotOptions {
  std::string camera;  ///< path of the camera component; empty: the scene's only camera
  int width = 0;       ///< pixels; 0: the camera's own size
  int height = 0;
};

class SnapshotWriter {
 public:
  virtual ~SnapshotWriter() = default;
  /// Renders the scene's current state to a PNG file. Throws InputError on bad options
  /// (unknown camera, no camera) or when the file cannot be written.
  virtual void Write(Scene& scene, const std::string& png_path,
                     const SnapshotOptions& options) = 0;
};

using SnapshotWriterFactory = std::unique_ptr<SnapshotWriter> (*)();

/// Called by a rendering plugin (once, when loaded).
void RegisterSnapshotWriter(SnapshotWriterFactory factory);
/// A writer from the registered factory, or nullptr when no rendering plugin is loaded.
std::unique_ptr<SnapshotWriter> CreateSnapshotWriter();

}  // namespace pliant::core
