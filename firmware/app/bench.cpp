// The Cortex-M4 benchmark image (target doggy_fw_bench): what each part of the 250 Hz step costs
// in instructions, on the target, over a realistic sequence. Driven by tests/unit/test_m4_bench.cpp
// (label m4), which sends the robot model in a CONFIG frame and prints the report
// (bench_report.hpp).
//
// The sequence is processor in the loop's rhythm (app/main.cpp, experiments/closed_loop/closed_loop.cpp),
// generated on the board so that no UART traffic enters the timed intervals:
//   - every sample one SENSORS frame, made from a smooth joint trajectory (three sines, bearing at
//     rest) with the gyroscopes' readings of eq. (4.5)/(4.6) at that state;
//   - every N_up = 5 samples first a 10-step GAINS frame (2·N_up, Pseudo Code 1 line 14), whole in
//     one sample as the PC sends it; one frame in four is the zero policy (all bytes zero, the
//     PC's first frame of a run), one in four holds the rest pose (−K_fb about x_ref = 0: many
//     zero floats, so many short COBS blocks), the others carry dense gains about the trajectory;
//   - sample 0 first carries the robot model (CONFIG: the firmware starts unconfigured, as in
//     processor in the loop) and the request for the schedule (MODE).
// The firmware's three calls are timed as main.cpp times them (receive + step + transmit: what
// ACTUATION.step_instructions and doggy pil report). The parts are timed on twin objects fed the
// same data: a second and a third KalmanFilter (one stepped whole, one predicted and updated
// apart), a FrameDecoder and a GainSchedule for the GAINS path, the message encoders for STATE
// and ACTUATION. Every figure is one timer interval: ±40 instructions (board.hpp).
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include "bench_report.hpp"
#include "board.hpp"
#include "doggy/fw/firmware.hpp"
#include "doggy/fw/gyro_model.hpp"
#include "doggy/fw/link_frame.hpp"
#include "doggy/fw/link_messages.hpp"

namespace {

namespace fw = doggy::fw;
namespace board = doggy::fw::board;
namespace bench = doggy::fw::bench;
using bench::Part;

static_assert(std::is_trivially_destructible_v<fw::Firmware>, "the firmware object is never destroyed");

constexpr std::uint32_t kSamples = 250;  // one second of the robot's loop: 50 GAINS frames
constexpr std::uint32_t kPcBootId = 0x50434243U;
constexpr std::size_t kMaxPayload = fw::Firmware::kMaxPayload;
constexpr std::size_t kMaxWire = fw::maxEncodedFrameSize(kMaxPayload);

// Static storage: the decoders and messages are kilobytes each (stack budget, no heap).
fw::FrameDecoder<kMaxPayload> config_decoder;
fw::FrameDecoder<kMaxPayload> gains_decoder;
fw::FirmwareConfig config;
fw::GainsMessage gains;
fw::GainSchedule schedule_twin;
fw::KalmanFilter kf_whole;
fw::KalmanFilter kf_parts;
std::uint8_t gains_wire[kMaxWire];
std::uint8_t other_wire[1024];  // CONFIG (677 bytes on the wire), MODE and SENSORS
std::uint8_t tx[fw::Firmware::kTxCapacity];
std::uint8_t report_frame[fw::maxEncodedFrameSize(bench::kReportSize)];
bench::Report report;
std::uint16_t pc_sequence[fw::kMaxMessageType + 1] = {};
volatile float sink = 0.0F;  // keeps a result the benchmark throws away from being optimised out

std::uint32_t instructionsSince(std::uint32_t start) {
  return board::kInstructionsPerTimerTick * board::ticksBetween(start, board::timerNow());
}

void add(Part part, std::uint32_t instructions) { report.parts[static_cast<std::size_t>(part)].add(instructions); }

// What Firmware::queueMessage does: the payload written in place, then framed.
template <class Message>
std::size_t encodeInPlace(fw::MessageType type, const Message& message, std::uint8_t* out, std::size_t capacity) {
  constexpr std::size_t kSize = fw::MessageTraits<Message>::kMaxPayloadSize;
  std::uint8_t* const payload = out + fw::framePayloadOffset(kSize);
  if (fw::encodePayload(message, payload, kSize) != kSize) return 0;
  const fw::FrameHeader header{type, pc_sequence[static_cast<std::size_t>(type)]++, board::bootId()};
  return fw::encodeFrame<kSize>(header, payload, kSize, out, capacity);
}

template <class Message>
std::size_t encodeFromPc(fw::MessageType type, const Message& message, std::uint8_t* out, std::size_t capacity) {
  return fw::encodeMessageFrame<kMaxPayload>(type, pc_sequence[static_cast<std::size_t>(type)]++, kPcBootId, message,
                                             out, capacity);
}

// The trajectory: θ_i = a_i sin(w t + φ_i), the links following the motors (q = θ), bearing at rest.
struct TrajectoryPoint {
  float theta[fw::kJoints];
  float theta_rate[fw::kJoints];
};
TrajectoryPoint trajectory(std::uint32_t sample) {
  constexpr float kAmplitude[fw::kJoints] = {0.3F, 0.2F, 0.3F};
  constexpr float kPhase[fw::kJoints] = {0.0F, 1.0F, 2.0F};
  constexpr float kOmega = 2.0F * 3.14159265F * 0.5F;  // 0.5 Hz: slow enough that the filter gates nothing
  const float t = static_cast<float>(sample) * config.sample_time_s;
  TrajectoryPoint p{};
  for (int i = 0; i < fw::kJoints; ++i) {
    float s = 0.0F, c = 1.0F;
    fw::sinCos(kOmega * t + kPhase[i], s, c);
    p.theta[i] = kAmplitude[i] * s;
    p.theta_rate[i] = kAmplitude[i] * kOmega * c;
  }
  return p;
}

fw::SensorsMessage sensorsAt(std::uint32_t sample) {
  const TrajectoryPoint p = trajectory(sample);
  fw::SensorsMessage m;
  m.sample = sample;
  float q[fw::kBearingLinkCoordinates] = {};
  float q_rate[fw::kBearingLinkCoordinates] = {};
  for (int i = 0; i < fw::kJoints; ++i) {
    const float counts = p.theta[i] / config.encoder_resolution_rad;
    m.encoder_counts[i] = static_cast<std::int32_t>(counts >= 0.0F ? counts + 0.5F : counts - 0.5F);
    q[2 + i] = p.theta[i];
    q_rate[2 + i] = p.theta_rate[i];
  }
  // ω_k = R_k G_k(q) q̇ + b_k, eq. (4.5)/(4.6).
  const fw::GyroMaps maps = fw::gyroMaps(q);
  const fw::EstimatorConfig& e = config.estimator;
  for (int i = 0; i < 3; ++i) {
    float body = e.body_gyro_bias_rad_per_s[i], head = e.head_gyro_bias_rad_per_s[i];
    for (int k = 0; k < 3; ++k) {
      for (int j = 0; j < fw::kBearingLinkCoordinates; ++j) {
        body += e.body_gyro_mounting[i][k] * maps.body[k][j] * q_rate[j];
        head += e.head_gyro_mounting[i][k] * maps.head[k][j] * q_rate[j];
      }
    }
    m.body_gyro_rad_per_s[i] = body;
    m.head_gyro_rad_per_s[i] = head;
  }
  return m;
}

// The three kinds of GAINS frame the sequence sends, one frame in four each of the first two.
enum class GainsKind {
  kZero,     ///< the zero policy: every byte zero (COBS's cheapest case now; the PC's first frame)
  kHolding,  ///< holding the rest pose: −K_fb (two thirds exact zeros) about x_ref = 0, no u_ff —
             ///< many short COBS blocks, as test_qemu_link's frames
  kDense,    ///< dense gains about the trajectory, as a time-varying LQR's
};

// A 10-step GAINS message from `first`.
void makeGains(std::uint32_t first, GainsKind kind, fw::GainsMessage& m) {
  m.first_sample = first;
  m.count = fw::kMaxGainStepsPerFrame;
  for (int s = 0; s < fw::kMaxGainStepsPerFrame; ++s) {
    fw::GainStep& step = m.steps[s];
    const TrajectoryPoint p = trajectory(first + static_cast<std::uint32_t>(s));
    const bool dense = kind == GainsKind::kDense;
    for (int i = 0; i < fw::kJoints; ++i) {
      step.u_ff_Nm[i] = dense ? 0.05F * p.theta[i] : 0.0F;
      // Dense: −K_fb plus a small coupling everywhere (K_fb alone is diagonal per joint).
      for (int j = 0; j < fw::kControlStates; ++j) {
        const float coupling = dense ? 0.01F * static_cast<float>(1 + i + j + s) : 0.0F;
        step.gain[i][j] = kind == GainsKind::kZero ? 0.0F : -config.fallback_gain[i][j] + coupling;
      }
    }
    for (int i = 0; i < fw::kJoints; ++i) {
      step.x_ref[i] = dense ? p.theta[i] : 0.0F;
      step.x_ref[fw::kJoints + i] = dense ? p.theta_rate[i] : 0.0F;
      step.x_ref[2 * fw::kJoints + i] = dense ? p.theta[i] : 0.0F;
      step.x_ref[3 * fw::kJoints + i] = dense ? p.theta_rate[i] : 0.0F;
    }
  }
}

void waitForConfig() {
  while (true) {
    std::uint8_t byte = 0;
    if (!board::uartRead(byte)) {
      board::uartWaitForInput();
      continue;
    }
    if (config_decoder.push(byte) != fw::FrameDecoder<kMaxPayload>::Result::kFrame) continue;
    if (config_decoder.header().type != fw::MessageType::kConfig) continue;
    if (fw::decodePayload(config_decoder.payload(), config_decoder.payloadSize(), config)) return;
  }
}

fw::KalmanFilter::Measurement measurementOf(const fw::SensorsMessage& m) {
  fw::KalmanFilter::Measurement z{};
  for (int i = 0; i < fw::kJoints; ++i) {
    z.motor_angle_rad[i] = static_cast<float>(m.encoder_counts[i]) * config.encoder_resolution_rad;
  }
  for (int i = 0; i < 3; ++i) {
    z.body_gyro_rad_per_s[i] = m.body_gyro_rad_per_s[i];
    z.head_gyro_rad_per_s[i] = m.head_gyro_rad_per_s[i];
  }
  return z;
}

// Floats of Σ and x in which detail::kalmanRank1Update (on the M4 the assembly of
// core/src/cortex_m4/kalman_rank1_update.S) and the C++ reference differ in any bit, over
// kRank1Trials random updates (xorshift32: the same numbers every run). The whole of Σ is
// compared, so a write below the diagonal would count too.
float sigma_fast[fw::kEstimatorStates][fw::kEstimatorStates];
float sigma_reference[fw::kEstimatorStates][fw::kEstimatorStates];
std::uint32_t rank1UpdateMismatches() {
  constexpr int kN = fw::kEstimatorStates;
  std::uint32_t random_state = 0x9E3779B9U;
  const auto uniform = [&random_state]() {  // in [−1, 1)
    random_state ^= random_state << 13;
    random_state ^= random_state >> 17;
    random_state ^= random_state << 5;
    return static_cast<float>(static_cast<std::int32_t>(random_state)) * (1.0F / 2147483648.0F);
  };
  std::uint32_t mismatched = 0;
  for (std::uint32_t trial = 0; trial < bench::kRank1Trials; ++trial) {
    float x_fast[kN], x_reference[kN], sigma_h[kN];
    for (int i = 0; i < kN; ++i) {
      for (int j = 0; j < kN; ++j) sigma_fast[i][j] = sigma_reference[i][j] = uniform();
      x_fast[i] = x_reference[i] = uniform();
      sigma_h[i] = uniform();
    }
    const float inverse = 1.0F + uniform();
    const float innovation = uniform();
    fw::detail::kalmanRank1Update(sigma_fast, x_fast, sigma_h, inverse, innovation);
    fw::detail::kalmanRank1UpdateReference(sigma_reference, x_reference, sigma_h, inverse, innovation);
    mismatched += static_cast<std::uint32_t>(std::memcmp(&sigma_fast[0][0], &sigma_reference[0][0], sizeof sigma_fast) != 0);
    for (int i = 0; i < kN; ++i) {
      for (int j = 0; j < kN; ++j) {
        mismatched += static_cast<std::uint32_t>(std::memcmp(&sigma_fast[i][j], &sigma_reference[i][j], sizeof(float)) != 0);
      }
      mismatched += static_cast<std::uint32_t>(std::memcmp(&x_fast[i], &x_reference[i], sizeof(float)) != 0);
    }
  }
  return mismatched;
}

fw::SensorSample sensorSampleOf(const fw::SensorsMessage& m) {
  fw::SensorSample sample;
  for (int i = 0; i < fw::kJoints; ++i) sample.encoder_counts[i] = m.encoder_counts[i];
  for (int i = 0; i < 3; ++i) {
    sample.body_gyro_rad_per_s[i] = m.body_gyro_rad_per_s[i];
    sample.head_gyro_rad_per_s[i] = m.head_gyro_rad_per_s[i];
  }
  return sample;
}

GainsKind gainsKindOf(std::uint32_t frame) {
  return frame % 4 == 0 ? GainsKind::kZero : (frame % 4 == 1 ? GainsKind::kHolding : GainsKind::kDense);
}

// The robot's configuration (Part::kRobotSample…): a second firmware object on the same sequence,
// with the sensors read on the board and the PC's frames coming in at the wire's speed.
std::uint8_t robot_wire[2 * kMaxWire];  // the bytes sent and not yet arrived
void runRobotConfiguration() {
  static fw::Firmware robot(board::bootId() ^ 1U);
  // Before the first sample (not timed): the robot model, the first frame (the zero policy for
  // samples 0–9) and the request to play the schedule.
  std::size_t size = encodeFromPc(fw::MessageType::kConfig, config, robot_wire, sizeof robot_wire);
  makeGains(0, GainsKind::kZero, gains);
  size += encodeFromPc(fw::MessageType::kGains, gains, robot_wire + size, sizeof robot_wire - size);
  fw::ModeMessage mode;
  mode.requested = fw::Mode::kSchedule;
  size += encodeFromPc(fw::MessageType::kMode, mode, robot_wire + size, sizeof robot_wire - size);
  robot.receive(robot_wire, size);

  std::size_t pending = 0;  // bytes of robot_wire still on the wire
  GainsKind kind = GainsKind::kZero;
  for (std::uint32_t k = 0; k < kSamples; ++k) {
    // Every N_up samples the PC sends the steps for samples k … k + 9 (Pseudo Code 1 line 14).
    // At 800 bytes a sample the 2 064-byte frame is complete two samples later, so its first two
    // steps arrive stale and are dropped; the rest overlap the previous frame's tail.
    if (k > 0 && k % fw::kSamplesPerUpdate == 0) {
      kind = gainsKindOf(k / fw::kSamplesPerUpdate);
      makeGains(k, kind, gains);
      pending += encodeFromPc(fw::MessageType::kGains, gains, robot_wire + pending, sizeof robot_wire - pending);
    }
    const std::size_t arriving = pending < bench::kWireBytesPerSample ? pending : bench::kWireBytesPerSample;
    const fw::SensorSample sensors = sensorSampleOf(sensorsAt(k));

    const std::uint32_t start = board::timerNow();
    if (arriving > 0) robot.receive(robot_wire, arriving);
    robot.step(sensors);
    while (robot.transmit(tx, sizeof tx) > 0) {
    }
    const std::uint32_t sample = instructionsSince(start);

    if (arriving > 0) std::memmove(robot_wire, robot_wire + arriving, pending - arriving);
    pending -= arriving;
    add(Part::kRobotSample, sample);
    if (arriving == 0) {
      add(Part::kRobotIdle, sample);
    } else if (pending == 0) {
      add(kind == GainsKind::kDense ? Part::kRobotCompletingDense
                                    : (kind == GainsKind::kZero ? Part::kRobotCompletingZero : Part::kRobotCompletingHolding),
          sample);
    } else {
      add(kind == GainsKind::kDense ? Part::kRobotBytesDense
                                    : (kind == GainsKind::kZero ? Part::kRobotBytesZero : Part::kRobotBytesHolding),
          sample);
    }
  }
  const fw::FirmwareCounters counters = robot.counters();
  report.robot_gain_steps_accepted = counters.gain_steps_accepted;
  report.robot_fallbacks = counters.fallbacks;
}

}  // namespace

// One long loop on purpose: every part is timed between two reads of the instruction timer, in
// the order the 250 Hz step runs them. Moving a part into a function of its own would put the
// call into some timed spans and not others and change the figures docs/firmware.md quotes.
int main() {
  board::init();
  const bool timer_valid = board::calibrateInstructionTimer().valid;
  waitForConfig();
  static fw::Firmware firmware(board::bootId());  // configured by the CONFIG frame of sample 0
  firmware.setActuationReports(true);
  kf_whole.configure(config.estimator, config.sample_time_s);
  kf_parts.configure(config.estimator, config.sample_time_s);

  for (std::uint32_t k = 0; k < kSamples; ++k) {
    // This sample's bytes from the PC (not timed): a GAINS frame every N_up samples, then SENSORS.
    std::size_t gains_size = 0;
    GainsKind kind = GainsKind::kDense;
    if (k % fw::kSamplesPerUpdate == 0) {
      const std::uint32_t frame = k / fw::kSamplesPerUpdate;
      kind = gainsKindOf(frame);
      makeGains(k, kind, gains);
      gains_size = encodeFromPc(fw::MessageType::kGains, gains, gains_wire, sizeof gains_wire);
    }
    std::size_t other_size = 0;
    if (k == 0) {
      // Sample 0 as in processor in the loop (closed_loop.cpp): CONFIG, the first GAINS frame
      // (the zero policy) and MODE precede the first SENSORS.
      other_size += encodeFromPc(fw::MessageType::kConfig, config, other_wire, sizeof other_wire);
      fw::ModeMessage mode;
      mode.requested = fw::Mode::kSchedule;
      other_size += encodeFromPc(fw::MessageType::kMode, mode, other_wire + other_size, sizeof other_wire - other_size);
    }
    const fw::SensorsMessage sensors_message = sensorsAt(k);
    const std::size_t sensors_size = encodeFromPc(fw::MessageType::kSensors, sensors_message, other_wire + other_size,
                                                  sizeof other_wire - other_size);
    other_size += sensors_size;

    // The firmware, timed as app/main.cpp times it.
    std::uint32_t start = board::timerNow();
    std::uint32_t receive_other = 0;
    if (k == 0) {  // CONFIG and MODE first, as the PC sends them
      firmware.receive(other_wire, other_size - sensors_size);
      receive_other = instructionsSince(start);
      add(Part::kReceiveConfig, receive_other);
      {  // the link layer's share of that
        fw::FrameDecoder<kMaxPayload>::Result result = fw::FrameDecoder<kMaxPayload>::Result::kNeedMore;
        const std::uint32_t link_start = board::timerNow();
        gains_decoder.push(other_wire, other_size - sensors_size, result);
        add(Part::kConfigLink, instructionsSince(link_start));
      }
      start = board::timerNow();
    }
    firmware.receive(gains_wire, gains_size);
    const std::uint32_t receive_gains = instructionsSince(start);
    start = board::timerNow();
    const std::size_t rest = k == 0 ? sensors_size : other_size;
    firmware.receive(other_wire + other_size - rest, rest);
    receive_other += instructionsSince(start);
    fw::SensorSample sensors;
    if (!firmware.takeSensors(sensors)) continue;  // not reached: every sample has its SENSORS
    start = board::timerNow();
    firmware.step(sensors);
    const std::uint32_t step = instructionsSince(start);
    std::uint32_t transmit = 0;
    while (true) {
      start = board::timerNow();
      const std::size_t n = firmware.transmit(tx, sizeof tx);
      transmit += instructionsSince(start);
      if (n == 0) break;
    }
    const std::uint32_t receive = receive_gains + receive_other;
    const std::uint32_t sample = receive + step + transmit;
    if (k == 0) add(Part::kSampleZero, sample);
    add(Part::kSample, sample);
    add(gains_size > 0 ? Part::kSampleWithGains : Part::kSampleWithoutGains, sample);
    add(Part::kReceive, receive);
    add(Part::kStep, step);
    add(Part::kTransmit, transmit);
    if (k > 0) add(Part::kReceiveSensors, receive_other);
    if (gains_size > 0) {
      add(kind == GainsKind::kZero ? Part::kReceiveGainsZero
                                   : (kind == GainsKind::kHolding ? Part::kReceiveGainsHolding : Part::kReceiveGains),
          receive_gains);
    }

    // The Kalman filter on its twins, with the firmware's measurement.
    const fw::KalmanFilter::Measurement z = measurementOf(sensors_message);
    start = board::timerNow();
    kf_whole.step(z);
    const std::uint32_t kalman = instructionsSince(start);
    add(Part::kKalmanStep, kalman);
    if (!kf_parts.initialised()) {
      kf_parts.initialise(z.motor_angle_rad);
    } else {
      start = board::timerNow();
      kf_parts.predict();
      add(Part::kKalmanPredict, instructionsSince(start));
    }
    start = board::timerNow();
    const fw::GyroMaps maps = fw::gyroMaps(kf_parts.state() + fw::KalmanFilter::kQ);
    add(Part::kGyroMaps, instructionsSince(start));
    sink = maps.head[0][0];
    start = board::timerNow();
    kf_parts.update(z);
    add(Part::kKalmanUpdate, instructionsSince(start));

    // The reports step() queued, encoded again.
    fw::StateMessage state;
    state.sample = k;
    state.mode = firmware.mode();
    state.fallback_reason = firmware.fallbackReason();
    state.schedule_end_sample = firmware.schedule().end();
    for (int i = 0; i < fw::kEstimatorStates; ++i) state.x_estimate[i] = firmware.estimate()[i];
    state.counters = firmware.counters();
    fw::ActuationMessage actuation;
    actuation.sample = k;
    actuation.mode = firmware.mode();
    start = board::timerNow();
    std::size_t n = fw::encodePayload(state, tx, sizeof tx);
    add(Part::kStatePayload, instructionsSince(start));
    start = board::timerNow();
    n += encodeInPlace(fw::MessageType::kState, state, tx, sizeof tx);
    const std::uint32_t state_encode = instructionsSince(start);
    start = board::timerNow();
    n += encodeInPlace(fw::MessageType::kActuation, actuation, tx, sizeof tx);
    const std::uint32_t actuation_encode = instructionsSince(start);
    sink = static_cast<float>(n);
    add(Part::kStateEncode, state_encode);
    add(Part::kActuationEncode, actuation_encode);
    const std::uint32_t parts = kalman + state_encode + actuation_encode;
    add(Part::kControllerAndLimits, step > parts ? step - parts : 0U);

    // The GAINS path in pieces.
    if (gains_size > 0) {
      fw::FrameDecoder<kMaxPayload>::Result result = fw::FrameDecoder<kMaxPayload>::Result::kNeedMore;
      start = board::timerNow();
      std::size_t used = 0;
      while (used < gains_size && result != fw::FrameDecoder<kMaxPayload>::Result::kFrame) {
        used += gains_decoder.push(gains_wire + used, gains_size - used, result);
      }
      add(kind == GainsKind::kZero ? Part::kGainsLinkZero
                                   : (kind == GainsKind::kHolding ? Part::kGainsLinkHolding : Part::kGainsLink),
          instructionsSince(start));
      start = board::timerNow();
      std::uint32_t first_sample = 0;
      std::uint8_t count = 0;
      const std::uint8_t* payload = gains_decoder.payload();
      if (fw::decodeGainsHeader(payload, gains_decoder.payloadSize(), first_sample, count) &&
          fw::encodedGainStepsFinite(payload + fw::gainStepOffset(0), count)) {
        const fw::GainSchedule::Reservation r = schedule_twin.reserve(first_sample, count, k);
        for (std::uint32_t i = 0; i < r.result.accepted; ++i) {
          fw::decodeGainStep(payload + fw::gainStepOffset(r.skip + i), schedule_twin.slot(r.first + i));
        }
      }
      add(Part::kGainsDecode, instructionsSince(start));
    }
  }

  runRobotConfiguration();
  report.rank1_mismatched_floats = rank1UpdateMismatches();

  report.instructions_per_tick = timer_valid ? board::kInstructionsPerTimerTick : 0U;
  report.samples = kSamples;
  const fw::FirmwareCounters counters = firmware.counters();
  report.measurements_gated = counters.measurements_gated;
  report.fallbacks = counters.fallbacks;
  report.gain_steps_accepted = counters.gain_steps_accepted;
  std::uint8_t payload[bench::kReportSize];
  const std::size_t size = bench::encodeReport(report, payload);
  const fw::FrameHeader header{fw::MessageType::kHeartbeat, 0, board::bootId()};
  const std::size_t n = fw::encodeFrame<bench::kReportSize>(header, payload, size, report_frame, sizeof report_frame);
  board::uartWrite(report_frame, n);
  while (true) board::uartWaitForInput();
}
