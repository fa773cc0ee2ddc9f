#include "doggy/perception/stereo_calibration.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace doggy::perception {
namespace {

constexpr int kMinimumPairs = 3;

/// Mean grey level at the centre of the quad of inner corners (c, r)…(c + 1, r + 1).
double quadGrey(const cv::Mat& grey, const std::vector<cv::Point2f>& corners, int columns, int column, int row) {
  const auto at = [&](int c, int r) { return corners[static_cast<std::size_t>(r * columns + c)]; };
  const cv::Point2f centre = 0.25f * (at(column, row) + at(column + 1, row) + at(column, row + 1) + at(column + 1, row + 1));
  const int x = std::clamp(static_cast<int>(std::lround(centre.x)), 1, grey.cols - 2);
  const int y = std::clamp(static_cast<int>(std::lround(centre.y)), 1, grey.rows - 2);
  return cv::mean(grey(cv::Rect(x - 1, y - 1, 3, 3)))[0];
}

/// Puts the corners into the canonical order: the first quad dark (a half turn of the grid
/// changes its colour, as the pattern has one odd and one even count).
void canonicalise(const cv::Mat& grey, std::vector<cv::Point2f>& corners, const ChessboardPattern& pattern) {
  const double first = quadGrey(grey, corners, pattern.inner_columns, 0, 0);
  const double next = quadGrey(grey, corners, pattern.inner_columns, 1, 0);
  if (first > next) std::reverse(corners.begin(), corners.end());
}

/// Half the sub-pixel search window: 40 % of the smallest corner spacing, so the window never
/// reaches a neighbouring corner, within [2, 11] px.
int refinementHalfWindow(const std::vector<cv::Point2f>& corners, const ChessboardPattern& pattern) {
  double spacing = 1e9;
  for (int row = 0; row < pattern.inner_rows; ++row) {
    for (int column = 0; column + 1 < pattern.inner_columns; ++column) {
      const std::size_t i = static_cast<std::size_t>(row * pattern.inner_columns + column);
      spacing = std::min(spacing, static_cast<double>(cv::norm(corners[i + 1] - corners[i])));
    }
  }
  return std::clamp(static_cast<int>(0.4 * spacing), 2, 11);
}

robot::CameraParameters toIntrinsics(const cv::Mat& k, const cv::Mat& d, const Eigen::Vector2i& size) {
  robot::CameraParameters camera;
  camera.image_size_px = size;
  camera.focal_length_px = {k.at<double>(0, 0), k.at<double>(1, 1)};
  camera.principal_point_px = {k.at<double>(0, 2), k.at<double>(1, 2)};
  for (int i = 0; i < 5; ++i) camera.distortion_k1_k2_p1_p2_k3[i] = d.at<double>(i);
  return camera;
}

/// The RMS over all views of one camera's per-view RMS errors (every view has the same corners).
double rmsOfViews(const cv::Mat& view_errors, int camera) {
  double sum_sq = 0.0;
  for (int view = 0; view < view_errors.rows; ++view) sum_sq += std::pow(view_errors.at<double>(view, camera), 2);
  return std::sqrt(sum_sq / view_errors.rows);
}

/// One camera's intrinsics from its views alone, into `k` and `d`.
void calibrateOne(const std::vector<std::vector<cv::Point3f>>& board,
                  const std::vector<std::vector<cv::Point2f>>& corners, const Eigen::Vector2i& size, cv::Mat& k,
                  cv::Mat& d) {
  std::vector<cv::Mat> rotations, translations;
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-12);
  cv::calibrateCamera(board, corners, cv::Size(size.x(), size.y()), k, d, rotations, translations, 0, criteria);
}

}  // namespace

std::optional<std::vector<cv::Point2f>> findBoardCorners(const cv::Mat& grey, const ChessboardPattern& pattern) {
  std::vector<cv::Point2f> corners;
  const cv::Size size(pattern.inner_columns, pattern.inner_rows);
  if (!cv::findChessboardCorners(grey, size, corners, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
    return std::nullopt;
  }
  const int half = refinementHalfWindow(corners, pattern);
  cv::cornerSubPix(grey, corners, cv::Size(half, half), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-4));
  canonicalise(grey, corners, pattern);
  return corners;
}

StereoCalibration calibrateStereo(const std::vector<std::vector<cv::Point2f>>& left_corners,
                                  const std::vector<std::vector<cv::Point2f>>& right_corners,
                                  const ChessboardPattern& pattern, const Eigen::Vector2i& left_size_px,
                                  const Eigen::Vector2i& right_size_px) {
  if (left_corners.size() != right_corners.size() || left_corners.size() < kMinimumPairs) {
    throw std::invalid_argument("calibrateStereo: needs the same number of left and right views, at least 3");
  }
  const std::vector<std::vector<cv::Point3f>> board(left_corners.size(), boardCorners(pattern));
  StereoCalibration out;
  out.pairs = static_cast<int>(left_corners.size());
  // Each camera alone first (OpenCV's closed-form start from the boards' homographies), then
  // both together: the rig's rigidity (one T_R_L for every pair) pins down what one camera alone
  // leaves loose, the focal length against the board's distance, which else shifts the cameras
  // along the optical axis by millimetres.
  cv::Mat k_left, d_left, k_right, d_right;
  calibrateOne(board, left_corners, left_size_px, k_left, d_left);
  calibrateOne(board, right_corners, right_size_px, k_right, d_right);
  cv::Mat rotation, translation, essential, fundamental, view_errors;
  out.stereo_rms_px = cv::stereoCalibrate(
      board, left_corners, right_corners, k_left, d_left, k_right, d_right, cv::Size(left_size_px.x(), left_size_px.y()),
      rotation, translation, essential, fundamental, view_errors, cv::CALIB_USE_INTRINSIC_GUESS,
      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-12));
  out.left = {toIntrinsics(k_left, d_left, left_size_px), rmsOfViews(view_errors, 0)};
  out.right = {toIntrinsics(k_right, d_right, right_size_px), rmsOfViews(view_errors, 1)};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) out.right_from_left.linear()(i, j) = rotation.at<double>(i, j);
    out.right_from_left.translation()[i] = translation.at<double>(i);
  }
  return out;
}

robot::CameraRigParameters calibratedRig(const robot::CameraRigParameters& given, const StereoCalibration& calibration) {
  robot::CameraRigParameters rig = given;
  const auto withIntrinsics = [](robot::CameraParameters camera, const robot::CameraParameters& intrinsics) {
    camera.image_size_px = intrinsics.image_size_px;
    camera.focal_length_px = intrinsics.focal_length_px;
    camera.principal_point_px = intrinsics.principal_point_px;
    camera.distortion_k1_k2_p1_p2_k3 = intrinsics.distortion_k1_k2_p1_p2_k3;
    return camera;
  };
  rig.left = withIntrinsics(given.left, calibration.left.intrinsics);
  rig.right = withIntrinsics(given.right, calibration.right.intrinsics);
  const Eigen::Isometry3d yaw_body_from_right = yawBodyFromCamera(given.left) * calibration.right_from_left.inverse();
  rig.right.position_m = yaw_body_from_right.translation();
  rig.right.pan_tilt_roll_rad = panTiltRollOf(yaw_body_from_right.linear());
  return rig;
}

}  // namespace doggy::perception
