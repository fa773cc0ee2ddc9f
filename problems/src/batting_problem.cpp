// The batting problem of thesis §5.4 (Fig. 5.2) and its config file, problems/batting.yaml.
//
// The schedule of the stage costs, per step n = 0..N−1 (N = T / T_s):
//   - hit position and hit velocity at the hit step n_d only (§5.4.1 "Wait and Hit");
//   - return to the initial position at every step when waiting, and from n_d + t_m / T_s on when
//     hitting, so the hit and the return never pull against each other (§5.4.1);
//   - torque, vibration, joint barrier and torque barrier at every step (§5.4.1, §5.4.2);
//   - command damping at every step when δ > 0 (§5.4.2 "Damping").
// The terminal cost at n = N is the return cost, scaled (§5.4.3).
//
// Reading the config: every value goes through a `Field` that knows its file and key path, and
// maps are read through `Keys`, which rejects keys nobody asked for (a misspelt key must fail
// loudly rather than leave its weight at zero). The reader is shared with robot/doggy.yaml, in
// doggy/robot/yaml_schema.hpp.

#include "doggy/problems/batting_problem.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <iterator>
#include <limits>
#include <string_view>
#include <utility>

#include <fmt/format.h>

#include "doggy/robot/yaml_schema.hpp"

#ifndef DOGGY_DEFAULT_BATTING_CONFIG_FILE
#error "DOGGY_DEFAULT_BATTING_CONFIG_FILE must name problems/batting.yaml (problems/CMakeLists.txt sets it)"
#endif

namespace doggy::problems {

// =================================================================================================
// The config file
// =================================================================================================
namespace {

using robot::yaml::Field;
using robot::yaml::formatNumber;
using robot::yaml::Keys;
using robot::yaml::nameOf;

constexpr robot::yaml::FileKind kFileKind{"batting config file", "YAML document"};

// Sanity bounds that catch unit mistakes (ms for s) and values no barrier can use, not physics.
constexpr double kMaxHorizon_s = 10.0;
// A horizon must hold a hit and the return after it: the thesis' t_d are 0.3–0.8 s of a 1 s
// horizon; below 0.1 s (25 samples) no batting task fits.
constexpr double kMinHorizon_s = 0.1;
// RK4 substeps of a 4 ms sample: 1 is the cheapest that stays stable (docs/model.md), 16 (0.25 ms)
// is past where F stops changing; more only costs time (a solve scales with it).
constexpr int kMaxSubsteps = 16;
constexpr double kMinSteepness = 1.0;    // below 1 the barrier is not C² at z = 0 (power shape)
constexpr double kMaxSteepness = 100.0;  // cosh(γ) overflows past about 710; 100 is already a wall

constexpr robot::yaml::NameTable<robot::InputHold, 2> kInputHoldNames{{
    {robot::InputHold::kTorque, "torque"},
    {robot::InputHold::kPwm, "pwm"},
}};
constexpr robot::yaml::NameTable<BarrierShape, 2> kShapeNames{{
    {BarrierShape::kPower, "power"},
    {BarrierShape::kCosh, "cosh"},
}};

// --- the sections of batting.yaml, in file order -------------------------------------------------

constexpr double kInfinity = std::numeric_limits<double>::infinity();

Barrier readBarrier(Keys& keys) {
  Barrier barrier;
  barrier.shape = keys["shape"].choice(kShapeNames);
  barrier.steepness = keys["steepness"].number(kMinSteepness, kMaxSteepness);
  return barrier;
}

BattingWeights readWeights(const Field& field) {
  return field.mapping([](Keys& keys) {
    BattingWeights w;
    w.hit_position_per_m2 = keys["hit_position_per_m2"].number(0.0);
    w.hit_velocity_s2_per_m2 = keys["hit_velocity_s2_per_m2"].number(0.0);
    w.return_position_per_rad2 = keys["return_position_per_rad2"].number(0.0);
    w.return_velocity_s2_per_rad2 = keys["return_velocity_s2_per_rad2"].number(0.0);
    w.return_margin_s = keys["return_margin_s"].number(0.0, kMaxHorizon_s);
    w.terminal_scale = keys["terminal_scale"].number(0.0);
    w.torque_per_Nm2 = keys["torque_per_Nm2"].number(0.0);
    w.vibration_s2_per_rad2 = keys["vibration_s2_per_rad2"].number(0.0);
    keys["joint_barrier"].mapping([&w](Keys& barrier_keys) {
      w.joint_barrier_weight = barrier_keys["weight"].number(0.0);
      w.joint_barrier = readBarrier(barrier_keys);
      return 0;
    });
    keys["torque_barrier"].mapping([&w](Keys& barrier_keys) {
      w.torque_barrier_weight = barrier_keys["weight"].number(0.0);
      w.torque_barrier = readBarrier(barrier_keys);
      return 0;
    });
    w.command_damping_per_Nm2 = keys["command_damping_per_Nm2"].number(0.0);
    return w;
  });
}

BattingConfig readBattingConfig(const Field& root) {
  return root.mapping([](Keys& keys) {
    BattingConfig config;
    config.horizon_s = keys["horizon_s"].number(kMinHorizon_s, kMaxHorizon_s);
    keys["model"].mapping([&config](Keys& model) {
      config.model_substeps = model["substeps"].integer(1, kMaxSubsteps);
      config.input_hold = model["input_hold"].choice(kInputHoldNames);
      return 0;
    });
    config.task_tolerances = keys["task_tolerances"].mapping([](Keys& tolerances) {
      TaskTolerances t;
      t.sphere_distance_m = tolerances["sphere_distance_m"].number(0.0, kInfinity, /*lower_open=*/true);
      t.radial_velocity_mps = tolerances["radial_velocity_mps"].number(0.0, kInfinity, /*lower_open=*/true);
      return t;
    });
    config.weights = readWeights(keys["weights"]);
    return config;
  });
}

// --- writing -------------------------------------------------------------------------------------

void appendBarrier(std::string& out, std::string_view key, double weight, const Barrier& barrier) {
  fmt::format_to(std::back_inserter(out),
                 "  {}:\n"
                 "    weight: {}\n"
                 "    shape: {}\n"
                 "    steepness: {}\n",
                 key, formatNumber(weight), nameOf(barrier.shape, kShapeNames), formatNumber(barrier.steepness));
}

}  // namespace

std::filesystem::path defaultBattingConfigFile() { return DOGGY_DEFAULT_BATTING_CONFIG_FILE; }

BattingConfig loadBattingConfig(const std::filesystem::path& file) {
  const std::string text =
      robot::yaml::rethrowAs<ConfigError>([&file] { return robot::yaml::readFile(file, kFileKind); });
  return parseBattingConfig(text, file.string());
}

BattingConfig parseBattingConfig(const std::string& yaml_text, const std::string& source_name) {
  return robot::yaml::rethrowAs<ConfigError>(
      [&] { return robot::yaml::readDocument(yaml_text, source_name, kFileKind, readBattingConfig); });
}

std::string formatBattingConfig(const BattingConfig& config) {
  const BattingWeights& w = config.weights;
  std::string out;
  auto to = std::back_inserter(out);
  fmt::format_to(to,
                 "# Batting problem (thesis §5.4) in the layout of problems/batting.yaml.\n"
                 "# Numbers are the shortest text that reads back exactly.\n"
                 "horizon_s: {}\n"
                 "model:\n"
                 "  substeps: {}\n"
                 "  input_hold: {}\n"
                 "task_tolerances:\n"
                 "  sphere_distance_m: {}\n"
                 "  radial_velocity_mps: {}\n",
                 formatNumber(config.horizon_s), config.model_substeps,
                 nameOf(config.input_hold, kInputHoldNames), formatNumber(config.task_tolerances.sphere_distance_m),
                 formatNumber(config.task_tolerances.radial_velocity_mps));
  fmt::format_to(to,
                 "weights:\n"
                 "  hit_position_per_m2: {}\n"
                 "  hit_velocity_s2_per_m2: {}\n"
                 "  return_position_per_rad2: {}\n"
                 "  return_velocity_s2_per_rad2: {}\n"
                 "  return_margin_s: {}\n"
                 "  terminal_scale: {}\n"
                 "  torque_per_Nm2: {}\n"
                 "  vibration_s2_per_rad2: {}\n",
                 formatNumber(w.hit_position_per_m2), formatNumber(w.hit_velocity_s2_per_m2),
                 formatNumber(w.return_position_per_rad2), formatNumber(w.return_velocity_s2_per_rad2),
                 formatNumber(w.return_margin_s), formatNumber(w.terminal_scale), formatNumber(w.torque_per_Nm2),
                 formatNumber(w.vibration_s2_per_rad2));
  appendBarrier(out, "joint_barrier", w.joint_barrier_weight, w.joint_barrier);
  appendBarrier(out, "torque_barrier", w.torque_barrier_weight, w.torque_barrier);
  fmt::format_to(to, "  command_damping_per_Nm2: {}\n", formatNumber(w.command_damping_per_Nm2));
  return out;
}

// =================================================================================================
// The problem
// =================================================================================================
namespace {

/// Checks the values no cost-term constructor sees (a config built in code skips the loader).
void checkConfig(const BattingConfig& config) {
  const auto require = [](bool ok, const char* what) {
    if (!ok) throw std::invalid_argument(std::string("BattingProblem: ") + what);
  };
  require(std::isfinite(config.horizon_s) && config.horizon_s > 0.0, "horizon_s must be positive and finite");
  require(std::isfinite(config.weights.return_margin_s) && config.weights.return_margin_s >= 0.0,
          "return_margin_s must be non-negative and finite");
  require(std::isfinite(config.weights.terminal_scale) && config.weights.terminal_scale >= 0.0,
          "terminal_scale must be non-negative and finite");
  require(config.task_tolerances.sphere_distance_m >= 0.0 && config.task_tolerances.radial_velocity_mps >= 0.0,
          "task tolerances must be non-negative");
  // Every cost term is then non-negative, which TLOC's line search relies on (a rollout whose
  // partial cost already exceeds the bound is rejected without finishing it).
  const BattingWeights& w = config.weights;
  for (const double weight : {w.hit_position_per_m2, w.hit_velocity_s2_per_m2, w.return_position_per_rad2,
                              w.return_velocity_s2_per_rad2, w.torque_per_Nm2, w.vibration_s2_per_rad2,
                              w.joint_barrier_weight, w.torque_barrier_weight, w.command_damping_per_Nm2}) {
    require(std::isfinite(weight) && weight >= 0.0, "the cost weights must be non-negative and finite");
  }
}

int stepsOf(double duration_s, double sample_time_s) {
  return static_cast<int>(std::lround(duration_s / sample_time_s));
}

}  // namespace

BattingProblem::BattingProblem(const robot::RobotParameters& model_parameters, const BattingConfig& config,
                               Task task)
    : config_(config),
      task_(std::move(task)),
      dynamics_(robot::RigidModel(model_parameters), model_parameters.sample_time_s, config.model_substeps,
                config.input_hold) {
  checkConfig(config_);
  const double sample_time_s = dynamics_.sampleTime_s();
  horizon_steps_ = stepsOf(config_.horizon_s, sample_time_s);
  if (horizon_steps_ < 1) throw std::invalid_argument("BattingProblem: the horizon is shorter than one sample");

  const BattingWeights& w = config_.weights;
  const robot::RobotParameters& parameters = dynamics_.model().parameters();
  const robot::RigidChain& chain = dynamics_.model().chain();  // owned by dynamics_: terms point into it
  if (!config_.rest_pose_rad.allFinite() ||
      (config_.rest_pose_rad.array() <= parameters.joints.lower_limit_rad.array()).any() ||
      (config_.rest_pose_rad.array() >= parameters.joints.upper_limit_rad.array()).any()) {
    throw std::invalid_argument("BattingProblem: the rest pose must lie inside the joint range");
  }

  if (task_) {
    validateTask(*task_, parameters.geometry, config_.horizon_s, sample_time_s, config_.task_tolerances);
    hit_step_ = problems::hitStep(*task_, sample_time_s);
    // validateTask bounds t_d; this guards the step itself against a horizon that is not a
    // whole number of samples.
    if (hit_step_ < 1 || hit_step_ > horizon_steps_ - 1) {
      throw TaskError(fmt::format("task: t_d = {} s falls on step {}, outside the stages 1..{} of the horizon",
                                  task_->hit_time_s, hit_step_, horizon_steps_ - 1));
    }
    return_start_step_ = hit_step_ + stepsOf(w.return_margin_s, sample_time_s);
    if (w.hit_position_per_m2 != 0.0) {
      hit_position_ = std::make_unique<HitPositionCost>(chain, task_->position_m, w.hit_position_per_m2);
    }
    if (w.hit_velocity_s2_per_m2 != 0.0) {
      hit_velocity_ = std::make_unique<HitVelocityCost>(chain, task_->velocity_mps, w.hit_velocity_s2_per_m2);
    }
  } else {
    hit_step_ = -1;
    return_start_step_ = 0;
  }

  // Zero weights leave a term out (nullptr); a negative or non-finite weight reaches the term's
  // constructor, which rejects it.
  if (w.return_position_per_rad2 != 0.0 || w.return_velocity_s2_per_rad2 != 0.0) {
    return_ = std::make_unique<ReturnCost>(w.return_position_per_rad2, w.return_velocity_s2_per_rad2,
                                           config.rest_pose_rad);
    const double s = w.terminal_scale;
    if (s != 0.0) {
      terminal_ = std::make_unique<ReturnCost>(s * w.return_position_per_rad2, s * w.return_velocity_s2_per_rad2,
                                               config.rest_pose_rad);
    }
  }
  if (w.torque_per_Nm2 != 0.0) torque_ = std::make_unique<TorqueCost>(w.torque_per_Nm2);
  if (w.vibration_s2_per_rad2 != 0.0) vibration_ = std::make_unique<VibrationCost>(w.vibration_s2_per_rad2);
  if (w.joint_barrier_weight != 0.0) {
    joint_barrier_ = std::make_unique<JointLimitBarrier>(parameters.joints.lower_limit_rad,
                                                         parameters.joints.upper_limit_rad,
                                                         w.joint_barrier_weight, w.joint_barrier);
  }
  if (w.torque_barrier_weight != 0.0) {
    torque_barrier_ =
        std::make_unique<TorqueBarrier>(parameters.torqueLimit_Nm(), w.torque_barrier_weight, w.torque_barrier);
  }
  if (w.command_damping_per_Nm2 != 0.0) {
    damping_ = std::make_unique<CommandDamping>(w.command_damping_per_Nm2);
  }
}

BattingProblem::StageTerms BattingProblem::stageTerms(int n, CostSelection selection) const {
  if (n < 0 || n >= horizon_steps_) {
    throw std::out_of_range(fmt::format("BattingProblem: stage {} is outside 0..{}", n, horizon_steps_ - 1));
  }
  StageTerms terms;
  const auto add = [&terms](const CostTerm* term) {
    if (term != nullptr) terms.term[terms.count++] = term;
  };
  const bool hitting = hit_step_ >= 0;
  if (hitting && n == hit_step_ && selection.hit) {
    add(hit_position_.get());
    add(hit_velocity_.get());
  }
  if (!hitting || n >= return_start_step_) add(return_.get());
  add(torque_.get());
  add(vibration_.get());
  if (selection.barriers) {
    add(joint_barrier_.get());
    add(torque_barrier_.get());
  }
  return terms;
}

void BattingProblem::requireData(const ProblemData& data) const {
  if (data.horizonSteps() != horizon_steps_) {
    throw std::invalid_argument(fmt::format("BattingProblem: the problem data is for {} steps, the horizon has {}",
                                            data.horizonSteps(), horizon_steps_));
  }
}

// The damping is added last, after the stage's other terms (the order the sums always had). No
// data: u_ref = 0.
double BattingProblem::stageCostAbout(int n, const State& x, const Input& u, const ProblemData* data,
                                      CostSelection selection) const {
  const StageTerms terms = stageTerms(n, selection);  // checks n
  double cost = 0.0;
  for (std::size_t i = 0; i < terms.count; ++i) cost += terms.term[i]->value(x, u);
  if (dampingActive(selection)) {
    cost += damping_->valueAbout(u, data != nullptr ? data->commandReference(n) : Input::Zero());
  }
  return cost;
}

void BattingProblem::stageExpansionAbout(int n, const State& x, const Input& u, const ProblemData* data,
                                         CostExpansion& expansion, CostSelection selection) const {
  const StageTerms terms = stageTerms(n, selection);  // checks n
  expansion.setZero();
  for (std::size_t i = 0; i < terms.count; ++i) terms.term[i]->addExpansion(x, u, expansion);
  if (dampingActive(selection)) {
    damping_->addExpansionAbout(u, data != nullptr ? data->commandReference(n) : Input::Zero(), expansion);
  }
}

double BattingProblem::stageCost(int n, const State& x, const Input& u, CostSelection selection) const {
  return stageCostAbout(n, x, u, nullptr, selection);
}

double BattingProblem::stageCost(int n, const State& x, const Input& u, const ProblemData& data,
                                 CostSelection selection) const {
  requireData(data);
  return stageCostAbout(n, x, u, &data, selection);
}

void BattingProblem::stageExpansion(int n, const State& x, const Input& u, CostExpansion& expansion,
                                    CostSelection selection) const {
  stageExpansionAbout(n, x, u, nullptr, expansion, selection);
}

void BattingProblem::stageExpansion(int n, const State& x, const Input& u, const ProblemData& data,
                                    CostExpansion& expansion, CostSelection selection) const {
  requireData(data);
  stageExpansionAbout(n, x, u, &data, expansion, selection);
}

double BattingProblem::terminalCost(const State& x) const {
  return terminal_ ? terminal_->value(x, Input::Zero()) : 0.0;
}

void BattingProblem::terminalExpansion(const State& x, CostExpansion& expansion) const {
  expansion.setZero();
  if (terminal_) terminal_->addExpansion(x, Input::Zero(), expansion);
}

double BattingProblem::totalCostAbout(const std::vector<State>& states, const std::vector<Input>& inputs,
                                      const ProblemData* data, CostSelection selection) const {
  const auto steps = static_cast<std::size_t>(horizon_steps_);
  if (states.size() != steps + 1 || inputs.size() != steps) {
    throw std::invalid_argument(fmt::format(
        "BattingProblem::totalCost: expected {} states and {} inputs (N = {}), got {} and {}", steps + 1, steps,
        steps, states.size(), inputs.size()));
  }
  double cost = 0.0;
  for (std::size_t n = 0; n < steps; ++n) {
    cost += stageCostAbout(static_cast<int>(n), states[n], inputs[n], data, selection);
  }
  return cost + terminalCost(states[steps]);
}

double BattingProblem::totalCost(const std::vector<State>& states, const std::vector<Input>& inputs,
                                 CostSelection selection) const {
  return totalCostAbout(states, inputs, nullptr, selection);
}

double BattingProblem::totalCost(const std::vector<State>& states, const std::vector<Input>& inputs,
                                 const ProblemData& data, CostSelection selection) const {
  requireData(data);
  return totalCostAbout(states, inputs, &data, selection);
}

std::vector<const CostTerm*> BattingProblem::activeTerms(int n, CostSelection selection) const {
  if (n == horizon_steps_) {
    if (terminal_) return {terminal_.get()};
    return {};
  }
  const StageTerms terms = stageTerms(n, selection);
  std::vector<const CostTerm*> active(terms.term.begin(),
                                      terms.term.begin() + static_cast<std::ptrdiff_t>(terms.count));
  if (dampingActive(selection)) active.push_back(damping_.get());
  return active;
}

ProblemData::ProblemData(int horizon_steps)
    : command_reference_Nm_(static_cast<std::size_t>(std::max(horizon_steps, 0)), Input::Zero()) {}

void ProblemData::setCommandReference(const std::vector<Input>& inputs) {
  if (inputs.size() != command_reference_Nm_.size()) {
    throw std::invalid_argument(fmt::format("ProblemData::setCommandReference: expected {} inputs (N), got {}",
                                            command_reference_Nm_.size(), inputs.size()));
  }
  std::copy(inputs.begin(), inputs.end(), command_reference_Nm_.begin());
}

HardConstraints BattingProblem::hardConstraints(bool hit_as_equality) const {
  const robot::RobotParameters& p = parameters();
  HardConstraints constraints;
  constraints.joint_lower_rad = p.joints.lower_limit_rad;
  constraints.joint_upper_rad = p.joints.upper_limit_rad;
  constraints.torque_limit_Nm = p.torqueLimit_Nm();  // eq. (5.7)
  constraints.hit_as_equality = hit_as_equality && task_.has_value();  // no hit when waiting
  return constraints;
}

}  // namespace doggy::problems
