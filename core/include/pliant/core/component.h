// Components: the objects of a scene. A component declares its fields and links
// (PLIANT_FIELD, PLIANT_LINK), is registered once in its .cc (PLIANT_REGISTER_COMPONENT), and
// takes part in the lifecycle and the animation loop through the virtual hooks below.
//
// Lifecycle (driven by Scene): parse -> links resolved -> Init (top-down) -> BwdInit
// (bottom-up) -> steps -> Reset (state fields restored, then Reset top-down) -> Cleanup.
// Bad input found in Init throws InputError. Failures during steps never throw: the component
// calls SetInvalid(reason); the loop then skips it and the runner reports it (exit code 3).
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include <Eigen/Core>

#include "pliant/core/base.h"
#include "pliant/core/link.h"

namespace pliant::core {

class Node;
struct ComponentInfo;

enum class ComponentState { kValid, kInvalid };

/// What a step hook is told: the time at the start of the step, its length, and its index.
struct StepContext {
  double time = 0.0;       ///< s, time at the start of this step of the (sub-)loop
  double dt = 0.0;         ///< s, step length of the (sub-)loop ticking this component
  std::int64_t step = 0;   ///< index of this step in the (sub-)loop, from 0
  Node* node = nullptr;    ///< root of the subtree being ticked
};

class Component : public Base {
 public:
  Component() = default;
  ~Component() override = default;

  Node* node() const { return node_; }
  std::string class_name() const override;
  std::string path() const override;
  /// The registry entry this component was created from (nullptr if made directly in C++).
  const ComponentInfo* info() const { return info_; }

  ComponentState state() const { return state_; }
  bool valid() const { return state_ == ComponentState::kValid; }
  const std::string& state_message() const { return state_message_; }
  /// Marks the component invalid with a reason; the loop stops calling it.
  void SetInvalid(std::string reason);
  /// Marks it valid again (Reset does this before calling Reset()).
  void SetValid();

  /// After links are resolved, parents first. Throw InputError for bad input.
  virtual void Init() {}
  /// After every Init, children first (e.g. a solver collecting what its subtree holds).
  virtual void BwdInit() {}
  /// After a parameter changed through the API (Scene::SetField) once initialised.
  virtual void Reinit() {}
  /// After state fields were restored to their values at the end of init.
  virtual void Reset() {}
  /// Before destruction (the scene's Cleanup).
  virtual void Cleanup() {}

  /// Called at the start and end of each step of the loop that ticks this component's node.
  virtual void OnBeginStep(const StepContext& context) {}
  virtual void OnEndStep(const StepContext& context) {}

 private:
  friend class Node;
  friend class Scene;
  friend class ComponentRegistry;
  Node* node_ = nullptr;
  const ComponentInfo* info_ = nullptr;
  ComponentState state_ = ComponentState::kValid;
  std::string state_message_;
};

/// A component that advances the physics of its node's subtree by one step (ODE solvers,
/// static solvers, the inverse QP). The loop calls Solve on each in tree order.
class Solver {
 public:
  virtual ~Solver() = default;
  virtual void Solve(const StepContext& context) = 0;
};

/// A component that owns point positions (the runner dumps these with --dump-state).
class StateContainer {
 public:
  virtual ~StateContainer() = default;
  /// #points x 3, current positions (m).
  virtual std::span<const Eigen::Vector3d> CurrentPositions() const = 0;
  /// Replaces the current positions (replaying a dumped state, `pliant render`). Returns false
  /// when this container cannot take positions from outside.
  virtual bool SetCurrentPositions(std::span<const Eigen::Vector3d> positions) { return false; }
};

class Scene;

/// The root's animation loop: decides what a scene step is.
class AnimationLoop {
 public:
  virtual ~AnimationLoop() = default;
  /// Advances the scene by one step; `step` is the number of steps done so far.
  virtual void Step(Scene& scene, std::int64_t step) = 0;
  /// Time after `steps` steps (s); exact (computed from the step count, not accumulated).
  virtual double TimeAfter(std::int64_t steps) const = 0;
  /// Stops background work (threads) before cleanup or reset.
  virtual void Stop() {}
};

}  // namespace pliant::core
