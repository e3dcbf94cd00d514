// Linear solvers, masses and the time/static solvers' contracts.
#include <gtest/gtest.h>

#include <algorithm>

#include <Eigen/Dense>
#include <memory>

#include "pliant/core/error.h"
#include "pliant/fem/implicit_euler.h"
#include "pliant/fem/linear_solvers.h"
#include "pliant/fem/mass.h"
#include "pliant/fem/regular_grid.h"
#include "pliant/fem/sofa_scenes.h"
#include "pliant/fem/soft_body.h"
#include "pliant/fem/static_newton.h"
#include "pliant/fem/thread_pool.h"

namespace pliant::fem {
namespace {

TetFemParameters Material(FemMethod method) {
  TetFemParameters p;
  p.young_modulus = 1e4;
  p.poisson_ratio = 0.3;
  p.method = method;
  return p;
}

// A clamped beam's system matrix M + h^2 K at a deformed state: SPD, sparse.
struct System {
  TetMesh mesh;
  SoftBody body{mesh, Material(FemMethod::kLarge), LumpedMassFromDensity(mesh, 100)};
  BlockSparseMatrix a = body.MakeMatrix();
  Eigen::VectorXd b;
  explicit System(const Eigen::Vector3i& nodes = {6, 3, 3}, const Vec3& size = Vec3(2.5, 1, 1))
      : mesh(MakeRegularGridTetMesh(nodes, {0, 0, 0}, size)) {
    body.SetFixedNodes(SelectNodesInBox(mesh.points, Vec3(-1, -1, -1), Vec3(0.01, 2, 2)));
    std::srand(1);
    Eigen::VectorXd x =
        body.fem().rest_positions() + 0.05 * Eigen::VectorXd::Random(body.num_dofs());
    Eigen::VectorXd f(body.num_dofs());
    body.ComputeForce(x, f);
    body.AssembleStiffness(1e-2, TangentKind::kCorotational, a);
    body.FinishSystem(1.0, a);
    b = Eigen::VectorXd::Random(body.num_dofs());
    body.ProjectFixed(b);
  }
};

TEST(LinearSolvers, CgAndCholmodMatchDenseSolve) {
  System s;
  const Eigen::MatrixXd dense = s.a.ToDense();
  const Eigen::VectorXd exact = dense.llt().solve(s.b);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(s.b.size());
  ConjugateGradient cg;
  const CgResult r = cg.Solve(s.a, /*jacobi=*/true, s.b, x, CgOptions{500, 1e-12, 1e-300});
  EXPECT_TRUE(r.converged);
  EXPECT_LT((x - exact).norm(), 1e-9 * exact.norm());
  // Plain CG needs more iterations than Jacobi-preconditioned CG on this mass-scaled system.
  Eigen::VectorXd x2 = Eigen::VectorXd::Zero(s.b.size());
  const CgResult r2 = cg.Solve(s.a, false, s.b, x2, CgOptions{500, 1e-12, 1e-300});
  EXPECT_TRUE(r2.converged);
  CholmodSolver cholmod;
  cholmod.Analyze(s.a);
  ASSERT_TRUE(cholmod.Factorize(s.a));
  Eigen::VectorXd x3;
  cholmod.Solve(s.b, x3);
  EXPECT_LT((x3 - exact).norm(), 1e-12 * exact.norm());
  // The symbolic analysis is reused: new values, same pattern, no new analysis.
  for (double& v : s.a.values()) v *= 2;
  ASSERT_TRUE(cholmod.Factorize(s.a));
  cholmod.Solve(s.b, x3);
  EXPECT_LT((2 * x3 - exact).norm(), 1e-12 * exact.norm());
  EXPECT_EQ(cholmod.num_analyses(), 1);
  EXPECT_EQ(cholmod.num_factorizations(), 2);
}

// The threaded CG forms each dot product in the serial chunked order (kDotChunkRows), so any
// thread count gives the serial solution, iteration count and residual bit for bit: with and
// without Jacobi, from zero and from a guess, and when CG stops on the tolerance, on
// max_iterations or on the breakdown threshold. Row counts are not multiples of the chunk: 340
// rows (6 chunks, the last of 20 rows) and 96 (2 chunks: with 3 threads one thread has none).
TEST(LinearSolvers, ThreadedCgGivesTheSerialSolutionExactly) {
  for (const Eigen::Vector3i& nodes : {Eigen::Vector3i(17, 4, 5), Eigen::Vector3i(6, 4, 4)}) {
    System s(nodes, Vec3(0.5 * nodes.x(), 1.5, 2));
    const int n_rows = s.a.num_block_rows();
    ASSERT_NE(n_rows % kDotChunkRows, 0);
    for (bool jacobi : {false, true}) {
      const CgOptions converge{500, 1e-12, 1e-300}, stop_early{7, 1e-12, 1e-300},
          breakdown{500, 1e-12, 1e300};
      for (const CgOptions& options : {converge, stop_early, breakdown}) {
        for (bool guess : {false, true}) {
          auto solve = [&](ThreadPool* pool, Eigen::VectorXd& x) {
            x = guess ? Eigen::VectorXd(0.01 * s.b) : Eigen::VectorXd::Zero(s.b.size());
            ConjugateGradient cg;
            return cg.Solve(s.a, jacobi, s.b, x, options, pool);
          };
          Eigen::VectorXd serial_x;
          const CgResult serial = solve(nullptr, serial_x);
          if (&options == &converge) {
            EXPECT_TRUE(serial.converged);
            EXPECT_GT(serial.iterations, stop_early.max_iterations);
          }
          if (&options == &breakdown) {
            EXPECT_EQ(serial.iterations, 0);
          }
          for (int threads : {2, 3}) {
            ThreadPool pool(threads);
            s.a.PlanThreads(threads);
            bool empty_thread = false;
            for (int t = 0; t <= threads; ++t) {
              const int row = s.a.thread_row_begin(t);
              EXPECT_TRUE(row % kDotChunkRows == 0 || row == n_rows) << row;
              if (t < threads) empty_thread |= row == s.a.thread_row_begin(t + 1);
            }
            EXPECT_EQ(empty_thread, n_rows <= 2 * kDotChunkRows && threads == 3) << n_rows;
            Eigen::VectorXd x;
            const CgResult r = solve(&pool, x);
            const auto where = ::testing::Message()
                               << n_rows << " rows, " << threads << " threads, jacobi " << jacobi
                               << ", max_iterations " << options.max_iterations << ", guess "
                               << guess;
            EXPECT_TRUE(x == serial_x)
                << where << ": max |dx| " << (x - serial_x).lpNorm<Eigen::Infinity>();
            EXPECT_EQ(r.iterations, serial.iterations) << where;
            EXPECT_EQ(r.relative_residual, serial.relative_residual) << where;
            EXPECT_EQ(r.converged, serial.converged) << where;
          }
        }
      }
    }
  }
}

TEST(LinearSolvers, CholmodReportsIndefiniteMatrix) {
  System s;
  s.a.block(s.a.diagonal_block(10))[0] = -1e6;
  CholmodSolver cholmod;
  EXPECT_FALSE(cholmod.Factorize(s.a));
  EXPECT_FALSE(cholmod.has_factor());
}

TEST(LinearSolvers, FactorPcgReusesTheFactorAndMatchesDirect) {
  System s;
  FactorPcgSolver pcg(FactorPcgOptions{1e-12, 50, 6});
  Eigen::VectorXd x;
  FactorPcgResult r = pcg.Solve(s.a, s.b, x);
  EXPECT_TRUE(r.refactorized);
  EXPECT_EQ(pcg.num_refactorizations(), 1);
  // The matrix drifts by a few percent: CG with the old factor converges in a few iterations.
  BlockSparseMatrix drifted = s.a;
  for (size_t k = 0; k < drifted.values().size(); ++k)
    drifted.values()[k] *= 1.0 + 0.02 * std::sin(k);
  // keep it symmetric: the diagonal blocks must stay symmetric
  for (int i = 0; i < drifted.num_block_rows(); ++i) {
    double* d = drifted.block(drifted.diagonal_block(i));
    d[1] = d[3];
    d[2] = d[6];
    d[5] = d[7];
  }
  const Eigen::VectorXd exact = drifted.ToDense().llt().solve(s.b);
  r = pcg.Solve(drifted, s.b, x);
  EXPECT_FALSE(r.refactorized);
  EXPECT_GT(r.iterations, 0);
  EXPECT_LT(r.iterations, 15);
  EXPECT_LT((x - exact).norm(), 1e-10 * exact.norm());
  EXPECT_EQ(pcg.num_refactorizations(), 1);
}

TEST(Mass, LumpedFromDensityAndUniform) {
  const TetMesh mesh = MakeRegularGridTetMesh({3, 4, 5}, {0, 0, 0}, {1, 2, 3});
  const Eigen::VectorXd m = LumpedMassFromDensity(mesh, 0.2);
  EXPECT_NEAR(m.sum(), 0.2 * 6, 1e-12);
  // A corner node of the 6-tet cut belongs to 1 or 2 tets of its hex; an interior node to many.
  EXPECT_GT(m.maxCoeff(), 3 * m.minCoeff());
  const Eigen::VectorXd u = UniformNodeMasses(60, 3.0);
  EXPECT_NEAR(u.sum(), 3.0, 1e-12);
  EXPECT_THROW(LumpedMassFromDensity(mesh, 0), core::InputError);
  EXPECT_THROW(UniformNodeMasses(10, -1), core::InputError);
}

TEST(StaticNewton, ReportsNonConvergenceWithoutThrowing) {
  System s;
  s.body.SetGravity(Vec3(0, 0, -9.81));
  StaticNewtonOptions options;
  options.max_iterations = 1;
  StaticNewtonSolver solver(s.body, options);
  SoftBodyState state = s.body.RestState();
  state.x += 0.2 * Eigen::VectorXd::Random(state.x.size());
  s.body.ProjectFixed(state.x);  // no-op for the positions' meaning, just perturbed
  NewtonReport r;
  EXPECT_NO_THROW(r = solver.Solve(state));
  EXPECT_EQ(r.status, NewtonStatus::kMaxIterations);
  EXPECT_EQ(r.iterations, 1);
}

// An unloaded body at rest is at equilibrium: the solver says so at once, for every method,
// although its residual is round-off (against which a relative test is never met).
TEST(StaticNewton, AnUnloadedBodyAtRestConvergesAtOnce) {
  for (FemMethod method : {FemMethod::kSmall, FemMethod::kLarge, FemMethod::kPolar}) {
    const TetMesh mesh = MakeRegularGridTetMesh({5, 3, 3}, {0, 0, 0}, Vec3(0.04, 0.02, 0.02));
    SoftBody body(mesh, Material(method), LumpedMassFromDensity(mesh, 100));
    body.SetFixedNodes(SelectNodesInBox(mesh.points, Vec3(-1, -1, -1), Vec3(1e-4, 1, 1)));
    StaticNewtonSolver solver(body, {});
    SoftBodyState state = body.RestState();
    const NewtonReport r = solver.Solve(state);
    EXPECT_EQ(r.status, NewtonStatus::kConverged) << static_cast<int>(method);
    EXPECT_EQ(r.iterations, 1) << static_cast<int>(method);
    EXPECT_LT((state.x - body.RestState().x).lpNorm<Eigen::Infinity>(), 1e-15);
  }
}

// The increment test on the next step, estimated at the last step's rate, skips the iteration
// that only confirms convergence, and the result still meets the displacement tolerance
// against a solve to round-off: a cantilever bent to large rotation under its weight.
TEST(StaticNewton, EstimatedNextIncrementStopsEarlierWithinTheTolerance) {
  const TetMesh mesh = MakeRegularGridTetMesh({9, 3, 3}, {0, 0, 0}, {4, 1, 1});
  TetFemParameters p = Material(FemMethod::kPolar);
  p.young_modulus = 2e4;
  SoftBody body(mesh, p, LumpedMassFromDensity(mesh, 100));
  body.SetFixedNodes(SelectNodesInBox(mesh.points, Vec3(-1, -1, -1), Vec3(0.01, 2, 2)));
  body.SetGravity(Vec3(0, 0, -9.81));
  const double length = std::sqrt(16.0 + 1 + 1);  // the rest bounding-box diagonal
  auto solve = [&](double tolerance, bool estimate, NewtonReport* report) {
    StaticNewtonOptions o;
    o.force_tolerance = o.displacement_tolerance = tolerance;
    o.estimate_next_increment = estimate;
    StaticNewtonSolver solver(body, o);
    SoftBodyState state = body.RestState();
    *report = solver.Solve(state);
    EXPECT_EQ(report->status, NewtonStatus::kConverged);
    return state.x;
  };
  NewtonReport exact, plain, estimated;
  const Eigen::VectorXd reference = solve(1e-12, false, &exact);
  const double tip_sag = (body.RestState().x - reference).lpNorm<Eigen::Infinity>();
  ASSERT_GT(tip_sag, 0.5);  // large rotation: the tip sags by more than half the thickness
  for (double tolerance : {1e-5, 1e-6, 1e-7, 1e-8}) {
    const Eigen::VectorXd x_plain = solve(tolerance, false, &plain);
    const Eigen::VectorXd x_estimated = solve(tolerance, true, &estimated);
    // Measured: 9 -> 8, 10 -> 9, 10 -> 9; at 1e-8 the force test binds (10 both).
    if (tolerance > 5e-8) {
      EXPECT_LT(estimated.iterations, plain.iterations) << tolerance;
    }
    EXPECT_LE(estimated.iterations, plain.iterations) << tolerance;
    EXPECT_LE((x_estimated - reference).lpNorm<Eigen::Infinity>(), tolerance * length);
    EXPECT_LE((x_plain - reference).lpNorm<Eigen::Infinity>(), tolerance * length);
  }
}

// A solver rebound to a body rebuilt with another E keeps its symbolic analysis and reaches the
// same equilibrium as a fresh solver; a cantilever's sag under its weight scales as 1 / E.
TEST(StaticNewton, RebindToARebuiltBodyKeepsTheAnalysisAndGivesTheFreshSolution) {
  const TetMesh mesh = MakeRegularGridTetMesh({6, 3, 3}, {0, 0, 0}, {2.5, 1, 1});
  const std::vector<int> clamp = SelectNodesInBox(mesh.points, Vec3(-1, -1, -1), Vec3(0.01, 2, 2));
  auto make_body = [&](double young) {
    TetFemParameters p = Material(FemMethod::kPolar);
    p.young_modulus = young;
    auto body = std::make_unique<SoftBody>(mesh, p, LumpedMassFromDensity(mesh, 100));
    body->SetFixedNodes(clamp);
    body->SetGravity(Vec3(0, 0, -9.81));
    return body;
  };
  auto sag = [&](const Eigen::VectorXd& x) {  // largest downward displacement (m)
    double d = 0;
    for (size_t i = 0; i < mesh.points.size(); ++i)
      d = std::max(d, mesh.points[i].z() - x[3 * i + 2]);
    return d;
  };
  for (LinearSolverKind kind : {LinearSolverKind::kCholmod, LinearSolverKind::kFactorPcg}) {
    StaticNewtonOptions options;
    options.linear_solver = kind;
    auto body = make_body(1e5);
    StaticNewtonSolver solver(*body, options);
    SoftBodyState state = body->RestState();
    ASSERT_EQ(solver.Solve(state).status, NewtonStatus::kConverged);
    const double sag_stiff = sag(state.x);
    ASSERT_GT(sag_stiff, 0);
    auto softer = make_body(5e4);
    solver.Rebind(*softer);
    SoftBodyState rebound = softer->RestState();
    ASSERT_EQ(solver.Solve(rebound).status, NewtonStatus::kConverged);
    EXPECT_EQ(solver.num_analyses(), 1);
    StaticNewtonSolver fresh(*softer, options);
    SoftBodyState reference = softer->RestState();
    ASSERT_EQ(fresh.Solve(reference).status, NewtonStatus::kConverged);
    EXPECT_LT((rebound.x - reference.x).lpNorm<Eigen::Infinity>(), 1e-9);
    EXPECT_NEAR(sag(rebound.x) / sag_stiff, 2.0, 0.02);  // small deflection: linear in 1 / E
  }
}

TEST(ImplicitEuler, DampedMotionSettlesOnStaticEquilibrium) {
  // The dynamic solver's rest state must be the static solver's equilibrium (same forces).
  const TetMesh mesh = MakeRegularGridTetMesh({7, 3, 3}, {0, 0, 0}, {3, 1, 1});
  // polar and svd: conservative forces with an exact tangent. (Newton on `large` has only the
  // approximate R K R^T tangent and stalls under large rotations; see docs/fem.md.)
  for (FemMethod method : {FemMethod::kPolar, FemMethod::kSvd}) {
    SoftBody body(mesh, Material(method), LumpedMassFromDensity(mesh, 100));
    body.SetFixedNodes(SelectNodesInBox(mesh.points, Vec3(-1, -1, -1), Vec3(0.01, 2, 2)));
    body.SetGravity(Vec3(0, 0, -9.81));
    SoftBodyState dynamic = body.RestState(), statics = body.RestState();
    ImplicitEulerOptions options;
    options.dt = 0.01;
    options.rayleigh_mass = 5;
    options.rayleigh_stiffness = 0.01;
    options.linear_solver = LinearSolverKind::kCholmod;
    ImplicitEulerSolver euler(body, options);
    for (int step = 0; step < 1500; ++step) euler.Step(dynamic);
    StaticNewtonSolver newton(body, {});
    const NewtonReport nr = newton.Solve(statics);
    ASSERT_EQ(nr.status, NewtonStatus::kConverged)
        << FemMethodName(method) << " " << NewtonStatusName(nr.status) << " residual "
        << nr.residual << " increment " << nr.increment;
    const double tip = (statics.x - body.fem().rest_positions()).lpNorm<Eigen::Infinity>();
    EXPECT_GT(tip, 1e-2);
    EXPECT_LT((dynamic.x - statics.x).lpNorm<Eigen::Infinity>(), 1e-6 * tip)
        << FemMethodName(method);
    EXPECT_LT(dynamic.v.lpNorm<Eigen::Infinity>(), 1e-5 * tip);
  }
}

// Every thread count must give the serial result bit for bit (each sum formed in the serial
// order), on the cantilever (the benchmark's scene), with and without Jacobi, and on a mesh
// whose long axis is not the node numbering's slowest one.
TEST(ImplicitEuler, ThreadCountsGiveTheSerialStateExactly) {
  auto run = [](bool jacobi, int threads, int steps) {
    SofaScene scene = MakeSofaCantilever(FemMethod::kLarge);
    scene.euler.jacobi = jacobi;
    scene.euler.num_threads = threads;
    ImplicitEulerSolver solver(*scene.body, scene.euler);
    SoftBodyState state = scene.body->RestState();
    for (int step = 0; step < steps; ++step) solver.Step(state);
    return std::make_pair(state, scene.body->potential_energy());
  };
  for (bool jacobi : {false, true}) {
    const auto [serial, serial_energy] = run(jacobi, 1, 20);
    for (int threads : {2, 3}) {
      const auto [state, energy] = run(jacobi, threads, 20);
      EXPECT_TRUE(state.x == serial.x) << threads << " threads, jacobi " << jacobi << ": max |dx| "
                                       << (state.x - serial.x).lpNorm<Eigen::Infinity>();
      EXPECT_TRUE(state.v == serial.v) << threads << " threads, jacobi " << jacobi;
      EXPECT_EQ(energy, serial_energy) << threads << " threads";
    }
  }
  // A beam along x (the fastest node index): the element partition must still be exact.
  const TetMesh mesh = MakeRegularGridTetMesh({17, 4, 5}, {0, 0, 0}, {8, 1.5, 2});
  auto beam = [&](int threads) {
    SoftBody body(mesh, Material(FemMethod::kLarge), LumpedMassFromDensity(mesh, 100));
    body.SetFixedNodes(SelectNodesInBox(mesh.points, Vec3(-1, -1, -1), Vec3(0.01, 2, 3)));
    body.SetGravity(Vec3(0, 0, -9.81));
    ImplicitEulerOptions options;
    options.num_threads = threads;
    ImplicitEulerSolver euler(body, options);
    SoftBodyState state = body.RestState();
    for (int step = 0; step < 30; ++step) euler.Step(state);
    return state.x;
  };
  const Eigen::VectorXd serial = beam(1);
  for (int threads : {2, 3}) EXPECT_TRUE(beam(threads) == serial) << threads << " threads";
}

TEST(ImplicitEuler, RejectsBadOptions) {
  System s;
  ImplicitEulerOptions o;
  o.dt = 0;
  EXPECT_THROW(ImplicitEulerSolver(s.body, o), core::InputError);
  o.dt = 0.01;
  o.rayleigh_mass = -1;
  EXPECT_THROW(ImplicitEulerSolver(s.body, o), core::InputError);
}

}  // namespace
}  // namespace pliant::fem
