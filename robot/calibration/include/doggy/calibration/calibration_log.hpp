#pragma once
// The in-memory calibration log (thesis §4.2: "the measurements Z" of a calibration motion):
// one row per 4 ms sample with the pwm duty the driver applied and the readings of the three
// motor encoders and the two gyroscopes. The CSV reader of `doggy calibrate` fills it; the
// synthetic-log generators of the tests fill it from the plant.
//
// Timing convention (the firmware's order within a sample: read the sensors, then set the pwm):
// row n holds the sensor readings taken at time_s[n] and the pwm duty held over the interval
// [time_s[n], time_s[n] + T_s) that follows them. The last row's pwm is therefore never used by
// the dynamics. The pwm must be the duty the H-bridge applied (after any current limitation):
// the calibration's motor model is eq. (3.11) without the limiter of eq. (2.6).

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace doggy::calibration {

struct CalibrationSample {
  double time_s = 0.0;                                            ///< sample instant t_n, s
  Eigen::Vector3d pwm = Eigen::Vector3d::Zero();                  ///< duty p in [−1, 1] (yaw, pitch, roll), held over [t_n, t_n + T_s)
  std::array<std::int64_t, 3> encoder_counts{};                   ///< motor encoder counts (motor side; θ = count · 2π/(counts per rev · r_g))
  Eigen::Vector3d body_gyro_rad_per_s = Eigen::Vector3d::Zero();  ///< ^{I1}ω_1, IMU I1 on the yaw body, rad/s (eq. (4.5))
  Eigen::Vector3d head_gyro_rad_per_s = Eigen::Vector3d::Zero();  ///< ^{I2}ω_2, IMU I2 in the head, rad/s (eq. (4.6))
  /// Motor currents (A), when the log has them. Not used by the calibration's residuals (the
  /// thesis identifies the motor from pwm and encoders alone); kept for validation.
  std::optional<Eigen::Vector3d> current_A;
};

struct CalibrationLog {
  std::vector<CalibrationSample> samples;
};

/// How far a row's time step may differ from T_s, relative (the discrete model integrates
/// exactly one T_s per row).
inline constexpr double kLogTimeStepTolerance = 0.01;

/// The first problem that makes a log unusable for calibration with sample time
/// `sample_time_s`, or nothing. Checks, naming the row (0-based sample index) in the message:
/// at least `minimum_samples` rows; every value finite; |pwm| ≤ 1; time strictly increasing with
/// every step equal to T_s within 1 % (a gap or a jitter beyond that is refused: the discrete
/// model integrates exactly one T_s per row); currents either in every row or in none.
std::optional<std::string> findLogProblem(const CalibrationLog& log, double sample_time_s,
                                          std::size_t minimum_samples = 10);

}  // namespace doggy::calibration
