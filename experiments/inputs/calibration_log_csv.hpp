#pragma once
// The calibration log file (docs/calibration.md): the CSV form of calibration::CalibrationLog,
// written by `doggy simulate` (log.csv) and read by `doggy calibrate --log`, so that a real
// robot's log of the same columns calibrates the same way.
//
//   time_s,pwm_1,pwm_2,pwm_3,encoder_1,encoder_2,encoder_3,
//   body_gyro_x_rad_per_s,body_gyro_y_rad_per_s,body_gyro_z_rad_per_s,
//   head_gyro_x_rad_per_s,head_gyro_y_rad_per_s,head_gyro_z_rad_per_s
//   [,current_1_A,current_2_A,current_3_A]
//   [,true_q_b1_rad,true_q_b2_rad,true_q_1_rad,…,true_dtheta_3_rad_per_s]   (16 true states)
//
// One row per 4 ms sample: the readings taken at time_s (encoder counts are integers, motor
// side; gyros in rad/s in each IMU's frame) and the pwm duty held from time_s to the next row —
// the duty the H-bridge applied. Joints 1, 2, 3 are yaw, pitch, roll. Columns may come in any
// order; the optional groups come whole or not at all. The true states (a simulated log only)
// are the plant's state at time_s in the bearing layout of eq. (3.19); the calibration never
// reads them, the evaluation compares with them. Lines starting with '#' and blank lines are
// skipped.

#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "doggy/calibration/calibration_log.hpp"

namespace doggy::experiments {

/// A log file that cannot be used: the message names the file, the line and the problem.
class CalibrationLogError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The 16 true states of a simulated log (bearing layout, eq. (3.19)), one per row.
using TrueStates = std::vector<Eigen::Matrix<double, 16, 1>>;

struct CalibrationLogFile {
  calibration::CalibrationLog log;
  std::optional<TrueStates> true_states;  ///< only if the file has the true_* columns
};

/// The column names, in the order doggy writes them (with_currents, with_truth: the optional groups).
std::vector<std::string> calibrationLogColumns(bool with_currents, bool with_truth);

/// Parses a log. `sample_time_s`: every row must follow the previous one by T_s within 1 %
/// (the discrete model integrates one T_s per row): a gap, a repeated or a backwards time is
/// refused with the line. Throws CalibrationLogError naming `source_name`, the line and the
/// problem: a missing or unknown column, a value that is not a finite number (encoder counts: not
/// an integer), |pwm| > 1, a bad time step, fewer than `minimum_rows` rows.
CalibrationLogFile parseCalibrationLog(std::string_view text, const std::string& source_name, double sample_time_s,
                                       std::size_t minimum_rows = 10);
/// Reads and parses `path` (CalibrationLogError also when it cannot be read).
CalibrationLogFile readCalibrationLog(const std::filesystem::path& path, double sample_time_s,
                                      std::size_t minimum_rows = 10);

/// The file text of `log` (and, if given, one true state per row), numbers with 17 significant
/// digits so that reading it back gives the same doubles.
std::string formatCalibrationLog(const calibration::CalibrationLog& log, const TrueStates* true_states = nullptr);

}  // namespace doggy::experiments
