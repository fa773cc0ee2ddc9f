#include "doggy/ball/sphere_contact.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace doggy::ball {

namespace {

// A touch too slow to resolve in this many advancement steps (a pass that grazes the contact
// distance within far less than kContactGap_m) is taken as a touch where the advancement stands.
constexpr int kMaxAdvancementSteps = 200000;

double sampleLength_s(const HeadPath& head) { return head.end_time_s - head.start_time_s; }

}  // namespace

// Hermite basis in s = (t − t0)/h: h00 = 2s³ − 3s² + 1, h10 = s³ − 2s² + s, h01 = −2s³ + 3s²,
// h11 = s³ − s²; the velocities enter scaled by h.
Eigen::Vector3d HeadPath::position_m(double time_s) const {
  const double h = sampleLength_s(*this);
  const double s = (time_s - start_time_s) / h;
  const double s2 = s * s, s3 = s2 * s;
  return (2.0 * s3 - 3.0 * s2 + 1.0) * start_position_m + (s3 - 2.0 * s2 + s) * h * start_velocity_mps +
         (-2.0 * s3 + 3.0 * s2) * end_position_m + (s3 - s2) * h * end_velocity_mps;
}

Eigen::Vector3d HeadPath::velocity_mps(double time_s) const {
  const double h = sampleLength_s(*this);
  const double s = (time_s - start_time_s) / h;
  const double s2 = s * s;
  return ((6.0 * s2 - 6.0 * s) * start_position_m + (-6.0 * s2 + 6.0 * s) * end_position_m) / h +
         (3.0 * s2 - 4.0 * s + 1.0) * start_velocity_mps + (3.0 * s2 - 2.0 * s) * end_velocity_mps;
}

// As a Bézier curve the path has the control points p0, p0 + h v0/3, p1 − h v1/3, p1; its
// derivative is the quadratic Bézier curve of 3 (P_{i+1} − P_i) / h, i.e. of v0,
// 3 (p1 − p0)/h − v0 − v1 and v1, and lies in their convex hull.
double HeadPath::maxSpeed_mps() const {
  const double h = sampleLength_s(*this);
  const Eigen::Vector3d middle = 3.0 * (end_position_m - start_position_m) / h - start_velocity_mps - end_velocity_mps;
  return std::max({start_velocity_mps.norm(), middle.norm(), end_velocity_mps.norm()});
}

std::optional<SphereContact> firstContact(const BallState& ball_at_start, const HeadPath& head, double head_radius_m,
                                          const BallProperties& ball, BallState* ball_at_end) {
  if (!(sampleLength_s(head) > 0.0) || !std::isfinite(sampleLength_s(head))) {
    throw std::invalid_argument("firstContact: the sample must move forward in time");
  }
  if (!(head_radius_m > 0.0)) throw std::invalid_argument("firstContact: the head radius must be positive");
  const double contact_distance_m = head_radius_m + ball.radius_m();
  const double head_speed_bound_mps = head.maxSpeed_mps();

  double time_s = head.start_time_s;
  BallState state = ball_at_start;
  for (int step = 0;; ++step) {
    const Eigen::Vector3d head_position_m = head.position_m(time_s);
    const Eigen::Vector3d offset_m = state.position_m - head_position_m;
    const double gap_m = offset_m.norm() - contact_distance_m;
    if (gap_m <= kContactGap_m || step == kMaxAdvancementSteps) {
      SphereContact contact;
      contact.time_s = time_s;
      contact.ball = state;
      contact.head_position_m = head_position_m;
      contact.head_velocity_mps = head.velocity_mps(time_s);
      contact.normal = offset_m.norm() > 0.0 ? Eigen::Vector3d(offset_m.normalized()) : Eigen::Vector3d::UnitZ();
      return contact;
    }
    // Gravity changes the ball's speed by at most g Δt; drag only slows it.
    const double remaining_s = head.end_time_s - time_s;
    const double speed_bound_mps =
        state.velocity_m_per_s.norm() + ball.gravity_m_per_s2 * remaining_s + head_speed_bound_mps;
    const double safe_s = speed_bound_mps > 0.0 ? gap_m / speed_bound_mps : remaining_s;
    if (safe_s >= remaining_s) {
      if (ball_at_end != nullptr) *ball_at_end = fly(state, remaining_s, ball);
      return std::nullopt;
    }
    state = fly(state, safe_s, ball);
    time_s += safe_s;
  }
}

}  // namespace doggy::ball
