#pragma once
// The conformance checks, one function per promise: each returns the list of failures (empty:
// the solver keeps the promise), so that a test can also show that a solver whose traits lie is
// caught, without a failing gtest (test_solver_conformance.cpp, "LyingRows").
//
// traitFailures runs the checks a row's traits call for:
//   every solver      a finite policy of the horizon whose rollout through F is the prediction;
//   hard_limits       the prediction inside the joint range and |u_i| ≤ τ_lim;
//   hit_as_equality   the prediction meets p_d and v_d at the hit step (~0 task residual);
//   has_iteration_count  an override of 1 iteration is taken (at most 1 iteration reported);
//   (without one)     the override is refused;
//   reentrant         two solvers in two threads on one shared problem answer as one alone;
//   real_time         the work of a solve fixed in advance (the same iteration count from two
//                     starts, ended by the count); its time is the benchmark's, not a test's.
// knot_parameterised relaxes how close to an optimum a solver must come (knotTolerance).

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "doggy/problems/batting_problem.hpp"
#include "doggy/solvers/solver.hpp"
#include "doggy/solvers/solver_registry.hpp"

namespace doggy::test {

using Failures = std::vector<std::string>;

[[gnu::format(printf, 1, 2)]] inline std::string describe(const char* format, ...) {
  char text[200];
  std::va_list arguments;
  va_start(arguments, format);
  std::vsnprintf(text, sizeof text, format, arguments);
  va_end(arguments);
  return text;
}

/// Every answer: a policy, finite, of the horizon, and its rollout through F reproducing the
/// prediction (to the solver's dynamics tolerance: Ipopt's defects are constraints).
inline Failures usablePolicyFailures(const problems::BattingProblem& problem, const solvers::SolveResult& result,
                                     const problems::State& x0) {
  if (!solvers::hasPolicy(result.status)) {
    return {std::string("no policy: ") + solvers::toString(result.status) + " " + result.message};
  }
  if (!result.policy.allFinite()) return {"the policy has a non-finite entry"};
  if (result.policy.steps() != problem.horizonSteps()) return {"the policy does not span the horizon"};
  if (result.states.size() != static_cast<std::size_t>(problem.horizonSteps()) + 1) return {"no prediction"};
  problems::State x = x0;
  double worst = (x - result.states[0]).cwiseAbs().maxCoeff();
  for (int n = 0; n < result.policy.steps(); ++n) {
    x = problem.dynamics().step(x, result.policy.evaluate(n, x));
    worst = std::max(worst, (x - result.states[static_cast<std::size_t>(n) + 1]).cwiseAbs().maxCoeff());
  }
  if (!(worst < 1e-5)) return {describe("the policy's rollout leaves the prediction by %.3g (limit %.0e)", worst, 1e-5)};
  return {};
}

/// hard_limits: the prediction keeps the joint range (to 1e-4 rad, NLopt's tolerance) and
/// τ_lim (to 1e-6 N m), measured here from the states and inputs, not taken from the result.
inline Failures hardLimitFailures(const problems::BattingProblem& problem, const solvers::SolveResult& result) {
  double joint_rad = 0.0, torque_Nm = 0.0;
  solvers::measureViolations(problem.hardConstraints(), result.states, result.inputs, joint_rad, torque_Nm);
  Failures failures;
  if (!(joint_rad <= 1e-4)) failures.push_back(describe("hard limits: a joint leaves its range by %.3g rad (limit %.0e)", joint_rad, 1e-4));
  if (!(torque_Nm <= 1e-6)) failures.push_back(describe("hard limits: a torque exceeds τ_lim by %.3g N m (limit %.0e)", torque_Nm, 1e-6));
  return failures;
}

/// hit_as_equality: the task residual at the hit step is ~0 (position to 5e-5 m, velocity to
/// 5e-4 m/s: NLopt's equality tolerances are 1e-5 m and 1e-4 m/s per tangent direction).
inline Failures hitEqualityFailures(const problems::BattingProblem& problem, const solvers::SolveResult& result) {
  if (!problem.task() || problem.hitStep() < 0) return {};
  const problems::State& x = result.states.at(static_cast<std::size_t>(problem.hitStep()));
  const auto& chain = problem.dynamics().model().chain();
  const double position_m = (chain.headPosition(x.head<3>()) - problem.task()->position_m).norm();
  const double velocity_mps = (chain.headJacobian(x.head<3>()) * x.segment<3>(3) - problem.task()->velocity_mps).norm();
  Failures failures;
  if (!(position_m < 5e-5)) failures.push_back(describe("hit as equality: the head misses p_d by %.3g m (limit %.0e)", position_m, 5e-5));
  if (!(velocity_mps < 5e-4)) failures.push_back(describe("hit as equality: the head misses v_d by %.3g m/s (limit %.0e)", velocity_mps, 5e-4));
  return failures;
}

/// has_iteration_count: an override of one iteration is taken; without one, it is refused.
inline Failures iterationCountFailures(const solvers::SolverRegistry& registry, const solvers::SolverEntry& row,
                                       const problems::BattingProblem& problem, const problems::State& x0) {
  solvers::SolverOverrides one;
  one.iterations = 1;
  if (!row.traits.has_iteration_count) {
    try {
      (void)registry.make(row.name, one);
    } catch (const std::invalid_argument&) {
      return {};
    }
    return {"no iteration count: the override was accepted"};
  }
  const auto solver = registry.make(row.name, one);
  solver->setup(problem);
  const solvers::SolveResult& result = solver->solve(x0);
  if (result.iterations > 1) {
    return {describe("iteration count: %d iterations with an override of %d", result.iterations, *one.iterations)};
  }
  return {};
}

/// Bit-identical answers (status, iterations, cost, prediction, policy).
inline bool sameAnswer(const solvers::SolveResult& a, const solvers::SolveResult& b) {
  const auto same = [](const auto& u, const auto& v) {
    if (u.size() != v.size()) return false;
    for (std::size_t i = 0; i < u.size(); ++i) {
      if (std::memcmp(u[i].data(), v[i].data(), sizeof(double) * static_cast<std::size_t>(u[i].size())) != 0) return false;
    }
    return true;
  };
  return a.status == b.status && a.iterations == b.iterations && std::memcmp(&a.cost, &b.cost, sizeof a.cost) == 0 &&
         same(a.states, b.states) && same(a.inputs, b.inputs) && same(a.policy.u_ff, b.policy.u_ff) &&
         same(a.policy.gain, b.policy.gain) && same(a.policy.x_ref, b.policy.x_ref);
}

/// reentrant: two solvers of the row, each in its own thread, on one shared const problem, give
/// the answer of one solver alone.
inline Failures reentrancyFailures(const solvers::SolverRegistry& registry, const solvers::SolverEntry& row,
                                   const problems::BattingProblem& problem, const problems::State& x0,
                                   const solvers::SolveResult& alone) {
  solvers::SolveResult in_thread[2];
  std::vector<std::thread> threads;
  std::string error[2];
  for (int t = 0; t < 2; ++t) {
    threads.emplace_back([&, t] {
      try {
        const auto solver = registry.make(row.name);
        solver->setup(problem);
        in_thread[t] = solver->solve(x0);
      } catch (const std::exception& e) {
        error[t] = e.what();
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  Failures failures;
  for (int t = 0; t < 2; ++t) {
    if (!error[t].empty()) {
      failures.push_back("reentrant: thread " + std::to_string(t) + " threw: " + error[t]);
    } else if (!sameAnswer(in_thread[t], alone)) {
      failures.push_back("reentrant: thread " + std::to_string(t) + " answers otherwise than one solver alone");
    }
  }
  return failures;
}

/// real_time: the work of a solve is fixed in advance — from every start the same number of
/// iterations, ended by the count (kMaxIterations), not by a convergence test — so the solve time
/// doggy_benchmarks measures (docs/benchmarks.md) holds for every solve of the MPC. A test times
/// nothing: the time itself is the benchmark's.
inline Failures realTimeFailures(solvers::Solver& solver, const problems::State& x0) {
  problems::State moved = x0;
  moved(0) += 0.05;  // another start: 0.05 rad of yaw
  moved(6) += 0.05;  // with its motor
  const solvers::SolveResult first = solver.solve(x0);
  const solvers::SolveResult& second = solver.solve(moved);
  if (first.status != solvers::SolveStatus::kMaxIterations || second.status != solvers::SolveStatus::kMaxIterations ||
      first.iterations != second.iterations) {
    return {describe("real time: the work is not fixed: %s after %d iterations from one start, %s after %d from another",
                     solvers::toString(first.status), first.iterations, solvers::toString(second.status),
                     second.iterations)};
  }
  return {};
}

/// How far above the optimum of a problem a solver's cost may end (relative): knot-parameterised
/// inputs are a subset of the per-sample ones.
inline double knotTolerance(const solvers::SolverTraits& traits, double per_sample, double knots) {
  return traits.knot_parameterised ? knots : per_sample;
}

/// Every check the row's traits call for, on one problem from x0; `result` is the row's answer
/// (from a solver made by `registry`).
inline Failures traitFailures(const solvers::SolverRegistry& registry, const solvers::SolverEntry& row,
                              const problems::BattingProblem& problem, const problems::State& x0,
                              const solvers::SolveResult& result) {
  Failures failures = usablePolicyFailures(problem, result, x0);
  const auto add = [&failures](const Failures& more) { failures.insert(failures.end(), more.begin(), more.end()); };
  if (row.traits.hard_limits) add(hardLimitFailures(problem, result));
  if (row.traits.hit_as_equality) add(hitEqualityFailures(problem, result));
  add(iterationCountFailures(registry, row, problem, x0));
  if (row.traits.reentrant) add(reentrancyFailures(registry, row, problem, x0, result));
  if (row.traits.real_time) {
    const auto solver = registry.make(row.name);
    solver->setup(problem);
    add(realTimeFailures(*solver, x0));
  }
  return failures;
}

inline std::string joinFailures(const Failures& failures) {
  std::string text;
  for (const std::string& f : failures) text += "\n  " + f;
  return text;
}

}  // namespace doggy::test
