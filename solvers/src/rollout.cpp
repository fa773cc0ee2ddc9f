#include "doggy/solvers/rollout.hpp"

#include <algorithm>

namespace doggy::solvers {

bool rollOut(const problems::BattingProblem& problem, const State& x0, const AffinePolicy& policy,
             std::vector<State>& states, std::vector<Input>& inputs) {
  const auto steps = static_cast<std::size_t>(problem.horizonSteps());
  const auto& f = problem.dynamics();
  states.resize(steps + 1);
  inputs.resize(steps);
  states[0] = x0;
  const int last = policy.steps() - 1;
  for (std::size_t n = 0; n < steps; ++n) {
    if (last >= 0) {
      inputs[n] = policy.evaluate(std::min(static_cast<int>(n), last), states[n]);
    } else {
      inputs[n].setZero();
    }
    states[n + 1] = f.step(states[n], inputs[n]);
    if (!inputs[n].allFinite() || !states[n + 1].allFinite()) return false;
  }
  return true;
}

bool rollOutZeroTorque(const problems::BattingProblem& problem, const State& x0, std::vector<State>& states,
                       std::vector<Input>& inputs) {
  return rollOut(problem, x0, AffinePolicy{}, states, inputs);
}

}  // namespace doggy::solvers
