#include "doggy/fw/joint_range_guard.hpp"

namespace doggy::fw {

void JointRangeGuard::configure(const JointRangeGuardConfig& config) {
  for (int i = 0; i < kJoints; ++i) {
    const float highest_stop_rad = config.upper_limit_rad[i] - config.margin_rad[i];
    const float lowest_stop_rad = config.lower_limit_rad[i] + config.margin_rad[i];
    band_middle_rad_[i] = 0.5F * (highest_stop_rad + lowest_stop_rad);
    band_half_width_rad_[i] = 0.5F * (highest_stop_rad - lowest_stop_rad);
    stopping_distance_per_squared_rate_s2_per_rad_[i] = 0.5F / config.brake_deceleration_rad_per_s2[i];
  }
}

// Both sides in one comparison, without a branch (it runs every sample; docs/firmware.md,
// "Counting instructions"): with c the middle of the guarded band and w its half width,
// q̇ (s − c) > w |q̇| holds exactly when the joint moves up (q̇ > 0) with s > c + w, or down with
// s < c − w; at rest, or with a NaN, it is false.
std::uint32_t JointRangeGuard::jointsToBrake(const float x[kControlStates]) const {
  std::uint32_t joints = 0;
  for (int i = 0; i < kJoints; ++i) {
    const float rate_rad_per_s = x[kJoints + i];
    const float speed_rad_per_s = __builtin_fabsf(rate_rad_per_s);
    const float stop_from_middle_rad =
        (x[i] - band_middle_rad_[i]) + rate_rad_per_s * speed_rad_per_s * stopping_distance_per_squared_rate_s2_per_rad_[i];
    const bool beyond = rate_rad_per_s * stop_from_middle_rad > band_half_width_rad_[i] * speed_rad_per_s;
    joints |= static_cast<std::uint32_t>(beyond) << i;
  }
  return joints;
}

}  // namespace doggy::fw
