// The thesis' TLOC solver (§5.2–5.3): the affine-policy conversions, the prediction consistency,
// the first-order optimality of the improved mode's answer (finite differences of the total cost
// along every input), the thesis mode's fixed iterations, the use of the redundant yaw joint,
// and the failure statuses.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "doggy/problems/batting_problem.hpp"
#include "doggy/solvers/tloc.hpp"
#include "support/test_parameters.hpp"
#include "support/thesis_task.hpp"

namespace {

using doggy::problems::BattingConfig;
using doggy::problems::BattingProblem;
using doggy::problems::HitTask;
using doggy::problems::Input;
using doggy::problems::State;
using doggy::solvers::AffinePolicy;
using doggy::solvers::SolveStatus;
using doggy::test::shippedParameters;
using doggy::test::thesisTask;
using doggy::test::configWithHorizon;

BattingConfig shortConfig() { return configWithHorizon(0.8); }  // fast; the thesis task hits at 0.6 s

std::vector<State> rollOut(const BattingProblem& problem, const State& x0, const std::vector<Input>& inputs) {
  std::vector<State> states{x0};
  for (const Input& u : inputs) states.push_back(problem.dynamics().step(states.back(), u));
  return states;
}

TEST(AffinePolicy, HomogeneousFormConvertsExactly) {
  std::mt19937_64 g(1);
  std::normal_distribution<double> d;
  std::vector<doggy::solvers::HomogeneousGain> gains(5);
  std::vector<State> refs(5);
  for (auto& k : gains) k = doggy::solvers::HomogeneousGain::NullaryExpr([&] { return d(g); });
  for (auto& r : refs) r = State::NullaryExpr([&] { return d(g); });
  const AffinePolicy policy = AffinePolicy::fromHomogeneous(gains, refs, 0.004);
  ASSERT_TRUE(policy.allFinite());
  for (int n = 0; n < 5; ++n) {
    const State x = State::NullaryExpr([&] { return d(g); });
    Eigen::Matrix<double, 13, 1> xbar;
    xbar << x, 1.0;
    EXPECT_LT((policy.evaluate(n, x) - gains[static_cast<std::size_t>(n)] * xbar).norm(), 1e-12);
    EXPECT_LT((policy.homogeneous(n) - gains[static_cast<std::size_t>(n)]).cwiseAbs().maxCoeff(), 1e-12);
  }
  AffinePolicy broken = policy;
  broken.gain[2](1, 3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(broken.allFinite());
}

TEST(Tloc, ThesisModeRunsFourIterationsAndThePolicyReproducesThePrediction) {
  BattingProblem problem(shippedParameters(), shortConfig(), thesisTask());
  doggy::solvers::TlocSolver solver;
  solver.setup(problem);
  const auto& result = solver.solve(State::Zero());
  ASSERT_EQ(result.status, SolveStatus::kMaxIterations) << result.message;
  EXPECT_EQ(result.iterations, 4);
  ASSERT_TRUE(result.policy.allFinite());
  ASSERT_EQ(result.policy.steps(), problem.horizonSteps());
  // Closed-loop rollout of the model under the policy gives back the predicted trajectory.
  State x = State::Zero();
  for (int n = 0; n < problem.horizonSteps(); ++n) {
    EXPECT_LT((x - result.states[static_cast<std::size_t>(n)]).norm(), 1e-9) << n;
    x = problem.dynamics().step(x, result.policy.evaluate(n, x));
  }
  // The cost fell from the zero-input prediction's.
  const double zero_cost = problem.totalCost(rollOut(problem, State::Zero(), std::vector<Input>(static_cast<std::size_t>(problem.horizonSteps()), Input::Zero())),
                                             std::vector<Input>(static_cast<std::size_t>(problem.horizonSteps()), Input::Zero()));
  EXPECT_LT(result.cost, 0.1 * zero_cost);
}

TEST(Tloc, ImprovedModeReachesAStationaryPoint) {
  BattingConfig config = shortConfig();
  config.weights.command_damping_per_Nm2 = 0.0;  // a stationary point of the task cost itself
  BattingProblem problem(shippedParameters(), config, thesisTask());
  doggy::solvers::TlocSettings settings;
  settings.mode = doggy::solvers::TlocMode::kImproved;
  settings.iterations = 50;
  settings.relative_tolerance = 1e-9;
  settings.linearisation = doggy::solvers::Linearisation::kExact;  // a stationary point of F's cost
  doggy::solvers::TlocSolver solver(settings);
  solver.setup(problem);
  const auto& result = solver.solve(State::Zero());
  ASSERT_TRUE(doggy::solvers::hasPolicy(result.status)) << result.message;
  for (std::size_t i = 1; i < result.cost_per_iteration.size(); ++i) {
    EXPECT_LE(result.cost_per_iteration[i], result.cost_per_iteration[i - 1] * (1 + 1e-12));
  }
  // First-order optimality: ∂J/∂u_n of the open-loop cost vanishes (relative to the gradient at
  // the zero-input start), checked by central differences on every input of a few steps.
  const auto cost_of = [&](const std::vector<Input>& inputs) {
    return problem.totalCost(rollOut(problem, State::Zero(), inputs), inputs);
  };
  auto gradient_norm = [&](const std::vector<Input>& inputs) {
    double sum = 0.0;
    for (int n : {0, 40, 100, 149, 170}) {
      for (int i = 0; i < 3; ++i) {
        auto plus = inputs, minus = inputs;
        const double h = 1e-5;
        plus[static_cast<std::size_t>(n)](i) += h;
        minus[static_cast<std::size_t>(n)](i) -= h;
        const double gi = (cost_of(plus) - cost_of(minus)) / (2 * h);
        sum += gi * gi;
      }
    }
    return std::sqrt(sum);
  };
  const std::vector<Input> zero(static_cast<std::size_t>(problem.horizonSteps()), Input::Zero());
  const double start = gradient_norm(zero), end = gradient_norm(result.inputs);
  std::printf("[ figure ] sampled |dJ/du|: %.3g at u = 0, %.3g at the tloc-ls answer (%d iterations)\n", start, end,
              result.iterations);
  EXPECT_LT(end, 1e-3 * start);
}

TEST(Tloc, UsesTheRedundantYawWhenRollAloneCannotReach) {
  // p_d 50° from the vertical, 70° round from +x towards +y: without yaw the roll would need
  // asin(sin 50° sin 70°) = 46° (limit 35°), so the controller must turn the yaw (≈ 70°) and
  // use the pitch instead (thesis §5.4.2, §5.5.1). (Exactly towards +y the yaw has no gradient
  // at the upright start, a saddle no local method leaves.)
  const auto& p = shippedParameters();
  HitTask task;
  task.hit_time_s = 0.6;
  const double angle = 50.0 * std::numbers::pi / 180.0, azimuth = 70.0 * std::numbers::pi / 180.0;
  task.position_m = doggy::robot::pitchRollPivot(p.geometry) +
                    p.geometry.roll_to_head_m * Eigen::Vector3d(std::sin(angle) * std::cos(azimuth),
                                                                std::sin(angle) * std::sin(azimuth), std::cos(angle));
  task.velocity_mps.setZero();
  doggy::problems::BattingConfig config = shortConfig();
  BattingProblem problem(p, config, task);
  doggy::solvers::TlocSettings settings;
  settings.mode = doggy::solvers::TlocMode::kImproved;
  settings.iterations = 30;
  doggy::solvers::TlocSolver solver(settings);
  solver.setup(problem);
  const auto& result = solver.solve(State::Zero());
  ASSERT_TRUE(doggy::solvers::hasPolicy(result.status)) << result.message;
  const State& hit = result.states[static_cast<std::size_t>(problem.hitStep())];
  const auto chain = doggy::robot::makeRigidChain(p);
  EXPECT_LT((chain.headPosition(hit.head<3>()) - task.position_m).norm(), 0.02);
  EXPECT_GT(std::abs(hit(0)), 0.5);  // the yaw turned
  EXPECT_EQ(result.max_joint_limit_violation_rad, 0.0);
}

TEST(Tloc, FailuresAreStatusesAndNeverAPolicy) {
  BattingProblem problem(shippedParameters(), shortConfig(), thesisTask());
  doggy::solvers::TlocSolver solver;
  EXPECT_THROW(solver.solve(State::Zero()), std::logic_error);
  solver.setup(problem);
  State bad = State::Zero();
  bad(4) = std::numeric_limits<double>::infinity();
  const auto& result = solver.solve(bad);
  EXPECT_EQ(result.status, SolveStatus::kInvalidInput);
  EXPECT_EQ(result.policy.steps(), 0);
  EXPECT_THROW(doggy::solvers::makeSolver("nope"), std::invalid_argument);
  EXPECT_EQ(doggy::solvers::makeSolver("tloc")->name(), "tloc");
}

}  // namespace
