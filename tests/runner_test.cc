// The `pliant` program as a user runs it: exit codes, flags, dumps, comparisons, listings.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <vector>

namespace {

namespace fs = std::filesystem;

struct Result {
  int code = -1;
  std::string output;  // stdout and stderr
};

// Runs pliant with `args`; the output holds stdout, and stderr too unless `stdout_only`. `env`
// is prefixed to the command (e.g. "VAR=value ").
Result Pliant(const std::string& args, bool stdout_only = false, const std::string& env = "") {
  const std::string command = env + "PLIANT_PLUGIN_PATH=" PLIANT_TEST_PLUGIN_DIR " "
                              PLIANT_EXECUTABLE " " + args +
                              (stdout_only ? " 2>/dev/null" : " 2>&1");
  Result r;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return r;
  std::array<char, 4096> buffer;
  while (std::size_t n = fread(buffer.data(), 1, buffer.size(), pipe)) r.output.append(buffer.data(), n);
  const int status = pclose(pipe);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

class RunnerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(::testing::TempDir()) /
           ("pliant_runner_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    Write("osc.xml", R"(<Node dt="0.01">
  <RequiredPlugin name="example"/>
  <HarmonicOscillator name="osc" restPositions="0 0 0  1 0 0" positions="0.1 0 0  1 0.2 0"
                      stiffness="40" damping="0.2"/>
</Node>
)");
  }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  void Write(const std::string& name, const std::string& text) const {
    std::ofstream(dir_ / name) << text;
  }
  fs::path dir_;
};

TEST_F(RunnerTest, RunsAScene) {
  const Result r = Pliant("run " + Path("osc.xml") + " --steps 50");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("50 steps, t = 0.5 s"), std::string::npos) << r.output;
}

TEST_F(RunnerTest, UntilComputesTheStepCount) {
  const Result r = Pliant("run " + Path("osc.xml") + " --until 0.25 --dt 0.005");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("50 steps, t = 0.25 s"), std::string::npos) << r.output;
}

TEST_F(RunnerTest, DumpThenCompareState) {
  ASSERT_EQ(Pliant("run " + Path("osc.xml") + " --steps 40 -q --dump-state " + Path("a.json") +
                   " --dump-every 10").code, 0);
  ASSERT_EQ(Pliant("run " + Path("osc.xml") + " --steps 40 -q --dump-state " + Path("b.csv") +
                   " --dump-every 10").code, 0);
  std::ifstream in(Path("a.json"));
  const auto j = nlohmann::json::parse(in);
  ASSERT_EQ(j["frames"].size(), 4u);
  EXPECT_EQ(j["frames"][3]["step"], 40);
  EXPECT_EQ(j["frames"][0]["states"]["/osc"].size(), 2u);
  // JSON and CSV of the same run agree exactly.
  Result same = Pliant("compare-state " + Path("a.json") + " " + Path("b.csv") + " --tol 0");
  EXPECT_EQ(same.code, 0) << same.output;
  EXPECT_NE(same.output.find("max |diff| = 0"), std::string::npos) << same.output;
  // A changed parameter moves the state: over tolerance, exit 1, and where it differs most.
  ASSERT_EQ(Pliant("run " + Path("osc.xml") + " --steps 40 -q --set osc.stiffness=41 "
                   "--dump-state " + Path("c.json") + " --dump-every 10").code, 0);
  Result differ = Pliant("compare-state " + Path("a.json") + " " + Path("c.json") + " --tol 1e-6");
  EXPECT_EQ(differ.code, 1) << differ.output;
  EXPECT_NE(differ.output.find("FAILED: max |diff|"), std::string::npos) << differ.output;
  EXPECT_EQ(Pliant("compare-state " + Path("a.json") + " " + Path("c.json") + " --tol 1").code, 0);
}

TEST_F(RunnerTest, BadSceneExitsWithTwoAndFileLine) {
  Write("bad.xml", "<Node>\n  <RequiredPlugin name='example'/>\n  <HarmonicOscilator/>\n</Node>\n");
  const Result r = Pliant("run " + Path("bad.xml") + " --steps 1");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("bad.xml:3: error: unknown component <HarmonicOscilator> in node '/'; "
                          "did you mean 'HarmonicOscillator'?"),
            std::string::npos)
      << r.output;
  EXPECT_EQ(Pliant("run " + Path("missing.xml")).code, 2);
}

TEST_F(RunnerTest, BadFlagsExitWithTwo) {
  EXPECT_EQ(Pliant("run " + Path("osc.xml") + " --steps many").code, 2);
  EXPECT_EQ(Pliant("run " + Path("osc.xml") + " --frobnicate").code, 2);
  EXPECT_EQ(Pliant("run " + Path("osc.xml") + " --steps 1 --until 1").code, 2);
  EXPECT_EQ(Pliant("").code, 2);
  const Result set = Pliant("run " + Path("osc.xml") + " --steps 1 --set osc.stiffness=-1");
  EXPECT_EQ(set.code, 2);
  EXPECT_NE(set.output.find("--set: error: 'osc.stiffness=-1': HarmonicOscillator '/osc': field "
                            "'stiffness': value out of range: -1 must be >= 0"),
            std::string::npos)
      << set.output;
  const Result nofield = Pliant("run " + Path("osc.xml") + " --set osc.stifness=1");
  EXPECT_EQ(nofield.code, 2);
  EXPECT_NE(nofield.output.find("has no field 'stifness'"), std::string::npos) << nofield.output;
  EXPECT_EQ(Pliant("run " + Path("osc.xml") + " --set nonsense").code, 2);
  EXPECT_EQ(Pliant("run " + Path("osc.xml") + " --steps 2 --dump-state " + Path("x.txt")).code, 2);
  const Result camera = Pliant("run " + Path("osc.xml") + " --camera cam");
  EXPECT_EQ(camera.code, 2);
  EXPECT_NE(camera.output.find("--camera: error: --camera and --size need --snapshot"),
            std::string::npos) << camera.output;
  const Result size = Pliant("run " + Path("osc.xml") + " --snapshot a.png --size 640by480");
  EXPECT_EQ(size.code, 2);
  EXPECT_NE(size.output.find("--size: error: '640by480' is not WxH"), std::string::npos)
      << size.output;
  EXPECT_EQ(Pliant("run " + Path("osc.xml") + " --snapshot-every 5").code, 2);
}

TEST_F(RunnerTest, BadNumbersNameTheFlagAndTheValue) {
  struct Case {
    std::string args, message;
  };
  const std::string osc = Path("osc.xml");
  const std::vector<Case> cases = {
      {"run " + osc + " --steps abc", "--steps: error: 'abc' is not a whole number"},
      {"run " + osc + " --steps 2.5", "--steps: error: '2.5' is not a whole number"},
      {"run " + osc + " --steps -3", "--steps: error: '-3' must be >= 0"},
      {"run " + osc + " --steps 99999999999999999999",
       "--steps: error: '99999999999999999999' is out of range (-9223372036854775808 to "
       "9223372036854775807)"},
      {"run " + osc + " --until -1", "--until: error: '-1' must be >= 0"},
      {"run " + osc + " --until 1x", "--until: error: '1x' is not a number"},
      {"run " + osc + " --dt 0", "--dt: error: '0' must be > 0"},
      {"run " + osc + " --dt nan", "--dt: error: 'nan' is not a number"},
      {"run " + osc + " --dt inf", "--dt: error: 'inf' is not a finite number"},
      {"run " + osc + " --dt 1e999", "--dt: error: '1e999' is out of range"},
      {"run " + osc + " --dump-every x", "--dump-every: error: 'x' is not a whole number"},
      {"run " + osc + " --snapshot-every 0", "--snapshot-every: error: '0' must be > 0"},
      {"compare-state a.json b.json --tol -1", "--tol: error: '-1' must be >= 0"},
      {"render s.json --scene " + osc + " --step last",
       "--step: error: 'last' is not a whole number"},
  };
  std::vector<Case> all = cases;
  if (Pliant("calibrate --help").code == 0) {
    for (const char* flag : {"--starts", "--max-evals", "--refine", "--subdivide",
                             "--element-order", "--threads"})
      all.push_back({std::string("calibrate rec ") + flag + " abc",
                     std::string(flag) + ": error: 'abc' is not a whole number"});
    for (const char* flag : {"--alpha", "--xtol", "--ftol", "--merge-radius", "--basin-radius",
                             "--voxel"})
      all.push_back({std::string("calibrate rec ") + flag + " abc",
                     std::string(flag) + ": error: 'abc' is not a number"});
    all.push_back({"calibrate rec --starts 0", "--starts: error: '0' must be in [1, 50]"});
    all.push_back({"calibrate rec --xtol 1", "--xtol: error: '1' must be in (0, 1)"});
  }
  if (Pliant("synth --help").code == 0) {
    for (const char* flag : {"--seed", "--frames", "--element-order"})
      all.push_back({std::string("synth --out x ") + flag + " abc",
                     std::string(flag) + ": error: 'abc' is not a whole number"});
    for (const char* flag : {"--E", "--nu", "--noise", "--force", "--element-size",
                             "--quantisation", "--outliers", "--density", "--distance",
                             "--misregistration-mm", "--misregistration-deg"})
      all.push_back({std::string("synth --out x ") + flag + " abc",
                     std::string(flag) + ": error: 'abc' is not a number"});
    all.push_back({"synth --out x --seed -5", "--seed: error: '-5' must be in [0, 4294967295]"});
  }
  for (const Case& c : all) {
    const Result r = Pliant(c.args);
    EXPECT_EQ(r.code, 2) << c.args << "\n" << r.output;
    EXPECT_EQ(r.output, c.message + "\n") << c.args;
  }
  // A leading zero is decimal, not octal: 010 steps are ten.
  const Result ten = Pliant("run " + osc + " --steps 010 --dt 0.01");
  EXPECT_NE(ten.output.find("10 steps, t = 0.1 s"), std::string::npos) << ten.output;
}

// A scene that names its plugin by file path; the marker plugin's constructor writes the file
// PLIANT_TEST_PLUGIN_MARKER names when its library is opened.
TEST_F(RunnerTest, AScenePluginPathRunsNoCodeUnlessAllowed) {
  const std::string library = PLIANT_TEST_PLUGIN_DIR "/libtestplugin_marker.so";
  Write("lab.xml", "<Node dt='0.01'>\n  <RequiredPlugin name='" + library +
                       "'/>\n  <MarkerThing name='m'/>\n</Node>\n");
  const std::string marker = Path("constructor-ran");
  const std::string env = "PLIANT_TEST_PLUGIN_MARKER=" + marker + " ";
  const Result refused = Pliant("run " + Path("lab.xml") + " --steps 1", false, env);
  EXPECT_EQ(refused.code, 2) << refused.output;
  EXPECT_NE(refused.output.find("lab.xml:2: error: RequiredPlugin: name = '" + library +
                                "' is a file path; a scene names a plugin by its name"),
            std::string::npos)
      << refused.output;
  EXPECT_NE(refused.output.find("Write name='testplugin_marker' and add " PLIANT_TEST_PLUGIN_DIR
                                " to PLIANT_PLUGIN_PATH, or, if you trust this scene, allow "
                                "plugin paths with --allow-plugin-path or "
                                "PLIANT_ALLOW_PLUGIN_PATHS=1"),
            std::string::npos)
      << refused.output;
  EXPECT_FALSE(fs::exists(marker)) << "the library's constructor ran";
  // render loads scenes too, and refuses the same way.
  ASSERT_EQ(Pliant("run " + Path("osc.xml") + " --steps 1 -q --dump-state " + Path("s.json")).code,
            0);
  const Result render = Pliant("render " + Path("s.json") + " --scene " + Path("lab.xml") +
                                   " -o " + Path("r.png"),
                               false, env);
  EXPECT_EQ(render.code, 2) << render.output;
  EXPECT_NE(render.output.find("lab.xml:2: error: RequiredPlugin: name = '"), std::string::npos)
      << render.output;
  EXPECT_FALSE(fs::exists(marker));

  const Result flag = Pliant("run " + Path("lab.xml") + " --steps 1 --allow-plugin-path", false, env);
  EXPECT_EQ(flag.code, 0) << flag.output;
  EXPECT_TRUE(fs::exists(marker));
  fs::remove(marker);
  const Result variable = Pliant("run " + Path("lab.xml") + " --steps 1", false,
                                 env + "PLIANT_ALLOW_PLUGIN_PATHS=1 ");
  EXPECT_EQ(variable.code, 0) << variable.output;
  EXPECT_TRUE(fs::exists(marker));
  fs::remove(marker);
  // By name, from the search path, it needs no permission.
  Write("named.xml", "<Node dt='0.01'>\n  <RequiredPlugin name='testplugin_marker'/>\n"
                     "  <MarkerThing name='m'/>\n</Node>\n");
  const Result named = Pliant("run " + Path("named.xml") + " --steps 1", false, env);
  EXPECT_EQ(named.code, 0) << named.output;
  EXPECT_TRUE(fs::exists(marker));
}

TEST_F(RunnerTest, AnUnclosedSceneNamesTheElementLeftOpen) {
  Write("open.xml", "<Node dt='0.01'>\n  <RequiredPlugin name='example'/>\n"
                    "  <Node name='child'>\n");
  const Result r = Pliant("run " + Path("open.xml") + " --steps 1");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("open.xml:3: error: XML syntax error: <Node> opened at line 3, column 3 "
                          "is never closed (nor is <Node> opened at line 1, column 1): the file "
                          "ends at line 4"),
            std::string::npos)
      << r.output;
}

TEST_F(RunnerTest, SimulationFailureExitsWithThreeAndNamesTheComponent) {
  Write("fail.xml", "<Node>\n<RequiredPlugin name='testplugin_good'/>\n"
                    "<FailingSolver name='newton' failAtStep='4'/>\n</Node>\n");
  const Result r = Pliant("run " + Path("fail.xml") + " --steps 100");
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("simulation failed at step 5"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("fail.xml:3: error: FailingSolver '/newton' is invalid: Newton "
                          "iterations diverged (test)"),
            std::string::npos)
      << r.output;
}

// Width and height from a PNG's IHDR chunk (bytes 16..23, big-endian).
std::pair<int, int> PngSize(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  unsigned char b[24] = {};
  in.read(reinterpret_cast<char*>(b), 24);
  auto be = [&](int i) { return (b[i] << 24) | (b[i + 1] << 16) | (b[i + 2] << 8) | b[i + 3]; };
  return {be(16), be(20)};
}

TEST_F(RunnerTest, SnapshotsThroughTheRenderPlugin) {
  Write("snap.xml", R"(<Node dt="0.01">
  <RequiredPlugin name="example"/>
  <RequiredPlugin name="render"/>
  <Camera name="cam" width="320" height="240" position="0.1 -0.6 0.2" lookAt="0.1 0 0"/>
  <HarmonicOscillator name="osc" restPositions="0 0 0  0.2 0 0" positions="0 0 0.05  0.2 0 0"/>
  <VisualPoints state="@osc" pointSize="8"/>
</Node>
)");
  const Result last = Pliant("run " + Path("snap.xml") + " --steps 4 -q --snapshot " + Path("a.png"));
  ASSERT_EQ(last.code, 0) << last.output;
  EXPECT_EQ(PngSize(Path("a.png")), std::make_pair(320, 240));
  const Result every = Pliant("run " + Path("snap.xml") + " --steps 4 -q --snapshot-every 2 "
                              "--snapshot-dir " + Path("shots") + " --size 64x48 --camera cam");
  ASSERT_EQ(every.code, 0) << every.output;
  EXPECT_EQ(PngSize(Path("shots/step_000002.png")), std::make_pair(64, 48));
  EXPECT_TRUE(fs::exists(Path("shots/step_000004.png")));
  // A dumped state drawn again, without stepping: the same picture as the run's last step.
  ASSERT_EQ(Pliant("run " + Path("snap.xml") + " --steps 4 -q --dump-state " + Path("s.json")).code, 0);
  const Result render = Pliant("render " + Path("s.json") + " --scene " + Path("snap.xml") +
                               " -o " + Path("r.png"));
  ASSERT_EQ(render.code, 0) << render.output;
  EXPECT_EQ(PngSize(Path("r.png")), std::make_pair(320, 240));
  std::ifstream a(Path("a.png"), std::ios::binary), r(Path("r.png"), std::ios::binary);
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(a), {}),
            std::string(std::istreambuf_iterator<char>(r), {}));
  const Result wrong = Pliant("render " + Path("s.json") + " --scene " + Path("osc.xml"));
  EXPECT_EQ(wrong.code, 2);
  const Result nostep = Pliant("render " + Path("s.json") + " --scene " + Path("snap.xml") +
                               " --step 3 -o " + Path("x.png"));
  EXPECT_EQ(nostep.code, 2);
  EXPECT_NE(nostep.output.find("no frame for step 3"), std::string::npos) << nostep.output;
  const Result nocam = Pliant("run " + Path("osc.xml") + " --steps 1 --snapshot " + Path("b.png"));
  EXPECT_EQ(nocam.code, 2);
  EXPECT_NE(nocam.output.find("has no Camera"), std::string::npos) << nocam.output;
}

TEST_F(RunnerTest, TimersListPhasesAndComponents) {
  const Result r = Pliant("run " + Path("osc.xml") + " --steps 20 --timers");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.output.find("phase step/solve"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("/osc "), std::string::npos) << r.output;
}

TEST_F(RunnerTest, ComponentsListingShowsFieldsAndJson) {
  const Result list = Pliant("components");
  EXPECT_EQ(list.code, 0);
  EXPECT_NE(list.output.find("MultiRateAnimationLoop"), std::string::npos);
  EXPECT_NE(list.output.find("HarmonicOscillator"), std::string::npos);  // from a plugin
  const Result one = Pliant("components HarmonicOscillator");
  EXPECT_NE(one.output.find("stiffness"), std::string::npos);
  EXPECT_NE(one.output.find("N/m"), std::string::npos);
  const Result json = Pliant("components MultiRateAnimationLoop --json", true);
  ASSERT_EQ(json.code, 0);
  const auto j = nlohmann::json::parse(json.output);
  EXPECT_EQ(j["name"], "MultiRateAnimationLoop");
  EXPECT_EQ(j["plugin"], "core");
  bool found = false;
  for (const auto& f : j["fields"]) {
    if (f["name"] == "rates") {
      found = true;
      EXPECT_EQ(f["units"], "Hz");
      EXPECT_EQ(f["type"], "vector<double>");
    }
  }
  EXPECT_TRUE(found);
  const Result unknown = Pliant("components MultiRateAnimatonLoop");
  EXPECT_EQ(unknown.code, 2);
  EXPECT_NE(unknown.output.find("did you mean"), std::string::npos);
}

}  // namespace
