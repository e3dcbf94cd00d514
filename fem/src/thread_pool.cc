#include "pliant/fem/thread_pool.h"

#include <algorithm>

namespace pliant::fem {
namespace {
inline void CpuRelax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#endif
}
constexpr int kSpins = 4000;  // a few us of spinning, then yield / sleep
// Inside a Run the partner is normally a few us away: yielding early hands the core to another
// process for a whole time slice at every barrier (seen: 2 threads 10x slower beside one busy
// process). Yield only after ~1 ms.
constexpr int kSyncSpins = 256;
}  // namespace

ThreadPool::ThreadPool(int num_threads) {
  if (num_threads <= 0) num_threads = static_cast<int>(std::thread::hardware_concurrency());
  size_ = std::max(1, num_threads);
  workers_.reserve(size_ - 1);
  for (int t = 1; t < size_; ++t) workers_.emplace_back([this, t] { Worker(t); });
}

ThreadPool::~ThreadPool() {
  stop_.store(true, std::memory_order_release);
  generation_.fetch_add(1, std::memory_order_acq_rel);
  generation_.notify_all();
  for (std::thread& w : workers_) w.join();
}

void ThreadPool::SpinUntilChanged(const std::atomic<unsigned>& value, unsigned old) {
  for (int spin = 0; value.load(std::memory_order_acquire) == old; ++spin) {
    if (spin < kSyncSpins) {
      CpuRelax();
    } else {
      std::this_thread::yield();
    }
  }
}

void ThreadPool::Dispatch(Call call, void* fn) {
  call_ = call;
  fn_ = fn;
  pending_.store(size_ - 1, std::memory_order_relaxed);
  // seq_cst increment, then the sleepers load; a worker increments sleepers_ before it checks
  // generation_ again and waits: one of the two sees the other, so no wake-up is lost, and
  // the futex call is made only when a worker sleeps (not between back-to-back loops).
  generation_.fetch_add(1, std::memory_order_seq_cst);
  if (sleepers_.load(std::memory_order_seq_cst) > 0) generation_.notify_all();
  call(fn, 0);
  for (int spin = 0; pending_.load(std::memory_order_acquire) != 0; ++spin) {
    if (spin < kSyncSpins) {
      CpuRelax();
    } else {
      std::this_thread::yield();
    }
  }
}

void ThreadPool::Worker(int t) {
  // The generation at construction (no Run yet), not a fresh load: a worker that starts late
  // would otherwise take the first Run's generation as already seen and never run it, and the
  // caller would wait for it forever (seen under load).
  unsigned seen = 0;
  for (;;) {
    unsigned now = generation_.load(std::memory_order_acquire);
    for (int spin = 0; now == seen && spin < kSpins; ++spin) {
      CpuRelax();
      now = generation_.load(std::memory_order_acquire);
    }
    if (now == seen) {
      sleepers_.fetch_add(1, std::memory_order_seq_cst);
      if (generation_.load(std::memory_order_seq_cst) == seen) generation_.wait(seen);
      sleepers_.fetch_sub(1, std::memory_order_seq_cst);
      continue;
    }
    seen = now;
    if (stop_.load(std::memory_order_acquire)) return;
    call_(fn_, t);
    pending_.fetch_sub(1, std::memory_order_acq_rel);
  }
}

}  // namespace pliant::fem
