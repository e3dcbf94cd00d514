// Helpers shared by the mesh tests (header only: each test file is its own executable).
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <string>

#include "pliant/core/error.h"
#include "pliant/fem/tet_mesh.h"

namespace pliant::fem::testing {

inline std::filesystem::path DataDir() {
  return std::filesystem::path(PLIANT_SOURCE_DIR) / "fem" / "test" / "data";
}

inline std::filesystem::path RecordingsDir() {
  return std::filesystem::path(PLIANT_DATA_DIR) / "example-recordings";
}

inline std::string ReadText(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

/// A fresh scratch directory under the build tree's test working directory.
inline std::filesystem::path ScratchDir(const std::string& name) {
  const std::filesystem::path dir = std::filesystem::current_path() / "scratch" / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

/// The full `what()` of the InputError that `f` throws, or a marker when it throws none.
inline std::string InputErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "<no InputError thrown>";
}

/// Replaces the first occurrence of `from` (which must be present) by `to`.
inline std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "test bug: '" << from << "' not in the text";
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

inline void ExpectSameMesh(const TetMesh& a, const TetMesh& b, double tol = 0.0) {
  ASSERT_EQ(a.points.size(), b.points.size());
  for (size_t i = 0; i < a.points.size(); ++i) {
    EXPECT_LE((a.points[i] - b.points[i]).norm(), tol) << "point " << i;
  }
  EXPECT_EQ(a.tetrahedra, b.tetrahedra);
  EXPECT_EQ(a.triangles, b.triangles);
  EXPECT_EQ(a.node_tags, b.node_tags);
}

/// An axis-aligned box [0, size] split into nx * ny * nz cubes, each cut into the 6 Kuhn
/// tetrahedra around its (0,0,0)-(1,1,1) diagonal (conforming because every cube uses the same
/// diagonal direction), all positively oriented. Point (i, j, k) has index i + (nx+1) (j + (ny+1)
/// k).
inline TetMesh MakeBoxTetMesh(int nx, int ny, int nz, const Vec3& size) {
  TetMesh m;
  const auto id = [&](int i, int j, int k) { return i + (nx + 1) * (j + (ny + 1) * k); };
  for (int k = 0; k <= nz; ++k) {
    for (int j = 0; j <= ny; ++j) {
      for (int i = 0; i <= nx; ++i) {
        m.points.emplace_back(size.x() * i / nx, size.y() * j / ny, size.z() * k / nz);
      }
    }
  }
  constexpr int kPerm[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (int k = 0; k < nz; ++k) {
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        for (const auto& perm : kPerm) {
          int c[3] = {0, 0, 0};
          Tetra t;
          t[0] = id(i, j, k);
          for (int s = 0; s < 3; ++s) {
            c[perm[s]] = 1;
            t[s + 1] = id(i + c[0], j + c[1], k + c[2]);
          }
          const Vec3 &a = m.points[t[0]], &b = m.points[t[1]], &d = m.points[t[2]],
                     &e = m.points[t[3]];
          if ((b - a).dot((d - a).cross(e - a)) < 0) std::swap(t[1], t[2]);
          m.tetrahedra.push_back(t);
        }
      }
    }
  }
  return m;
}

}  // namespace pliant::fem::testing
