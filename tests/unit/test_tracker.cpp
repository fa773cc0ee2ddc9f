// The ball tracker (robot/perception/tracker.hpp, ball_ekf.hpp, assignment.hpp,
// synthetic_candidates.hpp): the assignment against brute force, the EKF's consistency over
// Monte-Carlo runs, c_d converging, confirmation and deletion, and leaf-like clutter rejected.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <random>

#include <gtest/gtest.h>

#include "doggy/ball/ball_parameters.hpp"
#include "doggy/perception/assignment.hpp"
#include "doggy/perception/ball_ekf.hpp"
#include "doggy/perception/camera_geometry.hpp"
#include "doggy/perception/synthetic_candidates.hpp"
#include "doggy/perception/tracker.hpp"
#include "doggy/robot/parameters.hpp"

namespace doggy::perception {
namespace {

ball::BallParameters shippedBall() { return ball::loadBallParameters(ball::defaultBallFile()); }

StereoPose shippedRig() {
  const RigKinematics rig(robot::loadParameters(robot::defaultParameterFile()));
  return rig.cameraPoses(0.0, Eigen::Vector2d::Zero());
}

// A throw from 4 m in front towards the robot.
ball::BallState throwFrom4m() { return {{4.0, 0.2, 1.6}, {-6.0, -0.3, 3.0}}; }

TEST(Assignment, MatchesBruteForceOnRandomMatrices) {
  std::mt19937_64 random(7);
  std::uniform_real_distribution<double> value(-5.0, 5.0);
  for (int trial = 0; trial < 200; ++trial) {
    const int n = 1 + trial % 6;
    Eigen::MatrixXd cost(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) cost(i, j) = (value(random) > 3.0) ? kForbiddenCost : value(random);
    std::vector<int> permutation(static_cast<std::size_t>(n));
    std::iota(permutation.begin(), permutation.end(), 0);
    double best = 1e300;
    do {
      double total = 0.0;
      for (int i = 0; i < n; ++i) total += cost(i, permutation[static_cast<std::size_t>(i)]);
      best = std::min(best, total);
    } while (std::next_permutation(permutation.begin(), permutation.end()));
    const std::vector<int> chosen = minimumCostAssignment(cost);
    double total = 0.0;
    std::vector<bool> used(static_cast<std::size_t>(n), false);
    for (int i = 0; i < n; ++i) {
      const int j = chosen[static_cast<std::size_t>(i)];
      ASSERT_GE(j, 0);
      ASSERT_FALSE(used[static_cast<std::size_t>(j)]);
      used[static_cast<std::size_t>(j)] = true;
      total += cost(i, j);
    }
    EXPECT_NEAR(total, best, 1e-9 * std::max(1.0, std::abs(best)));
  }
}

// The EKF on the true flight with noisy position measurements of a known covariance: the mean
// NEES over the runs must lie in the two-sided 99 % interval of χ²_{7 M}/M (M runs).
TEST(BallEkf, NeesIsConsistentOverMonteCarloRuns) {
  const ball::BallParameters ball = shippedBall();
  std::mt19937_64 random(11);
  std::normal_distribution<double> unit(0.0, 1.0);
  const Eigen::Matrix3d r = Eigen::Vector3d(0.04, 0.01, 0.02).cwiseAbs2().asDiagonal();
  const Eigen::Matrix3d r_root = r.llt().matrixL();
  constexpr int kRuns = 200;
  constexpr int kFrames = 20;
  const double dt = 0.02;
  double nees_sum = 0.0;
  for (int run = 0; run < kRuns; ++run) {
    // The true c_d drawn from the filter's prior, as the filter assumes.
    const double true_cd = ball.ball.drag_coefficient + 0.15 * unit(random);
    const ball::BallProperties truth_ball = withDrag(ball.ball, true_cd);
    ball::BallState truth = throwFrom4m();
    BallEstimate estimate;
    estimate.mean << truth.position_m + r_root * Eigen::Vector3d(unit(random), unit(random), unit(random)),
        truth.velocity_m_per_s + Eigen::Vector3d(unit(random), unit(random), unit(random)), ball.ball.drag_coefficient;
    estimate.covariance.setZero();
    estimate.covariance.topLeftCorner<3, 3>() = r;
    estimate.covariance.block<3, 3>(3, 3).setIdentity();
    estimate.covariance(6, 6) = 0.15 * 0.15;
    // The filter's process noise off: the truth has none, so NEES tests the model and the
    // linearisation, not a tuning margin.
    const BallProcessNoise no_noise{0.0, 0.0};
    for (int k = 0; k < kFrames; ++k) {
      truth = ball::fly(truth, dt, truth_ball);
      estimate = predict(estimate, dt, ball.ball, no_noise, true);
      const Eigen::Vector3d z = truth.position_m + r_root * Eigen::Vector3d(unit(random), unit(random), unit(random));
      estimate = update(estimate, z, r);
    }
    BallVector error;
    error << truth.position_m, truth.velocity_m_per_s, true_cd;
    error -= estimate.mean;
    nees_sum += error.dot(estimate.covariance.ldlt().solve(error));
  }
  const double mean_nees = nees_sum / kRuns;
  // χ²_{1400}/200: mean 7, sd √(2·1400)/200 = 0.265; the 99 % interval is ±2.58 sd.
  std::printf("mean NEES over %d runs: %.3f (expected 7)\n", kRuns, mean_nees);
  EXPECT_GT(mean_nees, 7.0 - 2.58 * 0.265);
  EXPECT_LT(mean_nees, 7.0 + 2.58 * 0.265);
}

TEST(BallEkf, DragCoefficientConvergesToADifferentTruth) {
  const ball::BallParameters ball = shippedBall();
  const ball::BallProperties truth_ball = withDrag(ball.ball, 0.6);  // the prior says 0.4
  std::mt19937_64 random(3);
  std::normal_distribution<double> unit(0.0, 1.0);
  const Eigen::Matrix3d r = Eigen::Matrix3d::Identity() * 0.01 * 0.01;
  ball::BallState truth = {{5.0, 0.0, 1.5}, {-8.0, 0.0, 4.0}};
  BallEstimate estimate;
  estimate.mean << truth.position_m, truth.velocity_m_per_s + Eigen::Vector3d(0.3, -0.2, 0.2), 0.4;
  estimate.covariance = BallCovariance::Identity() * 0.25;
  estimate.covariance.topLeftCorner<3, 3>() = r;
  estimate.covariance(6, 6) = 0.15 * 0.15;
  const BallProcessNoise noise;
  for (int k = 0; k < 40; ++k) {
    truth = ball::fly(truth, 0.02, truth_ball);
    estimate = predict(estimate, 0.02, ball.ball, noise, true);
    estimate = update(estimate, truth.position_m + 0.01 * Eigen::Vector3d(unit(random), unit(random), unit(random)), r);
  }
  const double sigma = std::sqrt(estimate.covariance(6, 6));
  std::printf("c_d after 0.8 s: %.4f ± %.4f (truth 0.6)\n", estimate.dragCoefficient(), sigma);
  EXPECT_NEAR(estimate.dragCoefficient(), 0.6, 0.05);
  EXPECT_LT(sigma, 0.05);
  EXPECT_LT(std::abs(estimate.dragCoefficient() - 0.6), 3.0 * sigma);
}

TEST(BallEkf, PredictionJacobianMatchesFiniteDifferencesThroughTheCovariance) {
  // P = e_i e_iᵀ propagates to F e_i e_iᵀ Fᵀ: its diagonal is F's column i squared; compare
  // with central differences of the mean.
  const ball::BallParameters ball = shippedBall();
  BallEstimate base;
  base.mean << 4.0, 0.2, 1.6, -6.0, -0.3, 3.0, 0.45;
  const BallProcessNoise none{0.0, 0.0};
  for (int i = 0; i < 7; ++i) {
    BallEstimate one = base;
    one.covariance = BallCovariance::Zero();
    one.covariance(i, i) = 1.0;
    const BallEstimate propagated = predict(one, 0.1, ball.ball, none, true);
    BallEstimate plus = base, minus = base;
    plus.mean(i) += 1e-6;
    minus.mean(i) -= 1e-6;
    const BallVector column =
        (predict(plus, 0.1, ball.ball, none, true).mean - predict(minus, 0.1, ball.ball, none, true).mean) / 2e-6;
    for (int j = 0; j < 7; ++j) EXPECT_NEAR(propagated.covariance(j, j), column(j) * column(j), 1e-6) << i << "," << j;
  }
}

/// Candidates of the true ball alone (the synthetic source, plain scene, no occlusion).
std::vector<StereoFrame> plainFrames(const ball::BallState& release, double until_s, std::uint64_t seed) {
  SyntheticSourceSettings settings;
  settings.occlusion_probability = 0.0;
  SyntheticCandidateSource source(shippedRig(), shippedBall().ball, release, {4.0, 0.2, 1.6}, until_s, settings, seed);
  std::vector<StereoFrame> frames;
  while (auto frame = source.next()) frames.push_back(*frame);
  return frames;
}

TEST(Tracker, ConfirmsAThrownBallAfterMOfNAndDeletesItAfterMisses) {
  const TrackerSettings settings = defaultTrackerSettings(shippedBall().ball);
  Tracker tracker(settings);
  // Thrown high, so that it coasts above the ground for the whole miss budget.
  const std::vector<StereoFrame> frames = plainFrames({{4.0, 0.2, 1.6}, {-6.0, -0.3, 5.0}}, 0.3, 5);
  int confirmed_at = -1;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    tracker.process(frames[k]);
    if (confirmed_at < 0 && tracker.chosen() != nullptr) confirmed_at = static_cast<int>(k);
  }
  // Not before M = confirm_hits frames (the first two start the track), and soon after.
  ASSERT_GE(confirmed_at, settings.confirm_hits - 1);
  EXPECT_LE(confirmed_at, 14);
  ASSERT_NE(tracker.chosen(), nullptr);
  EXPECT_EQ(tracker.tracks().size(), 1U);
  const int id = tracker.chosen()->id;
  // Empty frames: it coasts for confirmed_max_misses frames, then is deleted.
  double time_s = frames.back().time_s;
  for (int k = 1; k <= settings.confirmed_max_misses; ++k) {
    tracker.process(StereoFrame{static_cast<int>(frames.size()) + k, time_s + 0.02 * k, {}});
    ASSERT_NE(tracker.chosen(), nullptr) << "deleted after " << k << " misses";
    EXPECT_EQ(tracker.chosen()->id, id);
  }
  tracker.process(StereoFrame{10000, time_s + 0.02 * (settings.confirmed_max_misses + 1), {}});
  EXPECT_EQ(tracker.chosen(), nullptr);
  EXPECT_TRUE(tracker.tracks().empty());
}

TEST(Tracker, TentativeTrackIsDeletedAfterItsFewMisses) {
  const TrackerSettings settings = defaultTrackerSettings(shippedBall().ball);
  Tracker tracker(settings);
  const std::vector<StereoFrame> frames = plainFrames(throwFrom4m(), 0.1, 6);
  tracker.process(frames[0]);
  tracker.process(frames[1]);
  ASSERT_EQ(tracker.tracks().size(), 1U);
  EXPECT_EQ(tracker.tracks()[0].status, TrackStatus::kTentative);
  for (int k = 1; k <= settings.tentative_max_misses + 1; ++k) {
    tracker.process(StereoFrame{100 + k, frames[1].time_s + 0.02 * k, {}});
  }
  EXPECT_TRUE(tracker.tracks().empty());
}

// Leaves, a head and static round objects (the clutter scene's objects, no ball: the ball is
// released far below the ground outside the view) over 200 throws' worth of frames: no track may
// be confirmed.
TEST(Tracker, LeafLikeClutterNeverBecomesAConfirmedTrack) {
  SyntheticSourceSettings settings;
  settings.scene = SyntheticScene::kClutter;
  settings.leaves = 6;
  int confirmed_frames = 0, frames_seen = 0, candidates = 0;
  for (int scene = 0; scene < 200; ++scene) {
    SyntheticCandidateSource source(shippedRig(), shippedBall().ball, {{0.0, 0.0, -50.0}, {0.0, 0.0, 0.0}},
                                    {4.0, 0.5 * std::sin(scene), 1.6}, 1.0, settings, 1000 + static_cast<std::uint64_t>(scene));
    Tracker tracker(defaultTrackerSettings(shippedBall().ball));
    while (auto frame = source.next()) {
      tracker.process(*frame);
      ++frames_seen;
      candidates += static_cast<int>(frame->candidates.size());
      confirmed_frames += tracker.chosen() != nullptr ? 1 : 0;
    }
  }
  std::printf("%d clutter frames, %.1f candidates per frame, %d frames with a confirmed track\n", frames_seen,
              static_cast<double>(candidates) / frames_seen, confirmed_frames);
  EXPECT_GT(candidates, 3 * frames_seen);  // the test has clutter to reject
  EXPECT_EQ(confirmed_frames, 0);
}

TEST(Tracker, PlausibilityRejectsHoveringAndAcceptsBallistic) {
  const TrackerSettings settings = defaultTrackerSettings(shippedBall().ball);
  std::deque<TrackObservation> ballistic, hovering;
  ball::BallState state = throwFrom4m();
  for (int k = 0; k < 12; ++k) {
    const double t = 0.02 * k;
    ballistic.push_back({t, state.position_m, Eigen::Matrix3d::Identity() * 1e-4});
    hovering.push_back({t, Eigen::Vector3d(3.0, 0.0, 1.5) + Eigen::Vector3d(0.02 * std::sin(20 * t), 0.0, 0.0),
                        Eigen::Matrix3d::Identity() * 1e-4});
    state = ball::fly(state, 0.02, settings.ball);
  }
  BallEstimate estimate;
  estimate.mean << state.position_m, state.velocity_m_per_s, settings.ball.drag_coefficient;
  EXPECT_TRUE(checkPlausibility(ballistic, estimate, settings).passed);
  EXPECT_FALSE(checkPlausibility(hovering, estimate, settings).passed);
  // A ball moving at a thrown speed but without gravity (a straight line): inconsistent.
  std::deque<TrackObservation> straight;
  for (int k = 0; k < 20; ++k) {
    const double t = 0.02 * k;
    straight.push_back({t, Eigen::Vector3d(4.0 - 6.0 * t, 0.0, 1.5), Eigen::Matrix3d::Identity() * 1e-4});
  }
  const Plausibility line = checkPlausibility(straight, estimate, settings);
  EXPECT_FALSE(line.passed);
  EXPECT_GT(line.acceleration_chi2, settings.plausibility_chi2);
}

}  // namespace
}  // namespace doggy::perception
