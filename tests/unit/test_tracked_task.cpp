// The task from the tracker (problems/ball_task/tracked_task.hpp): never from an unconfirmed or
// uncertain track; the predicted first touch on clean synthetic throws close to the truth.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include "doggy/ball/throws.hpp"
#include "doggy/ball_task/tracked_task.hpp"
#include "doggy/perception/camera_geometry.hpp"
#include "doggy/perception/synthetic_candidates.hpp"

namespace doggy::ball_task {
namespace {

struct Fixture {
  robot::RobotParameters robot = robot::loadParameters(robot::defaultParameterFile());
  ball::BallParameters ball = ball::loadBallParameters(ball::defaultBallFile());
  problems::BattingConfig batting = problems::loadBattingConfig(problems::defaultBattingConfigFile());
};

TEST(TrackedTask, NoTaskWithoutAConfirmedTrack) {
  const Fixture f;
  const TaskIssuer issuer(f.ball, f.robot, f.batting);
  const perception::TrackerSettings settings = perception::defaultTrackerSettings(f.ball.ball);
  perception::Track track;
  track.status = perception::TrackStatus::kTentative;
  track.estimate.mean << 3.0, 0.0, 1.8, -6.0, 0.0, 1.0, 0.4;
  track.estimate.covariance = perception::BallCovariance::Identity() * 1e-8;
  const TrackedTask tentative = issuer.decide(&track, true, settings, {4.0, 0.0, 1.5}, true);
  EXPECT_EQ(tentative.decision, TaskDecision::kNotConfirmed);
  EXPECT_FALSE(tentative.plan.has_value());
  EXPECT_EQ(issuer.decide(nullptr, false, settings, {4.0, 0.0, 1.5}, true).decision, TaskDecision::kNoTrack);
  // Confirmed but with a metre of uncertainty: not trusted either.
  track.status = perception::TrackStatus::kConfirmed;
  track.estimate.covariance = perception::BallCovariance::Identity();
  const TrackedTask uncertain = issuer.decide(&track, true, settings, {4.0, 0.0, 1.5}, true);
  ASSERT_TRUE(uncertain.prediction.has_value());
  EXPECT_EQ(uncertain.decision, TaskDecision::kUncertain);
  EXPECT_FALSE(uncertain.plan.has_value());
  // Confirmed and certain: planned (issued or the planner's status, never forced).
  track.estimate.covariance = perception::BallCovariance::Identity() * 1e-8;
  const TrackedTask trusted = issuer.decide(&track, true, settings, {4.0, 0.0, 1.5}, true);
  ASSERT_TRUE(trusted.plan.has_value());
  EXPECT_EQ(trusted.decision == TaskDecision::kIssued, trusted.plan->status == HitStatus::kHit);
}

// 30 aimed throws, plain scene: the first touch predicted 300 ms before the true one is within
// 4 cm and 10 ms of it for at least 90 % of the throws.
TEST(TrackedTask, PredictionOnCleanThrowsIsCloseToTheTruth) {
  const Fixture f;
  const ball::ThrowGenerator generator(f.ball, f.robot);
  const TaskIssuer issuer(f.ball, f.robot, f.batting);
  const perception::RigKinematics rig(f.robot);
  std::vector<double> point_errors, time_errors;
  for (int i = 0; i < 40 && point_errors.size() < 30; ++i) {
    const ball::Throw thrown = generator.generate(21, i);
    const auto truth = ball::firstContactSphereCrossing(thrown.release, issuer.region(), f.ball.ball);
    if (!truth) continue;
    const double yaw = std::atan2(thrown.thrower_m.y(), thrown.thrower_m.x());
    perception::SyntheticCandidateSource source(rig.cameraPoses(yaw, Eigen::Vector2d::Zero()), f.ball.ball,
                                                thrown.release, thrown.thrower_m, truth->time_s - 0.3, {},
                                                static_cast<std::uint64_t>(100 + i));
    perception::Tracker tracker(perception::defaultTrackerSettings(f.ball.ball));
    while (auto frame = source.next()) tracker.process(*frame);
    const TrackedTask task = issuer.decide(tracker.chosen(), true, tracker.settings(), thrown.thrower_m, false);
    if (!task.prediction) {
      point_errors.push_back(1e9);
      time_errors.push_back(1e9);
      continue;
    }
    point_errors.push_back((task.prediction->ball.position_m - truth->ball.position_m).norm());
    time_errors.push_back(std::abs(task.prediction->time_s - truth->time_s));
  }
  ASSERT_EQ(point_errors.size(), 30U);
  std::sort(point_errors.begin(), point_errors.end());
  std::sort(time_errors.begin(), time_errors.end());
  std::printf("first touch at 300 ms: point error median %.4f m, 90th %.4f m; time error 90th %.4f s\n",
              point_errors[15], point_errors[26], time_errors[26]);
  EXPECT_LT(point_errors[26], 0.04);
  EXPECT_LT(time_errors[26], 0.010);
}

}  // namespace
}  // namespace doggy::ball_task
