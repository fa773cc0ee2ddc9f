#pragma once
// The rollout of a policy through the controller's discrete model F, shared by every solver
// that starts from a policy (TLOC's initial prediction, Pseudo Code 1/2 lines 3–4; the Ipopt
// and NLopt warm starts; Ipopt's replay of its TVLQR policy).

#include <vector>

#include "doggy/problems/batting_problem.hpp"
#include "doggy/solvers/affine_policy.hpp"

namespace doggy::solvers {

/// x_0..x_N and u_0..u_{N−1} under u_n = π_m(x_n) = u_ff,m + K_m (x_n − x_ref,m),
/// m = min(n, steps − 1): a policy shorter than the horizon holds its last gain (a shifted MPC
/// warm start is one sample short). An empty policy gives zero torques. `states` and `inputs`
/// are resized to N + 1 and N. Returns false at the first non-finite input or state (the
/// vectors then hold the rollout up to there).
bool rollOut(const problems::BattingProblem& problem, const State& x0, const AffinePolicy& policy,
             std::vector<State>& states, std::vector<Input>& inputs);

/// The same with u_n = 0 (the passive motion from x0).
bool rollOutZeroTorque(const problems::BattingProblem& problem, const State& x0, std::vector<State>& states,
                       std::vector<Input>& inputs);

}  // namespace doggy::solvers
