#pragma once
// The contact geometry of a swinging hit. At a contact time the ball centre is b; the head centre
// p must lie on the head-centre sphere |p − c| = R about the pitch/roll pivot c (eq. (3.1)) and
// at distance r = r_h + r_b from b: a circle, empty unless R − r ≤ |b − c| ≤ R + r. The contact
// normal n = (b − p)/r is radial only on the circle's degenerate end (|b − c| = R + r, the first
// touch of the contact sphere); elsewhere it leans away from the radial direction r̂ = (p − c)/R,
// so a head velocity tangent to the sphere has a component along n and can drive the ball. By the
// law of cosines n·r̂ = (|b − c|² − R² − r²)/(2 R r), the same all around the circle: the ball
// meets the head's outer (front) hemisphere, n·r̂ ≥ 0, exactly when |b − c|² ≥ R² + r².
//
// No earlier touch: the head's path before the contact is the MPC's business, so the check is an
// approximation: over the last `window` before the contact the head is taken to move on the
// great circle through p_d with the constant speed |v_d| (backwards in time from p_d along −v_d),
// and the ball on its flight; their centres must stay more than r apart.

#include <functional>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "doggy/ball/flight.hpp"

namespace doggy::ball_task {

/// The head-centre positions touching a ball centre: centre + radius (cos θ e1 + sin θ e2).
struct ContactCircle {
  Eigen::Vector3d centre_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d e1 = Eigen::Vector3d::UnitX(), e2 = Eigen::Vector3d::UnitY();  ///< ⟂ the pivot→ball axis
  double radius_m = 0.0;
  Eigen::Vector3d point(double angle_rad) const;
};

/// The circle for a ball centre `ball_m`, a pivot, the head-centre radius R and the contact
/// distance r = r_h + r_b; nothing when the ball is farther than R + r or nearer than R − r.
std::optional<ContactCircle> contactCircle(const Eigen::Vector3d& ball_m, const Eigen::Vector3d& pivot_m,
                                           double head_centre_radius_m, double contact_distance_m);

/// n·r̂ of every contact with the ball centre at `ball_distance_m` from the pivot (law of cosines).
double normalDotRadial(double ball_distance_m, double head_centre_radius_m, double contact_distance_m);

/// The head centre `before_s` ≥ 0 before it reaches `head_m` moving at `head_velocity_mps`
/// (tangent) along its great circle about the pivot at constant speed.
Eigen::Vector3d headCentreBefore(const Eigen::Vector3d& head_m, const Eigen::Vector3d& head_velocity_mps,
                                 const Eigen::Vector3d& pivot_m, double before_s);

/// The smallest ball–head centre distance minus r over (0, window_s] before the contact, sampled
/// every `sample_s`; `ball_before(s)` is the ball centre s before the contact. Positive: no
/// earlier touch within the window (to the sampling).
double earlierTouchClearance_m(const std::function<Eigen::Vector3d(double)>& ball_before, const Eigen::Vector3d& head_m,
                               const Eigen::Vector3d& head_velocity_mps, const Eigen::Vector3d& pivot_m,
                               double contact_distance_m, double window_s, double sample_s);

/// A flight tabulated from its start every `step_s` (the flight's RK4 step), so that the states
/// near a contact can be looked up without integrating from the release each time; between
/// entries one short RK4 step from the entry before.
class TabulatedFlight {
 public:
  TabulatedFlight(const ball::BallState& start, double duration_s, const ball::BallProperties& ball,
                  double step_s = ball::kDefaultFlightStep_s);
  ball::BallState at(double time_s) const;  ///< time_s in [0, duration]
  double step_s() const { return step_s_; }
  int size() const { return static_cast<int>(states_.size()); }
  const ball::BallState& entry(int index) const { return states_[static_cast<std::size_t>(index)]; }

 private:
  std::vector<ball::BallState> states_;
  ball::BallProperties ball_;
  double step_s_ = 0.0;
};

}  // namespace doggy::ball_task
