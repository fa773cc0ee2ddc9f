#pragma once
// pwm profile files: a pwm command per joint over time, for `doggy simulate --input FILE`.
//
// File format
// -----------
// A CSV text file (UTF-8 or ASCII; "\n" or "\r\n" line endings; a UTF-8 byte-order mark is
// ignored):
//
//   # Comment lines start with '#' (optionally after spaces) and are ignored, as are blank lines.
//   time_s,pwm_1,pwm_2,pwm_3
//   0,0,0,0
//   0.5,0.1,0,-0.05
//   1.0,0,0,0
//
// - The first line that is neither a comment nor blank is the header, exactly
//   `time_s,pwm_1,pwm_2,pwm_3` (spaces around names are allowed). pwm_1..3 are the yaw, pitch
//   and roll motor duties, the microcontroller's p_set (thesis §2.3), dimensionless.
// - Every following row has four numbers (decimal or scientific notation, spaces around them
//   allowed): time_s in seconds, then the three duties.
// - time_s starts at 0 and is strictly increasing; duties are finite and in [−1, 1].
// - Zero-order hold: at each sample time t (every T_s = 4 ms) the command is the last row with
//   time_s ≤ t (a row within 1 ns of a sample counts as at that sample, so rows written at
//   multiples of 4 ms take effect exactly there despite rounding). Rows closer together than a
//   sample are legal, but only the last one before each sample takes effect.
// - The profile lasts until the last row's time plus one sample (the last row is held for one
//   sample); `doggy simulate --duration` may shorten it or extend it (holding the last row).
//
// Errors are one line `FILE:LINE: problem` (PwmProfileError), e.g.
// "moves.csv:7: pwm_2: must be in [-1, 1], got 1.5".

#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

namespace doggy::experiments {

/// A pwm profile file that cannot be used; `what()` is "FILE:LINE: problem" (or "FILE: problem"
/// when the file cannot be read at all).
class PwmProfileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The header line a profile file must have.
inline constexpr std::string_view kPwmProfileHeader = "time_s,pwm_1,pwm_2,pwm_3";

/// Times within this of a sample time count as at it (see the zero-order hold above), s.
inline constexpr double kPwmProfileTimeTolerance_s = 1e-9;

class PwmProfile {
 public:
  /// The rows must satisfy the file rules (time 0 first, strictly increasing, duties finite in
  /// [−1, 1]); throws std::invalid_argument otherwise. Files go through parsePwmProfile.
  PwmProfile(std::vector<double> times_s, std::vector<Eigen::Vector3d> pwm);

  std::size_t rows() const { return times_s_.size(); }
  double time_s(std::size_t row) const { return times_s_.at(row); }
  const Eigen::Vector3d& pwm(std::size_t row) const { return pwm_.at(row); }
  double lastTime_s() const { return times_s_.back(); }

  /// Zero-order hold: the pwm of the last row with time_s ≤ t + kPwmProfileTimeTolerance_s
  /// (the first row for t < 0).
  Eigen::Vector3d commandAt(double time_s) const;

  /// The profile's own length: the last row's time plus one sample, s.
  double duration_s(double sample_time_s) const { return lastTime_s() + sample_time_s; }

  /// Smallest gap between consecutive rows, s (infinity for a single row).
  double minimumRowSpacing_s() const;

 private:
  std::vector<double> times_s_;
  std::vector<Eigen::Vector3d> pwm_;
};

/// Parses profile text; `source_name` (usually the file path) starts every error message.
/// Throws PwmProfileError.
PwmProfile parsePwmProfile(std::string_view text, const std::string& source_name);

/// Reads and parses a profile file. Throws PwmProfileError.
PwmProfile loadPwmProfile(const std::filesystem::path& file);

}  // namespace doggy::experiments
