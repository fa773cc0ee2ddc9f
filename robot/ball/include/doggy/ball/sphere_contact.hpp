#pragma once
// The first touch of the flying ball and the moving head between two plant samples (the ball
// game: the ball's flight and the head's motion integrated together).
//
// Over one sample [t0, t1] the head centre follows the cubic Hermite curve through its sampled
// positions and velocities (the plant's head position and velocity, eq. (5.6)); the ball flies
// with drag (flight.hpp). The touch is the first t with |b(t) − h(t)| = r_head + r_ball. It is
// found by conservative advancement: from a gap d > 0 the bodies cannot meet within d / s_max,
// with s_max a bound on their relative speed over the sample, so every step is safe and no touch
// is jumped over, whatever the speeds (a 10 m/s ball crosses a 0.29 m contact distance in 29 ms,
// seven samples, but a grazing pass lasts far less). docs/ball.md, "Contact in the game".

#include <optional>

#include <Eigen/Core>

#include "doggy/ball/flight.hpp"

namespace doggy::ball {

/// The head centre's path over one sample: the cubic Hermite curve with the given end positions
/// and velocities.
struct HeadPath {
  double start_time_s = 0.0;
  double end_time_s = 0.0;
  Eigen::Vector3d start_position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d start_velocity_mps = Eigen::Vector3d::Zero();
  Eigen::Vector3d end_position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d end_velocity_mps = Eigen::Vector3d::Zero();

  Eigen::Vector3d position_m(double time_s) const;
  Eigen::Vector3d velocity_mps(double time_s) const;
  /// An upper bound of |ḣ(t)| over the sample (the Hermite derivative's Bernstein coefficients
  /// bound it: the curve's hodograph lies in their convex hull).
  double maxSpeed_mps() const;
};

/// The ball and the head at their first touch.
struct SphereContact {
  double time_s = 0.0;
  BallState ball;                      ///< at the touch
  Eigen::Vector3d head_position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d head_velocity_mps = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< unit, from the head centre to the ball's
};

/// The gap at which the advancement calls it a touch, m (0.1 µm: far below any figure the game
/// reports, and far above round-off at metre scale).
inline constexpr double kContactGap_m = 1e-7;

/// The first touch within the sample of `head`, the ball being `ball_at_start` at its start
/// time, or nothing; `ball_at_end` (if given) receives the ball's state at the sample's end when
/// there is none. A ball that already overlaps the head at the start touches at the start.
/// Throws std::invalid_argument for a sample that does not move forward in time or a
/// non-positive head radius.
std::optional<SphereContact> firstContact(const BallState& ball_at_start, const HeadPath& head, double head_radius_m,
                                          const BallProperties& ball, BallState* ball_at_end = nullptr);

}  // namespace doggy::ball
