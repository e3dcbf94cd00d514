// One quasi-static step of Lagrangian contact on the paper's cylinder (2,592 tetrahedra, r 3 cm,
// 8 cm, fixed at its base): a rigid plate pressing its side 0.3 mm further each step, about
// 20-50 rows pushing. Each step: Newton, detection, W = H K^-1 H^T for the
// touching rows, projected Gauss-Seidel, to the complementarity fixed point (several rounds).
// Target: one linearisation and LCP (one round) < 5 ms; the figures give the step and the rounds.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdlib>
#include <string>

#include "pliant/contact/lagrangian.h"
#include "pliant/core/scene.h"

namespace pliant::contact {
namespace {

const bool kPluginPath = setenv("PLIANT_PLUGIN_PATH", PLIANT_BINARY_DIR "/lib", 1) == 0;

const char* kScene = R"(<?xml version="1.0"?>
<Node name="root" dt="1" gravity="0 0 0">
  <RequiredPlugin name="fem"/>
  <RequiredPlugin name="contact"/>
  <CylinderGridTopology name="grid" n="7 7 9" radius="0.03" length="0.08"/>
  <Node name="object">
    <MechanicalObject name="dof"/>
    <TetrahedronFEMForceField name="elastic" youngModulus="7489" poissonRatio="0.3"
                              method="polar"/>
    <DiagonalMass name="mass" massDensity="100"/>
    <BoxROI name="base" position="@../grid.position" box="-0.1 -0.1 -0.001 0.1 0.1 0.001"/>
    <FixedConstraint name="palm" indices="@base.indices"/>
    <BoxModel name="pad" halfExtents="0.005 0.02 0.015" translation="0.0352 0 0.05"
              velocity="-0.0003 0 0"/>
    <LagrangianContactResponse name="contact" topology="@../grid" models="@pad"
                               proximity="0.0005"/>
    <ContactStaticSolver name="newton" topology="@../grid" state="@dof" forceField="@elastic"
                         mass="@mass" constraints="@palm" responses="@contact"/>
  </Node>
</Node>
)";

void BM_LagrangianContactStep(benchmark::State& state) {
  auto scene = core::Scene::LoadString(kScene, "bench.xml");
  scene->Init();
  for (int i = 0; i < 10; ++i) scene->Step();  // pressed about 2.8 mm in
  auto* solver = scene->Find<ContactStaticSolver>("object/newton");
  auto* contact = scene->Find<LagrangianContactResponse>("object/contact");
  int rounds = 0, steps = 0;
  double seconds = 0;
  for (auto _ : state) {
    const auto start = std::chrono::steady_clock::now();
    scene->Step();
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    rounds += solver->iterations.value();
    ++steps;
  }
  state.counters["rounds_per_step"] = double(rounds) / steps;
  state.counters["ms_per_round"] = 1e3 * seconds / rounds;
  state.counters["pushing_rows"] = contact->contacts.value();
  state.counters["status_converged"] = solver->status.value() == "converged";
}
BENCHMARK(BM_LagrangianContactStep)->Unit(benchmark::kMillisecond)->Iterations(20);

}  // namespace
}  // namespace pliant::contact

BENCHMARK_MAIN();
