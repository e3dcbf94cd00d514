// The CalculiX example recordings (calibration/data/example-recordings): an independent FEM code's
// data, not this code's. Each full calibration takes minutes, so these run only with
// PLIANT_SLOW_TESTS=1 (docs/calibration.md has the figures they produce).
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>

#include "pliant/calibration/calibrate.h"

namespace pliant::calibration {
namespace {

const bool kPluginPath = setenv("PLIANT_PLUGIN_PATH", PLIANT_BINARY_DIR "/lib", 1) == 0;

struct Fit {
  CalibrationResult result;
  double e_truth = 0, nu_truth = 0;
};

Fit CalibrateExample(const std::string& name, bool quadratic = false) {
  if (std::getenv("PLIANT_SLOW_TESTS") == nullptr) return {};
  const std::string dir = std::string(PLIANT_DATA_DIR) + "/example-recordings/";
  std::ifstream in(dir + name + ".truth.json");
  const auto truth = nlohmann::json::parse(in);
  Fit f;
  f.e_truth = truth["material"]["E"];
  f.nu_truth = truth["material"]["nu"];
  Recording rec = LoadRecording(dir + name);
  CalibrationOptions o;
  f.result = quadratic ? CalibrateQuadratic(rec, o) : Calibrate(rec, o);
  return f;
}

#define SKIP_UNLESS_SLOW() \
  if (std::getenv("PLIANT_SLOW_TESTS") == nullptr) GTEST_SKIP() << "set PLIANT_SLOW_TESTS=1"

// Linear tetrahedra on the coarse mesh lock: the model is too stiff, so the fitted E is below
// the truth (measured -10 %) and nu far below it, with the residual still at the noise.
TEST(ExampleRecordings, ControlCylinderWithLinearElementsIsBiasedLowByLocking) {
  SKIP_UNLESS_SLOW();
  const Fit f = CalibrateExample("control-cylinder");
  const auto& p = f.result.parameters;
  EXPECT_LT(p[0].value, f.e_truth);
  EXPECT_GT(p[0].value, 0.8 * f.e_truth);
  EXPECT_LT(p[1].value, f.nu_truth - 0.05);
  EXPECT_GT(p[1].value, 0.15);
  // The residual is near the depth noise: the model explains the data.
  EXPECT_LT(f.result.rms_residual, 2.0 * f.result.noise_sigma);
  for (const auto& fr : f.result.frames) EXPECT_EQ(fr.solver_status, "converged");
}

// Quadratic tetrahedra on the recording's own coarse mesh (CalibrateQuadratic: the linear fit,
// then one quadratic start from it): both targets. Measured E -1.9 %, nu -0.039, 150 s.
TEST(ExampleRecordings, ControlCylinderWithQuadraticElementsMeetsBothTargets) {
  SKIP_UNLESS_SLOW();
  const Fit f = CalibrateExample("control-cylinder", /*quadratic=*/true);
  const auto& p = f.result.parameters;
  EXPECT_NEAR(p[0].value / f.e_truth, 1.0, 0.05);
  EXPECT_NEAR(p[1].value, f.nu_truth, 0.05);
  EXPECT_LT(f.result.rms_residual, 1.2 * f.result.noise_sigma);
  for (const auto& fr : f.result.frames) EXPECT_EQ(fr.solver_status, "converged");
}

TEST(ExampleRecordings, PatchCylinderRunsAndIsBiasedOnlyMildly) {
  SKIP_UNLESS_SLOW();
  const Fit f = CalibrateExample("patch-cylinder");
  EXPECT_NEAR(f.result.parameters[0].value / f.e_truth, 1.0, 0.15);
  EXPECT_LT(std::abs(f.result.parameters[1].value - f.nu_truth), 0.1);
}

TEST(ExampleRecordings, GravityBoxRunsAndFlagsWhatItCannotExplain) {
  SKIP_UNLESS_SLOW();
  // The object's own weight (not in the press model) sags the rest scan by 4 mm: the fit is
  // biased (E about 30 % low) and the uncertainty analysis must not claim a tight result.
  const Fit f = CalibrateExample("gravity-box");
  EXPECT_LT(f.result.parameters[0].value, f.e_truth);
  bool flagged = false;
  for (const auto& p : f.result.parameters) flagged = flagged || !p.identifiable || p.at_bound;
  EXPECT_TRUE(flagged);
}

}  // namespace
}  // namespace pliant::calibration
