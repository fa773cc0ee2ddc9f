#pragma once
// Flexible-joint dynamics of thesis §3.2–3.3: f_dyn (eq. (3.6), 12 states) and f_fbdyn
// (eq. (3.20), 16 states), with the friction sigmoid of eq. (3.14), the input u = τ_m (eq. (3.5)),
// analytic Jacobians ∂f/∂x and ∂f/∂u, and optional effects the thesis' model neglects: the
// Coriolis terms (the plant's default in `doggy simulate`, and a calibration model option) and
// static friction (plant only, for model-mismatch studies).
//
// State layout (eq. (3.4), (3.19)): x = (q, q̇, θ, θ̇) with q the NL link coordinates
// (NL = 3 rigid; NL = 5 with the bearing: q_fb = (q_b1, q_b2, q1, q2, q3)) and θ the three
// link-side motor angles. Units: rad, rad/s; u in N m (link side).
//
// Model/data split: the model is immutable after construction and cheap to evaluate; it
// allocates nothing per call (fixed-size Eigen types throughout).

#include <array>
#include <type_traits>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "doggy/robot/kinematics.hpp"
#include "doggy/robot/parameters.hpp"
#include "doggy/robot/trigonometric_inertia.hpp"

namespace doggy::robot {

/// Effects beyond the thesis' model (which neglects both, §3.2). A plant may add both; the
/// calibration (robot/calibration) may add the Coriolis terms, which the real robot has.
struct ModelEffects {
  bool coriolis = false;         ///< c(q, q̇) from the same link inertia M(q)
  bool static_friction = false;  ///< Stribeck break-away friction instead of pure Coulomb
};

/// Coulomb friction through the sigmoid of eq. (3.14): 2μ(1/(1+e^{−sθ̇}) − ½) = μ tanh(sθ̇/2).
/// Returns the torque (N m) and writes its derivative d τ / d θ̇ (N m s/rad).
double sigmoidFriction_Nm(double coulomb_Nm, double slope_s_per_rad, double velocity_rad_per_s,
                          double* derivative = nullptr);

/// Stribeck friction (μ_c + (μ_s − μ_c) e^{−(θ̇/v_s)²}) tanh(sθ̇/2): the static-friction plant
/// option. Reduces to sigmoidFriction_Nm for μ_s = μ_c.
double stribeckFriction_Nm(double coulomb_Nm, double static_Nm, double stribeck_velocity_rad_per_s,
                           double slope_s_per_rad, double velocity_rad_per_s,
                           double* derivative = nullptr);

template <int NL>
class FlexibleJointModel {
  static_assert(NL == 3 || NL == 5, "rigid (3) or flexible-bearing (5) link coordinates");

 public:
  static constexpr int kLinkDof = NL;
  static constexpr int kMotors = 3;
  static constexpr int kStates = 2 * NL + 2 * kMotors;
  static constexpr int kInputs = kMotors;
  static constexpr int kBearingDof = NL - kMotors;

  using State = Eigen::Matrix<double, kStates, 1>;
  using Input = Eigen::Vector3d;
  using StateMatrix = Eigen::Matrix<double, kStates, kStates>;
  using InputMatrix = Eigen::Matrix<double, kStates, kInputs>;
  using LinkVector = Eigen::Matrix<double, NL, 1>;
  using LinkMatrix = Eigen::Matrix<double, NL, NL>;
  using CouplingMatrix = Eigen::Matrix<double, kStates, NL>;  ///< ∂f/∂τ_cfb

  // Offsets of the state blocks.
  static constexpr int kQ = 0;
  static constexpr int kQd = NL;
  static constexpr int kTheta = 2 * NL;
  static constexpr int kThetad = 2 * NL + kMotors;

  explicit FlexibleJointModel(const RobotParameters& parameters, ModelEffects effects = {});

  const SerialChain<NL>& chain() const { return chain_; }
  const RobotParameters& parameters() const { return parameters_; }
  const ModelEffects& effects() const { return effects_; }

  /// ẋ = f(x, u), eq. (3.6) (NL = 3) or eq. (3.20) (NL = 5).
  State derivative(const State& x, const Input& u) const;

  /// f together with A = ∂f/∂x and B = ∂f/∂u, analytic (with the Coriolis effect on too:
  /// SerialChain::coriolisAngleJacobian). `coupling`, if given, receives ∂f/∂τ_cfb, the
  /// derivative with respect to the coupling torques of eq. (3.18) on the link coordinates
  /// (what the calibration needs for the stiffness and damping sensitivities).
  void derivativeAndJacobians(const State& x, const Input& u, State& f, StateMatrix& a,
                              InputMatrix& b, CouplingMatrix* coupling = nullptr) const;

  /// (scale · a) · p for a Jacobian ∂f/∂x of this model (of derivativeAndJacobians, or one whose
  /// motor rows' θ̇ entries carry the held pwm's back EMF), using its structure: the q and θ rows
  /// only select q̇ and θ̇ (dq/dt = q̇, dθ/dt = θ̇), a motor row has one entry per block (a motor
  /// sees only its own belt and friction), and only the NL link-acceleration rows are dense — NL
  /// dense rows and 4·3 row operations instead of a full kStates-row product. Any column count.
  template <int Columns>
  static Eigen::Matrix<double, kStates, Columns> jacobianProduct(const StateMatrix& a, double scale,
                                                                const Eigen::Matrix<double, kStates, Columns>& p) {
    Eigen::Matrix<double, kStates, Columns> out;
    out.template middleRows<NL>(kQ) = scale * p.template middleRows<NL>(kQd);
    out.template middleRows<kMotors>(kTheta) = scale * p.template middleRows<kMotors>(kThetad);
    out.template middleRows<NL>(kQd).noalias() = (scale * a.template middleRows<NL>(kQd)).lazyProduct(p);
    for (int i = 0; i < kMotors; ++i) {
      const int row = kThetad + i, link = kBearingDof + i;
      out.row(row) = scale * (a(row, kQ + link) * p.row(kQ + link) + a(row, kQd + link) * p.row(kQd + link) +
                              a(row, kTheta + i) * p.row(kTheta + i) + a(row, kThetad + i) * p.row(kThetad + i));
    }
    return out;
  }

  /// Coupling torque τ_cfb = K (q − θ̄) + D (q̇ − θ̄̇) on the link coordinates, eq. (2.2)/(3.18),
  /// where θ̄ is θ padded with zeros for the bearing coordinates.
  LinkVector couplingTorque_Nm(const State& x) const;

  /// Motor friction τ_fm(θ̇) per motor (eq. (3.14), or Stribeck with static friction on) and its
  /// diagonal derivative.
  Eigen::Vector3d motorFriction_Nm(const Eigen::Vector3d& thetad,
                                   Eigen::Vector3d* derivative = nullptr) const;

  /// The link inertia M(q) and its partial derivatives, from the fastest exact evaluation: the
  /// trigonometric polynomial for the rigid robot (trigonometric_inertia.hpp), the chain else.
  LinkMatrix massMatrix(const LinkVector& q) const;
  void massMatrixAndDerivatives(const LinkVector& q, LinkMatrix& m,
                                std::array<LinkMatrix, SerialChain<NL>::kJointCount>& dm_dq) const;

  /// Mechanical energy: link and motor kinetic energy plus belt and bearing spring energy, J.
  /// (Gravity is compensated by springs on the robot and is not modelled, thesis §3.2.)
  double energy_J(const State& x) const;

  /// The state at rest with all coordinates zero except the given link and motor angles.
  static State restState(const LinkVector& q, const Eigen::Vector3d& theta);

 private:
  RobotParameters parameters_;
  ModelEffects effects_;
  SerialChain<NL> chain_;
  struct NoFastInertia {
    explicit NoFastInertia(const SerialChain<NL>&) {}
  };
  std::conditional_t<NL == 3, TrigonometricInertia, NoFastInertia> fast_inertia_;
  LinkVector stiffness_Nm_per_rad_;  // (k_b, k_s) on the link coordinates
  LinkVector damping_Nms_per_rad_;   // (d_b, d_s)
  Eigen::Vector3d motor_inertia_kgm2_;
};

using RigidModel = FlexibleJointModel<3>;    // f_dyn, 12 states
using BearingModel = FlexibleJointModel<5>;  // f_fbdyn, 16 states

extern template class FlexibleJointModel<3>;
extern template class FlexibleJointModel<5>;

}  // namespace doggy::robot
