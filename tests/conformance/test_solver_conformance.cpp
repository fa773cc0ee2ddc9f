// Every registered solver, through the solver interface, on three problems (issue 4's suite):
//
//  1. an unconstrained LQ problem whose answer is known: tiny motions about rest with the Coulomb
//     friction, barriers and command damping off, so F is linear to O(ε) and every cost
//     quadratic; the reference is the dense KKT solution (tests/support/lq_reference.hpp), not a
//     Riccati recursion;
//  2. a single elastic joint: a hit reachable by the pitch joint alone (at zero roll the pitch
//     row of the inertia has no off-diagonal entries and a constant diagonal, so pitch is one
//     elastic joint of constant inertia), with friction;
//  3. the batting task of thesis Table 5.1.
//
// Each solver must return a finite policy that reproduces its prediction through F; where the
// problems coincide the solvers must agree. TLOC minimises the thesis' soft-constrained cost,
// Ipopt and NLopt the smooth task cost under hard limits; away from the limits the barriers are
// negligible, so the comparisons use the smooth task cost of each answer. NLopt optimises over
// piecewise-linear torque knots, a subset of the inputs the others choose from: it may not beat
// them, and must come close.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>

#include "doggy/problems/batting_problem.hpp"
#include "doggy/solvers/solver.hpp"
#include "support/lq_reference.hpp"
#include "support/test_parameters.hpp"
#include "support/thesis_task.hpp"

namespace {

using doggy::problems::BattingConfig;
using doggy::problems::BattingProblem;
using doggy::problems::CostSelection;
using doggy::problems::HitTask;
using doggy::problems::Input;
using doggy::problems::State;
using doggy::solvers::SolveResult;
using doggy::test::configWithHorizon;

bool hitIsEquality(const std::string& name) { return name.size() > 4 && name.substr(name.size() - 4) == "-hit"; }
bool knotParameterised(const std::string& name) { return name.rfind("nlopt", 0) == 0; }

// The same task for every solver: without the barriers TLOC's cost is the smooth task cost the
// NLP solvers minimise, and where no hard limit is active at the optimum the problems coincide.
// The command damping stays unless asked otherwise: it shapes TLOC's path (without it the
// thesis' full steps diverge on the batting task) but not its fixed point, where u = u_ref.
BattingConfig coincidingConfig(double horizon_s, bool command_damping = true) {
  BattingConfig c = configWithHorizon(horizon_s);
  c.weights.joint_barrier_weight = 0.0;
  c.weights.torque_barrier_weight = 0.0;
  if (!command_damping) c.weights.command_damping_per_Nm2 = 0.0;
  return c;
}

std::vector<State> rollOutPolicy(const BattingProblem& problem, const doggy::solvers::AffinePolicy& policy,
                                 const State& x0) {
  std::vector<State> states{x0};
  for (int n = 0; n < policy.steps(); ++n) states.push_back(problem.dynamics().step(states.back(), policy.evaluate(n, states.back())));
  return states;
}

// The checks every answer must pass: a policy, finite, and its rollout through F reproducing the
// prediction (to the solver's dynamics tolerance: Ipopt's defects are constraints).
void expectUsablePolicy(const std::string& name, const BattingProblem& problem, const SolveResult& result,
                        const State& x0) {
  ASSERT_TRUE(doggy::solvers::hasPolicy(result.status)) << name << ": " << toString(result.status) << " " << result.message;
  ASSERT_TRUE(result.policy.allFinite()) << name;
  ASSERT_EQ(result.policy.steps(), problem.horizonSteps()) << name;
  const std::vector<State> replay = rollOutPolicy(problem, result.policy, x0);
  double worst = 0.0;
  for (std::size_t n = 0; n < replay.size(); ++n) worst = std::max(worst, (replay[n] - result.states[n]).cwiseAbs().maxCoeff());
  EXPECT_LT(worst, 1e-5) << name << ": the policy's rollout leaves the prediction";
}

double smoothCost(const BattingProblem& problem, const SolveResult& result, bool with_hit = true) {
  return problem.totalCost(result.states, result.inputs, CostSelection::smoothTask(with_hit));
}

TEST(SolverConformance, UnconstrainedLqProblemMatchesTheKktSolution) {
  auto parameters = doggy::test::shippedParameters();
  parameters.joints.coulomb_friction_Nm.setZero();
  const BattingConfig c = coincidingConfig(0.2, false);  // 50 steps; one Newton step solves it
  BattingProblem problem(parameters, c, std::nullopt);  // wait: return, torque, vibration costs
  State x0 = State::Zero();
  x0.head<3>() << 1e-3, -8e-4, 6e-4;   // rad: the inertia's dependence on q enters at O(ε²)
  x0.segment<3>(3) << -2e-3, 1e-3, 1.5e-3;
  x0.segment<3>(6) << 1.2e-3, -6e-4, 5e-4;

  const std::vector<Input> zero(static_cast<std::size_t>(problem.horizonSteps()), Input::Zero());
  std::vector<State> rest{x0};
  for (const Input& u : zero) rest.push_back(problem.dynamics().step(rest.back(), u));
  const std::vector<Input> u_star = doggy::test::solveLqByKkt(problem, rest, zero, doggy::solvers::Linearisation::kExact);
  std::vector<State> x_star{x0};
  for (const Input& u : u_star) x_star.push_back(problem.dynamics().step(x_star.back(), u));
  const double optimum = problem.totalCost(x_star, u_star);
  const double passive = problem.totalCost(rest, zero);
  std::printf("LQ: optimal cost %.6g (zero input %.6g)\n", optimum, passive);
  ASSERT_LT(optimum, 0.9 * passive);  // the problem is not trivial

  for (const std::string& name : doggy::solvers::registeredSolverNames()) {
    if (hitIsEquality(name)) continue;  // no hit here: the -hit variants coincide with their base
    const auto solver = doggy::solvers::makeSolver(name);
    solver->setup(problem);
    const SolveResult& result = solver->solve(x0);
    expectUsablePolicy(name, problem, result, x0);
    const double cost = problem.totalCost(result.states, result.inputs);
    std::printf("LQ: %-8s cost %.6g (%+.2e relative to the KKT optimum)\n", name.c_str(), cost, cost / optimum - 1.0);
    EXPECT_GT(cost, optimum * (1.0 - 1e-5)) << name << " beats the optimum of an LQ problem";
    EXPECT_LT(cost, optimum * (1.0 + (knotParameterised(name) ? 5e-2 : 1e-3))) << name;
  }
}

TEST(SolverConformance, SingleElasticJointAgreesAcrossSolvers) {
  // A hit 0.4 rad forward about the pitch axis at zero yaw and roll: only pitch has to move.
  const auto& parameters = doggy::test::shippedParameters();
  BattingProblem reference_problem(parameters, configWithHorizon(0.6), std::nullopt);
  const auto& chain = reference_problem.dynamics().model().chain();
  const Eigen::Vector3d q_hit(0.0, 0.4, 0.0);
  HitTask task;
  task.hit_time_s = 0.4;
  task.position_m = chain.headPosition(q_hit);
  task.velocity_mps = chain.headJacobian(q_hit) * Eigen::Vector3d(0.0, 1.5, 0.0);
  BattingProblem problem(parameters, coincidingConfig(0.6, false), task);

  std::map<std::string, double> costs;
  for (const std::string& name : doggy::solvers::registeredSolverNames()) {
    const auto solver = doggy::solvers::makeSolver(name);
    solver->setup(problem);
    const SolveResult& result = solver->solve(State::Zero());
    expectUsablePolicy(name, problem, result, State::Zero());
    double off_axis = 0.0;
    for (const State& x : result.states) off_axis = std::max({off_axis, std::abs(x(0)), std::abs(x(2)), std::abs(x(6)), std::abs(x(8))});
    EXPECT_LT(off_axis, 1e-6) << name << ": yaw or roll moved";
    const State& at_hit = result.states[static_cast<std::size_t>(problem.hitStep())];
    const double hit_error_m = (chain.headPosition(at_hit.head<3>()) - task.position_m).norm();
    EXPECT_LT(hit_error_m, 1e-3) << name;
    costs[name] = smoothCost(problem, result);
    std::printf("single joint: %-9s %-15s smooth cost %.6g, hit error %.3g mm\n", name.c_str(),
                toString(result.status), costs[name], 1e3 * hit_error_m);
  }
  ASSERT_TRUE(costs.count("tloc-ls") && costs.count("ipopt"));
  EXPECT_NEAR(costs["ipopt"] / costs["tloc-ls"], 1.0, 1e-2);
  if (costs.count("nlopt")) {
    EXPECT_GT(costs["nlopt"], costs["ipopt"] * (1.0 - 1e-3));
    EXPECT_LT(costs["nlopt"], costs["ipopt"] * 1.05);
  }
}

class BattingTaskConformance : public ::testing::TestWithParam<bool> {};

TEST_P(BattingTaskConformance, EverySolverAnswersAndTheyAgree) {
  const bool coinciding = GetParam();
  HitTask task;  // thesis Table 5.1
  task.hit_time_s = 0.6;
  task.position_m = {0.0, 0.0, 2.023269};
  task.velocity_mps = {1.7629, 1.7629, 0.0};
  BattingProblem problem(doggy::test::shippedParameters(), coinciding ? coincidingConfig(1.0) : configWithHorizon(1.0), task);
  std::map<std::string, double> costs;
  for (const std::string& name : doggy::solvers::registeredSolverNames()) {
    const auto solver = doggy::solvers::makeSolver(name);
    solver->setup(problem);
    const SolveResult& result = solver->solve(State::Zero());
    expectUsablePolicy(name, problem, result, State::Zero());
    const State& at_hit = result.states[static_cast<std::size_t>(problem.hitStep())];
    const double hit_error_m = (problem.dynamics().model().chain().headPosition(at_hit.head<3>()) - task.position_m).norm();
    costs[name] = smoothCost(problem, result);
    double max_torque_Nm = 0.0;
    for (const Input& u : result.inputs) max_torque_Nm = std::max(max_torque_Nm, u.cwiseAbs().maxCoeff());
    std::printf("Table 5.1 (%s): %-9s %-15s %3d iterations, %.3f s, smooth cost %.6g, hit error %.3g mm, "
                "max |u| %.2f N m (limit %.2f)\n", coinciding ? "no soft terms" : "thesis costs", name.c_str(),
                toString(result.status), result.iterations, result.solve_time_s, costs[name], 1e3 * hit_error_m,
                max_torque_Nm, problem.hardConstraints().torque_limit_Nm);
    if (name != "tloc") {  // the thesis' four iterations are not converged (README, TLOC)
      EXPECT_LT(hit_error_m, 1e-3) << name;
    }
    if (hitIsEquality(name)) {
      EXPECT_LT(hit_error_m, 5e-5) << name;  // the equality tolerance of the NLopt variant
    }
    if (name.rfind("ipopt", 0) == 0 || knotParameterised(name)) {
      EXPECT_LE(result.max_torque_violation_Nm, 1e-6) << name << " breaks the hard torque limit";
      EXPECT_LE(result.max_joint_limit_violation_rad, 1e-4) << name << " breaks a hard joint limit";
    }
  }
  ASSERT_TRUE(costs.count("tloc-ls") && costs.count("ipopt"));
  // Any answer within the limits is feasible for Ipopt, so Ipopt's smooth cost is the lowest (up
  // to local optimality). With the thesis' costs TLOC also pays its torque barrier (α |u/τ_lim|^8,
  // 12 per sample at the 16 N m Ipopt uses), so it settles on gentler torques and a higher smooth
  // cost; without the soft terms the problems coincide and the answers must agree.
  for (const auto& [name, cost] : costs) {
    if (name == "tloc" && !coinciding) continue;
    EXPECT_GT(cost, costs["ipopt"] * (1.0 - 1e-3)) << name << " beats Ipopt's optimum of the smooth cost";
  }
  if (coinciding) {
    EXPECT_LT(costs["tloc-ls"], costs["ipopt"] * 1.01);
    EXPECT_LT(costs["ipopt-hit"], costs["ipopt"] * 1.01);
    if (costs.count("nlopt")) {
      EXPECT_LT(costs["nlopt"], costs["ipopt"] * 1.05);  // knots: a subset of the inputs
    }
  }
}

INSTANTIATE_TEST_SUITE_P(ThesisAndCoincidingCosts, BattingTaskConformance, ::testing::Values(false, true),
                         [](const ::testing::TestParamInfo<bool>& param_info) { return param_info.param ? "NoSoftTerms" : "ThesisCosts"; });

}  // namespace
