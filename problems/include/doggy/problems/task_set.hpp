#pragma once
// Task-set files: a list of batting tasks (thesis §5.4), one per row, for `doggy bench` and
// written by `doggy tasks generate`. The format is defined here and nowhere else.
//
// File format
// -----------
// A CSV text file (UTF-8 or ASCII; "\n" or "\r\n" line endings; a UTF-8 byte-order mark is
// ignored):
//
//   # Comment lines start with '#' (optionally after spaces) and are ignored, as are blank lines.
//   id,t_d_s,p_d_x_m,p_d_y_m,p_d_z_m,v_d_x_mps,v_d_y_mps,v_d_z_mps
//   task-001,0.6,0,0,2.0233,1.7629,1.7629,0
//
// - The first line that is neither a comment nor blank is the header: comma-separated column
//   names (spaces around them allowed) in any order. Required: `id`, `t_d_s` (hit time t_d
//   from the start, s), `p_d_x_m,p_d_y_m,p_d_z_m` (head centre p_d, world frame, m),
//   `v_d_x_mps,v_d_y_mps,v_d_z_mps` (head velocity v_d, m/s).
// - Optional, all twelve or none: the initial state, the controller's rigid state of eq. (3.4)
//   x = (q, q̇, θ, θ̇) at t = 0: `q1_rad,q2_rad,q3_rad` (link angles), `dq1_rad_per_s,
//   dq2_rad_per_s,dq3_rad_per_s`, `theta1_rad,theta2_rad,theta3_rad` (motor angles on the link
//   side), `dtheta1_rad_per_s,dtheta2_rad_per_s,dtheta3_rad_per_s`; index 1, 2, 3 = yaw,
//   pitch, roll (the names of `doggy bat`'s trajectory.csv). Without these columns, or with
//   all twelve cells of a row empty, the task starts at rest at the zero pose. The plant starts
//   from it with its bearing coordinates zero.
// - Unknown and duplicate column names are errors.
// - Every row has one field per column. `id`: 1 to 64 characters from A–Z a–z 0–9 . _ -,
//   unique in the file. Numbers: decimal or scientific notation, finite.
// - Every task must pass validateTask with the robot's geometry and sample time and the batting
//   config's horizon and tolerances (p_d on the head sphere, v_d tangent to it, t_d inside the
//   horizon); the initial link angles must lie within the joint limits (inclusive).
// - At least one task.
//
// Errors are one line `FILE:LINE: problem` naming the column where one is at fault
// (TaskSetError), e.g. "tasks.csv:4: p_d_x_m (column 3): not a number: '0.1.2'".
//
// formatTaskSet writes numbers in the shortest form that reads back to the same double
// (fmt's "{}"), so parseTaskSet(formatTaskSet(s)) == s bit for bit.

#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "doggy/problems/batting_problem.hpp"
#include "doggy/problems/task.hpp"
#include "doggy/robot/dynamics.hpp"
#include "doggy/robot/parameters.hpp"

namespace doggy::problems {

/// A task-set file or text that cannot be used; `what()` is one line naming the file and line.
class TaskSetError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The controller's rigid 12-state (q1..q3 rad, q̇1..q̇3 rad/s, θ1..θ3 rad, θ̇1..θ̇3 rad/s).
using InitialState = robot::RigidModel::State;

struct TaskSetEntry {
  std::string id;
  HitTask task;
  std::optional<InitialState> initial_state;  ///< empty: rest at the zero pose
};

using TaskSet = std::vector<TaskSetEntry>;

/// The eight task columns, in the order formatTaskSet writes them.
const std::vector<std::string>& taskSetTaskColumns();
/// The twelve initial-state columns, in the order of the state vector.
const std::vector<std::string>& taskSetInitialStateColumns();

/// Whether `id` is a valid task id (1–64 characters from A–Z a–z 0–9 . _ -).
bool isValidTaskId(std::string_view id);

/// Parses task-set text; `source_name` names it in error messages. Every task is checked
/// against `parameters` (geometry, sample time, joint limits) and `config` (horizon, task
/// tolerances). Throws TaskSetError. With `skipped_rows`, a bad row (wrong field count, bad id
/// or number, unreachable task, …) is skipped and its one-line message appended there instead;
/// a bad header, no header, or no usable row still throws.
TaskSet parseTaskSet(std::string_view text, const std::string& source_name,
                     const robot::RobotParameters& parameters, const BattingConfig& config,
                     std::vector<std::string>* skipped_rows = nullptr);

/// Reads and parses a task-set file. Throws TaskSetError (also for a missing or unreadable file).
TaskSet loadTaskSet(const std::filesystem::path& file, const robot::RobotParameters& parameters,
                    const BattingConfig& config, std::vector<std::string>* skipped_rows = nullptr);

/// The file text of `tasks`: each line of `comment` as a "# " comment line (none if empty), the
/// header, one row per task. The initial-state columns are written when any task has an initial
/// state (the others get empty cells). Throws TaskSetError for an empty set, an invalid or
/// duplicate id, or a non-finite number — what parseTaskSet would reject on its own; whether a
/// task is reachable is checked on reading, against the parameters it is read with.
std::string formatTaskSet(const TaskSet& tasks, std::string_view comment = {});

}  // namespace doggy::problems
