#include "closed_loop.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <memory>
#include <stdexcept>
#include <utility>

#include <fmt/format.h>

#include "doggy/fw/motor_driver.hpp"
#include "doggy/robot/dynamics.hpp"
#include "doggy/robot/kinematics.hpp"
#include "doggy/solvers/solver.hpp"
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
  int solve = -1;  // index of the solve that produced it, −1 for the zero policy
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

std::string ClosedLoopResult::status() const {
  if (plantFailed()) return "plant failure";
  if (failed_solves > 0) return "solver failure";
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
  if (policyMismatch()) {
    if (!text.empty()) text += "; ";
    text += fmt::format("the firmware's compiled-in policy differs from this run's by up to {:.3g} N m (> {} N m): "
                        "build the image from 'doggy export --format header' with the same task, solver, "
                        "parameters and config",
                        firmware->max_policy_mismatch_Nm, kCompiledInPolicyTolerance_Nm);
  }
  return text;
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
struct ActiveTask {
  problems::Task task;
  int hit_sample = -1;
};

/// Pseudo Code 1/2 over `samples` sample periods from settings.initial_state (default rest at
/// the zero pose): `task_at(k, now)`
/// names the task at every sample k (before the solve of k), `observe(k, sample)` sees every
/// recorded sample. Fills everything of the result but the hit fields.
template <typename TaskAt, typename Observe>
ClosedLoopResult runSamples(const robot::RobotParameters& plant_parameters, const problems::BattingConfig& config,
                            const ClosedLoopSettings& settings, int samples, TaskAt&& task_at, Observe&& observe) {
  const double sample_time_s = plant_parameters.sample_time_s;
  const bool mpc = settings.mode == ClosedLoopMode::kMpc;
  const int update_period = settings.update_period_samples;
  const int delay = mpc ? settings.computation_delay_samples : 0;

  const robot::RobotParameters model_parameters = controllerParameters(plant_parameters, settings.model);
  const fw::MotorDriverConstants<double> controller_driver = model_parameters.driver();
  const fw::MotorDriverConstants<double> plant_driver = plant_parameters.driver();
  const HeadKinematics head(plant_parameters, settings.plant.bearing);
  const std::unique_ptr<solvers::Solver> solver = solvers::makeSolver(settings.solver, settings.solver_overrides);

  ClosedLoopResult result;
  result.sample_time_s = sample_time_s;
  result.torque_limit_Nm = plant_parameters.torqueLimit_Nm();
  result.samples.reserve(static_cast<std::size_t>(samples) + 1);
  result.min_joint_limit_margin_rad = std::numeric_limits<double>::infinity();

  robot::Plant plant(plant_parameters, settings.plant);
  const PlantState initial =
      settings.initial_state ? robot::fromRigidState(*settings.initial_state) : PlantState::Zero();
  result.plant_status = plant.reset(initial, 0.0);
  if (result.plantFailed()) {
    result.plant_message = plant.message();
    result.min_joint_limit_margin_rad = 0.0;
    return result;
  }

  // The horizon length of every problem (the same N for every solve, a receding horizon).
  int horizon_steps = 0;
  {
    const problems::BattingProblem probe(model_parameters, config, std::nullopt);
    horizon_steps = probe.horizonSteps();
  }
  ScheduledPolicy running{zeroPolicy(horizon_steps, sample_time_s), 0, -1};  // PC1 line 3
  ScheduledPolicy latest = running;  // the PC's newest policy, shifted into every warm start
  std::deque<PendingPolicy> pending;
  std::vector<double> solve_times_s;

  // The firmware in the loop: configured with the controller's model, started on the zero
  // policy (PC1 line 3) for its first frame, then asked to play the schedule.
  const bool firmware = settings.firmware != FirmwareLoop::kIdeal;
  std::unique_ptr<FirmwareTransport> transport;
  InProcessFirmware* in_process = nullptr;  // kSil: the transport, for compileIn
  std::unique_ptr<FirmwareSession> session;
  std::vector<std::uint32_t> step_instructions;
  FirmwareRunReport firmware_report;
  Eigen::Vector4d squared_error_sum = Eigen::Vector4d::Zero();
  if (firmware) {
    constexpr std::uint32_t kFirmwareBootId = 0x5110B007U;
    if (settings.firmware == FirmwareLoop::kPil) {
      if (!settings.firmware_transport) throw std::invalid_argument("processor in the loop needs a transport to the board");
      transport = settings.firmware_transport();
    } else {
      auto core = std::make_unique<InProcessFirmware>(kFirmwareBootId);
      in_process = core.get();
      transport = std::move(core);
    }
    session = std::make_unique<FirmwareSession>(*transport, static_cast<std::uint32_t>(settings.plant.seed) ^ 0x9C0FFEEU);
    if (!settings.compiled_in_policy) {
      // The configuration and the first frame go out at once: they precede sample 0.
      session->configure(solvers::firmwareConfig(model_parameters, settings.firmware_tuning));
      session->sendGains(solvers::gainsMessage(running.policy, 0, fw::kMaxGainStepsPerFrame, 0));
    } else if (settings.firmware == FirmwareLoop::kSil) {
      // Compiled in: the model as doggy export writes doggy_config.h (in-process: in a CONFIG).
      session->configure(solvers::firmwareConfig(model_parameters, settings.firmware_tuning));
    }
    session->setMode(fw::Mode::kSchedule);
    if (settings.link_baud > 0) {
      session->setBytesPerSample(static_cast<std::size_t>(
          std::floor(static_cast<double>(settings.link_baud) / 10.0 * plant_parameters.sample_time_s)));
    }
  }
  // The policy the PC plans to run at sample s: the newest one activated by then.
  const auto policy_at = [&](int s) -> const ScheduledPolicy& {
    const ScheduledPolicy* chosen = &running;
    for (const PendingPolicy& p : pending) {
      if (p.activation_sample <= s) chosen = &p.scheduled;
    }
    return *chosen;
  };

  // One solve at sample k from state x_from (the controller's view; PC1 lines 7-13).
  const auto solve = [&](int k, double time_s, const robot::RigidModel::State& x_from, const ActiveTask& active) {
    // PC1 line 7: the previous gains shifted by the samples run since they were computed.
    const AffinePolicy warm = shiftPolicy(latest.policy, k - latest.origin_sample);
    const problems::Task task_now = remainingTask(active.task, active.hit_sample, k, sample_time_s);
    problems::BattingProblem problem(model_parameters, config, task_now);
    solver->setup(problem);
    const solvers::WarmStart warm_start{latest.solve >= 0 ? &warm : nullptr};
    const solvers::SolveResult& solved = solver->solve(x_from, warm_start);

    ClosedLoopSolve record;
    record.time_s = time_s;
    record.sample = k;
    record.status = solvers::toString(solved.status);
    record.message = solved.message;
    record.applied = solvers::hasPolicy(solved.status);
    record.hit_task = task_now.has_value();
    record.hit_time_s = task_now ? task_now->hit_time_s : 0.0;
    record.iterations = solved.iterations;
    record.solve_time_s = solved.solve_time_s;
    record.cost = solved.cost;
    record.predicted_max_torque_violation_Nm = solved.max_torque_violation_Nm;
    record.predicted_max_joint_limit_violation_rad = solved.max_joint_limit_violation_rad;
    const int solve_index = static_cast<int>(result.solves.size());
    result.solves.push_back(record);
    solve_times_s.push_back(solved.solve_time_s);

    if (record.applied) {
      latest = ScheduledPolicy{solved.policy, k, solve_index};
      pending.push_back(PendingPolicy{latest, k + delay});
    } else {
      // The running policy goes on (its index keeps advancing: the shifted previous policy).
      ++result.failed_solves;
      if (result.first_solver_failure.empty()) {
        result.first_solver_failure = fmt::format("t = {} s: {}{}{}", time_s, record.status,
                                                  record.message.empty() ? "" : ": ", record.message);
      }
    }
  };

  for (int k = 0; k <= samples; ++k) {
    const robot::PlantSample& now = plant.last();
    const PlantState& x_plant = now.state;
    const robot::RigidModel::State x_true = robot::toRigidState(x_plant);
    robot::RigidModel::State x_ctrl = x_true;
    const ActiveTask active = task_at(k, now);
    // A compiled-in policy is solved before sample 0 from the initial state (doggy export's
    // solve), since the firmware plays its first step at sample 0.
    const bool solve_before_firmware = settings.compiled_in_policy && k == 0;
    if (solve_before_firmware) solve(k, now.time_s, x_true, active);
    if (solve_before_firmware && in_process != nullptr && latest.solve >= 0) {
      std::vector<fw::GainStep> steps;
      steps.reserve(static_cast<std::size_t>(latest.policy.steps()));
      for (int n = 0; n < latest.policy.steps(); ++n) steps.push_back(solvers::gainStep(latest.policy, n));
      if (!in_process->compileIn(std::move(steps))) {
        throw std::runtime_error("the compiled-in policy has a non-finite number");  // a solver bug: hasPolicy checked it
      }
    }
    FirmwareExchange exchanged;
    if (firmware) {
      exchanged = session->exchange(static_cast<std::uint32_t>(k), now.sensors);
      for (int i = 0; i < 3; ++i) {  // the rigid view of the 16-state estimate (bearing dropped)
        x_ctrl(robot::RigidModel::kQ + i) = exchanged.state.x_estimate[2 + i];
        x_ctrl(robot::RigidModel::kQd + i) = exchanged.state.x_estimate[7 + i];
        x_ctrl(robot::RigidModel::kTheta + i) = exchanged.state.x_estimate[10 + i];
        x_ctrl(robot::RigidModel::kThetad + i) = exchanged.state.x_estimate[13 + i];
      }
      const robot::RigidModel::State error = x_ctrl - x_true;
      for (int b = 0; b < 4; ++b) {
        const double block = error.segment<3>(3 * b).cwiseAbs().maxCoeff();
        squared_error_sum(b) += error.segment<3>(3 * b).squaredNorm() / 3.0;
        firmware_report.max_error(b) = std::max(firmware_report.max_error(b), block);
      }
      firmware_report.counters = exchanged.state.counters;
      if (exchanged.state.mode == fw::Mode::kFallback) ++firmware_report.samples_in_fallback;
      if (exchanged.state.mode == fw::Mode::kIdle) ++firmware_report.samples_idle;
      if (exchanged.actuation.step_instructions > 0 && k > 0) step_instructions.push_back(exchanged.actuation.step_instructions);
    }
    const bool solve_now =
        !settings.compiled_in_policy && k < samples && (mpc ? k % update_period == 0 : k == 0);
    if (solve_now) solve(k, now.time_s, x_ctrl, active);
    while (!pending.empty() && pending.front().activation_sample <= k) {
      running = std::move(pending.front().scheduled);
      pending.pop_front();
    }
    if (firmware && !settings.compiled_in_policy && k < samples && k % update_period == 0) {
      // PC1 line 14: the steps for the next 2·N_up samples, from the one after the sample read —
      // every camera period, open loop too: the firmware's schedule holds 32 samples, not a
      // whole policy, so the PC streams even a policy it computed once.
      fw::GainsMessage gains;
      gains.first_sample = static_cast<std::uint32_t>(k + 1);
      gains.count = static_cast<std::uint8_t>(fw::kMaxGainStepsPerFrame);
      for (int i = 0; i < fw::kMaxGainStepsPerFrame; ++i) {
        const int s = k + 1 + i;
        const ScheduledPolicy& p = policy_at(s);
        gains.steps[i] = solvers::gainStep(p.policy, std::min(s - p.origin_sample, p.policy.steps() - 1));
      }
      session->sendGains(gains);
    }

    // The 250 Hz controller: u_k = u_ff[j] + K[j] (x − x_ref[j]); past the end, the last law.
    ClosedLoopSample sample;
    sample.time_s = now.time_s;
    sample.state = x_plant;
    sample.controller_state = x_ctrl;
    sample.policy_solve = running.solve;
    if (running.policy.steps() > 0) {
      const int j = std::min(k - running.origin_sample, running.policy.steps() - 1);
      sample.policy_index = j;
      if (!firmware) sample.torque_command_Nm = running.policy.evaluate(j, x_ctrl);
    }
    if (firmware) {
      sample.firmware_mode = exchanged.actuation.mode;
      if (settings.compiled_in_policy && exchanged.actuation.mode == fw::Mode::kSchedule && running.solve >= 0) {
        // Is the image's policy this run's? The PC's law at the firmware's own estimate.
        const Eigen::Vector3d expected = running.policy.evaluate(sample.policy_index, x_ctrl);
        for (int i = 0; i < 3; ++i) {
          const double difference =
              std::abs(static_cast<double>(exchanged.actuation.torque_command_Nm[i]) - expected[i]);
          firmware_report.max_policy_mismatch_Nm =
              std::isfinite(difference) ? std::max(firmware_report.max_policy_mismatch_Nm, difference)
                                        : std::numeric_limits<double>::infinity();
        }
      }
      sample.step_instructions = exchanged.actuation.step_instructions;
      for (int i = 0; i < 3; ++i) sample.torque_command_Nm[i] = exchanged.actuation.torque_command_Nm[i];
    }
    for (Eigen::Index i = 0; i < 3; ++i) {
      const double thetad = x_plant[kThetad + i];
      const double pwm = firmware ? static_cast<double>(exchanged.actuation.pwm[i])
                                  : fw::pwmFromTorque(controller_driver, sample.torque_command_Nm[i],
                                                      x_ctrl[robot::RigidModel::kThetad + i]);
      sample.pwm_command[i] = pwm;
      sample.pwm_applied[i] = fw::limitPwm(plant_driver, pwm, thetad);
      sample.current_A[i] = fw::motorCurrent_A(plant_driver, sample.pwm_applied[i], thetad);
      sample.motor_torque_Nm[i] = fw::torqueFromPwm_Nm(plant_driver, sample.pwm_applied[i], thetad);
    }
    head.evaluate(x_plant, sample.head_position_m, sample.head_velocity_mps);

    const double over_Nm = sample.torque_command_Nm.cwiseAbs().maxCoeff() - result.torque_limit_Nm;
    if (std::isfinite(over_Nm)) {
      result.max_torque_over_limit_Nm = std::max(result.max_torque_over_limit_Nm, over_Nm);
    } else {
      result.max_torque_over_limit_Nm = std::numeric_limits<double>::infinity();
    }
    for (Eigen::Index i = 0; i < 3; ++i) {
      const double q = x_plant[kLinkQ + i];
      const double margin = std::min(q - plant_parameters.joints.lower_limit_rad[i],
                                     plant_parameters.joints.upper_limit_rad[i] - q);
      result.min_joint_limit_margin_rad = std::min(result.min_joint_limit_margin_rad, margin);
    }
    observe(k, sample);
    const Eigen::Vector3d pwm_command = sample.pwm_command;
    result.samples.push_back(std::move(sample));

    if (k == samples) break;
    result.plant_status = plant.step(pwm_command);
    if (result.plantFailed()) {
      result.plant_message = plant.message();
      break;
    }
  }

  if (firmware) {
    const auto count = static_cast<double>(std::max<std::size_t>(result.samples.size(), 1));
    firmware_report.rms_error = (squared_error_sum / count).cwiseSqrt();
    firmware_report.bytes_to_firmware = session->bytesSent();
    firmware_report.bytes_from_firmware = session->bytesReceived();
    if (!step_instructions.empty()) {
      firmware_report.max_instructions_per_step = *std::max_element(step_instructions.begin(), step_instructions.end());
      std::vector<double> as_double(step_instructions.begin(), step_instructions.end());
      firmware_report.median_instructions_per_step = median(as_double);
    }
    result.firmware = firmware_report;
  }
  result.solve_time_median_s = median(solve_times_s);
  result.solve_time_max_s =
      solve_times_s.empty() ? 0.0 : *std::max_element(solve_times_s.begin(), solve_times_s.end());
  result.solve_time_total_s = 0.0;
  for (const double t : solve_times_s) result.solve_time_total_s += t;
  return result;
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
  ClosedLoopResult result = runSamples(
      plant_parameters, config, settings, samples,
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
  sequence.run = runSamples(plant_parameters, config, loop, samples, task_at, observe);
  return sequence;
}

}  // namespace doggy::experiments
