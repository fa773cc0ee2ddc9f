// Tests of the batting problem and its config file (problems/src/batting_problem.cpp, thesis §5.4).
//
// Every broken config is the shipped problems/batting.yaml with one text edit, so each test shows
// exactly which mistake it is about.

#include "doggy/problems/batting_problem.hpp"

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <new>
#include <fstream>
#include <limits>
#include <memory>
#include <random>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "support/test_parameters.hpp"

// Counts heap allocations of this test binary, to check that the hot path allocates nothing.
namespace {
std::atomic<long> g_allocations{0};
// Not inlined: GCC would otherwise pair the inlined free() with `new` and warn (a false positive).
[[gnu::noinline]] void releaseMemory(void* memory) noexcept { std::free(memory); }
}  // namespace

void* operator new(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* memory = std::malloc(size == 0 ? 1 : size)) return memory;
  throw std::bad_alloc();
}
void operator delete(void* memory) noexcept { releaseMemory(memory); }
void operator delete(void* memory, std::size_t /*size*/) noexcept { releaseMemory(memory); }

namespace doggy::problems {
namespace {

const std::string kSourceName = "mutated.yaml";

// --- the config file ----------------------------------------------------------------------------

std::filesystem::path shippedFile() { return std::filesystem::path(DOGGY_SOURCE_DIR) / "problems" / "batting.yaml"; }

std::string shippedText() {
  std::ifstream stream(shippedFile());
  std::ostringstream text;
  text << stream.rdbuf();
  return text.str();
}

/// The shipped file with the first occurrence of `from` replaced by `to`.
std::string replacedText(const std::string& from, const std::string& to) {
  std::string text = shippedText();
  const std::size_t position = text.find(from);
  EXPECT_NE(position, std::string::npos) << "batting.yaml no longer contains '" << from << "'";
  if (position != std::string::npos) text.replace(position, from.size(), to);
  return text;
}

/// The ConfigError message parsing `text` throws; fails the test otherwise.
std::string errorOf(const std::string& text) {
  try {
    parseBattingConfig(text, kSourceName);
  } catch (const ConfigError& error) {
    return error.what();
  } catch (const std::exception& error) {
    ADD_FAILURE() << "expected ConfigError, got another exception: " << error.what();
    return {};
  }
  ADD_FAILURE() << "expected ConfigError, but the text was accepted";
  return {};
}

/// The message must read "<file>: <key path>: <problem…>" on one line.
void expectError(const std::string& text, const std::string& key_path, const std::string& problem) {
  const std::string message = errorOf(text);
  const std::string prefix = kSourceName + ": " + key_path + ": ";
  EXPECT_EQ(message.rfind(prefix, 0), 0u) << "message: " << message << "\nexpected prefix: " << prefix;
  EXPECT_NE(message.find(problem), std::string::npos) << "message: " << message << "\nexpected: " << problem;
  EXPECT_EQ(message.find('\n'), std::string::npos) << "not one line: " << message;
}

void expectSameConfig(const BattingConfig& a, const BattingConfig& b) {
  EXPECT_EQ(a.horizon_s, b.horizon_s);
  EXPECT_EQ(a.model_substeps, b.model_substeps);
  EXPECT_EQ(a.input_hold, b.input_hold);
  EXPECT_EQ(a.task_tolerances.sphere_distance_m, b.task_tolerances.sphere_distance_m);
  EXPECT_EQ(a.task_tolerances.radial_velocity_mps, b.task_tolerances.radial_velocity_mps);
  const BattingWeights& x = a.weights;
  const BattingWeights& y = b.weights;
  EXPECT_EQ(x.hit_position_per_m2, y.hit_position_per_m2);
  EXPECT_EQ(x.hit_velocity_s2_per_m2, y.hit_velocity_s2_per_m2);
  EXPECT_EQ(x.return_position_per_rad2, y.return_position_per_rad2);
  EXPECT_EQ(x.return_velocity_s2_per_rad2, y.return_velocity_s2_per_rad2);
  EXPECT_EQ(x.return_margin_s, y.return_margin_s);
  EXPECT_EQ(x.terminal_scale, y.terminal_scale);
  EXPECT_EQ(x.torque_per_Nm2, y.torque_per_Nm2);
  EXPECT_EQ(x.vibration_s2_per_rad2, y.vibration_s2_per_rad2);
  EXPECT_EQ(x.joint_barrier_weight, y.joint_barrier_weight);
  EXPECT_EQ(x.joint_barrier.shape, y.joint_barrier.shape);
  EXPECT_EQ(x.joint_barrier.steepness, y.joint_barrier.steepness);
  EXPECT_EQ(x.torque_barrier_weight, y.torque_barrier_weight);
  EXPECT_EQ(x.torque_barrier.shape, y.torque_barrier.shape);
  EXPECT_EQ(x.torque_barrier.steepness, y.torque_barrier.steepness);
  EXPECT_EQ(x.command_damping_per_Nm2, y.command_damping_per_Nm2);
}

const BattingConfig& shippedConfig() {
  static const BattingConfig config = loadBattingConfig(defaultBattingConfigFile());
  return config;
}

TEST(BattingConfig, ShippedFileLoads) {
  const BattingConfig& c = shippedConfig();
  EXPECT_EQ(std::filesystem::canonical(defaultBattingConfigFile()), std::filesystem::canonical(shippedFile()));
  EXPECT_EQ(c.horizon_s, 1.0);
  EXPECT_EQ(c.model_substeps, 2);
  EXPECT_EQ(c.input_hold, robot::InputHold::kTorque);
  EXPECT_EQ(c.task_tolerances.sphere_distance_m, 0.001);
  EXPECT_EQ(c.task_tolerances.radial_velocity_mps, 0.001);
  const BattingWeights& w = c.weights;
  EXPECT_EQ(w.hit_position_per_m2, 1e7);
  EXPECT_EQ(w.hit_velocity_s2_per_m2, w.hit_position_per_m2 / 10.0);  // thesis §5.4.1
  EXPECT_EQ(w.return_position_per_rad2, 100.0);
  EXPECT_EQ(w.return_velocity_s2_per_rad2, 1.0);
  EXPECT_EQ(w.return_margin_s, 0.1);
  EXPECT_EQ(w.terminal_scale, 1.0);
  EXPECT_EQ(w.torque_per_Nm2, 1e-3);
  EXPECT_EQ(w.vibration_s2_per_rad2, 50.0);  // thesis §5.5.1
  EXPECT_EQ(w.joint_barrier_weight, 1000.0);
  EXPECT_EQ(w.joint_barrier.shape, BarrierShape::kPower);
  EXPECT_EQ(w.joint_barrier.steepness, 8.0);  // γ_x, thesis §5.4.2
  EXPECT_EQ(w.torque_barrier_weight, 500.0);  // α, thesis §5.5.1
  EXPECT_EQ(w.torque_barrier.shape, BarrierShape::kPower);
  EXPECT_EQ(w.torque_barrier.steepness, 4.0);
  EXPECT_GT(w.command_damping_per_Nm2, 0.0);  // δ: an estimate tuned against the solvers, so not pinned here
}

TEST(BattingConfig, FormatThenParseIsExact) {
  expectSameConfig(parseBattingConfig(formatBattingConfig(shippedConfig()), "formatted"), shippedConfig());

  BattingConfig odd = shippedConfig();  // numbers with no short decimal form, the other choices
  odd.horizon_s = 0.1 + 0.2;
  odd.model_substeps = 7;
  odd.input_hold = robot::InputHold::kPwm;
  odd.task_tolerances.sphere_distance_m = 1.0 / 3.0;
  odd.weights.hit_position_per_m2 = 1.2345678901234567e7;
  odd.weights.return_margin_s = 0.0;
  odd.weights.vibration_s2_per_rad2 = 5e-300;
  odd.weights.joint_barrier.shape = BarrierShape::kCosh;
  odd.weights.joint_barrier.steepness = std::nextafter(8.0, 9.0);
  odd.weights.torque_barrier.steepness = 1.0;
  const std::string text = formatBattingConfig(odd);
  const BattingConfig back = parseBattingConfig(text, "formatted");
  expectSameConfig(back, odd);
  EXPECT_EQ(formatBattingConfig(back), text);
}

TEST(BattingConfig, MissingKeysAreNamed) {
  expectError(replacedText("  torque_per_Nm2: 1.0e-3            # w_u (estimate)\n", ""), "weights.torque_per_Nm2",
              "missing key");
  expectError(replacedText("    steepness: 8.0                  # γ_x (thesis §5.4.2)\n", ""),
              "weights.joint_barrier.steepness", "missing key");
  expectError(replacedText("horizon_s: 1.0", "# horizon_s: 1.0"), "horizon_s", "missing key");
}

TEST(BattingConfig, UnknownKeysAreRejected) {
  expectError(replacedText("weights:\n", "weights:\n  torque_weight: 1.0\n"), "weights.torque_weight",
              "unknown key (expected one of:");
  expectError(shippedText() + "horizon: 2.0\n", "horizon", "unknown key");
  expectError(replacedText("  substeps: 2", "  substeps: 2\n  substeps: 5"), "model.substeps", "duplicate key");
}

TEST(BattingConfig, BadChoicesAreRejected) {
  expectError(replacedText("shape: power", "shape: cubic"), "weights.joint_barrier.shape",
              "must be one of power, cosh, got 'cubic'");
  expectError(replacedText("input_hold: torque", "input_hold: current"), "model.input_hold",
              "must be one of torque, pwm, got 'current'");
}

TEST(BattingConfig, ValuesOutOfRangeAreRejected) {
  expectError(replacedText("vibration_s2_per_rad2: 50.0", "vibration_s2_per_rad2: -50.0"),
              "weights.vibration_s2_per_rad2", "must be non-negative, got -50");
  expectError(replacedText("horizon_s: 1.0", "horizon_s: 0"), "horizon_s", "must be in [0.1, 10], got 0");
  expectError(replacedText("horizon_s: 1.0", "horizon_s: 12"), "horizon_s", "must be in [0.1, 10], got 12");
  // Issue 15 §4: a horizon too short for any task failed later as an internal error.
  expectError(replacedText("horizon_s: 1.0", "horizon_s: 0.001"), "horizon_s", "must be in [0.1, 10], got 0.001");
  expectError(replacedText("    steepness: 4.0", "    steepness: 0.5"), "weights.torque_barrier.steepness",
              "must be in [1, 100], got 0.5");
  expectError(replacedText("sphere_distance_m: 0.001", "sphere_distance_m: 0"), "task_tolerances.sphere_distance_m",
              "must be positive, got 0");
  expectError(replacedText("substeps: 2", "substeps: 0"), "model.substeps", "must be an integer of at least 1, got 0");
  // Issue 15 §4: 100000000 substeps ran for hours.
  expectError(replacedText("substeps: 2", "substeps: 100000000"), "model.substeps",
              "must be an integer in [1, 16], got 100000000");
  expectError(replacedText("substeps: 2", "substeps: 2.5"), "model.substeps", "expected an integer, got '2.5'");
}

TEST(BattingConfig, NonFiniteAndNonNumbersAreRejected) {
  expectError(replacedText("hit_position_per_m2: 1.0e7", "hit_position_per_m2: .nan"), "weights.hit_position_per_m2",
              "must be finite, got .nan");
  expectError(replacedText("terminal_scale: 1.0", "terminal_scale: .inf"), "weights.terminal_scale",
              "must be finite, got .inf");
  expectError(replacedText("torque_per_Nm2: 1.0e-3", "torque_per_Nm2: 1e999"), "weights.torque_per_Nm2",
              "must be finite");
  expectError(replacedText("return_margin_s: 0.1", "return_margin_s: \"0.1\""), "weights.return_margin_s",
              "expected a number, got the string \"0.1\"");
  expectError(replacedText("return_margin_s: 0.1", "return_margin_s: [0.1]"), "weights.return_margin_s",
              "expected a number, got a sequence");
  expectError(replacedText("model:\n", "model: 3\nunused:\n"), "model", "expected a mapping of keys");
}

TEST(BattingConfig, FileProblemsAreOneLineNamingTheFile) {
  const std::string invalid = errorOf("horizon_s: [1.0\n");
  EXPECT_EQ(invalid.rfind(kSourceName + ": line ", 0), 0u) << invalid;
  EXPECT_NE(invalid.find("invalid YAML"), std::string::npos) << invalid;
  EXPECT_EQ(invalid.find('\n'), std::string::npos) << invalid;
  EXPECT_EQ(errorOf(""), kSourceName + ": empty batting config file");
  try {
    loadBattingConfig("/nonexistent/batting.yaml");
    ADD_FAILURE() << "a missing file was accepted";
  } catch (const ConfigError& error) {
    EXPECT_EQ(std::string(error.what()), "/nonexistent/batting.yaml: cannot open batting config file");
  }
}

// --- the problem --------------------------------------------------------------------------------

const robot::RobotParameters& parameters() { return test::shippedParameters(); }

/// The thesis' goal of Table 5.1 at t_d = 0.6 s: n_d = 150 of N = 250.
HitTask thesisTask() {
  HitTask task;
  task.hit_time_s = 0.6;
  task.position_m = {0.0, 0.0, 2.0233};
  task.velocity_mps = {1.7629, 1.7629, 0.0};
  return task;
}

std::unique_ptr<BattingProblem> makeProblem(const BattingConfig& config = shippedConfig(), Task task = thesisTask()) {
  return std::make_unique<BattingProblem>(parameters(), config, std::move(task));
}

std::set<std::string> namesAt(const BattingProblem& problem, int n) {
  std::set<std::string> names;
  for (const CostTerm* term : problem.activeTerms(n)) names.insert(std::string(term->name()));
  return names;
}

State randomState(std::mt19937_64& generator) {
  const auto& joints = parameters().joints;
  State x;
  x.segment<3>(0) = test::uniformVector(generator, joints.lower_limit_rad, joints.upper_limit_rad);
  x.segment<3>(6) = x.segment<3>(0);
  const Eigen::Vector3d v(3.0, 3.0, 3.0);
  x.segment<3>(3) = test::uniformVector(generator, Eigen::Vector3d(-v), v);
  x.segment<3>(9) = test::uniformVector(generator, Eigen::Vector3d(-v), v);
  return x;
}

Input randomInput(std::mt19937_64& generator) {
  return test::uniformVector(generator, Eigen::Vector3d(-25, -25, -25), Eigen::Vector3d(25, 25, 25));
}

TEST(BattingProblem, HorizonAndModelFollowTheConfig) {
  const auto problem = makeProblem();
  EXPECT_EQ(problem->horizonSteps(), 250);
  EXPECT_EQ(problem->sampleTime_s(), 0.004);
  EXPECT_EQ(problem->hitStep(), 150);
  EXPECT_EQ(problem->dynamics().substeps(), 2);
  EXPECT_EQ(problem->dynamics().hold(), robot::InputHold::kTorque);
  EXPECT_TRUE(problem->task().has_value());

  BattingConfig config = shippedConfig();
  config.horizon_s = 0.6;
  config.model_substeps = 4;
  config.input_hold = robot::InputHold::kPwm;
  const auto other = makeProblem(config, std::nullopt);
  EXPECT_EQ(other->horizonSteps(), 150);
  EXPECT_EQ(other->hitStep(), -1);
  EXPECT_EQ(other->dynamics().substeps(), 4);
  EXPECT_EQ(other->dynamics().hold(), robot::InputHold::kPwm);

  // The controller's model may differ from the plant: its own sample time sets N.
  robot::RobotParameters slower = parameters();
  slower.sample_time_s = 0.005;
  const BattingProblem variant(slower, shippedConfig(), thesisTask());
  EXPECT_EQ(variant.horizonSteps(), 200);
  EXPECT_EQ(variant.hitStep(), 120);
}

TEST(BattingProblem, TermScheduleWhenHitting) {
  const auto problem = makeProblem();
  const int n_d = problem->hitStep();
  const int return_start = n_d + 25;  // t_m = 0.1 s = 25 samples
  const std::set<std::string> always{"torque", "vibration", "joint_barrier", "torque_barrier", "command_damping"};
  for (int n = 0; n < problem->horizonSteps(); ++n) {
    std::set<std::string> expected = always;
    if (n == n_d) expected.insert({"hit_position", "hit_velocity"});
    if (n >= return_start) expected.insert("return");
    EXPECT_EQ(namesAt(*problem, n), expected) << "n = " << n;
  }
  EXPECT_EQ(namesAt(*problem, problem->horizonSteps()), std::set<std::string>{"return"});
  EXPECT_THROW(problem->activeTerms(-1), std::out_of_range);
  EXPECT_THROW(problem->activeTerms(problem->horizonSteps() + 1), std::out_of_range);
  EXPECT_THROW(problem->stageCost(problem->horizonSteps(), State::Zero(), Input::Zero()), std::out_of_range);
}

TEST(BattingProblem, TermScheduleWhenWaiting) {
  const auto problem = makeProblem(shippedConfig(), std::nullopt);
  const std::set<std::string> expected{"return", "torque", "vibration", "joint_barrier", "torque_barrier",
                                       "command_damping"};
  for (int n = 0; n < problem->horizonSteps(); ++n) EXPECT_EQ(namesAt(*problem, n), expected) << "n = " << n;
  EXPECT_EQ(namesAt(*problem, problem->horizonSteps()), std::set<std::string>{"return"});
}

TEST(BattingProblem, ZeroWeightsLeaveTermsOut) {
  BattingConfig config = shippedConfig();
  config.weights.command_damping_per_Nm2 = 0.0;
  config.weights.hit_velocity_s2_per_m2 = 0.0;
  config.weights.terminal_scale = 0.0;
  const auto problem = makeProblem(config);
  EXPECT_EQ(namesAt(*problem, 150), (std::set<std::string>{"hit_position", "torque", "vibration", "joint_barrier",
                                                           "torque_barrier"}));
  EXPECT_TRUE(problem->activeTerms(problem->horizonSteps()).empty());
  std::mt19937_64 generator(3);
  EXPECT_EQ(problem->terminalCost(randomState(generator)), 0.0);
  EXPECT_NO_THROW(problem->makeData().setCommandReference(std::vector<Input>(250, Input::Ones())));
}

TEST(BattingProblem, TerminalCostIsTheScaledReturnCost) {
  BattingConfig config = shippedConfig();
  config.weights.terminal_scale = 2.5;
  const auto problem = makeProblem(config);
  const ReturnCost unscaled(config.weights.return_position_per_rad2, config.weights.return_velocity_s2_per_rad2);
  std::mt19937_64 generator(4);
  for (int trial = 0; trial < 10; ++trial) {
    const State x = randomState(generator);
    const double expected = 2.5 * unscaled.value(x, Input::Zero());
    EXPECT_NEAR(problem->terminalCost(x), expected, 1e-12 * expected);
    CostExpansion e;
    e.value = 99.0;  // the expansion is overwritten, not added to
    problem->terminalExpansion(x, e);
    EXPECT_NEAR(e.value, expected, 1e-12 * expected);
    EXPECT_TRUE(e.lu.isZero() && e.luu.isZero() && e.lux.isZero());
    CostExpansion reference;
    unscaled.addExpansion(x, Input::Zero(), reference);
    EXPECT_TRUE(e.lx.isApprox(2.5 * reference.lx));
    EXPECT_TRUE(e.lxx.isApprox(2.5 * reference.lxx));
  }
}

// The ball game's rest pose (facing the thrower): the return and terminal costs pull to it, zero
// there at rest; a pose outside the joint range is refused.
TEST(BattingProblem, ReturnCostPullsToTheRestPose) {
  BattingConfig config = shippedConfig();
  config.rest_pose_rad = Eigen::Vector3d(0.6, 0.0, 0.0);
  const auto problem = makeProblem(config);
  State at_rest = State::Zero();
  at_rest.segment<3>(0) = config.rest_pose_rad;
  EXPECT_EQ(problem->terminalCost(at_rest), 0.0);
  EXPECT_GT(problem->terminalCost(State::Zero()), 0.0);
  const ReturnCost expected(config.weights.return_position_per_rad2, config.weights.return_velocity_s2_per_rad2,
                            config.rest_pose_rad);
  EXPECT_NEAR(problem->terminalCost(State::Zero()),
              config.weights.terminal_scale * expected.value(State::Zero(), Input::Zero()), 1e-9);
  config.rest_pose_rad = Eigen::Vector3d(10.0, 0.0, 0.0);
  EXPECT_THROW(makeProblem(config), std::invalid_argument);
}

TEST(BattingProblem, TotalCostSumsStageAndTerminalCosts) {
  const auto problem = makeProblem();
  const auto steps = static_cast<std::size_t>(problem->horizonSteps());
  std::mt19937_64 generator(5);
  std::vector<State> states(steps + 1);
  std::vector<Input> inputs(steps);
  for (State& x : states) x = randomState(generator);
  for (Input& u : inputs) u = randomInput(generator);

  double by_terms = 0.0;  // independently: the active terms' own values
  double by_stages = 0.0;
  for (std::size_t n = 0; n < steps; ++n) {
    const int step = static_cast<int>(n);
    for (const CostTerm* term : problem->activeTerms(step)) by_terms += term->value(states[n], inputs[n]);
    by_stages += problem->stageCost(step, states[n], inputs[n]);
  }
  for (const CostTerm* term : problem->activeTerms(problem->horizonSteps())) {
    by_terms += term->value(states[steps], Input::Zero());
  }
  by_stages += problem->terminalCost(states[steps]);
  const double total = problem->totalCost(states, inputs);
  EXPECT_NEAR(total, by_stages, 1e-12 * total);
  EXPECT_NEAR(total, by_terms, 1e-12 * total);

  EXPECT_THROW(problem->totalCost(std::vector<State>(steps), inputs), std::invalid_argument);
  EXPECT_THROW(problem->totalCost(states, std::vector<Input>(steps + 1)), std::invalid_argument);
}

TEST(BattingProblem, StageExpansionIsTheSumOfItsTerms) {
  const auto problem = makeProblem();
  std::mt19937_64 generator(6);
  for (int n = 0; n < problem->horizonSteps(); ++n) {
    const State x = randomState(generator);
    const Input u = randomInput(generator);
    CostExpansion e;
    e.lxx.setOnes();  // overwritten, not added to
    problem->stageExpansion(n, x, u, e);
    const double cost = problem->stageCost(n, x, u);
    EXPECT_NEAR(e.value, cost, 1e-12 * std::max(1.0, cost)) << "n = " << n;
    if (n == problem->hitStep() || n == 0) {
      CostExpansion sum;
      for (const CostTerm* term : problem->activeTerms(n)) term->addExpansion(x, u, sum);
      EXPECT_TRUE(e.lx.isApprox(sum.lx) && e.lu.isApprox(sum.lu) && e.lxx.isApprox(sum.lxx) &&
                  e.luu.isApprox(sum.luu))
          << "n = " << n;
    }
  }
}

TEST(BattingProblem, StageAndTerminalCostsAllocateNothing) {
  const auto problem = makeProblem();
  std::mt19937_64 generator(9);
  const State x = randomState(generator);
  const Input u = randomInput(generator);
  CostExpansion e;
  const ProblemData data = problem->makeData();
  double sum = 0.0;
  const long before = g_allocations.load();
  for (int n = 0; n < problem->horizonSteps(); ++n) {
    problem->stageExpansion(n, x, u, e);
    sum += e.value + problem->stageCost(n, x, u);
    problem->stageExpansion(n, x, u, data, e);
    sum += e.value + problem->stageCost(n, x, u, data);
  }
  problem->terminalExpansion(x, e);
  sum += e.value + problem->terminalCost(x);
  const long allocations = g_allocations.load() - before;
  EXPECT_EQ(allocations, 0);
  EXPECT_TRUE(std::isfinite(sum));
}

TEST(BattingProblem, ProblemDataSetsTheDamping) {
  const auto problem = makeProblem();
  const double delta = shippedConfig().weights.command_damping_per_Nm2;
  std::mt19937_64 generator(8);
  const State x = randomState(generator);
  const Input u = randomInput(generator);
  const int n = 42;
  const double with_zero_reference = problem->stageCost(n, x, u);
  ProblemData data = problem->makeData();
  EXPECT_EQ(problem->stageCost(n, x, u, data), with_zero_reference);  // fresh data: u_ref = 0
  std::vector<Input> reference(static_cast<std::size_t>(problem->horizonSteps()), Input::Zero());
  reference[static_cast<std::size_t>(n)] = u;
  data.setCommandReference(reference);
  const double with_reference_u = problem->stageCost(n, x, u, data);
  EXPECT_NEAR(with_zero_reference - with_reference_u, delta * u.squaredNorm(), 1e-9);
  // The other steps keep their (zero) reference.
  EXPECT_NEAR(problem->stageCost(n + 1, x, u, data) - problem->stageCost(n, x, u, data), delta * u.squaredNorm(), 1e-9);
  // The problem itself is untouched: without the data the reference is still zero.
  EXPECT_EQ(problem->stageCost(n, x, u), with_zero_reference);
  // The expansion and the total cost read the same reference.
  CostExpansion e;
  problem->stageExpansion(n, x, u, data, e);
  EXPECT_NEAR(e.value, with_reference_u, 1e-12 * with_reference_u);

  EXPECT_THROW(data.setCommandReference(std::vector<Input>(10)), std::invalid_argument);
  EXPECT_THROW(problem->stageCost(n, x, u, ProblemData(10)), std::invalid_argument);
  EXPECT_THROW(problem->stageCost(problem->horizonSteps(), x, u, data), std::out_of_range);
}

TEST(BattingProblem, HardConstraintsComeFromTheParameters) {
  const auto problem = makeProblem();
  const HardConstraints c = problem->hardConstraints();
  EXPECT_EQ(c.joint_lower_rad, parameters().joints.lower_limit_rad);
  EXPECT_EQ(c.joint_upper_rad, parameters().joints.upper_limit_rad);
  EXPECT_EQ(c.torque_limit_Nm, parameters().torqueLimit_Nm());
  EXPECT_NEAR(c.torque_limit_Nm, 0.2 * parameters().k_pwm() * 32.0, 1e-12);  // eq. (5.7): about 25.5 N m
  EXPECT_NEAR(c.torque_limit_Nm, 25.5, 0.05);
  EXPECT_FALSE(c.hit_as_equality);
  EXPECT_TRUE(problem->hardConstraints(true).hit_as_equality);
  EXPECT_FALSE(makeProblem(shippedConfig(), std::nullopt)->hardConstraints(true).hit_as_equality);  // no hit to hold
}

TEST(BattingProblem, BadTasksAndConfigsAreRejected) {
  HitTask late = thesisTask();
  late.hit_time_s = 1.2;
  EXPECT_THROW(makeProblem(shippedConfig(), late), TaskError);
  HitTask off = thesisTask();
  off.position_m.z() = 1.9;
  EXPECT_THROW(makeProblem(shippedConfig(), off), TaskError);
  HitTask last = thesisTask();
  last.hit_time_s = 0.996;  // the last stage is allowed
  EXPECT_EQ(makeProblem(shippedConfig(), last)->hitStep(), 249);

  BattingConfig config = shippedConfig();
  config.weights.torque_per_Nm2 = -1.0;
  EXPECT_THROW(makeProblem(config), std::invalid_argument);
  config = shippedConfig();
  config.model_substeps = 0;
  EXPECT_THROW(makeProblem(config), std::invalid_argument);
  config = shippedConfig();
  config.horizon_s = 0.0;
  EXPECT_THROW(makeProblem(config), std::invalid_argument);
}

}  // namespace
}  // namespace doggy::problems
