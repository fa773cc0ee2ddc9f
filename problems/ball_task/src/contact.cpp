// The contact circle, the head's great-circle approach and the earlier-touch check (contact.hpp).

#include "doggy/ball_task/contact.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include <Eigen/Geometry>

namespace doggy::ball_task {

Eigen::Vector3d ContactCircle::point(double angle_rad) const {
  return centre_m + radius_m * (std::cos(angle_rad) * e1 + std::sin(angle_rad) * e2);
}

std::optional<ContactCircle> contactCircle(const Eigen::Vector3d& ball_m, const Eigen::Vector3d& pivot_m,
                                           double head_centre_radius_m, double contact_distance_m) {
  const Eigen::Vector3d offset = ball_m - pivot_m;
  const double d = offset.norm(), big_r = head_centre_radius_m, r = contact_distance_m;
  if (!(d > 0.0) || d > big_r + r || d < std::abs(big_r - r)) return std::nullopt;
  // The angle α between the pivot→ball axis and the pivot→head ray: r² = R² + d² − 2 R d cos α.
  const double cos_alpha = std::clamp((big_r * big_r + d * d - r * r) / (2.0 * big_r * d), -1.0, 1.0);
  const Eigen::Vector3d axis = offset / d;
  const Eigen::Vector3d helper = std::abs(axis.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  ContactCircle circle;
  circle.e1 = helper.cross(axis).normalized();
  circle.e2 = axis.cross(circle.e1);
  circle.centre_m = pivot_m + big_r * cos_alpha * axis;
  circle.radius_m = big_r * std::sqrt(std::max(0.0, 1.0 - cos_alpha * cos_alpha));
  return circle;
}

double normalDotRadial(double ball_distance_m, double head_centre_radius_m, double contact_distance_m) {
  const double big_r = head_centre_radius_m, r = contact_distance_m;
  return (ball_distance_m * ball_distance_m - big_r * big_r - r * r) / (2.0 * big_r * r);
}

Eigen::Vector3d headCentreBefore(const Eigen::Vector3d& head_m, const Eigen::Vector3d& head_velocity_mps,
                                 const Eigen::Vector3d& pivot_m, double before_s) {
  const Eigen::Vector3d offset = head_m - pivot_m;
  const double big_r = offset.norm(), speed = head_velocity_mps.norm();
  if (!(speed > 0.0)) return head_m;
  // On the great circle spanned by r̂ and the direction of motion, at angle ω s behind p_d.
  const double angle = speed * before_s / big_r;
  return pivot_m + big_r * (std::cos(angle) * offset / big_r - std::sin(angle) * head_velocity_mps / speed);
}

double earlierTouchClearance_m(const std::function<Eigen::Vector3d(double)>& ball_before, const Eigen::Vector3d& head_m,
                               const Eigen::Vector3d& head_velocity_mps, const Eigen::Vector3d& pivot_m,
                               double contact_distance_m, double window_s, double sample_s) {
  if (!(sample_s > 0.0) || !(window_s > 0.0)) throw std::invalid_argument("earlierTouchClearance_m: bad window");
  double clearance = std::numeric_limits<double>::infinity();
  const int samples = static_cast<int>(std::ceil(window_s / sample_s - 1e-9));
  for (int i = 1; i <= samples; ++i) {
    const double s = std::min(window_s, i * sample_s);
    const Eigen::Vector3d head = headCentreBefore(head_m, head_velocity_mps, pivot_m, s);
    clearance = std::min(clearance, (ball_before(s) - head).norm() - contact_distance_m);
  }
  return clearance;
}

TabulatedFlight::TabulatedFlight(const ball::BallState& start, double duration_s, const ball::BallProperties& ball,
                                 double step_s)
    : ball_(ball), step_s_(step_s) {
  const int steps = static_cast<int>(std::ceil(duration_s / step_s - 1e-9));
  states_.reserve(static_cast<std::size_t>(steps) + 1);
  states_.push_back(start);
  for (int i = 0; i < steps; ++i) states_.push_back(ball::fly(states_.back(), step_s, ball, step_s));
}

ball::BallState TabulatedFlight::at(double time_s) const {
  const double clamped = std::clamp(time_s, 0.0, step_s_ * static_cast<double>(states_.size() - 1));
  const auto index = std::min(states_.size() - 1, static_cast<std::size_t>(clamped / step_s_));
  const double rest = std::max(0.0, clamped - step_s_ * static_cast<double>(index));
  return rest > 0.0 ? ball::fly(states_[index], rest, ball_, step_s_) : states_[index];
}

}  // namespace doggy::ball_task
