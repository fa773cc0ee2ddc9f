#include "tune_command.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <exception>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>
#include <nlopt.hpp>
#include <spdlog/spdlog.h>

#include "bench_run.hpp"
#include "command_support.hpp"
#include "common_options.hpp"
#include "csv_writer.hpp"
#include "camera_calibration_options.hpp"
#include "doggy/ball/ball_parameters.hpp"
#include "evaluation_pool.hpp"
#include "game_outputs.hpp"
#include "game_run.hpp"
#include "json_summary.hpp"
#include "logging.hpp"
#include "output_directory.hpp"
#include "plot.hpp"
#include "tune_config.hpp"
#include "version.hpp"

namespace doggy::experiments {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
// The local algorithms' first steps, in the unit cube: a fifth of every range (a log range of
// three decades: 0.6 of a decade), large enough to leave the start's basin of noise.
constexpr double kInitialStep = 0.2;
// Points closer than this in every unit coordinate are the same weights for the closed loop.
constexpr double kUnitTolerance = 1e-3;

struct TuneOptions {
  CommonOptions common;
  std::filesystem::path config_file;
  int jobs = 0;
};

struct ResolvedTune {
  robot::RobotParameters parameters;
  TuneConfig config;
  SweepConfig held_out_search;  ///< config.search with the held-out task sets in place of the training ones
  SweepPoint start;             ///< the batting config's own values of the parameters
  std::size_t training_runs = 0, held_out_runs = 0;  ///< runs (tasks or games) of one point on each list
  GameModels game_models;                              ///< evaluation: game (the batting config is each point's)
  std::vector<ball::Throw> training_throws, held_out_throws;  ///< evaluation: game
  std::filesystem::path out_dir;
  int jobs = 1;

  bool game() const { return config.search.evaluation == EvaluationKind::kGame; }
};

/// What a weight set achieved over a list of task sets.
struct PointStats {
  double objective = kNan;
  double mean_position_error_m = kNan;
  double median_position_error_m = kNan;
  double max_position_error_m = kNan;
  double mean_velocity_error_mps = kNan;
  double max_torque_over_limit_Nm = 0.0;
  double max_joint_limit_violation_rad = 0.0;
  int evaluations = 0;
  int unsuccessful = 0;
  /// evaluation: game: the figures of its games pooled (gameFigures; the fields above are unused)
  nlohmann::ordered_json game;
};

/// The game figures a game tuning's history, summary and report show, in that order.
const std::vector<std::string>& gameStatNames() {
  static const std::vector<std::string> names = {"throws", "reachable_throws", "hit_rate", "landing_within_0_5m_rate",
                                                 "median_landing_error_m", "divergences", "solve_time_p99_s"};
  return names;
}

struct HistoryRow {
  std::vector<double> values;  ///< per parameter, in its unit
  PointStats stats;
  double wall_time_s = 0.0;
};

/// The start's value of every parameter (the base batting config's), in config order.
std::vector<nlohmann::json> startValues(const SweepConfig& search) {
  std::vector<nlohmann::json> values;
  for (const SweptParameter& p : search.parameters) values.emplace_back(sweptRealValue(search.base_config, p.name));
  return values;
}

/// The values at the unit coordinates `u` (sweep_config's resolution: log ranges, whole samples).
std::vector<nlohmann::json> valuesAt(const SweepConfig& search, const std::vector<double>& u, double sample_time_s) {
  std::vector<nlohmann::json> values;
  for (std::size_t i = 0; i < search.parameters.size(); ++i) {
    values.push_back(sweptValueAt(search.parameters[i], u[i], sample_time_s));
  }
  return values;
}

/// A game tuning's models and its training and held-out throws; the start checked by the game's
/// runner (the points NLopt draws share its horizon, the one setting the runner checks).
void prepareGame(ResolvedTune& run, const std::filesystem::path& params_file) {
  const SweepGame& game = run.config.search.game;
  requireRig(run.parameters, params_file, "tune");
  run.game_models.robot = run.parameters;
  run.game_models.ball = ball::loadBallParameters(game.ball_file);
  try {
    run.training_throws = gameThrows(run.game_models, game.throws, game.seed);
    run.held_out_throws = gameThrows(run.game_models, game.throws, *game.held_out_seed);
  } catch (const ball::ThrowError& error) {
    throw UsageError(fmt::format("{}: game: {}: {}", run.config.search.file.string(), game.ball_file.string(), error.what()));
  }
  GameModels models = run.game_models;
  models.batting = run.start.config;
  try {
    const GameThrowRunner probe(std::move(models), gameEvaluationSettings({}, game.scene, run.parameters));
  } catch (const std::invalid_argument& error) {
    throw UsageError(fmt::format("{}: the game refuses the batting config: {}", run.config.search.file.string(), error.what()));
  }
}

ResolvedTune resolveTune(const TuneOptions& options) {
  if (options.config_file.empty()) throw UsageError("--config: required (the tune file)");
  if (options.jobs < 0 || options.jobs > kMaxJobs) {
    throw UsageError(fmt::format("--jobs: must be in [0, {}] (0: one per core), got {}", kMaxJobs, options.jobs));
  }
  if (const std::string problem = OutputDirectory::problemWith(options.common.out_dir); !problem.empty()) {
    throw UsageError(problem);
  }
  ResolvedTune run;
  run.out_dir = options.common.out_dir;
  run.parameters = loadCommonParameters(options.common);
  run.config = loadTuneConfig(options.config_file, run.parameters);
  if (run.config.algorithm == TuneAlgorithm::kBobyqa && run.config.search.parameters.size() < 2) {
    throw UsageError(fmt::format("{}: tuning: bobyqa needs at least two parameters; use cobyla or nelder-mead for one",
                                 options.config_file.string()));
  }
  run.held_out_search = run.config.search;
  run.held_out_search.task_sets = run.config.held_out;
  // Every run of the start, on both task lists, checked before anything runs (sweep_config.hpp).
  run.start = sweepPointOf(run.config.search, startValues(run.config.search));
  run.training_runs = sweepEvaluations(run.config.search, {run.start}, run.parameters).size();
  run.held_out_runs = sweepEvaluations(run.held_out_search, {run.start}, run.parameters).size();
  if (run.game()) prepareGame(run, options.common.params_file);
  requireGnuplot();
  const int cores = static_cast<int>(std::max(1U, std::thread::hardware_concurrency()));
  run.jobs = options.jobs > 0 ? options.jobs : cores;
  return run;
}

/// Runs `point` on every (task, plant, solver) of `search`'s task sets, `jobs` at a time, as
/// `doggy bench` runs one; the rows are in the evaluation order whatever the job count.
std::vector<BenchRow> runPoint(const ResolvedTune& run, const SweepConfig& search, const SweepPoint& point) {
  struct Job {
    const problems::TaskSetEntry* entry;
    SweepEvaluation evaluation;
  };
  std::vector<Job> jobs;
  for (const SweepTaskSet& set : search.task_sets) {
    for (const problems::TaskSetEntry& entry : set.tasks) {
      for (std::size_t plant = 0; plant < search.plants.size(); ++plant) {
        for (std::size_t solver = 0; solver < search.solvers.size(); ++solver) {
          SweepEvaluation evaluation;
          evaluation.plant = plant;
          evaluation.solver = solver;
          jobs.push_back({&entry, evaluation});
        }
      }
    }
  }
  std::vector<BenchRow> rows(jobs.size());
  EvaluationJobs pool_jobs;
  pool_jobs.count = jobs.size();
  pool_jobs.takesTurns = [&](std::size_t i) { return runsOneAtATime(search.solvers[jobs[i].evaluation.solver]); };
  pool_jobs.run = [&](std::size_t i) {
    const ClosedLoopSettings settings = evaluationSettings(search, point, jobs[i].evaluation);
    const robot::RobotParameters model_parameters = controllerParameters(run.parameters, settings.model);
    rows[i] = runBenchEvaluation(run.parameters, model_parameters, point.config, settings, *jobs[i].entry,
                                 search.repeats);
  };
  runEvaluationPool(pool_jobs, static_cast<std::size_t>(run.jobs), [](const std::vector<std::size_t>&) {});
  return rows;
}

PointStats statsOf(const std::vector<BenchRow>& rows, const TuneObjectiveWeights& weights) {
  PointStats stats;
  double objective_sum = 0.0;
  std::vector<double> positions_m;
  double velocity_sum = 0.0;
  for (const BenchRow& row : rows) {
    objective_sum += evaluationObjective(row, weights);
    ++stats.evaluations;
    if (!row.success) ++stats.unsuccessful;
    if (row.success && std::isfinite(row.position_error_m)) positions_m.push_back(row.position_error_m);
    if (row.success && std::isfinite(row.velocity_error_mps)) velocity_sum += row.velocity_error_mps;
    if (std::isfinite(row.plant_torque_over_limit_Nm)) {
      stats.max_torque_over_limit_Nm = std::max(stats.max_torque_over_limit_Nm, row.plant_torque_over_limit_Nm);
    }
    if (std::isfinite(row.plant_joint_violation_rad)) {
      stats.max_joint_limit_violation_rad = std::max(stats.max_joint_limit_violation_rad, row.plant_joint_violation_rad);
    }
  }
  if (stats.evaluations > 0) stats.objective = objective_sum / stats.evaluations;
  if (!positions_m.empty()) {
    double sum = 0.0;
    for (const double p : positions_m) sum += p;
    stats.mean_position_error_m = sum / static_cast<double>(positions_m.size());
    stats.median_position_error_m = percentile(positions_m, 0.5);
    stats.max_position_error_m = *std::max_element(positions_m.begin(), positions_m.end());
    stats.mean_velocity_error_mps = velocity_sum / static_cast<double>(positions_m.size());
  }
  return stats;
}

/// A game tuning's point: its games (plant × solver) on `throws`, pooled, and their objective.
PointStats gameStatsOf(const ResolvedTune& run, const SweepPoint& point, bool held_out) {
  const SweepConfig& search = run.config.search;
  GameModels models = run.game_models;
  models.batting = point.config;
  std::vector<ThrowOutcome> outcomes;
  for (std::size_t plant = 0; plant < search.plants.size(); ++plant) {
    for (std::size_t solver = 0; solver < search.solvers.size(); ++solver) {
      SweepEvaluation evaluation;
      evaluation.plant = plant;
      evaluation.solver = solver;
      const GameSettings settings =
          gameEvaluationSettings(evaluationSettings(search, point, evaluation), search.game.scene, run.parameters);
      std::vector<ThrowOutcome> game =
          playGameThrows(models, settings, held_out ? run.held_out_throws : run.training_throws,
                         held_out ? *search.game.held_out_seed : search.game.seed, static_cast<std::size_t>(run.jobs));
      outcomes.insert(outcomes.end(), std::make_move_iterator(game.begin()), std::make_move_iterator(game.end()));
    }
  }
  PointStats stats;
  stats.game = gameFigures(outcomes, 1.0 / run.parameters.cameras->frame_rate_Hz);
  stats.objective = gameObjective(stats.game, run.config.game_objective);
  stats.evaluations = static_cast<int>(search.plants.size() * search.solvers.size());
  return stats;
}

/// What `point` achieves on the training (or the held-out) tasks or throws.
PointStats measure(const ResolvedTune& run, const SweepPoint& point, bool held_out) {
  if (run.game()) return gameStatsOf(run, point, held_out);
  const SweepConfig& search = held_out ? run.held_out_search : run.config.search;
  return statsOf(runPoint(run, search, point), run.config.objective);
}

nlopt::algorithm nloptAlgorithm(TuneAlgorithm algorithm) {
  switch (algorithm) {
    case TuneAlgorithm::kBobyqa: return nlopt::LN_BOBYQA;
    case TuneAlgorithm::kCobyla: return nlopt::LN_COBYLA;
    case TuneAlgorithm::kNelderMead: return nlopt::LN_NELDERMEAD;
    case TuneAlgorithm::kGlobal: return nlopt::GN_CRS2_LM;
  }
  return nlopt::LN_BOBYQA;
}

std::string nloptResultName(nlopt::result result) {
  switch (result) {
    case nlopt::SUCCESS: return "success";
    case nlopt::STOPVAL_REACHED: return "stopval reached";
    case nlopt::FTOL_REACHED: return "ftol reached";
    case nlopt::XTOL_REACHED: return "xtol reached";
    case nlopt::MAXEVAL_REACHED: return "maxeval reached";
    case nlopt::MAXTIME_REACHED: return "maxtime reached";
    default: return fmt::format("nlopt result {}", static_cast<int>(result));
  }
}

/// The search: NLopt calls objective() with unit coordinates; every call is one history row.
struct Search {
  const ResolvedTune* run = nullptr;
  spdlog::logger* log = nullptr;
  Clock::time_point started;
  std::vector<HistoryRow> history;
  std::size_t best = 0;

  double evaluate(const std::vector<double>& u) {
    const SweepConfig& search = run->config.search;
    const Clock::time_point t0 = Clock::now();
    const std::vector<nlohmann::json> values = valuesAt(search, u, run->parameters.sample_time_s);
    const SweepPoint point = sweepPointOf(search, values);
    HistoryRow row;
    for (const nlohmann::json& v : values) row.values.push_back(v.get<double>());
    row.stats = measure(*run, point, false);
    row.wall_time_s = secondsSince(t0);
    history.push_back(std::move(row));
    if (history.back().stats.objective < history[best].stats.objective) best = history.size() - 1;
    const std::size_t done = history.size();
    const auto total = static_cast<std::size_t>(run->config.max_evaluations);
    const double elapsed_s = secondsSince(started);
    const double eta_s = elapsed_s / static_cast<double>(done) * static_cast<double>(total - std::min(done, total));
    std::string shown;
    for (std::size_t i = 0; i < values.size(); ++i) {
      shown += fmt::format("{}{}={:.4g}", i == 0 ? "" : " ", search.parameters[i].name, history.back().values[i]);
    }
    log->info("tune: [{}/{}] objective {:.4g} (best {:.4g}) {}; ETA {}", done, total, history.back().stats.objective,
              history[best].stats.objective, shown, durationText(eta_s));
    return history.back().stats.objective;
  }

  static double objective(const std::vector<double>& u, std::vector<double>& gradient, void* data) {
    (void)gradient;  // derivative-free algorithms only: NLopt never asks for it
    return static_cast<Search*>(data)->evaluate(u);
  }
};

// NaN (no successful run) is written as null by writeSummary.
nlohmann::ordered_json statsJson(const PointStats& s) {
  nlohmann::ordered_json j;
  j["objective"] = s.objective;
  if (!s.game.is_null()) {
    for (const std::string& name : gameStatNames()) j[name] = s.game.value(name, nlohmann::ordered_json(nullptr));
    return j;
  }
  j["mean_position_error_m"] = s.mean_position_error_m;
  j["median_position_error_m"] = s.median_position_error_m;
  j["max_position_error_m"] = s.max_position_error_m;
  j["mean_velocity_error_mps"] = s.mean_velocity_error_mps;
  j["max_torque_over_limit_Nm"] = s.max_torque_over_limit_Nm;
  j["max_joint_limit_violation_rad"] = s.max_joint_limit_violation_rad;
  j["evaluations"] = s.evaluations;
  j["unsuccessful"] = s.unsuccessful;
  return j;
}

/// history.csv of a game tuning: the parameters, the objective and the game figures.
void writeGameHistory(const OutputDirectory& out, const SweepConfig& search, const std::vector<HistoryRow>& history) {
  std::vector<std::string> columns = {"evaluation"};
  for (const SweptParameter& p : search.parameters) columns.push_back(p.name);
  columns.emplace_back("objective");
  for (const std::string& name : gameStatNames()) columns.push_back(name);
  columns.emplace_back("wall_time_s");
  AtomicFile file = out.open("history.csv");
  CsvWriter csv(file, columns);
  for (std::size_t i = 0; i < history.size(); ++i) {
    const HistoryRow& row = history[i];
    csv.add(static_cast<std::int64_t>(i + 1));
    for (const double v : row.values) csv.add(v);
    csv.add(row.stats.objective);
    for (const std::string& name : gameStatNames()) {
      const nlohmann::ordered_json& value = row.stats.game[name];
      csv.add(value.is_number() ? value.get<double>() : kNan);
    }
    csv.add(row.wall_time_s);
    csv.endRow();
  }
  file.commit();
}

void writeHistory(const OutputDirectory& out, const SweepConfig& search, const std::vector<HistoryRow>& history) {
  if (search.evaluation == EvaluationKind::kGame) {
    writeGameHistory(out, search, history);
    return;
  }
  std::vector<std::string> columns = {"evaluation"};
  for (const SweptParameter& p : search.parameters) columns.push_back(p.name);
  for (const char* name : {"objective", "mean_position_error_m", "max_position_error_m", "mean_velocity_error_mps",
                           "max_torque_over_limit_Nm", "max_joint_limit_violation_rad", "unsuccessful",
                           "wall_time_s"}) {
    columns.emplace_back(name);
  }
  AtomicFile file = out.open("history.csv");
  CsvWriter csv(file, columns);
  for (std::size_t i = 0; i < history.size(); ++i) {
    const HistoryRow& row = history[i];
    csv.add(static_cast<std::int64_t>(i + 1));
    for (const double v : row.values) csv.add(v);
    csv.add(row.stats.objective).add(row.stats.mean_position_error_m).add(row.stats.max_position_error_m);
    csv.add(row.stats.mean_velocity_error_mps).add(row.stats.max_torque_over_limit_Nm);
    csv.add(row.stats.max_joint_limit_violation_rad).add(static_cast<std::int64_t>(row.stats.unsuccessful));
    csv.add(row.wall_time_s);
    csv.endRow();
  }
  file.commit();
}

void writeProgressPlot(const OutputDirectory& out, const ResolvedTune& run, const std::vector<HistoryRow>& history,
                       spdlog::logger& log) {
  PlotData data({"evaluation", "objective", "best_so_far"});
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < history.size(); ++i) {
    best = std::min(best, history[i].stats.objective);
    data.addRow({static_cast<double>(i + 1), history[i].stats.objective, best});
  }
  PngPlot plot;
  plot.name = "tune";
  plot.width_px = 1200;
  plot.height_px = 600;
  plot.commands = fmt::format(R"gp(# Columns of tune.dat: 1 objective evaluation, 2 its objective (tune_config.hpp), 3 the best so far.
set title {}
set grid
set logscale y
set xlabel "objective evaluation"
set ylabel "objective (mean over the training runs)"
set key top right
plot data_file using 1:2 with points pt 7 ps 0.8 lc rgb "gray40" title "evaluation", \
     '' using 1:3 with steps lw 2 lc rgb "red" title "best so far"
)gp",
                              gnuplotString(fmt::format("doggy tune: {} over {} parameters",
                                                        toString(run.config.algorithm),
                                                        run.config.search.parameters.size())));
  const std::string messages = renderPlot(out, plot, data);
  if (!messages.empty()) log.warn("tune: gnuplot: {}", distinctLines(messages));
}

std::string figureOr(double value, const char* format, double scale = 1.0) {
  return std::isfinite(value) ? fmt::format(fmt::runtime(format), value * scale) : std::string("n/a");
}

/// Which tasks or throws the tuning trains on and is judged on, for the report.
std::string trainingLine(const ResolvedTune& run) {
  const SweepConfig& s = run.config.search;
  if (run.game()) {
    return fmt::format("- training throws: {} of seed {}; held-out: {} of seed {}; {} scene; plants: {}; solvers: {}\n\n",
                       s.game.throws, s.game.seed, s.game.throws, *s.game.held_out_seed, s.game.scene,
                       fmt::join(s.plants, ", "), fmt::join(s.solvers, ", "));
  }
  std::string training, held;
  for (const SweepTaskSet& t : s.task_sets) training += (training.empty() ? "" : ", ") + t.name;
  for (const SweepTaskSet& t : run.config.held_out) held += (held.empty() ? "" : ", ") + t.name;
  return fmt::format("- training task sets: {}; held-out: {}; plants: {}; solvers: {}\n\n", training, held,
                     fmt::join(s.plants, ", "), fmt::join(s.solvers, ", "));
}

/// The figures table: the start and the tuned weights on the training and the held-out runs.
std::string figuresTable(const ResolvedTune& run, const std::array<const PointStats*, 4>& rows) {
  const char* const weights[4] = {"start", "tuned", "start", "tuned"};
  const char* const sets[4] = {"training", "training", "held-out", "held-out"};
  std::string md;
  if (run.game()) {
    md = "\n| weights | throws | objective | hit rate | within 0.5 m | median landing error (m) | divergences | "
         "solve p99 (ms) |\n|---|---|---|---|---|---|---|---|\n";
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const nlohmann::ordered_json& g = rows[i]->game;
      const auto number = [&g](const char* key) { return g[key].is_number() ? g[key].get<double>() : kNan; };
      md += fmt::format("| {} | {} | {} | {} | {} | {} | {} | {} |\n", weights[i], sets[i],
                        figureOr(rows[i]->objective, "{:.4g}"), figureOr(number("hit_rate"), "{:.3f}"),
                        figureOr(number("landing_within_0_5m_rate"), "{:.3f}"),
                        figureOr(number("median_landing_error_m"), "{:.3f}"), figureOr(number("divergences"), "{:.0f}"),
                        figureOr(number("solve_time_p99_s"), "{:.2f}", 1e3));
    }
    return md;
  }
  md = "\n| weights | task sets | objective | mean \\|Δp\\| (mm) | max \\|Δp\\| (mm) | mean \\|Δv\\| (m/s) | "
       "torque over τ_lim (N m) | joint-limit violation (rad) | unsuccessful |\n|---|---|---|---|---|---|---|---|---|\n";
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const PointStats& st = *rows[i];
    md += fmt::format("| {} | {} | {} | {} | {} | {} | {} | {} | {}/{} |\n", weights[i], sets[i],
                      figureOr(st.objective, "{:.4g}"), figureOr(st.mean_position_error_m, "{:.3f}", 1e3),
                      figureOr(st.max_position_error_m, "{:.3f}", 1e3), figureOr(st.mean_velocity_error_mps, "{:.4f}"),
                      figureOr(st.max_torque_over_limit_Nm, "{:.3g}"), figureOr(st.max_joint_limit_violation_rad, "{:.3g}"),
                      st.unsuccessful, st.evaluations);
  }
  return md;
}

std::string reportMarkdown(const ResolvedTune& run, const Search& search, const std::vector<double>& tuned_values,
                           const PointStats& start_training, const PointStats& start_held, const PointStats& tuned_held,
                           const std::string& nlopt_result) {
  const SweepConfig& s = run.config.search;
  std::string md = "# doggy tune\n\n";
  md += fmt::format("- algorithm: {} ({}), {} of at most {} objective evaluations, seed {}\n",
                    toString(run.config.algorithm), nlopt_result, search.history.size(), run.config.max_evaluations,
                    run.config.seed);
  md += trainingLine(run);
  md += "| parameter | range | scale | start | tuned |\n|---|---|---|---|---|\n";
  for (std::size_t i = 0; i < s.parameters.size(); ++i) {
    const SweptParameter& p = s.parameters[i];
    md += fmt::format("| {} | [{:.4g}, {:.4g}] | {} | {:.4g} | {:.4g} |\n", p.name, (*p.range)[0], (*p.range)[1],
                      p.log_scale ? "log" : "linear", sweptRealValue(s.base_config, p.name), tuned_values[i]);
  }
  md += figuresTable(run, {&start_training, &search.history[search.best].stats, &start_held, &tuned_held});
  md += fmt::format("\nOn the held-out {} the tuned weights' objective is {} of the start's ({}).\n",
                    run.game() ? "throws" : "task sets", figureOr(tuned_held.objective / start_held.objective, "{:.3f}"),
                    tuned_held.objective < start_held.objective ? "better" : "not better");
  md += "\n`weights.yaml` is the tuned batting config: `doggy bat --config weights.yaml`. The search: tune.png, "
        "history.csv.\n";
  return md;
}

/// How NLopt's search ended: its result's name, and a failure message ("" when it did not fail).
struct SearchOutcome {
  std::string nlopt_result;
  std::string failure;
};

/// NLopt over the unit cube of the swept parameters from `u` (the batting config's weights);
/// every evaluation lands in search.history.
SearchOutcome runSearch(const ResolvedTune& run, Search& search, std::vector<double> u) {
  const auto dimensions = static_cast<unsigned>(u.size());
  nlopt::opt optimizer(nloptAlgorithm(run.config.algorithm), dimensions);
  optimizer.set_lower_bounds(std::vector<double>(dimensions, 0.0));
  optimizer.set_upper_bounds(std::vector<double>(dimensions, 1.0));
  optimizer.set_maxeval(run.config.max_evaluations);
  optimizer.set_xtol_abs(kUnitTolerance);
  if (run.config.algorithm == TuneAlgorithm::kGlobal) {
    nlopt::srand(run.config.seed);
  } else {
    optimizer.set_initial_step(kInitialStep);
  }
  optimizer.set_min_objective(&Search::objective, &search);
  SearchOutcome outcome;
  try {
    double value = 0.0;
    outcome.nlopt_result = nloptResultName(optimizer.optimize(u, value));
  } catch (const nlopt::roundoff_limited&) {
    outcome.nlopt_result = "roundoff limited";  // the best point so far stands
  } catch (const std::exception& error) {
    outcome.nlopt_result = "failure";
    outcome.failure = fmt::format("NLopt failed: {}", error.what());
  }
  return outcome;
}

/// The start and the tuned weights on the training and the held-out runs.
struct TuneFigures {
  PointStats start_training;
  PointStats start_held;
  PointStats tuned_held;
};

Summary tuneSummary(const ResolvedTune& run, const Search& search, const SearchOutcome& outcome,
                    const TuneFigures& figures, Clock::time_point started) {
  const SweepConfig& s = run.config.search;
  const HistoryRow& best = search.history[search.best];
  Summary summary;
  summary["command"] = "tune";
  summary["doggy_version"] = std::string(doggyVersion());
  summary["status"] = outcome.failure.empty() ? "ok" : "failure";
  summary["message"] = outcome.failure;
  summary["algorithm"] = toString(run.config.algorithm);
  summary["max_evaluations"] = run.config.max_evaluations;
  summary["evaluations"] = search.history.size();
  summary["nlopt_result"] = outcome.nlopt_result;
  summary["seed"] = run.config.seed;
  summary["evaluation"] = toString(s.evaluation);
  if (run.game()) {
    const TuneGameObjectiveWeights& w = run.config.game_objective;
    summary["objective"] = {{"miss_rate_scale", w.miss_rate_scale},
                            {"landing_scale_m", w.landing_scale_m},
                            {"divergence_penalty", w.divergence_penalty},
                            {"no_landing_error_m", w.no_landing_error_m}};
    summary["game"] = {{"throws", s.game.throws}, {"seed", s.game.seed}, {"held_out_seed", *s.game.held_out_seed},
                       {"scene", s.game.scene}};
  } else {
    const TuneObjectiveWeights& w = run.config.objective;
    summary["objective"] = {{"position_scale_m", w.position_scale_m},
                            {"velocity_scale_mps", w.velocity_scale_mps},
                            {"torque_penalty_per_Nm", w.torque_penalty_per_Nm},
                            {"joint_penalty_per_rad", w.joint_penalty_per_rad},
                            {"miss_position_m", w.miss_position_m},
                            {"miss_velocity_mps", w.miss_velocity_mps}};
  }
  nlohmann::ordered_json parameters;
  for (std::size_t i = 0; i < s.parameters.size(); ++i) {
    const SweptParameter& p = s.parameters[i];
    parameters[p.name] = {{"low", (*p.range)[0]},
                          {"high", (*p.range)[1]},
                          {"scale", p.log_scale ? "log" : "linear"},
                          {"start", sweptRealValue(s.base_config, p.name)},
                          {"tuned", best.values[i]}};
  }
  summary["parameters"] = parameters;
  summary["training"] = {{"start", statsJson(figures.start_training)}, {"tuned", statsJson(best.stats)}};
  summary["held_out"] = {{"start", statsJson(figures.start_held)}, {"tuned", statsJson(figures.tuned_held)}};
  summary["held_out_improvement"] = figures.start_held.objective / figures.tuned_held.objective;
  summary["wall_time_s"] = secondsSince(started);
  return summary;
}

/// Every file doggy tune can write: the output set.
std::vector<std::string> tuneOutputs() {
  std::vector<std::string> names = {"weights.yaml", "history.csv", "report.md", "summary.json"};
  for (std::string& name : plotFileNames("tune")) names.push_back(std::move(name));
  return names;
}

/// No point evaluated: summary.json alone says why.
int writeSearchFailure(const ResolvedTune& run, const std::string& failure, spdlog::logger& log) {
  log.error("tune: {}", failure);
  Summary summary;
  summary["command"] = "tune";
  summary["doggy_version"] = std::string(doggyVersion());
  summary["status"] = "failure";
  summary["message"] = failure;
  OutputDirectory out = OutputDirectory::create(run.out_dir, tuneOutputs());
  writeSummary(out, summary);
  out.commit();  // no weights.yaml of an earlier tuning stays beside it
  return kExitFailure;
}

int tune(const ResolvedTune& run, spdlog::logger& log) {
  const Clock::time_point started = Clock::now();
  const SweepConfig& s = run.config.search;
  const std::size_t dimensions = s.parameters.size();
  log.info("tune: {} over {} parameters, at most {} evaluations of {} {} each ({} jobs); held-out: {} {}",
           toString(run.config.algorithm), dimensions, run.config.max_evaluations, run.training_runs,
           run.game() ? fmt::format("games of {} throws", s.game.throws) : std::string("runs"), run.jobs,
           run.held_out_runs, run.game() ? "games of other throws" : "runs");

  const SweepPoint& start = run.start;
  TuneFigures figures;
  figures.start_training = measure(run, start, false);
  log.info("tune: the start (the batting config's weights): objective {:.4g} on the training runs",
           figures.start_training.objective);

  std::vector<double> u(dimensions);
  for (std::size_t i = 0; i < dimensions; ++i) u[i] = unitCoordinateOf(s.parameters[i], sweptRealValue(s.base_config, s.parameters[i].name));
  Search search;
  search.run = &run;
  search.log = &log;
  search.started = Clock::now();
  const SearchOutcome outcome = runSearch(run, search, std::move(u));
  if (search.history.empty()) {
    return writeSearchFailure(run, outcome.failure.empty() ? "NLopt evaluated no point" : outcome.failure, log);
  }

  const HistoryRow& best = search.history[search.best];
  std::vector<nlohmann::json> tuned_json;
  for (const double v : best.values) tuned_json.emplace_back(v);
  const SweepPoint tuned = sweepPointOf(s, tuned_json);
  log.info("tune: best of {} evaluations: objective {:.4g} (evaluation {}); judging start and tuned weights on the "
           "held-out tasks or throws",
           search.history.size(), best.stats.objective, search.best + 1);
  figures.start_held = measure(run, start, true);
  figures.tuned_held = measure(run, tuned, true);

  OutputDirectory out = OutputDirectory::create(run.out_dir, tuneOutputs());
  out.writeFile("weights.yaml", problems::formatBattingConfig(tuned.config));
  writeHistory(out, s, search.history);
  writeProgressPlot(out, run, search.history, log);
  out.writeFile("report.md", reportMarkdown(run, search, best.values, figures.start_training, figures.start_held,
                                            figures.tuned_held, outcome.nlopt_result));
  writeSummary(out, tuneSummary(run, search, outcome, figures, started));
  out.commit();
  log.info("tune: held-out objective {:.4g} with the start, {:.4g} tuned ({:.2f}x); wrote {} (weights.yaml, "
           "history.csv, summary.json, report.md, tune.png) in {}",
           figures.start_held.objective, figures.tuned_held.objective,
           figures.start_held.objective / figures.tuned_held.objective, run.out_dir.string(),
           durationText(secondsSince(started)));
  return outcome.failure.empty() ? kExitOk : kExitFailure;
}

int runTune(const TuneOptions& options, const CommandStreams& streams) {
  return runCommand<robot::ParameterError, TuneConfigError, SweepConfigError, ball::BallFileError, UsageError, PlotError>(
      "tune", streams, [&options] { return resolveTune(options); },
      [&](const ResolvedTune& run) {
        const std::shared_ptr<spdlog::logger> log = makeCommandLogger("tune", streams.err);
        return tune(run, *log);
      });
}

}  // namespace

Subcommand addTuneCommand(CLI::App& parent) {
  CLI::App* command = parent.add_subcommand(
      "tune",
      "Tune cost weights and barrier parameters with NLopt (BOBYQA, COBYLA, Nelder-Mead or a global search; "
      "docs/tuning.md): minimise the closed-loop hit error plus penalties on torque and joint-limit violations over "
      "the tune file's training task sets (or with evaluation: game the game's misses and landing error over its "
      "throws), then judge the tuned weights against the start on its held-out task sets (or throws); writes weights.yaml (a batting config for every --config), history.csv, summary.json, report.md and "
      "tune.png into --out.");
  auto options = std::make_shared<TuneOptions>();
  addCommonOptions(*command, options->common, "doggy-out/tune");
  command->add_option("--config", options->config_file, "the tune file (YAML, docs/tuning.md); required")
      ->type_name("FILE");
  command
      ->add_option("--jobs", options->jobs,
                   fmt::format("runs of one objective evaluation in parallel, in [0, {}]; 0: one per core; the "
                               "result does not depend on it; default: 0",
                               kMaxJobs))
      ->type_name("N");
  command->footer(
      "Exit status: 0 the search ran (summary.json and report.md say whether the tuned weights beat the start on "
      "the held-out tasks); 1 NLopt failed or an output could not be written; 2 bad option, tune file or parameter "
      "file, an --out that cannot be written, or gnuplot missing (nothing written). See "
      "experiments/command_line/tune_command.hpp for the files and keys.");
  return Subcommand{command, [options](const CommandStreams& streams) { return runTune(*options, streams); }};
}

}  // namespace doggy::experiments
