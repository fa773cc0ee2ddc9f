#pragma once
// One throw of the ball game in closed loop (thesis ch. 6, the Open Campus day): a person throws,
// the stereo camera on the yaw body sees the ball every camera frame, the tracker predicts its
// first touch of the hitting region, the hitting planner turns the prediction into a task, and
// the MPC (Pseudo Code 1) re-plans with the newest task every camera period while the plant runs
// at 250 Hz; the ball's flight and the head's motion are integrated together, the first contact
// of ball and head found between samples (robot/ball/sphere_contact.hpp) and resolved by the
// impact model (problems/ball_task/impact.hpp, with the head's actual velocity); the rebound flies
// with drag to its landing. The reaction on the robot is neglected (a 30 g ball against the
// robot's kilograms). docs/game.md has the timeline and the figures.
//
// Timeline of a throw (t = 0 at the release; the robot starts at rest facing the thrower, as
// after the sound reaction of thesis §6.2 — its yaw towards the release point, pitch and roll
// zero — and the return cost pulls it back there, problems::BattingConfig::rest_pose_rad):
//  - camera frames every N_up = 5 samples (20 ms) from a random phase; a frame is exposed at its
//    sample with the cameras where the yaw and the bearing put them then;
//  - its candidates are tracked and the task decided at once, but the decision reaches the
//    controller only `camera_latency_s` later (rounded up to whole samples, at least one);
//  - the controller pursues the newest issued task from its issue time (the planner's lead time)
//    to its hit sample; with freeze_at_s, a task is no longer replaced once its hit is that close;
//  - after the contact (or the hit sample, or when no task comes) it waits, which brings it back
//    to rest; the run lasts until `after_s` after the ball's last chance.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "closed_loop.hpp"
#include "game_perception.hpp"
#include "doggy/ball/ball_parameters.hpp"
#include "doggy/ball/sphere_contact.hpp"
#include "doggy/ball/throws.hpp"
#include "doggy/ball_task/tracked_task.hpp"
#include "doggy/perception/synthetic_candidates.hpp"
#include "doggy/perception/tracker.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "doggy/robot/parameters.hpp"

namespace doggy::experiments {

/// Where the game's stereo candidates come from.
enum class GamePerception {
  kModel,   ///< the synthetic candidate source (noise, misses, clutter) with the moving cameras
  kImages,  ///< every frame rendered with the moving cameras, then the image detector (game_perception.hpp)
};

struct GameSettings {
  /// The loop: solver, firmware, plant, guard (mode kMpc; the duration is set per throw).
  ClosedLoopSettings loop;
  GamePerception perception = GamePerception::kModel;
  /// The candidate model: scene, centroid noise, misses (frame_rate_hz is the rig's). Its scene
  /// is the rendered images' scene too. Defaults: measured on the images (game_perception.hpp).
  perception::SyntheticSourceSettings model = measuredCandidateModel(perception::SyntheticScene::kPlain);
  /// Exposure middle → the frame's decision reaches the controller, s (an estimate: half the
  /// 4 ms exposure, read-out and transfer, detection and tracking, one camera period in all).
  double camera_latency_s = 0.02;
  /// Stop replacing the task this long before its hit, s (the ablation); empty: re-plan always.
  std::optional<double> freeze_at_s;
  /// The run goes on this long after the ball's last chance (its true first touch of the
  /// hitting region, or its flight's end), s: the robot returns to rest.
  double after_s = 1.0;
  /// No task while the predicted hit point's RMS uncertainty is above this, m. Larger than
  /// doggy track's 0.02 m: the game re-plans every frame, so a first task may be rough.
  double max_hit_sigma_m = 0.05;
  /// A task that replaces the pursued one may come this close to its hit, s (the first task
  /// keeps ball.yaml's lead_time_s): re-planning refines a hit already under way.
  double min_update_lead_s = 0.04;
};

struct GameModels {
  robot::RobotParameters robot;  ///< the plant's parameters, with the camera rig
  ball::BallParameters ball;
  problems::BattingConfig batting;
};

/// One frame's perception as the game saw it (for the prediction-error plot).
struct GameFrame {
  double time_s = 0.0;                     ///< exposure middle, after the release
  double time_to_true_impact_s = 0.0;      ///< NaN without a true first touch
  double hit_point_error_m = 0.0;          ///< NaN without a prediction or a true first touch
  ball_task::TaskDecision decision = ball_task::TaskDecision::kNoTrack;
};

/// What became of one throw.
struct ThrowOutcome {
  int index = 0;
  std::string solver;              ///< the MPC's
  Eigen::Vector3d thrower_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d target_m = Eigen::Vector3d::Zero();  ///< where the rebound should land
  bool aimed = false;
  double rest_yaw_rad = 0.0;       ///< the yaw it waited at, facing the thrower
  bool reachable = false;          ///< the hitting planner hits it on the true flight
  std::string true_status;         ///< that plan's status
  bool tracked = false;            ///< a confirmed track on the ball before the contact
  int tasks_issued = 0;            ///< frames whose decision was an issued task
  int false_tracks = 0;            ///< confirmed tracks not on the ball (leaves, heads, ghosts)
  int tasks_from_clutter = 0;      ///< issued tasks whose track was not on the ball
  bool touched = false;            ///< ball and head touched
  /// touched while the controller pursued a task (a ball that meets the waiting head is only
  /// touched: its rebound goes anywhere)
  bool hit = false;
  double contact_time_s = 0.0;
  Eigen::Vector3d contact_normal = Eigen::Vector3d::Zero();  ///< head centre → ball, unit
  Eigen::Vector3d contact_radial = Eigen::Vector3d::Zero();  ///< pivot → head centre, unit
  /// |actual − planned contact point on the head's surface|, the planned one of the last task
  /// the controller pursued (NaN without a task or a hit).
  double contact_offset_m = 0.0;
  double head_speed_at_contact_mps = 0.0;
  bool landed = false;
  Eigen::Vector3d landing_m = Eigen::Vector3d::Zero();  ///< at the target's height
  double landing_error_m = 0.0;    ///< horizontal, to the target (NaN without a landing)
  int solves = 0;
  int failed_solves = 0;
  int refused_policies = 0;
  int camera_period_misses = 0;    ///< solves longer than the camera period
  double worst_solve_time_s = 0.0;
  std::vector<double> solve_times_s;
  bool divergence = false;         ///< a joint left its range, a command was not finite, the plant failed
  double joint_limit_excess_rad = 0.0;
  bool returned_to_rest = false;   ///< at the end: |q_i| < 0.05 rad, |q̇_i| < 0.1 rad/s
  std::string run_status;          ///< ClosedLoopResult::status()
  std::vector<GameFrame> frames;
  PerceptionTally perception;      ///< the perception against the truth, every frame
  double wall_time_s = 0.0;
};

/// One camera frame as the game saw it, for a recorder. Pointers live for the call only; the
/// images are null when the perception draws no images (--perception model).
struct GameFrameView {
  int sample = 0;
  double time_s = 0.0;
  const perception::StereoPose* poses = nullptr;
  const perception::StereoFrame* frame = nullptr;
  const cv::Mat* left_image = nullptr;
  const std::vector<perception::ImageDetection>* left_detections = nullptr;
  const perception::Tracker* tracker = nullptr;
  const ball_task::TrackedTask* task = nullptr;
};

/// What a throw shows a recorder (the video): called on the thread that plays the throw.
class GameRecorder {
 public:
  virtual ~GameRecorder() = default;
  virtual void begin(const ball::Throw& thrown, int index, const Eigen::Vector3d& rest_pose_rad) = 0;
  /// Every plant sample k, with the ball at the sample's time.
  virtual void sample(int k, const ClosedLoopSample& sample, const ball::BallState& ball) = 0;
  /// Every camera frame, after the tracker and the task decision.
  virtual void frame(const GameFrameView& view) = 0;
  /// The first touch of ball and head (at most once a throw).
  virtual void contact(const ball::SphereContact& contact, bool hit) = 0;
  virtual void end(const ThrowOutcome& outcome) = 0;
};

class GameThrowRunner {
 public:
  /// Throws std::invalid_argument for settings that cannot be used (a latency that is not finite
  /// or negative, a freeze time that is not positive, no camera rig).
  GameThrowRunner(GameModels models, GameSettings settings);
  /// Plays `thrown` (its index in the game; `seed` draws the camera phase and the candidates' noise);
  /// `recorder`, if given, sees every sample and frame.
  ThrowOutcome play(const ball::Throw& thrown, int index, std::uint64_t seed, GameRecorder* recorder = nullptr) const;
  const GameSettings& settings() const { return settings_; }

 private:
  GameModels models_;
  GameSettings settings_;
  ball_task::TaskIssuer issuer_;         ///< the first task of a throw
  ball_task::TaskIssuer update_issuer_;  ///< the tasks that replace it (min_update_lead_s)
  ball_task::HitPlanner truth_planner_;
};

}  // namespace doggy::experiments
