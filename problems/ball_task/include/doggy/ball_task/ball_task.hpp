#pragma once
// From a thrown ball to a batting task (t_d, p_d, v_d) of thesis §5.4, or to the reason why none
// is issued:
//  1. the contact: the first touch of the contact sphere (doggy/ball/hitting_region.hpp) gives
//     the contact time, p_d (the head centre on its sphere, on the ray towards the ball) and the
//     contact normal n, which is that ray; joint angles inside the limits must reach p_d;
//  2. the timing: the task is issued when the tracker first predicts (tracking_time_s after the
//     release) or later, so that t_d (contact time − issue time) is at most the longest lead
//     time; a contact too close to the release for the shortest lead time is too soon;
//  3. v_d: tangent to the head-centre sphere at p_d, hence perpendicular to n (the head's normal
//     speed at the contact is zero), chosen so that the rebound (impact.hpp) flies with drag to
//     the target: the rebound's normal speed is e times the incoming one whatever v_d is, and in
//     sticking contact its tangential velocity equals v_d; so v_d is the tangential rebound
//     velocity that lands the ball on the target — two unknowns, solved by Gauss–Newton on the
//     landing point with the analytic landing Jacobian, projected onto |v_d| ≤ max_head_speed_mps
//     and onto the sticking set |v_d − v_ball,t| ≤ μ (1 + e) |v_ball,n| (so the rebound does not
//     depend on the uncertain μ). The landing point is where the rebound comes down through the
//     target's height;
//  4. the task check: every task issued has passed problems::validateTask.
// Nothing is forced: a throw that fails a step gets that step's status and a one-line reason.

#include <optional>
#include <string>
#include <string_view>

#include <Eigen/Core>

#include "doggy/ball/ball_parameters.hpp"
#include "doggy/ball/flight.hpp"
#include "doggy/ball/hitting_region.hpp"
#include "doggy/ball_task/impact.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "doggy/problems/task.hpp"
#include "doggy/robot/parameters.hpp"

namespace doggy::ball_task {

enum class HitStatus {
  kHit,                 ///< a task is issued; its rebound lands within max_landing_error_m
  kMissesRegion,        ///< the ball never touches the contact sphere
  kOutsideJointLimits,  ///< it touches it first where no joint angles inside the limits put the head
  kTooSoon,             ///< the contact comes before the shortest lead time after the tracking time
  kHeadTooSlow,         ///< the target needs |v_d| above max_head_speed_mps
  kBeyondFriction,      ///< the target needs a tangential rebound the friction cannot give
  kTargetUnreachable,   ///< the rebound cannot land near the target for another reason
  kTaskCheckFailed,     ///< problems::validateTask refused the task (never expected)
};

/// The status's name in throws.csv and summary.json: hit, misses_region, outside_joint_limits,
/// too_soon, head_too_slow, beyond_friction, target_unreachable, task_check_failed.
std::string_view statusName(HitStatus status);

/// The head velocity chosen for one contact and the rebound it gives.
struct HeadVelocityChoice {
  Eigen::Vector3d head_velocity_mps = Eigen::Vector3d::Zero();  ///< v_d, ⟂ n
  ImpactResult rebound;
  std::optional<ball::DescendingCrossing> landing;  ///< nothing: it never comes down through the target height
  double landing_error_m = 0.0;  ///< horizontal distance of the landing point from the target; ∞ without landing
  bool speed_bound_active = false;
  bool friction_bound_active = false;
  int iterations = 0;
};

/// v_d for a ball `ball_at_contact` touching the head along `normal` (unit, head → ball), such that
/// the rebound lands at `target_m` (at its height); see step 3 above.
HeadVelocityChoice chooseHeadVelocity(const ball::BallState& ball_at_contact, const Eigen::Vector3d& normal,
                                      const Eigen::Vector3d& target_m, const ball::BallParameters& ball);

/// What became of one throw.
struct HitPlan {
  HitStatus status = HitStatus::kMissesRegion;
  std::string reason;  ///< one line; empty for a hit
  std::optional<ball::ContactSphereCrossing> contact;  ///< set unless kMissesRegion
  std::optional<Eigen::Vector3d> joint_angles_rad;     ///< at p_d, when reachable
  double issue_time_s = 0.0;       ///< after the release: the task's time zero
  problems::HitTask task;          ///< t_d after issue_time_s, p_d, v_d; set from kTooSoon on
  std::optional<HeadVelocityChoice> choice;  ///< set when v_d was chosen
};

class HitPlanner {
 public:
  /// Throws std::invalid_argument when the batting horizon cannot hold the shortest lead time.
  HitPlanner(const ball::BallParameters& ball, const robot::RobotParameters& robot,
             const problems::BattingConfig& batting);

  /// The plan for a ball released in `release` whose rebound should land at `target_m`.
  HitPlan plan(const ball::BallState& release, const Eigen::Vector3d& target_m) const;

  /// The longest t_d issued: the lead-time range's upper end, capped by the horizon − T_s.
  double longestLeadTime_s() const { return longest_lead_s_; }

 private:
  void chooseTiming(HitPlan& plan) const;
  void chooseVelocity(HitPlan& plan, const Eigen::Vector3d& target_m) const;
  void checkTask(HitPlan& plan) const;

  ball::BallParameters ball_;
  robot::RobotParameters robot_;
  problems::BattingConfig batting_;
  ball::HittingRegion region_;
  double longest_lead_s_ = 0.0;
};

}  // namespace doggy::ball_task
