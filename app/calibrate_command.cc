// `pliant calibrate RECORDING_DIR [--scene T.xml] [--fit FIELD ...] [--out DIR] ...`: fits scene
// fields (E and nu by default) to a recording (calibration/calibrate.h, docs/calibration.md).
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include "commands.h"
#include "number_option.h"
#include "pliant/calibration/calibrate.h"
#include "pliant/calibration/recording.h"
#include "pliant/core/error.h"
#include "pliant/core/field_traits.h"
#include "pliant/fem/mesh_io.h"
#include "pliant/fem/mesh_refine.h"

namespace pliant::app {

namespace {

struct CalibrateArgs {
  std::string recording;
  std::string scene;
  std::vector<std::string> fit;
  std::vector<std::string> sets;
  std::string out;
  double alpha = calibration::CalibrationOptions{}.alpha;
  int starts = 3;
  int max_evaluations = 200;
  double xtol = calibration::NelderMeadOptions{}.xtol_abs;
  double ftol = calibration::NelderMeadOptions{}.ftol_rel;
  double merge_radius = calibration::NelderMeadOptions{}.merge_radius;
  double basin_radius = calibration::NelderMeadOptions{}.basin_radius;
  double voxel = 0.0;
  bool no_align = false;
  std::string refine_alignment = "none";
  int subdivide = 0;
  int element_order = 2;
  std::string refinement_search = "linearised";
  bool point_to_point = false;
  int refine = 4;
  int threads = 0;
  bool no_pictures = false;
  bool quiet = false;
};

// SIGINT / SIGTERM during the fit: the handler only stores (lock-free atomics are
// async-signal-safe); the search checks the flag before each evaluation, then the outputs are
// written, marked incomplete, and the exit code is 128 + the signal's number, the shell's
// convention. A second signal while stopping ends the process at once (the default action).
std::atomic<bool> g_stop{false};
std::atomic<int> g_signal{0};
static_assert(std::atomic<bool>::is_always_lock_free && std::atomic<int>::is_always_lock_free);

extern "C" void OnStopSignal(int sig) {
  if (g_stop.exchange(true)) {
    std::signal(sig, SIG_DFL);
    std::raise(sig);  // delivered once this handler returns
    return;
  }
  g_signal.store(sig);
  static constexpr char kMessage[] =
      "\ncalibrate: stopping after the current evaluation (a second signal stops at once)\n";
  (void)!write(STDERR_FILENO, kMessage, sizeof kMessage - 1);
}

// Installs OnStopSignal for SIGINT and SIGTERM while it lives.
class StopSignals {
 public:
  StopSignals() {
    struct sigaction sa {};
    sa.sa_handler = OnStopSignal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
  }
  ~StopSignals() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

 private:
  struct sigaction old_int_ = {};
  struct sigaction old_term_ = {};
};

std::string SignalName(int sig) {
  return sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : core::StrCat("signal ", sig);
}

int RunCalibrate(const CalibrateArgs& a) {
  using core::SourceLocation;
  // The numbers' ranges are checked as the flags are parsed (AddCalibrateCommand).
  calibration::CalibrationOptions o;
  for (const std::string& f : a.fit)
    o.fit.push_back(calibration::ParseFitParameter(f, SourceLocation{"--fit"}));
  for (const std::string& s : a.sets) {
    const std::size_t eq = s.find('=');
    PLIANT_CHECK_INPUT(eq != std::string::npos && eq > 0, SourceLocation{"--set"}, "'", s,
                       "' is not path.field=value");
    o.sets.emplace_back(s.substr(0, eq), s.substr(eq + 1));
  }
  if (!a.scene.empty()) {
    std::ifstream in(a.scene);
    PLIANT_CHECK_INPUT(in.good(), SourceLocation{"--scene"}, "cannot read the scene template '",
                       a.scene, "'");
    std::stringstream s;
    s << in.rdbuf();
    o.template_xml = s.str();
    o.template_name = a.scene;
    o.template_dir = std::filesystem::absolute(a.scene).parent_path().string();
  }
  o.alpha = a.alpha;
  o.optimizer.starts = a.starts;
  o.optimizer.max_evaluations = a.max_evaluations;
  o.optimizer.xtol_abs = a.xtol;
  o.optimizer.ftol_rel = a.ftol;
  o.optimizer.merge_radius = a.merge_radius;
  o.optimizer.basin_radius = a.basin_radius;
  o.filter.voxel = a.voxel;
  o.align = !a.no_align;
  if (a.refine_alignment == "none") {
    o.refine_alignment = calibration::AlignmentRefinementMode::kNone;
  } else if (a.refine_alignment == "unobserved") {
    o.refine_alignment = calibration::AlignmentRefinementMode::kUnobserved;
  } else if (a.refine_alignment == "all") {
    o.refine_alignment = calibration::AlignmentRefinementMode::kAll;
  } else {
    throw core::InputError(SourceLocation{"--refine-alignment"},
                           core::StrCat("'", a.refine_alignment,
                                        "' is not none, unobserved or all"));
  }
  o.refine = a.refine;
  o.threads = a.threads;
  o.refinement_search = a.refinement_search == "nelder-mead"
                            ? calibration::SearchMethod::kNelderMead
                            : calibration::SearchMethod::kLinearisedModel;
  o.point_to_plane = !a.point_to_point;
  o.optimizer.stop = &g_stop;
  const bool tty = isatty(STDERR_FILENO);
  if (!a.quiet) {
    o.log = [](const std::string& s) { std::cerr << "calibrate: " << s << "\n"; };
    o.on_evaluation = [tty](int start, int evaluation, double value, double best) {
      if (tty) {
        std::fprintf(stderr, "\rcalibrate: start %d  evaluation %4d  e = %.4e  best %.4e m^2 ",
                     start + 1, evaluation, value, best);
      } else if (evaluation % 20 == 0) {
        std::fprintf(stderr, "calibrate: start %d evaluation %d e = %.4e best %.4e m^2\n",
                     start + 1, evaluation, value, best);
      }
      std::fflush(stderr);
    };
  }
  calibration::Recording rec = calibration::LoadRecording(a.recording);
  const std::filesystem::path out =
      a.out.empty() ? std::filesystem::path("calibration-" +
                                            std::filesystem::absolute(a.recording)
                                                .lexically_normal()
                                                .filename()
                                                .string())
                    : std::filesystem::path(a.out);
  if (a.subdivide > 0) {
    // The recording's vertices keep their indices in the refined mesh, so its loads and
    // markers stay valid; the refined mesh is written with the outputs (calibrated.xml uses it).
    const std::size_t tets = rec.mesh.tetrahedra.size();
    rec.mesh = fem::SubdivideTetMesh(rec.mesh, a.subdivide);
    std::filesystem::create_directories(out);
    rec.mesh_file = std::filesystem::absolute(out / "object-subdivided.msh");
    fem::WriteGmshMesh(rec.mesh, rec.mesh_file);
    if (!a.quiet)
      std::cerr << "calibrate: mesh subdivided " << a.subdivide << "x: " << tets << " -> "
                << rec.mesh.tetrahedra.size() << " tetrahedra (" << rec.mesh_file.string()
                << ")\n";
  }
  calibration::CalibrationResult linear;
  const std::size_t linear_nodes = rec.mesh.points.size();
  // Quadratic: a linear fit first, then one start from its optimum (CalibrateQuadratic); the
  // scenes' loaders promote the mesh they load with the same numbering (PressSimulation checks
  // it node for node).
  const StopSignals stop_signals;
  calibration::CalibrationResult r = a.element_order == 2
                                         ? calibration::CalibrateQuadratic(rec, o, &linear)
                                         : calibration::Calibrate(rec, o);
  const int sig = g_signal.load();
  if (!r.complete && sig != 0) r.stopped_by = SignalName(sig);
  if (!a.quiet && tty) std::cerr << "\n";
  calibration::WriteCalibrationOutputs(rec, o, r, out, !a.no_pictures);
  bool solved = true;
  for (const auto& f : r.frames) solved = solved && f.solver_status == "converged";
  if (!a.quiet) {
    for (const auto& w : r.warnings) std::cerr << "calibrate: warning: " << w << "\n";
    if (a.element_order == 2) {
      std::string values;
      for (const auto& p : linear.parameters)
        values += core::StrCat(values.empty() ? "" : ", ", p.parameter.path, " = ",
                               core::FormatDouble(p.value));
      std::printf("linear pre-fit in %.1f s (%d evaluations, %.1f ms each): %s; quadratic "
                  "tetrahedra: %zu -> %zu nodes\n",
                  linear.seconds, linear.evaluations, 1e3 * linear.seconds_per_evaluation,
                  values.c_str(), linear_nodes, rec.mesh.points.size());
    }
    std::printf(
        "%s %s in %.1f s (%d evaluations, %.1f ms each, %d threads)%s\n",
        r.complete ? "calibrated" : "stopped calibrating", a.recording.c_str(), r.seconds,
        r.evaluations, 1e3 * r.seconds_per_evaluation, r.threads,
        r.complete ? "" : core::StrCat(" by ", r.stopped_by, ": the best point so far").c_str());
    for (const auto& p : r.parameters) {
      // A parameter the data cannot pin down, or one at a search bound, says why.
      const std::string flag = !p.identifiable ? "  (NOT IDENTIFIABLE: " + p.note + ")"
                               : p.at_bound    ? "  (" + p.note + ")"
                                               : "";
      std::printf("  %-28s = %.6g +- %.3g%s\n", p.parameter.path.c_str(), p.value, p.sigma,
                  flag.c_str());
      if (std::isfinite(p.sigma)) {
        char shift[64] = ", discretisation not estimated";
        if (std::isfinite(p.systematic))
          std::snprintf(shift, sizeof shift, ", discretisation %+.3g", p.systematic);
        const std::string sys = shift;
        std::printf("  %-28s   95 %%: %.4g .. %.4g (noise %.3g, blocks %.3g%s)\n", "",
                    p.interval_low, p.interval_high, p.sigma_noise, p.sigma_blocks, sys.c_str());
        if (p.profiled)
          std::printf("  %-28s   statistical 95 %% from the profile along nu: %.4g .. %.4g\n",
                      "", p.profile_low, p.profile_high);
      }
    }
    if (r.nu_profile.computed) {
      const auto& np = r.nu_profile;
      std::printf("  profile along nu (profile-nu.png): within the 95 %% threshold for nu in "
                  "%.3f%s .. %.3f%s, %.2f wide: %s\n",
                  np.low, np.low_open ? " (bound)" : "", np.high, np.high_open ? " (bound)" : "",
                  np.extent(),
                  np.extent() > calibration::kNuValleyWidth ? "a valley, nu is not pinned down by this recording"
                                     : "nu is identifiable");
    }
    std::printf("  rms residual %.3f mm, noise %.3f mm; outputs in %s\n",
                1e3 * r.rms_residual, 1e3 * r.noise_sigma, out.string().c_str());
  }
  if (sig != 0) return 128 + sig;  // result.json says whether the fit had finished
  if (!solved) {
    std::cerr << "calibrate: error: the simulation did not converge at the optimum for some "
                 "frame (see result.json frames[].solver_status)\n";
    return kExitSimulationFailure;
  }
  return kExitOk;
}

}  // namespace

Subcommand AddCalibrateCommand(CLI::App& app) {
  auto args = std::make_shared<CalibrateArgs>();
  CLI::App* cmd = app.add_subcommand(
      "calibrate",
      "Fit scene fields (default: Young's modulus and Poisson's ratio) to a recording "
      "(spec/recording-v1.md) by Nelder-Mead on eq. (4) of Ficuciello et al.");
  cmd->footer(
      "Exit codes: 0 ok; 2 bad input; 3 the simulation did not converge at the optimum; 130 / "
      "143 stopped by SIGINT / SIGTERM (the current evaluation finishes, then result.json says "
      "\"complete\": false with the best point so far; a second signal stops at once).");
  cmd->add_option("recording", args->recording, "Recording directory")->required();
  cmd->add_option("--scene", args->scene,
                  "Template scene (default: the built-in calibration/data/press.xml)");
  cmd->add_option("--fit", args->fit,
                  "Field to fit, path.field[:lower:upper[:log|lin]] (repeatable; default "
                  "object/fem.youngModulus and object/fem.poissonRatio)");
  cmd->add_option("--set", args->sets,
                  "Fix another template field, path.field=value (repeatable), e.g. "
                  "object/spread.radius=0 for a point load");
  cmd->add_option("--out", args->out, "Output directory (default: calibration-<recording>)");
  AddNumberOption(cmd, "--alpha", args->alpha, "Weight of the cloud-to-model term of eq. (4)",
                  AtLeast(0))
      ->capture_default_str();
  AddNumberOption(cmd, "--starts", args->starts, "Starting simplexes", Between(1, 50));
  AddNumberOption(cmd, "--max-evals", args->max_evaluations, "Objective calls per start at most",
                  AtLeast(3));
  AddNumberOption(cmd, "--xtol", args->xtol, "Stop when a step is below this (unit-cube units)",
                  {.min = 0, .max = 1, .min_open = true, .max_open = true})
      ->capture_default_str();
  AddNumberOption(cmd, "--ftol", args->ftol, "Stop when e changes by less than this fraction",
                  Between(0, 1, /*max_open=*/true))
      ->capture_default_str();
  AddNumberOption(cmd, "--merge-radius", args->merge_radius,
                  "Stop a start that comes this near (unit cube) an earlier start's end, no "
                  "better (0 with --basin-radius 0: run every start to convergence)",
                  Between(0, 1, /*max_open=*/true))
      ->capture_default_str();
  AddNumberOption(cmd, "--basin-radius", args->basin_radius,
                  "Within this (unit cube) of an earlier start's end, no better, test for a "
                  "hill between the two (objective on the segment) and stop the start if "
                  "there is none (0: no test)",
                  Between(0, 1, /*max_open=*/true))
      ->capture_default_str();
  AddNumberOption(cmd, "--voxel", args->voxel,
                  "Voxel-grid downsampling of the clouds (m, 0: none)", AtLeast(0));
  AddNumberOption(cmd, "--refine", args->refine,
                  "X_V: visible surface subdivided k times (1: the visible vertices, the paper)",
                  Between(1, 16));
  cmd->add_flag("--point-to-point", args->point_to_point,
                "Eq. (4) between point sets, as the paper (default: to surfaces: point to plane "
                "along the model's facets, and cloud point to simulated surface)");
  cmd->add_flag("--no-align", args->no_align, "Trust the recording's registration (no ICP)");
  AddNumberOption(cmd, "--subdivide", args->subdivide,
                  "Refine the recording's mesh N times (each tetrahedron into 8) before fitting: "
                  "linear tetrahedra on a coarse mesh are too stiff",
                  Between(0, 2));
  AddNumberOption(cmd, "--element-order", args->element_order,
                  "2 (default): quadratic (10-node) tetrahedra on the recording's mesh, which do "
                  "not lock on a coarse mesh: a linear fit, then the quadratic one from its "
                  "optimum, whose shift from the linear one is the discretisation estimate; "
                  "1: linear tetrahedra only (faster, biased on coarse meshes, no "
                  "discretisation estimate; see docs/calibration.md)",
                  Between(1, 2))
      ->capture_default_str();
  cmd->add_option("--refinement-search", args->refinement_search,
                  "The search of --element-order 2's quadratic stage: 'linearised' (default: "
                  "trust region over the linearised shapes, n + 1 solves per iteration) or "
                  "'nelder-mead' (over the real error)")
      ->check(CLI::IsMember({"linearised", "nelder-mead"}))
      ->capture_default_str();
  cmd->add_option("--refine-alignment", args->refine_alignment,
                  "After the first fit, refine the alignment on all frames and refit: "
                  "'unobserved' only along the motions the rest cloud leaves undetermined (a "
                  "cylinder's rotation about its axis), 'all' in every direction; both can "
                  "absorb model error; 'none' (default)");
  AddNumberOption(cmd, "--threads", args->threads,
                  "Threads over the loaded frames (0: one per core); the result does not "
                  "depend on it",
                  Between(0, 256));
  cmd->add_flag("--no-pictures", args->no_pictures, "Do not render the per-frame pictures");
  cmd->add_flag("--quiet", args->quiet, "No progress and no summary");
  return {cmd, [args] { return RunCalibrate(*args); }};
}

}  // namespace pliant::app
