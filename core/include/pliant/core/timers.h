// Wall-clock timers per phase and per component, enabled by `pliant run --timers`.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <mutex>
#include <ostream>
#include <string>

namespace pliant::core {

class Timers {
 public:
  struct Entry {
    std::int64_t calls = 0;
    double total_seconds = 0.0;
  };

  bool enabled() const { return enabled_; }
  void set_enabled(bool on) { enabled_ = on; }
  void Add(const std::string& name, double seconds);
  std::map<std::string, Entry> entries() const;
  void Clear();
  /// A table: name, calls, total (ms), mean (us), share of `wall_seconds`.
  void Print(std::ostream& out, double wall_seconds) const;

 private:
  bool enabled_ = false;
  mutable std::mutex mutex_;  // the threaded multi-rate loop adds from two threads
  std::map<std::string, Entry> entries_;
};

/// Adds the time of its scope to `timers` under `name`, if timers are enabled.
class ScopedTimer {
 public:
  ScopedTimer(Timers& timers, const std::string& name)
      : timers_(timers.enabled() ? &timers : nullptr), name_(timers_ ? &name : nullptr) {
    if (timers_) start_ = std::chrono::steady_clock::now();
  }
  ~ScopedTimer() {
    if (timers_) {
      timers_->Add(*name_, std::chrono::duration<double>(std::chrono::steady_clock::now() -
                                                         start_).count());
    }
  }
  ScopedTimer(const ScopedTimer&) = delete;
  ScopedTimer& operator=(const ScopedTimer&) = delete;

 private:
  Timers* timers_;
  const std::string* name_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace pliant::core
