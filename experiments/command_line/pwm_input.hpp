#pragma once
// The open-loop pwm input of a run: a built-in excitation (excitation.hpp) or a pwm profile
// file (pwm_profile.hpp), resolved from the --input, --duration and --amplitude options.

#include <filesystem>
#include <optional>
#include <string>

#include <Eigen/Core>

#include "excitation.hpp"
#include "pwm_profile.hpp"

namespace doggy::experiments {

/// Longest run a subcommand accepts, s (one hour is 900 000 samples).
inline constexpr double kMaxDuration_s = 3600.0;

/// The options as given; unset optionals take their defaults.
struct PwmInputRequest {
  /// A built-in excitation name (excitationNames()) or the path of a pwm profile file. A name
  /// wins over a file of the same name: write ./chirp for such a file.
  std::string input = "chirp";
  /// Run length, s, in (0, kMaxDuration_s]. Default: defaultExcitationDuration_s for a
  /// built-in, the profile's own length for a file.
  std::optional<double> duration_s;
  /// Amplitude of a built-in excitation, pwm, in (0, 1]; default
  /// defaultExcitationAmplitude_pwm. Not allowed with a profile file.
  std::optional<double> amplitude_pwm;
};

class PwmInput {
 public:
  /// Validates the request and loads the profile file if one is named. Throws UsageError for a
  /// bad duration or amplitude and PwmProfileError for a bad file (both one line).
  static PwmInput resolve(const PwmInputRequest& request, double sample_time_s);

  /// The command at a sample time (zero-order hold over the following sample).
  Eigen::Vector3d commandAt(double time_s) const;

  /// The run length, s (not yet rounded to whole samples).
  double duration_s() const { return duration_s_; }
  bool isProfile() const { return profile_.has_value(); }
  /// The built-in excitation (only when !isProfile()).
  Excitation excitation() const { return excitation_; }
  double amplitude_pwm() const { return amplitude_pwm_; }
  /// The profile and its file (only when isProfile()).
  const PwmProfile& profile() const { return profile_.value(); }
  const std::filesystem::path& profileFile() const { return profile_file_; }

  /// "chirp" etc., or the profile file path: what --input resolved to.
  std::string name() const;

 private:
  PwmInput() = default;
  Excitation excitation_ = Excitation::kZero;
  double amplitude_pwm_ = 0.0;
  double duration_s_ = 0.0;
  std::optional<PwmProfile> profile_;
  std::filesystem::path profile_file_;
};

}  // namespace doggy::experiments
