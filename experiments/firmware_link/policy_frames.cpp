#include "policy_frames.hpp"

#include <fstream>
#include <sstream>
#include <memory>

#include <fmt/format.h>

#include "doggy/fw/firmware.hpp"
#include "doggy/fw/link_frame.hpp"
#include "doggy/fw/link_messages.hpp"
#include "doggy/solvers/firmware_export.hpp"

namespace doggy::experiments {

int PolicyFrames::steps() const {
  int n = 0;
  for (const fw::GainsMessage& g : gains) n += g.count;
  return n;
}

PolicyFrames policyFrames(const fw::FirmwareConfig& config, const solvers::AffinePolicy& policy) {
  PolicyFrames frames;
  frames.config = config;
  for (int first = 0; first < policy.steps(); first += fw::kMaxGainStepsPerFrame) {
    const int count = std::min(fw::kMaxGainStepsPerFrame, policy.steps() - first);
    frames.gains.push_back(solvers::gainsMessage(policy, first, count, static_cast<std::uint32_t>(first)));
  }
  return frames;
}

std::string encodePolicyFrames(const PolicyFrames& frames, std::uint32_t boot_id) {
  std::vector<std::uint8_t> buffer(fw::maxEncodedFrameSize(fw::Firmware::kMaxPayload));
  std::string out;
  const auto append = [&](std::size_t n) {
    if (n == 0) throw std::logic_error("encodePolicyFrames: a message does not fit a frame");
    out.append(reinterpret_cast<const char*>(buffer.data()), n);
  };
  append(fw::encodeMessageFrame<fw::Firmware::kMaxPayload>(fw::MessageType::kConfig, 0, boot_id, frames.config,
                                                            buffer.data(), buffer.size()));
  std::uint16_t sequence = 0;
  for (const fw::GainsMessage& g : frames.gains) {
    append(fw::encodeMessageFrame<fw::Firmware::kMaxPayload>(fw::MessageType::kGains, sequence++, boot_id, g,
                                                              buffer.data(), buffer.size()));
  }
  return out;
}

PolicyFrames readPolicyFrames(const std::filesystem::path& file) {
  std::error_code ignored;
  std::ifstream in(file, std::ios::binary);
  if (!in || std::filesystem::is_directory(file, ignored)) {
    throw PolicyFileError(fmt::format("{}: cannot open the policy file", file.string()));
  }
  std::ostringstream contents;
  contents << in.rdbuf();
  const std::string bytes = std::move(contents).str();
  if (bytes.empty()) throw PolicyFileError(fmt::format("{}: the policy file is empty", file.string()));
  auto decoder = std::make_unique<fw::FrameDecoder<fw::Firmware::kMaxPayload>>();
  PolicyFrames frames;
  bool have_config = false;
  std::size_t frame_start = 0;
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    const auto result = decoder->push(static_cast<std::uint8_t>(bytes[i]));
    if (result == fw::FrameDecoder<fw::Firmware::kMaxPayload>::Result::kNeedMore) continue;
    const std::string where = fmt::format("{}: the frame at byte {}", file.string(), frame_start);
    frame_start = i + 1;
    if (result == fw::FrameDecoder<fw::Firmware::kMaxPayload>::Result::kRejected) {
      throw PolicyFileError(fmt::format("{} is damaged (error {})", where, static_cast<int>(decoder->lastError())));
    }
    const fw::MessageType type = decoder->header().type;
    if (!have_config) {
      if (type != fw::MessageType::kConfig ||
          !fw::decodePayload(decoder->payload(), decoder->payloadSize(), frames.config)) {
        throw PolicyFileError(fmt::format("{} is not a CONFIG message (a policy file starts with one)", where));
      }
      have_config = true;
      continue;
    }
    fw::GainsMessage gains;
    if (type != fw::MessageType::kGains || !fw::decodePayload(decoder->payload(), decoder->payloadSize(), gains)) {
      throw PolicyFileError(fmt::format("{} is not a GAINS message", where));
    }
    const auto expected = static_cast<std::uint32_t>(frames.steps());
    if (gains.first_sample != expected || gains.count == 0) {
      throw PolicyFileError(fmt::format("{} starts at step {} with {} steps; expected step {}", where,
                                        gains.first_sample, gains.count, expected));
    }
    for (std::uint8_t s = 0; s < gains.count; ++s) {
      if (!fw::allFinite(gains.steps[s])) {
        throw PolicyFileError(fmt::format("{} holds a non-finite number in step {}", where, expected + s));
      }
    }
    frames.gains.push_back(gains);
  }
  if (frame_start != bytes.size()) {
    throw PolicyFileError(fmt::format("{}: {} bytes after the last frame end without a delimiter (truncated?)",
                                      file.string(), bytes.size() - frame_start));
  }
  if (!have_config) throw PolicyFileError(fmt::format("{}: no CONFIG frame", file.string()));
  if (frames.gains.empty()) throw PolicyFileError(fmt::format("{}: no GAINS frame", file.string()));
  return frames;
}

}  // namespace doggy::experiments
