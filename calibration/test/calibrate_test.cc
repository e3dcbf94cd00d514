// The whole calibration on a recording made from the same template (known E, nu, a rigid
// misregistration of the clouds, dense samples of the visible surface): exact recovery; the
// refusal of a recording with nothing to fit; and the outputs.
#include "pliant/calibration/calibrate.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "pliant/calibration/synth.h"
#include "pliant/calibration/visibility.h"
#include "pliant/fem/mesh_io.h"
#include "pliant/fem/mesh_topology.h"
#include "pliant/fem/regular_grid.h"
#include "pliant/render/camera.h"
#include "pliant/render/image.h"
#include "pliant/render/image_io.h"

namespace pliant::calibration {
namespace {

const bool kPluginPath = setenv("PLIANT_PLUGIN_PATH", PLIANT_BINARY_DIR "/lib", 1) == 0;

struct Truth {
  double e = 8000, nu = 0.35;
  Eigen::Isometry3d misregistration = Eigen::Isometry3d::Identity();
  double noise = 0;  ///< m, isotropic Gaussian noise on every cloud point (seeded)
  unsigned seed = 7;
};

// A 6 x 5 x 5 cm box on the table, two loaded frames, seen from 0.5 m; simulated with
// quadratic tetrahedra if `quadratic` (the recording hands over the linear mesh still).
Recording MakeRecording(const std::filesystem::path& dir, const Truth& truth,
                        bool quadratic = false) {
  std::filesystem::create_directories(dir);
  Recording r;
  r.dir = dir;
  r.mesh = fem::MakeRegularGridTetMesh({7, 6, 6}, {-0.03, -0.025, 0}, {0.03, 0.025, 0.05});
  r.mesh_file = dir / "object.msh";
  fem::WriteGmshMesh(r.mesh, r.mesh_file);
  r.support = Support{};
  r.gravity = {0, 0, -9.81};
  CameraInfo cam;
  cam.width = 640;
  cam.height = 480;
  cam.fx = cam.fy = 525;
  cam.cx = 319.5;
  cam.cy = 239.5;
  const Eigen::Vector3d target(0, 0, 0.025);
  const Eigen::Vector3d eye =
      target + 0.5 * Eigen::Vector3d(std::cos(0.7) * 0.8, -std::cos(0.7) * 0.6, std::sin(0.7));
  cam.X_WC = render::Camera::LookAt({525, 525, 319.5, 239.5, 640, 480}, eye, target).X_WC();
  r.camera = cam;
  int node = 0;
  double best = 1e9;
  for (int i = 0; i < static_cast<int>(r.mesh.points.size()); ++i) {
    const double d = (r.mesh.points[i] - Eigen::Vector3d(0.01, 0.005, 0.05)).norm();
    if (d < best) best = d, node = i;
  }
  r.frames.resize(3);
  r.frames[0].name = "rest";
  for (int k = 1; k <= 2; ++k) {
    r.frames[k].name = "press-" + std::to_string(k);
    r.frames[k].time = 10.0 * k;
    PointLoad l;
    l.node = node;
    l.node_tag = node + 1;
    l.point = r.mesh.points[node];
    l.force = {0, 0, -0.6 * k};
    r.frames[k].loads = {l};
  }
  Recording model = r;
  CalibrationOptions model_options;
  if (quadratic) UseQuadraticElements(model, model_options);
  PressSimulation sim(model, {1, 2}, DefaultPressTemplate(), "press.xml", dir.string(),
                      DefaultFitParameters(), model_options.sets);
  Eigen::VectorXd v(2);
  v << truth.e, truth.nu;
  sim.SetParameters(v);
  const auto sims = sim.Simulate();
  const auto boundary = fem::SurfaceTriangles(model.mesh);
  VisibilityRenderer view(cam, cam.X_WC, boundary);
  for (int k = 0; k < 3; ++k) {
    const auto& x = k == 0 ? model.mesh.points : sims[k - 1].positions;
    Cloud c = SampleSurface(x, boundary, view.Visible(x), 20000, 11 + k);
    std::mt19937_64 rng(truth.seed + k);
    std::normal_distribution<double> gauss(0.0, 1.0);
    for (auto& p : c)
      p = truth.misregistration * p +
          truth.noise * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng));
    r.frames[k].cloud = std::move(c);
    r.frames[k].cloud_file = dir / (r.frames[k].name + ".ply");
  }
  return r;
}

TEST(Calibrate, RecoversTheParametersOfTheTemplateExactly) {
  Truth truth;
  truth.misregistration =
      Eigen::Translation3d(0.002, -0.001, 0.0015) *
      Eigen::AngleAxisd(1.0 * M_PI / 180, Eigen::Vector3d(1, 2, 0.5).normalized());
  const auto dir = std::filesystem::path(PLIANT_BINARY_DIR) / "calibration_test_tmp" / "exact";
  const Recording rec = MakeRecording(dir, truth);
  CalibrationOptions o;
  o.optimizer.starts = 1;
  o.optimizer.xtol_abs = 1e-6;
  o.optimizer.ftol_rel = 1e-12;
  o.optimizer.max_evaluations = 150;
  o.refine_alignment = AlignmentRefinementMode::kUnobserved;
  const CalibrationResult r = Calibrate(rec, o);
  ASSERT_EQ(r.parameters.size(), 2u);
  // The fit ends within E +0.05 %, nu +0.003, rms 7 um of the truth; what remains is the
  // ICP's alignment (checked below to 0.2 mm / 0.1 degree), not the metric, which vanishes at
  // the true surface (residuals.h).
  EXPECT_NEAR(r.parameters[0].value / truth.e, 1.0, 2e-3);
  EXPECT_NEAR(r.parameters[1].value, truth.nu, 0.006);
  // The misregistration was undone: T ~ M^-1.
  const Eigen::Isometry3d residual = r.cloud_to_model * truth.misregistration;
  EXPECT_LT(residual.translation().norm(), 2e-4);
  EXPECT_LT(Eigen::AngleAxisd(residual.rotation()).angle(), 0.1 * M_PI / 180);
  EXPECT_TRUE(r.icp.converged);
  // A box has no rigid motion its rest cloud leaves free: nothing for the refinement of the
  // unobserved motions on all frames to do (no refit).
  EXPECT_GT(r.alignment_spectrum.minCoeff(), o.unobserved_ratio);
  EXPECT_EQ(r.alignment_refinement_iterations, 0);
  // Noise-free samples: tiny noise, a residual far below a millimetre, identifiable.
  EXPECT_LT(r.noise_sigma, 2e-4);
  EXPECT_LT(std::sqrt(r.error), 3e-5);
  for (const auto& p : r.parameters) EXPECT_TRUE(p.identifiable) << p.note;
  ASSERT_EQ(r.frames.size(), 2u);
  for (const auto& f : r.frames) EXPECT_EQ(f.solver_status, "converged");
  // The trace has the paper's three curves, ordered, ending on the optimum.
  ASSERT_FALSE(r.optimizer.trace.empty());
  for (const auto& row : r.optimizer.trace) {
    EXPECT_LE(row.best, row.intermediate);
    EXPECT_LE(row.intermediate, row.worst);
  }
  EXPECT_NEAR(r.optimizer.trace.back().best, r.optimizer.value, 1e-18);

  // The profile along nu: least at the optimum, narrow (nu identifiable), and, the error being
  // smooth and near quadratic without noise, giving back the Hessian's statistical interval;
  // the modelled errors at the points beside the crossings are those of the equilibria there
  // to a tenth of their height above the optimum.
  const NuProfile& np = r.nu_profile;
  ASSERT_TRUE(np.computed);
  ASSERT_GE(np.points.size(), 3u);
  for (std::size_t k = 1; k < np.points.size(); ++k) {
    EXPECT_GT(np.points[k].nu, np.points[k - 1].nu);
    EXPECT_GE(np.points[k].error, np.optimum_error * (1 - 1e-9));
  }
  EXPECT_LT(np.low, r.parameters[1].value);
  EXPECT_GT(np.high, r.parameters[1].value);
  EXPECT_LT(np.extent(), kNuValleyWidth);
  const double hessian_width = 2 * 1.96 * r.parameters[1].sigma_statistical;
  EXPECT_GT(np.extent(), 0.7 * hessian_width);
  EXPECT_LT(np.extent(), 1.4 * hessian_width);
  EXPECT_FALSE(np.low_open || np.high_open);
  ASSERT_FALSE(np.checks.empty());
  for (const auto& c : np.checks)
    EXPECT_NEAR(c.real_error, c.model_error, 0.1 * (c.real_error - np.optimum_error));
  EXPECT_TRUE(r.parameters[1].profiled);
  EXPECT_NEAR(r.parameters[1].profile_low, np.low, 1e-15);
  EXPECT_LE(r.parameters[1].interval_low, np.low);
  EXPECT_GE(r.parameters[1].interval_high, np.high);
  EXPECT_LT(r.parameters[0].profile_low, r.parameters[0].value);
  EXPECT_GT(r.parameters[0].profile_high, r.parameters[0].value);

  // Outputs.
  const auto out = dir / "out";
  WriteCalibrationOutputs(rec, o, r, out, true);
  for (const char* f : {"result.json", "trace.csv", "convergence.png", "calibrated.xml",
                        "frame-press-1.png", "frame-press-2.png", "residuals-press-1.csv",
                        "profile-nu.png"})
    EXPECT_TRUE(std::filesystem::is_regular_file(out / f)) << f;
  // The plots are pictures with something drawn on them: a panel per fitted field and the
  // error (Fig. 3), and the profile's two panels.
  for (const char* f : {"convergence.png", "profile-nu.png"}) {
    const render::Image8 png = render::ReadPng((out / f).string());
    EXPECT_EQ(png.width, 1000) << f;
    EXPECT_GE(png.height, 700) << f;
    int dark = 0, coloured = 0;
    for (int y = 0; y < png.height; ++y)
      for (int x = 0; x < png.width; ++x) {
        const std::uint8_t* p = png.at(x, y);
        dark += p[0] < 80 && p[1] < 80 && p[2] < 80;
        coloured += std::abs(int(p[0]) - int(p[2])) > 60;
      }
    EXPECT_GT(dark, 2000) << f;      // axes and labels
    EXPECT_GT(coloured, 300) << f;   // the curves
  }
  std::ifstream in(out / "result.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["parameters"][0]["field"], "object/fem.youngModulus");
  EXPECT_NEAR(j["parameters"][0]["value"].get<double>(), r.parameters[0].value, 1e-9);
  EXPECT_EQ(j["frames"].size(), 2u);
  ASSERT_TRUE(j.contains("profile_nu"));
  EXPECT_EQ(j["profile_nu"]["points"].size(), np.points.size());
  EXPECT_FALSE(j["profile_nu"]["valley"].get<bool>());
  EXPECT_NEAR(j["profile_nu"]["least"]["nu"].get<double>(), np.least_nu, 1e-12);
  EXPECT_TRUE(j["parameters"][1]["profiled"].get<bool>());
  // Every frame factorises at its first solve; the warm solves reuse the factor mostly.
  EXPECT_GE(r.factorizations, 2);
  EXPECT_LT(r.factorizations, r.newton_iterations);
  EXPECT_EQ(j["factorizations"].get<long>(), r.factorizations);
  // calibrated.xml is a scene with the fitted values and this recording's mesh.
  auto scene = core::Scene::LoadFile((out / "calibrated.xml").string());
  scene->Init();
  EXPECT_EQ(scene->FindField("object/fem.youngModulus")->ValueString(),
            core::FormatDouble(r.parameters[0].value));
  EXPECT_EQ(scene->FindField("object/loader.filename")->ValueString(), rec.mesh_file.string());
}

// The same with quadratic tetrahedra on both sides: the recording simulated with them, the fit
// promoting the handed-over linear mesh (UseQuadraticElements) with the same node numbers.
TEST(Calibrate, RecoversTheParametersOfAQuadraticTemplateExactly) {
  Truth truth;
  truth.nu = 0.42;
  const auto dir = std::filesystem::path(PLIANT_BINARY_DIR) / "calibration_test_tmp" / "quadratic";
  Recording rec = MakeRecording(dir, truth, /*quadratic=*/true);
  const Recording linear = rec;  // as handed over, for the linear fit below
  const std::size_t linear_nodes = rec.mesh.points.size();
  CalibrationOptions o;
  o.optimizer.starts = 1;
  o.optimizer.xtol_abs = 1e-6;
  o.optimizer.ftol_rel = 1e-12;
  o.optimizer.max_evaluations = 150;
  UseQuadraticElements(rec, o);
  EXPECT_GT(rec.mesh.points.size(), linear_nodes);
  const CalibrationResult r = Calibrate(rec, o);
  EXPECT_NEAR(r.parameters[0].value / truth.e, 1.0, 2e-3);
  EXPECT_NEAR(r.parameters[1].value, truth.nu, 0.006);
  for (const auto& f : r.frames) {
    EXPECT_EQ(f.solver_status, "converged");
    EXPECT_EQ(f.positions.size(), rec.mesh.points.size());  // the mid-edge nodes too
  }
  // The linear fit of the same data: the stiffer elements are compensated by a lower nu.
  CalibrationOptions lo = o;
  lo.sets.clear();
  const CalibrationResult rl = Calibrate(linear, lo);
  EXPECT_GT(std::abs(rl.parameters[1].value - truth.nu), 3 * std::abs(r.parameters[1].value - truth.nu))
      << "linear " << rl.parameters[1].value << ", quadratic " << r.parameters[1].value;
  const auto out = dir / "out";
  WriteCalibrationOutputs(rec, o, r, out, true);
  auto scene = core::Scene::LoadFile((out / "calibrated.xml").string());
  scene->Init();
  EXPECT_EQ(scene->FindField("object/loader.elementOrder")->ValueString(), "2");
}

// The default path (a linear fit, then the quadratic one by the linearised search) on data
// made with quadratic elements: the truth recovered, the linearised search converged in few
// solves, the discretisation shift equal to the difference of the two fits and larger than
// the quadratic fit's error, and the 95 % interval around the truth.
TEST(Calibrate, TheQuadraticFitByTheLinearisedSearchRecoversTheTruthAndItsShift) {
  if (std::getenv("PLIANT_SLOW_TESTS") == nullptr) GTEST_SKIP() << "set PLIANT_SLOW_TESTS=1";
  Truth truth;
  truth.nu = 0.42;
  const auto dir =
      std::filesystem::path(PLIANT_BINARY_DIR) / "calibration_test_tmp" / "quadratic_default";
  Recording rec = MakeRecording(dir, truth, /*quadratic=*/true);
  CalibrationOptions o;
  o.linearised.xtol = 1e-4;
  o.log = [](const std::string& line) { std::printf("calibrate: %s\n", line.c_str()); };
  CalibrationResult linear;
  const CalibrationResult r = CalibrateQuadratic(rec, o, &linear);
  EXPECT_EQ(r.search, SearchMethod::kLinearisedModel);
  EXPECT_GT(r.model_evaluations, 0);
  EXPECT_LT(r.evaluations, 90);  // solves (Nelder-Mead alone: over 100 to this tolerance)
  EXPECT_NEAR(r.parameters[0].value / truth.e, 1.0, 3e-3);
  EXPECT_NEAR(r.parameters[1].value, truth.nu, 0.004);
  for (int k = 0; k < 2; ++k) {
    const ParameterFit& p = r.parameters[k];
    EXPECT_DOUBLE_EQ(p.systematic, p.value - linear.parameters[k].value);
    const double t = k == 0 ? truth.e : truth.nu;
    EXPECT_GT(std::abs(p.systematic), 3 * std::abs(p.value - t)) << p.parameter.path;
    EXPECT_LE(p.interval_low, t) << p.parameter.path;
    EXPECT_GE(p.interval_high, t) << p.parameter.path;
    // The total includes the shift (natural coordinates: ln E, nu).
    const double shift_nat = k == 0 ? std::log(p.value / linear.parameters[k].value)
                                    : p.systematic;
    EXPECT_GE((k == 0 ? p.relative_sigma : p.sigma) * (1 + 1e-12), std::abs(shift_nat));
  }
}

// With independent noise on a recording the model reproduces exactly, brute force over noise
// seeds (six recordings that differ only in their noise) against the reported sigmas: the
// statistical sigma and the total one from the profile along nu must not be smaller than the
// real scatter (for either parameter), and the block sandwich must predict the scatter of E.
// (It underestimates that of nu several times, docs/calibration.md "Known limitations": hence
// the larger of the two is reported.)
TEST(Calibrate, TheBlockSandwichPredictsTheScatterOverNoiseSeeds) {
  if (std::getenv("PLIANT_SLOW_TESTS") == nullptr) GTEST_SKIP() << "set PLIANT_SLOW_TESTS=1";
  constexpr int kSeeds = 6;
  std::vector<double> values[2], sigmas[2], noise_sigmas[2], statistical_sigmas[2],
      total_sigmas[2];
  for (int seed = 0; seed < kSeeds; ++seed) {
    Truth truth;
    truth.noise = 1e-3;
    truth.seed = 100 + 10 * seed;
    const auto dir = std::filesystem::path(PLIANT_BINARY_DIR) / "calibration_test_tmp" /
                     ("noisy-" + std::to_string(seed));
    const Recording rec = MakeRecording(dir, truth);
    CalibrationOptions o;
    o.optimizer.starts = 1;
    o.align = false;
    const CalibrationResult r = Calibrate(rec, o);
    EXPECT_GE(r.blocks, 4);
    for (int k = 0; k < 2; ++k) {
      const ParameterFit& p = r.parameters[k];
      ASSERT_TRUE(std::isfinite(p.sigma_blocks)) << p.parameter.path;
      const double birge = std::max(1.0, r.rms_residual / r.noise_sigma);
      EXPECT_NEAR(p.sigma_statistical, birge * std::max(p.sigma_noise, p.sigma_blocks),
                  1e-12 * p.sigma_statistical);
      EXPECT_LT(birge, 1.2);  // an exact model: the residual is the noise
      EXPECT_TRUE(std::isnan(p.systematic));  // linear elements: no finer model
      // The total comes from the profile along nu (no systematic here).
      EXPECT_TRUE(p.profiled);
      total_sigmas[k].push_back(p.sigma);
      values[k].push_back(p.value);
      sigmas[k].push_back(p.sigma_blocks);
      noise_sigmas[k].push_back(p.sigma_noise);
      statistical_sigmas[k].push_back(p.sigma_statistical);
    }
  }
  for (int k = 0; k < 2; ++k) {
    double mean = 0, var = 0, sigma = 0, noise_sigma = 0;
    for (double s : noise_sigmas[k]) noise_sigma += s / kSeeds;
    for (double v : values[k]) mean += v / kSeeds;
    for (double v : values[k]) var += (v - mean) * (v - mean) / (kSeeds - 1);
    for (double s : sigmas[k]) sigma += s / kSeeds;
    const double ratio = std::sqrt(var) / sigma;
    std::printf("parameter %d: scatter %.4g, mean sigma_blocks %.4g (ratio %.2f), mean "
                "sigma_noise %.4g\n", k, std::sqrt(var), sigma, ratio, noise_sigma);
    double statistical = 0;
    for (double s : statistical_sigmas[k]) statistical += s / kSeeds;
    // Six samples: the sample sd is within [0.45, 1.6] of the true one at 95 %.
    EXPECT_LT(std::sqrt(var) / statistical, 1.6) << "parameter " << k;
    double total = 0;
    for (double s : total_sigmas[k]) total += s / kSeeds;
    std::printf("parameter %d: mean sigma from the profile %.4g\n", k, total);
    EXPECT_LT(std::sqrt(var) / total, 1.6) << "parameter " << k;
    if (k == 0) {
      EXPECT_GT(ratio, 0.4);
      EXPECT_LT(ratio, 2.0);
    }
  }
}

// A Newton capped at one iteration finds no equilibrium from the rest shape: those
// evaluations count as +huge, and the result says so (a warning naming the first, the count,
// and no uncertainty claimed from a stencil that failed) instead of a silent fit.
TEST(Calibrate, EvaluationsWithoutEquilibriumAreCountedAndWarned) {
  const auto dir = std::filesystem::path(PLIANT_BINARY_DIR) / "calibration_test_tmp" / "failing";
  const Recording rec = MakeRecording(dir, Truth{});
  CalibrationOptions o;
  o.optimizer.starts = 1;
  o.optimizer.max_evaluations = 8;
  o.sets = {{"object/solver.maxIterations", "1"}};
  const CalibrationResult r = Calibrate(rec, o);
  EXPECT_GT(r.failed_evaluations, 0);
  EXPECT_LE(r.failed_evaluations, r.evaluations);
  bool warned = false;
  for (const std::string& w : r.warnings)
    warned = warned || (w.find("found no equilibrium") != std::string::npos &&
                        w.find("max_iterations") != std::string::npos &&
                        w.find("object/fem.youngModulus = ") != std::string::npos);
  EXPECT_TRUE(warned);
  for (const auto& p : r.parameters) EXPECT_FALSE(p.identifiable);
}

// The frames are solved on several threads (each with its own scene and renderer) and their
// errors summed in frame order, with OpenBLAS single-threaded throughout: the thread count
// must not change a single bit of the result, nor the evaluation sequence.
// A stop request (a signal handler's flag) ends the fit before the next evaluation: the best
// point so far without uncertainty, and only the outputs that need no shapes at an optimum.
TEST(Calibrate, AStopRequestGivesTheBestPointSoFar) {
  const auto dir = std::filesystem::path(PLIANT_BINARY_DIR) / "calibration_test_tmp" / "stopped";
  const Recording rec = MakeRecording(dir, Truth{});
  std::atomic<bool> stop{false};
  CalibrationOptions o;
  o.optimizer.stop = &stop;
  o.on_evaluation = [&](int, int evaluation, double, double) {
    if (evaluation == 5) stop = true;
  };
  const CalibrationResult r = Calibrate(rec, o);
  EXPECT_FALSE(r.complete);
  EXPECT_EQ(r.evaluations, 5);
  EXPECT_EQ(r.error, r.optimizer.value);
  EXPECT_TRUE(r.frames.empty());
  ASSERT_EQ(r.parameters.size(), 2u);
  for (const auto& p : r.parameters) {
    EXPECT_FALSE(p.identifiable);
    EXPECT_GE(p.value, p.parameter.lower);
    EXPECT_LE(p.value, p.parameter.upper);
  }
  const auto out = dir / "out";
  std::filesystem::remove_all(out);
  WriteCalibrationOutputs(rec, o, r, out);
  std::ifstream in(out / "result.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_FALSE(j["complete"].get<bool>());
  EXPECT_EQ(j["stopped_by"].get<std::string>(), "stop requested");
  EXPECT_TRUE(std::filesystem::is_regular_file(out / "trace.csv"));
  EXPECT_FALSE(std::filesystem::exists(out / "calibrated.xml"));
}

TEST(Calibrate, TheThreadCountDoesNotChangeTheResult) {
  Truth truth;
  truth.misregistration = Eigen::Translation3d(0.001, 0.0005, 0) *
                          Eigen::AngleAxisd(0.5 * M_PI / 180, Eigen::Vector3d::UnitZ());
  const auto dir = std::filesystem::path(PLIANT_BINARY_DIR) / "calibration_test_tmp" / "threads";
  const Recording rec = MakeRecording(dir, truth);
  CalibrationOptions o;
  o.optimizer.starts = 1;
  o.optimizer.max_evaluations = 12;
  // The refinement on all frames re-creates each thread's renderer: a context released by
  // another thread than its own hung OSMesa.
  o.refine_alignment = AlignmentRefinementMode::kAll;
  std::vector<CalibrationResult> r;
  for (int threads : {1, 2, 3}) {
    o.threads = threads;
    r.push_back(Calibrate(rec, o));
  }
  EXPECT_EQ(r[0].threads, 1);
  EXPECT_EQ(r[1].threads, 2);
  EXPECT_EQ(r[2].threads, 2);  // no more threads than loaded frames
  EXPECT_GT(r[0].alignment_refinement_iterations, 0);
  for (int k = 1; k < 3; ++k) {
    EXPECT_EQ(r[k].evaluations, r[0].evaluations);
    EXPECT_EQ(r[k].newton_iterations, r[0].newton_iterations);
    EXPECT_EQ(r[k].error, r[0].error);  // bitwise
    for (int i = 0; i < 2; ++i) EXPECT_EQ(r[k].parameters[i].value, r[0].parameters[i].value);
    ASSERT_EQ(r[k].optimizer.trace.size(), r[0].optimizer.trace.size());
    for (std::size_t t = 0; t < r[0].optimizer.trace.size(); ++t)
      EXPECT_EQ(r[k].optimizer.trace[t].worst, r[0].optimizer.trace[t].worst);
    for (std::size_t f = 0; f < r[0].frames.size(); ++f) {
      EXPECT_EQ(r[k].frames[f].residuals.error, r[0].frames[f].residuals.error);
      EXPECT_EQ(r[k].frames[f].visible, r[0].frames[f].visible);
    }
  }
}

// `pliant synth` options without noise, quantisation, outliers or misregistration.
SynthOptions NoiseFreeSynth() {
  SynthOptions so;
  so.noise_at_0_6m = 0;
  so.quantisation = 0;
  so.outlier_fraction = 0;
  so.misregistration_mm = 0;
  so.misregistration_deg = 0;
  so.seed = 4;
  return so;
}

// The recording of `so` (written to calibration_test_tmp/NAME and read back) and the options
// that fit it with the generator's own load and table: a point load, 1e4 N/m per node; no ICP,
// one start.
std::pair<Recording, CalibrationOptions> NoiseFreeFit(const SynthOptions& so,
                                                      const std::string& name) {
  const auto dir = std::filesystem::path(PLIANT_BINARY_DIR) / "calibration_test_tmp" / name;
  std::filesystem::remove_all(dir);
  WriteSyntheticRecording(MakeSyntheticRecording(so), dir);
  CalibrationOptions o;
  o.align = false;
  o.optimizer.starts = 1;
  o.sets = {{"object/spread.radius", "0"}, {"object/table.stiffness", "10000"}};
  return {LoadRecording(dir), o};
}

// A noise-free `pliant synth` cylinder (the generator's own FEM, renderer and camera; no
// misregistration): the surface form of eq. (4) has its minimum at the truth. The paper's
// point-set form left nu at 0.280 instead of 0.300 on this kind of recording, E fixed
// (docs/calibration.md). Slow (two loaded frames, ~60 evaluations): PLIANT_SLOW_TESTS=1.
TEST(Calibrate, RecoversNuFromANoiseFreeSyntheticCylinder) {
  if (std::getenv("PLIANT_SLOW_TESTS") == nullptr) GTEST_SKIP() << "set PLIANT_SLOW_TESTS=1";
  SynthOptions so = NoiseFreeSynth();
  so.forces = {0.0, 0.2, 0.4};
  const auto [rec, o] = NoiseFreeFit(so, "synth0");
  const CalibrationResult r = Calibrate(rec, o);
  ASSERT_EQ(r.parameters.size(), 2u);
  EXPECT_NEAR(r.parameters[0].value / so.young_modulus, 1.0, 2e-3);
  EXPECT_NEAR(r.parameters[1].value, so.poisson_ratio, 3e-3);
  EXPECT_LT(std::sqrt(r.error), 2e-5);  // m: the fit is exact, not the sampling's 0.5 mm
}

// A noise-free St Venant-Kirchhoff cylinder pressed by a point load: the template with the same
// law recovers it exactly (measured: E -0.014 %, nu 0.3004, rms 0.1 um), the corotated template
// (the default) does not (E -14 %, nu 0.224), with an rms residual (36 um) far below a depth
// camera's noise: the material law at finite strain biases E, and the data alone hardly shows
// it. Slow: PLIANT_SLOW_TESTS=1.
TEST(Calibrate, TheMaterialLawAtFiniteStrainMatters) {
  if (std::getenv("PLIANT_SLOW_TESTS") == nullptr) GTEST_SKIP() << "set PLIANT_SLOW_TESTS=1";
  SynthOptions so = NoiseFreeSynth();
  so.forces = {0.0, 0.1, 0.2};  // 0.4 N inverts an element under the point load
  so.material = fem::MaterialLaw::kStVenantKirchhoff;
  auto [rec, o] = NoiseFreeFit(so, "synth_svk");
  const CalibrationResult corotated = Calibrate(rec, o);
  o.sets.emplace_back("object/fem.material", "stvenant_kirchhoff");
  const CalibrationResult same = Calibrate(rec, o);
  const double de_same = same.parameters[0].value / so.young_modulus - 1;
  const double de_corotated = corotated.parameters[0].value / so.young_modulus - 1;
  std::printf("E error: St Venant-Kirchhoff template %+.3f %%, corotated %+.3f %%; nu %.4f, %.4f; "
              "rms %.1f, %.1f um\n",
              100 * de_same, 100 * de_corotated, same.parameters[1].value,
              corotated.parameters[1].value, 1e6 * std::sqrt(same.error / 4),
              1e6 * std::sqrt(corotated.error / 4));
  EXPECT_NEAR(de_same, 0.0, 2e-3);
  EXPECT_NEAR(same.parameters[1].value, so.poisson_ratio, 3e-3);
  EXPECT_GT(std::abs(de_corotated), 3 * std::abs(de_same) + 0.005);
}

TEST(Calibrate, RefusesARecordingWithNothingToFit) {
  const auto dir = std::filesystem::path(PLIANT_BINARY_DIR) / "calibration_test_tmp" / "none";
  Recording rec = MakeRecording(dir, Truth{});
  rec.frames.resize(1);  // the rest scan only
  try {
    Calibrate(rec, {});
    FAIL() << "accepted";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("recording.json: error: frames: no frame has both "
                                         "loads and a cloud"),
              std::string::npos)
        << e.what();
  }
  // No support: the press model cannot hold the object.
  rec = MakeRecording(dir, Truth{});
  rec.support.reset();
  try {
    Calibrate(rec, {});
    FAIL() << "accepted";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("world.support"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace pliant::calibration
