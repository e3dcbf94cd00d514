#include "pliant/hand/clik.h"

#include <algorithm>
#include <cmath>

#include "pliant/core/error.h"

namespace pliant::hand {
namespace {

using core::SourceLocation;

void CheckLimitVector(const Eigen::VectorXd& v, int n, const char* field) {
  PLIANT_CHECK_INPUT(v.size() == 0 || v.size() == n, SourceLocation{}, "ClikController: ", field,
                     " has size ", v.size(), ", expected ", n,
                     " (one per motor) or 0 for the model's limits");
}

}  // namespace

ClikController::ClikController(const HandModel& model, ClikOptions options)
    : model_(model),
      options_(std::move(options)),
      data_(model),
      ldlt_(3 * model.num_fingertips()) {  // preallocated (assigning one copies uninit state)
  const SourceLocation here{};
  const int nm = model.num_motors(), nf = model.num_fingertips();
  PLIANT_CHECK_INPUT(std::isfinite(options_.rate) && options_.rate > 0, here,
                     "ClikController: rate = ", options_.rate, " Hz must be > 0");
  PLIANT_CHECK_INPUT(std::isfinite(options_.gain) && options_.gain > 0, here,
                     "ClikController: gain = ", options_.gain, " must be > 0");
  PLIANT_CHECK_INPUT(options_.method != ClikMethod::kDampedLeastSquares ||
                         (std::isfinite(options_.damping) && options_.damping > 0),
                     here, "ClikController: damping = ", options_.damping,
                     " m/rad must be > 0 for damped least squares");
  PLIANT_CHECK_INPUT(!options_.fingers.empty(), here,
                     "ClikController: fingers is empty; name at least one finger in contact");
  controlled_.assign(nf, false);
  for (int f : options_.fingers) {
    PLIANT_CHECK_INPUT(f >= 0 && f < nf, here, "ClikController: finger index ", f,
                       " out of range [0, ", nf, ")");
    PLIANT_CHECK_INPUT(!controlled_[f], here, "ClikController: finger '",
                       model.fingertips()[f].name, "' listed twice");
    controlled_[f] = true;
  }
  CheckLimitVector(options_.lower, nm, "lower");
  CheckLimitVector(options_.upper, nm, "upper");
  CheckLimitVector(options_.velocity_limit, nm, "velocity_limit");
  if (options_.lower.size() == 0) options_.lower = model.motor_lower();
  if (options_.upper.size() == 0) options_.upper = model.motor_upper();
  if (options_.velocity_limit.size() == 0) options_.velocity_limit = model.motor_velocity_limit();
  for (int k = 0; k < nm; ++k) {
    PLIANT_CHECK_INPUT(options_.lower(k) <= options_.upper(k), here, "ClikController: motor '",
                       model.motors()[k].name, "': lower ", options_.lower(k), " > upper ",
                       options_.upper(k));
    PLIANT_CHECK_INPUT(options_.velocity_limit(k) > 0, here, "ClikController: motor '",
                       model.motors()[k].name, "': velocity_limit ", options_.velocity_limit(k),
                       " rad/s must be > 0");
  }
  e_ = Eigen::VectorXd::Zero(3 * nf);
  J_ = Eigen::MatrixXd::Zero(3 * nf, nm);
  JJt_ = Eigen::MatrixXd::Zero(3 * nf, 3 * nf);
  y_ = Eigen::VectorXd::Zero(3 * nf);
  m_dot_ = Eigen::VectorXd::Zero(nm);
  errors_.per_finger = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(options_.fingers.size()));
}

void ClikController::Step(const Eigen::Ref<const Eigen::VectorXd>& m,
                          const Eigen::Ref<const Eigen::Matrix3Xd>& x_d,
                          Eigen::Ref<Eigen::VectorXd> m_next) {
  Step(m, m, x_d, m_next);
}

void ClikController::Step(const Eigen::Ref<const Eigen::VectorXd>& m,
                          const Eigen::Ref<const Eigen::VectorXd>& m_command,
                          const Eigen::Ref<const Eigen::Matrix3Xd>& x_d,
                          Eigen::Ref<Eigen::VectorXd> m_next) {
  const SourceLocation here{};
  const int nm = model_.num_motors(), nf = model_.num_fingertips();
  PLIANT_CHECK_INPUT(x_d.cols() == nf, here, "ClikController::Step: targets have ", x_d.cols(),
                     " columns, expected ", nf, " (one per fingertip)");
  PLIANT_CHECK_INPUT(m_next.size() == nm && m_command.size() == nm, here,
                     "ClikController::Step: m_next / m_command have sizes ", m_next.size(), " / ",
                     m_command.size(), ", expected ", nm);
  ComputeFingertipKinematics(model_, m, &data_);  // checks m's size

  Eigen::Vector3d centroid_error = Eigen::Vector3d::Zero();
  double max_error = 0;
  for (size_t i = 0; i < options_.fingers.size(); ++i) {
    const int f = options_.fingers[i];
    PLIANT_CHECK_INPUT(x_d.col(f).allFinite(), here, "ClikController::Step: target of finger '",
                       model_.fingertips()[f].name, "' is not finite");
    const Eigen::Vector3d e = x_d.col(f) - data_.p_WT.col(f);
    e_.segment<3>(3 * f) = e;
    J_.middleRows<3>(3 * f) = data_.J_hm.middleRows<3>(3 * f);
    errors_.per_finger(static_cast<Eigen::Index>(i)) = e.norm();
    max_error = std::max(max_error, e.norm());
    centroid_error += e;
  }
  errors_.centroid = centroid_error.norm() / static_cast<double>(options_.fingers.size());
  errors_.max = max_error;

  if (options_.method == ClikMethod::kTranspose) {
    m_dot_.noalias() = J_.transpose() * e_;
  } else {
    JJt_.noalias() = J_ * J_.transpose();
    JJt_.diagonal().array() += options_.damping * options_.damping;
    ldlt_.compute(JJt_);
    y_ = ldlt_.solve(e_);
    m_dot_.noalias() = J_.transpose() * y_;
  }
  m_dot_ *= options_.gain;
  double scale = 1;
  for (int k = 0; k < nm; ++k) {
    const double speed = std::abs(m_dot_(k));
    if (speed * scale > options_.velocity_limit(k)) scale = options_.velocity_limit(k) / speed;
  }
  m_dot_ *= scale;
  const double dt = 1.0 / options_.rate;
  for (int k = 0; k < nm; ++k) {
    m_next(k) = std::clamp(m_command(k) + dt * m_dot_(k), options_.lower(k), options_.upper(k));
  }
}

ClikSolveResult ClikController::Solve(const Eigen::Ref<const Eigen::VectorXd>& m0,
                                      const Eigen::Ref<const Eigen::Matrix3Xd>& x_d,
                                      int max_iterations, double tolerance) {
  PLIANT_CHECK_INPUT(max_iterations > 0, SourceLocation{},
                     "ClikController::Solve: max_iterations = ", max_iterations, " must be > 0");
  ClikSolveResult result;
  result.m = m0;
  for (int k = 0; k < model_.num_motors() && k < m0.size(); ++k) {
    result.m(k) = std::clamp(result.m(k), options_.lower(k), options_.upper(k));
  }
  Eigen::VectorXd next(model_.num_motors());
  for (result.iterations = 0; result.iterations < max_iterations; ++result.iterations) {
    Step(result.m, x_d, next);
    if (errors_.max < tolerance) {
      result.converged = true;
      break;
    }
    const double moved = (next - result.m).cwiseAbs().maxCoeff();
    result.m = next;
    if (moved < 1e-12) break;
  }
  SetMotorPositions(model_, result.m, &data_);
  ComputeForwardKinematics(model_, &data_);
  result.errors = Errors(data_.p_WT, x_d);
  result.converged = result.errors.max < tolerance;
  return result;
}

ClikErrors ClikController::Errors(const Eigen::Matrix3Xd& p_WT, const Eigen::Matrix3Xd& x_d) const {
  ClikErrors out;
  out.per_finger.resize(static_cast<Eigen::Index>(options_.fingers.size()));
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < options_.fingers.size(); ++i) {
    const int f = options_.fingers[i];
    const Eigen::Vector3d e = x_d.col(f) - p_WT.col(f);
    out.per_finger(static_cast<Eigen::Index>(i)) = e.norm();
    out.max = std::max(out.max, e.norm());
    sum += e;
  }
  out.centroid = sum.norm() / static_cast<double>(options_.fingers.size());
  return out;
}

}  // namespace pliant::hand
