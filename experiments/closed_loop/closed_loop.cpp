#include "closed_loop.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <utility>

#include <fmt/format.h>

#include "doggy/fw/motor_driver.hpp"
#include "doggy/robot/dynamics.hpp"
#include "doggy/robot/kinematics.hpp"
#include "doggy/solvers/solver.hpp"
#include "doggy/solvers/solver_registry.hpp"
#include "bench_run.hpp"
#include "delay_prediction.hpp"
#include "firmware_session.hpp"

namespace doggy::experiments {
namespace {

using robot::BearingModel;
using robot::PlantState;
using solvers::AffinePolicy;

// Blocks of the plant state (bearing layout of eq. (3.19), also for the rigid plant).
constexpr Eigen::Index kLinkQ = BearingModel::kQ + BearingModel::kBearingDof;  // q1..q3
constexpr Eigen::Index kThetad = BearingModel::kThetad;                         // θ̇1..θ̇3

/// Longest run accepted, s (the same bound as `doggy simulate`).
constexpr double kMaxClosedLoopDuration_s = 3600.0;

/// A policy running (or waiting to run) on the "microcontroller": index j = k − origin_sample.
struct ScheduledPolicy {
  AffinePolicy policy;
  int origin_sample = 0;
  int solve = -1;  // index of the solve that produced it, −1 for the zero and hold policies
  PolicySource source = PolicySource::kZero;
};

struct PendingPolicy {
  ScheduledPolicy scheduled;
  int activation_sample = 0;
};

int samplesFor(double duration_s, double sample_time_s) {
  return static_cast<int>(std::lround(duration_s / sample_time_s));
}

/// The task of the problem solved at sample k: t_d shifted by the elapsed k samples (in whole
/// samples, so the hit step stays n_d − k exactly), or "wait" from the hit sample on.
problems::Task remainingTask(const problems::Task& task, int hit_sample, int k, double sample_time_s) {
  if (!task || k >= hit_sample) return std::nullopt;
  if (k == 0) return task;
  problems::HitTask remaining = *task;
  remaining.hit_time_s = static_cast<double>(hit_sample - k) * sample_time_s;
  return remaining;
}

/// The true head centre and velocity of the plant state: the bearing chain on the five link
/// coordinates when the plant has the bearing, the rigid chain otherwise.
class HeadKinematics {
 public:
  HeadKinematics(const robot::RobotParameters& parameters, bool bearing)
      : bearing_(bearing),
        rigid_(robot::makeRigidChain(parameters)),
        flexible_(robot::makeBearingChain(parameters)) {}

  void evaluate(const PlantState& x, Eigen::Vector3d& position_m, Eigen::Vector3d& velocity_mps) const {
    if (bearing_) {
      const robot::BearingChain::JointVector q = x.segment<5>(BearingModel::kQ);
      const robot::BearingChain::JointVector qd = x.segment<5>(BearingModel::kQd);
      position_m = flexible_.headPosition(q);
      velocity_mps = flexible_.headJacobian(q) * qd;
    } else {
      const robot::RigidChain::JointVector q = x.segment<3>(kLinkQ);
      const robot::RigidChain::JointVector qd = x.segment<3>(BearingModel::kQd + BearingModel::kBearingDof);
      position_m = rigid_.headPosition(q);
      velocity_mps = rigid_.headJacobian(q) * qd;
    }
  }

 private:
  bool bearing_;
  robot::RigidChain rigid_;
  robot::BearingChain flexible_;
};

double median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const std::size_t middle = values.size() / 2;
  return values.size() % 2 == 1 ? values[middle] : 0.5 * (values[middle - 1] + values[middle]);
}

}  // namespace

const char* toString(FirmwareLoop loop) {
  switch (loop) {
    case FirmwareLoop::kIdeal: return "ideal";
    case FirmwareLoop::kSil: return "sil";
    case FirmwareLoop::kPil: return "pil";
  }
  return "unknown";
}

const char* toString(PolicySource source) {
  switch (source) {
    case PolicySource::kZero: return "zero";
    case PolicySource::kSolver: return "solver";
    case PolicySource::kHoldPose: return "hold pose";
  }
  return "unknown";
}

const char* toString(ClosedLoopMode mode) {
  switch (mode) {
    case ClosedLoopMode::kMpc: return "mpc";
    case ClosedLoopMode::kOpenLoop: return "open-loop";
  }
  return "unknown";
}

robot::RobotParameters controllerParameters(const robot::RobotParameters& plant_parameters,
                                            const ModelVariant& variant) {
  robot::RobotParameters parameters = plant_parameters;
  if (!variant.belt_damping) parameters.joints.belt_damping_Nms_per_rad.setZero();
  if (!variant.coulomb_friction) parameters.joints.coulomb_friction_Nm.setZero();
  return parameters;
}

robot::PlantOptions nominalPlantOptions() {
  robot::PlantOptions options;
  options.bearing = false;
  options.effects = robot::ModelEffects{false, false};
  options.sensor_noise = false;
  return options;
}

AffinePolicy shiftPolicy(const AffinePolicy& policy, int steps) {
  if (steps < 0) throw std::invalid_argument(fmt::format("shiftPolicy: negative shift {}", steps));
  AffinePolicy shifted;
  shifted.sample_time_s = policy.sample_time_s;
  const int length = policy.steps();
  shifted.resize(length);
  if (length == 0) return shifted;
  for (int n = 0; n < length; ++n) {
    // Entries past the end repeat the last one: K̄_{N−1} appended `steps` times (PC1 line 7).
    const auto from = static_cast<std::size_t>(std::min(n + steps, length - 1));
    const auto to = static_cast<std::size_t>(n);
    shifted.u_ff[to] = policy.u_ff[from];
    shifted.gain[to] = policy.gain[from];
    shifted.x_ref[to] = policy.x_ref[from];
  }
  return shifted;
}

AffinePolicy zeroPolicy(int steps, double sample_time_s) {
  AffinePolicy policy;
  policy.sample_time_s = sample_time_s;
  policy.resize(steps);
  for (auto& u : policy.u_ff) u.setZero();
  for (auto& k : policy.gain) k.setZero();
  for (auto& x : policy.x_ref) x.setZero();
  return policy;
}

double ClosedLoopResult::maxAbsTorqueCommand_Nm() const {
  double peak = 0.0;
  for (const ClosedLoopSample& sample : samples) {
    const double here = sample.torque_command_Nm.cwiseAbs().maxCoeff();
    peak = std::isfinite(here) ? std::max(peak, here) : std::numeric_limits<double>::infinity();
  }
  return peak;
}

std::string ClosedLoopResult::status() const {
  if (plantFailed()) return "plant failure";
  if (failed_solves > 0) return "solver failure";
  if (hold_pose_entries > 0) return "policy refused";
  if (policyMismatch()) return "policy mismatch";
  return "ok";
}

std::string ClosedLoopResult::message() const {
  std::string text;
  if (plantFailed()) {
    const double stopped_s = samples.empty() ? 0.0 : samples.back().time_s;
    text = fmt::format("the plant stopped after t = {} s: {}: {}", stopped_s,
                       robot::toString(plant_status), plant_message);
  }
  if (failed_solves > 0) {
    if (!text.empty()) text += "; ";
    text += fmt::format("{} of {} solves failed (their previous shifted policy kept running); first: {}",
                        failed_solves, solves.size(), first_solver_failure);
  }
  if (failed_solves == 0 && hold_pose_entries > 0) {
    if (!text.empty()) text += "; ";
    text += guardReport();
  }
  if (policyMismatch()) {
    if (!text.empty()) text += "; ";
    text += fmt::format("the firmware's compiled-in policy differs from this run's by up to {:.3g} N m (> {} N m): "
                        "build the image from 'doggy export --format header' with the same task, solver, "
                        "parameters and config",
                        firmware->max_policy_mismatch_Nm, kCompiledInPolicyTolerance_Nm);
  }
  return text;
}

std::string ClosedLoopResult::guardReport() const {
  if (refused_policies == 0) return {};
  return fmt::format("the policy guard refused {} of {} policies (after a failed or refused solve the previous "
                     "policy went on {} times, the pose was held {} times for {} samples); first: {}",
                     refused_policies, solves.size(), kept_policies, hold_pose_entries, samples_holding_pose,
                     first_refusal);
}

double closedLoopDuration_s(const problems::Task& task, const problems::BattingConfig& config,
                            const ClosedLoopSettings& settings) {
  if (settings.duration_s) return *settings.duration_s;
  return task ? task->hit_time_s + 1.0 : config.horizon_s;
}

void validateClosedLoop(const robot::RobotParameters& plant_parameters,
                        const problems::BattingConfig& config, const problems::Task& task,
                        const ClosedLoopSettings& settings) {
  const double sample_time_s = plant_parameters.sample_time_s;
  if (task) {
    problems::validateTask(*task, plant_parameters.geometry, config.horizon_s, sample_time_s,
                           config.task_tolerances);
  }
  (void)solvers::makeSolver(settings.solver, settings.solver_overrides);  // throws std::invalid_argument naming the known ones
  if (settings.update_period_samples < 1) {
    throw std::invalid_argument(fmt::format("the update period must be at least one sample, got {}",
                                            settings.update_period_samples));
  }
  if (settings.computation_delay_samples < 0) {
    throw std::invalid_argument(fmt::format("the computation delay must be 0 or more samples, got {}",
                                            settings.computation_delay_samples));
  }
  const double camera_period_s = settings.update_period_samples * sample_time_s;
  if (settings.solve_deadline_s &&
      !(std::isfinite(*settings.solve_deadline_s) && *settings.solve_deadline_s > 0.0 &&
        *settings.solve_deadline_s <= camera_period_s)) {
    throw std::invalid_argument(fmt::format("the solve deadline must be in (0, {}] s (the camera period), got {}",
                                            camera_period_s, *settings.solve_deadline_s));
  }
  if (settings.delay_compensation && settings.firmware != FirmwareLoop::kIdeal &&
      settings.computation_delay_samples > settings.update_period_samples) {
    throw std::invalid_argument(fmt::format(
        "with the firmware in the loop a compensated delay must be at most the update period ({} samples), got {}: "
        "the previous GAINS frame covers no further",
        settings.update_period_samples, settings.computation_delay_samples));
  }
  if (settings.compiled_in_policy) {
    if (settings.firmware == FirmwareLoop::kIdeal) {
      throw std::invalid_argument("a compiled-in policy needs the firmware in the loop (sil or pil)");
    }
    if (settings.mode != ClosedLoopMode::kOpenLoop) {
      throw std::invalid_argument("a compiled-in policy is one open-loop policy: use the open-loop mode");
    }
    if (settings.initial_state && !settings.initial_state->isZero()) {
      throw std::invalid_argument("a compiled-in policy starts from rest at the zero pose, as doggy export solves it");
    }
  }
  if (settings.initial_state && !settings.initial_state->allFinite()) {
    throw std::invalid_argument("the initial state is not finite");
  }
  const double duration_s = closedLoopDuration_s(task, config, settings);
  if (!std::isfinite(duration_s) || duration_s <= 0.0 || duration_s > kMaxClosedLoopDuration_s) {
    throw std::invalid_argument(
        fmt::format("the duration must be in (0, {}] s, got {}", kMaxClosedLoopDuration_s, duration_s));
  }
  if (samplesFor(duration_s, sample_time_s) < 1) {
    throw std::invalid_argument(fmt::format("the duration {} s is shorter than one sample", duration_s));
  }
  if (task && samplesFor(duration_s, sample_time_s) < problems::hitStep(*task, sample_time_s)) {
    throw std::invalid_argument(fmt::format(
        "the duration {} s ends before the hit at t_d = {} s", duration_s, task->hit_time_s));
  }
}

namespace {

/// The task the controller pursues at sample k: `task` with its absolute hit sample (−1 with no
/// task). remainingTask turns it into the problem of the solve at k.
using ActiveTask = SampleTask;

/// Pseudo Code 1/2 over a number of sample periods from settings.initial_state (default rest at
/// the zero pose), one method per part of a sample: the solve (PC1 lines 7-13), the firmware's
/// exchange, the gains streamed to it (PC1 line 14), the 250 Hz actuation and the limit
/// figures. run() is the loop; the constructor is the set-up (plant, solver, firmware session).
class ClosedLoopRun {
 public:
  ClosedLoopRun(const robot::RobotParameters& plant_parameters, const problems::BattingConfig& config,
                const ClosedLoopSettings& settings, int samples);

  /// `task_at(k, now)` names the task at every sample k (before the solve of k), `observe(k,
  /// sample)` sees every recorded sample. Fills everything of the result but the hit fields.
  template <typename TaskAt, typename Observe>
  ClosedLoopResult run(TaskAt&& task_at, Observe&& observe);

 private:
  void startFirmware();
  const ScheduledPolicy& policyAt(int s) const;
  void solve(int k, double time_s, const robot::RigidModel::State& x_read, const ActiveTask& active);
  Eigen::Vector3d scheduledTorque_Nm(int s, const robot::RigidModel::State& x) const;
  bool usable(const ClosedLoopSolve& record) const;
  solvers::PolicyAssessment guard(const problems::BattingProblem& problem, const solvers::SolveResult& solved) const;
  const solvers::SolveResult& resolveRefusedFirstPolicy(const problems::BattingProblem& problem,
                                                        const robot::RigidModel::State& x_from,
                                                        const solvers::SolveResult& solved,
                                                        ClosedLoopSolve& record);
  void keepOrHold(int origin, int activation, const robot::RigidModel::State& x_from, ClosedLoopSolve& record);
  bool stillValid(const ScheduledPolicy& policy, int origin, int activation,
                  const robot::RigidModel::State& x_from) const;
  const solvers::Gain& fallbackGain();
  void compileInLatestPolicy();
  /// The firmware's exchange of sample k; writes its estimate (rigid view) into x_ctrl.
  FirmwareExchange exchangeWithFirmware(int k, const robot::PlantSample& now, const robot::RigidModel::State& x_true,
                                        robot::RigidModel::State& x_ctrl);
  void activatePendingPolicies(int k);
  void streamGains(int k);
  ClosedLoopSample actuate(int k, const robot::PlantSample& now, const robot::RigidModel::State& x_ctrl,
                           const FirmwareExchange& exchanged);
  void recordLimits(const ClosedLoopSample& sample);
  void finish();

  const robot::RobotParameters& plant_parameters_;
  const problems::BattingConfig& config_;
  const ClosedLoopSettings& settings_;
  const int samples_;
  const double sample_time_s_;
  const bool mpc_;
  const int delay_;
  const bool compensate_;  // delay compensation: solve from x̂_{k+d}, index 0 active at k + d
  const double camera_period_s_;
  const bool firmware_;
  const robot::RobotParameters model_parameters_;
  const fw::MotorDriverConstants<double> controller_driver_;
  const fw::MotorDriverConstants<double> plant_driver_;
  const HeadKinematics head_;
  const problems::HardConstraints limits_;  // the controller's joint range and τ_lim
  const robot::RigidDiscreteModel prediction_model_;  // F with the pwm held: predictionModel
  const std::unique_ptr<solvers::Solver> solver_;
  std::unique_ptr<solvers::Solver> first_policy_solver_;  // resolveRefusedFirstPolicy's, more iterations
  robot::Plant plant_;

  ClosedLoopResult result_;
  ScheduledPolicy running_;
  ScheduledPolicy latest_;  // the PC's newest policy, shifted into every warm start
  std::deque<PendingPolicy> pending_;
  std::vector<double> solve_times_s_;
  std::optional<solvers::Gain> fallback_gain_;  // the hold's K_fb, computed at the first hold

  std::unique_ptr<FirmwareTransport> transport_;
  InProcessFirmware* in_process_ = nullptr;  // kSil: the transport, for compileIn
  std::unique_ptr<FirmwareSession> session_;
  std::vector<std::uint32_t> step_instructions_;
  FirmwareRunReport firmware_report_;
  Eigen::Vector4d squared_error_sum_ = Eigen::Vector4d::Zero();
};

/// The solver's overrides with the MPC solve deadline, for a solver that has one (and no deadline
/// of its own from the caller).
solvers::SolverOverrides overridesWithDeadline(const ClosedLoopSettings& settings) {
  solvers::SolverOverrides overrides = settings.solver_overrides;
  const solvers::SolverEntry* entry = solvers::findSolver(settings.solver);
  if (settings.mode == ClosedLoopMode::kMpc && settings.solve_deadline_s && entry != nullptr &&
      entry->traits.has_deadline && !overrides.deadline_s) {
    overrides.deadline_s = settings.solve_deadline_s;
  }
  return overrides;
}

/// The delay prediction's model: the controller's F (its parameters, substeps) with the input
/// held as the motors hold it, the pwm (the back EMF lowers the torque over the sample). A solver
/// may hold the torque (the thesis' choice, problems/batting.yaml input_hold); over the d samples
/// of a prediction that error is not corrected by feedback and grows with d (docs/reproduce.md,
/// "Delay compensation").
robot::RigidDiscreteModel predictionModel(const robot::RigidDiscreteModel& controller_model) {
  return robot::RigidDiscreteModel(controller_model.model(), controller_model.sampleTime_s(),
                                   controller_model.substeps(), robot::InputHold::kPwm);
}

/// The horizon length of every problem (the same N for every solve, a receding horizon).
int horizonStepsOf(const robot::RobotParameters& model_parameters, const problems::BattingConfig& config) {
  const problems::BattingProblem probe(model_parameters, config, std::nullopt);
  return probe.horizonSteps();
}

ClosedLoopRun::ClosedLoopRun(const robot::RobotParameters& plant_parameters, const problems::BattingConfig& config,
                             const ClosedLoopSettings& settings, int samples)
    : plant_parameters_(plant_parameters),
      config_(config),
      settings_(settings),
      samples_(samples),
      sample_time_s_(plant_parameters.sample_time_s),
      mpc_(settings.mode == ClosedLoopMode::kMpc),
      delay_(mpc_ ? settings.computation_delay_samples : 0),
      compensate_(settings.delay_compensation && delay_ > 0),
      camera_period_s_(settings.update_period_samples * plant_parameters.sample_time_s),
      firmware_(settings.firmware != FirmwareLoop::kIdeal),
      model_parameters_(controllerParameters(plant_parameters, settings.model)),
      controller_driver_(model_parameters_.driver()),
      plant_driver_(plant_parameters.driver()),
      head_(plant_parameters, settings.plant.bearing),
      limits_(problems::BattingProblem(model_parameters_, config, std::nullopt).hardConstraints()),
      prediction_model_(predictionModel(problems::BattingProblem(model_parameters_, config, std::nullopt).dynamics())),
      solver_(solvers::makeSolver(settings.solver, overridesWithDeadline(settings))),
      plant_(plant_parameters, settings.plant) {
  result_.sample_time_s = sample_time_s_;
  result_.torque_limit_Nm = plant_parameters.torqueLimit_Nm();
  result_.samples.reserve(static_cast<std::size_t>(samples) + 1);
  result_.min_joint_limit_margin_rad = std::numeric_limits<double>::infinity();
}

template <typename TaskAt, typename Observe>
ClosedLoopResult ClosedLoopRun::run(TaskAt&& task_at, Observe&& observe) {
  const PlantState initial =
      settings_.initial_state ? robot::fromRigidState(*settings_.initial_state) : PlantState::Zero();
  result_.plant_status = plant_.reset(initial, 0.0);
  if (result_.plantFailed()) {
    result_.plant_message = plant_.message();
    result_.min_joint_limit_margin_rad = 0.0;
    return std::move(result_);
  }
  running_ = ScheduledPolicy{zeroPolicy(horizonStepsOf(model_parameters_, config_), sample_time_s_), 0, -1};  // PC1 line 3
  latest_ = running_;
  if (firmware_) startFirmware();

  for (int k = 0; k <= samples_; ++k) {
    const robot::PlantSample& now = plant_.last();
    const robot::RigidModel::State x_true = robot::toRigidState(now.state);
    robot::RigidModel::State x_ctrl = x_true;
    const ActiveTask active = task_at(k, now);
    // A compiled-in policy is solved before sample 0 from the initial state (doggy export's
    // solve), since the firmware plays its first step at sample 0.
    if (settings_.compiled_in_policy && k == 0) {
      solve(k, now.time_s, x_true, active);
      if (in_process_ != nullptr && latest_.solve >= 0) compileInLatestPolicy();
    }
    FirmwareExchange exchanged;
    if (firmware_) exchanged = exchangeWithFirmware(k, now, x_true, x_ctrl);
    const bool solve_now =
        !settings_.compiled_in_policy && k < samples_ && (mpc_ ? k % settings_.update_period_samples == 0 : k == 0);
    if (solve_now) solve(k, now.time_s, x_ctrl, active);
    activatePendingPolicies(k);
    if (firmware_ && !settings_.compiled_in_policy && k < samples_ && k % settings_.update_period_samples == 0) {
      streamGains(k);
    }

    ClosedLoopSample sample = actuate(k, now, x_ctrl, exchanged);
    recordLimits(sample);
    if (sample.policy_source == PolicySource::kHoldPose) ++result_.samples_holding_pose;
    observe(k, sample);
    const Eigen::Vector3d pwm_command = sample.pwm_command;
    result_.samples.push_back(std::move(sample));

    if (k == samples_) break;
    result_.plant_status = plant_.step(pwm_command);
    if (result_.plantFailed()) {
      result_.plant_message = plant_.message();
      break;
    }
  }
  finish();
  return std::move(result_);
}

// The firmware in the loop: configured with the controller's model, started on the zero
// policy (PC1 line 3) for its first frame, then asked to play the schedule.
void ClosedLoopRun::startFirmware() {
  constexpr std::uint32_t kFirmwareBootId = 0x5110B007U;
  if (settings_.firmware == FirmwareLoop::kPil) {
    if (!settings_.firmware_transport) throw std::invalid_argument("processor in the loop needs a transport to the board");
    transport_ = settings_.firmware_transport();
  } else {
    auto core = std::make_unique<InProcessFirmware>(kFirmwareBootId);
    in_process_ = core.get();
    transport_ = std::move(core);
  }
  session_ = std::make_unique<FirmwareSession>(*transport_, static_cast<std::uint32_t>(settings_.plant.seed) ^ 0x9C0FFEEU);
  if (!settings_.compiled_in_policy) {
    // The configuration and the first frame go out at once: they precede sample 0.
    session_->configure(solvers::firmwareConfig(model_parameters_, settings_.firmware_tuning));
    session_->sendGains(solvers::gainsMessage(running_.policy, 0, fw::kMaxGainStepsPerFrame, 0));
  } else if (settings_.firmware == FirmwareLoop::kSil) {
    // Compiled in: the model as doggy export writes doggy_config.h (in-process: in a CONFIG).
    session_->configure(solvers::firmwareConfig(model_parameters_, settings_.firmware_tuning));
  }
  session_->setMode(fw::Mode::kSchedule);
  if (settings_.link_baud > 0) {
    session_->setBytesPerSample(static_cast<std::size_t>(
        std::floor(static_cast<double>(settings_.link_baud) / 10.0 * plant_parameters_.sample_time_s)));
  }
}

// The policy the PC plans to run at sample s: the newest one activated by then.
const ScheduledPolicy& ClosedLoopRun::policyAt(int s) const {
  const ScheduledPolicy* chosen = &running_;
  for (const PendingPolicy& p : pending_) {
    if (p.activation_sample <= s) chosen = &p.scheduled;
  }
  return *chosen;
}

// The torque the policy scheduled for sample s commands from x (what runs while a solve is under
// way): the prediction's law.
Eigen::Vector3d ClosedLoopRun::scheduledTorque_Nm(int s, const robot::RigidModel::State& x) const {
  const ScheduledPolicy& p = policyAt(s);
  if (p.policy.steps() == 0) return Eigen::Vector3d::Zero();
  return p.policy.evaluate(std::min(s - p.origin_sample, p.policy.steps() - 1), x);
}

// One solve at sample k from the state read there, x_read (the controller's view; PC1 lines
// 7-13). Its policy becomes active at k + d; with delay compensation the solve starts from the
// predicted x̂_{k+d} (its `origin`, index 0 of the new policy), else from x_read at k.
void ClosedLoopRun::solve(int k, double time_s, const robot::RigidModel::State& x_read, const ActiveTask& active) {
  const int predicted_samples = compensate_ ? delay_ : 0;
  const int origin = k + predicted_samples;
  const int activation = k + delay_;
  const robot::RigidModel::State x_from =
      compensate_ ? predictDelayedState(prediction_model_, x_read, k, predicted_samples,
                                        [this](int s, const robot::RigidModel::State& x) { return scheduledTorque_Nm(s, x); })
                  : x_read;
  // PC1 line 7: the previous gains shifted by the samples run since they were computed.
  const AffinePolicy warm = shiftPolicy(latest_.policy, origin - latest_.origin_sample);
  const problems::Task task_now = remainingTask(active.task, active.hit_sample, origin, sample_time_s_);
  problems::BattingProblem problem(model_parameters_, config_, task_now);
  solver_->setup(problem);
  const solvers::WarmStart warm_start{latest_.solve >= 0 ? &warm : nullptr};
  ClosedLoopSolve record;
  const solvers::SolveResult* solved_ptr = &solver_->solve(x_from, warm_start);
  record.iterations = solved_ptr->iterations;
  record.solve_time_s = solved_ptr->solve_time_s;
  if (solvers::hasPolicy(solved_ptr->status) && settings_.guard_policies) {
    record.guard = guard(problem, *solved_ptr);
    solved_ptr = &resolveRefusedFirstPolicy(problem, x_from, *solved_ptr, record);
  }
  const solvers::SolveResult& solved = *solved_ptr;

  record.time_s = time_s;
  record.sample = k;
  record.predicted_samples = predicted_samples;
  record.start_state = x_from;
  record.missed_period = mpc_ && missesCameraPeriod(record.solve_time_s, camera_period_s_);
  if (record.missed_period) ++result_.missed_periods;
  record.status = solvers::toString(solved.status);
  record.message = solved.message;
  record.applied = solvers::hasPolicy(solved.status);
  record.hit_task = task_now.has_value();
  record.hit_time_s = task_now ? task_now->hit_time_s : 0.0;
  record.damped_steps = solved.damped_steps;
  record.refused_warm_starts = solved.refused_warm_starts;
  record.cost = solved.cost;
  record.predicted_max_torque_violation_Nm = solved.max_torque_violation_Nm;
  record.predicted_max_joint_limit_violation_rad = solved.max_joint_limit_violation_rad;
  if (record.applied && settings_.guard_policies) {
    record.applied = record.guard.accepted();
    record.refused = !record.applied;
  }
  const int solve_index = static_cast<int>(result_.solves.size());
  solve_times_s_.push_back(record.solve_time_s);

  if (record.applied && !usable(record)) {
    record.applied = false;  // too late for its period: the previous shifted policy keeps running
    keepOrHold(origin, activation, x_from, record);
  } else if (record.applied) {
    latest_ = ScheduledPolicy{solved.policy, origin, solve_index, PolicySource::kSolver};
    pending_.push_back(PendingPolicy{latest_, activation});
  } else if (record.refused) {
    ++result_.refused_policies;
    if (result_.first_refusal.empty()) result_.first_refusal = fmt::format("t = {} s: {}", time_s, record.guard.detail);
    keepOrHold(origin, activation, x_from, record);
  } else {
    ++result_.failed_solves;
    if (result_.first_solver_failure.empty()) {
      result_.first_solver_failure = fmt::format("t = {} s: {}{}{}", time_s, record.status,
                                                 record.message.empty() ? "" : ": ", record.message);
    }
    keepOrHold(origin, activation, x_from, record);
  }
  result_.solves.push_back(std::move(record));
}

// With a solve deadline, a policy that missed the camera period arrives too late to be used.
bool ClosedLoopRun::usable(const ClosedLoopSolve& record) const {
  return !(mpc_ && settings_.solve_deadline_s && record.missed_period);
}

// The guard's played window: in MPC the steps a policy may run before it is replaced (it is kept
// over failed solves up to that), in open loop the whole policy.
solvers::PolicyAssessment ClosedLoopRun::guard(const problems::BattingProblem& problem,
                                               const solvers::SolveResult& solved) const {
  const int played_steps = mpc_ ? settings_.policy_guard.played_steps : 0;
  return solvers::assessPolicy(problem.hardConstraints(), solved, played_steps, settings_.policy_guard);
}

// The first policy of an MPC run has nothing to fall back on but the hold, and nothing is played
// while it is computed: the robot waits at rest for it. So a refused first policy is solved
// again from the same state with kFirstPolicyIterationFactor times the iterations (the thesis'
// four from u = 0 can leave a feed-forward spike the guard refuses; sixteen remove it). A warm
// start from the refused policy would not do: tloc's thesis mode rightly distrusts it and starts
// from u = 0 again. Any later refusal falls back at once: then a policy runs and time is short.
const solvers::SolveResult& ClosedLoopRun::resolveRefusedFirstPolicy(const problems::BattingProblem& problem,
                                                                     const robot::RigidModel::State& x_from,
                                                                     const solvers::SolveResult& solved,
                                                                     ClosedLoopSolve& record) {
  const solvers::SolverEntry* entry = solvers::findSolver(settings_.solver);
  const bool first_policy = mpc_ && latest_.solve < 0 && latest_.source != PolicySource::kHoldPose;
  if (!first_policy || record.guard.accepted() || entry == nullptr || !entry->traits.has_iteration_count ||
      solved.iterations <= 0) {
    return solved;
  }
  solvers::SolverOverrides more = settings_.solver_overrides;
  more.iterations = kFirstPolicyIterationFactor * solved.iterations;
  first_policy_solver_ = solvers::makeSolver(settings_.solver, more);
  first_policy_solver_->setup(problem);
  const solvers::SolveResult& again = first_policy_solver_->solve(x_from, solvers::WarmStart{nullptr});
  ++result_.first_policy_resolves;
  record.iterations += again.iterations;  // the solve's work is both
  record.solve_time_s += again.solve_time_s;
  if (!solvers::hasPolicy(again.status)) return solved;
  record.guard = guard(problem, again);
  return again;
}

// A kept policy is valid inside its played window — it must still cover the samples until the
// next solve can take over — and while the state solved from (at sample `origin`; activation:
// when the next policy would have taken over) is near its reference.
bool ClosedLoopRun::stillValid(const ScheduledPolicy& policy, int origin, int activation,
                               const robot::RigidModel::State& x_from) const {
  if (policy.source == PolicySource::kHoldPose) return true;
  if (policy.source != PolicySource::kSolver || !mpc_ || policy.policy.steps() == 0) return false;
  const int j = origin - policy.origin_sample;
  const int covered_until = j + (activation - origin) + settings_.update_period_samples;
  if (covered_until > settings_.policy_guard.played_steps) return false;
  const solvers::State& reference = policy.policy.x_ref[static_cast<std::size_t>(std::min(j, policy.policy.steps() - 1))];
  const double tracking_error_rad =
      (x_from.segment<3>(robot::RigidModel::kQ) - reference.segment<3>(robot::RigidModel::kQ)).cwiseAbs().maxCoeff();
  return tracking_error_rad <= settings_.policy_guard.max_tracking_error_rad;
}

// After a failed, refused or late solve: the previous shifted policy goes on while valid (PC1),
// else the loop holds the pose it solved from (the state at `origin`) from `activation` on.
void ClosedLoopRun::keepOrHold(int origin, int activation, const robot::RigidModel::State& x_from,
                               ClosedLoopSolve& record) {
  if (!settings_.guard_policies || stillValid(latest_, origin, activation, x_from)) {
    record.fallback = "kept";
    ++result_.kept_policies;
    return;
  }
  record.fallback = "hold";
  ++result_.hold_pose_entries;
  latest_ = ScheduledPolicy{solvers::holdPosePolicy(fallbackGain(), x_from, limits_, settings_.policy_guard,
                                                    latest_.policy.steps(), sample_time_s_),
                            origin, -1, PolicySource::kHoldPose};
  pending_.push_back(PendingPolicy{latest_, activation});
}

const solvers::Gain& ClosedLoopRun::fallbackGain() {
  if (!fallback_gain_) fallback_gain_ = solvers::fallbackLqrGain(model_parameters_, settings_.firmware_tuning);
  return *fallback_gain_;
}

void ClosedLoopRun::compileInLatestPolicy() {
  std::vector<fw::GainStep> steps;
  steps.reserve(static_cast<std::size_t>(latest_.policy.steps()));
  for (int n = 0; n < latest_.policy.steps(); ++n) steps.push_back(solvers::gainStep(latest_.policy, n));
  if (!in_process_->compileIn(std::move(steps))) {
    throw std::runtime_error("the compiled-in policy has a non-finite number");  // a solver bug: hasPolicy checked it
  }
}

FirmwareExchange ClosedLoopRun::exchangeWithFirmware(int k, const robot::PlantSample& now,
                                                     const robot::RigidModel::State& x_true,
                                                     robot::RigidModel::State& x_ctrl) {
  FirmwareExchange exchanged = session_->exchange(static_cast<std::uint32_t>(k), now.sensors);
  for (int i = 0; i < 3; ++i) {  // the rigid view of the 16-state estimate (bearing dropped)
    x_ctrl(robot::RigidModel::kQ + i) = exchanged.state.x_estimate[2 + i];
    x_ctrl(robot::RigidModel::kQd + i) = exchanged.state.x_estimate[7 + i];
    x_ctrl(robot::RigidModel::kTheta + i) = exchanged.state.x_estimate[10 + i];
    x_ctrl(robot::RigidModel::kThetad + i) = exchanged.state.x_estimate[13 + i];
  }
  const robot::RigidModel::State error = x_ctrl - x_true;
  for (int b = 0; b < 4; ++b) {
    const double block = error.segment<3>(3 * b).cwiseAbs().maxCoeff();
    squared_error_sum_(b) += error.segment<3>(3 * b).squaredNorm() / 3.0;
    firmware_report_.max_error(b) = std::max(firmware_report_.max_error(b), block);
  }
  firmware_report_.counters = exchanged.state.counters;
  if (exchanged.state.mode == fw::Mode::kFallback) ++firmware_report_.samples_in_fallback;
  if (exchanged.state.mode == fw::Mode::kIdle) ++firmware_report_.samples_idle;
  if (exchanged.actuation.step_instructions > 0 && k > 0) step_instructions_.push_back(exchanged.actuation.step_instructions);
  return exchanged;
}

void ClosedLoopRun::activatePendingPolicies(int k) {
  while (!pending_.empty() && pending_.front().activation_sample <= k) {
    running_ = std::move(pending_.front().scheduled);
    pending_.pop_front();
  }
}

// PC1 line 14: the steps for the next 2·N_up samples, from the one after the sample read —
// every camera period, open loop too: the firmware's schedule holds 32 samples, not a whole
// policy, so the PC streams even a policy it computed once.
// With delay compensation the frame starts at k + d, where the new policy begins: the steps
// before it went out in the previous frame, and would arrive too late now anyway.
void ClosedLoopRun::streamGains(int k) {
  const int first_sample = k + (compensate_ ? std::max(delay_, 1) : 1);
  fw::GainsMessage gains;
  gains.first_sample = static_cast<std::uint32_t>(first_sample);
  gains.count = static_cast<std::uint8_t>(fw::kMaxGainStepsPerFrame);
  for (int i = 0; i < fw::kMaxGainStepsPerFrame; ++i) {
    const int s = first_sample + i;
    const ScheduledPolicy& p = policyAt(s);
    gains.steps[i] = solvers::gainStep(p.policy, std::min(s - p.origin_sample, p.policy.steps() - 1));
  }
  session_->sendGains(gains);
}

// The 250 Hz controller: u_k = u_ff[j] + K[j] (x − x_ref[j]); past the end, the last law. With
// the firmware in the loop, its actuation is the command.
ClosedLoopSample ClosedLoopRun::actuate(int k, const robot::PlantSample& now, const robot::RigidModel::State& x_ctrl,
                                        const FirmwareExchange& exchanged) {
  const PlantState& x_plant = now.state;
  ClosedLoopSample sample;
  sample.time_s = now.time_s;
  sample.state = x_plant;
  sample.controller_state = x_ctrl;
  sample.policy_solve = running_.solve;
  sample.policy_source = running_.source;
  if (running_.policy.steps() > 0) {
    const int j = std::min(k - running_.origin_sample, running_.policy.steps() - 1);
    sample.policy_index = j;
    if (!firmware_) sample.torque_command_Nm = running_.policy.evaluate(j, x_ctrl);
  }
  if (firmware_) {
    sample.firmware_mode = exchanged.actuation.mode;
    if (settings_.compiled_in_policy && exchanged.actuation.mode == fw::Mode::kSchedule && running_.solve >= 0) {
      // Is the image's policy this run's? The PC's law at the firmware's own estimate.
      const Eigen::Vector3d expected = running_.policy.evaluate(sample.policy_index, x_ctrl);
      for (int i = 0; i < 3; ++i) {
        const double difference = std::abs(static_cast<double>(exchanged.actuation.torque_command_Nm[i]) - expected[i]);
        firmware_report_.max_policy_mismatch_Nm = std::isfinite(difference)
                                                      ? std::max(firmware_report_.max_policy_mismatch_Nm, difference)
                                                      : std::numeric_limits<double>::infinity();
      }
    }
    sample.step_instructions = exchanged.actuation.step_instructions;
    for (int i = 0; i < 3; ++i) sample.torque_command_Nm[i] = exchanged.actuation.torque_command_Nm[i];
  }
  for (Eigen::Index i = 0; i < 3; ++i) {
    const double thetad = x_plant[kThetad + i];
    const double pwm = firmware_ ? static_cast<double>(exchanged.actuation.pwm[i])
                                 : fw::pwmFromTorque(controller_driver_, sample.torque_command_Nm[i],
                                                     x_ctrl[robot::RigidModel::kThetad + i]);
    sample.pwm_command[i] = pwm;
    sample.pwm_applied[i] = fw::limitPwm(plant_driver_, pwm, thetad);
    sample.current_A[i] = fw::motorCurrent_A(plant_driver_, sample.pwm_applied[i], thetad);
    sample.motor_torque_Nm[i] = fw::torqueFromPwm_Nm(plant_driver_, sample.pwm_applied[i], thetad);
  }
  head_.evaluate(x_plant, sample.head_position_m, sample.head_velocity_mps);
  return sample;
}

void ClosedLoopRun::recordLimits(const ClosedLoopSample& sample) {
  const double over_Nm = sample.torque_command_Nm.cwiseAbs().maxCoeff() - result_.torque_limit_Nm;
  if (std::isfinite(over_Nm)) {
    result_.max_torque_over_limit_Nm = std::max(result_.max_torque_over_limit_Nm, over_Nm);
  } else {
    result_.max_torque_over_limit_Nm = std::numeric_limits<double>::infinity();
  }
  for (Eigen::Index i = 0; i < 3; ++i) {
    const double q = sample.state[kLinkQ + i];
    const double margin =
        std::min(q - plant_parameters_.joints.lower_limit_rad[i], plant_parameters_.joints.upper_limit_rad[i] - q);
    result_.min_joint_limit_margin_rad = std::min(result_.min_joint_limit_margin_rad, margin);
  }
}

void ClosedLoopRun::finish() {
  if (firmware_) {
    const auto count = static_cast<double>(std::max<std::size_t>(result_.samples.size(), 1));
    firmware_report_.rms_error = (squared_error_sum_ / count).cwiseSqrt();
    firmware_report_.bytes_to_firmware = session_->bytesSent();
    firmware_report_.bytes_from_firmware = session_->bytesReceived();
    if (!step_instructions_.empty()) {
      firmware_report_.max_instructions_per_step =
          *std::max_element(step_instructions_.begin(), step_instructions_.end());
      std::vector<double> as_double(step_instructions_.begin(), step_instructions_.end());
      firmware_report_.median_instructions_per_step = median(as_double);
    }
    result_.firmware = firmware_report_;
  }
  result_.solve_time_median_s = median(solve_times_s_);
  result_.solve_time_max_s =
      solve_times_s_.empty() ? 0.0 : *std::max_element(solve_times_s_.begin(), solve_times_s_.end());
  result_.solve_time_total_s = 0.0;
  for (const double t : solve_times_s_) result_.solve_time_total_s += t;
  if (!solve_times_s_.empty()) {
    result_.solve_time_p50_s = percentile(solve_times_s_, 0.5);
    result_.solve_time_p99_s = percentile(solve_times_s_, 0.99);
  }
}

}  // namespace

ClosedLoopResult runClosedLoop(const robot::RobotParameters& plant_parameters,
                               const problems::BattingConfig& config, const problems::Task& task,
                               const ClosedLoopSettings& settings) {
  validateClosedLoop(plant_parameters, config, task, settings);

  const double sample_time_s = plant_parameters.sample_time_s;
  const int samples = samplesFor(closedLoopDuration_s(task, config, settings), sample_time_s);
  const int hit_sample = task ? problems::hitStep(*task, sample_time_s) : -1;
  std::optional<ClosedLoopSample> at_hit;
  ClosedLoopResult result = ClosedLoopRun(plant_parameters, config, settings, samples).run(
      [&](int, const robot::PlantSample&) { return ActiveTask{task, hit_sample}; },
      [&](int k, const ClosedLoopSample& sample) {
        if (k == hit_sample && task) at_hit = sample;
      });
  result.hit_sample = hit_sample;
  if (at_hit) {
    result.achieved_position_m = at_hit->head_position_m;
    result.achieved_velocity_mps = at_hit->head_velocity_mps;
    result.position_error_m = Eigen::Vector3d(at_hit->head_position_m - task->position_m);
    result.velocity_error_mps = Eigen::Vector3d(at_hit->head_velocity_mps - task->velocity_mps);
  }
  return result;
}

GoalSequenceResult runGoalSequence(const robot::RobotParameters& plant_parameters,
                                   const problems::BattingConfig& config, const GoalSource& next_goal,
                                   const GoalSequenceSettings& settings) {
  ClosedLoopSettings loop = settings.loop;
  if (!loop.duration_s) throw std::invalid_argument("runGoalSequence: the duration must be given");
  if (loop.mode != ClosedLoopMode::kMpc) throw std::invalid_argument("runGoalSequence: only in mpc mode");
  validateClosedLoop(plant_parameters, config, std::nullopt, loop);
  const double sample_time_s = plant_parameters.sample_time_s;
  const int samples = samplesFor(*loop.duration_s, sample_time_s);
  const int max_wait_samples = samplesFor(settings.max_wait_after_hit_s, sample_time_s);

  GoalSequenceResult sequence;
  // The goal being pursued (index into sequence.goals), or −1 while waiting for the next one.
  int active = -1;
  int last_hit_sample = -1;
  bool exhausted = false;
  const auto returned = [&settings](const PlantState& x) {
    return x.segment<3>(kLinkQ).cwiseAbs().maxCoeff() < settings.return_position_rad &&
           x.segment<3>(BearingModel::kQd + BearingModel::kBearingDof).cwiseAbs().maxCoeff() <
               settings.return_velocity_rad_per_s;
  };
  const auto task_at = [&](int k, const robot::PlantSample& now) -> ActiveTask {
    if (active >= 0 && k > sequence.goals[static_cast<std::size_t>(active)].hit_sample) active = -1;
    const bool camera_sample = k % loop.update_period_samples == 0;
    if (active < 0 && !exhausted && camera_sample && k < samples &&
        (last_hit_sample < 0 || returned(now.state) || k - last_hit_sample >= max_wait_samples)) {
      const problems::HitTask goal = next_goal();
      problems::validateTask(goal, plant_parameters.geometry, config.horizon_s, sample_time_s,
                             config.task_tolerances);
      const int hit_sample = k + problems::hitStep(goal, sample_time_s);
      if (hit_sample > samples) {
        exhausted = true;  // its hit would fall after the end of the run
      } else {
        GoalOutcome outcome;
        outcome.task = goal;
        outcome.issue_sample = k;
        outcome.issue_time_s = now.time_s;
        outcome.hit_sample = hit_sample;
        outcome.hit_time_s = static_cast<double>(hit_sample) * sample_time_s;
        sequence.goals.push_back(outcome);
        active = static_cast<int>(sequence.goals.size()) - 1;
        last_hit_sample = hit_sample;
      }
    }
    if (active < 0) return ActiveTask{};
    // remainingTask shifts t_d to the hit sample counted from the start of the run.
    const GoalOutcome& goal = sequence.goals[static_cast<std::size_t>(active)];
    return ActiveTask{goal.task, goal.hit_sample};
  };
  const auto observe = [&](int k, const ClosedLoopSample& sample) {
    if (active < 0) return;
    GoalOutcome& goal = sequence.goals[static_cast<std::size_t>(active)];
    if (k != goal.hit_sample) return;
    goal.reached = true;
    goal.achieved_position_m = sample.head_position_m;
    goal.achieved_velocity_mps = sample.head_velocity_mps;
    goal.position_error_m = sample.head_position_m - goal.task.position_m;
    goal.velocity_error_mps = sample.head_velocity_mps - goal.task.velocity_mps;
  };
  sequence.run = ClosedLoopRun(plant_parameters, config, loop, samples).run(task_at, observe);
  return sequence;
}

ClosedLoopResult runClosedLoopWithTasks(const robot::RobotParameters& plant_parameters,
                                        const problems::BattingConfig& config, const ClosedLoopSettings& settings,
                                        const TaskAtSample& task_at, const SampleObserver& observe) {
  if (!settings.duration_s) throw std::invalid_argument("runClosedLoopWithTasks: the duration must be given");
  if (settings.mode != ClosedLoopMode::kMpc) throw std::invalid_argument("runClosedLoopWithTasks: only in mpc mode");
  validateClosedLoop(plant_parameters, config, std::nullopt, settings);
  const double sample_time_s = plant_parameters.sample_time_s;
  const int samples = samplesFor(*settings.duration_s, sample_time_s);
  const int horizon_steps = horizonStepsOf(controllerParameters(plant_parameters, settings.model), config);
  const auto checked_task_at = [&](int k, const robot::PlantSample& now) {
    SampleTask next = task_at(k, now);
    // A hit in the past or beyond the horizon cannot be a problem: wait instead.
    if (!next.task || next.hit_sample <= k || next.hit_sample - k >= horizon_steps) return SampleTask{};
    next.task->hit_time_s = static_cast<double>(next.hit_sample) * sample_time_s;
    return next;
  };
  return ClosedLoopRun(plant_parameters, config, settings, samples).run(checked_task_at, observe);
}

}  // namespace doggy::experiments
