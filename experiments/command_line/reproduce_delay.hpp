#pragma once
// `doggy reproduce delay` (issue 19; thesis ch. 7, the first item of future work): the thesis task
// of Table 5.1 in MPC (`doggy bat`'s default solver, the full controller model) with a computation
// and transfer delay of N = 0…kMaxReproducedDelaySamples samples, each without and with delay
// compensation (ClosedLoopSettings::delay_compensation). Files: delay.csv (one row per run:
// delay_samples, delay_s, compensation on|off, status, position_error_m (|Δp|),
// velocity_error_mps (|Δv|), the ratio of |Δp| to the zero-delay run's, solves, missed_periods,
// solve_time_p50_s, solve_time_p99_s, max_prediction_error_rad and _rad_per_s: the largest error
// of the predicted joint positions and rates against the state read at k + d), summary.json
// (command, name, doggy_version, status, seed, rows [id "N<d>-on|off" and the same fields],
// targets [{delay_samples, max_ratio, ratio, met}], wall_time_s),
// report.md (the table and the targets) and delay.png (|Δp| against N, one line per setting;
// with its .dat and .gp).

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <spdlog/logger.h>

#include "closed_loop.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "doggy/problems/task.hpp"
#include "doggy/robot/parameters.hpp"

namespace doggy::experiments {

/// The delays reproduced: N = 0 … 5 samples (0 … 20 ms, up to one camera period).
inline constexpr int kMaxReproducedDelaySamples = 5;

/// The targets for the compensated runs: |Δp| at N samples within this fraction above the
/// zero-delay |Δp|.
struct DelayTarget {
  int delay_samples = 0;
  double max_increase = 0.0;
};
inline constexpr DelayTarget kDelayTargets[] = {{2, 0.10}, {5, 0.50}};


/// The files delay writes (its output set's names).
std::vector<std::string> delayOutputs();

/// Runs the 2 × (kMaxReproducedDelaySamples + 1) closed loops into `out_dir`; returns whether
/// every run was ok. Throws OutputError, PlotError.
bool reproduceDelay(const robot::RobotParameters& parameters, const problems::BattingConfig& config,
                    const problems::HitTask& task, const ClosedLoopSettings& settings, std::uint64_t seed,
                    const std::string& config_yaml, const std::filesystem::path& out_dir, spdlog::logger& log);

}  // namespace doggy::experiments
