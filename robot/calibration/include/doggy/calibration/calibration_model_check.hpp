#pragma once
// The statistics of the calibration's model-mismatch test (calibration.hpp, ModelCheck): whether
// the normalised residuals at the solution look like the white, unit-variance noise the
// covariance (JᵀJ)⁻¹ assumes. A model that lacks an effect of the log (the Coriolis terms, say)
// leaves a smooth, systematic misfit: residuals larger than their σ and correlated from sample to
// sample. The covariance then claims far more independent information than the log holds.
//
// Pure functions on sample series, tested on synthetic series of known correlation
// (tests/unit/test_calibration.cpp). Under white noise the ρ_k of N samples are nearly
// independent with standard deviation 1/√N, so Σ_{k=1}^{L} ρ_k has standard deviation √(L/N):
// the whiteness bound of ModelCheck.

#include <cstddef>
#include <vector>

namespace doggy::calibration {

/// ρ_k for k = 1 … max_lag of `series` about its mean (the usual estimator: lag products
/// divided by the N-term variance sum). Zeros for a constant series.
std::vector<double> autocorrelation(const std::vector<double>& series, int max_lag);

/// The standard normal quantile Φ⁻¹(p) for p in (0, 1) (Newton on erfc, to 1e-12).
double normalQuantile(double probability);

/// The integrated correlation time τ = 1 + 2 Σ ρ_k summed over the initial positive sequence
/// (Geyer 1992: the pairs ρ_{2m} + ρ_{2m+1}, ρ_0 = 1, while positive), so that N samples carry
/// the information of N / τ independent ones. At least 1 (a negatively correlated series would
/// claim more than N; the check does not shrink σ). `resolved` is false when the sequence is
/// still positive at the last lag of `rho`: the correlation outlasts the window and τ is only a
/// lower bound.
struct CorrelationTime {
  double tau = 1.0;
  bool resolved = true;
};
CorrelationTime integratedCorrelationTime(const std::vector<double>& rho);

}  // namespace doggy::calibration
