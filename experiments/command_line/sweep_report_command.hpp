#pragma once
// `doggy sweep report --db FILE --out DIR`: what a sweep found, for a researcher choosing weights.
//
// A configuration is one point of the design with one plant and one solver, i.e. the settings
// without the task; its figures are over its tasks: the median |Δp| at t_d and the median RMS
// commanded torque over the successful ones, the largest commanded torque over τ_lim and joint
// limit violation in the plant.
//
// Files in --out:
// - evaluations.csv  one row per evaluation, by key: key, status, wall_time_s, finished_utc,
//                    then every setting ("settings.<path>", nested keys joined by '.', list items
//                    as [i]) and every metric ("metrics.<name>"); null is "nan", true/false 1/0;
//                    text has ',' replaced by ';' and line breaks by spaces (the CSV is unquoted).
// - tradeoffs.png    per configuration, the hit error (median |Δp|, mm, log) against the torque
//                    use (median RMS commanded torque, N m, log), against the torque over τ_lim
//                    and against the joint-limit violation; each panel's Pareto front (no other
//                    configuration is better in both) circled.
// - sensitivity.png  per swept parameter, |Δp| of every successful evaluation against the
//                    parameter's value (log axis for a log-scale range), with the median per bin
//                    (one bin per value up to 10 distinct values, else 8 equal bins).
// - summary.json     command ("sweep report"), doggy_version, status, database, evaluations,
//                    successful_evaluations, statuses {status: count}, configurations,
//                    swept_parameters [names], best (the configuration with the lowest median
//                    |Δp|), pareto {rms_torque, torque_over_limit, joint_limit_violation: [the
//                    front's configurations by increasing x]}, sensitivity {name:
//                    {spearman_rank_correlation (of the value with |Δp|), bins [{value,
//                    evaluations, median_position_error_m}]}}. A configuration: parameters,
//                    plant, solver, tasks, successes, median_position_error_m,
//                    median_rms_torque_command_Nm, max_torque_over_limit_Nm,
//                    max_joint_limit_violation_rad.
// - report.md        the same for reading: counts, the best configuration, the Pareto set of hit
//                    error against torque use, the sensitivities.
// Each plot with its .dat and .gp.
//
// A game sweep (evaluation: game, docs/sweeps.md) is reported per game (design point × plant ×
// solver, over the sweep's throws): tradeoffs.png is the hit rate against the median landing
// error, the Pareto front (of the games without a divergence, no other has a higher hit rate and
// a lower landing error) circled, diverged games crossed; sensitivity.png the landing error
// against each swept parameter; summary.json has evaluation ("game"), game (its settings),
// evaluations, statuses, configurations, swept_parameters, best (of the games without a
// divergence, the highest hit rate, then the lowest landing error), pareto
// {hit_rate_landing_error: [games by increasing landing error]}, sensitivity {name:
// {spearman_rank_correlation (with the hit rate), bins [{value, evaluations, median_hit_rate}]}},
// landing_sensitivity (the same with median_landing_error_m); a game: parameters, plant,
// solver, throws, reachable_throws, hit_rate, landing_within_0_5m_rate, median_landing_error_m,
// divergences, solve_time_p99_s, camera_period_misses.
//
// Exit status: 0; 1 an output could not be written; 2 a missing database, one that is not a
// sweep database (or was not written by doggy sweep), one without rows, a bad --out, or no
// gnuplot (nothing written).

#include "command.hpp"

namespace CLI {
class App;
}

namespace doggy::experiments {

/// Declares `report` on the `sweep` command and returns how to run it.
Subcommand addSweepReportCommand(CLI::App& sweep);

}  // namespace doggy::experiments
