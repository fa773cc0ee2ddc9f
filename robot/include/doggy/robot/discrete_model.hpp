#pragma once
// The discrete-time model x_{n+1} = F(x_n, u_n) the controllers use, at T_s = 4 ms with the
// input held over the sample (zero-order hold).
//
// What is held: the thesis' model holds the motor torque u = τ_m over the sample (InputHold::
// kTorque, the default). The robot, however, holds the pwm p_n = (u_n + k_mi θ̇_n)/(k_pwm U_max)
// that the microcontroller computed from u_n at the sample instant, so within the sample the back
// EMF changes the torque: τ_m(t) = u_n − k_mi (θ̇(t) − θ̇_n). InputHold::kPwm models that (the
// current limit excepted), which brings F much closer to the plant (see the test's figures).
//
// Integrator: classic fourth-order Runge–Kutta (rk4.hpp) with a fixed number of substeps
// (default kDefaultSubsteps = 4, i.e. 1 ms). Why: the friction sigmoid of eq. (3.14) has slope
// μ·s/2 at θ̇ = 0, which makes the motor velocity an eigenvalue of about −1200 1/s near
// standstill; one RK4 step of 4 ms (λh = −4.8) would be unstable there, 1 ms substeps
// (λh = −1.2) are well inside RK4's region (−2.78). The Jacobians are the exact derivatives of
// this map (the chain rule through every stage), so they are consistent with F to rounding
// error. tests/unit/test_discrete_model.cpp measures F's error against the CVODE plant.

#include "doggy/robot/dynamics.hpp"

namespace doggy::robot {

/// What the zero-order hold keeps constant over a sample (see the file comment).
enum class InputHold { kTorque, kPwm };

/// RK4 substeps per sample where the user does not choose: 4 (1 ms at T_s = 4 ms), which keeps
/// F's discretisation error far below its error against the plant (docs/model.md, "Discrete model
/// F"). The model's one default, taken by DiscreteModel and by the calibration's F. The
/// controllers choose their own, a cost/accuracy trade-off, in problems/batting.yaml
/// (model.substeps, required there; no default in code).
inline constexpr int kDefaultSubsteps = 4;

template <int NL>
class DiscreteModel {
 public:
  using Model = FlexibleJointModel<NL>;
  using State = typename Model::State;
  using Input = typename Model::Input;
  using StateMatrix = typename Model::StateMatrix;
  using InputMatrix = typename Model::InputMatrix;

  static constexpr int kDefaultSubsteps = robot::kDefaultSubsteps;

  /// Throws std::invalid_argument for a non-positive sample time or substep count.
  DiscreteModel(Model model, double sample_time_s, int substeps = kDefaultSubsteps,
                InputHold hold = InputHold::kTorque);

  const Model& model() const { return model_; }
  double sampleTime_s() const { return sample_time_s_; }
  int substeps() const { return substeps_; }
  InputHold hold() const { return hold_; }

  /// F(x, u).
  State step(const State& x, const Input& u) const;

  /// F(x, u) with A = ∂F/∂x and B = ∂F/∂u.
  State stepWithJacobians(const State& x, const Input& u, StateMatrix& a, InputMatrix& b) const;

  /// "Linearise, then discretise" (thesis §5.3): the continuous Jacobians A_c, B_c at (x, u)
  /// held over the sample, A = e^{A_c T_s} and B = ∫₀^{T_s} e^{A_c s} ds B_c, each substep by its
  /// 4th-order Taylor polynomial and the substeps composed by squaring. An approximation of
  /// ∂F/∂x, ∂F/∂u (exact for linear dynamics) about ten times cheaper than stepWithJacobians.
  void linearisedDiscretisation(const State& x, const Input& u, StateMatrix& a, InputMatrix& b) const;

 private:
  Model model_;
  double sample_time_s_;
  int substeps_;
  InputHold hold_;
  double back_emf_Nm_s_per_rad_;  // k_mi where the pwm is held, 0 where the torque is held

  /// The motor torque at an RK4 stage argument: u, less (held pwm) the back EMF of θ̇'s change
  /// since the sample instant.
  Input stageTorque_Nm(const Input& u, const Eigen::Vector3d& thetad_at_sample, const State& stage_argument) const;
};

using RigidDiscreteModel = DiscreteModel<3>;
using BearingDiscreteModel = DiscreteModel<5>;

extern template class DiscreteModel<3>;
extern template class DiscreteModel<5>;

}  // namespace doggy::robot
