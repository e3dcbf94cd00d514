// Trust-region search over a linearised forward model. See linearised_search.h.
#include "pliant/calibration/linearised_search.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "pliant/core/error.h"

namespace pliant::calibration {

LinearisedShapeModel::LinearisedShapeModel(std::vector<Eigen::VectorXd> rest, Eigen::VectorXd u,
                                           std::vector<Eigen::VectorXd> shapes,
                                           std::vector<std::vector<Eigen::VectorXd>> jacobian,
                                           int scaled, double scaled_natural_per_unit)
    : rest_(std::move(rest)),
      u_(std::move(u)),
      shapes_(std::move(shapes)),
      jacobian_(std::move(jacobian)),
      scaled_(scaled),
      c_(scaled_natural_per_unit) {
  PLIANT_ASSERT(rest_.size() == shapes_.size());
  PLIANT_ASSERT(static_cast<Eigen::Index>(jacobian_.size()) == u_.size());
}

std::vector<Eigen::VectorXd> LinearisedShapeModel::Shapes(const Eigen::VectorXd& u) const {
  const Eigen::VectorXd d = u - u_;
  std::vector<Eigen::VectorXd> out(shapes_.size());
  for (std::size_t f = 0; f < shapes_.size(); ++f) {
    if (scaled_ < 0) {
      out[f] = shapes_[f];
      for (Eigen::Index j = 0; j < d.size(); ++j) out[f] += d[j] * jacobian_[j][f];
      continue;
    }
    const Eigen::VectorXd a = shapes_[f] - rest_[f];
    Eigen::VectorXd scaled = a;
    for (Eigen::Index j = 0; j < d.size(); ++j)
      if (j != scaled_) scaled += d[j] * jacobian_[j][f];
    const double ds = d[scaled_];
    out[f] = rest_[f] + std::exp(-c_ * ds) * scaled + ds * (jacobian_[scaled_][f] + c_ * a);
  }
  return out;
}

LinearisedSearchResult MinimizeLinearisedModel(
    const std::function<ShapeSample(const Eigen::VectorXd&, const std::vector<Eigen::VectorXd>*)>&
        exact,
    const std::function<double(const std::vector<Eigen::VectorXd>&)>& shape_error,
    const std::vector<Eigen::VectorXd>& rest, const Eigen::VectorXd& start,
    const LinearisedSearchOptions& o,
    const std::function<void(int, int, double, double)>& on_solve) {
  PLIANT_CHECK_INPUT(o.sensitivity_step > 0 && o.sensitivity_step < 0.5 &&
                         o.initial_radius > 0 && o.max_radius >= o.initial_radius &&
                         o.xtol > 0 && o.max_iterations > 0,
                     core::SourceLocation{}, "linearised search: bad options");
  const Eigen::Index n = start.size();
  LinearisedSearchResult r;
  r.u = start.cwiseMax(0.0).cwiseMin(1.0);
  r.value = HUGE_VAL;
  auto stop_requested = [&] { return o.stop != nullptr && o.stop->load(); };
  auto solve = [&](const Eigen::VectorXd& u, const std::vector<Eigen::VectorXd>* guess = nullptr) {
    ShapeSample s = exact(u, guess);
    ++r.solves;
    if (on_solve) on_solve(r.iterations, r.solves, s.ok ? s.error : HUGE_VAL, r.value);
    return s;
  };
  if (stop_requested()) {
    r.stopped = true;
    r.u.resize(0);
    return r;
  }
  ShapeSample current = solve(r.u);
  r.value = current.ok ? current.error : HUGE_VAL;
  if (!current.ok) {
    r.failed = true;
    return r;
  }
  // The model at r.u: one warm-started solve per parameter for its sensitivities.
  auto build_model = [&] {
    std::vector<std::vector<Eigen::VectorXd>> jacobian(n);
    for (Eigen::Index j = 0; j < n; ++j) {
      if (stop_requested()) {
        r.stopped = true;
        return false;
      }
      const double h = r.u[j] + o.sensitivity_step <= 1 ? o.sensitivity_step
                                                         : -o.sensitivity_step;
      Eigen::VectorXd uj = r.u;
      uj[j] += h;
      const ShapeSample sj = solve(uj);
      if (!sj.ok) {
        r.failed = true;
        return false;
      }
      jacobian[j].resize(current.shapes.size());
      for (std::size_t f = 0; f < current.shapes.size(); ++f)
        jacobian[j][f] = (sj.shapes[f] - current.shapes[f]) / h;
    }
    r.model = LinearisedShapeModel(rest, r.u, current.shapes, std::move(jacobian),
                                   o.scaled_parameter, o.scaled_natural_per_unit);
    return true;
  };
  double radius = o.initial_radius;
  bool stale = true;  // the model is not built at r.u
  while (r.iterations < o.max_iterations) {
    if (stale) {
      if (!build_model()) return r;
      stale = false;
    }
    ++r.iterations;
    // The model's minimiser in the box of half-width `radius` around r.u (inside the cube).
    const Eigen::VectorXd lo = (r.u.array() - radius).max(0.0).matrix();
    const Eigen::VectorXd hi = (r.u.array() + radius).min(1.0).matrix();
    const Eigen::VectorXd span = (hi - lo).cwiseMax(1e-12);
    auto to_u = [&](const Eigen::VectorXd& v) -> Eigen::VectorXd {
      return lo + v.cwiseMax(0.0).cwiseMin(1.0).cwiseProduct(span);
    };
    auto model_error = [&](const Eigen::VectorXd& v) {
      ++r.model_evaluations;
      return shape_error(r.model.Shapes(to_u(v)));
    };
    NelderMeadOptions inner;
    inner.starts = 1;
    inner.centres = {(r.u - lo).cwiseQuotient(span)};
    inner.initial_step = 0.25;
    inner.xtol_abs = 0.5 * o.xtol / span.maxCoeff();
    inner.ftol_rel = 1e-8;
    inner.max_evaluations = 200;
    inner.merge_radius = 0;
    inner.basin_radius = 0;
    const double model_here = model_error(inner.centres.front());
    const NelderMeadResult m = MinimizeNelderMead(model_error, static_cast<int>(n), inner);
    const Eigen::VectorXd trial = to_u(m.u);
    const double step = (trial - r.u).cwiseAbs().maxCoeff();
    const double predicted = model_here - m.value;
    if (step < o.xtol || predicted <= 0) {  // the model's minimum is here
      r.converged = true;
      return r;
    }
    if (stop_requested()) {
      r.stopped = true;
      return r;
    }
    const std::vector<Eigen::VectorXd> predicted_shapes = r.model.Shapes(trial);
    ShapeSample next = solve(trial, &predicted_shapes);
    const double actual = current.error - (next.ok ? next.error : HUGE_VAL);
    SimplexTraceRow row;
    row.start = 0;
    row.iteration = r.iterations;
    row.evaluation = r.solves;
    row.intermediate = row.worst = next.ok ? next.error : HUGE_VAL;
    const double rho = actual / predicted;
    if (next.ok && actual > 0) {
      r.u = trial;
      r.value = next.error;
      current = std::move(next);
      stale = true;
      if (rho > 0.75 && step > 0.9 * radius) radius = std::min(2 * radius, o.max_radius);
      if (rho < 0.25) radius = std::max(0.5 * step, o.xtol);
    } else {
      radius = 0.5 * step;
    }
    row.best = r.value;
    row.best_u = r.u;
    r.trace.push_back(row);
    if (radius < o.xtol) {
      // Only after a rejected step: the model at r.u is current, and no step longer than the
      // resolution lowers the error.
      r.converged = true;
      return r;
    }
  }
  // Out of iterations: leave a model built at the point returned.
  if (stale) build_model();
  return r;
}

}  // namespace pliant::calibration
