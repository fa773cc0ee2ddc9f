#pragma once
// The stereo calibration from chessboard image pairs on OpenCV: corners by findChessboardCorners
// and cornerSubPix, each camera's intrinsics by calibrateCamera as the start, then everything
// (both cameras' intrinsics and the pair's relative pose) together by stereoCalibrate. docs/perception.md describes the procedure.

#include <optional>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "doggy/perception/chessboard.hpp"
#include "doggy/robot/parameters.hpp"

namespace doggy::perception {

/// The board's inner corners in an 8-bit grey image, refined to sub-pixel accuracy, in the
/// pattern's order (boardCorners) with the first square dark: the same physical corner comes
/// first in every image, whichever way OpenCV walked the grid. Nothing when no board is found.
std::optional<std::vector<cv::Point2f>> findBoardCorners(const cv::Mat& grey, const ChessboardPattern& pattern);

/// One camera's calibration: the intrinsics (image size, focal lengths, principal point,
/// distortion; position and orientation unset) and the RMS reprojection error over its corners
/// at the joint solution.
struct CameraCalibration {
  robot::CameraParameters intrinsics;
  double rms_px = 0.0;
};

/// The calibration of a pair.
struct StereoCalibration {
  CameraCalibration left;
  CameraCalibration right;
  /// T_R_L: left-camera coordinates to right-camera coordinates (x_R = R x_L + t).
  Eigen::Isometry3d right_from_left = Eigen::Isometry3d::Identity();
  double stereo_rms_px = 0.0;  ///< RMS over both images of every pair, intrinsics fixed
  int pairs = 0;
};

/// Calibrates from the corners of `pairs` boards seen by both cameras (left_corners[i] and
/// right_corners[i] one board; each in the pattern's order). At least 3 pairs; throws
/// std::invalid_argument otherwise.
StereoCalibration calibrateStereo(const std::vector<std::vector<cv::Point2f>>& left_corners,
                                  const std::vector<std::vector<cv::Point2f>>& right_corners,
                                  const ChessboardPattern& pattern, const Eigen::Vector2i& left_size_px,
                                  const Eigen::Vector2i& right_size_px);

/// The rig `given` with the calibrated intrinsics of both cameras and the right camera's pose on
/// the yaw body from the stereo extrinsics, T_J1'_R = T_J1'_L T_R_L⁻¹. The left camera's pose on
/// the yaw body stays the given one: a chessboard shows where the cameras are relative to each
/// other, not where they are on the robot.
robot::CameraRigParameters calibratedRig(const robot::CameraRigParameters& given, const StereoCalibration& calibration);

}  // namespace doggy::perception
