#include "pliant/hand/components.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "pliant/core/registry.h"
#include "pliant/hand/s5fh.h"

namespace pliant::hand {
namespace {

using core::InputError;
using core::SourceLocation;

// The field's location if the scene set it, else the component's.
const SourceLocation& Where(const core::BaseField& field, const core::Base& owner) {
  return field.is_set() && !field.location().empty() ? field.location() : owner.location();
}

std::string DefaultDataDir() {
  for (const char* dir : {PLIANT_HAND_SOURCE_DATA_DIR, PLIANT_HAND_INSTALL_DATA_DIR}) {
    if (std::filesystem::exists(std::filesystem::path(dir) / "s5fh.urdf")) return dir;
  }
  return PLIANT_HAND_SOURCE_DATA_DIR;  // the error names the missing file
}

Eigen::VectorXd ToEigen(const std::vector<double>& v) {
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

}  // namespace

// ---- SchunkHand ---------------------------------------------------------------------------

void SchunkHand::EnsureInitialized() {
  if (!model_) Init();
}

void SchunkHand::Init() {
  const s5fh::Side s5_side = side() == HandSide::right ? s5fh::Side::kRight : s5fh::Side::kLeft;
  std::string path = urdf();
  if (path.empty()) {
    path = s5fh::UrdfPath(DefaultDataDir(), s5_side);
  } else if (std::filesystem::path(path).is_relative() && !Where(urdf, *this).file.empty()) {
    path = (std::filesystem::path(Where(urdf, *this).file).parent_path() / path).string();
  }
  HandModelOptions options;
  if (naming() == HandNaming::s5fh) options = s5fh::ModelOptions(s5_side);
  options.tighten_motor_limits_to_coupled_joints = tightenMotorLimits();
  auto load = [&](const HandModelOptions& o) {
    try {
      return std::make_unique<HandModel>(HandModel::FromUrdfFile(path, o));
    } catch (const InputError& e) {
      throw InputError(Where(urdf, *this),
                       Describe() + ": cannot load the hand model: " + std::string(e.what()));
    }
  };
  std::unique_ptr<HandModel> model = load(options);
  if (!fingertipPoints().empty()) {
    PLIANT_CHECK_INPUT(static_cast<int>(fingertipPoints().size()) == model->num_fingertips(),
                       Where(fingertipPoints, *this), Describe(), ": fingertipPoints has ",
                       fingertipPoints().size(), " points, expected ", model->num_fingertips(),
                       " (one per fingertip)");
    options.fingertips.clear();
    for (int f = 0; f < model->num_fingertips(); ++f) {
      options.fingertips.push_back({.name = model->fingertips()[f].name,
                                    .link = model->links()[model->fingertips()[f].link].name,
                                    .p_LT = fingertipPoints()[f]});
    }
    model = load(options);
  }
  const int nm = model->num_motors();
  if (motorPositions().empty()) {
    std::vector<double> m(nm);
    for (int k = 0; k < nm; ++k)
      m[k] = std::isfinite(model->motors()[k].lower) ? model->motors()[k].lower : 0.0;
    motorPositions.edit() = m;
  }
  PLIANT_CHECK_INPUT(static_cast<int>(motorPositions().size()) == nm, Where(motorPositions, *this),
                     Describe(), ": motorPositions has ", motorPositions().size(),
                     " values, expected ", nm, " (one per motor)");
  for (int k = 0; k < nm; ++k) {
    const Motor& motor = model->motors()[k];
    const double v = motorPositions()[k];
    PLIANT_CHECK_INPUT(v >= motor.lower && v <= motor.upper, Where(motorPositions, *this),
                       Describe(), ": motorPositions[", k, "] = ", v, " rad for '", motor.name,
                       "' is outside its limits [", motor.lower, ", ", motor.upper, "]");
  }
  // Linked controllers hold references into the model: they rebuild when the generation moves.
  model_ = std::move(model);
  ++model_generation_;
  data_ = std::make_unique<KinematicsData>(*model_);
  std::vector<std::string> names;
  for (const Fingertip& tip : model_->fingertips()) names.push_back(tip.name);
  fingertipNames.edit() = names;
  refreshed_version_ = 0;
  Refresh();
}

void SchunkHand::Reset() {
  refreshed_version_ = 0;
  Refresh();
}

void SchunkHand::SetMotorPositions(const Eigen::Ref<const Eigen::VectorXd>& m) {
  PLIANT_ASSERT(m.size() == model_->num_motors());
  std::vector<double>& v = motorPositions.edit();
  for (int k = 0; k < model_->num_motors(); ++k) v[k] = m(k);
  Refresh();
}

Eigen::VectorXd SchunkHand::motor_positions() const { return ToEigen(motorPositions()); }

void SchunkHand::Refresh() {
  if (!model_ || motorPositions.version() == refreshed_version_) return;
  const Eigen::VectorXd m = motor_positions();
  ComputeFingertipKinematics(*model_, m, data_.get());
  ComputeLinkPoses(*model_, data_.get());
  std::vector<Vec3>& tips = fingertipPositions.edit();
  tips.resize(model_->num_fingertips());
  for (int f = 0; f < model_->num_fingertips(); ++f) tips[f] = data_->p_WT.col(f);
  jointPositions.edit().assign(data_->q.data(), data_->q.data() + data_->q.size());
  std::vector<Vec3>& origins = linkPositions.edit();
  std::vector<double>& rotations = linkRotations.edit();
  origins.resize(model_->num_links());
  rotations.resize(9 * model_->num_links());
  for (int l = 0; l < model_->num_links(); ++l) {
    origins[l] = data_->X_WL[l].translation();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) rotations[9 * l + 3 * r + c] = data_->X_WL[l].linear()(r, c);
    }
  }
  refreshed_version_ = motorPositions.version();
}

// ---- FingertipTargets ----------------------------------------------------------------------

void FingertipTargets::Init() {
  PLIANT_CHECK_INPUT(!fingers().empty(), Where(fingers, *this), Describe(),
                     ": fingers is empty; name the fingers in contact");
  for (size_t a = 0; a < fingers().size(); ++a) {
    for (size_t b = 0; b < a; ++b) {
      PLIANT_CHECK_INPUT(fingers()[a] != fingers()[b], Where(fingers, *this), Describe(),
                         ": finger '", fingers()[a], "' listed twice");
    }
  }
  PLIANT_CHECK_INPUT(positions().size() == fingers().size(), Where(positions, *this), Describe(),
                     ": positions has ", positions().size(), " points but fingers names ",
                     fingers().size(), " fingers");
}

// ---- CLIKController ------------------------------------------------------------------------

void CLIKController::Init() {
  hand->EnsureInitialized();
  model_generation_ = hand->model_generation();
  targets->Init();
  const HandModel& model = hand->model();
  const int nm = model.num_motors();
  fingers_.clear();
  for (const std::string& name : targets->fingers()) {
    const int f = model.FingertipIndex(name);
    if (f < 0) {
      std::string choices;
      for (const Fingertip& tip : model.fingertips()) {
        choices += (choices.empty() ? "'" : ", '") + tip.name + "'";
      }
      PLIANT_CHECK_INPUT(false, Where(targets->fingers, *targets.get()), targets->Describe(),
                         ": no fingertip named '", name, "' on ", hand->Describe(),
                         "; the fingertips are ", choices);
    }
    fingers_.push_back(f);
  }
  ClikOptions options;
  options.method =
      method() == ClikScheme::transpose ? ClikMethod::kTranspose : ClikMethod::kDampedLeastSquares;
  options.rate = rate();
  options.gain = gain();
  options.damping = damping();
  options.fingers = fingers_;
  auto limits = [&](const core::Field<std::vector<double>>& field) {
    PLIANT_CHECK_INPUT(field().empty() || static_cast<int>(field().size()) == nm,
                       Where(field, *this), Describe(), ": ", field.name(), " has ", field().size(),
                       " values, expected ", nm, " (one per motor) or none");
    return ToEigen(field());
  };
  options.lower = limits(lowerLimits);
  options.upper = limits(upperLimits);
  options.velocity_limit = limits(velocityLimits);
  try {
    clik_ = std::make_unique<ClikController>(model, options);
  } catch (const InputError& e) {
    throw InputError(location(), Describe() + ": " + e.message());
  }
  command_ =
      hand->motor_positions().cwiseMax(clik_->options().lower).cwiseMin(clik_->options().upper);
  measured_ = command_;
  next_ = command_;
  x_d_ = Eigen::Matrix3Xd::Zero(3, model.num_fingertips());
  driver_.reset();
  if (driverTimeConstant() > 0) {
    SimulatedSvhDriverOptions d;
    for (const Motor& motor : model.motors()) d.channel_names.push_back(motor.name);
    d.lower = clik_->options().lower;
    d.upper = clik_->options().upper;
    d.time_constant = Eigen::VectorXd::Constant(1, driverTimeConstant());
    d.command_delay = driverDelay();
    d.noise_stddev = encoderNoise();
    d.seed = static_cast<std::uint64_t>(seed());
    d.initial_positions = command_;
    driver_ = std::make_unique<SimulatedSvhDriver>(d);
  }
  ticks_ = 0;
  // The outputs have their final sizes from init on (monitors fix their columns then).
  for (size_t i = 0; i < fingers_.size(); ++i) x_d_.col(fingers_[i]) = targets->positions()[i];
  UpdateOutputs();
}

void CLIKController::UpdateOutputs() {
  const ClikErrors errors = clik_->Errors(hand->kinematics().p_WT, x_d_);
  fingerErrors.edit().assign(errors.per_finger.data(),
                             errors.per_finger.data() + errors.per_finger.size());
  centroidError.edit() = errors.centroid;
  maxError.edit() = errors.max;
  motorCommands.edit().assign(command_.data(), command_.data() + command_.size());
}

void CLIKController::Reset() { Init(); }

void CLIKController::Tick() {
  if (driver_) {
    driver_->ReadPositions(measured_);
  } else {
    measured_ = hand->motor_positions();
  }
  clik_->Step(measured_, command_, x_d_, next_);
  command_ = next_;
  if (driver_) {
    driver_->CommandPositions(command_);
    driver_->Update(1.0 / rate());
    hand->SetMotorPositions(driver_->true_positions());
  } else {
    hand->SetMotorPositions(command_);
  }
}

void CLIKController::Solve(const core::StepContext& context) {
  if (hand->model_generation() != model_generation_) {  // the hand was reloaded (Reinit)
    try {
      const std::int64_t ticks = ticks_;
      Init();
      ticks_ = ticks;
    } catch (const InputError& e) {
      SetInvalid(e.what());
      return;
    }
  }
  const std::vector<Vec3>& x_d = targets->positions();
  if (x_d.size() != fingers_.size()) {
    SetInvalid(
        core::StrCat("targets has ", x_d.size(), " positions for ", fingers_.size(), " fingers"));
    return;
  }
  for (size_t i = 0; i < fingers_.size(); ++i) {
    if (!x_d[i].allFinite()) {
      SetInvalid("target of finger '" + targets->fingers()[i] + "' is not finite");
      return;
    }
    x_d_.col(fingers_[i]) = x_d[i];
  }
  // Tick k runs at t = k / rate; run those that start before the end of this scene step
  // (computed from the count, so there is no drift over many steps).
  const double end = context.time + context.dt;
  while (static_cast<double>(ticks_) / rate() < end - 1e-9 / rate()) {
    Tick();
    ++ticks_;
  }
  UpdateOutputs();
}

// ---------------------------------------------------------------------------------------------

void MotorTrajectory::Init() {
  hand->EnsureInitialized();
  const int nm = hand->model().num_motors();
  const std::vector<double>& t = times();
  const std::vector<double>& p = positions();
  PLIANT_CHECK_INPUT(!t.empty(), Where(times, *this), Describe(), ": times is empty");
  for (std::size_t j = 1; j < t.size(); ++j)
    PLIANT_CHECK_INPUT(t[j] > t[j - 1], Where(times, *this), Describe(), ": times[", j,
                       "] = ", t[j], " s does not follow times[", j - 1, "] = ", t[j - 1], " s");
  PLIANT_CHECK_INPUT(p.size() == t.size() * std::size_t(nm), Where(positions, *this), Describe(),
                     ": positions has ", p.size(), " values, expected motors x times = ", nm,
                     " x ", t.size(), " = ", t.size() * std::size_t(nm));
  for (std::size_t j = 0; j < t.size(); ++j) {
    for (int k = 0; k < nm; ++k) {
      const Motor& motor = hand->model().motors()[k];
      const double v = p[j * nm + k];
      PLIANT_CHECK_INPUT(std::isfinite(v) && v >= motor.lower && v <= motor.upper,
                         Where(positions, *this), Describe(), ": waypoint ", j, " (t = ", t[j],
                         " s): motor ", k, " '", motor.name, "' = ", v,
                         " rad is outside its limits [", motor.lower, ", ", motor.upper, "]");
    }
  }
}

Eigen::VectorXd MotorTrajectory::At(double time) const {
  const std::vector<double>& t = times();
  const int nm = hand->model().num_motors();
  const Eigen::Map<const Eigen::MatrixXd> p(positions().data(), nm, Eigen::Index(t.size()));
  if (time <= t.front()) return p.col(0);
  if (time >= t.back()) return p.col(Eigen::Index(t.size()) - 1);
  const auto j = Eigen::Index(std::upper_bound(t.begin(), t.end(), time) - t.begin());
  const double s = (time - t[j - 1]) / (t[j] - t[j - 1]);
  return (1 - s) * p.col(j - 1) + s * p.col(j);
}

void MotorTrajectory::Reset() { hand->SetMotorPositions(At(0.0)); }

void MotorTrajectory::OnBeginStep(const core::StepContext& context) {
  hand->SetMotorPositions(At(context.time + context.dt));
}

PLIANT_REGISTER_COMPONENT(SchunkHand, "Robot",
                          "A robot hand from a URDF (default: the SCHUNK S5FH) with mechanical "
                          "synergies; outputs fingertip positions and link poses");
PLIANT_REGISTER_COMPONENT(FingertipTargets, "Controller",
                          "Desired fingertip positions of the fingers in contact");
PLIANT_REGISTER_COMPONENT(MotorTrajectory, "Controller",
                          "Motor positions interpolated in time between waypoints, set on a hand "
                          "every step");
PLIANT_REGISTER_COMPONENT(CLIKController, "Controller",
                          "Closed-loop inverse kinematics of the synergy Jacobian driving a "
                          "hand's motors towards fingertip targets");

}  // namespace pliant::hand
