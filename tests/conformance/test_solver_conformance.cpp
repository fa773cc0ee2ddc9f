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
// Each solver must return a finite policy that reproduces its prediction through F and keep
// what its traits promise (solver_registry.hpp; the checks are in solver_checks.hpp, one
// function per promise); where the problems coincide the solvers must agree. A row whose traits
// lie is caught (LyingRows), and solvers sharing one const problem answer as each alone. TLOC minimises the thesis' soft-constrained cost,
// Ipopt and NLopt the smooth task cost under hard limits; away from the limits the barriers are
// negligible, so the comparisons use the smooth task cost of each answer. NLopt optimises over
// piecewise-linear torque knots, a subset of the inputs the others choose from: it may not beat
// them, and must come close.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "doggy/problems/batting_problem.hpp"
#include "doggy/solvers/solver.hpp"
#include "doggy/solvers/solver_registry.hpp"
#include "doggy/solvers/tloc.hpp"
#include "conformance/solver_checks.hpp"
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
using doggy::solvers::SolverEntry;
using doggy::solvers::SolverRegistry;
using doggy::solvers::solverRegistry;
using doggy::test::configWithHorizon;
using doggy::test::joinFailures;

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

// Every answer: usable (solver_checks.hpp).
void expectUsablePolicy(const std::string& name, const BattingProblem& problem, const SolveResult& result,
                        const State& x0) {
  const doggy::test::Failures failures = doggy::test::usablePolicyFailures(problem, result, x0);
  EXPECT_TRUE(failures.empty()) << name << ":" << joinFailures(failures);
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

  for (const SolverEntry& row : solverRegistry().rows()) {
    if (row.traits.hit_as_equality) continue;  // no hit here: those coincide with their hit-as-cost kin
    const std::string& name = row.name;
    const auto solver = solverRegistry().make(name);
    solver->setup(problem);
    const SolveResult& result = solver->solve(x0);
    expectUsablePolicy(name, problem, result, x0);
    const double cost = problem.totalCost(result.states, result.inputs);
    std::printf("LQ: %-8s cost %.6g (%+.2e relative to the KKT optimum)\n", name.c_str(), cost, cost / optimum - 1.0);
    EXPECT_GT(cost, optimum * (1.0 - 1e-5)) << name << " beats the optimum of an LQ problem";
    EXPECT_LT(cost, optimum * (1.0 + doggy::test::knotTolerance(row.traits, 1e-3, 5e-2))) << name;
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
  for (const SolverEntry& row : solverRegistry().rows()) {
    const std::string& name = row.name;
    const auto solver = solverRegistry().make(name);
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
  for (const SolverEntry& row : solverRegistry().rows()) {
    const std::string& name = row.name;
    const auto solver = solverRegistry().make(name);
    solver->setup(problem);
    const SolveResult& result = solver->solve(State::Zero());
    // Every check the traits call for (hard limits, the hit as equality, the iteration count,
    // reentrancy, real time) and a usable policy.
    const doggy::test::Failures failures = doggy::test::traitFailures(solverRegistry(), row, problem, State::Zero(), result);
    EXPECT_TRUE(failures.empty()) << name << ":" << joinFailures(failures);
    const State& at_hit = result.states[static_cast<std::size_t>(problem.hitStep())];
    const double hit_error_m = (problem.dynamics().model().chain().headPosition(at_hit.head<3>()) - task.position_m).norm();
    costs[name] = smoothCost(problem, result);
    double max_torque_Nm = 0.0;
    for (const Input& u : result.inputs) max_torque_Nm = std::max(max_torque_Nm, u.cwiseAbs().maxCoeff());
    std::printf("Table 5.1 (%s): %-9s %-15s %3d iterations, %.3f s, smooth cost %.6g, hit error %.3g mm, "
                "max |u| %.2f N m (limit %.2f)\n", coinciding ? "no soft terms" : "thesis costs", name.c_str(),
                toString(result.status), result.iterations, result.solve_time_s, costs[name], 1e3 * hit_error_m,
                max_torque_Nm, problem.hardConstraints().torque_limit_Nm);
    // A converged answer hits (the thesis' four TLOC iterations are not converged: status
    // max iterations, docs/solvers.md, TLOC).
    if (result.status == doggy::solvers::SolveStatus::kConverged) {
      EXPECT_LT(hit_error_m, 1e-3) << name;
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

// --- one const problem, many solvers (the problem/data split) -------------------------------------

// Every registered solver set up on one shared const problem, solved in turn (twice, so each
// solve follows another solver's), answers as each alone on its own problem; the reentrant ones
// also in parallel threads on the shared problem (traitFailures checks that on the batting task).
TEST(SolverConformance, SolversSharingOneConstProblemAnswerAsEachAlone) {
  const BattingConfig config = configWithHorizon(0.6);
  HitTask task = doggy::test::thesisTask();
  task.hit_time_s = 0.4;
  const auto& parameters = doggy::test::shippedParameters();
  std::vector<SolveResult> alone;
  for (const SolverEntry& row : solverRegistry().rows()) {
    const BattingProblem own(parameters, config, task);
    const auto solver = solverRegistry().make(row.name);
    solver->setup(own);
    alone.push_back(solver->solve(State::Zero()));
    expectUsablePolicy(row.name, own, alone.back(), State::Zero());
  }

  const BattingProblem shared(parameters, config, task);
  std::vector<std::unique_ptr<doggy::solvers::Solver>> solvers;
  for (const SolverEntry& row : solverRegistry().rows()) {
    solvers.push_back(solverRegistry().make(row.name));
    solvers.back()->setup(shared);
  }
  for (int round = 0; round < 2; ++round) {
    for (std::size_t i = 0; i < solvers.size(); ++i) {
      EXPECT_TRUE(doggy::test::sameAnswer(solvers[i]->solve(State::Zero()), alone[i]))
          << solverRegistry().rows()[i].name << ", round " << round << ": the shared problem changed the answer";
    }
  }

  // The reentrant ones all at once, one thread each, on the shared problem.
  std::vector<SolveResult> in_thread(solvers.size());
  std::vector<std::thread> threads;
  for (std::size_t i = 0; i < solvers.size(); ++i) {
    if (!solverRegistry().rows()[i].traits.reentrant) continue;
    threads.emplace_back([&, i] { in_thread[i] = solvers[i]->solve(State::Zero()); });
  }
  for (std::thread& thread : threads) thread.join();
  for (std::size_t i = 0; i < solvers.size(); ++i) {
    if (!solverRegistry().rows()[i].traits.reentrant) continue;
    EXPECT_TRUE(doggy::test::sameAnswer(in_thread[i], alone[i]))
        << solverRegistry().rows()[i].name << ": the parallel solve on the shared problem changed the answer";
  }
}

// --- traits that lie are caught ----------------------------------------------------------------

// task-001 of experiments/tasks/default.csv: the thesis' four TLOC iterations leave the joint
// range there by 0.57 rad (docs/benchmarks.md).
HitTask defaultTask001() {
  HitTask task;
  task.hit_time_s = 0.3357812774578618;
  task.position_m = {-0.1573887665022062, 0.4899035424676131, 1.882373561504029};
  task.velocity_mps = {0.04580602119484393, 1.2685502570252714, -0.7067149056832003};
  return task;
}

SolverEntry tlocRowClaiming(const std::string& name, doggy::solvers::SolverTraits traits) {
  return {name, "the thesis' TLOC under false traits", traits,
          [](const doggy::solvers::SolverOverrides& overrides) {
            doggy::solvers::TlocSettings settings;
            if (overrides.iterations) settings.iterations = *overrides.iterations;
            return std::make_unique<doggy::solvers::TlocSolver>(settings);
          },
          {}};
}

bool mentions(const doggy::test::Failures& failures, const std::string& what) {
  return std::any_of(failures.begin(), failures.end(),
                     [&what](const std::string& f) { return f.find(what) != std::string::npos; });
}

TEST(SolverConformance, LyingRowsAreCaught) {
  doggy::solvers::SolverTraits hard_limits = solverRegistry().find("tloc")->traits;
  hard_limits.hard_limits = true;
  doggy::solvers::SolverTraits hit_as_equality = solverRegistry().find("tloc")->traits;
  hit_as_equality.hit_as_equality = true;
  hit_as_equality.real_time = false;
  // Claims an iteration count, but its factory ignores the override.
  SolverEntry deaf = tlocRowClaiming("tloc-deaf", solverRegistry().find("tloc")->traits);
  deaf.factory = [](const doggy::solvers::SolverOverrides&) { return std::make_unique<doggy::solvers::TlocSolver>(); };
  // tloc-ls claiming real time: its line search and convergence test make its work vary.
  SolverEntry not_fixed = *solverRegistry().find("tloc-ls");
  not_fixed.name = "tloc-ls-real-time";
  not_fixed.traits.real_time = true;
  const SolverRegistry liars({tlocRowClaiming("tloc-hard", hard_limits), tlocRowClaiming("tloc-hit", hit_as_equality),
                              deaf, not_fixed});

  const BattingProblem task_001(doggy::test::shippedParameters(), configWithHorizon(1.0), defaultTask001());
  const BattingProblem table_5_1(doggy::test::shippedParameters(), configWithHorizon(1.0), doggy::test::thesisTask());
  const auto check = [&liars](const std::string& name, const BattingProblem& problem) {
    const auto solver = liars.make(name);
    solver->setup(problem);
    const SolveResult& result = solver->solve(State::Zero());
    const doggy::test::Failures failures = doggy::test::traitFailures(liars, *liars.find(name), problem, State::Zero(), result);
    std::printf("%s:%s\n", name.c_str(), joinFailures(failures).c_str());
    return failures;
  };
  EXPECT_TRUE(mentions(check("tloc-hard", task_001), "hard limits: a joint leaves its range"));
  EXPECT_TRUE(mentions(check("tloc-hit", table_5_1), "hit as equality: the head misses p_d"));
  EXPECT_TRUE(mentions(check("tloc-deaf", table_5_1), "iteration count: 4 iterations with an override of 1"));
  EXPECT_TRUE(mentions(check("tloc-ls-real-time", table_5_1), "real time: the work is not fixed"));
  // The same solver under its true traits passes the same checks.
  const auto tloc = solverRegistry().make("tloc");
  tloc->setup(task_001);
  const SolveResult& honest = tloc->solve(State::Zero());
  EXPECT_TRUE(doggy::test::traitFailures(solverRegistry(), *solverRegistry().find("tloc"), task_001, State::Zero(), honest).empty());
}

}  // namespace
