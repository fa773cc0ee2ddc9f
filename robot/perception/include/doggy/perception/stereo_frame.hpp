#pragma once
// What the detector hands the tracker at every camera frame: the ball-sized circles found in each
// image, paired across the two images by the epipolar geometry and triangulated (thesis §2.5: "the
// MHT combines the circles from both images into a 3D representation"). The detector
// (detection.hpp) fills it from images; tests and the tracker's own checks may fill it from a
// known flight. docs/perception.md describes the pipeline.

#include <vector>

#include <Eigen/Core>

namespace doggy::perception {

/// One circle found in one image.
struct ImageDetection {
  Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();  ///< sub-pixel centre, distorted image coordinates
  double radius_px = 0.0;                               ///< fitted radius
  double score = 0.0;  ///< detector confidence in [0, 1] (circularity, contrast: detection.hpp)
};

/// A left/right pair of detections that can be one sphere: its triangulated centre.
struct StereoCandidate {
  Eigen::Vector3d position_W_m = Eigen::Vector3d::Zero();
  /// First-order covariance of position_W_m from the centroid noise (triangulation.hpp), m².
  Eigen::Matrix3d covariance_m2 = Eigen::Matrix3d::Identity();
  ImageDetection left;
  ImageDetection right;
  double epipolar_distance_px = 0.0;  ///< of the pair, undistorted (triangulation.hpp)
};

/// One stereo frame's candidates. time_s is the middle of the exposure (both cameras are
/// triggered together, thesis §2.6), on the clock of the truth or of the log.
struct StereoFrame {
  int index = 0;
  double time_s = 0.0;
  std::vector<StereoCandidate> candidates;
};

}  // namespace doggy::perception
