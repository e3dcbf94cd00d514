// The inverse problem's costs on the paper's cylinder (r 3 cm, h 8 cm, E 7489 Pa, nu 0.05):
//  - the compliance update for a 10,368-tetrahedron mesh (13 x 13 x 13 grid nodes), split into
//    the factorisation (forces, exact tangent, CHOLMOD numeric factorisation) and the
//    compliance solves (free motion, Y = K^-1 H_a^T for 3 actuators, W_aa and W_ea for 9
//    effector rows);
//  - one whole inverse step (forward Newton under the new forces, linearisation, QP) on the
//    same mesh and on the paper scene's 2,592-tetrahedron mesh;
//  - the QP loop rate of the two-rate scene run threaded and free-running.
#include <benchmark/benchmark.h>

#include <chrono>
#include <fstream>
#include <iterator>
#include <memory>
#include <regex>
#include <string>

#include "pliant/core/animation_loops.h"
#include "pliant/core/scene.h"
#include "pliant/fem/mass.h"
#include "pliant/fem/mesh_topology.h"
#include "pliant/fem/regular_grid.h"
#include "pliant/fem/static_newton.h"
#include "pliant/inverse/compliance.h"
#include "pliant/inverse/components.h"
#include "pliant/inverse/inverse_qp.h"

namespace pliant::inverse {
namespace {

struct Cylinder {
  fem::TetMesh mesh;
  std::unique_ptr<fem::SoftBody> body;
  ConstraintRows actuators, effectors;
  explicit Cylinder(int n) {
    const double r = 0.03, h = 0.08;
    mesh = fem::MakeCylinderGridTetMesh({n, n, n}, fem::Vec3::Zero(), fem::Vec3::UnitZ(), r, h);
    fem::TetFemParameters p;
    p.young_modulus = 7489;
    p.poisson_ratio = 0.05;
    p.method = fem::FemMethod::kSvd;
    body = std::make_unique<fem::SoftBody>(mesh, p, fem::LumpedMassFromDensity(mesh, 100));
    std::vector<int> base;
    for (int i = 0; i < n * n; ++i) base.push_back(i);
    body->SetFixedNodes(base);
    body->SetGravity(fem::Vec3(0, 0, -9.81));
    const auto boundary = fem::ExtractBoundary(mesh).triangles;
    auto node = [n](int i, int j, int k) { return i + n * (j + n * k); };
    const int m = n - 1;
    for (int v : {node(m, m / 2, (2 * m) / 3), node(0, m / 6, (3 * m) / 4), node(0, m - m / 6, m / 2)})
      actuators.rows.push_back(VertexRow(v, -OutwardVertexNormal(mesh.points, boundary, v)));
    for (int v : {node(m, m, m), node(0, m / 2, m), node(m / 2, 0, m)})
      for (int a = 0; a < 3; ++a) effectors.rows.push_back(VertexRow(v, fem::Vec3::Unit(a)));
  }
};

// The parts of an update, each timed alone (the CPU column is the main thread's CPU time, the
// honest figure on a shared machine): forces and exact tangent (element pass), CHOLMOD numeric
// factorisation, and the compliance proper (W_aa, W_ea: one 3-column solve on the factor).
struct Linearized {
  Cylinder c;
  fem::SoftBodyState s;
  fem::BlockSparseMatrix k;
  fem::CholmodSolver chol;
  Eigen::VectorXd f;
  explicit Linearized(int n) : c(n), s(c.body->RestState()), k(c.body->MakeMatrix()) {
    fem::StaticNewtonSolver newton(*c.body, fem::StaticNewtonOptions{});
    newton.Solve(s);  // the equilibrium under gravity
    f.resize(c.body->num_dofs());
    Assemble();
    chol.Analyze(k);
    chol.Factorize(k);
  }
  void Assemble() {
    c.body->ComputeForce(s.x, f);
    c.body->AssembleStiffness(1.0, fem::TangentKind::kExact, k);
    c.body->FinishSystem(0.0, k);
  }
};

void BM_TangentAssembly(benchmark::State& bench) {
  Linearized l(static_cast<int>(bench.range(0)));
  for (auto _ : bench) l.Assemble();
  bench.counters["tets"] = static_cast<double>(l.c.mesh.tetrahedra.size());
}
BENCHMARK(BM_TangentAssembly)->Arg(13)->Arg(7)->Unit(benchmark::kMillisecond);

void BM_Factorization(benchmark::State& bench) {
  Linearized l(static_cast<int>(bench.range(0)));
  for (auto _ : bench) benchmark::DoNotOptimize(l.chol.Factorize(l.k));
  bench.counters["tets"] = static_cast<double>(l.c.mesh.tetrahedra.size());
  bench.counters["dofs"] = l.c.body->num_dofs();
  bench.counters["nnz_L"] = l.chol.factor_nonzeros();
}
BENCHMARK(BM_Factorization)->Arg(13)->Arg(7)->Unit(benchmark::kMillisecond);

// W_aa (3 x 3) and W_ea (9 x 3) from the factor: the "W update" of the fast loop's data.
void BM_ComplianceSolves(benchmark::State& bench) {
  Linearized l(static_cast<int>(bench.range(0)));
  Eigen::MatrixXd y(l.c.body->num_dofs(), 3), w_aa, w_ea;
  for (auto _ : bench) {
    ComputeComplianceBlocks(l.chol, l.c.body->fixed_dofs(), l.c.actuators, l.c.effectors, 1.0, y,
                            w_aa, w_ea);
    benchmark::DoNotOptimize(w_ea.data());
  }
  bench.counters["tets"] = static_cast<double>(l.c.mesh.tetrahedra.size());
}
BENCHMARK(BM_ComplianceSolves)->Arg(13)->Arg(7)->Unit(benchmark::kMillisecond);

// The whole linearisation (QuasiStaticLinearization::Update: assembly, factorisation, free
// motion, W).
void BM_ComplianceUpdate(benchmark::State& bench) {
  Linearized l(static_cast<int>(bench.range(0)));
  QuasiStaticLinearization lin(*l.c.body, fem::TangentKind::kExact);
  ComplianceBlocks blocks;
  for (auto _ : bench)
    lin.Update(l.s.x, l.c.actuators, l.c.effectors, Eigen::VectorXd::Zero(3), &blocks);
  bench.counters["tets"] = static_cast<double>(l.c.mesh.tetrahedra.size());
}
BENCHMARK(BM_ComplianceUpdate)->Arg(13)->Arg(7)->Unit(benchmark::kMillisecond);

// One step of the single-rate inverse loop: forward Newton under the QP's newest forces,
// linearisation, QP; the target moves 0.1 mm per step.
void BM_InverseStep(benchmark::State& bench) {
  Cylinder c(static_cast<int>(bench.range(0)));
  fem::SoftBodyState s = c.body->RestState();
  fem::StaticNewtonOptions o;
  o.force_tolerance = 1e-10;
  o.displacement_tolerance = 1e-10;
  const std::vector<fem::PointForce> gravity_only;
  fem::StaticNewtonSolver newton(*c.body, o);
  newton.Solve(s);
  QuasiStaticLinearization lin(*c.body, fem::TangentKind::kExact);
  ComplianceBlocks blocks;
  QpSolver qp;
  InverseQpInput in;
  in.blocks = &blocks;
  in.weights = Eigen::VectorXd::Ones(9);
  in.actuator_rest = c.actuators.Evaluate(c.body->RestState().x);
  in.limits.assign(3, ActuatorLimits{0, 1.5});
  Eigen::VectorXd lambda = Eigen::VectorXd::Zero(3);
  lin.Update(s.x, c.actuators, c.effectors, lambda, &blocks);
  const Eigen::VectorXd start = blocks.effector_now;
  int k = 0;
  double newton_s = 0, lin_s = 0, qp_s = 0;
  for (auto _ : bench) {
    in.targets = start;
    const double dx = 1e-4 * (k % 40);  // back and forth up to 4 mm along x
    for (int i = 0; i < 9; i += 3) in.targets[i] += dx;
    const QpResult r = qp.Solve(BuildInverseQp(in));
    lambda = r.x;
    qp_s += r.seconds;
    std::vector<fem::PointForce> loads;
    for (int i = 0; i < 3; ++i) c.actuators.rows[i].AppendForces(lambda[i], loads);
    c.body->SetPointForces(loads);
    newton_s += newton.Solve(s).seconds;
    lin.Update(s.x, c.actuators, c.effectors, lambda, &blocks);
    lin_s += lin.timings().factor_seconds + lin.timings().compliance_seconds;
    ++k;
  }
  const double n = static_cast<double>(bench.iterations());
  bench.counters["tets"] = static_cast<double>(c.mesh.tetrahedra.size());
  bench.counters["newton_ms"] = 1e3 * newton_s / n;
  bench.counters["linearize_ms"] = 1e3 * lin_s / n;
  bench.counters["qp_us"] = 1e6 * qp_s / n;
}
BENCHMARK(BM_InverseStep)->Arg(13)->Arg(7)->Unit(benchmark::kMillisecond);

// The paper scene's loops (FEM 50 Hz, QP in its own thread, free-running): achieved rates.
void BM_ThreadedQpLoopRate(benchmark::State& bench) {
  for (auto _ : bench) {
    bench.PauseTiming();
    // The paper scene without its pictures (no GL context needed).
    std::ifstream in(PLIANT_SOURCE_DIR "/scenes/paper/inverse_cylinder.xml");
    std::string xml((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    xml = std::regex_replace(xml, std::regex("<Snapshot[^>]*/>"), "");
    auto scene = core::Scene::LoadString(xml, "inverse_cylinder.xml");
    scene->SetField("MultiRateAnimationLoop.threaded", "true");
    scene->SetField("MultiRateAnimationLoop.pacing", "free");
    scene->SetField("control/FieldMonitor.file", "/dev/null");
    scene->Init();
    bench.ResumeTiming();
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < 12 * 50; ++i) scene->Step();  // 50 FEM ticks
    scene->loop().Stop();
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    bench.PauseTiming();
    auto* loop = scene->Find<core::MultiRateAnimationLoop>("MultiRateAnimationLoop");
    bench.counters["fem_hz"] = loop->achievedRates.value()[0];
    bench.counters["qp_hz"] = loop->achievedRates.value()[1];
    bench.counters["qp_ticks"] = loop->tickCounts.value()[1];
    bench.counters["wall_s"] = wall;
    scene->Cleanup();
    scene.reset();
    bench.ResumeTiming();
  }
}
BENCHMARK(BM_ThreadedQpLoopRate)->Iterations(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace pliant::inverse

BENCHMARK_MAIN();
