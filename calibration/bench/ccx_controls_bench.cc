// The default `pliant calibrate` on CalculiX controls (docs/recordings.md, "CalculiX controls"):
// recordings whose truth CalculiX computed with quadratic elements and NLGEOM on a finer mesh.
// Figures in docs/benchmarks.md (scripts/bench.sh). By hand:
//   PLIANT_BENCH_FULL=1 build/<dir>/bin/calibration_ccx_controls_bench
//
// Full mode only (PLIANT_BENCH_FULL=1): makes PLIANT_CCX_CONTROLS (default 20) controls with
// bin/pliant_ccx_controls (built with the tests) under build/<dir>/ccx-controls/ (kept: a rerun
// reuses them), runs `bin/pliant calibrate CTRL --no-pictures --quiet` on each as a subprocess
// (timed as a whole), reads result.json and prints a table; once with the default template and
// once with `--set object/fem.material=stvenant_kirchhoff`. Without PLIANT_BENCH_FULL nothing is
// registered and no ccx runs (the ctest smoke run and `scripts/bench.sh --quick`).
//
// Intervals: result.json parameters[i].interval_95 ([lo, hi]) when present, else value +-
// 1.96 sigma. Counters: max / rms |dE|/E (all controls), max / rms |dnu| (identifiable nu
// only), the fraction of truths inside the intervals, the median over controls of the interval's
// half-width over the rms error, the fraction with nu flagged unidentifiable, median seconds.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

bool Full() { return std::getenv("PLIANT_BENCH_FULL") != nullptr; }

fs::path BinDir() { return fs::read_symlink("/proc/self/exe").parent_path(); }

struct Row {
  std::string name, shape, size;
  double e = 0, nu = 0, fit_e = NAN, fit_nu = NAN;
  double e_lo = NAN, e_hi = NAN, nu_lo = NAN, nu_hi = NAN;
  bool nu_identifiable = false, ok = false;
  double seconds = 0;
};

json ReadJson(const fs::path& file) {
  std::ifstream in(file);
  return json::parse(in);
}

// [lo, hi] of parameter p: interval_95 if given, else value +- 1.96 sigma (NaN without sigma).
std::pair<double, double> Interval(const json& p) {
  if (p.contains("interval_95") && p["interval_95"].is_array() && p["interval_95"].size() == 2 &&
      p["interval_95"][0].is_number() && p["interval_95"][1].is_number())
    return {p["interval_95"][0].get<double>(), p["interval_95"][1].get<double>()};
  if (!p["sigma"].is_number()) return {NAN, NAN};
  const double v = p["value"], s = p["sigma"];
  return {v - 1.96 * s, v + 1.96 * s};
}

std::string SizeText(const json& g) {
  char buf[64];
  if (g["shape"] == "box") {
    std::snprintf(buf, sizeof buf, "%.0fx%.0fx%.0f", 100 * g["size"][0].get<double>(),
                  100 * g["size"][1].get<double>(), 100 * g["size"][2].get<double>());
  } else {
    const double len = g.contains("height") ? g["height"].get<double>() : g["length"].get<double>();
    std::snprintf(buf, sizeof buf, "r%.1f l%.1f", 100 * g["radius"].get<double>(), 100 * len);
  }
  return buf;
}

double Median(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// `extra`: arguments added to every `pliant calibrate` (a case per material law); `label` names
// the case's output folders.
void CalculixControls(benchmark::State& state, const std::string& label, const std::string& extra) {
  const fs::path bin = BinDir();
  const fs::path generator = bin / "pliant_ccx_controls", pliant = bin / "pliant";
  const fs::path dir = bin.parent_path() / "ccx-controls";
  const int count = std::getenv("PLIANT_CCX_CONTROLS") ? std::atoi(std::getenv("PLIANT_CCX_CONTROLS")) : 20;
  std::vector<Row> rows;
  for (auto _ : state) {
    if (!fs::exists(generator)) {
      std::printf("ccx_controls: %s is missing (built with the tests)\n", generator.c_str());
      break;
    }
    const std::string gen = "'" + generator.string() + "' --out '" + dir.string() +
                            "' --count " + std::to_string(count) + " --seed 1";
    std::printf("ccx_controls: %s\n", gen.c_str());
    std::fflush(stdout);
    if (std::system(gen.c_str()) != 0) std::printf("ccx_controls: some controls failed\n");
    for (int k = 1; k <= count; ++k) {
      char name[32];
      std::snprintf(name, sizeof name, "ctrl-%02d", k);
      const fs::path truth_file = dir / (std::string(name) + ".truth.json");
      if (!fs::exists(truth_file)) continue;
      const json truth = ReadJson(truth_file);
      Row r;
      r.name = name;
      r.shape = truth["geometry"]["shape"];
      r.size = SizeText(truth["geometry"]);
      r.e = truth["material"]["E"];
      r.nu = truth["material"]["nu"];
      const fs::path out = dir / (std::string(name) + "." + label + ".calibration");
      fs::remove_all(out);
      const std::string cmd = "'" + pliant.string() + "' calibrate '" + (dir / name).string() +
                              "' --out '" + out.string() + "' --no-pictures --quiet " + extra + " > '" +
                              out.string() + ".log' 2>&1";
      const auto t0 = std::chrono::steady_clock::now();
      const int status = std::system(cmd.c_str());
      r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (fs::exists(out / "result.json")) {
        const json res = ReadJson(out / "result.json");
        const json& params = res["parameters"];
        for (size_t i = 0; i < params.size(); ++i) {
          const std::string field = params[i].value("field", "");
          const bool is_e = field.find("oung") != std::string::npos || (field.empty() && i == 0);
          const bool is_nu = field.find("oisson") != std::string::npos || (field.empty() && i == 1);
          const auto [lo, hi] = Interval(params[i]);
          if (is_e) r.fit_e = params[i]["value"], r.e_lo = lo, r.e_hi = hi;
          if (is_nu) {
            r.fit_nu = params[i]["value"], r.nu_lo = lo, r.nu_hi = hi;
            r.nu_identifiable = params[i].value("identifiable", false);
          }
        }
        r.ok = status == 0 && std::isfinite(r.fit_e) && std::isfinite(r.fit_nu);
      }
      rows.push_back(r);
      std::printf("%s: %-9s %-14s E %7.0f fit %7.0f (%+6.2f %%)  nu %.3f fit %.3f (%+.3f)  E95 "
                  "[%.0f, %.0f] %s  nu95 [%.3f, %.3f] %s  %s  %.0f s%s\n",
                  name, r.shape.c_str(), r.size.c_str(), r.e, r.fit_e, 100 * (r.fit_e / r.e - 1),
                  r.nu, r.fit_nu, r.fit_nu - r.nu, r.e_lo, r.e_hi,
                  r.e >= r.e_lo && r.e <= r.e_hi ? "in " : "OUT", r.nu_lo, r.nu_hi,
                  r.nu >= r.nu_lo && r.nu <= r.nu_hi ? "in " : "OUT",
                  r.nu_identifiable ? "identifiable" : "UNIDENTIFIABLE", r.seconds,
                  r.ok ? "" : "  (calibrate failed)");
      std::fflush(stdout);
    }
  }
  // Summary.
  double max_de = 0, sum_de2 = 0, max_dnu = 0, sum_dnu2 = 0;
  int n = 0, n_nu = 0, e_in = 0, nu_in = 0, n_e_int = 0, n_nu_int = 0, unident = 0;
  std::vector<double> e_half, nu_half, secs;
  for (const Row& r : rows) {
    secs.push_back(r.seconds);
    if (!r.ok) continue;
    ++n;
    const double de = std::abs(r.fit_e / r.e - 1), dnu = std::abs(r.fit_nu - r.nu);
    max_de = std::max(max_de, de);
    sum_de2 += de * de;
    if (std::isfinite(r.e_lo)) {
      ++n_e_int;
      e_in += r.e >= r.e_lo && r.e <= r.e_hi;
      e_half.push_back(0.5 * (r.e_hi - r.e_lo) / r.e);
    }
    if (r.nu_identifiable) {
      ++n_nu;
      max_dnu = std::max(max_dnu, dnu);
      sum_dnu2 += dnu * dnu;
    } else {
      ++unident;
    }
    if (std::isfinite(r.nu_lo)) {
      ++n_nu_int;
      nu_in += r.nu >= r.nu_lo && r.nu <= r.nu_hi;
      nu_half.push_back(0.5 * (r.nu_hi - r.nu_lo));
    }
  }
  const double rms_de = n ? std::sqrt(sum_de2 / n) : NAN;
  const double rms_dnu = n_nu ? std::sqrt(sum_dnu2 / n_nu) : NAN;
  // A counter that is not finite (no identifiable nu, no interval) is left out: the JSON
  // reader of scripts/bench.sh has no NaN.
  const auto set = [&](const char* name, double v) {
    if (std::isfinite(v)) state.counters[name] = v;
  };
  set("controls", static_cast<double>(rows.size()));
  set("calibrated", n);
  set("max_dE_rel", max_de);
  set("rms_dE_rel", rms_de);
  set("max_dnu", n_nu ? max_dnu : NAN);
  set("rms_dnu", rms_dnu);
  set("coverage_E", n_e_int ? static_cast<double>(e_in) / n_e_int : NAN);
  set("coverage_nu", n_nu_int ? static_cast<double>(nu_in) / n_nu_int : NAN);
  set("halfwidth_over_rms_E", Median(e_half) / rms_de);
  set("halfwidth_over_rms_nu", Median(nu_half) / rms_dnu);
  set("unidentifiable_nu", n ? static_cast<double>(unident) / n : NAN);
  set("median_seconds", Median(secs));
  std::printf("summary: %d of %zu calibrated; |dE|/E max %.2f %% rms %.2f %%; |dnu| (identifiable, "
              "%d) max %.3f rms %.3f; coverage E %d/%d nu %d/%d; median half-width / rms: E %.2f "
              "nu %.2f; nu unidentifiable %d; median %.0f s\n",
              n, rows.size(), 100 * max_de, 100 * rms_de, n_nu, max_dnu, rms_dnu, e_in, n_e_int,
              nu_in, n_nu_int, Median(e_half) / rms_de, Median(nu_half) / rms_dnu, unident,
              Median(secs));
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  if (!Full()) {
    std::printf("calibration_ccx_controls_bench: skipped (set PLIANT_BENCH_FULL=1: it makes 20 "
                "CalculiX controls and calibrates each, about an hour)\n");
    return 0;
  }
  // The default template (corotated), and the St Venant-Kirchhoff law the controls were made
  // with (docs/calibration.md, "Material law").
  benchmark::RegisterBenchmark("CalculixControls/corotated", CalculixControls, "corotated", "")
      ->Unit(benchmark::kSecond)
      ->Iterations(1);
  benchmark::RegisterBenchmark("CalculixControls/stvenant_kirchhoff", CalculixControls, "svk",
                               "--set object/fem.material=stvenant_kirchhoff")
      ->Unit(benchmark::kSecond)
      ->Iterations(1);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
