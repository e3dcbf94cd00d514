// The subcommands of the `pliant` program. Each returns the process exit code:
// 0 success, 1 comparison over tolerance, 2 bad input (scene, flag, file), 3 simulation failure.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "pliant/core/snapshot.h"

namespace CLI {
class App;
}

namespace pliant::app {

constexpr int kExitOk = 0;
constexpr int kExitMismatch = 1;
constexpr int kExitBadInput = 2;
constexpr int kExitSimulationFailure = 3;

struct RunOptions {
  std::string scene;
  long long steps = -1;      // -1: not given
  double until = -1.0;       // s; -1: not given
  double dt = -1.0;          // s; -1: the scene's
  std::vector<std::string> sets;  // "path.field=value"
  bool realtime = false;
  bool timers = false;
  std::string dump_state;
  long long dump_every = 0;  // 0: the last step only
  bool quiet = false;
  std::string snapshot;          // PNG of the last step
  long long snapshot_every = 0;  // with snapshot_dir: a PNG every K steps
  std::string snapshot_dir;
  std::string camera;            // camera component path
  std::string size;              // "WxH"
};
int Run(const RunOptions& options);

struct RenderOptions {
  std::string state;   // a --dump-state file
  std::string scene;
  std::string output = "render.png";
  long long step = -1;  // -1: the last frame
  std::string camera;
  std::string size;
};
int Render(const RenderOptions& options);

/// Parses "WxH" into options->width/height; throws InputError ("--size") otherwise.
void ParseSize(const std::string& size, core::SnapshotOptions* options);

struct CompareOptions {
  std::string reference, current;
  double tol = 1e-9;
};
int CompareState(const CompareOptions& options);

struct ComponentsOptions {
  std::string name;  // empty: list all
  bool json = false;
  bool markdown = false;
  std::vector<std::string> plugins;  // extra plugins to load
};
int Components(const ComponentsOptions& options);

/// A subcommand kept in its own file: Add*Command registers its options on `app`; main calls
/// run() when cmd->parsed(). run() returns the exit code and may throw core::InputError.
struct Subcommand {
  CLI::App* cmd = nullptr;
  std::function<int()> run;
};
Subcommand AddCalibrateCommand(CLI::App& app);  // app/calibrate_command.cc
Subcommand AddSynthCommand(CLI::App& app);      // app/synth_command.cc

}  // namespace pliant::app
