// Calibration figures (docs/benchmarks.md, written by scripts/bench.sh). By hand:
//   PLIANT_BENCH_FULL=1 build/<dir>/bin/calibration_calibration_bench
// Without PLIANT_BENCH_FULL (the ctest smoke run) each benchmark does a reduced case (one
// seed, a coarse mesh, few evaluations) so that it stays short.
//
//  - SyntheticAccuracy: `pliant synth` recordings (calibration/synth.h: E = 7489 Pa, nu = 0.3,
//    quadratic elements, depth noise sigma = 1 mm at 0.6 m growing as z^2, 1 mm quantisation,
//    0.5 % outliers, 3 mm / 2 degree misregistration, point load) calibrated as the command does
//    by default (linear fit, then quadratic by the linearised search) with the press template
//    set to a point load and the generator's table stiffness; mean and spread of |dE|/E and
//    |dnu| and the coverage of the 95 % intervals over the seeds (10 in the full run).
//  - ControlCylinder/0, /1, /2: the CalculiX example recording against its truth.json with
//    linear elements, quadratic by Nelder-Mead, quadratic by the linearised search (default).
//  - Timing: linear elements on a mesh of ~5,000 tetrahedra, 4 loaded frames of ~50,000 points
//    each, 3 starts, 2 threads.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numeric>

#include "pliant/calibration/calibrate.h"
#include "pliant/calibration/synth.h"

namespace pliant::calibration {
namespace {


bool Full() { return std::getenv("PLIANT_BENCH_FULL") != nullptr; }

CalibrationOptions SynthFitOptions(const SynthOptions& s) {
  CalibrationOptions o;
  o.sets = {{"object/spread.radius", "0"},
            {"object/table.stiffness", std::to_string(s.penalty_stiffness)}};
  if (!Full()) {
    o.optimizer.starts = 1;
    o.optimizer.max_evaluations = 15;
  }
  return o;
}

// The calibration the command runs by default (--element-order 2): the linear fit, then the
// quadratic one from it by the linearised search.
CalibrationResult DefaultCalibration(Recording rec, CalibrationOptions o) {
  return CalibrateQuadratic(rec, o);
}

void SyntheticAccuracy(benchmark::State& state) {
  const int seeds = Full() ? 10 : 1;
  std::vector<double> de, dnu, secs, evals, in_e, in_nu;
  for (auto _ : state) {
    de.clear();
    dnu.clear();
    for (int seed = 1; seed <= seeds; ++seed) {
      SynthOptions s;
      s.seed = seed;
      s.noise_at_0_6m = 0.001;
      s.element_order = 2;  // the truth: quadratic elements, as the default fit
      if (!Full()) s.element_size = 0.012, s.stride = 3;
      const SynthResult synth = MakeSyntheticRecording(s);
      const CalibrationResult r = DefaultCalibration(synth.recording, SynthFitOptions(s));
      const ParameterFit& pe = r.parameters[0];
      const ParameterFit& pn = r.parameters[1];
      de.push_back(std::abs(pe.value / s.young_modulus - 1));
      dnu.push_back(std::abs(pn.value - s.poisson_ratio));
      in_e.push_back(pe.interval_low <= s.young_modulus && s.young_modulus <= pe.interval_high);
      in_nu.push_back(pn.interval_low <= s.poisson_ratio && s.poisson_ratio <= pn.interval_high);
      secs.push_back(r.seconds);
      evals.push_back(r.evaluations);
      std::printf("seed %2d: E = %8.1f (%+.2f %%, 95 %% %.0f..%.0f)  nu = %.4f (%+.4f, 95 %% "
                  "%.3f..%.3f)  noise %.2f mm  rms %.2f mm  %d solves %.1f s\n",
                  seed, pe.value, 100 * (pe.value / s.young_modulus - 1), pe.interval_low,
                  pe.interval_high, pn.value, pn.value - s.poisson_ratio, pn.interval_low,
                  pn.interval_high, 1e3 * r.noise_sigma, 1e3 * r.rms_residual, r.evaluations,
                  r.seconds);
      std::fflush(stdout);
    }
  }
  auto mean = [](const std::vector<double>& v) {
    return std::accumulate(v.begin(), v.end(), 0.0) / v.size();
  };
  auto sd = [&](const std::vector<double>& v) {
    const double m = mean(v);
    double s = 0;
    for (double x : v) s += (x - m) * (x - m);
    return v.size() > 1 ? std::sqrt(s / (v.size() - 1)) : 0.0;
  };
  state.counters["seeds"] = seeds;
  state.counters["mean_dE_rel"] = mean(de);
  state.counters["sd_dE_rel"] = sd(de);
  state.counters["max_dE_rel"] = *std::max_element(de.begin(), de.end());
  state.counters["mean_dnu"] = mean(dnu);
  state.counters["sd_dnu"] = sd(dnu);
  state.counters["max_dnu"] = *std::max_element(dnu.begin(), dnu.end());
  state.counters["coverage_E"] = mean(in_e);
  state.counters["coverage_nu"] = mean(in_nu);
  state.counters["mean_seconds"] = mean(secs);
  state.counters["mean_evaluations"] = mean(evals);
}
BENCHMARK(SyntheticAccuracy)->Unit(benchmark::kSecond)->Iterations(1);

// The CalculiX control cylinder by each method: 0 linear tetrahedra (Nelder-Mead), 1 quadratic
// by Nelder-Mead over the real error, 2 quadratic by the linearised search (the default).
void ControlCylinder(benchmark::State& state) {
  const int method = static_cast<int>(state.range(0));
  if (method == 1 && !Full()) {  // full run only (two minutes): no figures
    for (auto _ : state) {
    }
    return;
  }
  const std::string dir = std::string(PLIANT_DATA_DIR) + "/example-recordings/";
  const Recording rec = LoadRecording(dir + "control-cylinder");
  std::ifstream in(dir + "control-cylinder.truth.json");
  const nlohmann::json truth = nlohmann::json::parse(in);
  const double e = truth["material"]["E"], nu = truth["material"]["nu"];
  CalibrationOptions o;
  if (!Full()) o.optimizer.starts = 1, o.optimizer.max_evaluations = 10;
  o.refinement_search = method == 1 ? SearchMethod::kNelderMead : SearchMethod::kLinearisedModel;
  CalibrationResult r;
  for (auto _ : state) r = method == 0 ? Calibrate(rec, o) : DefaultCalibration(rec, o);
  const ParameterFit& pe = r.parameters[0];
  const ParameterFit& pn = r.parameters[1];
  std::printf("control-cylinder (%s): E = %.1f (truth %.1f, %+.2f %%, 95 %% %.0f..%.0f)  nu = "
              "%.4f (truth %.4f, %+.4f, 95 %% %.3f..%.3f)  rms %.3f mm, noise %.3f mm, %.1f s\n",
              method == 0 ? "linear" : method == 1 ? "quadratic, Nelder-Mead" : "quadratic, linearised",
              pe.value, e, 100 * (pe.value / e - 1), pe.interval_low, pe.interval_high, pn.value,
              nu, pn.value - nu, pn.interval_low, pn.interval_high, 1e3 * r.rms_residual,
              1e3 * r.noise_sigma, r.seconds);
  state.counters["dE_rel"] = pe.value / e - 1;
  state.counters["dnu"] = pn.value - nu;
  state.counters["E_inside_95"] = pe.interval_low <= e && e <= pe.interval_high;
  state.counters["nu_inside_95"] = pn.interval_low <= nu && nu <= pn.interval_high;
  state.counters["rms_mm"] = 1e3 * r.rms_residual;
  state.counters["noise_mm"] = 1e3 * r.noise_sigma;
  state.counters["evaluations"] = r.evaluations;
  state.counters["seconds"] = r.seconds;
}
BENCHMARK(ControlCylinder)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kSecond)->Iterations(1);

void Timing(benchmark::State& state) {
  SynthOptions s;
  s.seed = 3;
  // The full run is the 20 s case of docs/calibration.md (`pliant synth --seed 3 --element-size
  // 0.0066 --distance 0.28 --frames 4`): 5433 tetrahedra, ~52,000 points per cloud.
  s.element_size = Full() ? 0.0066 : 0.012;
  s.camera_distance = 0.28;
  s.forces = {0.0, 0.1, 0.2, 0.3, 0.4};
  if (!Full()) s.stride = 4;
  const SynthResult synth = MakeSyntheticRecording(s);
  CalibrationOptions o = SynthFitOptions(s);
  CalibrationResult r;
  for (auto _ : state) r = Calibrate(synth.recording, o);
  int points = 0;
  for (const auto& f : synth.recording.frames) points += static_cast<int>(f.cloud.size());
  std::printf("timing: %zu tetrahedra, %zu frames, %d points in all: %.1f s (setup %.1f s), "
              "%d evaluations, %.0f ms each (simulation %.1f s, visibility %.1f s, error %.1f s)\n",
              synth.recording.mesh.tetrahedra.size(), r.frames.size(), points, r.seconds,
              r.setup_seconds, r.evaluations, 1e3 * r.seconds_per_evaluation,
              r.simulation_seconds, r.visibility_seconds, r.error_seconds);
  state.counters["tetrahedra"] = synth.recording.mesh.tetrahedra.size();
  state.counters["points"] = points;
  state.counters["seconds"] = r.seconds;
  state.counters["evaluations"] = r.evaluations;
  state.counters["ms_per_evaluation"] = 1e3 * r.seconds_per_evaluation;
}
BENCHMARK(Timing)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace
}  // namespace pliant::calibration

BENCHMARK_MAIN();
