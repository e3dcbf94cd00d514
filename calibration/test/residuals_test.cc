// Eq. (4) against brute-force nearest neighbours, and its exact value in a case done by hand.
#include "pliant/calibration/residuals.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <utility>

namespace pliant::calibration {
namespace {

double BruteNearest2(const Eigen::Vector3d& q, const std::vector<Eigen::Vector3d>& s) {
  double best = HUGE_VAL;
  for (const auto& p : s) best = std::min(best, (p - q).squaredNorm());
  return best;
}

TEST(ChamferError, MatchesBruteForce) {
  std::mt19937 rng(7);
  std::normal_distribution<double> g(0.0, 0.02);
  std::vector<Eigen::Vector3d> x(300), y(2000);
  for (auto& p : x) p = {g(rng), g(rng), g(rng)};
  for (auto& p : y) p = {g(rng), g(rng), g(rng) + 0.003};
  std::vector<bool> visible(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) visible[i] = (i % 3) != 0;
  const PointTree tree(y);
  const double alpha = 0.7;
  const ChamferResult r = ChamferError(x, visible, tree, alpha);
  std::vector<Eigen::Vector3d> xv;
  double sx = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!visible[i]) {
      EXPECT_TRUE(std::isnan(r.vertex_residual[i]));
      continue;
    }
    xv.push_back(x[i]);
    const double d2 = BruteNearest2(x[i], y);
    sx += d2;
    EXPECT_NEAR(r.vertex_residual[i], std::sqrt(d2), 1e-15);
  }
  double sy = 0;
  for (std::size_t j = 0; j < y.size(); ++j) {
    const double d2 = BruteNearest2(y[j], xv);
    sy += d2;
    EXPECT_NEAR(r.cloud_residual[j], std::sqrt(d2), 1e-15);
  }
  EXPECT_EQ(r.n_visible, 200);
  EXPECT_EQ(r.n_cloud, 2000);
  EXPECT_NEAR(r.term_x, sx / 200, 1e-18);
  EXPECT_NEAR(r.term_y, sy / 2000, 1e-18);
  EXPECT_NEAR(r.error, sx / 200 + alpha * sy / 2000, 1e-18);
}

TEST(ChamferError, HandComputedCase) {
  // X_V = {(0,0,0), (1,0,0)}, Y = {(0,0,0.1), (1,0,0.3), (2,0,0)}:
  // term_x = (0.01 + 0.09) / 2 = 0.05; term_y = (0.01 + 0.09 + 1) / 3.
  const std::vector<Eigen::Vector3d> x = {{0, 0, 0}, {1, 0, 0}, {5, 5, 5}};
  const PointTree y({{0, 0, 0.1}, {1, 0, 0.3}, {2, 0, 0}});
  const ChamferResult r = ChamferError(x, {true, true, false}, y, 2.0);
  EXPECT_NEAR(r.term_x, 0.05, 1e-15);
  EXPECT_NEAR(r.term_y, 1.1 / 3, 1e-15);
  EXPECT_NEAR(r.error, 0.05 + 2.2 / 3, 1e-15);
}

TEST(ChamferError, NothingVisibleIsInfinite) {
  const PointTree y({{0, 0, 0}});
  EXPECT_TRUE(std::isinf(ChamferError({{1, 1, 1}}, std::vector<bool>{false}, y, 1.0).error));
}

TEST(ChamferError, TwoSetsVersionMatchesBruteForce) {
  // model_x for the first term, the superset model_y for the second.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.05, 0.05);
  std::vector<Eigen::Vector3d> mx(100), my, y(500);
  for (auto& p : mx) p = {u(rng), u(rng), u(rng)};
  my = mx;
  for (int k = 0; k < 80; ++k) my.push_back({u(rng), u(rng), u(rng)});
  for (auto& p : y) p = {u(rng), u(rng), u(rng)};
  const ChamferResult r = ChamferError(mx, my, PointTree(y), 0.5);
  double sx = 0, sy = 0;
  for (const auto& p : mx) sx += BruteNearest2(p, y);
  for (const auto& p : y) sy += BruteNearest2(p, my);
  EXPECT_NEAR(r.error, sx / 100 + 0.5 * sy / 500, 1e-16);
}

// The nearest point of a triangle by brute force, without Voronoi regions: the foot of the
// perpendicular if it falls inside (signed areas), the nearest points of the three edges, and
// a fine barycentric grid as a further check.
Eigen::Vector3d BruteClosest(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                             const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  Eigen::Vector3d best = a;
  auto consider = [&](const Eigen::Vector3d& q) {
    if ((q - p).squaredNorm() < (best - p).squaredNorm()) best = q;
  };
  const int n = 400;
  for (int i = 0; i <= n; ++i)
    for (int j = 0; i + j <= n; ++j) consider((i * a + j * b + (n - i - j) * c) / double(n));
  for (const auto& [u, v] : {std::pair{a, b}, std::pair{b, c}, std::pair{c, a}}) {
    const double t = std::clamp((v - u).dot(p - u) / (v - u).squaredNorm(), 0.0, 1.0);
    consider(u + t * (v - u));
  }
  const Eigen::Vector3d normal = (b - a).cross(c - a).normalized();
  const Eigen::Vector3d foot = p - normal.dot(p - a) * normal;
  if ((b - a).cross(foot - a).dot(normal) >= 0 && (c - b).cross(foot - b).dot(normal) >= 0 &&
      (a - c).cross(foot - c).dot(normal) >= 0)
    consider(foot);
  return best;
}

TEST(ClosestPointOnTriangle, MatchesBruteForceInEveryRegion) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 300; ++trial) {
    const Eigen::Vector3d a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng)),
        c(u(rng), u(rng), u(rng));
    const Eigen::Vector3d p = 1.5 * Eigen::Vector3d(u(rng), u(rng), u(rng));
    const Eigen::Vector3d q = ClosestPointOnTriangle(p, a, b, c);
    const Eigen::Vector3d r = BruteClosest(p, a, b, c);
    EXPECT_NEAR((q - p).norm(), (r - p).norm(), 1e-12) << "trial " << trial;
    EXPECT_NEAR((q - r).norm(), 0.0, 1e-6) << "trial " << trial;
  }
  // The face region exactly: the foot of the perpendicular.
  const Eigen::Vector3d q = ClosestPointOnTriangle({0.2, 0.3, 0.7}, {0, 0, 0}, {1, 0, 0}, {0, 1, 0});
  EXPECT_NEAR((q - Eigen::Vector3d(0.2, 0.3, 0)).norm(), 0, 1e-15);
  // A zero-area triangle: the nearest point of its segment.
  const Eigen::Vector3d d = ClosestPointOnTriangle({0.5, 1, 0}, {0, 0, 0}, {1, 0, 0}, {2, 0, 0});
  EXPECT_NEAR((d - Eigen::Vector3d(0.5, 0, 0)).norm(), 0, 1e-15);
}

// A closed, bumpy triangulated sphere (an icosahedron subdivided twice, radii perturbed).
void BumpySphere(std::mt19937& rng, std::vector<Eigen::Vector3d>* x,
                 std::vector<fem::Triangle>* tris) {
  const double g = (1 + std::sqrt(5.0)) / 2;
  *x = {{-1, g, 0}, {1, g, 0}, {-1, -g, 0}, {1, -g, 0}, {0, -1, g}, {0, 1, g},
        {0, -1, -g}, {0, 1, -g}, {g, 0, -1}, {g, 0, 1}, {-g, 0, -1}, {-g, 0, 1}};
  *tris = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
           {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
           {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
  for (int level = 0; level < 2; ++level) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int i, int j) {
      const std::pair<int, int> key{std::min(i, j), std::max(i, j)};
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      x->push_back(0.5 * ((*x)[i] + (*x)[j]));
      return mid[key] = static_cast<int>(x->size()) - 1;
    };
    std::vector<fem::Triangle> next;
    for (const auto& t : *tris) {
      const int a = midpoint(t[0], t[1]), b = midpoint(t[1], t[2]), c = midpoint(t[2], t[0]);
      next.insert(next.end(), {{t[0], a, c}, {t[1], b, a}, {t[2], c, b}, {a, b, c}});
    }
    *tris = next;
  }
  std::uniform_real_distribution<double> bump(0.8, 1.2);
  for (auto& p : *x) p = 0.05 * bump(rng) * p.normalized();
}

TEST(SurfaceDistance, MatchesBruteForceOverEveryTriangle) {
  std::mt19937 rng(5);
  std::vector<Eigen::Vector3d> x;
  std::vector<fem::Triangle> tris;
  BumpySphere(rng, &x, &tris);
  std::vector<bool> use(tris.size());
  for (std::size_t f = 0; f < tris.size(); ++f) use[f] = (f % 5) != 0;  // holes too
  std::normal_distribution<double> g(0.0, 0.06);
  for (int k : {1, 2, 4}) {
    const SurfaceDistance surface(x, tris, use, k);
    EXPECT_EQ(surface.num_triangles(), static_cast<int>(std::count(use.begin(), use.end(), true)));
    for (int trial = 0; trial < 2000; ++trial) {
      // Near the surface and far from it (down to the centre, out to 4 radii).
      const Eigen::Vector3d q = trial % 2 ? Eigen::Vector3d(g(rng), g(rng), g(rng))
                                          : Eigen::Vector3d(3 * g(rng), 3 * g(rng), 3 * g(rng));
      double brute = HUGE_VAL;
      for (std::size_t f = 0; f < tris.size(); ++f) {
        if (!use[f]) continue;
        const auto& t = tris[f];
        brute = std::min(brute, (ClosestPointOnTriangle(q, x[t[0]], x[t[1]], x[t[2]]) - q)
                                    .squaredNorm());
      }
      Eigen::Vector3d closest;
      const double d2 = surface.SquaredDistance(q, &closest);
      ASSERT_EQ(d2, brute) << "k " << k << " trial " << trial;
      EXPECT_NEAR((closest - q).squaredNorm(), d2, 1e-18);
    }
  }
}

TEST(CloudSurfaceDistance, EqualsTheFullQueryWhileTheSurfaceMovesAndItsFlagsChange) {
  // A calibration-like sequence: large steps, then ever smaller ones, a jump, flags that
  // change on the way. Every call must give SurfaceDistance's values exactly; the sweep must
  // answer almost every point, and the far points (beyond max_radius) by a full query.
  std::mt19937 rng(11);
  std::vector<Eigen::Vector3d> rest;
  std::vector<fem::Triangle> tris;
  BumpySphere(rng, &rest, &tris);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Eigen::Vector3d> cloud(3000);
  int far = 0;
  for (auto& q : cloud) {  // near the surface, some inside, a few far (3x the radius)
    const Eigen::Vector3d dir = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
    const bool near = std::uniform_int_distribution<int>(0, 30)(rng) != 0;
    far += !near;
    q = dir * (0.05 + 0.004 * g(rng)) * (near ? 1 : 3);
  }
  ASSERT_GT(far, 30);
  const PointTree cloud_tree(cloud);
  // Edge ~0.01 (a 2-level icosphere of radius 0.05): sweep radius 0.0025 to 0.01.
  CloudSurfaceDistance cache(tris, 0.0025, 0.01, 4);
  std::vector<Eigen::Vector3d> mode(rest.size());  // a smooth deformation mode
  for (std::size_t i = 0; i < rest.size(); ++i)
    mode[i] = Eigen::Vector3d(std::sin(40 * rest[i].y()), std::cos(30 * rest[i].z()),
                              std::sin(50 * rest[i].x()));
  const std::vector<double> amplitudes = {0.02,  -0.01, 0.005, 0.004,  0.0041, 0.00405, 0.00404,
                                          0.004, 0.0039, 0.0039, -0.015, 0.001, 0.0011, 0.00105};
  std::vector<double> d2;
  long fallbacks_before = 0;
  for (std::size_t call = 0; call < amplitudes.size(); ++call) {
    std::vector<Eigen::Vector3d> x(rest.size());
    for (std::size_t i = 0; i < rest.size(); ++i) x[i] = rest[i] + amplitudes[call] * mode[i];
    // Holes that move (1/11 of the triangles, other ones each call; from call 6 on 2 % more at
    // random): a point's nearest triangle may be off, its nearest flagged one farther.
    std::vector<bool> use(tris.size());
    std::bernoulli_distribution off(call >= 6 ? 0.02 : 0.0);
    for (std::size_t f = 0; f < tris.size(); ++f) use[f] = f % 11 != call % 11 && !off(rng);
    cache.SquaredDistances(x, use, cloud_tree, &d2);
    const SurfaceDistance full(x, tris, use, 4);
    ASSERT_EQ(d2.size(), cloud.size());
    for (std::size_t j = 0; j < cloud.size(); ++j)
      ASSERT_EQ(d2[j], full.SquaredDistance(cloud[j])) << "call " << call << " point " << j;
    const auto& st = cache.stats();
    EXPECT_GE(st.radius, 0.0025);
    EXPECT_LE(st.radius, 0.01);
    // At least the far points (0.1 from the surface) need a full query.
    EXPECT_GE(st.fallbacks - fallbacks_before, far) << "call " << call;
    fallbacks_before = st.fallbacks;
  }
  const auto& st = cache.stats();
  EXPECT_EQ(st.calls, static_cast<long>(amplitudes.size()));
  EXPECT_EQ(st.swept + st.fallbacks, static_cast<long>(amplitudes.size() * cloud.size()));
  EXPECT_LT(st.fallbacks, st.swept / 5);  // the far points, the holes, the noise tail
  // A few point-triangle tests per point, not one per triangle.
  EXPECT_LT(st.pairs, 20 * st.swept);
}

TEST(SurfaceChamferError, VanishesForACloudOnTheSurfaceAndMatchesBruteForce) {
  // A cloud sampled on the model's own facets: both terms are 0 whatever the sampling
  // (the point-set distances of eq. (4) are not).
  const std::vector<Eigen::Vector3d> x = {{0, 0, 0}, {0.1, 0, 0}, {0, 0.1, 0}, {0.1, 0.1, 0}};
  const std::vector<fem::Triangle> tris = {{0, 1, 2}, {1, 3, 2}};
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(0.0, 0.1);
  std::vector<Eigen::Vector3d> y(500);
  for (auto& p : y) p = {u(rng), u(rng), 0};
  const PointTree cloud(y);
  const SurfaceDistance surface(x, tris, {true, true});
  const std::vector<Eigen::Vector3d> mx = {{0.05, 0.05, 0}, {0.02, 0.07, 0}};
  SurfacePoints sp;
  for (const auto& p : mx) sp.Add(p, {Eigen::Vector3d::UnitZ()});
  const ChamferResult zero = SurfaceChamferError(sp, surface, cloud, 1.0);
  EXPECT_NEAR(zero.error, 0.0, 1e-30);
  EXPECT_GT(ChamferError(mx, x, cloud, 1.0).error, 1e-6);  // point sets: the spacing
  // No normals: the first term is point to point.
  SurfacePoints bare;
  for (const auto& p : mx) bare.Add(p, {});
  EXPECT_NEAR(SurfaceChamferError(bare, surface, cloud, 1.0).term_x,
              ChamferError(mx, x, cloud, 1.0).term_x, 1e-20);
  // At a crease the facet the cloud point lies on counts: x on the edge of two facets at
  // 90 degrees, y on the vertical one.
  {
    SurfacePoints crease;
    crease.Add({0, 0, 0}, {Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX()});
    const PointTree wall({{0, 0.0004, -0.001}});
    const ChamferResult c = SurfaceChamferError(crease, surface, wall, 0.0);
    EXPECT_NEAR(c.term_x, 0.0, 1e-30);
  }
  // Lifted by h along z: every residual is h (both terms), so e = h^2 (1 + alpha).
  std::vector<Eigen::Vector3d> lifted = x;
  for (auto& p : lifted) p.z() += 0.003;
  SurfacePoints spl;
  for (const auto& p : mx) spl.Add(p + Eigen::Vector3d(0, 0, 0.003), {Eigen::Vector3d::UnitZ()});
  const ChamferResult r =
      SurfaceChamferError(spl, SurfaceDistance(lifted, tris, {true, true}), cloud, 0.5);
  EXPECT_NEAR(r.term_x, 9e-6, 1e-18);
  EXPECT_NEAR(r.term_y, 9e-6, 1e-18);
  EXPECT_NEAR(r.error, 1.5 * 9e-6, 1e-18);
  for (double d : r.cloud_residual) EXPECT_NEAR(d, 0.003, 1e-15);
  // Empty surface or no model point: the model explains nothing.
  EXPECT_TRUE(std::isinf(
      SurfaceChamferError(sp, SurfaceDistance(x, tris, {false, false}), cloud, 1.0).error));
  EXPECT_TRUE(std::isinf(SurfaceChamferError(SurfacePoints{}, surface, cloud, 1.0).error));
}

}  // namespace
}  // namespace pliant::calibration
