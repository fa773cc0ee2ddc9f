#pragma once
// The firmware protects the joint range itself (docs/firmware.md, "Joint-range guard"): the plant
// has no end stops, the robot has, and whatever gains the PC sends must not drive a joint into
// them. Each sample, from the estimate (all the firmware has), a joint moving outward whose
// stopping point under full braking
//
//   s_i = q̂_i + q̇̂_i |q̇̂_i| / (2 a_brake,i)        (uniform deceleration from q̇̂_i to rest)
//
// lies beyond its limit less the margin (upper_i − m_i, or lower_i + m_i) gets full torque
// against its motion. The Firmware then holds in fallback (FallbackReason::kJointRange).
// Float32, no heap, no division per sample.

#include <cstdint>

#include "doggy/fw/firmware_config.hpp"
#include "doggy/fw/messages.hpp"

namespace doggy::fw {

class JointRangeGuard {
 public:
  /// `config` must be usable (usableJointRangeGuard); the Firmware refuses one that is not.
  void configure(const JointRangeGuardConfig& config);

  /// s_i of the control state x = (q, q̇, θ, θ̇): where full braking would stop joint `joint`.
  float stoppingPoint_rad(const float x[kControlStates], int joint) const {
    const float rate_rad_per_s = x[kJoints + joint];
    const float speed_rad_per_s = __builtin_fabsf(rate_rad_per_s);
    return x[joint] + rate_rad_per_s * speed_rad_per_s * stopping_distance_per_squared_rate_s2_per_rad_[joint];
  }

  /// The joints that must brake now, bit i for joint i: moving outward, stopping point beyond
  /// the limit less the margin. A NaN in the estimate brakes nothing (every comparison fails);
  /// the estimator's own guard catches it.
  std::uint32_t jointsToBrake(const float x[kControlStates]) const;

  /// Full torque against the motion on `joints`: u_i = −τ_lim sign(q̇̂_i), so the current limit
  /// (2.6) passes the largest current the driver allows.
  static void brake(std::uint32_t joints, const float x[kControlStates], float torque_limit_Nm, float u_Nm[kJoints]) {
    for (int i = 0; i < kJoints; ++i) {
      if ((joints & (1U << i)) == 0U) continue;
      u_Nm[i] = x[kJoints + i] > 0.0F ? -torque_limit_Nm : torque_limit_Nm;
    }
  }

 private:
  // The guarded band [lower + margin, upper − margin] as its middle and half width.
  float band_middle_rad_[kJoints] = {};
  float band_half_width_rad_[kJoints] = {};
  float stopping_distance_per_squared_rate_s2_per_rad_[kJoints] = {};  // 1 / (2 a_brake)
};

}  // namespace doggy::fw
