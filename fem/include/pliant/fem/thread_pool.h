// A small persistent pool of worker threads for the FEM step's data-parallel loops.
//
// Run(fn) calls fn(t) for t = 0 .. size()-1, t = 0 on the calling thread, and returns when all
// have finished (a fork-join). Workers spin briefly on a generation counter, then sleep on it
// (std::atomic wait/notify), so a fork-join costs ~1 us when the loops follow each other and no
// CPU when idle. Work is split by the caller in a fixed way per t, so results are deterministic
// for a given thread count. size() == 1 runs fn(0) inline (no thread is started). Inside one
// Run, Sync() is a barrier of the size() threads: a multi-phase loop (e.g. a CG iteration's
// product, reductions and updates) takes one fork-join instead of one per phase.
#pragma once

#include <atomic>
#include <thread>
#include <vector>

namespace pliant::fem {

class ThreadPool {
 public:
  /// num_threads <= 0: std::thread::hardware_concurrency().
  explicit ThreadPool(int num_threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int size() const { return size_; }

  template <class Fn>
  void Run(Fn&& fn) {
    if (size_ == 1) {
      fn(0);
      return;
    }
    auto call = [](void* f, int t) { (*static_cast<std::remove_reference_t<Fn>*>(f))(t); };
    Dispatch(call, const_cast<void*>(static_cast<const void*>(&fn)));
  }

  /// Barrier of all size() threads, called by each inside the same Run (every thread the same
  /// number of times). Spins, then yields. Writes before it are visible after it.
  void Sync() {
    if (size_ == 1) return;
    const unsigned phase = sync_phase_.load(std::memory_order_acquire);
    if (sync_count_.fetch_add(1, std::memory_order_acq_rel) == size_ - 1) {
      sync_count_.store(0, std::memory_order_relaxed);
      sync_phase_.store(phase + 1, std::memory_order_release);
      return;
    }
    SpinUntilChanged(sync_phase_, phase);
  }

  /// Splits [0, n) into size() contiguous ranges; range t is [Begin(n, t), Begin(n, t + 1)).
  int Begin(int n, int t) const { return static_cast<int>(static_cast<long>(n) * t / size_); }

 private:
  using Call = void (*)(void*, int);
  void Dispatch(Call call, void* fn);
  void Worker(int t);
  static void SpinUntilChanged(const std::atomic<unsigned>& value, unsigned old);

  int size_ = 1;
  std::vector<std::thread> workers_;
  Call call_ = nullptr;
  void* fn_ = nullptr;
  // Each on its own cache line: the workers spin on generation_ and sync_phase_.
  alignas(64) std::atomic<unsigned> generation_{0};
  alignas(64) std::atomic<int> pending_{0};
  std::atomic<int> sleepers_{0};  // workers in generation_.wait: Dispatch notifies only then
  std::atomic<bool> stop_{false};
  alignas(64) std::atomic<int> sync_count_{0};
  alignas(64) std::atomic<unsigned> sync_phase_{0};
};

}  // namespace pliant::fem
