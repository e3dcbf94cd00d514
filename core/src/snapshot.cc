#include "pliant/core/snapshot.h"

#include <atomic>

namespace pliant::core {

namespace {
std::atomic<SnapshotWriterFactory>& Factory() {
  static std::atomic<SnapshotWriterFactory> factory{nullptr};
  return factory;
}
}  // namespace

void RegisterSnapshotWriter(SnapshotWriterFactory factory) { Factory().store(factory); }

std::unique_ptr<SnapshotWriter> CreateSnapshotWriter() {
  const SnapshotWriterFactory f = Factory().load();
  return f ? f() : nullptr;
}

}  // namespace pliant::core
