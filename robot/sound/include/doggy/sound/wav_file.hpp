#pragma once
// Reading and writing WAV files (libsndfile). A recording for localisation has two channels,
// left then right. What the reader does with what it gets:
//   • another sample rate (8 kHz to 384 kHz): both channels resampled alike to the target rate
//     (band-limited, scene.hpp's resample), which keeps their delay: safe;
//   • one channel, or more than two: refused (a mono file has no time difference; with more,
//     which two are the pair is not known);
//   • no samples; every sample zero (silence: nothing to localise); more than 1 % of a channel's
//     samples at full scale (clipping flattens the peaks whose timing the correlation uses):
//     refused.
// Every refusal is a SoundFileError whose what() is one line "<file>: <problem>".

#include <filesystem>
#include <stdexcept>
#include <vector>

#include "doggy/sound/scene.hpp"

namespace doggy::sound {

class SoundFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The share of a channel's samples at full scale above which a recording counts as clipped.
inline constexpr double kMaxClippedShare = 0.01;

/// A two-channel recording at `target_sample_rate_Hz`.
StereoSignal readStereoWav(const std::filesystem::path& file, double target_sample_rate_Hz);

/// A one-channel sound (e.g. espeak-ng's speech) at `target_sample_rate_Hz`, peak 1, to place in a
/// scene: more channels are refused, as are empty and silent files.
std::vector<double> readMonoWav(const std::filesystem::path& file, double target_sample_rate_Hz);

/// Writes 32-bit float WAV (no clipping, no rounding of the delays). Throws SoundFileError.
void writeStereoWav(const std::filesystem::path& file, const StereoSignal& signal);
void writeMonoWav(const std::filesystem::path& file, const std::vector<double>& signal, double sample_rate_Hz);

}  // namespace doggy::sound
