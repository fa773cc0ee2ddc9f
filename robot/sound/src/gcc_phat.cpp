#include "doggy/sound/gcc_phat.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <fmt/format.h>

#include "real_fft.hpp"

namespace doggy::sound {
namespace {

// Bins whose cross-spectrum magnitude is below this share of the largest carry no phase worth
// keeping (zero-padding, silence); dividing by their magnitude would amplify round-off.
constexpr double kNegligibleMagnitudeRatio = 1e-12;
// Local maxima this close to the main peak (in samples) belong to its main lobe, not a rival.
constexpr long kMainLobeHalfWidth_samples = 2;
constexpr int kNewtonIterations = 8;
// ε of the regularised phase transform as a share of the mean cross-spectrum magnitude: bins 20 dB
// below the mean count a tenth, bins at the mean fully.
constexpr double kRegularisationShare = 0.01;
// The share of the frame at each end under a cosine taper (a Tukey window): the channels of a
// delayed sound differ at the frame's ends by the delay's worth of samples, and the hard edges
// spread that difference over every bin's phase. 5 % of 30 ms is 1.5 ms, within the lead the
// localiser leaves before a sound's start.
constexpr double kTaperShare = 0.05;

std::vector<double> tapered(std::span<const double> signal) {
  std::vector<double> result(signal.begin(), signal.end());
  const auto taper = static_cast<std::size_t>(kTaperShare * static_cast<double>(signal.size()));
  for (std::size_t index = 0; index < taper; ++index) {
    const double weight = 0.5 - 0.5 * std::cos(std::numbers::pi * (static_cast<double>(index) + 0.5) / static_cast<double>(taper));
    result[index] *= weight;
    result[result.size() - 1 - index] *= weight;
  }
  return result;
}

}  // namespace

GccPhat::GccPhat(std::size_t frame_samples, double sample_rate_Hz, double max_delay_s, SubsampleMethod method)
    : frame_samples_(frame_samples), sample_rate_Hz_(sample_rate_Hz), max_delay_s_(max_delay_s), method_(method) {
  if (frame_samples < 4) throw std::invalid_argument("GccPhat: a frame needs at least 4 samples");
  if (!(sample_rate_Hz > 0.0) || !(max_delay_s >= 0.0)) {
    throw std::invalid_argument("GccPhat: sample rate must be positive and the delay bound non-negative");
  }
  fft_ = std::make_unique<detail::RealFft>(detail::nextPowerOfTwo(2 * frame_samples));
}

GccPhat::~GccPhat() = default;
GccPhat::GccPhat(GccPhat&&) noexcept = default;
GccPhat& GccPhat::operator=(GccPhat&&) noexcept = default;

std::size_t GccPhat::bins() const { return fft_->bins(); }

double GccPhat::binFrequency_Hz(std::size_t bin) const {
  return static_cast<double>(bin) * sample_rate_Hz_ / static_cast<double>(fft_->size());
}

DelayEstimate GccPhat::estimate(std::span<const double> left, std::span<const double> right,
                                std::span<const double> bin_weights) {
  if (left.size() != right.size() || left.size() > frame_samples_ || left.empty()) {
    throw std::invalid_argument(fmt::format("GccPhat: channels of {} and {} samples for frames of at most {}",
                                            left.size(), right.size(), frame_samples_));
  }
  if (!bin_weights.empty() && bin_weights.size() != bins()) {
    throw std::invalid_argument(fmt::format("GccPhat: {} weights for {} bins", bin_weights.size(), bins()));
  }
  const std::vector<std::complex<double>> left_spectrum = fft_->forward(tapered(left));
  const std::vector<std::complex<double>> right_spectrum = fft_->forward(tapered(right));
  const std::size_t bin_count = bins();
  std::vector<std::complex<double>> cross(bin_count);
  double largest_magnitude = 0.0, mean_magnitude = 0.0;
  for (std::size_t bin = 0; bin < bin_count; ++bin) {
    cross[bin] = right_spectrum[bin] * std::conj(left_spectrum[bin]);
    largest_magnitude = std::max(largest_magnitude, std::abs(cross[bin]));
    mean_magnitude += std::abs(cross[bin]) / static_cast<double>(bin_count);
  }
  // The phase transform, regularised: C / (|C| + ε) keeps only the phase where the channels carry
  // sound and fades out bins far below the mean (a band the sound does not reach holds only
  // leakage, whose phase says nothing about the delay). DC carries no delay.
  const double regularisation = kRegularisationShare * mean_magnitude;
  weighted_phase_.assign(bin_count, {0.0, 0.0});
  weight_sum_ = 0.0;
  for (std::size_t bin = 1; bin < bin_count; ++bin) {
    const double magnitude = std::abs(cross[bin]);
    if (!(magnitude > kNegligibleMagnitudeRatio * largest_magnitude)) continue;
    const double weight = (bin_weights.empty() ? 1.0 : bin_weights[bin]) / (magnitude + regularisation);
    const double multiplicity = (bin == bin_count - 1) ? 1.0 : 2.0;  // the Nyquist bin has no mirror
    weighted_phase_[bin] = cross[bin] * weight;
    weight_sum_ += multiplicity * weight * magnitude;  // so a pure delay peaks at 1
  }
  DelayEstimate result;
  if (!(weight_sum_ > 0.0)) return result;  // silence: no phase anywhere, no delay, no confidence

  // r[n] = N · IFFT / Σ weights: the normalised correlation at integer lags (1 for a pure delay).
  std::vector<double> circular = fft_->inverse(weighted_phase_);
  const double scale = static_cast<double>(fft_->size()) / weight_sum_;
  const long size = static_cast<long>(fft_->size());
  const long max_lag = static_cast<long>(std::ceil(max_delay_s_ * sample_rate_Hz_));
  std::vector<double> correlation(static_cast<std::size_t>(2 * max_lag + 1));
  for (long lag = -max_lag; lag <= max_lag; ++lag) {
    correlation[static_cast<std::size_t>(lag + max_lag)] = scale * circular[static_cast<std::size_t>((lag + size) % size)];
  }
  const auto peak = std::max_element(correlation.begin(), correlation.end());
  const long peak_index = peak - correlation.begin();
  result.peak_height = *peak;
  for (long index = 1; index + 1 < static_cast<long>(correlation.size()); ++index) {
    const double value = correlation[static_cast<std::size_t>(index)];
    const bool local_maximum = value >= correlation[static_cast<std::size_t>(index - 1)] &&
                               value >= correlation[static_cast<std::size_t>(index + 1)];
    if (local_maximum && std::abs(index - peak_index) > kMainLobeHalfWidth_samples) {
      result.second_peak_height = std::max(result.second_peak_height, value);
    }
  }
  result.confidence = result.peak_height > 0.0 ? std::clamp(1.0 - result.second_peak_height / result.peak_height, 0.0, 1.0) : 0.0;
  const double peak_lag_samples = refinePeak(correlation, peak_index);
  result.delay_s = std::clamp((peak_lag_samples - static_cast<double>(max_lag)) / sample_rate_Hz_, -max_delay_s_, max_delay_s_);
  if (method_ == SubsampleMethod::kBandLimited) {
    result.peak_height = correlationAt(result.delay_s * sample_rate_Hz_);
  }
  return result;
}

double GccPhat::refinePeak(const std::vector<double>& correlation, long peak_index) const {
  const long last = static_cast<long>(correlation.size()) - 1;
  double offset_samples = 0.0;
  if (peak_index > 0 && peak_index < last) {
    const double before = correlation[static_cast<std::size_t>(peak_index - 1)];
    const double at = correlation[static_cast<std::size_t>(peak_index)];
    const double after = correlation[static_cast<std::size_t>(peak_index + 1)];
    const double curvature = before - 2.0 * at + after;
    if (curvature < 0.0) offset_samples = std::clamp(0.5 * (before - after) / curvature, -0.5, 0.5);
  }
  const double max_lag = static_cast<double>(last / 2);
  double lag_samples = static_cast<double>(peak_index) - max_lag + offset_samples;
  if (method_ == SubsampleMethod::kBandLimited) {
    // Newton on r'(τ) = 0 from the parabola's vertex, kept within the integer peak's ±1 sample.
    const double integer_lag = static_cast<double>(peak_index) - max_lag;
    for (int iteration = 0; iteration < kNewtonIterations; ++iteration) {
      const double curvature = correlationCurvature(lag_samples);
      if (!(curvature < 0.0)) break;  // not near a maximum: keep the parabola's answer
      const double step = -correlationSlope(lag_samples) / curvature;
      lag_samples = std::clamp(lag_samples + step, integer_lag - 1.0, integer_lag + 1.0);
      if (std::abs(step) < 1e-9) break;
    }
  }
  return lag_samples + max_lag;
}

// r(τ) = Σ_k m_k Re(C_k e^{iω_k τ}) / Σ_k m_k w_k with ω_k = 2πk/N and m_k the bin's multiplicity
// (2, or 1 at Nyquist): the inverse transform at any real lag, so its derivatives are analytic.
double GccPhat::correlationAt(double lag_samples) const {
  if (!(weight_sum_ > 0.0)) return 0.0;
  const double bin_rate = 2.0 * std::numbers::pi / static_cast<double>(fft_->size());
  double sum = 0.0;
  for (std::size_t bin = 1; bin < weighted_phase_.size(); ++bin) {
    const double multiplicity = (bin == weighted_phase_.size() - 1) ? 1.0 : 2.0;
    const double phase = bin_rate * static_cast<double>(bin) * lag_samples;
    sum += multiplicity * (weighted_phase_[bin] * std::polar(1.0, phase)).real();
  }
  return sum / weight_sum_;
}

double GccPhat::correlationSlope(double lag_samples) const {
  const double bin_rate = 2.0 * std::numbers::pi / static_cast<double>(fft_->size());
  double sum = 0.0;
  for (std::size_t bin = 1; bin < weighted_phase_.size(); ++bin) {
    const double multiplicity = (bin == weighted_phase_.size() - 1) ? 1.0 : 2.0;
    const double frequency = bin_rate * static_cast<double>(bin);
    sum -= multiplicity * frequency * (weighted_phase_[bin] * std::polar(1.0, frequency * lag_samples)).imag();
  }
  return sum / weight_sum_;
}

double GccPhat::correlationCurvature(double lag_samples) const {
  const double bin_rate = 2.0 * std::numbers::pi / static_cast<double>(fft_->size());
  double sum = 0.0;
  for (std::size_t bin = 1; bin < weighted_phase_.size(); ++bin) {
    const double multiplicity = (bin == weighted_phase_.size() - 1) ? 1.0 : 2.0;
    const double frequency = bin_rate * static_cast<double>(bin);
    sum -= multiplicity * frequency * frequency *
           (weighted_phase_[bin] * std::polar(1.0, frequency * lag_samples)).real();
  }
  return sum / weight_sum_;
}

}  // namespace doggy::sound
