// The QP loop's tick (TargetTrajectory::OnBeginStep + QPInverseSolver::Solve) does no heap
// allocation once the first solve has sized its members, including ticks that fetch a new
// compliance from the FEM loop; and its results are bitwise those of the former by-value
// pipeline (BuildInverseQp and Predict returning values, QpSolver::Solve returning a QpResult),
// replayed beside it from the same FEM snapshots.
//
// Allocations are counted by replacing malloc / calloc / realloc in this test's executable
// (glibc's __libc_* do the work): operator new goes through malloc, and so does Eigen's
// aligned_malloc, which a counting operator new alone would miss.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "pliant/core/scene.h"
#include "pliant/inverse/components.h"

extern "C" void* __libc_malloc(std::size_t size);
extern "C" void* __libc_calloc(std::size_t n, std::size_t size);
extern "C" void* __libc_realloc(void* p, std::size_t size);

namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};
}  // namespace

extern "C" void* malloc(std::size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
  return __libc_malloc(size);
}
extern "C" void* calloc(std::size_t n, std::size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
  return __libc_calloc(n, size);
}
extern "C" void* realloc(void* p, std::size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
  return __libc_realloc(p, size);
}

namespace pliant::inverse {
namespace {

const bool kPluginPath = setenv("PLIANT_PLUGIN_PATH", PLIANT_BINARY_DIR "/lib", 1) == 0;

// A by-value pipeline that builds a new problem and result per tick: the reference the
// in-place pipeline must match bitwise.
QpProblem FormerBuildInverseQp(const InverseQpInput& in) {
  const ComplianceBlocks& b = *in.blocks;
  const Eigen::Index na = b.w_aa.rows();
  const Eigen::VectorXd e_free = b.effector_free - in.targets;
  QpProblem p;
  const Eigen::MatrixXd qw = in.weights.asDiagonal() * b.w_ea;
  p.hessian = b.w_ea.transpose() * qw + in.epsilon * b.w_aa;
  p.hessian = 0.5 * (p.hessian + p.hessian.transpose()).eval();  // exact symmetry
  p.gradient = qw.transpose() * e_free;
  p.lower.resize(na);
  p.upper.resize(na);
  p.rows = b.w_aa;
  p.row_lower.resize(na);
  p.row_upper.resize(na);
  const bool have_prev = in.lambda_prev.size() == na;
  const bool have_stroke = in.stroke_prev.size() == na;
  for (Eigen::Index i = 0; i < na; ++i) {
    const ActuatorLimits& l = in.limits[i];
    double lo = l.min_force, hi = l.max_force;
    if (have_prev && std::isfinite(l.max_force_step)) {
      lo = std::max(lo, in.lambda_prev[i] - l.max_force_step);
      hi = std::min(hi, in.lambda_prev[i] + l.max_force_step);
      if (lo > hi) {
        const double nearest = std::clamp(in.lambda_prev[i], l.min_force, l.max_force);
        lo = hi = nearest;
      }
    }
    p.lower[i] = lo;
    p.upper[i] = hi;
    const double offset = b.actuator_free[i] - in.actuator_rest[i];
    double dlo = l.min_displacement, dhi = l.max_displacement;
    if (have_stroke && std::isfinite(l.max_displacement_step)) {
      dlo = std::max(dlo, in.stroke_prev[i] - l.max_displacement_step);
      dhi = std::min(dhi, in.stroke_prev[i] + l.max_displacement_step);
      if (dlo > dhi) {
        const double nearest =
            std::clamp(in.stroke_prev[i], l.min_displacement, l.max_displacement);
        dlo = dhi = nearest;
      }
    }
    p.row_lower[i] = dlo - offset;
    p.row_upper[i] = dhi - offset;
  }
  return p;
}

InversePrediction FormerPredict(const InverseQpInput& in, const Eigen::VectorXd& lambda) {
  const ComplianceBlocks& b = *in.blocks;
  InversePrediction out;
  out.effectors = b.w_ea * lambda + b.effector_free;
  out.strokes = b.w_aa * lambda + b.actuator_free - in.actuator_rest;
  out.residual = std::sqrt(
      (in.weights.array() * (out.effectors - in.targets).array().square()).sum());
  return out;
}

// The cylinder of components_test.cc (5 x 5 x 7 nodes, base held), three fingertips with force,
// stroke and per-step limits, the top centre following a trajectory in x and y.
const char* kScene = R"(<?xml version="1.0"?>
<Node name="root" gravity="0 0 -9.81">
  <RequiredPlugin name="fem"/>
  <RequiredPlugin name="inverse"/>
  <MultiRateAnimationLoop subloops="object control" rates="50 600"/>
  <CylinderGridTopology name="grid" n="5 5 7" radius="0.02" length="0.06"/>
  <Node name="object">
    <MechanicalObject name="dof"/>
    <TetrahedronFEMForceField name="elastic" youngModulus="7489" poissonRatio="0.05" method="svd"/>
    <DiagonalMass name="mass" massDensity="100"/>
    <BoxROI name="base" position="@../grid.position" box="-1 -1 -0.001 1 1 0.001"/>
    <FixedConstraint name="palm" indices="@base.indices"/>
    <InverseFemSolver name="fem" topology="@../grid" state="@dof" forceField="@elastic"
                      mass="@mass" constraints="@palm" actuators="@/control/a0 @/control/a1 @/control/a2"
                      effectors="@/control/top"/>
  </Node>
  <Node name="control">
    <TargetTrajectory name="trajectory" times="0 0.15 0.3 0.45" points="1"
                      waypoints="0 0 0.0596  -0.003 0 0.0596  -0.003 0.002 0.0596  0.01 0.01 0.0596"/>
    <ForcePointActuator name="a0" index="114" maxForce="0.3" maxForceVariation="0.01"
                        minDisplacement="-0.004" maxDisplacement="0.004"/>
    <ForcePointActuator name="a1" index="130" maxForce="0.3" maxForceVariation="0.01"
                        maxDisplacementVariation="0.0002"/>
    <ForcePointActuator name="a2" index="90" maxForce="0.3"/>
    <PositionEffector name="top" indices="162" target="@trajectory.position" weight="1 1 0"/>
    <QPInverseSolver name="qp" model="@/object/fem" epsilon="1e-4"/>
  </Node>
</Node>
)";

TEST(QpTick, SteadyStateTicksAllocateNothingAndMatchTheFormerByValuePipeline) {
  auto scene = core::Scene::LoadString(kScene, "qp_tick.xml");
  scene->Init();
  auto* fem = scene->Find<InverseFemSolver>("object/fem");
  auto* qp = scene->Find<QPInverseSolver>("control/qp");
  auto* trajectory = scene->Find<TargetTrajectory>("control/trajectory");
  auto* top = scene->Find<PositionEffector>("control/top");
  ASSERT_NE(fem, nullptr);
  ASSERT_NE(qp, nullptr);
  const int na = fem->actuator_rows().size();
  const int ne = fem->effector_rows().size();

  // The reference: the former pipeline on the same snapshots, with its own warm-started solver.
  FemSnapshot ref_snapshot;
  std::uint64_t ref_seen = 0;
  QpSolver ref_solver;
  InverseQpInput ref;
  for (ForcePointActuator* a : fem->actuators) ref.limits.push_back(a->Limits());
  ref.actuator_rest = fem->actuator_rest();
  ref.weights.resize(ne);
  ref.targets.resize(ne);
  for (int r = 0; r < ne; ++r) ref.weights[r] = top->weight.value()[fem->row_axis()[r]];
  ref.epsilon = qp->epsilon.value();
  Eigen::VectorXd ref_lambda_prev, ref_stroke_prev;
  bool ref_have_previous = false;

  const double dt = 1.0 / 600;
  const int kEvery = 12, kWarmup = 2 * kEvery, kTicks = 25 * kEvery;  // 0.5 s
  core::Node* fem_node = fem->node();
  core::Node* qp_node = qp->node();
  long counted_ticks = 0, allocations = 0, compared = 0, first_tick_allocations = 0;
  int max_iterations = 0;
  std::vector<std::string> statuses;
  for (int k = 0; k < kTicks; ++k) {
    if (k % kEvery == 0) {  // the FEM loop (allocates: Newton, CHOLMOD), not counted
      const core::StepContext c{k * dt, kEvery * dt, k / kEvery, fem_node};
      fem->Solve(c);
      ASSERT_TRUE(fem->valid());
    }
    const core::StepContext c{k * dt, dt, k, qp_node};
    const bool count = k >= kWarmup || k == 0;
    if (count) {
      g_allocations = 0;
      g_counting = true;
    }
    trajectory->OnBeginStep(c);
    qp->Solve(c);
    if (count) {
      g_counting = false;
      if (k == 0) {
        first_tick_allocations = g_allocations.load();
      } else {
        allocations += g_allocations.load();
        ++counted_ticks;
      }
    }
    max_iterations = std::max(max_iterations, qp->qpIterations.value());
    // The reference tick.
    fem->compliance().FetchIfNewer(&ref_snapshot, &ref_seen);
    const ComplianceBlocks& blocks = ref_snapshot.blocks;
    ASSERT_TRUE(blocks.valid);
    for (int r = 0; r < ne; ++r)
      ref.targets[r] = top->target.value()[fem->row_point()[r]][fem->row_axis()[r]];
    ref.blocks = &blocks;
    if (ref_have_previous) {
      ref.lambda_prev = ref_lambda_prev;
      ref.stroke_prev = ref_stroke_prev;
    } else {
      ref.lambda_prev = blocks.lambda;
      ref.stroke_prev = blocks.actuator_now - ref.actuator_rest;
    }
    const QpProblem problem = FormerBuildInverseQp(ref);
    QpOptions options;
    options.max_iterations = qp->maxIterations.value();
    const QpResult result = ref_solver.Solve(problem, options);
    ASSERT_EQ(std::string(QpStatusName(result.status)), qp->status.value()) << "tick " << k;
    ASSERT_EQ(result.iterations, qp->qpIterations.value()) << "tick " << k;
    const InversePrediction pred = FormerPredict(ref, result.x);
    ref_lambda_prev = result.x;
    ref_stroke_prev = pred.strokes;
    ref_have_previous = true;
    for (int i = 0; i < na; ++i) {
      ASSERT_EQ(result.x[i], qp->lambda.value()[i]) << "tick " << k << " actuator " << i;
      ASSERT_EQ(pred.strokes[i], qp->delta.value()[i]) << "tick " << k << " actuator " << i;
    }
    ASSERT_EQ(pred.residual, qp->residual.value()) << "tick " << k;
    ++compared;
    if (statuses.empty() || statuses.back() != qp->status.value())
      statuses.push_back(qp->status.value());
  }
  EXPECT_EQ(compared, kTicks);
  EXPECT_EQ(counted_ticks, kTicks - kWarmup);
  EXPECT_EQ(allocations, 0) << "heap allocations in " << counted_ticks << " steady-state ticks";
  EXPECT_GT(first_tick_allocations, 0);  // the first solve sizes the members: the counter sees it
  EXPECT_GT(max_iterations, 0);          // working sets changed along the way (limits met)
  std::printf("first tick: %ld allocations; then %ld in %ld ticks; up to %d QP iterations; "
              "statuses:", first_tick_allocations, allocations, counted_ticks, max_iterations);
  for (const std::string& st : statuses) std::printf(" %s", st.c_str());
  std::printf("\n");
  EXPECT_EQ(qp->solves.value(), kTicks);
  // The fingers did push.
  EXPECT_GT(*std::max_element(qp->lambda.value().begin(), qp->lambda.value().end()), 0.0);
}

TEST(QpTick, TheCounterSeesAllocations) {
  // The instrument works: an Eigen vector and a std::vector both go through malloc.
  g_allocations = 0;
  g_counting = true;
  {
    Eigen::VectorXd v(100);
    std::vector<int> w(100);
    v.setZero();
    w[0] = 1;
    EXPECT_EQ(v.sum() + w[0], 1.0);
  }
  g_counting = false;
  EXPECT_GE(g_allocations.load(), 2);
}

}  // namespace
}  // namespace pliant::inverse
