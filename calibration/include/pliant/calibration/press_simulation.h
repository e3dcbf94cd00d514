// The simulation of a recording's loaded frames through the engine, with named scene fields as
// the parameters being calibrated (docs/calibration.md).
//
// A template scene (calibration/data/press.xml by default) describes the physics: the FEM, the
// load spread, the frictionless penalty table, the static solver. PressSimulation keeps one
// core::Scene per loaded frame alive for the whole calibration, so each evaluation only sets
// the fitted fields (Scene::SetField) and steps: the CalibrationSolver sets a new material on
// its built model in place (or rebuilds the model when another field changed), keeps the
// CHOLMOD symbolic analysis and starts Newton from the previous equilibrium when it is near.
//
// Fitted parameters are written `path.field[:lower:upper[:log|lin]]`, e.g.
// `object/fem.youngModulus:100:1e7:log`. Any int or double field of any component of the
// template can be fitted; `log` (moduli, stiffnesses) searches log(value), `lin` the value.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "pliant/calibration/recording.h"
#include "pliant/core/error.h"
#include "pliant/core/scene.h"

namespace pliant::fem {
class ThreadPool;
}

namespace pliant::calibration {

enum class ParameterScale { kLinear, kLog };

struct FitParameter {
  std::string path;  ///< "object/fem.youngModulus"
  double lower = 0, upper = 1;
  ParameterScale scale = ParameterScale::kLinear;

  /// Unit-cube coordinate u in [0, 1] <-> value: lin v = lo + u (hi - lo); log ln v = ln lo +
  /// u (ln hi - ln lo).
  double FromUnit(double u) const;
  double ToUnit(double value) const;
  /// d(natural coordinate)/du: ln hi - ln lo for log (natural = ln v), hi - lo for lin (= v).
  double NaturalPerUnit() const;
};

/// Parses `path.field[:lower:upper[:log|lin]]`. Without bounds, the known defaults:
/// *.youngModulus 100..1e7 Pa log, *.poissonRatio 0..0.49 lin; other fields need bounds.
/// Throws core::InputError at `where` (e.g. {"--fit"}) naming the spec.
FitParameter ParseFitParameter(std::string_view spec, const core::SourceLocation& where);
/// object/fem.youngModulus and object/fem.poissonRatio with the defaults above.
std::vector<FitParameter> DefaultFitParameters();

/// The default template (the text of calibration/data/press.xml, built in).
std::string_view DefaultPressTemplate();

/// The two bottom nodes that remove the in-plane rigid modes on a frictionless support: the
/// node nearest the centroid of the nodes on the plane holds both in-plane axes, and the one
/// farthest from it along the first in-plane axis holds the second axis (3 dofs in all:
/// statically determinate, no reaction for loads along the normal).
struct SupportAnchors {
  int anchor = -1, spin = -1;
  Eigen::Vector3d anchor_axes = Eigen::Vector3d::Zero();  ///< 1 for each world axis held
  Eigen::Vector3d spin_axes = Eigen::Vector3d::Zero();
};
/// Throws core::InputError (at `where`) when the support is not close to a world axis plane
/// or fewer than two nodes lie within `tolerance` (m) of it.
SupportAnchors ChooseSupportAnchors(const fem::TetMesh& mesh, const Support& support,
                                    double tolerance, const core::SourceLocation& where);

/// The in-plane gauge of a frictionless support. A frictionless table leaves the object's
/// rigid motion along the plane (two translations, the rotation about the normal) undetermined;
/// the supports that remove it from the equations (SupportAnchors) pick one, another model (or
/// a real table, whose friction keeps the base from slipping as a whole) another, and the two
/// shapes then differ by a rigid motion that is no physics. A loaded shape is therefore
/// reported in one gauge: the least-squares in-plane rigid motion of the `base` nodes (those on
/// the support plane at rest) is zero. With c the centroid of the base's rest positions X_i,
/// u_i = x_i - X_i and r_i = n x (X_i - c):
///   t = P mean(u_i), P = I - n n^T,  theta = sum r_i . u_i / sum |r_i|^2,
/// and every position becomes x <- c + R_n(-theta) (x - t - c) (R_n: the rotation about n).
/// `rest` and `positions` are #V (m); `normal` is the support's (any length > 0).
void RemoveInPlaneRigidMotion(const std::vector<Eigen::Vector3d>& rest,
                              const std::vector<int>& base, const Eigen::Vector3d& normal,
                              std::vector<Eigen::Vector3d>* positions);

/// The mesh nodes within `tolerance` (m) of the support plane.
std::vector<int> NodesOnSupport(const fem::TetMesh& mesh, const Support& support,
                                double tolerance);

struct FrameSimulation {
  /// #V equilibrium positions (m), in the in-plane gauge of RemoveInPlaneRigidMotion.
  std::vector<Eigen::Vector3d> positions;
  std::string status;                      ///< CalibrationSolver status
  bool ok = false;
  int newton_iterations = 0;
  int factorizations = 0;  ///< CHOLMOD numeric factorisations in this solve
  double seconds = 0;  ///< wall time of the solve
};

class PressSimulation {
 public:
  /// One scene per entry of `frames` (indices into recording.frames), from `template_xml`
  /// (text; `template_name` names it in messages, relative paths resolve from `base_dir`).
  /// Checks every fitted parameter against the scene: the field must exist, be int or double,
  /// and its bounds must lie in the field's own range. `sets` are fixed field values
  /// ("path.field", "value") applied to every scene before Init (after the per-frame fields).
  /// Throws core::InputError.
  PressSimulation(const Recording& recording, std::vector<int> frames,
                  std::string_view template_xml, const std::string& template_name,
                  const std::string& base_dir, std::vector<FitParameter> parameters,
                  const std::vector<std::pair<std::string, std::string>>& sets = {});
  ~PressSimulation();

  /// Sets the fitted fields to `values` (physical units, one per parameter) in every scene.
  /// The next Simulate warm-starts from the last equilibrium if the unit-cube step from the
  /// last values is at most `warm_start_radius` (max norm), else starts from the rest shape:
  /// from far away Newton may reach another equilibrium (elements inverted under a point
  /// load), which would make the error depend on the evaluation order. The radius is kept
  /// small (0.02) because a start from an equilibrium several times stiffer can reach such
  /// another equilibrium on real data (docs/calibration.md, "Warm start").
  void SetParameters(const Eigen::VectorXd& values);
  void set_warm_start_radius(double r) { warm_start_radius_ = r; }
  /// Starts the next Simulate's Newton solves from these shapes (one per frame, #V positions)
  /// instead of the last equilibrium or the rest shape: a prediction of the equilibrium at the
  /// values set (the linearised search's model shapes), which is near it whatever the step.
  void SetInitialShapes(std::vector<std::vector<Eigen::Vector3d>> shapes);
  /// Steps every frame's scene to equilibrium. Never throws for physics reasons. With a
  /// `pool`, the frames are handed out to its threads as they come free, longest first (by
  /// the last call's time of each frame, its solve and `after`): the longest-processing-time
  /// rule, which leaves the least idle time at the end of the call. Each frame has its own
  /// scene, so the result depends neither on the thread count nor on the order.
  /// `after(k, sim, t)` runs on the thread t that solved frame k, right after it: per-frame
  /// work that follows the solve (visibility, residuals) runs in parallel too.
  using AfterFrame = std::function<void(int k, const FrameSimulation& sim, int thread)>;
  std::vector<FrameSimulation> Simulate(fem::ThreadPool* pool = nullptr,
                                        const AfterFrame& after = {});

  /// The fitted fields' values in the template (clamped into their bounds).
  Eigen::VectorXd TemplateValues() const;
  const std::vector<int>& frames() const { return frames_; }
  const std::vector<FitParameter>& parameters() const { return parameters_; }
  core::Scene& scene(int k) { return *scenes_[k]; }
  const SupportAnchors& anchors() const { return anchors_; }

 private:
  std::vector<int> frames_;
  std::vector<FitParameter> parameters_;
  FrameSimulation SimulateFrame(int k);

  std::vector<std::unique_ptr<core::Scene>> scenes_;
  SupportAnchors anchors_;
  std::vector<int> base_nodes_;  ///< on the support plane at rest: the in-plane gauge
  Eigen::Vector3d support_normal_ = Eigen::Vector3d::UnitZ();
  Eigen::VectorXd template_values_;
  Eigen::VectorXd last_unit_;
  double warm_start_radius_ = 0.02;
  std::vector<double> last_seconds_;  ///< per frame, the last Simulate's solve + after (s)
  bool cold_start_ = true;
  std::vector<std::vector<Eigen::Vector3d>> initial_shapes_;  ///< for the next Simulate
  bool analysed_ = false;  ///< every scene has been solved once
};

/// The template text with `path.field` attributes set to `values` (attributes added where the
/// template leaves the default), e.g. for calibrated.xml. `fields` and `values` pair up. Uses
/// the scene's element locations: `scene` must be loaded from `template_xml`.
std::string RewriteSceneFields(std::string_view template_xml, const core::Scene& scene,
                               const std::vector<std::string>& fields,
                               const std::vector<std::string>& values);

}  // namespace pliant::calibration
