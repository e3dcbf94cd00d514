// The example plugin, loaded the way a user loads it (RequiredPlugin), checked against the
// analytic solution of the damped oscillator.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>

#include "pliant/core/scene.h"

namespace {

using pliant::core::Scene;

class HarmonicOscillatorTest : public ::testing::Test {
 protected:
  void SetUp() override { setenv("PLIANT_PLUGIN_PATH", EXAMPLE_PLUGIN_DIR, 1); }

  // One point released from x0 = 0.1 m at rest; returns x after t = 1 s.
  static double RunToOneSecond(double dt, double k, double c) {
    auto scene = Scene::LoadString(
        "<Node dt='" + std::to_string(dt) + "'>"
        "  <RequiredPlugin name='example'/>"
        "  <HarmonicOscillator name='osc' restPositions='0 0 0' positions='0.1 0 0'"
        "      mass='2' stiffness='" + std::to_string(k) + "' damping='" + std::to_string(c) + "'/>"
        "</Node>");
    scene->Init();
    const int steps = static_cast<int>(std::lround(1.0 / dt));
    for (int i = 0; i < steps; ++i) EXPECT_TRUE(scene->Step().ok);
    return std::stod(scene->FindField("osc.positions")->ValueString());
  }

  // Analytic underdamped response: x = x0 e^{-zeta w t} (cos wd t + zeta w / wd sin wd t).
  static double Analytic(double t, double m, double k, double c) {
    const double w = std::sqrt(k / m), zeta = c / (2 * std::sqrt(k * m));
    const double wd = w * std::sqrt(1 - zeta * zeta);
    return 0.1 * std::exp(-zeta * w * t) * (std::cos(wd * t) + zeta * w / wd * std::sin(wd * t));
  }
};

TEST_F(HarmonicOscillatorTest, MatchesAnalyticSolutionWithSecondOrderConvergence) {
  const double k = 50.0, c = 1.5, m = 2.0;
  const double exact = Analytic(1.0, m, k, c);
  const double e1 = std::abs(RunToOneSecond(0.01, k, c) - exact);
  const double e2 = std::abs(RunToOneSecond(0.005, k, c) - exact);
  EXPECT_LT(e1, 2e-4);
  // Implicit midpoint is second order: halving dt divides the error by about 4.
  EXPECT_NEAR(e1 / e2, 4.0, 0.3);
}

TEST_F(HarmonicOscillatorTest, ConservesEnergyWithoutDamping) {
  auto scene = Scene::LoadString(
      "<Node dt='0.05'><RequiredPlugin name='example'/>"
      "<HarmonicOscillator name='osc' restPositions='0 0 0  1 1 1' positions='0.1 0 0  1 1.2 1'"
      " stiffness='30'/></Node>");
  scene->Init();
  const double e0 = std::stod(scene->FindField("osc.energy")->ValueString());
  for (int i = 0; i < 2000; ++i) scene->Step();
  const double e1 = std::stod(scene->FindField("osc.energy")->ValueString());
  EXPECT_NEAR(e0, 0.5 * 30 * (0.01 + 0.04), 1e-12);
  EXPECT_NEAR(e1, e0, 1e-10 * e0);
}

TEST_F(HarmonicOscillatorTest, GravityShiftsTheEquilibriumByMgOverK) {
  auto scene = Scene::LoadString(
      "<Node dt='0.01' gravity='0 0 -9.81'><RequiredPlugin name='example'/>"
      "<HarmonicOscillator name='osc' restPositions='0 0 0' mass='0.5' stiffness='20'"
      " damping='5' useGravity='true'/></Node>");
  scene->Init();
  for (int i = 0; i < 3000; ++i) scene->Step();
  const auto* f = scene->FindField("osc.positions");
  Eigen::Vector3d x;
  ASSERT_TRUE(pliant::core::FieldTraits<Eigen::Vector3d>::Parse(f->ValueString(), &x).empty());
  EXPECT_NEAR(x.z(), -0.5 * 9.81 / 20, 1e-9);
}

TEST_F(HarmonicOscillatorTest, MismatchedSizesAreAnInputError) {
  auto scene = Scene::LoadString(
      "<Node><RequiredPlugin name='example'/>\n"
      "<HarmonicOscillator name='osc' restPositions='0 0 0' positions='0 0 0 1 1 1'/></Node>",
      "bad.xml");
  try {
    scene->Init();
    FAIL() << "expected an error";
  } catch (const pliant::core::InputError& e) {
    EXPECT_STREQ(e.what(),
                 "bad.xml:2: error: HarmonicOscillator '/osc': positions has 2 points but "
                 "restPositions 1");
  }
}

}  // namespace
