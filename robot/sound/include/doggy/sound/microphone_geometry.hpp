#pragma once
// The microphone pair on the yaw body and the direction it measures (thesis §6.2, eq. (6.1)):
// the time difference between the two microphones, the far-field angle from it, the
// microphones' positions for a yaw angle q1, and the front/back decision from two
// measurements at two yaw angles (two microphones cannot tell a source from its mirror image
// across their axis). docs/sound.md has the conventions.

#include <Eigen/Core>

#include "doggy/robot/parameters.hpp"

namespace doggy::sound {

/// Two microphones in the yaw body frame J1' (x forward, y left, z up) and the air between.
/// The delay convention everywhere: delay_s = arrival at the right − arrival at the left, so a
/// source on the left side has a positive delay and a positive angle.
struct MicrophonePair {
  Eigen::Vector3d left_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d right_m = Eigen::Vector3d::Zero();
  double speed_of_sound_mps = 0.0;
  double sample_rate_Hz = 0.0;

  /// d of eq. (6.1).
  double distance_m() const { return (left_m - right_m).norm(); }
  /// The physically possible delay bound d / c.
  double maxDelay_s() const { return distance_m() / speed_of_sound_mps; }
  /// The body-frame bearing of the pair's broadside, the direction eq. (6.1) measures from: the
  /// right-to-left axis turned by −90° in the horizontal plane (0 for left at +y, right at −y).
  double broadsideBearing_rad() const;
};

/// The first two microphones of the parameter file's section (left, right).
MicrophonePair microphonePair(const robot::MicrophoneArrayParameters& microphones);

/// Thesis eq. (6.1): α = π/2 − arccos(Δt c / d), the angle from the broadside toward the left
/// microphone. Δt c / d is clamped to [−1, 1] (noise can push a delay past d / c).
double angleFromDelay_rad(double delay_s, double distance_m, double speed_of_sound_mps);

/// The far-field delay of a source at `angle_rad` from the broadside: d sin α / c (eq. (6.1)
/// solved for Δt).
double farFieldDelay_s(double angle_rad, double distance_m, double speed_of_sound_mps);

/// Wraps an angle to (−π, π].
double wrapAngle_rad(double angle_rad);

/// A point of the yaw body frame in the base frame W: R_z(q1) p + (0, 0, base_to_yaw_m), the
/// yaw axis through the origin of W (the Appendix A chain up to J1, without the bearing's tilt).
Eigen::Vector3d yawBodyToBase_m(const Eigen::Vector3d& point_in_body_m, double yaw_rad, double base_to_yaw_m);

/// The exact delay (spherical waves, no far-field approximation) of a source at `source_in_base_m`
/// for the pair turned to `yaw_rad`.
double exactDelay_s(const MicrophonePair& pair, const Eigen::Vector3d& source_in_base_m, double yaw_rad,
                    double base_to_yaw_m);

/// The source's horizontal bearing in the base frame W seen from the yaw axis, atan2(y, x).
double bearingInBase_rad(const Eigen::Vector3d& source_in_base_m);

/// The two horizontal bearings in W one measurement allows: the front one (the source within
/// ±90° of the broadside) and its mirror image across the microphone axis.
struct BearingCandidates {
  double front_rad = 0.0;
  double back_rad = 0.0;
};
BearingCandidates bearingCandidates(double angle_rad, double yaw_rad, double broadside_bearing_rad);

/// Front or back from two measurements (eq. (6.1) angles) taken at two yaw angles. Each gives two
/// candidate bearings; the source is the candidate pair that agrees. `resolved` is false when
/// the second-best pair agrees within `margin_rad` of the best (e.g. no turn between the two
/// measurements, or a source on the microphone axis, where front and back coincide).
struct FrontBackDecision {
  double bearing_rad = 0.0;      ///< in W, the mean of the agreeing pair
  bool front_at_first = true;    ///< the source was in front of the broadside at the first yaw
  bool front_at_second = true;
  double disagreement_rad = 0.0;        ///< of the chosen pair
  double rival_disagreement_rad = 0.0;  ///< of the next-best pair
  bool resolved = false;
};
FrontBackDecision resolveFrontBack(double first_angle_rad, double first_yaw_rad, double second_angle_rad,
                                   double second_yaw_rad, double broadside_bearing_rad, double margin_rad);

}  // namespace doggy::sound
