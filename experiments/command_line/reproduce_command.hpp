#pragma once
// `doggy reproduce <name>`: regenerates a result of the thesis (the simulations of §5.5, the
// calibration and state estimation of ch. 4) into --out (default doggy-out/reproduce/<name>):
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
//   calibration   ch. 4, Fig. 4.2/4.3 and 4.5/4.6, in-process through the commands' own run
//                 functions: `doggy simulate --excitation calibration --model bearing --coriolis
//                 off` (gyro noise on, seeded by --seed, --duration long, default 60 s) into
//                 simulate/, then `doggy calibrate --log simulate/log.csv --model bearing
//                 --coriolis off --perturb 0.2 --truth <--params>` into calibrate/ (scripts/calibration-figures.sh's
//                 bearing case). report.md: the parameter table (true, initial, estimate, σ,
//                 relative error, z), the prediction from x₀ (calibrate/validation.png) and the
//                 firmware's Kalman filter against the calibrated and true states
//                 (calibrate/estimator.png) beside the thesis' statements (§4.4.1: positions
//                 < 0.041°, velocities < 0.2 °/s against SLoM's states; bearing within ±1°).
//                 --solver NAME runs it with another registered solver (default tloc). --seeds A-B
//                 runs one such run per seed (at most 1000) and writes, instead of the one run's
//                 files, seeds.csv (one row per seed: seed, status, solves, failed_solves, goals,
//                 mean |Δp| x/y/z in m, mean |Δv| x/y/z in m/s, max |u| commanded in N m, the
//                 largest torque over τ_lim in N m, the largest joint-range excess in rad) and a
//                 report.md whose first lines say how many seeds failed, how many solves failed and
//                 the worst limit figures.
//   open-campus   §6.1: the ball game (experiments/ball_game, open_campus.hpp) with the audience
//                 all round the robot, throws from 3–10 m and the clutter scene; --throws (default
//                 200); files and keys in reproduce_open_campus.hpp.
//   delay         ch. 7's future work: the task of Table 5.1 in MPC with a computation and
//                 transfer delay of 0–5 samples, without and with delay compensation; files and
//                 keys in reproduce_delay.hpp.
//   all           the seven into subfolders of --out, and an index report.md linking each, with
//                 its wall time and the total.
//
// Files: report.md (our figures beside the thesis' figures), summary.json, config.yaml (options,
// robot parameters, batting config), per row <row>.csv (the trajectory layout of `doggy bat`)
// and <row>.png (the bat plot, with <row>.dat and <row>.gp); random-goals also goals.csv;
// calibration: simulate/ and calibrate/ (the files of doggy simulate and doggy calibrate), no
// CSV of its own.
// summary.json keys: command ("reproduce"), name, doggy_version, status ("ok" or "failure"),
// seed, and per table `rows` [{id, label, status, message, achieved_position_m,
// achieved_velocity_mps, thesis_position_m, thesis_velocity_mps, position_error_m,
// velocity_error_mps, wall_time_s}]; random-goals: solver, duration_s, solves, failed_solves,
// max_abs_torque_command_Nm, max_torque_over_limit_Nm, max_joint_limit_excess_rad, goals (count), thesis_goals,
// mean_abs_position_error_m [3], mean_abs_velocity_error_mps [3], thesis_mean_abs_position_error_m,
// thesis_mean_abs_velocity_error_mps, per_goal [{issue_time_s, hit_time_s, t_d_s, p_d_m, v_d_mps,
// achieved_position_m, achieved_velocity_mps, position_error_m, velocity_error_mps}];
// calibration: message ("" or why it failed), model ("bearing"), duration_s (the log), perturb,
// effects {coriolis, static_friction, sensor_noise}, simulate {exit_status, status, samples,
// max_bearing_deflection_rad, wall_time_s}, calibrate {exit_status, status, identified,
// iterations, total_time_s (solve + covariance), wall_time_s}, parameters [{name, true_value,
// initial_value, value, standard_deviation, relative_error (null for a true 0), absolute_error
// (biases and rotation-vector components), z_score}], max_relative_error {name, value},
// max_abs_z_score {name, value}, within_3_sigma (count), validation and estimator (as in
// calibrate/summary.json: the prediction's RMS per signal; the filter's errors vs_calibration
// and vs_truth, RMS and max in deg and deg/s), thesis_estimator_position_max_deg (0.041),
// thesis_estimator_velocity_max_deg_per_s (0.2), thesis_bearing_range_deg (1); all: parts
// [{name, status, wall_time_s}]; then wall_time_s. The seed is random-goals' goal seed and the
// calibration log's noise seed; the tables are deterministic and ignore it. random-goals with
// --seeds: solver, seeds [A, B], failed_seeds, failed_solves, refused_policies,
// hold_pose_entries, first_policy_resolves, max_abs_torque_command_Nm,
// max_torque_over_limit_Nm, max_joint_limit_excess_rad, worst_mean_abs_position_error_m [3],
// worst_mean_abs_velocity_error_mps [3], per_seed [{the columns of seeds.csv and
// first_policy_resolves}]; report.md's first
// lines state the status, the failed seeds and solves.
//
// Exit status: kExitOk; kExitFailure when a run reported a solver or plant failure or the
// calibration did not identify the model (everything is written) or an output cannot be written; kExitUsage for an unknown name (the message lists
// the names), a bad option, parameter file or batting config, or a missing gnuplot.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "command.hpp"
#include "common_options.hpp"

namespace doggy::experiments {

/// table-5.1, table-5.2, table-5.3, random-goals, calibration, all.
const std::vector<std::string>& reproduceNames();

struct ReproduceOptions {
  std::string name;
  CommonOptions common;               ///< out_dir empty = doggy-out/reproduce/<name>
  std::filesystem::path config_file;  ///< empty = problems::defaultBattingConfigFile()
  std::uint64_t seed = 1;             ///< random-goals' goal seed, the calibration log's noise seed
  /// random-goals over several seeds, "A-B" (inclusive; empty: the one --seed)
  std::string seeds;
  /// random-goals' solver (a registered name)
  std::string solver = "tloc";
  /// random-goals' run length (default 14 s) and the calibration log's (default 60 s)
  std::optional<double> duration_s;
  /// open-campus' number of throws (default kOpenCampusThrows)
  std::optional<int> throws;
};

/// Declares `reproduce` on `parent` and returns how to run it.
Subcommand addReproduceCommand(CLI::App& parent);

/// Runs it; errors and the progress log go to `streams.err`.
int runReproduce(const ReproduceOptions& options, const CommandStreams& streams);

}  // namespace doggy::experiments
