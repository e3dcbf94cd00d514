#include "pliant/render/scene.h"

#include <cmath>

namespace pliant::render {

Vertices ComputeVertexNormals(const Vertices& vertices, const Triangles& triangles) {
  Vertices normals = Vertices::Zero(vertices.rows(), 3);
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    const Eigen::Vector3d a = vertices.row(triangles(f, 0));
    const Eigen::Vector3d b = vertices.row(triangles(f, 1));
    const Eigen::Vector3d c = vertices.row(triangles(f, 2));
    const Eigen::RowVector3d n = (b - a).cross(c - a).transpose();  // |n| = 2 * area
    for (int k = 0; k < 3; ++k) normals.row(triangles(f, k)) += n;
  }
  for (Eigen::Index v = 0; v < normals.rows(); ++v) {
    const double length = normals.row(v).norm();
    if (length > 0.0 && std::isfinite(length)) {
      normals.row(v) /= length;
    } else {
      normals.row(v) = Eigen::RowVector3d(0, 0, 1);
    }
  }
  return normals;
}

void ValidateTriangles(const Vertices& vertices, const Triangles& triangles, const char* what,
                       const core::SourceLocation& where) {
  PLIANT_CHECK_INPUT(vertices.allFinite(), where, what, ": vertex positions must be finite");
  const Eigen::Index n = vertices.rows();
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      PLIANT_CHECK_INPUT(triangles(f, k) >= 0 && triangles(f, k) < n, where, what, ": triangle ", f,
                         " has vertex index ", triangles(f, k), ", expected 0 <= index < ", n,
                         " (the vertex count)");
    }
  }
}

std::pair<double, double> ScalarColoring::ResolvedRange() const {
  if (!range.automatic) return {range.min, range.max};
  if (values.size() == 0) return {0.0, 1.0};
  const double lo = values.minCoeff(), hi = values.maxCoeff();
  if (!(hi > lo)) return {lo - 0.5, lo + 0.5};
  return {lo, hi};
}

TriangleSurface::TriangleSurface(Vertices vertices, Triangles triangles, Color color,
                                 const core::SourceLocation& where)
    : color(color), vertices_(std::move(vertices)), triangles_(std::move(triangles)) {
  ValidateTriangles(vertices_, triangles_, "TriangleSurface", where);
  normals_ = ComputeVertexNormals(vertices_, triangles_);
}

void TriangleSurface::SetVertices(const Vertices& vertices) {
  PLIANT_CHECK_INPUT(vertices.rows() == vertices_.rows(), core::SourceLocation{},
                     "TriangleSurface::SetVertices: expected ", vertices_.rows(),
                     " vertices (the surface's topology is fixed), got ", vertices.rows());
  PLIANT_CHECK_INPUT(vertices.allFinite(), core::SourceLocation{},
                     "TriangleSurface::SetVertices: vertex positions must be finite");
  vertices_ = vertices;
  normals_ = ComputeVertexNormals(vertices_, triangles_);
}

void TriangleSurface::SetScalarField(Eigen::VectorXd values, ColorMap map, ScalarRange range,
                                     bool show_legend, std::string title) {
  PLIANT_CHECK_INPUT(values.size() == vertices_.rows(), core::SourceLocation{},
                     "TriangleSurface::SetScalarField: expected one value per vertex (",
                     vertices_.rows(), "), got ", values.size());
  PLIANT_CHECK_INPUT(!values.hasNaN(), core::SourceLocation{},
                     "TriangleSurface::SetScalarField: values contain NaN");
  PLIANT_CHECK_INPUT(range.automatic || (std::isfinite(range.min) && std::isfinite(range.max) &&
                                         range.min < range.max),
                     core::SourceLocation{}, "TriangleSurface::SetScalarField: fixed range [",
                     range.min, ", ", range.max, "] must have min < max");
  coloring_ = ScalarColoring{std::move(values), map, range, show_legend, std::move(title)};
}

Arrow Arrow::ForForce(const Eigen::Vector3d& point_W, const Eigen::Vector3d& force_W,
                      double metres_per_newton, double shaft_radius, Color color) {
  PLIANT_CHECK_INPUT(
      std::isfinite(metres_per_newton) && metres_per_newton > 0.0, core::SourceLocation{},
      "Arrow::ForForce: metres_per_newton = ", metres_per_newton, " must be positive");
  Arrow arrow;
  arrow.vector_W = force_W * metres_per_newton;
  arrow.tail_W = point_W - arrow.vector_W;
  arrow.shaft_radius = shaft_radius;
  arrow.color = color;
  return arrow;
}

}  // namespace pliant::render
