#pragma once
// The calibration motion: a pwm excitation rich enough to identify every parameter of eq. (4.2)
// (`doggy simulate --excitation calibration` records it; the tests calibrate from it).
//
// What each parameter needs and how the excitation provides it: per joint a multisine of six
// frequencies from 0.4 Hz to 11.5 Hz, different on each joint so the three responses are
// separable. The low ones drive the motors through both directions at changing speeds
// (Coulomb friction μ_fm against the back EMF k_mi, both against the pwm gain k_pwm); the
// middle ones cross the motor–belt–link resonance near 5–6 Hz (belt stiffness k_s and damping
// d_s against the motor inertia b_m); the highest ones rock the yaw bearing (§3.3). Link rates
// about all three axes excite the head gyro in every direction (its mounting rotation), and the
// yaw rate the body gyro. A 0.5 s cosine fade at either end starts and ends the motion at rest.
//
// Amplitude: |pwm| ≤ amplitude_pwm. With the default the joints stay inside their ranges and
// the driver's current limit (eq. (2.6)) never cuts in, so the logged pwm is the applied duty.

#include <Eigen/Core>

namespace doggy::calibration {

inline constexpr double kDefaultCalibrationAmplitude_pwm = 0.3;
inline constexpr double kCalibrationFade_s = 0.5;

/// The calibration excitation's pwm (yaw, pitch, roll) at `time_s` of a `duration_s` run; zero
/// outside [0, duration_s].
Eigen::Vector3d calibrationExcitationPwm(double time_s, double duration_s,
                                         double amplitude_pwm = kDefaultCalibrationAmplitude_pwm);

}  // namespace doggy::calibration
