#pragma once
// The ball detector: ball-sized circles in each image of a stereo pair, paired across the images
// and triangulated (thesis §2.5; the StereoFrame of stereo_frame.hpp is what the tracker gets).
//
// Per image (ImageBallDetector): a running background (the per-pixel mean of past frames,
// learned at 1/n over the first frames, then at a fixed rate) is subtracted, the absolute
// differences of the three colour channels summed (colour-agnostic: a ball of any colour differs
// from the background in some channel), thresholded, and the connected blobs measured: a soft
// mask (difference over the blob's typical contrast, capped at 1) gives the area, the centroid
// and the second moments. A ball smeared over the exposure is a stadium (a disc swept along its
// image velocity); the moments' elongation gives the sweep and the minor axis the radius, exactly
// for a stadium. Kept: radius in range, elongation no more than a swept ball's, and an area that
// fills the fitted stadium (leaves with lobes and the thrower's limbs do not).
//
// Per pair (matchStereo, stereo_matching.hpp): the epipolar distance, the triangulated depth and
// the image radii against sphereImageRadius_px at that point. docs/perception.md has the choice of
// method and the measured figures.

#include <vector>

#include <opencv2/core.hpp>

#include "doggy/ball/ball_parameters.hpp"
#include "doggy/perception/camera_geometry.hpp"
#include "doggy/perception/stereo_frame.hpp"
#include "doggy/robot/parameters.hpp"

namespace doggy::perception {

struct DetectorSettings {
  /// Foreground: the sum of the three channels' absolute differences from the background, grey
  /// levels (the sensor noise of 2 per channel gives a sum with σ ≈ 3.5 after the background mean).
  double threshold_grey = 30.0;
  double background_rate = 0.05;  ///< the running mean's weight of a new frame after the first 1/rate frames
  double min_radius_px = 1.8;
  double max_radius_px = 45.0;
  /// The longest sweep accepted, in ball radii: 15 m/s over a 4 ms exposure is 6 cm, 1.3 radii.
  double max_sweep_radii = 3.0;
  /// Soft area over the fitted stadium's area, at least: the shaded side of a ball differs less
  /// from the background than the lit side, so a ball fills its outline by 0.7–1.
  double min_fill = 0.6;
  double max_fill = 1.2;   ///< and at most
  /// Centroid noise per coordinate for the triangulation covariance, px: the plain scenes'
  /// measured RMS of 0.17 px (test_ball_detection), rounded up (docs/perception.md).
  double centroid_sigma_px = 0.2;
  double max_epipolar_px = 2.0;      ///< pairs farther from the epipolar line are not one ball
  double radius_tolerance = 0.3;     ///< |radius / sphereImageRadius_px − 1| at the triangulated point, at most
  double min_depth_m = 0.3;          ///< triangulated distance from the left camera, at least
  double max_depth_m = 15.0;         ///< and at most
  int max_blobs_per_image = 64;      ///< the largest are measured first; more are dropped
};

/// The detections of one image, measured.
struct BlobMeasurement {
  ImageDetection detection;
  double sweep_px = 0.0;   ///< fitted sweep length along the major axis
  double fill = 0.0;       ///< soft area over the fitted stadium's
  double area_px = 0.0;    ///< soft area
};

/// One camera's detector: the running background and the blobs against it.
class ImageBallDetector {
 public:
  explicit ImageBallDetector(DetectorSettings settings = {});

  /// The ball-like blobs of `image` (8-bit BGR or grey, always the same size), then learns it
  /// into the background. The first frame only starts the background (no detections).
  std::vector<ImageDetection> detect(const cv::Mat& image);
  /// Forget the background (e.g. after the camera moved: it no longer matches the image).
  void reset();
  /// The measurements of every blob of the last image, kept or not (tests and diagnostics).
  const std::vector<BlobMeasurement>& lastBlobs() const { return blobs_; }

 private:
  DetectorSettings settings_;
  cv::Mat background_;  // CV_32FC3 or CV_32FC1
  cv::Mat background8_, difference3_, difference_, mask_, still_, labels_, stats_, centroids_;
  int frames_ = 0;
  std::vector<BlobMeasurement> blobs_;
};

/// The detector of a stereo pair: one ImageBallDetector per camera and the stereo matcher.
class Detector {
 public:
  /// `parameters.cameras` must be set (throws std::invalid_argument otherwise).
  Detector(const robot::RobotParameters& parameters, const ball::BallParameters& ball, DetectorSettings settings = {});

  /// The stereo candidates of one pair taken with the cameras at `poses` (the image detections
  /// are in lastLeft()/lastRight()). When the poses differ from the last call's (the yaw or the
  /// bearing moved), the backgrounds are learned afresh: this detector needs a still camera.
  StereoFrame detect(const cv::Mat& left, const cv::Mat& right, const StereoPose& poses, int index = 0,
                     double time_s = 0.0);

  const std::vector<ImageDetection>& lastLeft() const { return left_detections_; }
  const std::vector<ImageDetection>& lastRight() const { return right_detections_; }
  const DetectorSettings& settings() const { return settings_; }
  /// The per-image detectors (their last blobs, for diagnostics).
  const ImageBallDetector& leftImages() const { return left_; }
  const ImageBallDetector& rightImages() const { return right_; }
  void reset();

 private:
  DetectorSettings settings_;
  double ball_radius_m_ = 0.0;
  ImageBallDetector left_;
  ImageBallDetector right_;
  bool have_pose_ = false;
  StereoPose last_pose_;
  std::vector<ImageDetection> left_detections_;
  std::vector<ImageDetection> right_detections_;
};

}  // namespace doggy::perception
