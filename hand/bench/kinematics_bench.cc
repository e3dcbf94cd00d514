// Hot-path timings of the hand module (S5FH right hand, 20 joints, 9 motors, 5 fingertips).
//   FK + J_h + J_hm for all five fingertips: target < 5 us.
//   One CLIK iteration (FK + Jacobians + error + m_dot + limits): target < 10 us.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <random>

#include "pliant/hand/clik.h"
#include "pliant/hand/internal_forces.h"
#include "pliant/hand/kinematics.h"
#include "pliant/hand/s5fh.h"

namespace pliant::hand {
namespace {

const HandModel& Model() {
  static const HandModel model = s5fh::Load(
      (std::filesystem::path(__FILE__).parent_path().parent_path() / "data" / "s5fh").string());
  return model;
}

Eigen::VectorXd MidMotors() { return 0.5 * (Model().motor_lower() + Model().motor_upper()); }

void BM_ForwardKinematicsAndJacobians(benchmark::State& state) {
  const HandModel& model = Model();
  KinematicsData data(model);
  Eigen::VectorXd m = MidMotors();
  for (auto _ : state) {
    ComputeFingertipKinematics(model, m, &data);
    benchmark::DoNotOptimize(data.J_hm.data());
    m(0) += 1e-12;  // defeat hoisting
  }
}
BENCHMARK(BM_ForwardKinematicsAndJacobians);

void BM_ForwardKinematicsOnly(benchmark::State& state) {
  const HandModel& model = Model();
  KinematicsData data(model);
  const Eigen::VectorXd m = MidMotors();
  for (auto _ : state) {
    SetMotorPositions(model, m, &data);
    ComputeForwardKinematics(model, &data);
    benchmark::DoNotOptimize(data.p_WT.data());
  }
}
BENCHMARK(BM_ForwardKinematicsOnly);

void BM_LinkPoses(benchmark::State& state) {
  const HandModel& model = Model();
  KinematicsData data(model);
  SetMotorPositions(model, MidMotors(), &data);
  ComputeForwardKinematics(model, &data);
  for (auto _ : state) {
    ComputeLinkPoses(model, &data);
    benchmark::DoNotOptimize(data.X_WL.data());
  }
}
BENCHMARK(BM_LinkPoses);

void ClikIteration(benchmark::State& state, ClikMethod method, std::vector<int> fingers) {
  const HandModel& model = Model();
  ClikOptions options;
  options.method = method;
  options.gain = method == ClikMethod::kTranspose ? 2e4 : 20;
  options.fingers = std::move(fingers);
  ClikController clik(model, options);
  KinematicsData data(model);
  SetMotorPositions(model, Eigen::VectorXd::Constant(9, 0.6), &data);
  ComputeForwardKinematics(model, &data);
  const Eigen::Matrix3Xd x_d = data.p_WT;
  Eigen::VectorXd m = MidMotors(), next(9);
  for (auto _ : state) {
    clik.Step(m, x_d, next);
    benchmark::DoNotOptimize(next.data());
  }
}

void BM_ClikIterationTransposeThreeFingers(benchmark::State& state) {
  ClikIteration(state, ClikMethod::kTranspose, {0, 1, 2});
}
BENCHMARK(BM_ClikIterationTransposeThreeFingers);

void BM_ClikIterationTransposeFiveFingers(benchmark::State& state) {
  ClikIteration(state, ClikMethod::kTranspose, {0, 1, 2, 3, 4});
}
BENCHMARK(BM_ClikIterationTransposeFiveFingers);

void BM_ClikIterationDlsFiveFingers(benchmark::State& state) {
  ClikIteration(state, ClikMethod::kDampedLeastSquares, {0, 1, 2, 3, 4});
}
BENCHMARK(BM_ClikIterationDlsFiveFingers);

void BM_InternalForceSubspaceThumbIndexMiddle(benchmark::State& state) {
  const HandModel& model = Model();
  KinematicsData data(model);
  ComputeFingertipKinematics(model, MidMotors(), &data);
  const std::vector<int> fingers = {0, 1, 2};
  for (auto _ : state) {
    benchmark::DoNotOptimize(ComputeInternalForceSubspace(model, data, fingers).dim_motor);
  }
}
BENCHMARK(BM_InternalForceSubspaceThumbIndexMiddle);

}  // namespace
}  // namespace pliant::hand

BENCHMARK_MAIN();
