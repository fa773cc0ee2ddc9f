// The contact sphere, the joint-reachable head positions and the throw generator: aimed throws
// pass through the hitting region, the others do not; a seed and an index name one throw.

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "doggy/ball/hitting_region.hpp"
#include "doggy/ball/throws.hpp"
#include "doggy/robot/kinematics.hpp"

namespace {

using namespace doggy;

struct Fixture {
  robot::RobotParameters robot = robot::loadParameters(robot::defaultParameterFile());
  ball::BallParameters ball = ball::loadBallParameters(ball::defaultBallFile());
  ball::HittingRegion region = ball::makeHittingRegion(robot, ball);
};

TEST(HittingRegion, JointAnglesReproduceTheDirectionInsideTheLimits) {
  const Fixture f;
  const robot::RigidChain chain = robot::makeRigidChain(f.robot);
  int reachable = 0;
  for (int i = 0; i < 400; ++i) {
    const double polar = 1.3 * (i % 20) / 19.0, azimuth = 2.0 * std::numbers::pi * (i / 20) / 20.0 - 3.1;
    const Eigen::Vector3d d(std::sin(polar) * std::cos(azimuth), std::sin(polar) * std::sin(azimuth), std::cos(polar));
    const auto q = ball::jointAnglesTowards(f.robot, d);
    // cos(polar) = c2 c3 (eq. (3.1)): reachable iff cos(polar) ≥ cos(60°) cos(35°) for these limits.
    const bool expected = std::cos(polar) >= std::cos(f.robot.joints.upper_limit_rad[1]) * std::cos(f.robot.joints.upper_limit_rad[2]) - 1e-9;
    EXPECT_EQ(q.has_value(), expected) << "polar " << polar << " azimuth " << azimuth;
    if (!q) continue;
    ++reachable;
    EXPECT_TRUE(((*q).array() >= f.robot.joints.lower_limit_rad.array()).all());
    EXPECT_TRUE(((*q).array() <= f.robot.joints.upper_limit_rad.array()).all());
    const Eigen::Vector3d head = chain.headPosition(*q);
    EXPECT_LT((head - (f.region.pivot_m + f.region.head_centre_radius_m * d)).norm(), 1e-9);
  }
  EXPECT_GT(reachable, 300);
}

TEST(HittingRegion, CrossingIsOnTheContactSphereFacingTheBall) {
  const Fixture f;
  // A ball flying straight at the pivot along −x at head height.
  const ball::BallState start{{4.0, 0.0, f.region.pivot_m.z()}, {-8.0, 0.0, 0.0}};
  ball::BallProperties no_gravity = f.ball.ball;
  no_gravity.gravity_m_per_s2 = 1e-12;
  const auto crossing = ball::firstContactSphereCrossing(start, f.region, no_gravity);
  ASSERT_TRUE(crossing.has_value());
  EXPECT_NEAR((crossing->ball.position_m - f.region.pivot_m).norm(), f.region.contactRadius_m(), 1e-9);
  EXPECT_NEAR(crossing->normal.x(), 1.0, 1e-9);
  EXPECT_NEAR((crossing->head_centre_m - f.region.pivot_m).norm(), f.region.head_centre_radius_m, 1e-12);
  // Head and ball surfaces touch: centre distance r_h + r_b.
  EXPECT_NEAR((crossing->ball.position_m - crossing->head_centre_m).norm(),
              f.region.head_radius_m + f.region.ball_radius_m, 1e-9);
  // Straight at head height the head would have to be horizontal: beyond the joint limits.
  EXPECT_EQ(ball::regionPassage(start, f.region, f.robot, no_gravity), ball::RegionPassage::kOutsideJointLimits);
  // Flying away, it never touches.
  EXPECT_FALSE(ball::firstContactSphereCrossing({start.position_m, -start.velocity_m_per_s}, f.region, no_gravity));
}

TEST(Throws, ReleaseVelocityHitsTheAimPointWithDrag) {
  const Fixture f;
  const Eigen::Vector3d from(5.0, 1.0, 1.5), aim(0.3, 0.1, 2.1);
  const auto v = ball::releaseVelocityThrough(from, aim, 0.8, f.ball.ball);
  ASSERT_TRUE(v.has_value());
  EXPECT_LT((ball::fly({from, *v}, 0.8, f.ball.ball).position_m - aim).norm(), 1e-9);
  // Drag makes it faster than the drag-free parabola's release.
  const Eigen::Vector3d parabola = (aim - from) / 0.8 - 0.5 * f.ball.ball.gravity() * 0.8;
  EXPECT_GT(v->norm(), parabola.norm() + 0.05);
}

TEST(Throws, AimedThrowsPassThroughTheRegionOthersDoNot) {
  const Fixture f;
  const ball::ThrowGenerator generator(f.ball, f.robot);
  int aimed = 0;
  const int count = 200;
  for (int i = 0; i < count; ++i) {
    const ball::Throw t = generator.generate(7, i);
    const ball::RegionPassage passage = ball::regionPassage(t.release, f.region, f.robot, f.ball.ball);
    EXPECT_EQ(passage == ball::RegionPassage::kThrough, t.aimed) << "throw " << i;
    aimed += t.aimed ? 1 : 0;
    // The thrower in the configured ranges, in front of the robot.
    const double distance = t.thrower_m.head<2>().norm();
    EXPECT_GE(distance, f.ball.throws.distance_m.min);
    EXPECT_LE(distance, f.ball.throws.distance_m.max);
    EXPECT_LE(std::abs(std::atan2(t.thrower_m.y(), t.thrower_m.x())), f.ball.throws.azimuth_half_range_rad + 1e-12);
    EXPECT_GE(t.flight_time_s, f.ball.throws.flight_time_s.min);
    EXPECT_LE(t.flight_time_s, f.ball.throws.flight_time_s.max);
    EXPECT_LT((ball::fly(t.release, t.flight_time_s, f.ball.ball).position_m - t.aim_point_m).norm(), 1e-8);
    EXPECT_EQ(t.return_target_m, t.thrower_m);
  }
  // The share aimed is the configured 0.8 within binomial spread (σ ≈ 0.028 at n = 200).
  EXPECT_NEAR(static_cast<double>(aimed) / count, f.ball.throws.aimed_fraction, 0.1);
}

TEST(Throws, SeedAndIndexNameOneThrow) {
  const Fixture f;
  const ball::ThrowGenerator generator(f.ball, f.robot);
  const ball::Throw a = generator.generate(3, 5), b = generator.generate(3, 5);
  EXPECT_EQ(a.release.velocity_m_per_s, b.release.velocity_m_per_s);
  EXPECT_EQ(a.thrower_m, b.thrower_m);
  EXPECT_NE(generator.generate(4, 5).thrower_m, a.thrower_m);
  EXPECT_NE(generator.generate(3, 6).thrower_m, a.thrower_m);
}

TEST(Throws, ARegionTheJointsCannotReachIsRefused) {
  Fixture f;
  f.ball.throws.aimed_fraction = 1.0;
  // Pitch and roll locked within ±0.001 rad: the hitting region shrinks to a point near the top.
  f.robot.joints.lower_limit_rad.tail<2>().setConstant(-1e-3);
  f.robot.joints.upper_limit_rad.tail<2>().setConstant(1e-3);
  const ball::ThrowGenerator generator(f.ball, f.robot);
  EXPECT_THROW(generator.generate(1, 0), ball::ThrowError);
}

}  // namespace
