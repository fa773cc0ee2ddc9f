#pragma once
// `doggy bench --scaling`: how each solver's solve time grows with the horizon N.
//
// Per solver (--solvers; default every registered one, solvers::registeredSolverNames) and per
// horizon N of --horizons (steps of the sample time T_s = 4 ms), ascending:
//   the batting config (--config) with horizon_s = N·T_s, the controllers' model = --params (the
//   rigid model: the controllers cannot use the bearing model yet), and the task family of
//   scalingTask: Table 5.1's p_d (the head of the zero pose) and v_d (the command line's
//   default, task_options.hpp) with t_d at the fraction of the horizon Table 5.1 has in the
//   given config (0.6 s of 1 s: 60 %), rounded to a sample. At N = 250 it is Table 5.1 itself.
//   --repeats R solves from rest, each on a fresh problem and solver without warm start; the
//   solve's cost is the process CPU time of Solver::solve (clock_gettime
//   CLOCK_PROCESS_CPUTIME_ID, setup excluded; CPU rather than wall time because the shared
//   machine's load stretches wall time), the median over the repeats; the solver's own wall
//   time (SolveResult::solve_time_s) is reported beside it. Status and iterations are the
//   first repeat's.
// The fitted exponent of a solver is the least-squares slope of log(median CPU time) against
// log N over the horizons whose first solve returned a policy (solvers::hasPolicy); null with
// fewer than two. The per-iteration exponent is the same fit of the time per iteration.
//
// Files in --out:
// - scaling.csv   a header line, then one row per (solver, horizon): solver, horizon_steps,
//                 horizon_s, hit_time_s, status (solvers::toString, or "exception"), iterations,
//                 median_solve_cpu_s, min_solve_cpu_s, max_solve_cpu_s, median_solve_wall_s,
//                 cost; "nan" for what a solve that threw did not produce.
// - summary.json  keys, in this order: command ("bench"), mode ("scaling"), doggy_version,
//                 status ("ok" or "failure"), message, repeats, sample_time_s, horizon_steps
//                 [...], hit_time_fraction, position_m [3], velocity_mps [3], timing (what the
//                 times measure), solver_names [...], solvers {<name>: {exponent,
//                 per_iteration_exponent, fitted_horizon_steps [...], failed_horizon_steps
//                 [...]}}, wall_time_s.
// - scaling.png   median CPU time against N on log–log axes, one line per solver (the key gives
//                 its exponent), with scaling.dat and scaling.gp.
// - config.yaml   the options, the robot parameters and the batting config as given.
// Without --out the files go to doggy-out/bench-scaling, not into bench's default folder.
//
// Progress: one line per (solver, horizon) on the error stream, with the ETA.
// Exit status: kExitOk when every first solve returned a policy; kExitFailure when one did not
// (every output is written, the row says which) or an output cannot be written; kExitUsage for
// a bad option value (--horizons not a comma-separated list of distinct integers, a horizon the
// batting config cannot hold, an unknown solver), a bad parameter file or config, or a missing
// gnuplot — one line on the error stream, nothing written.

#include <string>
#include <vector>

#include "bench_command.hpp"
#include "command.hpp"
#include "doggy/problems/task.hpp"

namespace CLI {
class App;
class Option;
}  // namespace CLI

namespace doggy::experiments {

struct BenchScalingOptions {
  bool enabled = false;                     ///< --scaling
  std::string horizons = "50,100,200,300,500";  ///< --horizons, steps of T_s
  const CLI::Option* solvers_option = nullptr;  ///< bench's --solvers: given or not (default: all)
  const CLI::Option* out_option = nullptr;      ///< bench's --out: given or not (default: its own folder)
};

/// Declares --scaling and --horizons on `command` (bench, whose options exist already) and makes
/// --scaling exclude the options that only a task-set benchmark has.
void addBenchScalingOptions(CLI::App& command, BenchScalingOptions& scaling);

/// Runs the scaling study with bench's --params, --out, --config, --solvers and --repeats.
int runBenchScaling(const BenchOptions& options, const BenchScalingOptions& scaling, const CommandStreams& streams);

/// The task of the scaling family for a horizon of `horizon_steps` samples: `reference`'s p_d
/// and v_d, its t_d moved to `hit_time_fraction` of the horizon, rounded to a sample.
problems::HitTask scalingTask(const problems::HitTask& reference, double hit_time_fraction, int horizon_steps,
                              double sample_time_s);

/// The least-squares slope of log y against log x; NaN with fewer than two distinct x.
double logLogSlope(const std::vector<double>& x, const std::vector<double>& y);

}  // namespace doggy::experiments
