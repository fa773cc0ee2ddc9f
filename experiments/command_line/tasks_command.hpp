#pragma once
// `doggy tasks generate`: writes a task-set file (the format of problems/task_set.hpp) of --n
// random feasible batting tasks (problems/random_tasks.hpp: joint angles uniform in 70 % of
// each joint's range mapped to p_d on the head sphere, v_d tangent with a speed uniform in
// [0.5, 2] m/s, t_d uniform in [0.3, 0.7] s), ids task-001…, rest starts, seeded by --seed.
// The file starts with comment lines naming the command, the seed and the ranges.
//
// Every task is checked against the robot parameters (--params) and the batting config's
// horizon and tolerances (--config), so the file is one `doggy bench --tasks` accepts with the
// same files.
//
// Exit status: kExitOk; kExitFailure when the file cannot be written; kExitUsage for a bad
// option, an existing --out without --force, a folder as --out, a bad parameter file or
// batting config, or a generated task the config's horizon cannot hold — one line on the error
// stream, nothing written.

#include <cstdint>
#include <filesystem>

#include "command.hpp"

namespace doggy::experiments {

struct TasksGenerateOptions {
  int count = 10;
  std::uint64_t seed = 1;
  std::filesystem::path out_file;     ///< required
  bool force = false;                 ///< replace an existing out_file
  std::filesystem::path params_file;  ///< empty = robot::defaultParameterFile()
  std::filesystem::path config_file;  ///< empty = problems::defaultBattingConfigFile()
};

/// Declares `tasks` (with its subcommand `generate`) on `parent` and returns how to run it.
Subcommand addTasksCommand(CLI::App& parent);

/// Runs `tasks generate`; errors and the log go to `streams.err`. Returns the exit status.
int runTasksGenerate(const TasksGenerateOptions& options, const CommandStreams& streams);

}  // namespace doggy::experiments
