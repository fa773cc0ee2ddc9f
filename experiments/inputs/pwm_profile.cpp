#include "pwm_profile.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <system_error>

#include <fmt/format.h>

#include "doggy/robot/csv_text.hpp"

namespace doggy::experiments {
namespace {

using csv::excerpt;
using csv::splitFields;
using csv::trim;

constexpr std::array<std::string_view, 4> kColumns = {"time_s", "pwm_1", "pwm_2", "pwm_3"};

class LineError {
 public:
  LineError(const std::string& source, std::size_t line) : source_(source), line_(line) {}
  [[noreturn]] void fail(std::string_view problem) const {
    throw PwmProfileError(fmt::format("{}:{}: {}", source_, line_, problem));
  }

 private:
  const std::string& source_;
  std::size_t line_;
};

double parseNumber(std::string_view field, std::string_view column, const LineError& error) {
  double value = 0.0;
  if (const std::optional<std::string> problem = csv::parseFiniteNumber(field, value)) {
    error.fail(fmt::format("{}: {}", column, *problem));
  }
  return value;
}

}  // namespace

PwmProfile::PwmProfile(std::vector<double> times_s, std::vector<Eigen::Vector3d> pwm)
    : times_s_(std::move(times_s)), pwm_(std::move(pwm)) {
  if (times_s_.empty() || times_s_.size() != pwm_.size()) {
    throw std::invalid_argument("PwmProfile: needs one pwm row per time, at least one");
  }
  if (times_s_.front() != 0.0) throw std::invalid_argument("PwmProfile: must start at time 0");
  for (std::size_t i = 0; i < times_s_.size(); ++i) {
    if (!std::isfinite(times_s_[i]) || (i > 0 && !(times_s_[i] > times_s_[i - 1]))) {
      throw std::invalid_argument("PwmProfile: times must be finite and strictly increasing");
    }
    if (!pwm_[i].allFinite() || pwm_[i].cwiseAbs().maxCoeff() > 1.0) {
      throw std::invalid_argument("PwmProfile: pwm values must be finite and in [-1, 1]");
    }
  }
}

Eigen::Vector3d PwmProfile::commandAt(double time_s) const {
  const auto after =
      std::upper_bound(times_s_.begin(), times_s_.end(), time_s + kPwmProfileTimeTolerance_s);
  if (after == times_s_.begin()) return pwm_.front();
  return pwm_[static_cast<std::size_t>(after - times_s_.begin()) - 1];
}

double PwmProfile::minimumRowSpacing_s() const {
  double spacing = std::numeric_limits<double>::infinity();
  for (std::size_t i = 1; i < times_s_.size(); ++i) {
    spacing = std::min(spacing, times_s_[i] - times_s_[i - 1]);
  }
  return spacing;
}

PwmProfile parsePwmProfile(std::string_view text, const std::string& source_name) {

  std::vector<double> times_s;
  std::vector<Eigen::Vector3d> pwm;
  bool have_header = false;
  std::size_t header_line = 0;
  csv::ContentLines lines(text);
  for (std::string_view line; lines.next(line);) {
    const std::size_t line_number = lines.number();

    const LineError error(source_name, line_number);
    const std::vector<std::string_view> fields = splitFields(line);
    if (!have_header) {
      const bool header_ok = fields.size() == kColumns.size() &&
                             std::equal(fields.begin(), fields.end(), kColumns.begin());
      if (!header_ok) {
        error.fail(fmt::format("expected the header line {}, got '{}'", kPwmProfileHeader,
                               excerpt(trim(line))));
      }
      have_header = true;
      header_line = line_number;
      continue;
    }
    if (fields.size() != kColumns.size()) {
      error.fail(fmt::format("expected {} values ({}), got {}", kColumns.size(), kPwmProfileHeader,
                             fields.size()));
    }
    const double time_s = parseNumber(fields[0], kColumns[0], error);
    Eigen::Vector3d row;
    for (Eigen::Index joint = 0; joint < 3; ++joint) {
      const std::size_t column = static_cast<std::size_t>(joint) + 1;
      const double value = parseNumber(fields[column], kColumns[column], error);
      if (value < -1.0 || value > 1.0) {
        error.fail(fmt::format("{}: must be in [-1, 1], got {}", kColumns[column], value));
      }
      row[joint] = value;
    }
    if (times_s.empty() && time_s != 0.0) {
      error.fail(fmt::format("time_s: the first row must be at 0, got {}", time_s));
    }
    if (!times_s.empty() && !(time_s > times_s.back())) {
      error.fail(fmt::format("time_s: must be greater than the previous row's {}, got {}",
                             times_s.back(), time_s));
    }
    times_s.push_back(time_s);
    pwm.push_back(row);
  }

  if (!have_header) {
    const LineError error(source_name, std::max<std::size_t>(lines.number(), 1));
    error.fail(fmt::format("{}: expected the header line {}",
                           lines.number() == 0 ? "empty file" : "only comments or blank lines",
                           kPwmProfileHeader));
  }
  if (times_s.empty()) LineError(source_name, header_line).fail("no data rows after the header");
  return PwmProfile(std::move(times_s), std::move(pwm));
}

PwmProfile loadPwmProfile(const std::filesystem::path& file) {
  const std::string source_name = file.string();
  std::error_code ignored;
  if (std::filesystem::is_directory(file, ignored)) {
    throw PwmProfileError(fmt::format("{}: is a folder, not a pwm profile file", source_name));
  }
  std::ifstream stream(file, std::ios::binary);
  if (!stream) {
    throw PwmProfileError(fmt::format("{}: cannot open pwm profile file", source_name));
  }
  std::ostringstream contents;
  contents << stream.rdbuf();
  if (stream.bad()) {
    throw PwmProfileError(fmt::format("{}: cannot read pwm profile file", source_name));
  }
  return parsePwmProfile(contents.view(), source_name);
}

}  // namespace doggy::experiments
