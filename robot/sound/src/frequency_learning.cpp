#include "doggy/sound/frequency_learning.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "real_fft.hpp"

namespace doggy::sound {

FrequencyLearningFilter::FrequencyLearningFilter(double sample_rate_Hz, const FrequencyLearningSettings& settings)
    : sample_rate_Hz_(sample_rate_Hz), settings_(settings) {
  if (settings.frame_samples < 8 || settings.frame_samples % 2 != 0) {
    throw std::invalid_argument("FrequencyLearningFilter: frames need an even number of at least 8 samples");
  }
  if (!(sample_rate_Hz > 0.0) || !(settings.learning_time_constant_s > 0.0)) {
    throw std::invalid_argument("FrequencyLearningFilter: sample rate and time constant must be positive");
  }
  window_.resize(settings.frame_samples);
  for (std::size_t index = 0; index < window_.size(); ++index) {  // periodic Hann: hops of half a frame sum to 1
    window_[index] = 0.5 - 0.5 * std::cos(2.0 * std::numbers::pi * static_cast<double>(index) /
                                          static_cast<double>(window_.size()));
  }
  fft_ = std::make_unique<detail::RealFft>(settings.frame_samples);
  learned_magnitude_.assign(bins(), 0.0);
  gains_.assign(bins(), 1.0);
}

FrequencyLearningFilter::~FrequencyLearningFilter() = default;
FrequencyLearningFilter::FrequencyLearningFilter(FrequencyLearningFilter&&) noexcept = default;
FrequencyLearningFilter& FrequencyLearningFilter::operator=(FrequencyLearningFilter&&) noexcept = default;

double FrequencyLearningFilter::binFrequency_Hz(std::size_t bin) const {
  return static_cast<double>(bin) * sample_rate_Hz_ / static_cast<double>(settings_.frame_samples);
}

double FrequencyLearningFilter::process(std::span<const double> frame) {
  if (frame.size() != settings_.frame_samples) {
    throw std::invalid_argument("FrequencyLearningFilter::process: a frame of the wrong size");
  }
  std::vector<double> windowed(frame.begin(), frame.end());
  for (std::size_t index = 0; index < windowed.size(); ++index) windowed[index] *= window_[index];
  const std::vector<std::complex<double>> spectrum = fft_->forward(windowed);
  // The running mean until τ's worth of frames is seen, then the exponential memory: the memory
  // is the mean of what was heard from the first frames on, not the first frame's chance values.
  ++frames_seen_;
  const double learning_rate = std::max(1.0 / static_cast<double>(frames_seen_),
                                        static_cast<double>(hopSamples()) / sample_rate_Hz_ /
                                            settings_.learning_time_constant_s);
  double energy = 0.0;
  for (std::size_t bin = 0; bin < bins(); ++bin) {
    const double magnitude = std::abs(spectrum[bin]);
    const double gain = magnitude > 0.0 ? 1.0 - learned_magnitude_[bin] / magnitude : settings_.minimum_gain;
    gains_[bin] = std::clamp(gain, settings_.minimum_gain, 1.0);
    energy += gains_[bin] * gains_[bin] * magnitude * magnitude;
    learned_magnitude_[bin] += (magnitude - learned_magnitude_[bin]) * learning_rate;
  }
  return energy;
}

double FrequencyLearningFilter::gainAt(double frequency_Hz) const {
  const double position = std::clamp(frequency_Hz / binFrequency_Hz(1), 0.0, static_cast<double>(bins() - 1));
  const auto lower = static_cast<std::size_t>(std::floor(position));
  const std::size_t upper = std::min(lower + 1, bins() - 1);
  const double fraction = position - static_cast<double>(lower);
  return (1.0 - fraction) * gains_[lower] + fraction * gains_[upper];
}

double energyLevel_dB(double energy) {
  constexpr double kSilenceEnergy = 1e-30;
  return 10.0 * std::log10(std::max(energy, kSilenceEnergy));
}

OnsetDetector::OnsetDetector(double frame_period_s, const OnsetSettings& settings)
    : frame_period_s_(frame_period_s), settings_(settings) {
  if (!(frame_period_s > 0.0) || !(settings.floor_time_constant_s > 0.0)) {
    throw std::invalid_argument("OnsetDetector: frame period and time constant must be positive");
  }
}

bool OnsetDetector::update(double energy, double time_s) {
  last_dB_ = energyLevel_dB(energy);
  if (frames_seen_ == 0) start_time_s_ = time_s;
  ++frames_seen_;
  const bool warm = time_s - start_time_s_ >= settings_.warm_up_s;
  const bool above = last_dB_ > floor_dB_ + settings_.threshold_dB;
  const bool rested = !any_onset_ || time_s - last_onset_s_ >= settings_.refractory_s;
  // One onset per sound: the next needs the level back below the threshold first.
  const bool onset = above && warm && rested && !in_sound_;
  if (onset) {
    last_onset_s_ = time_s;
    any_onset_ = true;
  }
  in_sound_ = warm && above;
  // While warming up the floor is the running mean of the levels; then an exponential memory that
  // learns a loud frame only up to threshold/2 above itself.
  const double learned_dB = warm ? std::min(last_dB_, floor_dB_ + 0.5 * settings_.threshold_dB) : last_dB_;
  const double rate = std::max(warm ? 0.0 : 1.0 / static_cast<double>(frames_seen_),
                               frame_period_s_ / settings_.floor_time_constant_s);
  floor_dB_ += (learned_dB - floor_dB_) * rate;
  return onset;
}

}  // namespace doggy::sound
