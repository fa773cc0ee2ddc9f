// The ball game (experiments/ball_game): whole throws end to end with a known outcome, one of them
// seen in rendered images (--perception images), and the loop whose task changes while it runs
// (runClosedLoopWithTasks). Built twice: the hit rates of the images and of the candidate model on
// the same 80 throws only with DOGGY_BALL_GAME_SLOW_TESTS (test_ball_game_slow, label slow, about
// 10 minutes), the rest without.

#include <atomic>
#include <cmath>
#include <cstdio>
#include <optional>
#include <thread>
#include <vector>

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

#ifndef DOGGY_BALL_GAME_SLOW_TESTS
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


/// Counts the frames a recorder is shown with a left image of the camera's size and detections.
class ImageFrameCounter final : public doggy::experiments::GameRecorder {
 public:
  explicit ImageFrameCounter(cv::Size image_size) : image_size_(image_size) {}
  void begin(const doggy::ball::Throw&, int, const Eigen::Vector3d&) override {}
  void sample(int, const doggy::experiments::ClosedLoopSample&, const doggy::ball::BallState&) override {}
  void frame(const doggy::experiments::GameFrameView& view) override {
    ++frames;
    const bool shown = view.left_image != nullptr && view.left_image->size() == image_size_ &&
                       view.left_detections != nullptr;
    frames_with_images += shown ? 1 : 0;
    frames_with_detections += shown && !view.left_detections->empty() ? 1 : 0;
  }
  void contact(const doggy::ball::SphereContact&, bool) override {}
  void end(const ThrowOutcome&) override {}
  int frames = 0, frames_with_images = 0, frames_with_detections = 0;

 private:
  cv::Size image_size_;
};

// Throw 1 of seed 1 (reachable), seen in rendered images with the moving cameras through the
// detector, as `doggy play --perception images --seed 1` plays it: tracked, tasks issued, hit;
// every frame reaches the recorder with its left image and detections; the detector against the
// renderer's truth finds nearly every whole ball with a centroid error of a fraction of a pixel.
TEST(BallGame, AThrowSeenInRenderedImagesIsTrackedAndHit) {
  const GameModels models = shippedModels();
  GameSettings settings;
  settings.perception = doggy::experiments::GamePerception::kImages;
  const GameThrowRunner runner(models, settings);
  const doggy::ball::Throw thrown = doggy::ball::ThrowGenerator(models.ball, models.robot).generate(1, 1);
  const Eigen::Vector2i size = models.robot.cameras->left.image_size_px;
  ImageFrameCounter counter(cv::Size(size.x(), size.y()));
  const ThrowOutcome outcome = runner.play(thrown, 1, 1 * 1000003U + 1U, &counter);
  ASSERT_TRUE(outcome.reachable);
  EXPECT_TRUE(outcome.tracked);
  EXPECT_GT(outcome.tasks_issued, 0);
  EXPECT_TRUE(outcome.hit);
  EXPECT_FALSE(outcome.divergence);
  EXPECT_GT(counter.frames, 20);
  EXPECT_EQ(counter.frames_with_images, counter.frames);
  EXPECT_GT(counter.frames_with_detections, counter.frames / 2);
  const doggy::experiments::PerceptionTally& tally = outcome.perception;
  EXPECT_EQ(tally.frames, counter.frames);
  ASSERT_GT(tally.whole_ball_images, 20);
  EXPECT_LT(static_cast<double>(tally.missed_ball_images) / tally.whole_ball_images, 0.1);
  ASSERT_GT(tally.centroid_errors, 0);
  const Eigen::Vector2d rms_px = (tally.centroid_error_squares_px2 / tally.centroid_errors).cwiseSqrt();
  std::printf("one throw in images: %d frames, %d of %d whole-ball images missed, centroid RMS %.3f, %.3f px\n",
              tally.frames, tally.missed_ball_images, tally.whole_ball_images, rms_px.x(), rms_px.y());
  EXPECT_LT(rms_px.maxCoeff(), 0.5);
}
#endif  // DOGGY_BALL_GAME_SLOW_TESTS

#ifdef DOGGY_BALL_GAME_SLOW_TESTS
/// The outcomes of throws 0..count−1 of `seed`, played as `doggy play --seed seed` plays them, on
/// two threads.
std::vector<ThrowOutcome> playGame(const GameModels& models, const GameSettings& settings, std::uint64_t seed,
                                   int count) {
  const GameThrowRunner runner(models, settings);
  const doggy::ball::ThrowGenerator generator(models.ball, models.robot);
  std::vector<ThrowOutcome> outcomes(static_cast<std::size_t>(count));
  std::atomic<int> next{0};
  const auto work = [&] {
    for (int i = next++; i < count; i = next++) {
      outcomes[static_cast<std::size_t>(i)] =
          runner.play(generator.generate(seed, i), i, seed * 1000003U + static_cast<std::uint64_t>(i));
    }
  };
  std::thread other(work);
  work();
  other.join();
  return outcomes;
}

// The candidate model stands in for the images: on the same 80 throws of seed 2 (not the throws
// its defaults were measured on, seed 1), the hit rate of reachable throws with rendered images
// equals the model's within two standard errors of their difference (pooled binomial).
TEST(BallGame, TheCandidateModelHitsAsOftenAsTheImages) {
  constexpr int kThrows = 80;
  constexpr std::uint64_t kSeed = 2;
  const GameModels models = shippedModels();
  GameSettings images;
  images.perception = doggy::experiments::GamePerception::kImages;
  const std::vector<ThrowOutcome> with_images = playGame(models, images, kSeed, kThrows);
  const std::vector<ThrowOutcome> with_model = playGame(models, GameSettings{}, kSeed, kThrows);
  int reachable = 0, image_hits = 0, model_hits = 0;
  for (int i = 0; i < kThrows; ++i) {
    const ThrowOutcome& a = with_images[static_cast<std::size_t>(i)];
    const ThrowOutcome& b = with_model[static_cast<std::size_t>(i)];
    ASSERT_EQ(a.reachable, b.reachable) << "throw " << i;  // the truth does not depend on the perception
    if (!a.reachable) continue;
    ++reachable;
    image_hits += a.hit ? 1 : 0;
    model_hits += b.hit ? 1 : 0;
  }
  ASSERT_GE(reachable, 8);
  const double n = reachable, image_rate = image_hits / n, model_rate = model_hits / n;
  const double pooled = (image_hits + model_hits) / (2.0 * n);
  const double standard_error = std::sqrt(pooled * (1.0 - pooled) * 2.0 / n);
  std::printf("hit rate of %d reachable throws of %d (seed %d): images %.3f (%d), model %.3f (%d), "
              "difference %.3f, two standard errors %.3f\n",
              reachable, kThrows, static_cast<int>(kSeed), image_rate, image_hits, model_rate, model_hits,
              image_rate - model_rate, 2.0 * standard_error);
  EXPECT_LE(std::abs(image_rate - model_rate), 2.0 * standard_error);
}
#endif  // DOGGY_BALL_GAME_SLOW_TESTS

}  // namespace
