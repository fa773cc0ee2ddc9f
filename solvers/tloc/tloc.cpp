#include "doggy/solvers/tloc.hpp"

#include <cmath>
#include <limits>

#include <Eigen/Cholesky>

namespace doggy::solvers {
namespace {
constexpr int kX = problems::Model::kStates;
constexpr int kU = problems::Model::kInputs;
}  // namespace

TlocSolver::TlocSolver(TlocSettings settings) : settings_(settings) {
  if (settings_.iterations < 1) throw std::invalid_argument("TlocSolver: need at least one iteration");
}

std::string_view TlocSolver::name() const { return settings_.mode == TlocMode::kThesis ? "tloc" : "tloc-ls"; }

void TlocSolver::doSetup(const problems::BattingProblem& problem) {
  steps_ = problem.horizonSteps();
  const auto n = static_cast<std::size_t>(steps_);
  states_.assign(n + 1, State::Zero());
  candidate_states_.assign(n + 1, State::Zero());
  inputs_.assign(n, Input::Zero());
  candidate_inputs_.assign(n, Input::Zero());
  gains_.assign(n, HomogeneousGain::Zero());
  a_.assign(n, problems::StateMatrix::Zero());
  b_.assign(n, problems::Model::InputMatrix::Zero());
}

double TlocSolver::rollout(const State& x0, double step) {
  const auto& f = problem().dynamics();
  candidate_states_[0] = x0;
  double cost = 0.0;
  for (std::size_t n = 0; n < static_cast<std::size_t>(steps_); ++n) {
    const State& x = candidate_states_[n];
    const HomogeneousGain& k = gains_[n];
    // u = u_p + α (K̄ x̄_p − u_p) + K (x − x_p): α = 1 gives u = K̄ x̄ (eq. (5.5)).
    const Input on_prediction = k.leftCols<kX>() * states_[n] + k.col(kX);
    const Input u = inputs_[n] + step * (on_prediction - inputs_[n]) + k.leftCols<kX>() * (x - states_[n]);
    candidate_inputs_[n] = u;
    cost += problem().stageCost(static_cast<int>(n), x, u);
    candidate_states_[n + 1] = f.step(x, u);
    if (!candidate_states_[n + 1].allFinite()) return std::numeric_limits<double>::quiet_NaN();
  }
  cost += problem().terminalCost(candidate_states_[static_cast<std::size_t>(steps_)]);
  return std::isfinite(cost) ? cost : std::numeric_limits<double>::quiet_NaN();
}

bool TlocSolver::backwardPass(double regularisation) {
  const auto& f = problem().dynamics();
  problems::CostExpansion e;
  const auto last = static_cast<std::size_t>(steps_);

  // Terminal cost ½ x̄ᵀ P̄_N x̄ in absolute coordinates about x_p,N.
  problem().terminalExpansion(states_[last], e);
  ExtendedMatrix p = ExtendedMatrix::Zero();
  {
    const State& xp = states_[last];
    p.topLeftCorner<kX, kX>() = e.lxx;
    const State linear = e.lx - e.lxx * xp;
    p.topRightCorner<kX, 1>() = linear;
    p.bottomLeftCorner<1, kX>() = linear.transpose();
    p(kX, kX) = 2.0 * e.value - 2.0 * e.lx.dot(xp) + xp.dot(e.lxx * xp);
  }

  for (std::size_t i = last; i-- > 0;) {
    const State& xp = states_[i];
    const Input& up = inputs_[i];
    const int n = static_cast<int>(i);

    // Linearise and discretise around the prediction: x⁺ ≈ A x + B u + c.
    problems::StateMatrix& a = a_[i];
    problems::Model::InputMatrix& b = b_[i];
    State next;
    if (settings_.linearisation == Linearisation::kExact) {
      next = f.stepWithJacobians(xp, up, a, b);
    } else {
      f.linearisedDiscretisation(xp, up, a, b);
      next = states_[i + 1];  // the prediction already holds F(x_p, u_p)
    }
    ExtendedMatrix a_bar = ExtendedMatrix::Zero();
    a_bar.topLeftCorner<kX, kX>() = a;
    a_bar.topRightCorner<kX, 1>() = next - a * xp - b * up;
    a_bar(kX, kX) = 1.0;
    ExtendedInputMatrix b_bar = ExtendedInputMatrix::Zero();
    b_bar.topRows<kX>() = b;

    // Quadratise the stage cost in absolute coordinates: ½ x̄ᵀQ̄x̄ + ½ uᵀRu + uᵀS̄x̄.
    e.setZero();
    problem().stageExpansion(n, xp, up, e);
    ExtendedMatrix q_bar = ExtendedMatrix::Zero();
    q_bar.topLeftCorner<kX, kX>() = e.lxx;
    const State qx = e.lx - e.lxx * xp - e.lux.transpose() * up;
    q_bar.topRightCorner<kX, 1>() = qx;
    q_bar.bottomLeftCorner<1, kX>() = qx.transpose();
    Eigen::Matrix<double, kU, kX + 1> s_bar;
    s_bar.leftCols<kX>() = e.lux;
    s_bar.col(kX) = e.lu - e.luu * up - e.lux * xp;
    const Eigen::Matrix3d& r = e.luu;

    // Riccati step with the cross term, eq. (5.4).
    const Eigen::Matrix<double, kU, kX + 1> bt_p = b_bar.transpose() * p;
    Eigen::Matrix3d h = r + bt_p * b_bar;
    h.diagonal().array() += regularisation;
    const Eigen::Matrix<double, kU, kX + 1> g = s_bar + bt_p * a_bar;
    const Eigen::LLT<Eigen::Matrix3d> llt(h);
    if (llt.info() != Eigen::Success) return false;
    const HomogeneousGain k = -llt.solve(g);
    if (!k.allFinite()) return false;
    gains_[i] = k;
    // Small fixed sizes: the coefficient-based product beats Eigen's blocked GEMM kernel here.
    const ExtendedMatrix pa = p.lazyProduct(a_bar);
    ExtendedMatrix p_next = q_bar + a_bar.transpose().lazyProduct(pa) + g.transpose() * k;  // −gᵀh⁻¹g = gᵀK̄
    p = 0.5 * (p_next + p_next.transpose());
    if (!p.allFinite()) return false;
  }
  return true;
}

void TlocSolver::doSolve(const State& x0, const WarmStart& warm_start, SolveResult& result) {
  const auto& f = problem().dynamics();
  const auto steps = static_cast<std::size_t>(steps_);

  // Initial prediction (Pseudo Code 1/2, lines 3–4): the warm-start policy from x0, else u = 0.
  states_[0] = x0;
  for (std::size_t n = 0; n < steps; ++n) {
    if (warm_start.policy != nullptr && warm_start.policy->steps() > 0) {
      const int m = std::min(static_cast<int>(n), warm_start.policy->steps() - 1);
      inputs_[n] = warm_start.policy->evaluate(m, states_[n]);
    } else {
      inputs_[n].setZero();
    }
    states_[n + 1] = f.step(states_[n], inputs_[n]);
    if (!states_[n + 1].allFinite()) {
      result.status = SolveStatus::kNumericalFailure;
      result.message = "the initial prediction is not finite";
      return;
    }
  }
  for (auto& k : gains_) k.setZero();

  const bool thesis = settings_.mode == TlocMode::kThesis;
  double regularisation = thesis ? 0.0 : settings_.initial_regularisation;
  problems::BattingProblem& problem_ref = mutableProblem();
  double cost = 0.0;
  result.status = SolveStatus::kMaxIterations;

  for (int iteration = 0; iteration < settings_.iterations; ++iteration) {
    // The damping term penalises the change against this iteration's prediction. The line search
    // compares against the current cost under that reference; the thesis' full steps never
    // compare, so they skip this extra pass over the horizon.
    problem_ref.setCommandReference(inputs_);
    if (!thesis) cost = problem().totalCost(states_, inputs_);
    if (!backwardPass(regularisation)) {
      if (thesis || regularisation > 1e6) {
        result.status = SolveStatus::kNumericalFailure;
        result.message = "the Riccati recursion failed (R + BᵀPB not positive definite or non-finite gain)";
        return;
      }
      regularisation *= 10.0;
      continue;
    }
    double step = 1.0;
    double new_cost = rollout(x0, step);
    if (!thesis) {
      while (!(new_cost < cost) && step > settings_.min_step) {
        step *= 0.5;
        new_cost = rollout(x0, step);
      }
    }
    if (!std::isfinite(new_cost)) {
      if (thesis) {
        result.status = SolveStatus::kNumericalFailure;
        result.message = "the prediction diverged";
        return;
      }
      regularisation = std::max(regularisation * 10.0, 1e-6);
      continue;
    }
    ++result.iterations;
    if (!thesis && !(new_cost < cost)) {
      // No step decreases the cost: the current trajectory is (locally) optimal at this μ.
      regularisation *= 10.0;
      result.cost_per_iteration.push_back(cost);
      if (regularisation > 1e6) {
        result.status = SolveStatus::kConverged;
        break;
      }
      continue;
    }
    const double decrease = (cost - new_cost) / std::max(1.0, std::abs(cost));
    std::swap(states_, candidate_states_);
    std::swap(inputs_, candidate_inputs_);
    cost = new_cost;
    result.cost_per_iteration.push_back(cost);
    if (!thesis) {
      regularisation = std::max(regularisation / 10.0, settings_.initial_regularisation);
      if (decrease < settings_.relative_tolerance) {
        result.status = SolveStatus::kConverged;
        break;
      }
    }
  }

  result.states = states_;
  result.inputs = inputs_;
  result.cost = cost;
  // The policy: the last gains' feedback about the accepted prediction, u_ff = predicted inputs.
  AffinePolicy& policy = result.policy;
  policy.sample_time_s = f.sampleTime_s();
  policy.resize(steps_);
  for (std::size_t n = 0; n < steps; ++n) {
    policy.gain[n] = gains_[n].leftCols<kX>();
    policy.x_ref[n] = states_[n];
    policy.u_ff[n] = inputs_[n];
  }
}

}  // namespace doggy::solvers
