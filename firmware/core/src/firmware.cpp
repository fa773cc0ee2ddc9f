#include "doggy/fw/firmware.hpp"

namespace doggy::fw {

namespace {

// Sample distances as serial numbers (the counter wraps after 199 days at 250 Hz).
std::uint32_t samplesSince(std::uint32_t now, std::uint32_t then) { return now - then; }
}  // namespace

Firmware::Firmware(std::uint32_t boot_id, const FirmwareConfig* compiled_in) : boot_id_(boot_id) {
  // Without a usable joint range the firmware stays idle: it never drives the motors unguarded.
  if (compiled_in != nullptr && usableJointRangeGuard(compiled_in->joint_range)) configure(*compiled_in);
}

void Firmware::configure(const FirmwareConfig& config) {
  config_ = config;
  joint_range_guard_.configure(config.joint_range);
  motor_ = makeMotorDriverConstants<float>(config.supply_voltage_V, config.resistance_ohm, config.current_limit_A,
                                           config.back_emf_pwm_s_per_rad);
  estimator_.configure(config.estimator, config.sample_time_s);
  schedule_.clear();
  configured_ = true;
}

bool Firmware::setCompiledInSchedule(const GainStep* steps, std::uint32_t count) {
  if (steps == nullptr || count == 0) return false;
  for (std::uint32_t i = 0; i < count; ++i) {
    if (!allFinite(steps[i])) return false;  // checked once here: the steps never change
  }
  compiled_steps_ = steps;
  compiled_count_ = count;
  compiled_start_ = sample_;
  schedule_.clear();
  return true;
}

const GainStep* Firmware::currentStep() const {
  if (compiled_steps_ == nullptr) return schedule_.find(sample_);
  const std::uint32_t index = samplesSince(sample_, compiled_start_);
  return index < compiled_count_ ? compiled_steps_ + index : nullptr;
}

void Firmware::receive(const std::uint8_t* data, std::size_t size) {
  // The buffer form of push: ~5–6 instructions a byte against ~29 byte by byte (docs/firmware.md).
  while (size > 0) {
    FrameDecoder<kMaxPayload>::Result result = FrameDecoder<kMaxPayload>::Result::kNeedMore;
    const std::size_t used = decoder_.push(data, size, result);
    data += used;
    size -= used;
    if (result == FrameDecoder<kMaxPayload>::Result::kFrame) handleFrame();
  }
}

void Firmware::receive(std::uint8_t byte) {
  if (decoder_.push(byte) == FrameDecoder<kMaxPayload>::Result::kFrame) handleFrame();
}

void Firmware::handleFrame() {
  const FrameHeader& header = decoder_.header();
  const SequenceFilter::Verdict verdict = pc_sequence_.check(header);
  if (verdict == SequenceFilter::Verdict::kStale) {
    ++counters_.messages_rejected;
    return;
  }
  if (verdict == SequenceFilter::Verdict::kNewBoot && heard_from_pc_) {
    schedule_.clear();  // the PC restarted: the old session's gains are not its plan any more
  }
  const std::uint8_t* payload = decoder_.payload();
  const std::size_t size = decoder_.payloadSize();
  bool accepted = false;
  switch (header.type) {
    case MessageType::kGains: {
      if (compiled_steps_ != nullptr) break;  // the compiled-in schedule is the only one
      // Straight from the frame buffer into the schedule: the form and every float checked on
      // the bytes first (a frame is taken whole or not at all), then each kept step decoded into
      // its ring slot — no GainsMessage (2 kB) in between.
      std::uint32_t first_sample = 0;
      std::uint8_t count = 0;
      if (!decodeGainsHeader(payload, size, first_sample, count)) break;
      accepted = true;
      if (!encodedGainStepsFinite(payload + gainStepOffset(0), count)) {
        // Never played: the frame is refused and the firmware falls back.
        consecutive_valid_gain_frames_ = 0;
        pending_fallback_ = FallbackReason::kNonFinite;
        ++counters_.messages_rejected;
        break;
      }
      const GainSchedule::Reservation r = schedule_.reserve(first_sample, count, sample_);
      for (std::uint32_t i = 0; i < r.result.accepted; ++i) {
        decodeGainStep(payload + gainStepOffset(r.skip + i), schedule_.slot(r.first + i));
      }
      counters_.gain_steps_accepted += r.result.accepted;
      counters_.gain_steps_stale += r.result.stale;
      if (r.result.accepted > 0) ++consecutive_valid_gain_frames_;
      break;
    }
    case MessageType::kMode: {
      ModeMessage mode;
      if (!decodePayload(payload, size, mode)) break;
      accepted = true;
      requested_mode_ = mode.requested;
      break;
    }
    case MessageType::kHeartbeat: {
      HeartbeatMessage heartbeat;
      accepted = decodePayload(payload, size, heartbeat);
      break;
    }
    case MessageType::kConfig: {
      // Only while the motors are idle: a new model under a running controller is never safe.
      if (mode_ != Mode::kIdle || requested_mode_ != Mode::kIdle) break;
      FirmwareConfig config;
      if (!decodePayload(payload, size, config) || !usableJointRangeGuard(config.joint_range)) break;
      accepted = true;
      configure(config);
      break;
    }
    case MessageType::kSensors: {
      SensorsMessage sensors;
      if (!decodePayload(payload, size, sensors)) break;
      accepted = true;
      for (int i = 0; i < kJoints; ++i) pending_sensors_.encoder_counts[i] = sensors.encoder_counts[i];
      for (int i = 0; i < 3; ++i) {
        pending_sensors_.body_gyro_rad_per_s[i] = sensors.body_gyro_rad_per_s[i];
        pending_sensors_.head_gyro_rad_per_s[i] = sensors.head_gyro_rad_per_s[i];
      }
      sensors_pending_ = true;
      break;
    }
    case MessageType::kState:
    case MessageType::kActuation:
      break;  // the microcontroller's own messages: not accepted from the PC
  }
  if (!accepted) {
    ++counters_.messages_rejected;
    return;
  }
  heard_from_pc_ = true;
  last_valid_frame_sample_ = sample_;
}

bool Firmware::takeSensors(SensorSample& out) {
  if (!sensors_pending_) return false;
  out = pending_sensors_;
  sensors_pending_ = false;
  return true;
}

void Firmware::fallbackLaw(const float x[kControlStates], float u_Nm[kJoints]) const {
  for (int i = 0; i < kJoints; ++i) {
    float u = 0.0F;
    for (int j = 0; j < kControlStates; ++j) u -= config_.fallback_gain[i][j] * (x[j] - config_.rest_state[j]);
    u_Nm[i] = u;
  }
}

// A joint-range stop: the fallback law holds the robot (it drives to the rest pose, inside the
// range) until the PC asks for idle. No bumpless offset: the command that drove the joint
// outward must not linger while it brakes.
void Firmware::holdAfterJointRangeStop() {
  if (mode_ == Mode::kFallback && fallback_reason_ == FallbackReason::kJointRange) return;
  mode_ = Mode::kFallback;
  fallback_reason_ = FallbackReason::kJointRange;
  ++counters_.fallbacks;
  consecutive_valid_gain_frames_ = 0;
  for (float& offset_Nm : bumpless_offset_Nm_) offset_Nm = 0.0F;
}

void Firmware::enterFallback(FallbackReason reason, const float x[kControlStates]) {
  mode_ = Mode::kFallback;
  fallback_reason_ = reason;
  ++counters_.fallbacks;
  consecutive_valid_gain_frames_ = 0;
  // Bumpless: start from the command of the previous sample and let the difference decay.
  float u_fallback[kJoints];
  fallbackLaw(x, u_fallback);
  for (int i = 0; i < kJoints; ++i) bumpless_offset_Nm_[i] = last_command_Nm_[i] - u_fallback[i];
}

void Firmware::updateMode(const float x[kControlStates], bool estimator_diverged) {
  const FallbackReason bad_frame = pending_fallback_;
  pending_fallback_ = FallbackReason::kNone;
  if (requested_mode_ == Mode::kIdle) {
    mode_ = Mode::kIdle;
    return;
  }
  // A joint-range stop holds whatever else comes: the gains that drove a joint there are not
  // played again before the PC has asked for idle.
  if (mode_ == Mode::kFallback && fallback_reason_ == FallbackReason::kJointRange) return;
  if (requested_mode_ == Mode::kFallback) {
    if (mode_ != Mode::kFallback || fallback_reason_ != FallbackReason::kRequested) {
      enterFallback(FallbackReason::kRequested, x);
    }
    return;
  }
  // The schedule is requested. A compiled-in one starts over with each request, and needs no
  // link: its gains are all on board.
  if (compiled_steps_ != nullptr && mode_ != Mode::kSchedule) compiled_start_ = sample_;
  const bool link_alive =
      compiled_steps_ != nullptr ||
      (heard_from_pc_ && samplesSince(sample_, last_valid_frame_sample_) <= config_.link_timeout_samples);
  const bool have_step = currentStep() != nullptr;
  if (mode_ == Mode::kSchedule) {
    if (estimator_diverged) {
      enterFallback(FallbackReason::kEstimator, x);
    } else if (bad_frame != FallbackReason::kNone) {
      enterFallback(bad_frame, x);
    } else if (!link_alive) {
      enterFallback(FallbackReason::kLinkTimeout, x);
    } else if (!have_step) {
      enterFallback(FallbackReason::kScheduleEnded, x);
    }
    return;
  }
  if (mode_ == Mode::kIdle) {  // start: the PC sent its gains before asking for the schedule
    const bool schedule_ahead = !schedule_.empty() && static_cast<std::int32_t>(schedule_.begin() - sample_) > 0;
    if (!have_step && schedule_ahead && link_alive) return;  // armed: idle until its first step
    if (have_step && link_alive && !estimator_diverged) {
      mode_ = Mode::kSchedule;
      fallback_reason_ = FallbackReason::kNone;
    } else {
      enterFallback(have_step ? FallbackReason::kLinkTimeout : FallbackReason::kScheduleEnded, x);
    }
    return;
  }
  // In fallback: back to the schedule only after several consecutive valid frames.
  if (have_step && link_alive && !estimator_diverged &&
      consecutive_valid_gain_frames_ >= config_.recovery_frames) {
    mode_ = Mode::kSchedule;
    fallback_reason_ = FallbackReason::kNone;
  }
}

StepOutput Firmware::step(const SensorSample& sensors) {
  StepOutput out;
  if (!configured_) {
    mode_ = Mode::kIdle;
    queueReports(out);
    ++sample_;
    return out;
  }
  schedule_.dropBefore(sample_);

  KalmanFilter::Measurement z;
  for (int i = 0; i < kJoints; ++i) {
    z.motor_angle_rad[i] = static_cast<float>(sensors.encoder_counts[i]) * config_.encoder_resolution_rad;
  }
  for (int i = 0; i < 3; ++i) {
    z.body_gyro_rad_per_s[i] = sensors.body_gyro_rad_per_s[i];
    z.head_gyro_rad_per_s[i] = sensors.head_gyro_rad_per_s[i];
  }
  const KalmanFilter::StepReport kf = estimator_.step(z);
  counters_.measurements_gated += kf.gated;
  if (kf.diverged) ++counters_.estimator_resets;

  float x[kControlStates];
  estimator_.controlState(x);
  updateMode(x, kf.diverged);
  // Before the mode's law: a stop in this sample already runs the hold law on the other joints.
  const std::uint32_t braking_joints = mode_ != Mode::kIdle ? joint_range_guard_.jointsToBrake(x) : 0U;
  if (braking_joints != 0U) holdAfterJointRangeStop();

  float u[kJoints] = {};
  if (mode_ == Mode::kSchedule) {
    const GainStep& g = *currentStep();
    bool all_finite = true;
    for (int i = 0; i < kJoints; ++i) {
      float value = g.u_ff_Nm[i];
      for (int j = 0; j < kControlStates; ++j) value += g.gain[i][j] * (x[j] - g.x_ref[j]);
      u[i] = value;
      all_finite = all_finite && isFinite(value);
    }
    if (!all_finite) enterFallback(FallbackReason::kNonFinite, x);  // e.g. an overflow: same step
  }
  if (mode_ == Mode::kFallback) {
    fallbackLaw(x, u);
    for (int i = 0; i < kJoints; ++i) {
      u[i] += bumpless_offset_Nm_[i];
      bumpless_offset_Nm_[i] *= config_.bumpless_decay_per_sample;
    }
  }
  if (braking_joints != 0U) {
    JointRangeGuard::brake(braking_joints, x, motor_.torque_limit_Nm, u);
    ++counters_.joint_range_activations;
  }

  out.mode = mode_;
  float total_power_W = 0.0F;
  bool current_limited = false, clamped = false;
  for (int i = 0; i < kJoints; ++i) {
    const float motor_rate = x[3 * kJoints + i];
    float pwm = 0.0F;  // idle: the bridge off
    if (mode_ != Mode::kIdle) {
      const float wanted = pwmFromTorque(motor_, u[i], motor_rate);
      const float p0 = pwmZero(motor_, motor_rate);
      // A non-finite command (an overflow in the fallback law) commands zero current.
      const float set = isFinite(wanted) ? wanted : p0;
      pwm = limitPwm(motor_, set, motor_rate);  // eq. (2.6), (2.7)
      const float banded = clampScalar(set, p0 - motor_.pwm_band, p0 + motor_.pwm_band);
      current_limited = current_limited || banded != set;
      clamped = clamped || pwm != banded;
      last_command_Nm_[i] = isFinite(u[i]) ? u[i] : 0.0F;
    } else {
      last_command_Nm_[i] = 0.0F;
    }
    out.pwm[i] = pwm;
    out.torque_command_Nm[i] = last_command_Nm_[i];
    total_power_W += electricalPower_W(motor_, pwm, motor_rate);
  }
  if (current_limited) ++counters_.current_limit_activations;
  if (clamped) ++counters_.clamp_activations;
  out.brake_duty = brakeResistorDuty(total_power_W, config_.supply_voltage_V, config_.brake_resistance_ohm);

  queueReports(out);
  ++sample_;
  return out;
}

template <class Message>
void Firmware::queueMessage(MessageType type, const Message& message) {
  // STATE and ACTUATION have fixed sizes: the payload is written straight to where encodeFrame
  // assembles the frame in the transmit queue, and nothing is copied.
  constexpr std::size_t kSize = MessageTraits<Message>::kMaxPayloadSize;
  if (kTxCapacity - tx_size_ < maxEncodedFrameSize(kSize)) return;  // the board is not draining: drop
  std::uint8_t* const out = tx_ + tx_size_;
  std::uint8_t* const payload = out + framePayloadOffset(kSize);
  if (encodePayload(message, payload, kSize) != kSize) return;
  const FrameHeader header{type, tx_sequence_[static_cast<std::size_t>(type)]++, boot_id_};  // per type
  tx_size_ += encodeFrame<kSize>(header, payload, kSize, out, kTxCapacity - tx_size_);
}

void Firmware::queueReports(const StepOutput& out) {
  if (actuation_reports_) {
    ActuationMessage a;
    a.sample = sample_;
    for (int i = 0; i < kJoints; ++i) {
      a.torque_command_Nm[i] = out.torque_command_Nm[i];
      a.pwm[i] = out.pwm[i];
    }
    a.brake_duty = out.brake_duty;
    a.mode = out.mode;
    a.step_instructions = step_instructions_;
    queueMessage(MessageType::kActuation, a);
  }
  if (state_period_ != 0 && sample_ % state_period_ == 0) {
    // Rebuilt in place every sample, each field written: a local message would be zeroed first
    // (a memset of its 160 bytes on the M4) only to be overwritten.
    StateMessage& s = state_report_;
    s.sample = sample_;
    s.mode = mode_;
    s.fallback_reason = fallback_reason_;
    s.schedule_end_sample = compiled_steps_ != nullptr ? compiled_start_ + compiled_count_ : schedule_.end();
    for (int i = 0; i < kEstimatorStates; ++i) s.x_estimate[i] = estimator_.state()[i];
    for (int i = 0; i < kJoints; ++i) s.pwm[i] = out.pwm[i];
    s.brake_duty = out.brake_duty;
    copyCounters(s.counters);
    queueMessage(MessageType::kState, s);
  }
}

FirmwareCounters Firmware::counters() const {
  FirmwareCounters c;
  copyCounters(c);
  return c;
}

// Field by field: on the Cortex-M4 a copy of the whole struct (68 bytes) is a call to memcpy,
// and STATE takes the counters every sample.
void Firmware::copyCounters(FirmwareCounters& out) const {
  out.frames_accepted = decoder_.framesAccepted();
  out.frames_rejected[0] = 0;
  for (std::size_t e = 1; e < kFrameErrorCount; ++e) {
    out.frames_rejected[e] = decoder_.framesRejected(static_cast<FrameError>(e));
  }
  out.messages_rejected = counters_.messages_rejected;
  out.gain_steps_accepted = counters_.gain_steps_accepted;
  out.gain_steps_stale = counters_.gain_steps_stale;
  out.fallbacks = counters_.fallbacks;
  out.current_limit_activations = counters_.current_limit_activations;
  out.clamp_activations = counters_.clamp_activations;
  out.measurements_gated = counters_.measurements_gated;
  out.estimator_resets = counters_.estimator_resets;
  out.joint_range_activations = counters_.joint_range_activations;
}

std::size_t Firmware::transmit(std::uint8_t* out, std::size_t capacity) {
  const std::size_t n = tx_size_ < capacity ? tx_size_ : capacity;
  for (std::size_t i = 0; i < n; ++i) out[i] = tx_[i];
  for (std::size_t i = n; i < tx_size_; ++i) tx_[i - n] = tx_[i];
  tx_size_ -= n;
  return n;
}

}  // namespace doggy::fw
