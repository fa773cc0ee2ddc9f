#include "doggy/solvers/warm_start.hpp"

#include <stdexcept>
#include <utility>

#include "doggy/solvers/rollout.hpp"

namespace doggy::solvers {

WarmStartChain::WarmStartChain(WarmStartSettings settings) : settings_(std::move(settings)) {
  if (!settings_.solver.empty()) solver_ = makeSolver(settings_.solver);
}

void WarmStartChain::setup(const problems::BattingProblem& problem) {
  problem_ = &problem;
  if (solver_ != nullptr) solver_->setup(problem);
}

StartingGuess WarmStartChain::start(const State& x0, const WarmStart& warm_start,
                                    AfterFailedPolicy after_failed_policy, std::vector<State>& states,
                                    std::vector<Input>& inputs) {
  if (problem_ == nullptr) throw std::logic_error("WarmStartChain: start() before setup()");
  StartingGuess guess;
  bool try_solver = true;
  if (warm_start.policy != nullptr && warm_start.policy->steps() > 0) {
    if (rollOut(*problem_, x0, *warm_start.policy, states, inputs)) {
      guess.source = WarmStartSource::kPolicy;
      guess.finite = true;
      return guess;
    }
    guess.policy_rollout_failed = true;
    try_solver = after_failed_policy == AfterFailedPolicy::kTrySolver;
  }
  if (try_solver && solver_ != nullptr) {
    const SolveResult& answer = solver_->solve(x0);
    guess.solver_result = &answer;
    const auto steps = static_cast<std::size_t>(problem_->horizonSteps());
    if (hasPolicy(answer.status) && answer.inputs.size() == steps && answer.states.size() == steps + 1) {
      states = answer.states;
      inputs = answer.inputs;
      guess.source = WarmStartSource::kSolver;
      guess.finite = true;
      return guess;
    }
  }
  guess.source = WarmStartSource::kZeroTorque;
  guess.finite = rollOutZeroTorque(*problem_, x0, states, inputs);
  return guess;
}

}  // namespace doggy::solvers
