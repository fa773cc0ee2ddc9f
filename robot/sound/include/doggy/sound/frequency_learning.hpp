#pragma once
// The two adaptations of the thesis' detector (§6.2): the frequency-learning filter, which learns
// the frequencies that are always heard and damps them, and the onset detector, which compares
// each frame's energy with a slowly tracked noise floor (the environment's noise level).
// docs/sound.md has the rules and the time constants.

#include <cstddef>
#include <memory>
#include <span>
#include <vector>

namespace doggy::sound {

namespace detail {
class RealFft;
}

struct FrequencyLearningSettings {
  std::size_t frame_samples = 1024;  ///< Hann-windowed frames, hop half a frame (10.7 ms at 48 kHz)
  /// τ of the learned long-term magnitude: long against a clap (60 ms moves it by 1.5 %), short
  /// against a change of scene (a fan switched on is learned within about 3 τ).
  double learning_time_constant_s = 4.0;
  /// The floor of the gain: a learned tone is damped by 20 dB, not removed (it may hide a sound).
  double minimum_gain = 0.1;
};

/// Per frequency bin k a learned long-term magnitude M_k, M_k ← M_k + (|X_k| − M_k) r with
/// r = max(1/n, hop/τ) at the n-th frame (the running mean at first, then a memory of τ), and
/// the gain G_k = max(g_min, 1 − M_k / |X_k|) (magnitude spectral subtraction of what is always
/// heard): a constant tone has |X_k| ≈ M_k and is damped to g_min, a clap has |X_k| ≫ M_k and
/// passes with G_k ≈ 1. The gains come from the magnitudes learned before the frame.
class FrequencyLearningFilter {
 public:
  FrequencyLearningFilter(double sample_rate_Hz, const FrequencyLearningSettings& settings = {});
  ~FrequencyLearningFilter();
  FrequencyLearningFilter(FrequencyLearningFilter&&) noexcept;
  FrequencyLearningFilter& operator=(FrequencyLearningFilter&&) noexcept;

  std::size_t frameSamples() const { return settings_.frame_samples; }
  std::size_t hopSamples() const { return settings_.frame_samples / 2; }
  std::size_t bins() const { return settings_.frame_samples / 2 + 1; }
  double binFrequency_Hz(std::size_t bin) const;

  /// Filters one frame (frameSamples() samples, windowed here) and learns from it. Returns the
  /// frame's energy after the gains, Σ_k |G_k X_k|² (the onset detector's input).
  double process(std::span<const double> frame);

  /// The gains applied to the last frame, and the gain at any frequency (linear between bins).
  const std::vector<double>& gains() const { return gains_; }
  double gainAt(double frequency_Hz) const;
  const std::vector<double>& learnedMagnitude() const { return learned_magnitude_; }

 private:
  double sample_rate_Hz_;
  FrequencyLearningSettings settings_;
  std::vector<double> window_;
  std::unique_ptr<detail::RealFft> fft_;
  std::vector<double> learned_magnitude_;
  std::vector<double> gains_;
  long frames_seen_ = 0;
};

struct OnsetSettings {
  double threshold_dB = 10.0;          ///< a frame this far above the floor is an onset
  double floor_time_constant_s = 1.0;  ///< τ of the tracked floor (log energy)
  /// The floor learns a loud frame only up to threshold/2 above itself, so a clap lifts it by a
  /// fraction of a decibel while a lasting louder scene is followed at threshold/2 per τ.
  double refractory_s = 0.25;  ///< no second onset within this time (a clap's reverberation)
  double warm_up_s = 0.5;      ///< no onset before the floor (and the filter) have learned
};

/// The adaptive noise floor on the log energy L of each frame: the running mean of L during the
/// warm-up, then L_floor ← L_floor + (min(L, L_floor + threshold/2) − L_floor) hop/τ. An onset is
/// a frame above L_floor + threshold after the warm-up, at least refractory_s after the last one,
/// and after the level has been below the threshold again (one onset per sound).
class OnsetDetector {
 public:
  OnsetDetector(double frame_period_s, const OnsetSettings& settings = {});

  /// One frame's energy at `time_s`; true when it is an onset.
  bool update(double energy, double time_s);
  double floorLevel_dB() const { return floor_dB_; }
  double lastLevel_dB() const { return last_dB_; }

 private:
  double frame_period_s_;
  OnsetSettings settings_;
  double floor_dB_ = 0.0;
  double last_dB_ = 0.0;
  double start_time_s_ = 0.0;
  double last_onset_s_ = 0.0;
  long frames_seen_ = 0;
  bool any_onset_ = false;
  bool in_sound_ = false;
};

/// 10 log10 of an energy, with a floor far below any real signal so silence stays finite.
double energyLevel_dB(double energy);

}  // namespace doggy::sound
