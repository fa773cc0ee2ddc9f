#include "play_command.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <spdlog/spdlog.h>

#include "bench_run.hpp"
#include "camera_calibration_options.hpp"
#include "command_support.hpp"
#include "doggy/ball/ball_parameters.hpp"
#include "doggy/ball/throws.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "doggy/solvers/solver_registry.hpp"
#include "evaluation_pool.hpp"
#include "game_outputs.hpp"
#include "game_run.hpp"
#include "game_throw.hpp"
#include "game_video.hpp"
#include "json_summary.hpp"
#include "logging.hpp"
#include "output_directory.hpp"
#include "plant_variant.hpp"
#include "plot.hpp"
#include "version.hpp"

namespace doggy::experiments {
namespace {

namespace fs = std::filesystem;
constexpr int kMaxThrows = 1000000;
constexpr double kMaxLatency_s = 0.2;
constexpr double kProgressInterval_s = 10.0;

struct ResolvedPlay {
  GameModels models;
  GameSettings settings;
  std::vector<std::string> solvers;  ///< in the order given; settings.loop.solver is the first
  fs::path ball_file, config_file;
  std::vector<ball::Throw> throws;
  int threads = 1;
};

void checkOptions(const PlayOptions& options) {
  if (options.throws < 1 || options.throws > kMaxThrows) {
    throw UsageError(fmt::format("--throws: must be in [1, {}], got {}", kMaxThrows, options.throws));
  }
  if (!(options.camera_latency_s >= 0.0 && options.camera_latency_s <= kMaxLatency_s)) {
    throw UsageError(fmt::format("--camera-latency-s: must be in [0, {}] s, got {}", kMaxLatency_s,
                                 options.camera_latency_s));
  }
  if (options.freeze_at_s && !(*options.freeze_at_s > 0.0 && *options.freeze_at_s <= 2.0)) {
    throw UsageError(fmt::format("--freeze-at: must be in (0, 2] s, got {}", *options.freeze_at_s));
  }
  if (options.sigma_px && !(*options.sigma_px > 0.0 && *options.sigma_px <= 10.0)) {
    throw UsageError(fmt::format("--sigma-px: must be in (0, 10], got {}", *options.sigma_px));
  }
  if (options.occlusion && !(*options.occlusion >= 0.0 && *options.occlusion < 1.0)) {
    throw UsageError(fmt::format("--occlusion: must be in [0, 1), got {}", *options.occlusion));
  }
  if (!(options.max_hit_sigma_m > 0.0 && options.max_hit_sigma_m <= 1.0)) {
    throw UsageError(fmt::format("--max-hit-sigma-m: must be in (0, 1], got {}", options.max_hit_sigma_m));
  }
  if (!(options.min_update_lead_s >= 0.0 && options.min_update_lead_s <= 1.0)) {
    throw UsageError(fmt::format("--min-update-lead-s: must be in [0, 1], got {}", options.min_update_lead_s));
  }
  if (options.threads < 0 || options.threads > 256) {
    throw UsageError(fmt::format("--threads: must be in [0, 256], got {}", options.threads));
  }
  if (std::string problem = OutputDirectory::problemWith(options.common.out_dir); !problem.empty()) {
    throw UsageError(problem);
  }
  if (options.video) {
    if (std::string problem = gameVideoNameProblem(*options.video); !problem.empty()) throw UsageError("--video: " + problem);
  }
}

/// --solvers "a,b,c" (or --solver alone): registered names, each once.
std::vector<std::string> parseSolvers(const PlayOptions& options) {
  if (options.solvers.empty()) return {options.solver};
  std::vector<std::string> names;
  std::size_t start = 0;
  while (start <= options.solvers.size()) {
    const std::size_t comma = std::min(options.solvers.find(',', start), options.solvers.size());
    const std::string name = options.solvers.substr(start, comma - start);
    if (solvers::findSolver(name) == nullptr) {
      throw UsageError(fmt::format("--solvers: unknown solver '{}' (known: {})", name,
                                   fmt::join(solvers::registeredSolverNames(), ", ")));
    }
    if (std::find(names.begin(), names.end(), name) != names.end()) {
      throw UsageError(fmt::format("--solvers: '{}' twice", name));
    }
    names.push_back(name);
    start = comma + 1;
  }
  return names;
}

GameSettings gameSettings(const PlayOptions& options) {
  GameSettings settings;
  settings.loop.solver = options.solver;
  settings.loop.plant = plantVariantOptions(options.plant, options.seed);
  settings.loop.firmware = options.firmware == "sil" ? FirmwareLoop::kSil : FirmwareLoop::kIdeal;
  settings.perception = options.perception == "images" ? GamePerception::kImages : GamePerception::kModel;
  settings.model = measuredCandidateModel(options.scene == "clutter" ? perception::SyntheticScene::kClutter
                                                                     : perception::SyntheticScene::kPlain);
  settings.model.centroid_sigma_px = options.sigma_px.value_or(settings.model.centroid_sigma_px);
  settings.model.occlusion_probability = options.occlusion.value_or(settings.model.occlusion_probability);
  settings.camera_latency_s = options.camera_latency_s;
  settings.freeze_at_s = options.freeze_at_s;
  settings.max_hit_sigma_m = options.max_hit_sigma_m;
  settings.min_update_lead_s = options.min_update_lead_s;
  return settings;
}

ResolvedPlay resolvePlay(const PlayOptions& options) {
  checkOptions(options);
  ResolvedPlay run;
  run.models.robot = loadCommonParameters(options.common);
  requireRig(run.models.robot, options.common.params_file, "play");
  run.ball_file = options.ball_file.empty() ? ball::defaultBallFile() : options.ball_file;
  run.models.ball = ball::loadBallParameters(run.ball_file);
  run.config_file = options.config_file.empty() ? problems::defaultBattingConfigFile() : options.config_file;
  run.models.batting = problems::loadBattingConfig(run.config_file);
  run.solvers = parseSolvers(options);
  if (options.video && run.solvers.size() > 1) throw UsageError("--video: with one solver only (not with --solvers)");
  run.settings = withSolver(gameSettings(options), run.solvers.front(),
                                   1.0 / run.models.robot.cameras->frame_rate_Hz);
  try {
    const GameThrowRunner probe(run.models, run.settings);
  } catch (const std::invalid_argument& error) {
    throw UsageError(fmt::format("{}: horizon_s: {}", run.config_file.string(), error.what()));
  }
  requireGnuplot();
  try {
    run.throws = gameThrows(run.models, options.throws, options.seed);
  } catch (const ball::ThrowError& error) {
    throw UsageError(fmt::format("{}: {}", run.ball_file.string(), error.what()));
  }
  const int cores = static_cast<int>(std::max(1U, std::thread::hardware_concurrency()));
  run.threads = std::min(options.threads == 0 ? cores : options.threads, options.throws);
  return run;
}

std::vector<std::string> playOutputNames() {
  std::vector<std::string> names = {"throws.csv", "solvers.csv", "summary.json"};
  for (const char* plot : {"hit_map", "landing", "prediction_error"}) {
    for (std::string& name : plotFileNames(plot)) names.push_back(std::move(name));
  }
  return names;
}

std::vector<ThrowOutcome> playThrows(const PlayOptions& options, const ResolvedPlay& run,
                                     const GameSettings& settings, GameVideo* video, spdlog::logger& log) {
  const GameThrowRunner runner(run.models, settings);
  const Clock::time_point started = Clock::now();
  Clock::time_point last_report = started;
  GameHooks hooks;
  if (video != nullptr) {
    hooks.recorder = [video](int index) -> std::unique_ptr<GameRecorder> { return video->recorder(index); };
    // The video takes the throws in throw order, each as soon as the ones before it are in.
    hooks.finished = [video](std::size_t index) { video->finished(static_cast<int>(index)); };
  }
  hooks.progress = [&](std::size_t done, std::size_t total, int hits) {
    if (secondsSince(last_report) < kProgressInterval_s || done == total) return;
    const double rate = static_cast<double>(done) / secondsSince(started);
    log.info("play: [{}/{}] {} hits, {:.1f} throws/min, ETA {}", done, total, hits, 60.0 * rate,
             durationText(static_cast<double>(total - done) / rate));
    last_report = Clock::now();
  };
  return playGame(runner, run.throws, options.seed, static_cast<std::size_t>(run.threads),
                  runsOneAtATime(settings.loop.solver), hooks);
}

Summary playSummary(const PlayOptions& options, const ResolvedPlay& run, const std::vector<ThrowOutcome>& outcomes,
                    double wall_s) {
  Summary summary;
  summary["command"] = "play";
  summary["version"] = doggyVersion();
  summary["params"] = options.common.params_file.string();
  summary["ball_file"] = run.ball_file.string();
  summary["config"] = run.config_file.string();
  summary["seed"] = options.seed;
  summary["solver"] = run.solvers.front();
  summary["plant"] = options.plant;
  summary["firmware"] = options.firmware;
  summary["perception"] = options.perception;
  summary["scene"] = options.scene;
  summary["sigma_px"] = run.settings.model.centroid_sigma_px;
  summary["occlusion"] = run.settings.model.occlusion_probability;
  summary["camera_latency_s"] = options.camera_latency_s;
  summary["freeze_at_s"] = options.freeze_at_s ? nlohmann::ordered_json(*options.freeze_at_s) : nlohmann::ordered_json(nullptr);
  const nlohmann::ordered_json figures = gameFigures(outcomes, 1.0 / run.models.robot.cameras->frame_rate_Hz);
  for (auto it = figures.begin(); it != figures.end(); ++it) summary[it.key()] = it.value();
  summary["perception_measured"] = perceptionMeasured(outcomes, run.settings.perception == GamePerception::kImages);
  summary["threads"] = run.threads;
  summary["wall_time_s"] = wall_s;
  summary["throws_per_minute"] = wall_s > 0.0 ? 60.0 * static_cast<double>(outcomes.size()) / wall_s : 0.0;
  summary["status"] = "ok";
  return summary;
}

void renderIfAny(const OutputDirectory& out, const PngPlot& plot, const PlotData& data, spdlog::logger& log) {
  if (data.rows() == 0) {
    log.info("play: no data for {}.png (no hit or no prediction), not drawn", plot.name);
    return;
  }
  if (const std::string messages = renderPlot(out, plot, data); !messages.empty()) {
    log.warn("play: gnuplot: {}", distinctLines(messages));
  }
}

int play(const PlayOptions& options, const ResolvedPlay& run, spdlog::logger& log, Clock::time_point started) {
  log.info("play: {} throws, solver {}, {} plant, firmware {}, {} perception ({} scene), {} threads", options.throws,
           fmt::join(run.solvers, ", "), options.plant, options.firmware, options.perception, options.scene, run.threads);
  std::vector<std::string> output_names = playOutputNames();
  if (options.video) output_names.push_back(*options.video);
  OutputDirectory out = OutputDirectory::create(options.common.out_dir, output_names);
  std::optional<GameVideo> video;
  if (options.video) {
    video.emplace(out.stage(*options.video), *options.video, gameVideoSetup(run.models, run.settings, options.seed),
                  options.throws);
  }
  // The same throws with every solver; the first one's game is the video's, the plots' and the
  // summary's top level.
  std::vector<std::vector<ThrowOutcome>> games;
  nlohmann::ordered_json per_solver = nlohmann::ordered_json::array();
  AtomicFile solvers_file = out.open("solvers.csv");
  CsvWriter solvers_csv(solvers_file, solverTableColumns());
  const double camera_period_s = 1.0 / run.models.robot.cameras->frame_rate_Hz;
  for (const std::string& solver : run.solvers) {
    const GameSettings settings = withSolver(run.settings, solver, camera_period_s);
    if (run.solvers.size() > 1) log.info("play: solver {}", solver);
    const Clock::time_point solver_started = Clock::now();
    games.push_back(playThrows(options, run, settings, games.empty() && video ? &*video : nullptr, log));
    const double solver_s = secondsSince(solver_started);
    nlohmann::ordered_json figures = gameFigures(games.back(), camera_period_s);
    writeSolverRow(solvers_csv, solver, settings.loop.solver_overrides.deadline_s, games.back(), figures, solver_s);
    nlohmann::ordered_json row = {{"solver", solver}};
    row["deadline_s"] = settings.loop.solver_overrides.deadline_s ? nlohmann::ordered_json(*settings.loop.solver_overrides.deadline_s)
                                                                   : nlohmann::ordered_json(nullptr);
    for (auto it = figures.begin(); it != figures.end(); ++it) row[it.key()] = it.value();
    row["wall_time_s"] = solver_s;
    per_solver.push_back(std::move(row));
  }
  solvers_file.commit();
  const std::vector<ThrowOutcome>& outcomes = games.front();
  if (video) {
    video->close();
    log.info("play: {}: {} frames of {}x{} px", *options.video, video->frames(), video->size().width,
             video->size().height);
  }
  AtomicFile throws_file = out.open("throws.csv");
  CsvWriter csv(throws_file, gameThrowColumns());
  for (const std::vector<ThrowOutcome>& game : games) {
    for (const ThrowOutcome& outcome : game) writeGameThrowRow(csv, outcome);
  }
  throws_file.commit();
  const std::string title =
      fmt::format("doggy play: {} throws, {}, seed {}", options.throws, run.solvers.front(), options.seed);
  renderIfAny(out, hitMapPlot(title), hitMapData(outcomes), log);
  renderIfAny(out, landingPlot(title), landingData(outcomes), log);
  renderIfAny(out, gamePredictionErrorPlot(title), gamePredictionErrorData(outcomes), log);
  Summary summary = playSummary(options, run, outcomes, secondsSince(started));
  summary["solvers"] = std::move(per_solver);
  if (video) {
    summary["video"] = *options.video;
    summary["video_frames"] = video->frames();
  }
  writeSummary(out, summary);
  out.commit();
  log.info("play: {} throws, {} reachable, hit rate {:.3f}, {:.3f} of hits within 0.5 m, {} divergences; wrote {} in {}",
           options.throws, summary["reachable_throws"].get<int>(), summary["hit_rate"].get<double>(),
           summary["landing_within_0_5m_rate"].get<double>(), summary["divergences"].get<int>(), out.path().string(),
           durationText(secondsSince(started)));
  return kExitOk;
}

}  // namespace

int runPlay(const PlayOptions& options, const CommandStreams& streams) {
  const Clock::time_point started = Clock::now();
  return runCommand<robot::ParameterError, ball::BallFileError, problems::ConfigError, UsageError, PlotError>(
      "play", streams, [&options] { return resolvePlay(options); },
      [&](const ResolvedPlay& run) {
        const std::shared_ptr<spdlog::logger> log = makeCommandLogger("play", streams.err);
        return play(options, run, *log, started);
      });
}

Subcommand addPlayCommand(CLI::App& parent) {
  CLI::App* command = parent.add_subcommand(
      "play",
      "Play the ball game in closed loop (thesis ch. 6): throws from the throw generator, seen by the stereo "
      "camera on the moving yaw body, tracked, predicted and planned into a batting task at every camera frame, "
      "hit by the MPC on the plant, the contact and the rebound simulated; write throws.csv, summary.json, "
      "hit_map.png, landing.png and prediction_error.png (and, with --video, the game's video).");
  auto options = std::make_shared<PlayOptions>();
  addCommonOptions(*command, options->common, "doggy-out/play");
  command->add_option("--seed", options->seed, "seed of the throws, camera phases and candidate noise; default: 1")
      ->type_name("N")
      ->check(nonNegativeInteger());
  command->add_option("--throws", options->throws, fmt::format("number of throws, in [1, {}]; default: 100", kMaxThrows))
      ->type_name("N");
  addChoiceOption(*command, "--solver", options->solver, solvers::registeredSolverNames(),
                  "solver of the MPC: " + solvers::solverHelpText() + "; default: tloc");
  command
      ->add_option("--solvers", options->solvers,
                   "play the same throws with each of these solvers (comma-separated; a solver that is not real time "
                   "but has a deadline, ipopt and nlopt, solves within the 20 ms camera period) and compare them in "
                   "solvers.csv; default: --solver alone")
      ->type_name("A,B,...")
      ->excludes("--solver");
  addChoiceOption(*command, "--scene", options->scene, {"plain", "clutter"},
                  "plain: the ball alone; clutter: leaves, the thrower's head and static round objects (default: "
                  "plain)");
  addChoiceOption(*command, "--perception", options->perception, {"images", "model"},
                  "images: every frame rendered with the moving cameras (--scene) and processed by the image "
                  "detector; model: the candidate model measured on those images (the true ball and clutter projected "
                  "into the moving cameras with centroid noise and misses, then triangulated), for campaigns of "
                  "thousands of throws, several times faster (default: images)");
  addChoiceOption(*command, "--plant", options->plant, plantVariantNames(),
                  "simulated plant: nominal, bearing, coriolis, bearing+coriolis (as doggy bat); default: nominal");
  addChoiceOption(*command, "--firmware", options->firmware, {"ideal", "sil"},
                  "who runs the 250 Hz loop: ideal (the policy on the true state) or sil (the firmware core with its "
                  "Kalman filter and fallback, in this process); default: ideal");
  command
      ->add_option("--camera-latency-s", options->camera_latency_s,
                   fmt::format("exposure middle to the frame's task reaching the controller, s, in [0, {}] (rounded "
                               "up to whole 4 ms samples, at least one); default: 0.02",
                               kMaxLatency_s))
      ->type_name("S")
      ->check(finiteNumber());
  command
      ->add_option_function<double>(
          "--freeze-at", [options](const double& value) { options->freeze_at_s = value; },
          "stop re-planning this long before the hit, s, in (0, 2] (the ablation); default: re-plan at every frame")
      ->type_name("SECONDS")
      ->check(finiteNumber());
  command
      ->add_option_function<double>(
          "--sigma-px", [options](const double& value) { options->sigma_px = value; },
          fmt::format("candidate model: centroid noise per image coordinate, px, in (0, 10]; default: the scene's, "
                      "measured on the images (docs/game.md): {} plain, {} clutter",
                      kMeasuredPlainModel.centroid_sigma_px, kMeasuredClutterModel.centroid_sigma_px))
      ->type_name("PX")
      ->check(finiteNumber());
  command
      ->add_option_function<double>(
          "--occlusion", [options](const double& value) { options->occlusion = value; },
          fmt::format("candidate model: probability that an object is missed in one image in one frame, in [0, 1); "
                      "default: the scene's, measured on the images: {} plain, {} clutter",
                      kMeasuredPlainModel.miss_probability, kMeasuredClutterModel.miss_probability))
      ->type_name("P")
      ->check(finiteNumber());
  command
      ->add_option("--max-hit-sigma-m", options->max_hit_sigma_m,
                   "no task while the predicted hit point's uncertainty (RMS radius) is above this, m; default: 0.05")
      ->type_name("M")
      ->check(finiteNumber());
  command
      ->add_option("--min-update-lead-s", options->min_update_lead_s,
                   "a task replacing the pursued one may come this close to its hit, s (the first task keeps the ball "
                   "file's lead_time_s); default: 0.04")
      ->type_name("S")
      ->check(finiteNumber());
  command->add_option("--threads", options->threads, "throws played at once, in [0, 256]; 0: every core; default: 0")
      ->type_name("N");
  command
      ->add_option_function<std::string>(
          "--video", [options](const std::string& name) { options->video = name; },
          "also write the game's video into --out: a bare file name ending in .mp4 (no folder); per camera frame the "
          "left camera's image with the perception drawn on it beside the robot and the ball in a side and a top "
          "view, the throws in order (docs/game.md); default: no video")
      ->type_name("NAME.mp4");
  addBallOption(*command, options->ball_file);
  addBattingConfigOption(*command, options->config_file, "horizon, cost weights");
  command->footer(
      "The same options give the same throws.csv and figures (but the times).\n"
      "Exit status: 0 success; 1 an output or a plot could not be written; 2 bad option value, a folder that cannot "
      "be written, bad ball file, parameter file (or one without cameras) or batting config (nothing is written).");
  return Subcommand{command, [options](const CommandStreams& streams) { return runPlay(*options, streams); }};
}

}  // namespace doggy::experiments
