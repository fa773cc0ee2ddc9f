#pragma once
// The contents of the link's messages (thesis §2.6, ch. 7): what the PC and the microcontroller
// tell each other, as plain fixed-size structs. Their byte layout on the wire is defined once,
// in link_messages.hpp / .cpp (encode / decode per type), and documented in
// docs/link-protocol.md. Freestanding-friendly: float32, fixed capacities, no heap.
//
// State vectors use the thesis' layouts:
//   control state (12, the rigid model of eq. (3.4)):  x = (q[3], q̇[3], θ[3], θ̇[3])
//   estimator state (16, the flexible bearing of eq. (3.19)):
//                                  x_fb = (q_b1, q_b2, q1, q2, q3, their rates[5], θ[3], θ̇[3])
// Units: rad, rad/s, N m; pwm duty in [-1, 1].

#include <cstdint>

namespace doggy::fw {

/// Whether `value` is finite, without <cmath> (freestanding): x − x is 0 for every finite x and
/// NaN for NaN and ±∞. The one test the firmware uses before a number may reach the motors.
inline bool isFinite(float value) { return value - value == 0.0F; }

inline constexpr int kJoints = 3;
inline constexpr int kControlStates = 12;
inline constexpr int kEstimatorStates = 16;
inline constexpr int kBearingLinkCoordinates = 5;  ///< (q_b1, q_b2, q1, q2, q3)
inline constexpr int kMeasurements = 9;            ///< Z = (θ[3], ω_1[3], ω_2[3]), eq. (4.10)

/// Samples of the 250 Hz loop per 50 Hz PC update: N_up of Pseudo Code 1.
inline constexpr int kSamplesPerUpdate = 5;
/// Steps per GAINS frame: 2·N_up, so one lost frame leaves the schedule covered.
inline constexpr int kMaxGainStepsPerFrame = 2 * kSamplesPerUpdate;

/// What the firmware does with the motors.
enum class Mode : std::uint8_t {
  kIdle = 0,      ///< pwm 0 (after boot, or on request)
  kSchedule = 1,  ///< the gain schedule: u = u_ff[n] + K[n] (x̂ − x_ref[n])
  kFallback = 2,  ///< position control towards the rest pose (thesis §5.5.4, footnote 3)
};

/// Why the firmware entered fallback (the last reason is reported).
enum class FallbackReason : std::uint8_t {
  kNone = 0,
  kScheduleEnded = 1,   ///< no gain step for the current sample
  kNonFinite = 2,       ///< a non-finite gain, state or command
  kLinkTimeout = 3,     ///< no valid frame for longer than the configured time
  kEstimator = 4,       ///< the Kalman filter diverged (or lost positive definiteness)
  kRequested = 5,       ///< a MODE message asked for it
  /// A joint's stopping point crossed its guarded limit: braked, held until MODE idle.
  kJointRange = 6,
};

/// One step of the affine policy u = u_ff + K (x − x_ref) (delta form, docs/architecture.md).
struct GainStep {
  float u_ff_Nm[kJoints];
  float gain[kJoints][kControlStates];  ///< N m per unit of the control state
  float x_ref[kControlStates];
};

/// GAINS (PC → MCU): `count` consecutive steps, the first valid at sample `first_sample` of the
/// microcontroller's own sample counter, step i at first_sample + i (each for one sample).
struct GainsMessage {
  std::uint32_t first_sample = 0;
  std::uint8_t count = 0;
  GainStep steps[kMaxGainStepsPerFrame];
};

/// MODE (PC → MCU): the requested mode.
struct ModeMessage {
  Mode requested = Mode::kIdle;
};

/// HEARTBEAT (both ways): liveness without a payload of substance.
struct HeartbeatMessage {
  std::uint32_t sample = 0;  ///< the sender's view of the current sample
};

/// SENSORS (PC → MCU, processor in the loop): one sample's readings, as the hardware gives them.
struct SensorsMessage {
  std::uint32_t sample = 0;
  std::int32_t encoder_counts[kJoints] = {};  ///< link-side motor angle / encoder resolution
  float body_gyro_rad_per_s[3] = {};          ///< ^{I1}ω_1
  float head_gyro_rad_per_s[3] = {};          ///< ^{I2}ω_2
};

/// ACTUATION (MCU → PC, processor in the loop): what the firmware commanded for a sample.
struct ActuationMessage {
  std::uint32_t sample = 0;
  float torque_command_Nm[kJoints] = {};  ///< u before the driver's limits (0 when idle)
  float pwm[kJoints] = {};  ///< after current limitation and clamp, eq. (2.6)/(2.7)
  float brake_duty = 0.0F;  ///< eq. (2.8)/(2.9)
  Mode mode = Mode::kIdle;
  std::uint32_t step_instructions = 0;  ///< the previous step's cost, as the board measured it (0: unknown)
};

/// Counters the firmware reports (monotonic since boot; wrap at 2^32).
struct FirmwareCounters {
  std::uint32_t frames_accepted = 0;
  std::uint32_t frames_rejected[7] = {};  ///< by FrameError (link_frame.hpp), index 0 unused
  std::uint32_t messages_rejected = 0;    ///< a valid frame whose payload or sequence was refused
  std::uint32_t gain_steps_accepted = 0;
  std::uint32_t gain_steps_stale = 0;     ///< steps for samples already past, dropped
  std::uint32_t fallbacks = 0;            ///< entries into fallback
  std::uint32_t current_limit_activations = 0;  ///< samples in which eq. (2.6) limited a motor
  std::uint32_t clamp_activations = 0;          ///< samples in which eq. (2.7) clamped a motor
  std::uint32_t measurements_gated = 0;   ///< KF measurement components rejected by the gate
  std::uint32_t estimator_resets = 0;     ///< KF divergences detected (state re-initialised)
  std::uint32_t joint_range_activations = 0;  ///< samples in which the joint-range guard braked a joint
};

/// STATE (MCU → PC): the estimate, what was commanded, and the counters.
struct StateMessage {
  std::uint32_t sample = 0;
  Mode mode = Mode::kIdle;
  FallbackReason fallback_reason = FallbackReason::kNone;
  std::uint32_t schedule_end_sample = 0;  ///< first sample without a gain step
  float x_estimate[kEstimatorStates] = {};
  float pwm[kJoints] = {};
  float brake_duty = 0.0F;
  FirmwareCounters counters;
};

}  // namespace doggy::fw
