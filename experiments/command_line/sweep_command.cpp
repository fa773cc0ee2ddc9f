#include "sweep_command.hpp"

#include <algorithm>
#include <charconv>
#include <exception>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "bench_run.hpp"
#include "camera_calibration_options.hpp"
#include "command_support.hpp"
#include "common_options.hpp"
#include "doggy/robot/parameters.hpp"
#include "doggy/ball/ball_parameters.hpp"
#include "evaluation_pool.hpp"
#include "game_run.hpp"
#include "logging.hpp"
#include "sweep_config.hpp"
#include "sweep_report_command.hpp"
#include "sweep_store.hpp"

namespace doggy::experiments {
namespace {

constexpr int kMaxShards = 1000000;

struct SweepOptions {
  std::filesystem::path config_file;
  std::filesystem::path db_file;
  std::filesystem::path params_file;
  std::string shard = "1/1";
  int jobs = 0;
  double progress_interval_s = 5.0;
};

struct Shard {
  int index = 1;  // K, 1-based
  int count = 1;  // N
};

Shard parseShard(const std::string& text) {
  const std::size_t slash = text.find('/');
  const auto integer = [&text](std::string_view part, int& value) {
    const auto [end, error] = std::from_chars(part.data(), part.data() + part.size(), value);
    return error == std::errc() && end == part.data() + part.size() && !part.empty();
  };
  Shard shard;
  if (slash == std::string::npos || !integer(std::string_view(text).substr(0, slash), shard.index) ||
      !integer(std::string_view(text).substr(slash + 1), shard.count)) {
    throw UsageError(fmt::format("--shard: expected K/N (e.g. 2/8), got '{}'", text));
  }
  if (shard.count < 1 || shard.count > kMaxShards || shard.index < 1 || shard.index > shard.count) {
    throw UsageError(fmt::format("--shard: K/N needs 1 <= K <= N <= {}, got '{}'", kMaxShards, text));
  }
  return shard;
}

/// What identifies the sweep in its database (SweepStore::setMetaOnce).
std::map<std::string, std::string> sweepMeta(const SweepConfig& config, const robot::RobotParameters& parameters,
                                             std::size_t evaluations) {
  return {{"sweep", sweepDescription(config, parameters)},
          {"evaluations", std::to_string(evaluations)},
          {"robot_parameters", robot::formatParameters(parameters)}};
}

/// The first meta name both have with different values, or "".
std::string metaConflict(const std::map<std::string, std::string>& a, const std::map<std::string, std::string>& b) {
  for (const auto& [name, value] : a) {
    const auto other = b.find(name);
    if (other != b.end() && other->second != value) return name;
  }
  return "";
}

void requireParentFolder(const std::filesystem::path& file, const char* option) {
  const std::filesystem::path parent = file.parent_path();
  std::error_code ignored;
  if (!parent.empty() && !std::filesystem::is_directory(parent, ignored)) {
    throw UsageError(fmt::format("{}: the folder {} does not exist", option, parent.string()));
  }
  if (std::filesystem::is_directory(file, ignored)) throw UsageError(fmt::format("{}: {} is a folder", option, file.string()));
}

/// The writer's lock on `file` (SweepStoreLock), held by the caller for the whole run; another
/// writer holding it, or a lock file that cannot be made, is a UsageError (exit 2, nothing
/// written).
SweepStoreLock lockDatabase(const std::filesystem::path& file) {
  try {
    return SweepStoreLock::acquire(file);
  } catch (const SweepStoreBusy& busy) {
    throw UsageError(fmt::format("--db {}", busy.what()));
  } catch (const SweepStoreError& error) {
    throw UsageError(fmt::format("--db: {}", error.what()));
  }
}

/// Whether `file` is there and more than an empty (0-byte) file, which SweepStore takes as a
/// fresh database (what a sweep killed while creating it used to leave).
bool holdsDatabase(const std::filesystem::path& file) {
  std::error_code ignored;
  if (!std::filesystem::exists(file, ignored)) return false;
  return !std::filesystem::is_regular_file(file, ignored) || std::filesystem::file_size(file, ignored) != 0;
}

/// An existing sweep database, opened read-only; a missing or foreign file is a UsageError.
std::unique_ptr<SweepStore> openExisting(const std::filesystem::path& file, const char* what) {
  std::error_code ignored;
  if (!std::filesystem::is_regular_file(file, ignored)) {
    throw UsageError(fmt::format("{}: no database {}", what, file.string()));
  }
  try {
    return std::make_unique<SweepStore>(file, SweepStoreAccess::kReadOnly);
  } catch (const SweepStoreError& error) {
    throw UsageError(fmt::format("{}: not a sweep database: {}", what, error.what()));
  }
}

// --- doggy sweep -----------------------------------------------------------------------------

struct ResolvedSweep {
  robot::RobotParameters parameters;
  SweepConfig config;
  std::vector<SweepPoint> points;
  std::vector<SweepEvaluation> evaluations;
  std::map<std::string, std::string> meta;
  GameModels game_models;               ///< evaluation: game (the batting config is each point's)
  std::vector<ball::Throw> game_throws;  ///< evaluation: game
  Shard shard;
  int jobs = 1;
  std::optional<SweepStoreLock> lock;  // held until the sweep ends
};

/// A game sweep's models and throws, every point's batting config checked by the game's runner.
void prepareGame(ResolvedSweep& run, const std::filesystem::path& params_file) {
  const SweepConfig& config = run.config;
  requireRig(run.parameters, params_file, "sweep");
  run.game_models.robot = run.parameters;
  run.game_models.ball = ball::loadBallParameters(config.game.ball_file);
  try {
    run.game_throws = gameThrows(run.game_models, config.game.throws, config.game.seed);
  } catch (const ball::ThrowError& error) {
    throw SweepConfigError(fmt::format("{}: game: {}: {}", config.file.string(), config.game.ball_file.string(), error.what()));
  }
  for (std::size_t p = 0; p < run.points.size(); ++p) {
    GameModels models = run.game_models;
    models.batting = run.points[p].config;
    try {
      const GameThrowRunner probe(std::move(models), gameEvaluationSettings({}, config.game.scene, run.parameters));
    } catch (const std::invalid_argument& error) {
      throw SweepConfigError(fmt::format("{}: point {} ({}): the game refuses it: {}", config.file.string(), p + 1,
                                         run.points[p].values.dump(), error.what()));
    }
  }
}

/// One game evaluation: the point's batting config plays the sweep's throws on one thread.
SweepRow runGameEvaluation(const ResolvedSweep& run, const SweepEvaluation& e) {
  const Clock::time_point started = Clock::now();
  GameModels models = run.game_models;
  models.batting = run.points[e.point].config;
  const GameSettings settings =
      gameEvaluationSettings(evaluationSettings(run.config, run.points[e.point], e), run.config.game.scene, run.parameters);
  const nlohmann::ordered_json figures = playGameFigures(models, settings, run.game_throws, run.config.game.seed, 1);
  const std::string status = figures.value("divergences", 0) > 0 ? "diverged" : "ok";
  return SweepRow{e.key, e.settings_json, figures.dump(), status, secondsSince(started), {}};
}

ResolvedSweep resolveSweep(const SweepOptions& options) {
  if (options.config_file.empty()) throw UsageError("--config: required (the sweep config file)");
  if (options.db_file.empty()) throw UsageError("--db: required (the results database)");
  if (options.jobs < 0 || options.jobs > kMaxJobs) {
    throw UsageError(fmt::format("--jobs: must be in [0, {}] (0: one per core), got {}", kMaxJobs, options.jobs));
  }
  if (!(options.progress_interval_s >= 0.0)) {
    throw UsageError(fmt::format("--progress-interval: must be a non-negative number of seconds, got {}",
                                 options.progress_interval_s));
  }
  ResolvedSweep run;
  run.shard = parseShard(options.shard);
  requireParentFolder(options.db_file, "--db");
  run.parameters = robot::loadParameters(options.params_file);
  run.config = loadSweepConfig(options.config_file, run.parameters);
  run.points = designPoints(run.config, run.parameters);
  run.evaluations = sweepEvaluations(run.config, run.points, run.parameters);
  if (run.config.evaluation == EvaluationKind::kGame) prepareGame(run, options.params_file);
  run.meta = sweepMeta(run.config, run.parameters, run.evaluations.size());
  run.lock = lockDatabase(options.db_file);
  if (holdsDatabase(options.db_file)) {
    const std::unique_ptr<SweepStore> existing = openExisting(options.db_file, "--db");
    if (const std::string name = metaConflict(run.meta, existing->allMeta()); !name.empty()) {
      throw UsageError(fmt::format("--db: {} belongs to another sweep (its meta '{}' differs from this config's)",
                                   options.db_file.string(), name));
    }
  }
  const int cores = static_cast<int>(std::max(1U, std::thread::hardware_concurrency()));
  run.jobs = options.jobs == 0 ? cores : options.jobs;
  return run;
}

/// The row's status column: "ok", else what went wrong first (the solver's status, the plant's,
/// or a later failed solve).
std::string rowStatus(const BenchRow& row) {
  if (row.success) return "ok";
  if (row.plant_status == "not run") return row.status;
  if (row.plant_status != "ok") return "plant " + row.plant_status;
  return "solver failure";
}

int sweep(const SweepOptions& options, const ResolvedSweep& run, spdlog::logger& log) {
  SweepStore store(options.db_file);
  for (const auto& [name, value] : run.meta) store.setMetaOnce(name, value);
  const std::set<std::string> done_keys = store.keys();
  std::vector<const SweepEvaluation*> pending;
  std::size_t in_shard = 0;
  for (const SweepEvaluation& e : run.evaluations) {
    if (e.index % static_cast<std::size_t>(run.shard.count) != static_cast<std::size_t>(run.shard.index - 1)) continue;
    ++in_shard;
    if (done_keys.count(e.key) == 0) pending.push_back(&e);
  }
  const std::size_t already = in_shard - pending.size();
  const std::size_t threads = std::max<std::size_t>(1, std::min<std::size_t>(static_cast<std::size_t>(run.jobs), pending.size()));
  std::size_t tasks = 0;
  for (const SweepTaskSet& set : run.config.task_sets) tasks += set.tasks.size();
  const std::string per_point = run.config.evaluation == EvaluationKind::kGame
                                    ? fmt::format("a game of {} throws", run.config.game.throws)
                                    : fmt::format("{} tasks", tasks);
  log.info("sweep: {} evaluations ({} points of a {} design x {} x {} plants x {} solvers); shard {}/{}: {}, "
           "{} already in {}, {} to run with {} jobs",
           run.evaluations.size(), run.points.size(), toString(run.config.design), per_point, run.config.plants.size(),
           run.config.solvers.size(), run.shard.index, run.shard.count, in_shard, already, options.db_file.string(),
           pending.size(), threads);

  // Workers compute; the calling thread is the one writer (SQLite connection, progress).
  std::vector<SweepRow> results(pending.size());
  EvaluationJobs jobs;
  jobs.count = pending.size();
  jobs.takesTurns = [&](std::size_t i) { return runsOneAtATime(run.config.solvers[pending[i]->solver]); };
  jobs.run = [&](std::size_t i) {
    const SweepEvaluation& e = *pending[i];
    if (run.config.evaluation == EvaluationKind::kGame) {
      results[i] = runGameEvaluation(run, e);
      return;
    }
    const SweepPoint& point = run.points[e.point];
    const problems::TaskSetEntry& entry = run.config.task_sets[e.task_set].tasks[e.task];
    const ClosedLoopSettings settings = evaluationSettings(run.config, point, e);
    const Clock::time_point started = Clock::now();
    const robot::RobotParameters model_parameters = controllerParameters(run.parameters, settings.model);
    const BenchRow row =
        runBenchEvaluation(run.parameters, model_parameters, point.config, settings, entry, run.config.repeats);
    results[i] = SweepRow{e.key, e.settings_json, benchRowMetrics(row).dump(), rowStatus(row), secondsSince(started), {}};
  };

  const Clock::time_point started = Clock::now();
  Clock::time_point last_report = started;
  std::size_t written = 0;
  std::size_t unsuccessful = 0;
  const auto progress = [&](bool last) {
    const double elapsed_s = secondsSince(started);
    const double rate = elapsed_s > 0.0 ? static_cast<double>(written) / elapsed_s : 0.0;
    const double eta_s = rate > 0.0 ? static_cast<double>(pending.size() - written) / rate : -1.0;
    log.info("sweep: [{}/{}] {:.2f} evaluations/s, {}{}", already + written, in_shard, rate,
             last ? fmt::format("done in {}", durationText(elapsed_s)) : "ETA " + durationText(eta_s),
             unsuccessful > 0 ? fmt::format("; {} unsuccessful", unsuccessful) : std::string());
    last_report = Clock::now();
  };
  runEvaluationPool(jobs, threads, [&](const std::vector<std::size_t>& finished) {
    // Every row finished by now goes into one transaction: one sync for all of them.
    std::vector<SweepRow> rows;
    rows.reserve(finished.size());
    for (const std::size_t i : finished) rows.push_back(std::move(results[i]));
    for (const SweepRow& row : rows) unsuccessful += row.status != "ok" ? 1U : 0U;
    written += rows.size();
    store.insert(std::move(rows));
    if (secondsSince(last_report) >= options.progress_interval_s && written < pending.size()) progress(false);
  });
  progress(true);
  const double elapsed_s = secondsSince(started);
  log.info("sweep: ran {} evaluations in {:.3f} s with {} jobs: {:.3f} evaluations/s; {} holds {} rows", written,
           elapsed_s, threads, elapsed_s > 0.0 ? static_cast<double>(written) / elapsed_s : 0.0,
           options.db_file.string(), store.size());
  return kExitOk;
}

int runSweep(const SweepOptions& options, const CommandStreams& streams) {
  return runCommand<robot::ParameterError, SweepConfigError, ball::BallFileError, UsageError>(
      "sweep", streams, [&options] { return resolveSweep(options); },
      [&](const ResolvedSweep& run) {
        const std::shared_ptr<spdlog::logger> log = makeCommandLogger("sweep", streams.err);
        try {
          return sweep(options, run, *log);
        } catch (const SweepStoreError& error) {
          streams.err << "doggy sweep: " << error.what() << '\n';
          return kExitFailure;
        }
      });
}

// --- doggy sweep merge -----------------------------------------------------------------------

struct MergeOptions {
  std::filesystem::path db_file;
  std::vector<std::filesystem::path> inputs;
};

struct ResolvedMerge {
  std::vector<std::unique_ptr<SweepStore>> inputs;
  std::optional<SweepStoreLock> lock;  // on --db, held until the merge ends
};

ResolvedMerge resolveMerge(const MergeOptions& options) {
  if (options.inputs.empty()) throw UsageError("expected at least one input database");
  requireParentFolder(options.db_file, "--db");
  ResolvedMerge merge;
  std::error_code ignored;
  for (const std::filesystem::path& input : options.inputs) {
    if (std::filesystem::exists(options.db_file, ignored) && std::filesystem::equivalent(input, options.db_file, ignored)) {
      throw UsageError(fmt::format("{}: is the output --db itself", input.string()));
    }
    merge.inputs.push_back(openExisting(input, input.c_str()));
  }
  const std::map<std::string, std::string> meta = merge.inputs.front()->allMeta();
  if (meta.count("sweep") == 0) {
    throw UsageError(fmt::format("{}: not written by doggy sweep (no meta 'sweep')", options.inputs.front().string()));
  }
  for (std::size_t i = 1; i < merge.inputs.size(); ++i) {
    if (merge.inputs[i]->allMeta() != meta) {
      throw UsageError(fmt::format("{} and {} belong to different sweeps (their meta differ)",
                                   options.inputs.front().string(), options.inputs[i].string()));
    }
  }
  merge.lock = lockDatabase(options.db_file);
  if (holdsDatabase(options.db_file)) {
    const std::unique_ptr<SweepStore> existing = openExisting(options.db_file, "--db");
    if (const std::string name = metaConflict(meta, existing->allMeta()); !name.empty()) {
      throw UsageError(fmt::format("--db: {} belongs to another sweep (its meta '{}' differs from the inputs')",
                                   options.db_file.string(), name));
    }
  }
  return merge;
}

int runMerge(const MergeOptions& options, const CommandStreams& streams) {
  return runCommand<UsageError>("sweep merge", streams, [&options] { return resolveMerge(options); },
                                [&](const ResolvedMerge& merge) {
                                  const std::shared_ptr<spdlog::logger> log = makeCommandLogger("sweep", streams.err);
                                  try {
                                    SweepStore out(options.db_file);
                                    for (const std::unique_ptr<SweepStore>& input : merge.inputs) {
                                      const std::size_t added = out.merge(*input);
                                      log->info("sweep merge: {} rows of {} ({} new)", input->size(),
                                               input->path().string(), added);
                                    }
                                    log->info("sweep merge: {} holds {} rows", options.db_file.string(), out.size());
                                    return kExitOk;
                                  } catch (const SweepStoreError& error) {
                                    streams.err << "doggy sweep merge: " << error.what() << '\n';
                                    return kExitFailure;
                                  }
                                });
}

// --- doggy sweep compare ---------------------------------------------------------------------

struct CompareOptions {
  std::filesystem::path first, second;
};

/// The metrics without the wall-clock measurements, as canonical text.
std::string deterministicMetrics(const std::string& metrics_json) {
  nlohmann::json metrics = nlohmann::json::parse(metrics_json);
  for (const std::string& name : wallClockMetricNames()) metrics.erase(name);
  for (const std::string& name : gameWallClockFigureNames()) metrics.erase(name);
  return metrics.dump();
}

int runCompare(const CompareOptions& options, const CommandStreams& streams) {
  using Pair = std::pair<std::unique_ptr<SweepStore>, std::unique_ptr<SweepStore>>;
  return runCommand<UsageError>(
      "sweep compare", streams,
      [&options] { return Pair(openExisting(options.first, "first"), openExisting(options.second, "second")); },
      [&](const Pair& stores) {
        std::map<std::string, SweepRow> a, b;
        for (SweepRow& row : stores.first->rows()) a.emplace(row.key, std::move(row));
        for (SweepRow& row : stores.second->rows()) b.emplace(row.key, std::move(row));
        std::vector<std::string> differences;
        for (const auto& [key, row] : a) {
          const auto other = b.find(key);
          if (other == b.end()) {
            differences.push_back(fmt::format("{} is only in {}", key, options.first.string()));
          } else if (row.settings_json != other->second.settings_json) {
            differences.push_back(fmt::format("{}: the settings differ", key));
          } else if (row.status != other->second.status) {
            differences.push_back(fmt::format("{}: status {} against {}", key, row.status, other->second.status));
          } else if (deterministicMetrics(row.metrics_json) != deterministicMetrics(other->second.metrics_json)) {
            differences.push_back(fmt::format("{}: the metrics differ", key));
          }
        }
        for (const auto& [key, row] : b) {
          if (a.count(key) == 0) differences.push_back(fmt::format("{} is only in {}", key, options.second.string()));
        }
        if (differences.empty()) {
          streams.out << fmt::format("same: {} evaluations, equal settings, status and metrics (wall-clock times "
                                     "aside)\n",
                                     a.size());
          return kExitOk;
        }
        streams.out << fmt::format("different: {} of {} / {} evaluations differ\n", differences.size(), a.size(),
                                   b.size());
        for (std::size_t i = 0; i < std::min<std::size_t>(differences.size(), 10); ++i) {
          streams.out << "  " << differences[i] << '\n';
        }
        return kExitFailure;
      });
}

}  // namespace

Subcommand addSweepCommand(CLI::App& parent) {
  CLI::App* command = parent.add_subcommand(
      "sweep",
      "Run a sweep of cost weights and barrier parameters (grid, random or latin-hypercube design; docs/sweeps.md): "
      "every evaluation is one closed-loop run as doggy bench runs it, or with evaluation: game a game of throws as "
      "doggy play --perception model plays it, written as one row into an SQLite database; a restarted sweep skips the rows it finds. Subcommands: merge (shard databases), compare, report.");
  command->require_subcommand(0, 1);
  auto options = std::make_shared<SweepOptions>();
  command->add_option("--config", options->config_file, "the sweep config file (YAML, docs/sweeps.md); required")
      ->type_name("FILE");
  command
      ->add_option("--db", options->db_file,
                   "the results database (SQLite), created if missing; a database of this sweep is resumed, one of "
                   "another sweep refused; required")
      ->type_name("FILE.sqlite");
  command
      ->add_option("--shard", options->shard,
                   "run only shard K of N: the evaluations whose 0-based index i in the sweep's order has "
                   "i % N == K - 1; 1 <= K <= N; default: 1/1")
      ->type_name("K/N");
  command
      ->add_option("--jobs", options->jobs,
                   fmt::format("worker threads, in [0, {}]; 0: one per core; the rows do not depend on it; default: 0",
                               kMaxJobs))
      ->type_name("N");
  command
      ->add_option("--progress-interval", options->progress_interval_s,
                   "seconds between progress lines (done/total, evaluations/s, ETA) on stderr; 0: every row; "
                   "default: 5")
      ->type_name("SECONDS");
  addParamsOption(*command, options->params_file);
  command->footer(
      "Each row: key (16 hex digits, the FNV-1a hash of the canonical settings JSON), settings (the resolved batting "
      "config, the swept values, the task, plant, solver, iteration count, mode), metrics (every doggy bench metric "
      "plus the RMS and peak commanded torque), status, wall_time_s.\n"
      "One writer per database: a sweep or merge holds an exclusive lock on it (the file FILE.sqlite.lock, with "
      "its process id and start time, removed when it ends); a second one is refused. A database killed while "
      "being created is an empty file, taken as a fresh one.\n"
      "Exit status: 0 every evaluation of the shard is in the database (unsuccessful evaluations are results); 1 the "
      "database could not be written; 2 bad option or sweep config, a database of another sweep, or one in use by "
      "another process (nothing written).");

  CLI::App* merge = command->add_subcommand(
      "merge", "Combine shard databases of one sweep into --db (created if missing); refuses databases of different "
               "sweeps (exit 2, nothing written) and rows of one key that differ (exit 1).");
  auto merge_options = std::make_shared<MergeOptions>();
  merge->add_option("--db", merge_options->db_file, "the merged database")->required()->type_name("OUT.sqlite");
  merge->add_option("inputs", merge_options->inputs, "the shard databases")->required()->type_name("IN.sqlite");
  merge->footer(
      "The inputs are only read (nothing is written beside them); --db is locked as doggy sweep locks it.\n"
      "Exit status: 0 every row of the inputs is in --db; 1 --db could not be written, or a row of an input differs "
      "from the one of its key in --db (nothing of that input added); 2 bad option, a missing input or one that is "
      "not a sweep database, inputs of different sweeps or a --db of another sweep, or --db in use by another "
      "process (nothing written).");

  CLI::App* compare = command->add_subcommand(
      "compare", "Whether two sweep databases hold the same evaluations (keys, settings, status, metrics apart from "
                 "the solve times): exit 0 same, 1 different (the first differences listed), 2 bad database.");
  auto compare_options = std::make_shared<CompareOptions>();
  compare->add_option("first", compare_options->first, "a sweep database")->required()->type_name("A.sqlite");
  compare->add_option("second", compare_options->second, "another sweep database")->required()->type_name("B.sqlite");
  compare->footer(
      "Both databases are only read (nothing is written beside them).\n"
      "Exit status: 0 the same evaluations; 1 different (the first 10 differences listed on stdout); 2 bad option, a "
      "missing file or one that is not a sweep database.");

  const Subcommand report = addSweepReportCommand(*command);

  return Subcommand{command, [=](const CommandStreams& streams) {
                      if (merge->parsed()) return runMerge(*merge_options, streams);
                      if (compare->parsed()) return runCompare(*compare_options, streams);
                      if (report.app->parsed()) return report.run(streams);
                      return runSweep(*options, streams);
                    }};
}

}  // namespace doggy::experiments
