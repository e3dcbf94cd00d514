#include "pliant/calibration/nelder_mead.h"

#include <algorithm>
#include <cmath>
#include <nlopt.hpp>

#include "pliant/core/error.h"

namespace pliant::calibration {

std::vector<Eigen::VectorXd> StartingPoints(int dimension, int starts) {
  std::vector<Eigen::VectorXd> out;
  for (int s = 0; s < starts; ++s) {
    Eigen::VectorXd u(dimension);
    for (int i = 0; i < dimension; ++i) u[i] = ((s + i) % starts + 0.5) / starts;
    out.push_back(u);
  }
  return out;
}

namespace {

struct Context {
  const std::function<double(const Eigen::VectorXd&)>* f;
  const std::function<void(int, int, double, double)>* on_evaluation;
  NelderMeadResult* result;
  int start = 0;
  double merge_radius = 0;
  double basin_radius = 0, basin_test_spacing = 0.125;
  std::vector<double> last_test_distance;  // per earlier start, of the last failed test
  int basin_test_evaluations = 0;
  int merged_into = -1;
  int calls = 0;  // within the start
  double best = HUGE_VAL;
  std::vector<std::pair<double, Eigen::VectorXd>> simplex;  // best n + 1 distinct points
  const std::atomic<bool>* stop = nullptr;
  bool stopped = false;
};

// Before each objective call: a requested stop ends the start (NLopt returns FORCED_STOP).
void StopIfRequested(Context& c) {
  if (c.stop != nullptr && c.stop->load()) {
    c.stopped = true;
    throw nlopt::forced_stop();
  }
}

double Objective(unsigned n, const double* x, double* grad, void* data) {
  (void)grad;
  auto& c = *static_cast<Context*>(data);
  StopIfRequested(c);
  const Eigen::VectorXd u = Eigen::Map<const Eigen::VectorXd>(x, n);
  double v = (*c.f)(u);
  if (!std::isfinite(v)) v = 1e300;
  ++c.calls;
  ++c.result->evaluations;
  c.best = std::min(c.best, v);
  bool distinct = true;
  for (const auto& [value, p] : c.simplex)
    if ((p - u).norm() == 0) distinct = false;
  if (distinct) {
    c.simplex.emplace_back(v, u);
    std::sort(c.simplex.begin(), c.simplex.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
    if (c.simplex.size() > n + 1) c.simplex.pop_back();
  }
  if (c.simplex.size() == n + 1) {
    SimplexTraceRow row;
    row.start = c.start;
    row.iteration = c.calls;
    row.evaluation = c.result->evaluations;
    row.best = c.simplex.front().first;
    row.worst = c.simplex.back().first;
    row.intermediate = c.simplex[c.simplex.size() / 2].first;
    row.best_u = c.simplex.front().second;
    c.result->trace.push_back(row);
  }
  if (*c.on_evaluation) (*c.on_evaluation)(c.start, c.result->evaluations, v, c.best);
  // In an earlier start's basin: stop (NLopt returns the best point so far).
  if (c.simplex.size() == n + 1) {
    c.last_test_distance.resize(c.result->starts.size(), HUGE_VAL);
    const double best = c.simplex.front().first;
    const Eigen::VectorXd u_best = c.simplex.front().second;
    for (std::size_t k = 0; k < c.result->starts.size(); ++k) {
      const StartResult& done = c.result->starts[k];
      const double d = (u_best - done.u).lpNorm<Eigen::Infinity>();
      if (!(best >= done.value)) continue;
      if (c.merge_radius > 0 && d <= c.merge_radius) {
        c.merged_into = static_cast<int>(k);
        throw nlopt::forced_stop();
      }
      if (c.basin_radius > 0 && d <= c.basin_radius && d <= 0.5 * c.last_test_distance[k]) {
        // The hill-valley test: a hill on the segment separates the basins. A point below
        // the earlier end shows that end was not its basin's floor: no merge either (the
        // start goes on, and may get there).
        const int points = std::max(1, static_cast<int>(std::ceil(d / c.basin_test_spacing)));
        bool hill = false, lower = false;
        for (int i = 1; i <= points && !hill && !lower; ++i) {
          const double t = static_cast<double>(i) / (points + 1);
          const Eigen::VectorXd p = u_best + t * (done.u - u_best);
          StopIfRequested(c);
          double value = (*c.f)(p);
          if (!std::isfinite(value)) value = 1e300;
          ++c.calls;
          ++c.basin_test_evaluations;
          ++c.result->evaluations;
          c.best = std::min(c.best, value);
          if (*c.on_evaluation) (*c.on_evaluation)(c.start, c.result->evaluations, value, c.best);
          hill = value > best;  // best >= done.value: the larger end value
          lower = value < done.value;
        }
        if (!hill && !lower) {
          c.merged_into = static_cast<int>(k);
          throw nlopt::forced_stop();
        }
        c.last_test_distance[k] = d;
      }
    }
  }
  return v;
}

}  // namespace

NelderMeadResult MinimizeNelderMead(const std::function<double(const Eigen::VectorXd&)>& f,
                                    int dimension, const NelderMeadOptions& options,
                                    const std::function<void(int, int, double, double)>& on_evaluation) {
  PLIANT_ASSERT(dimension >= 1 && (options.starts >= 1 || !options.centres.empty()));
  NelderMeadResult result;
  result.value = HUGE_VAL;
  const auto centres =
      options.centres.empty() ? StartingPoints(dimension, options.starts) : options.centres;
  for (const auto& c : centres) PLIANT_ASSERT(c.size() == dimension, "centre of wrong size");
  for (int s = 0; s < static_cast<int>(centres.size()) && !result.stopped; ++s) {
    nlopt::opt opt(nlopt::LN_NELDERMEAD, static_cast<unsigned>(dimension));
    opt.set_lower_bounds(std::vector<double>(dimension, 0.0));
    opt.set_upper_bounds(std::vector<double>(dimension, 1.0));
    opt.set_xtol_abs(options.xtol_abs);
    opt.set_ftol_rel(options.ftol_rel);
    opt.set_maxeval(options.max_evaluations);
    // The initial simplex: the centre and one step along each axis (inwards near a bound).
    std::vector<double> step(dimension, options.initial_step);
    std::vector<double> x(centres[s].data(), centres[s].data() + dimension);
    for (int i = 0; i < dimension; ++i)
      if (x[i] + step[i] > 1.0) step[i] = -step[i];
    opt.set_initial_step(step);
    Context c{&f, &on_evaluation, &result, s};
    c.merge_radius = options.merge_radius;
    c.basin_radius = options.basin_radius;
    c.basin_test_spacing = options.basin_test_spacing;
    c.stop = options.stop;
    opt.set_min_objective(Objective, &c);
    StartResult sr;
    sr.u0 = centres[s];
    double value = HUGE_VAL;
    try {
      sr.nlopt_result = static_cast<int>(opt.optimize(x, value));
    } catch (const nlopt::forced_stop&) {  // merged or stopped
      sr.nlopt_result = static_cast<int>(nlopt::FORCED_STOP);
    } catch (const std::exception&) {  // roundoff-limited: keep the best point
      sr.nlopt_result = -4;
    }
    // NLopt reports a forced stop as FORCED_STOP (or throws, as above).
    if (c.stopped) sr.nlopt_result = static_cast<int>(nlopt::FORCED_STOP);
    result.stopped = c.stopped;
    if (c.stopped && c.simplex.empty()) break;  // stopped before its first call: no point
    sr.merged_into = c.merged_into;
    sr.u = Eigen::Map<Eigen::VectorXd>(x.data(), dimension);
    sr.value = value;
    if (sr.merged_into >= 0 || c.stopped) {  // its best point (NLopt's x may be another)
      sr.u = c.simplex.front().second;
      sr.value = c.simplex.front().first;
    }
    sr.evaluations = c.calls;
    sr.basin_test_evaluations = c.basin_test_evaluations;
    if (sr.value < result.value) {
      result.value = sr.value;
      result.u = sr.u;
    }
    result.starts.push_back(sr);
  }
  return result;
}

}  // namespace pliant::calibration
