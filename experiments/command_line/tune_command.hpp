#pragma once
// `doggy tune --config FILE --out DIR`: searches cost weights and barrier parameters with one of
// NLopt's derivative-free algorithms (thesis ch. 8: "finding a set of parameters that … fulfills
// the task with highest accuracy, but … should fulfill the soft constraints … might be handled
// by an optimization problem"), minimising the closed-loop objective of tune_config.hpp over the
// training task sets, then judges the result against the start (the batting config's weights,
// the thesis-style ones by default) on held-out task sets it never saw. docs/tuning.md is the
// user's description.
//
// The search runs on the unit cube of the parameters' ranges (a log-scale range is searched in
// its logarithm), from the start's coordinates (clamped into the ranges). Each objective
// evaluation runs every (training task, plant, solver) once, in parallel (--jobs), as
// `doggy bench` runs one; the evaluations do not depend on the job count, so neither does the
// search. The best point seen is the result, whatever NLopt's stopping reason. With
// `evaluation: game` an objective evaluation is a game of the training throws per (plant,
// solver), pooled, each played as `doggy play --perception model` plays it, and the held-out
// judgement plays the throws of game.held_out_seed.
//
// Files in --out:
// - weights.yaml   the tuned batting config (the problems/batting.yaml layout: every command's
//                  --config loads it)
// - history.csv    one row per objective evaluation: evaluation, each parameter (its unit),
//                  objective, mean_position_error_m, max_position_error_m,
//                  mean_velocity_error_mps, max_torque_over_limit_Nm,
//                  max_joint_limit_violation_rad, unsuccessful, wall_time_s; a game tuning's:
//                  evaluation, each parameter, objective, throws, reachable_throws, hit_rate,
//                  landing_within_0_5m_rate, median_landing_error_m, divergences,
//                  solve_time_p99_s, wall_time_s
// - summary.json   command ("tune"), doggy_version, status ("ok" or "failure"), message,
//                  algorithm, max_evaluations, evaluations, nlopt_result, seed, objective
//                  weights, parameters {name: {low, high, scale, start, tuned}}, training and
//                  held_out {start: stats, tuned: stats} with stats = {objective,
//                  mean_position_error_m, median_position_error_m, max_position_error_m,
//                  mean_velocity_error_mps, max_torque_over_limit_Nm,
//                  max_joint_limit_violation_rad, evaluations, unsuccessful},
//                  held_out_improvement (start objective / tuned objective), wall_time_s;
//                  evaluation ("bench" or "game"); a game tuning's objective weights are the
//                  game's, it has game {throws, seed, held_out_seed, scene}, and its stats are
//                  {objective, throws, reachable_throws, hit_rate, landing_within_0_5m_rate,
//                  median_landing_error_m, divergences, solve_time_p99_s}
// - report.md      the same for reading; tune.png (with .dat, .gp): the objective per evaluation
//                  and the best so far.
//
// Exit status: kExitOk when the search ran (whether or not it improved on the start: the held-out
// figures say); kExitFailure when NLopt failed or an output could not be written; kExitUsage for a
// bad option, tune file, parameter file or missing gnuplot (nothing written).

#include "command.hpp"

namespace doggy::experiments {

/// Declares `tune` on `parent` and returns how to run it.
Subcommand addTuneCommand(CLI::App& parent);

}  // namespace doggy::experiments
