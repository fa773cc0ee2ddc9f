#include "doggy/calibration/calibration_log.hpp"

#include <cmath>

#include <fmt/format.h>

namespace doggy::calibration {

std::optional<std::string> findLogProblem(const CalibrationLog& log, double sample_time_s,
                                          std::size_t minimum_samples) {
  const std::vector<CalibrationSample>& samples = log.samples;
  if (!(sample_time_s > 0.0) || !std::isfinite(sample_time_s)) {
    return fmt::format("the sample time must be positive, got {}", sample_time_s);
  }
  if (samples.size() < minimum_samples) {
    return fmt::format("{} samples, need at least {}", samples.size(), minimum_samples);
  }
  const bool currents = samples.front().current_A.has_value();
  for (std::size_t n = 0; n < samples.size(); ++n) {
    const CalibrationSample& s = samples[n];
    if (!std::isfinite(s.time_s)) return fmt::format("row {}: time_s is not finite", n);
    if (!s.pwm.allFinite()) return fmt::format("row {}: pwm is not finite", n);
    if (s.pwm.cwiseAbs().maxCoeff() > 1.0) {
      return fmt::format("row {}: pwm {:g} is outside [-1, 1]", n, s.pwm.cwiseAbs().maxCoeff());
    }
    if (!s.body_gyro_rad_per_s.allFinite()) return fmt::format("row {}: body gyro is not finite", n);
    if (!s.head_gyro_rad_per_s.allFinite()) return fmt::format("row {}: head gyro is not finite", n);
    if (s.current_A.has_value() != currents) {
      return fmt::format("row {}: currents must be given in every row or in none", n);
    }
    if (currents && !s.current_A->allFinite()) return fmt::format("row {}: current is not finite", n);
    if (n > 0) {
      const double step_s = s.time_s - samples[n - 1].time_s;
      if (!(step_s > 0.0)) {
        return fmt::format("row {}: time {:g} s does not increase (previous {:g} s)", n, s.time_s, samples[n - 1].time_s);
      }
      if (std::abs(step_s - sample_time_s) > kLogTimeStepTolerance * sample_time_s) {
        return fmt::format("row {}: time step {:g} s differs from the sample time {:g} s by more than 1 % "
                           "(a gap or jitter; the model integrates one sample time per row)",
                           n, step_s, sample_time_s);
      }
    }
  }
  return std::nullopt;
}

}  // namespace doggy::calibration
