#include "doggy/solvers/tloc.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "doggy/solvers/rollout.hpp"

namespace doggy::solvers {
namespace {
constexpr int kX = problems::Model::kStates;
}  // namespace

TlocSolver::TlocSolver(TlocSettings settings) : settings_(settings) {
  if (settings_.iterations < 1) throw std::invalid_argument("TlocSolver: need at least one iteration");
}

problems::CostSelection TlocSolver::costSelection() const {
  problems::CostSelection selection;
  selection.command_damping = settings_.command_damping;
  return selection;
}

std::string_view TlocSolver::name() const { return settings_.mode == TlocMode::kThesis ? "tloc" : "tloc-ls"; }

void TlocSolver::doSetup(const problems::BattingProblem& problem) {
  steps_ = problem.horizonSteps();
  const auto n = static_cast<std::size_t>(steps_);
  states_.assign(n + 1, State::Zero());
  candidate_states_.assign(n + 1, State::Zero());
  inputs_.assign(n, Input::Zero());
  candidate_inputs_.assign(n, Input::Zero());
  riccati_.resize(steps_);
  data_ = problem.makeData();
}

double TlocSolver::rollout(const State& x0, double step, double reject_above) {
  const auto& f = problem().dynamics();
  candidate_states_[0] = x0;
  double cost = 0.0;
  for (std::size_t n = 0; n < static_cast<std::size_t>(steps_); ++n) {
    const State& x = candidate_states_[n];
    const HomogeneousGain& k = riccati_.gains()[n];
    // u = u_p + α (K̄ x̄_p − u_p) + K (x − x_p): α = 1 gives u = K̄ x̄ (eq. (5.5)).
    const Input on_prediction = k.leftCols<kX>() * states_[n] + k.col(kX);
    const Input u = inputs_[n] + step * (on_prediction - inputs_[n]) + k.leftCols<kX>() * (x - states_[n]);
    candidate_inputs_[n] = u;
    cost += problem().stageCost(static_cast<int>(n), x, u, data_, costSelection());
    // Every cost term is non-negative (squares and even barriers with non-negative weights), so
    // the sum only grows: once past the bound the candidate is rejected whatever follows.
    if (cost > reject_above) return cost;
    candidate_states_[n + 1] = f.step(x, u);
    if (!candidate_states_[n + 1].allFinite()) return std::numeric_limits<double>::quiet_NaN();
  }
  cost += problem().terminalCost(candidate_states_[static_cast<std::size_t>(steps_)]);
  return std::isfinite(cost) ? cost : std::numeric_limits<double>::quiet_NaN();
}

void TlocSolver::doSolve(const State& x0, const WarmStart& warm_start, SolveResult& result) {
  // Initial prediction (Pseudo Code 1/2, lines 3–4): the warm-start policy from x0, else u = 0.
  const bool have_policy = warm_start.policy != nullptr && warm_start.policy->steps() > 0;
  bool finite = have_policy ? rollOut(problem(), x0, *warm_start.policy, states_, inputs_)
                            : rollOutZeroTorque(problem(), x0, states_, inputs_);
  if (have_policy && settings_.mode == TlocMode::kThesis && settings_.damp_divergence) {
    // A warm start that diverges from x0 (the shifted policy of a wild prediction, its gains
    // about states the plant is not in) is not iterated from: where its prediction is not
    // finite, or its cost exceeds divergence_ratio × the passive motion's (u = 0), the solve
    // starts from the passive motion, as a solve without a warm start does.
    bool refuse = !finite;
    if (!refuse && std::isfinite(settings_.divergence_ratio)) {
      problems::CostSelection no_damping = costSelection();
      no_damping.command_damping = false;
      const double warm_cost = problem().totalCost(states_, inputs_, data_, no_damping);
      (void)rollOutZeroTorque(problem(), x0, candidate_states_, candidate_inputs_);
      const double passive_cost = problem().totalCost(candidate_states_, candidate_inputs_, data_, no_damping);
      refuse = !std::isfinite(warm_cost) || (std::isfinite(passive_cost) &&
                                             warm_cost > settings_.divergence_ratio * std::max(passive_cost, 1.0));
    }
    if (refuse) {
      ++result.refused_warm_starts;
      finite = rollOutZeroTorque(problem(), x0, states_, inputs_);
    }
  }
  if (!finite) {
    result.status = SolveStatus::kNumericalFailure;
    result.message = "the initial prediction is not finite";
    return;
  }

  linearisation_kept_ = false;
  Iteration state;
  state.regularisation = settings_.mode == TlocMode::kThesis ? 0.0 : settings_.initial_regularisation;
  result.status = SolveStatus::kMaxIterations;
  for (int iteration = 0; iteration < settings_.iterations; ++iteration) {
    const StepOutcome outcome = step(x0, state, result);
    if (outcome == StepOutcome::kFailed) return;
    if (outcome == StepOutcome::kStalled) break;  // thesis: no damped step helps; keep the prediction
    if (outcome == StepOutcome::kConverged) {
      result.status = SolveStatus::kConverged;
      break;
    }
  }
  finalise(state.cost, result);
}

TlocSolver::StepOutcome TlocSolver::step(const State& x0, Iteration& state, SolveResult& result) {
  const bool thesis = settings_.mode == TlocMode::kThesis;
  // The damping term penalises the change against this iteration's prediction. The line search
  // compares against the current cost under that reference; the thesis' full steps never
  // compare, so they skip this extra pass over the horizon.
  //
  // The improved mode retries a prediction it could not improve with a larger μ: the same
  // trajectory, so the kept linearisation is re-solved (RiccatiRecursion::resolve) instead of
  // recomputed — the same gains to the bit at a fraction of the cost.
  bool riccati_ok = false;
  if (!thesis && linearisation_kept_) {
    riccati_ok = riccati_.resolve(state.regularisation);
  } else {
    data_.setCommandReference(inputs_);
    if (!thesis) state.cost = problem().totalCost(states_, inputs_, data_, costSelection());
    riccati_ok = riccati_.run(problem(), data_, states_, inputs_, settings_.linearisation, state.regularisation,
                              costSelection(), thesis ? KeepLinearisation::kNo : KeepLinearisation::kYes);
    linearisation_kept_ = !thesis;
  }
  if (!riccati_ok && thesis && settings_.damp_divergence) {
    // Where the thesis' recursion fails (R + B̄ᵀP̄B̄ not positive definite about a wild
    // prediction), regularise it as kImproved does, for this iteration only.
    double mu = settings_.initial_regularisation;
    riccati_ok = riccati_.run(problem(), data_, states_, inputs_, settings_.linearisation, mu, costSelection(),
                              KeepLinearisation::kYes);
    for (mu *= 10.0; !riccati_ok && mu <= 1e6; mu *= 10.0) riccati_ok = riccati_.resolve(mu);
  }
  if (!riccati_ok) {
    if (thesis || state.regularisation > 1e6) {
      result.status = SolveStatus::kNumericalFailure;
      result.message = "the Riccati recursion failed (R + BᵀPB not positive definite or non-finite gain)";
      return StepOutcome::kFailed;
    }
    state.regularisation *= 10.0;
    return StepOutcome::kContinue;
  }
  // The thesis' full step is taken whatever its cost, so only the line search may stop a
  // rollout at the cost to beat.
  double step_length = 1.0;
  double new_cost = rollout(x0, step_length, thesis ? std::numeric_limits<double>::infinity() : state.cost);

  if (!thesis) {
    while (!(new_cost < state.cost) && step_length > settings_.min_step) {
      step_length *= 0.5;
      new_cost = rollout(x0, step_length, state.cost);
    }
  }
  if (thesis && settings_.damp_divergence) {
    // The thesis' full step unless it diverges: a non-finite prediction, or (with a finite
    // divergence_ratio) a cost that explodes against the current one. The current cost is one
    // more pass over the horizon; an accepted full step is the thesis' to the bit.
    bool diverging = !std::isfinite(new_cost);
    double current_cost = std::numeric_limits<double>::quiet_NaN();
    if (!diverging && std::isfinite(settings_.divergence_ratio)) {
      current_cost = problem().totalCost(states_, inputs_, data_, costSelection());
      diverging = new_cost > settings_.divergence_ratio * std::max(current_cost, 1.0);
    }
    if (diverging) {
      if (std::isnan(current_cost)) current_cost = problem().totalCost(states_, inputs_, data_, costSelection());
      ++result.damped_steps;
      if (!dampDivergingStep(x0, current_cost, step_length, new_cost)) {
        // No damped step is finite and not worse: the current prediction stays (its gains are
        // this iteration's, about it), and further full steps from it would only repeat this.
        ++result.iterations;
        state.cost = current_cost;
        result.cost_per_iteration.push_back(current_cost);
        return StepOutcome::kStalled;
      }
    }
  }
  if (!std::isfinite(new_cost)) {
    if (thesis) {
      result.status = SolveStatus::kNumericalFailure;
      result.message = "the prediction diverged";
      return StepOutcome::kFailed;
    }
    state.regularisation = std::max(state.regularisation * 10.0, 1e-6);
    return StepOutcome::kContinue;
  }
  ++result.iterations;
  if (!thesis && !(new_cost < state.cost)) {
    // No step decreases the cost: the current trajectory is (locally) optimal at this μ.
    state.regularisation *= 10.0;
    result.cost_per_iteration.push_back(state.cost);
    return state.regularisation > 1e6 ? StepOutcome::kConverged : StepOutcome::kContinue;
  }
  const double decrease = (state.cost - new_cost) / std::max(1.0, std::abs(state.cost));
  std::swap(states_, candidate_states_);
  std::swap(inputs_, candidate_inputs_);
  linearisation_kept_ = false;  // a new prediction: linearise about it
  state.cost = new_cost;
  result.cost_per_iteration.push_back(state.cost);
  if (thesis) return StepOutcome::kContinue;
  state.regularisation = std::max(state.regularisation / 10.0, settings_.initial_regularisation);
  return decrease < settings_.relative_tolerance ? StepOutcome::kConverged : StepOutcome::kContinue;
}

bool TlocSolver::dampDivergingStep(const State& x0, double current_cost, double& step_length, double& new_cost) {
  // Halve α as kImproved's line search does, from the full step that diverged.
  while (!(new_cost <= current_cost) && step_length > settings_.min_step) {
    step_length *= 0.5;
    new_cost = rollout(x0, step_length, current_cost);
  }
  return new_cost <= current_cost;  // false for NaN too
}

void TlocSolver::finalise(double cost, SolveResult& result) {
  result.states = states_;
  result.inputs = inputs_;
  result.cost = cost;
  // The policy: the last gains' feedback about the accepted prediction, u_ff = predicted inputs.
  AffinePolicy& policy = result.policy;
  policy.sample_time_s = problem().sampleTime_s();
  policy.resize(steps_);
  for (std::size_t n = 0; n < static_cast<std::size_t>(steps_); ++n) {
    policy.gain[n] = riccati_.gains()[n].leftCols<kX>();
    policy.x_ref[n] = states_[n];
    policy.u_ff[n] = inputs_[n];
  }
}

}  // namespace doggy::solvers
