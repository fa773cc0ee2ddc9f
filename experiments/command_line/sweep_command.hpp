#pragma once
// `doggy sweep`: resumable sweeps of cost weights and barrier parameters (issue 7, docs/sweeps.md).
//
//   doggy sweep --config FILE --db FILE.sqlite [--shard K/N] [--jobs N] [--params FILE]
//               [--progress-interval SECONDS]
//     Runs every evaluation of the sweep config (sweep_config.hpp) that the shard holds and the
//     database lacks: one closed-loop run each through the bench's runBenchEvaluation
//     (bench_run.hpp), one row each in the SweepStore (sweep_store.hpp) with key = the hash of
//     its canonical settings, settings = those settings, metrics = benchRowMetrics, status =
//     "ok" when the run succeeded, else the solver's status or the plant's failure, wall_time_s
//     = the evaluation's wall time. Rows are written as they finish by one writer (the calling
//     thread), so a killed sweep loses only the evaluations still running; restarted with the
//     same config it skips every key it finds. The meta values "sweep" (sweepDescription),
//     "evaluations" (the count) and "robot_parameters" (formatParameters) are set once: a
//     database of another sweep is refused (exit 2, nothing written).
//     --shard K/N: the evaluations whose index i (0-based, in the order of sweep_config.hpp)
//     has i % N == K − 1; default 1/1. --jobs: worker threads, 0 = one per core (default).
//     Every evaluation builds its own problem, solver and plant, so the rows do not depend on
//     the job count or the shard split (only the solve and wall times do). Progress on the error
//     stream every --progress-interval seconds (default 5; 0: every row): done/total of the
//     shard, the rate in evaluations/s, the ETA; the last line gives the evaluations/s.
//     One writer per database (issue 15): the run holds SweepStoreLock on --db from before it
//     reads the database until it ends; a second sweep or merge on it is refused ("--db X: in
//     use by process N since <UTC time>", exit 2, nothing written). A missing database is
//     created whole (SweepStore), an empty (0-byte) file taken as a fresh one.
//     Exit 0 when every evaluation of the shard is in the database (unsuccessful evaluations
//     are results, counted in the log), 1 when the database could not be written, 2 for a bad
//     option or config, a database of another sweep or one in use.
//   doggy sweep merge --db OUT.sqlite IN.sqlite...
//     Copies every row of the inputs into OUT (created if missing) with SweepStore::merge. The
//     inputs must be sweep databases of one sweep (equal meta), and OUT, if it exists, of the
//     same sweep; otherwise exit 2 and nothing written. OUT is locked as a sweep locks --db (in
//     use: exit 2); the inputs are opened read-only, nothing written beside them. Two rows of
//     one key that differ: exit 1.
//   doggy sweep compare A.sqlite B.sqlite
//     Whether two databases hold the same evaluations: the same keys, each with the same
//     settings, status and metrics apart from the wall-clock ones (wallClockMetricNames()).
//     Exit 0 when they do, 1 when not (the first differences listed), 2 for a missing or
//     invalid database. Both are opened read-only: nothing is written beside them.
//   doggy sweep report --db FILE --out DIR  (sweep_report_command.hpp)

#include "command.hpp"

namespace CLI {
class App;
}

namespace doggy::experiments {

/// Declares `sweep` (with merge, compare and report) on `parent` and returns how to run it.
Subcommand addSweepCommand(CLI::App& parent);

}  // namespace doggy::experiments
