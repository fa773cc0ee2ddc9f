#include "task_options.hpp"

#include <charconv>
#include <cmath>
#include <system_error>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "doggy/robot/csv_text.hpp"

#include "command.hpp"
#include "common_options.hpp"

namespace doggy::experiments {
namespace {

std::string trimmed(const std::string& text) {
  const std::size_t first = text.find_first_not_of(" \t");
  if (first == std::string::npos) return {};
  const std::size_t last = text.find_last_not_of(" \t");
  return text.substr(first, last - first + 1);
}

/// One finite number spelled entirely by `text` (no trailing characters), else empty.
std::optional<double> parseNumber(const std::string& text) {
  double value = 0.0;
  if (csv::parseFiniteNumber(text, value)) return std::nullopt;
  return value;
}

std::string formatVector(const Eigen::Vector3d& v) {
  return fmt::format("({:.10g}, {:.10g}, {:.10g})", v.x(), v.y(), v.z());
}

}  // namespace

void addTaskOptions(CLI::App& command, TaskOptions& options) {
  CLI::Option* t_d = command
      .add_option("--t-d", options.hit_time_s,
                  fmt::format("desired hit time t_d in s from the start (must lie in the horizon "
                              "of the batting config); default: {}",
                              kDefaultHitTime_s))
      ->type_name("SECONDS")
      ->check(finiteNumber("a finite time in s"));  // CLI11 alone reads --t-d '' as 0
  CLI::Option* p_d = command
      .add_option("--p-d", options.position,
                  fmt::format("desired head centre p_d in m, world frame, three comma-separated "
                              "numbers (must lie on the head sphere of radius 1.010069 m about "
                              "(0, 0, 1.0132) m); default: {}",
                              kDefaultHitPosition))
      ->type_name("X,Y,Z");
  CLI::Option* v_d = command
      .add_option("--v-d", options.velocity,
                  fmt::format("desired head velocity v_d in m/s, three comma-separated numbers "
                              "(must be tangent to the head sphere at p_d); default: {}",
                              kDefaultHitVelocity))
      ->type_name("X,Y,Z");
  command
      .add_flag("--wait", options.wait,
                "no task: wait at (return to) the rest pose; excludes --t-d, --p-d and --v-d; "
                "default: the hit task above (thesis Table 5.1)")
      ->excludes(t_d)
      ->excludes(p_d)
      ->excludes(v_d);
}

Eigen::Vector3d parseVector3(const std::string& text, const std::string& option, const std::string& unit) {
  std::vector<std::string> fields;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = text.find(',', start);
    fields.push_back(trimmed(text.substr(start, comma == std::string::npos ? std::string::npos : comma - start)));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  const auto fail = [&](const std::string& problem) {
    return UsageError(fmt::format("{}: expected three finite numbers X,Y,Z in {} separated by commas, {} in '{}'",
                                  option, unit, problem, text));
  };
  if (fields.size() != 3) throw fail(fmt::format("got {} value{}", fields.size(), fields.size() == 1 ? "" : "s"));
  Eigen::Vector3d values;
  for (std::size_t i = 0; i < 3; ++i) {
    const std::optional<double> value = parseNumber(fields[i]);
    if (!value) throw fail(fmt::format("'{}' is not a finite number", fields[i]));
    values[static_cast<Eigen::Index>(i)] = *value;
  }
  return values;
}

problems::Task resolveTask(const TaskOptions& options) {
  if (options.wait) return std::nullopt;
  if (!std::isfinite(options.hit_time_s)) {
    throw UsageError(fmt::format("--t-d: must be a finite time in s, got {}", options.hit_time_s));
  }
  problems::HitTask task;
  task.hit_time_s = options.hit_time_s;
  task.position_m = parseVector3(options.position, "--p-d", "m");
  task.velocity_mps = parseVector3(options.velocity, "--v-d", "m/s");
  return task;
}

std::string describeTask(const problems::Task& task) {
  if (!task) return "wait";
  return fmt::format("t_d = {:.10g} s, p_d = {} m, v_d = {} m/s", task->hit_time_s, formatVector(task->position_m),
                     formatVector(task->velocity_mps));
}

}  // namespace doggy::experiments
