// Task-set files (task_set.hpp): the one reader and writer of the format, so `doggy tasks
// generate`, `doggy bench` and the tests cannot disagree on a column name or a rounding.

#include "doggy/problems/task_set.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <system_error>

#include <fmt/format.h>

#include "doggy/robot/csv_text.hpp"

namespace doggy::problems {
namespace {

using csv::excerpt;
using csv::splitFields;

constexpr std::size_t kMaxIdLength = 64;
constexpr std::size_t kTaskColumnCount = 8;
constexpr std::size_t kStateColumnCount = 12;

/// Raises errors for one line of one source.
class LineError {
 public:
  LineError(const std::string& source, std::size_t line) : source_(source), line_(line) {}
  [[noreturn]] void fail(std::string_view problem) const {
    throw TaskSetError(fmt::format("{}:{}: {}", source_, line_, problem));
  }

 private:
  const std::string& source_;
  std::size_t line_;
};

/// "p_d_x_m (column 3)": how messages name a column (1-based, as spreadsheets count).
std::string columnName(const std::vector<std::string>& header, std::size_t index) {
  return fmt::format("{} (column {})", header[index], index + 1);
}

double parseNumber(std::string_view field, const std::string& column, const LineError& error) {
  double value = 0.0;
  if (const std::optional<std::string> problem = csv::parseFiniteNumber(field, value)) {
    error.fail(fmt::format("{}: {}", column, *problem));
  }
  return value;
}

std::string joined(const std::vector<std::string>& names) {
  std::string text;
  for (const std::string& name : names) {
    if (!text.empty()) text += ',';
    text += name;
  }
  return text;
}

/// Where each known column sits in the file (index into the header's fields).
struct ColumnMap {
  std::vector<std::size_t> task;   // kTaskColumnCount entries
  std::vector<std::size_t> state;  // kStateColumnCount entries, or none
};

ColumnMap mapHeader(const std::vector<std::string>& header, const LineError& error) {
  const std::vector<std::string>& task_columns = taskSetTaskColumns();
  const std::vector<std::string>& state_columns = taskSetInitialStateColumns();
  std::map<std::string, std::size_t, std::less<>> position;
  for (std::size_t i = 0; i < header.size(); ++i) {
    const std::string& name = header[i];
    if (name.empty()) error.fail(fmt::format("header: column {} has no name", i + 1));
    const bool known = std::find(task_columns.begin(), task_columns.end(), name) != task_columns.end() ||
                       std::find(state_columns.begin(), state_columns.end(), name) != state_columns.end();
    if (!known) {
      error.fail(fmt::format("header: unknown column '{}' (column {}); the columns are {} and optionally {}",
                             excerpt(name), i + 1, joined(task_columns), joined(state_columns)));
    }
    if (const auto seen = position.find(name); seen != position.end()) {
      error.fail(fmt::format("header: duplicate column '{}' (columns {} and {})", name, seen->second + 1, i + 1));
    }
    position.emplace(name, i);
  }
  ColumnMap map;
  std::vector<std::string> missing;
  for (const std::string& name : task_columns) {
    const auto found = position.find(name);
    if (found == position.end()) {
      missing.push_back(name);
    } else {
      map.task.push_back(found->second);
    }
  }
  if (!missing.empty()) {
    error.fail(fmt::format("header: missing column{} {} (required: {})", missing.size() == 1 ? "" : "s",
                           joined(missing), joined(task_columns)));
  }
  std::vector<std::string> missing_state;
  for (const std::string& name : state_columns) {
    const auto found = position.find(name);
    if (found == position.end()) {
      missing_state.push_back(name);
    } else {
      map.state.push_back(found->second);
    }
  }
  if (!map.state.empty() && !missing_state.empty()) {
    error.fail(fmt::format("header: the initial state needs all twelve columns or none; missing {}",
                           joined(missing_state)));
  }
  return map;
}

void checkInitialState(const InitialState& x, const std::vector<std::string>& header, const ColumnMap& map,
                       const robot::RobotParameters& parameters, const LineError& error) {
  for (Eigen::Index i = 0; i < 3; ++i) {
    const double q_rad = x[robot::RigidModel::kQ + i];
    const double lower_rad = parameters.joints.lower_limit_rad[i];
    const double upper_rad = parameters.joints.upper_limit_rad[i];
    if (q_rad < lower_rad || q_rad > upper_rad) {
      error.fail(fmt::format("{}: {} rad is outside the joint range [{}, {}] rad",
                             columnName(header, map.state[static_cast<std::size_t>(robot::RigidModel::kQ + i)]),
                             q_rad, lower_rad, upper_rad));
    }
  }
}

// One data row: its id (valid, not seen before), the task, the optional initial state, and the
// task checked against the robot and the horizon. Throws TaskSetError naming the row's line.
TaskSetEntry parseTaskRow(const std::vector<std::string_view>& fields, const std::vector<std::string>& header,
                          const ColumnMap& map, const std::map<std::string, std::size_t, std::less<>>& id_lines,
                          const robot::RobotParameters& parameters, const BattingConfig& config,
                          const LineError& error) {
  if (fields.size() != header.size()) {
    error.fail(fmt::format("expected {} values (one per header column), got {}", header.size(), fields.size()));
  }

  TaskSetEntry entry;
  const std::string_view id = fields[map.task[0]];
  if (!isValidTaskId(id)) {
    error.fail(fmt::format("{}: '{}' is not a task id (1 to {} characters from A-Z a-z 0-9 . _ -)",
                           columnName(header, map.task[0]), excerpt(id), kMaxIdLength));
  }
  if (const auto seen = id_lines.find(id); seen != id_lines.end()) {
    error.fail(fmt::format("{}: duplicate id '{}' (also on line {})", columnName(header, map.task[0]), id,
                           seen->second));
  }
  entry.id = std::string(id);
  std::array<double, kTaskColumnCount - 1> values{};
  for (std::size_t c = 1; c < kTaskColumnCount; ++c) {
    values[c - 1] = parseNumber(fields[map.task[c]], columnName(header, map.task[c]), error);
  }
  entry.task.hit_time_s = values[0];
  entry.task.position_m = Eigen::Vector3d(values[1], values[2], values[3]);
  entry.task.velocity_mps = Eigen::Vector3d(values[4], values[5], values[6]);

  if (!map.state.empty()) {
    const bool all_empty = std::all_of(map.state.begin(), map.state.end(),
                                       [&fields](std::size_t index) { return fields[index].empty(); });
    if (!all_empty) {
      InitialState x;
      for (std::size_t c = 0; c < kStateColumnCount; ++c) {
        x[static_cast<Eigen::Index>(c)] = parseNumber(fields[map.state[c]], columnName(header, map.state[c]), error);
      }
      checkInitialState(x, header, map, parameters, error);
      entry.initial_state = x;
    }
  }

  try {
    validateTask(entry.task, parameters.geometry, config.horizon_s, parameters.sample_time_s,
                 config.task_tolerances);
  } catch (const TaskError& problem) {
    error.fail(fmt::format("task '{}': {}", entry.id, problem.what()));
  }
  return entry;
}

std::string formatNumber(double value) { return fmt::format("{}", value); }

}  // namespace

const std::vector<std::string>& taskSetTaskColumns() {
  static const std::vector<std::string> columns = {"id",        "t_d_s",     "p_d_x_m",   "p_d_y_m",
                                                   "p_d_z_m",   "v_d_x_mps", "v_d_y_mps", "v_d_z_mps"};
  return columns;
}

const std::vector<std::string>& taskSetInitialStateColumns() {
  static const std::vector<std::string> columns = {
      "q1_rad",        "q2_rad",        "q3_rad",        "dq1_rad_per_s",     "dq2_rad_per_s",     "dq3_rad_per_s",
      "theta1_rad",    "theta2_rad",    "theta3_rad",    "dtheta1_rad_per_s", "dtheta2_rad_per_s", "dtheta3_rad_per_s"};
  return columns;
}

bool isValidTaskId(std::string_view id) {
  if (id.empty() || id.size() > kMaxIdLength) return false;
  return std::all_of(id.begin(), id.end(), [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '.' || c == '_' ||
           c == '-';
  });
}

TaskSet parseTaskSet(std::string_view text, const std::string& source_name, const robot::RobotParameters& parameters,
                     const BattingConfig& config, std::vector<std::string>* skipped_rows) {
  TaskSet tasks;
  std::map<std::string, std::size_t, std::less<>> id_lines;
  std::vector<std::string> header;
  ColumnMap map;
  std::size_t header_line = 0;
  csv::ContentLines lines(text);
  for (std::string_view line; lines.next(line);) {
    const std::size_t line_number = lines.number();

    const LineError error(source_name, line_number);
    const std::vector<std::string_view> fields = splitFields(line);
    if (header.empty()) {
      for (const std::string_view field : fields) header.emplace_back(field);
      map = mapHeader(header, error);
      header_line = line_number;
      continue;
    }
    // A row's problem either ends the parse or, with `skipped_rows`, skips that row (the
    // message kept): the header's problems always end it.
    try {
      TaskSetEntry entry = parseTaskRow(fields, header, map, id_lines, parameters, config, error);
      id_lines.emplace(entry.id, line_number);
      tasks.push_back(std::move(entry));
    } catch (const TaskSetError& problem) {
      if (skipped_rows == nullptr) throw;
      skipped_rows->emplace_back(problem.what());
    }
  }

  if (header.empty()) {
    LineError(source_name, std::max<std::size_t>(lines.number(), 1))
        .fail(fmt::format("{}: expected a header line starting {}",
                          lines.number() == 0 ? "empty file" : "only comments or blank lines", joined(taskSetTaskColumns())));
  }
  if (tasks.empty()) {
    LineError(source_name, header_line)
        .fail(skipped_rows != nullptr && !skipped_rows->empty()
                  ? fmt::format("no usable tasks after the header (all {} rows skipped; the first: {})",
                                skipped_rows->size(), skipped_rows->front())
                  : std::string("no tasks after the header"));
  }
  return tasks;
}

TaskSet loadTaskSet(const std::filesystem::path& file, const robot::RobotParameters& parameters,
                    const BattingConfig& config, std::vector<std::string>* skipped_rows) {
  const std::string source_name = file.string();
  std::error_code ignored;
  if (std::filesystem::is_directory(file, ignored)) {
    throw TaskSetError(fmt::format("{}: is a folder, not a task-set file", source_name));
  }
  std::ifstream stream(file, std::ios::binary);
  if (!stream) throw TaskSetError(fmt::format("{}: cannot open task-set file", source_name));
  std::ostringstream contents;
  contents << stream.rdbuf();
  if (stream.bad()) throw TaskSetError(fmt::format("{}: cannot read task-set file", source_name));
  return parseTaskSet(contents.view(), source_name, parameters, config, skipped_rows);
}

std::string formatTaskSet(const TaskSet& tasks, std::string_view comment) {
  if (tasks.empty()) throw TaskSetError("task set: no tasks to write");
  const bool with_state =
      std::any_of(tasks.begin(), tasks.end(), [](const TaskSetEntry& entry) { return entry.initial_state.has_value(); });
  std::string text;
  auto out = std::back_inserter(text);
  if (!comment.empty() && comment.back() == '\n') comment.remove_suffix(1);
  std::size_t line_start = 0;
  while (!comment.empty() && line_start <= comment.size()) {
    const std::size_t line_end = std::min(comment.find('\n', line_start), comment.size());
    const std::string_view line = comment.substr(line_start, line_end - line_start);
    fmt::format_to(out, "{}{}\n", line.empty() ? "#" : "# ", line);
    line_start = line_end + 1;
  }
  text += joined(taskSetTaskColumns());
  if (with_state) {
    text += ',';
    text += joined(taskSetInitialStateColumns());
  }
  text += '\n';

  std::map<std::string_view, bool, std::less<>> ids;
  for (const TaskSetEntry& entry : tasks) {
    if (!isValidTaskId(entry.id)) {
      throw TaskSetError(fmt::format("task set: '{}' is not a task id (1 to {} characters from A-Z a-z 0-9 . _ -)",
                                     excerpt(entry.id), kMaxIdLength));
    }
    if (!ids.emplace(entry.id, true).second) throw TaskSetError(fmt::format("task set: duplicate id '{}'", entry.id));
    const HitTask& task = entry.task;
    if (!std::isfinite(task.hit_time_s) || !task.position_m.allFinite() || !task.velocity_mps.allFinite() ||
        (entry.initial_state && !entry.initial_state->allFinite())) {
      throw TaskSetError(fmt::format("task set: task '{}' has a non-finite number", entry.id));
    }
    fmt::format_to(out, "{},{},{},{},{},{},{},{}", entry.id, formatNumber(task.hit_time_s),
                   formatNumber(task.position_m.x()), formatNumber(task.position_m.y()),
                   formatNumber(task.position_m.z()), formatNumber(task.velocity_mps.x()),
                   formatNumber(task.velocity_mps.y()), formatNumber(task.velocity_mps.z()));
    if (with_state) {
      for (Eigen::Index i = 0; i < static_cast<Eigen::Index>(kStateColumnCount); ++i) {
        text += ',';
        if (entry.initial_state) text += formatNumber((*entry.initial_state)[i]);
      }
    }
    text += '\n';
  }
  return text;
}

}  // namespace doggy::problems
