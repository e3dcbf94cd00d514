// Random, seeded samples of a tetrahedral mesh's boundary surface (ICP targets, noise estimates).
#include <cmath>
#include <random>

#include "pliant/calibration/clouds.h"
#include "pliant/fem/mesh_topology.h"

namespace pliant::calibration {

Cloud SampleSurface(const fem::TetMesh& mesh, double spacing, const std::optional<Vec3>& viewpoint,
                    unsigned seed) {
  const fem::BoundarySurface boundary = fem::ExtractBoundary(mesh);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Cloud out;
  const double density = 1.0 / (spacing * spacing);
  for (const fem::Triangle& t : boundary.triangles) {
    const Vec3& a = mesh.points[t[0]];
    const Vec3& b = mesh.points[t[1]];
    const Vec3& c = mesh.points[t[2]];
    const Vec3 n = (b - a).cross(c - a);  // outward, |n| = 2 area
    if (viewpoint && n.dot(*viewpoint - (a + b + c) / 3) <= 0) continue;
    // Expected count area * density, realised as floor + Bernoulli(fraction): unbiased density.
    const double expected = 0.5 * n.norm() * density;
    int count = static_cast<int>(expected);
    if (u(rng) < expected - count) ++count;
    for (int k = 0; k < count; ++k) {
      double r1 = u(rng), r2 = u(rng);
      if (r1 + r2 > 1) {
        r1 = 1 - r1;
        r2 = 1 - r2;
      }
      out.push_back(a + r1 * (b - a) + r2 * (c - a));
    }
  }
  return out;
}

}  // namespace pliant::calibration
