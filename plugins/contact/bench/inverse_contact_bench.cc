// The inverse problem with a unilateral table (scenes/contact/inverse_table.xml, a free
// cylinder of 175 nodes on 25 table rows, one fingertip): per step, the QP solve with the
// contacts (outer contact-set iteration from two first guesses) and the FEM update (free
// motion, detection, W for the actuator and the table rows). Targets: the QP within the paper's
// QP loop (600 Hz: < 1.67 ms), the FEM update within its FEM loop (50 Hz: < 20 ms).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <regex>
#include <string>
#include <vector>

#include "pliant/core/scene.h"
#include "pliant/inverse/components.h"

namespace pliant::contact {
namespace {

const bool kPluginPath = setenv("PLIANT_PLUGIN_PATH", PLIANT_BINARY_DIR "/lib", 1) == 0;

void BM_InverseWithTable(benchmark::State& bench) {
  std::ifstream in(PLIANT_SOURCE_DIR "/scenes/contact/inverse_table.xml");
  std::string xml((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // Without its pictures and its CSV.
  for (const char* tag : {"<Camera", "<VisualSurface", "<VisualMarkers", "<FieldMonitor",
                          "<RequiredPlugin name=\"render\""})
    xml = std::regex_replace(xml, std::regex(std::string(tag) + "[^>]*/>"), "");
  auto scene = core::Scene::LoadString(xml, "inverse_table.xml");
  scene->Init();
  auto* qp = scene->Find<inverse::QPInverseSolver>("control/qp");
  auto* fem = scene->Find<inverse::InverseFemSolver>("object/fem");
  for (int i = 0; i < 20; ++i) scene->Step();  // past the first press
  std::vector<double> qp_s, fem_s;
  int rounds = 0;
  for (auto _ : bench) {
    scene->Step();
    qp_s.push_back(qp->qpSeconds.value());
    fem_s.push_back(fem->factorSeconds.value() + fem->newtonSeconds.value());
    rounds += qp->contactRounds.value();
  }
  std::sort(qp_s.begin(), qp_s.end());
  std::sort(fem_s.begin(), fem_s.end());
  bench.counters["qp_us_p50"] = 1e6 * qp_s[qp_s.size() / 2];
  bench.counters["qp_us_max"] = 1e6 * qp_s.back();
  bench.counters["fem_ms_p50"] = 1e3 * fem_s[fem_s.size() / 2];
  bench.counters["qp_rounds"] = double(rounds) / double(qp_s.size());
  bench.counters["table_rows"] = fem->contactRows.value();
  bench.counters["optimal"] = qp->status.value() == "optimal";
}
BENCHMARK(BM_InverseWithTable)->Iterations(100)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace pliant::contact

BENCHMARK_MAIN();
