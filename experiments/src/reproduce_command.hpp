#pragma once
// `doggy reproduce <name>`: regenerates a simulation result of thesis §5.5 into --out (default
// doggy-out/reproduce/<name>):
//
//   table-5.1     §5.5.2: the task p_d = (0, 0, 2.0233) m, v_d = (1.7629, 1.7629, 0) m/s,
//                 t_d = 0.6 s by MPC (tloc) in the nominal plant; rows: the controller's model
//                 without/with belt damping × without/with Coulomb friction.
//   table-5.2     §5.5.3: the same task with the full model; plant without / with the flexible
//                 yaw bearing.
//   table-5.3     §5.5.4 (simulation columns): p_d = (0, 0, 2.0233) m, v_d = (1.7629, 0, 0) m/s,
//                 t_d = 0.5 s, open loop (Pseudo Code 2: four TLOC iterations from x_0 = 0);
//                 plant with / without the bearing.
//   random-goals  §5.5.1, Fig. 5.4: about 14 s (--duration) of random goals in one continuous
//                 run (closed_loop.hpp runGoalSequence), seeded by --seed. Each goal: q drawn
//                 uniformly inside 70 % of every joint range, p_d = the rigid head position at q
//                 (so on the reachable sphere, inside the limits); v_d tangent to the sphere in a
//                 uniformly random tangent direction with a speed uniform in [0.5, 2.0] m/s;
//                 t_d uniform in [0.3, 0.7] s from the moment the goal is issued. A goal is issued
//                 at the first camera sample at which the robot has returned (|q_i| < 0.02 rad,
//                 |q̇_i| < 0.05 rad/s) or 1.5 s after the previous hit.
//   all           the four into subfolders of --out, and an index report.md.
//
// Files: report.md (our figures beside the thesis' figures), summary.json, config.yaml (options,
// robot parameters, batting config), per row <row>.csv (the trajectory layout of `doggy bat`)
// and <row>.png (the bat plot, with <row>.dat and <row>.gp); random-goals also goals.csv.
// summary.json keys: command ("reproduce"), name, doggy_version, status ("ok" or "failure"),
// seed, and per table `rows` [{id, label, status, message, achieved_position_m,
// achieved_velocity_mps, thesis_position_m, thesis_velocity_mps, position_error_m,
// velocity_error_mps, wall_time_s}]; random-goals: duration_s, goals (count), thesis_goals,
// mean_abs_position_error_m [3], mean_abs_velocity_error_mps [3], thesis_mean_abs_position_error_m,
// thesis_mean_abs_velocity_error_mps, per_goal [{issue_time_s, hit_time_s, t_d_s, p_d_m, v_d_mps,
// achieved_position_m, achieved_velocity_mps, position_error_m, velocity_error_mps}]; then
// wall_time_s.
//
// Exit status: kExitOk; kExitFailure when a run reported a solver or plant failure (everything
// is written) or an output cannot be written; kExitUsage for an unknown name (the message lists
// the names), a bad option, parameter file or batting config, or a missing gnuplot.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "command.hpp"
#include "common_options.hpp"

namespace doggy::experiments {

/// table-5.1, table-5.2, table-5.3, random-goals, all.
const std::vector<std::string>& reproduceNames();

struct ReproduceOptions {
  std::string name;
  CommonOptions common;               ///< out_dir empty = doggy-out/reproduce/<name>
  std::filesystem::path config_file;  ///< empty = problems::defaultBattingConfigFile()
  std::uint64_t seed = 1;             ///< random-goals' goal seed
  std::optional<double> duration_s;   ///< random-goals' run length; default 14 s
};

/// Declares `reproduce` on `parent` and returns how to run it.
Subcommand addReproduceCommand(CLI::App& parent);

/// Runs it; errors and the progress log go to `streams.err`.
int runReproduce(const ReproduceOptions& options, const CommandStreams& streams);

}  // namespace doggy::experiments
