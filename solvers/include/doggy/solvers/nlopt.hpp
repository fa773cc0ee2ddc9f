#pragma once
// The batting task (thesis §5.4) as a hard-constrained NLP for NLopt: single shooting over
// piecewise-linear torque knots.
//
// Decision variables: torque knots z_k ∈ ℝ³ at t_k = k h, k = 0..K−1 (h = knot_spacing_s; K the
// fewest knots whose span covers the last input sample, 51 for h = 20 ms over 1 s). The input at
// sample n is the linear interpolation u_n = (1 − w_n) z_{k_n} + w_n z_{k_n+1} (w_n ∈ [0, 1]), and
// the states are the rollout x_{n+1} = F(x_n, u_n) of the controller's discrete model (the one the
// TLOC uses). Because u_n is a convex combination of two knots, the bounds |z_k,i| ≤ τ_lim
// (eq. (5.7)) give |u_n,i| ≤ τ_lim at every sample exactly: the torque limit is a plain bound.
//
// Objective: the smooth task costs of §5.4 (hit, return, torque, vibration and the terminal
// cost; BattingProblem with CostSelection::smoothTask), the barriers replaced by constraints and
// the command damping dropped. Its gradient is exact, by the adjoint through the rollout:
// λ_N = ∂ℓ_N/∂x_N, ∂J/∂u_n = ∂ℓ_n/∂u_n + B_nᵀλ_{n+1}, λ_n = ∂ℓ_n/∂x_n + A_nᵀλ_{n+1}, with A_n, B_n the
// exact Jacobians of F; the knot gradient collects ∂J/∂u_n with the interpolation weights.
//
// Constraints (gradients exact, by the forward sensitivities S_{n+1} = A_n S_n + B_n ∂u_n/∂z):
//  - joint limits q_lower ≤ q_n ≤ q_upper, in the normalised form ±(q_i − q_c,i)/q_half,i − 1 ≤ 0,
//    imposed as JointLimitConstraints says (default: one Kreisselmeier–Steinhauser smooth max per
//    joint and knot interval, which bounds the true maximum from above, so satisfying it satisfies
//    the limit at every sample of the interval);
//  - with hit_as_equality, the hit f_kin(q_{n_d}) = p_d, J(q_{n_d}) q̇_{n_d} = v_d (eq. (3.1),
//    (5.6)) at n_d = problem.hitStep() as its 4 independent equalities, the components tangent to
//    the head sphere at p_d (the head cannot leave the sphere, so the six are rank-deficient; see
//    nlopt_solver.cpp), and the hit terms leave the objective.
//
// Scaling: the variables NLopt sees are z / τ_lim ∈ [−1, 1]; the objective is divided by its
// value at the starting knots, floored at 1 (the hit weight w_p = 10⁷ m⁻² makes raw values span
// 10⁰…10⁷).
//
// The answer is handed to the shared TVLQR step (tvlqr.hpp) for the feedback policy, so it feeds
// the same exporter as the TLOC's.
//
// SolveResult: `iterations` counts objective evaluations (NLopt's count, the one max_evaluations
// limits; SLSQP's major iterations are report().gradient_evaluations); `cost_per_iteration` holds
// the full thesis cost at every evaluation, line-search trials included, so it need not fall
// monotonically; `cost` is problem.totalCost of the answer (barriers included), so it compares
// with the other solvers' although NLopt minimised the smooth part only.
//
// Statuses: NLopt's SUCCESS/FTOL/XTOL → kConverged, unless the answer exceeds a joint limit (at any
// sample) or a hit equality by more than its tolerance → kInfeasible with the figures in
// `message`; MAXEVAL → kMaxIterations, MAXTIME → kDeadline (a violation is then named in
// `message`); ROUNDOFF_LIMITED, FAILURE, exceptions and non-finite rollouts → kNumericalFailure
// with NLopt's reason.

#include <memory>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "doggy/solvers/solver.hpp"
#include "doggy/solvers/warm_start.hpp"

namespace doggy::solvers {

/// NLopt's gradient-based local algorithm.
enum class NloptAlgorithm {
  kSlsqp,  ///< NLOPT_LD_SLSQP: sequential quadratic programming (Kraft); equalities and inequalities
  kMma,    ///< NLOPT_LD_MMA: Svanberg's method of moving asymptotes; inequalities only
};

/// How the joint limits enter the NLP. Measured on the redundancy task (p_d 50° off vertical; the
/// roll runs into its 35° limit), 1 s, 51 knots: the interval smooth max converged in 189
/// evaluations, 1.7 s, objective 2704.8, every sample inside; every sample in 159 evaluations but
/// 3.0 s (SLSQP's dense subproblem carries 1500 rows), 2709.9, within 7.6e-6 rad; at the knots in
/// 180 evaluations, 2.0 s, 2702.0, but 3.4e-4 rad beyond the limit between knots (kInfeasible).
enum class JointLimitConstraints {
  /// One constraint per joint and knot interval: the Kreisselmeier–Steinhauser smooth max
  /// KS_ρ(v) = max v + ln Σ exp(ρ(v_j − max v)) / ρ over both sides and every sample of the
  /// interval (3 (K − 1) constraints). KS ≥ max, so it is conservative by at most ln(2m)/ρ.
  kIntervalSmoothMax,
  /// Both limits of every joint at every sample x_1..x_N (6 N constraints, 1500 for 1 s).
  kEverySample,
  /// Both limits at the samples nearest the knot times only (6 (K − 1) constraints); nothing
  /// guards the samples between knots, so the answer can violate the limit there.
  kAtKnots,
};

struct NloptSettings {
  NloptAlgorithm algorithm = NloptAlgorithm::kSlsqp;
  /// h, at least the sample time T_s; one camera period by default. On the Table 5.1 task 40 ms
  /// ended at objective 869.3 (0.8 s), 20 ms at 862.6 (2 s), 10 ms at 859.9 (13 s: SLSQP's dense
  /// subproblem grows with the cube of the knot count).
  double knot_spacing_s = 0.02;
  bool hit_as_equality = false;      ///< the hit as equality constraints (SLSQP only)
  JointLimitConstraints joint_limits = JointLimitConstraints::kIntervalSmoothMax;
  /// ρ of the smooth max over the normalised joint coordinate (1 = the half range). The smooth
  /// max exceeds the true one by at most ln(2m)/ρ (m samples per interval): 1000 keeps the
  /// roll 0.0006 rad inside its limit where it binds; 300 cost 0.003 rad and 0.26 % in objective.
  double smooth_max_sharpness = 1000.0;
  /// NLopt's feasibility tolerance on the joint limits; the answer is checked against it at
  /// every sample afterwards.
  double joint_limit_tolerance_rad = 1e-4;
  /// With hit_as_equality: |f_kin − p_d| per tangent direction.
  double hit_position_tolerance_m = 1e-5;
  /// With hit_as_equality: |f_vel − v_d| per tangent direction.
  double hit_velocity_tolerance_mps = 1e-4;
  /// NLopt's ftol_rel: stop when an iteration changes the objective by less (relative). On the
  /// Table 5.1 task 1e-4 stopped 0.9 % above the optimum, 1e-5 0.02 % (218 evaluations), 1e-8
  /// 302 evaluations for the last 0.02 %.
  double relative_tolerance = 1e-5;
  int max_evaluations = 600;         ///< objective evaluations (NLopt's maxeval)
  /// Wall-clock limit of the whole solve, warm start included (0 = none). Reached → kDeadline.
  double deadline_s = 0.0;
  /// Where the starting knots come from when the caller gives no warm-start policy: the knots
  /// fitted to a solve of this registered solver (warm_start.hpp), or zero knots. Measured on the
  /// Table 5.1 task (1 s, 51 knots): from "tloc-ls" (the default, about 0.1–0.2 s) 218
  /// evaluations to objective 862.6; from "tloc" 349 evaluations to 864.3 (its four full steps
  /// end at |u| up to 55 N m, twice τ_lim, and the clipped knots start at 6·10⁵); from zero knots
  /// 508 evaluations to 868.8. On the redundancy task (roll at its limit) "tloc" ran into the
  /// 600-evaluation budget at 5629, "tloc-ls" converged to 2705.
  WarmStartSettings warm_start;
};

/// Empty if the settings are usable, else one line naming the offending field.
std::string validateNloptSettings(const NloptSettings& settings);

/// What one NLopt solve did, beyond SolveResult.
struct NloptReport {
  std::string nlopt_result;           ///< NLopt's result code, or the exception it raised
  int evaluations = 0;                ///< objective evaluations (= SolveResult::iterations)
  int gradient_evaluations = 0;       ///< SLSQP: one per major iteration (plus the start)
  /// Restarts from an answer NLopt stopped at, at its tolerance but infeasible (at most 2).
  int infeasible_restarts = 0;
  std::string warm_start;             ///< where the starting knots came from
  double warm_start_time_s = 0.0;
  double start_objective = 0.0;       ///< smooth task cost at the starting knots
  double final_objective = 0.0;       ///< smooth task cost at the answer
  double start_cost = 0.0;            ///< full thesis cost of the starting knots' rollout
  /// f_kin(q_{n_d}) − p_d and f_vel − v_d of the answer (zero when waiting).
  Eigen::Vector3d hit_position_error_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d hit_velocity_error_mps = Eigen::Vector3d::Zero();
};

class NloptSolver final : public Solver {
 public:
  /// Throws std::invalid_argument with validateNloptSettings' message for bad settings.
  explicit NloptSolver(NloptSettings settings = {});
  ~NloptSolver() override;
  /// "nlopt", or "nlopt-hit" with the hit as equalities.
  std::string_view name() const override;
  const NloptSettings& settings() const { return settings_; }
  /// The last solve's details.
  const NloptReport& report() const { return report_; }

  // The NLP itself, after setup(), in physical units (knots in N m, stacked z_0..z_{K−1}): for
  // tests and for anyone who wants to drive another optimiser over the same formulation.
  int knotCount() const { return knots_; }
  int jointConstraintCount() const { return static_cast<int>(groups_.size()); }
  int hitConstraintCount() const { return hit_constraints_ ? 4 : 0; }
  /// u_0..u_{N−1} of the knots.
  std::vector<Input> interpolate(const Eigen::VectorXd& knots_Nm) const;
  /// The least-squares knots of given inputs u_0..u_{N−1} (not clipped to τ_lim).
  Eigen::VectorXd fitKnots(const std::vector<Input>& inputs) const;
  /// The smooth task cost of the rollout from x0 and its exact gradient (if `gradient`).
  double objective(const State& x0, const Eigen::VectorXd& knots_Nm, Eigen::VectorXd* gradient);
  /// The joint-limit constraint values (≤ 0 feasible, normalised) and their Jacobian.
  Eigen::VectorXd jointLimitConstraints(const State& x0, const Eigen::VectorXd& knots_Nm, Eigen::MatrixXd* jacobian);
  /// The hit equalities [T_dᵀ(f_kin − p_d) (m); T_dᵀ(f_vel − v_d) (m/s)] and their Jacobian;
  /// empty without them.
  Eigen::VectorXd hitConstraints(const State& x0, const Eigen::VectorXd& knots_Nm, Eigen::MatrixXd* jacobian);

 private:
  /// One joint-limit constraint: the smooth max of ±(q_joint − q_c)/q_half − 1 over the states
  /// first..last; side +1 upper only, −1 lower only, 0 both.
  struct ConstraintGroup {
    int joint = 0;
    int first_state = 1;
    int last_state = 1;
    int side = 0;
  };
  struct NloptCallbacks;  // the C callbacks NLopt calls (nlopt_solver.cpp)

  void doSetup(const problems::BattingProblem& problem) override;
  void doSolve(const State& x0, const WarmStart& warm_start, SolveResult& result) override;
  // The sections of doSetup.
  void layOutKnots(const problems::BattingProblem& problem);
  void setUpLimitsAndHit(const problems::BattingProblem& problem);
  void groupJointConstraints(double sample_time_s);
  void allocateWorkspace();
  // The sections of doSolve.
  struct NloptRun;  // what one NLopt run returned (nlopt_solver.cpp)
  /// NLopt from the scaled starting point y (overwritten with its answer).
  NloptRun runNlopt(std::vector<double>& y, double scale, double remaining_s, double relative_tolerance,
                    SolveResult& result);
  /// NLopt, restarted from its answer while it stopped at its tolerance at an infeasible point.
  NloptRun runNloptUntilFeasible(const State& x0, std::vector<double>& y, double scale,
                                 const std::function<double()>& remaining_s, SolveResult& result);
  /// The answer's knots from NLopt's scaled y (clamped to the bounds).
  Eigen::VectorXd knotsOf(const std::vector<double>& y) const;
  /// The head's errors at the hit step of the last evaluated rollout into report_.
  void measureHit();
  /// Why the last evaluated rollout is infeasible (joint range or the hit equalities), or empty.
  std::string infeasibility() const;
  /// The status of a finite answer from NLopt's outcome and the answer's own feasibility.
  void judgeAnswer(const NloptRun& run, SolveResult& result);

  /// Rolls out the knots (cached: repeated calls at the same point do nothing). False if the
  /// rollout is not finite.
  bool evaluate(const State& x0, const double* knots_Nm);
  void ensureJacobians();
  void ensureSensitivities();
  void objectiveGradient(double* gradient_per_Nm);
  void jointValues(double* values, double* jacobian_per_Nm);
  void hitValues(double* values, double* jacobian_per_Nm);
  /// Starting knots: from the caller's policy, else per settings_.warm_start (warm_start.hpp).
  void startingKnots(const State& x0, const WarmStart& warm_start, Eigen::VectorXd& knots_Nm);

  NloptSettings settings_;
  std::string name_;
  NloptReport report_;

  // Set up by doSetup().
  int steps_ = 0, knots_ = 0, hit_step_ = -1;
  double torque_limit_Nm_ = 0.0;
  bool hit_constraints_ = false;
  problems::CostSelection objective_terms_;
  std::vector<int> knot_index_;   // k_n
  std::vector<double> weight_;    // w_n
  std::vector<ConstraintGroup> groups_;
  Eigen::Matrix<double, 3, 2> hit_tangent_ = Eigen::Matrix<double, 3, 2>::Zero();  // T_d
  Eigen::Vector3d joint_centre_rad_ = Eigen::Vector3d::Zero(), joint_half_range_rad_ = Eigen::Vector3d::Ones();
  Eigen::MatrixXd fit_projection_;  // (WᵀW)⁻¹Wᵀ, W the N × K interpolation matrix
  WarmStartChain warm_start_;
  problems::ProblemData answer_data_;  // the command damping referenced to the answer (zero)

  // The evaluation cache.
  State x0_ = State::Zero();
  Eigen::VectorXd cached_knots_;
  Eigen::VectorXd scratch_knots_, start_knots_;
  bool values_valid_ = false, jacobians_valid_ = false, sensitivities_valid_ = false, rollout_finite_ = false;
  double objective_value_ = 0.0, full_cost_ = 0.0;
  std::vector<State> states_;
  std::vector<Input> inputs_;
  std::vector<problems::StateMatrix> a_;
  std::vector<problems::Model::InputMatrix> b_;
  Eigen::MatrixXd sensitivity_, next_sensitivity_;  // S_n, 12 × 3K
  Eigen::MatrixXd joint_sensitivity_;               // ∂q_n/∂z, rows 3n..3n+2
  Eigen::MatrixXd hit_sensitivity_;                 // S_{n_d}

  // Per solve.
  std::vector<double>* cost_log_ = nullptr;  // SolveResult::cost_per_iteration while NLopt runs
};

}  // namespace doggy::solvers
