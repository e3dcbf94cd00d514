#include "pliant/core/animation_loops.h"

#include <algorithm>
#include <cmath>

#include "pliant/core/registry.h"
#include "pliant/core/scene.h"

namespace pliant::core {

// ---------------------------------------------------------------------------- TickList

void TickList::Build(Node& root, const std::vector<Node*>& excluded, const std::string& label) {
  root_ = &root;
  nodes_.clear();
  entries_.clear();
  std::function<void(Node&)> visit = [&](Node& n) {
    if (std::find(excluded.begin(), excluded.end(), &n) != excluded.end()) return;
    nodes_.push_back(&n);
    for (auto& c : n.components()) {
      if (dynamic_cast<AnimationLoop*>(c.get()) != nullptr) continue;
      entries_.push_back({c.get(), dynamic_cast<Solver*>(c.get()), c->path()});
    }
    for (auto& child : n.children()) visit(*child);
  };
  visit(root);
  begin_name_ = "phase " + label + "/begin";
  solve_name_ = "phase " + label + "/solve";
  end_name_ = "phase " + label + "/end";
}

void TickList::Tick(Timers& timers, const StepContext& context, double end_time) {
  for (Node* n : nodes_) n->set_time(context.time);
  {
    ScopedTimer t(timers, begin_name_);
    for (Entry& e : entries_) {
      if (!e.component->valid()) continue;
      ScopedTimer tc(timers, e.timer_name);
      e.component->OnBeginStep(context);
    }
  }
  {
    ScopedTimer t(timers, solve_name_);
    for (Entry& e : entries_) {
      if (e.solver == nullptr || !e.component->valid()) continue;
      ScopedTimer tc(timers, e.timer_name);
      e.solver->Solve(context);
    }
  }
  for (Node* n : nodes_) n->set_time(end_time);
  {
    ScopedTimer t(timers, end_name_);
    for (Entry& e : entries_) {
      if (!e.component->valid()) continue;
      ScopedTimer tc(timers, e.timer_name);
      e.component->OnEndStep(context);
    }
  }
}

// ---------------------------------------------------------------------------- Default

void DefaultAnimationLoop::Init() {
  PLIANT_CHECK_INPUT(node() != nullptr && node()->parent() == nullptr, location(), Describe(),
                     ": an animation loop must be in the root node");
  ticks_.Build(*node(), {}, "step");
}

void DefaultAnimationLoop::Step(Scene& scene, std::int64_t step) {
  const double dt = node()->context_dt();
  StepContext context{static_cast<double>(step) * dt, dt, step, node()};
  ticks_.Tick(scene.timers(), context, static_cast<double>(step + 1) * dt);
}

double DefaultAnimationLoop::TimeAfter(std::int64_t steps) const {
  return static_cast<double>(steps) * node()->context_dt();
}

PLIANT_REGISTER_COMPONENT(DefaultAnimationLoop, "AnimationLoop",
                          "One step: begin events, every solver in tree order, end events");

// ---------------------------------------------------------------------------- MultiRate

MultiRateAnimationLoop::~MultiRateAnimationLoop() { Stop(); }

void MultiRateAnimationLoop::Init() {
  PLIANT_CHECK_INPUT(node() != nullptr && node()->parent() == nullptr, location(), Describe(),
                     ": an animation loop must be in the root node");
  const auto& paths = subloops.value();
  const auto& hz = rates.value();
  PLIANT_CHECK_INPUT(!paths.empty(), location(), Describe(), ": subloops is empty");
  PLIANT_CHECK_INPUT(paths.size() == hz.size(), location(), Describe(), ": ", paths.size(),
                     " subloops but ", hz.size(), " rates (one rate per sub-loop)");
  const double max_rate = *std::max_element(hz.begin(), hz.end());
  base_dt_ = 1.0 / max_rate;
  Node& root = *node();
  PLIANT_CHECK_INPUT(!root.dt.is_set() || std::abs(root.dt.value() - base_dt_) <= 1e-12 * base_dt_,
                     root.dt.location(), Describe(), ": the root dt = ", root.dt.value(),
                     " s contradicts the fastest rate ", max_rate, " Hz (dt = ", base_dt_,
                     " s); leave dt unset with a MultiRateAnimationLoop");
  root.dt.set(base_dt_);

  subs_.assign(paths.size(), Sub{});
  std::vector<Node*> nodes;
  for (std::size_t i = 0; i < paths.size(); ++i) {
    std::string error;
    Base* target = ResolvePath(root, paths[i], &error);
    auto* n = dynamic_cast<Node*>(target);
    PLIANT_CHECK_INPUT(n != nullptr, subloops.location(), Describe(), ": sub-loop '", paths[i],
                       "' is not a node: ", target ? target->Describe() + " is a component" : error);
    PLIANT_CHECK_INPUT(n != &root, subloops.location(), Describe(), ": sub-loop '", paths[i],
                       "' is the root itself");
    for (Node* other : nodes) {
      for (Node* p = n; p != nullptr; p = p->parent())
        PLIANT_CHECK_INPUT(p != other, subloops.location(), Describe(), ": sub-loop '",
                           paths[i], "' is inside sub-loop '", other->path(), "'");
      for (Node* p = other; p != nullptr; p = p->parent())
        PLIANT_CHECK_INPUT(p != n, subloops.location(), Describe(), ": sub-loop '",
                           other->path(), "' is inside sub-loop '", paths[i], "'");
    }
    nodes.push_back(n);
    const double ratio = max_rate / hz[i];
    PLIANT_CHECK_INPUT(ratio <= 1e9, rates.location(), Describe(), ": rate ", hz[i],
                       " Hz of sub-loop '", paths[i], "' is more than 1e9 times slower than ",
                       max_rate, " Hz");
    const double every = std::round(ratio);
    PLIANT_CHECK_INPUT(std::abs(ratio - every) <= 1e-9 * ratio, rates.location(), Describe(),
                       ": rate ", hz[i], " Hz of sub-loop '", paths[i],
                       "' does not divide the fastest rate ", max_rate,
                       " Hz (their ratio must be a whole number)");
    subs_[i].node = n;
    subs_[i].every = static_cast<std::int64_t>(every);
    const double sub_dt = static_cast<double>(subs_[i].every) * base_dt_;
    PLIANT_CHECK_INPUT(!n->dt.is_set() || std::abs(n->dt.value() - sub_dt) <= 1e-12 * sub_dt,
                       n->dt.location(), Describe(), ": node '", n->path(), "' sets dt = ",
                       n->dt.value(), " s but its sub-loop runs at ", hz[i], " Hz");
    n->dt.set(sub_dt);
    subs_[i].list.Build(*n, {}, n->path());
    if (hz[i] > hz[fastest_]) fastest_ = i;
  }
  rest_.Build(root, nodes, "root");

  if (threaded.value()) {
    // Field links across the thread boundary would race: refuse them (use core::LatestValue).
    Node* fast = subs_[fastest_].node;
    auto inside = [fast](Base* object) {
      Node* n = dynamic_cast<Node*>(object);
      if (auto* c = dynamic_cast<Component*>(object)) n = c->node();
      for (; n != nullptr; n = n->parent())
        if (n == fast) return true;
      return false;
    };
    root.ForEachComponent([&](Component& c) {
      for (BaseField* f : c.fields()) {
        if (f->parent() && inside(&c) != inside(f->parent()->owner())) {
          throw InputError(f->location(),
                           StrCat(c.Describe(), ": field '", f->name(), "' links to ",
                                  f->parent()->Describe(), " across the threaded sub-loop '",
                                  fast->path(), "'; share such data through core::LatestValue"));
        }
      }
    });
  }
  UpdateOutputs();
}

void MultiRateAnimationLoop::Step(Scene& scene, std::int64_t step) {
  if (step == 0) main_start_ = std::chrono::steady_clock::now();
  const StepContext rest_context{static_cast<double>(step) * base_dt_, base_dt_, step, node()};
  {
    // Threaded: the components outside the sub-loops (pictures, monitors) may read the fast
    // sub-loop's fields; hold it between two ticks meanwhile.
    std::unique_lock<std::mutex> pause;
    if (thread_.joinable()) pause = PauseFastLoop();
    rest_.Tick(scene.timers(), rest_context, static_cast<double>(step + 1) * base_dt_);
  }
  for (std::size_t i = 0; i < subs_.size(); ++i) {
    Sub& s = subs_[i];
    if (threaded.value() && i == fastest_) continue;
    if (step % s.every != 0) continue;
    const std::int64_t k = step / s.every;
    const StepContext context{static_cast<double>(k * s.every) * base_dt_,
                              static_cast<double>(s.every) * base_dt_, k, s.node};
    s.list.Tick(scene.timers(), context, static_cast<double>((k + 1) * s.every) * base_dt_);
    s.ticks = k + 1;
  }
  if (threaded.value() && !thread_.joinable()) StartThread(scene.timers());
  UpdateOutputs();
}

void MultiRateAnimationLoop::StartThread(Timers& timers) {
  stop_ = false;
  thread_ticks_ = 0;
  thread_start_ = std::chrono::steady_clock::now();
  Sub* fast = &subs_[fastest_];
  const double dt = static_cast<double>(fast->every) * base_dt_;
  const bool realtime = pacing.value() == ThreadPacing::realtime;
  thread_ = std::thread([this, fast, dt, realtime, &timers]() {
    for (std::int64_t k = 0; !stop_.load(std::memory_order_relaxed); ++k) {
      const StepContext context{static_cast<double>(k) * dt, dt, k, fast->node};
      {
        std::lock_guard<std::mutex> lock(fast_tick_mutex_);
        fast->list.Tick(timers, context, static_cast<double>(k + 1) * dt);
      }
      thread_ticks_.store(k + 1, std::memory_order_relaxed);
      // std::mutex is not fair: a free-running loop would take it again at once.
      while (pause_requested_.load(std::memory_order_acquire) &&
             !stop_.load(std::memory_order_relaxed))
        std::this_thread::yield();
      if (realtime) {
        std::this_thread::sleep_until(thread_start_ +
                                      std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                          std::chrono::duration<double>((k + 1) * dt)));
      }
    }
  });
}

std::unique_lock<std::mutex> MultiRateAnimationLoop::PauseFastLoop() {
  pause_requested_.store(true, std::memory_order_release);
  std::unique_lock<std::mutex> lock(fast_tick_mutex_);
  pause_requested_.store(false, std::memory_order_release);
  return lock;
}

void MultiRateAnimationLoop::Stop() {
  if (thread_.joinable()) {
    stop_ = true;
    thread_.join();
    thread_seconds_ =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - thread_start_).count();
    subs_[fastest_].ticks = thread_ticks_.load();
  }
  if (!subs_.empty()) UpdateOutputs();
}

void MultiRateAnimationLoop::UpdateOutputs() {
  std::vector<int> counts;
  std::vector<double> achieved;
  const double main_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - main_start_).count();
  for (std::size_t i = 0; i < subs_.size(); ++i) {
    const bool in_thread = threaded.value() && i == fastest_;
    const std::int64_t ticks = in_thread && thread_.joinable() ? thread_ticks_.load() : subs_[i].ticks;
    counts.push_back(static_cast<int>(ticks));
    const double seconds = in_thread
                               ? (thread_.joinable() ? std::chrono::duration<double>(
                                                           std::chrono::steady_clock::now() -
                                                           thread_start_).count()
                                                     : thread_seconds_)
                               : main_seconds;
    achieved.push_back(seconds > 0 ? static_cast<double>(ticks) / seconds : 0.0);
  }
  tickCounts.set(std::move(counts));
  achievedRates.set(std::move(achieved));
}

void MultiRateAnimationLoop::Reset() {
  Stop();
  for (Sub& s : subs_) s.ticks = 0;
  thread_seconds_ = 0.0;
  UpdateOutputs();
}

void MultiRateAnimationLoop::Cleanup() { Stop(); }

double MultiRateAnimationLoop::TimeAfter(std::int64_t steps) const {
  return static_cast<double>(steps) * base_dt_;
}

PLIANT_REGISTER_COMPONENT(MultiRateAnimationLoop, "AnimationLoop",
                          "Sub-loops ticking node subtrees at their own rates (slow FEM, fast "
                          "control), with exact time bookkeeping and an optional thread");

}  // namespace pliant::core
