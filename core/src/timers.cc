#include "pliant/core/timers.h"

#include <algorithm>
#include <cstdio>
#include <vector>

namespace pliant::core {

void Timers::Add(const std::string& name, double seconds) {
  std::lock_guard<std::mutex> lock(mutex_);
  Entry& e = entries_[name];
  ++e.calls;
  e.total_seconds += seconds;
}

std::map<std::string, Timers::Entry> Timers::entries() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return entries_;
}

void Timers::Clear() {
  std::lock_guard<std::mutex> lock(mutex_);
  entries_.clear();
}

void Timers::Print(std::ostream& out, double wall_seconds) const {
  const auto all = entries();
  std::size_t width = 10;
  for (const auto& [name, e] : all) width = std::max(width, name.size());
  char line[512];
  std::snprintf(line, sizeof(line), "%-*s %10s %12s %12s %7s\n", static_cast<int>(width),
                "timer", "calls", "total ms", "mean us", "share");
  out << line;
  for (const auto& [name, e] : all) {
    std::snprintf(line, sizeof(line), "%-*s %10lld %12.3f %12.3f %6.1f%%\n",
                  static_cast<int>(width), name.c_str(), static_cast<long long>(e.calls),
                  e.total_seconds * 1e3, e.calls ? e.total_seconds / e.calls * 1e6 : 0.0,
                  wall_seconds > 0 ? 100.0 * e.total_seconds / wall_seconds : 0.0);
    out << line;
  }
}

}  // namespace pliant::core
