// Animation loops: order, exact time bookkeeping over many steps, reset, threads, failures.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "pliant/core/animation_loops.h"
#include "pliant/core/scene.h"
#include "test_components.h"

namespace pliant::core {
namespace {

using testing::Recorder;

class AnimationLoopTest : public ::testing::Test {
 protected:
  void SetUp() override { testing::RegisterTestComponents(); }
};

TEST_F(AnimationLoopTest, DefaultLoopTimesAreStepTimesDt) {
  auto scene = Scene::LoadString("<Node dt='0.1'><Recorder name='r'/></Node>");
  for (int i = 0; i < 1000; ++i) ASSERT_TRUE(scene->Step().ok);
  const auto& times = scene->Find<Recorder>("r")->times();
  ASSERT_EQ(times.size(), 1000u);
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(times[i], i * 0.1);  // bitwise: n * dt, no sum
  EXPECT_EQ(scene->time(), 1000 * 0.1);
  EXPECT_EQ(scene->root()->time(), 1000 * 0.1);
}

TEST_F(AnimationLoopTest, MultiRateTicksExactlyOver10000Steps) {
  auto scene = Scene::LoadString(R"(
<Node>
  <MultiRateAnimationLoop subloops="fem control" rates="50 600"/>
  <Node name="fem"><Recorder name="r"/></Node>
  <Node name="control"><Recorder name="r" input="@../fem/r.value"/></Node>
</Node>)");
  const int steps = 10000;
  for (int i = 0; i < steps; ++i) ASSERT_TRUE(scene->Step().ok);
  const auto* fem = scene->Find<Recorder>("fem/r");
  const auto* control = scene->Find<Recorder>("control/r");
  const double dt = 1.0 / 600.0;
  // 10000 fast ticks; the slow loop ticks at 0, 12, 24, ... 9996: 834 ticks.
  ASSERT_EQ(control->count(), steps);
  ASSERT_EQ(fem->count(), 834);
  for (int k = 0; k < fem->count(); ++k) {
    ASSERT_EQ(fem->times()[k], static_cast<double>(12 * k) * dt) << k;
    ASSERT_EQ(fem->dts()[k], 12 * dt);
  }
  for (int n = 0; n < steps; ++n) ASSERT_EQ(control->times()[n], n * dt);
  // The slow loop's last tick covers [9996, 10008) ticks: its node time is its end, exactly.
  EXPECT_EQ(scene->Find<Node>("fem")->time(), 10008 * dt);
  EXPECT_EQ(scene->time(), steps * dt);
  EXPECT_NEAR(scene->time(), steps / 600.0, 1e-12);
  // Accumulating dt, as SOFA's multi-step loop does, would have drifted measurably.
  double accumulated = 0;
  for (int n = 0; n < steps; ++n) accumulated += dt;
  EXPECT_NE(accumulated, steps * dt);
}

TEST_F(AnimationLoopTest, FastLoopSeesTheSlowLoopsLatestResult) {
  auto scene = Scene::LoadString(R"(
<Node>
  <MultiRateAnimationLoop subloops="slow fast" rates="100 400"/>
  <Node name="slow"><Recorder name="r"/></Node>
  <Node name="fast"><Recorder name="r" input="@../slow/r.value"/></Node>
</Node>)");
  std::vector<double> slow_values;
  for (int i = 0; i < 40; ++i) {
    scene->Step();
    if (i % 4 == 0) slow_values.push_back(scene->Find<Recorder>("slow/r")->value());
  }
  const auto& seen = scene->Find<Recorder>("fast/r")->seen();
  for (int n = 0; n < 40; ++n) ASSERT_EQ(seen[n], slow_values[n / 4]) << n;
}

TEST_F(AnimationLoopTest, ResetReproducesTheSameRunBitwise) {
  auto scene = Scene::LoadString(R"(
<Node>
  <MultiRateAnimationLoop subloops="a b" rates="30 90"/>
  <Node name="a"><Recorder name="r" value="0.123"/></Node>
  <Node name="b"><Recorder name="r" input="@../a/r.value"/></Node>
</Node>)");
  for (int i = 0; i < 500; ++i) scene->Step();
  const auto first = scene->Find<Recorder>("b/r")->seen();
  const double value = scene->Find<Recorder>("a/r")->value();
  scene->Reset();
  EXPECT_EQ(scene->time(), 0.0);
  EXPECT_EQ(scene->Find<Recorder>("a/r")->value(), 0.123);
  EXPECT_TRUE(scene->Find<Recorder>("b/r")->seen().empty());
  for (int i = 0; i < 500; ++i) scene->Step();
  EXPECT_EQ(scene->Find<Recorder>("b/r")->seen(), first);
  EXPECT_EQ(scene->Find<Recorder>("a/r")->value(), value);
}

TEST_F(AnimationLoopTest, InvalidComponentIsReportedAndSkipped) {
  auto scene = Scene::LoadString("<Node><FailAt name='f' step='2'/><Recorder name='r'/></Node>");
  EXPECT_TRUE(scene->Step().ok);
  EXPECT_TRUE(scene->Step().ok);
  StepStatus s = scene->Step();
  ASSERT_FALSE(s.ok);
  ASSERT_EQ(s.invalid.size(), 1u);
  EXPECT_EQ(s.invalid[0]->path(), "/f");
  EXPECT_EQ(s.invalid[0]->state_message(), "diverged (on purpose)");
  scene->Reset();
  EXPECT_TRUE(scene->InvalidComponents().empty());
}

TEST_F(AnimationLoopTest, RatesThatDoNotDivideAreRefused) {
  auto scene = Scene::LoadString(
      "<Node>\n<MultiRateAnimationLoop subloops='a b' rates='70 600'/><Node name='a'/>"
      "<Node name='b'/></Node>", "s.xml");
  try {
    scene->Init();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(),
                 "s.xml:2: error: MultiRateAnimationLoop '/MultiRateAnimationLoop': rate 70 Hz "
                 "of sub-loop 'a' does not divide the fastest rate 600 Hz (their ratio must be "
                 "a whole number)");
  }
  auto nested = Scene::LoadString(
      "<Node><MultiRateAnimationLoop subloops='a a/b' rates='10 20'/><Node name='a'>"
      "<Node name='b'/></Node></Node>");
  EXPECT_THROW(nested->Init(), InputError);
  auto mismatch = Scene::LoadString(
      "<Node dt='0.01'><MultiRateAnimationLoop subloops='a' rates='10'/><Node name='a'/></Node>");
  EXPECT_THROW(mismatch->Init(), InputError);
}

TEST_F(AnimationLoopTest, ThreadedFastLoopRunsBesideTheSlowOne) {
  auto scene = Scene::LoadString(R"(
<Node>
  <MultiRateAnimationLoop name="loop" subloops="slow fast" rates="100 1000" threaded="true"
                          pacing="free"/>
  <Node name="slow"><Recorder name="r"/></Node>
  <Node name="fast"><Recorder name="r"/></Node>
</Node>)");
  for (int i = 0; i < 50; ++i) scene->Step();
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  scene->loop().Stop();
  auto* loop = scene->Find<MultiRateAnimationLoop>("loop");
  EXPECT_EQ(loop->tickCounts()[0], 5);
  const int fast = scene->Find<Recorder>("fast/r")->count();
  EXPECT_GT(fast, 10);  // it ran on its own, far more often than the main thread stepped
  EXPECT_EQ(loop->tickCounts()[1], fast);
  EXPECT_GT(loop->achievedRates()[1], 0.0);
  // Its times are still exact multiples of its period.
  const auto& t = scene->Find<Recorder>("fast/r")->times();
  for (int k = 0; k < fast; ++k) ASSERT_EQ(t[k], k * 0.001);
}

TEST_F(AnimationLoopTest, ThreadedModeRefusesFieldLinksAcrossThreads) {
  auto scene = Scene::LoadString(R"(
<Node>
  <MultiRateAnimationLoop subloops="slow fast" rates="100 1000" threaded="true"/>
  <Node name="slow"><Recorder name="r"/></Node>
  <Node name="fast"><Recorder name="r" input="@../slow/r.value"/></Node>
</Node>)");
  EXPECT_THROW(scene->Init(), InputError);
}

}  // namespace
}  // namespace pliant::core
