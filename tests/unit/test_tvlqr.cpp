// The affine-extended Riccati recursion (eq. (5.4)) against an independent solution of the same
// LQ subproblem (one dense KKT system over the whole horizon), and TVLQR policies around a
// converged trajectory: they reproduce it, reject disturbances better than the open-loop
// inputs, and fail with a reason (never a non-finite policy) on a broken trajectory.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <limits>

#include "doggy/problems/batting_problem.hpp"
#include "doggy/solvers/tloc.hpp"
#include "doggy/solvers/tvlqr.hpp"
#include "support/lq_reference.hpp"
#include "support/test_parameters.hpp"
#include "support/thesis_task.hpp"

namespace {

using doggy::problems::BattingConfig;
using doggy::problems::BattingProblem;
using doggy::problems::CostExpansion;
using doggy::problems::HitTask;
using doggy::problems::Input;
using doggy::problems::State;
using doggy::solvers::AffinePolicy;
using doggy::solvers::Linearisation;
using doggy::solvers::RiccatiRecursion;
using doggy::test::shippedParameters;
using doggy::test::configWithHorizon;
using doggy::test::thesisTask;
constexpr int kX = State::RowsAtCompileTime;
constexpr int kU = Input::RowsAtCompileTime;

std::vector<State> rollOut(const BattingProblem& problem, const State& x0, const std::vector<Input>& inputs) {
  std::vector<State> states{x0};
  for (const Input& u : inputs) states.push_back(problem.dynamics().step(states.back(), u));
  return states;
}

class RiccatiAgainstKkt : public ::testing::TestWithParam<Linearisation> {};

TEST_P(RiccatiAgainstKkt, GainsReproduceTheLqOptimum) {
  // A short waiting horizon from a displaced, moving state: the return, torque, vibration and
  // both barriers are active, with the command damping referenced away from the trajectory (to
  // zero: fresh ProblemData, the reference the KKT solution's data-less expansions use).
  const BattingConfig config = configWithHorizon(0.08);  // 20 steps
  BattingProblem problem(shippedParameters(), config, std::nullopt);
  State x0 = State::Zero();
  x0.head<3>() << 0.3, -0.2, 0.25;
  x0.segment<3>(3) << 0.5, -0.4, 0.2;
  x0.segment<3>(6) << 0.31, -0.19, 0.26;
  std::vector<Input> up(static_cast<std::size_t>(problem.horizonSteps()), Input(2.0, -1.0, 0.5));
  const std::vector<State> xp = rollOut(problem, x0, up);
  const doggy::problems::ProblemData zero_reference = problem.makeData();

  RiccatiRecursion recursion(problem.horizonSteps());
  ASSERT_TRUE(recursion.run(problem, zero_reference, xp, up, GetParam(), 0.0));
  const std::vector<Input> u_kkt = doggy::test::solveLqByKkt(problem, xp, up, GetParam());

  // Roll the linear model forward under u = K̄ x̄ and compare with the KKT optimum.
  State x = x0;
  double worst = 0.0, scale = 0.0;
  for (int n = 0; n < problem.horizonSteps(); ++n) {
    const auto i = static_cast<std::size_t>(n);
    Eigen::Matrix<double, kX + 1, 1> xbar;
    xbar << x, 1.0;
    const Input u = recursion.gains()[i] * xbar;
    worst = std::max(worst, (u - u_kkt[i]).cwiseAbs().maxCoeff());
    scale = std::max(scale, u_kkt[i].cwiseAbs().maxCoeff());
    doggy::problems::StateMatrix a;
    doggy::problems::Model::InputMatrix b;
    State next;
    if (GetParam() == Linearisation::kExact) {
      next = problem.dynamics().stepWithJacobians(xp[i], up[i], a, b);
    } else {
      problem.dynamics().linearisedDiscretisation(xp[i], up[i], a, b);
      next = xp[i + 1];
    }
    x = a * x + b * u + (next - a * xp[i] - b * up[i]);
  }
  std::printf("Riccati vs KKT: largest input difference %.3g N m (inputs up to %.3g N m)\n", worst, scale);
  EXPECT_GT(scale, 1e-3);
  EXPECT_LT(worst, 1e-7 * std::max(1.0, scale));
}

INSTANTIATE_TEST_SUITE_P(BothLinearisations, RiccatiAgainstKkt,
                         ::testing::Values(Linearisation::kExact, Linearisation::kContinuous));

// resolve(μ) re-solves a kept linearisation: the gains of run() with that μ, to the bit, for
// both linearisations; and it needs a kept linearisation.
TEST_P(RiccatiAgainstKkt, ResolveGivesTheGainsOfARunWithThatRegularisation) {
  BattingProblem problem(shippedParameters(), configWithHorizon(0.8), thesisTask());
  std::vector<Input> up(static_cast<std::size_t>(problem.horizonSteps()), Input(3.0, -2.0, 1.0));
  const std::vector<State> xp = rollOut(problem, State::Zero(), up);
  const doggy::problems::ProblemData data = problem.makeData();
  RiccatiRecursion kept(problem.horizonSteps()), fresh(problem.horizonSteps());
  EXPECT_THROW((void)kept.resolve(1e-3), std::logic_error);
  ASSERT_TRUE(kept.run(problem, data, xp, up, GetParam(), 1e-6, {}, doggy::solvers::KeepLinearisation::kYes));
  for (const double mu : {1e-3, 1e-1, 1e-6}) {
    ASSERT_TRUE(kept.resolve(mu));
    ASSERT_TRUE(fresh.run(problem, data, xp, up, GetParam(), mu));
    bool identical = true;
    for (std::size_t i = 0; i < kept.gains().size(); ++i) identical = identical && kept.gains()[i] == fresh.gains()[i];
    EXPECT_TRUE(identical) << "mu " << mu;
  }
  // Another μ gives other gains (the comparison above can fail).
  ASSERT_TRUE(fresh.run(problem, data, xp, up, GetParam(), 10.0));
  EXPECT_GT((kept.gains()[0] - fresh.gains()[0]).norm(), 1e-9);
}

TEST(Tvlqr, PolicyReproducesTheTrajectoryAndRejectsDisturbances) {
  BattingProblem problem(shippedParameters(), configWithHorizon(0.8), thesisTask());
  const auto solver = doggy::solvers::makeSolver("tloc-ls");
  solver->setup(problem);
  const auto& result = solver->solve(State::Zero());
  ASSERT_TRUE(doggy::solvers::hasPolicy(result.status)) << result.message;
  const std::vector<State> states = result.states;
  const std::vector<Input> inputs = result.inputs;

  AffinePolicy policy;
  std::string failure;
  ASSERT_TRUE(doggy::solvers::tvlqrPolicy(problem, states, inputs, policy, &failure)) << failure;
  ASSERT_EQ(policy.steps(), problem.horizonSteps());

  // On the reference the policy gives the reference inputs, so its rollout is the trajectory.
  // Off it, feedback pulls the head towards the hit; the open-loop inputs do not.
  const auto hitError = [&](const State& x0, bool feedback) {
    State x = x0;
    for (int n = 0; n < problem.hitStep(); ++n) {
      const Input u = feedback ? policy.evaluate(n, x) : inputs[static_cast<std::size_t>(n)];
      x = problem.dynamics().step(x, u);
    }
    return (problem.dynamics().model().chain().headPosition(x.head<3>()) - thesisTask().position_m).norm();
  };
  const double nominal = hitError(State::Zero(), true);
  const double nominal_open = hitError(State::Zero(), false);
  EXPECT_NEAR(nominal, nominal_open, 1e-9);
  State disturbed = State::Zero();
  disturbed.head<3>() << 0.05, -0.04, 0.03;  // link angles off by 2–3°
  disturbed.segment<3>(6) = disturbed.head<3>();
  const double closed = hitError(disturbed, true);
  const double open = hitError(disturbed, false);
  std::printf("hit error: nominal %.3g m; disturbed: open loop %.3g m, TVLQR %.3g m\n", nominal, open, closed);
  EXPECT_LT(closed, 0.2 * open);
}

TEST(Tvlqr, BrokenTrajectoryIsAFailureWithAReason) {
  BattingProblem problem(shippedParameters(), configWithHorizon(0.08), std::nullopt);
  std::vector<Input> inputs(static_cast<std::size_t>(problem.horizonSteps()), Input::Zero());
  std::vector<State> states = rollOut(problem, State::Zero(), inputs);
  states[3](2) = std::numeric_limits<double>::quiet_NaN();
  AffinePolicy policy;
  policy.resize(4);
  std::string failure;
  EXPECT_FALSE(doggy::solvers::tvlqrPolicy(problem, states, inputs, policy, &failure));
  EXPECT_EQ(policy.steps(), 0);
  EXPECT_NE(failure.find("non-finite"), std::string::npos) << failure;
  states.pop_back();
  EXPECT_FALSE(doggy::solvers::tvlqrPolicy(problem, states, inputs, policy, &failure));
  EXPECT_NE(failure.find("horizon"), std::string::npos) << failure;
}

}  // namespace
