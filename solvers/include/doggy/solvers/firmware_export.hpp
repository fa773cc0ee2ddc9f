#pragma once
// From the PC's double-precision world to the firmware's float32 one (docs/architecture.md: "every
// solver feeds the same exporter"):
//   - firmwareConfig: the robot model the microcontroller's Kalman filter, motor driver and
//     fallback controller need (firmware_config.hpp), computed once from a parameter file;
//   - gainStep: one step of any solver's AffinePolicy in the firmware's delta form;
//   - the C headers of `doggy export --format header` that compile a configuration and a whole
//     gain schedule into the firmware (the thesis' hard-coded-gain experiment, §5.5.4).

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "doggy/fw/firmware_config.hpp"
#include "doggy/fw/messages.hpp"
#include "doggy/robot/parameters.hpp"
#include "doggy/solvers/affine_policy.hpp"

namespace doggy::solvers {

/// The design choices of the firmware's estimator and fallback (not robot parameters).
struct FirmwareTuning {
  // Σ_x, per sample (thesis §4.4: larger where the input and the constant-inertia approximation
  // enter — the link and motor rates).
  double link_angle_process_std_rad = 1e-6;
  double bearing_angle_process_std_rad = 1e-6;
  double link_rate_process_std_rad_per_s = 0.02;
  double bearing_rate_process_std_rad_per_s = 0.02;
  double motor_angle_process_std_rad = 1e-6;
  /// The input treated as noise: τ_lim / b_m · T_s is 0.3 rad/s per sample at full torque.
  double motor_rate_process_std_rad_per_s = 0.15;
  double initial_angle_std_rad = 1e-3;
  double initial_rate_std_rad_per_s = 0.05;
  double gate_sigma = 10.0;
  double max_variance = 100.0;
  // Fallback: infinite-horizon LQR about the rest pose on the rigid model without Coulomb
  // friction (its sigmoid's slope at standstill would pass for a huge viscous damping).
  double fallback_angle_weight_per_rad2 = 100.0;
  double fallback_rate_weight_s2_per_rad2 = 1.0;
  double fallback_input_weight_per_Nm2 = 0.01;
  double bumpless_time_constant_s = 0.05;
  double link_timeout_s = 0.06;  ///< three PC periods
  int recovery_frames = 3;
  /// The joint-range guard (docs/firmware.md): how far inside each joint's limit (yaw, pitch,
  /// roll) full braking is aimed to stop the joint, rad. It covers what the rigid stopping point
  /// does not see: the belt's overshoot while the motor brakes and the estimator's error.
  std::array<double, 3> joint_range_margin_rad = {0.04, 0.04, 0.04};
};

/// The deceleration full torque τ_lim against a joint's motion gives it at the least, rad/s²,
/// per joint: the rigid model (M(q) + B) q̈ = τ (eq. (3.4) without the belt) at the worst pose
/// of the range, with every other joint pushing the other way at τ_lim plus its Coulomb
/// friction. Throws std::invalid_argument if a joint cannot be braked so.
Eigen::Vector3d guaranteedBrakeDeceleration_rad_per_s2(const robot::RobotParameters& parameters);

/// The firmware's configuration for a robot (throws std::invalid_argument if the fallback LQR
/// does not converge, a number is not finite, or the joint-range guard is not usable: a margin
/// negative or wider than half a joint's range).
fw::FirmwareConfig firmwareConfig(const robot::RobotParameters& parameters, const FirmwareTuning& tuning = {});

/// K_fb of the firmware's fallback u = −K_fb (x − x_rest): the infinite-horizon LQR about the rest
/// pose on the rigid model without Coulomb friction (throws std::invalid_argument if it does not
/// converge). The PC's policy guard holds a pose with the same gain (policy_guard.hpp).
Gain fallbackLqrGain(const robot::RobotParameters& parameters, const FirmwareTuning& tuning = {});

/// Step n of `policy` in float32.
fw::GainStep gainStep(const AffinePolicy& policy, int n);

/// `count` consecutive steps of `policy` from index `first_index` (indices past its end repeat
/// the last step, PC1 line 7) as a GAINS message valid from `first_sample`.
fw::GainsMessage gainsMessage(const AffinePolicy& policy, int first_index, int count, std::uint32_t first_sample);

/// A C header defining `static const doggy::fw::FirmwareConfig <name>` (hex floats: exact).
std::string firmwareConfigHeader(const fw::FirmwareConfig& config, const std::string& name);

/// A C header defining `static const doggy::fw::GainStep <name>[N]` with every step of `policy`
/// and `<name>_steps`.
std::string gainScheduleHeader(const AffinePolicy& policy, const std::string& name);

}  // namespace doggy::solvers
