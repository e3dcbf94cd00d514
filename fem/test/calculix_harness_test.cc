// The CalculiX harness on its own: the deck it writes, the output parsers, and CalculiX against
// closed-form solutions (uniaxial bar, Timoshenko cantilever, Euler elastica), so that when a
// Pliant result disagrees with CalculiX it is Pliant that is suspect, not the harness.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>

#include "calculix.h"
#include "mesh_test_util.h"
#include "pliant/fem/mesh_topology.h"

namespace pliant::fem::calculix {
namespace {

using testing::MakeBoxTetMesh;

#define REQUIRE_CCX()                                                       \
  do {                                                                      \
    if (!CalculixAvailable()) GTEST_SKIP() << "ccx (calculix-ccx) missing"; \
  } while (0)

std::filesystem::path WorkDir(const std::string& name) {
  return testing::ScratchDir("ccx_" + name);
}

TEST(CalculixDeck, LinearTetrahedra) {
  Problem p;
  p.mesh.points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  p.mesh.tetrahedra = {{0, 1, 2, 3}};
  p.young_modulus = 2e5;
  p.poisson_ratio = 0.25;
  p.fixed_points = {0};
  p.fixed_dofs = {{1, 2}};
  p.point_forces = {{3, Vec3(0, 0, -1.5)}};
  const std::string deck = WriteDeck(p);
  EXPECT_NE(deck.find("*NODE, NSET=NALL\n1, 0, 0, 0\n2, 1, 0, 0\n"), std::string::npos) << deck;
  EXPECT_NE(deck.find("*ELEMENT, TYPE=C3D4, ELSET=EALL\n1, 1, 2, 3, 4\n"), std::string::npos);
  EXPECT_NE(deck.find("*ELASTIC\n200000, 0.25\n"), std::string::npos);
  EXPECT_NE(deck.find("*BOUNDARY\n1, 1, 3\n2, 3, 3\n*"), std::string::npos);
  EXPECT_NE(deck.find("*STEP\n*STATIC\n*CLOAD\n4, 3, -1.5\n"), std::string::npos);
  p.nlgeom = true;
  EXPECT_NE(WriteDeck(p).find("*STEP, NLGEOM, INC=1000\n*STATIC\n0.050000000000000003, 1.0, "
                              "1e-6, 0.10000000000000001\n"),
            std::string::npos);
}

TEST(CalculixDeck, QuadraticTetrahedraAndTractions) {
  Problem p;
  p.mesh.points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  p.mesh.tetrahedra = {{0, 1, 2, 3}};
  p.element = Element::kC3D10;
  p.young_modulus = 1;
  p.poisson_ratio = 0;
  // Face (0, 2, 1) on z = 0, area 1/2, traction (0, 0, -6): 1 N on each mid-edge node.
  p.tractions = {{{0, 2, 1}, Vec3(0, 0, -6)}};
  p.fixed_points = {0, 1};
  p.fixed_dofs = {{2, 2}};
  const std::vector<std::array<int, 2>> edges = MidEdges(p.mesh);
  ASSERT_EQ(edges.size(), 6u);  // (0,1) (0,2) (0,3) (1,2) (1,3) (2,3) -> nodes 5..10
  const std::string deck = WriteDeck(p);
  EXPECT_NE(deck.find("5, 0.5, 0, 0\n"), std::string::npos) << deck;
  // Corners, then mid-edges of 1-2, 2-3, 3-1, 1-4, 2-4, 3-4 (CalculiX numbering, 1-based).
  EXPECT_NE(deck.find("*ELEMENT, TYPE=C3D10, ELSET=EALL\n1, 1, 2, 3, 4, 5, 8, 6, 7, 9, 10\n"),
            std::string::npos);
  EXPECT_NE(deck.find("*CLOAD\n5, 3, -1\n6, 3, -1\n8, 3, -1\n"), std::string::npos);
  // Mid-edge nodes inherit what both ends of their edge fix: 5 (edge 0-1) everything, 6 (0-2)
  // and 8 (1-2) only z, 7, 9, 10 (edges to the free point 3) nothing.
  EXPECT_NE(deck.find("*BOUNDARY\n1, 1, 3\n2, 1, 3\n3, 3, 3\n5, 1, 3\n6, 3, 3\n8, 3, 3\n*"),
            std::string::npos);
}

TEST(CalculixParse, DatAndFrd) {
  const std::string dat =
      "\n                        S T E P       1\n\n"
      " displacements (vx,vy,vz) for set NALL and time  0.5000000E+00\n\n"
      "         1  1.000000E-03  0.000000E+00 -2.000000E-03\n"
      "         2  3.000000E-03  4.000000E-03  5.000000E-03\n\n"
      " displacements (vx,vy,vz) for set NALL and time  0.1000000E+01\n\n"
      "         1  2.000000E-03  0.000000E+00 -4.000000E-03\n"
      "         2  6.000000E-03  8.000000E-03  1.000000E-02\n";
  double time = 0;
  int increments = 0;
  const std::vector<Vec3> u = ParseDat(dat, 2, &time, &increments);
  EXPECT_EQ(time, 1.0);
  EXPECT_EQ(increments, 2);
  EXPECT_EQ(u[0], Vec3(2e-3, 0, -4e-3));
  EXPECT_EQ(u[1], Vec3(6e-3, 8e-3, 1e-2));
  EXPECT_THROW(ParseDat(dat, 3), std::runtime_error);
  const std::string frd =
      "    1PSTEP                         1           1           1\n"
      "  100CL  101 1.000000000           2                     0    1           1\n"
      " -4  DISP        4    1\n"
      " -5  D1          1    2    1    0\n"
      " -1         1 1.00000E-03 0.00000E+00-2.00000E-03\n"
      " -1         2-3.00000E-01-4.00000E-02 5.00000E-03\n"
      " -3\n";
  const std::vector<Vec3> f = ParseFrd(frd, 2);
  EXPECT_EQ(f[0], Vec3(1e-3, 0, -2e-3));
  EXPECT_EQ(f[1], Vec3(-0.3, -0.04, 5e-3));
}

// A bar [0, L] x [0, b] x [0, b] under a uniform end traction s, on rollers at x = 0: the exact
// solution u = s/E (x, -nu y, -nu z) is linear, so both elements reproduce it to output
// precision (7 digits in the .dat file, 6 in the .frd).
TEST(CalculixHarness, UniaxialBarMatchesTheAnalyticSolution) {
  REQUIRE_CCX();
  const double L = 0.5, b = 0.1, E = 2e7, nu = 0.3, s = 1e4;
  for (Element element : {Element::kC3D4, Element::kC3D10}) {
    SCOPED_TRACE(element == Element::kC3D4 ? "C3D4" : "C3D10");
    Problem p;
    p.mesh = MakeBoxTetMesh(5, 2, 2, Vec3(L, b, b));
    p.element = element;
    p.young_modulus = E;
    p.poisson_ratio = nu;
    for (int v : PointsOnPlane(p.mesh, 0, 0.0)) p.fixed_dofs.push_back({v, 0});
    p.fixed_dofs.push_back({0, 1});  // origin: no y, z translation
    p.fixed_dofs.push_back({0, 2});
    p.fixed_dofs.push_back({2 * 6, 2});  // point (0, b, 0): no rotation about x
    ASSERT_EQ(p.mesh.points[12], Vec3(0, b, 0));
    for (const Triangle& t : BoundaryTrianglesOnPlane(p.mesh, 0, L)) {
      p.tractions.push_back({t, Vec3(s, 0, 0)});
    }
    const Result r = RunCalculix(p, WorkDir(element == Element::kC3D4 ? "bar4" : "bar10"));
    const double scale = s / E * L;  // largest displacement
    for (size_t v = 0; v < p.mesh.points.size(); ++v) {
      const Vec3& x = p.mesh.points[v];
      const Vec3 exact = s / E * Vec3(x.x(), -nu * x.y(), -nu * x.z());
      EXPECT_NEAR((r.displacements[v] - exact).norm(), 0.0, 1e-6 * scale) << "point " << v;
      EXPECT_NEAR((r.frd_displacements[v] - exact).norm(), 0.0, 1e-5 * scale) << "point " << v;
    }
  }
}

// Cantilever L x b x h clamped at x = 0 (all nodes of the face fixed), shear force P in -z
// spread uniformly over the end face. Timoshenko: d = P L^3 / (3 E I) + P L / (k G A), with
// k = 10 (1 + nu) / (12 + 11 nu) for a rectangle [Cowper 1966].
struct Cantilever {
  double L = 1.0, b = 0.1, h = 0.1, E = 1e7, nu = 0.3, P = 1.0;
  double I() const { return b * h * h * h / 12.0; }
  double EulerBernoulli() const { return P * L * L * L / (3.0 * E * I()); }
  double Timoshenko() const {
    const double k = 10.0 * (1.0 + nu) / (12.0 + 11.0 * nu);
    const double G = E / (2.0 * (1.0 + nu));
    return EulerBernoulli() + P * L / (k * G * b * h);
  }
  Problem Make(int nx, int ny, int nz, Element element) const {
    Problem p;
    p.mesh = MakeBoxTetMesh(nx, ny, nz, Vec3(L, b, h));
    p.element = element;
    p.young_modulus = E;
    p.poisson_ratio = nu;
    p.fixed_points = PointsOnPlane(p.mesh, 0, 0.0);
    for (const Triangle& t : BoundaryTrianglesOnPlane(p.mesh, 0, L)) {
      p.tractions.push_back({t, Vec3(0, 0, -P / (b * h))});
    }
    return p;
  }
  // Mean vertical displacement of the end face's corner nodes (m, positive down).
  double TipDeflection(const Problem& p, const Result& r) const {
    double sum = 0;
    const std::vector<int> tip = PointsOnPlane(p.mesh, 0, L);
    for (int v : tip) sum += -r.displacements[v].z();
    return sum / tip.size();
  }
};

TEST(CalculixHarness, CantileverMatchesTimoshenko) {
  REQUIRE_CCX();
  const Cantilever c;
  // The shear term is 0.8 % of the bending term at L/h = 10.
  EXPECT_NEAR(c.Timoshenko() / c.EulerBernoulli(), 1.0077, 1e-3);
  const Problem p = c.Make(20, 2, 2, Element::kC3D10);
  const Result r = RunCalculix(p, WorkDir("cantilever10"));
  const double d = c.TipDeflection(p, r);
  // C3D10 on 480 tetrahedra: within 1.5 % of Timoshenko. What remains is the clamp (fixing the
  // root face also stops its Poisson contraction, stiffening by O((h/L)^2)) and discretisation.
  std::printf("C3D10 cantilever: d = %.6e m, Timoshenko %.6e m, ratio %.4f\n", d, c.Timoshenko(),
              d / c.Timoshenko());
  EXPECT_NEAR(d / c.Timoshenko(), 1.0, 0.015) << "d = " << d << " m";
  for (size_t v = 0; v < r.displacements.size(); ++v) {
    EXPECT_NEAR((r.frd_displacements[v] - r.displacements[v]).norm(), 0.0, 1e-5 * d);
  }
}

// C3D4 locks in bending; under refinement it converges to the same beam answer.
TEST(CalculixHarness, CantileverC3D4Converges) {
  REQUIRE_CCX();
  const Cantilever c;
  std::vector<double> errors;
  for (int n : {1, 2, 4}) {
    const Problem p = c.Make(10 * n, n, n, Element::kC3D4);
    const Result r = RunCalculix(p, WorkDir("cantilever4_" + std::to_string(n)));
    errors.push_back(1.0 - c.TipDeflection(p, r) / c.Timoshenko());
  }
  EXPECT_GT(errors[0], errors[1]);
  EXPECT_GT(errors[1], errors[2]);
  EXPECT_GT(errors[2], 0.0) << "linear tetrahedra are too stiff, never too soft";
  // Deflection errors measured: 78 %, 50 %, 21 % (h = 0.1, 0.05, 0.025 m), entering the
  // asymptotic range where halving h divides the error by ~ 4 (locking delays it).
  std::printf("C3D4 cantilever deflection errors: %.3f %.3f %.3f\n", errors[0], errors[1],
              errors[2]);
  EXPECT_GT(errors[1] / errors[2], 2.0) << errors[0] << " " << errors[1] << " " << errors[2];
  EXPECT_LT(errors[2], 0.25);
}

// The Euler elastica of a cantilever under a fixed-direction end load P: EI theta'' = -P cos
// theta, theta(0) = 0, theta'(L) = 0, solved here by shooting with RK4. Returns the tip
// displacement (dx, dz) with dz positive in the load direction, for alpha = P L^2 / (E I).
std::pair<double, double> Elastica(double alpha, double L) {
  const int n = 4000;
  const double ds = L / n, k = alpha / (L * L);  // P / EI
  const auto shoot = [&](double kappa0, double* x, double* z) {
    double th = 0.0, kap = kappa0, X = 0.0, Z = 0.0;
    for (int i = 0; i < n; ++i) {
      // y = (theta, kappa, x, z); theta' = kappa, kappa' = -k cos theta, x' = cos, z' = sin.
      const auto f = [&](double t, double c) {
        return std::array<double, 4>{c, -k * std::cos(t), std::cos(t), std::sin(t)};
      };
      const auto k1 = f(th, kap);
      const auto k2 = f(th + 0.5 * ds * k1[0], kap + 0.5 * ds * k1[1]);
      const auto k3 = f(th + 0.5 * ds * k2[0], kap + 0.5 * ds * k2[1]);
      const auto k4 = f(th + ds * k3[0], kap + ds * k3[1]);
      th += ds / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]);
      kap += ds / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]);
      X += ds / 6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2]);
      Z += ds / 6 * (k1[3] + 2 * k2[3] + 2 * k3[3] + k4[3]);
    }
    *x = X;
    *z = Z;
    return kap;  // must vanish at the free end
  };
  double lo = 0.0, hi = k * L, x = 0, z = 0;  // kappa(0) = P x_tip / EI lies in (0, P L / EI]
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    (shoot(mid, &x, &z) > 0 ? hi : lo) = mid;
  }
  shoot(0.5 * (lo + hi), &x, &z);
  return {L - x, z};
}

TEST(CalculixHarness, ElasticaReferenceMatchesBisshoppDrucker) {
  // Bisshopp & Drucker (1945), PL^2/EI = 1: vertical 0.3017 L, horizontal 0.0566 L.
  const auto [dx, dz] = Elastica(1.0, 1.0);
  EXPECT_NEAR(dz, 0.3017, 5e-4);
  EXPECT_NEAR(dx, 0.0566, 5e-4);
  // Small loads: the linear beam, P L^3 / (3 EI) = alpha L / 3.
  EXPECT_NEAR(Elastica(1e-3, 1.0).second, 1e-3 / 3, 1e-8);
}

// Geometric nonlinearity: a slender cantilever (L/h = 20, shear 0.2 %) at PL^2/EI = 2, tip
// rotation about 40 degrees, against the elastica. C3D10 with NLGEOM, total Lagrangian.
TEST(CalculixHarness, NlgeomCantileverMatchesTheElastica) {
  REQUIRE_CCX();
  Cantilever c;
  c.b = c.h = 0.05;
  const double alpha = 2.0;
  c.P = alpha * c.E * c.I() / (c.L * c.L);
  Problem p = c.Make(40, 2, 2, Element::kC3D10);
  p.nlgeom = true;
  const Result r = RunCalculix(p, WorkDir("nlgeom10"));
  EXPECT_GT(r.increments, 3);
  double dx = 0, dz = 0;
  const std::vector<int> tip = PointsOnPlane(p.mesh, 0, c.L);
  for (int v : tip) {
    dx += -r.displacements[v].x() / tip.size();
    dz += -r.displacements[v].z() / tip.size();
  }
  const auto [ex, ez] = Elastica(alpha, c.L);
  std::printf(
      "NLGEOM C3D10: dz = %.5f m (elastica %.5f), dx = %.5f m (elastica %.5f), %d "
      "increments\n",
      dz, ez, dx, ex, r.increments);
  EXPECT_NEAR(dz / ez, 1.0, 0.02) << "dz = " << dz << ", elastica " << ez;
  EXPECT_NEAR(dx / ex, 1.0, 0.04) << "dx = " << dx << ", elastica " << ex;
  // Far from the linear answer: the test does exercise the nonlinearity.
  EXPECT_LT(dz, 0.85 * c.EulerBernoulli());
}

// A block b x b x h standing on a Table z = 0 (C3D10, NLGEOM), held in plane by a 3-2-1 set at
// base corners, with a vertical top traction `top` (N/m^2, positive down) and a horizontal
// force `push` (N along +x) spread over the top face.
struct TableBlock {
  double b = 0.05, h = 0.1, E = 1e4, nu = 0.3, stiffness = 1e5;
  Problem Make(double top, double push, double table_offset = 0.0) const {
    Problem p;
    p.mesh = MakeBoxTetMesh(3, 3, 4, Vec3(b, b, h));
    p.element = Element::kC3D10;
    p.young_modulus = E;
    p.poisson_ratio = nu;
    p.nlgeom = true;
    p.table.offset = table_offset;
    p.table.stiffness = stiffness;
    p.table.points = PointsOnPlane(p.mesh, 2, 0.0);
    p.fixed_dofs = {{3, 0}, {3, 1}, {0, 1}};  // (b, 0, 0): x, y; (0, 0, 0): y
    EXPECT_LT((p.mesh.points[3] - Vec3(b, 0, 0)).norm(), 1e-12);
    for (const Triangle& t : BoundaryTrianglesOnPlane(p.mesh, 2, h))
      p.tractions.push_back({t, Vec3(push / (b * b), 0, -top)});
    p.print_reactions = true;
    return p;
  }
};

TEST(CalculixDeck, TableGaps) {
  TableBlock block;
  Problem p = block.Make(1.0, 0.0, 0.001);
  const std::string deck = WriteDeck(p);
  // 16 base corners and 33 base mid-edge nodes, each with a ground node and a gap whose
  // clearance is its rest height above the table (here 1 mm below it: -0.001).
  EXPECT_NE(deck.find("*NODE, NSET=NGROUND\n"), std::string::npos);
  EXPECT_NE(deck.find("*ELEMENT, TYPE=GAPUNI, ELSET=EGAP1\n"), std::string::npos);
  EXPECT_NE(deck.find("*GAP, ELSET=EGAP1\n-0.001, 0, 0, 1, , 100000, 1e-07\n"),
            std::string::npos)
      << deck;
  EXPECT_EQ(deck.find("EGAP2"), std::string::npos);
  size_t gaps = 0;
  const size_t from = deck.find("TYPE=GAPUNI"), to = deck.find("*GAP,");
  for (size_t at = deck.find('\n', from); at < to; at = deck.find('\n', at + 1)) ++gaps;
  EXPECT_EQ(gaps - 1, 16u + 33u);
  p.nlgeom = false;
  EXPECT_THROW(WriteDeck(p), std::invalid_argument);
}

// Under a uniform top pressure the whole base stays on the table: the block is the frictionless
// uniaxial column (u_z = -s z / E, u_x = nu s (x - b) / E about the held corner), sunk by
// the gaps' spring as a whole.
TEST(CalculixHarness, TableCarriesAUniformPressureLikeAFrictionlessBase) {
  REQUIRE_CCX();
  TableBlock block;
  const double s = 10;  // Pa: strain 1e-3, NLGEOM effects ~1e-6
  const Problem p = block.Make(s, 0.0);
  const Result r = RunCalculix(p, WorkDir("table_column"));
  ASSERT_EQ(r.steps.size(), 1u);
  EXPECT_NEAR((r.steps[0].reaction - Vec3(0, 0, s * block.b * block.b)).norm(), 0.0,
              1e-6 * s * block.b * block.b);
  const double sink = -r.displacements[0].z();
  EXPECT_GT(sink, 0.0);
  EXPECT_LT(sink, 1e-3 * s * block.h / block.E);
  for (size_t v = 0; v < p.mesh.points.size(); ++v) {
    const Vec3& x = p.mesh.points[v];
    const Vec3 exact = s / block.E * Vec3(block.nu * (x.x() - block.b), block.nu * x.y(), -x.z()) -
                       Vec3(0, 0, sink);
    EXPECT_NEAR((r.displacements[v] - exact).norm(), 0.0, 3e-3 * s * block.h / block.E)
        << "point " << v;
  }
}

// The clearance is the rest distance to the plane: a table 1 mm above the base (overlap)
// lifts the unloaded-from-below block by 1 mm.
TEST(CalculixHarness, TableClearanceIsTheRestDistance) {
  REQUIRE_CCX();
  TableBlock block;
  const double s = 10, d = 0.001;
  const Problem p = block.Make(s, 0.0, d);
  const Result r = RunCalculix(p, WorkDir("table_overlap"));
  for (int v : PointsOnPlane(p.mesh, 2, block.h))
    EXPECT_NEAR(r.displacements[v].z(), d - s * block.h / block.E, 1e-2 * s * block.h / block.E)
        << "point " << v;
}

}  // namespace
}  // namespace pliant::fem::calculix
