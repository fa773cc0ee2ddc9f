#pragma once
// The solver interface (Drake pattern): a public non-virtual setup()/solve() pair that does the
// shared checks and the timing, and private per-solver hooks. setup() allocates; solve() reuses.
// Numerical outcomes are a status, never an exception; programming errors (solve before setup,
// wrong sizes) throw std::logic_error. A policy with a non-finite entry is never handed on: the
// result then carries a failure status and an empty policy.

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "doggy/problems/batting_problem.hpp"
#include "doggy/solvers/affine_policy.hpp"

namespace doggy::solvers {

enum class SolveStatus {
  kConverged,         ///< the solver's convergence test passed
  kMaxIterations,     ///< the iteration budget ran out (the thesis' fixed count ends here)
  kInfeasible,        ///< no feasible point (hard-constrained solvers)
  kNumericalFailure,  ///< non-finite values, a diverging iteration or a failed factorisation
  kDeadline,          ///< the wall-clock deadline ended the solve
  kInvalidInput,      ///< e.g. a non-finite initial state
};
const char* toString(SolveStatus status);
/// Whether a result with this status carries a usable policy.
bool hasPolicy(SolveStatus status);

struct SolveResult {
  SolveStatus status = SolveStatus::kInvalidInput;
  std::string message;               ///< detail for the non-success statuses
  std::vector<State> states;         ///< predicted x_0..x_N
  std::vector<Input> inputs;         ///< predicted u_0..u_{N−1}
  AffinePolicy policy;               ///< empty unless hasPolicy(status)
  int iterations = 0;
  /// tloc (thesis mode): iterations whose diverging full step was caught and damped.
  int damped_steps = 0;
  /// tloc (thesis mode): 1 when the warm start diverged and the solve began from u = 0.
  int refused_warm_starts = 0;
  std::vector<double> cost_per_iteration;  ///< cost of the trajectory after each iteration
  double cost = 0.0;                       ///< cost of the predicted trajectory
  double solve_time_s = 0.0;
  double max_joint_limit_violation_rad = 0.0;  ///< of the prediction, beyond the joint limits
  double max_torque_violation_Nm = 0.0;        ///< of the prediction, beyond τ_lim
};

/// A starting guess: the previous policy (already shifted to the new start, Pseudo Code 1
/// line 7); solvers that roll out a policy use it from the new initial state.
struct WarmStart {
  const AffinePolicy* policy = nullptr;
};

class Solver {
 public:
  virtual ~Solver() = default;
  Solver(const Solver&) = delete;
  Solver& operator=(const Solver&) = delete;

  virtual std::string_view name() const = 0;

  /// Binds the problem (which must outlive the solve calls) and allocates the workspace. The
  /// problem is only read: the per-solve data (the command-damping references, ProblemData) lives
  /// in the solver, so one problem may serve several solvers, in turn or (reentrant ones) in
  /// parallel threads.
  void setup(const problems::BattingProblem& problem);
  void setup(problems::BattingProblem&&) = delete;  // the problem must outlive the solves
  /// Solves from x0. The returned reference stays valid until the next solve() or setup().
  const SolveResult& solve(const State& x0, const WarmStart& warm_start = {});

 protected:
  Solver() = default;
  const problems::BattingProblem& problem() const { return *problem_; }

 private:
  virtual void doSetup(const problems::BattingProblem& problem) = 0;
  /// Fills status, states, inputs, policy, iterations and cost_per_iteration.
  virtual void doSolve(const State& x0, const WarmStart& warm_start, SolveResult& result) = 0;

  const problems::BattingProblem* problem_ = nullptr;
  SolveResult result_;
};

/// Settings a caller may change on a registered solver (a sweep varies them); empty keeps the
/// registered solver's own.
struct SolverOverrides {
  /// The iteration count: tloc's fixed number of full steps (thesis: 4), tloc-ls's and
  /// ipopt/ipopt-hit's maximum. A solver without one (SolverTraits::has_iteration_count: nlopt and
  /// nlopt-hit count objective evaluations) refuses it (std::invalid_argument). Must be positive.
  std::optional<int> iterations;
  /// A wall-clock budget per solve, s: a solver with one (SolverTraits::has_deadline: ipopt,
  /// nlopt and their -hit variants) stops at it with status kDeadline and its best answer so far;
  /// the others refuse it (std::invalid_argument). Must be positive and finite.
  std::optional<double> deadline_s;

  bool operator==(const SolverOverrides&) const = default;
};

/// A registered solver by name, and the names, from the one table of solvers
/// (solver_registry.hpp, which also has each solver's traits). Throws std::invalid_argument for
/// an unknown name or an override the solver does not have.
std::unique_ptr<Solver> makeSolver(std::string_view name, const SolverOverrides& overrides = {});
std::vector<std::string> registeredSolverNames();

/// Largest joint-limit and torque-limit excess of a trajectory (0 when inside).
void measureViolations(const problems::HardConstraints& limits, const std::vector<State>& states,
                       const std::vector<Input>& inputs, double& joint_violation_rad, double& torque_violation_Nm);

}  // namespace doggy::solvers
