#pragma once
// The calibration's view of the robot model (thesis §4.2, §4.3): the unknown dynamics parameters
// of ϑ_calib (eq. (4.2)) as one vector of logarithms, the discrete model F with its Jacobians
// with respect to the state AND those parameters, and the gyro measurement models of
// eq. (4.5)/(4.6) with their Jacobians with respect to the state and the mounting rotation.
//
// Everything is built on the project's model (doggy::robot): F is robot::DiscreteModel with the
// pwm held (InputHold::kPwm, the robot's hold), the gyro maps are robot's
// bodyAngularVelocityMap/headAngularVelocityMap. What the model lacks — ∂F/∂ϑ and ∂(G(q) q̇)/∂q —
// is added here by calling it (see calibration_model.cpp for how and why) and tested against
// finite differences of the model itself (tests/unit/test_calibration.cpp).
//
// Why logarithms: every dynamics parameter is positive and they span 0.25 … 8000 in their units.
// Optimising λ = ln ϑ keeps them positive without bounds (Ceres' bounds would make the
// covariance at an active bound meaningless), gives the solver unknowns of one scale, and makes
// the standard deviation of λ the relative standard deviation of ϑ.

#include <string>
#include <vector>

#include <Eigen/Core>

#include "doggy/robot/discrete_model.hpp"
#include "doggy/robot/parameters.hpp"

namespace doggy::calibration {

/// Which model is calibrated: rigid (eq. (3.6), 12 states, §4.2) or with the flexible yaw bearing
/// (eq. (3.20), 16 states, §4.3).
enum class CalibrationModelKind { kRigid, kBearing };

/// Layout of the dynamics-parameter vector λ = ln ϑ_dyn for NL link coordinates (3 rigid, 5
/// bearing): k_pwm, k_mi (one pair, the three motors are identical: docs/parameters.md, `motor`),
/// then b_m, μ_fm, k_s, d_s per joint (yaw, pitch, roll), then for the bearing k_b, d_b (JB1, JB2).
template <int NL>
struct DynamicsParameterLayout {
  static constexpr int kKpwm = 0;            ///< k_pwm, N m/V
  static constexpr int kKmi = 1;             ///< k_mi, N m s/rad
  static constexpr int kMotorInertia = 2;    ///< b_m, kg m², 3 entries
  static constexpr int kCoulombFriction = 5; ///< μ_fm, N m, 3 entries
  static constexpr int kBeltStiffness = 8;   ///< k_s, N m/rad, 3 entries
  static constexpr int kBeltDamping = 11;    ///< d_s, N m s/rad, 3 entries
  static constexpr int kBearingStiffness = 14;  ///< k_b, N m/rad, 2 entries (bearing only)
  static constexpr int kBearingDamping = 16;    ///< d_b, N m s/rad, 2 entries (bearing only)
  static constexpr int kSize = NL == 3 ? 14 : 18;
};

/// Name (parameter-file style, SI unit in the name) of entry `index` of the layout.
std::string dynamicsParameterName(CalibrationModelKind kind, int index);

/// λ = ln ϑ_dyn read from parameters (k_pwm and k_mi derived from the motor constants).
template <int NL>
Eigen::Matrix<double, DynamicsParameterLayout<NL>::kSize, 1> logDynamicsParameters(
    const robot::RobotParameters& parameters);

/// `base` with the dynamics parameters replaced by exp(λ). k_pwm and k_mi are not stored in the
/// parameter file: with U_max fixed (the supply), k_pwm = U_max k_pv / R_m and
/// k_mi = k_pwm U_max k_pv (eq. (3.11)) give k_pv = k_mi / (k_pwm U_max) and R_m = k_mi / k_pwm².
template <int NL>
robot::RobotParameters withLogDynamicsParameters(
    const robot::RobotParameters& base,
    const Eigen::Matrix<double, DynamicsParameterLayout<NL>::kSize, 1>& log_parameters);

/// The discrete model F(x_n, p_n; ϑ) at one value of the dynamics parameters, with the pwm p_n
/// held over the sample (the motor torque within the sample is τ_m = k_pwm U_max p_n − k_mi θ̇,
/// eq. (3.11)), and its Jacobians with respect to x_n and λ = ln ϑ.
///
/// Immutable after construction and allocation-free per call (fixed-size types); constructing
/// one builds the link-inertia model, so build it once per parameter value, not per sample.
template <int NL>
class CalibrationDynamics {
 public:
  using Discrete = robot::DiscreteModel<NL>;
  using Model = typename Discrete::Model;
  using State = typename Model::State;
  using StateMatrix = typename Model::StateMatrix;
  using InputMatrix = typename Model::InputMatrix;
  using CouplingMatrix = typename Model::CouplingMatrix;
  static constexpr int kStates = Model::kStates;
  static constexpr int kParameters = DynamicsParameterLayout<NL>::kSize;
  using LogParameters = Eigen::Matrix<double, kParameters, 1>;
  using ParameterJacobian = Eigen::Matrix<double, kStates, kParameters>;

  /// `base` supplies everything that is not calibrated (geometry, inertias, U_max, the friction
  /// slope). The model is the thesis' (Coulomb friction, eq. (3.14)) with the Coriolis and
  /// centrifugal terms c(q, q̇) of the link inertia if `coriolis` (the thesis neglects them; the
  /// robot has them: docs/calibration.md). Throws std::invalid_argument for substeps < 1 or a
  /// non-finite λ.
  CalibrationDynamics(const robot::RobotParameters& base, const LogParameters& log_parameters,
                      int substeps, bool coriolis);

  bool coriolis() const { return discrete_.model().effects().coriolis; }

  const Discrete& discrete() const { return discrete_; }
  const LogParameters& logParameters() const { return log_parameters_; }

  /// The motor torque at the sample instant, k_pwm U_max p − k_mi θ̇_n (N m): the input u_n of
  /// robot::DiscreteModel with the pwm hold.
  Eigen::Vector3d heldTorque_Nm(const State& x, const Eigen::Vector3d& pwm) const;

  /// x_{n+1} = F(x_n, p_n): robot::DiscreteModel::step.
  State step(const State& x, const Eigen::Vector3d& pwm) const;

  /// F together with a = ∂F/∂x_n and j = ∂F/∂λ, propagated exactly through every RK4 stage by
  /// robot::rk4::step, the integrator of robot::DiscreteModel (the tests check that both give
  /// the same F to rounding error).
  State stepWithJacobians(const State& x, const Eigen::Vector3d& pwm, StateMatrix& a,
                          ParameterJacobian& j) const;

 private:
  robot::RobotParameters parameters_;
  LogParameters log_parameters_;
  Discrete discrete_;
  double supply_voltage_V_;
  double k_pwm_Nm_per_V_;
  double k_mi_Nm_s_per_rad_;
  int substeps_;

  /// ∂f/∂λ at a fixed stage argument (ϑ ∂f/∂ϑ per entry), from f, ∂f/∂τ_cfb and ∂f/∂τ_m there.
  ParameterJacobian logParameterPartials(const State& argument, const State& f, const CouplingMatrix& f_coupling,
                                         const InputMatrix& fb, const Eigen::Vector3d& torque_per_log_kpwm) const;
};

extern template class CalibrationDynamics<3>;
extern template class CalibrationDynamics<5>;

/// The two IMUs of eq. (4.5) (I1 on the yaw body J1') and eq. (4.6) (I2 in the head EOF).
enum class Gyro { kBody, kHead };

/// Noise-free gyro reading ^{I}ω̂ = R_mount G(q) q̇ + ω_0 (eq. (4.5)/(4.6)) with the mounting
/// rotation given as a unit quaternion (w, x, y, z), and its Jacobians: d_state (3 × kStates),
/// d_quaternion (3 × 4, the ambient derivative on the unit sphere; the bias enters with I).
/// The Jacobian pointers may be null.
template <int NL>
Eigen::Vector3d predictGyro(const robot::SerialChain<NL>& chain, Gyro gyro,
                            const typename robot::FlexibleJointModel<NL>::State& x,
                            const Eigen::Vector4d& mounting_wxyz, const Eigen::Vector3d& bias_rad_per_s,
                            Eigen::Matrix<double, 3, robot::FlexibleJointModel<NL>::kStates>* d_state,
                            Eigen::Matrix<double, 3, 4>* d_quaternion);

/// ∂(G(q) q̇)/∂q of a gyro's frame (3 × NL): the derivative the kinematics lacks. Perturbing
/// q_k turns every frame after joint k about z_k, hence
/// ∂ω_F/∂q_k = −R_Fᵀ (z_k × Σ_{i≤k} z_i q̇_i) for k up to the frame's joint, 0 beyond.
template <int NL>
Eigen::Matrix<double, 3, NL> gyroAngleJacobian(const robot::SerialChain<NL>& chain, Gyro gyro,
                                               const Eigen::Matrix<double, NL, 1>& q,
                                               const Eigen::Matrix<double, NL, 1>& qd);

/// Unit quaternion (w, x, y, z) of a rotation vector (rad) and back.
Eigen::Vector4d quaternionFromRotationVector(const Eigen::Vector3d& rotation_vector_rad);
Eigen::Vector3d rotationVectorFromQuaternion(const Eigen::Vector4d& wxyz);

}  // namespace doggy::calibration
