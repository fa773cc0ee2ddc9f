#pragma once
// Time-varying LQR about a trajectory, and the affine-extended Riccati recursion behind it.
//
// The recursion is the thesis' eq. (5.4) over x̄ = [x; 1]: around a trajectory (x_p, u_p) the
// dynamics are linearised into Ā_n = [A_n c_n; 0 1], B̄_n = [B_n; 0] with
// c_n = F(x_p,n, u_p,n) − A_n x_p,n − B_n u_p,n, the stage costs quadratised in absolute
// coordinates into Q̄_n, R_n, S̄_n, and
//   K̄_n = −(R_n + B̄ᵀP̄_{n+1}B̄)⁻¹ (S̄_n + B̄ᵀP̄_{n+1}Ā_n),
//   P̄_n = Q̄_n + Ā_nᵀP̄_{n+1}Ā_n + (S̄_n + B̄ᵀP̄_{n+1}Ā_n)ᵀ K̄_n,
// from P̄_N, the terminal cost's quadratic form. TLOC runs it once per iteration; TVLQR runs it
// once around any solver's optimal trajectory, so that Ipopt's and NLopt's open-loop optima
// become feedback policies like TLOC's (same linearisation, same cost weights).

#include <stdexcept>
#include <string>
#include <vector>

#include "doggy/problems/cost_terms.hpp"
#include "doggy/solvers/affine_policy.hpp"
#include "doggy/solvers/solver.hpp"

namespace doggy::solvers {

/// How the dynamics are linearised around the trajectory.
enum class Linearisation {
  kContinuous,  ///< thesis: linearise f, then discretise over T_s (DiscreteModel::linearisedDiscretisation)
  kExact,       ///< the exact Jacobians of F (DiscreteModel::stepWithJacobians)
};

/// Whether RiccatiRecursion::run keeps the linearised stages for RiccatiRecursion::resolve.
enum class KeepLinearisation { kNo, kYes };

/// Working memory of the recursion, sized once for a horizon (no allocation per call).
class RiccatiRecursion {
 public:
  explicit RiccatiRecursion(int steps = 0) { resize(steps); }
  void resize(int steps);
  int steps() const { return static_cast<int>(gains_.size()); }

  /// Runs the recursion around (states x_0..x_N, inputs u_0..u_{N−1}) with the problem's costs
  /// (`selection` chooses the terms; the command damping, if selected, is referenced to `data`'s
  /// u_ref). With kContinuous, x_{n+1} = F(x_n, u_n) is taken from `states` (a
  /// rollout); with kExact, F is evaluated. `regularisation` is added to the diagonal of
  /// R + B̄ᵀP̄B̄. Returns false if that matrix is not positive definite or a gain is not finite.
  /// With `keep` = kYes the linearised stages are kept (also after a failure) for resolve().
  bool run(const problems::BattingProblem& problem, const problems::ProblemData& data, const std::vector<State>& states,
           const std::vector<Input>& inputs, Linearisation linearisation, double regularisation,
           problems::CostSelection selection = {}, KeepLinearisation keep = KeepLinearisation::kNo);

  /// The backward pass of the last run() with `keep` = kYes again, with another regularisation:
  /// the same trajectory's linearisation is not recomputed (it is the expensive part). Gives the
  /// gains run() would give with this regularisation, to the bit. std::logic_error without a
  /// kept linearisation.
  bool resolve(double regularisation);

  /// K̄_n of the last successful run() or resolve() (a failed one leaves them unchanged).
  const std::vector<HomogeneousGain>& gains() const { return gains_; }

 private:
  /// One stage's linearised dynamics (A, B, c) and quadratised cost, in absolute coordinates.
  struct LinearisedStage {
    problems::StateMatrix a;
    problems::Model::InputMatrix b;
    State c;
    problems::CostExpansion expansion;
    State q_affine;  // q of Q̄ = [Q q; qᵀ ·]
    Input s_affine;  // s of S̄ = [S s]
  };
  static void lineariseStage(const problems::BattingProblem& problem, const problems::ProblemData& data,
                             const std::vector<State>& states, const std::vector<Input>& inputs, std::size_t i,
                             Linearisation linearisation, problems::CostSelection selection, LinearisedStage& stage);
  static bool backwardStep(const LinearisedStage& stage, double regularisation, problems::StateMatrix& p,
                           State& p_affine, HomogeneousGain& k);

  std::vector<HomogeneousGain> gains_;
  std::vector<HomogeneousGain> scratch_;  // the run in progress
  std::vector<LinearisedStage> kept_;     // run(…, kYes)'s stages for resolve()
  bool kept_valid_ = false;
  problems::StateMatrix terminal_p_ = problems::StateMatrix::Zero();
  State terminal_p_affine_ = State::Zero();
};

/// TVLQR: the feedback policy about a (locally optimal) trajectory. Gains from the exact
/// Jacobians of F and the problem's full cost (barriers and, referenced to `inputs`, the command
/// damping included), feedforward u_ff = inputs, reference x_ref = states. Returns false with
/// `policy` emptied and a reason in `failure` if the recursion fails or a gain is non-finite.
bool tvlqrPolicy(const problems::BattingProblem& problem, const std::vector<State>& states,
                 const std::vector<Input>& inputs, AffinePolicy& policy, std::string* failure = nullptr);

}  // namespace doggy::solvers
