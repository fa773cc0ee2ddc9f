#pragma once
// The thesis' Task Level Optimal Controller (§5.2–5.3): an iterative LQR over the affine-extended
// linearisation x̄ = [x; 1].
//
// One iteration:
//   1. predict: roll the nonlinear discrete model forward from x_0 under u_n = K̄_n x̄_n (eq. (5.5));
//   2. linearise and discretise around the prediction: x_{n+1} ≈ A_n x_n + B_n u_n + c_n, i.e.
//      Ā_n = [A_n c_n; 0 1], B̄_n = [B_n; 0];
//   3. quadratise the costs at the prediction into Q̄_n, R_n, S̄_n
//      (ℓ ≈ ½ x̄ᵀQ̄x̄ + ½ uᵀRu + uᵀS̄x̄, the command damping referenced to the prediction);
//   4. backward Riccati recursion with the cross term: K̄_n = −(R + B̄ᵀP̄B̄)⁻¹(S̄ + B̄ᵀP̄Ā)
//      (eq. (5.4)), P̄_n = Q̄ + ĀᵀP̄Ā − K̄ᵀ(R + B̄ᵀP̄B̄)K̄.
//
// Modes:
//   kThesis    Pseudo Code 2: a fixed number of iterations (4), each a full step. Status
//              kMaxIterations. A diverging full step is caught and damped instead of replayed
//              (issue 15): when the full step's prediction is not finite, or its cost exceeds
//              divergence_ratio × the current cost, α is halved (the line search of kImproved)
//              until the prediction is finite and not worse than the current one; if no α down to
//              min_step is, the current prediction is kept and the iteration stops there. A
//              warm start whose rollout is not finite or costs more than divergence_ratio × the
//              passive motion's (u = 0) is replaced by the passive motion. A failed Riccati
//              recursion is retried with Levenberg–Marquardt regularisation
//              (μ = initial_regularisation, ×10 up to 1e6) before it fails the solve. All three act
//              only where the plain thesis iteration would fail or explode: ordinary solves are the
//              thesis' full steps, bit for bit.
//   kImproved  the same iteration with Levenberg–Marquardt regularisation of R + B̄ᵀP̄B̄, a
//              backtracking line search on the feedforward change (α = 1 is the thesis' full
//              step) accepted on sufficient cost decrease, and a convergence test on the relative
//              cost decrease. Status kConverged or kMaxIterations.

#include <limits>

#include "doggy/solvers/solver.hpp"
#include "doggy/solvers/tvlqr.hpp"

namespace doggy::solvers {

enum class TlocMode { kThesis, kImproved };

struct TlocSettings {
  TlocMode mode = TlocMode::kThesis;
  int iterations = 4;                     ///< thesis: 4; improved: the maximum
  Linearisation linearisation = Linearisation::kContinuous;
  double relative_tolerance = 1e-4;       ///< improved: stop when the cost falls by less
  double initial_regularisation = 1e-6;   ///< improved: μ added to R + B̄ᵀP̄B̄ (N m)⁻²
  double min_step = 1.0 / 64.0;           ///< smallest line-search step (thesis: of the damped step)
  /// Thesis mode: catch a diverging full step and damp it (see kThesis) instead of failing.
  bool damp_divergence = true;
  /// Thesis mode: a full step whose cost exceeds this multiple of the current cost counts as
  /// diverging. Infinity: only a non-finite prediction does.
  double divergence_ratio = 1e6;
  /// Whether the iteration carries the thesis' command damping δ‖u − u_prev‖² (§5.4). The
  /// improved mode steers its steps by line search and regularisation instead: the damping would
  /// only cap every step's length (δ = 1 against w_u = 1e-3), so it is off there by default.
  bool command_damping = true;
};

class TlocSolver final : public Solver {
 public:
  explicit TlocSolver(TlocSettings settings = {});
  std::string_view name() const override;
  const TlocSettings& settings() const { return settings_; }

 private:
  void doSetup(const problems::BattingProblem& problem) override;
  void doSolve(const State& x0, const WarmStart& warm_start, SolveResult& result) override;
  problems::CostSelection costSelection() const;

  /// Rolls out u_n = u_p,n + α (K̄_n x̄_p,n − u_p,n) + K_n (x_n − x_p,n) from x0 into the
  /// candidate buffers; α = 1 is u_n = K̄_n x̄_n. Returns the cost, or NaN if non-finite. (The
  /// line search's law about the prediction, with the cost summed on the way: not the policy
  /// rollout of rollout.hpp.) A candidate whose cost so far exceeds `reject_above` is rejected
  /// whatever its rest: the rollout stops there and returns that partial cost (finite, above
  /// the bound; the candidate buffers are then incomplete, which no caller reads).
  double rollout(const State& x0, double step,
                 double reject_above = std::numeric_limits<double>::infinity());

  // One iteration of doSolve: steps 2–4 and the step onto the new prediction (with the line
  // search in the improved mode).
  struct Iteration {
    double regularisation = 0.0;  // μ (improved mode)
    double cost = 0.0;            // of the accepted prediction
  };
  enum class StepOutcome { kContinue, kConverged, kFailed, kStalled };
  StepOutcome step(const State& x0, Iteration& state, SolveResult& result);
  /// Thesis mode, where the full step diverged: the damped step (see kThesis). Returns the
  /// accepted cost in new_cost and the step length, or false to keep the current prediction.
  bool dampDivergingStep(const State& x0, double current_cost, double& step_length, double& new_cost);
  /// The accepted prediction and the policy about it into `result`.
  void finalise(double cost, SolveResult& result);

  TlocSettings settings_;
  int steps_ = 0;
  std::vector<State> states_, candidate_states_;
  std::vector<Input> inputs_, candidate_inputs_;
  RiccatiRecursion riccati_;  // steps 2–4, shared with TVLQR
  bool linearisation_kept_ = false;  // riccati_ holds the linearisation about states_/inputs_
  problems::ProblemData data_;  // the command damping's reference: this iteration's prediction
};

}  // namespace doggy::solvers
