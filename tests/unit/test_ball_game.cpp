// The ball game (experiments/ball_game): whole throws end to end with a known outcome, and the
// loop whose task changes while it runs (runClosedLoopWithTasks).

#include <cmath>
#include <optional>

#include <gtest/gtest.h>

#include "closed_loop.hpp"
#include "doggy/ball/ball_parameters.hpp"
#include "doggy/ball/throws.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "doggy/robot/parameters.hpp"
#include "game_throw.hpp"
#include "support/thesis_task.hpp"

namespace {

using doggy::experiments::GameModels;
using doggy::experiments::GameSettings;
using doggy::experiments::GameThrowRunner;
using doggy::experiments::ThrowOutcome;

GameModels shippedModels() {
  GameModels models;
  models.robot = doggy::robot::loadParameters(doggy::robot::defaultParameterFile());
  models.ball = doggy::ball::loadBallParameters(doggy::ball::defaultBallFile());
  models.batting = doggy::problems::loadBattingConfig(doggy::problems::defaultBattingConfigFile());
  return models;
}

/// The first throw of seed 1 that satisfies `wanted` (the generator's order).
template <typename Wanted>
doggy::ball::Throw firstThrow(const GameModels& models, const GameThrowRunner& runner, Wanted wanted, int& index) {
  const doggy::ball::ThrowGenerator generator(models.ball, models.robot);
  for (index = 0; index < 50; ++index) {
    doggy::ball::Throw thrown = generator.generate(1, index);
    if (wanted(thrown, runner)) return thrown;
  }
  ADD_FAILURE() << "no such throw among the first 50";
  return generator.generate(1, 0);
}

// A throw the hitting planner hits on its true flight: seen, tracked, planned, hit by the MPC,
// and the rebound lands within 0.5 m of the thrower; the robot is back at rest afterwards, no
// joint left its range and every solve kept the camera period's budget of the guard.
TEST(BallGame, AReachableThrowIsHitBackToTheThrower) {
  const GameModels models = shippedModels();
  const GameThrowRunner runner(models, GameSettings{});
  int index = 0;
  ThrowOutcome outcome;
  const doggy::ball::ThrowGenerator generator(models.ball, models.robot);
  for (index = 0; index < 20; ++index) {
    outcome = runner.play(generator.generate(1, index), index, 7);
    if (outcome.reachable) break;
  }
  ASSERT_TRUE(outcome.reachable) << "no reachable throw among the first 20 of seed 1";
  EXPECT_TRUE(outcome.tracked);
  EXPECT_GT(outcome.tasks_issued, 0);
  EXPECT_TRUE(outcome.hit) << "throw " << index;
  EXPECT_TRUE(outcome.landed);
  EXPECT_LT(outcome.landing_error_m, 0.5) << "throw " << index;
  EXPECT_LT(outcome.contact_offset_m, 0.1);
  EXPECT_FALSE(outcome.divergence);
  EXPECT_EQ(outcome.joint_limit_excess_rad, 0.0);
  EXPECT_TRUE(outcome.returned_to_rest);
  EXPECT_EQ(outcome.failed_solves, 0);
}

// A throw that passes the hitting region by: never a task, never a touch, the robot waits at rest.
TEST(BallGame, AThrowPastTheRegionIsLeftAlone) {
  const GameModels models = shippedModels();
  const GameThrowRunner runner(models, GameSettings{});
  int index = 0;
  const doggy::ball::Throw thrown = firstThrow(
      models, runner, [](const doggy::ball::Throw& t, const GameThrowRunner&) { return !t.aimed; }, index);
  const ThrowOutcome outcome = runner.play(thrown, index, 7);
  EXPECT_FALSE(outcome.reachable);
  EXPECT_EQ(outcome.true_status, "misses_region");
  EXPECT_EQ(outcome.tasks_issued, 0);
  EXPECT_FALSE(outcome.touched);
  EXPECT_FALSE(outcome.hit);
  EXPECT_TRUE(outcome.returned_to_rest);
  EXPECT_FALSE(outcome.divergence);
}

// The same throw and seed play the same game (the solve times aside).
TEST(BallGame, TheSameSeedPlaysTheSameThrow) {
  const GameModels models = shippedModels();
  const GameThrowRunner runner(models, GameSettings{});
  const doggy::ball::Throw thrown = doggy::ball::ThrowGenerator(models.ball, models.robot).generate(1, 1);
  const ThrowOutcome a = runner.play(thrown, 1, 11), b = runner.play(thrown, 1, 11);
  EXPECT_EQ(a.hit, b.hit);
  EXPECT_EQ(a.tasks_issued, b.tasks_issued);
  EXPECT_EQ(a.solves, b.solves);
  if (a.landed) {
    EXPECT_EQ(a.landing_m, b.landing_m);
  }
}

// runClosedLoopWithTasks: a task whose hit sample is past or beyond the horizon is never solved
// as a hit (the loop waits); a valid one is, and its t_d counts down with the samples.
TEST(ClosedLoopWithTasks, StaleAndFarTasksAreWaitedOut) {
  const GameModels models = shippedModels();
  doggy::experiments::ClosedLoopSettings settings;
  settings.duration_s = 0.2;
  const doggy::problems::HitTask task = doggy::test::thesisTask();
  for (const int hit_sample : {-5, 0, 100000}) {
    const auto result = doggy::experiments::runClosedLoopWithTasks(
        models.robot, models.batting, settings,
        [&](int, const doggy::robot::PlantSample&) { return doggy::experiments::SampleTask{task, hit_sample}; },
        [](int, const doggy::experiments::ClosedLoopSample&) {});
    for (const auto& solve : result.solves) EXPECT_FALSE(solve.hit_task) << hit_sample;
  }
  settings.mode = doggy::experiments::ClosedLoopMode::kOpenLoop;
  EXPECT_THROW(doggy::experiments::runClosedLoopWithTasks(
                   models.robot, models.batting, settings,
                   [](int, const doggy::robot::PlantSample&) { return doggy::experiments::SampleTask{}; },
                   [](int, const doggy::experiments::ClosedLoopSample&) {}),
               std::invalid_argument);
}

}  // namespace
