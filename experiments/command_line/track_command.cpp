#include "track_command.hpp"

#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "camera_calibration_options.hpp"
#include "command_support.hpp"
#include "doggy/ball/ball_parameters.hpp"
#include "doggy/ball/throws.hpp"
#include "doggy/ball_task/tracked_task.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "json_summary.hpp"
#include "logging.hpp"
#include "output_directory.hpp"
#include "plot.hpp"
#include "recorded_images.hpp"
#include "recording_tracking.hpp"
#include "throw_tracking.hpp"
#include "version.hpp"

namespace doggy::experiments {
namespace {

namespace fs = std::filesystem;
constexpr int kMaxThrows = 100000;
constexpr double kMaxYaw_rad = 2.0 * 3.14159265358979323846;
const char* const kOverlayName = "overlay.mp4";

struct ResolvedTrack {
  TrackingModels models;
  fs::path ball_file;
  std::vector<ball::Throw> throws;
  std::optional<StereoRecording> recording;
};

void checkOptions(const TrackOptions& options) {
  if (options.throws < 1 || options.throws > kMaxThrows) {
    throw UsageError(fmt::format("--throws: must be in [1, {}], got {}", kMaxThrows, options.throws));
  }
  if (!(options.sigma_px > 0.0 && options.sigma_px <= 10.0)) {
    throw UsageError(fmt::format("--sigma-px: must be in (0, 10], got {}", options.sigma_px));
  }
  if (!(options.occlusion >= 0.0 && options.occlusion < 1.0)) {
    throw UsageError(fmt::format("--occlusion: must be in [0, 1), got {}", options.occlusion));
  }
  if (!(options.max_hit_sigma_m > 0.0 && options.max_hit_sigma_m <= 1.0)) {
    throw UsageError(fmt::format("--max-hit-sigma-m: must be in (0, 1], got {}", options.max_hit_sigma_m));
  }
  if (!(std::abs(options.yaw_rad) <= kMaxYaw_rad)) {
    throw UsageError(fmt::format("--yaw-rad: must be in [-2 pi, 2 pi], got {}", options.yaw_rad));
  }
  if (options.left.empty() != options.right.empty()) {
    throw UsageError(options.left.empty() ? "--left: missing (--right needs it)" : "--right: missing (--left needs it)");
  }
  if (options.overlay && options.left.empty() && options.detections != "images") {
    throw UsageError("--overlay: needs images: --detections images or --left/--right (the synthetic source has none)");
  }
  if (std::string problem = OutputDirectory::problemWith(options.common.out_dir); !problem.empty()) {
    throw UsageError(problem);
  }
}

ResolvedTrack resolveTrack(const TrackOptions& options) {
  checkOptions(options);
  ResolvedTrack run;
  run.models.robot = loadCommonParameters(options.common);
  run.ball_file = options.ball_file.empty() ? ball::defaultBallFile() : options.ball_file;
  run.models.ball = ball::loadBallParameters(run.ball_file);
  const fs::path config_file = options.config_file.empty() ? problems::defaultBattingConfigFile() : options.config_file;
  run.models.batting = problems::loadBattingConfig(config_file);
  run.models.max_hit_sigma_m = options.max_hit_sigma_m;
  try {
    const ball_task::HitPlanner planner(run.models.ball, run.models.robot, run.models.batting);
  } catch (const std::invalid_argument& error) {
    throw UsageError(fmt::format("{}: horizon_s: {}", config_file.string(), error.what()));
  }
  const robot::CameraRigParameters& rig = requireRig(run.models.robot, options.common.params_file, "track");
  requireGnuplot();
  if (!options.left.empty()) {
    try {
      run.recording.emplace(options.left, options.right, rig, options.common.params_file);
    } catch (const RecordingError& error) {
      throw UsageError(error.what());
    }
    return run;
  }
  const ball::ThrowGenerator generator(run.models.ball, run.models.robot);
  try {
    for (int i = 0; i < options.throws; ++i) run.throws.push_back(generator.generate(options.seed, i));
  } catch (const ball::ThrowError& error) {
    throw UsageError(fmt::format("{}: {}", run.ball_file.string(), error.what()));
  }
  return run;
}

Summary baseSummary(const TrackOptions& options, const ResolvedTrack& run) {
  Summary summary;
  summary["command"] = "track";
  summary["version"] = doggyVersion();
  summary["ball_file"] = run.ball_file.string();
  summary["max_hit_sigma_m"] = options.max_hit_sigma_m;
  summary["overlay"] = options.overlay ? nlohmann::ordered_json(kOverlayName) : nlohmann::ordered_json(nullptr);
  return summary;
}

Summary throwsSummary(const TrackOptions& options, const ResolvedTrack& run, const TrackingFigures& figures) {
  Summary summary = baseSummary(options, run);
  summary["detections"] = options.detections;
  summary["scene"] = options.scene;
  summary["seed"] = options.seed;
  summary["throws"] = options.throws;
  summary["sigma_px"] = options.sigma_px;
  summary["occlusion"] = options.occlusion;
  addTrackingFigures(summary, figures);
  summary["status"] = "ok";
  return summary;
}

/// The set's names: every one the command can write (recordings write predictions.png instead
/// of prediction_error.png).
std::vector<std::string> trackOutputNames() {
  std::vector<std::string> names = {"tracks.csv", "predictions.csv", "summary.json", kOverlayName};
  for (const char* plot : {"prediction_error", "predictions"}) {
    for (std::string& name : plotFileNames(plot)) names.push_back(std::move(name));
  }
  return names;
}

/// The tables and the overlay of one run, staged in `out`.
struct StagedTables {
  AtomicFile tracks_file, predictions_file;
  CsvWriter tracks, predictions;
  std::optional<OverlayVideo> video;
  TrackingSinks sinks;
  StagedTables(const OutputDirectory& out, const TrackOptions& options, const robot::CameraRigParameters& rig)
      : tracks_file(out.open("tracks.csv")),
        predictions_file(out.open("predictions.csv")),
        tracks(tracks_file, tracksColumns()),
        predictions(predictions_file, predictionColumns()),
        sinks{tracks, predictions, nullptr} {
    if (options.overlay) {
      video.emplace(out.stage(kOverlayName), kOverlayName, rig.frame_rate_Hz,
                    cv::Size(rig.left.image_size_px.x(), rig.left.image_size_px.y()));
      sinks.video = &*video;
    }
  }
  void commit() {
    if (video) video->close();
    tracks_file.commit();
    predictions_file.commit();
  }
};

void renderOrWarn(const OutputDirectory& out, const PngPlot& plot, const PlotData& data, spdlog::logger& log) {
  const std::string messages = renderPlot(out, plot, data);
  if (!messages.empty()) log.warn("track: gnuplot: {}", distinctLines(messages));
}

int trackThrows(const TrackOptions& options, const ResolvedTrack& run, spdlog::logger& log, Clock::time_point started) {
  OutputDirectory out = OutputDirectory::create(options.common.out_dir, trackOutputNames());
  StagedTables tables(out, options, *run.models.robot.cameras);
  ThrowTrackingSettings settings;
  settings.seed = options.seed;
  settings.clutter = options.scene == "clutter";
  settings.image_detections = options.detections == "images";
  settings.sigma_px = options.sigma_px;
  settings.occlusion = options.occlusion;
  settings.plan_every_frame = options.plan == "every-frame";
  const ThrowTracking tracking(run.models, settings);
  TrackingFigures figures;
  for (int i = 0; i < options.throws; ++i) {
    tracking.track(run.throws[static_cast<std::size_t>(i)], i, tables.sinks, figures);
    if (settings.image_detections) log.info("track: throw {} of {} done", i + 1, options.throws);
  }
  tables.commit();
  renderOrWarn(out,
               predictionErrorPlot(fmt::format("doggy track: {} throws, {} scene, seed {}", options.throws,
                                               options.scene, options.seed)),
               predictionErrorData(figures), log);
  const Summary summary = throwsSummary(options, run, figures);
  writeSummary(out, summary);
  out.commit();
  log.info("track: {} throws, tracked rate {:.3f}, {:.1f} false tracks per 100 throws, hit point error at 300 ms "
           "median {:.4f} m; wrote {} in {:.2f} s",
           options.throws, summary["tracked_rate"].get<double>(), summary["false_tracks_per_100_throws"].get<double>(),
           lowerQuantile(figures.point_errors_m, 0.5), out.path().string(), secondsSince(started));
  return kExitOk;
}

int trackRecorded(const TrackOptions& options, ResolvedTrack& run, spdlog::logger& log, Clock::time_point started) {
  OutputDirectory out = OutputDirectory::create(options.common.out_dir, trackOutputNames());
  StagedTables tables(out, options, *run.models.robot.cameras);
  PlotData plot = recordingPredictionData();
  log.info("track: {} stereo pairs of {} and {}", run.recording->frames(), options.left.string(), options.right.string());
  const RecordingFigures figures =
      trackRecording(*run.recording, run.models, options.yaw_rad, options.plan == "every-frame", tables.sinks, plot);
  tables.commit();
  // Nothing to plot when no track ever predicted a hit; the summary says so.
  if (figures.last_prediction) {
    renderOrWarn(out, recordingPredictionPlot(fmt::format("doggy track: {}", options.left.string())), plot, log);
  }
  Summary summary = baseSummary(options, run);
  summary["detections"] = "recording";
  summary["left"] = options.left.string();
  summary["right"] = options.right.string();
  summary["yaw_rad"] = options.yaw_rad;
  addRecordingFigures(summary, figures);
  summary["status"] = figures.confirmed_tracks == 0 ? "no_ball" : (figures.last_prediction ? "tracked" : "no_hit_predicted");
  writeSummary(out, summary);
  out.commit();
  log.info("track: {} frames, {} confirmed tracks, {} tasks issued, status {}; wrote {} in {:.2f} s", figures.frames,
           figures.confirmed_tracks, figures.tasks_issued, summary["status"].get<std::string>(), out.path().string(),
           secondsSince(started));
  return kExitOk;
}

}  // namespace

int runTrack(const TrackOptions& options, const CommandStreams& streams) {
  const Clock::time_point started = Clock::now();
  return runCommand<robot::ParameterError, ball::BallFileError, problems::ConfigError, UsageError, PlotError>(
      "track", streams, [&options] { return resolveTrack(options); },
      [&](ResolvedTrack& run) {
        const std::shared_ptr<spdlog::logger> log = makeCommandLogger("track", streams.err);
        if (!run.recording) return trackThrows(options, run, *log, started);
        try {
          return trackRecorded(options, run, *log, started);
        } catch (const RecordingError& error) {  // a frame that no longer reads: bad input, nothing written
          streams.err << "doggy track: " << error.what() << '\n';
          return kExitUsage;
        }
      });
}

Subcommand addTrackCommand(CLI::App& parent) {
  CLI::App* command = parent.add_subcommand(
      "track",
      "Track thrown balls over stereo candidates (EKF with drag and on-line c_d, global assignment, physics "
      "plausibility), predict the hit and re-issue the batting task every frame; write tracks.csv, predictions.csv, "
      "summary.json and prediction_error.png (with --left/--right: a recording, predictions.png), and with "
      "--overlay overlay.mp4.");
  auto options = std::make_shared<TrackOptions>();
  addCommonOptions(*command, options->common, "doggy-out/track");
  command->add_option("--seed", options->seed, "seed of the throws and the synthetic source; default: 1")
      ->type_name("N")
      ->check(nonNegativeInteger());
  command->add_option("--throws", options->throws, fmt::format("number of throws, in [1, {}]; default: 100", kMaxThrows))
      ->type_name("N");
  addChoiceOption(*command, "--scene", options->scene, {"plain", "clutter"},
                  "plain: the ball alone; clutter: with leaves, the thrower's head and static round objects "
                  "(default: plain)");
  addChoiceOption(*command, "--detections", options->detections, {"synthetic", "images"},
                  "synthetic: the candidate source without images (the true ball and clutter projected with "
                  "centroid noise and triangulated); images: every throw rendered as stereo images (the scenes of "
                  "doggy throw, about 4 s a throw) and put through the image detector (default: synthetic)");
  addChoiceOption(*command, "--plan", options->plan, {"every-frame", "off"},
                  "every-frame: run the hitting planner at every frame with a trusted track; off: predictions only "
                  "(default: every-frame)");
  command->add_option("--sigma-px", options->sigma_px, "synthetic centroid noise per image coordinate, px; default: 0.3")
      ->type_name("PX")
      ->check(finiteNumber());
  command->add_option("--occlusion", options->occlusion,
                      "synthetic: probability that an object is missed in one image in one frame; default: 0.05")
      ->type_name("P")
      ->check(finiteNumber());
  command
      ->add_option("--max-hit-sigma-m", options->max_hit_sigma_m,
                   "no task while the predicted hit point's uncertainty (RMS radius) is above this, m; default: 0.02")
      ->type_name("M")
      ->check(finiteNumber());
  command->add_option("--left", options->left,
                      "track a recording instead of generated throws: the left images (a folder of PNG/JPEG files, "
                      "or DIR/PREFIX) or a video, checked against the rig; needs --right")
      ->type_name("PATH");
  command->add_option("--right", options->right, "recorded right images or video, paired with --left in order")
      ->type_name("PATH");
  command
      ->add_option("--yaw-rad", options->yaw_rad,
                   "recordings: the robot's yaw while they were taken (still, the bearing at rest), rad; default: 0")
      ->type_name("RAD")
      ->check(finiteNumber());
  command->add_flag("--overlay", options->overlay,
                    "also write overlay.mp4: the left images with detections, candidates, tracks and the predicted "
                    "flight and hit drawn (needs images: --detections images or --left/--right)");
  addBallOption(*command, options->ball_file);
  addBattingConfigOption(*command, options->config_file, "whose horizon and tolerances every task must satisfy");
  command->footer(
      "Exit status: 0 success; 1 an output or the plot could not be written; 2 bad option value, a folder that "
      "cannot be written, bad ball file, parameter file (or one without cameras), batting config, unreadable or "
      "mismatched recordings (size, frame rate, count), --overlay without images (nothing is written).");
  return Subcommand{command, [options](const CommandStreams& streams) { return runTrack(*options, streams); }};
}

}  // namespace doggy::experiments
