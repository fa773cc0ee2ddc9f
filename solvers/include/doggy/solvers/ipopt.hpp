#pragma once
// Hard-constrained trajectory optimisation of the batting task with Ipopt (interior point,
// MUMPS), against which the thesis' soft-constrained TLOC is benchmarked.
//
// Transcription: direct multiple shooting on the same discrete model F the TLOC uses
// (MultipleShootingNlp, doggy/solvers/multiple_shooting_nlp.hpp): the states x_1..x_N and inputs
// u_0..u_{N−1} are variables, x_{n+1} = F(x_n, u_n) are equality constraints with the exact
// Jacobians of F, the joint range and |u_i| ≤ τ_lim (eq. (5.7)) are variable bounds (they replace
// the thesis' barriers of §5.4.2), and the hit is either the task cost of §5.4.1 ("ipopt") or the
// equalities f_kin(q_{n_d}) = p_d, f_vel(q_{n_d}, q̇_{n_d}) = v_d (eq. (3.1), (5.6); "ipopt-hit").
//
// Hessian (IpoptHessian): see docs/solvers.md, section "The Ipopt Hessian, measured".
//
// Warm start (warm_start.hpp): the policy given (rolled out from x_0 through F), otherwise an
// internal solve of `warm_start.solver` ("tloc-ls", 40 ms) on the same problem, or (none or
// failed) the zero-torque rollout. Only the primal point is passed (no multipliers); Ipopt moves it into the
// bounds. Why tloc-ls: on 100 random tasks (`doggy bench --random 100 --seed 2`) Ipopt converged
// on 97 from the thesis' "tloc" (whose four steps leave the joint range by up to 1.1 rad and
// τ_lim by 300 N m on such tasks: two Restoration_Failed, one iteration cap), on more from
// tloc-ls's answer, which is inside every limit (docs/benchmarks.md, `doggy bench`).
//
// Result: states and inputs are Ipopt's answer (a trajectory of F to constraint_tolerance); if
// Ipopt stopped early with larger defects, the rollout from x_0 of the TVLQR policy about its
// answer instead. The policy is TVLQR (tvlqr.hpp) about the reported trajectory. `cost` is the
// problem's full thesis cost (barriers included, the command damping referenced to the answer
// itself, i.e. zero) so that it compares across solvers; Ipopt's own objective (the smooth task
// costs) is lastReport().smooth_objective.

#include <chrono>
#include <memory>
#include <optional>
#include <string>

#include <Eigen/Core>

#include "doggy/solvers/multiple_shooting_nlp.hpp"
#include "doggy/solvers/solver.hpp"
#include "doggy/solvers/warm_start.hpp"

namespace doggy::solvers {

/// How Ipopt gets the Lagrangian Hessian (measured against each other in docs/solvers.md, "The
/// Ipopt Hessian, measured").
enum class IpoptHessian {
  kGaussNewton,                  ///< lxx, luu, lux of the costs (Gauss–Newton for the hit terms)
  kFiniteDifference,             ///< plus Σλᵀ∂²F (and the hit equalities' curvature) by differences
  kConvexifiedFiniteDifference,  ///< the same, each stage block clipped to positive semidefinite
  /// convexified until the iterate is nearly feasible (exact_hessian_violation), then the exact
  /// kFiniteDifference one — back to convexified for a step whenever Ipopt had to correct the
  /// inertia of the exact one
  kAdaptiveFiniteDifference,
  kLimitedMemory,                ///< Ipopt's `hessian_approximation limited-memory` (L-BFGS)
};
const char* toString(IpoptHessian hessian);

struct IpoptSettings {
  bool hit_as_equality = false;   ///< the hit as equalities instead of its cost
  IpoptHessian hessian = IpoptHessian::kAdaptiveFiniteDifference;
  /// The first this many iterations take the Gauss–Newton Hessian whatever `hessian` says
  /// (about half the cost of one with the curvature); ignored for kLimitedMemory. Ten: on the
  /// `doggy bench` default tasks the median solve took 0.66 s with them and 0.83 s without; on
  /// Table 5.1 alone none would be better (docs/performance.md, "Ipopt, profiled").
  int gauss_newton_iterations = 10;
  /// kAdaptiveFiniteDifference: the largest constraint violation (max |g|, state units) at
  /// which the exact Hessian is taken.
  double exact_hessian_violation = 1e-2;
  int max_iterations = 200;       ///< Ipopt `max_iter`
  double tolerance = 1e-6;        ///< Ipopt `tol` (scaled KKT error)
  /// Ipopt `constr_viol_tol` (also its acceptable level): the largest dynamics defect (state
  /// units) and hit error (m, m/s) a converged answer may keep.
  double constraint_tolerance = 1e-8;
  /// Wall-clock budget of a solve from its start, warm start and policy included; 0 = none.
  /// Ipopt is stopped between iterations as soon as one more iteration plus the TVLQR step
  /// (the durations last measured) would exceed it.
  double deadline_s = 0.0;
  /// Without a warm-start policy, the registered solver whose prediction starts Ipopt (default
  /// "tloc-ls"); none: the zero-torque rollout (also the fall-back if that solver fails).
  WarmStartSettings warm_start;
  /// Further Ipopt options, one "name value" per line as in an ipopt.opt file, applied after the
  /// solver's own (for studies; output options have no effect, Ipopt has no console here).
  /// setup() throws std::invalid_argument if Ipopt rejects one.
  std::string ipopt_options;
};

/// What the last solve did, beyond SolveResult.
struct IpoptReport {
  int ipopt_status = 0;              ///< Ipopt's ApplicationReturnStatus
  std::string ipopt_status_name;     ///< e.g. "Solve_Succeeded"
  std::string warm_start;            ///< "policy", the warm-start solver's name or "zero torques"
  double smooth_objective = 0.0;     ///< Ipopt's objective (the smooth task costs) at its answer
  double max_dynamics_defect = 0.0;  ///< max |x_{n+1} − F(x_n, u_n)| of Ipopt's answer
  Eigen::Vector3d hit_position_error_m = Eigen::Vector3d::Zero();    ///< of Ipopt's answer
  Eigen::Vector3d hit_velocity_error_mps = Eigen::Vector3d::Zero();  ///< of Ipopt's answer
  double warm_start_time_s = 0.0;
  double ipopt_time_s = 0.0;
  double policy_time_s = 0.0;        ///< TVLQR and the rollout
  // Where ipopt_time_s went (wall clock; docs/performance.md, "Ipopt, profiled"). The rest of
  // ipopt_time_s is Ipopt itself (its linear algebra outside MUMPS, the filter line search).
  double evaluation_time_s = 0.0;     ///< eval_f/grad_f/g/jac_g: F, its Jacobians, the costs
  double cost_hessian_time_s = 0.0;   ///< eval_h without the curvature: the cost terms' Hessian
  double curvature_time_s = 0.0;      ///< eval_h's constraint curvature (finite differences)
  double linear_solver_time_s = 0.0;  ///< MUMPS: the augmented system's analysis, factorisations, solves
  int curvature_evaluations = 0;      ///< eval_h calls that took the constraint curvature
};

class IpoptSolver final : public Solver {
 public:
  /// Throws std::invalid_argument for a non-positive iteration count or tolerance, a negative
  /// Gauss–Newton iteration count or exact_hessian_violation, a negative or non-finite deadline,
  /// or a warm-start solver that is unknown or Ipopt itself.
  explicit IpoptSolver(IpoptSettings settings = {});
  ~IpoptSolver() override;
  /// "ipopt" (hit as cost) or "ipopt-hit" (hit as equalities).
  std::string_view name() const override;
  const IpoptSettings& settings() const { return settings_; }
  const IpoptReport& lastReport() const { return report_; }

 private:
  struct Impl;
  void doSetup(const problems::BattingProblem& problem) override;
  void doSolve(const State& x0, const WarmStart& warm_start, SolveResult& result) override;
  // The sections of doSolve.
  /// The starting point into the NLP; false (result says why) if there is none.
  bool startingPoint(const State& x0, const WarmStart& warm_start, SolveResult& result);
  /// Ipopt from the starting point: status, iterations and cost per iteration into `result`.
  void runIpopt(std::optional<std::chrono::steady_clock::time_point> deadline, SolveResult& result);
  /// Ipopt's answer into the report and `result` (states, inputs, the early-stop message).
  void measureAnswer(SolveResult& result);
  /// The TVLQR policy about the answer (about its rollout if the answer has defects).
  void policyAboutAnswer(const State& x0, std::chrono::steady_clock::time_point ipopt_end, SolveResult& result);

  IpoptSettings settings_;
  IpoptReport report_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace doggy::solvers
