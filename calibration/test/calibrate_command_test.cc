// `pliant calibrate` as a user runs it: exit codes, messages and outputs (the built binary).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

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
                        "frame-press-1.png", "residuals-press-1.csv", "profile-nu.png"})
    EXPECT_TRUE(std::filesystem::is_regular_file(out / f)) << f;
  EXPECT_NE(r.output.find("profile along nu (profile-nu.png): within the 95 % threshold"),
            std::string::npos)
      << r.output;
  std::ifstream in(out / "result.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_TRUE(j["complete"].get<bool>());
  EXPECT_GE(j["profile_nu"]["points"].size(), 3u);
  EXPECT_FALSE(j.contains("stopped_by"));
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

// Starts `pliant args...` with stdout and stderr to `log`; returns its pid (-1: not started).
pid_t SpawnPliant(const std::vector<std::string>& args, const std::filesystem::path& log) {
  std::vector<std::string> words = {std::string(PLIANT_BINARY_DIR) + "/bin/pliant"};
  words.insert(words.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& w : words) argv.push_back(w.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t files;
  posix_spawn_file_actions_init(&files);
  posix_spawn_file_actions_addopen(&files, STDOUT_FILENO, log.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&files, STDOUT_FILENO, STDERR_FILENO);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, argv[0], &files, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&files);
  return rc == 0 ? pid : -1;
}

std::string ReadText(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Waits (polling, up to `timeout`) until the child exits; its wait status, or -1 on timeout.
int WaitFor(pid_t pid, std::chrono::seconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) return status;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return -1;
}

// A signal during the fit: once some evaluations are done (the 20th's progress line), SIGINT or
// SIGTERM stops the run after its current evaluation with 128 + the signal's number, and the
// result.json it writes is whole, marked incomplete, with the best point so far inside the
// bounds; no temporary file is left. The run asked for (50 starts, each to a 1e-12 step) is
// thousands of evaluations: the signal comes in the middle of it, however fast the machine.
void ExpectStopsCleanlyOn(int sig, const std::string& name) {
  const auto out = kTmp / ("out-" + name);
  const auto log = kTmp / ("log-" + name + ".txt");
  std::filesystem::remove_all(out);
  std::filesystem::create_directories(kTmp);
  const pid_t pid = SpawnPliant(
      {"calibrate", SmallRecording().string(), "--out", out.string(), "--starts", "50",
       "--max-evals", "100000", "--merge-radius", "0", "--basin-radius", "0", "--xtol", "1e-12",
       "--ftol", "0", "--no-pictures", "--set", "object/spread.radius=0"},
      log);
  ASSERT_GT(pid, 0) << "cannot start pliant";
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  bool evaluating = false;
  int status = -1;
  while (!evaluating && std::chrono::steady_clock::now() < deadline) {
    evaluating = ReadText(log).find("evaluation 20 ") != std::string::npos;
    if (!evaluating && waitpid(pid, &status, WNOHANG) == pid) break;  // ended before
    if (!evaluating) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  if (!evaluating) {
    if (status == -1) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
    }
    FAIL() << "no 20th evaluation within 120 s:\n" << ReadText(log);
  }
  ASSERT_EQ(kill(pid, sig), 0);
  status = WaitFor(pid, std::chrono::seconds(120));
  if (status == -1) {
    kill(pid, SIGKILL);
    waitpid(pid, &status, 0);
    FAIL() << "still running 120 s after " << name << ":\n" << ReadText(log);
  }
  const std::string text = ReadText(log);
  ASSERT_TRUE(WIFEXITED(status)) << text;
  EXPECT_EQ(WEXITSTATUS(status), 128 + sig) << text;
  EXPECT_NE(text.find("stopped calibrating"), std::string::npos) << text;
  std::ifstream in(out / "result.json");
  const auto j = nlohmann::json::parse(in);  // throws (fails) if not whole
  EXPECT_FALSE(j["complete"].get<bool>());
  EXPECT_EQ(j["stopped_by"].get<std::string>(), name);
  EXPECT_GE(j["evaluations"].get<int>(), 20);
  ASSERT_TRUE(j["error_m2"].is_number()) << j["error_m2"];
  EXPECT_TRUE(std::isfinite(j["error_m2"].get<double>()));
  EXPECT_LT(j["error_m2"].get<double>(), 1e-3);  // some evaluation found an equilibrium
  ASSERT_EQ(j["parameters"].size(), 2u);
  for (const auto& p : j["parameters"]) {
    ASSERT_TRUE(p["value"].is_number()) << p.dump();
    const double v = p["value"].get<double>();
    EXPECT_TRUE(std::isfinite(v)) << p.dump();
    EXPECT_GE(v, p["lower"].get<double>()) << p.dump();
    EXPECT_LE(v, p["upper"].get<double>()) << p.dump();
    EXPECT_FALSE(p["identifiable"].get<bool>()) << p.dump();
  }
  EXPECT_TRUE(std::filesystem::is_regular_file(out / "trace.csv"));
  for (const auto& e : std::filesystem::directory_iterator(out))
    EXPECT_NE(e.path().filename().string().front(), '.') << "left behind: " << e.path();
}

TEST(CalibrateCommand, SigintStopsWithTheBestPointSoFarAndExits130) {
  ExpectStopsCleanlyOn(SIGINT, "SIGINT");
}

TEST(CalibrateCommand, SigtermStopsWithTheBestPointSoFarAndExits143) {
  ExpectStopsCleanlyOn(SIGTERM, "SIGTERM");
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
