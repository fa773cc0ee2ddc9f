#include "doggy/solvers/tvlqr.hpp"

#include "doggy/robot/small_linear_algebra.hpp"

namespace doggy::solvers {
namespace {
constexpr int kX = problems::Model::kStates;
constexpr int kU = problems::Model::kInputs;
using InputStateMatrix = Eigen::Matrix<double, kU, kX>;
}  // namespace

void RiccatiRecursion::resize(int steps) {
  gains_.assign(static_cast<std::size_t>(std::max(steps, 0)), HomogeneousGain::Zero());
  scratch_ = gains_;
  kept_.clear();
  kept_valid_ = false;
}

void RiccatiRecursion::lineariseStage(const problems::BattingProblem& problem, const problems::ProblemData& data,
                                      const std::vector<State>& states, const std::vector<Input>& inputs,
                                      std::size_t i, Linearisation linearisation, problems::CostSelection selection,
                                      LinearisedStage& stage) {
  const auto& f = problem.dynamics();
  const State& xp = states[i];
  const Input& up = inputs[i];
  // Linearise and discretise around the trajectory: x⁺ ≈ A x + B u + c.
  State next;
  if (linearisation == Linearisation::kExact) {
    next = f.stepWithJacobians(xp, up, stage.a, stage.b);
  } else {
    f.linearisedDiscretisation(xp, up, stage.a, stage.b);
    next = states[i + 1];  // a rollout already holds F(x_p, u_p)
  }
  stage.c = next - stage.a * xp - stage.b * up;

  // Quadratise the stage cost in absolute coordinates: ½ x̄ᵀQ̄x̄ + ½ uᵀRu + uᵀS̄x̄ with
  // Q̄ = [Q q; qᵀ ·], S̄ = [S s].
  problems::CostExpansion& e = stage.expansion;
  problem.stageExpansion(static_cast<int>(i), xp, up, data, e, selection);
  stage.q_affine = e.lx - e.lxx * xp - e.lux.transpose() * up;
  stage.s_affine = e.lu - e.luu * up - e.lux * xp;
}

// One step of eq. (5.4) from P̄_{n+1} = [P p; pᵀ π] to P̄_n, writing K̄_n. π never reaches a gain
// (B̄ has a zero last row), so it is not carried; the block form is eq. (5.4) with the structure
// of Ā = [A c; 0 1] and B̄ = [B; 0] multiplied out, which saves the products with the constant row.
bool RiccatiRecursion::backwardStep(const LinearisedStage& stage, double regularisation, problems::StateMatrix& p,
                                    State& p_affine, HomogeneousGain& k) {
  const problems::StateMatrix& a = stage.a;
  const problems::Model::InputMatrix& b = stage.b;
  const problems::CostExpansion& e = stage.expansion;
  // Small fixed sizes: the coefficient-based product beats Eigen's blocked GEMM kernel here
  // (lazyProduct does not guard against aliasing: every product has its own destination).
  const InputStateMatrix bt_p = b.transpose().lazyProduct(p);
  Eigen::Matrix3d h = e.luu + bt_p.lazyProduct(b);
  h.diagonal().array() += regularisation;
  const InputStateMatrix g = e.lux + bt_p.lazyProduct(a);
  const State p_c = p.lazyProduct(stage.c) + p_affine;  // P c + p
  const Input g_affine = stage.s_affine + b.transpose() * p_c;
  Eigen::Matrix3d h_inverse;
  if (!robot::invertSymmetricPositiveDefinite3(h, h_inverse)) return false;
  k.leftCols<kX>() = -h_inverse.lazyProduct(g);
  k.col(kX) = -h_inverse * g_affine;
  if (!k.allFinite()) return false;

  // P̄_n = Q̄ + ĀᵀP̄Ā + gᵀK̄ (−gᵀh⁻¹g = gᵀK̄), block by block.
  // P̄ is symmetric: form the upper triangle only (each entry one dot product of two
  // contiguous columns) and mirror it, which also keeps P exactly symmetric.
  const problems::StateMatrix pa = p.lazyProduct(a);
  p.triangularView<Eigen::Upper>() = e.lxx + a.transpose().lazyProduct(pa) + g.transpose().lazyProduct(k.leftCols<kX>());
  p.triangularView<Eigen::StrictlyLower>() = p.transpose();
  p_affine = stage.q_affine + a.transpose() * p_c + g.transpose() * k.col(kX);
  return p.allFinite() && p_affine.allFinite();
}

bool RiccatiRecursion::run(const problems::BattingProblem& problem, const problems::ProblemData& data,
                           const std::vector<State>& states, const std::vector<Input>& inputs,
                           Linearisation linearisation, double regularisation, problems::CostSelection selection,
                           KeepLinearisation keep) {
  const auto last = static_cast<std::size_t>(problem.horizonSteps());
  if (gains_.size() != last || states.size() != last + 1 || inputs.size() != last) {
    throw std::logic_error("RiccatiRecursion::run: trajectory or workspace size does not match the horizon");
  }
  const bool keeping = keep == KeepLinearisation::kYes;
  kept_valid_ = false;
  if (keeping) kept_.resize(last);
  // P̄_N: the terminal cost's quadratic form, in absolute coordinates.
  problems::CostExpansion terminal;
  problem.terminalExpansion(states[last], terminal);
  terminal_p_ = terminal.lxx;
  terminal_p_affine_ = terminal.lx - terminal.lxx * states[last];
  problems::StateMatrix p = terminal_p_;
  State p_affine = terminal_p_affine_;
  // Linearise each stage just before its backward step (the stage is still in cache); keep the
  // stages only when the caller may re-solve the same linearisation with another μ.
  LinearisedStage local;
  bool ok = true;
  for (std::size_t i = last; i-- > 0;) {
    LinearisedStage& stage = keeping ? kept_[i] : local;
    lineariseStage(problem, data, states, inputs, i, linearisation, selection, stage);
    if (ok && !backwardStep(stage, regularisation, p, p_affine, scratch_[i])) {
      ok = false;
      if (!keeping) break;  // else linearise the rest, so that a re-solve has every stage
    }
  }
  kept_valid_ = keeping;
  if (ok) gains_.swap(scratch_);  // a failed run leaves the previous gains untouched
  return ok;
}

bool RiccatiRecursion::resolve(double regularisation) {
  if (!kept_valid_) throw std::logic_error("RiccatiRecursion::resolve: no kept linearisation (run with kYes first)");
  problems::StateMatrix p = terminal_p_;
  State p_affine = terminal_p_affine_;
  for (std::size_t i = kept_.size(); i-- > 0;) {
    if (!backwardStep(kept_[i], regularisation, p, p_affine, scratch_[i])) return false;
  }
  gains_.swap(scratch_);
  return true;
}

bool tvlqrPolicy(const problems::BattingProblem& problem, const std::vector<State>& states, const std::vector<Input>& inputs,
                 AffinePolicy& policy, std::string* failure) {
  const int steps = problem.horizonSteps();
  const auto fail = [&](const std::string& why) {
    policy.resize(0);
    if (failure != nullptr) *failure = why;
    return false;
  };
  if (states.size() != static_cast<std::size_t>(steps) + 1 || inputs.size() != static_cast<std::size_t>(steps)) {
    return fail("tvlqr: the trajectory does not match the horizon");
  }
  for (const State& x : states) {
    if (!x.allFinite()) return fail("tvlqr: the trajectory has a non-finite state");
  }
  for (const Input& u : inputs) {
    if (!u.allFinite()) return fail("tvlqr: the trajectory has a non-finite input");
  }
  // The damping referenced to the trajectory itself: zero value and slope, only its curvature.
  problems::ProblemData data = problem.makeData();
  data.setCommandReference(inputs);
  RiccatiRecursion recursion(steps);
  if (!recursion.run(problem, data, states, inputs, Linearisation::kExact, 0.0)) {
    return fail("tvlqr: the Riccati recursion failed (R + BᵀPB not positive definite or a non-finite gain)");
  }
  policy.sample_time_s = problem.sampleTime_s();
  policy.resize(steps);
  for (std::size_t n = 0; n < static_cast<std::size_t>(steps); ++n) {
    const HomogeneousGain& k = recursion.gains()[n];
    policy.gain[n] = k.leftCols<kX>();
    policy.x_ref[n] = states[n];
    // On the reference the recursion's affine law gives K x_p + k; that is the input the
    // linearisation was built around (u_p) up to the trajectory's own optimality.
    policy.u_ff[n] = inputs[n];
  }
  if (!policy.allFinite()) return fail("tvlqr: the policy has a non-finite entry");
  return true;
}

}  // namespace doggy::solvers
