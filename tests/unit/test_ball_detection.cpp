// The synthetic throw scenes and the ball detector (robot/perception: scene_renderer.hpp,
// detection.hpp, stereo_matching.hpp): the rendered ball against the camera model, the motion
// blur, determinism, the detection rate and centroid error on plain scenes, the false candidates
// of clutter, the triangulation error at 3 m, bad inputs. The figures it prints are quoted in
// docs/perception.md.

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <vector>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "doggy/ball/ball_parameters.hpp"
#include "doggy/ball/throws.hpp"
#include "doggy/perception/detection.hpp"
#include "doggy/perception/projection.hpp"
#include "doggy/perception/scene_renderer.hpp"
#include "doggy/perception/stereo_matching.hpp"
#include "doggy/perception/triangulation.hpp"
#include "doggy/robot/parameters.hpp"
#include "support/perception_fixtures.hpp"

namespace doggy::perception {
namespace {

using test::makeRenderer;
using test::shippedBall;

/// Coverage moments: area, centroid, covariance.
struct Moments {
  double area = 0.0;
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Zero();
};

Moments moments(const cv::Mat& coverage) {
  Moments m;
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  Eigen::Matrix2d second = Eigen::Matrix2d::Zero();
  for (int row = 0; row < coverage.rows; ++row) {
    for (int column = 0; column < coverage.cols; ++column) {
      const double w = coverage.at<float>(row, column);
      if (w <= 0.0) continue;
      const Eigen::Vector2d x(column, row);
      m.area += w;
      sum += w * x;
      second += w * x * x.transpose();
    }
  }
  if (m.area > 0.0) {
    m.centre = sum / m.area;
    m.covariance = second / m.area - m.centre * m.centre.transpose();
  }
  return m;
}

TEST(SceneRenderer, BallImageHasTheProjectedCentreAndRadius) {
  // Without motion blur (one instant) the coverage is the sphere's outline traced per pixel: its
  // centroid is the projected centre and its area π r² with r = sphereImageRadius_px.
  SceneSettings settings;
  settings.sub_exposures = 1;
  settings.supersampling = 6;
  double worst_centre = 0.0, worst_radius = 0.0, mean_centre = 0.0;
  int checked = 0;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    SceneRenderer renderer = makeRenderer(seed, SceneKind::kPlain, settings);
    const StereoPose poses = RigKinematics(test::shippedParameters()).cameraPoses(0.0, Eigen::Vector2d::Zero());
    for (int index = 0; index < renderer.frameCount(); index += 3) {
      const FrameTruth truth = renderer.truth(index, poses);
      const auto [left, right] = renderer.ballCoverage(index, poses);
      for (const auto& [mask, image_truth] : {std::pair{left, truth.left}, std::pair{right, truth.right}}) {
        if (!image_truth.whole_in_image) continue;
        const Moments m = moments(mask);
        const double dc = (m.centre - image_truth.centre_px).norm();
        const double dr = std::abs(std::sqrt(m.area / std::numbers::pi) - image_truth.radius_px);
        mean_centre += dc;
        worst_centre = std::max(worst_centre, dc);
        worst_radius = std::max(worst_radius, dr);
        ++checked;
      }
    }
  }
  mean_centre /= checked;
  std::printf("rendered ball vs camera model over %d images: centre within %.3f px (mean %.3f px), radius within "
              "%.3f px\n",
              checked, worst_centre, mean_centre, worst_radius);
  // Off the optical axis a sphere's image is an ellipse whose centroid lies a little outward of
  // the projected centre (up to about 1 % of the radius here), so the bound is not zero.
  EXPECT_GT(checked, 50);
  EXPECT_LT(worst_centre, 0.2);
  EXPECT_LT(mean_centre, 0.05);
  EXPECT_LT(worst_radius, 0.1);
}

TEST(SceneRenderer, MotionBlurStretchesTheBallAlongItsImageVelocity) {
  // The blurred ball's second moments minus the sharp ball's (one instant): E discs at spacing
  // L/E along the sweep L = |image velocity| × exposure add L² (E² − 1)/(12 E²) along the
  // velocity and nothing across it.
  // Fine sampling for both, so that the pixel grid's aliasing stays below the smear measured.
  SceneSettings blurred_settings;
  blurred_settings.supersampling = 8;
  SceneSettings sharp_settings = blurred_settings;
  sharp_settings.sub_exposures = 1;
  const StereoPose poses = RigKinematics(test::shippedParameters()).cameraPoses(0.0, Eigen::Vector2d::Zero());
  const double exposure_s = test::shippedParameters().cameras->exposure_s;
  int checked = 0;
  double worst = 0.0;
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    SceneRenderer blurred = makeRenderer(seed, SceneKind::kPlain, blurred_settings);
    SceneRenderer sharp = makeRenderer(seed, SceneKind::kPlain, sharp_settings);
    const double instants = blurred.settings().sub_exposures;
    for (int index = 0; index < blurred.frameCount(); ++index) {
      const FrameTruth truth = blurred.truth(index, poses);
      if (!truth.left.whole_in_image) continue;
      const Eigen::Vector2d v = truth.left.velocity_px_per_s;
      const double sweep_px = v.norm() * exposure_s;
      if (sweep_px < 0.3 * truth.left.radius_px) continue;  // too little smear to measure
      const Eigen::Matrix2d added =
          moments(blurred.ballCoverage(index, poses).first).covariance - moments(sharp.ballCoverage(index, poses).first).covariance;
      const Eigen::Vector2d direction = v.normalized();
      const double expected = sweep_px * sweep_px * (instants * instants - 1.0) / (12.0 * instants * instants);
      const double mismatch = (added - expected * direction * direction.transpose()).norm() / expected;
      worst = std::max(worst, mismatch);
      ++checked;
    }
  }
  std::printf("motion blur over %d images: the added second moments within %.3f of the sweep's (relative)\n", checked,
              worst);
  EXPECT_GT(checked, 10);
  EXPECT_LT(worst, 0.15);
}

TEST(SceneRenderer, SameSeedSameImagesOtherSeedOthers) {
  SceneRenderer a = makeRenderer(5, SceneKind::kClutter);
  SceneRenderer b = makeRenderer(5, SceneKind::kClutter);
  const RenderedFrame late_first = a.renderFrame(20);
  b.renderFrame(3);  // another order: a frame depends on its index alone
  const RenderedFrame late_second = b.renderFrame(20);
  EXPECT_EQ(cv::norm(late_first.left, late_second.left, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(late_first.right, late_second.right, cv::NORM_INF), 0.0);
  SceneRenderer c = makeRenderer(6, SceneKind::kClutter);
  EXPECT_GT(cv::norm(late_first.left, c.renderFrame(20).left, cv::NORM_L1), 1e5);
  EXPECT_EQ(late_first.left.type(), CV_8UC3);
  EXPECT_EQ(late_first.left.cols, 640);
  EXPECT_EQ(late_first.left.rows, 480);
}

/// The detector over whole throws: what the tests and the docs quote.
struct ThrowScore {
  int visible = 0;        // image frames with the whole ball in the image
  int found = 0;          // of those, with a detection of the ball
  int image_frames = 0;   // image frames after the background's first
  int false_image = 0;    // detections that are not the ball
  double centroid_sq = 0.0;
  int centroid_n = 0;
  int stereo_frames = 0;
  int false_candidates = 0;
  double triangulation_sq = 0.0;  // at 2.5–3.5 m
  int triangulation_n = 0;
};

void scoreImage(const std::vector<ImageDetection>& detections, const BallImageTruth& truth,
                ThrowScore& score) {
  ++score.image_frames;
  bool hit = false;
  for (const ImageDetection& d : detections) {
    if (detectsBall(d, truth, true)) {  // the half-exposed ball at the release is no false detection
      if (!hit && truth.whole_in_image) {  // a disc cut by the image border has another centroid
        score.centroid_sq += (d.centre_px - truth.centre_px).squaredNorm() / 2.0;  // per coordinate
        ++score.centroid_n;
      }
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

ThrowScore scoreThrows(SceneKind scene, std::uint64_t first_seed, int throws) {
  ThrowScore score;
  for (std::uint64_t seed = first_seed; seed < first_seed + static_cast<std::uint64_t>(throws); ++seed) {
    SceneRenderer renderer = makeRenderer(seed, scene);
    Detector detector(test::shippedParameters(), shippedBall());
    for (int index = 0; index < renderer.frameCount(); ++index) {
      const RenderedFrame frame = renderer.renderFrame(index);
      const StereoFrame stereo = detector.detect(frame.left, frame.right, frame.poses, index, frame.truth.time_s);
      if (index == 0) continue;  // the background's first frame
      scoreImage(detector.lastLeft(), frame.truth.left, score);
      scoreImage(detector.lastRight(), frame.truth.right, score);
      ++score.stereo_frames;
      const double distance =
          (frame.truth.ball.position_m - 0.5 * (frame.poses.left.world_from_camera.translation() +
                                                frame.poses.right.world_from_camera.translation()))
              .norm();
      for (const StereoCandidate& c : stereo.candidates) {
        if (!candidateIsBall(c, frame.truth, frame.poses)) {
          ++score.false_candidates;
        } else if (distance >= 2.5 && distance <= 3.5) {
          score.triangulation_sq += (c.position_W_m - frame.truth.ball.position_m).squaredNorm();
          ++score.triangulation_n;
        }
      }
    }
  }
  return score;
}

TEST(Detector, FindsTheBallOnPlainScenes) {
  const ThrowScore s = scoreThrows(SceneKind::kPlain, 1, 6);
  const double rate = static_cast<double>(s.found) / s.visible;
  const double centroid_rms = std::sqrt(s.centroid_sq / s.centroid_n);
  std::printf("plain, 6 throws: ball found in %d of %d images with it whole (%.2f %%), centroid RMS %.3f px per "
              "coordinate, %.3f false detections per image, %.3f false stereo candidates per frame, triangulation "
              "RMS at 2.5-3.5 m %.1f mm over %d candidates\n",
              s.found, s.visible, 100.0 * rate, centroid_rms, static_cast<double>(s.false_image) / s.image_frames,
              static_cast<double>(s.false_candidates) / s.stereo_frames,
              1e3 * std::sqrt(s.triangulation_sq / std::max(1, s.triangulation_n)), s.triangulation_n);
  EXPECT_GT(s.visible, 250);
  EXPECT_GE(rate, 0.99);
  EXPECT_LT(centroid_rms, 0.3);
  EXPECT_LT(static_cast<double>(s.false_image) / s.image_frames, 0.02);
  EXPECT_LT(static_cast<double>(s.false_candidates) / s.stereo_frames, 0.03);
  EXPECT_LT(std::sqrt(s.triangulation_sq / std::max(1, s.triangulation_n)), 0.02);
}

TEST(Detector, LeavesGiveImageDetectionsButFewStereoCandidates) {
  const ThrowScore s = scoreThrows(SceneKind::kClutter, 11, 4);
  const double false_image = static_cast<double>(s.false_image) / s.image_frames;
  const double false_stereo = static_cast<double>(s.false_candidates) / s.stereo_frames;
  std::printf("clutter, 4 throws: ball found in %d of %d images with it whole (%.2f %%), %.2f false detections per "
              "image, %.3f false stereo candidates per frame (%d in %d frames)\n",
              s.found, s.visible, 100.0 * s.found / s.visible, false_image, false_stereo, s.false_candidates,
              s.stereo_frames);
  // Measured: about 6 false detections per image and 1.2 false candidates per frame (most of
  // them the slow thrower's outline and leaves of about the ball's size, static for the tracker).
  EXPECT_GT(false_image, 0.5);                // the clutter does look like balls in single images
  EXPECT_LT(false_stereo, 0.4 * false_image);  // the gates remove most of it
  EXPECT_LT(false_stereo, 2.0);
  EXPECT_GE(static_cast<double>(s.found) / s.visible, 0.8);  // the ball leaves the thrower's hand merged with it
}

TEST(Triangulation, ErrorAtThreeMetresWithCentroidNoise) {
  // Points 2.5–3.5 m in front of the rig, their true pixels with 0.3 px of noise per coordinate:
  // the RMS 3D error, against the covariance's prediction.
  const StereoPose rig = RigKinematics(test::shippedParameters()).cameraPoses(0.0, Eigen::Vector2d::Zero());
  std::mt19937_64 engine(7);
  std::normal_distribution<double> noise(0.0, 0.3);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  double error_sq = 0.0, predicted = 0.0;
  int n = 0;
  for (int i = 0; i < 4000; ++i) {
    const Eigen::Vector3d p(3.0 + 0.5 * uniform(engine), 0.5 * uniform(engine), 1.6 + 0.3 * uniform(engine));
    const auto l = project(rig.left, p), r = project(rig.right, p);
    ASSERT_TRUE(l && r);
    const Eigen::Vector2d nl(noise(engine), noise(engine)), nr(noise(engine), noise(engine));
    const auto t = triangulate(rig, l->pixel_px + nl, r->pixel_px + nr, 0.3);
    ASSERT_TRUE(t);
    error_sq += (t->point_W_m - p).squaredNorm();
    predicted += t->covariance_m2.trace();
    ++n;
  }
  const double rms = std::sqrt(error_sq / n), predicted_rms = std::sqrt(predicted / n);
  std::printf("triangulation at 2.5-3.5 m, 0.3 px centroid noise: RMS error %.1f mm (covariance predicts %.1f mm)\n",
              1e3 * rms, 1e3 * predicted_rms);
  EXPECT_NEAR(rms / predicted_rms, 1.0, 0.05);
}

TEST(StereoMatching, GatesRefuseWrongPairs) {
  const StereoPose rig = RigKinematics(test::shippedParameters()).cameraPoses(0.0, Eigen::Vector2d::Zero());
  const DetectorSettings settings;
  const double r_ball = shippedBall().ball.radius_m();
  const Eigen::Vector3d p(3.0, 0.2, 1.8);
  const auto detection = [&](const PosedCamera& camera, const Eigen::Vector3d& point, double scale) {
    ImageDetection d;
    d.centre_px = project(camera, point)->pixel_px;
    d.radius_px = scale * *sphereImageRadius_px(camera, point, r_ball);
    return d;
  };
  const ImageDetection left = detection(rig.left, p, 1.0);
  StereoCandidate candidate;
  EXPECT_EQ(judgePair(rig, left, detection(rig.right, p, 1.0), r_ball, settings, &candidate), PairVerdict::kAccepted);
  EXPECT_LT((candidate.position_W_m - p).norm(), 1e-6);
  // A ball-sized image of a thing twice the ball's size at twice the distance: the wrong size there.
  EXPECT_EQ(judgePair(rig, left, detection(rig.right, p, 2.0), r_ball, settings), PairVerdict::kRadius);
  // Off the epipolar line.
  ImageDetection shifted = detection(rig.right, p, 1.0);
  shifted.centre_px.y() += 5.0;
  EXPECT_EQ(judgePair(rig, left, shifted, r_ball, settings), PairVerdict::kEpipolar);
  // Far away, along the left ray.
  const Eigen::Vector3d far = rig.left.world_from_camera.translation() +
                              30.0 * (p - rig.left.world_from_camera.translation()).normalized();
  ImageDetection far_right = detection(rig.right, far, 1.0);
  EXPECT_EQ(judgePair(rig, detection(rig.left, far, 1.0), far_right, r_ball, settings), PairVerdict::kDepth);
}

TEST(BadInput, RefusedWithoutCamerasOrWithBadImages) {
  robot::RobotParameters no_cameras = test::shippedParameters();
  no_cameras.cameras.reset();
  EXPECT_THROW(Detector(no_cameras, shippedBall()), std::invalid_argument);
  EXPECT_THROW(SceneRenderer(no_cameras, shippedBall(), {}, 0.8, SceneKind::kPlain, 1), std::invalid_argument);
  EXPECT_THROW(SceneRenderer(test::shippedParameters(), shippedBall(), {}, -1.0, SceneKind::kPlain, 1), std::invalid_argument);
  ImageBallDetector detector;
  EXPECT_THROW(detector.detect(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(detector.detect(cv::Mat(10, 10, CV_32FC3)), std::invalid_argument);
  EXPECT_FALSE(sceneKindFromName("forest"));
  EXPECT_EQ(sceneKindFromName("clutter"), SceneKind::kClutter);
  EXPECT_EQ(sceneName(SceneKind::kPlain), "plain");
}

}  // namespace
}  // namespace doggy::perception
