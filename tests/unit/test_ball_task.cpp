// From throws to batting tasks with the head swinging into the ball: the contact circle and the
// earlier-touch check against closed forms and constructed cases; the drag-free start and the
// landing Jacobian against a drag-free flight and finite differences; over many throws every
// issued task checked independently (task check, geometry, approach, no earlier touch, landing
// within the limit); the statuses of the throws that get none.

#include <cmath>
#include <map>
#include <random>

#include <gtest/gtest.h>

#include "doggy/ball/throws.hpp"
#include "doggy/ball_task/ball_task.hpp"
#include "doggy/ball_task/contact.hpp"
#include "doggy/robot/kinematics.hpp"

namespace {

using namespace doggy;
using ball_task::HitStatus;

struct Fixture {
  robot::RobotParameters robot = robot::loadParameters(robot::defaultParameterFile());
  ball::BallParameters ball = ball::loadBallParameters(ball::defaultBallFile());
  problems::BattingConfig batting = problems::loadBattingConfig(problems::defaultBattingConfigFile());
  ball::HittingRegion region() const { return ball::makeHittingRegion(robot, ball); }
  double contactDistance() const { return ball.impact.head_radius_m + ball.ball.radius_m(); }
};

Eigen::Vector3d randomUnit(std::mt19937_64& random) {
  std::normal_distribution<double> normal;
  return Eigen::Vector3d(normal(random), normal(random), normal(random)).normalized();
}

TEST(BallTask, TheContactCircleIsOnTheHeadSphereAtContactDistance) {
  const Fixture f;
  const ball::HittingRegion region = f.region();
  const double big_r = region.head_centre_radius_m, r = f.contactDistance();
  std::mt19937_64 random(5);
  std::uniform_real_distribution<double> depth(big_r - r + 1e-6, big_r + r - 1e-6), angle(0.0, 6.3);
  int non_radial = 0;
  for (int i = 0; i < 500; ++i) {
    const double d = depth(random);
    const Eigen::Vector3d ball_m = region.pivot_m + d * randomUnit(random);
    const auto circle = ball_task::contactCircle(ball_m, region.pivot_m, big_r, r);
    ASSERT_TRUE(circle.has_value());
    const Eigen::Vector3d p = circle->point(angle(random));
    EXPECT_NEAR((p - region.pivot_m).norm(), big_r, 1e-12);
    EXPECT_NEAR((p - ball_m).norm(), r, 1e-12);
    const Eigen::Vector3d n = (ball_m - p) / r, radial = (p - region.pivot_m) / big_r;
    EXPECT_NEAR(n.dot(radial), ball_task::normalDotRadial(d, big_r, r), 1e-12);
    non_radial += n.dot(radial) < 0.99 ? 1 : 0;
  }
  EXPECT_GT(non_radial, 400);
  // Empty beyond the shell.
  EXPECT_FALSE(ball_task::contactCircle(region.pivot_m + (big_r + r + 1e-3) * Eigen::Vector3d::UnitZ(), region.pivot_m, big_r, r));
  EXPECT_FALSE(ball_task::contactCircle(region.pivot_m + (big_r - r - 1e-3) * Eigen::Vector3d::UnitZ(), region.pivot_m, big_r, r));
}

TEST(BallTask, TheHeadBeforeTheContactMovesOnItsGreatCircleAtVd) {
  const Fixture f;
  const Eigen::Vector3d pivot = f.region().pivot_m, p = pivot + 1.01 * Eigen::Vector3d(0.6, 0.0, 0.8);
  const Eigen::Vector3d v(0.0, 1.5, 0.0);
  for (const double s : {0.01, 0.05, 0.1}) {
    EXPECT_NEAR((ball_task::headCentreBefore(p, v, pivot, s) - pivot).norm(), 1.01, 1e-12);
  }
  const double h = 1e-6;  // the velocity at the contact, by differences: v_d
  const Eigen::Vector3d velocity = (p - ball_task::headCentreBefore(p, v, pivot, h)) / h;
  EXPECT_LT((velocity - v).norm(), 1e-5);
  // Arc length: |v_d| s.
  const Eigen::Vector3d before = ball_task::headCentreBefore(p, v, pivot, 0.2);
  EXPECT_NEAR(1.01 * std::acos((before - pivot).normalized().dot((p - pivot).normalized())), 0.3, 1e-9);
}

TEST(BallTask, ABallThatWasInsideTheHeadTouchedEarlier) {
  const Fixture f;
  const ball::BallProperties& props = f.ball.ball;  // the drag-free closed form below: c_d plays no part
  const Eigen::Vector3d pivot = f.region().pivot_m, p = pivot + 1.01 * Eigen::Vector3d::UnitZ();
  const double r = f.contactDistance();
  const Eigen::Vector3d at = p + r * Eigen::Vector3d::UnitZ();
  // Falling slowly onto the top of a still head: 0.1 s earlier it rose through the head (it was
  // 2 cm below the contact point, inside the head).
  const ball::BallState slow{at, {0.0, 0.0, -0.3}};
  // Closed form without drag: b(τ − s) = b − v s + ½ g s².
  const auto parabola = [&props](const ball::BallState& c) {
    return [&props, c](double s) { return Eigen::Vector3d(c.position_m - c.velocity_m_per_s * s + 0.5 * props.gravity() * s * s); };
  };
  const double touched = ball_task::earlierTouchClearance_m(parabola(slow), p, Eigen::Vector3d::Zero(), pivot, r, 0.1, 0.001);
  EXPECT_LT(touched, 0.0);
  // A fast ball coming down onto the same point from the front does not.
  const ball::BallState fast{at, {-4.0, 0.0, -3.0}};
  EXPECT_GT(ball_task::earlierTouchClearance_m(parabola(fast), p, Eigen::Vector3d::Zero(), pivot, r, 0.1, 0.001), 0.0);
  // A head swinging along −x at 2 m/s into a ball resting in mid-air, 1 cm off its path's end
  // along +x: the swing ran through it.
  const Eigen::Vector3d side = p + r * Eigen::Vector3d::UnitY();
  const auto resting = [side](double) { return side; };
  EXPECT_GT(ball_task::earlierTouchClearance_m(resting, p, {-2.0, 0.0, 0.0}, pivot, r, 0.1, 0.001), -1e-12);
  const Eigen::Vector3d ahead = ball_task::headCentreBefore(p, {-2.0, 0.0, 0.0}, pivot, 0.05);
  const auto in_path = [ahead](double) { return Eigen::Vector3d(ahead + Eigen::Vector3d(0.0, 0.0, 0.01)); };
  EXPECT_LT(ball_task::earlierTouchClearance_m(in_path, p, {-2.0, 0.0, 0.0}, pivot, r, 0.1, 0.001), 0.0);
}

/// A contact on the circle of a ball in the shell, the ball coming at the head.
ball_task::Contact someContact(const Fixture& f, double depth_m, double angle_rad, const Eigen::Vector3d& velocity) {
  const ball::HittingRegion region = f.region();
  const Eigen::Vector3d ball_m = region.pivot_m + depth_m * Eigen::Vector3d(0.3, 0.1, 0.95).normalized();
  const auto circle = ball_task::contactCircle(ball_m, region.pivot_m, region.head_centre_radius_m, f.contactDistance());
  ball_task::Contact c;
  c.ball = {ball_m, velocity};
  c.head_centre_m = circle->point(angle_rad);
  c.normal = (ball_m - c.head_centre_m).normalized();
  return c;
}

TEST(BallTask, TheDragFreeStartLandsADragFreeBallExactly) {
  Fixture f;
  f.ball.ball.drag_coefficient = 0.0;
  f.ball.impact.friction_coefficient = 2.0;  // so that most of these contacts stick
  const Eigen::Vector3d pivot = f.region().pivot_m, target(4.0, 0.5, 1.5);
  int checked = 0;
  for (int k = 0; k < 12; ++k) {
    const double angle = 0.5 * k;
    const ball_task::Contact c = someContact(f, 1.15, angle, {-5.0, -0.5, -1.0});
    const auto v = ball_task::dragFreeHeadVelocity(c, pivot, target, f.ball);
    if (!v) continue;
    EXPECT_LT(std::abs(v->dot((c.head_centre_m - pivot).normalized())), 1e-12);
    const ball_task::ImpactResult hit = ball_task::impact(c.ball.velocity_m_per_s, *v, c.normal, f.ball.impact, f.ball.ball.mass_kg);
    if (!hit.sticking || !hit.approaching) continue;
    const auto landing = ball::descendingCrossing({c.ball.position_m, hit.rebound_velocity_m_per_s}, target.z(), f.ball.ball, 5.0);
    ASSERT_TRUE(landing.has_value());
    EXPECT_LT((landing->state.position_m.head<2>() - target.head<2>()).norm(), 1e-9);
    ++checked;
  }
  EXPECT_GT(checked, 3);
}

TEST(BallTask, TheLandingJacobianMatchesFiniteDifferences) {
  const Fixture f;
  const Eigen::Vector3d pivot = f.region().pivot_m;
  const double height = 1.5;
  int checked = 0;
  for (const double angle : {0.5, 2.5, 4.5}) {
    const ball_task::Contact c = someContact(f, 1.15, angle, {-5.0, -0.5, -1.0});
    const auto basis = ball_task::tangentBasis(c.head_centre_m - pivot);
    for (const Eigen::Vector2d& w : {Eigen::Vector2d(0.3, -0.8), Eigen::Vector2d(-1.5, 0.4)}) {
      const auto jacobian = ball_task::landingJacobian(c, pivot, basis * w, height, f.ball);
      if (!jacobian) continue;
      const auto landing = [&](const Eigen::Vector2d& x) {
        const auto hit = ball_task::impact(c.ball.velocity_m_per_s, basis * x, c.normal, f.ball.impact, f.ball.ball.mass_kg);
        return Eigen::Vector2d(ball::descendingCrossing({c.ball.position_m, hit.rebound_velocity_m_per_s}, height, f.ball.ball, 5.0)
                                   ->state.position_m.head<2>());
      };
      const double h = 1e-5;
      for (int j = 0; j < 2; ++j) {
        const Eigen::Vector2d dw = h * Eigen::Vector2d::Unit(j);
        const Eigen::Vector2d column = (landing(w + dw) - landing(w - dw)) / (2.0 * h);
        EXPECT_LT((column - jacobian->col(j)).norm(), 1e-6 * (1.0 + column.norm())) << angle;
      }
      ++checked;
    }
  }
  EXPECT_GE(checked, 4);
}

/// Everything an issued task must satisfy, checked from the throw's release, not from the plan.
void checkIssuedTask(const Fixture& f, const ball_task::HitPlanner& planner, const ball::Throw& t,
                     const ball_task::HitPlan& plan) {
  const ball::HittingRegion region = f.region();
  const double r = f.contactDistance();
  EXPECT_NO_THROW(problems::validateTask(plan.task, f.robot.geometry, f.batting.horizon_s, f.robot.sample_time_s,
                                         f.batting.task_tolerances));
  EXPECT_GE(plan.task.hit_time_s, f.ball.hitting.lead_time_s.min - 1e-12);
  EXPECT_LE(plan.task.hit_time_s, planner.longestLeadTime_s() + 1e-12);
  EXPECT_GE(plan.issue_time_s, f.ball.hitting.tracking_time_s);
  const robot::RigidChain chain = robot::makeRigidChain(f.robot);
  EXPECT_LT((chain.headPosition(*plan.joint_angles_rad) - plan.task.position_m).norm(), 1e-9);
  // The geometry: p_d on the head sphere, the ball r away at the contact time.
  const double contact_s = plan.issue_time_s + plan.task.hit_time_s;
  const ball::BallState ball_then = ball::fly(t.release, contact_s, f.ball.ball);
  const Eigen::Vector3d radial = (plan.task.position_m - region.pivot_m).normalized();
  EXPECT_NEAR((plan.task.position_m - region.pivot_m).norm(), region.head_centre_radius_m, 1e-12);
  EXPECT_NEAR((ball_then.position_m - plan.task.position_m).norm(), r, 1e-6);
  const Eigen::Vector3d n = (ball_then.position_m - plan.task.position_m).normalized();
  EXPECT_GE(n.dot(radial), -1e-9);  // from the front hemisphere
  // v_d tangent and bounded; the ball approaching.
  EXPECT_LT(std::abs(plan.task.velocity_mps.dot(radial)), 1e-12);
  EXPECT_LE(plan.task.velocity_mps.norm(), f.ball.hitting.max_head_speed_mps * (1.0 + 1e-9));
  EXPECT_LT((ball_then.velocity_m_per_s - plan.task.velocity_mps).dot(n), 0.0);
  // No earlier touch over the last 0.1 s, sampled every 0.5 ms from the release.
  for (double s = 0.0005; s <= std::min(0.1, contact_s); s += 0.0005) {
    const Eigen::Vector3d head = ball_task::headCentreBefore(plan.task.position_m, plan.task.velocity_mps, region.pivot_m, s);
    EXPECT_GT((ball::fly(t.release, contact_s - s, f.ball.ball).position_m - head).norm(), r) << s;
  }
  // The rebound flown from the impact model lands where reported, within the limit.
  const ball_task::ImpactResult hit =
      ball_task::impact(ball_then.velocity_m_per_s, plan.task.velocity_mps, n, f.ball.impact, f.ball.ball.mass_kg);
  const auto landing = ball::descendingCrossing({ball_then.position_m, hit.rebound_velocity_m_per_s},
                                                t.return_target_m.z(), f.ball.ball, 5.0);
  ASSERT_TRUE(landing.has_value());
  EXPECT_LT((landing->state.position_m - plan.choice->landing->state.position_m).norm(), 1e-4);
  const double error = (landing->state.position_m.head<2>() - t.return_target_m.head<2>()).norm();
  EXPECT_NEAR(error, plan.choice->landing_error_m, 1e-4);
  EXPECT_LE(error, f.ball.hitting.max_landing_error_m + 1e-4);
}

std::map<HitStatus, int> planThrows(const Fixture& f, int count, int* non_radial = nullptr) {
  const ball::ThrowGenerator generator(f.ball, f.robot);
  const ball_task::HitPlanner planner(f.ball, f.robot, f.batting);
  std::map<HitStatus, int> counts;
  for (int i = 0; i < count; ++i) {
    const ball::Throw t = generator.generate(21, i);
    const ball_task::HitPlan plan = planner.plan(t.release, t.return_target_m);
    ++counts[plan.status];
    if (!t.aimed) {
      EXPECT_TRUE(plan.status == HitStatus::kMissesRegion || plan.status == HitStatus::kOutsideJointLimits);
    }
    if (plan.status != HitStatus::kHit) {
      EXPECT_FALSE(plan.reason.empty());
      continue;
    }
    checkIssuedTask(f, planner, t, plan);
    if (non_radial && plan.contact->normal_dot_radial < 0.99) ++*non_radial;
  }
  return counts;
}

TEST(BallTask, EveryIssuedTaskIsAHitThatLandsOnTheThrower) {
  const Fixture f;
  EXPECT_DOUBLE_EQ(f.ball.hitting.max_landing_error_m, 0.5);
  const std::map<HitStatus, int> counts = planThrows(f, 120);
  EXPECT_GT(counts.at(HitStatus::kHit), 5);
  EXPECT_EQ(counts.contains(HitStatus::kTaskCheckFailed) ? counts.at(HitStatus::kTaskCheckFailed) : 0, 0);
}

TEST(BallTask, AFasterHeadReturnsMostThrowsWithNonRadialContacts) {
  // With 6 m/s allowed (what the motors give without load, eq. (2.4)) most aimed throws get a task.
  Fixture f;
  f.ball.hitting.max_head_speed_mps = 6.0;
  int non_radial = 0;
  const std::map<HitStatus, int> counts = planThrows(f, 60, &non_radial);
  EXPECT_GT(counts.at(HitStatus::kHit), 25);
  EXPECT_EQ(non_radial, counts.at(HitStatus::kHit));
}

TEST(BallTask, ANearTargetIsHitExactly) {
  Fixture f;
  f.ball.throws.return_target = ball::ReturnTarget::kPoint;
  f.ball.throws.return_target_point_m = {1.5, 0.0, 1.0};
  const ball::ThrowGenerator generator(f.ball, f.robot);
  const ball_task::HitPlanner planner(f.ball, f.robot, f.batting);
  int hits = 0, exact = 0;
  for (int i = 0; i < 60; ++i) {
    const ball::Throw t = generator.generate(21, i);
    const ball_task::HitPlan plan = planner.plan(t.release, t.return_target_m);
    if (plan.status != HitStatus::kHit) continue;
    ++hits;
    checkIssuedTask(f, planner, t, plan);
    exact += plan.choice->landing_error_m < 1e-5 ? 1 : 0;
  }
  EXPECT_GT(hits, 30);
  EXPECT_GT(exact, hits * 3 / 4);
}

TEST(BallTask, ABallFlyingAwayMissesTheRegion) {
  const Fixture f;
  const ball_task::HitPlanner planner(f.ball, f.robot, f.batting);
  const ball_task::HitPlan plan = planner.plan({{4.0, 0.0, 2.0}, {3.0, 0.0, 2.0}}, {4.0, 0.0, 1.5});
  EXPECT_EQ(plan.status, HitStatus::kMissesRegion);
  EXPECT_EQ(ball_task::statusName(plan.status), "misses_region");
}

TEST(BallTask, AContactRightAfterTheReleaseIsTooSoon) {
  const Fixture f;
  const ball_task::HitPlanner planner(f.ball, f.robot, f.batting);
  // Released 1.5 m above the pivot, thrown down onto the head: the shell is crossed within 0.25 s.
  const ball_task::HitPlan plan = planner.plan({{0.3, 0.0, 3.0}, {0.0, 0.0, -4.0}}, {4.0, 0.0, 1.5});
  EXPECT_EQ(plan.status, HitStatus::kTooSoon) << plan.reason;
}

TEST(BallTask, ASlowHeadCannotSendTheBallFar) {
  Fixture f;
  f.ball.hitting.max_head_speed_mps = 0.05;
  const std::map<HitStatus, int> counts = planThrows(f, 40);
  EXPECT_GT(counts.at(HitStatus::kHeadTooSlow), 10);
}

}  // namespace
