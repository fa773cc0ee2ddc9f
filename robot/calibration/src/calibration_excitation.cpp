#include "doggy/calibration/calibration_excitation.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

namespace doggy::calibration {
namespace {
constexpr std::size_t kTones = 6;
constexpr std::array<double, kTones> kBaseFrequency_Hz = {0.4, 0.9, 1.7, 3.1, 5.5, 9.5};
// Joint j plays the base frequencies times kJointScale[j]: no two joints share a frequency.
constexpr std::array<double, 3> kJointScale = {1.0, 1.09, 1.21};
// Relative amplitudes (they sum to 1, so |pwm| ≤ amplitude): the lowest tone is weaker because
// its displacement per unit pwm is largest (position ≈ pwm / (k_pv 2π f)).
constexpr std::array<double, kTones> kWeight = {0.12, 0.2, 0.18, 0.17, 0.18, 0.15};
}  // namespace

Eigen::Vector3d calibrationExcitationPwm(double time_s, double duration_s, double amplitude_pwm) {
  if (!(duration_s > 0.0) || !(time_s >= 0.0) || !(time_s <= duration_s)) return Eigen::Vector3d::Zero();
  const double fade_s = std::min(kCalibrationFade_s, 0.25 * duration_s);
  const double edge_s = std::min(time_s, duration_s - time_s);
  const double envelope = edge_s >= fade_s ? 1.0 : 0.5 - 0.5 * std::cos(std::numbers::pi * edge_s / fade_s);
  Eigen::Vector3d pwm = Eigen::Vector3d::Zero();
  for (std::size_t joint = 0; joint < 3; ++joint) {
    double sum = 0.0;
    for (std::size_t k = 0; k < kTones; ++k) {
      // Schroeder phases keep the crest factor of the sum low; the joint offset decorrelates
      // the joints further.
      const double phase_rad = -std::numbers::pi * static_cast<double>(k * (k + 1)) / static_cast<double>(kTones) +
                               2.0 * static_cast<double>(joint);
      sum += kWeight[k] * std::sin(2.0 * std::numbers::pi * kBaseFrequency_Hz[k] * kJointScale[joint] * time_s + phase_rad);
    }
    pwm(static_cast<Eigen::Index>(joint)) = amplitude_pwm * envelope * sum;
  }
  return pwm;
}

}  // namespace doggy::calibration
