#pragma once
// From a thrown ball to a batting task (t_d, p_d, v_d) of thesis §5.4, or to the reason why none
// is issued. The head swings into the ball (docs/ball.md, "The contact"):
//  1. the first touch of the contact sphere (doggy/ball/hitting_region.hpp) opens the contacts:
//     none, the ball misses the region;
//  2. the contact is a choice: at a contact time τ after the release the head centre p_d may be
//     anywhere on the contact circle (contact.hpp) of the ball centre b(τ), with the normal
//     n = (b − p_d)/(r_h + r_b). The times are those from the first touch while the ball stays
//     in the front-hemisphere shell R² + r² ≤ |b − c|² ≤ (R + r)², no earlier than the tracking
//     time + the shortest lead time (else too soon); the points those that joint angles inside
//     the limits reach (else outside the joint limits). A coarse grid over (τ, circle angle);
//  3. v_d, tangent to the head sphere at p_d (two unknowns), such that the rebound (impact.hpp:
//     sticking or sliding as the impact model says) flies with drag down through the target's
//     height at the target: Gauss–Newton on the landing point, the Jacobian the flight's
//     analytic landing Jacobian times central differences of the (algebraic) impact map,
//     started from the closed-form drag-free sticking rebound through the target. The grid
//     points are refined in the order of their drag-free |v_d|;
//  4. a refined contact is accepted when its landing error is within max_landing_error_m, |v_d|
//     within max_head_speed_mps, the ball approaches the head ((v_b − v_d)·n < 0) and does not
//     touch it earlier (contact.hpp: the head on its great circle over the last
//     kEarlierTouchWindow_s); of the accepted, the smallest |v_d| (the least the MPC must
//     deliver, and the least sensitive to where the head actually is);
//  5. the timing: issued tracking_time_s after the release or later so that t_d ≤ the longest
//     lead time; every task issued has passed problems::validateTask.
// Nothing is forced: a throw that fails gets the status of its nearest miss and a one-line reason.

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

/// How far back the earlier-touch check follows the head and the ball (contact.hpp).
inline constexpr double kEarlierTouchWindow_s = 0.1;
inline constexpr double kEarlierTouchSample_s = 0.001;

enum class HitStatus {
  kHit,                 ///< a task is issued; its rebound lands within max_landing_error_m
  kMissesRegion,        ///< the ball never touches the contact sphere
  kOutsideJointLimits,  ///< no contact point on any contact circle is reachable inside the joint limits
  kTooSoon,             ///< every contact comes before the shortest lead time after the tracking time
  kHeadTooSlow,         ///< the contacts that land on the target need |v_d| above max_head_speed_mps
  kBeyondFriction,      ///< the nearest landing found needs a tangential rebound the friction cannot give
  kTargetUnreachable,   ///< no contact lands near the target for another reason (earlier touch, …)
  kTaskCheckFailed,     ///< problems::validateTask refused the task (never expected)
};

/// The status's name in throws.csv and summary.json: hit, misses_region, outside_joint_limits,
/// too_soon, head_too_slow, beyond_friction, target_unreachable, task_check_failed.
std::string_view statusName(HitStatus status);

/// One contact: when, where the head centre is, the normal.
struct Contact {
  double time_s = 0.0;  ///< after the release
  ball::BallState ball;
  Eigen::Vector3d head_centre_m = Eigen::Vector3d::Zero();  ///< p_d, on the head-centre sphere
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();        ///< unit, head centre → ball centre
  double circle_angle_rad = 0.0;
  double normal_dot_radial = 1.0;                           ///< n·r̂: 1 radial, 0 at the hemisphere's rim
};

/// An orthonormal basis of the plane tangent to the head-centre sphere at radial direction r̂
/// (columns).
Eigen::Matrix<double, 3, 2> tangentBasis(const Eigen::Vector3d& radial);

/// The head velocity chosen for one contact and the rebound it gives.
struct HeadVelocityChoice {
  Eigen::Vector3d head_velocity_mps = Eigen::Vector3d::Zero();  ///< v_d, tangent to the sphere at p_d
  ImpactResult rebound;
  std::optional<ball::DescendingCrossing> landing;  ///< nothing: it never comes down through the target height
  double landing_error_m = 0.0;  ///< horizontal distance of the landing point from the target; ∞ without landing
  int iterations = 0;
};

/// The drag-free sticking v_d (closed form): the sticking rebound v_d + e (v_d − v_b)·n n, an
/// affine plane of velocities, meets the drag-free parabolas through the target (Δ/T − gT/2) at
/// the roots of a quadratic in T; of those descending at the target, the smaller |v_d|.
std::optional<Eigen::Vector3d> dragFreeHeadVelocity(const Contact& contact, const Eigen::Vector3d& pivot_m,
                                                    const Eigen::Vector3d& target_m, const ball::BallParameters& ball);

/// ∂(landing x, y)/∂(v_d in tangentBasis coordinates), 2×2: the flight's landing Jacobian times
/// central differences of the impact map. Nothing without a landing.
std::optional<Eigen::Matrix2d> landingJacobian(const Contact& contact, const Eigen::Vector3d& pivot_m,
                                               const Eigen::Vector3d& head_velocity_mps, double target_height_m,
                                               const ball::BallParameters& ball);

/// Gauss–Newton on the landing point over v_d from `start` (tangent); unconstrained: the bounds
/// are the planner's to check. Stops at 1 µm, after 25 iterations, or when |v_d| passes
/// 4 × max_head_speed_mps.
HeadVelocityChoice chooseHeadVelocity(const Contact& contact, const Eigen::Vector3d& pivot_m,
                                      const Eigen::Vector3d& target_m, const Eigen::Vector3d& start_mps,
                                      const ball::BallParameters& ball);

/// What became of one throw.
struct HitPlan {
  HitStatus status = HitStatus::kMissesRegion;
  std::string reason;  ///< one line; empty for a hit
  std::optional<ball::ContactSphereCrossing> first_touch;  ///< set unless kMissesRegion
  std::optional<Contact> contact;                  ///< the chosen contact (a hit), or the nearest miss's
  std::optional<Eigen::Vector3d> joint_angles_rad; ///< at p_d, when set
  double issue_time_s = 0.0;       ///< after the release: the task's time zero
  problems::HitTask task;          ///< t_d after issue_time_s, p_d, v_d; set with contact
  std::optional<HeadVelocityChoice> choice;  ///< set when v_d was chosen
  double earlier_touch_clearance_m = 0.0;    ///< of the chosen contact (contact.hpp)
  int contacts_refined = 0;                  ///< grid points Gauss–Newton ran on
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
  const ball::HittingRegion& region() const { return region_; }

 private:
  void setTiming(HitPlan& plan) const;
  void checkTask(HitPlan& plan) const;

  ball::BallParameters ball_;
  robot::RobotParameters robot_;
  problems::BattingConfig batting_;
  ball::HittingRegion region_;
  double longest_lead_s_ = 0.0;
};

}  // namespace doggy::ball_task
