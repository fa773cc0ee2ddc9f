#include "pwm_input.hpp"

#include <cmath>
#include <system_error>

#include <fmt/format.h>

#include "command.hpp"

namespace doggy::experiments {

PwmInput PwmInput::resolve(const PwmInputRequest& request, double sample_time_s) {
  PwmInput input;
  if (request.input.empty()) throw UsageError("--input: must name an excitation or a file");
  if (request.duration_s) {
    const double duration_s = *request.duration_s;
    if (!std::isfinite(duration_s) || duration_s <= 0.0 || duration_s > kMaxDuration_s) {
      throw UsageError(
          fmt::format("--duration: must be in (0, {}] s, got {}", kMaxDuration_s, duration_s));
    }
  }
  if (const std::optional<Excitation> excitation = excitationFromName(request.input)) {
    const double amplitude_pwm = request.amplitude_pwm.value_or(defaultExcitationAmplitude_pwm(*excitation));
    if (!std::isfinite(amplitude_pwm) || amplitude_pwm <= 0.0 || amplitude_pwm > 1.0) {
      throw UsageError(fmt::format("--amplitude: must be in (0, 1], got {}", amplitude_pwm));
    }
    input.excitation_ = *excitation;
    input.amplitude_pwm_ = amplitude_pwm;
    input.duration_s_ = request.duration_s.value_or(defaultExcitationDuration_s(*excitation));
    return input;
  }
  if (request.amplitude_pwm) {
    throw UsageError(fmt::format(
        "--amplitude: applies to the built-in excitations only, not to the profile file {}",
        request.input));
  }
  input.profile_file_ = request.input;
  std::error_code ignored;
  if (!std::filesystem::exists(input.profile_file_, ignored)) {
    std::string names;
    for (const std::string& name : excitationNames()) names += (names.empty() ? "" : ", ") + name;
    throw UsageError(fmt::format(
        "--input: '{}' is neither a built-in excitation ({}) nor an existing pwm profile file",
        request.input, names));
  }
  input.profile_ = loadPwmProfile(input.profile_file_);
  const double profile_duration_s = input.profile_->duration_s(sample_time_s);
  if (!request.duration_s && profile_duration_s > kMaxDuration_s) {
    throw UsageError(fmt::format(
        "{}: the profile lasts {} s, longer than the {} s a run may take (pass --duration)",
        request.input, profile_duration_s, kMaxDuration_s));
  }
  input.duration_s_ = request.duration_s.value_or(profile_duration_s);
  return input;
}

Eigen::Vector3d PwmInput::commandAt(double time_s) const {
  if (profile_) return profile_->commandAt(time_s);
  return excitationPwm(excitation_, time_s, duration_s_, amplitude_pwm_);
}

std::string PwmInput::name() const {
  return profile_ ? profile_file_.string() : std::string(toString(excitation_));
}

}  // namespace doggy::experiments
