// Target trajectories: waypoints (t_j, P_j) with P_j a set of K points, linearly interpolated in
// time and held constant before the first and after the last waypoint (the paper's "task
// planning module providing predefined trajectories" [Ficuciello et al. 2018, Sec. IV]).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "pliant/core/error.h"

namespace pliant::inverse {

struct Waypoints {
  std::vector<double> times;                         ///< strictly increasing (s)
  std::vector<std::vector<Eigen::Vector3d>> points;  ///< one set of K points per time (m)
  int points_per_waypoint() const { return points.empty() ? 0 : static_cast<int>(points[0].size()); }
};

/// P(t): linear between the bracketing waypoints, clamped outside [t_0, t_last].
std::vector<Eigen::Vector3d> Interpolate(const Waypoints& w, double t);
/// The same into `out`, resized to K (no allocation when it already holds K points).
void Interpolate(const Waypoints& w, double t, std::vector<Eigen::Vector3d>* out);

/// Reads a CSV file with one waypoint per line: `t, x0, y0, z0, x1, y1, z1, ...` (s, m). Lines
/// starting with '#' and a first line that is not numeric (a header) are skipped. Throws
/// core::InputError `file:line: error: ...` for a bad number, a wrong column count, times that do
/// not increase, or a file that cannot be read / has no waypoint.
Waypoints ReadWaypointsCsv(const std::string& path);

/// Checks sizes and increasing times; `where` and `who` name the input in the message.
void CheckWaypoints(const Waypoints& w, const core::SourceLocation& where, const std::string& who);

}  // namespace pliant::inverse
