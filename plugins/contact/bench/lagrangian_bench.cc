// One quasi-static step of Lagrangian contact on the paper's cylinder (2,592 tetrahedra, r 3 cm,
// 8 cm, fixed at its base): a rigid pad pressing its side (/0, a few rows pushing) or a plate
// its whole top face (/1, 49 rows), 0.3 (0.1) mm further each step. Each step: Newton, detection, W = H K^-1 H^T for the
// touching rows, projected Gauss-Seidel, to the complementarity fixed point (several rounds).
// Target: one linearisation and LCP (one round) < 5 ms; the figures give the step and the rounds.
// BM_ContactEulerStep: the same cylinder in ContactEulerSolver (implicit Euler, 10 ms), a plate
// pressing its whole top face (49 rows pushing): one step is one factorisation, the free
// motion, detection, W for the rows and the LCP. Target: < 5 ms per step.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdlib>
#include <string>
#include <utility>

#include "pliant/contact/lagrangian.h"
#include "pliant/core/scene.h"

namespace pliant::contact {
namespace {

const bool kPluginPath = setenv("PLIANT_PLUGIN_PATH", PLIANT_BINARY_DIR "/lib", 1) == 0;

const char* kScene = R"(<?xml version="1.0"?>
<Node name="root" dt="DT" gravity="0 0 0">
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
    PAD
    <LagrangianContactResponse name="contact" topology="@../grid" models="@pad"
                               proximity="0.0005"/>
    SOLVER
  </Node>
</Node>
)";

/// kScene with its time step, its shape and its solver.
std::string Scene(const char* dt, const char* pad, const char* solver) {
  std::string xml = kScene;
  for (const auto& [key, value] : {std::pair{"DT", dt}, {"PAD", pad}, {"SOLVER", solver}})
    xml.replace(xml.find(key), std::string(key).size(), value);
  return xml;
}

const char* kStatic = R"(<ContactStaticSolver name="newton" topology="@../grid" state="@dof"
    forceField="@elastic" mass="@mass" constraints="@palm" responses="@contact"/>)";
const char* kEuler = R"(<ContactEulerSolver name="euler" topology="@../grid" state="@dof"
    forceField="@elastic" mass="@mass" constraints="@palm" responses="@contact"/>)";

// The pad on the side (a few rows) or a plate on the whole top face (49 rows).
const char* kSidePad = R"(<BoxModel name="pad" halfExtents="0.005 0.02 0.015" translation="0.0352 0 0.05"
              velocity="-0.0003 0 0"/>)";
// (0.1 mm per step: 40 steps compress the cylinder 5 %, below its buckling near 9 %.)
const char* kTopPlate = R"(<BoxModel name="pad" halfExtents="0.04 0.04 0.005" translation="0 0 0.0852"
              velocity="0 0 -0.0001"/>)";

void BM_LagrangianContactStep(benchmark::State& state) {
  auto scene = core::Scene::LoadString(
      Scene("1", state.range(0) == 0 ? kSidePad : kTopPlate, kStatic), "bench.xml");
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
BENCHMARK(BM_LagrangianContactStep)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(20);

// The top plate at 20 mm/s, 10 ms steps.
const char* kMovingPlate = R"(<BoxModel name="pad" halfExtents="0.04 0.04 0.005" translation="0 0 0.0852"
              velocity="0 0 -0.02"/>)";

void BM_ContactEulerStep(benchmark::State& state) {
  auto scene = core::Scene::LoadString(Scene("0.01", kMovingPlate, kEuler), "bench.xml");
  scene->Init();
  for (int i = 0; i < 20; ++i) scene->Step();  // the plate 3.8 mm into the top
  auto* solver = scene->Find<ContactEulerSolver>("object/euler");
  auto* contact = scene->Find<LagrangianContactResponse>("object/contact");
  int sweeps = 0, steps = 0, rows = 0;
  for (auto _ : state) {
    scene->Step();
    sweeps += solver->iterations.value();
    rows += contact->contacts.value();
    ++steps;
  }
  state.counters["pushing_rows"] = double(rows) / steps;
  state.counters["lcp_iterations"] = double(sweeps) / steps;
  state.counters["status_converged"] = solver->status.value() == "converged";
}
BENCHMARK(BM_ContactEulerStep)->Unit(benchmark::kMillisecond)->Iterations(30);

}  // namespace
}  // namespace pliant::contact

BENCHMARK_MAIN();
