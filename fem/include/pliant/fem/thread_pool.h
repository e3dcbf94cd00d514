// A small persistent pool of worker threads for the FEM step's data-parallel loops.
//
// Run(fn) calls fn(t) for t = 0 .. size()-1, t = 0 on the calling thread, and returns when all
// have finished (a fork-join). Workers spin briefly on a generation counter, then sleep on it
// (std::atomic wait/notify), so a fork-join costs ~1 us when the loops follow each other and no
// CPU when idle. Work is split by the caller in a fixed way per t, so results are deterministic
// for a given thread count. size() == 1 runs fn(0) inline (no thread is started).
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

  /// Splits [0, n) into size() contiguous ranges; range t is [Begin(n, t), Begin(n, t + 1)).
  int Begin(int n, int t) const { return static_cast<int>(static_cast<long>(n) * t / size_); }

 private:
  using Call = void (*)(void*, int);
  void Dispatch(Call call, void* fn);
  void Worker(int t);

  int size_ = 1;
  std::vector<std::thread> workers_;
  Call call_ = nullptr;
  void* fn_ = nullptr;
  std::atomic<unsigned> generation_{0};
  std::atomic<int> pending_{0};
  std::atomic<bool> stop_{false};
};

}  // namespace pliant::fem
