// A scene: the node tree loaded from XML (or built in C++), its animation loop and its
// lifecycle. This is the C++ API the runner uses, usable without the runner:
//
//   auto scene = pliant::core::Scene::LoadFile("scenes/engine/oscillators.xml");
//   scene->SetField("object/spring.stiffness", "20");
//   scene->Init();
//   for (int i = 0; i < 100; ++i) scene->Step();
//   double x = scene->FindField("object/spring.positions")->...;
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "pliant/core/component.h"
#include "pliant/core/node.h"
#include "pliant/core/timers.h"

namespace pliant::core {

/// What a step reports: whether every component is still valid, and which are not.
struct StepStatus {
  bool ok = true;
  std::vector<Component*> invalid;  ///< components that are invalid after the step
};

class Scene {
 public:
  /// An empty scene with a root node (for building in C++).
  Scene();
  ~Scene();
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;

  /// Parses a scene file (includes resolved relative to it, plugins loaded). Throws InputError
  /// with file:line for any error in the file. The scene is not initialised yet.
  static std::unique_ptr<Scene> LoadFile(const std::string& path);
  /// Parses XML text; `virtual_file` names it in messages, includes resolve from `base_dir`.
  static std::unique_ptr<Scene> LoadString(std::string_view xml,
                                           const std::string& virtual_file = "<string>",
                                           const std::string& base_dir = ".");

  Node* root() const { return root_.get(); }
  /// The file the scene came from ("" if built in C++).
  const std::string& file() const { return file_; }

  /// Resolves links, then Init (top-down), BwdInit (bottom-up), and snapshots the state fields.
  /// Throws InputError on bad links, missing required fields or bad values.
  void Init();
  bool initialized() const { return initialized_; }

  /// One step of the animation loop (an implicit DefaultAnimationLoop if the root has none).
  StepStatus Step();
  /// Restores every state field to its value after Init, time to 0, and calls Reset.
  void Reset();
  /// Stops the loop's threads and calls Cleanup on every component (also done by ~Scene).
  void Cleanup();

  std::int64_t step_count() const { return step_count_; }
  double time() const;
  AnimationLoop& loop();

  /// Field by path: "object/fem.youngModulus", "/object/fem.youngModulus", "object.dt",
  /// "dt" (a root node field). Throws InputError naming what was not found.
  BaseField* FindField(std::string_view path) const;
  /// Parses and sets a field; once initialised, calls Reinit on its component.
  void SetField(std::string_view path, std::string_view value,
                const SourceLocation& location = {});
  /// The node or component at a path ("/object/fem", "object"), or nullptr.
  Base* FindObject(std::string_view path) const;
  template <typename T>
  T* Find(std::string_view path) const {
    return dynamic_cast<T*>(FindObject(path));
  }

  /// Every component of the tree that is invalid now.
  std::vector<Component*> InvalidComponents() const;
  Timers& timers() { return timers_; }

 private:
  void ResolveLinks();
  std::unique_ptr<Node> root_;
  std::string file_;
  bool initialized_ = false;
  std::int64_t step_count_ = 0;
  AnimationLoop* loop_ = nullptr;
  std::unique_ptr<Component> implicit_loop_;
  Timers timers_;
};

/// Resolves a link path (without '@') from `from` (the node the linking object lives in).
/// Returns the node or component, or nullptr with `*error` saying which part was not found.
Base* ResolvePath(Node& from, std::string_view path, std::string* error);

}  // namespace pliant::core
