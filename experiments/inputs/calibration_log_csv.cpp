#include "calibration_log_csv.hpp"

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <system_error>

#include <fmt/format.h>

#include "doggy/robot/csv_text.hpp"

namespace doggy::experiments {
namespace {

constexpr std::array<const char*, 13> kRequired = {
    "time_s",   "pwm_1",  "pwm_2", "pwm_3", "encoder_1", "encoder_2", "encoder_3", "body_gyro_x_rad_per_s",
    "body_gyro_y_rad_per_s", "body_gyro_z_rad_per_s", "head_gyro_x_rad_per_s", "head_gyro_y_rad_per_s",
    "head_gyro_z_rad_per_s"};
constexpr std::array<const char*, 3> kCurrents = {"current_1_A", "current_2_A", "current_3_A"};
// The plant state of eq. (3.19): q = (q_b1, q_b2, q_1, q_2, q_3), q̇, θ, θ̇.
constexpr std::array<const char*, 16> kTruth = {
    "true_q_b1_rad",           "true_q_b2_rad",           "true_q_1_rad",           "true_q_2_rad",
    "true_q_3_rad",            "true_dq_b1_rad_per_s",    "true_dq_b2_rad_per_s",   "true_dq_1_rad_per_s",
    "true_dq_2_rad_per_s",     "true_dq_3_rad_per_s",     "true_theta_1_rad",       "true_theta_2_rad",
    "true_theta_3_rad",        "true_dtheta_1_rad_per_s", "true_dtheta_2_rad_per_s", "true_dtheta_3_rad_per_s"};

template <std::size_t N>
std::string joined(const std::array<const char*, N>& names) {
  std::string text;
  for (const char* name : names) {
    if (!text.empty()) text += ',';
    text += name;
  }
  return text;
}

[[noreturn]] void fail(const std::string& source, std::size_t line, const std::string& problem) {
  throw CalibrationLogError(fmt::format("{}:{}: {}", source, line, problem));
}

/// One content line of the file, split into fields, and where it is (for the messages).
struct LogLine {
  const std::string& source_name;
  std::size_t number = 0;
  std::vector<std::string_view> fields;
};

/// What the header says: where each column is and which optional groups the file has.
struct LogHeader {
  std::map<std::string, std::size_t, std::less<>> column_of;  // name → field index
  std::size_t field_count = 0;
  bool currents = false;
  bool truth = false;
};

bool isKnownColumn(std::string_view name) {
  const auto in = [name](const auto& names) {
    return std::any_of(names.begin(), names.end(), [name](const char* n) { return name == n; });
  };
  return in(kRequired) || in(kCurrents) || in(kTruth);
}

/// Whether the optional group `names` is in the header; a group that is there in part is refused.
template <std::size_t N>
bool hasGroup(const LogHeader& header, const std::array<const char*, N>& names, const char* what, const LogLine& line) {
  const auto present = static_cast<std::size_t>(std::count_if(
      names.begin(), names.end(), [&](const char* n) { return header.column_of.find(n) != header.column_of.end(); }));
  if (present != 0 && present != names.size()) {
    for (const char* n : names) {
      if (header.column_of.find(n) == header.column_of.end()) {
        fail(line.source_name, line.number, fmt::format("missing column '{}': the {} come all or none", n, what));
      }
    }
  }
  return present == names.size();
}

LogHeader parseHeader(const LogLine& line) {
  LogHeader header;
  for (std::size_t i = 0; i < line.fields.size(); ++i) {
    if (!isKnownColumn(line.fields[i])) {
      fail(line.source_name, line.number,
           fmt::format("unknown column '{}' (column {}); the columns are {}[,{}][,true_* states] "
                       "(docs/calibration.md)",
                       csv::excerpt(line.fields[i]), i + 1, joined(kRequired), joined(kCurrents)));
    }
    if (!header.column_of.emplace(std::string(line.fields[i]), i).second) {
      fail(line.source_name, line.number, fmt::format("column '{}' appears twice", line.fields[i]));
    }
  }
  for (const char* name : kRequired) {
    if (header.column_of.find(name) == header.column_of.end()) {
      fail(line.source_name, line.number, fmt::format("missing column '{}' (the header needs {})", name, joined(kRequired)));
    }
  }
  header.currents = hasGroup(header, kCurrents, "currents", line);
  header.truth = hasGroup(header, kTruth, "true states", line);
  header.field_count = line.fields.size();
  return header;
}

/// The field of column `name` in a data line.
std::string_view fieldOf(const LogHeader& header, const LogLine& line, std::string_view name) {
  return line.fields[header.column_of.find(name)->second];
}

double finiteNumber(const LogHeader& header, const LogLine& line, std::string_view name) {
  double value = 0.0;
  if (const std::optional<std::string> problem = csv::parseFiniteNumber(fieldOf(header, line, name), value)) {
    fail(line.source_name, line.number, fmt::format("{}: {}", name, *problem));
  }
  return value;
}

/// A data line's readings and pwm. The values are read in a fixed order (time; per joint pwm and
/// encoder; per axis body and head gyro; currents), so of several problems a line names the first.
calibration::CalibrationSample parseSample(const LogHeader& header, const LogLine& line) {
  if (line.fields.size() != header.field_count) {
    fail(line.source_name, line.number,
         fmt::format("expected {} values as in the header, got {}", header.field_count, line.fields.size()));
  }
  calibration::CalibrationSample sample;
  sample.time_s = finiteNumber(header, line, "time_s");
  for (int j = 0; j < 3; ++j) {
    const std::string pwm_name = fmt::format("pwm_{}", j + 1);
    sample.pwm[j] = finiteNumber(header, line, pwm_name);
    if (std::abs(sample.pwm[j]) > 1.0) {
      fail(line.source_name, line.number, fmt::format("{}: a duty must be in [-1, 1], got {}", pwm_name, sample.pwm[j]));
    }
    const std::string encoder_name = fmt::format("encoder_{}", j + 1);
    if (const std::optional<std::string> problem = csv::parseInteger(
            fieldOf(header, line, encoder_name), sample.encoder_counts[static_cast<std::size_t>(j)])) {
      fail(line.source_name, line.number, fmt::format("{}: {} (encoder counts are integers)", encoder_name, *problem));
    }
  }
  const char axes[] = {'x', 'y', 'z'};
  for (int a = 0; a < 3; ++a) {
    sample.body_gyro_rad_per_s[a] = finiteNumber(header, line, fmt::format("body_gyro_{}_rad_per_s", axes[a]));
    sample.head_gyro_rad_per_s[a] = finiteNumber(header, line, fmt::format("head_gyro_{}_rad_per_s", axes[a]));
  }
  if (header.currents) {
    Eigen::Vector3d current;
    for (int j = 0; j < 3; ++j) current[j] = finiteNumber(header, line, kCurrents[static_cast<std::size_t>(j)]);
    sample.current_A = current;
  }
  return sample;
}

Eigen::Matrix<double, 16, 1> parseTrueState(const LogHeader& header, const LogLine& line) {
  Eigen::Matrix<double, 16, 1> x;
  for (int i = 0; i < 16; ++i) x[i] = finiteNumber(header, line, kTruth[static_cast<std::size_t>(i)]);
  return x;
}

/// The discrete model integrates one T_s per row: a row must follow the previous one (at
/// `previous_s`, on line `previous_line`) by T_s within the library's tolerance.
void requireOneSampleStep(double previous_s, std::size_t previous_line, const calibration::CalibrationSample& sample,
                          const LogLine& line, double sample_time_s) {
  const double step_s = sample.time_s - previous_s;
  if (!(step_s > 0.0)) {
    fail(line.source_name, line.number,
         fmt::format("time_s {:.9g} does not increase (line {} has {:.9g})", sample.time_s, previous_line, previous_s));
  }
  if (std::abs(step_s - sample_time_s) > calibration::kLogTimeStepTolerance * sample_time_s) {
    fail(line.source_name, line.number,
         fmt::format("time_s {:.9g} is {:.6g} ms after line {}, but the log needs one row every {:.6g} ms (±1 %): a gap or "
                     "jitter; split the log at the gap and calibrate from the longer part",
                     sample.time_s, step_s * 1e3, previous_line, sample_time_s * 1e3));
  }
}

}  // namespace

std::vector<std::string> calibrationLogColumns(bool with_currents, bool with_truth) {
  std::vector<std::string> columns(kRequired.begin(), kRequired.end());
  if (with_currents) columns.insert(columns.end(), kCurrents.begin(), kCurrents.end());
  if (with_truth) columns.insert(columns.end(), kTruth.begin(), kTruth.end());
  return columns;
}

CalibrationLogFile parseCalibrationLog(std::string_view text, const std::string& source_name, double sample_time_s,
                                       std::size_t minimum_rows) {
  CalibrationLogFile file;
  std::optional<LogHeader> header;
  std::size_t previous_line = 0;
  csv::ContentLines lines(text);
  for (std::string_view line; lines.next(line);) {
    const LogLine row{source_name, lines.number(), csv::splitFields(line)};
    if (!header) {
      header = parseHeader(row);
      if (header->truth) file.true_states.emplace();
      continue;
    }
    const calibration::CalibrationSample sample = parseSample(*header, row);
    if (header->truth) file.true_states->push_back(parseTrueState(*header, row));
    if (!file.log.samples.empty()) {
      requireOneSampleStep(file.log.samples.back().time_s, previous_line, sample, row, sample_time_s);
    }
    file.log.samples.push_back(sample);
    previous_line = row.number;
  }
  if (!header) fail(source_name, lines.number(), fmt::format("no header line (the header needs {})", joined(kRequired)));
  if (file.log.samples.size() < minimum_rows) {
    fail(source_name, lines.number(),
         fmt::format("{} rows; a calibration needs at least {} (a few seconds of motion: doggy simulate "
                     "--excitation calibration records 60 s)",
                     file.log.samples.size(), minimum_rows));
  }
  // The library's own checks (the same rules; a backstop that names the sample index).
  if (const std::optional<std::string> problem = calibration::findLogProblem(file.log, sample_time_s, minimum_rows)) {
    throw CalibrationLogError(fmt::format("{}: {}", source_name, *problem));
  }
  return file;
}

CalibrationLogFile readCalibrationLog(const std::filesystem::path& path, double sample_time_s, std::size_t minimum_rows) {
  // Say what is wrong before opening: a folder would read as an empty file (":0: no header
  // line") and a fifo would block the open until something writes to it.
  std::error_code error;
  const std::filesystem::file_status status = std::filesystem::status(path, error);
  if (!std::filesystem::exists(status)) {
    throw CalibrationLogError(fmt::format("--log: {} does not exist", path.string()));
  }
  if (std::filesystem::is_directory(status)) {
    throw CalibrationLogError(fmt::format("--log: {} is a folder, not a file", path.string()));
  }
  if (!std::filesystem::is_regular_file(status)) {
    const char* kind = std::filesystem::is_fifo(status)            ? "a fifo"
                       : std::filesystem::is_socket(status)         ? "a socket"
                       : std::filesystem::is_character_file(status) ? "a character device"
                       : std::filesystem::is_block_file(status)     ? "a block device"
                                                                    : "not a regular file";
    throw CalibrationLogError(fmt::format("--log: {} is {}, not a file", path.string(), kind));
  }
  errno = 0;
  std::ifstream stream(path, std::ios::binary);
  if (!stream) {
    const int reason = errno;
    throw CalibrationLogError(fmt::format("--log: {} cannot be read{}", path.string(),
                                          reason != 0 ? ": " + std::generic_category().message(reason) : ""));
  }
  std::ostringstream text;
  text << stream.rdbuf();
  if (stream.bad()) throw CalibrationLogError(fmt::format("{}: read error", path.string()));
  return parseCalibrationLog(text.str(), path.string(), sample_time_s, minimum_rows);
}

std::string formatCalibrationLog(const calibration::CalibrationLog& log, const TrueStates* true_states) {
  const bool currents = !log.samples.empty() && log.samples.front().current_A.has_value();
  const bool truth = true_states != nullptr;
  if (truth && true_states->size() != log.samples.size()) {
    throw std::invalid_argument("formatCalibrationLog: one true state per sample");
  }
  std::string text = "# doggy calibration log (docs/calibration.md): readings at time_s, pwm held until the next row\n";
  const std::vector<std::string> columns = calibrationLogColumns(currents, truth);
  for (std::size_t i = 0; i < columns.size(); ++i) {
    if (i > 0) text += ',';
    text += columns[i];
  }
  text += '\n';
  for (std::size_t n = 0; n < log.samples.size(); ++n) {
    const calibration::CalibrationSample& s = log.samples[n];
    text += fmt::format("{:.17g},{:.17g},{:.17g},{:.17g},{},{},{}", s.time_s, s.pwm[0], s.pwm[1], s.pwm[2],
                        s.encoder_counts[0], s.encoder_counts[1], s.encoder_counts[2]);
    for (int a = 0; a < 3; ++a) text += fmt::format(",{:.17g}", s.body_gyro_rad_per_s[a]);
    for (int a = 0; a < 3; ++a) text += fmt::format(",{:.17g}", s.head_gyro_rad_per_s[a]);
    if (currents) {
      if (!s.current_A) throw std::invalid_argument("formatCalibrationLog: currents in every row or in none");
      for (int j = 0; j < 3; ++j) text += fmt::format(",{:.17g}", (*s.current_A)[j]);
    }
    if (truth) {
      for (int i = 0; i < 16; ++i) text += fmt::format(",{:.17g}", (*true_states)[n][i]);
    }
    text += '\n';
  }
  return text;
}

}  // namespace doggy::experiments
