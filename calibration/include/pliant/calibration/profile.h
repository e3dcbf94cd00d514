// The profile of the calibration error along Poisson's ratio: for each nu, the least error
// over Young's modulus, e_p(nu) = min_E e(E, nu).
//
// A recording that pins E down but not nu (a lying cylinder, whose sag depends on E and nu
// almost only through one combination of them) leaves a valley along a curve in the (E, nu)
// plane. A Hessian at the optimum sees the valley's curvature there and nothing of its extent;
// the profile follows the valley's floor. Under the likelihood the statistical uncertainty
// assumes, (e_p(nu) - e*) / kappa is the profile deviance, asymptotically chi-square with one
// degree of freedom [Venzon & Moolgavkar 1988; Pawitan, "In All Likelihood", 2001, ch. 2.9],
// so the nu within the threshold e* + 3.84 kappa form the 95 % profile interval; kappa is the
// caller's (the calibration takes it from its statistical sigma of nu, so that a quadratic
// valley gives back its interval).
//
// Each profile value needs an equilibrium at every (E, nu) the minimisation over E tries. A
// linear-elastic body's displacement under fixed loads scales as 1/E, so the shapes along the
// valley are modelled from solves at a few nodes nu_j alone, each at its own E_j:
//
//     x(E, nu) = X + sum_j L_j(nu) (E_j / E) a_j,      a_j = x(E_j, nu_j) - X,
//
// L_j the quadratic Lagrange weights of the three nodes nearest nu (exact at every node, and
// exact everywhere for a linear-elastic body whose displacement is quadratic in nu between
// them). The nodes are solved as the profile walks outwards from the optimum, each at the E
// the valley had reached there, so that the 1/E scaling is used over a short range only.
// Other fitted fields stay at their optimum.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "pliant/calibration/linearised_search.h"

namespace pliant::calibration {

struct ProfileOptions {
  double grid_step = 0.025;  ///< nu between profile points
  /// Largest nu between solved nodes; nearer nu = 0.5, where the body becomes incompressible
  /// and the shapes change fastest, half the distance to 0.5, but at least min_node_step.
  double node_step = 0.1;
  double min_node_step = 0.02;
  /// A side ends after this many points above the threshold in a row, or at its bound.
  int points_above = 2;
  /// The minimisation over ln E at each nu: within +- bracket of the last point's ln E (moved
  /// and repeated when the minimum is at an end), to `tolerance` in ln E.
  double bracket = 0.15;
  double tolerance = 2e-3;
  bool check = true;  ///< solve the points nearest the crossings (NuProfile::checks)
  const std::atomic<bool>* stop = nullptr;  ///< checked before each solve
};

struct ProfilePoint {
  double nu = 0;
  double error = 0;  ///< e_p(nu), m^2
  double young = 0;  ///< the E that attains it, Pa
};

/// A profile point solved for real: the modelled error against eq. (4) of the equilibrium.
struct ProfileCheck {
  double nu = 0, young = 0;
  double model_error = 0, real_error = 0;  ///< m^2; real_error +inf: no equilibrium
};

struct NuProfile {
  bool computed = false;
  std::vector<ProfilePoint> points;  ///< ascending nu, the optimum among them
  std::vector<double> nodes;         ///< the nu solved (the optimum's included), ascending
  double optimum_error = 0;          ///< e*, the caller's optimum
  /// The least error along the profile and its nu: below e* when the search stopped short
  /// of the valley's floor (the threshold and the crossings are then taken from it).
  double least_error = 0, least_nu = 0, least_young = 0;
  double threshold = 0;              ///< least_error + the caller's 95 % increment
  /// Where the profile crosses the threshold on either side (linear interpolation between
  /// points), or the last point reached when a side ends without crossing it.
  double low = 0, high = 0;
  /// A side that stayed below the threshold up to the nu bound (or to where a node found no
  /// equilibrium: see note): the interval extends at least that far.
  bool low_open = false, high_open = false;
  /// The points nearest the two crossings, solved at their (E, nu) (ProfileOptions::check):
  /// how far the modelled shapes are from the equilibria there.
  std::vector<ProfileCheck> checks;
  int solves = 0;              ///< node and check solves (each frame once)
  int model_evaluations = 0;   ///< errors of modelled shapes
  std::string note;            ///< why a side ended early, if it did
  double extent() const { return high - low; }
};

/// The shapes of every frame (flat 3N vectors, rest shapes `rest`) at (E, nu), starting Newton
/// from `guess` when not null; the other fitted fields at their optimum.
using ProfileSolve = std::function<ShapeSample(double young, double nu,
                                               const std::vector<Eigen::VectorXd>* guess)>;

/// Walks the profile outwards from the optimum (young*, nu*) whose shapes and error are
/// `optimum`, inside [nu_lower, nu_upper] and E in [young_lower, young_upper]. `increment` is
/// the threshold's height above e* (3.84 kappa for 95 %). `shape_error` is eq. (4) of given
/// shapes. Throws nothing for physics: a node without equilibrium ends its side (note).
NuProfile ProfileAlongNu(const ProfileSolve& solve,
                         const std::function<double(const std::vector<Eigen::VectorXd>&)>& shape_error,
                         const std::vector<Eigen::VectorXd>& rest, const ShapeSample& optimum,
                         double young, double nu, double young_lower, double young_upper,
                         double nu_lower, double nu_upper, double increment,
                         const ProfileOptions& options = {});

/// The profile as a picture: e_p(nu) - e_min with the threshold, the 95 % interval and the
/// solved nodes, and the E along the valley below it (calibration/src/plot_plplot.cc).
void WriteProfilePlot(const NuProfile& profile, const std::filesystem::path& png);

}  // namespace pliant::calibration
