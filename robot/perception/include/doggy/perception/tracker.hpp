#pragma once
// The ball tracker over the per-frame stereo candidates (stereo_frame.hpp), after thesis §2.5:
// several hypotheses of what the candidates are, a physical model of the ball's flight, and the
// most probable hypothesis taken as the ball. Track-oriented, with the hypotheses pruned to the
// best global assignment at every frame (global nearest neighbour, the one-scan MHT):
//  - every track has an EKF over (p, v, c_d) on robot/ball's flight (ball_ekf.hpp) and a score,
//    the log-likelihood ratio of "a ball" against "clutter" of its associations;
//  - gating: a candidate can continue a track when its Mahalanobis distance under the
//    innovation covariance (track + candidate covariance) is inside the χ²₃ gate;
//  - assignment: at most one candidate per track and one track per candidate, the set of
//    pairings maximising the summed score (assignment.hpp);
//  - initiation: a candidate no track took is a seed; a seed and a later unclaimed candidate
//    within a thrown ball's reach (max speed × Δt) start a tentative track;
//  - confirmation: M hits of the last N frames, a score above a threshold and the physics
//    plausibility test (below); deletion: after consecutive misses (few for a tentative track,
//    a flight's worth for a confirmed one, which keeps predicting the ball out of the view), or
//    when the plausibility test fails;
//  - plausibility: a weighted least-squares fit of constant acceleration to the track's recent
//    candidates (each with its covariance), independent of the EKF's model: the speed must be a
//    thrown ball's, by two standard deviations, and the fitted acceleration consistent with
//    g − k c_d |v| v (χ²₃ with a tolerance for unmodelled forces). Leaves, heads and static
//    round things drift, hover or flutter and fail it.
// docs/perception.md ("The tracker") says why each number is what it is.

#include <deque>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "doggy/ball/ball_parameters.hpp"
#include "doggy/perception/ball_ekf.hpp"
#include "doggy/perception/stereo_frame.hpp"

namespace doggy::perception {

struct TrackerSettings {
  ball::BallProperties ball;             ///< the flight model; c_d's prior mean is ball.drag_coefficient
  double drag_prior_sigma = 0.15;        ///< c_d's prior standard deviation
  bool drag_estimated = true;            ///< false: c_d pinned at 0 (the no-drag ablation)
  BallProcessNoise noise;
  double detection_probability = 0.9;    ///< P_D of the ball in a frame (occlusion, both images)
  double clutter_density_per_m3 = 0.05;  ///< λ: false candidates per m³ per frame
  double gate_mahalanobis2 = 16.27;      ///< χ²₃ at 0.999
  double max_speed_mps = 30.0;           ///< no thrown ball is faster (seed pairing, plausibility)
  double min_speed_mps = 2.5;            ///< slower is hovering or drifting, not a thrown ball
  int confirm_hits = 6;                  ///< M …
  int confirm_window = 8;                ///< … of the last N frames
  double confirm_score = 20.0;           ///< log-likelihood ratio needed
  int tentative_max_misses = 2;          ///< consecutive misses that delete a tentative track
  int confirmed_max_misses = 40;         ///< … a confirmed one (0.8 s at 50 Hz: it coasts out of the view)
  int seed_max_age_frames = 2;           ///< a seed pairs with candidates up to this many frames later
  int plausibility_points = 6;           ///< candidates the plausibility fit needs
  int plausibility_window = 20;          ///< the most recent candidates it uses
  double acceleration_tolerance_m_per_s2 = 2.0;  ///< unmodelled forces (spin, wind) per axis
  double plausibility_chi2 = 16.27;      ///< χ²₃ at 0.999
};

/// The settings for a ball of these properties, otherwise the defaults above.
TrackerSettings defaultTrackerSettings(const ball::BallProperties& ball);

/// What the constant-acceleration fit says about a track.
struct Plausibility {
  bool checked = false;   ///< enough candidates for the fit
  bool passed = false;
  double speed_mps = 0.0;
  double speed_sigma_mps = 0.0;
  Eigen::Vector3d acceleration_m_per_s2 = Eigen::Vector3d::Zero();
  double acceleration_chi2 = 0.0;  ///< of the fitted against the model's acceleration
};

enum class TrackStatus { kTentative, kConfirmed };

/// One associated candidate, kept for the plausibility fit.
struct TrackObservation {
  double time_s = 0.0;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Matrix3d covariance_m2 = Eigen::Matrix3d::Identity();
};

struct Track {
  int id = 0;
  TrackStatus status = TrackStatus::kTentative;
  BallEstimate estimate;
  double score = 0.0;  ///< log-likelihood ratio, ball against clutter
  int hits = 0;
  int consecutive_misses = 0;
  double start_time_s = 0.0;
  Eigen::Vector3d start_position_m = Eigen::Vector3d::Zero();  ///< the first candidate (near the release)
  int candidate = -1;  ///< the candidate index taken in the latest frame, −1 a miss
  std::deque<bool> recent_hits;           ///< the last confirm_window frames
  std::deque<TrackObservation> history;   ///< the last plausibility_window candidates
  Plausibility plausibility;
  double last_nis = 0.0;  ///< normalised innovation squared of the latest hit
};

/// Counts of one frame.
struct TrackerFrameStats {
  int candidates = 0;
  int tentative = 0;
  int confirmed = 0;
  int started = 0;
  int deleted = 0;
  int rejected = 0;  ///< deleted because the plausibility test failed
};

class Tracker {
 public:
  explicit Tracker(TrackerSettings settings);

  /// Advances every track to the frame's time, assigns the candidates, updates, starts,
  /// confirms and deletes tracks. Frames must come in time order (older ones are ignored).
  TrackerFrameStats process(const StereoFrame& frame);

  const std::vector<Track>& tracks() const { return tracks_; }
  /// The most probable confirmed track (highest score), or nothing.
  const Track* chosen() const;
  const TrackerSettings& settings() const { return settings_; }

 private:
  struct Seed {
    double time_s = 0.0;
    int frame_index = 0;
    TrackObservation observation;
  };

  Eigen::MatrixXd assignmentCosts(const StereoFrame& frame, const std::vector<BallEstimate>& predicted) const;
  void applyAssignment(const StereoFrame& frame, const std::vector<BallEstimate>& predicted,
                       const std::vector<int>& assignment, std::vector<bool>& taken);
  void startTracks(const StereoFrame& frame, const std::vector<bool>& taken, TrackerFrameStats& stats);
  void reviewTracks(TrackerFrameStats& stats);
  Track newTrack(const Seed& seed, const StereoCandidate& candidate, double time_s);

  TrackerSettings settings_;
  std::vector<Track> tracks_;
  std::vector<Seed> seeds_;
  int next_id_ = 1;
  double last_time_s_ = -1e300;
};

/// The constant-acceleration fit of `history` and its test against the model at `estimate`.
Plausibility checkPlausibility(const std::deque<TrackObservation>& history, const BallEstimate& estimate,
                               const TrackerSettings& settings);

}  // namespace doggy::perception
