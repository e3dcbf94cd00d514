// `pliant synth --out DIR [--seed N] [--E PA] [--nu NU] [--noise M] [--force N] [--frames K]
// [--config synth.json] ...`: writes a synthetic recording (recording-v1) from known parameters
// and its truth beside it (calibration/synth.h, docs/recordings.md).
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <utility>
#include <vector>

#include "commands.h"
#include "number_option.h"
#include "pliant/calibration/synth.h"
#include "pliant/core/error.h"
#include "pliant/fem/tetrahedron_fem.h"

namespace pliant::app {

namespace {

struct SynthArgs {
  std::string out;
  std::string config;
  std::string mesh;
  std::string method;
  std::string material;
  // Flags override the config; NaN / -1: not given.
  double young_modulus = NAN, poisson_ratio = NAN, noise = NAN, force = NAN, element_size = NAN;
  double quantisation = NAN, outliers = NAN, density = NAN, distance = NAN;
  double misregistration_mm = NAN, misregistration_deg = NAN;
  long long seed = -1;
  int frames = -1;
  int element_order = -1;
  bool gravity = false;
  bool quiet = false;
};

int RunSynth(const SynthArgs& a) {
  using core::SourceLocation;
  calibration::SynthOptions o;
  if (!a.config.empty()) calibration::ReadSynthConfig(a.config, &o);
  auto set = [](double flag, double* field) {
    if (!std::isnan(flag)) *field = flag;
  };
  set(a.young_modulus, &o.young_modulus);
  set(a.poisson_ratio, &o.poisson_ratio);
  set(a.noise, &o.noise_at_0_6m);
  set(a.element_size, &o.element_size);
  set(a.quantisation, &o.quantisation);
  set(a.outliers, &o.outlier_fraction);
  set(a.density, &o.density);
  set(a.distance, &o.camera_distance);
  set(a.misregistration_mm, &o.misregistration_mm);
  set(a.misregistration_deg, &o.misregistration_deg);
  if (a.gravity) o.gravity = true;
  if (a.element_order != -1) o.element_order = a.element_order;
  if (!a.mesh.empty()) {
    PLIANT_CHECK_INPUT(std::filesystem::is_regular_file(a.mesh), SourceLocation{"--mesh"},
                       "mesh file '", a.mesh, "' does not exist");
    o.mesh_file = a.mesh;
  }
  if (!a.method.empty()) {
    try {
      o.method = fem::ParseFemMethod(a.method);
    } catch (const core::InputError& e) {
      throw core::InputError({"--method"}, e.message());
    }
  }
  if (!a.material.empty()) {
    try {
      o.material = fem::ParseMaterialLaw(a.material);
    } catch (const core::InputError& e) {
      throw core::InputError({"--material"}, e.message());
    }
  }
  if (a.seed >= 0) {
    PLIANT_CHECK_INPUT(a.seed <= 0xffffffffLL, SourceLocation{"--seed"}, "seed = ", a.seed,
                       " must be in [0, 2^32)");
    o.seed = static_cast<unsigned>(a.seed);
  }
  // --force F --frames K: a rest scan, then K frames with loads F/K, 2F/K, ..., F.
  if (!std::isnan(a.force) || a.frames >= 0) {
    const double fmax = std::isnan(a.force) ? *std::max_element(o.forces.begin(), o.forces.end())
                                            : a.force;
    const int k = a.frames >= 0 ? a.frames : static_cast<int>(o.forces.size()) - 1;
    PLIANT_CHECK_INPUT(fmax > 0 && std::isfinite(fmax), SourceLocation{"--force"}, "force = ",
                       fmax, " must be > 0 (N)");
    PLIANT_CHECK_INPUT(k >= 1 && k <= 100, SourceLocation{"--frames"}, "frames = ", k,
                       " must be in [1, 100] (loaded frames)");
    o.forces = {0.0};
    for (int i = 1; i <= k; ++i) o.forces.push_back(fmax * i / k);
  }
  try {
    calibration::ValidateSynthOptions(o, SourceLocation{a.config.empty() ? "pliant synth" : a.config});
  } catch (const core::InputError& e) {
    // Name the flag when a flag set the bad value (the config file otherwise).
    static const std::pair<const char*, const char*> kFlags[] = {
        {"young_modulus", "--E"},          {"poisson_ratio", "--nu"},
        {"noise_at_0_6m", "--noise"},      {"element_size", "--element-size"},
        {"quantisation", "--quantisation"}, {"outlier_fraction", "--outliers"},
        {"density", "--density"},          {"camera_distance", "--distance"},
        {"misregistration_mm", "--misregistration-mm"},
        {"misregistration_deg", "--misregistration-deg"}};
    const std::vector<double> given = {a.young_modulus, a.poisson_ratio, a.noise, a.element_size,
                                       a.quantisation, a.outliers, a.density, a.distance,
                                       a.misregistration_mm, a.misregistration_deg};
    for (std::size_t i = 0; i < given.size(); ++i)
      if (!std::isnan(given[i]) && e.message().rfind(kFlags[i].first, 0) == 0)
        throw core::InputError({kFlags[i].second}, e.message());
    throw;
  }
  PLIANT_CHECK_INPUT(!a.out.empty(), SourceLocation{"--out"}, "an output directory is required");

  if (!a.quiet)
    std::printf("synth: E = %g Pa, nu = %g, %zu frames (max force %g N), noise %g mm at 0.6 m, "
                "seed %u\n",
                o.young_modulus, o.poisson_ratio, o.forces.size(),
                *std::max_element(o.forces.begin(), o.forces.end()), 1e3 * o.noise_at_0_6m, o.seed);
  const calibration::SynthResult r = calibration::MakeSyntheticRecording(o);
  const std::filesystem::path truth = calibration::WriteSyntheticRecording(r, a.out);
  bool ok = true;
  for (const calibration::SynthFrameTruth& f : r.frames) {
    if (!a.quiet)
      std::printf("  %-10s F = %6.3f N  %5d points (object %d, table %d, outliers %d)  max |u| = "
                  "%.3f mm  newton %s\n",
                  f.name.c_str(), f.force, f.points, f.object_points, f.table_points, f.outliers,
                  1e3 * f.max_displacement, f.newton_status.c_str());
    ok = ok && f.newton_status == "converged";
  }
  if (!a.quiet)
    std::printf("wrote %s (%zu nodes, %zu tetrahedra) and %s\n", a.out.c_str(),
                r.recording.mesh.points.size(), r.recording.mesh.tetrahedra.size(),
                truth.string().c_str());
  if (!ok) {
    std::fprintf(stderr, "pliant synth: error: a frame's equilibrium did not converge (see %s)\n",
                 truth.string().c_str());
    return kExitSimulationFailure;
  }
  return kExitOk;
}

}  // namespace

Subcommand AddSynthCommand(CLI::App& app) {
  auto args = std::make_shared<SynthArgs>();
  CLI::App* cmd = app.add_subcommand(
      "synth", "Write a synthetic recording (recording-v1) with known E, nu and its truth beside");
  cmd->add_option("--out", args->out, "Recording directory to write (truth: <DIR>.truth.json)")
      ->required();
  cmd->add_option("--config", args->config, "JSON file of synth options (docs/recordings.md)")
      ->check(CLI::ExistingFile);
  AddNumberOption(cmd, "--seed", args->seed, "Random seed (noise, misregistration, markers)",
                  Between(0, 4294967295.0));
  AddNumberOption(cmd, "--E", args->young_modulus, "Young's modulus (Pa)");
  AddNumberOption(cmd, "--nu", args->poisson_ratio, "Poisson's ratio");
  AddNumberOption(cmd, "--noise", args->noise, "Depth noise sigma at 0.6 m (m), grows as z^2");
  AddNumberOption(cmd, "--force", args->force,
                  "Largest load (N), pressing down at the top vertex", Above(0));
  AddNumberOption(cmd, "--frames", args->frames, "Number of loaded frames (after one rest scan)",
                  Between(1, 100));
  AddNumberOption(cmd, "--element-size", args->element_size, "Cylinder mesh edge length (m)");
  cmd->add_option("--mesh", args->mesh, "Tetrahedral mesh file instead of the cylinder");
  cmd->add_option("--method", args->method, "FEM method: small, large, polar, svd");
  cmd->add_option("--material", args->material,
                  "Material law of the truth: corotated, stvenant_kirchhoff");
  AddNumberOption(cmd, "--element-order", args->element_order,
                  "2: simulate the truth with quadratic tetrahedra on the mesh (handed over "
                  "linear); 1: linear",
                  Between(1, 2));
  AddNumberOption(cmd, "--quantisation", args->quantisation, "Depth quantisation step (m)");
  AddNumberOption(cmd, "--outliers", args->outliers, "Fraction of flying-pixel outliers");
  AddNumberOption(cmd, "--density", args->density, "Density (kg/m^3)");
  cmd->add_flag("--gravity", args->gravity, "The object's weight acts");
  AddNumberOption(cmd, "--distance", args->distance, "Camera distance from the object (m)");
  AddNumberOption(cmd, "--misregistration-mm", args->misregistration_mm,
                  "Cloud misregistration (mm)");
  AddNumberOption(cmd, "--misregistration-deg", args->misregistration_deg,
                  "Cloud misregistration (deg)");
  cmd->add_flag("--quiet", args->quiet, "No progress output");
  return {cmd, [args] { return RunSynth(*args); }};
}

}  // namespace pliant::app
