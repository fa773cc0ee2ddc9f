#include "bench_scaling.hpp"

#include <time.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <exception>
#include <limits>
#include <memory>
#include <numeric>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "bench_run.hpp"
#include "command_support.hpp"
#include "csv_writer.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "doggy/robot/kinematics.hpp"
#include "doggy/robot/parameters.hpp"
#include "doggy/solvers/solver.hpp"
#include "json_summary.hpp"
#include "logging.hpp"
#include "output_directory.hpp"
#include "plot.hpp"
#include "task_options.hpp"
#include "version.hpp"
#include "yaml_text.hpp"

namespace doggy::experiments {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
const std::filesystem::path kScalingDefaultOutDir = "doggy-out/bench-scaling";
// At N = 500 one solve of the NLP solvers takes seconds: more repeats than this only wait.
constexpr int kScalingMaxRepeats = 25;
constexpr const char* kTimingDescription =
    "process CPU time of Solver::solve (clock_gettime CLOCK_PROCESS_CPUTIME_ID, setup excluded), median of the "
    "repeats";

/// The options of a task-set benchmark that a scaling study does not have.
const std::vector<std::string> kTaskSetOnlyOptions = {"--tasks",      "--random",  "--seed", "--mode",
                                                      "--plant",      "--firmware", "--jobs", "--on-bad-row",
                                                      "--plot-task"};

struct ResolvedScaling {
  robot::RobotParameters parameters;
  problems::BattingConfig config;
  problems::HitTask reference_task;  // Table 5.1: t_d, p_d, v_d of the command line's default task
  double hit_time_fraction = 0.0;    // t_d / horizon of the reference task in --config
  std::vector<int> horizon_steps;
  std::vector<std::string> solvers;
  int repeats = 1;
  std::filesystem::path params_file;
  std::filesystem::path config_file;
  std::filesystem::path out_dir;
};

/// One (solver, horizon) measurement.
struct ScalingRow {
  std::string solver;
  int horizon_steps = 0;
  double horizon_s = kNan;
  double hit_time_s = kNan;
  std::string status;
  std::string message;
  bool has_policy = false;
  int iterations = 0;
  double median_cpu_s = kNan;
  double min_cpu_s = kNan;
  double max_cpu_s = kNan;
  double median_wall_s = kNan;
  double cost = kNan;
};

struct SolverFit {
  double exponent = kNan;
  double per_iteration_exponent = kNan;
  std::vector<int> fitted_horizon_steps;
  std::vector<int> failed_horizon_steps;
};

std::string trimmed(const std::string& text) {
  const std::size_t first = text.find_first_not_of(" \t");
  if (first == std::string::npos) return "";
  return text.substr(first, text.find_last_not_of(" \t") - first + 1);
}

std::vector<std::string> commaFields(const std::string& text) {
  std::vector<std::string> fields;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = text.find(',', start);
    fields.push_back(trimmed(text.substr(start, comma == std::string::npos ? std::string::npos : comma - start)));
    if (comma == std::string::npos) return fields;
    start = comma + 1;
  }
}

std::string joined(const std::vector<std::string>& names, const char* separator = ", ") {
  std::string text;
  for (const std::string& name : names) text += (text.empty() ? "" : separator) + name;
  return text;
}

std::string joinedSteps(const std::vector<int>& steps) {
  std::string text;
  for (const int n : steps) text += (text.empty() ? "" : ",") + std::to_string(n);
  return text;
}

/// --solvers as given, or every registered solver when it was not given.
std::vector<std::string> scalingSolvers(const BenchOptions& options, const BenchScalingOptions& scaling) {
  const std::vector<std::string> known = solvers::registeredSolverNames();
  if (scaling.solvers_option == nullptr || scaling.solvers_option->count() == 0) return known;
  std::vector<std::string> names;
  for (std::string& name : commaFields(options.solvers)) {
    if (name.empty()) throw UsageError(fmt::format("--solvers: empty solver name in '{}'", options.solvers));
    if (std::find(known.begin(), known.end(), name) == known.end()) {
      throw UsageError(fmt::format("--solvers: unknown solver '{}' (registered: {})", name, joined(known)));
    }
    if (std::find(names.begin(), names.end(), name) != names.end()) {
      throw UsageError(fmt::format("--solvers: '{}' is listed twice", name));
    }
    names.push_back(std::move(name));
  }
  return names;
}

/// --horizons: distinct positive integers, sorted ascending.
std::vector<int> parseHorizons(const std::string& text) {
  std::vector<int> steps;
  for (const std::string& field : commaFields(text)) {
    int value = 0;
    const auto [end, error] = std::from_chars(field.data(), field.data() + field.size(), value);
    if (field.empty() || error != std::errc() || end != field.data() + field.size()) {
      throw UsageError(fmt::format("--horizons: '{}' in '{}' is not an integer number of steps", field, text));
    }
    if (value < 1) throw UsageError(fmt::format("--horizons: a horizon must be at least 1 step, got {}", value));
    if (std::find(steps.begin(), steps.end(), value) != steps.end()) {
      throw UsageError(fmt::format("--horizons: {} is listed twice", value));
    }
    steps.push_back(value);
  }
  if (steps.size() < 2) throw UsageError(fmt::format("--horizons: the fit needs at least two horizons, got '{}'", text));
  std::sort(steps.begin(), steps.end());
  return steps;
}

/// The config with the horizon of `steps`, checked by the config loader's own ranges.
problems::BattingConfig configWithHorizon(const problems::BattingConfig& base, int steps, double sample_time_s) {
  problems::BattingConfig config = base;
  config.horizon_s = steps * sample_time_s;
  try {
    return problems::parseBattingConfig(problems::formatBattingConfig(config), "--horizons");
  } catch (const problems::ConfigError& error) {
    throw UsageError(fmt::format("--horizons: {} steps ({} s) is not a horizon the batting config can hold: {}", steps,
                                 config.horizon_s, error.what()));
  }
}

/// Table 5.1: the command line's default t_d and v_d, and p_d the head of the zero pose exactly
/// (2.023269 m up for the shipped geometry). The command line's p_d, 2.0233 m, lies 0.03 mm off
/// the reachable sphere, which a solver with the hit as an equality (ipopt-hit) cannot meet.
problems::HitTask referenceTask(const robot::Geometry& geometry) {
  problems::HitTask task;
  task.hit_time_s = kDefaultHitTime_s;
  task.position_m = robot::headPositionClosedForm(geometry, Eigen::Vector3d(Eigen::Vector3d::Zero()));
  task.velocity_mps = parseVector3(kDefaultHitVelocity, "--v-d", "m/s");
  return task;
}

ResolvedScaling resolveScaling(const BenchOptions& options, const BenchScalingOptions& scaling,
                               const std::filesystem::path& out_dir) {
  ResolvedScaling run;
  run.solvers = scalingSolvers(options, scaling);
  run.horizon_steps = parseHorizons(scaling.horizons);
  if (options.repeats < 1 || options.repeats > kScalingMaxRepeats) {
    throw UsageError(fmt::format("--repeats: with --scaling must be in [1, {}], got {}", kScalingMaxRepeats,
                                 options.repeats));
  }
  run.repeats = options.repeats;
  if (std::string problem = OutputDirectory::problemWith(out_dir); !problem.empty()) throw UsageError(problem);
  run.parameters = loadCommonParameters(options.common);
  run.config_file = options.config_file.empty() ? problems::defaultBattingConfigFile() : options.config_file;
  run.config = problems::loadBattingConfig(run.config_file);
  run.reference_task = referenceTask(run.parameters.geometry);
  if (!(run.reference_task.hit_time_s < run.config.horizon_s)) {
    throw UsageError(fmt::format("--config: horizon_s = {} s in {} does not hold Table 5.1's t_d = {} s, whose fraction "
                                 "of the horizon --scaling keeps",
                                 run.config.horizon_s, run.config_file.string(), run.reference_task.hit_time_s));
  }
  run.hit_time_fraction = run.reference_task.hit_time_s / run.config.horizon_s;
  const double sample_time_s = run.parameters.sample_time_s;
  for (const int steps : run.horizon_steps) {
    const problems::BattingConfig config = configWithHorizon(run.config, steps, sample_time_s);
    const problems::HitTask task = scalingTask(run.reference_task, run.hit_time_fraction, steps, sample_time_s);
    try {
      problems::validateTask(task, run.parameters.geometry, config.horizon_s, sample_time_s, config.task_tolerances);
    } catch (const problems::TaskError& error) {
      throw UsageError(fmt::format("--horizons: {} steps: the scaled task does not fit: {}", steps, error.what()));
    }
  }
  requireGnuplot();
  run.params_file = absoluteOrAsGiven(options.common.params_file);
  run.config_file = absoluteOrAsGiven(run.config_file);
  run.out_dir = out_dir;
  return run;
}

// --- measuring ---------------------------------------------------------------------------------

double processCpuSeconds() {
  timespec now{};
  ::clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &now);
  return static_cast<double>(now.tv_sec) + 1e-9 * static_cast<double>(now.tv_nsec);
}

/// `repeats` solves from rest on fresh problems and solvers; a solver that throws is a row.
ScalingRow measure(const ResolvedScaling& run, const std::string& solver_name, int steps) {
  const double sample_time_s = run.parameters.sample_time_s;
  ScalingRow row;
  row.solver = solver_name;
  row.horizon_steps = steps;
  row.horizon_s = steps * sample_time_s;
  const problems::BattingConfig config = configWithHorizon(run.config, steps, sample_time_s);
  const problems::HitTask task = scalingTask(run.reference_task, run.hit_time_fraction, steps, sample_time_s);
  row.hit_time_s = task.hit_time_s;
  std::vector<double> cpu_s;
  std::vector<double> wall_s;
  try {
    for (int r = 0; r < run.repeats; ++r) {
      problems::BattingProblem problem(run.parameters, config, task);
      const std::unique_ptr<solvers::Solver> solver = solvers::makeSolver(solver_name);
      solver->setup(problem);
      const double started_s = processCpuSeconds();
      const solvers::SolveResult& solved = solver->solve(problems::InitialState::Zero());
      cpu_s.push_back(processCpuSeconds() - started_s);
      wall_s.push_back(solved.solve_time_s);
      if (r == 0) {
        row.status = solvers::toString(solved.status);
        row.message = solved.message;
        row.has_policy = solvers::hasPolicy(solved.status);
        row.iterations = solved.iterations;
        row.cost = solved.cost;
      }
    }
  } catch (const std::exception& error) {
    row.status = "exception";
    row.message = error.what();
    row.has_policy = false;
    return row;
  }
  row.median_cpu_s = percentile(cpu_s, 0.5);
  row.min_cpu_s = *std::min_element(cpu_s.begin(), cpu_s.end());
  row.max_cpu_s = *std::max_element(cpu_s.begin(), cpu_s.end());
  row.median_wall_s = percentile(wall_s, 0.5);
  return row;
}

/// rows[s][h]: solver s at horizon h.
std::vector<SolverFit> fitExponents(const std::vector<std::vector<ScalingRow>>& rows) {
  std::vector<SolverFit> fits;
  for (const std::vector<ScalingRow>& solver_rows : rows) {
    SolverFit fit;
    std::vector<double> steps, times_s, per_iteration_steps, per_iteration_s;
    for (const ScalingRow& row : solver_rows) {
      if (!row.has_policy || !(row.median_cpu_s > 0.0)) {
        fit.failed_horizon_steps.push_back(row.horizon_steps);
        continue;
      }
      fit.fitted_horizon_steps.push_back(row.horizon_steps);
      steps.push_back(row.horizon_steps);
      times_s.push_back(row.median_cpu_s);
      if (row.iterations > 0) {
        per_iteration_steps.push_back(row.horizon_steps);
        per_iteration_s.push_back(row.median_cpu_s / row.iterations);
      }
    }
    fit.exponent = logLogSlope(steps, times_s);
    fit.per_iteration_exponent = logLogSlope(per_iteration_steps, per_iteration_s);
    fits.push_back(std::move(fit));
  }
  return fits;
}

// --- outputs -----------------------------------------------------------------------------------

nlohmann::ordered_json numberOrNull(double value) {
  return std::isfinite(value) ? nlohmann::ordered_json(value) : nlohmann::ordered_json(nullptr);
}

nlohmann::ordered_json vectorJson(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

void writeScalingCsv(const OutputDirectory& out, const std::vector<std::vector<ScalingRow>>& rows) {
  AtomicFile file = out.open("scaling.csv");
  CsvWriter csv(file, {"solver", "horizon_steps", "horizon_s", "hit_time_s", "status", "iterations",
                       "median_solve_cpu_s", "min_solve_cpu_s", "max_solve_cpu_s", "median_solve_wall_s", "cost"});
  for (const std::vector<ScalingRow>& solver_rows : rows) {
    for (const ScalingRow& r : solver_rows) {
      csv.addText(r.solver).add(std::int64_t{r.horizon_steps}).add(r.horizon_s).add(r.hit_time_s).addText(r.status);
      csv.add(std::int64_t{r.iterations}).add(r.median_cpu_s).add(r.min_cpu_s).add(r.max_cpu_s);
      csv.add(r.median_wall_s).add(r.cost);
      csv.endRow();
    }
  }
  file.commit();
}

Summary makeScalingSummary(const ResolvedScaling& run, const std::vector<SolverFit>& fits, int failed, double wall_time_s) {
  Summary summary;
  summary["command"] = "bench";
  summary["mode"] = "scaling";
  summary["doggy_version"] = std::string(doggyVersion());
  summary["status"] = failed == 0 ? "ok" : "failure";
  summary["message"] = failed == 0 ? std::string()
                                   : fmt::format("{} of {} solves returned no policy", failed,
                                                 run.solvers.size() * run.horizon_steps.size());
  summary["repeats"] = run.repeats;
  summary["sample_time_s"] = run.parameters.sample_time_s;
  summary["horizon_steps"] = run.horizon_steps;
  summary["hit_time_fraction"] = run.hit_time_fraction;
  summary["position_m"] = vectorJson(run.reference_task.position_m);
  summary["velocity_mps"] = vectorJson(run.reference_task.velocity_mps);
  summary["timing"] = kTimingDescription;
  summary["solver_names"] = run.solvers;
  nlohmann::ordered_json per_solver = nlohmann::ordered_json::object();
  for (std::size_t s = 0; s < run.solvers.size(); ++s) {
    nlohmann::ordered_json j;
    j["exponent"] = numberOrNull(fits[s].exponent);
    j["per_iteration_exponent"] = numberOrNull(fits[s].per_iteration_exponent);
    j["fitted_horizon_steps"] = fits[s].fitted_horizon_steps;
    j["failed_horizon_steps"] = fits[s].failed_horizon_steps;
    per_solver[run.solvers[s]] = std::move(j);
  }
  summary["solvers"] = std::move(per_solver);
  summary["wall_time_s"] = wall_time_s;
  return summary;
}

/// scaling.png: column 1 the horizon in steps, then one column per solver (median CPU s, nan
/// where it returned no policy).
void writeScalingPlot(const OutputDirectory& out, const ResolvedScaling& run,
                      const std::vector<std::vector<ScalingRow>>& rows, const std::vector<SolverFit>& fits,
                      spdlog::logger& log) {
  std::vector<std::string> columns = {"horizon_steps"};
  for (const std::string& name : run.solvers) columns.push_back(name + "_median_solve_cpu_s");
  PlotData data(columns);
  for (std::size_t h = 0; h < run.horizon_steps.size(); ++h) {
    std::vector<double> row = {static_cast<double>(run.horizon_steps[h])};
    for (const std::vector<ScalingRow>& solver_rows : rows) {
      row.push_back(solver_rows[h].has_policy ? solver_rows[h].median_cpu_s : kNan);
    }
    data.addRow(row);
  }
  std::string labels;
  for (std::size_t s = 0; s < run.solvers.size(); ++s) {
    const std::string label = std::isfinite(fits[s].exponent)
                                  ? fmt::format("{} (~N^{:.2f})", run.solvers[s], fits[s].exponent)
                                  : fmt::format("{} (no fit)", run.solvers[s]);
    labels += (labels.empty() ? "" : ", ") + gnuplotString(label);
  }
  PngPlot plot;
  plot.name = "scaling";
  plot.width_px = 1100;
  plot.height_px = 750;
  plot.commands = fmt::format(
      "# Median CPU time of one solve against the horizon N, log-log. Columns of scaling.dat: 1 N\n"
      "# (steps of {} s), then one per solver in summary.json's solver_names order (s; nan: no policy).\n"
      "array solver_label[{}] = [{}]\n"
      "set title {} noenhanced\n"
      "set logscale xy\n"
      "set grid xtics ytics mxtics mytics\n"
      "set key top left noenhanced\n"
      "set xlabel \"horizon N (steps)\"\n"
      "set ylabel \"median CPU time of a solve (s)\"\n"
      "set xrange [{}:{}]\n"
      "set xtics ({})\n"
      "set format y \"%g\"\n"
      "plot for [s = 1:{}] data_file using 1:(column(s + 1)) with linespoints lw 2 pt 7 title solver_label[s]\n",
      run.parameters.sample_time_s, run.solvers.size(), labels,
      gnuplotString(fmt::format("doggy bench --scaling: the Table 5.1 task family (t_d at {:.0f} % of the horizon), "
                                "from rest, median of {}",
                                100.0 * run.hit_time_fraction, run.repeats)),
      0.8 * run.horizon_steps.front(), 1.25 * run.horizon_steps.back(), joinedSteps(run.horizon_steps),
      run.solvers.size());
  const std::string messages = renderPlot(out, plot, data);
  if (!messages.empty()) log.warn("bench --scaling: gnuplot: {}", distinctLines(messages));
}

std::string scalingConfigYaml(const ResolvedScaling& run) {
  std::string yaml = fmt::format(
      "# doggy bench --scaling: the resolved configuration of this run (doggy {}).\n"
      "command: bench\n"
      "mode: scaling\n"
      "options:\n"
      "  params: {}\n"
      "  out: {}\n"
      "  config: {}\n"
      "  solvers: {}\n"
      "  horizons: {}\n"
      "  repeats: {}\n"
      "run:\n"
      "  sample_time_s: {}\n"
      "  hit_time_fraction: {}   # t_d / horizon, as Table 5.1 in the config\n"
      "  timing: {}\n",
      doggyVersion(), yamlString(run.params_file.string()), yamlString(absoluteOrAsGiven(run.out_dir).string()),
      yamlString(run.config_file.string()), yamlString(joined(run.solvers, ",")), yamlString(joinedSteps(run.horizon_steps)), run.repeats,
      run.parameters.sample_time_s, run.hit_time_fraction, yamlString(kTimingDescription));
  yaml += "robot_parameters:\n" + indentLines(robot::formatParameters(run.parameters), "  ");
  yaml += "batting_config:\n" + indentLines(problems::formatBattingConfig(run.config), "  ");
  return yaml;
}

std::vector<std::string> scalingOutputs() {
  std::vector<std::string> names = {"config.yaml", "scaling.csv", "summary.json"};
  for (std::string& name : plotFileNames("scaling")) names.push_back(std::move(name));
  return names;
}

// --- the run -----------------------------------------------------------------------------------

std::string describeRow(const ScalingRow& r) {
  if (r.status == "exception") return "exception: " + r.message;
  std::string text = fmt::format("{}, {} iterations, median {:.4g} s CPU ({:.4g} s wall)", r.status, r.iterations,
                                 r.median_cpu_s, r.median_wall_s);
  if (!r.has_policy && !r.message.empty()) text += ": " + r.message;
  return text;
}

int runScalingStudy(const ResolvedScaling& run, spdlog::logger& log, Clock::time_point started) {
  log.info("bench --scaling: {} solvers ({}) x horizons {} steps, {} repeats; parameters {}, config {}, output {}",
           run.solvers.size(), joined(run.solvers), joinedSteps(run.horizon_steps), run.repeats,
           run.params_file.string(), run.config_file.string(), run.out_dir.string());
  // The ETA weighs each measurement by its horizon: the work of the linear-time solvers grows so.
  const double total_weight =
      static_cast<double>(run.solvers.size()) * std::accumulate(run.horizon_steps.begin(), run.horizon_steps.end(), 0.0);
  double done_weight = 0.0;
  std::size_t done = 0;
  const std::size_t total = run.solvers.size() * run.horizon_steps.size();
  int failed = 0;
  std::vector<std::vector<ScalingRow>> rows(run.solvers.size());
  for (std::size_t s = 0; s < run.solvers.size(); ++s) {
    for (const int steps : run.horizon_steps) {
      rows[s].push_back(measure(run, run.solvers[s], steps));
      const ScalingRow& row = rows[s].back();
      done_weight += steps;
      ++done;
      const double eta_s = secondsSince(started) / done_weight * (total_weight - done_weight);
      const std::string line = fmt::format("bench --scaling: [{}/{}] {} N = {} ({} s): {}; ETA {}", done, total,
                                           row.solver, steps, row.horizon_s, describeRow(row), durationText(eta_s));
      if (row.has_policy) {
        log.info("{}", line);
      } else {
        log.error("{}", line);
        ++failed;
      }
    }
  }
  const std::vector<SolverFit> fits = fitExponents(rows);
  OutputDirectory out = OutputDirectory::create(run.out_dir, scalingOutputs());
  out.writeFile("config.yaml", scalingConfigYaml(run));
  writeScalingCsv(out, rows);
  writeSummary(out, makeScalingSummary(run, fits, failed, secondsSince(started)));
  writeScalingPlot(out, run, rows, fits, log);
  out.commit();
  for (std::size_t s = 0; s < run.solvers.size(); ++s) {
    log.info("bench --scaling: {}: time ~ N^{:.2f}, per iteration ~ N^{:.2f} (over {} horizons)", run.solvers[s],
             fits[s].exponent, fits[s].per_iteration_exponent, fits[s].fitted_horizon_steps.size());
  }
  log.info("bench --scaling: {} of {} solves returned no policy; wrote {} (scaling.csv, summary.json, scaling.png, "
           "config.yaml) in {}",
           failed, total, out.path().string(), durationText(secondsSince(started)));
  return failed == 0 ? kExitOk : kExitFailure;
}

}  // namespace

problems::HitTask scalingTask(const problems::HitTask& reference, double hit_time_fraction, int horizon_steps,
                              double sample_time_s) {
  problems::HitTask task = reference;
  task.hit_time_s = std::round(hit_time_fraction * horizon_steps) * sample_time_s;
  return task;
}

double logLogSlope(const std::vector<double>& x, const std::vector<double>& y) {
  const std::size_t n = std::min(x.size(), y.size());
  if (n < 2) return kNan;
  double mean_x = 0.0, mean_y = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    mean_x += std::log(x[i]) / static_cast<double>(n);
    mean_y += std::log(y[i]) / static_cast<double>(n);
  }
  double sxy = 0.0, sxx = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double dx = std::log(x[i]) - mean_x;
    sxy += dx * (std::log(y[i]) - mean_y);
    sxx += dx * dx;
  }
  return sxx > 0.0 ? sxy / sxx : kNan;
}

void addBenchScalingOptions(CLI::App& command, BenchScalingOptions& scaling) {
  CLI::Option* flag = command.add_flag(
      "--scaling", scaling.enabled,
      "instead of a task-set benchmark: how each solver's solve time grows with the horizon N (every registered "
      "solver unless --solvers names some; --repeats solves, at most 25, from rest per N; the Table 5.1 task with t_d at the "
      "fraction of the horizon it has in --config, 60 % in the shipped one); writes scaling.csv, summary.json (the fitted exponent per solver), scaling.png (log-log) "
      "and config.yaml into --out (default: doggy-out/bench-scaling); see "
      "experiments/command_line/bench_scaling.hpp");
  for (const std::string& name : kTaskSetOnlyOptions) flag->excludes(command.get_option(name));
  command
      .add_option("--horizons", scaling.horizons,
                  fmt::format("with --scaling: comma-separated horizons N in steps of the sample time (4 ms), "
                              "distinct, at least two; default: {}",
                              scaling.horizons))
      ->type_name("LIST")
      ->needs(flag);
  scaling.solvers_option = command.get_option("--solvers");
  scaling.out_option = command.get_option("--out");
}

int runBenchScaling(const BenchOptions& options, const BenchScalingOptions& scaling, const CommandStreams& streams) {
  const Clock::time_point started = Clock::now();
  // Its own default folder, so that a scaling study does not replace a benchmark's outputs.
  const bool out_given = scaling.out_option != nullptr && scaling.out_option->count() > 0;
  const std::filesystem::path out_dir = out_given ? options.common.out_dir : kScalingDefaultOutDir;
  return runCommand<robot::ParameterError, problems::ConfigError, problems::TaskError, UsageError, PlotError>(
      "bench", streams, [&] { return resolveScaling(options, scaling, out_dir); },
      [&](const ResolvedScaling& run) {
        const std::shared_ptr<spdlog::logger> log = makeCommandLogger("bench", streams.err);
        return runScalingStudy(run, *log, started);
      });
}

}  // namespace doggy::experiments
