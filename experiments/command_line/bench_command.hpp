#pragma once
// `doggy bench`: every solver of --solvers on every task of a task set, each solve followed by a
// closed-loop run of its policy in the plant (closed_loop.hpp), with the results written into
// --out (default doggy-out/bench).
//
// Tasks: --tasks FILE (a task-set file, problems/task_set.hpp), or --random N --seed S (N tasks
// of problems/random_tasks.hpp, ids task-001…), or by default the shipped
// experiments/tasks/default.csv (written by `doggy tasks generate --n 10 --seed 1`).
//
// Per (task, solver), tasks in file order and solvers in --solvers order:
//   1. --repeats R solves from the task's initial state (rest at the zero pose unless the task
//      set gives one), each on a fresh batting problem (--config, the controller's model = the
//      plant's parameters, --params) and a fresh solver without warm start. The solve time is
//      the median of the R SolveResult::solve_time_s; the results (status, iterations, cost,
//      predicted states and inputs, policy) are compared bit for bit and the first is used.
//   2. If the first solve returned a policy (solvers::hasPolicy): runClosedLoop from the same
//      state in --plant with --mode open-loop (Pseudo Code 2: its own solve at t = 0, which
//      must equal the first repeat, then that one policy with its feedback gains over the
//      horizon it was computed for — past it the policy would only hold its last law) or --mode
//      mpc (Pseudo Code 1: re-solved every 20 ms, warm-started, for t_d + 1 s).
//   Success = the first solve returned a policy, the plant run finished without a plant
//   failure, and (mpc) no later solve failed. A failed solve is a row, never an abort.
//
// Files:
// - results.csv   a header line, then one row per (task, solver): task (id), solver, status
//                 (solvers::toString of the first solve, verbatim, or "exception" when the
//                 solver threw), success (0/1), plant_status (robot::toString of the plant's
//                 status: ok, non-finite command, non-finite state, solver failure (CVODE); or
//                 "not run" without a policy), iterations, solve_time_s (median of the repeats),
//                 solve_time_min_s, solve_time_max_s, repeats_identical (0/1; the open-loop
//                 run's own solve included), cost, predicted_max_joint_limit_violation_rad,
//                 predicted_max_torque_violation_Nm (of the solver's predicted trajectory),
//                 plant_max_joint_limit_violation_rad (max(0, −min_joint_limit_margin_rad)
//                 over the run), plant_max_torque_over_limit_Nm (max over the run of the
//                 commanded |u| − τ_lim, 0 if never over), position_error_m and
//                 velocity_error_mps (|p − p_d| and |v − v_d| of the plant's head at t_d),
//                 policy_finite (0/1: the first solve handed on a policy whose entries are all
//                 finite), closed_loop_solves, closed_loop_failed_solves,
//                 closed_loop_refused_policies, closed_loop_hold_pose_entries (the policy guard's
//                 refusals, and how often the loop held the pose instead),
//                 closed_loop_solve_time_p50_s, closed_loop_solve_time_p99_s (the plant run's
//                 solves, wall clock), closed_loop_missed_periods (mpc: its solves longer than
//                 the 20 ms camera period). Numbers the run did not
//                 produce (no plant run, or it stopped before t_d) are "nan".
// - summary.md    the settings and one row per solver: success rate, finite-policy rate, |Δp|
//                 and |Δv| percentiles (50/90/max over the successful runs), solve-time
//                 percentiles (50/90/max over all tasks) and the time ratio against tloc (the
//                 median over tasks of solve time ÷ tloc's solve time on the same task, when
//                 tloc is among the solvers); then the statuses, the limit figures, the
//                 policy guard's refusals and holds; in mpc the closed-loop solve times (p50/p99)
//                 and missed periods; and the failed runs.
// - summary.json  keys, in this order: command ("bench"), doggy_version, status ("ok" or
//                 "failure"), message ("" when ok), mode, plant, firmware ("ideal" or "sil"), repeats, task_source, tasks
//                 (count), solver_names [in order], solvers {<name>: {tasks, successes,
//                 success_rate, finite_policy_rate, statuses {<status>: count},
//                 median_solve_time_s, p90_solve_time_s, max_solve_time_s,
//                 median_position_error_m, p90_position_error_m, max_position_error_m,
//                 median_velocity_error_mps, p90_velocity_error_mps, max_velocity_error_mps,
//                 max_torque_over_limit_nm, max_joint_limit_violation_rad (both in the plant,
//                 over the runs), max_predicted_torque_violation_nm,
//                 max_predicted_joint_limit_violation_rad, time_ratio_to_tloc (null without
//                 tloc), repeats_identical, refused_policies, hold_pose_entries (the policy
//                 guard's, summed over the plant runs), closed_loop_solve_time_p50_s,
//                 closed_loop_solve_time_p99_s (over every solve of the plant runs),
//                 missed_periods (mpc: solves longer than the camera period, summed)}}, failures [{task, solver, status, plant_status,
//                 message}], skipped_rows [one line per task row skipped by --on-bad-row skip], jobs, wall_time_s. Figures without data (no successful run) are null.
// - tasks.csv     the task set that was run (problems/task_set.hpp format).
// - errors.png    the distribution (empirical CDF) of |Δp| (mm) and |Δv| (m/s) at t_d per
//                 solver over its successful runs, log scale; not drawn when no run succeeded.
// - solve_times.png  the distribution of the solve time per solver, log scale.
// - trajectories.png  the plot task (--plot-task, default the first): joint positions q (deg)
//                 and commanded torques u (N m, ±τ_lim dotted) of every solver whose policy ran,
//                 overlaid, t_d marked; not drawn when no policy ran on it.
//   Each plot comes with its .dat and .gp (edit the script and run 'gnuplot NAME.gp' there).
// - config.yaml   every option as resolved (defaults included), the run facts, the robot
//                 parameters (formatParameters) and the batting config.
//
// Progress: one log line per (task, solver) on the error stream with done/total and the ETA.
//
// Exit status: kExitOk; kExitFailure when a run failed — a solve or the plant, not a run the
// policy guard held (BenchRow::heldByTheGuard: a result, counted in results.csv) — (all outputs
// are written) or an output cannot be written; kExitUsage for a bad option (an unknown solver: the message lists
// the registered ones), an unreadable or malformed task file, a bad parameter file or batting
// config, a task the config cannot hold, or a missing gnuplot — one line on the error stream,
// nothing written, no output folder created.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "bench_run.hpp"
#include "command.hpp"
#include "common_options.hpp"

namespace doggy::experiments {

inline const std::filesystem::path kBenchDefaultOutDir = "doggy-out/bench";

struct BenchOptions {
  CommonOptions common{robot::defaultParameterFile(), kBenchDefaultOutDir};
  std::filesystem::path config_file;   ///< batting config; empty = problems::defaultBattingConfigFile()
  std::string solvers = "tloc,tloc-ls,ipopt,nlopt";  ///< comma-separated registered solver names
  std::filesystem::path tasks_file;    ///< empty: random_tasks, or defaultTaskSetFile()
  std::optional<int> random_tasks;     ///< --random N
  std::uint64_t seed = 1;              ///< seed of --random
  int repeats = 3;                     ///< solves per (task, solver)
  std::string mode = "open-loop";      ///< "open-loop" (Pseudo Code 2) or "mpc" (Pseudo Code 1)
  std::string plant = "nominal";       ///< plant_variant.hpp
  std::string firmware = "ideal";      ///< "ideal" or "sil" (closed_loop.hpp FirmwareLoop)
  std::string plot_task;               ///< id of the task whose trajectories are plotted; empty = the first
  std::string on_bad_row = "reject";   ///< a malformed task row: "reject" (exit 2) or "skip" (logged, listed)
  int jobs = 0;                        ///< parallel (task, solver) runs; 0 = one per core
};

/// Declares `bench` on `parent` and returns how to run it.
Subcommand addBenchCommand(CLI::App& parent);

/// Runs the benchmark; errors and the progress log go to `streams.err`. Returns the exit status.
int runBench(const BenchOptions& options, const CommandStreams& streams);

}  // namespace doggy::experiments
