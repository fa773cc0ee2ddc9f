#pragma once
// The microcontroller's 250 Hz loop (thesis §2.6, §5.3, ch. 7), the same source on the host
// (tests, software in the loop) and on the Cortex-M4 (processor in the loop, the robot):
//
//   bytes in ─► FrameDecoder ─► GAINS / MODE / HEARTBEAT / CONFIG / SENSORS
//   each sample n:  sensors ─► Kalman filter (§4.4) ─► x̂
//                   mode kSchedule: u = u_ff[n] + K[n] (x̂ − x_ref[n])     (gain_schedule.hpp)
//                   mode kFallback: u = −K_fb (x̂ − x_rest) + decaying offset (bumpless)
//                   joint-range guard: a joint whose stopping point q̂ + q̇̂|q̇̂|/(2 a_brake)
//                     crosses its limit less a margin gets full torque against its motion,
//                     whatever the mode's law says, and the firmware holds in fallback
//                   p = (u + k_mi θ̇)/(k_pwm U_max) ─► current limit (2.6) ─► clamp (2.7)
//                   brake-resistor duty from the total power (2.8)/(2.9)
//                   ─► STATE (and, in the loop, ACTUATION) frames out
//
// The core takes inputs and returns outputs: no globals, registers, clocks or I/O. The board
// layer feeds received bytes in, calls step() every sample with the sensors, and sends what
// transmit() hands it. No heap, no exceptions, no RTTI; float32; fixed capacities.

#include <cstddef>
#include <cstdint>

#include "doggy/fw/estimator.hpp"
#include "doggy/fw/firmware_config.hpp"
#include "doggy/fw/gain_schedule.hpp"
#include "doggy/fw/joint_range_guard.hpp"
#include "doggy/fw/link_frame.hpp"
#include "doggy/fw/link_messages.hpp"
#include "doggy/fw/messages.hpp"
#include "doggy/fw/motor_driver.hpp"

namespace doggy::fw {

/// One sample's readings as the hardware gives them.
struct SensorSample {
  std::int32_t encoder_counts[kJoints] = {};
  float body_gyro_rad_per_s[3] = {};
  float head_gyro_rad_per_s[3] = {};
};

/// What one step commands.
struct StepOutput {
  float torque_command_Nm[kJoints] = {};  ///< u of the schedule or the fallback (0 when idle)
  float pwm[kJoints] = {};  ///< duty after eq. (2.6) and (2.7)
  float brake_duty = 0.0F;  ///< eq. (2.8)/(2.9)
  Mode mode = Mode::kIdle;
};

class Firmware {
 public:
  /// The largest payload received: a GAINS frame of kMaxGainStepsPerFrame steps.
  static constexpr std::size_t kMaxPayload = 2048;
  static constexpr std::size_t kTxCapacity = 1024;

  /// `boot_id` identifies this boot on the link (the board draws it from a counter or noise).
  /// A `compiled_in` configuration (the C header of `doggy export`) makes the firmware ready at
  /// once; without one it waits, idle, for a CONFIG message.
  explicit Firmware(std::uint32_t boot_id, const FirmwareConfig* compiled_in = nullptr);

  /// Link input: one received byte (call from the receive path, in order).
  void receive(std::uint8_t byte);
  void receive(const std::uint8_t* data, std::size_t size);

  /// The thesis' hard-coded gains (§5.5.4, Pseudo Code 2): `count` steps of a whole policy
  /// compiled into the image (`doggy export --format header`: doggy_gains.h), played in place
  /// (from flash, nothing copied) from the first sample at which the schedule is requested —
  /// step i at that sample + i — and then the fallback controller (kScheduleEnded), the
  /// thesis' "afterwards we switch back to position control". Each new request (MODE schedule
  /// after MODE idle) plays it again from step 0. While a compiled-in schedule is set
  /// the link's GAINS frames are refused and the link timeout does not apply: the PC only asks
  /// for the motion. Returns false (and sets nothing) if a number of a step is not finite.
  /// `steps` must stay valid for the firmware's lifetime.
  bool setCompiledInSchedule(const GainStep* steps, std::uint32_t count);
  bool hasCompiledInSchedule() const { return compiled_steps_ != nullptr; }

  /// Processor in the loop: the sensors of the latest SENSORS message not yet taken.
  bool takeSensors(SensorSample& out);

  /// One 250 Hz sample with this sample's sensor readings.
  StepOutput step(const SensorSample& sensors);

  /// Copies up to `capacity` queued bytes (whole frames first come, first out) into `out`.
  std::size_t transmit(std::uint8_t* out, std::size_t capacity);

  /// Sends an ACTUATION frame after every step (processor in the loop). Off by default.
  void setActuationReports(bool on) { actuation_reports_ = on; }
  /// A STATE frame every `period` samples (0: never). Default 1.
  void setStatePeriod(std::uint32_t period) { state_period_ = period; }
  /// The board's measurement of the previous step's cost, reported in ACTUATION.
  void reportStepInstructions(std::uint32_t instructions) { step_instructions_ = instructions; }

  // Inspection (tests, software in the loop).
  bool configured() const { return configured_; }
  Mode mode() const { return mode_; }
  FallbackReason fallbackReason() const { return fallback_reason_; }
  std::uint32_t sample() const { return sample_; }
  const float* estimate() const { return estimator_.state(); }
  /// Every counter, the frame decoder's included.
  FirmwareCounters counters() const;
  const GainSchedule& schedule() const { return schedule_; }
  std::uint32_t bootId() const { return boot_id_; }

 private:
  void configure(const FirmwareConfig& config);
  void handleFrame();
  void updateMode(const float x[kControlStates], bool estimator_diverged);
  void enterFallback(FallbackReason reason, const float x[kControlStates]);
  void fallbackLaw(const float x[kControlStates], float u_Nm[kJoints]) const;
  void holdAfterJointRangeStop();
  void queueReports(const StepOutput& out);
  void copyCounters(FirmwareCounters& out) const;
  // The step to play at sample_ (the compiled-in schedule or the received one), or nullptr.
  const GainStep* currentStep() const;
  template <class Message>
  void queueMessage(MessageType type, const Message& message);

  std::uint32_t boot_id_;
  FirmwareConfig config_{};
  MotorDriverConstants<float> motor_{};
  JointRangeGuard joint_range_guard_;
  bool configured_ = false;
  KalmanFilter estimator_;
  GainSchedule schedule_;
  FrameDecoder<kMaxPayload> decoder_;
  FirmwareCounters counters_{};

  Mode mode_ = Mode::kIdle;
  Mode requested_mode_ = Mode::kIdle;
  FallbackReason fallback_reason_ = FallbackReason::kNone;
  std::uint32_t sample_ = 0;
  std::uint32_t last_valid_frame_sample_ = 0;
  bool heard_from_pc_ = false;
  std::uint32_t consecutive_valid_gain_frames_ = 0;
  float last_command_Nm_[kJoints] = {};
  float bumpless_offset_Nm_[kJoints] = {};
  FallbackReason pending_fallback_ = FallbackReason::kNone;  // a bad frame, acted on next step

  // The compiled-in schedule (setCompiledInSchedule): played from compiled_start_ on.
  const GainStep* compiled_steps_ = nullptr;
  std::uint32_t compiled_count_ = 0;
  std::uint32_t compiled_start_ = 0;

  bool sensors_pending_ = false;
  SensorSample pending_sensors_{};

  SequenceFilter pc_sequence_;  // the PC's traffic: stale and repeated frames are refused

  bool actuation_reports_ = false;
  std::uint32_t state_period_ = 1;
  std::uint32_t step_instructions_ = 0;
  std::uint16_t tx_sequence_[kMaxMessageType + 1] = {};  // one counter per type (docs/link-protocol.md)
  StateMessage state_report_{};  // queueReports' STATE, reused
  std::uint8_t tx_[kTxCapacity] = {};
  std::size_t tx_size_ = 0;
};

}  // namespace doggy::fw
