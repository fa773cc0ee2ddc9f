#include "doggy/calibration/calibration_model_check.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace doggy::calibration {

std::vector<double> autocorrelation(const std::vector<double>& series, int max_lag) {
  const std::size_t n = series.size();
  std::vector<double> rho(static_cast<std::size_t>(std::max(max_lag, 0)), 0.0);
  if (n < 2) return rho;
  double mean = 0.0;
  for (const double v : series) mean += v;
  mean /= static_cast<double>(n);
  std::vector<double> centred(n);
  double variance_sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    centred[i] = series[i] - mean;
    variance_sum += centred[i] * centred[i];
  }
  if (!(variance_sum > 0.0)) return rho;
  for (std::size_t k = 1; k <= rho.size() && k < n; ++k) {
    double sum = 0.0;
    for (std::size_t i = 0; i + k < n; ++i) sum += centred[i] * centred[i + k];
    rho[k - 1] = sum / variance_sum;
  }
  return rho;
}

double normalQuantile(double probability) {
  if (!(probability > 0.0 && probability < 1.0)) throw std::invalid_argument("normalQuantile: p must be in (0, 1)");
  // Φ(z) = erfc(−z/√2)/2; Newton from 0 converges monotonically (Φ is convex for z < 0 and
  // concave for z > 0), a few dozen steps at most for p down to 1e-300.
  double z = 0.0;
  for (int iteration = 0; iteration < 100; ++iteration) {
    const double cdf = 0.5 * std::erfc(-z / std::numbers::sqrt2);
    const double density = std::exp(-0.5 * z * z) / std::sqrt(2.0 * std::numbers::pi);
    const double step = (cdf - probability) / density;
    z -= step;
    if (std::abs(step) < 1e-12 * std::max(1.0, std::abs(z))) break;
  }
  return z;
}

CorrelationTime integratedCorrelationTime(const std::vector<double>& rho) {
  // τ = −1 + 2 Σ_m Γ_m with Γ_m = ρ_{2m} + ρ_{2m+1} (ρ_0 = 1), up to the first Γ_m ≤ 0: beyond
  // it the estimates are noise.
  const auto at = [&](std::size_t lag) { return lag == 0 ? 1.0 : rho[lag - 1]; };
  CorrelationTime result;
  double tau = -1.0;
  std::size_t lag = 0;
  for (; lag + 1 <= rho.size(); lag += 2) {
    const double pair = at(lag) + at(lag + 1);
    if (!(pair > 0.0)) break;
    tau += 2.0 * pair;
  }
  result.resolved = lag + 1 <= rho.size();
  result.tau = std::max(tau, 1.0);
  return result;
}

}  // namespace doggy::calibration
