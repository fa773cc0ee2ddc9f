#pragma once
// The ball game's perception from images (`doggy play --perception images`): every camera frame
// rendered by the scene renderer with the cameras where the plant's yaw and bearing put them
// (and their rates, for the exposure's blur), then the image detector, whose background warps
// with the moving cameras because one detector sees the whole throw. Its StereoFrame goes to the
// same tracker as the candidate model's. Each frame is also scored against the renderer's truth
// (PerceptionTally): what the candidate model's defaults are set from (docs/game.md).

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "doggy/ball/ball_parameters.hpp"
#include "doggy/ball/throws.hpp"
#include "doggy/perception/detection.hpp"
#include "doggy/perception/scene_renderer.hpp"
#include "doggy/perception/stereo_frame.hpp"
#include "doggy/perception/synthetic_candidates.hpp"
#include "doggy/robot/parameters.hpp"

namespace doggy::experiments {

/// The candidate model's defaults in the game, per scene, set from the image pipeline measured in
/// the game itself (`doggy play --perception images --throws 20 --seed 1 --threads 1`,
/// summary.json's perception_measured; docs/game.md, "The candidate model, measured"): the
/// centroid noise per image coordinate (the larger coordinate's RMS error, rounded up), the
/// probability that a whole ball is missed in one image (the miss rate, rounded), and in the
/// clutter scene as many objects as give about the rendered clutter's false stereo candidates
/// per frame.
struct MeasuredCandidateModel {
  double centroid_sigma_px = 0.0;
  double miss_probability = 0.0;
  int leaves = 0;
  int static_objects = 0;
};
/// plain: RMS 0.092, 0.144 px; 2 of 1127 whole balls missed; 0.003 false candidates per frame.
inline constexpr MeasuredCandidateModel kMeasuredPlainModel{0.15, 0.002, 0, 0};
/// clutter: RMS 0.213, 0.230 px; 5.2 % of 1128 missed; 1.71 false candidates per frame (the
/// model with one leaf, no static object and the thrower's head: 1.66; with its former 4 leaves
/// and 2 static objects, 5.1).
inline constexpr MeasuredCandidateModel kMeasuredClutterModel{0.25, 0.05, 1, 0};

const MeasuredCandidateModel& measuredModelOf(perception::SyntheticScene scene);

/// The synthetic candidate source of `scene` with those defaults.
perception::SyntheticSourceSettings measuredCandidateModel(perception::SyntheticScene scene);

/// What the perception did against the truth over a throw's camera frames (the pre-roll not
/// counted). The image figures stay zero for the candidate model, which draws no images.
struct PerceptionTally {
  int frames = 0;            ///< camera frames exposed
  int false_candidates = 0;  ///< stereo candidates that are not the ball
  int whole_ball_images = 0;   ///< images (left and right) with the whole released ball in view
  int missed_ball_images = 0;  ///< of those, without a detection of the ball (detectsBall)
  int centroid_errors = 0;     ///< detections of the ball whose centroid error is summed below
  Eigen::Vector2d centroid_error_squares_px2 = Eigen::Vector2d::Zero();  ///< per image coordinate

  void add(const PerceptionTally& other);
};

/// One throw's image pipeline: the renderer of its scene and one detector for all its frames.
class ImagePerception {
 public:
  /// `seed` draws the scene (lighting, ball colour, clutter) and the sensor noise.
  ImagePerception(const robot::RobotParameters& robot, const ball::BallParameters& ball, const ball::Throw& thrown,
                  perception::SceneKind scene, std::uint64_t seed);

  /// The stereo candidates of the frame exposed at `time_s` (mid-exposure, s since the release)
  /// with the rig moving as `motion` says. Before the first frame, the renderer's pre-roll frames
  /// are shown to the detector one camera period apart at the first frame's pose, held still
  /// (the robot waits at rest before the throw), so that its background has learned the scene.
  perception::StereoFrame expose(int index, double time_s, const perception::RigMotion& motion);

  /// The last frame's left image and its detections.
  const cv::Mat& leftImage() const { return left_image_; }
  const std::vector<perception::ImageDetection>& leftDetections() const { return detector_.lastLeft(); }
  const PerceptionTally& tally() const { return tally_; }

 private:
  void preRoll(double first_time_s, const perception::RigMotion& motion);
  void score(const perception::RenderedFrame& rendered, const perception::StereoFrame& frame);

  perception::SceneRenderer renderer_;
  perception::Detector detector_;
  double frame_period_s_ = 0.0;
  bool rolled_ = false;
  cv::Mat left_image_;
  PerceptionTally tally_;
};

}  // namespace doggy::experiments
