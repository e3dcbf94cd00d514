// Constraint rows: values, transposes (adjointness), outward normals on a box.
#include "pliant/inverse/constraint_rows.h"

#include <gtest/gtest.h>

#include "pliant/fem/mesh_topology.h"
#include "pliant/fem/regular_grid.h"

namespace pliant::inverse {
namespace {

TEST(ConstraintRows, ValueAndTransposeAreAdjoint) {
  const fem::TetMesh mesh =
      fem::MakeRegularGridTetMesh({3, 3, 3}, fem::Vec3(0, 0, 0), fem::Vec3(1, 2, 3));
  const int n = 3 * static_cast<int>(mesh.points.size());
  ConstraintRows rows;
  rows.rows.push_back(VertexRow(4, fem::Vec3(0, 0, 2)));
  rows.rows.push_back(TriangleRow({1, 2, 5}, fem::Vec3(0.2, 0.3, 0.5), fem::Vec3(1, 1, 0)));
  EXPECT_DOUBLE_EQ(rows.rows[0].direction.norm(), 1.0);
  const Eigen::VectorXd x = Eigen::VectorXd::Random(n);
  const Eigen::VectorXd lambda = Eigen::Vector2d(0.7, -1.3);
  Eigen::VectorXd f = Eigen::VectorXd::Zero(n);
  rows.AddTransposeTimes(lambda, f);
  EXPECT_NEAR(rows.Evaluate(x).dot(lambda), x.dot(f), 1e-13);  // (H x) . l = x . (H^T l)
  EXPECT_NEAR(rows.Evaluate(x)[0], x[3 * 4 + 2], 1e-15);
  const Eigen::Vector3d p = 0.2 * x.segment<3>(3) + 0.3 * x.segment<3>(6) + 0.5 * x.segment<3>(15);
  EXPECT_NEAR(rows.Evaluate(x)[1], (p.x() + p.y()) / std::sqrt(2.0), 1e-14);
  const Eigen::MatrixXd ht = rows.TransposeDense(n);
  EXPECT_LT((ht * lambda - f).norm(), 1e-15);
  // Forces: the same as H^T lambda.
  std::vector<fem::PointForce> forces;
  rows.rows[1].AppendForces(2.0, forces);
  ASSERT_EQ(forces.size(), 3u);
  EXPECT_TRUE(forces[2].force.isApprox(2.0 * 0.5 * fem::Vec3(1, 1, 0).normalized()));
}

TEST(ConstraintRows, OutwardNormalsOfABox) {
  const fem::TetMesh mesh =
      fem::MakeRegularGridTetMesh({3, 3, 3}, fem::Vec3(0, 0, 0), fem::Vec3(1, 1, 1));
  const auto boundary = fem::ExtractBoundary(mesh).triangles;
  auto node = [](int i, int j, int k) { return i + 3 * (j + 3 * k); };
  EXPECT_TRUE(OutwardVertexNormal(mesh.points, boundary, node(0, 1, 1)).isApprox(fem::Vec3(-1, 0, 0)));
  EXPECT_TRUE(OutwardVertexNormal(mesh.points, boundary, node(1, 2, 1)).isApprox(fem::Vec3(0, 1, 0)));
  EXPECT_TRUE(OutwardVertexNormal(mesh.points, boundary, node(1, 1, 2)).isApprox(fem::Vec3(0, 0, 1)));
  // A corner: the three faces with equal angles (pi/2 each, or split in two triangles).
  EXPECT_TRUE(OutwardVertexNormal(mesh.points, boundary, node(2, 2, 2))
                  .isApprox(fem::Vec3(1, 1, 1).normalized(), 1e-12));
  EXPECT_EQ(OutwardVertexNormal(mesh.points, boundary, node(1, 1, 1)).norm(), 0.0);  // inside
  // A boundary triangle, given in either order, gets the outward normal.
  const fem::Triangle t = boundary.front();
  const fem::Vec3 n = OutwardTriangleNormal(mesh.points, boundary, {t[2], t[1], t[0]});
  const fem::Vec3 centroid = (mesh.points[t[0]] + mesh.points[t[1]] + mesh.points[t[2]]) / 3;
  EXPECT_GT(n.dot(centroid - fem::Vec3(0.5, 0.5, 0.5)), 0);
  EXPECT_NEAR(n.norm(), 1.0, 1e-15);
  EXPECT_EQ(OutwardTriangleNormal(mesh.points, boundary, {node(1, 1, 1), 0, 1}).norm(), 0.0);
}

}  // namespace
}  // namespace pliant::inverse
