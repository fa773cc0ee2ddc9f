#pragma once
// The policy guard: the one gate between any solver and the plant or the firmware
// (docs/safety.md). A policy reaches the motors only if, by its own prediction, it is finite,
// stays inside the joint range and commands feed-forward torques the motors can nearly give.
// The solvers' joint and torque limits are soft (thesis eq. (5.6), (5.7): barriers in the cost)
// or hard only at convergence, so a diverging or unconverged iteration can hand on a policy that
// winds a joint through its end stop; the guard refuses it, and the caller keeps the previous
// policy while that is still valid or holds the current pose (holdPosePolicy).
//
// Two windows, because a receding-horizon controller plays only the first steps of a policy:
//   played   the first `played_steps` steps — what the loop may run before a newer policy
//            replaces it (MPC: a few camera periods; open loop and export: the whole policy):
//            tight bounds;
//   horizon  the rest of the prediction, which is never played as it stands but tells whether
//            the solve is sane: loose bounds (an unconverged four-iteration TLOC predicts
//            overshoots late in the horizon that the next solves correct).

#include <string>

#include "doggy/problems/batting_problem.hpp"
#include "doggy/solvers/affine_policy.hpp"
#include "doggy/solvers/solver.hpp"

namespace doggy::solvers {

struct PolicyGuardSettings {
  /// Steps of the played window in MPC: 25 samples = 100 ms = five camera periods, so a policy
  /// may be kept over four failed or refused solves after its own.
  int played_steps = 25;
  /// The played window may leave the joint range by this much (rad): the soft barriers allow a
  /// few mrad, a runaway leaves by radians.
  double played_joint_margin_rad = 0.1;
  /// |u_ff| over the played window at most this multiple of τ_lim (eq. (5.7)). The current limit
  /// clips what the motors cannot give, so the bound does not shape normal motion: it catches a
  /// policy that has lost touch with the robot. Measured (docs/safety.md): the thesis TLOC's
  /// open-loop policies on the bench tasks plan up to 7 τ_lim, its MPC solves at a new goal up to
  /// 10.8 τ_lim; runaways command 10³–10⁸ N m.
  double played_torque_limit_factor = 10.0;
  double horizon_joint_margin_rad = 2.5;
  double horizon_torque_limit_factor = 40.0;
  /// A cost above this counts as not finite (a diverged rollout's cost overflows long before).
  double max_cost = 1e15;
  /// A kept policy is still valid while the state read is this close (rad, every joint angle)
  /// to the policy's reference at the step it would play.
  double max_tracking_error_rad = 0.1;
  /// The held pose stays this far inside the joint range (rad).
  double hold_margin_rad = 0.05;
};

/// Why the guard refused a policy (the first reason found, in this order).
enum class PolicyRefusal {
  kNone,                 ///< accepted
  kMalformed,            ///< empty, or the prediction's length does not match the policy's
  kNonFinite,            ///< a non-finite gain, feed-forward or reference
  kCost,                 ///< the cost is not finite or above max_cost
  kPlayedJointRange,     ///< the played window leaves the joint range by more than its margin
  kPlayedFeedForward,    ///< the played window's |u_ff| exceeds its multiple of τ_lim
  kHorizonJointRange,
  kHorizonFeedForward,
};
/// "accepted", "malformed", "non-finite", "cost", "played joint range", "played feed-forward",
/// "horizon joint range", "horizon feed-forward" (the spelling of solves.csv's guard column).
const char* toString(PolicyRefusal refusal);

/// What the guard measured of one policy and its prediction, and its verdict.
struct PolicyAssessment {
  PolicyRefusal refusal = PolicyRefusal::kNone;
  std::string detail;  ///< one phrase with the figure, for a refusal
  double played_joint_excess_rad = 0.0;   ///< largest excess beyond the joint range, played window
  double played_feed_forward_Nm = 0.0;    ///< largest |u_ff,i| in the played window
  double horizon_joint_excess_rad = 0.0;  ///< over the whole prediction
  double horizon_feed_forward_Nm = 0.0;   ///< over the whole policy

  bool accepted() const { return refusal == PolicyRefusal::kNone; }
};

/// Assesses `result` (which must carry a policy: hasPolicy(result.status)) against `limits`:
/// refused when the policy or prediction is not finite or empty, the cost is not finite or above
/// max_cost, or one of the two windows' bounds is exceeded. `played_steps` ≤ 0 means the whole
/// policy is played (open loop, export).
PolicyAssessment assessPolicy(const problems::HardConstraints& limits, const SolveResult& result, int played_steps,
                              const PolicyGuardSettings& settings = {});

/// The position controller the guard falls back to (the thesis' microcontroller falls back to
/// position control, §5.5.4): u = −K_fb (x − x_hold) for `steps` steps, x_hold the current
/// link angles clamped hold_margin_rad inside the joint range, at rest, with the motors at the
/// links' angles (gravity is compensated by springs on the robot, thesis §3.2, so the hold needs
/// no feed-forward). K_fb is the firmware's fallback LQR gain (firmware_export.hpp:
/// fallbackLqrGain), the same position controller the firmware falls back to.
AffinePolicy holdPosePolicy(const Gain& fallback_gain, const State& x_now, const problems::HardConstraints& limits,
                            const PolicyGuardSettings& settings, int steps, double sample_time_s);

}  // namespace doggy::solvers
