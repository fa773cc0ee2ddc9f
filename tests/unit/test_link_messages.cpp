// The link's message layer (firmware/core/include/doggy/fw/link_messages.hpp): every payload
// round-trips bit for bit (NaN payloads and infinities included), malformed payloads are refused
// and leave the output untouched, the byte layout matches docs/link-protocol.md (pinned bytes
// and a field-offset table per type), the sequence filter's serial-number rules, and the link
// budget the docs quote, computed from the encoder itself.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <algorithm>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include "doggy/fw/link_frame.hpp"
#include "doggy/fw/link_messages.hpp"
#include "support/link_random.hpp"

namespace {

using namespace doggy::fw;
using doggy::test::bitsOf;
using doggy::test::floatFromBits;
using doggy::test::SplitMix64;
using Bytes = std::vector<std::uint8_t>;

constexpr std::size_t kFirmwarePayload = 2048;  // Firmware::kMaxPayload: the MCU's decoder

template <class Message>
Bytes encoded(const Message& message) {
  Bytes out(MessageTraits<Message>::kMaxPayloadSize + 16);
  const std::size_t n = encodePayload(message, out.data(), out.size());
  out.resize(n);
  return out;
}

// Bitwise comparisons, field by field (padding excluded): NaN == NaN when its bits are equal.
template <class T>
bool sameBits(const T& a, const T& b) {
  return std::memcmp(&a, &b, sizeof(T)) == 0;
}
bool sameContent(const GainsMessage& a, const GainsMessage& b) {
  if (a.first_sample != b.first_sample || a.count != b.count) return false;
  for (std::size_t i = 0; i < a.count; ++i) {
    if (!sameBits(a.steps[i], b.steps[i])) return false;  // 51 floats, no padding
  }
  return true;
}
bool sameContent(const ModeMessage& a, const ModeMessage& b) { return a.requested == b.requested; }
bool sameContent(const HeartbeatMessage& a, const HeartbeatMessage& b) { return a.sample == b.sample; }
bool sameContent(const SensorsMessage& a, const SensorsMessage& b) {
  return sameBits(a, b);  // all 4-byte fields: no padding
}
bool sameContent(const ActuationMessage& a, const ActuationMessage& b) {
  return a.sample == b.sample && sameBits(a.torque_command_Nm, b.torque_command_Nm) && sameBits(a.pwm, b.pwm) &&
         bitsOf(a.brake_duty) == bitsOf(b.brake_duty) && a.mode == b.mode &&
         a.step_instructions == b.step_instructions;
}
bool sameContent(const StateMessage& a, const StateMessage& b) {
  return a.sample == b.sample && a.mode == b.mode && a.fallback_reason == b.fallback_reason &&
         a.schedule_end_sample == b.schedule_end_sample && sameBits(a.x_estimate, b.x_estimate) &&
         sameBits(a.pwm, b.pwm) && bitsOf(a.brake_duty) == bitsOf(b.brake_duty) && sameBits(a.counters, b.counters);
}
bool sameContent(const FirmwareConfig& a, const FirmwareConfig& b) {
  return bitsOf(a.sample_time_s) == bitsOf(b.sample_time_s) &&
         bitsOf(a.encoder_resolution_rad) == bitsOf(b.encoder_resolution_rad) &&
         bitsOf(a.supply_voltage_V) == bitsOf(b.supply_voltage_V) && bitsOf(a.resistance_ohm) == bitsOf(b.resistance_ohm) &&
         bitsOf(a.current_limit_A) == bitsOf(b.current_limit_A) &&
         bitsOf(a.back_emf_pwm_s_per_rad) == bitsOf(b.back_emf_pwm_s_per_rad) &&
         bitsOf(a.brake_resistance_ohm) == bitsOf(b.brake_resistance_ohm) &&
         sameBits(a.estimator, b.estimator) &&  // all floats: no padding
         sameBits(a.fallback_gain, b.fallback_gain) && sameBits(a.rest_state, b.rest_state) &&
         bitsOf(a.bumpless_decay_per_sample) == bitsOf(b.bumpless_decay_per_sample) &&
         sameBits(a.joint_range, b.joint_range) &&  // all floats: no padding
         a.link_timeout_samples == b.link_timeout_samples && a.recovery_frames == b.recovery_frames;
}

template <class Message>
void expectRoundTrip(const Message& message, std::size_t expected_size, int trial) {
  const Bytes payload = encoded(message);
  ASSERT_EQ(payload.size(), expected_size) << "trial " << trial;
  Message decoded{};
  ASSERT_TRUE(decodePayload(payload.data(), payload.size(), decoded)) << "trial " << trial;
  EXPECT_TRUE(sameContent(message, decoded)) << "trial " << trial;
  // The exact capacity suffices; one byte less does not.
  Bytes exact(expected_size);
  EXPECT_EQ(encodePayload(message, exact.data(), exact.size()), expected_size);
  EXPECT_EQ(exact, payload);
  if (expected_size > 0) {
    EXPECT_EQ(encodePayload(message, exact.data(), expected_size - 1), 0u);
  }
}

TEST(LinkMessages, EveryTypeRoundTripsBitExactly) {
  SplitMix64 random(20240601);
  int non_finite = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const GainsMessage gains = doggy::test::randomGains(random);
    expectRoundTrip(gains, gainsPayloadSize(gains.count), trial);
    expectRoundTrip(doggy::test::randomModeMessage(random), kModePayloadSize, trial);
    expectRoundTrip(doggy::test::randomHeartbeat(random), kHeartbeatPayloadSize, trial);
    expectRoundTrip(doggy::test::randomSensors(random), kSensorsPayloadSize, trial);
    expectRoundTrip(doggy::test::randomActuation(random), kActuationPayloadSize, trial);
    const StateMessage state = doggy::test::randomState(random);
    expectRoundTrip(state, kStatePayloadSize, trial);
    expectRoundTrip(doggy::test::randomConfig(random), kConfigPayloadSize, trial);
    for (const float x : state.x_estimate) non_finite += (bitsOf(x) & 0x7F800000U) == 0x7F800000U ? 1 : 0;
  }
  EXPECT_GT(non_finite, 50);  // the round trips above did carry NaN and Inf

  // Every count of GAINS, the empty one included.
  for (std::uint8_t count = 0; count <= kMaxGainStepsPerFrame; ++count) {
    expectRoundTrip(doggy::test::randomGains(random, count), gainsPayloadSize(count), count);
  }
  // A signalling NaN and a NaN payload arrive as sent: the decoder copies bits, never floats.
  GainsMessage nan{};
  nan.count = 1;
  nan.steps[0].gain[2][7] = floatFromBits(0x7F800001U);
  nan.steps[0].x_ref[11] = floatFromBits(0xFFC0BEEFU);
  GainsMessage back{};
  const Bytes payload = encoded(nan);
  ASSERT_TRUE(decodePayload(payload.data(), payload.size(), back));
  EXPECT_EQ(bitsOf(back.steps[0].gain[2][7]), 0x7F800001U);
  EXPECT_EQ(bitsOf(back.steps[0].x_ref[11]), 0xFFC0BEEFU);
}

TEST(LinkMessages, PayloadSizesAreTheDocumentedOnes) {
  EXPECT_EQ(kGainStepPayloadSize, 204u);
  EXPECT_EQ(gainsPayloadSize(0), 5u);
  EXPECT_EQ(kGainsMaxPayloadSize, 2045u);
  EXPECT_LE(kGainsMaxPayloadSize, kFirmwarePayload);  // a full GAINS fits the firmware's decoder
  EXPECT_EQ(kModePayloadSize, 1u);
  EXPECT_EQ(kHeartbeatPayloadSize, 4u);
  EXPECT_EQ(kSensorsPayloadSize, 40u);
  EXPECT_EQ(kActuationPayloadSize, 37u);
  EXPECT_EQ(kStatePayloadSize, 158u);
  EXPECT_EQ(kEstimatorConfigPayloadSize, 384u);
  EXPECT_EQ(kJointRangeGuardConfigPayloadSize, 48u);
  EXPECT_EQ(kConfigPayloadSize, 661u);
  EXPECT_LE(kConfigPayloadSize, kFirmwarePayload);
}

// --- the byte layout ---------------------------------------------------------------------------

TEST(LinkMessages, ActuationBytesMatchAHandEncoding) {
  ActuationMessage m;
  m.sample = 0x04030201U;
  m.torque_command_Nm[0] = 1.0F;   // 0x3F800000
  m.torque_command_Nm[1] = -2.0F;  // 0xC0000000
  m.torque_command_Nm[2] = 0.5F;   // 0x3F000000
  m.pwm[0] = 0.25F;                // 0x3E800000
  m.pwm[1] = -1.0F;                // 0xBF800000
  m.pwm[2] = 0.75F;                // 0x3F400000
  m.brake_duty = 1.5F;             // 0x3FC00000
  m.mode = Mode::kFallback;
  m.step_instructions = 0x0A0B0C0DU;
  const Bytes expected = {
      0x01, 0x02, 0x03, 0x04,                                      // sample, little-endian
      0x00, 0x00, 0x80, 0x3F, 0x00, 0x00, 0x00, 0xC0, 0x00, 0x00, 0x00, 0x3F,  // torque_command_Nm
      0x00, 0x00, 0x80, 0x3E, 0x00, 0x00, 0x80, 0xBF, 0x00, 0x00, 0x40, 0x3F,  // pwm
      0x00, 0x00, 0xC0, 0x3F,                                      // brake_duty
      0x02,                                                        // mode: fallback
      0x0D, 0x0C, 0x0B, 0x0A,                                      // step_instructions
  };
  EXPECT_EQ(encoded(m), expected);
}

TEST(LinkMessages, SmallMessagesAndTheGainsHeaderMatchHandEncodings) {
  ModeMessage mode;
  mode.requested = Mode::kSchedule;
  EXPECT_EQ(encoded(mode), (Bytes{0x01}));
  HeartbeatMessage heartbeat;
  heartbeat.sample = 0xA1B2C3D4U;
  EXPECT_EQ(encoded(heartbeat), (Bytes{0xD4, 0xC3, 0xB2, 0xA1}));
  GainsMessage gains{};
  gains.first_sample = 1000;  // 0x000003E8
  gains.count = 2;
  gains.steps[0].u_ff_Nm[0] = 2.0F;     // 0x40000000, bytes 5..8
  gains.steps[0].gain[0][1] = -0.5F;    // 0xBF000000, gain row 0 column 1: bytes 5 + 12 + 4
  gains.steps[1].x_ref[11] = 1.0F;      // 0x3F800000, the last 4 bytes
  const Bytes b = encoded(gains);
  ASSERT_EQ(b.size(), 5u + 2u * 204u);
  EXPECT_EQ((Bytes(b.begin(), b.begin() + 9)), (Bytes{0xE8, 0x03, 0x00, 0x00, 0x02, 0x00, 0x00, 0x00, 0x40}));
  EXPECT_EQ((Bytes(b.begin() + 21, b.begin() + 25)), (Bytes{0x00, 0x00, 0x00, 0xBF}));
  EXPECT_EQ((Bytes(b.end() - 4, b.end())), (Bytes{0x00, 0x00, 0x80, 0x3F}));
}

// A field's place in the payload, found by changing only that field: the bytes that change must
// be exactly [offset, offset + size). The tables are docs/link-protocol.md's, row by row.
struct FieldPlace {
  const char* name;
  std::size_t offset;
  std::size_t size;
};

template <class Message>
using FieldChange = std::function<void(Message&)>;

// `fields` in payload order; a field without a change function is pinned by a hand encoding
// instead (it changes the payload's size) and only counted for the coverage check.
template <class Message>
void expectLayout(const Message& base, const std::vector<std::pair<FieldPlace, FieldChange<Message>>>& fields,
                  std::size_t payload_size) {
  const Bytes reference = encoded(base);
  ASSERT_EQ(reference.size(), payload_size);
  std::size_t covered = 0;
  for (const auto& [place, change] : fields) {
    EXPECT_EQ(place.offset, covered) << place.name << " does not follow the previous field";
    covered = place.offset + place.size;
    if (!change) continue;
    Message changed = base;
    change(changed);
    const Bytes b = encoded(changed);
    ASSERT_EQ(b.size(), payload_size) << place.name;
    std::size_t first = b.size(), last = 0;
    for (std::size_t i = 0; i < b.size(); ++i) {
      if (b[i] != reference[i]) {
        first = std::min(first, i);
        last = i;
      }
    }
    EXPECT_EQ(first, place.offset) << place.name;
    EXPECT_EQ(last + 1, place.offset + place.size) << place.name;
  }
  EXPECT_EQ(covered, payload_size) << "the fields do not cover the payload";
}

// Sets every float of an array to a value none of whose bytes is zero.
template <std::size_t N>
void mark(float (&values)[N]) {
  for (float& v : values) v = -1.1F;  // 0xBF8CCCCD
}
template <std::size_t R, std::size_t C>
void mark(float (&values)[R][C]) {
  for (auto& row : values) mark(row);
}
void mark(float& value) { value = -1.1F; }
void mark(std::uint32_t& value) { value = 0x11223344U; }

TEST(LinkMessages, FieldOffsetsMatchTheDocumentedTables) {
  using S = StateMessage;
  expectLayout<S>(
      S{}, {
          {{"sample", 0, 4}, [](S& m) { mark(m.sample); }},
          {{"mode", 4, 1}, [](S& m) { m.mode = Mode::kFallback; }},
          {{"fallback_reason", 5, 1}, [](S& m) { m.fallback_reason = FallbackReason::kJointRange; }},
          {{"schedule_end_sample", 6, 4}, [](S& m) { mark(m.schedule_end_sample); }},
          {{"x_estimate", 10, 64}, [](S& m) { mark(m.x_estimate); }},
          {{"pwm", 74, 12}, [](S& m) { mark(m.pwm); }},
          {{"brake_duty", 86, 4}, [](S& m) { mark(m.brake_duty); }},
          {{"counters.frames_accepted", 90, 4}, [](S& m) { mark(m.counters.frames_accepted); }},
          {{"counters.frames_rejected", 94, 28}, [](S& m) { for (auto& r : m.counters.frames_rejected) mark(r); }},
          {{"counters.messages_rejected", 122, 4}, [](S& m) { mark(m.counters.messages_rejected); }},
          {{"counters.gain_steps_accepted", 126, 4}, [](S& m) { mark(m.counters.gain_steps_accepted); }},
          {{"counters.gain_steps_stale", 130, 4}, [](S& m) { mark(m.counters.gain_steps_stale); }},
          {{"counters.fallbacks", 134, 4}, [](S& m) { mark(m.counters.fallbacks); }},
          {{"counters.current_limit_activations", 138, 4}, [](S& m) { mark(m.counters.current_limit_activations); }},
          {{"counters.clamp_activations", 142, 4}, [](S& m) { mark(m.counters.clamp_activations); }},
          {{"counters.measurements_gated", 146, 4}, [](S& m) { mark(m.counters.measurements_gated); }},
          {{"counters.estimator_resets", 150, 4}, [](S& m) { mark(m.counters.estimator_resets); }},
          {{"counters.joint_range_activations", 154, 4}, [](S& m) { mark(m.counters.joint_range_activations); }},
      },
      kStatePayloadSize);

  using G = GainsMessage;  // two steps: step i starts at 5 + 204 i
  G two{};
  two.count = 2;
  expectLayout<G>(
      two, {
          {{"first_sample", 0, 4}, [](G& m) { mark(m.first_sample); }},
          {{"count", 4, 1}, nullptr},  // pinned in SmallMessagesAndTheGainsHeaderMatchHandEncodings
          {{"steps[0].u_ff_Nm", 5, 12}, [](G& m) { mark(m.steps[0].u_ff_Nm); }},
          {{"steps[0].gain", 17, 144}, [](G& m) { mark(m.steps[0].gain); }},
          {{"steps[0].x_ref", 161, 48}, [](G& m) { mark(m.steps[0].x_ref); }},
          {{"steps[1].u_ff_Nm", 209, 12}, [](G& m) { mark(m.steps[1].u_ff_Nm); }},
          {{"steps[1].gain", 221, 144}, [](G& m) { mark(m.steps[1].gain); }},
          {{"steps[1].x_ref", 365, 48}, [](G& m) { mark(m.steps[1].x_ref); }},
      },
      gainsPayloadSize(2));

  using Se = SensorsMessage;
  expectLayout<Se>(
      Se{}, {
          {{"sample", 0, 4}, [](Se& m) { mark(m.sample); }},
          {{"encoder_counts", 4, 12}, [](Se& m) { for (auto& c : m.encoder_counts) c = -2; }},
          {{"body_gyro_rad_per_s", 16, 12}, [](Se& m) { mark(m.body_gyro_rad_per_s); }},
          {{"head_gyro_rad_per_s", 28, 12}, [](Se& m) { mark(m.head_gyro_rad_per_s); }},
      },
      kSensorsPayloadSize);

  using A = ActuationMessage;
  expectLayout<A>(
      A{}, {
          {{"sample", 0, 4}, [](A& m) { mark(m.sample); }},
          {{"torque_command_Nm", 4, 12}, [](A& m) { mark(m.torque_command_Nm); }},
          {{"pwm", 16, 12}, [](A& m) { mark(m.pwm); }},
          {{"brake_duty", 28, 4}, [](A& m) { mark(m.brake_duty); }},
          {{"mode", 32, 1}, [](A& m) { m.mode = Mode::kSchedule; }},
          {{"step_instructions", 33, 4}, [](A& m) { mark(m.step_instructions); }},
      },
      kActuationPayloadSize);

  using C = FirmwareConfig;
  expectLayout<C>(
      C{}, {
          {{"sample_time_s", 0, 4}, [](C& m) { mark(m.sample_time_s); }},
          {{"encoder_resolution_rad", 4, 4}, [](C& m) { mark(m.encoder_resolution_rad); }},
          {{"supply_voltage_V", 8, 4}, [](C& m) { mark(m.supply_voltage_V); }},
          {{"resistance_ohm", 12, 4}, [](C& m) { mark(m.resistance_ohm); }},
          {{"current_limit_A", 16, 4}, [](C& m) { mark(m.current_limit_A); }},
          {{"back_emf_pwm_s_per_rad", 20, 4}, [](C& m) { mark(m.back_emf_pwm_s_per_rad); }},
          {{"brake_resistance_ohm", 24, 4}, [](C& m) { mark(m.brake_resistance_ohm); }},
          {{"estimator.link_inertia_inverse_per_kgm2", 28, 100}, [](C& m) { mark(m.estimator.link_inertia_inverse_per_kgm2); }},
          {{"estimator.stiffness_Nm_per_rad", 128, 20}, [](C& m) { mark(m.estimator.stiffness_Nm_per_rad); }},
          {{"estimator.damping_Nms_per_rad", 148, 20}, [](C& m) { mark(m.estimator.damping_Nms_per_rad); }},
          {{"estimator.body_gyro_mounting", 168, 36}, [](C& m) { mark(m.estimator.body_gyro_mounting); }},
          {{"estimator.head_gyro_mounting", 204, 36}, [](C& m) { mark(m.estimator.head_gyro_mounting); }},
          {{"estimator.body_gyro_bias_rad_per_s", 240, 12}, [](C& m) { mark(m.estimator.body_gyro_bias_rad_per_s); }},
          {{"estimator.head_gyro_bias_rad_per_s", 252, 12}, [](C& m) { mark(m.estimator.head_gyro_bias_rad_per_s); }},
          {{"estimator.process_noise_std", 264, 64}, [](C& m) { mark(m.estimator.process_noise_std); }},
          {{"estimator.initial_std", 328, 64}, [](C& m) { mark(m.estimator.initial_std); }},
          {{"estimator.encoder_noise_std_rad", 392, 4}, [](C& m) { mark(m.estimator.encoder_noise_std_rad); }},
          {{"estimator.body_gyro_noise_std_rad_per_s", 396, 4}, [](C& m) { mark(m.estimator.body_gyro_noise_std_rad_per_s); }},
          {{"estimator.head_gyro_noise_std_rad_per_s", 400, 4}, [](C& m) { mark(m.estimator.head_gyro_noise_std_rad_per_s); }},
          {{"estimator.gate_sigma", 404, 4}, [](C& m) { mark(m.estimator.gate_sigma); }},
          {{"estimator.max_variance", 408, 4}, [](C& m) { mark(m.estimator.max_variance); }},
          {{"fallback_gain", 412, 144}, [](C& m) { mark(m.fallback_gain); }},
          {{"rest_state", 556, 48}, [](C& m) { mark(m.rest_state); }},
          {{"bumpless_decay_per_sample", 604, 4}, [](C& m) { mark(m.bumpless_decay_per_sample); }},
          {{"joint_range.lower_limit_rad", 608, 12}, [](C& m) { mark(m.joint_range.lower_limit_rad); }},
          {{"joint_range.upper_limit_rad", 620, 12}, [](C& m) { mark(m.joint_range.upper_limit_rad); }},
          {{"joint_range.margin_rad", 632, 12}, [](C& m) { mark(m.joint_range.margin_rad); }},
          {{"joint_range.brake_deceleration_rad_per_s2", 644, 12},
           [](C& m) { mark(m.joint_range.brake_deceleration_rad_per_s2); }},
          {{"link_timeout_samples", 656, 4}, [](C& m) { mark(m.link_timeout_samples); }},
          {{"recovery_frames", 660, 1}, [](C& m) { m.recovery_frames = 3; }},
      },
      kConfigPayloadSize);
}

// --- refusals ----------------------------------------------------------------------------------

template <class Message>
void expectRefusedAndUntouched(const Bytes& payload, const char* what) {
  Message out = {};
  std::memset(static_cast<void*>(&out), 0xA5, sizeof out);  // a sentinel pattern
  Message sentinel = {};
  std::memset(static_cast<void*>(&sentinel), 0xA5, sizeof sentinel);
  EXPECT_FALSE(decodePayload(payload.data(), payload.size(), out)) << what;
  EXPECT_EQ(std::memcmp(&out, &sentinel, sizeof out), 0) << what << ": the output was written";
}

TEST(LinkMessages, WrongSizesCountsAndEnumValuesAreRefused) {
  SplitMix64 random(7);
  // Every type: one byte short, one byte long, empty.
  const auto sizes = [&](auto message, const char* name) {
    using Message = decltype(message);
    const Bytes good = encoded(message);
    Bytes shorter(good.begin(), good.end() - 1), longer = good;
    longer.push_back(0);
    expectRefusedAndUntouched<Message>(shorter, name);
    expectRefusedAndUntouched<Message>(longer, name);
    expectRefusedAndUntouched<Message>({}, name);
    Message out{};
    EXPECT_FALSE(decodePayload(nullptr, good.size(), out)) << name;
  };
  sizes(doggy::test::randomGains(random, 3), "gains");
  sizes(doggy::test::randomModeMessage(random), "mode");
  sizes(doggy::test::randomHeartbeat(random), "heartbeat");
  sizes(doggy::test::randomSensors(random), "sensors");
  sizes(doggy::test::randomActuation(random), "actuation");
  sizes(doggy::test::randomState(random), "state");
  sizes(doggy::test::randomConfig(random), "config");

  // GAINS: a count above 2·N_up, with a size to match or not; a count disagreeing with the size.
  Bytes gains = encoded(doggy::test::randomGains(random, kMaxGainStepsPerFrame));
  Bytes eleven = gains;
  eleven[4] = kMaxGainStepsPerFrame + 1;
  eleven.resize(gainsPayloadSize(kMaxGainStepsPerFrame + 1), 0x3F);
  expectRefusedAndUntouched<GainsMessage>(eleven, "count 11");
  Bytes huge = gains;
  huge[4] = 255;
  expectRefusedAndUntouched<GainsMessage>(huge, "count 255");
  Bytes disagreeing = gains;
  disagreeing[4] = 9;
  expectRefusedAndUntouched<GainsMessage>(disagreeing, "count 9 in a 10-step payload");
  GainsMessage too_many = doggy::test::randomGains(random, 3);
  too_many.count = kMaxGainStepsPerFrame + 1;
  Bytes out(4096);
  EXPECT_EQ(encodePayload(too_many, out.data(), out.size()), 0u);  // never encoded either

  // Enums: the first value past the last, and 255.
  for (const std::uint8_t bad : {std::uint8_t{3}, std::uint8_t{255}}) {
    expectRefusedAndUntouched<ModeMessage>({bad}, "mode value");
    Bytes actuation = encoded(doggy::test::randomActuation(random));
    actuation[32] = bad;
    expectRefusedAndUntouched<ActuationMessage>(actuation, "actuation mode");
    Bytes state = encoded(doggy::test::randomState(random));
    state[4] = bad;
    expectRefusedAndUntouched<StateMessage>(state, "state mode");
  }
  for (const std::uint8_t bad : {std::uint8_t{7}, std::uint8_t{255}}) {
    Bytes state = encoded(doggy::test::randomState(random));
    state[5] = bad;
    expectRefusedAndUntouched<StateMessage>(state, "fallback reason");
  }
  // The encoder refuses what the decoder would.
  ModeMessage bad_mode;
  bad_mode.requested = static_cast<Mode>(3);
  EXPECT_EQ(encodePayload(bad_mode, out.data(), out.size()), 0u);
  StateMessage bad_reason = doggy::test::randomState(random);
  bad_reason.fallback_reason = static_cast<FallbackReason>(7);
  EXPECT_EQ(encodePayload(bad_reason, out.data(), out.size()), 0u);
  ActuationMessage bad_actuation = doggy::test::randomActuation(random);
  bad_actuation.mode = static_cast<Mode>(200);
  EXPECT_EQ(encodePayload(bad_actuation, out.data(), out.size()), 0u);
  // The last valid values pass.
  EXPECT_TRUE(isMode(2));
  EXPECT_FALSE(isMode(3));
  EXPECT_TRUE(isFallbackReason(6));
  EXPECT_FALSE(isFallbackReason(7));
}

// --- frames of messages ------------------------------------------------------------------------

TEST(LinkMessages, MessageFramesRoundTripThroughTheFirmwaresDecoder) {
  SplitMix64 random(99);
  const GainsMessage gains = doggy::test::randomGains(random, kMaxGainStepsPerFrame);
  Bytes wire(maxEncodedFrameSize(kGainsMaxPayloadSize));
  const std::size_t n = encodeMessageFrame<kFirmwarePayload>(MessageType::kGains, 65535, 0xC0FFEE01U, gains,
                                                             wire.data(), wire.size());
  ASSERT_GT(n, 0u);
  wire.resize(n);
  FrameDecoder<kFirmwarePayload> decoder;
  std::size_t frames = 0;
  for (const std::uint8_t b : wire) {
    if (decoder.push(b) != FrameDecoder<kFirmwarePayload>::Result::kFrame) continue;
    ++frames;
    EXPECT_EQ(decoder.header().type, MessageType::kGains);
    EXPECT_EQ(decoder.header().sequence, 65535);
    EXPECT_EQ(decoder.header().boot_id, 0xC0FFEE01U);
    GainsMessage back{};
    ASSERT_TRUE(decodePayload(decoder.payload(), decoder.payloadSize(), back));
    EXPECT_TRUE(sameContent(gains, back));
  }
  EXPECT_EQ(frames, 1u);
  // The type must be the message's; the payload must fit kMaxPayload; the buffer the frame.
  Bytes out(4096);
  EXPECT_EQ(encodeMessageFrame<kFirmwarePayload>(MessageType::kState, 1, 2, gains, out.data(), out.size()), 0u);
  EXPECT_EQ(encodeMessageFrame<1024>(MessageType::kGains, 1, 2, gains, out.data(), out.size()), 0u);
  EXPECT_EQ(encodeMessageFrame<kFirmwarePayload>(MessageType::kGains, 1, 2, gains, out.data(), 100), 0u);
  // It frames exactly what encodePayload + encodeFrame frame.
  const StateMessage state = doggy::test::randomState(random);
  Bytes via_message(maxEncodedFrameSize(kStatePayloadSize)), via_payload(via_message.size());
  const std::size_t a =
      encodeMessageFrame<256>(MessageType::kState, 7, 9, state, via_message.data(), via_message.size());
  const Bytes payload = encoded(state);
  const std::size_t b = encodeFrame<256>(FrameHeader{MessageType::kState, 7, 9}, payload.data(), payload.size(),
                                         via_payload.data(), via_payload.size());
  ASSERT_GT(a, 0u);
  EXPECT_EQ(a, b);
  EXPECT_EQ(via_message, via_payload);
}

// --- the sequence filter -----------------------------------------------------------------------

FrameHeader header(MessageType type, std::uint16_t sequence, std::uint32_t boot_id = 0x5EED0001U) {
  return FrameHeader{type, sequence, boot_id};
}
using Verdict = SequenceFilter::Verdict;

TEST(SequenceFilter, AcceptsNewerRefusesDuplicatesAndOlderPerType) {
  SequenceFilter filter;
  EXPECT_EQ(filter.check(header(MessageType::kGains, 100)), Verdict::kNewBoot);  // first contact
  EXPECT_EQ(filter.check(header(MessageType::kGains, 101)), Verdict::kFresh);
  EXPECT_EQ(filter.check(header(MessageType::kGains, 101)), Verdict::kStale);  // duplicate
  EXPECT_EQ(filter.check(header(MessageType::kGains, 100)), Verdict::kStale);  // replay
  EXPECT_EQ(filter.check(header(MessageType::kGains, 50)), Verdict::kStale);   // older
  EXPECT_EQ(filter.check(header(MessageType::kGains, 110)), Verdict::kFresh);  // a gap is fine (lost frames)
  EXPECT_EQ(filter.check(header(MessageType::kGains, 105)), Verdict::kStale);  // overtaken
  // Each type has its own counter: another type's numbers neither help nor hurt.
  EXPECT_EQ(filter.check(header(MessageType::kMode, 3)), Verdict::kFresh);  // first of its type
  EXPECT_EQ(filter.check(header(MessageType::kMode, 3)), Verdict::kStale);
  EXPECT_EQ(filter.check(header(MessageType::kHeartbeat, 109)), Verdict::kFresh);
  EXPECT_EQ(filter.check(header(MessageType::kGains, 111)), Verdict::kFresh);
  // A refused frame is not recorded.
  EXPECT_EQ(filter.check(header(MessageType::kGains, 60000)), Verdict::kStale);  // 111 − 60000 mod 2^16 ≥ 2^15
  EXPECT_EQ(filter.check(header(MessageType::kGains, 112)), Verdict::kFresh);
  // An unknown type is refused rather than indexed.
  EXPECT_EQ(filter.check(header(static_cast<MessageType>(0), 1)), Verdict::kStale);
  EXPECT_EQ(filter.check(header(static_cast<MessageType>(8), 1)), Verdict::kStale);
}

TEST(SequenceFilter, WrapsAroundInSerialNumberArithmetic) {
  SequenceFilter filter;
  EXPECT_EQ(filter.check(header(MessageType::kSensors, 65534)), Verdict::kNewBoot);
  EXPECT_EQ(filter.check(header(MessageType::kSensors, 65535)), Verdict::kFresh);
  EXPECT_EQ(filter.check(header(MessageType::kSensors, 0)), Verdict::kFresh);  // 65535 → 0
  EXPECT_EQ(filter.check(header(MessageType::kSensors, 65535)), Verdict::kStale);  // before the wrap: older
  EXPECT_EQ(filter.check(header(MessageType::kSensors, 1)), Verdict::kFresh);
  // The half-range boundary: 2^15 − 1 ahead is newer, 2^15 ahead is ambiguous and refused.
  EXPECT_EQ(filter.check(header(MessageType::kSensors, 1 + 32767)), Verdict::kFresh);
  EXPECT_EQ(filter.check(header(MessageType::kSensors, static_cast<std::uint16_t>(32768 + 32768))), Verdict::kStale);
  EXPECT_EQ(filter.check(header(MessageType::kSensors, 32768 + 32767)), Verdict::kFresh);  // 65535
  EXPECT_EQ(filter.check(header(MessageType::kSensors, 32767 - 1)), Verdict::kFresh);      // wrapped again
}

TEST(SequenceFilter, ANewBootStartsANewSession) {
  SequenceFilter filter;
  EXPECT_EQ(filter.check(header(MessageType::kGains, 5000, 1)), Verdict::kNewBoot);
  EXPECT_EQ(filter.check(header(MessageType::kMode, 7, 1)), Verdict::kFresh);
  // The PC restarted: its counters begin again; the old session's numbers do not hold them back.
  EXPECT_EQ(filter.check(header(MessageType::kGains, 0, 2)), Verdict::kNewBoot);
  EXPECT_EQ(filter.check(header(MessageType::kMode, 0, 2)), Verdict::kFresh);
  EXPECT_EQ(filter.check(header(MessageType::kGains, 0, 2)), Verdict::kStale);
  EXPECT_EQ(filter.check(header(MessageType::kGains, 1, 2)), Verdict::kFresh);
  // The documented limitation: a replay of the old boot's frames is taken as yet another boot.
  EXPECT_EQ(filter.check(header(MessageType::kGains, 5001, 1)), Verdict::kNewBoot);
  // reset() forgets the session: the next frame is a new session, even of the same boot.
  filter.reset();
  EXPECT_EQ(filter.check(header(MessageType::kGains, 5001, 1)), Verdict::kNewBoot);
  EXPECT_EQ(filter.check(header(MessageType::kGains, 5001, 1)), Verdict::kStale);
}

// --- the link budget (docs/link-protocol.md, "Link budget") -------------------------------------

TEST(LinkMessages, LinkBudgetFiguresComeFromTheEncoder) {
  // The worst case of COBS is a frame without zero bytes: values chosen so that no byte of the
  // header, payload or CRC is zero (the CRC is searched over the sequence number).
  const auto worst = [](auto message, std::size_t payload_size) {
    Bytes payload(payload_size);
    EXPECT_EQ(encodePayload(message, payload.data(), payload.size()), payload_size);
    for (std::uint8_t b : payload) EXPECT_NE(b, 0) << "the worst-case payload has a zero byte";
    Bytes wire(maxEncodedFrameSize(payload_size));
    for (std::uint16_t sequence = 0x0101; sequence <= 0x01FF; ++sequence) {  // no zero byte in the header
      const std::size_t n = encodeFrame<kFirmwarePayload>(FrameHeader{MessageTraits<decltype(message)>::kType, sequence,
                                                                      0x01010101U},
                                                          payload.data(), payload.size(), wire.data(), wire.size());
      const std::size_t plain = kFrameHeaderSize + payload_size + kFrameTrailerSize;
      if (n == maxEncodedFrameSize(payload_size)) return n;  // the bound is reached …
      EXPECT_LE(n, maxEncodedFrameSize(payload_size));
      EXPECT_GE(n, plain + 2);  // … and never beaten by more than the full-block code bytes
    }
    ADD_FAILURE() << "no sequence number gave a CRC without zero bytes";
    return std::size_t{0};
  };
  const auto nonzero = [](auto& values) {
    for (auto& v : values) v = -1.1F;  // 0xBF8CCCCD
  };
  GainsMessage gains{};
  gains.first_sample = 0x01010101U;
  gains.count = kMaxGainStepsPerFrame;
  for (GainStep& s : gains.steps) {
    nonzero(s.u_ff_Nm);
    for (auto& row : s.gain) nonzero(row);
    nonzero(s.x_ref);
  }
  StateMessage state{};
  state.sample = state.schedule_end_sample = 0x01010101U;
  state.mode = Mode::kSchedule;
  state.fallback_reason = FallbackReason::kScheduleEnded;
  nonzero(state.x_estimate);
  nonzero(state.pwm);
  state.brake_duty = -1.1F;
  state.counters.frames_accepted = 0x01010101U;
  for (auto& r : state.counters.frames_rejected) r = 0x01010101U;
  for (std::uint32_t* c : {&state.counters.messages_rejected, &state.counters.gain_steps_accepted,
                           &state.counters.gain_steps_stale, &state.counters.fallbacks,
                           &state.counters.current_limit_activations, &state.counters.clamp_activations,
                           &state.counters.measurements_gated, &state.counters.estimator_resets,
                           &state.counters.joint_range_activations}) {
    *c = 0x01010101U;
  }
  ActuationMessage actuation{};
  actuation.sample = actuation.step_instructions = 0x01010101U;
  nonzero(actuation.torque_command_Nm);
  nonzero(actuation.pwm);
  actuation.brake_duty = -1.1F;
  actuation.mode = Mode::kSchedule;
  SensorsMessage sensors{};
  sensors.sample = 0x01010101U;
  for (auto& c : sensors.encoder_counts) c = 0x01010101;
  nonzero(sensors.body_gyro_rad_per_s);
  nonzero(sensors.head_gyro_rad_per_s);

  const std::size_t gains_bytes = worst(gains, kGainsMaxPayloadSize);
  const std::size_t state_bytes = worst(state, kStatePayloadSize);
  const std::size_t actuation_bytes = worst(actuation, kActuationPayloadSize);
  const std::size_t sensors_bytes = worst(sensors, kSensorsPayloadSize);
  // The figures of the docs' table.
  EXPECT_EQ(gains_bytes, 2067u);    // 8 + 2045 + 4 = 2057 bytes, 9 code bytes, 1 delimiter
  EXPECT_EQ(state_bytes, 172u);     // 170 + 1 + 1
  EXPECT_EQ(actuation_bytes, 51u);  // 49 + 1 + 1
  EXPECT_EQ(sensors_bytes, 54u);    // 52 + 1 + 1
  EXPECT_EQ(maxEncodedFrameSize(kModePayloadSize), 15u);  // the occasional ones
  EXPECT_EQ(maxEncodedFrameSize(kHeartbeatPayloadSize), 18u);
  EXPECT_EQ(maxEncodedFrameSize(kConfigPayloadSize), 677u);
  const std::size_t pc_to_mcu_Bps = gains_bytes * 50;  // GAINS at the camera rate (§2.6)
  const std::size_t mcu_to_pc_Bps = state_bytes * 250;  // STATE every sample
  const std::size_t pil_pc_to_mcu_Bps = pc_to_mcu_Bps + sensors_bytes * 250;
  const std::size_t pil_mcu_to_pc_Bps = mcu_to_pc_Bps + actuation_bytes * 250;
  EXPECT_EQ(pc_to_mcu_Bps, 103350u);
  EXPECT_EQ(mcu_to_pc_Bps, 43000u);
  EXPECT_EQ(pil_pc_to_mcu_Bps, 116850u);
  EXPECT_EQ(pil_mcu_to_pc_Bps, 55750u);
  // UART 8N1: 10 bit times per byte.
  std::printf("link budget (worst case, bytes on the wire incl. COBS and delimiter):\n");
  std::printf("  GAINS x10 %zu B @ 50 Hz = %zu B/s; STATE %zu B @ 250 Hz = %zu B/s\n", gains_bytes, pc_to_mcu_Bps,
              state_bytes, mcu_to_pc_Bps);
  std::printf("  processor in the loop: PC->MCU %zu B/s, MCU->PC %zu B/s\n", pil_pc_to_mcu_Bps, pil_mcu_to_pc_Bps);
  for (const std::size_t baud : {921600u, 1000000u, 1500000u, 2000000u, 3000000u}) {
    const double capacity_Bps = static_cast<double>(baud) / 10.0;
    std::printf("  %7zu baud: %.1f kB/s, PC->MCU %5.1f %%, MCU->PC %5.1f %% (in the loop %5.1f %% / %5.1f %%)\n", baud,
                capacity_Bps / 1000.0, 100.0 * static_cast<double>(pc_to_mcu_Bps) / capacity_Bps,
                100.0 * static_cast<double>(mcu_to_pc_Bps) / capacity_Bps,
                100.0 * static_cast<double>(pil_pc_to_mcu_Bps) / capacity_Bps,
                100.0 * static_cast<double>(pil_mcu_to_pc_Bps) / capacity_Bps);
  }
  EXPECT_GT(pc_to_mcu_Bps, 921600u / 10);   // 921600 baud cannot carry 10 steps at 50 Hz …
  EXPECT_LT(mcu_to_pc_Bps, 921600u / 10);   // … though it carries STATE at 250 Hz
  EXPECT_GT(pc_to_mcu_Bps, 1000000u / 10);  // nor can 1 Mbaud
  EXPECT_LT(pil_pc_to_mcu_Bps, 1500000u / 10);  // 1.5 Mbaud carries everything, in the loop too
  // The most steps per GAINS frame 921600 baud carries at 50 Hz: 8.
  std::size_t steps_at_921600 = 0;
  while (maxEncodedFrameSize(gainsPayloadSize(steps_at_921600 + 1)) * 50 <= 921600u / 10) ++steps_at_921600;
  EXPECT_EQ(steps_at_921600, 8u);
}

}  // namespace
