#include "pliant/contact/collision.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <numbers>
#include <random>

#include "pliant/core/error.h"
#include "pliant/fem/closest_point.h"
#include "pliant/fem/mesh_topology.h"
#include "pliant/fem/regular_grid.h"

namespace pliant::contact {
namespace {

Eigen::VectorXd Flatten(const std::vector<Vec3>& p) {
  Eigen::VectorXd x(3 * p.size());
  for (std::size_t i = 0; i < p.size(); ++i) x.segment<3>(3 * i) = p[i];
  return x;
}

// An icosphere: the icosahedron subdivided `levels` times, vertices on the sphere.
RigidShape Icosphere(double radius, int levels) {
  const double t = (1 + std::sqrt(5.0)) / 2;
  std::vector<Vec3> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                         {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<Triangle> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                             {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                             {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                             {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (Vec3& p : v) p.normalize();
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto middle = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      return mid[key] = static_cast<int>(v.size()) - 1;
    };
    std::vector<Triangle> g;
    for (const Triangle& tr : f) {
      const int a = middle(tr[0], tr[1]), b = middle(tr[1], tr[2]), c = middle(tr[2], tr[0]);
      g.push_back({tr[0], a, c});
      g.push_back({tr[1], b, a});
      g.push_back({tr[2], c, b});
      g.push_back({a, b, c});
    }
    f = g;
  }
  RigidShape s;
  s.kind = RigidShape::Kind::kMesh;
  for (const Vec3& p : v) s.vertices.push_back(radius * p);
  s.triangles = f;
  return s;
}

RigidShape BoxMesh(const Vec3& h) {
  RigidShape s;
  s.kind = RigidShape::Kind::kMesh;
  for (int i = 0; i < 8; ++i)
    s.vertices.emplace_back((i & 1 ? 1 : -1) * h.x(), (i & 2 ? 1 : -1) * h.y(),
                            (i & 4 ? 1 : -1) * h.z());
  s.triangles = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                 {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  return s;
}

// Generalised winding number of a closed surface at q [Jacobson et al. 2013]: 1 inside, 0
// outside, from the solid angles of the triangles [Van Oosterom & Strackee 1983]. Independent of
// the pseudo-normals the library signs its distances with.
double Winding(const std::vector<Vec3>& p, const std::vector<Triangle>& tris, const Vec3& q) {
  double sum = 0;
  for (const Triangle& t : tris) {
    const Vec3 a = p[t[0]] - q, b = p[t[1]] - q, c = p[t[2]] - q;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    const double num = a.dot(b.cross(c));
    const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    sum += 2 * std::atan2(num, den);
  }
  return sum / (4 * std::numbers::pi);
}

struct Brute {
  double distance;  // signed
  Vec3 closest;
};

Brute BruteSigned(const std::vector<Vec3>& p, const std::vector<Triangle>& tris, const Vec3& q) {
  Brute best{std::numeric_limits<double>::infinity(), Vec3::Zero()};
  for (const Triangle& t : tris) {
    const Vec3 c = fem::ClosestPointOnTriangle(q, p[t[0]], p[t[1]], p[t[2]]).point;
    const double d = (c - q).norm();
    if (d < best.distance) best = {d, c};
  }
  if (Winding(p, tris, q) > 0.5) best.distance = -best.distance;
  return best;
}

// The top of a block [0, 0.04]^2 x [0, 0.02], as the boundary of a tetrahedral grid.
struct Block {
  fem::TetMesh mesh;
  std::vector<Triangle> surface;
  std::vector<Vec3> x;
};

Block MakeBlock(int n, double wave) {
  Block b;
  b.mesh = fem::MakeRegularGridTetMesh({n, n, n / 2}, {0, 0, 0}, {0.04, 0.04, 0.02});
  b.surface = fem::ExtractBoundary(b.mesh).triangles;
  b.x = b.mesh.points;
  for (Vec3& p : b.x)  // a smooth deformation that keeps the surface closed and unfolded
    p += wave * Vec3(std::sin(60 * p.y()), std::cos(50 * p.x()), std::sin(70 * p.x() + 40 * p.y()));
  return b;
}

TEST(CollisionWorld, SphereAgainstAFlatSurfaceGivesTheAnalyticDistancesAndNormals) {
  Block b = MakeBlock(16, 0.0);
  CollisionWorld world;
  const double r = 0.01;
  const Vec3 c(0.02, 0.021, 0.02 + r - 0.001);  // 1 mm into the top face
  world.AddRigid({.kind = RigidShape::Kind::kSphere, .radius = r}, {Mat3::Identity(), c});
  world.AddDeformable(b.surface, static_cast<int>(b.x.size()), Flatten(b.x));
  std::vector<Contact> contacts;
  const double margin = 0.002;
  world.Detect({.margin = margin}, contacts);
  int expected = 0;
  for (int v : fem::BoundaryVertices(b.surface))
    if ((b.x[v] - c).norm() - r < margin) ++expected;
  ASSERT_EQ(static_cast<int>(contacts.size()), expected);
  ASSERT_GT(expected, 4);
  for (const Contact& k : contacts) {
    const Vec3& p = b.x[k.nodes[0]];
    EXPECT_NEAR(k.distance, (p - c).norm() - r, 1e-14);
    EXPECT_LT((k.normal - (p - c).normalized()).norm(), 1e-12);
    EXPECT_NEAR(k.distance, k.normal.dot(k.point_object - k.point_rigid), 1e-14);
    EXPECT_NEAR((k.point_rigid - c).norm(), r, 1e-14);
  }
}

TEST(CollisionWorld, PlaneGivesTheHeightOfEveryVertexBelowTheMargin) {
  Block b = MakeBlock(8, 0.001);
  CollisionWorld world;
  const double angle = 0.3;
  Pose X;  // the half-space z_L <= 0, tilted about x and raised to cut the block
  X.rotation = Eigen::AngleAxisd(angle, Vec3::UnitX()).toRotationMatrix();
  X.translation = Vec3(0, 0, 0.004);
  world.AddRigid({.kind = RigidShape::Kind::kPlane}, X);
  world.AddDeformable(b.surface, static_cast<int>(b.x.size()), Flatten(b.x));
  std::vector<Contact> contacts;
  world.Detect({.margin = 0.001, .max_penetration = 1.0}, contacts);
  const Vec3 n = X.rotation.col(2);
  int expected = 0;
  for (int v : fem::BoundaryVertices(b.surface))
    if (n.dot(b.x[v] - X.translation) < 0.001) ++expected;
  ASSERT_EQ(static_cast<int>(contacts.size()), expected);
  for (const Contact& k : contacts) {
    EXPECT_NEAR(k.distance, n.dot(b.x[k.nodes[0]] - X.translation), 1e-14);
    EXPECT_LT((k.normal - n).norm(), 1e-14);
  }
}

TEST(CollisionWorld, BoxMeshAndBoxPrimitiveAgreeWithTheAnalyticBoxDistance) {
  // Box against box: a posed rigid box (as a primitive, then as a 12-triangle mesh) against the
  // block's surface vertices; both give the box's exact signed distance, in and out.
  Block b = MakeBlock(10, 0.0005);
  const Vec3 h(0.006, 0.004, 0.005);
  Pose X;
  X.rotation = Eigen::AngleAxisd(0.4, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  X.translation = Vec3(0.018, 0.022, 0.023);
  auto analytic = [&](const Vec3& p_W) {
    const Vec3 p = X.rotation.transpose() * (p_W - X.translation);
    const Vec3 q = p.cwiseAbs() - h;
    return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
  };
  for (bool as_mesh : {false, true}) {
    CollisionWorld world;
    world.AddRigid(as_mesh ? BoxMesh(h)
                           : RigidShape{.kind = RigidShape::Kind::kBox, .half_extents = h},
                   X);
    world.AddDeformable(b.surface, static_cast<int>(b.x.size()), Flatten(b.x));
    std::vector<Contact> contacts;
    world.Detect({.margin = 0.003, .max_penetration = 0.003}, contacts);
    std::map<int, double> object_side;
    for (const Contact& k : contacts)
      if (k.weights[0] == 1 && k.nodes[0] == k.nodes[1]) object_side[k.nodes[0]] = k.distance;
    int expected = 0;
    for (int v : fem::BoundaryVertices(b.surface)) {
      const double d = analytic(b.x[v]);
      if (d < 0.003 && d >= -0.003) {
        ++expected;
        ASSERT_TRUE(object_side.count(v)) << "vertex " << v << " at " << d;
        EXPECT_NEAR(object_side[v], d, 1e-13) << (as_mesh ? "mesh" : "primitive");
      }
    }
    EXPECT_EQ(static_cast<int>(object_side.size()), expected);
    EXPECT_GT(expected, 3);
  }
}

TEST(CollisionWorld, TriangleAgainstTriangleMatchesTheClosestPoints) {
  // One rigid triangle above one deformable triangle (a thin closed prism would need volume:
  // the deformable side is the top face of a tetrahedron).
  const std::vector<Vec3> tet = {{0, 0, 0}, {0.01, 0, 0}, {0, 0.01, 0}, {0.002, 0.002, -0.01}};
  const std::vector<Triangle> faces = {{0, 1, 2}, {0, 3, 1}, {1, 3, 2}, {0, 2, 3}};
  RigidShape tri;
  tri.kind = RigidShape::Kind::kMesh;
  tri.vertices = {{0.002, 0.003, 0.001}, {0.02, 0.003, 0.004}, {0.002, 0.02, 0.004}};
  tri.triangles = {{0, 1, 2}};
  CollisionWorld world;
  world.AddRigid(tri, Pose{});
  world.AddDeformable(faces, 4, Flatten(tet));
  std::vector<Contact> contacts;
  world.Detect({.margin = 0.002}, contacts);
  // The rigid vertex 0 is 1 mm above the face z = 0, inside its footprint: one contact from
  // the rigid side, at that distance, normal -z (the object is pushed down).
  int rigid_side = 0;
  for (const Contact& k : contacts) {
    if (k.nodes[0] == k.nodes[1]) continue;
    ++rigid_side;
    EXPECT_NEAR(k.distance, 0.001, 1e-15);
    EXPECT_LT((k.normal - Vec3(0, 0, -1)).norm(), 1e-12);
    EXPECT_LT((k.point_object - Vec3(0.002, 0.003, 0)).norm(), 1e-15);
    const Vec3 p = k.weights[0] * tet[k.nodes[0]] + k.weights[1] * tet[k.nodes[1]] +
                   k.weights[2] * tet[k.nodes[2]];
    EXPECT_LT((p - k.point_object).norm(), 1e-15);
  }
  EXPECT_EQ(rigid_side, 1);
}

TEST(CollisionWorld, DetectionMatchesBruteForceOnRandomDeformedMeshes) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 6; ++trial) {
    Block b = MakeBlock(8 + 2 * trial, 0.0006 * (trial + 1));
    const RigidShape ball = Icosphere(0.006 + 0.001 * trial, 2);
    Pose X;
    X.rotation = Eigen::AngleAxisd(3 * u(rng), Vec3(u(rng), u(rng), u(rng)).normalized())
                     .toRotationMatrix();
    X.translation = Vec3(0.02 + 0.01 * u(rng), 0.02 + 0.01 * u(rng), 0.02 + 0.004 * u(rng));
    const double margin = 0.0015, max_pen = 0.003;
    CollisionWorld world;
    world.AddRigid(ball, X);
    world.AddDeformable(b.surface, static_cast<int>(b.x.size()), Flatten(b.x));
    std::vector<Contact> contacts;
    world.Detect({.margin = margin, .max_penetration = max_pen}, contacts);
    std::vector<Vec3> ball_W;
    for (const Vec3& p : ball.vertices) ball_W.push_back(X * p);
    std::map<int, double> object_side, rigid_side;
    for (const Contact& k : contacts) {
      if (k.nodes[0] == k.nodes[1]) {
        object_side[k.nodes[0]] = k.distance;
      } else {  // which rigid vertex: the one at point_rigid
        int which = -1;
        for (std::size_t i = 0; i < ball_W.size(); ++i)
          if ((ball_W[i] - k.point_rigid).norm() < 1e-15) which = static_cast<int>(i);
        ASSERT_GE(which, 0);
        rigid_side[which] = k.distance;
      }
    }
    int expected_object = 0, expected_rigid = 0;
    for (int v : fem::BoundaryVertices(b.surface)) {
      const Brute br = BruteSigned(ball_W, ball.triangles, b.x[v]);
      if (br.distance >= margin || br.distance < -max_pen) continue;
      ++expected_object;
      ASSERT_TRUE(object_side.count(v)) << "trial " << trial << " vertex " << v;
      EXPECT_NEAR(object_side[v], br.distance, 1e-13);
    }
    for (std::size_t i = 0; i < ball_W.size(); ++i) {
      const Brute br = BruteSigned(b.x, b.surface, ball_W[i]);
      if (br.distance >= margin || br.distance < -max_pen) continue;
      ++expected_rigid;
      ASSERT_TRUE(rigid_side.count(static_cast<int>(i))) << "trial " << trial << " rigid " << i;
      EXPECT_NEAR(rigid_side[static_cast<int>(i)], br.distance, 1e-13);
    }
    EXPECT_EQ(static_cast<int>(object_side.size()), expected_object) << "trial " << trial;
    EXPECT_EQ(static_cast<int>(rigid_side.size()), expected_rigid) << "trial " << trial;
    EXPECT_GT(expected_object + expected_rigid, 0) << "trial " << trial;
  }
}

// A rigid mesh finer than the object puts many vertices near one object triangle; the
// responses' reduction keeps the closest of them per triangle and nothing else changes.
TEST(CollisionWorld, TheReductionKeepsTheClosestRigidVertexOfEachObjectTriangle) {
  Block b = MakeBlock(6, 0.0003);  // coarse: 8 mm triangles
  // A fine plate: a 21 x 21 grid of vertices, 1 mm apart, slightly into the block's top.
  RigidShape plate;
  plate.kind = RigidShape::Kind::kMesh;
  const int n = 21;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i)
      plate.vertices.emplace_back(0.01 + 0.001 * i, 0.01 + 0.001 * j,
                                  -0.0005 + 0.0002 * std::sin(3.0 * i + j));
  for (int j = 0; j + 1 < n; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      const int a = j * n + i;
      plate.triangles.push_back({a, a + 1, a + n + 1});
      plate.triangles.push_back({a, a + n + 1, a + n});
    }
  Pose X;
  X.translation = Vec3(0, 0, 0.02);  // on the top face
  auto detect = [&](bool reduce) {
    CollisionWorld world;
    world.AddRigid(plate, X);
    world.AddDeformable(b.surface, static_cast<int>(b.x.size()), Flatten(b.x));
    std::vector<Contact> contacts;
    world.Detect({.margin = 0.001, .max_penetration = 0.003, .one_per_object_triangle = reduce},
                 contacts);
    return contacts;
  };
  const std::vector<Contact> all = detect(false), reduced = detect(true);
  std::map<int, double> closest;  // object triangle -> smallest signed distance
  std::size_t object_vertices = 0;
  for (const Contact& c : all) {
    if (c.object_triangle < 0) {
      ++object_vertices;
      continue;
    }
    auto [it, fresh] = closest.emplace(c.object_triangle, c.distance);
    if (!fresh) it->second = std::min(it->second, c.distance);
  }
  std::map<int, double> kept;
  std::size_t kept_object_vertices = 0;
  for (const Contact& c : reduced) {
    if (c.object_triangle < 0) {
      ++kept_object_vertices;
      continue;
    }
    EXPECT_TRUE(kept.emplace(c.object_triangle, c.distance).second) << "twice " << c.object_triangle;
  }
  EXPECT_EQ(kept_object_vertices, object_vertices);  // the object's own vertices are untouched
  EXPECT_EQ(kept, closest);
  EXPECT_GT(all.size() - object_vertices, 4 * kept.size());  // many vertices per triangle
}

TEST(CollisionWorld, RefittedTreeFindsWhatAFreshOneFinds) {
  Block b = MakeBlock(10, 0.0);
  const RigidShape ball = Icosphere(0.008, 2);
  const Pose X{Mat3::Identity(), Vec3(0.02, 0.02, 0.027)};
  CollisionWorld moving;
  moving.AddRigid(ball, X);
  moving.AddDeformable(b.surface, static_cast<int>(b.x.size()), Flatten(b.x));
  std::vector<Contact> before, after, fresh;
  moving.Detect({.margin = 0.001}, before);
  Block bent = MakeBlock(10, 0.002);  // the same surface, moved up into the ball
  for (Vec3& p : bent.x) p.z() += 0.3 * p.z();
  moving.UpdateDeformable(0, Flatten(bent.x));
  moving.Detect({.margin = 0.001}, after);
  CollisionWorld again;
  again.AddRigid(ball, X);
  again.AddDeformable(bent.surface, static_cast<int>(bent.x.size()), Flatten(bent.x));
  again.Detect({.margin = 0.001}, fresh);
  ASSERT_EQ(after.size(), fresh.size());
  EXPECT_NE(after.size(), before.size());
  for (std::size_t i = 0; i < after.size(); ++i) {
    EXPECT_EQ(after[i].nodes, fresh[i].nodes);
    EXPECT_EQ(after[i].distance, fresh[i].distance);
  }
}

TEST(CollisionWorld, ShapesOfTheBodysGroupAreIgnoredAndFarOnesCostNoQueries) {
  Block b = MakeBlock(8, 0.0);
  CollisionWorld world;
  const RigidShape s{.kind = RigidShape::Kind::kSphere, .radius = 0.01};
  world.AddRigid(s, {Mat3::Identity(), Vec3(0.02, 0.02, 0.029)}, /*group=*/3);
  world.AddRigid(s, {Mat3::Identity(), Vec3(0.02, 0.02, 0.5)});  // far away
  world.AddDeformable(b.surface, static_cast<int>(b.x.size()), Flatten(b.x), /*group=*/3);
  std::vector<Contact> contacts;
  const DetectionStats stats = world.Detect({.margin = 0.001}, contacts);
  EXPECT_TRUE(contacts.empty());
  EXPECT_EQ(stats.candidate_pairs, 0);
  EXPECT_EQ(stats.point_queries, 0);
}

TEST(CollisionWorld, BadShapesAreRefusedWithAReason) {
  CollisionWorld world;
  auto message = [&](const RigidShape& s) {
    try {
      world.AddRigid(s, Pose{});
    } catch (const core::InputError& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  RigidShape empty{.kind = RigidShape::Kind::kMesh};
  EXPECT_NE(message(empty).find("no triangles"), std::string::npos);
  RigidShape bad = BoxMesh(Vec3(1, 1, 1));
  bad.triangles[3][1] = 99;
  EXPECT_NE(message(bad).find("triangle 3 uses vertex 99, out of range [0, 8)"), std::string::npos);
  RigidShape nan = BoxMesh(Vec3(1, 1, 1));
  nan.vertices[5].y() = std::nan("");
  EXPECT_NE(message(nan).find("vertex 5 has a non-finite coordinate"), std::string::npos);
  EXPECT_NE(message({.kind = RigidShape::Kind::kSphere, .radius = 0}).find("radius = 0 must be"),
            std::string::npos);
}

}  // namespace
}  // namespace pliant::contact
