#pragma once
// The closed-loop batting run of thesis §5.5: a solver of solvers/ drives the continuous-time
// plant of robot/plant through the 250 Hz affine policy, either
//
//   kMpc       Pseudo Code 1: every camera period (N_up = 5 samples, 20 ms) the controller reads
//              the plant state, shifts the previous policy by the samples that elapsed (drop the
//              first N_up steps, append the last step N_up times — PC1 line 7) as the warm start,
//              builds the batting problem for the remaining task (t_d shifted by the elapsed
//              time; once t ≥ t_d the task is "wait") and solves it; the new policy runs from
//              the sample whose state was read (zero computation delay, as the thesis'
//              simulations), or — with a computation delay of d samples — the previous shifted
//              policy runs d samples longer and the new one takes over at its index d; with delay
//              compensation (thesis ch. 7) the solve starts from the state predicted for k + d
//              (delay_prediction.hpp) and the new policy takes over there at its index 0;
//   kOpenLoop  Pseudo Code 2: one solve at t = 0 from the initial state, and that policy runs
//              for the whole duration without recomputation.
//
// Each 4 ms sample k: x_ctrl = toRigidState(plant state) (the controller's rigid view of the
// ideal state; no estimator yet), u_k = policy(j, x_ctrl) (after the policy's last step its
// last law is held), p_k = pwmFromTorque(u_k, θ̇_k) per motor (eq. (3.12) inverted), and the plant
// integrates one sample with p_k held; the plant applies the current limitation (eq. (2.6)).
// The initial policy is zero (PC1 line 3: K̄ = 0).
//
// The policy guard (solvers/policy_guard.hpp, docs/safety.md) stands between the solver and the
// plant or firmware: a policy that is not finite, leaves the joint range or exceeds the torque
// bounds by its own prediction is refused. After a failed or refused solve the previous
// shifted policy goes on while it is still valid (inside its played window, and the state read
// still near its reference); otherwise the loop holds the current pose with the firmware's
// fallback position controller (the thesis' microcontroller falls back to position control).
//
// Past the horizon of the open-loop policy the last law K̄_{N−1} is held. It only sees the
// terminal cost one sample ahead, so it commands almost nothing and the robot coasts; the thesis
// switched to a position controller there (§5.5.4, footnote 3), which the firmware issue adds.
//
// This is library code without I/O: `doggy bat` and `doggy reproduce` write its records.

#include <algorithm>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "doggy/problems/batting_problem.hpp"
#include "doggy/problems/task.hpp"
#include "doggy/robot/parameters.hpp"
#include "doggy/robot/plant.hpp"
#include "doggy/solvers/affine_policy.hpp"
#include "doggy/solvers/firmware_export.hpp"
#include "doggy/solvers/policy_guard.hpp"
#include "doggy/solvers/solver.hpp"

namespace doggy::experiments {

enum class ClosedLoopMode {
  kMpc,       ///< Pseudo Code 1: re-solve every camera period
  kOpenLoop,  ///< Pseudo Code 2: solve once at t = 0
};
/// "mpc" or "open-loop" (the spelling of `doggy bat --mode`).
const char* toString(ClosedLoopMode mode);

/// What the controller's model knows (thesis Table 5.1): belt damping d_s and Coulomb friction
/// μ_fm, each either as in the plant's parameters or set to zero.
struct ModelVariant {
  bool belt_damping = true;
  bool coulomb_friction = true;
};

/// The controller's parameters: a copy of `plant_parameters` with the joints' belt damping and/or
/// Coulomb friction zeroed as `variant` says.
robot::RobotParameters controllerParameters(const robot::RobotParameters& plant_parameters,
                                            const ModelVariant& variant);

/// The nominal plant of the thesis' §5.5 simulations: rigid (no bearing), no Coriolis, no static
/// friction, no sensor noise (the controller reads the ideal state).
robot::PlantOptions nominalPlantOptions();

class FirmwareTransport;

/// Who runs the 250 Hz loop.
enum class FirmwareLoop {
  kIdeal,  ///< the thesis' simulations: the PC's policy on the true plant state (no estimator)
  kSil,    ///< software in the loop: the firmware core in this process, fed by the plant's sensors
  kPil,    ///< processor in the loop: the Cortex-M4 image in QEMU, over its UART
};
/// "ideal", "sil" or "pil" (the spelling of `doggy bat --firmware`).
const char* toString(FirmwareLoop loop);

struct ClosedLoopSettings {
  std::string solver = "tloc";  ///< a name of solvers::registeredSolverNames()
  solvers::SolverOverrides solver_overrides;  ///< e.g. a sweep's iteration count; empty: the solver's own
  ClosedLoopMode mode = ClosedLoopMode::kMpc;
  /// N_up: samples between two solves in kMpc (thesis: 5 = 20 ms camera period).
  int update_period_samples = 5;
  /// d: samples from reading the state to applying the new policy (0 = the thesis' zero-delay
  /// simulation). kMpc only.
  int computation_delay_samples = 0;
  /// kMpc with d > 0, the thesis' first item of future work (ch. 7; delay_prediction.hpp): the
  /// PC predicts the state of sample k + d with its model under the policy that runs meanwhile,
  /// solves from that prediction with t_d shifted to k + d, and the new policy's index 0 is active
  /// at k + d (kSil / kPil: GAINS with first_sample = k + d; then d ≤ N_up, the samples the
  /// previous frame covers). false: the uncompensated delay above. No effect with d = 0.
  bool delay_compensation = false;
  /// kMpc: the camera period N_up·T_s is a deadline. A solver with a deadline
  /// (SolverTraits::has_deadline) gets SolverOverrides::deadline_s = this, and a solve whose wall
  /// time exceeds the period (missesCameraPeriod) is not used: the previous shifted policy keeps
  /// running, as after a failed solve. Empty: the thesis' simulation, every solve used however
  /// long it took (the misses are still counted). Must be positive and at most the period.
  std::optional<double> solve_deadline_s;
  /// Simulated time, s; default t_d + 1 s for a hit, the horizon for waiting. Rounded to whole
  /// samples.
  std::optional<double> duration_s;
  robot::PlantOptions plant = nominalPlantOptions();
  ModelVariant model;
  /// The controller's rigid state x = (q, q̇, θ, θ̇) at t = 0 (eq. (3.4)); the plant starts there
  /// with its bearing coordinates zero (robot::fromRigidState). Empty: rest at the zero pose.
  std::optional<robot::RigidModel::State> initial_state;
  /// kSil / kPil: the firmware estimates the state with its Kalman filter from the plant's
  /// sensors and plays the gains; the PC solves from the firmware's estimate (its STATE message)
  /// and sends each camera period the steps for the next 2·N_up samples, from the sample after
  /// the one it read (a computation delay of at least one sample: the firmware has already
  /// commanded the sample the PC read).
  FirmwareLoop firmware = FirmwareLoop::kIdeal;
  solvers::FirmwareTuning firmware_tuning;
  /// kSil / kPil: the link's baud rate (8N1). Frames to the firmware take baud/10 × T_s bytes of
  /// wire per sample, so a GAINS frame arrives over several samples and its first steps can be
  /// late (dropped as stale, thesis ch. 7). 0: an infinitely fast link. Default 2 Mbaud
  /// (docs/link-protocol.md: 921600 baud cannot carry the gains).
  int link_baud = 2000000;
  /// kSil / kPil with kOpenLoop from rest: the thesis' hard-coded gains (§5.5.4, Pseudo Code 2).
  /// The PC solves once, before sample 0, from the initial state as `doggy export` does, and then
  /// sends no CONFIG and no GAINS, only the MODE request: the firmware plays the whole policy
  /// from its own memory (Firmware::setCompiledInSchedule) and falls back to its position
  /// controller after the last step. kPil needs an image built with the `doggy export --format
  /// header` files of the same task (doggy_fw_hardcoded, docs/firmware.md); kSil hands the steps
  /// to the in-process core.
  bool compiled_in_policy = false;
  /// The policy guard's bounds; guard_policies = false hands every solver policy on (to study a
  /// solver's raw behaviour; never on the robot).
  solvers::PolicyGuardSettings policy_guard;
  bool guard_policies = true;
  /// kPil: makes the transport to the board (doggy pil: QEMU). kSil ignores it.
  std::function<std::unique_ptr<FirmwareTransport>()> firmware_transport;
};

/// A solve of `solve_time_s` missed the camera period `camera_period_s` (N_up·T_s): its policy
/// could not have been sent before the next solve starts. The one definition of
/// ClosedLoopResult::missed_periods and the ball game's camera-period misses.
inline bool missesCameraPeriod(double solve_time_s, double camera_period_s) {
  return solve_time_s > camera_period_s;
}

/// PC1 line 7: drops the first `steps` entries of `policy` and appends its last entry `steps`
/// times, so the length stays the same; index 0 of the result is index `steps` of the input.
/// `steps` ≥ the length gives the last entry everywhere; an empty policy stays empty. Throws
/// std::invalid_argument for a negative `steps`.
solvers::AffinePolicy shiftPolicy(const solvers::AffinePolicy& policy, int steps);

/// The zero policy of `steps` steps (u = 0, K = 0): PC1 line 3.
solvers::AffinePolicy zeroPolicy(int steps, double sample_time_s);

/// Where the running policy came from.
enum class PolicySource {
  kZero = 0,      ///< PC1 line 3, before the first accepted solve
  kSolver = 1,    ///< a solve the guard accepted
  kHoldPose = 2,  ///< the guard's fallback: hold the pose of the moment (solvers::holdPosePolicy)
};
/// "zero", "solver" or "hold pose".
const char* toString(PolicySource source);

/// One 4 ms sample k at time t_k = k T_s. The command (u, pwm, applied pwm, current, produced
/// torque) is the one issued at t_k and held over [t_k, t_k+1); the applied pwm, current and
/// motor torque are the driver's values right at t_k after the current limitation (the plant
/// keeps applying the limit continuously within the interval).
struct ClosedLoopSample {
  double time_s = 0.0;
  robot::PlantState state = robot::PlantState::Zero();  ///< true plant state, eq. (3.19) layout
  Eigen::Vector3d torque_command_Nm = Eigen::Vector3d::Zero();  ///< u_k of the policy
  Eigen::Vector3d pwm_command = Eigen::Vector3d::Zero();        ///< p_k = pwmFromTorque(u_k)
  Eigen::Vector3d pwm_applied = Eigen::Vector3d::Zero();        ///< after the current limit
  Eigen::Vector3d current_A = Eigen::Vector3d::Zero();
  Eigen::Vector3d motor_torque_Nm = Eigen::Vector3d::Zero();    ///< τ_m actually produced
  Eigen::Vector3d head_position_m = Eigen::Vector3d::Zero();    ///< true head centre (world)
  Eigen::Vector3d head_velocity_mps = Eigen::Vector3d::Zero();
  int policy_index = 0;    ///< j: the step of the running policy that produced u_k
  int policy_solve = -1;   ///< index into ClosedLoopResult::solves of that policy (−1: zero or hold)
  PolicySource policy_source = PolicySource::kZero;
  /// With the firmware in the loop: the controller's view of the state (the Kalman filter's
  /// rigid part) and the firmware's mode; else the true rigid state and "schedule".
  robot::RigidModel::State controller_state = robot::RigidModel::State::Zero();
  fw::Mode firmware_mode = fw::Mode::kSchedule;
  /// PIL: the board's instruction count as ACTUATION of this sample reports it — the cost of the
  /// previous sample (the board queues ACTUATION inside the step it measures; 0: unknown).
  std::uint32_t step_instructions = 0;
};

/// What the firmware did over a run (kSil / kPil).
struct FirmwareRunReport {
  fw::FirmwareCounters counters;      ///< at the end of the run
  int samples_in_fallback = 0;
  int samples_idle = 0;
  /// Estimation error (firmware estimate − true rigid state) over the run: RMS and maximum of
  /// the link angles q (rad), link rates q̇ (rad/s), motor angles θ (rad), motor rates θ̇ (rad/s).
  Eigen::Vector4d rms_error = Eigen::Vector4d::Zero();
  Eigen::Vector4d max_error = Eigen::Vector4d::Zero();
  std::uint64_t bytes_to_firmware = 0;
  std::uint64_t bytes_from_firmware = 0;
  /// PIL: instructions per step as the board counted them (0 when unknown).
  std::uint32_t max_instructions_per_step = 0;
  double median_instructions_per_step = 0.0;
  /// Compiled-in policy: the largest |u_firmware − u_PC| (N m) over the samples the firmware
  /// played from its schedule, u_PC the PC's policy at the firmware's estimate (STATE). It tells
  /// whether the image holds this task's policy: the float32 steps reproduce the double policy
  /// to 3e-4 N m (test_firmware_model); above kCompiledInPolicyTolerance_Nm it is another policy.
  double max_policy_mismatch_Nm = 0.0;
};

/// The bound on FirmwareRunReport::max_policy_mismatch_Nm of a compiled-in policy that is this
/// run's policy (N m).
inline constexpr double kCompiledInPolicyTolerance_Nm = 1e-3;
/// MPC: a refused first policy of a run is solved once more from the same state with this many
/// times the iterations, before the loop holds the pose (nothing is played while the robot waits
/// for it at rest).
inline constexpr int kFirstPolicyIterationFactor = 4;

/// One solve.
struct ClosedLoopSolve {
  double time_s = 0.0;           ///< time of the state it started from
  int sample = 0;                ///< k of that state
  /// With delay compensation: d, the samples it predicted the state over (solved from x̂_{k+d});
  /// else 0.
  int predicted_samples = 0;
  /// The state it solved from: the controller's view at `sample`, or with delay compensation the
  /// prediction x̂ of sample + predicted_samples.
  robot::RigidModel::State start_state = robot::RigidModel::State::Zero();
  /// Its wall time exceeded the camera period (missesCameraPeriod); with a solve deadline its
  /// policy was not used.
  bool missed_period = false;
  std::string status;            ///< solvers::toString of the status
  std::string message;           ///< the solver's detail for a non-success status
  bool applied = false;          ///< hasPolicy(status) and the guard accepted it: handed on
  bool refused = false;          ///< hasPolicy(status) but the guard refused it
  /// The guard's measurement of its policy (all zero without a policy or with the guard off).
  solvers::PolicyAssessment guard;
  /// After a failed or refused solve: "kept" (the previous shifted policy goes on) or "hold"
  /// (the loop holds the pose); empty when applied.
  std::string fallback;
  bool hit_task = false;         ///< false when it solved the "wait" problem
  double hit_time_s = 0.0;       ///< remaining t_d of its problem (0 when waiting)
  int iterations = 0;
  int damped_steps = 0;          ///< tloc: diverging full steps caught and damped
  int refused_warm_starts = 0;   ///< tloc: 1 when the warm start diverged (began from u = 0)
  double solve_time_s = 0.0;     ///< wall-clock time of solve()
  double cost = 0.0;             ///< cost of its predicted trajectory
  double predicted_max_torque_violation_Nm = 0.0;
  double predicted_max_joint_limit_violation_rad = 0.0;
};

struct ClosedLoopResult {
  std::vector<ClosedLoopSample> samples;  ///< k = 0..K (the last command is issued, not applied)
  std::vector<ClosedLoopSolve> solves;

  double sample_time_s = 0.0;
  double torque_limit_Nm = 0.0;          ///< τ_lim, eq. (5.7)
  int hit_sample = -1;                   ///< n_d = round(t_d / T_s), −1 when waiting
  /// At the hit sample n_d (empty when waiting or when the run stopped before it).
  std::optional<Eigen::Vector3d> achieved_position_m;
  std::optional<Eigen::Vector3d> achieved_velocity_mps;
  std::optional<Eigen::Vector3d> position_error_m;    ///< achieved − desired
  std::optional<Eigen::Vector3d> velocity_error_mps;  ///< achieved − desired

  /// max over samples and motors of |u_k,i| − τ_lim, or 0 if never over.
  double max_torque_over_limit_Nm = 0.0;
  /// min over samples and joints of the distance to the nearest joint limit (negative outside).
  double min_joint_limit_margin_rad = 0.0;
  /// How far the joints left their range, rad: max(0, −min_joint_limit_margin_rad).
  double jointLimitExcess_rad() const { return std::max(0.0, -min_joint_limit_margin_rad); }
  /// max over samples and motors of the commanded |u_k,i|, N m; infinite if one was not finite.
  double maxAbsTorqueCommand_Nm() const;

  double solve_time_median_s = 0.0;
  double solve_time_max_s = 0.0;
  double solve_time_total_s = 0.0;
  /// Percentiles of the solve times (bench_run.hpp's percentile), s.
  double solve_time_p50_s = 0.0;
  double solve_time_p99_s = 0.0;
  /// Solves whose wall time exceeded the camera period N_up·T_s (missesCameraPeriod).
  int missed_periods = 0;
  int failed_solves = 0;
  /// "status: message" of the first failed solve, empty if none failed.
  std::string first_solver_failure;
  /// Policies the guard refused, and "t = …: detail" of the first.
  int refused_policies = 0;
  std::string first_refusal;
  /// Failed or refused solves after which the previous shifted policy went on / the loop began
  /// to hold the pose; samples commanded by the hold.
  int kept_policies = 0;
  int hold_pose_entries = 0;
  int samples_holding_pose = 0;
  /// MPC: 1 when the first policy was refused and solved again (kFirstPolicyIterationFactor).
  int first_policy_resolves = 0;

  std::optional<FirmwareRunReport> firmware;  ///< kSil / kPil only

  /// The plant's status; not kOk means the run stopped at the last recorded sample.
  robot::PlantStatus plant_status = robot::PlantStatus::kOk;
  std::string plant_message;

  bool plantFailed() const { return plant_status != robot::PlantStatus::kOk; }
  /// A compiled-in policy that is not this run's (the image was built for another task or
  /// solver): FirmwareRunReport::max_policy_mismatch_Nm > kCompiledInPolicyTolerance_Nm.
  bool policyMismatch() const {
    return firmware && firmware->max_policy_mismatch_Nm > kCompiledInPolicyTolerance_Nm;
  }
  /// A refused policy after which the previous one went on is the guard at work, not a failure of
  /// the run (it is counted beside the status: guardReport); a run that had to hold the pose
  /// abandoned its task for a while and is not ok.
  bool ok() const {
    return !plantFailed() && failed_solves == 0 && hold_pose_entries == 0 && !policyMismatch();
  }
  /// "ok", "plant failure", "solver failure", "policy refused" (the pose was held after a refusal)
  /// or "policy mismatch" (in that precedence).
  std::string status() const;
  /// One line of detail for a status other than "ok", else "".
  std::string message() const;
  /// "the policy guard refused N of M policies (…); first: …", or "" when it refused none.
  std::string guardReport() const;
};

/// The simulated duration of a run, s (whole samples): settings.duration_s, else t_d + 1 s for a
/// hit, else the horizon.
double closedLoopDuration_s(const problems::Task& task, const problems::BattingConfig& config,
                            const ClosedLoopSettings& settings);

/// Checks the settings and the task before anything runs: throws problems::TaskError for a task
/// problems::validateTask rejects, std::invalid_argument for settings that cannot be used (unknown
/// solver, negative delay, non-positive update period, a duration that is not positive and
/// finite or does not reach past t_d, a non-finite initial state).
void validateClosedLoop(const robot::RobotParameters& plant_parameters,
                        const problems::BattingConfig& config, const problems::Task& task,
                        const ClosedLoopSettings& settings);

/// Runs one task from settings.initial_state, by default rest at the zero pose
/// (validateClosedLoop first; its exceptions pass through). Numerical trouble of the solver or
/// the plant is reported in the result.
ClosedLoopResult runClosedLoop(const robot::RobotParameters& plant_parameters,
                               const problems::BattingConfig& config, const problems::Task& task,
                               const ClosedLoopSettings& settings);

// --- a sequence of goals in one run (thesis §5.5.1, Fig. 5.4) -------------------------------------

/// When the next goal of a sequence is issued and how long the run lasts.
struct GoalSequenceSettings {
  /// The loop; mode must be kMpc and duration_s (the whole run) must be given.
  ClosedLoopSettings loop;
  /// The robot has returned when every |q_i| < return_position_rad and |q̇_i| < return_velocity.
  double return_position_rad = 0.02;
  double return_velocity_rad_per_s = 0.05;
  /// …or at the latest this long after the previous hit.
  double max_wait_after_hit_s = 1.5;
};

/// The next goal; its hit_time_s (t_d) counts from the moment it is issued.
using GoalSource = std::function<problems::HitTask()>;

/// One goal of a sequence and how it went.
struct GoalOutcome {
  problems::HitTask task;         ///< as issued (t_d relative to issue_time_s)
  int issue_sample = 0;
  double issue_time_s = 0.0;
  int hit_sample = 0;             ///< issue_sample + round(t_d / T_s)
  double hit_time_s = 0.0;        ///< absolute
  bool reached = false;           ///< the run got to hit_sample
  Eigen::Vector3d achieved_position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d achieved_velocity_mps = Eigen::Vector3d::Zero();
  Eigen::Vector3d position_error_m = Eigen::Vector3d::Zero();    ///< achieved − desired
  Eigen::Vector3d velocity_error_mps = Eigen::Vector3d::Zero();  ///< achieved − desired
};

struct GoalSequenceResult {
  /// The whole run (its hit fields stay empty; the goals hold the hits).
  ClosedLoopResult run;
  std::vector<GoalOutcome> goals;
};

/// Runs goals one after the other in one continuous plant simulation from
/// settings.loop.initial_state, by default rest (the same
/// per-sample loop as runClosedLoop): the first goal is issued at t = 0, each further one at the
/// first camera sample after the previous hit at which the robot has returned (or
/// max_wait_after_hit_s has passed); after each hit the controller solves "wait" until the next
/// goal. A goal whose hit would fall after the end is not issued, and no further goal is drawn.
/// Throws problems::TaskError for a goal validateTask rejects, std::invalid_argument for bad
/// settings.
GoalSequenceResult runGoalSequence(const robot::RobotParameters& plant_parameters,
                                   const problems::BattingConfig& config, const GoalSource& next_goal,
                                   const GoalSequenceSettings& settings);

// --- a task that changes while the loop runs (the ball game) ------------------------------------

/// The task the controller pursues from sample k on: a hit at the absolute sample hit_sample
/// (task's hit_time_s is ignored: each solve's t_d is (hit_sample − k) T_s), or none (wait).
struct SampleTask {
  problems::Task task;
  int hit_sample = -1;
};

/// Asked before the solve of every sample k with the plant's sample at k.
using TaskAtSample = std::function<SampleTask(int k, const robot::PlantSample& now)>;
/// Sees every recorded sample, in order.
using SampleObserver = std::function<void(int k, const ClosedLoopSample& sample)>;

/// The loop of runClosedLoop (mode kMpc, settings.duration_s given) with the task named anew at
/// every sample: a task whose hit moves with a prediction is re-solved at the next camera sample.
/// validateClosedLoop's checks of the settings apply; a task whose hit_sample lies in the past or
/// beyond the horizon is the caller's to avoid (the solve of such a sample waits instead). Throws
/// std::invalid_argument for bad settings.
ClosedLoopResult runClosedLoopWithTasks(const robot::RobotParameters& plant_parameters,
                                        const problems::BattingConfig& config, const ClosedLoopSettings& settings,
                                        const TaskAtSample& task_at, const SampleObserver& observe);

}  // namespace doggy::experiments
