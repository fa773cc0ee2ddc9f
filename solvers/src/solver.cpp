#include "doggy/solvers/solver.hpp"

#include <algorithm>
#include <chrono>
#include <stdexcept>
#include <string>


namespace doggy::solvers {

const char* toString(SolveStatus status) {
  switch (status) {
    case SolveStatus::kConverged: return "converged";
    case SolveStatus::kMaxIterations: return "max iterations";
    case SolveStatus::kInfeasible: return "infeasible";
    case SolveStatus::kNumericalFailure: return "numerical failure";
    case SolveStatus::kDeadline: return "deadline";
    case SolveStatus::kInvalidInput: return "invalid input";
  }
  return "unknown";
}

bool hasPolicy(SolveStatus status) {
  return status == SolveStatus::kConverged || status == SolveStatus::kMaxIterations ||
         status == SolveStatus::kDeadline;
}

void Solver::setup(const problems::BattingProblem& problem) {
  problem_ = &problem;
  const auto steps = static_cast<std::size_t>(problem.horizonSteps());
  result_.states.reserve(steps + 1);
  result_.inputs.reserve(steps);
  result_.cost_per_iteration.reserve(64);
  doSetup(problem);
}

const SolveResult& Solver::solve(const State& x0, const WarmStart& warm_start) {
  if (problem_ == nullptr) throw std::logic_error(std::string(name()) + ": solve() before setup()");
  const auto start = std::chrono::steady_clock::now();
  SolveResult& r = result_;
  r.status = SolveStatus::kInvalidInput;
  r.message.clear();
  r.iterations = 0;
  r.damped_steps = 0;
  r.refused_warm_starts = 0;
  r.cost_per_iteration.clear();
  // A solve that fails before its answer must not report the previous solve's prediction.
  r.states.clear();
  r.inputs.clear();
  r.cost = 0.0;
  r.max_joint_limit_violation_rad = 0.0;
  r.max_torque_violation_Nm = 0.0;
  if (!x0.allFinite()) {
    r.message = "the initial state is not finite";
    r.policy.resize(0);
  } else {
    doSolve(x0, warm_start, r);
    if (hasPolicy(r.status) && !r.policy.allFinite()) {
      r.status = SolveStatus::kNumericalFailure;
      r.message = "the policy has a non-finite entry";
    }
    if (!hasPolicy(r.status)) r.policy.resize(0);
    if (!r.states.empty()) {
      measureViolations(problem_->hardConstraints(), r.states, r.inputs, r.max_joint_limit_violation_rad,
                        r.max_torque_violation_Nm);
    }
  }
  r.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

void measureViolations(const problems::HardConstraints& limits, const std::vector<State>& states,
                       const std::vector<Input>& inputs, double& joint_violation_rad, double& torque_violation_Nm) {
  joint_violation_rad = 0.0;
  torque_violation_Nm = 0.0;
  for (const State& x : states) {
    for (int i = 0; i < 3; ++i) {
      joint_violation_rad = std::max({joint_violation_rad, x(i) - limits.joint_upper_rad(i), limits.joint_lower_rad(i) - x(i)});
    }
  }
  for (const Input& u : inputs) torque_violation_Nm = std::max(torque_violation_Nm, u.cwiseAbs().maxCoeff() - limits.torque_limit_Nm);
}

}  // namespace doggy::solvers
