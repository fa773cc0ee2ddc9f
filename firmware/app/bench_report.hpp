#pragma once
// What the Cortex-M4 benchmark image (bench.cpp, target doggy_fw_bench) reports; included by it
// and by the host test that runs it in QEMU (tests/unit/test_m4_bench.cpp).
//
// The image waits for one CONFIG frame (the robot model, as the PC sends it before processor in
// the loop), runs a fixed sequence of samples on it and answers with one report: per part of the
// 250 Hz step, how often it ran and its minimum, maximum and total instructions. The report is a
// HEARTBEAT frame whose payload is little-endian u32 words starting with kReportMagic — not the
// link protocol's HEARTBEAT message: this image speaks only to its test.

#include <cstddef>
#include <cstdint>

#include "doggy/fw/link_frame.hpp"

namespace doggy::fw::bench {

inline constexpr std::uint32_t kReportMagic = 0x48434E42U;  // "BNCH" in little-endian bytes

/// The wire of the robot's configuration: a UART at 2 Mbaud, 8N1 (10 bit times a byte), the rate
/// docs/link-protocol.md's link budget settles on and ClosedLoopSettings::link_baud models on the
/// PC: 200 000 bytes/s, 800 in a 4 ms sample.
inline constexpr std::uint32_t kWireBaud = 2000000;
inline constexpr std::uint32_t kWireBytesPerSample = kWireBaud / 10 / 250;

/// Random trials of the Kalman filter's rank-1 update, each run through detail::kalmanRank1Update
/// (on the M4 the assembly) and detail::kalmanRank1UpdateReference (the C++), compared bit for bit.
inline constexpr std::uint32_t kRank1Trials = 200;

/// The parts timed. Each is measured as one interval of the instruction timer (±40).
enum class Part : std::uint32_t {
  // The whole sample, as doggy pil counts it (app/main.cpp): receive + step + transmit.
  kSample = 0,           ///< every sample
  kSampleWithGains,      ///< the samples in which a GAINS frame arrives
  kSampleWithoutGains,   ///< the others
  kSampleZero,           ///< sample 0: CONFIG, the zero policy's GAINS, MODE, SENSORS, the first step
  // Its three calls.
  kReceive,              ///< Firmware::receive of the sample's bytes (SENSORS, and GAINS if any)
  kStep,                 ///< Firmware::step
  kTransmit,             ///< Firmware::transmit of STATE and ACTUATION
  // Firmware::receive of one frame alone.
  kReceiveSensors,       ///< a SENSORS frame
  kReceiveConfig,        ///< sample 0's CONFIG and MODE frames (configure() included)
  kReceiveGains,         ///< a 10-step GAINS frame with dense gains (a time-varying LQR's)
  kReceiveGainsZero,     ///< a 10-step GAINS frame of the zero policy (every byte zero)
  kReceiveGainsHolding,  ///< a 10-step GAINS frame holding the rest pose (many zero floats)
  // Parts of the step, each on a twin object fed the same data.
  kKalmanStep,           ///< KalmanFilter::step (predict + update)
  kKalmanPredict,        ///< KalmanFilter::predict, eq. (4.8)/(4.9)
  kKalmanUpdate,         ///< KalmanFilter::update, eq. (4.10)–(4.14), gyro maps included
  kGyroMaps,             ///< gyroMaps (H_n's angle-dependent part, eq. (4.17))
  kControllerAndLimits,  ///< Firmware::step − KalmanFilter::step − STATE − ACTUATION (mode, law, limits, brake)
  kStateEncode,          ///< STATE as Firmware::queueMessage encodes it (payload in place + frame)
  kStatePayload,         ///< of which the payload (encodePayload)
  kActuationEncode,      ///< the same for ACTUATION
  // The GAINS path in pieces.
  kGainsLink,            ///< FrameDecoder::push of a dense GAINS frame (COBS, CRC)
  kGainsLinkZero,        ///< the same for the zero policy
  kGainsLinkHolding,     ///< the same for the frame holding the rest pose
  kConfigLink,           ///< FrameDecoder::push of the CONFIG frame
  kGainsDecode,          ///< the firmware's GAINS path after the link layer: checks, decode into the schedule
  // The robot's configuration (a second Firmware object, the same sequence): the sensors read
  // on the board (no SENSORS frame) and the PC's frames arriving at the wire's speed, at most
  // kWireBytesPerSample bytes a sample, so a GAINS frame is un-stuffed and checked over the
  // samples its bytes arrive in and decoded into the schedule in the one its last byte arrives.
  // Per kind of GAINS frame (as above), the samples whose bytes complete a frame (decoded into
  // the schedule in that step) and those with bytes of a frame still incomplete.
  kRobotSample,               ///< every sample: receive + step + transmit
  kRobotCompletingDense,
  kRobotCompletingZero,
  kRobotCompletingHolding,
  kRobotBytesDense,
  kRobotBytesZero,
  kRobotBytesHolding,
  kRobotIdle,                 ///< the samples without bytes from the PC
  kCount,
};
inline constexpr std::size_t kPartCount = static_cast<std::size_t>(Part::kCount);

inline const char* partName(Part part) {
  switch (part) {
    case Part::kSample: return "sample (receive + step + transmit)";
    case Part::kSampleWithGains: return "  sample with a GAINS frame";
    case Part::kSampleWithoutGains: return "  sample without";
    case Part::kSampleZero: return "  sample 0 (CONFIG, GAINS, MODE, first step)";
    case Part::kReceive: return "Firmware::receive (the sample's bytes)";
    case Part::kStep: return "Firmware::step";
    case Part::kTransmit: return "Firmware::transmit";
    case Part::kReceiveSensors: return "receive: SENSORS frame";
    case Part::kReceiveConfig: return "receive: CONFIG + MODE frames (sample 0)";
    case Part::kReceiveGains: return "receive: GAINS frame, dense";
    case Part::kReceiveGainsZero: return "receive: GAINS frame, zero policy";
    case Part::kReceiveGainsHolding: return "receive: GAINS frame, holding (zeros)";
    case Part::kKalmanStep: return "KF step";
    case Part::kKalmanPredict: return "  KF predict";
    case Part::kKalmanUpdate: return "  KF update (gyro maps included)";
    case Part::kGyroMaps: return "    gyro maps";
    case Part::kControllerAndLimits: return "mode, controller, limits, brake";
    case Part::kStateEncode: return "STATE encode";
    case Part::kStatePayload: return "  STATE payload alone";
    case Part::kActuationEncode: return "ACTUATION encode";
    case Part::kGainsLink: return "GAINS link layer, dense";
    case Part::kGainsLinkZero: return "GAINS link layer, zero policy";
    case Part::kGainsLinkHolding: return "GAINS link layer, holding (zeros)";
    case Part::kConfigLink: return "CONFIG link layer";
    case Part::kGainsDecode: return "GAINS checks + decode into the schedule";
    case Part::kRobotSample: return "robot (on-board sensors, 2 Mbaud): sample";
    case Part::kRobotCompletingDense: return "  completing + decoding GAINS, dense";
    case Part::kRobotCompletingZero: return "  completing + decoding GAINS, zero policy";
    case Part::kRobotCompletingHolding: return "  completing + decoding GAINS, holding";
    case Part::kRobotBytesDense: return "  GAINS bytes, frame incomplete, dense";
    case Part::kRobotBytesZero: return "  GAINS bytes, frame incomplete, zero policy";
    case Part::kRobotBytesHolding: return "  GAINS bytes, frame incomplete, holding";
    case Part::kRobotIdle: return "  no bytes from the PC";
    case Part::kCount: break;
  }
  return "?";
}

struct PartStats {
  std::uint32_t count = 0;
  std::uint32_t min = 0xFFFFFFFFU;
  std::uint32_t max = 0;
  std::uint32_t total = 0;  ///< sum over `count` runs (no overflow: well below 2^32 in all)

  void add(std::uint32_t instructions) {
    ++count;
    if (instructions < min) min = instructions;
    if (instructions > max) max = instructions;
    total += instructions;
  }
};

struct Report {
  std::uint32_t instructions_per_tick = 0;  ///< 0: the timer failed its calibration
  std::uint32_t samples = 0;
  // The firmware's counters at the end, to see that the sequence ran as meant.
  std::uint32_t measurements_gated = 0;
  std::uint32_t fallbacks = 0;
  std::uint32_t gain_steps_accepted = 0;
  /// The robot configuration's firmware: gain steps accepted, and GAINS frames decoded.
  std::uint32_t robot_gain_steps_accepted = 0;
  std::uint32_t robot_fallbacks = 0;
  /// Floats (of Σ and x, over kRank1Trials) in which the two rank-1 updates differ in any bit.
  std::uint32_t rank1_mismatched_floats = 0;
  PartStats parts[kPartCount];
};

inline constexpr std::size_t kReportHeaderWords = 10;
inline constexpr std::size_t kReportSize = 4 * (kReportHeaderWords + 4 * kPartCount);

inline std::size_t encodeReport(const Report& r, std::uint8_t* out) {
  std::size_t at = 0;
  const auto word = [&](std::uint32_t value) {
    detail::writeLe32(out + at, value);
    at += 4;
  };
  word(kReportMagic);
  word(static_cast<std::uint32_t>(kPartCount));
  word(r.instructions_per_tick);
  word(r.samples);
  word(r.measurements_gated);
  word(r.fallbacks);
  word(r.gain_steps_accepted);
  word(r.robot_gain_steps_accepted);
  word(r.robot_fallbacks);
  word(r.rank1_mismatched_floats);
  for (const PartStats& p : r.parts) {
    word(p.count);
    word(p.min);
    word(p.max);
    word(p.total);
  }
  return at;
}

/// Decodes a report; false if `payload` is not one (magic, part count or size differ).
inline bool decodeReport(const std::uint8_t* payload, std::size_t size, Report& r) {
  if (size != kReportSize || detail::readLe32(payload) != kReportMagic ||
      detail::readLe32(payload + 4) != kPartCount) {
    return false;
  }
  r.instructions_per_tick = detail::readLe32(payload + 8);
  r.samples = detail::readLe32(payload + 12);
  r.measurements_gated = detail::readLe32(payload + 16);
  r.fallbacks = detail::readLe32(payload + 20);
  r.gain_steps_accepted = detail::readLe32(payload + 24);
  r.robot_gain_steps_accepted = detail::readLe32(payload + 28);
  r.robot_fallbacks = detail::readLe32(payload + 32);
  r.rank1_mismatched_floats = detail::readLe32(payload + 36);
  for (std::size_t i = 0; i < kPartCount; ++i) {
    const std::uint8_t* p = payload + 4 * kReportHeaderWords + 16 * i;
    r.parts[i].count = detail::readLe32(p);
    r.parts[i].min = detail::readLe32(p + 4);
    r.parts[i].max = detail::readLe32(p + 8);
    r.parts[i].total = detail::readLe32(p + 12);
  }
  return true;
}

}  // namespace doggy::fw::bench
