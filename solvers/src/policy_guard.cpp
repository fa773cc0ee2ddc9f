#include "doggy/solvers/policy_guard.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

#include <fmt/format.h>

namespace doggy::solvers {
namespace {

using problems::Model;

/// Largest excess of the link angles of states[first, last) beyond the joint range (0 inside,
/// infinite for a non-finite angle).
double jointExcess_rad(const problems::HardConstraints& limits, const std::vector<State>& states, std::size_t first,
                       std::size_t last) {
  double excess = 0.0;
  for (std::size_t n = first; n < std::min(last, states.size()); ++n) {
    for (int i = 0; i < 3; ++i) {
      const double q = states[n](Model::kQ + i);
      if (!std::isfinite(q)) return std::numeric_limits<double>::infinity();
      excess = std::max({excess, q - limits.joint_upper_rad(i), limits.joint_lower_rad(i) - q});
    }
  }
  return excess;
}

/// Largest |u_ff,i| of steps [first, last) (infinite for a non-finite entry).
double feedForwardPeak_Nm(const AffinePolicy& policy, std::size_t first, std::size_t last) {
  double peak = 0.0;
  for (std::size_t n = first; n < std::min(last, policy.u_ff.size()); ++n) {
    const double here = policy.u_ff[n].cwiseAbs().maxCoeff();
    if (!std::isfinite(here)) return std::numeric_limits<double>::infinity();
    peak = std::max(peak, here);
  }
  return peak;
}

/// Checks one window's bounds; sets the refusal (and returns false) when one is exceeded.
bool windowKeepsBounds(const char* window, double joint_excess_rad, double joint_margin_rad, double feed_forward_Nm,
                       double torque_limit_factor, double torque_limit_Nm, PolicyRefusal joint_refusal,
                       PolicyRefusal torque_refusal, PolicyAssessment& a) {
  if (joint_excess_rad > joint_margin_rad) {
    a.refusal = joint_refusal;
    a.detail = fmt::format("its {} prediction leaves the joint range by {:.3g} rad (> {} rad)", window,
                           joint_excess_rad, joint_margin_rad);
    return false;
  }
  if (feed_forward_Nm > torque_limit_factor * torque_limit_Nm) {
    a.refusal = torque_refusal;
    a.detail = fmt::format("its {} feed-forward reaches {:.3g} N m (> {} τ_lim = {:.3g} N m)", window,
                           feed_forward_Nm, torque_limit_factor, torque_limit_factor * torque_limit_Nm);
    return false;
  }
  return true;
}

}  // namespace

const char* toString(PolicyRefusal refusal) {
  switch (refusal) {
    case PolicyRefusal::kNone: return "accepted";
    case PolicyRefusal::kMalformed: return "malformed";
    case PolicyRefusal::kNonFinite: return "non-finite";
    case PolicyRefusal::kCost: return "cost";
    case PolicyRefusal::kPlayedJointRange: return "played joint range";
    case PolicyRefusal::kPlayedFeedForward: return "played feed-forward";
    case PolicyRefusal::kHorizonJointRange: return "horizon joint range";
    case PolicyRefusal::kHorizonFeedForward: return "horizon feed-forward";
  }
  return "unknown";
}

PolicyAssessment assessPolicy(const problems::HardConstraints& limits, const SolveResult& result, int played_steps,
                              const PolicyGuardSettings& settings) {
  PolicyAssessment a;
  const AffinePolicy& policy = result.policy;
  const std::size_t steps = static_cast<std::size_t>(policy.steps());
  const std::size_t played = played_steps <= 0 ? steps : std::min(steps, static_cast<std::size_t>(played_steps));
  // The prediction x_0..x_N: step n's state is states[n], so the played window is states[0, played].
  a.played_joint_excess_rad = jointExcess_rad(limits, result.states, 0, played + 1);
  a.horizon_joint_excess_rad = jointExcess_rad(limits, result.states, 0, result.states.size());
  a.played_feed_forward_Nm = feedForwardPeak_Nm(policy, 0, played);
  a.horizon_feed_forward_Nm = feedForwardPeak_Nm(policy, 0, steps);
  if (steps == 0 || result.states.size() != steps + 1) {
    a.refusal = PolicyRefusal::kMalformed;
    a.detail = fmt::format("its policy has {} steps and its prediction {} states", steps, result.states.size());
  } else if (!policy.allFinite()) {
    a.refusal = PolicyRefusal::kNonFinite;
    a.detail = "its policy has a non-finite entry";
  } else if (!std::isfinite(result.cost) || result.cost > settings.max_cost) {
    a.refusal = PolicyRefusal::kCost;
    a.detail = std::isfinite(result.cost)
                   ? fmt::format("its cost {:.3g} exceeds {:.3g}", result.cost, settings.max_cost)
                   : fmt::format("its cost {} is not finite", result.cost);
  } else if (windowKeepsBounds("played", a.played_joint_excess_rad, settings.played_joint_margin_rad,
                               a.played_feed_forward_Nm, settings.played_torque_limit_factor, limits.torque_limit_Nm,
                               PolicyRefusal::kPlayedJointRange, PolicyRefusal::kPlayedFeedForward, a)) {
    windowKeepsBounds("horizon", a.horizon_joint_excess_rad, settings.horizon_joint_margin_rad,
                      a.horizon_feed_forward_Nm, settings.horizon_torque_limit_factor, limits.torque_limit_Nm,
                      PolicyRefusal::kHorizonJointRange, PolicyRefusal::kHorizonFeedForward, a);
  }
  return a;
}

AffinePolicy holdPosePolicy(const Gain& fallback_gain, const State& x_now, const problems::HardConstraints& limits,
                            const PolicyGuardSettings& settings, int steps, double sample_time_s) {
  State x_hold = State::Zero();
  for (int i = 0; i < 3; ++i) {
    const double lower = limits.joint_lower_rad(i) + settings.hold_margin_rad;
    const double upper = limits.joint_upper_rad(i) - settings.hold_margin_rad;
    // A non-finite reading holds the middle of the range rather than a NaN reference.
    const double q = std::isfinite(x_now(Model::kQ + i)) ? x_now(Model::kQ + i) : 0.5 * (lower + upper);
    x_hold(Model::kQ + i) = std::clamp(q, lower, upper);
    x_hold(Model::kTheta + i) = x_hold(Model::kQ + i);  // unloaded belt: θ = q
  }
  AffinePolicy policy;
  policy.sample_time_s = sample_time_s;
  policy.resize(steps);
  for (int n = 0; n < steps; ++n) {
    const auto j = static_cast<std::size_t>(n);
    policy.u_ff[j].setZero();
    policy.gain[j] = -fallback_gain;  // the policy's u = u_ff + K (x − x_ref)
    policy.x_ref[j] = x_hold;
  }
  return policy;
}

}  // namespace doggy::solvers
