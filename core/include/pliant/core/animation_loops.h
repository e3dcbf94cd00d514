// Animation loops: what one scene step does.
//
// DefaultAnimationLoop: begin events, Solve of every solver (tree order), end events,
// time = (step + 1) * dt.
//
// MultiRateAnimationLoop: named sub-loops, each a node subtree ticked at its own rate, e.g.
//   <MultiRateAnimationLoop subloops="fem control" rates="50 600"/>
// One scene step is one tick of the fastest rate (dt = 1 / max(rates)); every rate must
// divide the fastest one exactly. A sub-loop due at a tick runs its begin events, solvers and
// end events for its subtree with its own dt; sub-loops due at the same tick run in the order
// listed, so a later (fast) sub-loop sees the results the earlier (slow) one just produced.
// Components outside every sub-loop tick at the fastest rate, before the sub-loops.
// Time is integer bookkeeping: a sub-loop's k-th tick starts at exactly (k * every) * dt, so it
// cannot drift whatever the number of steps (SOFA's MultiStepAnimationLoop accumulates).
// With threaded="true" the fastest sub-loop runs in its own thread (paced in real time, or
// free-running), for real-time control; default is deterministic single-threaded. Then the
// components outside every sub-loop (a Snapshot or a FieldMonitor at the root) tick while the
// fast sub-loop is held between two of its ticks, so they may read its fields; the other
// sub-loops run concurrently with it (field links across are refused at init).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "pliant/core/component.h"
#include "pliant/core/node.h"
#include "pliant/core/timers.h"

namespace pliant::core {

/// The components a loop ticks for one subtree, cached at init (the tree is fixed by then).
class TickList {
 public:
  /// Collects the subtree of `root` except the subtrees in `excluded`.
  void Build(Node& root, const std::vector<Node*>& excluded, const std::string& label);
  /// Begin events, solvers, end events, node times; skips invalid components.
  void Tick(Timers& timers, const StepContext& context, double end_time);
  Node* root() const { return root_; }

 private:
  struct Entry {
    Component* component;
    Solver* solver;  // nullptr if the component is not a solver
    std::string timer_name;
  };
  Node* root_ = nullptr;
  std::vector<Node*> nodes_;
  std::vector<Entry> entries_;
  std::string begin_name_, solve_name_, end_name_;
};

class DefaultAnimationLoop final : public Component, public AnimationLoop {
 public:
  void Init() override;
  void Step(Scene& scene, std::int64_t step) override;
  double TimeAfter(std::int64_t steps) const override;

 private:
  TickList ticks_;
};

PLIANT_ENUM(ThreadPacing, realtime, free);

class MultiRateAnimationLoop final : public Component, public AnimationLoop {
 public:
  ~MultiRateAnimationLoop() override;

  PLIANT_FIELD(std::vector<std::string>, subloops, {}, "",
               "Paths of the nodes ticked as sub-loops (relative to the root)", .required = true);
  PLIANT_FIELD(std::vector<double>, rates, {}, "Hz",
               "Rate of each sub-loop, in the order of subloops; each divides the fastest",
               .min = 0.0, .min_open = true, .required = true);
  PLIANT_FIELD(bool, threaded, false, "",
               "Run the fastest sub-loop in its own thread (real-time control); otherwise "
               "everything runs deterministically in one thread");
  PLIANT_FIELD(ThreadPacing, pacing, ThreadPacing::realtime, "",
               "Threaded mode: tick the fast sub-loop at its rate in wall-clock time "
               "(realtime) or as fast as it goes (free)");
  PLIANT_FIELD(std::vector<int>, tickCounts, {}, "",
               "Output: ticks done by each sub-loop", .kind = FieldKind::kOutput);
  PLIANT_FIELD(std::vector<double>, achievedRates, {}, "Hz",
               "Output: ticks per second of wall-clock time of each sub-loop (threaded mode: "
               "measured while the thread ran)", .kind = FieldKind::kOutput);

  void Init() override;
  void Reset() override;
  void Cleanup() override;
  void Step(Scene& scene, std::int64_t step) override;
  double TimeAfter(std::int64_t steps) const override;
  void Stop() override;

  /// Holds the threaded fast sub-loop between two of its ticks while the returned lock lives,
  /// so that the caller (the main thread) may read its fields; keep it short: the fast loop
  /// waits. Single-threaded, the lock is uncontended.
  std::unique_lock<std::mutex> PauseFastLoop();
  double base_dt() const { return base_dt_; }
  /// Base ticks per tick of sub-loop i.
  std::int64_t every(std::size_t i) const { return subs_[i].every; }

 private:
  struct Sub {
    Node* node = nullptr;
    std::int64_t every = 1;
    std::int64_t ticks = 0;
    TickList list;
  };
  void StartThread(Timers& timers);
  void UpdateOutputs();

  double base_dt_ = 0.0;
  std::vector<Sub> subs_;
  TickList rest_;
  std::size_t fastest_ = 0;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<std::int64_t> thread_ticks_{0};
  std::mutex fast_tick_mutex_;                // held by the thread during each of its ticks
  std::atomic<bool> pause_requested_{false};  // the main thread waits for fast_tick_mutex_
  std::chrono::steady_clock::time_point thread_start_, main_start_;
  double thread_seconds_ = 0.0;
};

}  // namespace pliant::core
