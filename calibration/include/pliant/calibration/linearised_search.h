// Minimisation of the calibration error over a linearised forward model: a trust-region
// Gauss-Newton method in the simulated shapes rather than in the error.
//
// Each evaluation of eq. (4) costs one equilibrium solve per frame, while eq. (4) itself (the
// visibility and the nearest-neighbour distances of given shapes) is cheap. Near a point u the
// shapes are, to first order in the unit-cube step d = u' - u,
//
//     x(u') = x(u) + sum_j J_j d_j,          J_j = (x(u + h e_j) - x(u)) / h,
//
// except along a fitted Young's modulus (a log-scaled `*.youngModulus`, index s), along which a
// linear-elastic body's displacement scales exactly as 1/E. With c = d(ln E)/du_s,
// X the rest shape and a = x(u) - X,
//
//     x(u') = X + exp(-c d_s) (a + sum_{j != s} J_j d_j) + (J_s + c a) d_s,
//
// whose derivative at d = 0 is J, and which is exact when the shapes do scale as 1/E (then
// J_s = -c a). The search (Conn, Gould & Toint, "Trust-Region Methods", SIAM 2000, ch. 6)
// minimises the error of the model's shapes by Nelder-Mead inside a box of half-width r
// around u, evaluates the real error at the model's minimiser, accepts it if the real error
// fell, and grows or shrinks r by the ratio of the real to the predicted decrease. Each
// iteration costs n + 1 solves per frame (n sensitivities, one trial); the Nelder-Mead search
// over the real error typically needs several tens.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <functional>
#include <vector>

#include "pliant/calibration/nelder_mead.h"

namespace pliant::calibration {

struct LinearisedSearchOptions {
  double sensitivity_step = 0.01;  ///< h, unit-cube units (a warm-started solve)
  double initial_radius = 0.05;    ///< trust-region half-width, unit cube, max norm
  double max_radius = 0.25;
  /// Converged when the model's minimiser is within xtol (unit cube, max norm) of the current
  /// point, or the trust region has shrunk below it.
  double xtol = 1e-3;
  int max_iterations = 20;
  /// Index of the parameter along which the displacement scales as 1/value (a log-scaled
  /// Young's modulus), -1 for none; and its d(ln value)/du.
  int scaled_parameter = -1;
  double scaled_natural_per_unit = 1.0;
  const std::atomic<bool>* stop = nullptr;  ///< checked before each solve
};

/// The shapes of every frame at a point: flat 3N position vectors.
struct ShapeSample {
  double error = 0;
  bool ok = false;  ///< every frame found its equilibrium and the error is finite
  std::vector<Eigen::VectorXd> shapes;
};

/// The first-order model of the shapes around a point (see the file comment).
class LinearisedShapeModel {
 public:
  LinearisedShapeModel() = default;
  LinearisedShapeModel(std::vector<Eigen::VectorXd> rest, Eigen::VectorXd u,
                       std::vector<Eigen::VectorXd> shapes,
                       std::vector<std::vector<Eigen::VectorXd>> jacobian, int scaled,
                       double scaled_natural_per_unit);
  /// The model's shapes at u' (one per frame).
  std::vector<Eigen::VectorXd> Shapes(const Eigen::VectorXd& u) const;
  const Eigen::VectorXd& centre() const { return u_; }
  bool empty() const { return shapes_.empty(); }

 private:
  std::vector<Eigen::VectorXd> rest_;
  Eigen::VectorXd u_;
  std::vector<Eigen::VectorXd> shapes_;
  std::vector<std::vector<Eigen::VectorXd>> jacobian_;  ///< [parameter][frame]
  int scaled_ = -1;
  double c_ = 1.0;
};

struct LinearisedSearchResult {
  Eigen::VectorXd u;   ///< best point solved
  double value = 0;    ///< its real error
  int iterations = 0;  ///< trust-region iterations
  int solves = 0;      ///< calls of `exact`
  int model_evaluations = 0;  ///< calls of `shape_error`
  bool converged = false;
  bool stopped = false;  ///< options.stop was set
  bool failed = false;   ///< the starting point (or a sensitivity there) found no equilibrium
  /// The model at u, built from solves at u (valid when converged: its sensitivities are those
  /// of the optimum, for the Hessian of the uncertainty).
  LinearisedShapeModel model;
  std::vector<SimplexTraceRow> trace;  ///< one row per iteration: best = accepted, worst = trial
};

/// `exact(u, guess)` solves every frame at u (starting from `guess`, the model's shapes there,
/// when not null) and returns the error and the shapes; `shape_error`
/// returns eq. (4) of given shapes; `rest` are the rest shapes (one per frame). `on_solve`
/// (may be empty) is called after each solve with (iteration, solve index, value, best).
LinearisedSearchResult MinimizeLinearisedModel(
    const std::function<ShapeSample(const Eigen::VectorXd&, const std::vector<Eigen::VectorXd>*)>&
        exact,
    const std::function<double(const std::vector<Eigen::VectorXd>&)>& shape_error,
    const std::vector<Eigen::VectorXd>& rest, const Eigen::VectorXd& start,
    const LinearisedSearchOptions& options,
    const std::function<void(int, int, double, double)>& on_solve = {});

}  // namespace pliant::calibration
