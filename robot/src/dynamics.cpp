#include "doggy/robot/dynamics.hpp"

#include <cmath>
#include <limits>

#include "doggy/robot/small_linear_algebra.hpp"

namespace doggy::robot {

namespace {
// tanh through one exp of a non-positive argument (no overflow) instead of libm's tanh, which goes
// through expm1 at about twice the cost; the friction is evaluated 16 times per sample and
// motor. Accurate to a few ulp in absolute terms (relative accuracy degrades only for |x| below
// 1e-8, where the friction torque is below 1e-8 μ anyway).
double fastTanh(double x) {
  const double e = std::exp(-2.0 * std::abs(x));
  return std::copysign((1.0 - e) / (1.0 + e), x);
}
}  // namespace

double sigmoidFriction_Nm(double coulomb_Nm, double slope_s_per_rad, double velocity_rad_per_s,
                          double* derivative) {
  // 2μ(σ(sθ̇) − ½) = μ tanh(sθ̇/2): the tanh form is the same function without the overflow of
  // exp(−sθ̇) for large negative velocities.
  const double t = fastTanh(0.5 * slope_s_per_rad * velocity_rad_per_s);
  if (derivative != nullptr) *derivative = coulomb_Nm * 0.5 * slope_s_per_rad * (1.0 - t * t);
  return coulomb_Nm * t;
}

double stribeckFriction_Nm(double coulomb_Nm, double static_Nm, double stribeck_velocity_rad_per_s,
                           double slope_s_per_rad, double velocity_rad_per_s, double* derivative) {
  const double ratio = velocity_rad_per_s / stribeck_velocity_rad_per_s;
  const double bump = std::exp(-ratio * ratio);
  const double level = coulomb_Nm + (static_Nm - coulomb_Nm) * bump;
  const double t = fastTanh(0.5 * slope_s_per_rad * velocity_rad_per_s);
  if (derivative != nullptr) {
    const double dlevel = (static_Nm - coulomb_Nm) * bump * (-2.0 * ratio / stribeck_velocity_rad_per_s);
    *derivative = dlevel * t + level * 0.5 * slope_s_per_rad * (1.0 - t * t);
  }
  return level * t;
}

namespace {
// Solves with the SPD link inertia. 3 × 3: the closed-form inverse (small_linear_algebra.hpp; M is
// far from singular over every configuration, its smallest eigenvalue a body's inertia about its
// own axis); larger: LLT.
template <int NL>
class InertiaSolver {
 public:
  explicit InertiaSolver(const Eigen::Matrix<double, NL, NL>& m) : llt_(m) {}
  template <typename Rhs>
  Eigen::Matrix<double, NL, Rhs::ColsAtCompileTime> solve(const Eigen::MatrixBase<Rhs>& rhs) const {
    return llt_.solve(rhs);
  }

 private:
  Eigen::LLT<Eigen::Matrix<double, NL, NL>> llt_;
};

template <>
class InertiaSolver<3> {
 public:
  explicit InertiaSolver(const Eigen::Matrix3d& m) {
    // M(q) is positive definite by construction (a sum of JᵀmJ and JᵀIJ with a full-rank
    // Jacobian); a failure would mean corrupt parameters and shows up as NaN in the result.
    if (!invertSymmetricPositiveDefinite3(m, inverse_)) inverse_.setConstant(std::numeric_limits<double>::quiet_NaN());
  }
  template <typename Rhs>
  Eigen::Matrix<double, 3, Rhs::ColsAtCompileTime> solve(const Eigen::MatrixBase<Rhs>& rhs) const {
    return inverse_.lazyProduct(rhs);
  }

 private:
  Eigen::Matrix3d inverse_;
};
}  // namespace

template <int NL>
FlexibleJointModel<NL>::FlexibleJointModel(const RobotParameters& parameters, ModelEffects effects)
    : parameters_(parameters), effects_(effects), chain_(makeChain<NL>(parameters)), fast_inertia_(chain_) {
  const JointParameters& j = parameters.joints;
  if constexpr (kBearingDof > 0) {
    stiffness_Nm_per_rad_ << parameters.bearing.stiffness_Nm_per_rad, j.belt_stiffness_Nm_per_rad;
    damping_Nms_per_rad_ << parameters.bearing.damping_Nms_per_rad, j.belt_damping_Nms_per_rad;
  } else {
    stiffness_Nm_per_rad_ = j.belt_stiffness_Nm_per_rad;
    damping_Nms_per_rad_ = j.belt_damping_Nms_per_rad;
  }
  motor_inertia_kgm2_ = j.motor_inertia_kgm2;
}

template <int NL>
typename FlexibleJointModel<NL>::LinkMatrix FlexibleJointModel<NL>::massMatrix(const LinkVector& q) const {
  if constexpr (NL == 3) {
    return fast_inertia_.massMatrix(q);
  } else {
    return chain_.massMatrix(q);
  }
}

template <int NL>
void FlexibleJointModel<NL>::massMatrixAndDerivatives(
    const LinkVector& q, LinkMatrix& m, std::array<LinkMatrix, SerialChain<NL>::kJointCount>& dm_dq) const {
  if constexpr (NL == 3) {
    fast_inertia_.massMatrixAndDerivatives(q, m, dm_dq);
  } else {
    chain_.massMatrixAndDerivatives(q, m, dm_dq);
  }
}

template <int NL>
typename FlexibleJointModel<NL>::LinkVector FlexibleJointModel<NL>::couplingTorque_Nm(
    const State& x) const {
  LinkVector deflection = x.template segment<NL>(kQ);
  LinkVector deflection_rate = x.template segment<NL>(kQd);
  deflection.template tail<kMotors>() -= x.template segment<kMotors>(kTheta);
  deflection_rate.template tail<kMotors>() -= x.template segment<kMotors>(kThetad);
  return stiffness_Nm_per_rad_.cwiseProduct(deflection) + damping_Nms_per_rad_.cwiseProduct(deflection_rate);
}

template <int NL>
Eigen::Vector3d FlexibleJointModel<NL>::motorFriction_Nm(const Eigen::Vector3d& thetad,
                                                         Eigen::Vector3d* derivative) const {
  const JointParameters& j = parameters_.joints;
  Eigen::Vector3d torque;
  for (int i = 0; i < kMotors; ++i) {
    double d = 0.0;
    if (effects_.static_friction) {
      torque(i) = stribeckFriction_Nm(j.coulomb_friction_Nm(i), parameters_.plant_effects.static_friction_Nm(i),
                                      parameters_.plant_effects.stribeck_velocity_rad_per_s,
                                      j.friction_sigmoid_slope_s_per_rad, thetad(i), &d);
    } else {
      torque(i) = sigmoidFriction_Nm(j.coulomb_friction_Nm(i), j.friction_sigmoid_slope_s_per_rad, thetad(i), &d);
    }
    if (derivative != nullptr) (*derivative)(i) = d;
  }
  return torque;
}

template <int NL>
typename FlexibleJointModel<NL>::State FlexibleJointModel<NL>::derivative(const State& x,
                                                                          const Input& u) const {
  const LinkVector q = x.template segment<NL>(kQ);
  const LinkVector qd = x.template segment<NL>(kQd);
  const LinkVector tau_c = couplingTorque_Nm(x);
  LinkVector link_torque = tau_c;
  LinkMatrix m;
  if (effects_.coriolis) {
    std::array<LinkMatrix, SerialChain<NL>::kJointCount> dm_dq;
    massMatrixAndDerivatives(q, m, dm_dq);
    link_torque += SerialChain<NL>::coriolis(dm_dq, qd);
  } else {
    m = massMatrix(q);
  }
  const Eigen::Vector3d thetad = x.template segment<kMotors>(kThetad);
  State f;
  f.template segment<NL>(kQ) = qd;
  f.template segment<NL>(kQd) = -InertiaSolver<NL>(m).solve(link_torque);  // eq. (3.6)/(3.20), 2nd row
  f.template segment<kMotors>(kTheta) = thetad;
  // Motor side sees only the belt torques, the last three entries of τ_cfb (§3.3).
  f.template segment<kMotors>(kThetad) =
      (tau_c.template tail<kMotors>() + u - motorFriction_Nm(thetad)).cwiseQuotient(motor_inertia_kgm2_);
  return f;
}

template <int NL>
void FlexibleJointModel<NL>::derivativeAndJacobians(const State& x, const Input& u, State& f,
                                                    StateMatrix& a, InputMatrix& b,
                                                    CouplingMatrix* coupling) const {
  const LinkVector q = x.template segment<NL>(kQ);
  const LinkVector qd = x.template segment<NL>(kQd);
  const LinkVector tau_c = couplingTorque_Nm(x);
  LinkMatrix m;
  std::array<LinkMatrix, SerialChain<NL>::kJointCount> dm_dq;
  massMatrixAndDerivatives(q, m, dm_dq);

  LinkVector link_torque = tau_c;
  LinkMatrix dc_dqd = LinkMatrix::Zero();
  LinkMatrix dc_dq = LinkMatrix::Zero();
  if (effects_.coriolis) {
    link_torque += SerialChain<NL>::coriolis(dm_dq, qd, &dc_dqd);
    dc_dq = chain_.coriolisAngleJacobian(q, qd);
  }
  const InertiaSolver<NL> llt(m);
  const LinkVector qdd = -llt.solve(link_torque);

  Eigen::Vector3d friction_slope;
  const Eigen::Vector3d thetad = x.template segment<kMotors>(kThetad);
  const Eigen::Vector3d friction = motorFriction_Nm(thetad, &friction_slope);
  const Eigen::Vector3d inv_b = motor_inertia_kgm2_.cwiseInverse();

  f.template segment<NL>(kQ) = qd;
  f.template segment<NL>(kQd) = qdd;
  f.template segment<kMotors>(kTheta) = thetad;
  f.template segment<kMotors>(kThetad) = (tau_c.template tail<kMotors>() + u - friction).cwiseProduct(inv_b);

  a.setZero();
  b.setZero();
  a.template block<NL, NL>(kQ, kQd).setIdentity();
  a.template block<kMotors, kMotors>(kTheta, kThetad).setIdentity();

  // q̈ = −M⁻¹(τ_c + c):  ∂q̈/∂q_k = −M⁻¹((∂M/∂q_k) q̈ + ∂τ_c/∂q_k + ∂c/∂q_k).
  LinkMatrix rhs_q;
  for (int k = 0; k < NL; ++k) rhs_q.col(k) = dm_dq[static_cast<std::size_t>(k)] * qdd;
  rhs_q += stiffness_Nm_per_rad_.asDiagonal();
  rhs_q += dc_dq;
  a.template block<NL, NL>(kQd, kQ) = -llt.solve(rhs_q);
  const LinkMatrix rhs_qd = LinkMatrix(damping_Nms_per_rad_.asDiagonal()) + dc_dqd;
  a.template block<NL, NL>(kQd, kQd) = -llt.solve(rhs_qd);
  // θ enters τ_c with the opposite sign on the last three link coordinates.
  Eigen::Matrix<double, NL, kMotors> k_theta = Eigen::Matrix<double, NL, kMotors>::Zero();
  Eigen::Matrix<double, NL, kMotors> d_theta = Eigen::Matrix<double, NL, kMotors>::Zero();
  k_theta.template bottomRows<kMotors>() = stiffness_Nm_per_rad_.template tail<kMotors>().asDiagonal();
  d_theta.template bottomRows<kMotors>() = damping_Nms_per_rad_.template tail<kMotors>().asDiagonal();
  a.template block<NL, kMotors>(kQd, kTheta) = llt.solve(k_theta);
  a.template block<NL, kMotors>(kQd, kThetad) = llt.solve(d_theta);

  // θ̈ = B⁻¹(τ_c,motor + u − τ_fm(θ̇)).
  const Eigen::Vector3d ks = stiffness_Nm_per_rad_.template tail<kMotors>();
  const Eigen::Vector3d ds = damping_Nms_per_rad_.template tail<kMotors>();
  for (int i = 0; i < kMotors; ++i) {
    const int row = kThetad + i;
    const int link = kBearingDof + i;
    a(row, kQ + link) = ks(i) * inv_b(i);
    a(row, kQd + link) = ds(i) * inv_b(i);
    a(row, kTheta + i) = -ks(i) * inv_b(i);
    a(row, kThetad + i) = -(ds(i) + friction_slope(i)) * inv_b(i);
    b(row, i) = inv_b(i);
  }
  if (coupling != nullptr) {
    // τ_cfb enters q̈ as −M⁻¹ τ_cfb and each motor's θ̈ through its own belt, +τ_c / b_m.
    coupling->setZero();
    coupling->template middleRows<NL>(kQd) = -llt.solve(LinkMatrix::Identity());
    for (int i = 0; i < kMotors; ++i) (*coupling)(kThetad + i, kBearingDof + i) = inv_b(i);
  }
}

template <int NL>
double FlexibleJointModel<NL>::energy_J(const State& x) const {
  const LinkVector q = x.template segment<NL>(kQ);
  const LinkVector qd = x.template segment<NL>(kQd);
  const Eigen::Vector3d thetad = x.template segment<kMotors>(kThetad);
  LinkVector deflection = q;
  deflection.template tail<kMotors>() -= x.template segment<kMotors>(kTheta);
  return 0.5 * qd.dot(massMatrix(q) * qd) + 0.5 * thetad.dot(motor_inertia_kgm2_.cwiseProduct(thetad)) +
         0.5 * deflection.dot(stiffness_Nm_per_rad_.cwiseProduct(deflection));
}

template <int NL>
typename FlexibleJointModel<NL>::State FlexibleJointModel<NL>::restState(const LinkVector& q,
                                                                         const Eigen::Vector3d& theta) {
  State x = State::Zero();
  x.template segment<NL>(kQ) = q;
  x.template segment<kMotors>(kTheta) = theta;
  return x;
}

template class FlexibleJointModel<3>;
template class FlexibleJointModel<5>;

}  // namespace doggy::robot
