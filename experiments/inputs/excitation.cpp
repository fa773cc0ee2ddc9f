#include "excitation.hpp"

#include "doggy/calibration/calibration_excitation.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

namespace doggy::experiments {
namespace {

struct NamedExcitation {
  Excitation excitation;
  const char* name;
};
constexpr std::array<NamedExcitation, 4> kNames = {{
    {Excitation::kChirp, "chirp"},
    {Excitation::kSteps, "steps"},
    {Excitation::kZero, "zero"},
    {Excitation::kCalibration, "calibration"},
}};

/// Phase of the logarithmic sweep, φ(t) = 2π f0 T / ln(f1/f0) · ((f1/f0)^(t/T) − 1), so that
/// dφ/dt = 2π f(t).
double chirpPhase_rad(double time_s, double duration_s) {
  const double log_ratio = std::log(kChirpEndFrequency_Hz / kChirpStartFrequency_Hz);
  return 2.0 * std::numbers::pi * kChirpStartFrequency_Hz * duration_s / log_ratio *
         std::expm1(log_ratio * time_s / duration_s);
}

Eigen::Vector3d chirp(double time_s, double duration_s, double amplitude_pwm) {
  // Roll (index 2) starts at the crest: ∫ sin(φ + π/2) dt has no constant offset, so the roll
  // position oscillates about zero. Yaw and pitch, with more range, lag by 120° and 240°.
  constexpr double kTwoThirdsPi = 2.0 * std::numbers::pi / 3.0;
  constexpr std::array<double, 3> kPhaseShift_rad = {std::numbers::pi / 2.0 - 2.0 * kTwoThirdsPi,
                                                     std::numbers::pi / 2.0 - kTwoThirdsPi,
                                                     std::numbers::pi / 2.0};
  const double fade_s = std::min(kChirpFadeOut_s, 0.1 * duration_s);
  const double remaining_s = duration_s - time_s;
  const double envelope =
      remaining_s >= fade_s ? 1.0 : 0.5 - 0.5 * std::cos(std::numbers::pi * remaining_s / fade_s);
  const double phase_rad = chirpPhase_rad(time_s, duration_s);
  Eigen::Vector3d pwm;
  for (std::size_t joint = 0; joint < 3; ++joint) {
    pwm[static_cast<Eigen::Index>(joint)] =
        amplitude_pwm * envelope * std::sin(phase_rad + kPhaseShift_rad[joint]);
  }
  return pwm;
}

Eigen::Vector3d steps(double time_s, double duration_s, double amplitude_pwm) {
  constexpr double kSlot_s = 2.0 * kDoubletHalf_s + kDoubletRest_s;
  Eigen::Vector3d pwm = Eigen::Vector3d::Zero();
  if (time_s < kStepsLead_s) return pwm;
  const double slot = std::floor((time_s - kStepsLead_s) / kSlot_s);
  const double slot_start_s = kStepsLead_s + slot * kSlot_s;
  // A doublet that would be cut off by the end of the run is left out: a lone +a half would
  // leave its joint displaced.
  if (slot_start_s + 2.0 * kDoubletHalf_s > duration_s + 1e-9) return pwm;
  const double into_slot_s = time_s - slot_start_s;
  const auto joint = static_cast<Eigen::Index>(std::fmod(slot, 3.0));
  if (into_slot_s < kDoubletHalf_s) {
    pwm[joint] = amplitude_pwm;
  } else if (into_slot_s < 2.0 * kDoubletHalf_s) {
    pwm[joint] = -amplitude_pwm;
  }
  return pwm;
}

}  // namespace

std::optional<Excitation> excitationFromName(std::string_view name) {
  for (const NamedExcitation& entry : kNames) {
    if (name == entry.name) return entry.excitation;
  }
  return std::nullopt;
}

const char* toString(Excitation excitation) {
  for (const NamedExcitation& entry : kNames) {
    if (excitation == entry.excitation) return entry.name;
  }
  return "invalid";
}

std::vector<std::string> excitationNames() {
  std::vector<std::string> names;
  for (const NamedExcitation& entry : kNames) names.emplace_back(entry.name);
  return names;
}

double chirpFrequency_Hz(double time_s, double duration_s) {
  return kChirpStartFrequency_Hz *
         std::pow(kChirpEndFrequency_Hz / kChirpStartFrequency_Hz, time_s / duration_s);
}

Eigen::Vector3d excitationPwm(Excitation excitation, double time_s, double duration_s,
                              double amplitude_pwm) {
  if (!(time_s >= 0.0) || !(time_s <= duration_s) || !(duration_s > 0.0)) {
    return Eigen::Vector3d::Zero();
  }
  switch (excitation) {
    case Excitation::kChirp:
      return chirp(time_s, duration_s, amplitude_pwm);
    case Excitation::kSteps:
      return steps(time_s, duration_s, amplitude_pwm);
    case Excitation::kCalibration:
      return calibration::calibrationExcitationPwm(time_s, duration_s, amplitude_pwm);
    case Excitation::kZero:
      break;
  }
  return Eigen::Vector3d::Zero();
}

double defaultExcitationAmplitude_pwm(Excitation excitation) {
  return excitation == Excitation::kCalibration ? calibration::kDefaultCalibrationAmplitude_pwm
                                                : kDefaultExcitationAmplitude_pwm;
}

double defaultExcitationDuration_s(Excitation excitation) {
  return excitation == Excitation::kCalibration ? kDefaultCalibrationDuration_s : kDefaultExcitationDuration_s;
}

}  // namespace doggy::experiments
