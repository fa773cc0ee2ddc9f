#include "doggy/sound/localiser.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace doggy::sound {
namespace {

// A start block is the sound's start when its energy is 4 times (6 dB) the mean energy of the
// blocks before the onset frame: far above a stationary noise's block-to-block spread (about
// ±1 dB for blocks of 120 samples), well below a clap's rise.
constexpr double kStartRatio = 4.0;

/// The pair as the localiser needs it, or std::invalid_argument naming what is wrong.
const MicrophonePair& checkedPair(const MicrophonePair& pair) {
  if (!(pair.distance_m() > 0.0) || !std::isfinite(pair.distance_m())) {
    throw std::invalid_argument("Localiser: the two microphones must be at different, finite positions");
  }
  if (!(pair.speed_of_sound_mps > 0.0) || !(pair.sample_rate_Hz > 0.0)) {
    throw std::invalid_argument("Localiser: the speed of sound and the sample rate must be positive");
  }
  return pair;
}

std::size_t samplesOf(double duration_s, double sample_rate_Hz) {
  return static_cast<std::size_t>(std::lround(duration_s * sample_rate_Hz));
}

}  // namespace

Localiser::Localiser(const MicrophonePair& pair, const LocaliserSettings& settings)
    : pair_(checkedPair(pair)),
      settings_(settings),
      left_filter_(pair.sample_rate_Hz, settings.filter),
      right_filter_(pair.sample_rate_Hz, settings.filter),
      onsets_(static_cast<double>(settings.filter.frame_samples / 2) / pair.sample_rate_Hz, settings.onset),
      window_samples_(std::max<std::size_t>(samplesOf(settings.window_s, pair.sample_rate_Hz), 8)),
      gcc_(window_samples_, pair.sample_rate_Hz, pair.maxDelay_s(), settings.subsample) {}

std::vector<DirectionEstimate> Localiser::push(std::span<const double> left, std::span<const double> right) {
  if (left.size() != right.size()) throw std::invalid_argument("Localiser::push: channels of different lengths");
  left_.insert(left_.end(), left.begin(), left.end());
  right_.insert(right_.end(), right.begin(), right.end());
  detectOnsets();
  std::vector<DirectionEstimate> estimates = localiseReady(false);
  trim();
  return estimates;
}

std::vector<DirectionEstimate> Localiser::finish() { return localiseReady(true); }

// Each channel has its own filter and the detector hears the sum of their energies. The
// channels' mean would be a comb filter: a sound from the side, delayed by Δt between the
// microphones, loses the frequencies near odd multiples of 1/(2Δt) (1.25 kHz at 0.4 ms, where
// vowels are loudest) and could pass unheard.
void Localiser::detectOnsets() {
  const std::size_t frame = left_filter_.frameSamples();
  const std::int64_t buffer_end = buffer_start_ + static_cast<std::int64_t>(left_.size());
  while (next_frame_ + static_cast<std::int64_t>(frame) <= buffer_end) {
    const auto offset = static_cast<std::size_t>(next_frame_ - buffer_start_);
    const double energy = left_filter_.process(std::span<const double>(left_.data() + offset, frame)) +
                          right_filter_.process(std::span<const double>(right_.data() + offset, frame));
    const double time_s = static_cast<double>(next_frame_) / pair_.sample_rate_Hz;
    if (onsets_.update(energy, time_s)) pending_.push_back(onsetAt(next_frame_));
    next_frame_ += static_cast<std::int64_t>(left_filter_.hopSamples());
  }
}

Localiser::PendingOnset Localiser::onsetAt(std::int64_t frame_start) const {
  PendingOnset onset;
  const auto lead = static_cast<std::int64_t>(samplesOf(settings_.lead_s, pair_.sample_rate_Hz));
  onset.window_start = std::max(buffer_start_, soundStart(frame_start) - lead);
  if (settings_.weight_by_learned_gains) {  // a bin damped in either channel is damped in the pair
    onset.weights.resize(gcc_.bins());
    for (std::size_t bin = 0; bin < gcc_.bins(); ++bin) {
      const double frequency_Hz = gcc_.binFrequency_Hz(bin);
      onset.weights[bin] = 0.5 * (left_filter_.gainAt(frequency_Hz) + right_filter_.gainAt(frequency_Hz));
    }
  }
  onset.level_above_floor_dB = onsets_.lastLevel_dB() - onsets_.floorLevel_dB();
  return onset;
}

double Localiser::energyOf(std::int64_t start, std::size_t count) const {
  const auto offset = static_cast<std::size_t>(start - buffer_start_);
  double energy = 0.0;
  for (std::size_t index = offset; index < offset + count; ++index) {
    energy += left_[index] * left_[index] + right_[index] * right_[index];
  }
  return energy;
}

// The onset frame starts at `frame_start`; the frame before it was quiet. The blocks of the half
// frame before it give the noise's block energy; the sound starts at the first block of the
// onset frame above kStartRatio times that (the frame's middle when none is).
std::int64_t Localiser::soundStart(std::int64_t frame_start) const {
  const std::size_t block = std::max<std::size_t>(samplesOf(settings_.start_block_s, pair_.sample_rate_Hz), 1);
  const std::size_t frame = left_filter_.frameSamples();
  const std::int64_t reference_start = std::max(buffer_start_, frame_start - static_cast<std::int64_t>(frame / 2));
  const std::size_t reference_blocks = static_cast<std::size_t>(frame_start - reference_start) / block;
  const std::int64_t fallback = frame_start + static_cast<std::int64_t>(frame / 2);
  if (reference_blocks == 0) return fallback;
  double reference_energy = 0.0;
  for (std::size_t index = 0; index < reference_blocks; ++index) {
    reference_energy += energyOf(reference_start + static_cast<std::int64_t>(index * block), block);
  }
  reference_energy /= static_cast<double>(reference_blocks);
  for (std::size_t start = 0; start + block <= frame; start += block) {
    const std::int64_t block_start = frame_start + static_cast<std::int64_t>(start);
    if (energyOf(block_start, block) > kStartRatio * reference_energy) return block_start;
  }
  return fallback;
}

std::vector<DirectionEstimate> Localiser::localiseReady(bool at_end) {
  std::vector<DirectionEstimate> estimates;
  const std::int64_t buffer_end = buffer_start_ + static_cast<std::int64_t>(left_.size());
  std::vector<PendingOnset> waiting;
  for (const PendingOnset& onset : pending_) {
    const std::int64_t available = buffer_end - onset.window_start;
    if (available >= static_cast<std::int64_t>(window_samples_)) {
      estimates.push_back(localise(onset, window_samples_));
    } else if (at_end && available >= 8) {
      estimates.push_back(localise(onset, static_cast<std::size_t>(available)));
    } else if (!at_end) {
      waiting.push_back(onset);
    }
  }
  pending_ = std::move(waiting);
  return estimates;
}

DirectionEstimate Localiser::localise(const PendingOnset& onset, std::size_t samples) {
  const auto offset = static_cast<std::size_t>(onset.window_start - buffer_start_);
  const std::span<const double> left(left_.data() + offset, samples);
  const std::span<const double> right(right_.data() + offset, samples);
  const DelayEstimate delay = gcc_.estimate(left, right, onset.weights);
  DirectionEstimate estimate;
  estimate.onset_time_s = static_cast<double>(onset.window_start) / pair_.sample_rate_Hz + settings_.lead_s;
  estimate.delay_s = delay.delay_s;
  estimate.angle_rad = angleFromDelay_rad(delay.delay_s, pair_.distance_m(), pair_.speed_of_sound_mps);
  estimate.body_bearing_rad = wrapAngle_rad(pair_.broadsideBearing_rad() + estimate.angle_rad);
  estimate.confidence = delay.confidence;
  estimate.peak_height = delay.peak_height;
  estimate.level_above_floor_dB = onset.level_above_floor_dB;
  return estimate;
}

// Keeps what a future frame, a sound start's reference blocks or a pending window may still need.
void Localiser::trim() {
  std::int64_t keep_from = next_frame_ - static_cast<std::int64_t>(left_filter_.frameSamples());
  for (const PendingOnset& onset : pending_) keep_from = std::min(keep_from, onset.window_start);
  const std::int64_t removable = keep_from - buffer_start_;
  // Erase in large pieces only: moving the buffer every call would cost more than it saves.
  if (removable <= static_cast<std::int64_t>(4 * (window_samples_ + left_filter_.frameSamples()))) return;
  left_.erase(left_.begin(), left_.begin() + removable);
  right_.erase(right_.begin(), right_.begin() + removable);
  buffer_start_ = keep_from;
}

std::vector<DirectionEstimate> localiseRecording(std::span<const double> left, std::span<const double> right,
                                                 const MicrophonePair& pair, const LocaliserSettings& settings) {
  Localiser localiser(pair, settings);
  std::vector<DirectionEstimate> estimates = localiser.push(left, right);
  const std::vector<DirectionEstimate> rest = localiser.finish();
  estimates.insert(estimates.end(), rest.begin(), rest.end());
  return estimates;
}

}  // namespace doggy::sound
