// The contact sphere, its first crossing and the joint-reachable head positions (hitting_region.hpp).

#include "doggy/ball/hitting_region.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

namespace doggy::ball {
namespace {

// The crossing search samples the flight every 5 ms: at the 15 m/s of a hard throw the ball
// moves 7.5 cm, so only a graze less than a millimetre deep could fall between two samples.
constexpr double kContactSample_s = 0.005;
constexpr int kBisections = 45;
// Rounding slack of the joint-limit check and of the forward-kinematics check of the result.
constexpr double kAngleSlack_rad = 1e-12;
constexpr double kKinematicsCheck_m = 1e-9;
// Roll candidates tried between the limits, besides zero and the pitch-limit ones.
constexpr int kRollSamples = 64;

double contactGap_m(const BallState& state, const HittingRegion& region) {
  return (state.position_m - region.pivot_m).norm() - region.contactRadius_m();
}

/// The time in [0, span] where the gap, positive at 0 and not at span, reaches zero.
double bisectGap(const BallState& start, double span, const HittingRegion& region, const BallProperties& ball) {
  double outside = 0.0, inside = span;
  for (int i = 0; i < kBisections; ++i) {
    const double middle = 0.5 * (outside + inside);
    (contactGap_m(fly(start, middle, ball), region) > 0.0 ? outside : inside) = middle;
  }
  return 0.5 * (outside + inside);
}

ContactSphereCrossing makeCrossing(double time_s, const BallState& state, const HittingRegion& region) {
  const Eigen::Vector3d normal = (state.position_m - region.pivot_m).normalized();
  return ContactSphereCrossing{time_s, state, region.pivot_m + region.head_centre_radius_m * normal, normal};
}

bool inside(double value, double lower, double upper) {
  return value >= lower - kAngleSlack_rad && value <= upper + kAngleSlack_rad;
}

double wrapAngle(double angle) { return std::remainder(angle, 2.0 * std::numbers::pi); }

/// The roll angles to try, smallest |roll| first: zero, those that put the pitch at its limits
/// (d_z = cos q2 cos q3, eq. (3.1)), and a grid over the roll range.
std::vector<double> rollCandidates(const robot::JointParameters& joints, double d_z) {
  std::vector<double> rolls{0.0};
  for (const double pitch_limit : {joints.lower_limit_rad[1], joints.upper_limit_rad[1]}) {
    const double c3 = d_z / std::cos(pitch_limit);
    if (std::abs(c3) <= 1.0) rolls.insert(rolls.end(), {std::acos(c3), -std::acos(c3)});
  }
  for (int i = 0; i <= kRollSamples; ++i) {
    rolls.push_back(joints.lower_limit_rad[2] + (joints.upper_limit_rad[2] - joints.lower_limit_rad[2]) * i / kRollSamples);
  }
  std::stable_sort(rolls.begin(), rolls.end(), [](double a, double b) { return std::abs(a) < std::abs(b); });
  return rolls;
}

/// Yaw and pitch for a given roll, if inside the limits: eq. (3.1) reads d = R_z(q1) (s2 c3, s3, ·)
/// in x, y and d_z = c2 c3.
std::optional<Eigen::Vector3d> anglesWithRoll(const robot::JointParameters& joints, const Eigen::Vector3d& d, double roll) {
  if (!inside(roll, joints.lower_limit_rad[2], joints.upper_limit_rad[2])) return std::nullopt;
  const double c3 = std::cos(roll), s3 = std::sin(roll);
  const double c2 = d.z() / c3;
  if (std::abs(c2) > 1.0) return std::nullopt;
  for (const double pitch : {std::acos(c2), -std::acos(c2)}) {
    const double yaw = wrapAngle(std::atan2(d.y(), d.x()) - std::atan2(s3, std::sin(pitch) * c3));
    const Eigen::Vector3d q(yaw, pitch, roll);
    if (inside(yaw, joints.lower_limit_rad[0], joints.upper_limit_rad[0]) &&
        inside(pitch, joints.lower_limit_rad[1], joints.upper_limit_rad[1])) {
      return q;
    }
  }
  return std::nullopt;
}

}  // namespace

HittingRegion makeHittingRegion(const robot::RobotParameters& robot, const BallParameters& ball) {
  return HittingRegion{robot::pitchRollPivot(robot.geometry), robot.geometry.roll_to_head_m, ball.impact.head_radius_m,
                       ball.ball.radius_m()};
}

std::optional<ContactSphereCrossing> firstContactSphereCrossing(const BallState& start, const HittingRegion& region,
                                                                const BallProperties& ball, double max_time_s) {
  if (contactGap_m(start, region) <= 0.0) return std::nullopt;
  BallState sample = start;
  for (double t = 0.0; t < max_time_s && sample.position_m.z() >= 0.0; t += kContactSample_s) {
    const double span = std::min(kContactSample_s, max_time_s - t);
    const BallState next = fly(sample, span, ball);
    if (contactGap_m(next, region) <= 0.0) {
      const double offset_s = bisectGap(sample, span, region, ball);
      return makeCrossing(t + offset_s, fly(sample, offset_s, ball), region);
    }
    sample = next;
  }
  return std::nullopt;
}

std::optional<Eigen::Vector3d> jointAnglesTowards(const robot::RobotParameters& robot, const Eigen::Vector3d& direction) {
  if (!(direction.norm() > 0.0) || !direction.allFinite()) return std::nullopt;
  const Eigen::Vector3d d = direction.normalized();
  const robot::RigidChain chain = robot::makeRigidChain(robot);
  const Eigen::Vector3d target_m = robot::pitchRollPivot(robot.geometry) + robot.geometry.roll_to_head_m * d;
  for (const double roll : rollCandidates(robot.joints, d.z())) {
    const std::optional<Eigen::Vector3d> q = anglesWithRoll(robot.joints, d, roll);
    if (q && (chain.headPosition(*q) - target_m).norm() <= kKinematicsCheck_m) return q;
  }
  return std::nullopt;
}

RegionPassage regionPassage(const BallState& start, const HittingRegion& region, const robot::RobotParameters& robot,
                            const BallProperties& ball) {
  const std::optional<ContactSphereCrossing> crossing = firstContactSphereCrossing(start, region, ball);
  if (!crossing) return RegionPassage::kMissesContactSphere;
  return jointAnglesTowards(robot, crossing->normal) ? RegionPassage::kThrough : RegionPassage::kOutsideJointLimits;
}

}  // namespace doggy::ball
