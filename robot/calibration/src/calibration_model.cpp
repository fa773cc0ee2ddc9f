#include "doggy/calibration/calibration_model.hpp"

#include <cmath>
#include <stdexcept>

#include <Eigen/Geometry>

#include "doggy/robot/kinematics.hpp"
#include "doggy/robot/rk4.hpp"

namespace doggy::calibration {

std::string dynamicsParameterName(CalibrationModelKind kind, int index) {
  using Layout = DynamicsParameterLayout<5>;  // the rigid layout is its prefix
  const int size = kind == CalibrationModelKind::kRigid ? DynamicsParameterLayout<3>::kSize : Layout::kSize;
  if (index < 0 || index >= size) throw std::out_of_range("dynamicsParameterName: index out of range");
  const auto entry = [](const char* key, int i) { return std::string(key) + "[" + std::to_string(i) + "]"; };
  if (index == Layout::kKpwm) return "k_pwm_Nm_per_V";
  if (index == Layout::kKmi) return "k_mi_Nm_s_per_rad";
  if (index < Layout::kCoulombFriction) return entry("joints.motor_inertia_kgm2", index - Layout::kMotorInertia);
  if (index < Layout::kBeltStiffness) return entry("joints.coulomb_friction_Nm", index - Layout::kCoulombFriction);
  if (index < Layout::kBeltDamping) return entry("joints.belt_stiffness_Nm_per_rad", index - Layout::kBeltStiffness);
  if (index < Layout::kBearingStiffness) return entry("joints.belt_damping_Nms_per_rad", index - Layout::kBeltDamping);
  if (index < Layout::kBearingDamping) return entry("bearing.stiffness_Nm_per_rad", index - Layout::kBearingStiffness);
  return entry("bearing.damping_Nms_per_rad", index - Layout::kBearingDamping);
}

template <int NL>
Eigen::Matrix<double, DynamicsParameterLayout<NL>::kSize, 1> logDynamicsParameters(
    const robot::RobotParameters& parameters) {
  using Layout = DynamicsParameterLayout<NL>;
  Eigen::Matrix<double, Layout::kSize, 1> lambda;
  const robot::JointParameters& j = parameters.joints;
  lambda(Layout::kKpwm) = parameters.k_pwm();
  lambda(Layout::kKmi) = parameters.k_mi();
  lambda.template segment<3>(Layout::kMotorInertia) = j.motor_inertia_kgm2;
  lambda.template segment<3>(Layout::kCoulombFriction) = j.coulomb_friction_Nm;
  lambda.template segment<3>(Layout::kBeltStiffness) = j.belt_stiffness_Nm_per_rad;
  lambda.template segment<3>(Layout::kBeltDamping) = j.belt_damping_Nms_per_rad;
  if constexpr (NL == 5) {
    lambda.template segment<2>(Layout::kBearingStiffness) = parameters.bearing.stiffness_Nm_per_rad;
    lambda.template segment<2>(Layout::kBearingDamping) = parameters.bearing.damping_Nms_per_rad;
  }
  return lambda.array().log().matrix();
}

template <int NL>
robot::RobotParameters withLogDynamicsParameters(
    const robot::RobotParameters& base,
    const Eigen::Matrix<double, DynamicsParameterLayout<NL>::kSize, 1>& log_parameters) {
  using Layout = DynamicsParameterLayout<NL>;
  const Eigen::Matrix<double, Layout::kSize, 1> value = log_parameters.array().exp().matrix();
  robot::RobotParameters p = base;
  const double k_pwm = value(Layout::kKpwm);
  const double k_mi = value(Layout::kKmi);
  p.motor.back_emf_pwm_s_per_rad = k_mi / (k_pwm * p.motor.supply_voltage_V);
  p.motor.resistance_ohm = k_mi / (k_pwm * k_pwm);
  p.joints.motor_inertia_kgm2 = value.template segment<3>(Layout::kMotorInertia);
  p.joints.coulomb_friction_Nm = value.template segment<3>(Layout::kCoulombFriction);
  p.joints.belt_stiffness_Nm_per_rad = value.template segment<3>(Layout::kBeltStiffness);
  p.joints.belt_damping_Nms_per_rad = value.template segment<3>(Layout::kBeltDamping);
  if constexpr (NL == 5) {
    p.bearing.stiffness_Nm_per_rad = value.template segment<2>(Layout::kBearingStiffness);
    p.bearing.damping_Nms_per_rad = value.template segment<2>(Layout::kBearingDamping);
  }
  return p;
}

namespace {
template <int NL>
robot::RobotParameters checkedParameters(const robot::RobotParameters& base,
                                         const Eigen::Matrix<double, DynamicsParameterLayout<NL>::kSize, 1>& lambda,
                                         int substeps) {
  if (substeps < 1) throw std::invalid_argument("CalibrationDynamics: need at least one substep");
  if (!lambda.allFinite()) throw std::invalid_argument("CalibrationDynamics: non-finite log-parameter");
  return withLogDynamicsParameters<NL>(base, lambda);
}

// out = f_x · in for the flexible-joint model's f_x: the angle rows of f are the rates
// (dq/dt = q̇, dθ/dt = θ̇: rows of the identity), so their rows of f_x · in are rows of in; only
// the NL + 3 rate rows need the product (half of the work with the bearing).
template <int NL, typename Matrix>
void timesStateJacobian(const typename robot::FlexibleJointModel<NL>::StateMatrix& fa, const Matrix& in, Matrix& out) {
  using Model = robot::FlexibleJointModel<NL>;
  out.template middleRows<NL>(Model::kQ) = in.template middleRows<NL>(Model::kQd);
  out.template middleRows<Model::kMotors>(Model::kTheta) = in.template middleRows<Model::kMotors>(Model::kThetad);
  out.template middleRows<NL>(Model::kQd).noalias() = fa.template middleRows<NL>(Model::kQd) * in;
  out.template middleRows<Model::kMotors>(Model::kThetad).noalias() =
      fa.template middleRows<Model::kMotors>(Model::kThetad) * in;
}
}  // namespace

template <int NL>
CalibrationDynamics<NL>::CalibrationDynamics(const robot::RobotParameters& base,
                                             const LogParameters& log_parameters, int substeps, bool coriolis)
    : parameters_(checkedParameters<NL>(base, log_parameters, substeps)),
      log_parameters_(log_parameters),
      discrete_(Model(parameters_, robot::ModelEffects{.coriolis = coriolis, .static_friction = false}),
                parameters_.sample_time_s, substeps, robot::InputHold::kPwm),
      supply_voltage_V_(parameters_.motor.supply_voltage_V),
      // The derived constants exactly as the model computes them, so F here and in
      // robot::DiscreteModel agree to the last bit.
      k_pwm_Nm_per_V_(parameters_.k_pwm()),
      k_mi_Nm_s_per_rad_(parameters_.k_mi()),
      substeps_(substeps) {}

template <int NL>
Eigen::Vector3d CalibrationDynamics<NL>::heldTorque_Nm(const State& x, const Eigen::Vector3d& pwm) const {
  // eq. (3.11): τ_m = k_pwm U_max p − k_mi θ̇.
  return k_pwm_Nm_per_V_ * supply_voltage_V_ * pwm - k_mi_Nm_s_per_rad_ * x.template segment<3>(Model::kThetad);
}

template <int NL>
typename CalibrationDynamics<NL>::State CalibrationDynamics<NL>::step(const State& x,
                                                                      const Eigen::Vector3d& pwm) const {
  return discrete_.step(x, heldTorque_Nm(x, pwm));
}

template <int NL>
typename CalibrationDynamics<NL>::ParameterJacobian CalibrationDynamics<NL>::logParameterPartials(
    const State& argument, const State& f, const CouplingMatrix& f_coupling, const InputMatrix& fb,
    const Eigen::Vector3d& torque_per_log_kpwm) const {
  using Layout = DynamicsParameterLayout<NL>;
  constexpr int kMotors = Model::kMotors;
  constexpr int kBearing = Model::kBearingDof;
  const robot::JointParameters& joints = parameters_.joints;
  const Eigen::Vector3d thetad = argument.template segment<3>(Model::kThetad);
  ParameterJacobian g = ParameterJacobian::Zero();
  g.col(Layout::kKpwm) = fb * torque_per_log_kpwm;
  g.col(Layout::kKmi) = fb * (-k_mi_Nm_s_per_rad_ * thetad);
  const Eigen::Vector3d friction = discrete_.model().motorFriction_Nm(thetad);
  for (int m = 0; m < kMotors; ++m) {
    const int row = Model::kThetad + m;
    // θ̈_m = (τ_c,m + τ_m − τ_fm,m) / b_m (eq. (3.6), motor row): ∂/∂ln b_m = −θ̈_m.
    g(row, Layout::kMotorInertia + m) = -f(row);
    // τ_fm = μ tanh(·) (eq. (3.14)): ∂/∂ln μ_m = −τ_fm,m / b_m, and fb(row, m) = 1/b_m.
    g(row, Layout::kCoulombFriction + m) = -fb(row, m) * friction(m);
  }
  // The coupling torque τ_c,L = k_L δ_L + d_L δ̇_L (eq. (2.2)/(3.18)) is the only place k_L and
  // d_L enter f (the Coriolis terms depend on the link inertia alone), so with the model's own
  // ∂f/∂τ_c,L: ∂f/∂ln k_L = k_L δ_L ∂f/∂τ_c,L and ∂f/∂ln d_L = d_L δ̇_L ∂f/∂τ_c,L.
  const auto coupling = [&](int link, double stiffness, double damping, double deflection, double deflection_rate,
                            int stiffness_column, int damping_column) {
    const State dtau = f_coupling.col(link);
    g.col(stiffness_column) = (stiffness * deflection) * dtau;
    g.col(damping_column) = (damping * deflection_rate) * dtau;
  };
  for (int m = 0; m < kMotors; ++m) {
    const int link = kBearing + m;
    coupling(link, joints.belt_stiffness_Nm_per_rad(m), joints.belt_damping_Nms_per_rad(m),
             argument(Model::kQ + link) - argument(Model::kTheta + m), argument(Model::kQd + link) - thetad(m),
             Layout::kBeltStiffness + m, Layout::kBeltDamping + m);
  }
  if constexpr (kBearing > 0) {
    for (int b = 0; b < kBearing; ++b) {
      coupling(b, parameters_.bearing.stiffness_Nm_per_rad(b), parameters_.bearing.damping_Nms_per_rad(b),
               argument(Model::kQ + b), argument(Model::kQd + b), Layout::kBearingStiffness + b,
               Layout::kBearingDamping + b);
    }
  }
  return g;
}

template <int NL>
typename CalibrationDynamics<NL>::State CalibrationDynamics<NL>::stepWithJacobians(
    const State& x, const Eigen::Vector3d& pwm, StateMatrix& a, ParameterJacobian& j) const {
  const double k_mi = k_mi_Nm_s_per_rad_;
  // With the pwm held, the torque within the sample is u + k_mi (θ̇_n − θ̇(t)) with
  // u = k_pwm U_max p − k_mi θ̇_n (robot::DiscreteModel, InputHold::kPwm): it depends on the
  // stage's θ̇ (−k_mi) but not on x_n, whose θ̇_n cancels; and on λ through k_pwm and k_mi.
  const Eigen::Vector3d u = heldTorque_Nm(x, pwm);
  const Eigen::Vector3d thetad_at_sample = x.template segment<3>(Model::kThetad);
  const Eigen::Vector3d torque_per_log_kpwm = k_pwm_Nm_per_V_ * supply_voltage_V_ * pwm;

  const auto stage_derivative = [&](const State& argument, const StateMatrix& argument_dx,
                                    const ParameterJacobian& argument_dl, State& k, StateMatrix& k_dx,
                                    ParameterJacobian& k_dl) {
    const Eigen::Vector3d thetad = argument.template segment<3>(Model::kThetad);
    const Eigen::Vector3d torque = u + k_mi * (thetad_at_sample - thetad);
    StateMatrix fa;
    InputMatrix fb;
    CouplingMatrix f_coupling;
    discrete_.model().derivativeAndJacobians(argument, torque, k, fa, fb, &f_coupling);
    // ∂f/∂λ at the fixed stage argument (ϑ ∂f/∂ϑ per entry).
    const ParameterJacobian g = logParameterPartials(argument, k, f_coupling, fb, torque_per_log_kpwm);
    // The stage's own θ̇ moves the torque by −k_mi (the back EMF within the sample).
    fa.template middleCols<3>(Model::kThetad) -= k_mi * fb;
    timesStateJacobian<NL>(fa, argument_dx, k_dx);
    timesStateJacobian<NL>(fa, argument_dl, k_dl);
    k_dl += g;  // g is zero on the angle rows
  };
  a.setIdentity();  // the seeds ∂x_n/∂x_n = I and ∂x_n/∂λ = 0, which rk4::step turns into ∂F/∂x_n, ∂F/∂λ
  j.setZero();
  return robot::rk4::step(x, discrete_.sampleTime_s() / substeps_, substeps_, stage_derivative, a, j);
}

template class CalibrationDynamics<3>;
template class CalibrationDynamics<5>;

template Eigen::Matrix<double, DynamicsParameterLayout<3>::kSize, 1> logDynamicsParameters<3>(const robot::RobotParameters&);
template Eigen::Matrix<double, DynamicsParameterLayout<5>::kSize, 1> logDynamicsParameters<5>(const robot::RobotParameters&);
template robot::RobotParameters withLogDynamicsParameters<3>(
    const robot::RobotParameters&, const Eigen::Matrix<double, DynamicsParameterLayout<3>::kSize, 1>&);
template robot::RobotParameters withLogDynamicsParameters<5>(
    const robot::RobotParameters&, const Eigen::Matrix<double, DynamicsParameterLayout<5>::kSize, 1>&);

// --- gyroscopes ---------------------------------------------------------------------------------

namespace {
template <int NL>
int gyroFrameJoint(Gyro gyro) {
  return gyro == Gyro::kBody ? robot::yawJointIndex<NL>() : NL - 1;
}
}  // namespace

template <int NL>
Eigen::Matrix<double, 3, NL> gyroAngleJacobian(const robot::SerialChain<NL>& chain, Gyro gyro,
                                               const Eigen::Matrix<double, NL, 1>& q,
                                               const Eigen::Matrix<double, NL, 1>& qd) {
  const auto poses = chain.poses(q);
  const int frame_joint = gyroFrameJoint<NL>(gyro);
  const Eigen::Matrix3d frame_rotation =
      gyro == Gyro::kBody ? poses.rotation[static_cast<std::size_t>(frame_joint)] : Eigen::Matrix3d(poses.head.linear());
  Eigen::Matrix<double, 3, NL> jac = Eigen::Matrix<double, 3, NL>::Zero();
  Eigen::Vector3d inner_rate = Eigen::Vector3d::Zero();  // Σ_{i≤k} z_i q̇_i, world coordinates
  for (int k = 0; k <= frame_joint; ++k) {
    const Eigen::Vector3d& axis = poses.axis[static_cast<std::size_t>(k)];
    inner_rate += axis * qd(k);
    jac.col(k) = -frame_rotation.transpose() * axis.cross(inner_rate);
  }
  return jac;
}

template <int NL>
Eigen::Vector3d predictGyro(const robot::SerialChain<NL>& chain, Gyro gyro,
                            const typename robot::FlexibleJointModel<NL>::State& x,
                            const Eigen::Vector4d& mounting_wxyz, const Eigen::Vector3d& bias_rad_per_s,
                            Eigen::Matrix<double, 3, robot::FlexibleJointModel<NL>::kStates>* d_state,
                            Eigen::Matrix<double, 3, 4>* d_quaternion) {
  using Model = robot::FlexibleJointModel<NL>;
  const Eigen::Matrix<double, NL, 1> q = x.template segment<NL>(Model::kQ);
  const Eigen::Matrix<double, NL, 1> qd = x.template segment<NL>(Model::kQd);
  // The frame's angular velocity in its own coordinates, G(q) q̇: the robot's gyro maps.
  const Eigen::Matrix<double, 3, NL> map =
      gyro == Gyro::kBody ? robot::bodyAngularVelocityMap(chain, q) : robot::headAngularVelocityMap(chain, q);
  const Eigen::Vector3d rate = map * qd;
  const double w = mounting_wxyz(0);
  const Eigen::Vector3d v = mounting_wxyz.tail<3>();
  const Eigen::Matrix3d rotation = Eigen::Quaterniond(w, v(0), v(1), v(2)).toRotationMatrix();
  if (d_state != nullptr) {
    d_state->setZero();
    d_state->template middleCols<NL>(Model::kQ) = rotation * gyroAngleJacobian<NL>(chain, gyro, q, qd);
    d_state->template middleCols<NL>(Model::kQd) = rotation * map;
  }
  if (d_quaternion != nullptr) {
    // R r = r + 2w (v × r) + 2 v × (v × r) for a unit quaternion (w, v); its derivative along the
    // sphere is all the manifold's tangent directions see.
    const auto skew = [](const Eigen::Vector3d& a) {
      Eigen::Matrix3d s;
      s << 0.0, -a(2), a(1), a(2), 0.0, -a(0), -a(1), a(0), 0.0;
      return s;
    };
    d_quaternion->col(0) = 2.0 * v.cross(rate);
    d_quaternion->template rightCols<3>() =
        -2.0 * w * skew(rate) +
        2.0 * (v.dot(rate) * Eigen::Matrix3d::Identity() + v * rate.transpose() - 2.0 * rate * v.transpose());
  }
  return rotation * rate + bias_rad_per_s;  // eq. (4.5)/(4.6)
}

template Eigen::Matrix<double, 3, 3> gyroAngleJacobian<3>(const robot::SerialChain<3>&, Gyro, const Eigen::Matrix<double, 3, 1>&,
                                                          const Eigen::Matrix<double, 3, 1>&);
template Eigen::Matrix<double, 3, 5> gyroAngleJacobian<5>(const robot::SerialChain<5>&, Gyro, const Eigen::Matrix<double, 5, 1>&,
                                                          const Eigen::Matrix<double, 5, 1>&);
template Eigen::Vector3d predictGyro<3>(const robot::SerialChain<3>&, Gyro, const robot::FlexibleJointModel<3>::State&,
                                        const Eigen::Vector4d&, const Eigen::Vector3d&,
                                        Eigen::Matrix<double, 3, robot::FlexibleJointModel<3>::kStates>*,
                                        Eigen::Matrix<double, 3, 4>*);
template Eigen::Vector3d predictGyro<5>(const robot::SerialChain<5>&, Gyro, const robot::FlexibleJointModel<5>::State&,
                                        const Eigen::Vector4d&, const Eigen::Vector3d&,
                                        Eigen::Matrix<double, 3, robot::FlexibleJointModel<5>::kStates>*,
                                        Eigen::Matrix<double, 3, 4>*);

Eigen::Vector4d quaternionFromRotationVector(const Eigen::Vector3d& rotation_vector_rad) {
  const double angle = rotation_vector_rad.norm();
  // sin(θ/2)/θ by its series below 1e-4 rad, where the quotient loses digits.
  const double half_sinc = angle < 1e-4 ? 0.5 - angle * angle / 48.0 : std::sin(0.5 * angle) / angle;
  Eigen::Vector4d q;
  q << std::cos(0.5 * angle), half_sinc * rotation_vector_rad;
  return q;
}

Eigen::Vector3d rotationVectorFromQuaternion(const Eigen::Vector4d& wxyz) {
  const Eigen::Vector4d q = wxyz(0) < 0.0 ? Eigen::Vector4d(-wxyz) : wxyz;  // the shorter rotation
  const double sin_half = q.tail<3>().norm();
  const double angle = 2.0 * std::atan2(sin_half, q(0));
  const double scale = sin_half < 1e-12 ? 2.0 / q(0) : angle / sin_half;
  return scale * q.tail<3>();
}

}  // namespace doggy::calibration
