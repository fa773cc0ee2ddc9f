#include "doggy/fw/link_messages.hpp"

#include <cstring>

namespace doggy::fw {

// A tripwire for changes to messages.hpp / firmware_config.hpp: the codecs below list every
// field by hand, so a field added, removed or resized there changes these sizes (the same on the
// host and on the Cortex-M4: 4-byte floats and integers, 4-byte alignment) and stops the build
// until the codec, the payload size above, docs/link-protocol.md and the tests follow.
static_assert(sizeof(GainStep) == kGainStepPayloadSize, "GainStep changed: update its codec");
static_assert(sizeof(GainsMessage) == 8 + kMaxGainStepsPerFrame * kGainStepPayloadSize, "GainsMessage changed");
static_assert(sizeof(ModeMessage) == kModePayloadSize, "ModeMessage changed: update its codec");
static_assert(sizeof(HeartbeatMessage) == kHeartbeatPayloadSize, "HeartbeatMessage changed: update its codec");
static_assert(sizeof(SensorsMessage) == kSensorsPayloadSize, "SensorsMessage changed: update its codec");
static_assert(sizeof(ActuationMessage) == 40, "ActuationMessage changed: update its codec");
static_assert(sizeof(FirmwareCounters) == kFirmwareCountersPayloadSize, "FirmwareCounters changed: update its codec");
static_assert(sizeof(StateMessage) == 160, "StateMessage changed: update its codec");
static_assert(sizeof(EstimatorConfig) == kEstimatorConfigPayloadSize, "EstimatorConfig changed: update its codec");
static_assert(sizeof(JointRangeGuardConfig) == kJointRangeGuardConfigPayloadSize, "JointRangeGuardConfig changed: update its codec");
static_assert(sizeof(FirmwareConfig) == 664, "FirmwareConfig changed: update its codec");
static_assert(sizeof(float) == 4, "the link carries IEEE-754 binary32");

namespace {

/// Appends fields to a payload whose size the caller has checked.
class PayloadWriter {
 public:
  explicit PayloadWriter(std::uint8_t* out) : at_(out) {}

  void u8(std::uint8_t value) { *at_++ = value; }
  void u32(std::uint32_t value) {
    detail::writeLe32(at_, value);
    at_ += 4;
  }
  void i32(std::int32_t value) {
    std::uint32_t bits;
    std::memcpy(&bits, &value, sizeof bits);  // two's complement, as the link defines it
    u32(bits);
  }
  void f32(float value) {
    std::uint32_t bits;
    std::memcpy(&bits, &value, sizeof bits);  // the bit pattern, NaN payloads included
    u32(bits);
  }
  template <std::size_t N>
  void f32(const float (&values)[N]) {
    for (const float value : values) f32(value);
  }
  template <std::size_t R, std::size_t C>
  void f32(const float (&values)[R][C]) {
    for (const auto& row : values) f32(row);
  }
  template <std::size_t N>
  void u32(const std::uint32_t (&values)[N]) {
    for (const std::uint32_t value : values) u32(value);
  }

  std::size_t written(const std::uint8_t* start) const { return static_cast<std::size_t>(at_ - start); }

 private:
  std::uint8_t* at_;
};

/// Reads fields from a payload whose size the caller has checked.
class PayloadReader {
 public:
  explicit PayloadReader(const std::uint8_t* in) : at_(in) {}

  std::uint8_t u8() { return *at_++; }
  std::uint32_t u32() {
    const std::uint32_t value = detail::readLe32(at_);
    at_ += 4;
    return value;
  }
  std::int32_t i32() {
    const std::uint32_t bits = u32();
    std::int32_t value;
    std::memcpy(&value, &bits, sizeof value);
    return value;
  }
  float f32() {
    const std::uint32_t bits = u32();
    float value;
    std::memcpy(&value, &bits, sizeof value);
    return value;
  }
  template <std::size_t N>
  void f32(float (&values)[N]) {
    for (float& value : values) value = f32();
  }
  template <std::size_t R, std::size_t C>
  void f32(float (&values)[R][C]) {
    for (auto& row : values) f32(row);
  }
  template <std::size_t N>
  void u32(std::uint32_t (&values)[N]) {
    for (std::uint32_t& value : values) value = u32();
  }

 private:
  const std::uint8_t* at_;
};

void writeStep(PayloadWriter& w, const GainStep& step) {
  w.f32(step.u_ff_Nm);
  w.f32(step.gain);
  w.f32(step.x_ref);
}

void writeCounters(PayloadWriter& w, const FirmwareCounters& c) {
  w.u32(c.frames_accepted);
  w.u32(c.frames_rejected);
  w.u32(c.messages_rejected);
  w.u32(c.gain_steps_accepted);
  w.u32(c.gain_steps_stale);
  w.u32(c.fallbacks);
  w.u32(c.current_limit_activations);
  w.u32(c.clamp_activations);
  w.u32(c.measurements_gated);
  w.u32(c.estimator_resets);
  w.u32(c.joint_range_activations);
}
void readCounters(PayloadReader& r, FirmwareCounters& c) {
  c.frames_accepted = r.u32();
  r.u32(c.frames_rejected);
  c.messages_rejected = r.u32();
  c.gain_steps_accepted = r.u32();
  c.gain_steps_stale = r.u32();
  c.fallbacks = r.u32();
  c.current_limit_activations = r.u32();
  c.clamp_activations = r.u32();
  c.measurements_gated = r.u32();
  c.estimator_resets = r.u32();
  c.joint_range_activations = r.u32();
}

void writeEstimator(PayloadWriter& w, const EstimatorConfig& e) {
  w.f32(e.link_inertia_inverse_per_kgm2);
  w.f32(e.stiffness_Nm_per_rad);
  w.f32(e.damping_Nms_per_rad);
  w.f32(e.body_gyro_mounting);
  w.f32(e.head_gyro_mounting);
  w.f32(e.body_gyro_bias_rad_per_s);
  w.f32(e.head_gyro_bias_rad_per_s);
  w.f32(e.process_noise_std);
  w.f32(e.initial_std);
  w.f32(e.encoder_noise_std_rad);
  w.f32(e.body_gyro_noise_std_rad_per_s);
  w.f32(e.head_gyro_noise_std_rad_per_s);
  w.f32(e.gate_sigma);
  w.f32(e.max_variance);
}
void readEstimator(PayloadReader& r, EstimatorConfig& e) {
  r.f32(e.link_inertia_inverse_per_kgm2);
  r.f32(e.stiffness_Nm_per_rad);
  r.f32(e.damping_Nms_per_rad);
  r.f32(e.body_gyro_mounting);
  r.f32(e.head_gyro_mounting);
  r.f32(e.body_gyro_bias_rad_per_s);
  r.f32(e.head_gyro_bias_rad_per_s);
  r.f32(e.process_noise_std);
  r.f32(e.initial_std);
  e.encoder_noise_std_rad = r.f32();
  e.body_gyro_noise_std_rad_per_s = r.f32();
  e.head_gyro_noise_std_rad_per_s = r.f32();
  e.gate_sigma = r.f32();
  e.max_variance = r.f32();
}

void writeJointRange(PayloadWriter& w, const JointRangeGuardConfig& g) {
  w.f32(g.lower_limit_rad);
  w.f32(g.upper_limit_rad);
  w.f32(g.margin_rad);
  w.f32(g.brake_deceleration_rad_per_s2);
}
void readJointRange(PayloadReader& r, JointRangeGuardConfig& g) {
  r.f32(g.lower_limit_rad);
  r.f32(g.upper_limit_rad);
  r.f32(g.margin_rad);
  r.f32(g.brake_deceleration_rad_per_s2);
}

}  // namespace

// The enum bytes' offsets, checked before anything is written to `out`.
constexpr std::size_t kActuationModeOffset = 4 + 4 * kJoints + 4 * kJoints + 4;
constexpr std::size_t kStateModeOffset = 4;
constexpr std::size_t kStateFallbackReasonOffset = 5;

bool isMode(std::uint8_t value) { return value <= static_cast<std::uint8_t>(Mode::kFallback); }
bool isFallbackReason(std::uint8_t value) { return value <= static_cast<std::uint8_t>(FallbackReason::kJointRange); }

// --- GAINS --------------------------------------------------------------------------------------

std::size_t encodePayload(const GainsMessage& message, std::uint8_t* out, std::size_t capacity) {
  if (message.count > kMaxGainStepsPerFrame) return 0;
  const std::size_t size = gainsPayloadSize(message.count);
  if (out == nullptr || capacity < size) return 0;
  PayloadWriter w(out);
  w.u32(message.first_sample);
  w.u8(message.count);
  for (std::size_t i = 0; i < message.count; ++i) writeStep(w, message.steps[i]);
  return w.written(out);
}

bool decodeGainsHeader(const std::uint8_t* in, std::size_t size, std::uint32_t& first_sample, std::uint8_t& count) {
  if (in == nullptr || size < kGainsHeaderPayloadSize) return false;
  const std::uint8_t n = in[4];
  if (n > kMaxGainStepsPerFrame || size != gainsPayloadSize(n)) return false;
  first_sample = detail::readLe32(in);
  count = n;
  return true;
}

void decodeGainStep(const std::uint8_t* in, GainStep& out) {
  // Unrolled: one (unaligned) word load and one store per float on the Cortex-M4.
  PayloadReader r(in);
#pragma GCC unroll 3
  for (float& v : out.u_ff_Nm) v = r.f32();
#pragma GCC unroll 3
  for (auto& row : out.gain) {
#pragma GCC unroll 12
    for (float& v : row) v = r.f32();
  }
#pragma GCC unroll 12
  for (float& v : out.x_ref) v = r.f32();
}

bool encodedGainStepsFinite(const std::uint8_t* in, std::size_t count) {
  // A binary32 is non-finite iff its exponent bits are all ones: then (bits & 0x7F800000) +
  // 0x00800000 carries into bit 31, which no finite value's sum reaches. OR-ing the sums of all
  // words and testing bit 31 once costs three instructions a float on the Cortex-M4, no branch.
  constexpr std::size_t kWordsPerStep = kGainStepPayloadSize / 4;  // 51
  std::uint32_t any = 0;
  for (std::size_t i = 0; i < count; ++i, in += kGainStepPayloadSize) {
#pragma GCC unroll 51
    for (std::size_t k = 0; k < kWordsPerStep; ++k) any |= (detail::readLe32(in + 4 * k) & 0x7F800000U) + 0x00800000U;
  }
  return (any & 0x80000000U) == 0;
}

bool decodePayload(const std::uint8_t* in, std::size_t size, GainsMessage& out) {
  std::uint32_t first_sample = 0;
  std::uint8_t count = 0;
  if (!decodeGainsHeader(in, size, first_sample, count)) return false;
  out.first_sample = first_sample;
  out.count = count;
  for (std::size_t i = 0; i < count; ++i) decodeGainStep(in + gainStepOffset(i), out.steps[i]);
  return true;
}

// --- MODE ---------------------------------------------------------------------------------------

std::size_t encodePayload(const ModeMessage& message, std::uint8_t* out, std::size_t capacity) {
  const auto mode = static_cast<std::uint8_t>(message.requested);
  if (!isMode(mode) || out == nullptr || capacity < kModePayloadSize) return 0;
  out[0] = mode;
  return kModePayloadSize;
}

bool decodePayload(const std::uint8_t* in, std::size_t size, ModeMessage& out) {
  if (in == nullptr || size != kModePayloadSize || !isMode(in[0])) return false;
  out.requested = static_cast<Mode>(in[0]);
  return true;
}

// --- HEARTBEAT ----------------------------------------------------------------------------------

std::size_t encodePayload(const HeartbeatMessage& message, std::uint8_t* out, std::size_t capacity) {
  if (out == nullptr || capacity < kHeartbeatPayloadSize) return 0;
  detail::writeLe32(out, message.sample);
  return kHeartbeatPayloadSize;
}

bool decodePayload(const std::uint8_t* in, std::size_t size, HeartbeatMessage& out) {
  if (in == nullptr || size != kHeartbeatPayloadSize) return false;
  out.sample = detail::readLe32(in);
  return true;
}

// --- SENSORS ------------------------------------------------------------------------------------

std::size_t encodePayload(const SensorsMessage& message, std::uint8_t* out, std::size_t capacity) {
  if (out == nullptr || capacity < kSensorsPayloadSize) return 0;
  PayloadWriter w(out);
  w.u32(message.sample);
  for (const std::int32_t counts : message.encoder_counts) w.i32(counts);
  w.f32(message.body_gyro_rad_per_s);
  w.f32(message.head_gyro_rad_per_s);
  return w.written(out);
}

bool decodePayload(const std::uint8_t* in, std::size_t size, SensorsMessage& out) {
  if (in == nullptr || size != kSensorsPayloadSize) return false;
  PayloadReader r(in);
  out.sample = r.u32();
  for (std::int32_t& counts : out.encoder_counts) counts = r.i32();
  r.f32(out.body_gyro_rad_per_s);
  r.f32(out.head_gyro_rad_per_s);
  return true;
}

// --- ACTUATION ----------------------------------------------------------------------------------

std::size_t encodePayload(const ActuationMessage& message, std::uint8_t* out, std::size_t capacity) {
  const auto mode = static_cast<std::uint8_t>(message.mode);
  if (!isMode(mode) || out == nullptr || capacity < kActuationPayloadSize) return 0;
  PayloadWriter w(out);
  w.u32(message.sample);
  w.f32(message.torque_command_Nm);
  w.f32(message.pwm);
  w.f32(message.brake_duty);
  w.u8(mode);
  w.u32(message.step_instructions);
  return w.written(out);
}

bool decodePayload(const std::uint8_t* in, std::size_t size, ActuationMessage& out) {
  if (in == nullptr || size != kActuationPayloadSize || !isMode(in[kActuationModeOffset])) return false;
  PayloadReader r(in);
  out.sample = r.u32();
  r.f32(out.torque_command_Nm);
  r.f32(out.pwm);
  out.brake_duty = r.f32();
  out.mode = static_cast<Mode>(r.u8());
  out.step_instructions = r.u32();
  return true;
}

// --- STATE --------------------------------------------------------------------------------------

std::size_t encodePayload(const StateMessage& message, std::uint8_t* out, std::size_t capacity) {
  const auto mode = static_cast<std::uint8_t>(message.mode);
  const auto reason = static_cast<std::uint8_t>(message.fallback_reason);
  if (!isMode(mode) || !isFallbackReason(reason) || out == nullptr || capacity < kStatePayloadSize) return 0;
  PayloadWriter w(out);
  w.u32(message.sample);
  w.u8(mode);
  w.u8(reason);
  w.u32(message.schedule_end_sample);
  w.f32(message.x_estimate);
  w.f32(message.pwm);
  w.f32(message.brake_duty);
  writeCounters(w, message.counters);
  return w.written(out);
}

bool decodePayload(const std::uint8_t* in, std::size_t size, StateMessage& out) {
  if (in == nullptr || size != kStatePayloadSize || !isMode(in[kStateModeOffset]) ||
      !isFallbackReason(in[kStateFallbackReasonOffset])) return false;
  PayloadReader r(in);
  out.sample = r.u32();
  out.mode = static_cast<Mode>(r.u8());
  out.fallback_reason = static_cast<FallbackReason>(r.u8());
  out.schedule_end_sample = r.u32();
  r.f32(out.x_estimate);
  r.f32(out.pwm);
  out.brake_duty = r.f32();
  readCounters(r, out.counters);
  return true;
}

// --- CONFIG -------------------------------------------------------------------------------------

std::size_t encodePayload(const FirmwareConfig& message, std::uint8_t* out, std::size_t capacity) {
  if (out == nullptr || capacity < kConfigPayloadSize) return 0;
  PayloadWriter w(out);
  w.f32(message.sample_time_s);
  w.f32(message.encoder_resolution_rad);
  w.f32(message.supply_voltage_V);
  w.f32(message.resistance_ohm);
  w.f32(message.current_limit_A);
  w.f32(message.back_emf_pwm_s_per_rad);
  w.f32(message.brake_resistance_ohm);
  writeEstimator(w, message.estimator);
  w.f32(message.fallback_gain);
  w.f32(message.rest_state);
  w.f32(message.bumpless_decay_per_sample);
  writeJointRange(w, message.joint_range);
  w.u32(message.link_timeout_samples);
  w.u8(message.recovery_frames);
  return w.written(out);
}

bool decodePayload(const std::uint8_t* in, std::size_t size, FirmwareConfig& out) {
  if (in == nullptr || size != kConfigPayloadSize) return false;
  PayloadReader r(in);
  out.sample_time_s = r.f32();
  out.encoder_resolution_rad = r.f32();
  out.supply_voltage_V = r.f32();
  out.resistance_ohm = r.f32();
  out.current_limit_A = r.f32();
  out.back_emf_pwm_s_per_rad = r.f32();
  out.brake_resistance_ohm = r.f32();
  readEstimator(r, out.estimator);
  r.f32(out.fallback_gain);
  r.f32(out.rest_state);
  out.bumpless_decay_per_sample = r.f32();
  readJointRange(r, out.joint_range);
  out.link_timeout_samples = r.u32();
  out.recovery_frames = r.u8();
  return true;
}

// --- SequenceFilter -----------------------------------------------------------------------------

SequenceFilter::Verdict SequenceFilter::check(const FrameHeader& header) {
  const auto type = static_cast<std::uint8_t>(header.type);
  if (!isMessageType(type)) return Verdict::kStale;
  Verdict verdict = Verdict::kFresh;
  if (!in_session_ || header.boot_id != boot_id_) {
    reset();
    in_session_ = true;
    boot_id_ = header.boot_id;
    verdict = Verdict::kNewBoot;
  } else if (seen_[type]) {
    // RFC 1982 serial-number arithmetic on 16 bits: newer iff the forward distance is in
    // (0, 2^15). Distance 0 is a duplicate; 2^15 is ambiguous and refused.
    const auto forward = static_cast<std::uint16_t>(header.sequence - last_sequence_[type]);
    if (forward == 0 || forward >= 0x8000) return Verdict::kStale;
  }
  seen_[type] = true;
  last_sequence_[type] = header.sequence;
  return verdict;
}

void SequenceFilter::reset() {
  in_session_ = false;
  boot_id_ = 0;
  for (std::size_t i = 0; i < kSlots; ++i) {
    last_sequence_[i] = 0;
    seen_[i] = false;
  }
}

}  // namespace doggy::fw
