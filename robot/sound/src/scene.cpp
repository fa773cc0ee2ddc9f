#include "doggy/sound/scene.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <stdexcept>

#include "doggy/sound/random_stream.hpp"
#include "real_fft.hpp"

namespace doggy::sound {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

/// A two-pole resonator (the RBJ band-pass, 0 dB peak) run over `signal` in place.
void resonate(std::vector<double>& signal, double centre_Hz, double quality, double sample_rate_Hz) {
  const double omega = kTwoPi * centre_Hz / sample_rate_Hz;
  const double alpha = std::sin(omega) / (2.0 * quality);
  const double a0 = 1.0 + alpha;
  const double b0 = alpha / a0, b2 = -alpha / a0, a1 = -2.0 * std::cos(omega) / a0, a2 = (1.0 - alpha) / a0;
  double x1 = 0.0, x2 = 0.0, y1 = 0.0, y2 = 0.0;
  for (double& value : signal) {
    const double y = b0 * value + b2 * x2 - a1 * y1 - a2 * y2;
    x2 = x1;
    x1 = value;
    y2 = y1;
    y1 = y;
    value = y;
  }
}

void normalisePeak(std::vector<double>& signal) {
  double peak = 0.0;
  for (const double value : signal) peak = std::max(peak, std::abs(value));
  if (peak > 0.0) {
    for (double& value : signal) value /= peak;
  }
}

/// Noise under a 0.5 ms linear rise and an exponential decay, through a resonance.
std::vector<double> burst(double sample_rate_Hz, RandomStream& random, double decay_s, double centre_Hz,
                          double quality) {
  const double rise_s = 0.0005;
  const auto samples = static_cast<std::size_t>(std::ceil((rise_s + 8.0 * decay_s) * sample_rate_Hz));
  std::vector<double> signal(samples);
  for (std::size_t index = 0; index < samples; ++index) {
    const double time_s = static_cast<double>(index) / sample_rate_Hz;
    const double envelope = time_s < rise_s ? time_s / rise_s : std::exp(-(time_s - rise_s) / decay_s);
    signal[index] = envelope * random.normal();
  }
  resonate(signal, centre_Hz, quality, sample_rate_Hz);
  normalisePeak(signal);
  return signal;
}

std::vector<double> whistle(double sample_rate_Hz, RandomStream& random) {
  const double duration_s = 0.4, fade_s = 0.03, vibrato_Hz = 5.0, vibrato_depth = 0.02;
  const double pitch_Hz = random.uniform(1500.0, 2500.0);
  const auto samples = static_cast<std::size_t>(duration_s * sample_rate_Hz);
  std::vector<double> signal(samples);
  double phase_rad = random.uniform(0.0, kTwoPi);
  for (std::size_t index = 0; index < samples; ++index) {
    const double time_s = static_cast<double>(index) / sample_rate_Hz;
    const double frequency_Hz = pitch_Hz * (1.0 + vibrato_depth * std::sin(kTwoPi * vibrato_Hz * time_s));
    phase_rad += kTwoPi * frequency_Hz / sample_rate_Hz;
    const double edge_s = std::min(time_s, duration_s - time_s);
    const double envelope = edge_s < fade_s ? 0.5 - 0.5 * std::cos(std::numbers::pi * edge_s / fade_s) : 1.0;
    signal[index] = envelope * std::sin(phase_rad);
  }
  return signal;
}

double meanSquare(std::span<const double> signal, std::span<const char> active) {
  double sum = 0.0;
  std::size_t count = 0;
  for (std::size_t index = 0; index < signal.size(); ++index) {
    if (active.empty() || active[index]) {
      sum += signal[index] * signal[index];
      ++count;
    }
  }
  return count > 0 ? sum / static_cast<double>(count) : 0.0;
}

void addInto(std::vector<double>& target, std::span<const double> addition, std::size_t offset) {
  for (std::size_t index = 0; index < addition.size() && offset + index < target.size(); ++index) {
    target[offset + index] += addition[index];
  }
}

}  // namespace

std::vector<double> synthesiseSound(SoundKind kind, double sample_rate_Hz, std::uint64_t seed) {
  if (!(sample_rate_Hz >= 8000.0)) throw std::invalid_argument("synthesiseSound: sample rate below 8 kHz");
  RandomStream random(seed);
  switch (kind) {
    case SoundKind::kClap:
      return burst(sample_rate_Hz, random, random.uniform(0.005, 0.009), random.uniform(1000.0, 2000.0), 1.0);
    case SoundKind::kSnap:
      return burst(sample_rate_Hz, random, random.uniform(0.002, 0.003), random.uniform(2500.0, 3500.0), 2.0);
    case SoundKind::kWhistle:
      return whistle(sample_rate_Hz, random);
  }
  throw std::invalid_argument("synthesiseSound: unknown kind");
}

Eigen::Vector3d baseToRoom_m(const Eigen::Vector3d& point_in_base_m, const SceneSettings& settings) {
  return settings.robot_base_m + point_in_base_m;
}

StereoSignal diffuseNoise(std::size_t samples, double distance_m, double speed_of_sound_mps, double sample_rate_Hz,
                          std::uint64_t seed) {
  RandomStream random(seed);
  detail::RealFft fft(detail::nextPowerOfTwo(std::max<std::size_t>(samples, 2)));
  std::vector<double> first(fft.size()), second(fft.size());
  for (double& value : first) value = random.normal();
  for (double& value : second) value = random.normal();
  const std::vector<std::complex<double>> left_spectrum = fft.forward(first);
  const std::vector<std::complex<double>> other_spectrum = fft.forward(second);
  std::vector<std::complex<double>> right_spectrum(fft.bins());
  for (std::size_t bin = 0; bin < fft.bins(); ++bin) {
    const double wave_number_rad_per_m =
        kTwoPi * static_cast<double>(bin) * sample_rate_Hz / static_cast<double>(fft.size()) / speed_of_sound_mps;
    const double kd = wave_number_rad_per_m * distance_m;
    const double coherence = kd < 1e-12 ? 1.0 : std::sin(kd) / kd;
    right_spectrum[bin] = coherence * left_spectrum[bin] + std::sqrt(1.0 - coherence * coherence) * other_spectrum[bin];
  }
  StereoSignal noise;
  noise.sample_rate_Hz = sample_rate_Hz;
  noise.left.assign(first.begin(), first.begin() + static_cast<long>(samples));
  noise.right = fft.inverse(right_spectrum);
  noise.right.resize(samples);
  return noise;
}

StereoSignal renderScene(std::span<const SceneSource> sources, const MicrophonePair& pair, const SceneSettings& settings,
                         std::uint64_t seed) {
  if (!(settings.duration_s > 0.0)) throw std::invalid_argument("renderScene: duration must be positive");
  ImageSourceSettings image_sources = settings.image_sources;
  image_sources.speed_of_sound_mps = pair.speed_of_sound_mps;
  image_sources.sample_rate_Hz = pair.sample_rate_Hz;
  const auto samples = static_cast<std::size_t>(std::ceil(settings.duration_s * pair.sample_rate_Hz));
  StereoSignal scene{std::vector<double>(samples, 0.0), std::vector<double>(samples, 0.0), pair.sample_rate_Hz};
  std::vector<char> active(samples, 0);
  const Eigen::Vector3d left_m =
      baseToRoom_m(yawBodyToBase_m(pair.left_m, settings.yaw_rad, settings.base_to_yaw_m), settings);
  const Eigen::Vector3d right_m =
      baseToRoom_m(yawBodyToBase_m(pair.right_m, settings.yaw_rad, settings.base_to_yaw_m), settings);
  for (const SceneSource& source : sources) {
    const auto start = static_cast<std::size_t>(std::max(0.0, std::round(source.start_s * pair.sample_rate_Hz)));
    addInto(scene.left,
            detail::convolve(source.signal, roomImpulseResponse(settings.room, source.position_m, left_m, image_sources)),
            start);
    addInto(scene.right,
            detail::convolve(source.signal, roomImpulseResponse(settings.room, source.position_m, right_m, image_sources)),
            start);
    const double arrival_s = source.start_s + (source.position_m - left_m).norm() / pair.speed_of_sound_mps;
    const auto first = static_cast<std::size_t>(std::round(arrival_s * pair.sample_rate_Hz));
    for (std::size_t index = first; index < std::min(samples, first + source.signal.size()); ++index) active[index] = 1;
  }
  if (std::isfinite(settings.snr_dB)) {
    const double signal_power = meanSquare(scene.left, active);
    const double noise_scale = std::sqrt(signal_power * std::pow(10.0, -settings.snr_dB / 10.0));
    const StereoSignal noise = diffuseNoise(samples, pair.distance_m(), pair.speed_of_sound_mps, pair.sample_rate_Hz,
                                            seed);
    for (std::size_t index = 0; index < samples; ++index) {
      scene.left[index] += noise_scale * noise.left[index];
      scene.right[index] += noise_scale * noise.right[index];
    }
  }
  return scene;
}

std::vector<double> resample(std::span<const double> signal, double from_Hz, double to_Hz) {
  if (!(from_Hz > 0.0) || !(to_Hz > 0.0)) throw std::invalid_argument("resample: rates must be positive");
  if (from_Hz == to_Hz) return {signal.begin(), signal.end()};
  constexpr int kHalfWidth = 32;
  // The cut-off as a share of the input's Nyquist frequency: below the output's when down-sampling.
  const double cutoff = 0.95 * std::min(1.0, to_Hz / from_Hz);
  const double reach = kHalfWidth / cutoff;  // in input samples
  const auto output_size = static_cast<std::size_t>(std::floor(static_cast<double>(signal.size()) * to_Hz / from_Hz));
  std::vector<double> output(output_size);
  const long last = static_cast<long>(signal.size()) - 1;
  for (std::size_t index = 0; index < output_size; ++index) {
    const double position = static_cast<double>(index) * from_Hz / to_Hz;
    const long first = std::max(0L, static_cast<long>(std::ceil(position - reach)));
    const long end = std::min(last, static_cast<long>(std::floor(position + reach)));
    double sum = 0.0;
    for (long tap = first; tap <= end; ++tap) {
      const double offset = static_cast<double>(tap) - position;
      const double x = std::numbers::pi * cutoff * offset;
      const double sinc = std::abs(x) < 1e-12 ? 1.0 : std::sin(x) / x;
      const double window = 0.5 + 0.5 * std::cos(std::numbers::pi * offset / reach);
      sum += signal[static_cast<std::size_t>(tap)] * cutoff * sinc * window;
    }
    output[index] = sum;
  }
  return output;
}

}  // namespace doggy::sound
