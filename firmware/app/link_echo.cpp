// The link self-test image (target doggy_fw_link_echo): proves the board's UART path, the
// instruction timer and the QEMU plumbing without the firmware core's control loop. It decodes
// the byte stream with the firmware's FrameDecoder, sends every accepted frame back re-encoded
// with encodeFrame, and reports what decoding and encoding cost (link_echo_report.hpp).
//
// What is timed: the decoder's work on a frame's bytes and the encoder's work on the echo —
// the link layer's share of a sample. The UART driver is not: the bytes of a frame are first
// collected as they arrive (on the robot a DMA channel does this without the core), then
// pushed through the decoder in one timed run, which also keeps the ±1-tick reading error to
// one per frame instead of one per byte.
#include <cstddef>
#include <cstdint>

#include "board.hpp"
#include "doggy/fw/link_frame.hpp"
#include "link_echo_report.hpp"

namespace {

namespace fw = doggy::fw;
namespace board = doggy::fw::board;
namespace echo = doggy::fw::link_echo;

using Decoder = fw::FrameDecoder<echo::kMaxPayload>;

// Static storage: the decoder's buffers (4 KiB) and the frame buffers are too big for the
// stack budget and must not come from a heap.
Decoder decoder;
constexpr std::size_t kMaxWire = fw::maxEncodedFrameSize(echo::kMaxPayload);
std::uint8_t rx[kMaxWire];
std::uint8_t tx[kMaxWire];
std::uint32_t boot_id = 0;
std::uint16_t report_sequence = 0;

std::uint32_t framesRejected() {
  std::uint32_t n = 0;
  for (std::size_t e = 1; e < fw::kFrameErrorCount; ++e) n += decoder.framesRejected(static_cast<fw::FrameError>(e));
  return n;
}

template <class Report>
void sendReport(const Report& report) {
  std::uint8_t payload[echo::kMaxReportSize];
  const std::size_t size = echo::encodeReport(report, payload);
  const fw::FrameHeader header{fw::MessageType::kHeartbeat, report_sequence++, boot_id};
  std::uint8_t frame[fw::maxEncodedFrameSize(echo::kMaxReportSize)];
  const std::size_t n = fw::encodeFrame<echo::kMaxReportSize>(header, payload, size, frame, sizeof(frame));
  board::uartWrite(frame, n);
}

void sendBootReport(const board::TimerCalibration& c) {
  echo::BootReport r;
  r.instructions_per_tick = board::kInstructionsPerTimerTick;
  r.calibration_short_iterations = c.short_iterations;
  r.calibration_long_iterations = c.long_iterations;
  r.calibration_short_ticks = c.short_ticks;
  r.calibration_long_ticks = c.long_ticks;
  r.calibration_valid = c.valid ? 1U : 0U;
  sendReport(r);
}

}  // namespace

int main() {
  board::init();
  boot_id = board::bootId();
  sendBootReport(board::calibrateInstructionTimer());

  // A frame's cost so far: a frame longer than rx arrives in several pieces.
  std::uint32_t wire_bytes = 0;
  std::uint32_t decode_ticks = 0;
  while (true) {
    const std::size_t size = board::uartReceiveUpToDelimiter(rx, sizeof(rx));
    Decoder::Result result = Decoder::Result::kNeedMore;
    const std::uint32_t decode_start = board::timerNow();
    for (std::size_t i = 0; i < size; ++i) result = decoder.push(rx[i]);
    decode_ticks += board::ticksBetween(decode_start, board::timerNow());
    wire_bytes += static_cast<std::uint32_t>(size);
    if (result == Decoder::Result::kNeedMore) {
      if (rx[size - 1] == 0x00) {  // an empty frame (a lone delimiter): ignored, like the decoder does
        wire_bytes = 0;
        decode_ticks = 0;
      }
      continue;
    }

    echo::FrameReport report;
    report.wire_bytes = wire_bytes;
    report.decode_instructions = board::kInstructionsPerTimerTick * decode_ticks;
    if (result == Decoder::Result::kFrame) {
      const std::uint32_t encode_start = board::timerNow();
      const std::size_t n =
          fw::encodeFrame<echo::kMaxPayload>(decoder.header(), decoder.payload(), decoder.payloadSize(), tx, sizeof(tx));
      report.encode_instructions = board::kInstructionsPerTimerTick * board::ticksBetween(encode_start, board::timerNow());
      report.payload_bytes = static_cast<std::uint32_t>(decoder.payloadSize());
      board::uartWrite(tx, n);
    } else {
      report.error = static_cast<std::uint32_t>(decoder.lastError());
    }
    report.frames_accepted = decoder.framesAccepted();
    report.frames_rejected = framesRejected();
    sendReport(report);
    wire_bytes = 0;
    decode_ticks = 0;
  }
}
