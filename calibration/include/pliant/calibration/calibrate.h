// Calibration of material parameters from a recording (Ficuciello et al., "FEM-based
// Deformation Control for Dexterous Manipulation of 3D Soft Objects", IROS 2018, Sec. II-A):
//
//  1. each frame's cloud is filtered (clouds.h: crop to the rest mesh's box + margin, support
//     plane removed with the manifest's plane as prior, statistical outliers removed);
//  2. the rest-frame cloud is aligned by ICP onto points sampled on the part of the rest
//     surface the camera sees (one rigid transform T for the recording, applied to every frame;
//     without a rest frame, the first loaded frame is used and a warning says so); the depth
//     noise sigma is estimated from the aligned rest cloud;
//  3. every loaded frame with a cloud is simulated through the engine (press_simulation.h);
//  4. visibility per frame and evaluation from the camera moved by T (visibility.h);
//  5. the error e of eq. (4) (residuals.h), averaged over the frames, is minimised by bounded
//     Nelder-Mead from several starts over the fitted fields' unit-cube coordinates
//     (nelder_mead.h);
//  6. uncertainty: H, the finite-difference Hessian of e at the optimum in natural coordinates
//     (ln p for log-scaled parameters, p for linear ones). With e a mean of N squared residuals
//     of noise sigma, N e / (2 sigma^2) is the negative log-likelihood; e / (1 + alpha) is
//     that mean (both terms weighted), so
//         Cov = sigma^2 / N (H / (2 (1 + alpha)))^-1,    N = sum over frames of n_XV,
//     a lower bound (the residuals are not independent and the model is not exact), widened
//     by a sandwich over spatial blocks, the Birge ratio and the discretisation estimate. A
//     parameter is flagged not identifiable when H is not positive definite along it, its
//     1-sigma interval exceeds half its range, or its relative sigma exceeds 50 %;
//  7. the profile of e along nu (profile.h): nu is not identifiable when it stays within its
//     95 % threshold over more than kNuValleyWidth of nu, and the intervals of E and nu come
//     from it.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <filesystem>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "pliant/calibration/clouds.h"
#include "pliant/calibration/linearised_search.h"
#include "pliant/calibration/nelder_mead.h"
#include "pliant/calibration/press_simulation.h"
#include "pliant/calibration/profile.h"
#include "pliant/calibration/recording.h"
#include "pliant/calibration/residuals.h"

namespace pliant::calibration {

/// A Poisson ratio whose profile stays within its 95 % threshold over a wider range of nu (or,
/// without a profile, whose 95 % interval is wider) is called not identifiable.
inline constexpr double kNuValleyWidth = 0.15;

enum class AlignmentRefinementMode { kNone, kUnobserved, kAll };

/// How the fit searches: Nelder-Mead over the real error (every call solves every frame), or
/// the trust-region search over the linearised forward model (linearised_search.h: n + 1
/// solves per iteration, one start from optimizer.centres or the cube's centre).
enum class SearchMethod { kNelderMead, kLinearisedModel };

struct CalibrationOptions {
  /// Template scene text; empty: the built-in calibration/data/press.xml.
  std::string template_xml;
  std::string template_name = "press.xml";  ///< for messages
  std::string template_dir = ".";           ///< relative paths in the template resolve here
  std::vector<FitParameter> fit;            ///< empty: DefaultFitParameters()
  /// Fixed values for other fields of the template, ("path.field", "value"), e.g.
  /// ("object/spread.radius", "0") for a point load.
  std::vector<std::pair<std::string, std::string>> sets;
  /// Weight of eq. (4)'s cloud-to-model term. That term is each measured point's squared
  /// distance to the simulated surface: under Gaussian depth noise its expectation is sigma^2 +
  /// the misfit^2, least at the true shape. The model-to-cloud term (each visible model point
  /// to its nearest cloud point) is biased by the noise (the nearest of many noisy points lies
  /// nearer than the surface, by an amount that follows the cloud's local density, which the
  /// deformed shape changes); it keeps its role (model surface the cloud does not cover) at a
  /// third of the weight. Larger alpha lowers the nu scatter on noisy data; 3 takes most of
  /// that gain while a coarse linear mesh's E stays within 5 % (docs/calibration.md, "alpha").
  double alpha = 3.0;
  /// X_V of eq. (4): the visible vertices (refine = 1, the paper), or the visible surface
  /// k-subdivided (refine = k: points splitting each visible edge in k and the triangles'
  /// interior subdivision points, moving with the mesh). A coarse mesh's vertices are
  /// centimetres apart, so NN_XV(y) measures the mesh spacing more than the fit: k = 4 brings
  /// it below the depth noise.
  int refine = 4;
  /// Eq. (4) measured to surfaces (residuals.h SurfaceChamferError): the first term point to
  /// plane along the model's own normal, the second the exact distance from each cloud point
  /// to the simulated surface. false: the paper's point-to-point distances between the point
  /// sets (with refine = 1, eq. (4) exactly).
  bool point_to_plane = true;
  /// optimizer.stop (may be null) stops the whole calibration: it is checked before every
  /// evaluation (each frame's solve then in progress finishes), and the result is not complete
  /// (CalibrationResult::complete).
  NelderMeadOptions optimizer;
  SearchMethod search = SearchMethod::kNelderMead;
  /// The search of CalibrateQuadratic's quadratic stage (its linear stage uses `search`).
  SearchMethod refinement_search = SearchMethod::kLinearisedModel;
  LinearisedSearchOptions linearised;  ///< its stop is optimizer.stop
  /// The next coarser model's fitted values (one per fitted field; CalibrateQuadratic passes
  /// the linear fit's): their difference from this fit is its discretisation estimate
  /// (ParameterFit::systematic). Empty: none.
  std::vector<double> coarser_values;
  CloudFilterOptions filter;
  IcpOptions icp;
  bool align = true;                 ///< false: trust the recording's registration
  /// After the first fit, refine the alignment on every frame at once (the clouds against
  /// the simulated shapes at that optimum: the loaded frames' dents fix what the rest frame
  /// leaves free, e.g. a rotation about a cylinder's axis, along which the ICP drifts with
  /// the noise), then refit from that optimum. kUnobserved moves only along the motions whose
  /// point-to-plane information in the alignment frame is below unobserved_ratio of the
  /// largest (nothing to do, no refit, for an object without symmetry); kAll moves in all six.
  /// Off by default: where the model is not exact (a coarse mesh, another load footprint) the
  /// free motions absorb model error into the alignment and bias E (docs/calibration.md).
  AlignmentRefinementMode refine_alignment = AlignmentRefinementMode::kNone;
  double unobserved_ratio = 1e-3;
  int surface_samples = 20000;       ///< points sampled on the visible rest surface (ICP, noise)
  double visibility_tolerance = 2e-3;  ///< m (renderer.h depth_tolerance)
  /// Threads over the loaded frames (each frame's solve, visibility and error); <= 0: one per
  /// core. The result does not depend on it.
  int threads = 0;
  double hessian_step = 0.01;        ///< unit-cube step of the finite-difference Hessian
  /// With a fitted log `*.youngModulus` and linear `*.poissonRatio`: the profile of e along nu
  /// at the optimum (profile.h), which decides whether nu is identifiable and gives the
  /// statistical part of both intervals. CalibrateQuadratic's linear stage skips it.
  bool profile_nu = true;
  ProfileOptions profile;  ///< its stop is optimizer.stop
  std::function<void(const std::string&)> log;  ///< progress lines (may be empty)
  std::function<void(int, int, double, double)> on_evaluation;  ///< see nelder_mead.h
};

struct FrameFit {
  int frame = 0;  ///< index in Recording::frames
  std::string name;
  int raw_points = 0, object_points = 0;  ///< cloud before / after filtering
  ChamferResult residuals;  ///< at the optimum, over the refined visible points (see refine)
  std::vector<double> surface_residual;   ///< #V: |x - NN_Y(x)| for every boundary vertex, NaN else
  std::vector<Eigen::Vector3d> positions;  ///< simulated equilibrium at the optimum
  std::vector<bool> visible;
  Cloud cloud;  ///< filtered and aligned
  std::string solver_status;
};

struct ParameterFit {
  FitParameter parameter;
  double value = 0;          ///< fitted (physical units of the field)
  /// 1-sigma uncertainty, same units (inf: not determined): the statistical and the
  /// systematic parts added in quadrature in natural coordinates (ln p for log parameters).
  double sigma = 0;
  double relative_sigma = 0;  ///< sigma / |value| (log parameters: the sigma of ln p)
  /// The parts, 1-sigma, same units. Noise: depth noise alone, independent residuals.
  /// Blocks: the sandwich over spatial blocks (residuals correlated within a block, e.g. by
  /// model error; NaN: fewer blocks than parameters + 2). Statistical: the larger of the two.
  double sigma_noise = 0, sigma_blocks = 0, sigma_statistical = 0;
  /// Discretisation: the fit's shift from the next coarser model's (quadratic minus linear
  /// tetrahedra on the same mesh), used as a 1-sigma systematic; NaN: not estimated.
  double systematic = std::numeric_limits<double>::quiet_NaN();
  double interval_low = 0, interval_high = 0;  ///< 95 % interval of sigma, inside the bounds
  /// The statistical 95 % interval from the profile along nu (CalibrationResult::nu_profile):
  /// for nu where the profile crosses its threshold, for E the E along the valley there; the
  /// total interval adds the systematic to each side in quadrature. false: from sigma alone.
  bool profiled = false;
  double profile_low = 0, profile_high = 0;
  bool identifiable = true;
  bool at_bound = false;
  std::string note;
};

struct CalibrationResult {
  std::vector<ParameterFit> parameters;
  double error = 0;  ///< e at the optimum, m^2 (mean over frames)
  /// sqrt(e / (1 + alpha)): the rms of the residuals when both terms have the same (m), the
  /// figure to hold against the noise sigma.
  double rms_residual = 0;
  std::vector<FrameFit> frames;
  NelderMeadResult optimizer;
  int evaluations = 0;  ///< objective calls that solve (starts + Hessian)
  SearchMethod search = SearchMethod::kNelderMead;
  /// With the linearised search: errors of model shapes (no solve), and whether it converged.
  /// The Hessian is then the model's at the optimum (Gauss-Newton in the shapes).
  int model_evaluations = 0;
  bool search_converged = true;
  /// Evaluations where a frame's solve found no equilibrium (e = +huge); a warning names the
  /// first.
  int failed_evaluations = 0;
  double seconds = 0, seconds_per_evaluation = 0;
  double setup_seconds = 0;  ///< filtering, alignment, scenes
  /// Time in the evaluations, summed over the threads (with 2 threads up to twice the wall time).
  double simulation_seconds = 0, visibility_seconds = 0, error_seconds = 0;
  int threads = 1;  ///< threads over the frames
  long newton_iterations = 0;  ///< over all evaluations and frames
  long factorizations = 0;     ///< CHOLMOD numeric factorisations, over all evaluations and frames
  double noise_sigma = 0;    ///< m, from the rest frame
  IcpResult icp;
  Eigen::Isometry3d cloud_to_model = Eigen::Isometry3d::Identity();  ///< T (final)
  /// The part of T found by the refinement on all frames (identity without it).
  Eigen::Isometry3d alignment_refinement = Eigen::Isometry3d::Identity();
  int alignment_refinement_iterations = 0;  ///< 0: not refined
  double alignment_refinement_rms = 0;      ///< m, point to surface, trimmed, at its end
  /// Eigenvalues / largest of the alignment frame's point-to-plane information (kUnobserved;
  /// the directions below CalibrationOptions::unobserved_ratio were refined on all frames).
  Eigen::Matrix<double, 6, 1> alignment_spectrum = Eigen::Matrix<double, 6, 1>::Zero();
  std::string alignment_frame;
  Eigen::MatrixXd hessian;     ///< natural coordinates
  Eigen::MatrixXd covariance;  ///< natural coordinates, depth noise alone
  /// Natural coordinates: H^-1 (sum_b g_b g_b^T) H^-1 b / (b - n), g_b the gradient of block
  /// b's share of e (a cell of a 3 x 3 x 3 grid over the mesh's box, all frames), b blocks.
  Eigen::MatrixXd covariance_blocks;
  int blocks = 0;              ///< blocks with residuals
  /// The profile of e along nu (computed = false without one: see CalibrationOptions::profile_nu).
  /// Its threshold is e* + 3.84 kappa, kappa = sigma^2 (1 + alpha) / N times the ratio of the
  /// statistical to the depth-noise variance of nu, so that a quadratic valley gives back the
  /// interval of sigma_statistical.
  NuProfile nu_profile;
  int residual_count = 0;      ///< N of the covariance formula
  std::vector<std::string> warnings;
  /// false: stopped (CalibrationOptions::optimizer.stop) before the end. `parameters` then hold
  /// the best point evaluated so far (NaN if none; sigma inf, not identifiable) and `error` its
  /// e; there are no frames, Hessian or covariance.
  bool complete = true;
  std::string stopped_by;  ///< why it is not complete, for result.json (the caller may name it)
};

/// Fits with quadratic (10-node) tetrahedra on the recording's mesh: replaces recording.mesh by
/// fem::QuadraticTetMesh of it and adds object/loader.elementOrder = 2 to options.sets, so that
/// every scene's loader promotes the mesh it loads with the same node numbers. The recording's
/// vertices keep their indices (loads, markers); the residuals and pictures then cover the
/// mid-edge nodes too. Linear tetrahedra on a coarse mesh lock in bending and near
/// incompressibility, which a fit absorbs into a wrong Poisson ratio (docs/calibration.md).
void UseQuadraticElements(Recording& recording, CalibrationOptions& options);

/// The fit with quadratic elements, started from the fit with linear ones (a two-level
/// search: a linear evaluation costs ~1/15 of a quadratic one on the same mesh, and the far
/// starts, where Newton needs many iterations or finds no equilibrium, are the dearest). First
/// Calibrate(recording, options) with every start; then UseQuadraticElements and one
/// Nelder-Mead start centred on that optimum with an initial simplex edge of `step` (unit
/// cube). `recording` and `options` are left promoted, as the outputs need them; `linear`
/// (may be null) receives the first fit. The result is the second fit's (its seconds and
/// evaluations too), with the first fit's warnings before its own.
CalibrationResult CalibrateQuadratic(Recording& recording, CalibrationOptions& options,
                                     CalibrationResult* linear = nullptr, double step = 0.1);

/// Runs the whole calibration. Throws core::InputError for bad input (a recording without a
/// loaded frame with a cloud, a bad template or --fit field); never for physics (a solve that
/// fails makes that evaluation's error +huge).
CalibrationResult Calibrate(const Recording& recording, const CalibrationOptions& options);

/// Writes result.json, trace.csv, convergence.png, frame-<name>.png (if `pictures`) and
/// calibrated.xml into `dir` (created), each atomically, result.json last. Of a result that is
/// not complete, only result.json, trace.csv and convergence.png (the others need the shapes at
/// the optimum; those already in `dir` are left as they are).
void WriteCalibrationOutputs(const Recording& recording, const CalibrationOptions& options,
                             const CalibrationResult& result, const std::filesystem::path& dir,
                             bool pictures = true);

/// Points sampled uniformly by area on the triangles of `x` whose three vertices are flagged
/// (deterministic for a given seed).
Cloud SampleSurface(const std::vector<Eigen::Vector3d>& x,
                    const std::vector<fem::Triangle>& triangles, const std::vector<bool>& vertices,
                    int count, unsigned seed = 1);

/// The convergence plot (the paper's Fig. 3): one panel per fitted field (its value at the
/// best vertex per iteration, one line per start) and one of e at the best, intermediate and
/// worst vertices, each on a log axis when its values span more than a decade
/// (calibration/src/plot_plplot.cc).
void WriteConvergencePlot(const std::vector<SimplexTraceRow>& trace,
                          const std::vector<FitParameter>& parameters, int starts,
                          const std::filesystem::path& png);

}  // namespace pliant::calibration
