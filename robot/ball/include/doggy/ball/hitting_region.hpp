#pragma once
// Where the head can meet the ball. Every head centre lies on the sphere of radius R
// (roll_to_head_m) about the pitch/roll pivot (eq. (3.1)); a ball of radius r_b touches a head of
// radius r_h whose centre is on that sphere once the ball centre is within R + r_h + r_b of the
// pivot: the contact sphere. The first time the ball centre reaches the contact sphere from
// outside, the nearest head position — the head centre on the ray from the pivot to the ball —
// touches it first; the contact normal is that ray. It is a hit position only if joint angles
// inside the limits put the head there (the joint-reachable cap of the sphere).

#include <optional>

#include <Eigen/Core>

#include "doggy/ball/ball_parameters.hpp"
#include "doggy/ball/flight.hpp"
#include "doggy/robot/kinematics.hpp"
#include "doggy/robot/parameters.hpp"

namespace doggy::ball {

/// The contact sphere of a robot and a ball.
struct HittingRegion {
  Eigen::Vector3d pivot_m = Eigen::Vector3d::Zero();  ///< centre of the head-centre sphere
  double head_centre_radius_m = 0.0;                 ///< R
  double head_radius_m = 0.0;                        ///< r_h
  double ball_radius_m = 0.0;                        ///< r_b
  double contactRadius_m() const { return head_centre_radius_m + head_radius_m + ball_radius_m; }
};

HittingRegion makeHittingRegion(const robot::RobotParameters& robot, const BallParameters& ball);

/// The first touch of the contact sphere.
struct ContactSphereCrossing {
  double time_s = 0.0;             ///< after the start of the flight
  BallState ball;                  ///< the ball at that time
  Eigen::Vector3d head_centre_m;   ///< p_d: the head centre touching the ball
  Eigen::Vector3d normal;          ///< unit, from the head centre towards the ball centre
};

/// How long the crossing search follows a flight at most; it also stops when the ball falls
/// below the ground (z < 0).
inline constexpr double kMaxContactSearch_s = 5.0;

/// The first time the ball centre comes within contactRadius_m of the pivot, from outside; nothing
/// if it never does before it reaches the ground or the search's end, or starts inside.
std::optional<ContactSphereCrossing> firstContactSphereCrossing(const BallState& start, const HittingRegion& region,
                                                                const BallProperties& ball,
                                                                double max_time_s = kMaxContactSearch_s);

/// Joint angles (yaw, pitch, roll) inside the joint limits that put the rigid head centre on the
/// ray from the pivot along `direction` (any length), or nothing if no such angles exist. Of the
/// redundant solutions, the one with the smallest |roll|. Checked against the chain's forward
/// kinematics before it is returned.
std::optional<Eigen::Vector3d> jointAnglesTowards(const robot::RobotParameters& robot, const Eigen::Vector3d& direction);

/// Whether a flight passes through the hitting region: it touches the contact sphere, and there
/// at a joint-reachable head position.
enum class RegionPassage { kMissesContactSphere, kOutsideJointLimits, kThrough };

RegionPassage regionPassage(const BallState& start, const HittingRegion& region, const robot::RobotParameters& robot,
                            const BallProperties& ball);

}  // namespace doggy::ball
