// The ball detector while the yaw pans the rig (robot/perception: background_warp.hpp,
// detection.hpp, scene_renderer.hpp): the background warp against projected 3D points and
// against K R K⁻¹, the parallax of the scene's depths, the renderer's camera-motion blur against
// averaged still renders, a frame rendered at a time against the scheduled frame, newly exposed
// pixels, and the detection rate during a hit-like pan against the reset behaviour and a still
// camera. The figures it prints are quoted in
// docs/perception.md ("The detector and why"). Built twice: the pans only with
// DOGGY_MOVING_CAMERA_SLOW_TESTS (test_moving_camera_slow, label slow), the rest without.

#include <cmath>
#include <limits>
#include <cstdio>
#include <utility>
#include <numbers>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "doggy/ball/ball_parameters.hpp"
#include "doggy/ball/throws.hpp"
#include "doggy/perception/background_warp.hpp"
#include "doggy/perception/detection.hpp"
#include "doggy/perception/projection.hpp"
#include "doggy/perception/scene_renderer.hpp"
#include "doggy/robot/parameters.hpp"
#include "support/perception_fixtures.hpp"

namespace doggy::perception {
namespace {

constexpr double kPi = std::numbers::pi;

using test::makeRenderer;
using test::shippedBall;

/// The largest distance between the warp's map and project() of the point each pixel sees at
/// `distance_m` (a pixel every 23 px), for the left camera moving from `from` to `to`.
[[maybe_unused]] double worstWarpError_px(const PosedCamera& from, const PosedCamera& to, double distance_m) {
  const cv::Mat grid = normalisedPixelGrid(to.parameters);
  cv::Mat map_x, map_y;
  viewWarpMaps(from, to, grid, map_x, map_y, distance_m);
  double worst = 0.0;
  for (int row = 0; row < grid.rows; row += 23) {
    for (int column = 0; column < grid.cols; column += 23) {
      const cv::Vec2d n = grid.at<cv::Vec2d>(row, column);
      const Eigen::Vector3d ray = to.world_from_camera.linear() * Eigen::Vector3d(n[0], n[1], 1.0).normalized();
      const Eigen::Vector3d point = to.world_from_camera.translation() + distance_m * ray;
      // The grid itself: the point projects back onto the pixel it came from.
      const std::optional<Projection> back = project(to, point);
      EXPECT_TRUE(back);
      if (back) worst = std::max(worst, (back->pixel_px - Eigen::Vector2d(column, row)).norm());
      const std::optional<Projection> seen = project(from, point);
      if (!seen || !isInImage(from.parameters, seen->pixel_px)) continue;
      const Eigen::Vector2d mapped(map_x.at<float>(row, column), map_y.at<float>(row, column));
      worst = std::max(worst, (seen->pixel_px - mapped).norm());
    }
  }
  return worst;
}

#ifndef DOGGY_MOVING_CAMERA_SLOW_TESTS
TEST(BackgroundWarp, MapsEachPixelWhereTheOldCameraSawItsPoint) {
  const RigKinematics rig(test::shippedParameters());
  const PosedCamera from = rig.cameraPoses(0.3, Eigen::Vector2d(0.0, 0.0)).left;
  const PosedCamera to = rig.cameraPoses(0.36, Eigen::Vector2d(0.003, -0.0015)).left;  // one frame at 3 rad/s
  double worst = 0.0;
  for (double distance_m : {2.0, 8.0, 12.0, 1e7}) worst = std::max(worst, worstWarpError_px(from, to, distance_m));
  std::printf("background warp vs project() of points at 2 m, 8 m, 12 m and 1e7 m: within %.5f px\n", worst);
  EXPECT_LT(worst, 2e-3);  // the maps are float: 640 px to 6e-5 px
}

TEST(BackgroundWarp, IsTheInfiniteHomographyWithoutDistortion) {
  robot::RobotParameters undistorted = test::shippedParameters();
  undistorted.cameras->left.distortion_k1_k2_p1_p2_k3 = {0.0, 0.0, 0.0, 0.0, 0.0};
  undistorted.cameras->right.distortion_k1_k2_p1_p2_k3 = {0.0, 0.0, 0.0, 0.0, 0.0};
  const RigKinematics rig(undistorted);
  // The left camera's pose before, the right camera's after: different intrinsics as well.
  const PosedCamera from = rig.cameraPoses(0.0, Eigen::Vector2d::Zero()).left;
  const PosedCamera to = rig.cameraPoses(0.08, Eigen::Vector2d(0.004, 0.002)).right;
  const auto intrinsics = [](const robot::CameraParameters& c) {
    Eigen::Matrix3d k = Eigen::Matrix3d::Identity();
    k(0, 0) = c.focal_length_px.x();
    k(1, 1) = c.focal_length_px.y();
    k(0, 2) = c.principal_point_px.x();
    k(1, 2) = c.principal_point_px.y();
    return k;
  };
  const Eigen::Matrix3d rotation = from.world_from_camera.linear().transpose() * to.world_from_camera.linear();
  const Eigen::Matrix3d homography = intrinsics(from.parameters) * rotation * intrinsics(to.parameters).inverse();
  cv::Mat map_x, map_y;
  viewWarpMaps(from, to, normalisedPixelGrid(to.parameters), map_x, map_y);
  double worst = 0.0;
  for (int row = 0; row < map_x.rows; row += 17) {
    for (int column = 0; column < map_x.cols; column += 17) {
      const Eigen::Vector2d expected = (homography * Eigen::Vector3d(column, row, 1.0)).hnormalized();
      worst = std::max(worst, (expected - Eigen::Vector2d(map_x.at<float>(row, column), map_y.at<float>(row, column))).norm());
    }
  }
  std::printf("background warp without distortion vs K R K^-1: within %.5f px\n", worst);
  EXPECT_LT(worst, 2e-3);
}

TEST(BackgroundWarp, ParallaxOfTheScenesDepthsOverOneFrameAtThreeRadPerSecond) {
  // The cameras sit off the yaw axis, so a turn moves them: f t / d of parallax at distance d.
  const RigKinematics rig(test::shippedParameters());
  const double frame_s = 1.0 / test::shippedParameters().cameras->frame_rate_Hz, yaw_step_rad = 3.0 * frame_s;
  const PosedCamera from = rig.cameraPoses(0.0, Eigen::Vector2d::Zero()).left;
  const PosedCamera to = rig.cameraPoses(yaw_step_rad, Eigen::Vector2d::Zero()).left;
  const double moved_m = (to.world_from_camera.translation() - from.world_from_camera.translation()).norm();
  const Eigen::Vector3d offset_m = test::shippedParameters().cameras->left.position_m;
  EXPECT_NEAR(moved_m, std::hypot(offset_m.x(), offset_m.y()) * yaw_step_rad, 1e-4);  // a chord of the yaw circle
  const cv::Mat grid = normalisedPixelGrid(to.parameters);
  cv::Mat far_x, far_y, near_x, near_y, assumed_x, assumed_y;
  viewWarpMaps(from, to, grid, far_x, far_y);
  viewWarpMaps(from, to, grid, assumed_x, assumed_y, DetectorSettings{}.background_distance_m);
  std::printf("one frame at 3 rad/s: the camera moves %.1f mm; largest parallax (vs infinity / vs the detector's %.0f "
              "m):",
              1e3 * moved_m, DetectorSettings{}.background_distance_m);
  for (double distance_m : {6.5, 8.0, 12.0, 20.0, 50.0}) {
    viewWarpMaps(from, to, grid, near_x, near_y, distance_m);
    double versus_far = 0.0, versus_assumed = 0.0;
    cv::minMaxLoc(cv::abs(near_x - far_x) + cv::abs(near_y - far_y), nullptr, &versus_far);
    cv::minMaxLoc(cv::abs(near_x - assumed_x) + cv::abs(near_y - assumed_y), nullptr, &versus_assumed);
    std::printf(" %.1f m: %.2f / %.2f px;", distance_m, versus_far, versus_assumed);
    // At the principal point the parallax is f t⊥ / d, t⊥ the move across the optical axis
    const Eigen::Vector3d move_C = from.world_from_camera.linear().transpose() *
                                   (to.world_from_camera.translation() - from.world_from_camera.translation());
    const int column = static_cast<int>(std::lround(to.parameters.principal_point_px.x()));
    const int row = static_cast<int>(std::lround(to.parameters.principal_point_px.y()));
    const Eigen::Vector2d centre_shift_px(near_x.at<float>(row, column) - far_x.at<float>(row, column),
                                          near_y.at<float>(row, column) - far_y.at<float>(row, column));
    const double expected_px = from.parameters.focal_length_px.x() * move_C.head<2>().norm() / distance_m;
    // (to first order: the turn of 0.06 rad adds its share of the move along the axis, 5 %)
    EXPECT_NEAR(centre_shift_px.norm(), expected_px, 0.1 * expected_px);
    EXPECT_GE(versus_far, centre_shift_px.norm());
  }
  std::printf("\n");
}

/// The interpolated maps against the exact ones: the largest distance over the pixels the exact
/// maps put inside, and whether both put the same pixels outside (−1e6).
struct InterpolationError {
  double worst_px = 0.0;           ///< over the pixels the exact maps do not put outside
  double worst_in_image_px = 0.0;  ///< over those the exact maps put inside the old image
  bool same_outside = true;
  int inside = 0;
};

InterpolationError interpolationError(const PosedCamera& from, const PosedCamera& to, double distance_m,
                                      int spacing_px) {
  const cv::Mat grid = normalisedPixelGrid(to.parameters);
  cv::Mat exact_x, exact_y, fast_x, fast_y;
  viewWarpMaps(from, to, grid, exact_x, exact_y, distance_m);
  interpolatedViewWarpMaps(from, to, grid, fast_x, fast_y, distance_m, spacing_px);
  InterpolationError error;
  for (int row = 0; row < grid.rows; ++row) {
    for (int column = 0; column < grid.cols; ++column) {
      const Eigen::Vector2d exact(exact_x.at<float>(row, column), exact_y.at<float>(row, column));
      const Eigen::Vector2d fast(fast_x.at<float>(row, column), fast_y.at<float>(row, column));
      const bool exact_outside = exact.x() == -1e6, fast_outside = fast.x() == -1e6;
      error.same_outside = error.same_outside && exact_outside == fast_outside;
      if (exact_outside) continue;
      ++error.inside;
      error.worst_px = std::max(error.worst_px, (exact - fast).norm());
      if (isInImage(from.parameters, exact)) error.worst_in_image_px = std::max(error.worst_in_image_px, (exact - fast).norm());
    }
  }
  return error;
}

TEST(BackgroundWarp, InterpolatedMapsAreWithinTwoThousandthsOfAPixelOfTheExactMaps) {
  const RigKinematics rig(test::shippedParameters());
  const double frame_s = 1.0 / test::shippedParameters().cameras->frame_rate_Hz;
  const double exposure_s = test::shippedParameters().cameras->exposure_s;
  const StereoPose start = rig.cameraPoses(0.3, Eigen::Vector2d(0.1, -0.05));
  // What the game warps: the detector's frame at 3 rad/s (and the bearing at 0.5 rad/s), and the
  // renderer's sub-exposure (half the exposure at 3 rad/s); and a turn of five such frames.
  const StereoPose frame = rig.cameraPoses(0.3 + 3.0 * frame_s, Eigen::Vector2d(0.1 + 0.5 * frame_s, -0.05));
  const StereoPose sub_exposure = rig.cameraPoses(0.3 + 1.5 * exposure_s, Eigen::Vector2d(0.1, -0.05));
  const StereoPose five_frames = rig.cameraPoses(0.3 + 15.0 * frame_s, Eigen::Vector2d(0.1, -0.05 - 2.5 * frame_s));
  const auto worstOver = [&](const StereoPose& to) {
    InterpolationError worst;
    for (double distance_m : {DetectorSettings{}.background_distance_m, std::numeric_limits<double>::infinity()}) {
      for (int camera = 0; camera < 2; ++camera) {
        const InterpolationError error = interpolationError(camera == 0 ? start.left : start.right,
                                                            camera == 0 ? to.left : to.right, distance_m,
                                                            kWarpNodeSpacing_px);
        EXPECT_TRUE(error.same_outside);
        EXPECT_EQ(error.inside, to.left.parameters.image_size_px.prod());
        worst.worst_px = std::max(worst.worst_px, error.worst_px);
        worst.worst_in_image_px = std::max(worst.worst_in_image_px, error.worst_in_image_px);
      }
    }
    return worst;
  };
  const InterpolationError one = worstOver(frame), sub = worstOver(sub_exposure), five = worstOver(five_frames);
  std::printf("interpolated warp maps (nodes every %d px) vs exact: a frame at 3 rad/s within %.6f px, a "
              "sub-exposure %.6f px, five frames %.6f px (%.6f px in the old image)\n",
              kWarpNodeSpacing_px, one.worst_px, sub.worst_px, five.worst_px, five.worst_in_image_px);
  EXPECT_LT(one.worst_px, 2e-3);  // as the float maps' own error against project() above
  EXPECT_LT(sub.worst_px, 2e-3);
  EXPECT_LT(five.worst_in_image_px, 1e-2);
  // A coarser lattice is worse: the test sees the interpolation (not only the float rounding).
  EXPECT_GT(interpolationError(start.left, frame.left, 12.0, 4 * kWarpNodeSpacing_px).worst_px, 4.0 * one.worst_px);
}

TEST(BackgroundWarp, InterpolatedMapsKeepTheEdgeOfWhereTheWarpHasMeaning) {
  // A turn of 1.2 rad sends part of the new view beyond 63° off the old camera's axis.
  const RigKinematics rig(test::shippedParameters());
  const PosedCamera from = rig.cameraPoses(0.0, Eigen::Vector2d::Zero()).left;
  const PosedCamera to = rig.cameraPoses(1.2, Eigen::Vector2d::Zero()).left;
  const InterpolationError error = interpolationError(from, to, std::numeric_limits<double>::infinity(),
                                                      kWarpNodeSpacing_px);
  EXPECT_TRUE(error.same_outside);
  EXPECT_GT(error.inside, 1000);
  EXPECT_LT(error.inside, 640 * 480 - 1000);
  std::printf("interpolated warp maps after a turn of 1.2 rad: within %.6f px in the old image, %.3f px beyond it\n",
              error.worst_in_image_px, error.worst_px);
  EXPECT_LT(error.worst_in_image_px, 0.05);  // the error grows with the turn: this is 20 frames' at 3 rad/s
}

TEST(SceneRenderer, CameraMotionBlurIsTheMeanOfStillRendersOverTheExposure) {
  SceneSettings settings;
  settings.noise_std_grey = 0.0;
  settings.draw_ball = false;
  SceneRenderer renderer = makeRenderer(3, SceneKind::kPlain, settings);
  const int index = 20, instants = settings.sub_exposures;
  const RigMotion motion{0.2, Eigen::Vector2d(0.002, 0.001), 3.0, Eigen::Vector2d(0.05, -0.03)};
  const cv::Mat smeared = renderer.renderFrame(index, motion).left;
  const cv::Mat still = renderer.renderFrame(index, motion.yaw_rad, motion.bearing_rad).left;
  cv::Mat sum(smeared.size(), CV_32FC3, cv::Scalar::all(0.0));
  const double exposure_s = test::shippedParameters().cameras->exposure_s;
  for (int e = 0; e < instants; ++e) {
    const double dt = exposure_s * ((e + 0.5) / instants - 0.5);
    const cv::Mat frame = renderer.renderFrame(index, motion.yaw_rad + dt * motion.yaw_rate_rad_per_s,
                                               motion.bearing_rad + dt * motion.bearing_rate_rad_per_s).left;
    cv::Mat as_float;
    frame.convertTo(as_float, CV_32FC3);
    sum += as_float;
  }
  cv::Mat mean, smeared_float, still_float;
  cv::Mat(sum / instants).convertTo(mean, CV_32FC3);
  smeared.convertTo(smeared_float, CV_32FC3);
  still.convertTo(still_float, CV_32FC3);
  // Where the motion blur matters (the still render differs from the mean by over 2 grey):
  // quantisation to 8 bits alone leaves a mean difference of 0.25 grey everywhere else.
  const cv::Rect inner(4, 4, smeared.cols - 8, smeared.rows - 8);  // the replicated border aside
  cv::Mat still_change, edges;
  cv::transform(cv::abs(still_float(inner) - mean(inner)), still_change, cv::Matx13f(1.0f, 1.0f, 1.0f));
  cv::compare(still_change, 6.0, edges, cv::CMP_GT);
  cv::Mat versus_mean_sum, versus_still_sum;
  cv::transform(cv::abs(smeared_float(inner) - mean(inner)), versus_mean_sum, cv::Matx13f(1.0f, 1.0f, 1.0f));
  cv::transform(cv::abs(smeared_float(inner) - still_float(inner)), versus_still_sum, cv::Matx13f(1.0f, 1.0f, 1.0f));
  const double versus_mean = cv::mean(versus_mean_sum, edges)[0] / 3.0;
  const double versus_still = cv::mean(versus_still_sum, edges)[0] / 3.0;
  std::printf("camera motion blur at 3 rad/s, over the %d pixels it changes: mean |smeared - mean of %d still renders| "
              "%.3f grey, |smeared - still| %.3f grey\n",
              cv::countNonZero(edges), instants, versus_mean, versus_still);
  // Not zero: the renderer interpolates its background traced at pixel centres, the still
  // renders sample the sharp edges (windows, the fence's top) afresh at each pose.
  EXPECT_GT(cv::countNonZero(edges), 1000);
  EXPECT_LT(versus_mean, 0.25 * versus_still);
}

/// The largest and mean absolute difference (grey) between two 8-bit images.
std::pair<double, double> imageDifference(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat difference;
  cv::absdiff(a, b, difference);
  double largest = 0.0;
  cv::minMaxLoc(difference.reshape(1), nullptr, &largest);
  return {largest, cv::mean(difference.reshape(1))[0]};
}

TEST(SceneRenderer, TwoSubExposuresSmearASlowPanAsAllOfThem) {
  SceneSettings settings;
  settings.noise_std_grey = 0.0;
  settings.draw_ball = false;
  SceneSettings exact = settings;
  exact.fewer_slow_sub_exposures = false;
  SceneRenderer fast = makeRenderer(3, SceneKind::kClutter, settings);
  SceneRenderer reference = makeRenderer(3, SceneKind::kClutter, exact);
  const int index = 20;
  // 0.3 rad/s sweeps the background by 0.6 px over the exposure (two sub-exposures), 3 rad/s by
  // 6 px (all of them, so nothing changes).
  for (double rate_rad_per_s : {0.05, 0.3, 0.4, 3.0}) {
    const RigMotion motion{0.2, Eigen::Vector2d(0.002, 0.001), rate_rad_per_s, Eigen::Vector2d(0.02, -0.01)};
    const RenderedFrame a = fast.renderFrame(index, motion), b = reference.renderFrame(index, motion);
    const auto [largest_left, mean_left] = imageDifference(a.left, b.left);
    const auto [largest_right, mean_right] = imageDifference(a.right, b.right);
    std::printf("background smear at %.2f rad/s, two sub-exposures vs %d: largest |difference| %.0f grey, mean %.4f "
                "grey\n", rate_rad_per_s, settings.sub_exposures, std::max(largest_left, largest_right),
                std::max(mean_left, mean_right));
    // Not zero at a few pixels: cv::remap rounds sample positions to 1/32 px, which breaks the
    // symmetry at sharp edges (up to 100 grey/px: 3 grey) for the reference as much.
    EXPECT_LE(std::max(largest_left, largest_right), 4.0);
    EXPECT_LT(std::max(mean_left, mean_right), 0.02);
    if (rate_rad_per_s > 1.0) {
      EXPECT_EQ(std::max(largest_left, largest_right), 0.0);
    }
  }
}

/// A grey image with a smooth ramp and, optionally, a bright disc at `centre`.
cv::Mat rampImage(double offset, const cv::Point2d* disc_centre) {
  cv::Mat image(240, 320, CV_8UC3);
  for (int row = 0; row < image.rows; ++row) {
    for (int column = 0; column < image.cols; ++column) {
      const auto level = static_cast<unsigned char>(60.0 + 0.3 * (column + offset) + 0.1 * row);
      image.at<cv::Vec3b>(row, column) = cv::Vec3b(level, level, level);
    }
  }
  if (disc_centre != nullptr) cv::circle(image, cv::Point(*disc_centre), 6, cv::Scalar(250, 200, 220), cv::FILLED);
  return image;
}

/// Shift maps: new pixel (x, y) was old pixel (x − shift, y).
void shiftMaps(cv::Size size, double shift_px, cv::Mat& map_x, cv::Mat& map_y) {
  map_x.create(size, CV_32FC1);
  map_y.create(size, CV_32FC1);
  for (int row = 0; row < size.height; ++row) {
    for (int column = 0; column < size.width; ++column) {
      map_x.at<float>(row, column) = static_cast<float>(column - shift_px);
      map_y.at<float>(row, column) = static_cast<float>(row);
    }
  }
}

bool detectsNear(const std::vector<ImageDetection>& detections, const cv::Point2d& centre) {
  for (const ImageDetection& d : detections) {
    if ((d.centre_px - Eigen::Vector2d(centre.x, centre.y)).norm() < 2.0) return true;
  }
  return false;
}

TEST(Detector, NewlyExposedPixelsDetectNothingUntilRelearned) {
  // The camera pans left by 40 px: the new image's left 40 columns were never seen. A ball there
  // must not be detected, one in the seen part must; after relearn_frames frames the strip detects.
  const DetectorSettings settings;
  ImageBallDetector detector(settings);
  for (int frame = 0; frame < 30; ++frame) detector.detect(rampImage(0.0, nullptr));
  const double shift_px = 40.0;
  cv::Mat map_x, map_y;
  shiftMaps({320, 240}, shift_px, map_x, map_y);
  detector.warpBackground(map_x, map_y);
  EXPECT_EQ(detector.learnedFrames().at<unsigned char>(100, 20), 0);
  EXPECT_GT(detector.learnedFrames().at<unsigned char>(100, 200), 20);
  const cv::Point2d in_strip(20.0, 100.0), in_seen(200.0, 120.0);
  // The new image is the old scene shifted: the ramp at column x shows the old column x − 40.
  const std::vector<ImageDetection> unseen_ball = detector.detect(rampImage(-shift_px, &in_strip));
  EXPECT_FALSE(detectsNear(unseen_ball, in_strip));
  EXPECT_TRUE(unseen_ball.empty());
  EXPECT_TRUE(detectsNear(detector.detect(rampImage(-shift_px, &in_seen)), in_seen));
  for (int frame = 0; frame < settings.relearn_frames; ++frame) {
    EXPECT_TRUE(detector.detect(rampImage(-shift_px, nullptr)).empty());
  }
  EXPECT_TRUE(detectsNear(detector.detect(rampImage(-shift_px, &in_strip)), in_strip));
}

// A frame at a time (the ball game's frames, off the renderer's schedule) is the scheduled frame
// at that time but for the sensor noise: the same truth and poses, images that differ by the
// noise of two independent draws alone (σ = 2 grey per channel: a mean absolute difference of
// 2 · 2 / √π ≈ 2.26 grey), and a frame between two scheduled ones has the ball between theirs.
TEST(SceneRenderer, AFrameAtATimeIsTheScheduledFrameButForItsNoise) {
  SceneRenderer renderer = makeRenderer(3, SceneKind::kPlain);
  const int index = renderer.settings().pre_roll_frames + 15;
  const RigMotion motion{0.2, Eigen::Vector2d(0.002, -0.001), 1.5, Eigen::Vector2d(0.05, 0.02)};
  const RenderedFrame scheduled = renderer.renderFrame(index, motion);
  const RenderedFrame timed = renderer.renderFrameAt(renderer.frameTime_s(index), motion);
  EXPECT_EQ(timed.truth.index, kUnscheduledFrame);
  EXPECT_EQ(timed.truth.ball.position_m, scheduled.truth.ball.position_m);
  EXPECT_EQ(timed.truth.left.centre_px, scheduled.truth.left.centre_px);
  EXPECT_TRUE(timed.poses.left.world_from_camera.isApprox(scheduled.poses.left.world_from_camera, 0.0));
  cv::Mat difference;
  cv::absdiff(timed.left, scheduled.left, difference);
  const double mean_difference = cv::mean(difference.reshape(1))[0];
  std::printf("frame at a time vs the scheduled frame: mean |difference| %.2f grey (noise alone: 2.26)\n",
              mean_difference);
  EXPECT_GT(mean_difference, 1.8);  // the noise is drawn afresh ...
  EXPECT_LT(mean_difference, 2.7);  // ... and nothing else differs
  EXPECT_THROW(renderer.renderFrameAt(std::nan(""), motion), std::invalid_argument);
  const double between_s = renderer.frameTime_s(index) + 0.3 / test::shippedParameters().cameras->frame_rate_Hz;
  const FrameTruth later = renderer.truth(index + 1, scheduled.poses);
  const FrameTruth at = renderer.truthAt(between_s, scheduled.poses);
  EXPECT_GT((at.ball.position_m - scheduled.truth.ball.position_m).norm(), 0.0);
  EXPECT_LT((at.ball.position_m - scheduled.truth.ball.position_m).norm(),
            (later.ball.position_m - scheduled.truth.ball.position_m).norm());
}
#endif  // DOGGY_MOVING_CAMERA_SLOW_TESTS

#ifdef DOGGY_MOVING_CAMERA_SLOW_TESTS
// --- the pan -------------------------------------------------------------------------------------

/// A hit-like pan: rest, then a turn of 0.5 rad with a raised-cosine velocity peaking at 3 rad/s
/// (0.33 s), starting 0.1 s after the release, then rest; the bearing deflects with the yaw's
/// acceleration (3 mrad at its peak) and rings at 15 Hz (1.5 mrad).
struct PanProfile {
  double start_s = 0.1;
  double turn_rad = 0.5;
  double duration_s = 2.0 * 0.5 / 3.0;
  double first_yaw_rad = -0.25;

  double phase(double t) const { return std::clamp((t - start_s) / duration_s, 0.0, 1.0); }
  double yaw(double t) const {
    const double tau = phase(t);
    return first_yaw_rad + turn_rad * (tau - std::sin(2.0 * kPi * tau) / (2.0 * kPi));
  }
  Eigen::Vector2d bearing(double t) const {
    const double tau = phase(t);
    return {0.003 * std::sin(2.0 * kPi * tau), 0.0015 * std::sin(kPi * tau) * std::sin(2.0 * kPi * 15.0 * (t - start_s))};
  }
  bool panning(double t) const { return t > start_s && t < start_s + duration_s; }
  RigMotion at(double t) const {
    constexpr double kStep_s = 1e-5;  // central differences for the rates
    return {yaw(t), bearing(t), (yaw(t + kStep_s) - yaw(t - kStep_s)) / (2.0 * kStep_s),
            (bearing(t + kStep_s) - bearing(t - kStep_s)) / (2.0 * kStep_s)};
  }
};

struct PanScore {
  int visible = 0;      // images with the whole ball in them, during the pan
  int found = 0;        // of those, with a detection of the ball
  int images = 0;       // images during the pan
  int false_image = 0;  // detections that are not the ball, during the pan
  double rate() const { return visible > 0 ? static_cast<double>(found) / visible : 0.0; }
  double falsePerImage() const { return images > 0 ? static_cast<double>(false_image) / images : 0.0; }
};

void scoreImage(const std::vector<ImageDetection>& detections, const BallImageTruth& truth, PanScore& score) {
  ++score.images;
  bool hit = false;
  for (const ImageDetection& d : detections) {
    if (detectsBall(d, truth, true)) {
      hit = true;
    } else {
      ++score.false_image;
    }
  }
  if (truth.whole_in_image) {
    ++score.visible;
    if (hit) ++score.found;
  }
}

/// The pan's scores of the warping detector, the resetting one (the same images) and a still
/// camera (the pan's first pose throughout); and the warping detector's and the still camera's
/// after the pan (the background settling).
struct PanComparison {
  PanScore warp, reset, still;
  PanScore warp_after, still_after;
  double max_yaw_rate_rad_per_s = 0.0;
};

void detectAndScore(Detector& detector, const RenderedFrame& frame, int index, PanScore& score) {
  detector.detect(frame.left, frame.right, frame.poses, index, frame.truth.time_s);
  scoreImage(detector.lastLeft(), frame.truth.left, score);
  scoreImage(detector.lastRight(), frame.truth.right, score);
}

PanComparison comparePan(SceneKind scene, std::uint64_t first_seed, int throws) {
  const PanProfile pan;
  DetectorSettings resetting;
  resetting.warp_background = false;
  PanComparison out;
  for (std::uint64_t seed = first_seed; seed < first_seed + static_cast<std::uint64_t>(throws); ++seed) {
    SceneRenderer renderer = makeRenderer(seed, scene);
    Detector warp(test::shippedParameters(), shippedBall()), reset(test::shippedParameters(), shippedBall(), resetting), still(test::shippedParameters(), shippedBall());
    PanScore ignored;  // the frames before the pan
    for (int index = 0; index < renderer.frameCount(); ++index) {
      const double t = renderer.frameTime_s(index);
      const bool panning = pan.panning(t), after = t >= pan.start_s + pan.duration_s;
      const RigMotion motion = pan.at(t);
      out.max_yaw_rate_rad_per_s = std::max(out.max_yaw_rate_rad_per_s, motion.yaw_rate_rad_per_s);
      const RenderedFrame moving = renderer.renderFrame(index, motion);
      detectAndScore(warp, moving, index, panning ? out.warp : after ? out.warp_after : ignored);
      detectAndScore(reset, moving, index, panning ? out.reset : ignored);
      const RenderedFrame fixed = renderer.renderFrame(index, pan.first_yaw_rad);
      detectAndScore(still, fixed, index, panning ? out.still : after ? out.still_after : ignored);
    }
  }
  return out;
}

void printPan(const char* name, int throws, const PanComparison& c) {
  const auto line = [](const char* what, const PanScore& s) {
    std::printf("  %-22s ball found in %d of %d images with it whole (%.1f %%), %.3f false detections per image "
                "(%d in %d)\n",
                what, s.found, s.visible, 100.0 * s.rate(), s.falsePerImage(), s.false_image, s.images);
  };
  std::printf("%s, %d throws, during a 0.5 rad pan peaking at %.2f rad/s:\n", name, throws, c.max_yaw_rate_rad_per_s);
  line("warped background:", c.warp);
  line("reset background:", c.reset);
  line("still camera:", c.still);
  std::printf("  after the pan (to the throw's end):\n");
  line("warped background:", c.warp_after);
  line("still camera:", c.still_after);
}

TEST(Detector, KeepsFindingTheBallWhileThePlainScenePans) {
  const int throws = 6;
  const PanComparison c = comparePan(SceneKind::kPlain, 1, throws);
  printPan("plain", throws, c);
  // Measured (docs/perception.md): 98.1 % against the still camera's 100 %, 0.094 false
  // detections per image against 0.021 (more than the aim of double); after the pan 0.043.
  EXPECT_GT(c.max_yaw_rate_rad_per_s, 2.9);
  EXPECT_GT(c.warp.visible, 100);
  EXPECT_GE(c.still.rate(), 0.98);
  EXPECT_GE(c.warp.rate(), 0.96);
  EXPECT_GE(c.warp.rate(), c.still.rate() - 0.04);
  EXPECT_LT(c.reset.rate(), 0.1);  // the old behaviour: blind while the camera moves
  EXPECT_LT(c.warp.falsePerImage(), 0.15);
  EXPECT_GE(c.warp_after.rate(), 0.97);
  EXPECT_LT(c.warp_after.falsePerImage(), 0.08);
}

TEST(Detector, KeepsFindingTheBallWhileTheClutterScenePans) {
  const int throws = 4;
  const PanComparison c = comparePan(SceneKind::kClutter, 11, throws);
  printPan("clutter", throws, c);
  // Measured (docs/perception.md): 95.1 % against the still camera's 97.6 %, 5.2 false
  // detections per image against 6.5 (the leaves and the thrower); after the pan 82.9 % against 100 %.
  EXPECT_GT(c.warp.visible, 60);
  EXPECT_GE(c.warp.rate(), c.still.rate() - 0.06);
  EXPECT_LT(c.reset.rate(), 0.1);
  EXPECT_LT(c.warp.falsePerImage(), 1.5 * c.still.falsePerImage());
  EXPECT_GE(c.warp_after.rate(), 0.7);
}

#endif  // DOGGY_MOVING_CAMERA_SLOW_TESTS

}  // namespace
}  // namespace doggy::perception
