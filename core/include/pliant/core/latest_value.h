// A value handed from one sub-loop to another that may run in another thread: the producer
// publishes, the consumer fetches the latest published copy (never a half-written one).
#pragma once

#include <cstdint>
#include <mutex>
#include <utility>

namespace pliant::core {

template <typename T>
class LatestValue {
 public:
  /// Publishes a copy of `value`, copy-assigned into the slot: a producer whose values keep
  /// their sizes (Eigen vectors, std::vector) publishes without heap allocation.
  void Publish(const T& value) {
    std::lock_guard<std::mutex> lock(mutex_);
    value_ = value;
    ++version_;
  }
  /// Publishes `value` by move (the slot's old storage is freed).
  void Publish(T&& value) {
    std::lock_guard<std::mutex> lock(mutex_);
    value_ = std::move(value);
    ++version_;
  }
  /// Copies the latest value into `out` if it is newer than `*seen`; returns whether it did.
  bool FetchIfNewer(T* out, std::uint64_t* seen) const {
    std::lock_guard<std::mutex> lock(mutex_);
    if (version_ == *seen) return false;
    *out = value_;
    *seen = version_;
    return true;
  }
  std::uint64_t version() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return version_;
  }

 private:
  mutable std::mutex mutex_;
  T value_{};
  std::uint64_t version_ = 0;
};

}  // namespace pliant::core
