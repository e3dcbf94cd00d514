// `pliant calibrate` as a user runs it: exit codes, messages and outputs (the built binary).
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "pliant/calibration/synth.h"
#include "pliant/fem/mesh_io.h"

namespace pliant::calibration {
namespace {

const std::filesystem::path kTmp =
    std::filesystem::path(PLIANT_BINARY_DIR) / "calibration_test_tmp" / "command";

struct CommandRun {
  int code = -1;
  std::string output;
};

CommandRun Pliant(const std::string& args) {
  const std::string cmd = std::string(PLIANT_BINARY_DIR) + "/bin/pliant " + args + " 2>&1";
  CommandRun r;
  FILE* p = popen(cmd.c_str(), "r");
  std::array<char, 4096> buf;
  while (std::fgets(buf.data(), buf.size(), p)) r.output += buf.data();
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

const std::filesystem::path& SmallRecording() {
  static const std::filesystem::path dir = [] {
    SynthOptions s;
    s.element_size = 0.015;
    s.stride = 4;
    s.forces = {0.0, 0.3};
    s.seed = 5;
    // One folder per process: ctest runs each test of this file as its own process, two at a
    // time, and a shared folder could be removed by one while the other reads it.
    const auto d = kTmp / ("small-" + std::to_string(::getpid()));
    std::filesystem::remove_all(d);
    WriteSyntheticRecording(MakeSyntheticRecording(s), d);
    return d;
  }();
  return dir;
}

TEST(CalibrateCommand, WritesEveryOutput) {
  const auto out = kTmp / "out";
  std::filesystem::remove_all(out);
  const CommandRun r = Pliant("calibrate " + SmallRecording().string() + " --out " + out.string() +
                       " --starts 1 --max-evals 12 --set object/spread.radius=0 "
                       "--refine-alignment unobserved");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("object/fem.youngModulus"), std::string::npos) << r.output;
  for (const char* f : {"result.json", "trace.csv", "convergence.png", "calibrated.xml",
                        "frame-press-1.png", "residuals-press-1.csv"})
    EXPECT_TRUE(std::filesystem::is_regular_file(out / f)) << f;
  std::ifstream in(out / "result.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j["parameters"].size(), 2u);
  EXPECT_GT(j["evaluations"].get<int>(), 12);  // the start, the Hessian and the optimum again
  EXPECT_GT(j["noise_sigma_m"].get<double>(), 0.0);
  // An upright cylinder's rest cloud leaves exactly one motion free, the rotation about its
  // axis: --refine-alignment unobserved fixes it on all frames, and only it.
  int free = 0;
  for (double v : j["alignment"]["information_spectrum"]) free += v < 1e-3;
  EXPECT_EQ(free, 1) << j["alignment"].dump();
  EXPECT_TRUE(j["alignment"]["refined_on_all_frames"].get<bool>());
  EXPECT_LT(j["alignment"]["refinement_translation_m"].get<double>(), 1e-4);
  std::ifstream csv(out / "trace.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header,
            "start,iteration,evaluation,best,intermediate,worst,object/fem.youngModulus,"
            "object/fem.poissonRatio");
}

// The bundled template for `pliant synth` recordings is a valid --scene: it loads, its point
// load and table stiffness reach calibrated.xml, and it fits the same as the built-in template
// with the equivalent --set values (the same evaluations, the same E to every printed digit).
TEST(CalibrateCommand, RunsTheBundledSynthTemplate) {
  const std::string scene = std::string(PLIANT_SOURCE_DIR) + "/scenes/calibration/synth_press.xml";
  const auto out = kTmp / "out-scene", ref = kTmp / "out-set";
  std::filesystem::remove_all(out);
  std::filesystem::remove_all(ref);
  const CommandRun r = Pliant("calibrate " + SmallRecording().string() + " --out " +
                              out.string() + " --starts 1 --max-evals 12 --no-pictures --scene " +
                              scene);
  ASSERT_EQ(r.code, 0) << r.output;
  const CommandRun s = Pliant("calibrate " + SmallRecording().string() + " --out " +
                              ref.string() + " --starts 1 --max-evals 12 --no-pictures " +
                              "--set object/spread.radius=0 --set object/table.stiffness=10000");
  ASSERT_EQ(s.code, 0) << s.output;
  std::ifstream a(out / "result.json"), b(ref / "result.json");
  const auto ja = nlohmann::json::parse(a), jb = nlohmann::json::parse(b);
  EXPECT_EQ(ja["template"].get<std::string>(), scene);
  EXPECT_EQ(ja["evaluations"], jb["evaluations"]);
  EXPECT_EQ(ja["parameters"][0]["value"], jb["parameters"][0]["value"]);
  std::ifstream c(out / "calibrated.xml");
  std::stringstream text;
  text << c.rdbuf();
  EXPECT_NE(text.str().find("radius=\"0\""), std::string::npos);
  EXPECT_NE(text.str().find("stiffness=\"10000\""), std::string::npos);
}

// Quadratic elements from the command: the linear pre-fit, then the refinement; the outputs
// cover the mid-edge nodes and calibrated.xml keeps the element order.
TEST(CalibrateCommand, QuadraticElementsRefineTheLinearFit) {
  const auto out = kTmp / "out-quadratic";
  std::filesystem::remove_all(out);
  const CommandRun r = Pliant("calibrate " + SmallRecording().string() + " --out " + out.string() +
                              " --starts 1 --max-evals 10 --element-order 2 --no-pictures "
                              "--set object/spread.radius=0");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("linear pre-fit in"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("quadratic tetrahedra:"), std::string::npos) << r.output;
  std::ifstream xml(out / "calibrated.xml");
  std::stringstream text;
  text << xml.rdbuf();
  EXPECT_NE(text.str().find("elementOrder=\"2\""), std::string::npos) << text.str();
  // Residuals of mid-edge nodes (numbered after the handed-over mesh's vertices) are written.
  const int vertices =
      static_cast<int>(fem::LoadGmshMesh(SmallRecording() / "object.msh").points.size());
  std::ifstream csv(out / "residuals-press-1.csv");
  std::string line;
  int mid_edge = 0;
  std::getline(csv, line);
  while (std::getline(csv, line))
    if (std::stoi(line.substr(0, line.find(','))) >= vertices) ++mid_edge;
  EXPECT_GT(mid_edge, 0);
}

TEST(CalibrateCommand, BadInputExitsWithTwoAndSaysWhy) {
  const std::string rec = SmallRecording().string();
  auto expect = [](const CommandRun& r, const std::string& text) {
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find(text), std::string::npos) << r.output;
  };
  expect(Pliant("calibrate " + rec + " --fit object/fem.youngModulu:1:2"),
         "--fit: error: 'object/fem.youngModulu': not a field of the scene press.xml");
  expect(Pliant("calibrate " + rec + " --fit object/fem.poissonRatio:0:0.7"),
         "--fit: error: 'object/fem.poissonRatio': bounds [0, 0.7] leave the field's range");
  expect(Pliant("calibrate " + rec + " --fit object/fem.method:0:1"), "is a enum");
  expect(Pliant("calibrate " + rec + " --set object/fem.poissonRatio=0.7"), "--set: error:");
  expect(Pliant("calibrate " + rec + " --alpha -1"), "--alpha: error: '-1' must be >= 0");
  expect(Pliant("calibrate " + rec + " --starts 0"), "--starts: error: '0' must be in [1, 50]");
  expect(Pliant("calibrate " + rec + " --refine-alignment some"),
         "--refine-alignment: error: 'some' is not none, unobserved or all");
  expect(Pliant("calibrate " + rec + " --threads -1"),
         "--threads: error: '-1' must be in [0, 256]");
  expect(Pliant("calibrate " + rec + " --merge-radius 1.5"),
         "--merge-radius: error: '1.5' must be in [0, 1)");
  expect(Pliant("calibrate " + rec + " --basin-radius -0.1"),
         "--basin-radius: error: '-0.1' must be in [0, 1)");
  expect(Pliant("calibrate " + rec + " --xtol 0"), "--xtol: error: '0' must be in (0, 1)");
  expect(Pliant("calibrate " + rec + " --element-order 3"),
         "--element-order: error: '3' must be in [1, 2]");
  expect(Pliant("calibrate " + rec + " --scene /nonexistent.xml"),
         "--scene: error: cannot read the scene template");
  expect(Pliant("calibrate " + (kTmp / "missing").string()),
         "missing: error: not a recording directory");
}

}  // namespace
}  // namespace pliant::calibration
