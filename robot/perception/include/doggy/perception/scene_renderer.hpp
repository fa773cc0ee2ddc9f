#pragma once
// Synthetic stereo images of one throw: what the rig on the yaw body sees while a ball flies
// from the thrower towards the robot (thesis §2.5: 50 Hz stereo images, the ball found in both).
// Everything is traced per pixel through the camera model (the distortion inverted once per
// pixel, as the chessboard renderer does), so the ball's image is the camera model's: its centre
// is project() of the ball centre and its radius sphereImageRadius_px(), to sub-pixel.
//
// Per frame: a static background (sky gradient with clouds, textured ground, buildings, a fence,
// a pole), the ball as a Lambertian-shaded sphere of a colour drawn per throw, averaged over
// sub-exposures spread across the exposure (motion blur), the lighting's gain and offset (drawn
// per throw, drifting slowly within it) and sensor noise. The `clutter` scene adds what the
// Open Campus day had: drifting, fluttering leaves (irregular, some ball-sized), the thrower (a
// moving silhouette with a round head), a large ball rolling slowly over the ground and a round
// lamp. Deterministic: a frame depends only on the seed, the throw, the frame index (or its time)
// and the pose (docs/perception.md, "Synthetic scenes").

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "doggy/ball/ball_parameters.hpp"
#include "doggy/ball/flight.hpp"
#include "doggy/perception/camera_geometry.hpp"
#include "doggy/perception/stereo_frame.hpp"
#include "doggy/robot/parameters.hpp"

namespace doggy::perception {

enum class SceneKind { kPlain, kClutter };

/// "plain" or "clutter".
std::string_view sceneName(SceneKind scene);
/// The scene of a name, or nothing for an unknown name.
std::optional<SceneKind> sceneKindFromName(std::string_view name);

struct SceneSettings {
  int supersampling = 3;      ///< ball samples per pixel along each axis
  int sub_exposures = 8;      ///< ball positions averaged over the exposure (motion blur)
  double noise_std_grey = 2.0;  ///< white sensor noise per channel, grey levels of 255
  /// Frames before the release (the ball is still hidden in the hand): the detector's background
  /// learns the scene in them, as it would while the thrower winds up.
  int pre_roll_frames = 10;
  /// Frames after the flight time to the aim point (the ball is then above the cameras' view).
  double after_aim_s = 0.1;
  bool draw_ball = true;  ///< false: the scene alone (false-detection studies)
  /// A moving camera's background smear from two sub-exposures instead of sub_exposures (when
  /// that is even) where the background moves less than a pixel over the exposure: the mean of
  /// bilinear samples symmetric about a pixel centre, within a pixel of it, is then the same
  /// (to the samples' spread across the motion; test_moving_camera). false: always all of them.
  bool fewer_slow_sub_exposures = true;
};

/// The ball as one camera sees it at a frame's mid-exposure.
struct BallImageTruth {
  bool in_front = false;  ///< the centre is in front of the camera
  Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();  ///< project() of the ball centre
  double radius_px = 0.0;                               ///< sphereImageRadius_px()
  Eigen::Vector2d velocity_px_per_s = Eigen::Vector2d::Zero();  ///< the image velocity of the centre
  /// Released, in front, and the whole disc (centre ± radius) inside the image.
  bool whole_in_image = false;
};

/// FrameTruth::index of a frame rendered at a given time (renderFrameAt), off the schedule.
inline constexpr int kUnscheduledFrame = -1;

struct FrameTruth {
  int index = 0;  ///< the frame's index, or kUnscheduledFrame
  double time_s = 0.0;  ///< mid-exposure, since the release (negative in the pre-roll)
  bool released = false;
  ball::BallState ball;  ///< at time_s (the release state before it)
  BallImageTruth left;
  BallImageTruth right;
};

struct RenderedFrame {
  cv::Mat left;   ///< 8-bit BGR, the left camera's size
  cv::Mat right;  ///< 8-bit BGR, the right camera's size
  StereoPose poses;
  FrameTruth truth;
};

/// What a throw's images hold besides the ball, drawn from the seed (summary.json reports it).
struct SceneLighting {
  double gain = 1.0;           ///< per throw
  double offset = 0.0;         ///< per throw, of full scale
  double drift_amplitude = 0.0;  ///< relative gain swing within the throw
  double drift_period_s = 1.0;
  Eigen::Vector3d ball_colour_bgr = Eigen::Vector3d::Ones();  ///< linear, [0, 1]
  Eigen::Vector3d sun_direction_W = Eigen::Vector3d::UnitZ();  ///< unit, towards the sun
};

/// Whether an image detection is the ball of `truth`: released, in front, and the centre within
/// max(2 px, half the true radius) of the true centre (the scoring of tests and `doggy throw`).
bool detectsBall(const ImageDetection& detection, const BallImageTruth& truth, bool released);

/// Whether a stereo candidate is the ball: within max(0.1 m, 5 % of its distance from the left
/// camera) of the true centre (the depth error grows with the distance squared).
bool candidateIsBall(const StereoCandidate& candidate, const FrameTruth& truth, const StereoPose& poses);

/// The rig's joints at a frame's mid-exposure and their rates (all rates 0: a still camera).
struct RigMotion {
  double yaw_rad = 0.0;
  Eigen::Vector2d bearing_rad = Eigen::Vector2d::Zero();
  double yaw_rate_rad_per_s = 0.0;
  Eigen::Vector2d bearing_rate_rad_per_s = Eigen::Vector2d::Zero();
};

class SceneRenderer {
 public:
  /// `parameters.cameras` must be set (throws std::invalid_argument otherwise); `release` is the
  /// ball at the release (time 0), flown with `ball`'s drag; `thrower_m` is the release point
  /// (the thrower stands behind it in the clutter scene); `flight_time_s` sets the frame count.
  SceneRenderer(const robot::RobotParameters& parameters, const ball::BallParameters& ball,
                const ball::BallState& release, double flight_time_s, SceneKind scene, std::uint64_t seed,
                SceneSettings settings = {});
  ~SceneRenderer();
  SceneRenderer(const SceneRenderer&) = delete;
  SceneRenderer& operator=(const SceneRenderer&) = delete;
  SceneRenderer(SceneRenderer&&) noexcept;
  SceneRenderer& operator=(SceneRenderer&&) noexcept;

  /// Frames of the throw: the pre-roll, then until after_aim_s past the flight time.
  int frameCount() const;
  /// Mid-exposure time of frame `index`, s since the release.
  double frameTime_s(int index) const;
  /// The truth alone (no images) at frame `index` for the cameras at `poses`.
  FrameTruth truth(int index, const StereoPose& poses) const;
  /// The truth alone at mid-exposure time `time_s` (s since the release), off the schedule.
  FrameTruth truthAt(double time_s, const StereoPose& poses) const;
  /// Frame `index` as the rig sees it at yaw `yaw_rad` and bearing `bearing_rad` (at rest: 0).
  /// The background is traced once per pose and reused while the pose stays the same.
  RenderedFrame renderFrame(int index, double yaw_rad = 0.0, const Eigen::Vector2d& bearing_rad = Eigen::Vector2d::Zero());
  /// Frame `index` with the rig moving: the cameras follow the joints' rates over the exposure,
  /// so the background and every body are smeared by the camera's motion as well as their own
  /// (the truth stays at mid-exposure). The sharp background is traced once per mid-exposure pose.
  RenderedFrame renderFrame(int index, const RigMotion& motion);
  /// A frame at mid-exposure time `time_s` (s since the release, |time_s| ≤ 1000 s; throws
  /// std::invalid_argument otherwise) with the rig moving, for a loop whose frames are not on
  /// the renderer's schedule (the ball game's random camera phase). The same scene, ball and
  /// blur as renderFrame; its noise is drawn from streams of its own, one per microsecond of
  /// time, so the scheduled frames are unchanged. The truth's index is kUnscheduledFrame.
  RenderedFrame renderFrameAt(double time_s, const RigMotion& motion);

  /// The ball's share of each pixel over the exposure (CV_32F in [0, 1], no background, shading,
  /// lighting or noise), by the same sampling as renderFrame: what the tests measure the image
  /// of the ball on. {left, right}.
  std::pair<cv::Mat, cv::Mat> ballCoverage(int index, const StereoPose& poses) const;

  const SceneLighting& lighting() const;
  const SceneSettings& settings() const;
  SceneKind scene() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace doggy::perception
