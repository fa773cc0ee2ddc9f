#pragma once
// `doggy throw-task`: throws from the throw generator (robot/ball, seeded by --seed) turned into
// batting tasks by the hitting planner (problems/ball_task); writes throws.csv (one row per
// throw: the thrower, the release state, the flight time, whether it was aimed and what became
// of it, t_d, p_d, v_d, the predicted landing point and its error to the target) and
// summary.json (the counts per status, the landing errors of the issued tasks) into --out, as one
// output set. The core a later `doggy throw` (rendered stereo images) builds on.
//
// Exit status: kExitOk; kExitFailure when an output cannot be written; kExitUsage for a bad
// option, ball file, parameter file or batting config — one line on the error stream, nothing
// written.

#include <cstdint>
#include <filesystem>

#include "command.hpp"
#include "common_options.hpp"

namespace doggy::experiments {

struct ThrowTaskOptions {
  CommonOptions common;
  std::uint64_t seed = 1;
  int throws = 100;
  std::filesystem::path ball_file;    ///< empty = ball::defaultBallFile()
  std::filesystem::path config_file;  ///< empty = problems::defaultBattingConfigFile()
};

/// Declares `throw-task` on `parent` and returns how to run it.
Subcommand addThrowTaskCommand(CLI::App& parent);

/// Runs `throw-task`; errors and the log go to `streams.err`. Returns the exit status.
int runThrowTask(const ThrowTaskOptions& options, const CommandStreams& streams);

}  // namespace doggy::experiments
