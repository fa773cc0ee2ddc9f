#pragma once
// Built-in pwm excitations for open-loop simulation (`doggy simulate --input chirp|steps|zero`).
//
// Each is a pure function of time, the run's duration and an amplitude a (pwm, in (0, 1]); joint
// order is yaw, pitch, roll. With the default a = 0.15 over the default 10 s they keep every
// joint well inside its limits (a free-running joint moves at about p / k_pv = 6.3 p rad/s):
//
// - chirp: a logarithmic sine sweep of pwm from 0.5 Hz to 8 Hz over the duration, on all joints
//   at once, phase-shifted by 120° from joint to joint. It crosses the motor–belt–link resonance
//   near 5–6 Hz, where link and motor visibly separate (thesis Fig. 4.8). The roll joint (the
//   tightest range) starts at the crest of its sine, so its position oscillates about zero
//   instead of drifting to one side; the others start at −a/2. The last 0.5 s (or tenth of the
//   duration, if shorter) fade out with a cosine taper, so the run ends near rest.
// - steps: pwm doublets, one joint at a time in turn (yaw, pitch, roll, yaw, …): +a for 0.25 s,
//   then −a for 0.25 s, then 0.5 s of rest; the first starts at 0.25 s and a doublet is only
//   started if it fits into the duration. Each doublet moves its joint out and back.
// - zero: no command (the robot stays at rest; shows sensor bias and noise).
// - calibration: the calibration motion of thesis ch. 4 (calibration::calibrationExcitationPwm:
//   per joint a multisine from 0.4 to 11.5 Hz, faded in and out), rich enough to identify every
//   parameter of eq. (4.2); defaults 60 s and amplitude 0.3.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

namespace doggy::experiments {

enum class Excitation { kChirp, kSteps, kZero, kCalibration };

inline constexpr double kDefaultExcitationAmplitude_pwm = 0.15;
inline constexpr double kDefaultExcitationDuration_s = 10.0;
inline constexpr double kDefaultCalibrationDuration_s = 60.0;  ///< the issue's 15 000-sample log

/// The default amplitude (pwm) and duration (s) of `excitation`.
double defaultExcitationAmplitude_pwm(Excitation excitation);
double defaultExcitationDuration_s(Excitation excitation);

inline constexpr double kChirpStartFrequency_Hz = 0.5;
inline constexpr double kChirpEndFrequency_Hz = 8.0;
inline constexpr double kChirpFadeOut_s = 0.5;  ///< at most a tenth of the duration
inline constexpr double kStepsLead_s = 0.25;    ///< rest before the first doublet
inline constexpr double kDoubletHalf_s = 0.25;  ///< length of each half (+a, then −a)
inline constexpr double kDoubletRest_s = 0.5;   ///< rest after each doublet

/// The excitation called `name` ("chirp", "steps", "zero", "calibration"), if there is one.
std::optional<Excitation> excitationFromName(std::string_view name);
const char* toString(Excitation excitation);
/// All names, in declaration order.
std::vector<std::string> excitationNames();

/// The pwm command (yaw, pitch, roll) of `excitation` at `time_s` in a run of `duration_s`
/// seconds with amplitude `amplitude_pwm`; |pwm| ≤ amplitude_pwm always. Zero outside
/// [0, duration_s].
Eigen::Vector3d excitationPwm(Excitation excitation, double time_s, double duration_s,
                              double amplitude_pwm);

/// Instantaneous chirp frequency f(t) = f0 (f1/f0)^(t/T), Hz.
double chirpFrequency_Hz(double time_s, double duration_s);

}  // namespace doggy::experiments
