#include "sound_options.hpp"

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include "command_support.hpp"
#include "common_options.hpp"
#include "sound_listening.hpp"

namespace doggy::experiments {
namespace {

// Bounds that keep a typo from a meaningless scene, not limits of the method.
constexpr double kMinSnr_dB = -20.0, kMaxSnr_dB = 100.0;
constexpr double kMinRt60_s = 0.05, kMaxRt60_s = 2.0;

}  // namespace

void addSceneSoundOptions(CLI::App& command, std::string& sound, double& snr_dB, double& rt60_s,
                          const std::string& help_prefix) {
  addChoiceOption(command, "--sound", sound, sceneSoundNames(),
                  fmt::format("{}the source: {} (speech: espeak-ng's sentence, made at run time); default: {}",
                              help_prefix, fmt::join(sceneSoundNames(), ", "), sound));
  command
      .add_option("--snr-db", snr_dB,
                  fmt::format("{}signal-to-noise ratio at the microphones, dB, in [{}, {}]; default: {}", help_prefix,
                              kMinSnr_dB, kMaxSnr_dB, snr_dB))
      ->type_name("DB")
      ->check(finiteNumber());
  command
      .add_option("--rt60-s", rt60_s,
                  fmt::format("{}the room's reverberation time, s, in [{}, {}]; default: {}", help_prefix, kMinRt60_s,
                              kMaxRt60_s, rt60_s))
      ->type_name("S")
      ->check(finiteNumber());
}

void checkSceneSoundOptions(double snr_dB, double rt60_s) {
  if (!(snr_dB >= kMinSnr_dB && snr_dB <= kMaxSnr_dB)) {
    throw UsageError(fmt::format("--snr-db: must be in [{}, {}] dB, got {}", kMinSnr_dB, kMaxSnr_dB, snr_dB));
  }
  if (!(rt60_s >= kMinRt60_s && rt60_s <= kMaxRt60_s)) {
    throw UsageError(fmt::format("--rt60-s: must be in [{}, {}] s, got {}", kMinRt60_s, kMaxRt60_s, rt60_s));
  }
}

}  // namespace doggy::experiments
