// Tests of the chessboard renderer and the stereo calibration (robot/perception): the rendered
// corners where the camera model puts them, and the calibration recovering a known rig from
// rendered boards. Thresholds are set from the measured figures with margin (printed below).

#include <cmath>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include "doggy/perception/camera_geometry.hpp"
#include "doggy/perception/chessboard.hpp"
#include "doggy/perception/projection.hpp"
#include "doggy/perception/stereo_calibration.hpp"
#include "doggy/robot/parameters.hpp"

namespace doggy::perception {
namespace {

const ChessboardPattern kPattern{9, 6, 0.06};

/// The rig the boards are rendered with: the shipped one with the right camera moved (baseline
/// 0.262 m, turned 1°) and other intrinsics, so a calibration that returned the shipped values
/// would fail.
robot::RobotParameters truthParameters() {
  robot::RobotParameters parameters = robot::loadParameters(robot::defaultParameterFile());
  robot::CameraParameters& right = parameters.cameras->right;
  right.focal_length_px = {496.3, 495.0};
  right.principal_point_px = {314.2, 244.9};
  right.distortion_k1_k2_p1_p2_k3 << -0.125, 0.09, 0.0004, -0.0006, -0.015;
  right.position_m = {0.118, -0.137, 0.183};
  right.pan_tilt_roll_rad += Eigen::Vector3d(0.0175, -0.004, 0.006);
  return parameters;
}

struct RenderedSet {
  StereoPose rig;
  std::vector<Eigen::Isometry3d> poses;
  std::vector<cv::Mat> left, right;
};

const RenderedSet& renderedSet() {
  static const RenderedSet set = [] {
    RenderedSet s;
    s.rig = RigKinematics(truthParameters()).cameraPoses(0.0, Eigen::Vector2d::Zero());
    s.poses = randomBoardPoses(s.rig, kPattern, 16, 3);
    s.left = renderChessboards(s.rig.left, s.poses, kPattern, RenderSettings{}, 1);
    s.right = renderChessboards(s.rig.right, s.poses, kPattern, RenderSettings{}, 2);
    return s;
  }();
  return set;
}

TEST(Chessboard, PatternsMustBeUnambiguous) {
  EXPECT_EQ(patternProblem(kPattern), "");
  EXPECT_NE(patternProblem({8, 6, 0.06}).find("odd"), std::string::npos);
  EXPECT_NE(patternProblem({2, 5, 0.06}).find("3 to 100"), std::string::npos);
  EXPECT_NE(patternProblem({9, 6, 60.0}).find("(0, 1] m"), std::string::npos);
}

TEST(Chessboard, RenderingIsDeterministic) {
  const RenderedSet& set = renderedSet();
  const std::vector<cv::Mat> again = renderChessboards(set.rig.left, {set.poses[0]}, kPattern, RenderSettings{}, 1);
  EXPECT_EQ(cv::norm(again[0], set.left[0], cv::NORM_INF), 0.0);
  const std::vector<cv::Mat> other = renderChessboards(set.rig.left, {set.poses[0]}, kPattern, RenderSettings{}, 9);
  EXPECT_GT(cv::norm(other[0], set.left[0], cv::NORM_INF), 0.0);  // the noise follows the seed
}

// The renderer against the camera model: the detected corners are where project() puts the
// board's corners (the renderer inverts the model pixel by pixel, so this checks both).
TEST(Chessboard, DetectedCornersAreWhereTheModelProjectsThem) {
  const RenderedSet& set = renderedSet();
  const std::vector<cv::Point3f> board = boardCorners(kPattern);
  double sum_sq = 0.0, worst = 0.0;
  int count = 0;
  for (std::size_t view = 0; view < set.poses.size(); ++view) {
    for (const auto& [camera, image] : {std::pair{&set.rig.left, &set.left[view]}, std::pair{&set.rig.right, &set.right[view]}}) {
      const auto corners = findBoardCorners(*image, kPattern);
      ASSERT_TRUE(corners.has_value()) << "view " << view;
      for (std::size_t i = 0; i < board.size(); ++i) {
        const Eigen::Vector3d corner_B(board[i].x, board[i].y, board[i].z);
        const Eigen::Vector2d expected = project(*camera, set.poses[view] * corner_B)->pixel_px;
        const double error = (Eigen::Vector2d((*corners)[i].x, (*corners)[i].y) - expected).norm();
        sum_sq += error * error;
        worst = std::max(worst, error);
        ++count;
      }
    }
  }
  const double rms = std::sqrt(sum_sq / count);
  std::printf("rendered corners vs the model: RMS %.4f px, max %.4f px over %d corners\n", rms, worst, count);
  EXPECT_LT(rms, 0.1);
  EXPECT_LT(worst, 0.5);  // a wrong order (a half turn) would give errors of 100 px
}

TEST(Chessboard, NoBoardIsFoundInAnEmptyImage) {
  const cv::Mat grey(480, 640, CV_8U, cv::Scalar(110));
  EXPECT_FALSE(findBoardCorners(grey, kPattern).has_value());
}

TEST(StereoCalibration, RecoversTheRigFromRenderedBoards) {
  const RenderedSet& set = renderedSet();
  std::vector<std::vector<cv::Point2f>> left, right;
  for (std::size_t view = 0; view < set.poses.size(); ++view) {
    left.push_back(*findBoardCorners(set.left[view], kPattern));
    right.push_back(*findBoardCorners(set.right[view], kPattern));
  }
  const robot::RobotParameters truth = truthParameters();
  const StereoCalibration result = calibrateStereo(left, right, kPattern, {640, 480}, {640, 480});
  // Calibrate against the shipped rig: the right camera's pose comes from the boards.
  const robot::CameraRigParameters shipped = *robot::loadParameters(robot::defaultParameterFile()).cameras;
  const robot::CameraRigParameters rig = calibratedRig(shipped, result);

  double worst_focal = 0.0;
  for (const auto& [estimated, true_camera] : {std::pair{&rig.left, &truth.cameras->left}, std::pair{&rig.right, &truth.cameras->right}}) {
    for (int axis = 0; axis < 2; ++axis) {
      worst_focal = std::max(worst_focal, std::abs(estimated->focal_length_px[axis] / true_camera->focal_length_px[axis] - 1.0));
    }
    EXPECT_LT((estimated->principal_point_px - true_camera->principal_point_px).norm(), 2.0);
  }
  const double baseline_error_m = (rig.right.position_m - rig.left.position_m).norm() -
                                  (truth.cameras->right.position_m - truth.cameras->left.position_m).norm();
  const double position_error_m = (rig.right.position_m - truth.cameras->right.position_m).norm();
  const Eigen::Matrix3d turn_error =
      mountRotation(rig.right.pan_tilt_roll_rad).transpose() * mountRotation(truth.cameras->right.pan_tilt_roll_rad);
  const double angle_error_rad = Eigen::AngleAxisd(turn_error).angle();
  std::printf("calibration from %d rendered pairs: RMS left %.4f px, right %.4f px, stereo %.4f px; focal lengths within "
              "%.4f %%, baseline error %.4f mm, right camera %.4f mm and %.4f deg off\n",
              result.pairs, result.left.rms_px, result.right.rms_px, result.stereo_rms_px, 100.0 * worst_focal,
              1e3 * baseline_error_m, 1e3 * position_error_m, angle_error_rad * 180.0 / 3.141592653589793);
  EXPECT_EQ(result.pairs, 16);
  EXPECT_LT(worst_focal, 0.005);
  EXPECT_LT(std::abs(baseline_error_m), 1e-3);
  EXPECT_LT(position_error_m, 1e-3);
  EXPECT_LT(angle_error_rad, 0.003);
  EXPECT_LT(result.left.rms_px, 0.3);
  EXPECT_LT(result.right.rms_px, 0.3);
  EXPECT_LT(result.stereo_rms_px, 0.3);
  // The left camera's pose on the yaw body is the given one.
  EXPECT_EQ(rig.left.position_m, shipped.left.position_m);
  EXPECT_EQ(rig.left.pan_tilt_roll_rad, shipped.left.pan_tilt_roll_rad);
}

}  // namespace
}  // namespace doggy::perception
