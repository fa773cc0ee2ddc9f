#include "bench_command.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "bench_run.hpp"
#include "bench_scaling.hpp"
#include "closed_loop.hpp"
#include "command_support.hpp"
#include "csv_writer.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "doggy/problems/random_tasks.hpp"
#include "doggy/problems/task_set.hpp"
#include "doggy/robot/parameters.hpp"
#include "doggy/solvers/solver.hpp"
#include "evaluation_pool.hpp"
#include "json_summary.hpp"
#include "logging.hpp"
#include "output_directory.hpp"
#include "plant_variant.hpp"
#include "plot.hpp"
#include "task_options.hpp"
#include "version.hpp"
#include "yaml_text.hpp"

namespace doggy::experiments {
namespace {

const std::vector<std::string> kModes = {"open-loop", "mpc"};
constexpr int kMaxRepeats = 100;
constexpr int kMaxRandomTasks = 10000;
constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

/// Everything a run needs, validated before anything is written.
struct ResolvedBench {
  robot::RobotParameters parameters;
  problems::BattingConfig config;
  problems::TaskSet tasks;
  std::string task_source;  // how the tasks were given, for the logs and outputs
  std::vector<std::string> skipped_rows;  // --on-bad-row skip: one message per skipped row
  int jobs = 1;
  std::vector<std::string> solvers;
  ClosedLoopSettings settings;  // solver and initial state are set per run
  std::size_t plot_task = 0;
  std::filesystem::path params_file;
  std::filesystem::path config_file;
  std::filesystem::path out_dir;
};

std::filesystem::path configFile(const BenchOptions& options) {
  return options.config_file.empty() ? problems::defaultBattingConfigFile() : options.config_file;
}

std::string joinNames(const std::vector<std::string>& names, const char* separator = ", ") {
  std::string text;
  for (const std::string& name : names) text += (text.empty() ? "" : separator) + name;
  return text;
}

std::vector<std::string> parseSolvers(const std::string& text) {
  const std::vector<std::string> known = solvers::registeredSolverNames();
  std::vector<std::string> names;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = text.find(',', start);
    std::string name = text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    name.erase(0, name.find_first_not_of(" \t"));
    name.erase(name.find_last_not_of(" \t") + 1);
    if (name.empty()) throw UsageError(fmt::format("--solvers: empty solver name in '{}'", text));
    if (std::find(known.begin(), known.end(), name) == known.end()) {
      throw UsageError(fmt::format("--solvers: unknown solver '{}' (registered: {})", name, joinNames(known)));
    }
    if (std::find(names.begin(), names.end(), name) != names.end()) {
      throw UsageError(fmt::format("--solvers: '{}' is listed twice", name));
    }
    names.push_back(std::move(name));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return names;
}

/// The task set the options name (--random, --tasks or the default), every task checked.
struct BenchTasks {
  problems::TaskSet tasks;
  std::string source;
  std::vector<std::string> skipped_rows;
};

BenchTasks loadBenchTasks(const BenchOptions& options, const robot::RobotParameters& parameters,
                          const problems::BattingConfig& config, const std::filesystem::path& config_file) {
  BenchTasks loaded;
  if (options.random_tasks) {
    loaded.tasks = problems::randomTaskSet(parameters, *options.random_tasks, options.seed);
    loaded.source = fmt::format("random: {} tasks, seed {}", *options.random_tasks, options.seed);
    for (const problems::TaskSetEntry& entry : loaded.tasks) {
      try {
        problems::validateTask(entry.task, parameters.geometry, config.horizon_s, parameters.sample_time_s,
                               config.task_tolerances);
      } catch (const problems::TaskError& problem) {
        throw UsageError(fmt::format("--random: generated task '{}' does not fit the batting config {}: {}",
                                     entry.id, config_file.string(), problem.what()));
      }
    }
  } else {
    const std::filesystem::path file = options.tasks_file.empty() ? defaultTaskSetFile() : options.tasks_file;
    loaded.tasks =
        problems::loadTaskSet(file, parameters, config, options.on_bad_row == "skip" ? &loaded.skipped_rows : nullptr);
    loaded.source = absoluteOrAsGiven(file).string();
  }
  return loaded;
}

/// The index of --plot-task in the task set (0 when not given).
std::size_t plotTaskIndex(const BenchOptions& options, const problems::TaskSet& tasks) {
  if (options.plot_task.empty()) return 0;
  const auto found = std::find_if(tasks.begin(), tasks.end(), [&options](const problems::TaskSetEntry& entry) {
    return entry.id == options.plot_task;
  });
  if (found == tasks.end()) {
    std::vector<std::string> ids;
    for (std::size_t i = 0; i < std::min<std::size_t>(tasks.size(), 5); ++i) ids.push_back(tasks[i].id);
    throw UsageError(fmt::format("--plot-task: no task '{}' in the task set (ids: {}{})", options.plot_task,
                                 joinNames(ids), tasks.size() > ids.size() ? ", ..." : ""));
  }
  return static_cast<std::size_t>(found - tasks.begin());
}

/// Every (task, solver) run checked before anything runs.
void checkEveryRun(const robot::RobotParameters& parameters, const problems::BattingConfig& config,
                   const problems::TaskSet& tasks, const std::vector<std::string>& solver_names,
                   const ClosedLoopSettings& settings) {
  for (const problems::TaskSetEntry& entry : tasks) {
    ClosedLoopSettings check = settings;
    check.initial_state = entry.initial_state;
    for (const std::string& name : solver_names) {
      check.solver = name;
      try {
        validateClosedLoop(parameters, config, entry.task, check);
      } catch (const std::exception& error) {
        throw UsageError(fmt::format("task '{}': {}", entry.id, error.what()));
      }
    }
  }
}

/// The option values that need no file (UsageError).
void checkBenchChoices(const BenchOptions& options) {
  if (std::find(kModes.begin(), kModes.end(), options.mode) == kModes.end()) {
    throw UsageError(fmt::format("--mode: must be open-loop or mpc, got '{}'", options.mode));
  }
  const std::vector<std::string>& plants = plantVariantNames();
  if (std::find(plants.begin(), plants.end(), options.plant) == plants.end()) {
    throw UsageError(fmt::format("--plant: must be {}, got '{}'", joinNames(plants), options.plant));
  }
}

ResolvedBench resolveBench(const BenchOptions& options) {
  checkBenchChoices(options);
  std::vector<std::string> solver_names = parseSolvers(options.solvers);
  if (options.repeats < 1 || options.repeats > kMaxRepeats) {
    throw UsageError(fmt::format("--repeats: must be in [1, {}], got {}", kMaxRepeats, options.repeats));
  }
  if (options.random_tasks && (*options.random_tasks < 1 || *options.random_tasks > kMaxRandomTasks)) {
    throw UsageError(fmt::format("--random: must be in [1, {}], got {}", kMaxRandomTasks, *options.random_tasks));
  }
  if (options.random_tasks && !options.tasks_file.empty()) {
    throw UsageError("--random: cannot be combined with --tasks");
  }
  if (std::string problem = OutputDirectory::problemWith(options.common.out_dir); !problem.empty()) {
    throw UsageError(problem);
  }
  robot::RobotParameters parameters = loadCommonParameters(options.common);
  const std::filesystem::path config_file = configFile(options);
  problems::BattingConfig config = problems::loadBattingConfig(config_file);

  if (options.on_bad_row != "reject" && options.on_bad_row != "skip") {
    throw UsageError(fmt::format("--on-bad-row: expected reject or skip, got '{}'", options.on_bad_row));
  }
  if (options.jobs < 0 || options.jobs > kMaxJobs) {
    throw UsageError(fmt::format("--jobs: must be in [0, {}] (0: one per core), got {}", kMaxJobs, options.jobs));
  }
  BenchTasks loaded = loadBenchTasks(options, parameters, config, config_file);
  const std::size_t plot_task = plotTaskIndex(options, loaded.tasks);

  ClosedLoopSettings settings;
  settings.mode = options.mode == "mpc" ? ClosedLoopMode::kMpc : ClosedLoopMode::kOpenLoop;
  settings.plant = plantVariantOptions(options.plant, 1);
  if (options.firmware != "ideal" && options.firmware != "sil") {
    throw UsageError(fmt::format("--firmware: must be ideal or sil, got '{}'", options.firmware));
  }
  settings.firmware = options.firmware == "sil" ? FirmwareLoop::kSil : FirmwareLoop::kIdeal;
  // Open loop, the run covers the horizon the policy was computed for: past it the policy holds
  // its last law and the robot coasts (closed_loop.hpp), which says nothing about the solver.
  if (settings.mode == ClosedLoopMode::kOpenLoop) settings.duration_s = config.horizon_s;
  checkEveryRun(parameters, config, loaded.tasks, solver_names, settings);
  requireGnuplot();
  const int cores = static_cast<int>(std::max(1U, std::thread::hardware_concurrency()));
  const int jobs = options.jobs == 0 ? cores : options.jobs;
  return ResolvedBench{std::move(parameters),
                       std::move(config),
                       std::move(loaded.tasks),
                       std::move(loaded.source),
                       std::move(loaded.skipped_rows),
                       jobs,
                       std::move(solver_names),
                       std::move(settings),
                       plot_task,
                       absoluteOrAsGiven(options.common.params_file),
                       absoluteOrAsGiven(config_file),
                       options.common.out_dir};
}

// --- statistics -------------------------------------------------------------------------------

double maxOrNan(const std::vector<double>& values) {
  return values.empty() ? kNan : *std::max_element(values.begin(), values.end());
}

struct SolverStats {
  int tasks = 0;
  int successes = 0;
  int finite_policies = 0;
  std::map<std::string, int> statuses;
  std::vector<double> solve_times_s;
  std::vector<double> position_errors_m;
  std::vector<double> velocity_errors_mps;
  std::vector<double> plant_torque_over_Nm;
  std::vector<double> plant_joint_violation_rad;
  std::vector<double> predicted_torque_violation_Nm;
  std::vector<double> predicted_joint_violation_rad;
  double time_ratio_to_tloc = kNan;
  bool repeats_identical = true;
  int refused_policies = 0;   // by the policy guard, over the plant runs
  int hold_pose_entries = 0;
  std::vector<double> closed_loop_solve_times_s;  // every solve of the plant runs
  int missed_periods = 0;

  double successRate() const { return tasks > 0 ? static_cast<double>(successes) / tasks : kNan; }
  double finitePolicyRate() const { return tasks > 0 ? static_cast<double>(finite_policies) / tasks : kNan; }
};

/// rows[task][solver] → the statistics of each solver, in solver order.
std::vector<SolverStats> solverStats(const ResolvedBench& run, const std::vector<std::vector<BenchRow>>& rows) {
  std::vector<SolverStats> stats(run.solvers.size());
  const auto tloc = std::find(run.solvers.begin(), run.solvers.end(), "tloc");
  const auto tloc_index = static_cast<std::size_t>(tloc - run.solvers.begin());
  for (std::size_t s = 0; s < run.solvers.size(); ++s) {
    SolverStats& st = stats[s];
    std::vector<double> ratios;
    for (const std::vector<BenchRow>& task_rows : rows) {
      const BenchRow& row = task_rows[s];
      ++st.tasks;
      st.successes += row.success ? 1 : 0;
      st.finite_policies += row.policy_finite ? 1 : 0;
      ++st.statuses[row.status];
      st.repeats_identical = st.repeats_identical && row.repeats_identical;
      st.refused_policies += row.closed_loop_refused_policies;
      st.hold_pose_entries += row.closed_loop_hold_pose_entries;
      st.closed_loop_solve_times_s.insert(st.closed_loop_solve_times_s.end(), row.closed_loop_solve_times_s.begin(),
                                          row.closed_loop_solve_times_s.end());
      st.missed_periods += row.closed_loop_missed_periods;
      if (std::isfinite(row.solve_time_s)) st.solve_times_s.push_back(row.solve_time_s);
      if (row.success && std::isfinite(row.position_error_m)) st.position_errors_m.push_back(row.position_error_m);
      if (row.success && std::isfinite(row.velocity_error_mps)) {
        st.velocity_errors_mps.push_back(row.velocity_error_mps);
      }
      if (!std::isnan(row.plant_torque_over_limit_Nm)) st.plant_torque_over_Nm.push_back(row.plant_torque_over_limit_Nm);
      if (!std::isnan(row.plant_joint_violation_rad)) st.plant_joint_violation_rad.push_back(row.plant_joint_violation_rad);
      if (!std::isnan(row.predicted_torque_violation_Nm)) {
        st.predicted_torque_violation_Nm.push_back(row.predicted_torque_violation_Nm);
      }
      if (!std::isnan(row.predicted_joint_violation_rad)) {
        st.predicted_joint_violation_rad.push_back(row.predicted_joint_violation_rad);
      }
      if (tloc != run.solvers.end()) {
        const double tloc_time_s = task_rows[tloc_index].solve_time_s;
        if (std::isfinite(row.solve_time_s) && std::isfinite(tloc_time_s) && tloc_time_s > 0.0) {
          ratios.push_back(row.solve_time_s / tloc_time_s);
        }
      }
    }
    st.time_ratio_to_tloc = percentile(ratios, 0.5);
  }
  return stats;
}

// --- outputs ----------------------------------------------------------------------------------

void writeResults(const OutputDirectory& out, const std::vector<std::vector<BenchRow>>& rows) {
  AtomicFile file = out.open("results.csv");
  CsvWriter csv(file, {"task",
                       "solver",
                       "status",
                       "success",
                       "plant_status",
                       "iterations",
                       "solve_time_s",
                       "solve_time_min_s",
                       "solve_time_max_s",
                       "repeats_identical",
                       "cost",
                       "predicted_max_joint_limit_violation_rad",
                       "predicted_max_torque_violation_Nm",
                       "plant_max_joint_limit_violation_rad",
                       "plant_max_torque_over_limit_Nm",
                       "position_error_m",
                       "velocity_error_mps",
                       "policy_finite",
                       "closed_loop_solves",
                       "closed_loop_failed_solves",
                       "closed_loop_refused_policies",
                       "closed_loop_hold_pose_entries",
                       "closed_loop_solve_time_p50_s",
                       "closed_loop_solve_time_p99_s",
                       "closed_loop_missed_periods"});
  for (const std::vector<BenchRow>& task_rows : rows) {
    for (const BenchRow& r : task_rows) {
      csv.addText(r.task).addText(r.solver).addText(r.status).add(std::int64_t{r.success});
      csv.addText(r.plant_status).add(std::int64_t{r.iterations});
      csv.add(r.solve_time_s).add(r.solve_time_min_s).add(r.solve_time_max_s).add(std::int64_t{r.repeats_identical});
      csv.add(r.cost).add(r.predicted_joint_violation_rad).add(r.predicted_torque_violation_Nm);
      csv.add(r.plant_joint_violation_rad).add(r.plant_torque_over_limit_Nm);
      csv.add(r.position_error_m).add(r.velocity_error_mps).add(std::int64_t{r.policy_finite});
      csv.add(std::int64_t{r.closed_loop_solves}).add(std::int64_t{r.closed_loop_failed_solves});
      csv.add(std::int64_t{r.closed_loop_refused_policies}).add(std::int64_t{r.closed_loop_hold_pose_entries});
      csv.add(r.closed_loop_solve_time_p50_s).add(r.closed_loop_solve_time_p99_s);
      csv.add(std::int64_t{r.closed_loop_missed_periods});
      csv.endRow();
    }
  }
  file.commit();
}

std::string describeMode(const std::string& mode) {
  return mode == "mpc" ? "MPC, re-solved every 20 ms (Pseudo Code 1)"
                       : "open loop, the policy of one solve at t = 0 with its feedback gains (Pseudo Code 2)";
}

/// `value` with `format`, or "–" for NaN (no data).
std::string figure(double value, const char* format, double scale = 1.0) {
  if (std::isnan(value)) return "–";
  return fmt::format(fmt::runtime(format), scale * value);
}

std::string threeFigures(const std::vector<double>& values, const char* format, double scale = 1.0) {
  return fmt::format("{} / {} / {}", figure(percentile(values, 0.5), format, scale),
                     figure(percentile(values, 0.9), format, scale), figure(maxOrNan(values), format, scale));
}

std::string statusList(const SolverStats& st) {
  std::string text;
  for (const auto& [status, count] : st.statuses) text += fmt::format("{}{} × {}", text.empty() ? "" : ", ", count, status);
  return text;
}

std::string summaryMarkdown(const BenchOptions& options, const ResolvedBench& run,
                            const std::vector<SolverStats>& stats, const std::vector<std::vector<BenchRow>>& rows,
                            double wall_time_s) {
  const bool with_tloc = std::find(run.solvers.begin(), run.solvers.end(), "tloc") != run.solvers.end();
  std::string md = fmt::format(
      "# doggy bench\n\n"
      "{} tasks ({}) × {} solvers ({}); {}; plant {}{}. Each solve starts from the task's initial state; the "
      "solve time is the median of {} repeat{}. Robot parameters {}, batting config {}; doggy {}, wall time "
      "{:.1f} s.\n\n"
      "Success: the solver returned a policy and the plant run finished{}. |Δp| and |Δv| are the errors of "
      "the plant's head position and velocity at t_d over the successful runs; solve times are over all "
      "tasks.\n\n"
      "| solver | success | finite policy | \\|Δp\\| p50 / p90 / max (mm) | \\|Δv\\| p50 / p90 / max (m/s) | "
      "solve time p50 / p90 / max (s) | time ÷ tloc (median per task) |\n"
      "|---|---|---|---|---|---|---|\n",
      run.tasks.size(), run.task_source, run.solvers.size(), joinNames(run.solvers), describeMode(options.mode),
      options.plant,
      options.firmware == "sil" ? "; the firmware core runs the 250 Hz loop (Kalman filter from encoders and gyros)" : "",
      options.repeats, options.repeats == 1 ? "" : "s", run.params_file.string(),
      run.config_file.string(), doggyVersion(), wall_time_s,
      options.mode == "mpc" ? " with no failed solve" : "");
  for (std::size_t s = 0; s < run.solvers.size(); ++s) {
    const SolverStats& st = stats[s];
    md += fmt::format("| {} | {}/{} ({:.0f} %) | {:.0f} % | {} | {} | {} | {} |\n", run.solvers[s], st.successes,
                      st.tasks, 100.0 * st.successRate(), 100.0 * st.finitePolicyRate(),
                      threeFigures(st.position_errors_m, "{:.3g}", 1e3), threeFigures(st.velocity_errors_mps, "{:.3g}"),
                      threeFigures(st.solve_times_s, "{:.3g}"),
                      with_tloc ? figure(st.time_ratio_to_tloc, "{:.3g}") : std::string("–"));
  }
  md += "\n| solver | statuses of the first solve | plant: max torque over τ_lim (N m) | plant: max joint-limit "
        "violation (rad) | predicted: max torque / joint-limit violation (N m / rad) | policies refused / poses "
        "held (docs/safety.md) | repeats identical |\n"
        "|---|---|---|---|---|---|---|\n";
  for (std::size_t s = 0; s < run.solvers.size(); ++s) {
    const SolverStats& st = stats[s];
    md += fmt::format("| {} | {} | {} | {} | {} / {} | {} / {} | {} |\n", run.solvers[s], statusList(st),
                      figure(maxOrNan(st.plant_torque_over_Nm), "{:.3g}"),
                      figure(maxOrNan(st.plant_joint_violation_rad), "{:.3g}"),
                      figure(maxOrNan(st.predicted_torque_violation_Nm), "{:.3g}"),
                      figure(maxOrNan(st.predicted_joint_violation_rad), "{:.3g}"), st.refused_policies,
                      st.hold_pose_entries, st.repeats_identical ? "yes" : "no");
  }
  if (options.mode == "mpc") {
    md += "\n| solver | closed-loop solves | solve time p50 / p99 (ms) | missed the 20 ms period |\n|---|---|---|---|\n";
    for (std::size_t s = 0; s < run.solvers.size(); ++s) {
      const SolverStats& st = stats[s];
      md += fmt::format("| {} | {} | {} / {} | {} |\n", run.solvers[s], st.closed_loop_solve_times_s.size(),
                        figure(1e3 * percentile(st.closed_loop_solve_times_s, 0.5), "{:.3g}"),
                        figure(1e3 * percentile(st.closed_loop_solve_times_s, 0.99), "{:.3g}"), st.missed_periods);
    }
  }
  std::string failures;
  for (const std::vector<BenchRow>& task_rows : rows) {
    for (const BenchRow& r : task_rows) {
      if (r.success) continue;
      failures += fmt::format("- {} / {}: status {}, plant {}{}{}\n", r.task, r.solver, r.status, r.plant_status,
                              r.message.empty() ? "" : ": ", r.message);
    }
  }
  md += failures.empty() ? "\nEvery run succeeded.\n" : "\nRuns that did not succeed:\n\n" + failures;
  md += "\nPer run: results.csv. Plots: errors.png (|Δp|, |Δv| distributions), solve_times.png, trajectories.png "
        "(the task " + run.tasks[run.plot_task].id + ", every solver overlaid).\n";
  return md;
}

nlohmann::ordered_json numberOrNull(double value) {
  return std::isfinite(value) ? nlohmann::ordered_json(value) : nlohmann::ordered_json(nullptr);
}

Summary makeSummary(const BenchOptions& options, const ResolvedBench& run, const std::vector<SolverStats>& stats,
                    const std::vector<std::vector<BenchRow>>& rows, int failed, double wall_time_s) {
  const bool with_tloc = std::find(run.solvers.begin(), run.solvers.end(), "tloc") != run.solvers.end();
  Summary summary;
  summary["command"] = "bench";
  summary["doggy_version"] = std::string(doggyVersion());
  summary["status"] = failed == 0 ? "ok" : "failure";
  summary["message"] =
      failed == 0 ? std::string() : fmt::format("{} of {} runs did not succeed", failed, run.tasks.size() * run.solvers.size());
  summary["mode"] = options.mode;
  summary["plant"] = options.plant;
  summary["firmware"] = options.firmware;
  summary["repeats"] = options.repeats;
  summary["task_source"] = run.task_source;
  summary["tasks"] = run.tasks.size();
  summary["solver_names"] = run.solvers;
  nlohmann::ordered_json per_solver = nlohmann::ordered_json::object();
  for (std::size_t s = 0; s < run.solvers.size(); ++s) {
    const SolverStats& st = stats[s];
    nlohmann::ordered_json j;
    j["tasks"] = st.tasks;
    j["successes"] = st.successes;
    j["success_rate"] = numberOrNull(st.successRate());
    j["finite_policy_rate"] = numberOrNull(st.finitePolicyRate());
    nlohmann::ordered_json statuses = nlohmann::ordered_json::object();
    for (const auto& [status, count] : st.statuses) statuses[status] = count;
    j["statuses"] = std::move(statuses);
    j["median_solve_time_s"] = numberOrNull(percentile(st.solve_times_s, 0.5));
    j["p90_solve_time_s"] = numberOrNull(percentile(st.solve_times_s, 0.9));
    j["max_solve_time_s"] = numberOrNull(maxOrNan(st.solve_times_s));
    j["median_position_error_m"] = numberOrNull(percentile(st.position_errors_m, 0.5));
    j["p90_position_error_m"] = numberOrNull(percentile(st.position_errors_m, 0.9));
    j["max_position_error_m"] = numberOrNull(maxOrNan(st.position_errors_m));
    j["median_velocity_error_mps"] = numberOrNull(percentile(st.velocity_errors_mps, 0.5));
    j["p90_velocity_error_mps"] = numberOrNull(percentile(st.velocity_errors_mps, 0.9));
    j["max_velocity_error_mps"] = numberOrNull(maxOrNan(st.velocity_errors_mps));
    j["max_torque_over_limit_nm"] = numberOrNull(maxOrNan(st.plant_torque_over_Nm));
    j["max_joint_limit_violation_rad"] = numberOrNull(maxOrNan(st.plant_joint_violation_rad));
    j["max_predicted_torque_violation_nm"] = numberOrNull(maxOrNan(st.predicted_torque_violation_Nm));
    j["max_predicted_joint_limit_violation_rad"] = numberOrNull(maxOrNan(st.predicted_joint_violation_rad));
    j["time_ratio_to_tloc"] = with_tloc ? numberOrNull(st.time_ratio_to_tloc) : nlohmann::ordered_json(nullptr);
    j["repeats_identical"] = st.repeats_identical;
    j["refused_policies"] = st.refused_policies;
    j["hold_pose_entries"] = st.hold_pose_entries;
    j["closed_loop_solve_time_p50_s"] = numberOrNull(percentile(st.closed_loop_solve_times_s, 0.5));
    j["closed_loop_solve_time_p99_s"] = numberOrNull(percentile(st.closed_loop_solve_times_s, 0.99));
    j["missed_periods"] = st.missed_periods;
    per_solver[run.solvers[s]] = std::move(j);
  }
  summary["solvers"] = std::move(per_solver);
  nlohmann::ordered_json failures = nlohmann::ordered_json::array();
  for (const std::vector<BenchRow>& task_rows : rows) {
    for (const BenchRow& r : task_rows) {
      if (r.success) continue;
      failures.push_back(
          {{"task", r.task}, {"solver", r.solver}, {"status", r.status}, {"plant_status", r.plant_status}, {"message", r.message}});
    }
  }
  summary["failures"] = std::move(failures);
  summary["skipped_rows"] = run.skipped_rows;
  summary["jobs"] = run.jobs;
  summary["wall_time_s"] = wall_time_s;
  return summary;
}

std::string configYaml(const BenchOptions& options, const ResolvedBench& run) {
  const int horizon_steps = static_cast<int>(std::lround(run.config.horizon_s / run.parameters.sample_time_s));
  std::string yaml = fmt::format(
      "# doggy bench: the fully resolved configuration of this run (doggy {}).\n"
      "command: bench\n"
      "doggy_version: {}\n"
      "options:                 # every option, defaults included, as doggy bench spells it\n"
      "  params: {}\n"
      "  out: {}\n"
      "  config: {}\n"
      "  solvers: {}\n"
      "  tasks: {}\n"
      "  random: {}\n"
      "  seed: {}\n"
      "  repeats: {}\n"
      "  mode: {}\n"
      "  plant: {}\n"
      "  firmware: {}\n"
      "  plot_task: {}{}\n"
      "run:\n"
      "  task_source: {}\n"
      "  tasks: {}               # also in tasks.csv\n"
      "  sample_time_s: {}\n"
      "  horizon_steps: {}\n"
      "  duration_s: {}\n"
      "  update_period_samples: {}  # N_up (mpc)\n"
      "  plant_bearing: {}\n"
      "  plant_coriolis: {}\n"
      "  plant_static_friction: {}\n"
      "  plant_sensor_noise: {}\n"
      "  torque_limit_Nm: {}\n",
      doggyVersion(), doggyVersion(), yamlString(run.params_file.string()),
      yamlString(absoluteOrAsGiven(run.out_dir).string()), yamlString(run.config_file.string()),
      yamlString(joinNames(run.solvers, ",")),
      options.tasks_file.empty() ? std::string("null") : yamlString(absoluteOrAsGiven(options.tasks_file).string()),
      options.random_tasks ? fmt::format("{}", *options.random_tasks) : std::string("null"), options.seed,
      options.repeats, options.mode, yamlString(options.plant), options.firmware, yamlString(run.tasks[run.plot_task].id),
      options.plot_task.empty() ? "  # default: the first task" : "", yamlString(run.task_source), run.tasks.size(),
      run.parameters.sample_time_s, horizon_steps,
      run.settings.duration_s ? fmt::format("{}  # the horizon", *run.settings.duration_s)
                              : std::string("\"t_d + 1 s per task\""),
      run.settings.update_period_samples, run.settings.plant.bearing,
      run.settings.plant.effects.coriolis, run.settings.plant.effects.static_friction, run.settings.plant.sensor_noise,
      run.parameters.torqueLimit_Nm());
  yaml += "robot_parameters:\n";
  yaml += indentLines(robot::formatParameters(run.parameters), "  ");
  yaml += "batting_config:\n";
  yaml += indentLines(problems::formatBattingConfig(run.config), "  ");
  return yaml;
}

// --- plots ------------------------------------------------------------------------------------

std::string gnuplotNameArray(const std::vector<std::string>& names) {
  std::string list;
  for (const std::string& name : names) list += (list.empty() ? "" : ", ") + gnuplotString(name);
  return fmt::format("array solver_name[{}] = [{}]\n", names.size(), list);
}

/// Empirical-CDF data: values[s][q] are solver s's values of quantity q (the same count for every
/// q of a solver), in the plotted unit. Per solver, in --solvers order, one column "fraction"
/// (i/n at the i-th smallest value) and one column per quantity, each sorted on its own; "nan"
/// below a solver's last value (gnuplot skips it).
PlotData cdfData(const std::vector<std::string>& solvers, const std::vector<std::string>& quantities,
                 std::vector<std::vector<std::vector<double>>> values) {
  std::vector<std::string> columns;
  std::size_t rows = 0;
  for (std::size_t s = 0; s < solvers.size(); ++s) {
    columns.push_back(solvers[s] + "_fraction");
    for (std::size_t q = 0; q < quantities.size(); ++q) {
      columns.push_back(solvers[s] + "_" + quantities[q]);
      std::sort(values[s][q].begin(), values[s][q].end());
      rows = std::max(rows, values[s][q].size());
    }
  }
  PlotData data(columns);
  std::vector<double> row;
  for (std::size_t i = 0; i < rows; ++i) {
    row.clear();
    for (const std::vector<std::vector<double>>& per_solver : values) {
      const std::size_t n = per_solver.front().size();
      row.push_back(i < n ? static_cast<double>(i + 1) / static_cast<double>(n) : kNan);
      for (const std::vector<double>& list : per_solver) row.push_back(i < n ? list[i] : kNan);
    }
    data.addRow(row);
  }
  return data;
}

/// A CDF panel: quantity `q` (1-based) of cdfData with `quantities` quantities per solver.
std::string cdfPanel(const std::string& title, const std::string& xlabel, std::size_t solvers, std::size_t quantities,
                     std::size_t q) {
  const std::size_t stride = quantities + 1;
  return fmt::format(
      "set title {} noenhanced\n"
      "set xlabel {}\n"
      "plot for [s = 1:{}] data_file using (column({} * (s - 1) + {})):(column({} * (s - 1) + 1)) \\\n"
      "     with linespoints lw 2 pt 7 ps 0.7 title solver_name[s]\n",
      gnuplotString(title), gnuplotString(xlabel), solvers, stride, q + 1, stride);
}

constexpr const char* kCdfStyle =
    "set grid\n"
    "set logscale x\n"
    "set yrange [0:1.05]\n"
    "set key bottom right noenhanced\n"
    "set ylabel \"fraction of runs at or below\"\n";

std::string plotTitle(const BenchOptions& options, const ResolvedBench& run) {
  return fmt::format("doggy bench: {} tasks ({}), {}, plant {}", run.tasks.size(), run.task_source,
                     options.mode == "mpc" ? "mpc (re-solved every 20 ms)" : "open loop (one solve at t = 0)",
                     options.plant);
}

void renderLogged(const OutputDirectory& out, const PngPlot& plot, const PlotData& data, spdlog::logger& log) {
  const std::string messages = renderPlot(out, plot, data);
  if (!messages.empty()) log.warn("bench: gnuplot ({}): {}", plot.name, distinctLines(messages));
}

/// errors.png and solve_times.png.
void writeDistributionPlots(const OutputDirectory& out, const BenchOptions& options, const ResolvedBench& run,
                            const std::vector<std::vector<BenchRow>>& rows, spdlog::logger& log) {
  const std::size_t solver_count = run.solvers.size();
  std::vector<std::vector<std::vector<double>>> errors(solver_count, std::vector<std::vector<double>>(2));
  std::vector<std::vector<std::vector<double>>> times(solver_count, std::vector<std::vector<double>>(1));
  bool any_error = false;
  bool any_time = false;
  for (const std::vector<BenchRow>& task_rows : rows) {
    for (std::size_t s = 0; s < solver_count; ++s) {
      const BenchRow& r = task_rows[s];
      if (std::isfinite(r.solve_time_s)) {
        times[s][0].push_back(r.solve_time_s);
        any_time = true;
      }
      if (r.success && std::isfinite(r.position_error_m) && std::isfinite(r.velocity_error_mps)) {
        errors[s][0].push_back(1e3 * r.position_error_m);
        errors[s][1].push_back(r.velocity_error_mps);
        any_error = true;
      }
    }
  }
  const std::string names = gnuplotNameArray(run.solvers);
  if (any_error) {
    PngPlot plot;
    plot.name = "errors";
    plot.width_px = 1500;
    plot.height_px = 650;
    plot.commands = fmt::format(
        "# Distributions (empirical CDF) of the plant's hit errors at t_d over each solver's successful\n"
        "# runs. Columns of errors.dat, per solver s in --solvers order: 3s-2 the fraction of its runs\n"
        "# at or below the value, 3s-1 |dp| (mm), 3s |dv| (m/s), each sorted; nan below its last run.\n"
        "{}set multiplot layout 1,2 title {} noenhanced font \",11\"\n{}{}{}unset multiplot\n",
        names, gnuplotString(plotTitle(options, run)), kCdfStyle,
        cdfPanel("position error |Δp| at t_d", "|Δp| (mm)", solver_count, 2, 1),
        cdfPanel("velocity error |Δv| at t_d", "|Δv| (m/s)", solver_count, 2, 2));
    renderLogged(out, plot, cdfData(run.solvers, {"position_error_mm", "velocity_error_mps"}, errors), log);
  } else {
    log.warn("bench: no run succeeded with a hit sample, so errors.png is not drawn");
  }
  if (any_time) {
    PngPlot plot;
    plot.name = "solve_times";
    plot.width_px = 900;
    plot.height_px = 650;
    plot.commands = fmt::format(
        "# Distribution (empirical CDF) of the solve time (median of the repeats) over the tasks.\n"
        "# Columns of solve_times.dat, per solver s in --solvers order: 2s-1 the fraction of its tasks\n"
        "# at or below the value, 2s the solve time (s), sorted.\n"
        "{}{}{}",
        names, kCdfStyle, cdfPanel(plotTitle(options, run), "solve time (s)", solver_count, 1, 1));
    renderLogged(out, plot, cdfData(run.solvers, {"solve_time_s"}, times), log);
  }
}

/// trajectories.png: the plot task's closed-loop runs, one line per solver whose policy ran.
void writeTrajectoryPlot(const OutputDirectory& out, const BenchOptions& options, const ResolvedBench& run,
                         const std::vector<std::optional<ClosedLoopResult>>& plot_runs, spdlog::logger& log) {
  const problems::TaskSetEntry& entry = run.tasks[run.plot_task];
  std::vector<std::string> solvers;
  std::vector<const ClosedLoopResult*> results;
  const ClosedLoopResult* longest = nullptr;
  for (std::size_t s = 0; s < run.solvers.size(); ++s) {
    if (!plot_runs[s] || plot_runs[s]->samples.empty()) continue;
    solvers.push_back(run.solvers[s]);
    results.push_back(&*plot_runs[s]);
    if (longest == nullptr || plot_runs[s]->samples.size() > longest->samples.size()) longest = &*plot_runs[s];
  }
  if (results.empty()) {
    log.warn("bench: no solver's policy ran on the plot task {}, so trajectories.png is not drawn", entry.id);
    return;
  }
  std::vector<std::string> columns = {"time_s"};
  for (const std::string& solver : solvers) {
    for (const char* name : {"q1_deg", "q2_deg", "q3_deg", "u1_Nm", "u2_Nm", "u3_Nm"}) columns.push_back(solver + "_" + name);
  }
  PlotData data(columns);
  std::vector<double> row;
  for (std::size_t k = 0; k < longest->samples.size(); ++k) {
    row.assign(1, longest->samples[k].time_s);
    for (const ClosedLoopResult* result : results) {
      if (k < result->samples.size()) {
        const ClosedLoopSample& sample = result->samples[k];
        for (Eigen::Index i = 0; i < 3; ++i) row.push_back(kDegreesPerRadian * sample.state[kLinkQ + i]);
        for (Eigen::Index i = 0; i < 3; ++i) row.push_back(sample.torque_command_Nm[i]);
      } else {
        row.insert(row.end(), 6, kNan);
      }
    }
    data.addRow(row);
  }
  const double end_s = std::max(longest->samples.back().time_s, 1e-3);
  PngPlot plot;
  plot.name = "trajectories";
  plot.width_px = 1600;
  plot.height_px = 900;
  plot.commands = fmt::format(
      R"gp(# The plot task's closed-loop runs, one line per solver whose policy ran. Columns of
# trajectories.dat: 1 time_s, then per solver j: 6j-4..6j-2 q1..q3 (deg), 6j-1..6j+1 commanded
# u1..u3 (N m); joints 1, 2, 3 = yaw, pitch, roll.
{}array joint_name[3] = ["yaw", "pitch", "roll"]
tau_lim = {}
set multiplot layout 2,3 rowsfirst title {} . "\n" . {} noenhanced font ",11"
set grid
set key top right noenhanced
set xrange [0:{}]
set arrow 1 from {}, graph 0 to {}, graph 1 nohead dt 4 lw 1 lc rgb "black"
set label 1 "t_d" at {}, graph 0.05 offset 0.5, 0 noenhanced
set xlabel "time (s)"
set ylabel "position (deg)"
do for [i = 1:3] {{
  set title sprintf("%s position q", joint_name[i])
  plot for [j = 1:{}] data_file using 1:(column(6 * j - 5 + i)) with lines lw 1.5 title solver_name[j]
}}
set ylabel "commanded torque (N m)"
do for [i = 1:3] {{
  set title sprintf("%s torque u", joint_name[i])
  plot for [j = 1:{}] data_file using 1:(column(6 * j - 2 + i)) with lines lw 1.5 title solver_name[j], \
       tau_lim with lines dt 3 lc rgb "gray40" title "±tau_lim", \
       -tau_lim with lines dt 3 lc rgb "gray40" notitle
}}
unset multiplot
)gp",
      gnuplotNameArray(solvers), run.parameters.torqueLimit_Nm(), gnuplotString(plotTitle(options, run)),
      gnuplotString(fmt::format("task {}: {}{}", entry.id, describeTask(entry.task),
                                entry.initial_state ? ", from its initial state" : ", from rest")),
      end_s, entry.task.hit_time_s, entry.task.hit_time_s, entry.task.hit_time_s, solvers.size(), solvers.size());
  renderLogged(out, plot, data, log);
}

// --- the run ----------------------------------------------------------------------------------

std::string describeRow(const BenchRow& r, int repeats) {
  std::string text = fmt::format("{}", r.status);
  if (r.status != "exception") {
    text += fmt::format(", {} iterations, {:.4g} s (median of {})", r.iterations, r.solve_time_s, repeats);
  }
  text += fmt::format("; plant {}", r.plant_status);
  if (std::isfinite(r.position_error_m) && std::isfinite(r.velocity_error_mps)) {
    text += fmt::format(", |dp| {:.3g} mm, |dv| {:.3g} m/s", 1e3 * r.position_error_m, r.velocity_error_mps);
  }
  if (r.plant_torque_over_limit_Nm > 0.0) text += fmt::format(", torque over tau_lim by {:.3g} N m", r.plant_torque_over_limit_Nm);
  if (!r.success && !r.message.empty()) text += ": " + r.message;
  return text;
}

/// Every file doggy bench can write: the output set (a plot without data is left out of it).
std::vector<std::string> benchOutputs() {
  std::vector<std::string> names = {"config.yaml", "tasks.csv", "results.csv", "summary.json", "summary.md"};
  for (const char* plot : {"errors", "solve_times", "trajectories"}) {
    for (std::string& name : plotFileNames(plot)) names.push_back(std::move(name));
  }
  return names;
}

int bench(const BenchOptions& options, const ResolvedBench& run, spdlog::logger& log, Clock::time_point started) {
  log.info("bench: {} tasks ({}) x {} solvers ({}), {}, plant {}, {} repeats, {} jobs; parameters {}, config {}, "
           "output {}",
           run.tasks.size(), run.task_source, run.solvers.size(), joinNames(run.solvers), options.mode, options.plant,
           options.repeats, run.jobs, run.params_file.string(), run.config_file.string(), run.out_dir.string());
  const robot::RobotParameters model_parameters = controllerParameters(run.parameters, run.settings.model);
  const std::size_t total = run.tasks.size() * run.solvers.size();
  std::vector<std::vector<BenchRow>> rows(run.tasks.size());
  std::vector<std::optional<ClosedLoopResult>> plot_runs(run.solvers.size());
  for (const std::string& skipped : run.skipped_rows) log.warn("bench: skipped task row (--on-bad-row skip): {}", skipped);
  for (auto& task_rows : rows) task_rows.resize(run.solvers.size());
  // The pool takes the (task, solver) runs in order. Each run builds its own problem, solver and
  // plant, so they share nothing but the read-only inputs. Solve times measured while the other
  // core works are a little longer: --jobs 1 gives the undisturbed figures.
  std::size_t done = 0;
  int failed = 0;
  const Clock::time_point loop_started = Clock::now();
  EvaluationJobs jobs;
  jobs.count = total;
  jobs.takesTurns = [&](std::size_t job) { return runsOneAtATime(run.solvers[job % run.solvers.size()]); };
  jobs.run = [&](std::size_t job) {
    const std::size_t t = job / run.solvers.size(), s = job % run.solvers.size();
    std::optional<ClosedLoopResult>* keep = t == run.plot_task ? &plot_runs[s] : nullptr;
    ClosedLoopSettings settings = run.settings;
    settings.solver = run.solvers[s];
    rows[t][s] = runBenchEvaluation(run.parameters, model_parameters, run.config, settings, run.tasks[t],
                                    options.repeats, keep);
  };
  runEvaluationPool(jobs, static_cast<std::size_t>(run.jobs), [&](const std::vector<std::size_t>& finished) {
    for (const std::size_t job : finished) {
      const BenchRow& row = rows[job / run.solvers.size()][job % run.solvers.size()];
      ++done;
      const double elapsed_s = secondsSince(loop_started);
      const double eta_s = elapsed_s / static_cast<double>(done) * static_cast<double>(total - done);
      const std::string line = fmt::format("bench: [{}/{}] {} {}: {}; ETA {}", done, total, row.task, row.solver,
                                           describeRow(row, options.repeats), durationText(eta_s));
      if (row.success) {
        log.info("{}", line);
      } else if (row.heldByTheGuard()) {
        log.warn("{}", line);
      } else {
        log.error("{}", line);
        ++failed;
      }
      if (!row.repeats_identical) {
        log.warn("bench: {} {}: the repeated solves differ; results.csv reports the first", row.task, row.solver);
      }
    }
  });
  const std::vector<SolverStats> stats = solverStats(run, rows);
  const double wall_time_s = secondsSince(started);

  OutputDirectory out = OutputDirectory::create(run.out_dir, benchOutputs());
  out.writeFile("config.yaml", configYaml(options, run));
  out.writeFile("tasks.csv", problems::formatTaskSet(run.tasks, "The task set of this doggy bench run: " + run.task_source));
  writeResults(out, rows);
  writeSummary(out, makeSummary(options, run, stats, rows, failed, wall_time_s));
  out.writeFile("summary.md", summaryMarkdown(options, run, stats, rows, wall_time_s));
  writeDistributionPlots(out, options, run, rows, log);
  writeTrajectoryPlot(out, options, run, plot_runs, log);
  out.commit();  // failed runs are rows of the set

  for (std::size_t s = 0; s < run.solvers.size(); ++s) {
    const SolverStats& st = stats[s];
    log.info("bench: {}: {}/{} succeeded; median |dp| {} mm, |dv| {} m/s; median solve time {} s", run.solvers[s],
             st.successes, st.tasks, figure(percentile(st.position_errors_m, 0.5), "{:.3g}", 1e3),
             figure(percentile(st.velocity_errors_mps, 0.5), "{:.3g}"), figure(percentile(st.solve_times_s, 0.5), "{:.3g}"));
  }
  log.info("bench: {} of {} runs failed; wrote {} (results.csv, summary.md, summary.json, tasks.csv, plots, "
           "config.yaml) in {}",
           failed, total, out.path().string(), durationText(secondsSince(started)));
  return failed == 0 ? kExitOk : kExitFailure;
}

}  // namespace

int runBench(const BenchOptions& options, const CommandStreams& streams) {
  const Clock::time_point started = Clock::now();
  return runCommand<robot::ParameterError, problems::ConfigError, problems::TaskError, problems::TaskSetError,
                    UsageError, PlotError>(
      "bench", streams, [&options] { return resolveBench(options); },
      [&](const ResolvedBench& run) {
        const std::shared_ptr<spdlog::logger> log = makeCommandLogger("bench", streams.err);
        return bench(options, run, *log, started);
      });
}

/// --tasks, --random and --seed: which task set the bench runs.
void addBenchTaskOptions(CLI::App* command, const std::shared_ptr<BenchOptions>& options) {
  CLI::Option* tasks =
      command
          ->add_option("--tasks", options->tasks_file,
                       fmt::format("task-set file (CSV: id,t_d_s,p_d_x_m,p_d_y_m,p_d_z_m,v_d_x_mps,v_d_y_mps,"
                                   "v_d_z_mps and optionally the initial state q1_rad..dtheta3_rad_per_s; see "
                                   "problems/task_set.hpp); without --tasks and --random: the built-in {} (10 tasks, "
                                   "written by 'doggy tasks generate --n 10 --seed 1')",
                                   defaultTaskSetFile().string()))
          ->type_name("FILE");
  CLI::Option* random =
      command
          ->add_option_function<int>(
              "--random", [options](const int& value) { options->random_tasks = value; },
              fmt::format("instead of --tasks: N random feasible tasks from rest (as 'doggy tasks generate'), N "
                          "in [1, {}]",
                          kMaxRandomTasks))
          ->type_name("N")
          ->excludes(tasks);
  command
      ->add_option("--seed", options->seed, "seed of --random's tasks, a non-negative integer; default: 1")
      ->type_name("N")
      ->check(nonNegativeInteger())
      ->needs(random);
}

/// How each (task, solver) runs: repeats, mode, plant, firmware, bad rows, jobs, plot, config.
void addBenchRunOptions(CLI::App* command, const std::shared_ptr<BenchOptions>& options) {
  command
      ->add_option("--repeats", options->repeats,
                   fmt::format("solves per task and solver, in [1, {}]; the solve time is their median and the "
                               "solutions must agree; default: {}",
                               kMaxRepeats, options->repeats))
      ->type_name("N");
  addChoiceOption(*command, "--mode", options->mode, kModes,
                  "open-loop: the policy of one solve at t = 0 runs with its feedback gains over the horizon of "
                  "the batting config (Pseudo Code 2); mpc: re-solve every 20 ms from the measured state, "
                  "warm-started, until t_d + 1 s (Pseudo Code 1; slow with ipopt and nlopt); default: open-loop");
  addChoiceOption(*command, "--plant", options->plant, plantVariantNames(),
                  "simulated plant: nominal (rigid, no Coriolis), bearing (flexible yaw bearing), coriolis, "
                  "bearing+coriolis; default: nominal");
  addChoiceOption(*command, "--firmware", options->firmware, {"ideal", "sil"},
                  "who runs the 250 Hz loop: ideal (the policy on the true state) or sil (the firmware core with "
                  "its Kalman filter in the loop, as doggy bat --firmware sil); default: ideal");
  addChoiceOption(*command, "--on-bad-row", options->on_bad_row, {"reject", "skip"},
                  "a malformed or unreachable task row of --tasks: reject (exit 2, nothing written) or skip it (a "
                  "warning naming its line; listed in summary.json's skipped_rows); default: reject");
  command
      ->add_option("--jobs", options->jobs,
                   fmt::format("(task, solver) runs in parallel, in [0, {}]; 0: one per core; solve times are a "
                               "little longer while the other core works, --jobs 1 for undisturbed timing; "
                               "default: 0",
                               kMaxJobs))
      ->type_name("N");
  command
      ->add_option("--plot-task", options->plot_task,
                   "id of the task whose trajectories (every solver overlaid) go into trajectories.png; default: "
                   "the first task")
      ->type_name("ID");
  command
      ->add_option("--config", options->config_file,
                   fmt::format("batting config file (horizon, model substeps, cost weights, task tolerances); "
                               "default: {}",
                               problems::defaultBattingConfigFile().string()))
      ->type_name("FILE");
}

Subcommand addBenchCommand(CLI::App& parent) {
  CLI::App* command = parent.add_subcommand(
      "bench",
      "Benchmark solvers on a task set: every solver solves every task from its initial state (--repeats "
      "times; median solve time), then its policy runs in closed loop in the simulated plant; writes "
      "results.csv, summary.md, summary.json, tasks.csv, errors.png, solve_times.png, trajectories.png and "
      "config.yaml into --out.");
  auto options = std::make_shared<BenchOptions>();
  addCommonOptions(*command, options->common, kBenchDefaultOutDir);
  command
      ->add_option("--solvers", options->solvers,
                   fmt::format("comma-separated solvers to compare, any of the registered {}; default: {}",
                               joinNames(solvers::registeredSolverNames()), options->solvers))
      ->type_name("LIST");
  addBenchTaskOptions(command, options);
  addBenchRunOptions(command, options);
  auto scaling = std::make_shared<BenchScalingOptions>();
  addBenchScalingOptions(*command, *scaling);
  command->footer(
      "Outputs in --out: results.csv (one row per task and solver: status, success, plant status, "
      "iterations, solve time, cost, predicted and plant limit violations, |dp| and |dv| at t_d, policy "
      "finite), summary.md and summary.json (per solver: success and finite-policy rates, error and "
      "solve-time percentiles, time ratio against tloc; see experiments/command_line/bench_command.hpp for every key), "
      "tasks.csv (the tasks run), errors.png, solve_times.png and trajectories.png (with their .dat and .gp), "
      "config.yaml (every option, the robot parameters and the batting config).\n"
      "Exit status: 0 every run succeeded or was held by the policy guard (a refused policy is a result, counted "
      "in results.csv); 1 a solve or a plant run failed (all outputs are written; results.csv and summary.json "
      "say which) or an output could not be written; 2 bad option value "
      "(unknown solver, bad number), unreadable or malformed task file, bad parameter file or batting config, "
      "an --out that cannot be written (checked before any run), or gnuplot missing (nothing is written, the "
      "output folder is not created).");

  return Subcommand{command, [options, scaling](const CommandStreams& streams) {
                      return scaling->enabled ? runBenchScaling(*options, *scaling, streams) : runBench(*options, streams);
                    }};
}

}  // namespace doggy::experiments
