#pragma once
// The policy file of `doggy export --format frames` (policy.frames), read by `doggy deploy`: the
// link's own frames (docs/link-protocol.md) one after another, exactly as they go on the wire —
// first a CONFIG frame (the robot model, firmware_config.hpp), then GAINS frames of up to
// 2·N_up steps whose first samples count from 0 without gaps (frame i holds steps
// 10 i … 10 i + 9). `doggy deploy` re-bases the samples onto the device's own sample counter.

#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "doggy/fw/firmware_config.hpp"
#include "doggy/fw/messages.hpp"
#include "doggy/solvers/affine_policy.hpp"

namespace doggy::experiments {

/// A policy file that cannot be used; the message names the file, the byte offset and why.
class PolicyFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct PolicyFrames {
  fw::FirmwareConfig config;
  std::vector<fw::GainsMessage> gains;  ///< first_sample 0, 10, 20, …
  int steps() const;
};

/// The frames of a whole policy: the CONFIG, then every step in frames of kMaxGainStepsPerFrame.
PolicyFrames policyFrames(const fw::FirmwareConfig& config, const solvers::AffinePolicy& policy);

/// The file's bytes (sequence numbers 0, 1, … per type; boot id `boot_id`).
std::string encodePolicyFrames(const PolicyFrames& frames, std::uint32_t boot_id);

/// Reads and checks a policy file (PolicyFileError on anything but the layout above).
PolicyFrames readPolicyFrames(const std::filesystem::path& file);

}  // namespace doggy::experiments
