#include "firmware_session.hpp"

#include <fmt/format.h>

#include "doggy/fw/link_messages.hpp"

namespace doggy::experiments {

InProcessFirmware::InProcessFirmware(std::uint32_t boot_id) : firmware_(std::make_unique<fw::Firmware>(boot_id)) {
  firmware_->setActuationReports(true);
}

void InProcessFirmware::write(const std::uint8_t* data, std::size_t size) {
  // The board's loop (firmware/app): bytes in, and each SENSORS message runs one step.
  for (std::size_t i = 0; i < size; ++i) {
    firmware_->receive(data[i]);
    fw::SensorSample sensors;
    if (firmware_->takeSensors(sensors)) firmware_->step(sensors);
  }
}

bool InProcessFirmware::compileIn(std::vector<fw::GainStep> steps) {
  compiled_in_ = std::move(steps);
  return firmware_->setCompiledInSchedule(compiled_in_.data(), static_cast<std::uint32_t>(compiled_in_.size()));
}

bool InProcessFirmware::read(std::vector<std::uint8_t>& out, std::chrono::milliseconds) {
  std::uint8_t buffer[fw::Firmware::kTxCapacity];
  const std::size_t n = firmware_->transmit(buffer, sizeof(buffer));
  out.insert(out.end(), buffer, buffer + n);
  return n > 0;
}

FirmwareSession::FirmwareSession(FirmwareTransport& transport, std::uint32_t pc_boot_id,
                                 std::chrono::milliseconds timeout)
    : transport_(&transport),
      boot_id_(pc_boot_id),
      timeout_(timeout),
      decoder_(std::make_unique<fw::FrameDecoder<512>>()) {}

template <class Message>
void FirmwareSession::send(fw::MessageType type, const Message& message) {
  std::vector<std::uint8_t> frame(fw::maxEncodedFrameSize(fw::Firmware::kMaxPayload));
  std::uint16_t& sequence = sequence_[static_cast<std::size_t>(type) & 7U];
  const std::size_t size = fw::encodeMessageFrame<fw::Firmware::kMaxPayload>(type, sequence, boot_id_, message,
                                                                               frame.data(), frame.size());
  if (size == 0) throw LinkError(fmt::format("cannot encode a message of type {}", static_cast<int>(type)));
  ++sequence;
  if (!delimiter_sent_) {
    // A delimiter first ends whatever partial frame the receiver holds (line noise, a previous
    // session cut off mid-frame), so this session's first frame is not lost with it.
    const std::uint8_t delimiter = 0x00;
    transport_->write(&delimiter, 1);
    bytes_sent_ += 1;
    delimiter_sent_ = true;
  }
  bytes_sent_ += size;
  if (bytes_per_sample_ > 0 && type != fw::MessageType::kSensors) {
    frame.resize(size);
    queued_.push_back(std::move(frame));
    return;
  }
  transport_->write(frame.data(), size);
}

void FirmwareSession::configure(const fw::FirmwareConfig& config) { send(fw::MessageType::kConfig, config); }
void FirmwareSession::sendGains(const fw::GainsMessage& gains) { send(fw::MessageType::kGains, gains); }
void FirmwareSession::setMode(fw::Mode mode) { send(fw::MessageType::kMode, fw::ModeMessage{mode}); }
void FirmwareSession::heartbeat(std::uint32_t sample) { send(fw::MessageType::kHeartbeat, fw::HeartbeatMessage{sample}); }

FirmwareExchange FirmwareSession::exchange(std::uint32_t sample, const robot::SensorReadings& readings) {
  fw::SensorsMessage sensors;
  sensors.sample = sample;
  for (int i = 0; i < 3; ++i) {
    sensors.encoder_counts[i] = static_cast<std::int32_t>(readings.encoder_counts[static_cast<std::size_t>(i)]);
    sensors.body_gyro_rad_per_s[i] = static_cast<float>(readings.body_gyro_rad_per_s(i));
    sensors.head_gyro_rad_per_s[i] = static_cast<float>(readings.head_gyro_rad_per_s(i));
  }
  if (!queued_.empty()) {  // this sample's share of the wire (setBytesPerSample)
    wire_credit_ += bytes_per_sample_;
    while (!queued_.empty() && wire_credit_ >= queued_.front().size()) {
      wire_credit_ -= queued_.front().size();
      transport_->write(queued_.front().data(), queued_.front().size());
      queued_.pop_front();
    }
    if (queued_.empty()) wire_credit_ = 0;  // an idle wire saves no time for later
  }
  send(fw::MessageType::kSensors, sensors);

  FirmwareExchange result;
  bool have_actuation = false, have_state = false;
  const auto deadline = std::chrono::steady_clock::now() + timeout_;
  while (!(have_actuation && have_state)) {
    if (!nextFrame(deadline)) {
      throw LinkError(fmt::format("{}: no {} for sample {} within {} ms", transport_->describe(),
                                  have_actuation ? "STATE" : "ACTUATION", sample, timeout_.count()));
    }
    const fw::MessageType type = decoder_->header().type;
    if (type == fw::MessageType::kActuation) {
      if (!fw::decodePayload(decoder_->payload(), decoder_->payloadSize(), result.actuation)) {
        throw LinkError(fmt::format("{}: a malformed ACTUATION message", transport_->describe()));
      }
      have_actuation = result.actuation.sample == sample;
    } else if (type == fw::MessageType::kState) {
      if (!fw::decodePayload(decoder_->payload(), decoder_->payloadSize(), result.state)) {
        throw LinkError(fmt::format("{}: a malformed STATE message", transport_->describe()));
      }
      have_state = result.state.sample == sample;
    }
  }
  return result;
}

bool FirmwareSession::nextFrame(std::chrono::steady_clock::time_point deadline) {
  for (;;) {
    while (received_offset_ < received_.size()) {
      if (decoder_->push(received_[received_offset_++]) == fw::FrameDecoder<512>::Result::kFrame) return true;
    }
    received_.clear();
    received_offset_ = 0;
    const auto now = std::chrono::steady_clock::now();
    if (now >= deadline) return false;
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - now);
    if (transport_->read(received_, std::max(left, std::chrono::milliseconds(1)))) bytes_received_ += received_.size();
  }
}

std::optional<fw::StateMessage> FirmwareSession::nextState(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (nextFrame(deadline)) {
    if (decoder_->header().type != fw::MessageType::kState) continue;
    fw::StateMessage state;
    if (!fw::decodePayload(decoder_->payload(), decoder_->payloadSize(), state)) {
      throw LinkError(fmt::format("{}: a malformed STATE message", transport_->describe()));
    }
    return state;
  }
  return std::nullopt;
}

}  // namespace doggy::experiments
