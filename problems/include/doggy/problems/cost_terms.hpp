#pragma once
// The cost terms of the batting task (thesis §5.4), each a small class with its value, gradient
// and Hessian. The Hessian is exact where the term is convex in closed form and Gauss–Newton
// (JᵀJ) where the term is a squared residual of a nonlinear function. The same terms serve the
// iterative LQR (quadratised) and the NLP solvers (objective, gradient, Hessian).
//
// All terms act on the controller's rigid model: x = (q, q̇, θ, θ̇) (12 states, eq. (3.4)) and
// u = τ_m (eq. (3.5)). Costs are per sample (summed over the horizon, eq. (5.3)).

#include <memory>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "doggy/robot/dynamics.hpp"
#include "doggy/robot/kinematics.hpp"

namespace doggy::problems {

using Model = robot::RigidModel;
using State = Model::State;
using Input = Model::Input;
using StateMatrix = Model::StateMatrix;
using InputMatrix3 = Eigen::Matrix3d;
using InputStateMatrix = Eigen::Matrix<double, Model::kInputs, Model::kStates>;

/// Second-order expansion of a stage cost about (x, u):
/// ℓ(x+δx, u+δu) ≈ value + lxᵀδx + luᵀδu + ½ δxᵀ lxx δx + ½ δuᵀ luu δu + δuᵀ lux δx.
struct CostExpansion {
  double value = 0.0;
  State lx = State::Zero();
  Input lu = Input::Zero();
  StateMatrix lxx = StateMatrix::Zero();
  InputMatrix3 luu = InputMatrix3::Zero();
  InputStateMatrix lux = InputStateMatrix::Zero();
  void setZero();
};

class CostTerm {
 public:
  virtual ~CostTerm() = default;
  /// Short identifier used in reports and tests, e.g. "hit_position".
  virtual std::string_view name() const = 0;
  virtual double value(const State& x, const Input& u) const = 0;
  /// Adds value, gradient and Hessian at (x, u) into `expansion`.
  virtual void addExpansion(const State& x, const Input& u, CostExpansion& expansion) const = 0;
  /// True if the Hessian is the exact second derivative, false for Gauss–Newton.
  virtual bool exactHessian() const = 0;
};

/// Shape of a barrier b(z) with b(0) = 0, b(±1) = 1, even, convex and steep past |z| → 1
/// (thesis Fig. 5.2/5.3 — the figure with the formulas is missing from the text, so the shape is
/// a parameter):
///   kPower:  b(z) = z^(2γ)                               (γ = 8: z^16)
///   kCosh:   b(z) = (cosh(γ z) − 1) / (cosh γ − 1)
enum class BarrierShape { kPower, kCosh };

struct Barrier {
  BarrierShape shape = BarrierShape::kPower;
  double steepness = 8.0;  ///< γ
  /// b(z) and optionally b'(z), b''(z).
  double evaluate(double z, double* first = nullptr, double* second = nullptr) const;
};

/// w_p ‖f_kin(q) − p_d‖² (the hit position, at the hit step). Gauss–Newton.
class HitPositionCost final : public CostTerm {
 public:
  HitPositionCost(const robot::RigidChain& chain, const Eigen::Vector3d& target_m, double weight_per_m2);
  std::string_view name() const override { return "hit_position"; }
  double value(const State& x, const Input& u) const override;
  void addExpansion(const State& x, const Input& u, CostExpansion& e) const override;
  bool exactHessian() const override { return false; }

 private:
  const robot::RigidChain* chain_;
  Eigen::Vector3d target_m_;
  double weight_;
};

/// w_v ‖f_vel(q, q̇) − v_d‖², f_vel = (∂f_kin/∂q) q̇ (eq. (5.6)), at the hit step. Gauss–Newton.
class HitVelocityCost final : public CostTerm {
 public:
  HitVelocityCost(const robot::RigidChain& chain, const Eigen::Vector3d& target_mps, double weight_s2_per_m2);
  std::string_view name() const override { return "hit_velocity"; }
  double value(const State& x, const Input& u) const override;
  void addExpansion(const State& x, const Input& u, CostExpansion& e) const override;
  bool exactHessian() const override { return false; }

 private:
  const robot::RigidChain* chain_;
  Eigen::Vector3d target_mps_;
  double weight_;
};

/// Return to the rest pose: w_pr ‖q − q_rest‖² + w_vr ‖q̇‖². q_rest is the initial position, zero,
/// unless a run rests elsewhere (the ball game: facing the thrower). Exact.
class ReturnCost final : public CostTerm {
 public:
  ReturnCost(double position_weight_per_rad2, double velocity_weight_s2_per_rad2,
             const Eigen::Vector3d& rest_pose_rad = Eigen::Vector3d::Zero());
  std::string_view name() const override { return "return"; }
  double value(const State& x, const Input& u) const override;
  void addExpansion(const State& x, const Input& u, CostExpansion& e) const override;
  bool exactHessian() const override { return true; }

 private:
  double position_weight_, velocity_weight_;
  Eigen::Vector3d rest_pose_rad_;
};

/// Motor torque: w_u ‖u‖². Exact.
class TorqueCost final : public CostTerm {
 public:
  explicit TorqueCost(double weight_per_Nm2);
  std::string_view name() const override { return "torque"; }
  double value(const State& x, const Input& u) const override;
  void addExpansion(const State& x, const Input& u, CostExpansion& e) const override;
  bool exactHessian() const override { return true; }

 private:
  double weight_;
};

/// Vibration reduction: w_vib ‖q̇ − θ̇‖² (link against motor velocity). Exact.
class VibrationCost final : public CostTerm {
 public:
  explicit VibrationCost(double weight_s2_per_rad2);
  std::string_view name() const override { return "vibration"; }
  double value(const State& x, const Input& u) const override;
  void addExpansion(const State& x, const Input& u, CostExpansion& e) const override;
  bool exactHessian() const override { return true; }

 private:
  double weight_;
};

/// Joint-limit barrier about the centre q_c of each joint's range:
/// w Σ_i b((q_i − q_c,i) / q_half,i), q_half the half range. Exact.
class JointLimitBarrier final : public CostTerm {
 public:
  JointLimitBarrier(const Eigen::Vector3d& lower_rad, const Eigen::Vector3d& upper_rad, double weight,
                    const Barrier& barrier);
  std::string_view name() const override { return "joint_barrier"; }
  double value(const State& x, const Input& u) const override;
  void addExpansion(const State& x, const Input& u, CostExpansion& e) const override;
  bool exactHessian() const override { return true; }

 private:
  Eigen::Vector3d centre_rad_, half_range_rad_;
  double weight_;
  Barrier barrier_;
};

/// Torque barrier against τ_lim (eq. (5.7)): α Σ_i b(u_i / τ_lim). Exact.
class TorqueBarrier final : public CostTerm {
 public:
  TorqueBarrier(double torque_limit_Nm, double weight, const Barrier& barrier);
  std::string_view name() const override { return "torque_barrier"; }
  double value(const State& x, const Input& u) const override;
  void addExpansion(const State& x, const Input& u, CostExpansion& e) const override;
  bool exactHessian() const override { return true; }

 private:
  double torque_limit_Nm_, weight_;
  Barrier barrier_;
};

/// Damping of the command change between nonlinear iterations: δ ‖u − u_ref‖², with u_ref the
/// previous iteration's command at this step (thesis §5.4.2, "Damping"). Exact.
///
/// The reference belongs to a solve, not to the task: BattingProblem keeps one term and passes
/// each step's u_ref from the solver's ProblemData to valueAbout/addExpansionAbout. The
/// CostTerm interface (value(x, u), addExpansion(x, u, e)) uses the reference given here.
class CommandDamping final : public CostTerm {
 public:
  explicit CommandDamping(double weight_per_Nm2, const Input& reference_Nm = Input::Zero());
  std::string_view name() const override { return "command_damping"; }
  double value(const State& x, const Input& u) const override;
  void addExpansion(const State& x, const Input& u, CostExpansion& e) const override;
  bool exactHessian() const override { return true; }
  /// The same term about another reference u_ref (N m).
  double valueAbout(const Input& u, const Input& reference_Nm) const;
  void addExpansionAbout(const Input& u, const Input& reference_Nm, CostExpansion& e) const;

 private:
  double weight_;
  Input reference_Nm_;
};

}  // namespace doggy::problems
