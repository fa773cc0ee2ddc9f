#pragma once
// The batting task as one optimal control problem (thesis §5.4), defined once and consumed by
// every solver: the controller's discrete model F, the horizon, the stage costs active at each
// step, the terminal cost, and the hard-constraint view of the same limits for NLP solvers.

#include <array>
#include <cstddef>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "doggy/problems/cost_terms.hpp"
#include "doggy/problems/task.hpp"
#include "doggy/robot/discrete_model.hpp"

namespace doggy::problems {

/// Thrown for a batting config file that cannot be used: one line naming the file and the key.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Cost weights of §5.4. Units make each term dimensionless per sample.
struct BattingWeights {
  double hit_position_per_m2 = 0.0;         ///< w_p
  double hit_velocity_s2_per_m2 = 0.0;      ///< w_v (the thesis uses w_p / 10)
  double return_position_per_rad2 = 0.0;    ///< w_pr
  double return_velocity_s2_per_rad2 = 0.0; ///< w_vr
  double return_margin_s = 0.0;             ///< t_m: return cost from t_d + t_m on
  double terminal_scale = 0.0;              ///< terminal cost = scale · return cost (thesis: 1)
  double torque_per_Nm2 = 0.0;              ///< w_u
  double vibration_s2_per_rad2 = 0.0;       ///< w_vib (thesis: 50)
  double joint_barrier_weight = 0.0;        ///< scale of the joint-limit barrier
  Barrier joint_barrier;                    ///< shape and γ_x (thesis: 8)
  double torque_barrier_weight = 0.0;       ///< α (thesis: 500)
  Barrier torque_barrier;                   ///< shape and γ_u
  double command_damping_per_Nm2 = 0.0;     ///< δ
};

struct BattingConfig {
  double horizon_s = 0.0;                     ///< T; N = round(T / T_s) steps
  /// RK4 substeps of the controllers' F. No default in code: batting.yaml's model.substeps (a
  /// required key) is their one source; robot::kDefaultSubsteps is the model's own default.
  int model_substeps = 0;
  robot::InputHold input_hold = robot::InputHold::kTorque;
  TaskTolerances task_tolerances;
  BattingWeights weights;
  /// q_rest of the return cost, rad: where the robot waits and returns to. Not a key of the file:
  /// zero, the thesis' initial position, unless a run sets it (the ball game faces the thrower).
  /// Must lie inside the joint range (BattingProblem throws std::invalid_argument otherwise).
  Eigen::Vector3d rest_pose_rad = Eigen::Vector3d::Zero();
};

/// The batting config shipped with the source tree (problems/batting.yaml).
std::filesystem::path defaultBattingConfigFile();
/// Loads and validates a batting config (every key required, unknown keys rejected, values
/// finite and in range). Throws ConfigError.
BattingConfig loadBattingConfig(const std::filesystem::path& file);
BattingConfig parseBattingConfig(const std::string& yaml_text, const std::string& source_name);
std::string formatBattingConfig(const BattingConfig& config);

/// The same limits as hard constraints, for the NLP solvers.
struct HardConstraints {
  Eigen::Vector3d joint_lower_rad = Eigen::Vector3d::Zero();
  Eigen::Vector3d joint_upper_rad = Eigen::Vector3d::Zero();
  double torque_limit_Nm = 0.0;  ///< |u_i| ≤ τ_lim, eq. (5.7)
  bool hit_as_equality = false;  ///< f_kin(q(t_d)) = p_d and f_vel = v_d as equalities
};

/// Which cost terms a solver wants. The soft-constraint iterative LQR takes every term; a
/// hard-constrained NLP replaces the barriers by bounds, drops the command damping (a property of
/// the iteration, not of the task) and, with the hit as an equality constraint, the hit terms.
struct CostSelection {
  bool hit = true;              ///< hit position and velocity at the hit step
  bool barriers = true;         ///< joint-limit and torque barriers
  bool command_damping = true;  ///< δ‖u − u_ref‖²
  static CostSelection all() { return {}; }
  /// The smooth task costs of a hard-constrained formulation.
  static CostSelection smoothTask(bool with_hit) { return {with_hit, false, false}; }
};

/// The per-solve data of a BattingProblem (crocoddyl's model/data split): what a solver's
/// iteration sets, kept out of the problem so that one const problem serves several solvers and
/// threads at once. Today that is the command-damping reference u_ref,n of §5.4.2 (the previous
/// iteration's commands), zero until set. Make one with BattingProblem::makeData().
class ProblemData {
 public:
  /// Sized for a horizon of `horizon_steps` steps, every reference zero.
  explicit ProblemData(int horizon_steps = 0);
  int horizonSteps() const { return static_cast<int>(command_reference_Nm_.size()); }
  /// Sets u_ref,n = inputs[n], n = 0..N−1. Throws std::invalid_argument for another count.
  void setCommandReference(const std::vector<Input>& inputs);
  const Input& commandReference(int n) const { return command_reference_Nm_[static_cast<std::size_t>(n)]; }

 private:
  std::vector<Input> command_reference_Nm_;
};

class BattingProblem {
 public:
  /// Validates the task (TaskError) and builds the cost terms. `model_parameters` is the
  /// controller's view of the robot (a model variant may differ from the plant's parameters).
  BattingProblem(const robot::RobotParameters& model_parameters, const BattingConfig& config, Task task);
  // The cost terms point into the owned model: not copyable or movable (hold it by pointer).
  BattingProblem(const BattingProblem&) = delete;
  BattingProblem& operator=(const BattingProblem&) = delete;

  int horizonSteps() const { return horizon_steps_; }  ///< N: inputs u_0..u_{N−1}, states x_0..x_N
  double sampleTime_s() const { return dynamics_.sampleTime_s(); }
  const robot::RigidDiscreteModel& dynamics() const { return dynamics_; }
  const robot::RobotParameters& parameters() const { return dynamics_.model().parameters(); }
  const BattingConfig& config() const { return config_; }
  const Task& task() const { return task_; }
  /// n_d, or −1 when waiting.
  int hitStep() const { return hit_step_; }

  /// Per-solve data for this problem: command-damping references zero.
  ProblemData makeData() const { return ProblemData(horizon_steps_); }

  /// Stage cost ℓ_n(x_n, u_n), n = 0..N−1, and its expansion, the command damping referenced to
  /// `data` (the overloads without it: to u_ref = 0). The expansion functions overwrite
  /// `expansion` (unlike CostTerm::addExpansion, which adds). Neither allocates. n outside the
  /// range throws std::out_of_range, data of another horizon std::invalid_argument.
  double stageCost(int n, const State& x, const Input& u, CostSelection selection = {}) const;
  double stageCost(int n, const State& x, const Input& u, const ProblemData& data, CostSelection selection = {}) const;
  void stageExpansion(int n, const State& x, const Input& u, CostExpansion& expansion,
                      CostSelection selection = {}) const;
  void stageExpansion(int n, const State& x, const Input& u, const ProblemData& data, CostExpansion& expansion,
                      CostSelection selection = {}) const;
  /// Terminal cost ℓ_N(x_N) (the return cost, scaled), and its expansion (lu, luu, lux zero).
  double terminalCost(const State& x) const;
  void terminalExpansion(const State& x, CostExpansion& expansion) const;
  /// Total cost of a trajectory (x_0..x_N, u_0..u_{N−1}), the command damping as stageCost's.
  double totalCost(const std::vector<State>& states, const std::vector<Input>& inputs,
                   CostSelection selection = {}) const;
  double totalCost(const std::vector<State>& states, const std::vector<Input>& inputs, const ProblemData& data,
                   CostSelection selection = {}) const;

  /// The terms active at step n (0..N; N is terminal), for reporting and tests. The command
  /// damping among them is referenced to u_ref = 0 (its per-solve reference is ProblemData's).
  std::vector<const CostTerm*> activeTerms(int n, CostSelection selection = {}) const;

  HardConstraints hardConstraints(bool hit_as_equality = false) const;

 private:
  // The terms of one stage in a fixed-size list, so stageCost/stageExpansion allocate nothing.
  // The command damping is not among them: its reference comes with each call (dampingActive).
  struct StageTerms {
    std::array<const CostTerm*, 7> term{};
    std::size_t count = 0;
  };
  StageTerms stageTerms(int n, CostSelection selection) const;
  bool dampingActive(CostSelection selection) const { return selection.command_damping && damping_ != nullptr; }
  // The shared bodies of the overloads; data == nullptr: u_ref = 0.
  double stageCostAbout(int n, const State& x, const Input& u, const ProblemData* data, CostSelection selection) const;
  void stageExpansionAbout(int n, const State& x, const Input& u, const ProblemData* data, CostExpansion& expansion,
                           CostSelection selection) const;
  double totalCostAbout(const std::vector<State>& states, const std::vector<Input>& inputs, const ProblemData* data,
                        CostSelection selection) const;
  void requireData(const ProblemData& data) const;

  BattingConfig config_;
  Task task_;
  robot::RigidDiscreteModel dynamics_;
  int horizon_steps_ = 0;
  int hit_step_ = -1;
  int return_start_step_ = 0;
  std::unique_ptr<HitPositionCost> hit_position_;
  std::unique_ptr<HitVelocityCost> hit_velocity_;
  std::unique_ptr<ReturnCost> return_;
  std::unique_ptr<ReturnCost> terminal_;
  std::unique_ptr<TorqueCost> torque_;
  std::unique_ptr<VibrationCost> vibration_;
  std::unique_ptr<JointLimitBarrier> joint_barrier_;
  std::unique_ptr<TorqueBarrier> torque_barrier_;
  std::unique_ptr<CommandDamping> damping_;  // referenced to zero; per solve: ProblemData
};

}  // namespace doggy::problems
