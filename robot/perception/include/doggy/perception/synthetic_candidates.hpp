#pragma once
// The synthetic candidate source: stereo frames of one throw without images. At every frame the
// true ball (and, in the clutter scene, leaf-like, head-like and static round objects) is
// projected into both cameras (projection.hpp), given Gaussian centroid noise, dropped when
// outside an image or occluded at random; every left/right pair within the epipolar gate and of
// similar image radius is triangulated (triangulation.hpp) into a StereoCandidate, so wrong
// pairings (ghosts) appear as they do from a detector. It is the fast ablation of the image
// pipeline (render → detect → StereoFrame) and yields the same StereoFrame; it also labels each
// candidate with the object it came from, for scoring.

#include <cstdint>
#include <optional>
#include <random>
#include <vector>

#include <Eigen/Core>

#include "doggy/ball/ball_parameters.hpp"
#include "doggy/ball/flight.hpp"
#include "doggy/perception/camera_geometry.hpp"
#include "doggy/perception/stereo_frame.hpp"

namespace doggy::perception {

/// What yields stereo frames, one after another: the synthetic source, or images through the
/// detector (docs/perception.md, "The seam for the image detector").
class StereoFrameSource {
 public:
  virtual ~StereoFrameSource() = default;
  /// The next frame, or nothing at the end.
  virtual std::optional<StereoFrame> next() = 0;
};

enum class SyntheticScene { kPlain, kClutter };

struct SyntheticSourceSettings {
  SyntheticScene scene = SyntheticScene::kPlain;
  double centroid_sigma_px = 0.3;       ///< per image coordinate
  double occlusion_probability = 0.05;  ///< per object, camera and frame
  double epipolar_gate_px = 2.0;        ///< pairs farther from the epipolar line are not paired
  double frame_rate_hz = 50.0;
  int leaves = 4;          ///< clutter: fluttering, drifting leaves (half of them in every frame)
  int static_objects = 2;  ///< clutter: round things that do not move
  bool thrower_head = true;
};

/// Where a candidate came from: kBallOrigin, a clutter object's index ≥ 1, or kGhostOrigin (a
/// left and a right detection of different objects).
inline constexpr int kBallOrigin = 0;
inline constexpr int kGhostOrigin = -1;

/// One clutter object: a radius and a motion.
struct ClutterObject {
  enum class Kind { kLeaf, kHead, kStatic } kind = Kind::kStatic;
  double radius_m = 0.05;
  Eigen::Vector3d start_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d drift_mps = Eigen::Vector3d::Zero();
  Eigen::Vector3d flutter_amplitude_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d flutter_rate_rad_per_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d flutter_phase_rad = Eigen::Vector3d::Zero();
  double visible_from_s = -1e9, visible_until_s = 1e9;
  Eigen::Vector3d position(double time_s) const;  ///< without the random walk
};

class SyntheticCandidateSource final : public StereoFrameSource {
 public:
  /// Frames of the ball released at time 0 in `release` (its flight with drag, `ball`), seen by
  /// `rig`, from a random phase within the first frame period until `end_time_s`.
  SyntheticCandidateSource(const StereoPose& rig, const ball::BallProperties& ball, const ball::BallState& release,
                           const Eigen::Vector3d& thrower_m, double end_time_s, SyntheticSourceSettings settings,
                           std::uint64_t seed);

  std::optional<StereoFrame> next() override;

  /// One frame at `time_s` (after the release) of the ball at `ball_truth` seen by `rig`, the
  /// clutter moving on as in next(): for a loop that moves the cameras (the yaw joint) and the
  /// ball itself (the rebound). Frames must come in time order; next() and observe() are not to
  /// be mixed.
  StereoFrame observe(double time_s, const ball::BallState& ball_truth, const StereoPose& rig);

  /// The origin of each candidate of the latest frame (kBallOrigin, ≥ 1, kGhostOrigin).
  const std::vector<int>& origins() const { return origins_; }
  /// The true ball at the latest frame.
  const ball::BallState& truth() const { return frame_truth_; }
  const std::vector<ClutterObject>& clutter() const { return clutter_; }

 private:
  struct Seen {
    int object = 0;
    ImageDetection detection;
  };
  void addObject(int object, const Eigen::Vector3d& centre_m, double radius_m, std::vector<Seen>& left,
                 std::vector<Seen>& right);
  std::optional<ImageDetection> see(const PosedCamera& camera, const Eigen::Vector3d& centre_m, double radius_m);
  void makeClutter(const Eigen::Vector3d& thrower_m);

  StereoPose rig_;
  ball::BallProperties ball_;
  SyntheticSourceSettings settings_;
  std::mt19937_64 random_;
  std::vector<ClutterObject> clutter_;
  std::vector<Eigen::Vector3d> walk_m_;  ///< each clutter object's random-walk offset
  ball::BallState truth_;        ///< at the next frame's time
  ball::BallState frame_truth_;  ///< at the latest frame's time
  double time_s_ = 0.0, end_time_s_ = 0.0;
  int index_ = 0;
  std::vector<int> origins_;
};

}  // namespace doggy::perception
