// pliant: the headless runner and tools.
#include <CLI/CLI.hpp>

#include <iostream>
#include <vector>

#include "commands.h"
#include "number_option.h"
#include "pliant/core/error.h"
#include "pliant/core/plugin.h"

int main(int argc, char** argv) {
  using namespace pliant::app;
  CLI::App app{"Pliant: FEM simulation and control of soft objects with robot hands"};
  app.require_subcommand(1);
  // Scenes name plugins by name only; this lets them name a library file (plugin.h: trust).
  bool allow_plugin_paths = false;
  auto add_allow_plugin_path = [&](CLI::App* cmd) {
    cmd->add_flag("--allow-plugin-path", allow_plugin_paths,
                  "Let the scene's <RequiredPlugin> name a library file by path (runs its code; "
                  "only for scenes you trust); also PLIANT_ALLOW_PLUGIN_PATHS=1");
  };

  RunOptions run;
  auto* run_cmd = app.add_subcommand("run", "Run a scene headless");
  run_cmd->add_option("scene", run.scene, "Scene XML file")->required();
  auto* steps = AddNumberOption(run_cmd, "--steps", run.steps, "Number of steps", AtLeast(0));
  AddNumberOption(run_cmd, "--until", run.until, "Run until this simulated time (s)", AtLeast(0))
      ->excludes(steps);
  AddNumberOption(run_cmd, "--dt", run.dt, "Override the root time step (s)", Above(0));
  run_cmd->add_option("--set", run.sets, "Set a field before init: path.field=value (repeatable)");
  run_cmd->add_flag("--realtime", run.realtime, "Pace steps to wall-clock time");
  run_cmd->add_flag("--timers", run.timers, "Print time per phase and per component at the end");
  run_cmd->add_option("--dump-state", run.dump_state,
                      "Write positions of every state container (.json or .csv)");
  AddNumberOption(run_cmd, "--dump-every", run.dump_every,
                  "With --dump-state: a frame every K steps (and the last); 0: last only",
                  AtLeast(0));
  run_cmd->add_flag("--quiet,-q", run.quiet, "Print nothing but errors");
  run_cmd->add_option("--snapshot", run.snapshot, "Render the last step to this PNG (render plugin)");
  AddNumberOption(run_cmd, "--snapshot-every", run.snapshot_every,
                  "With --snapshot-dir: render every K steps", Above(0));
  run_cmd->add_option("--snapshot-dir", run.snapshot_dir,
                      "Folder for --snapshot-every images (step_000100.png, ...)");
  run_cmd->add_option("--camera", run.camera, "Camera component to render from (path)");
  run_cmd->add_option("--size", run.size, "Image size WxH in pixels (default: the camera's)");
  add_allow_plugin_path(run_cmd);

  CompareOptions compare;
  auto* cmp_cmd = app.add_subcommand("compare-state", "Compare two state dumps");
  cmp_cmd->add_option("reference", compare.reference, "Reference dump")->required();
  cmp_cmd->add_option("current", compare.current, "Current dump")->required();
  AddNumberOption(cmp_cmd, "--tol", compare.tol, "Largest allowed |difference| per coordinate",
                  AtLeast(0));

  RenderOptions render;
  auto* render_cmd = app.add_subcommand("render", "Draw a dumped state through a scene's camera");
  render_cmd->add_option("state", render.state, "A --dump-state file (.json or .csv)")->required();
  render_cmd->add_option("--scene", render.scene, "The scene the state came from")->required();
  render_cmd->add_option("--output,-o", render.output, "PNG written (default render.png)");
  AddNumberOption(render_cmd, "--step", render.step, "Frame to draw (default: the last)",
                  AtLeast(0));
  render_cmd->add_option("--camera", render.camera, "Camera component to render from (path)");
  render_cmd->add_option("--size", render.size, "Image size WxH in pixels");
  add_allow_plugin_path(render_cmd);

  ComponentsOptions components;
  auto* comp_cmd = app.add_subcommand(
      "components", "List registered components (every plugin found is loaded), or show one");
  comp_cmd->add_option("name", components.name, "Component class name");
  comp_cmd->add_flag("--json", components.json, "Machine-readable output");
  comp_cmd->add_flag("--markdown", components.markdown, "The component reference page");
  comp_cmd->add_option("--plugin", components.plugins, "Also load this plugin (repeatable)");

  std::vector<Subcommand> more;
#ifdef PLIANT_APP_HAS_CALIBRATE
  more.push_back(AddCalibrateCommand(app));
  add_allow_plugin_path(more.back().cmd);  // --scene is a template scene
#endif
#ifdef PLIANT_APP_HAS_SYNTH
  more.push_back(AddSynthCommand(app));
#endif

  AssertNumberOptionsChecked(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "pliant: error: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const pliant::core::InputError& e) {  // a bad number (AddNumberOption)
    std::cerr << e.what() << "\n";
    return kExitBadInput;
  }
  if (allow_plugin_paths) pliant::core::AllowPluginPaths(true);
  try {
    if (run_cmd->parsed()) return Run(run);
    if (cmp_cmd->parsed()) return CompareState(compare);
    if (render_cmd->parsed()) return Render(render);
    if (comp_cmd->parsed()) return Components(components);
    for (const Subcommand& sub : more) {
      if (sub.cmd->parsed()) return sub.run();
    }
  } catch (const pliant::core::InputError& e) {
    std::cerr << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "pliant: internal error: " << e.what() << "\n";
    return kExitSimulationFailure;
  }
  return kExitBadInput;
}
