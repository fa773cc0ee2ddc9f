#pragma once
// The time difference between two channels by the generalised cross-correlation with the phase
// transform (GCC-PHAT, Knapp & Carter 1976): the cross-spectrum R(f) L*(f) divided by its
// magnitude keeps only the phase, so the correlation of a delayed copy is a sharp peak at the
// delay whatever the sound's spectrum. The thesis correlates the two channels (§6.2); PHAT is
// the standard whitening that makes the peak sharp in a reverberant room. Regularised,
// C / (|C| + ε) with ε 1 % of the mean |C|, so bins without sound fade out instead of adding
// leakage's random phases; the channels are tapered over 5 % at each end. docs/sound.md.

#include <complex>
#include <cstddef>
#include <memory>
#include <span>
#include <vector>

namespace doggy::sound {

namespace detail {
class RealFft;
}

/// How the delay between integer lags is found.
enum class SubsampleMethod {
  kParabolic,    ///< the vertex of the parabola through the peak and its two neighbours
  kBandLimited,  ///< the maximum of the band-limited correlation itself (Newton on its derivative)
};

struct DelayEstimate {
  double delay_s = 0.0;             ///< arrival at the right − arrival at the left
  double peak_height = 0.0;         ///< normalised PHAT correlation at the peak: 1 for a pure delay
  double second_peak_height = 0.0;  ///< the highest other local maximum within the lag window
  /// 1 − second / peak, in [0, 1]: 0 for two equal peaks (or none), near 1 for one clear peak.
  double confidence = 0.0;
};

class GccPhat {
 public:
  /// Channels of up to `frame_samples` samples, zero-padded to twice that (a linear, not circular,
  /// correlation); lags limited to |Δt| ≤ max_delay_s (d / c, the physically possible ones).
  GccPhat(std::size_t frame_samples, double sample_rate_Hz, double max_delay_s,
          SubsampleMethod method = SubsampleMethod::kBandLimited);
  ~GccPhat();
  GccPhat(GccPhat&&) noexcept;
  GccPhat& operator=(GccPhat&&) noexcept;

  /// The number of frequency bins the weights below refer to, and the frequency of one.
  std::size_t bins() const;
  double binFrequency_Hz(std::size_t bin) const;

  /// The delay of `right` against `left` (equal sizes, at most frame_samples). `bin_weights`
  /// (bins() values in [0, 1], or empty for all 1) weight the phase-only cross-spectrum, e.g.
  /// the frequency-learning filter's gains. Throws std::invalid_argument on mismatched sizes.
  DelayEstimate estimate(std::span<const double> left, std::span<const double> right,
                         std::span<const double> bin_weights = {});

  /// The band-limited normalised correlation of the last estimate at a lag in samples (any real
  /// value): the function the peak search maximises.
  double correlationAt(double lag_samples) const;

 private:
  double correlationSlope(double lag_samples) const;
  double correlationCurvature(double lag_samples) const;
  double refinePeak(const std::vector<double>& correlation, long peak_lag) const;

  std::size_t frame_samples_;
  double sample_rate_Hz_;
  double max_delay_s_;
  SubsampleMethod method_;
  std::unique_ptr<detail::RealFft> fft_;
  std::vector<std::complex<double>> weighted_phase_;  // the last estimate's weighted cross-spectrum
  double weight_sum_ = 0.0;                           // its normaliser
};

}  // namespace doggy::sound
