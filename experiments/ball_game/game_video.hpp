#pragma once
// The video of `doggy play --video NAME.mp4` (docs/game.md, "The video"): one video frame per
// camera period (50 Hz) of every throw, the throws in throw order, each frame side by side:
//  - left, the left camera's image: the perception's own when it draws images, else the scene
//    renderer's (perception::SceneRenderer) at the frame's time with the cameras where the yaw and
//    the bearing put them, with OverlayPainter's stereo candidates, tracks, chosen track, predicted
//    flight and hit point on it;
//  - right, the robot (the chain from the plant state: the yaw, pitch and roll links and the
//    0.20 m head) and the ball in a side view (above) and a top view (below), both in the vertical
//    plane through the thrower (horizontal axis: the distance from the yaw axis towards the
//    thrower), with the ball's trail, its rebound, the latest predicted hit point, the contact and
//    the landing; the throw, the time, the decision and the outcome as text.
// The game's camera frames stop at the contact; the video goes on at the same 50 Hz clock to the
// run's end, so the rebound is seen flying off.
//
// Throws run on worker threads: each throw's recorder (ThrowVideoRecorder) draws its frames into
// its own temporary file of JPEG frames beside the video (memory: one throw's small per-frame
// records and left images, a few MB), and GameVideo, on the calling thread, appends finished
// throws in throw order as soon as every earlier throw is in, removing their temporaries.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "doggy/perception/scene_renderer.hpp"
#include "game_throw.hpp"
#include "overlay_video.hpp"

namespace doggy::experiments {

/// Why `name` cannot be the game video's file name, or "" if it can: a bare file name (no folder
/// part: the video goes into --out with the rest of the set) ending in .mp4.
std::string gameVideoNameProblem(const std::string& name);

/// What every throw's video frames share.
struct GameVideoSetup {
  GameModels models;
  perception::SceneKind scene = perception::SceneKind::kPlain;
  std::uint64_t render_seed = 1;  ///< the rendered scenes' seed (with the throw's index)
  double camera_period_s = 0.02;
  double sample_time_s = 0.004;
};

/// The setup of a game played with `models` and `settings`; the scenes are rendered from `seed`.
GameVideoSetup gameVideoSetup(const GameModels& models, const GameSettings& settings, std::uint64_t seed);

/// One throw's frames, recorded while it is played (on its worker thread) into `temporary`.
class ThrowVideoRecorder : public GameRecorder {
 public:
  ThrowVideoRecorder(const GameVideoSetup& setup, std::filesystem::path temporary);
  ~ThrowVideoRecorder() override;
  ThrowVideoRecorder(const ThrowVideoRecorder&) = delete;
  ThrowVideoRecorder& operator=(const ThrowVideoRecorder&) = delete;

  void begin(const ball::Throw& thrown, int index, const Eigen::Vector3d& rest_pose_rad) override;
  void sample(int k, const ClosedLoopSample& sample, const ball::BallState& ball) override;
  void frame(const GameFrameView& view) override;
  void contact(const ball::SphereContact& contact, bool hit) override;
  /// Draws the robot panels with the outcome and writes the frames into the temporary file.
  void end(const ThrowOutcome& outcome) override;

  int frames() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

/// The game's video file: the throws' temporaries appended in throw order.
class GameVideo {
 public:
  /// `file` in the output set's staging folder (OutputDirectory::stage), shown as `shown_as`.
  /// Throws OverlayVideoError when the writer cannot be opened.
  GameVideo(const std::filesystem::path& file, const std::string& shown_as, GameVideoSetup setup, int throws);
  ~GameVideo();
  GameVideo(const GameVideo&) = delete;
  GameVideo& operator=(const GameVideo&) = delete;

  /// The recorder of throw `index` (used on its worker thread).
  std::unique_ptr<ThrowVideoRecorder> recorder(int index) const;
  /// Throw `index` is finished: appends it and every later finished throw that is now next.
  /// On the calling thread only. Throws OverlayVideoError when a temporary cannot be read.
  void finished(int index);
  /// Finishes the file; every throw must have been appended (std::logic_error otherwise).
  void close();
  int frames() const { return video_.frames(); }
  cv::Size size() const { return size_; }

 private:
  std::filesystem::path temporary(int index) const;
  void append(int index);

  std::filesystem::path file_;
  std::string shown_as_;
  GameVideoSetup setup_;
  int throws_ = 0;
  cv::Size size_;
  OverlayVideo video_;
  int next_ = 0;
  std::set<int> waiting_;
};

}  // namespace doggy::experiments
