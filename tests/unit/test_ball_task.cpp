// From throws to batting tasks: every issued task passes the task check, its contact is the
// first touch, its v_d is tangent and bounded, its rebound lands where reported; the statuses of
// the throws that get no task.

#include <cmath>
#include <map>

#include <gtest/gtest.h>

#include "doggy/ball/throws.hpp"
#include "doggy/ball_task/ball_task.hpp"
#include "doggy/robot/kinematics.hpp"

namespace {

using namespace doggy;
using ball_task::HitStatus;

struct Fixture {
  robot::RobotParameters robot = robot::loadParameters(robot::defaultParameterFile());
  ball::BallParameters ball = ball::loadBallParameters(ball::defaultBallFile());
  problems::BattingConfig batting = problems::loadBattingConfig(problems::defaultBattingConfigFile());
};

/// The rebound of a plan flown independently: the impact with v_d, then the flight to the target height.
Eigen::Vector3d flownLanding(const Fixture& f, const ball_task::HitPlan& plan, const Eigen::Vector3d& target) {
  const ball_task::ImpactResult r = ball_task::impact(plan.contact->ball.velocity_m_per_s, plan.task.velocity_mps,
                                                      plan.contact->normal, f.ball.impact, f.ball.ball.mass_kg);
  const auto landing = ball::descendingCrossing({plan.contact->ball.position_m, r.rebound_velocity_m_per_s}, target.z(),
                                                f.ball.ball, 5.0);
  EXPECT_TRUE(landing.has_value());
  return landing ? landing->state.position_m : Eigen::Vector3d::Constant(NAN);
}

TEST(BallTask, EveryIssuedTaskPassesTheTaskCheckOverManyThrows) {
  const Fixture f;
  const ball::ThrowGenerator generator(f.ball, f.robot);
  const ball_task::HitPlanner planner(f.ball, f.robot, f.batting);
  const robot::RigidChain chain = robot::makeRigidChain(f.robot);
  std::map<HitStatus, int> counts;
  for (int i = 0; i < 300; ++i) {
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
    EXPECT_NO_THROW(problems::validateTask(plan.task, f.robot.geometry, f.batting.horizon_s, f.robot.sample_time_s,
                                           f.batting.task_tolerances));
    // The timing: t_d in the lead-time range, the contact at issue time + t_d.
    EXPECT_GE(plan.task.hit_time_s, f.ball.hitting.lead_time_s.min);
    EXPECT_LE(plan.task.hit_time_s, planner.longestLeadTime_s() + 1e-12);
    EXPECT_GE(plan.issue_time_s, f.ball.hitting.tracking_time_s);
    // p_d reached by joint angles inside the limits; the ball touches the head there.
    EXPECT_LT((chain.headPosition(*plan.joint_angles_rad) - plan.task.position_m).norm(), 1e-9);
    const ball::BallState at_contact = ball::fly(t.release, plan.issue_time_s + plan.task.hit_time_s, f.ball.ball);
    EXPECT_NEAR((at_contact.position_m - plan.task.position_m).norm(), f.ball.impact.head_radius_m + f.ball.ball.radius_m(), 1e-6);
    // ... and not earlier: 5 ms before, the ball is still outside the contact sphere.
    const ball::BallState before = ball::fly(t.release, plan.contact->time_s - 0.005, f.ball.ball);
    EXPECT_GT((before.position_m - ball::makeHittingRegion(f.robot, f.ball).pivot_m).norm(),
              ball::makeHittingRegion(f.robot, f.ball).contactRadius_m());
    // v_d tangent (⟂ the normal, which is radial) and within the speed bound.
    EXPECT_LT(std::abs(plan.task.velocity_mps.dot(plan.contact->normal)), 1e-12);
    EXPECT_LE(plan.task.velocity_mps.norm(), f.ball.hitting.max_head_speed_mps * (1.0 + 1e-8));
    EXPECT_TRUE(plan.choice->rebound.sticking);
    // The landing reported is the landing flown; its error within the limit.
    const Eigen::Vector3d landing = flownLanding(f, plan, t.return_target_m);
    EXPECT_LT((landing - plan.choice->landing->state.position_m).norm(), 1e-9);
    EXPECT_NEAR((landing.head<2>() - t.return_target_m.head<2>()).norm(), plan.choice->landing_error_m, 1e-9);
    EXPECT_LE(plan.choice->landing_error_m, f.ball.hitting.max_landing_error_m);
  }
  EXPECT_GT(counts[HitStatus::kHit], 100);
  EXPECT_EQ(counts[HitStatus::kTaskCheckFailed], 0);
}

TEST(BallTask, AReachableTargetIsHitExactly) {
  // A target 1.5 m in front at 1 m height is within the first-touch rebound's reach for most
  // throws: Gauss–Newton lands the ball on it to the micrometre.
  Fixture f;
  f.ball.throws.return_target = ball::ReturnTarget::kPoint;
  f.ball.throws.return_target_point_m = {1.5, 0.0, 1.0};
  f.ball.hitting.max_landing_error_m = 0.5;
  const ball::ThrowGenerator generator(f.ball, f.robot);
  const ball_task::HitPlanner planner(f.ball, f.robot, f.batting);
  int hits = 0, exact = 0;
  for (int i = 0; i < 100; ++i) {
    const ball::Throw t = generator.generate(21, i);
    const ball_task::HitPlan plan = planner.plan(t.release, t.return_target_m);
    if (plan.status != HitStatus::kHit) continue;
    ++hits;
    const Eigen::Vector3d landing = flownLanding(f, plan, t.return_target_m);
    EXPECT_NEAR((landing.head<2>() - t.return_target_m.head<2>()).norm(), plan.choice->landing_error_m, 1e-9);
    if (plan.choice->landing_error_m < 1e-5) {
      ++exact;
      EXPECT_FALSE(plan.choice->speed_bound_active && plan.choice->friction_bound_active);
    }
  }
  EXPECT_GT(hits, 50);
  EXPECT_GT(exact, hits / 2);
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
  // Released 1.5 m above the pivot-top, falling straight onto the head: contact after ~0.1 s.
  const ball_task::HitPlan plan = planner.plan({{0.0, 0.0, 3.0}, {0.0, 0.0, -2.0}}, {4.0, 0.0, 1.5});
  EXPECT_EQ(plan.status, HitStatus::kTooSoon) << plan.reason;
}

TEST(BallTask, ASlowHeadCannotSendTheBallFar) {
  Fixture f;
  f.ball.hitting.max_head_speed_mps = 0.05;
  f.ball.hitting.max_landing_error_m = 0.5;
  const ball_task::HitPlanner planner(f.ball, f.robot, f.batting);
  const ball::ThrowGenerator generator(f.ball, f.robot);
  int slow = 0;
  for (int i = 0; i < 60; ++i) {
    const ball::Throw t = generator.generate(21, i);
    const ball_task::HitPlan plan = planner.plan(t.release, t.return_target_m);
    if (plan.status == HitStatus::kHeadTooSlow) {
      ++slow;
      EXPECT_TRUE(plan.choice->speed_bound_active);
      EXPECT_GT(plan.choice->landing_error_m, f.ball.hitting.max_landing_error_m);
    }
    if (plan.status == HitStatus::kHit) {
      EXPECT_LE(plan.task.velocity_mps.norm(), 0.05 * (1.0 + 1e-8));
    }
  }
  EXPECT_GT(slow, 5);
}

TEST(BallTask, NoFrictionLeavesOnlyTheMirrorRebound) {
  Fixture f;
  f.ball.impact.friction_coefficient = 0.0;
  const ball_task::HitPlanner planner(f.ball, f.robot, f.batting);
  const ball::ThrowGenerator generator(f.ball, f.robot);
  int checked = 0;
  for (int i = 0; i < 40; ++i) {
    const ball::Throw t = generator.generate(21, i);
    const ball_task::HitPlan plan = planner.plan(t.release, t.return_target_m);
    if (!plan.choice) continue;
    // Without friction the only sticking v_d is the ball's own tangential velocity.
    const Eigen::Vector3d v = plan.contact->ball.velocity_m_per_s;
    const Eigen::Vector3d tangential = v - v.dot(plan.contact->normal) * plan.contact->normal;
    if (tangential.norm() <= f.ball.hitting.max_head_speed_mps) {
      EXPECT_LT((plan.task.velocity_mps - tangential).norm(), 1e-9);
      ++checked;
    }
  }
  EXPECT_GT(checked, 10);
}

}  // namespace
