#pragma once
// The PC's side of the link to the microcontroller firmware (docs/link-protocol.md), the same for
// software in the loop (the firmware core in this process) and processor in the loop (the
// Cortex-M4 image in QEMU): the session speaks frames over a byte transport and plays the
// sensors each sample in lockstep, the way `doggy bat` drives the plant.

#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <stdexcept>
#include <vector>

#include "doggy/fw/firmware.hpp"
#include "doggy/fw/link_frame.hpp"
#include "doggy/fw/messages.hpp"
#include "doggy/robot/sensors.hpp"

namespace doggy::experiments {

/// A link failure: a timeout, a peer that does not answer as the protocol says. The message
/// names what was expected.
class LinkError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Bytes to and from a firmware.
class FirmwareTransport {
 public:
  virtual ~FirmwareTransport() = default;
  virtual void write(const std::uint8_t* data, std::size_t size) = 0;
  /// Appends what has arrived to `out`, waiting up to `timeout` for at least one byte.
  /// Returns false on timeout.
  virtual bool read(std::vector<std::uint8_t>& out, std::chrono::milliseconds timeout) = 0;
  /// Where the bytes go, for messages ("in-process firmware", "QEMU mps2-an386 (pid 123)").
  virtual std::string describe() const = 0;
};

/// Software in the loop: the firmware core in this process, run as the board's main loop runs it
/// (received bytes in; a SENSORS message triggers step(); queued frames out).
class InProcessFirmware final : public FirmwareTransport {
 public:
  explicit InProcessFirmware(std::uint32_t boot_id);
  void write(const std::uint8_t* data, std::size_t size) override;
  bool read(std::vector<std::uint8_t>& out, std::chrono::milliseconds timeout) override;
  std::string describe() const override { return "in-process firmware"; }
  /// The thesis' hard-coded gains (Firmware::setCompiledInSchedule): the core plays `steps`,
  /// kept here, as an image built with doggy_gains.h would. False if a step is not finite.
  bool compileIn(std::vector<fw::GainStep> steps);
  const fw::Firmware& firmware() const { return *firmware_; }

 private:
  std::unique_ptr<fw::Firmware> firmware_;  // 12 kB: on the heap, not the caller's stack
  std::vector<fw::GainStep> compiled_in_;   // the "flash" of compileIn()
};

/// What the firmware answered for one sample.
struct FirmwareExchange {
  fw::ActuationMessage actuation;
  fw::StateMessage state;
};

class FirmwareSession {
 public:
  /// `pc_boot_id` identifies this PC session to the firmware (a new one clears its schedule).
  FirmwareSession(FirmwareTransport& transport, std::uint32_t pc_boot_id,
                  std::chrono::milliseconds timeout = std::chrono::milliseconds(5000));

  /// Models the wire's speed (processor and software in the loop): from now on every frame but
  /// SENSORS is queued, and each exchange() earns `bytes_per_sample` of wire time — baud/10 × T_s
  /// for 8N1 — and releases the queued frames that time has carried, whole (a frame is usable
  /// only once its last byte is in, and SENSORS cannot cut into another frame on the one UART).
  /// A 2 kB GAINS frame at 2 Mbaud thus arrives three samples after it was sent, as on the wire.
  /// 0 (the default): every frame goes out at once.
  void setBytesPerSample(std::size_t bytes_per_sample) { bytes_per_sample_ = bytes_per_sample; }

  void configure(const fw::FirmwareConfig& config);
  void sendGains(const fw::GainsMessage& gains);
  void setMode(fw::Mode mode);
  void heartbeat(std::uint32_t sample);

  /// Sends one sample's sensor readings and waits for that sample's ACTUATION and STATE.
  /// Throws LinkError on a timeout or an answer for another sample.
  FirmwareExchange exchange(std::uint32_t sample, const robot::SensorReadings& sensors);

  /// Free-running firmware (a device playing its own 250 Hz clock, `doggy deploy`): waits up to
  /// `timeout` for the next STATE message. Empty on timeout.
  std::optional<fw::StateMessage> nextState(std::chrono::milliseconds timeout);

  /// Bytes written and read so far (the link budget, measured).
  std::uint64_t bytesSent() const { return bytes_sent_; }
  std::uint64_t bytesReceived() const { return bytes_received_; }

 private:
  template <class Message>
  void send(fw::MessageType type, const Message& message);
  /// Decodes received bytes up to the next accepted frame, reading more until `deadline`.
  /// False on timeout.
  bool nextFrame(std::chrono::steady_clock::time_point deadline);

  FirmwareTransport* transport_;
  std::uint32_t boot_id_;
  std::chrono::milliseconds timeout_;
  std::uint16_t sequence_[8] = {};  // one counter per message type (docs/link-protocol.md)
  std::unique_ptr<fw::FrameDecoder<512>> decoder_;
  std::vector<std::uint8_t> received_;
  std::size_t received_offset_ = 0;
  bool delimiter_sent_ = false;
  std::size_t bytes_per_sample_ = 0;
  std::deque<std::vector<std::uint8_t>> queued_;  // frames waiting for the wire (setBytesPerSample)
  std::size_t wire_credit_ = 0;                   // bytes the wire has carried of queued_.front()
  std::uint64_t bytes_sent_ = 0;
  std::uint64_t bytes_received_ = 0;
};

}  // namespace doggy::experiments
