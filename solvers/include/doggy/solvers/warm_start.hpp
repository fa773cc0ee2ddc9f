#pragma once
// The starting guess of a solver that needs one (Ipopt, NLopt), chosen one way for all: the
// caller's policy rolled out from x0, else a solve of a registered warm-start solver on the same
// problem, else zero torques.

#include <memory>
#include <string>
#include <vector>

#include "doggy/problems/batting_problem.hpp"
#include "doggy/solvers/solver.hpp"

namespace doggy::solvers {

struct WarmStartSettings {
  /// Without a policy from the caller: the registered solver whose prediction starts the solve
  /// ("tloc", "tloc-ls"); empty: zero torques (also the fall-back if that solver fails).
  std::string solver = "tloc-ls";
  /// Zero torques from the start, no warm-start solver.
  static WarmStartSettings zeroTorque() { return {""}; }
};

/// Where a starting guess came from.
enum class WarmStartSource {
  kPolicy,      ///< the caller's policy, rolled out from x0
  kSolver,      ///< the warm-start solver's prediction
  kZeroTorque,  ///< zero torques (none of the above, or they failed)
};

/// What a failed rollout of the caller's policy falls back to. Ipopt tries the warm-start solver
/// next; NLopt goes straight to zero torques (its behaviour since the start, kept).
enum class AfterFailedPolicy { kTrySolver, kZeroTorque };

struct StartingGuess {
  WarmStartSource source = WarmStartSource::kZeroTorque;
  /// The guess's rollout is finite (always, unless it is the zero-torque one).
  bool finite = false;
  /// A policy was given and its rollout was not finite.
  bool policy_rollout_failed = false;
  /// The warm-start solver's answer when it ran (valid until its next solve), else nullptr.
  const SolveResult* solver_result = nullptr;
};

class WarmStartChain {
 public:
  /// Throws std::invalid_argument for a warm-start solver that is not registered (makeSolver).
  explicit WarmStartChain(WarmStartSettings settings);
  /// Sets the warm-start solver up on the problem (which must outlive the solves).
  void setup(const problems::BattingProblem& problem);
  void setup(problems::BattingProblem&&) = delete;  // the problem must outlive the solves
  const WarmStartSettings& settings() const { return settings_; }
  /// The warm-start solver's name ("" without one).
  const std::string& solverName() const { return settings_.solver; }

  /// The starting guess from x0 into `states` (x_0..x_N) and `inputs` (u_0..u_{N−1}).
  StartingGuess start(const State& x0, const WarmStart& warm_start, AfterFailedPolicy after_failed_policy,
                      std::vector<State>& states, std::vector<Input>& inputs);

 private:
  WarmStartSettings settings_;
  std::unique_ptr<Solver> solver_;
  const problems::BattingProblem* problem_ = nullptr;
};

}  // namespace doggy::solvers
