#pragma once
// The options of a synthetic sound scene, shared by `doggy listen --scene` and `doggy react`: the
// sound, the signal-to-noise ratio and the room's reverberation time, declared and checked with
// one set of bounds (docs/sound.md).

#include <string>

namespace CLI {
class App;
}

namespace doggy::experiments {

/// Declares --sound, --snr-db and --rt60-s on `command`, their help prefixed by `help_prefix`
/// (e.g. "--scene: "); the defaults are the variables' values.
void addSceneSoundOptions(CLI::App& command, std::string& sound, double& snr_dB, double& rt60_s,
                          const std::string& help_prefix);

/// UsageError (one line naming the option) for an SNR or a reverberation time out of bounds.
void checkSceneSoundOptions(double snr_dB, double rt60_s);

}  // namespace doggy::experiments
