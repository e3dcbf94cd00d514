#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "pliant/core/scene.h"
#include "pliant/core/state_io.h"
#include "test_components.h"

namespace pliant::core {
namespace {

namespace fs = std::filesystem;

StateDump Sample() {
  StateDump d;
  d.scene = "s.xml";
  d.frames.push_back({10, 0.1, {{"/a/state", {{1.0 / 3, 2, 3}, {4, 5, 6}}}, {"/b", {{0, 0, 1e-17}}}}});
  d.frames.push_back({20, 0.2, {{"/a/state", {{1, 2, 3.5}, {4, 5, 6}}}, {"/b", {{0, 0, 0}}}}});
  return d;
}

TEST(StateIoTest, JsonAndCsvRoundTripExactly) {
  for (const char* ext : {".json", ".csv"}) {
    const std::string path = (fs::path(::testing::TempDir()) / (std::string("dump") + ext)).string();
    WriteStateDump(Sample(), path);
    const StateDump back = ReadStateDump(path);
    const StateComparison c = CompareStates(Sample(), back);
    EXPECT_TRUE(c.mismatches.empty()) << ext;
    EXPECT_EQ(c.dofs, 18);
    EXPECT_EQ(c.max_abs, 0.0) << ext;
  }
}

TEST(StateIoTest, ComparisonReportsLargestAndRms) {
  StateDump cur = Sample();
  cur.frames[1].states["/a/state"][1].y() += 0.3;
  cur.frames[0].states["/b"][0].x() -= 0.1;
  const StateComparison c = CompareStates(Sample(), cur);
  EXPECT_NEAR(c.max_abs, 0.3, 1e-15);
  EXPECT_EQ(c.worst, "step 20 /a/state[1].y");
  EXPECT_NEAR(c.rms, std::sqrt((0.09 + 0.01) / 18), 1e-15);
  cur.frames[1].states.erase("/b");
  cur.frames.erase(cur.frames.begin());
  const StateComparison m = CompareStates(Sample(), cur);
  ASSERT_EQ(m.mismatches.size(), 2u);
  EXPECT_EQ(m.mismatches[0], "step 10 is missing from the current dump");
  EXPECT_EQ(m.mismatches[1], "step 20: state '/b' is missing");
}

TEST(StateIoTest, MalformedFilesNameFileAndLine) {
  const std::string path = (fs::path(::testing::TempDir()) / "bad.csv").string();
  std::ofstream(path) << "step,time,component,index,x,y,z\n1,0.1,/a,0,1,2,3\n1,0.1,/a,1,1,x,3\n";
  try {
    ReadStateDump(path);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), path + ":3: error: column 6: cannot parse 'x' as a number");
  }
  const std::string json = (fs::path(::testing::TempDir()) / "bad.json").string();
  std::ofstream(json) << "{\"format\": \"other\"}";
  EXPECT_THROW(ReadStateDump(json), InputError);
  EXPECT_THROW(ReadStateDump("/nonexistent.json"), InputError);
  EXPECT_THROW(WriteStateDump(Sample(), "/tmp/x.txt"), InputError);
}

// A number literal beyond double's range makes the JSON parser throw out_of_range, not
// parse_error; the reader refuses it as bad input instead of terminating (found by
// state_json_fuzz).
TEST(StateIoTest, NumberOutOfRangeIsBadInput) {
  const std::string json = (fs::path(::testing::TempDir()) / "overflow.json").string();
  std::ofstream(json) << "{\"format\": \"pliant-state-v1\", \"frames\": [{\"step\": 1, "
                         "\"time\": 0.1, \"states\": {\"/a\": [[0.05729e9348, 0, 0]]}}]}";
  try {
    ReadStateDump(json);
    FAIL() << "an out-of-range number was accepted";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind(json + ": error: a number is out of range: ", 0), 0u) << what;
    EXPECT_NE(what.find("0.05729e9348"), std::string::npos) << what;
  }
}

TEST(StateIoTest, CaptureTakesEveryStateContainer) {
  testing::RegisterTestComponents();
  auto scene = Scene::LoadString("<Node><Recorder name='a'/><Node name='n'><Recorder name='b'/>"
                                 "</Node><FailAt name='f' step='100'/></Node>");
  scene->Step();
  const StateFrame f = CaptureState(*scene);
  EXPECT_EQ(f.step, 1);
  ASSERT_EQ(f.states.size(), 2u);
  EXPECT_EQ(f.states.at("/n/b")[0].y(), 1.0);  // count
}

}  // namespace
}  // namespace pliant::core
