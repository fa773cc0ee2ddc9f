#pragma once
// What the link self-test image (link_echo.cpp, target doggy_fw_link_echo) says besides its
// echoes; included by it and by the host test that drives it in QEMU (test_qemu_link.cpp).
//
// The image answers every accepted frame with two frames: the frame itself, re-encoded (same
// header and payload), then a report. Every rejected frame gets a report only. At boot it sends
// one report of the instruction timer's calibration. Reports are HEARTBEAT frames carrying the
// image's own boot id, whose payload is little-endian u32 words starting with kReportMagic and
// the report's kind — not the HEARTBEAT message of the link protocol: this image speaks only to
// its test.

#include <cstddef>
#include <cstdint>

#include "doggy/fw/link_frame.hpp"

namespace doggy::fw::link_echo {

/// The largest payload echoed: the firmware's (a GAINS frame of 10 steps).
inline constexpr std::size_t kMaxPayload = 2048;

inline constexpr std::uint32_t kReportMagic = 0x4F484345U;  // "ECHO" in little-endian bytes

enum class ReportKind : std::uint32_t {
  kBoot = 1,   ///< BootReport
  kFrame = 2,  ///< FrameReport
};

/// The boot report: board::TimerCalibration and the conversion the image uses.
struct BootReport {
  std::uint32_t instructions_per_tick = 0;
  std::uint32_t calibration_short_iterations = 0;  ///< the loop runs 2 n + 1 instructions
  std::uint32_t calibration_long_iterations = 0;
  std::uint32_t calibration_short_ticks = 0;
  std::uint32_t calibration_long_ticks = 0;
  std::uint32_t calibration_valid = 0;  ///< 1: instructions = instructions_per_tick · ticks holds
};

/// One completed frame (one 0x00 delimiter) and what it cost. Instruction counts are
/// instructions_per_tick · timer ticks: ±instructions_per_tick each.
struct FrameReport {
  std::uint32_t error = 0;          ///< FrameError (0: accepted and echoed)
  std::uint32_t wire_bytes = 0;     ///< bytes received for the frame, its delimiter included
  std::uint32_t payload_bytes = 0;  ///< of the accepted frame (0 if rejected)
  /// FrameDecoder::push over all wire bytes (COBS, CRC, header checks; not the UART).
  std::uint32_t decode_instructions = 0;
  /// encodeFrame of the echo (header, payload copy, CRC, COBS; not the UART).
  std::uint32_t encode_instructions = 0;
  std::uint32_t frames_accepted = 0;  ///< since boot
  std::uint32_t frames_rejected = 0;  ///< since boot, every reason
};

inline constexpr std::size_t kBootReportSize = 8 * 4;
inline constexpr std::size_t kFrameReportSize = 9 * 4;
inline constexpr std::size_t kMaxReportSize = kFrameReportSize;

inline std::size_t encodeReport(const BootReport& r, std::uint8_t* out) {
  const std::uint32_t words[] = {kReportMagic,
                                 static_cast<std::uint32_t>(ReportKind::kBoot),
                                 r.instructions_per_tick,
                                 r.calibration_short_iterations,
                                 r.calibration_long_iterations,
                                 r.calibration_short_ticks,
                                 r.calibration_long_ticks,
                                 r.calibration_valid};
  for (std::size_t i = 0; i < 8; ++i) detail::writeLe32(out + 4 * i, words[i]);
  return kBootReportSize;
}

inline std::size_t encodeReport(const FrameReport& r, std::uint8_t* out) {
  const std::uint32_t words[] = {kReportMagic,        static_cast<std::uint32_t>(ReportKind::kFrame),
                                 r.error,             r.wire_bytes,
                                 r.payload_bytes,     r.decode_instructions,
                                 r.encode_instructions, r.frames_accepted,
                                 r.frames_rejected};
  for (std::size_t i = 0; i < 9; ++i) detail::writeLe32(out + 4 * i, words[i]);
  return kFrameReportSize;
}

/// Whether `payload` is a report of `kind` (magic, kind and size match).
inline bool isReport(const std::uint8_t* payload, std::size_t size, ReportKind kind) {
  const std::size_t expected = kind == ReportKind::kBoot ? kBootReportSize : kFrameReportSize;
  return size == expected && detail::readLe32(payload) == kReportMagic &&
         detail::readLe32(payload + 4) == static_cast<std::uint32_t>(kind);
}

/// Decodes a payload for which isReport(…, kBoot) holds.
inline BootReport decodeBootReport(const std::uint8_t* p) {
  BootReport r;
  r.instructions_per_tick = detail::readLe32(p + 8);
  r.calibration_short_iterations = detail::readLe32(p + 12);
  r.calibration_long_iterations = detail::readLe32(p + 16);
  r.calibration_short_ticks = detail::readLe32(p + 20);
  r.calibration_long_ticks = detail::readLe32(p + 24);
  r.calibration_valid = detail::readLe32(p + 28);
  return r;
}

/// Decodes a payload for which isReport(…, kFrame) holds.
inline FrameReport decodeFrameReport(const std::uint8_t* p) {
  FrameReport r;
  r.error = detail::readLe32(p + 8);
  r.wire_bytes = detail::readLe32(p + 12);
  r.payload_bytes = detail::readLe32(p + 16);
  r.decode_instructions = detail::readLe32(p + 20);
  r.encode_instructions = detail::readLe32(p + 24);
  r.frames_accepted = detail::readLe32(p + 28);
  r.frames_rejected = detail::readLe32(p + 32);
  return r;
}

}  // namespace doggy::fw::link_echo
