#pragma once
// The batting problem (thesis §5.4) transcribed by direct multiple shooting on the controller's
// discrete model F — the same F, horizon and smooth costs the TLOC iterates on — as a sparse NLP
//
//   min   Σ_{n=0}^{N−1} ℓ_n(x_n, u_n) + ℓ_N(x_N)                       (eq. (5.1), discretised)
//   s.t.  x_{n+1} − F(x_n, u_n) = 0,                n = 0..N−1      (x_0 fixed, not a variable)
//         f_kin(q_{n_d}) − p_d = 0, f_vel(q_{n_d}, q̇_{n_d}) − v_d = 0   (eq. (3.1), (5.6); only
//                                                    with the hit as equalities)
//         q_lower ≤ q_n ≤ q_upper,  |u_n,i| ≤ τ_lim                  (eq. (5.7); variable bounds)
//
// with ℓ the smooth task costs (CostSelection::smoothTask): the bounds replace the barriers and
// the command damping, a property of the TLOC iteration, is left out.
//
// Variables, in time order so the KKT matrix is banded:
//   z = (u_0, x_1, u_1, x_2, …, u_{N−1}, x_N),  N·(12 + 3) entries.
// Constraint rows: 12 per step (g_n = x_{n+1} − F(x_n, u_n)), then the 6 hit rows.
// The constraint Jacobian is exact (stepWithJacobians: the chain rule through every RK4 stage,
// the head Jacobian and ∂f_vel/∂q of the chain). The Lagrangian Hessian is block diagonal per
// stage (every cost and constraint couples only x_n with u_n):
//   kGaussNewton       the cost Hessian lxx, luu, lux (Gauss–Newton for the hit terms); the
//                      constraint curvature is neglected, as acados' GAUSS_NEWTON does.
//   kFiniteDifference  the cost Hessian plus the constraint curvature Σ λᵀ∂²F by forward
//                      differences of the exact gradient ∇(λᵀF) = (Aᵀλ, Bᵀλ) (F has no analytic
//                      second derivatives; 16 gradients per stage). Each gradient is one reverse
//                      (adjoint) sweep through F's RK4 stages — the stage Jacobians of f and
//                      vector products, about a third of stepWithJacobians, which carries all 15
//                      directions forward (docs/performance.md, "Ipopt, profiled"); with the pwm
//                      held (the back EMF's stage torque is DiscreteModel's own) the gradients
//                      come from stepWithJacobians instead. And
//                      with the hit as equalities μᵀ∂²f_kin + μᵀ∂²f_vel by central differences
//                      of the chain's Jacobians.
//   kConvexifiedFiniteDifference
//                      the same, each stage block projected onto the positive semidefinite
//                      cone (negative eigenvalues clipped to zero).
//
// The class knows nothing of Ipopt (raw arrays in the triplet layout every sparse NLP solver
// takes), so it is tested on its own. Evaluations are taken at the point set by setPoint() and
// cached until the next one; nothing allocates after construction.

#include <vector>

#include <Eigen/Core>

#include "doggy/problems/batting_problem.hpp"
#include "doggy/solvers/affine_policy.hpp"

namespace doggy::solvers {

/// How the Lagrangian Hessian is formed (see the file comment).
enum class ShootingHessian { kGaussNewton, kFiniteDifference, kConvexifiedFiniteDifference };

class MultipleShootingNlp {
 public:
  static constexpr int kX = problems::Model::kStates;
  static constexpr int kU = problems::Model::kInputs;
  static constexpr int kHitRows = 6;

  /// `problem` must outlive the NLP. With `hit_as_equality` (ignored for a waiting task) the hit
  /// is the 6 equality rows and its cost terms are left out of the objective.
  MultipleShootingNlp(const problems::BattingProblem& problem, bool hit_as_equality);

  int steps() const { return steps_; }
  bool hitAsEquality() const { return hit_as_equality_; }
  problems::CostSelection costSelection() const { return problems::CostSelection::smoothTask(!hit_as_equality_); }
  int variableCount() const { return steps_ * (kX + kU); }
  int constraintCount() const { return kX * steps_ + (hit_as_equality_ ? kHitRows : 0); }
  int jacobianNonZeros() const;
  int hessianNonZeros() const;
  /// Offset of u_n (n = 0..N−1) and of x_n (n = 1..N) in z.
  int inputOffset(int n) const { return n == 0 ? 0 : stateOffset(n) + kX; }
  int stateOffset(int n) const { return kU + (n - 1) * (kX + kU); }

  /// The fixed x_0 of the next evaluations.
  void setInitialState(const State& x0);
  const State& initialState() const { return x0_; }

  /// Joint-position and torque bounds; the other entries are ±`infinity`.
  void variableBounds(double* lower, double* upper, double infinity) const;
  /// g_L = g_U = 0 (every constraint is an equality).
  void constraintBounds(double* lower, double* upper) const;

  /// z from a trajectory x_0..x_N, u_0..u_{N−1} (x_0 is not stored).
  void pack(const std::vector<State>& states, const std::vector<Input>& inputs, double* z) const;
  /// The trajectory of z, with x_0 = initialState() in front (`states` and `inputs` are resized).
  void unpack(const double* z, std::vector<State>& states, std::vector<Input>& inputs) const;

  /// The point of the evaluations below; clears the caches.
  void setPoint(const double* z);
  const std::vector<State>& states() const { return states_; }
  const std::vector<Input>& inputs() const { return inputs_; }

  /// The smooth objective at the point (NaN if non-finite).
  double objective() const;
  /// ∇f into `gradient` (variableCount() entries). False if non-finite.
  bool objectiveGradient(double* gradient);
  /// g(z) into `g` (constraintCount() entries). False if F is non-finite.
  bool constraints(double* g);
  /// Triplet structure of ∂g/∂z (jacobianNonZeros() entries, 0-based).
  void jacobianStructure(int* rows, int* cols) const;
  bool jacobianValues(double* values);
  /// Triplet structure of the lower triangle of the Lagrangian Hessian (hessianNonZeros()).
  void hessianStructure(int* rows, int* cols) const;
  /// σ ∇²f + Σ λ_i ∇²g_i (Ipopt's sign convention) as `mode` forms it; `multipliers` may be null
  /// for kGaussNewton. False if non-finite.
  bool hessianValues(ShootingHessian mode, double objective_factor, const double* multipliers, double* values);

  /// ∇_(x, u) (λᵀF) at (x, u) as the curvature takes it (exposed for its test against
  /// stepWithJacobians).
  Eigen::Matrix<double, kX + kU, 1> dynamicsGradientAt(const State& x, const Input& u, const State& lambda) const {
    return dynamicsGradient(x, u, lambda);
  }

  /// Wall time spent in hessianValues' constraint curvature (the finite differences and the
  /// convexification) since the last resetCurvatureTime(): the profile of docs/performance.md.
  double curvatureTime_s() const { return curvature_time_s_; }
  void resetCurvatureTime() { curvature_time_s_ = 0.0; }

  /// max |x_{n+1} − F(x_n, u_n)| over the horizon at the point.
  double maxDynamicsDefect();
  /// f_kin(q_{n_d}) − p_d, m, and f_vel − v_d, m/s, at the point (zero for a waiting task).
  Eigen::Vector3d hitPositionError_m() const;
  Eigen::Vector3d hitVelocityError_mps() const;

 private:
  using StageGradient = Eigen::Matrix<double, kX + kU, 1>;
  using StageHessian = Eigen::Matrix<double, kX + kU, kX + kU>;

  void ensureSteps();
  void ensureJacobians();
  void ensureExpansions();
  /// ∇²(λᵀF) at (x_n, u_n) by forward differences of (Aᵀλ, Bᵀλ); `first` = 0 for all 15
  /// directions, 12 for the inputs only (n = 0, x_0 is fixed).
  StageHessian dynamicsCurvature(int n, const State& lambda, int first) const;
  /// ∇_(x, u) (λᵀF(x, u)): by the adjoint sweep where the torque is held, else from
  /// stepWithJacobians.
  StageGradient dynamicsGradient(const State& x, const Input& u, const State& lambda) const;
  /// The adjoint sweep: F's RK4 stages forward (rk4::step, recording the Jacobians of f at each
  /// stage argument), then the transposed stage recursion backward.
  StageGradient adjointGradient(const State& x, const Input& u, const State& lambda) const;
  /// ∇²_{(q, q̇)}(μ_pᵀ f_kin + μ_vᵀ f_vel) by central differences of the exact Jacobian products.
  Eigen::Matrix<double, 6, 6> hitCurvature(const State& x, const double* mu) const;
  /// Writes the lower triangle of the stage block from local index `first` on.
  static int writeLowerTriangle(const StageHessian& h, int first, double* values);

  const problems::BattingProblem* problem_;
  bool hit_as_equality_;
  int steps_;
  int hit_step_;
  problems::HardConstraints limits_;
  State x0_ = State::Zero();

  std::vector<State> states_;  // x_0..x_N of the point
  std::vector<Input> inputs_;
  std::vector<State> next_;    // F(x_n, u_n)
  std::vector<problems::StateMatrix> a_;
  std::vector<problems::Model::InputMatrix> b_;
  std::vector<problems::CostExpansion> expansions_;  // stages 0..N−1, then the terminal one
  bool have_steps_ = false, have_jacobians_ = false, have_expansions_ = false;
  double curvature_time_s_ = 0.0;
  // The adjoint sweep's tape: ∂f/∂x, ∂f/∂u at each of the 4·substeps stage arguments.
  struct StageJacobians {
    problems::StateMatrix a;
    problems::Model::InputMatrix b;
  };
  mutable std::vector<StageJacobians> tape_;
};

}  // namespace doggy::solvers
