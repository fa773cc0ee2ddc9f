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
// When the camera moves (the yaw pans the rig, the bearing tilts it), the background is warped
// into the new view (background_warp.hpp) instead of being learned afresh; pixels the old view
// did not see are relearned over a few frames and detect nothing until then, and the running
// mean learns faster while the camera moves, so that what the warp gets wrong (parallax of near
// structure, the changing motion blur, resampling) fades within a few frames.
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
  /// When the poses change between calls: warp the backgrounds into the new view (true), or
  /// learn them afresh (false: the detector then needs a still camera).
  bool warp_background = true;
  /// The distance the warp assumes the background at, m: the scenes' buildings, fence and pole
  /// stand at 8–20 m (docs/perception.md); the sky, at infinity, is smooth and does not mind.
  double background_distance_m = 12.0;
  /// While the camera moves and for settle_frames images after its last move: the running
  /// mean's weight of a new frame everywhere but on the ball-like blobs (these keep
  /// background_rate every tenth frame), ...
  double moving_background_rate = 0.25;
  /// ... and foreground only where the image is outside the range of the background within
  /// half the camera's sweep over the exposure (1 px at least, this many at most): the warp's
  /// residual (parallax, the motion blur changing with the pan's speed) grows with the speed.
  int misregistration_px = 2;
  int settle_frames = 10;
  /// Frames a newly exposed pixel must agree with its background (learned at half weight; a
  /// frame that differs starts it afresh) before it may detect anything.
  int relearn_frames = 2;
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
  /// Forget the background.
  void reset();
  /// Carries the background into the view of a camera that moved: pixel (x, y) of the new view
  /// takes the background at (map_x_px, map_y_px) of the old one (viewWarpMaps, CV_32FC1 of the
  /// image's size). Pixels that map outside the old image are unseen: they detect nothing until
  /// `relearn_frames` frames in a row have agreed with their relearned background. No-op before
  /// the first image.
  /// `camera_sweep_px`: how far the camera's motion moves the image over one exposure; while the
  /// background settles, a ball may be swept by that much more than max_sweep_radii.
  void warpBackground(const cv::Mat& map_x_px, const cv::Mat& map_y_px, double camera_sweep_px = 0.0);
  /// Per pixel, the frames learned since it was last unseen (CV_8U, saturating at 255; empty
  /// before the first image): below relearn_frames it detects nothing.
  const cv::Mat& learnedFrames() const { return learned_frames_; }
  /// The measurements of every blob of the last image, kept or not (tests and diagnostics).
  const std::vector<BlobMeasurement>& lastBlobs() const { return blobs_; }

 private:
  DetectorSettings settings_;
  cv::Mat background_;  // CV_32FC3 or CV_32FC1
  cv::Mat background8_, difference3_, difference_, mask_, still_, labels_, stats_, centroids_;
  cv::Mat learned_frames_, mature_, young_, warped_;
  int frames_ = 0;
  int frames_since_warp_ = 0;
  double camera_sweep_px_ = 0.0;  // images since the background was last warped (up to settle_frames)
  cv::Mat background_low_, background_high_, below_, ball_like_;

  void relearnUnseen(const cv::Mat& image);
  void restartDisagreeing(const cv::Mat& image);
  bool settling() const;
  void markBlob(int label, const cv::Rect& box);
  void toleratingDifference(const cv::Mat& image);
  int tolerancePx() const;
  void learn(const cv::Mat& image);
  std::vector<BlobMeasurement> blobs_;
};

/// The detector of a stereo pair: one ImageBallDetector per camera and the stereo matcher.
class Detector {
 public:
  /// `parameters.cameras` must be set (throws std::invalid_argument otherwise).
  Detector(const robot::RobotParameters& parameters, const ball::BallParameters& ball, DetectorSettings settings = {});

  /// The stereo candidates of one pair taken with the cameras at `poses` (the image detections
  /// are in lastLeft()/lastRight()). When the poses differ from the last call's (the yaw or the
  /// bearing moved), the backgrounds are warped into the new views (settings.warp_background;
  /// otherwise learned afresh).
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
  cv::Mat left_grid_, right_grid_;  // normalisedPixelGrid of each camera, made at the first warp
  cv::Mat map_x_px_, map_y_px_;

  double exposure_per_frame_ = 0.0;  // exposure over the frame period

  void warpBackgrounds(const StereoPose& poses);
  double cameraSweep_px() const;
  std::vector<ImageDetection> left_detections_;
  std::vector<ImageDetection> right_detections_;
};

}  // namespace doggy::perception
