// Bounded Nelder-Mead [Nelder & Mead 1965] from several starting simplexes, on NLopt's
// LN_NELDERMEAD (which handles the bounds by projection), in the unit cube [0, 1]^n of the
// fitted parameters' scaled coordinates (press_simulation.h: log for moduli). As the paper
// (Ficuciello et al. 2018, Sec. II-A, Fig. 3), several starts guard against a local minimum;
// the best result over the starts wins.
//
// The trace: NLopt does not expose its simplex, so it is reconstructed from the objective
// calls of each start: after every call past the first n + 1, the simplex is taken as the n + 1
// best distinct points evaluated so far in that start (exact for the accepted reflections,
// expansions and contractions; after a shrink it keeps older points that the real simplex has
// replaced, so its worst value may lag). Each row gives the best, intermediate (median) and
// worst value of that simplex, the paper's Fig. 3.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <functional>
#include <vector>

namespace pliant::calibration {

struct NelderMeadOptions {
  int starts = 3;                 ///< starting simplexes (Latin-hypercube spread centres)
  double initial_step = 0.15;     ///< initial simplex edge, unit-cube units
  /// Stop when a step moves every coordinate less than this (unit cube), or the value changes
  /// by less than ftol_rel of itself. 1e-3 of the default nu range is 5e-4 in nu, a tenth of
  /// the statistical sigma_nu of a typical recording (docs/calibration.md).
  double xtol_abs = 1e-3;
  double ftol_rel = 1e-6;
  int max_evaluations = 200;      ///< per start
  /// Clustering of the starts [Rinnooy Kan & Timmer 1987, multi-level single linkage]: a start
  /// whose best point comes within this distance (unit cube, max norm) of where an earlier
  /// start ended, with a value no better than that end's, is in the same basin and is stopped
  /// there (StartResult::merged_into); it would only converge to the same minimum. 0: every
  /// start runs to convergence.
  double merge_radius = 0.02;
  /// Hill-valley clustering [Ursem 1999; Maree et al. 2018]: a start whose best point comes
  /// within this distance (unit cube, max norm) of where an earlier start ended, with a value
  /// no better than that end's, is tested for a hill between the two: the objective at
  /// k = ceil(d / basin_test_spacing) evenly spaced interior points of the segment (d its max
  /// norm length). If none exceeds the larger of the two end values, no hill separates them:
  /// the start is in that basin and is stopped (merged_into), unless a test point is below
  /// the earlier end (which then is not its basin's floor). A failed test is repeated only
  /// once the distance has halved. The test points are objective calls of the start
  /// (StartResult::basin_test_evaluations). 0: no test, merge_radius alone.
  double basin_radius = 0.25;
  double basin_test_spacing = 0.125;
  /// Explicit starting centres (unit cube); empty: StartingPoints(dimension, starts). When
  /// given, `starts` is their number.
  std::vector<Eigen::VectorXd> centres;
  /// Checked before each objective call (may be null): once set, the search stops there (no
  /// further call), NelderMeadResult::stopped is set and the best point evaluated so far is
  /// the result. A signal handler may set it (a lock-free atomic store is async-signal-safe).
  const std::atomic<bool>* stop = nullptr;
};

struct SimplexTraceRow {
  int start = 0;
  int iteration = 0;   ///< objective call index within the start, from n + 1
  int evaluation = 0;  ///< objective call index over all starts
  double best = 0, intermediate = 0, worst = 0;
  Eigen::VectorXd best_u;  ///< unit-cube point of the best vertex
};

struct StartResult {
  Eigen::VectorXd u0;  ///< centre of the starting simplex
  Eigen::VectorXd u;   ///< where it ended
  double value = 0;
  int evaluations = 0;
  int nlopt_result = 0;  ///< nlopt::result code (-5, forced stop, when merged or stopped)
  int merged_into = -1;  ///< the earlier start whose basin it entered, or -1
  int basin_test_evaluations = 0;  ///< objective calls of its hill-valley tests
};

struct NelderMeadResult {
  Eigen::VectorXd u;  ///< best point over all starts
  double value = 0;
  int evaluations = 0;  ///< objective calls over all starts
  std::vector<StartResult> starts;
  std::vector<SimplexTraceRow> trace;
  /// NelderMeadOptions::stop was set: the starts after the one it stopped did not run (a
  /// start stopped before its first call is not in `starts`); u is empty if nothing was
  /// evaluated.
  bool stopped = false;
};

/// The starting centres: start s, coordinate i at ((s + i) mod K + 0.5) / K (K = starts), a
/// Latin hypercube, so the starts differ in every coordinate.
std::vector<Eigen::VectorXd> StartingPoints(int dimension, int starts);

/// Minimises f over [0, 1]^dimension. `f` must be deterministic and finite where it can be
/// (non-finite values are treated as +huge). `on_evaluation` (may be empty) is called after
/// each objective call with (start, evaluation, value, best so far).
NelderMeadResult MinimizeNelderMead(
    const std::function<double(const Eigen::VectorXd&)>& f, int dimension,
    const NelderMeadOptions& options,
    const std::function<void(int, int, double, double)>& on_evaluation = {});

}  // namespace pliant::calibration
