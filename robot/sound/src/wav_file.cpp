#include "doggy/sound/wav_file.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <sndfile.h>

namespace doggy::sound {
namespace {

constexpr double kMinFileRate_Hz = 8000.0;
constexpr double kMaxFileRate_Hz = 384000.0;
// A sample this close to ±1 (in libsndfile's normalised doubles) sits at full scale.
constexpr double kFullScale = 0.999;

struct Interleaved {
  std::vector<double> samples;
  int channels = 0;
  double sample_rate_Hz = 0.0;
};

[[noreturn]] void fail(const std::filesystem::path& file, const std::string& problem) {
  throw SoundFileError(fmt::format("{}: {}", file.string(), problem));
}

Interleaved readInterleaved(const std::filesystem::path& file) {
  SF_INFO info{};
  SNDFILE* handle = sf_open(file.c_str(), SFM_READ, &info);
  if (handle == nullptr) fail(file, fmt::format("cannot read sound file: {}", sf_strerror(nullptr)));
  Interleaved result;
  result.channels = info.channels;
  result.sample_rate_Hz = static_cast<double>(info.samplerate);
  if (info.frames > 0 && info.channels > 0) {
    result.samples.resize(static_cast<std::size_t>(info.frames) * static_cast<std::size_t>(info.channels));
    const sf_count_t frames = sf_readf_double(handle, result.samples.data(), info.frames);
    result.samples.resize(static_cast<std::size_t>(std::max<sf_count_t>(frames, 0)) *
                          static_cast<std::size_t>(info.channels));
  }
  sf_close(handle);
  if (result.samples.empty()) fail(file, "empty: no samples");
  if (!(result.sample_rate_Hz >= kMinFileRate_Hz && result.sample_rate_Hz <= kMaxFileRate_Hz)) {
    fail(file, fmt::format("sample rate {} Hz outside {}..{} Hz", result.sample_rate_Hz, kMinFileRate_Hz, kMaxFileRate_Hz));
  }
  return result;
}

std::vector<double> channel(const Interleaved& data, int index) {
  std::vector<double> values(data.samples.size() / static_cast<std::size_t>(data.channels));
  for (std::size_t frame = 0; frame < values.size(); ++frame) {
    values[frame] = data.samples[frame * static_cast<std::size_t>(data.channels) + static_cast<std::size_t>(index)];
  }
  return values;
}

void checkLevels(const std::filesystem::path& file, const std::vector<double>& values, const char* name) {
  const auto non_finite = std::count_if(values.begin(), values.end(), [](double v) { return !std::isfinite(v); });
  if (non_finite > 0) fail(file, fmt::format("{} channel: {} samples are not finite numbers", name, non_finite));
  if (std::all_of(values.begin(), values.end(), [](double value) { return value == 0.0; })) {
    fail(file, fmt::format("silent: every sample of the {} channel is zero", name));
  }
  const auto clipped = std::count_if(values.begin(), values.end(), [](double v) { return std::abs(v) >= kFullScale; });
  const double share = static_cast<double>(clipped) / static_cast<double>(values.size());
  if (share > kMaxClippedShare) {
    fail(file, fmt::format("clipped: {:.1f} % of the {} channel's samples at full scale (at most {:.0f} % allowed)",
                           100.0 * share, name, 100.0 * kMaxClippedShare));
  }
}

void writeInterleaved(const std::filesystem::path& file, const std::vector<double>& samples, int channels,
                      double sample_rate_Hz) {
  SF_INFO info{};
  info.channels = channels;
  info.samplerate = static_cast<int>(std::lround(sample_rate_Hz));
  info.format = SF_FORMAT_WAV | SF_FORMAT_FLOAT;
  SNDFILE* handle = sf_open(file.c_str(), SFM_WRITE, &info);
  if (handle == nullptr) fail(file, fmt::format("cannot write sound file: {}", sf_strerror(nullptr)));
  const auto frames = static_cast<sf_count_t>(samples.size() / static_cast<std::size_t>(channels));
  const sf_count_t written = sf_writef_double(handle, samples.data(), frames);
  sf_close(handle);
  if (written != frames) fail(file, "cannot write sound file: short write");
}

}  // namespace

StereoSignal readStereoWav(const std::filesystem::path& file, double target_sample_rate_Hz) {
  const Interleaved data = readInterleaved(file);
  if (data.channels != 2) {
    fail(file, data.channels == 1 ? "mono: expected 2 channels (left, right); one channel has no time difference"
                                  : fmt::format("expected 2 channels (left, right), got {}", data.channels));
  }
  StereoSignal signal{channel(data, 0), channel(data, 1), target_sample_rate_Hz};
  checkLevels(file, signal.left, "left");
  checkLevels(file, signal.right, "right");
  signal.left = resample(signal.left, data.sample_rate_Hz, target_sample_rate_Hz);
  signal.right = resample(signal.right, data.sample_rate_Hz, target_sample_rate_Hz);
  return signal;
}

std::vector<double> readMonoWav(const std::filesystem::path& file, double target_sample_rate_Hz) {
  const Interleaved data = readInterleaved(file);
  if (data.channels != 1) fail(file, fmt::format("expected 1 channel, got {}", data.channels));
  std::vector<double> values = data.samples;
  checkLevels(file, values, "only");
  values = resample(values, data.sample_rate_Hz, target_sample_rate_Hz);
  double peak = 0.0;
  for (const double value : values) peak = std::max(peak, std::abs(value));
  for (double& value : values) value /= peak;
  return values;
}

void writeStereoWav(const std::filesystem::path& file, const StereoSignal& signal) {
  if (signal.left.size() != signal.right.size()) fail(file, "channels of different lengths");
  std::vector<double> samples(2 * signal.left.size());
  for (std::size_t frame = 0; frame < signal.left.size(); ++frame) {
    samples[2 * frame] = signal.left[frame];
    samples[2 * frame + 1] = signal.right[frame];
  }
  writeInterleaved(file, samples, 2, signal.sample_rate_Hz);
}

void writeMonoWav(const std::filesystem::path& file, const std::vector<double>& signal, double sample_rate_Hz) {
  writeInterleaved(file, signal, 1, sample_rate_Hz);
}

}  // namespace doggy::sound
