// `pliant run` and `pliant compare-state`.
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <cstdio>
#include <iostream>
#include <mutex>
#include <thread>

#include "commands.h"
#include "pliant/core/animation_loops.h"
#include "pliant/core/plugin.h"
#include "pliant/core/scene.h"
#include "pliant/core/snapshot.h"
#include "pliant/core/state_io.h"

namespace pliant::app {

namespace {

using core::InputError;
using core::SourceLocation;
using core::StrCat;

void ApplySets(core::Scene& scene, const RunOptions& o) {
  if (o.dt > 0) scene.SetField("dt", core::FormatDouble(o.dt), {"--dt"});
  for (const std::string& s : o.sets) {
    const std::size_t eq = s.find('=');
    PLIANT_CHECK_INPUT(eq != std::string::npos && eq > 0, SourceLocation{"--set"}, "'", s,
                       "' is not path.field=value");
    try {
      scene.SetField(s.substr(0, eq), s.substr(eq + 1), {"--set"});
    } catch (const InputError& e) {
      throw InputError({"--set"}, StrCat("'", s, "': ", e.message()));
    }
  }
}

class Progress {
 public:
  Progress(bool enabled, long long total) : enabled_(enabled && isatty(STDOUT_FILENO)), total_(total) {}
  void Update(long long done, double time) {
    if (!enabled_ || total_ <= 0) return;
    const int percent = static_cast<int>(100 * done / total_);
    if (percent == last_ && done != total_) return;
    last_ = percent;
    const int width = 40, filled = width * percent / 100;
    std::printf("\r[%s%s] %3d%%  step %lld/%lld  t = %.4g s", std::string(filled, '#').c_str(),
                std::string(width - filled, '.').c_str(), percent, done, total_, time);
    if (done == total_) std::printf("\n");
    std::fflush(stdout);
  }

 private:
  bool enabled_;
  long long total_;
  int last_ = -1;
};

void ReportInvalid(const std::vector<core::Component*>& invalid) {
  for (const core::Component* c : invalid) {
    std::cerr << core::FormatDiagnostic(c->location(),
                                        StrCat(c->Describe(), " is invalid: ", c->state_message()))
              << "\n";
  }
}

}  // namespace

void ParseSize(const std::string& size, core::SnapshotOptions* options) {
  const std::size_t x = size.find('x');
  int w = 0, h = 0;
  const bool ok = x != std::string::npos && core::ParseInt(size.substr(0, x), &w).empty() &&
                  core::ParseInt(size.substr(x + 1), &h).empty() && w > 0 && h > 0 &&
                  w <= 16384 && h <= 16384;
  PLIANT_CHECK_INPUT(ok, SourceLocation{"--size"}, "'", size,
                     "' is not WxH with 1 <= W, H <= 16384 (e.g. 640x480)");
  options->width = w;
  options->height = h;
}

namespace {

// Parses --size and loads the rendering plugin when a snapshot is asked for.
std::unique_ptr<core::SnapshotWriter> MakeSnapshotWriter(const RunOptions& o,
                                                         core::SnapshotOptions* options) {
  const bool wanted = !o.snapshot.empty() || !o.snapshot_dir.empty();
  PLIANT_CHECK_INPUT(o.snapshot_dir.empty() == (o.snapshot_every == 0), SourceLocation{"--snapshot-every"},
                     "--snapshot-every and --snapshot-dir go together");
  if (!wanted) {
    PLIANT_CHECK_INPUT(o.camera.empty() && o.size.empty(), SourceLocation{"--camera"},
                       "--camera and --size need --snapshot or --snapshot-dir");
    return nullptr;
  }
  options->camera = o.camera;
  if (!o.size.empty()) ParseSize(o.size, options);
  core::LoadPlugin("render", {"--snapshot"});
  auto writer = core::CreateSnapshotWriter();
  PLIANT_CHECK_INPUT(writer != nullptr, SourceLocation{"--snapshot"},
                     "the render plugin did not register a snapshot writer");
  if (!o.snapshot_dir.empty()) std::filesystem::create_directories(o.snapshot_dir);
  return writer;
}

}  // namespace

// MultiRateAnimationLoop's threaded fast loop writes its fields between the main thread's
// steps: the runner holds it while it reads the scene (snapshots, state dumps).
std::unique_lock<std::mutex> HoldFastLoop(core::Scene& scene) {
  if (auto* loop = dynamic_cast<core::MultiRateAnimationLoop*>(&scene.loop()))
    return loop->PauseFastLoop();
  return {};
}

int Run(const RunOptions& o) {
  core::SnapshotOptions snapshot_options;
  auto snapshots = MakeSnapshotWriter(o, &snapshot_options);
  auto scene = core::Scene::LoadFile(o.scene);
  ApplySets(*scene, o);
  scene->timers().set_enabled(o.timers);
  scene->Init();
  if (const auto invalid = scene->InvalidComponents(); !invalid.empty()) {
    ReportInvalid(invalid);
    return kExitSimulationFailure;
  }

  const double dt = scene->loop().TimeAfter(1);
  long long total = o.steps >= 0 ? o.steps : 1;
  if (o.until >= 0) {
    total = static_cast<long long>(std::ceil(o.until / dt - 1e-9));
  }
  core::StateDump dump;
  dump.scene = o.scene;
  Progress progress(!o.quiet, total);
  const auto start = std::chrono::steady_clock::now();
  int status = kExitOk;
  long long done = 0;
  for (; done < total; ++done) {
    const core::StepStatus step = scene->Step();
    if (o.realtime) {
      std::this_thread::sleep_until(start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                std::chrono::duration<double>(scene->time())));
    }
    progress.Update(done + 1, scene->time());
    if (snapshots && o.snapshot_every > 0 && (done + 1) % o.snapshot_every == 0) {
      char name[64];
      std::snprintf(name, sizeof(name), "step_%06lld.png", done + 1);
      const auto hold = HoldFastLoop(*scene);
      snapshots->Write(*scene, (std::filesystem::path(o.snapshot_dir) / name).string(),
                       snapshot_options);
    }
    if (!o.dump_state.empty() && o.dump_every > 0 && (done + 1) % o.dump_every == 0) {
      const auto hold = HoldFastLoop(*scene);
      dump.frames.push_back(core::CaptureState(*scene));
    }
    if (!step.ok) {
      std::cerr << "pliant: simulation failed at step " << done + 1 << " (t = " << scene->time()
                << " s)\n";
      ReportInvalid(step.invalid);
      status = kExitSimulationFailure;
      ++done;
      break;
    }
  }
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  scene->loop().Stop();
  if (!o.dump_state.empty()) {
    if (dump.frames.empty() || dump.frames.back().step != scene->step_count()) {
      dump.frames.push_back(core::CaptureState(*scene));
    }
    core::WriteStateDump(dump, o.dump_state);
  }
  if (snapshots && !o.snapshot.empty()) snapshots->Write(*scene, o.snapshot, snapshot_options);
  if (!o.quiet) {
    std::printf("%s: %lld steps, t = %.6g s, wall %.3f s, %.1f steps/s\n", o.scene.c_str(), done,
                scene->time(), wall, wall > 0 ? done / wall : 0.0);
    if (auto* loop = dynamic_cast<core::Component*>(&scene->loop())) {
      for (const core::BaseField* f : loop->fields()) {
        if (f->options().kind == core::FieldKind::kOutput) {
          std::printf("  %s.%s = %s %s\n", loop->name().c_str(), f->name().c_str(),
                      f->ValueString().c_str(), f->units().c_str());
        }
      }
    }
    if (o.timers) scene->timers().Print(std::cout, wall);
    if (!o.dump_state.empty()) std::printf("state written to %s\n", o.dump_state.c_str());
  }
  scene->Cleanup();
  return status;
}

int CompareState(const CompareOptions& o) {
  const core::StateDump reference = core::ReadStateDump(o.reference);
  const core::StateDump current = core::ReadStateDump(o.current);
  const core::StateComparison c = core::CompareStates(reference, current);
  for (const std::string& m : c.mismatches) std::cerr << "mismatch: " << m << "\n";
  std::printf("compared %lld coordinates: max |diff| = %.6g (at %s), rms = %.6g, tol = %.6g\n",
              static_cast<long long>(c.dofs), c.max_abs, c.worst.empty() ? "-" : c.worst.c_str(),
              c.rms, o.tol);
  if (!c.mismatches.empty() || c.dofs == 0) return kExitMismatch;
  if (c.max_abs > o.tol) {
    std::printf("FAILED: max |diff| %.6g > tol %.6g\n", c.max_abs, o.tol);
    return kExitMismatch;
  }
  std::printf("OK\n");
  return kExitOk;
}

}  // namespace pliant::app
