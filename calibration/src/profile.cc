// The profile of the calibration error along nu. See profile.h.
#include "pliant/calibration/profile.h"

#include <algorithm>
#include <boost/math/tools/minima.hpp>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>

#include "pliant/core/error.h"

namespace pliant::calibration {

namespace {

struct Node {
  double nu = 0;
  double young = 0;                      ///< E_j, at which it was solved
  std::vector<Eigen::VectorXd> displacement;  ///< a_j, per frame
};

// x(E, nu) = X + sum_j L_j(nu) (E_j / E) a_j over the three nodes nearest nu (two when only
// two exist).
std::vector<Eigen::VectorXd> ModelShapes(const std::vector<Node>& nodes,
                                         const std::vector<Eigen::VectorXd>& rest, double young,
                                         double nu) {
  std::vector<const Node*> near;
  for (const auto& n : nodes) near.push_back(&n);
  std::sort(near.begin(), near.end(), [&](const Node* a, const Node* b) {
    return std::abs(a->nu - nu) < std::abs(b->nu - nu);
  });
  near.resize(std::min<std::size_t>(near.size(), 3));
  std::vector<Eigen::VectorXd> out = rest;
  for (std::size_t j = 0; j < near.size(); ++j) {
    double l = 1;
    for (std::size_t k = 0; k < near.size(); ++k)
      if (k != j) l *= (nu - near[k]->nu) / (near[j]->nu - near[k]->nu);
    const double w = l * near[j]->young / young;
    for (std::size_t f = 0; f < out.size(); ++f) out[f] += w * near[j]->displacement[f];
  }
  return out;
}

}  // namespace

NuProfile ProfileAlongNu(
    const ProfileSolve& solve,
    const std::function<double(const std::vector<Eigen::VectorXd>&)>& shape_error,
    const std::vector<Eigen::VectorXd>& rest, const ShapeSample& optimum, double young, double nu,
    double young_lower, double young_upper, double nu_lower, double nu_upper, double increment,
    const ProfileOptions& options) {
  PLIANT_ASSERT(optimum.ok && optimum.shapes.size() == rest.size());
  PLIANT_ASSERT(young > 0 && young_lower > 0 && young_lower < young_upper);
  PLIANT_ASSERT(nu_lower < nu_upper && options.grid_step > 0 && options.node_step > 0);
  NuProfile p;
  p.optimum_error = optimum.error;
  p.threshold = optimum.error + increment;
  std::vector<Node> nodes(1);
  nodes[0].nu = nu;
  nodes[0].young = young;
  for (std::size_t f = 0; f < rest.size(); ++f)
    nodes[0].displacement.push_back(optimum.shapes[f] - rest[f]);
  const double ln_lo = std::log(young_lower), ln_hi = std::log(young_upper);
  auto stopped = [&] { return options.stop != nullptr && options.stop->load(); };

  // The least modelled error over ln E near `ln_e`, at `at`. Brent's tolerance is relative
  // to the argument, so it searches over y = 1 + ln E - ln_e, which is near 1.
  auto minimise = [&](double at, double ln_e) {
    auto f = [&](double y) {
      ++p.model_evaluations;
      const double e = shape_error(ModelShapes(nodes, rest, std::exp(ln_e + y - 1), at));
      return std::isfinite(e) ? e : std::numeric_limits<double>::max();
    };
    const int bits = std::max(4, static_cast<int>(std::ceil(-std::log2(options.tolerance))));
    std::pair<double, double> best{1.0, f(1.0)};
    for (int round = 0; round < 4; ++round) {  // move the bracket while the minimum is at an end
      const double a = std::max(ln_lo - ln_e + 1, best.first - options.bracket);
      const double b = std::min(ln_hi - ln_e + 1, best.first + options.bracket);
      std::uintmax_t iterations = 40;
      const auto m = boost::math::tools::brent_find_minima(f, a, b, bits, iterations);
      if (m.second < best.second) best = m;
      const double margin = 2 * options.tolerance;
      if (!((best.first < a + margin && a > ln_lo - ln_e + 1) ||
            (best.first > b - margin && b < ln_hi - ln_e + 1)))
        break;
    }
    best.first += ln_e - 1;
    return best;
  };

  // A node at `node_nu` solved at E = node_e, starting Newton from the model's shapes there.
  auto add_node = [&](double node_nu, double node_e) {
    if (stopped()) {
      p.note = "stopped";
      return false;
    }
    const std::vector<Eigen::VectorXd> guess = ModelShapes(nodes, rest, node_e, node_nu);
    const ShapeSample s = solve(node_e, node_nu, &guess);
    ++p.solves;
    if (!s.ok) {
      p.note += core::StrCat(p.note.empty() ? "" : "; ", "no equilibrium at nu = ", node_nu,
                             ", E = ", node_e, " Pa: the profile ends there");
      return false;
    }
    Node n;
    n.nu = node_nu;
    n.young = node_e;
    for (std::size_t f = 0; f < rest.size(); ++f) n.displacement.push_back(s.shapes[f] - rest[f]);
    nodes.push_back(std::move(n));
    return true;
  };
  auto node_step = [&](double from) {
    return std::max(options.min_node_step, std::min(options.node_step, (0.5 - from) / 2));
  };
  // Three nodes before the walk, so that the interpolation is quadratic from the first point:
  // one on each side of the optimum, or two on the side away from a bound it sits at. A side
  // whose first node finds no equilibrium ends at the optimum.
  bool dead[2] = {false, false};  // [low side, high side]
  {
    const bool at_low = nu - nu_lower <= 1e-12, at_high = nu_upper - nu <= 1e-12;
    if (!at_low) dead[0] = !add_node(std::max(nu_lower, nu - node_step(nu)), young);
    if (!at_high) dead[1] = !add_node(std::min(nu_upper, nu + node_step(nu)), young);
    if (at_low != at_high && nodes.size() == 2) {
      const double far = nodes[1].nu;
      const double next = at_low ? std::min(nu_upper, far + node_step(far))
                                 : std::max(nu_lower, far - node_step(far));
      if (std::abs(next - far) > 1e-12) dead[at_low ? 1 : 0] = !add_node(next, young);
    }
  }

  std::vector<ProfilePoint> below, above;  // walked from the optimum outwards
  for (const int side : {-1, 1}) {
    const double bound = side < 0 ? nu_lower : nu_upper;
    std::vector<ProfilePoint>& walked = side < 0 ? below : above;
    double at = nu, ln_e = std::log(young);
    int over = 0;
    bool open = false;
    while (true) {
      if (side * (bound - at) <= 1e-12) {
        open = over == 0;
        break;
      }
      double next = side < 0 ? std::max(bound, at - options.grid_step)
                             : std::min(bound, at + options.grid_step);
      if (std::abs(next - bound) < 1e-9) next = bound;
      // The farthest node on this side must reach `next`.
      double far = nu;
      for (const auto& n : nodes)
        if (side * (n.nu - far) > 0) far = n.nu;
      bool failed = dead[side > 0];
      while (!failed && side * (next - far) > 1e-12) {
        const double node_nu = side < 0 ? std::max(bound, far - node_step(far))
                                         : std::min(bound, far + node_step(far));
        failed = !add_node(node_nu, std::exp(ln_e));
        far = node_nu;
      }
      if (failed) {
        open = over == 0;
        break;
      }
      const auto m = minimise(next, ln_e);
      walked.push_back({next, m.second, std::exp(m.first)});
      at = next;
      ln_e = m.first;
      over = m.second > p.threshold ? over + 1 : 0;
      if (over >= options.points_above) break;
    }
    (side < 0 ? p.low_open : p.high_open) = open;
  }

  p.points.assign(below.rbegin(), below.rend());
  p.points.push_back({nu, optimum.error, young});
  p.points.insert(p.points.end(), above.begin(), above.end());
  for (const auto& n : nodes) p.nodes.push_back(n.nu);
  std::sort(p.nodes.begin(), p.nodes.end());

  // The crossings: the first point above the threshold on either side of the least point,
  // found by linear interpolation of sqrt(e_p - e_min) between it and the point before (exact for a
  // quadratic valley, whose root grows linearly with the distance from the optimum: a linear
  // interpolation of e_p itself would put the crossing too near when the first point is
  // already above the threshold).
  int centre = static_cast<int>(below.size());
  for (int k = 0; k < static_cast<int>(p.points.size()); ++k)
    if (p.points[k].error < p.points[centre].error) centre = k;
  p.least_error = p.points[centre].error;
  p.least_nu = p.points[centre].nu;
  p.least_young = p.points[centre].young;
  p.threshold = p.least_error + increment;
  auto root = [&](double e) { return std::sqrt(std::max(0.0, e - p.least_error)); };
  std::size_t last_in[2] = {0, 0};  // the point before each crossing
  // A side is open when its walk ended at a bound or a node without equilibrium (`open`) and
  // every point from the least one to its end is within the threshold.
  auto crossing = [&](int step, bool* open) {
    int i = centre;
    while (i + step >= 0 && i + step < static_cast<int>(p.points.size()) &&
           p.points[i + step].error <= p.threshold)
      i += step;
    last_in[step > 0] = static_cast<std::size_t>(i);
    const int j = i + step;
    const bool reached_end = j < 0 || j >= static_cast<int>(p.points.size());
    *open = *open && reached_end;
    if (reached_end) return p.points[i].nu;
    const ProfilePoint &in = p.points[i], &out = p.points[j];
    const double t = (root(p.threshold) - root(in.error)) / (root(out.error) - root(in.error));
    return in.nu + std::clamp(t, 0.0, 1.0) * (out.nu - in.nu);
  };
  p.low = crossing(-1, &p.low_open);
  p.high = crossing(1, &p.high_open);
  if (options.check) {
    // On each side, the nearer to the crossing of the two points around it (not the optimum).
    std::vector<std::size_t> at;
    for (const int side : {0, 1}) {
      const int step = side ? 1 : -1;
      const double c = side ? p.high : p.low;
      const int i = static_cast<int>(last_in[side]), j = i + step;
      int best = i;
      if (j >= 0 && j < static_cast<int>(p.points.size()) &&
          (i == centre || std::abs(p.points[j].nu - c) < std::abs(p.points[i].nu - c)))
        best = j;
      if (best != centre) at.push_back(static_cast<std::size_t>(best));
    }
    for (const std::size_t k : at) {
      if (stopped()) break;
      const ProfilePoint& q = p.points[k];
      const std::vector<Eigen::VectorXd> guess = ModelShapes(nodes, rest, q.young, q.nu);
      const ShapeSample s = solve(q.young, q.nu, &guess);
      ++p.solves;
      p.checks.push_back({q.nu, q.young, q.error,
                          s.ok ? s.error : std::numeric_limits<double>::infinity()});
    }
  }
  p.computed = true;
  return p;
}

}  // namespace pliant::calibration
