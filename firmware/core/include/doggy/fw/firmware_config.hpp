#pragma once
// Everything the firmware needs to know about the robot, as float32 numbers the PC computes from
// a parameter file (in double, once) and sends in a CONFIG message, or compiles in as a C header
// (`doggy export --format config-header`). The firmware never derives a model parameter itself:
// one source of truth, the robot model on the PC.

#include <cstdint>

#include "doggy/fw/messages.hpp"

namespace doggy::fw {

/// The Kalman filter's model, thesis §4.4 with its simplifications: the input is treated as
/// process noise, the link inertia is the constant M_0 = M_fb(0), and the motor side sees neither
/// the coupling torque nor friction, so θ̈ = 0 (eq. (4.15)).
struct EstimatorConfig {
  float link_inertia_inverse_per_kgm2[kBearingLinkCoordinates][kBearingLinkCoordinates] = {};  ///< M_0⁻¹
  float stiffness_Nm_per_rad[kBearingLinkCoordinates] = {};  ///< (k_b1, k_b2, k_s1, k_s2, k_s3)
  float damping_Nms_per_rad[kBearingLinkCoordinates] = {};   ///< (d_b1, d_b2, d_s1, d_s2, d_s3)
  float body_gyro_mounting[3][3] = {};  ///< IMU I1 ← yaw-body frame J1', eq. (4.5)
  float head_gyro_mounting[3][3] = {};  ///< IMU I2 ← head frame EOF, eq. (4.6)
  float body_gyro_bias_rad_per_s[3] = {};
  float head_gyro_bias_rad_per_s[3] = {};
  /// Σ_x = diag(process_noise_std²) per sample, in the estimator state's units.
  float process_noise_std[kEstimatorStates] = {};
  float initial_std[kEstimatorStates] = {};  ///< Σ_0 = diag(initial_std²)
  float encoder_noise_std_rad = 0.0F;        ///< Σ_meas for θ (quantisation: resolution/√12)
  float body_gyro_noise_std_rad_per_s = 0.0F;
  float head_gyro_noise_std_rad_per_s = 0.0F;
  /// Innovation gate: a measurement component with |y| > gate_sigma √s is rejected (counted).
  float gate_sigma = 0.0F;
  /// The filter counts as diverged when a variance exceeds this (or turns non-positive or
  /// non-finite); it is then re-initialised from the encoders and the firmware falls back.
  float max_variance = 0.0F;
};

/// The joint range the firmware protects itself (docs/firmware.md, "Joint-range guard"): the
/// plant has no end stops, the robot has. Link side, per joint (yaw, pitch, roll).
struct JointRangeGuardConfig {
  float lower_limit_rad[kJoints] = {};
  float upper_limit_rad[kJoints] = {};
  /// How far inside each limit the guard aims the joint's stopping point: what the stopping
  /// point of the rigid estimate does not see (the belt's overshoot while the motor brakes, the
  /// estimator's error).
  float margin_rad[kJoints] = {};
  /// The deceleration full torque against the motion gives the joint at the least, whatever
  /// the pose and the other joints' torques (the PC's worst case over the range).
  float brake_deceleration_rad_per_s2[kJoints] = {};
};

/// Whether `guard` can protect anything: every number finite, a positive brake deceleration, a
/// non-negative margin, and a guarded band lower + margin < upper − margin that is not empty.
/// The firmware refuses a configuration without one (it never drives the motors unguarded).
/// Written so that a NaN fails every comparison and so the whole check.
inline bool usableJointRangeGuard(const JointRangeGuardConfig& guard) {
  for (int i = 0; i < kJoints; ++i) {
    const float lowest_stop_rad = guard.lower_limit_rad[i] + guard.margin_rad[i];
    const float highest_stop_rad = guard.upper_limit_rad[i] - guard.margin_rad[i];
    const bool finite = isFinite(lowest_stop_rad) && isFinite(highest_stop_rad) &&
                        isFinite(guard.brake_deceleration_rad_per_s2[i]);
    if (!finite || !(guard.margin_rad[i] >= 0.0F) || !(lowest_stop_rad < highest_stop_rad) ||
        !(guard.brake_deceleration_rad_per_s2[i] > 0.0F)) {
      return false;
    }
  }
  return true;
}

struct FirmwareConfig {
  float sample_time_s = 0.0F;           ///< T_s, 4 ms
  float encoder_resolution_rad = 0.0F;  ///< link-side angle per encoder count
  // The motor/driver base constants of motor_driver.hpp (the derived ones are computed from them).
  float supply_voltage_V = 0.0F;
  float resistance_ohm = 0.0F;
  float current_limit_A = 0.0F;
  float back_emf_pwm_s_per_rad = 0.0F;
  float brake_resistance_ohm = 0.0F;
  EstimatorConfig estimator;
  /// Fallback: u = −K_fb (x̂ − x_rest), the infinite-horizon LQR about the rest pose.
  float fallback_gain[kJoints][kControlStates] = {};
  float rest_state[kControlStates] = {};
  /// Bumpless transfer: on entering fallback the command's jump is carried as an offset that
  /// decays by this factor per sample (0: none, 1: never).
  float bumpless_decay_per_sample = 0.0F;
  JointRangeGuardConfig joint_range;
  std::uint32_t link_timeout_samples = 0;  ///< silence longer than this ⇒ fallback
  std::uint8_t recovery_frames = 0;        ///< consecutive valid GAINS frames to leave fallback
};

}  // namespace doggy::fw
