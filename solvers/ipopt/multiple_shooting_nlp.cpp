#include "doggy/solvers/multiple_shooting_nlp.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/Eigenvalues>

#include "doggy/robot/rk4.hpp"

namespace doggy::solvers {
namespace {

constexpr int kX = MultipleShootingNlp::kX;
constexpr int kU = MultipleShootingNlp::kU;
constexpr int kStage = kX + kU;
constexpr int kQ = problems::Model::kQ;
constexpr int kQd = problems::Model::kQd;

// Entries of the lower triangle of a k × k block.
constexpr int triangle(int k) { return k * (k + 1) / 2; }

// Difference step for the curvature. The friction sigmoid tanh(200 θ̇) (eq. (3.14)) is the
// sharpest nonlinearity of F: a forward difference errs by about h·200 relative, a central one
// by (h·200)²; at h = 1e-6 (relative above 1) that is 2e-4 resp. 4e-8, and the rounding error
// ε/h ~ 2e-10.
double curvatureStep(double value) { return 1e-6 * std::max(1.0, std::abs(value)); }

std::size_t index(int n) { return static_cast<std::size_t>(n); }

}  // namespace

MultipleShootingNlp::MultipleShootingNlp(const problems::BattingProblem& problem, bool hit_as_equality)
    : problem_(&problem),
      hit_as_equality_(problem.hardConstraints(hit_as_equality).hit_as_equality),
      steps_(problem.horizonSteps()),
      hit_step_(problem.hitStep()),
      limits_(problem.hardConstraints(hit_as_equality)) {
  if (steps_ < 1) throw std::invalid_argument("MultipleShootingNlp: the horizon has no steps");
  if (hit_as_equality_ && (hit_step_ < 1 || hit_step_ > steps_)) {
    // validateTask keeps n_d inside 1..N−1; x_0 is fixed, so a hit at n = 0 could not be a constraint.
    throw std::invalid_argument("MultipleShootingNlp: the hit step must lie in 1..N");
  }
  const auto n = index(steps_);
  states_.assign(n + 1, State::Zero());
  inputs_.assign(n, Input::Zero());
  next_.assign(n, State::Zero());
  a_.assign(n, problems::StateMatrix::Zero());
  b_.assign(n, problems::Model::InputMatrix::Zero());
  expansions_.assign(n + 1, problems::CostExpansion{});
  tape_.resize(4 * static_cast<std::size_t>(problem.dynamics().substeps()));
}

int MultipleShootingNlp::jacobianNonZeros() const {
  // Per step: −B_n (12 × 3) and the identity of x_{n+1}; −A_n (12 × 12) from n = 1 on.
  return steps_ * (kX * kU + kX) + (steps_ - 1) * kX * kX + (hit_as_equality_ ? 3 * 3 + 3 * 6 : 0);
}

int MultipleShootingNlp::hessianNonZeros() const {
  // u_0 alone (x_0 is fixed), the (x_n, u_n) blocks for n = 1..N−1, and x_N.
  return triangle(kU) + (steps_ - 1) * triangle(kStage) + triangle(kX);
}

void MultipleShootingNlp::setInitialState(const State& x0) {
  x0_ = x0;
  states_[0] = x0;
  have_steps_ = have_jacobians_ = have_expansions_ = false;
}

void MultipleShootingNlp::variableBounds(double* lower, double* upper, double infinity) const {
  std::fill(lower, lower + variableCount(), -infinity);
  std::fill(upper, upper + variableCount(), infinity);
  for (int n = 0; n < steps_; ++n) {
    for (int i = 0; i < kU; ++i) {
      lower[inputOffset(n) + i] = -limits_.torque_limit_Nm;  // eq. (5.7)
      upper[inputOffset(n) + i] = limits_.torque_limit_Nm;
    }
  }
  for (int n = 1; n <= steps_; ++n) {
    for (int i = 0; i < 3; ++i) {
      lower[stateOffset(n) + kQ + i] = limits_.joint_lower_rad(i);
      upper[stateOffset(n) + kQ + i] = limits_.joint_upper_rad(i);
    }
  }
}

void MultipleShootingNlp::constraintBounds(double* lower, double* upper) const {
  std::fill(lower, lower + constraintCount(), 0.0);
  std::fill(upper, upper + constraintCount(), 0.0);
}

void MultipleShootingNlp::pack(const std::vector<State>& states, const std::vector<Input>& inputs, double* z) const {
  if (states.size() != index(steps_) + 1 || inputs.size() != index(steps_)) {
    throw std::invalid_argument("MultipleShootingNlp::pack: expected N + 1 states and N inputs");
  }
  for (int n = 0; n < steps_; ++n) Eigen::Map<Input>(z + inputOffset(n)) = inputs[index(n)];
  for (int n = 1; n <= steps_; ++n) Eigen::Map<State>(z + stateOffset(n)) = states[index(n)];
}

void MultipleShootingNlp::unpack(const double* z, std::vector<State>& states, std::vector<Input>& inputs) const {
  states.resize(index(steps_) + 1);
  inputs.resize(index(steps_));
  states[0] = x0_;
  for (int n = 0; n < steps_; ++n) inputs[index(n)] = Eigen::Map<const Input>(z + inputOffset(n));
  for (int n = 1; n <= steps_; ++n) states[index(n)] = Eigen::Map<const State>(z + stateOffset(n));
}

void MultipleShootingNlp::setPoint(const double* z) {
  unpack(z, states_, inputs_);
  have_steps_ = have_jacobians_ = have_expansions_ = false;
}

void MultipleShootingNlp::ensureSteps() {
  if (have_steps_) return;
  const auto& f = problem_->dynamics();
  for (std::size_t n = 0; n < index(steps_); ++n) next_[n] = f.step(states_[n], inputs_[n]);
  have_steps_ = true;
}

void MultipleShootingNlp::ensureJacobians() {
  if (have_jacobians_) return;
  const auto& f = problem_->dynamics();
  for (std::size_t n = 0; n < index(steps_); ++n) next_[n] = f.stepWithJacobians(states_[n], inputs_[n], a_[n], b_[n]);
  have_steps_ = have_jacobians_ = true;
}

void MultipleShootingNlp::ensureExpansions() {
  if (have_expansions_) return;
  const problems::CostSelection selection = costSelection();
  for (int n = 0; n < steps_; ++n) {
    problem_->stageExpansion(n, states_[index(n)], inputs_[index(n)], expansions_[index(n)], selection);
  }
  problem_->terminalExpansion(states_[index(steps_)], expansions_[index(steps_)]);
  have_expansions_ = true;
}

double MultipleShootingNlp::objective() const {
  const double value = problem_->totalCost(states_, inputs_, costSelection());
  return std::isfinite(value) ? value : std::numeric_limits<double>::quiet_NaN();
}

bool MultipleShootingNlp::objectiveGradient(double* gradient) {
  ensureExpansions();
  // x_0 is fixed: stage 0 contributes through u_0 only.
  Eigen::Map<Input>(gradient + inputOffset(0)) = expansions_[0].lu;
  for (int n = 1; n < steps_; ++n) {
    Eigen::Map<State>(gradient + stateOffset(n)) = expansions_[index(n)].lx;
    Eigen::Map<Input>(gradient + inputOffset(n)) = expansions_[index(n)].lu;
  }
  Eigen::Map<State>(gradient + stateOffset(steps_)) = expansions_[index(steps_)].lx;
  return Eigen::Map<const Eigen::VectorXd>(gradient, variableCount()).allFinite();
}

bool MultipleShootingNlp::constraints(double* g) {
  ensureSteps();
  for (std::size_t n = 0; n < index(steps_); ++n) {
    Eigen::Map<State>(g + kX * static_cast<int>(n)) = states_[n + 1] - next_[n];
  }
  if (hit_as_equality_) {
    Eigen::Map<Eigen::Vector3d>(g + kX * steps_) = hitPositionError_m();
    Eigen::Map<Eigen::Vector3d>(g + kX * steps_ + 3) = hitVelocityError_mps();
  }
  return Eigen::Map<const Eigen::VectorXd>(g, constraintCount()).allFinite();
}

void MultipleShootingNlp::jacobianStructure(int* rows, int* cols) const {
  int k = 0;
  const auto entry = [&](int row, int col) {
    rows[k] = row;
    cols[k] = col;
    ++k;
  };
  for (int n = 0; n < steps_; ++n) {
    const int row = kX * n;
    if (n >= 1) {
      for (int r = 0; r < kX; ++r) {
        for (int c = 0; c < kX; ++c) entry(row + r, stateOffset(n) + c);  // −A_n
      }
    }
    for (int r = 0; r < kX; ++r) {
      for (int c = 0; c < kU; ++c) entry(row + r, inputOffset(n) + c);  // −B_n
    }
    for (int r = 0; r < kX; ++r) entry(row + r, stateOffset(n + 1) + r);  // I
  }
  if (hit_as_equality_) {
    const int row = kX * steps_;
    const int col = stateOffset(hit_step_);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) entry(row + r, col + kQ + c);  // ∂f_kin/∂q
    }
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 6; ++c) entry(row + 3 + r, col + kQ + c);  // ∂f_vel/∂(q, q̇)
    }
  }
}

bool MultipleShootingNlp::jacobianValues(double* values) {
  ensureJacobians();
  int k = 0;
  for (std::size_t n = 0; n < index(steps_); ++n) {
    if (n >= 1) {
      for (int r = 0; r < kX; ++r) {
        for (int c = 0; c < kX; ++c) values[k++] = -a_[n](r, c);
      }
    }
    for (int r = 0; r < kX; ++r) {
      for (int c = 0; c < kU; ++c) values[k++] = -b_[n](r, c);
    }
    for (int r = 0; r < kX; ++r) values[k++] = 1.0;
  }
  if (hit_as_equality_) {
    const auto& chain = problem_->dynamics().model().chain();
    const State& x = states_[index(hit_step_)];
    const Eigen::Vector3d q = x.segment<3>(kQ), qd = x.segment<3>(kQd);
    const Eigen::Matrix3d jacobian = chain.headJacobian(q);
    const Eigen::Matrix3d velocity_wrt_q = chain.headVelocityJacobianWrtAngles(q, qd);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) values[k++] = jacobian(r, c);
    }
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) values[k++] = velocity_wrt_q(r, c);
      for (int c = 0; c < 3; ++c) values[k++] = jacobian(r, c);  // ∂(J q̇)/∂q̇ = J, eq. (5.6)
    }
  }
  return Eigen::Map<const Eigen::VectorXd>(values, jacobianNonZeros()).allFinite();
}

void MultipleShootingNlp::hessianStructure(int* rows, int* cols) const {
  int k = 0;
  const auto block = [&](int offset, int size) {
    for (int r = 0; r < size; ++r) {
      for (int c = 0; c <= r; ++c) {
        rows[k] = offset + r;
        cols[k] = offset + c;
        ++k;
      }
    }
  };
  block(inputOffset(0), kU);
  // For n ≥ 1, x_n and u_n are adjacent in z: one (x_n, u_n) block of 15.
  for (int n = 1; n < steps_; ++n) block(stateOffset(n), kStage);
  block(stateOffset(steps_), kX);
}

int MultipleShootingNlp::writeLowerTriangle(const StageHessian& h, int first, double* values) {
  int k = 0;
  for (int r = first; r < kStage; ++r) {
    for (int c = first; c <= r; ++c) values[k++] = h(r, c);
  }
  return k;
}

MultipleShootingNlp::StageGradient MultipleShootingNlp::adjointGradient(const State& x, const Input& u,
                                                                    const State& lambda) const {
  namespace rk4 = robot::rk4;
  const auto& f = problem_->dynamics();
  const int substeps = f.substeps();
  const double h = f.sampleTime_s() / substeps;
  std::size_t stage = 0;
  const auto record = [&](const State& argument, State& k) {
    StageJacobians& jacobians = tape_[stage++];
    f.model().derivativeAndJacobians(argument, u, k, jacobians.a, jacobians.b);
  };
  rk4::step(x, h, substeps, record);
  // Backward through y ← y + h/6 Σ b_i k_i, k_i = f(y + c_i h k_{i−1}, u): the adjoint of the
  // end state λ reaches each k_i with weight h b_i / 6, each stage argument through ∂f/∂x, and
  // from there y directly and k_{i−1} with weight c_i h.
  State y_bar = lambda;
  Input u_bar = Input::Zero();
  for (int s = substeps - 1; s >= 0; --s) {
    State k_bar[4];
    for (int i = 0; i < 4; ++i) k_bar[i] = (h * rk4::kStageWeight[i] / 6.0) * y_bar;
    for (int i = 3; i >= 0; --i) {
      const StageJacobians& jacobians = tape_[4 * static_cast<std::size_t>(s) + static_cast<std::size_t>(i)];
      const State argument_bar = jacobians.a.transpose() * k_bar[i];
      u_bar.noalias() += jacobians.b.transpose() * k_bar[i];
      y_bar += argument_bar;
      if (i > 0) k_bar[i - 1] += (rk4::kStageOffset[i] * h) * argument_bar;
    }
  }
  StageGradient gradient;
  gradient << y_bar, u_bar;
  return gradient;
}

MultipleShootingNlp::StageGradient MultipleShootingNlp::dynamicsGradient(const State& x, const Input& u,
                                                                     const State& lambda) const {
  if (problem_->dynamics().hold() == robot::InputHold::kTorque) return adjointGradient(x, u, lambda);
  problems::StateMatrix a;
  problems::Model::InputMatrix b;
  problem_->dynamics().stepWithJacobians(x, u, a, b);
  StageGradient gradient;
  gradient << a.transpose() * lambda, b.transpose() * lambda;
  return gradient;
}

MultipleShootingNlp::StageHessian MultipleShootingNlp::dynamicsCurvature(int n, const State& lambda, int first) const {
  const State& x = states_[index(n)];
  const Input& u = inputs_[index(n)];
  // Forward differences (half the cost of central ones; the O(h) error, about h·s = 2e-4
  // relative for the friction sigmoid, is far below what a Hessian needs), the base gradient by
  // the same method as the perturbed ones so that their rounding errors do not differ.
  const StageGradient base = dynamicsGradient(x, u, lambda);
  StageHessian h = StageHessian::Zero();
  for (int i = first; i < kStage; ++i) {
    State xs = x;
    Input us = u;
    double step;
    if (i < kX) {
      step = curvatureStep(x(i));
      xs(i) += step;
    } else {
      step = curvatureStep(u(i - kX));
      us(i - kX) += step;
    }
    h.col(i) = (dynamicsGradient(xs, us, lambda) - base) / step;
  }
  // The exact Hessian is symmetric; the difference quotients are so only to O(h).
  const StageHessian symmetric = 0.5 * (h + h.transpose());
  return symmetric;
}

Eigen::Matrix<double, 6, 6> MultipleShootingNlp::hitCurvature(const State& x, const double* mu) const {
  const auto& chain = problem_->dynamics().model().chain();
  const Eigen::Map<const Eigen::Vector3d> mu_p(mu), mu_v(mu + 3);
  const auto gradient = [&](const Eigen::Matrix<double, 6, 1>& s) {
    const Eigen::Vector3d q = s.head<3>(), qd = s.tail<3>();
    const Eigen::Matrix3d jacobian = chain.headJacobian(q);
    Eigen::Matrix<double, 6, 1> g;
    g.head<3>() = jacobian.transpose() * mu_p + chain.headVelocityJacobianWrtAngles(q, qd).transpose() * mu_v;
    g.tail<3>() = jacobian.transpose() * mu_v;
    return g;
  };
  const Eigen::Matrix<double, 6, 1> s = x.segment<6>(kQ);
  Eigen::Matrix<double, 6, 6> h;
  for (int i = 0; i < 6; ++i) {
    Eigen::Matrix<double, 6, 1> sp = s, sm = s;
    const double step = curvatureStep(s(i));
    sp(i) += step;
    sm(i) -= step;
    h.col(i) = (gradient(sp) - gradient(sm)) / (2.0 * step);
  }
  const Eigen::Matrix<double, 6, 6> symmetric = 0.5 * (h + h.transpose());
  return symmetric;
}

bool MultipleShootingNlp::hessianValues(ShootingHessian mode, double objective_factor, const double* multipliers,
                                        double* values) {
  ensureExpansions();
  const bool curvature = mode != ShootingHessian::kGaussNewton;
  if (curvature && multipliers == nullptr) {
    throw std::invalid_argument("MultipleShootingNlp::hessianValues: the constraint curvature needs multipliers");
  }
  const auto curvature_start = std::chrono::steady_clock::now();
  int k = 0;
  StageHessian h;
  for (int n = 0; n < steps_; ++n) {
    const problems::CostExpansion& e = expansions_[index(n)];
    h.topLeftCorner<kX, kX>() = e.lxx;
    h.bottomRightCorner<kU, kU>() = e.luu;
    h.bottomLeftCorner<kU, kX>() = e.lux;
    h.topRightCorner<kX, kU>() = e.lux.transpose();
    h *= objective_factor;
    const int first = n == 0 ? kX : 0;  // x_0 is no variable
    if (curvature) {
      // g_n = x_{n+1} − F(x_n, u_n): its curvature enters with the minus sign.
      const Eigen::Map<const State> lambda(multipliers + kX * n);
      h -= dynamicsCurvature(n, lambda, first);
      if (hit_as_equality_ && n == hit_step_) {
        h.block<6, 6>(kQ, kQ) += hitCurvature(states_[index(n)], multipliers + kX * steps_);
      }
      if (mode == ShootingHessian::kConvexifiedFiniteDifference) {
        // Clip the block's negative eigenvalues to zero: the friction sigmoid (eq. (3.14)) makes
        // λᵀ∂²F strongly indefinite where a motor velocity crosses zero, and Ipopt would
        // otherwise add one large multiple of the identity to the whole Hessian.
        if (first == 0) {
          const Eigen::SelfAdjointEigenSolver<StageHessian> eigen(h);
          h = eigen.eigenvectors() * eigen.eigenvalues().cwiseMax(0.0).asDiagonal() * eigen.eigenvectors().transpose();
        } else {
          const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(h.bottomRightCorner<kU, kU>());
          h.bottomRightCorner<kU, kU>() =
              eigen.eigenvectors() * eigen.eigenvalues().cwiseMax(0.0).asDiagonal() * eigen.eigenvectors().transpose();
        }
      }
    }
    k += writeLowerTriangle(h, first, values + k);
  }
  Eigen::Matrix<double, kX, kX> terminal = objective_factor * expansions_[index(steps_)].lxx;
  if (curvature && hit_as_equality_ && hit_step_ == steps_) {
    terminal.block<6, 6>(kQ, kQ) += hitCurvature(states_[index(steps_)], multipliers + kX * steps_);
    if (mode == ShootingHessian::kConvexifiedFiniteDifference) {
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, kX, kX>> eigen(terminal);
      terminal = eigen.eigenvectors() * eigen.eigenvalues().cwiseMax(0.0).asDiagonal() * eigen.eigenvectors().transpose();
    }
  }
  for (int r = 0; r < kX; ++r) {
    for (int c = 0; c <= r; ++c) values[k++] = terminal(r, c);
  }
  // The loop above is all curvature but for the cost blocks' copies (a few hundred ns per stage).
  if (curvature) {
    curvature_time_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - curvature_start).count();
  }
  return Eigen::Map<const Eigen::VectorXd>(values, hessianNonZeros()).allFinite();
}

double MultipleShootingNlp::maxDynamicsDefect() {
  ensureSteps();
  double defect = 0.0;
  for (std::size_t n = 0; n < index(steps_); ++n) {
    defect = std::max(defect, (states_[n + 1] - next_[n]).cwiseAbs().maxCoeff());
  }
  return defect;
}

Eigen::Vector3d MultipleShootingNlp::hitPositionError_m() const {
  if (hit_step_ < 0) return Eigen::Vector3d::Zero();
  const auto& chain = problem_->dynamics().model().chain();
  return chain.headPosition(states_[index(hit_step_)].segment<3>(kQ)) - problem_->task()->position_m;  // eq. (3.1)
}

Eigen::Vector3d MultipleShootingNlp::hitVelocityError_mps() const {
  if (hit_step_ < 0) return Eigen::Vector3d::Zero();
  const auto& chain = problem_->dynamics().model().chain();
  const State& x = states_[index(hit_step_)];
  return robot::headVelocity(chain, Eigen::Vector3d(x.segment<3>(kQ)), Eigen::Vector3d(x.segment<3>(kQd))) -
         problem_->task()->velocity_mps;  // eq. (5.6)
}

}  // namespace doggy::solvers
