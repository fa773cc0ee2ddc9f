#pragma once
// Random link messages for the link suites (test_link_messages, test_link_corruption) and the
// fuzzer's seed generator: every field drawn from a seeded generator, floats including the
// values a codec could get wrong (NaN with payloads, signalling NaN, ±Inf, −0, subnormals).
// Standard library and firmware headers only (the fuzz build has no GoogleTest).
#include <cstdint>
#include <cstring>

#include "doggy/fw/firmware_config.hpp"
#include "doggy/fw/link_messages.hpp"
#include "doggy/fw/messages.hpp"

namespace doggy::test {

/// SplitMix64 (Steele, Lea & Flood 2014): tiny, fast and fully determined by its seed, so a
/// message can be regenerated from (seed, index) instead of being stored.
class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  std::uint32_t u32() { return static_cast<std::uint32_t>(next() >> 32); }
  std::uint8_t u8() { return static_cast<std::uint8_t>(next() >> 56); }
  /// Uniform in [0, n) (n > 0; the modulo bias is irrelevant here).
  std::uint32_t below(std::uint32_t n) { return u32() % n; }
  /// True with probability `one_in`⁻¹.
  bool oneIn(std::uint32_t one_in) { return below(one_in) == 0; }

 private:
  std::uint64_t state_;
};

inline float floatFromBits(std::uint32_t bits) {
  float value;
  std::memcpy(&value, &bits, sizeof value);
  return value;
}
inline std::uint32_t bitsOf(float value) {
  std::uint32_t bits;
  std::memcpy(&bits, &value, sizeof bits);
  return bits;
}

/// Mostly ordinary values in ±100; one in 8 a special or an arbitrary bit pattern.
inline float randomFloat(SplitMix64& random) {
  static constexpr std::uint32_t kSpecial[] = {
      0x7FC00000U,  // quiet NaN
      0xFFC00001U,  // negative quiet NaN with a payload
      0x7F800001U,  // signalling NaN
      0x7F800000U,  // +Inf
      0xFF800000U,  // −Inf
      0x80000000U,  // −0
      0x00000001U,  // the smallest subnormal
      0x7F7FFFFFU,  // the largest finite
  };
  switch (random.below(16)) {
    case 0: return floatFromBits(kSpecial[random.below(sizeof kSpecial / sizeof kSpecial[0])]);
    case 1: return floatFromBits(random.u32());
    default: return (static_cast<float>(random.u32() >> 8) / 8388608.0F - 1.0F) * 100.0F;
  }
}

template <std::size_t N>
void randomFloats(SplitMix64& random, float (&values)[N]) {
  for (float& value : values) value = randomFloat(random);
}
template <std::size_t R, std::size_t C>
void randomFloats(SplitMix64& random, float (&values)[R][C]) {
  for (auto& row : values) randomFloats(random, row);
}

inline fw::Mode randomMode(SplitMix64& random) { return static_cast<fw::Mode>(random.below(3)); }

inline fw::GainsMessage randomGains(SplitMix64& random, std::uint8_t count) {
  fw::GainsMessage m;
  m.first_sample = random.u32();
  m.count = count;
  for (fw::GainStep& step : m.steps) {
    randomFloats(random, step.u_ff_Nm);
    randomFloats(random, step.gain);
    randomFloats(random, step.x_ref);
  }
  return m;
}
inline fw::GainsMessage randomGains(SplitMix64& random) {
  return randomGains(random, static_cast<std::uint8_t>(random.below(fw::kMaxGainStepsPerFrame + 1)));
}

inline fw::ModeMessage randomModeMessage(SplitMix64& random) {
  fw::ModeMessage m;
  m.requested = randomMode(random);
  return m;
}

inline fw::HeartbeatMessage randomHeartbeat(SplitMix64& random) {
  fw::HeartbeatMessage m;
  m.sample = random.u32();
  return m;
}

inline fw::SensorsMessage randomSensors(SplitMix64& random) {
  fw::SensorsMessage m;
  m.sample = random.u32();
  for (std::int32_t& counts : m.encoder_counts) counts = static_cast<std::int32_t>(random.u32());
  randomFloats(random, m.body_gyro_rad_per_s);
  randomFloats(random, m.head_gyro_rad_per_s);
  return m;
}

inline fw::ActuationMessage randomActuation(SplitMix64& random) {
  fw::ActuationMessage m;
  m.sample = random.u32();
  randomFloats(random, m.torque_command_Nm);
  randomFloats(random, m.pwm);
  m.brake_duty = randomFloat(random);
  m.mode = randomMode(random);
  m.step_instructions = random.u32();
  return m;
}

inline fw::FirmwareCounters randomCounters(SplitMix64& random) {
  fw::FirmwareCounters c;
  c.frames_accepted = random.u32();
  for (std::uint32_t& r : c.frames_rejected) r = random.u32();
  c.messages_rejected = random.u32();
  c.gain_steps_accepted = random.u32();
  c.gain_steps_stale = random.u32();
  c.fallbacks = random.u32();
  c.current_limit_activations = random.u32();
  c.clamp_activations = random.u32();
  c.measurements_gated = random.u32();
  c.estimator_resets = random.u32();
  c.joint_range_activations = random.u32();
  return c;
}

inline fw::StateMessage randomState(SplitMix64& random) {
  fw::StateMessage m;
  m.sample = random.u32();
  m.mode = randomMode(random);
  m.fallback_reason = static_cast<fw::FallbackReason>(random.below(7));
  m.schedule_end_sample = random.u32();
  randomFloats(random, m.x_estimate);
  randomFloats(random, m.pwm);
  m.brake_duty = randomFloat(random);
  m.counters = randomCounters(random);
  return m;
}

inline fw::FirmwareConfig randomConfig(SplitMix64& random) {
  fw::FirmwareConfig c;
  c.sample_time_s = randomFloat(random);
  c.encoder_resolution_rad = randomFloat(random);
  c.supply_voltage_V = randomFloat(random);
  c.resistance_ohm = randomFloat(random);
  c.current_limit_A = randomFloat(random);
  c.back_emf_pwm_s_per_rad = randomFloat(random);
  c.brake_resistance_ohm = randomFloat(random);
  fw::EstimatorConfig& e = c.estimator;
  randomFloats(random, e.link_inertia_inverse_per_kgm2);
  randomFloats(random, e.stiffness_Nm_per_rad);
  randomFloats(random, e.damping_Nms_per_rad);
  randomFloats(random, e.body_gyro_mounting);
  randomFloats(random, e.head_gyro_mounting);
  randomFloats(random, e.body_gyro_bias_rad_per_s);
  randomFloats(random, e.head_gyro_bias_rad_per_s);
  randomFloats(random, e.process_noise_std);
  randomFloats(random, e.initial_std);
  e.encoder_noise_std_rad = randomFloat(random);
  e.body_gyro_noise_std_rad_per_s = randomFloat(random);
  e.head_gyro_noise_std_rad_per_s = randomFloat(random);
  e.gate_sigma = randomFloat(random);
  e.max_variance = randomFloat(random);
  randomFloats(random, c.fallback_gain);
  randomFloats(random, c.rest_state);
  c.bumpless_decay_per_sample = randomFloat(random);
  randomFloats(random, c.joint_range.lower_limit_rad);
  randomFloats(random, c.joint_range.upper_limit_rad);
  randomFloats(random, c.joint_range.margin_rad);
  randomFloats(random, c.joint_range.brake_deceleration_rad_per_s2);
  c.link_timeout_samples = random.u32();
  c.recovery_frames = random.u8();
  return c;
}

/// The payload of a random message of `type` (message drawn from `random`) into `out`
/// (capacity at least kGainsMaxPayloadSize); returns its size.
inline std::size_t randomPayload(SplitMix64& random, fw::MessageType type, std::uint8_t* out, std::size_t capacity) {
  switch (type) {
    case fw::MessageType::kState: return fw::encodePayload(randomState(random), out, capacity);
    case fw::MessageType::kGains: return fw::encodePayload(randomGains(random), out, capacity);
    case fw::MessageType::kMode: return fw::encodePayload(randomModeMessage(random), out, capacity);
    case fw::MessageType::kHeartbeat: return fw::encodePayload(randomHeartbeat(random), out, capacity);
    case fw::MessageType::kSensors: return fw::encodePayload(randomSensors(random), out, capacity);
    case fw::MessageType::kActuation: return fw::encodePayload(randomActuation(random), out, capacity);
    case fw::MessageType::kConfig: return fw::encodePayload(randomConfig(random), out, capacity);
  }
  return 0;
}

}  // namespace doggy::test
