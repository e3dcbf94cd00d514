#include "pliant/inverse/trajectory.h"

#include <fstream>
#include <sstream>

#include "pliant/core/field_traits.h"

namespace pliant::inverse {

std::vector<Eigen::Vector3d> Interpolate(const Waypoints& w, double t) {
  std::vector<Eigen::Vector3d> p;
  Interpolate(w, t, &p);
  return p;
}

void Interpolate(const Waypoints& w, double t, std::vector<Eigen::Vector3d>* out) {
  if (w.times.empty()) {
    out->clear();
    return;
  }
  if (t <= w.times.front()) {
    *out = w.points.front();
    return;
  }
  if (t >= w.times.back()) {
    *out = w.points.back();
    return;
  }
  const auto it = std::upper_bound(w.times.begin(), w.times.end(), t);
  const size_t j = static_cast<size_t>(it - w.times.begin());  // times[j-1] <= t < times[j]
  const double s = (t - w.times[j - 1]) / (w.times[j] - w.times[j - 1]);
  std::vector<Eigen::Vector3d>& p = *out;
  p.resize(w.points[j].size());
  for (size_t k = 0; k < p.size(); ++k) p[k] = (1 - s) * w.points[j - 1][k] + s * w.points[j][k];
}

void CheckWaypoints(const Waypoints& w, const core::SourceLocation& where, const std::string& who) {
  PLIANT_CHECK_INPUT(!w.times.empty(), where, who, ": no waypoint");
  PLIANT_CHECK_INPUT(w.points.size() == w.times.size(), where, who, ": ", w.times.size(),
                     " times but ", w.points.size(), " waypoints");
  for (size_t j = 0; j < w.times.size(); ++j) {
    PLIANT_CHECK_INPUT(w.points[j].size() == w.points[0].size() && !w.points[j].empty(), where,
                       who, ": waypoint ", j, " has ", w.points[j].size(), " points, expected ",
                       w.points[0].size());
    PLIANT_CHECK_INPUT(j == 0 || w.times[j] > w.times[j - 1], where, who, ": times must increase, "
                       "but waypoint ", j, " has t = ", w.times[j], " after t = ", w.times[j - 1]);
  }
}

Waypoints ReadWaypointsCsv(const std::string& path) {
  std::ifstream in(path);
  PLIANT_CHECK_INPUT(in.good(), (core::SourceLocation{path, 0}), "cannot read waypoint file '",
                     path, "'");
  Waypoints w;
  std::string line;
  int number = 0;
  size_t columns = 0;
  bool first_data = true;
  while (std::getline(in, line)) {
    ++number;
    const auto tokens = core::SplitTokens(line);
    if (tokens.empty() || tokens[0].front() == '#') continue;
    std::vector<double> values(tokens.size());
    std::string error;
    for (size_t k = 0; k < tokens.size() && error.empty(); ++k)
      error = core::ParseDouble(tokens[k], &values[k]);
    if (!error.empty()) {
      if (first_data && w.times.empty() && number == 1) continue;  // a header line
      PLIANT_CHECK_INPUT(false, (core::SourceLocation{path, number}), "waypoint: ", error);
    }
    first_data = false;
    if (columns == 0) columns = values.size();
    PLIANT_CHECK_INPUT(values.size() == columns && (columns - 1) % 3 == 0 && columns >= 4,
                       (core::SourceLocation{path, number}), "waypoint has ", values.size(),
                       " columns, expected t then x y z per point (", columns == values.size()
                           ? std::string("1 + 3 K")
                           : std::to_string(columns),
                       ")");
    PLIANT_CHECK_INPUT(w.times.empty() || values[0] > w.times.back(),
                       (core::SourceLocation{path, number}), "waypoint time ", values[0],
                       " does not increase (previous ", w.times.empty() ? 0.0 : w.times.back(),
                       ")");
    w.times.push_back(values[0]);
    std::vector<Eigen::Vector3d> p;
    for (size_t k = 1; k + 2 < values.size(); k += 3)
      p.emplace_back(values[k], values[k + 1], values[k + 2]);
    w.points.push_back(std::move(p));
  }
  PLIANT_CHECK_INPUT(!w.times.empty(), (core::SourceLocation{path, 0}), "waypoint file '", path,
                     "' has no waypoint");
  return w;
}

}  // namespace pliant::inverse
