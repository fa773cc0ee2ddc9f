#pragma once
// The task flags every subcommand that takes one batting task shares (thesis §5.4):
//   --t-d SECONDS   desired hit time t_d from the start, s (default 0.6)
//   --p-d X,Y,Z     desired head centre p_d in the world frame, m (default 0,0,2.0233)
//   --v-d X,Y,Z     desired head velocity v_d, m/s (default 1.7629,1.7629,0)
//   --wait          no task: wait at (return to) the rest pose; excludes the three above
// The defaults are the task of thesis Table 5.1/5.2.

#include <string>

#include <Eigen/Core>

#include "doggy/problems/task.hpp"

namespace CLI {
class App;
}

namespace doggy::experiments {

inline constexpr double kDefaultHitTime_s = 0.6;
inline constexpr const char* kDefaultHitPosition = "0,0,2.0233";
inline constexpr const char* kDefaultHitVelocity = "1.7629,1.7629,0";

struct TaskOptions {
  double hit_time_s = kDefaultHitTime_s;
  std::string position = kDefaultHitPosition;  ///< as given, parsed by resolveTask
  std::string velocity = kDefaultHitVelocity;
  bool wait = false;
};

/// Declares --t-d, --p-d, --v-d and --wait on `command`, bound to `options`.
void addTaskOptions(CLI::App& command, TaskOptions& options);

/// Parses "X,Y,Z": exactly three finite numbers separated by commas (blanks around a number are
/// allowed). Throws UsageError "<option>: …" naming the option, the unit and what was given.
Eigen::Vector3d parseVector3(const std::string& text, const std::string& option, const std::string& unit);

/// The task the options name (empty for --wait). Throws UsageError for malformed values; whether
/// the task is reachable is problems::validateTask's business (TaskError).
problems::Task resolveTask(const TaskOptions& options);

/// "t_d = 0.6 s, p_d = (0, 0, 2.0233) m, v_d = (1.7629, 1.7629, 0) m/s" or "wait".
std::string describeTask(const problems::Task& task);

}  // namespace doggy::experiments
