// The cost terms of thesis §5.4 (Fig. 5.2): task costs (§5.4.1), soft constraints (§5.4.2) and,
// through ReturnCost, the terminal cost (§5.4.3).
//
// Every addExpansion adds into the expansion it is given (value included), so a stage's
// expansion is the sum over its active terms without temporaries. Fixed-size Eigen types only:
// these run for every step of every solver iteration and allocate nothing.

#include "doggy/problems/cost_terms.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace doggy::problems {
namespace {

constexpr int kQ = Model::kQ;            // link angles q
constexpr int kQd = Model::kQd;          // link velocities q̇
constexpr int kThetad = Model::kThetad;  // motor velocities θ̇

void requireWeight(double weight, const char* what) {
  if (!(weight >= 0.0) || !std::isfinite(weight)) {
    throw std::invalid_argument(std::string(what) + ": the weight must be finite and non-negative");
  }
}

void requireBarrier(const Barrier& barrier, const char* what) {
  if (!(barrier.steepness >= 1.0) || !std::isfinite(barrier.steepness)) {
    throw std::invalid_argument(std::string(what) + ": the barrier steepness must be finite and at least 1");
  }
}

}  // namespace

void CostExpansion::setZero() {
  value = 0.0;
  lx.setZero();
  lu.setZero();
  lxx.setZero();
  luu.setZero();
  lux.setZero();
}

// --- Barrier (thesis §5.4.2, Fig. 5.3) ---------------------------------------------------------

double Barrier::evaluate(double z, double* first, double* second) const {
  const double gamma = steepness;
  if (shape == BarrierShape::kPower) {
    // |z|^(2γ) rather than z^(2γ): the same for integer γ, and defined for every γ ≥ 1, where it
    // is still even and twice continuously differentiable (b'' = 2γ(2γ−1)|z|^(2γ−2)).
    const double p = 2.0 * gamma;
    const double a = std::abs(z);
    // One power for all three; pow(0, 0) = 1 (γ = 1). For integer 2γ (the thesis' γ = 8) by
    // repeated squaring, which is exact and several times cheaper than pow (the barriers are
    // evaluated at every step of every iteration).
    double a_p2 = 1.0;
    const double exponent = p - 2.0;
    if (exponent == std::floor(exponent) && exponent <= 64.0) {
      double base = a;
      for (auto e = static_cast<unsigned>(exponent); e != 0; e >>= 1) {
        if ((e & 1U) != 0) a_p2 *= base;
        base *= base;
      }
    } else {
      a_p2 = std::pow(a, exponent);
    }
    if (first != nullptr) *first = std::copysign(p * a * a_p2, z);
    if (second != nullptr) *second = p * (p - 1.0) * a_p2;
    return a * a * a_p2;
  }
  // (cosh(γz) − 1)/(cosh γ − 1) written as (sinh(γz/2)/sinh(γ/2))², since cosh t − 1 = 2 sinh²(t/2):
  // no cancellation near z = 0.
  const double scale = 1.0 / (2.0 * std::sinh(0.5 * gamma) * std::sinh(0.5 * gamma));  // 1/(cosh γ − 1)
  if (first != nullptr) *first = gamma * std::sinh(gamma * z) * scale;
  if (second != nullptr) *second = gamma * gamma * std::cosh(gamma * z) * scale;
  const double ratio = std::sinh(0.5 * gamma * z) / std::sinh(0.5 * gamma);
  return ratio * ratio;
}

// --- Hit position, thesis §5.4.1 "Wait and Hit": w_p ‖f_kin(q) − p_d‖² --------------------------

HitPositionCost::HitPositionCost(const robot::RigidChain& chain, const Eigen::Vector3d& target_m,
                                 double weight_per_m2)
    : chain_(&chain), target_m_(target_m), weight_(weight_per_m2) {
  requireWeight(weight_per_m2, "HitPositionCost");
}

double HitPositionCost::value(const State& x, const Input& /*u*/) const {
  const Eigen::Vector3d residual_m = chain_->headPosition(x.segment<3>(kQ)) - target_m_;
  return weight_ * residual_m.squaredNorm();
}

void HitPositionCost::addExpansion(const State& x, const Input& /*u*/, CostExpansion& e) const {
  // Gauss–Newton: the residual's curvature (second derivatives of f_kin) is dropped, which keeps
  // the Hessian positive semidefinite; it is exact where the head is on target.
  const robot::RigidChain::Poses poses = chain_->poses(x.segment<3>(kQ));
  const Eigen::Vector3d head_m = poses.head.translation();
  const Eigen::Vector3d residual_m = head_m - target_m_;
  const Eigen::Matrix3d jacobian = robot::RigidChain::pointJacobian(poses, 2, head_m);  // ∂f_kin/∂q
  e.value += weight_ * residual_m.squaredNorm();
  e.lx.segment<3>(kQ).noalias() += (2.0 * weight_) * jacobian.transpose() * residual_m;
  e.lxx.block<3, 3>(kQ, kQ).noalias() += (2.0 * weight_) * jacobian.transpose() * jacobian;
}

// --- Hit velocity, thesis §5.4.1, eq. (5.6): w_v ‖J(q) q̇ − v_d‖² ---------------------------------

HitVelocityCost::HitVelocityCost(const robot::RigidChain& chain, const Eigen::Vector3d& target_mps,
                                 double weight_s2_per_m2)
    : chain_(&chain), target_mps_(target_mps), weight_(weight_s2_per_m2) {
  requireWeight(weight_s2_per_m2, "HitVelocityCost");
}

double HitVelocityCost::value(const State& x, const Input& /*u*/) const {
  const Eigen::Vector3d residual_mps =
      robot::headVelocity(*chain_, Eigen::Vector3d(x.segment<3>(kQ)), Eigen::Vector3d(x.segment<3>(kQd))) -
      target_mps_;
  return weight_ * residual_mps.squaredNorm();
}

void HitVelocityCost::addExpansion(const State& x, const Input& /*u*/, CostExpansion& e) const {
  // The residual depends on (q, q̇), the first six states: ∂r/∂q = ∂(J q̇)/∂q, ∂r/∂q̇ = J(q).
  const Eigen::Vector3d q = x.segment<3>(kQ);
  const Eigen::Vector3d qd = x.segment<3>(kQd);
  const Eigen::Matrix3d jacobian = chain_->headJacobian(q);
  Eigen::Matrix<double, 3, 6> residual_jacobian;
  residual_jacobian.leftCols<3>() = chain_->headVelocityJacobianWrtAngles(q, qd);
  residual_jacobian.rightCols<3>() = jacobian;
  const Eigen::Vector3d residual_mps = jacobian * qd - target_mps_;
  e.value += weight_ * residual_mps.squaredNorm();
  e.lx.segment<6>(kQ).noalias() += (2.0 * weight_) * residual_jacobian.transpose() * residual_mps;
  e.lxx.block<6, 6>(kQ, kQ).noalias() += (2.0 * weight_) * residual_jacobian.transpose() * residual_jacobian;
}

// --- Return to the initial position, thesis §5.4.1 (and terminal cost §5.4.3) -------------------

ReturnCost::ReturnCost(double position_weight_per_rad2, double velocity_weight_s2_per_rad2,
                       const Eigen::Vector3d& rest_pose_rad)
    : position_weight_(position_weight_per_rad2), velocity_weight_(velocity_weight_s2_per_rad2),
      rest_pose_rad_(rest_pose_rad) {
  requireWeight(position_weight_per_rad2, "ReturnCost (position)");
  requireWeight(velocity_weight_s2_per_rad2, "ReturnCost (velocity)");
  if (!rest_pose_rad.allFinite()) throw std::invalid_argument("ReturnCost: the rest pose must be finite");
}

double ReturnCost::value(const State& x, const Input& /*u*/) const {
  return position_weight_ * (x.segment<3>(kQ) - rest_pose_rad_).squaredNorm() +
         velocity_weight_ * x.segment<3>(kQd).squaredNorm();
}

void ReturnCost::addExpansion(const State& x, const Input& u, CostExpansion& e) const {
  e.value += value(x, u);
  e.lx.segment<3>(kQ) += (2.0 * position_weight_) * (x.segment<3>(kQ) - rest_pose_rad_);
  e.lx.segment<3>(kQd) += (2.0 * velocity_weight_) * x.segment<3>(kQd);
  e.lxx.diagonal().segment<3>(kQ).array() += 2.0 * position_weight_;
  e.lxx.diagonal().segment<3>(kQd).array() += 2.0 * velocity_weight_;
}

// --- Motor torque, thesis §5.4.1: w_u ‖u‖² -------------------------------------------------------

TorqueCost::TorqueCost(double weight_per_Nm2) : weight_(weight_per_Nm2) {
  requireWeight(weight_per_Nm2, "TorqueCost");
}

double TorqueCost::value(const State& /*x*/, const Input& u) const { return weight_ * u.squaredNorm(); }

void TorqueCost::addExpansion(const State& x, const Input& u, CostExpansion& e) const {
  e.value += value(x, u);
  e.lu += (2.0 * weight_) * u;
  e.luu.diagonal().array() += 2.0 * weight_;
}

// --- Vibration reduction, thesis §5.4.1: w_vib ‖q̇ − θ̇‖² -----------------------------------------

VibrationCost::VibrationCost(double weight_s2_per_rad2) : weight_(weight_s2_per_rad2) {
  requireWeight(weight_s2_per_rad2, "VibrationCost");
}

double VibrationCost::value(const State& x, const Input& /*u*/) const {
  return weight_ * (x.segment<3>(kQd) - x.segment<3>(kThetad)).squaredNorm();
}

void VibrationCost::addExpansion(const State& x, const Input& u, CostExpansion& e) const {
  const Eigen::Vector3d difference = x.segment<3>(kQd) - x.segment<3>(kThetad);
  const double w2 = 2.0 * weight_;
  e.value += value(x, u);
  e.lx.segment<3>(kQd) += w2 * difference;
  e.lx.segment<3>(kThetad) -= w2 * difference;
  e.lxx.block<3, 3>(kQd, kQd).diagonal().array() += w2;
  e.lxx.block<3, 3>(kThetad, kThetad).diagonal().array() += w2;
  e.lxx.block<3, 3>(kQd, kThetad).diagonal().array() -= w2;
  e.lxx.block<3, 3>(kThetad, kQd).diagonal().array() -= w2;
}

// --- Joint-limit barrier, thesis §5.4.2 "State Constraints" -------------------------------------

JointLimitBarrier::JointLimitBarrier(const Eigen::Vector3d& lower_rad, const Eigen::Vector3d& upper_rad,
                                     double weight, const Barrier& barrier)
    : centre_rad_(0.5 * (lower_rad + upper_rad)),
      half_range_rad_(0.5 * (upper_rad - lower_rad)),
      weight_(weight),
      barrier_(barrier) {
  requireWeight(weight, "JointLimitBarrier");
  requireBarrier(barrier, "JointLimitBarrier");
  if (!((upper_rad - lower_rad).array() > 0.0).all() || !lower_rad.allFinite() || !upper_rad.allFinite()) {
    throw std::invalid_argument("JointLimitBarrier: every lower limit must be below its upper limit");
  }
}

double JointLimitBarrier::value(const State& x, const Input& /*u*/) const {
  double sum = 0.0;
  for (int i = 0; i < 3; ++i) sum += barrier_.evaluate((x(kQ + i) - centre_rad_(i)) / half_range_rad_(i));
  return weight_ * sum;
}

void JointLimitBarrier::addExpansion(const State& x, const Input& /*u*/, CostExpansion& e) const {
  for (int i = 0; i < 3; ++i) {
    const double inverse_half_range = 1.0 / half_range_rad_(i);
    double first = 0.0, second = 0.0;
    const double b = barrier_.evaluate((x(kQ + i) - centre_rad_(i)) * inverse_half_range, &first, &second);
    e.value += weight_ * b;
    e.lx(kQ + i) += weight_ * first * inverse_half_range;
    e.lxx(kQ + i, kQ + i) += weight_ * second * inverse_half_range * inverse_half_range;
  }
}

// --- Torque barrier, thesis §5.4.2 "Input Constraints", eq. (5.7) -------------------------------

TorqueBarrier::TorqueBarrier(double torque_limit_Nm, double weight, const Barrier& barrier)
    : torque_limit_Nm_(torque_limit_Nm), weight_(weight), barrier_(barrier) {
  requireWeight(weight, "TorqueBarrier");
  requireBarrier(barrier, "TorqueBarrier");
  if (!(torque_limit_Nm > 0.0) || !std::isfinite(torque_limit_Nm)) {
    throw std::invalid_argument("TorqueBarrier: the torque limit must be positive and finite");
  }
}

double TorqueBarrier::value(const State& /*x*/, const Input& u) const {
  double sum = 0.0;
  for (int i = 0; i < 3; ++i) sum += barrier_.evaluate(u(i) / torque_limit_Nm_);
  return weight_ * sum;
}

void TorqueBarrier::addExpansion(const State& /*x*/, const Input& u, CostExpansion& e) const {
  const double inverse_limit = 1.0 / torque_limit_Nm_;
  for (int i = 0; i < 3; ++i) {
    double first = 0.0, second = 0.0;
    const double b = barrier_.evaluate(u(i) * inverse_limit, &first, &second);
    e.value += weight_ * b;
    e.lu(i) += weight_ * first * inverse_limit;
    e.luu(i, i) += weight_ * second * inverse_limit * inverse_limit;
  }
}

// --- Command damping, thesis §5.4.2 "Damping": δ ‖u − u_ref‖² -----------------------------------

CommandDamping::CommandDamping(double weight_per_Nm2, const Input& reference_Nm)
    : weight_(weight_per_Nm2), reference_Nm_(reference_Nm) {
  requireWeight(weight_per_Nm2, "CommandDamping");
}

double CommandDamping::value(const State& /*x*/, const Input& u) const { return valueAbout(u, reference_Nm_); }

void CommandDamping::addExpansion(const State& /*x*/, const Input& u, CostExpansion& e) const {
  addExpansionAbout(u, reference_Nm_, e);
}

double CommandDamping::valueAbout(const Input& u, const Input& reference_Nm) const {
  return weight_ * (u - reference_Nm).squaredNorm();
}

void CommandDamping::addExpansionAbout(const Input& u, const Input& reference_Nm, CostExpansion& e) const {
  e.value += valueAbout(u, reference_Nm);
  e.lu += (2.0 * weight_) * (u - reference_Nm);
  e.luu.diagonal().array() += 2.0 * weight_;
}

}  // namespace doggy::problems
