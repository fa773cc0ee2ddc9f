#pragma once
// The registered solvers, described once: one row per name with its factory, a one-line
// description and its traits. makeSolver, registeredSolverNames, the --solver help, the solver
// table of docs/solvers.md, the conformance test (which checks each solver against what its
// traits promise) and the bench scheduler (which lets non-reentrant solvers take turns) all read
// this table. Adding a solver is its folder, its test and one row in solver_registry.cpp (see
// docs/architecture.md, "Adding a solver").

#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "doggy/solvers/solver.hpp"

namespace doggy::solvers {

/// What a solver promises; the conformance test checks each promise.
struct SolverTraits {
  /// The joint range and |u_i| ≤ τ_lim (eq. (5.7)) are hard constraints: the prediction keeps
  /// them (else they are soft, barrier costs of §5.4.2).
  bool hard_limits = false;
  /// The hit f_kin(q(t_d)) = p_d, f_vel = v_d is an equality constraint: the prediction meets it
  /// (else it is the task cost of §5.4.1).
  bool hit_as_equality = false;
  /// The inputs are interpolated torque knots, a subset of the per-sample inputs the others
  /// choose from: such a solver may come close to their optimum but not reach it.
  bool knot_parameterised = false;
  /// Solves may run side by side in threads of one process (each solver object its own, the
  /// problem shared). Ipopt's MUMPS is not thread-safe: its solves take a process-wide lock, and
  /// a caller that runs evaluations in parallel lets them take turns to keep the wait out of
  /// the measured solve times.
  bool reentrant = true;
  /// SolverOverrides::iterations applies (else the override is refused).
  bool has_iteration_count = true;
  /// SolverOverrides::deadline_s applies: the solver stops at a wall-clock budget with its best
  /// answer so far (else the override is refused).
  bool has_deadline = false;
  /// The work of a solve is bounded in advance (a fixed iteration count, no convergence test; a
  /// damped step at most min_step's halvings more), and that work fits the 20 ms camera period
  /// of MPC on the 2-core machine. The conformance test
  /// checks the first; `doggy_benchmarks --benchmark_filter=Tloc` measures the second
  /// (docs/benchmarks.md).
  bool real_time = false;

  bool operator==(const SolverTraits&) const = default;
};

/// Builds a solver with the row's settings and the caller's overrides. The registry has already
/// checked the overrides against the traits (a positive iteration count, and only for a solver
/// that has one).
using SolverFactory = std::function<std::unique_ptr<Solver>(const SolverOverrides& overrides)>;

struct SolverEntry {
  std::string name;         ///< as on the command line, e.g. "tloc-ls"
  std::string description;  ///< one line, for the --solver help and the solver table
  SolverTraits traits;
  SolverFactory factory;
  /// Without an iteration count: why, for the error message (e.g. "it counts objective evaluations").
  std::string no_iteration_count_reason;
};

/// A table of solvers. The registered one is solverRegistry(); a test builds its own from rows
/// (the registered ones plus one) to show that a row is all a new solver needs.
class SolverRegistry {
 public:
  /// Throws std::invalid_argument for an empty or duplicate name or a row without a factory.
  explicit SolverRegistry(std::vector<SolverEntry> rows);

  const std::vector<SolverEntry>& rows() const { return rows_; }
  /// The row of `name`, or nullptr.
  const SolverEntry* find(std::string_view name) const;
  /// Throws std::invalid_argument for an unknown name or an override the solver does not have.
  std::unique_ptr<Solver> make(std::string_view name, const SolverOverrides& overrides = {}) const;
  std::vector<std::string> names() const;
  /// "tloc (…), tloc-ls (…), …; <the solvers that are not real time> take … per solve": the
  /// body of a --solver option's help (the caller adds "solver: " and its default).
  std::string helpText() const;
  /// The Markdown table of the names, descriptions and traits (docs/solvers.md embeds it between
  /// <!-- solver-table:begin --> and <!-- solver-table:end -->).
  std::string markdownTable() const;

 private:
  std::vector<SolverEntry> rows_;
};

/// The registered solvers.
const SolverRegistry& solverRegistry();
/// The registered row of `name`, or nullptr.
const SolverEntry* findSolver(std::string_view name);
/// solverRegistry().helpText() and .markdownTable().
std::string solverHelpText();
std::string solverMarkdownTable();
// makeSolver and registeredSolverNames (solver.hpp) read solverRegistry() too.

}  // namespace doggy::solvers
