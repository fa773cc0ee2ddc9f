#include "listen_command.hpp"

#include <chrono>
#include <cmath>
#include <memory>
#include <numbers>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "command_support.hpp"
#include "sound_options.hpp"
#include "csv_writer.hpp"
#include "doggy/sound/wav_file.hpp"
#include "json_summary.hpp"
#include "logging.hpp"
#include "output_directory.hpp"
#include "plot.hpp"
#include "sound_listening.hpp"
#include "version.hpp"

namespace doggy::experiments {
namespace {

constexpr int kMaxTrials = 100000;
constexpr double kProgressInterval_s = 10.0;

double degrees(double angle_rad) { return angle_rad * 180.0 / std::numbers::pi; }

struct ResolvedListen {
  robot::RobotParameters robot;
  sound::MicrophonePair pair;
  std::optional<sound::StereoSignal> recording;  ///< --wav
  std::optional<SceneSound> sound;               ///< --scene
  std::vector<double> sweep_snr_dB;              ///< --snr-sweep levels
};

/// "A:B:STEP" → A, A + STEP, … ≤ B (dB).
std::vector<double> parseSweep(const std::string& text) {
  const auto fail = [&text] {
    return UsageError(fmt::format("--snr-sweep: must be A:B:STEP in dB with A <= B, STEP > 0, at most 50 levels, got '{}'", text));
  };
  const std::size_t first = text.find(':');
  const std::size_t second = first == std::string::npos ? first : text.find(':', first + 1);
  if (second == std::string::npos) throw fail();
  double from = 0.0, to = 0.0, step = 0.0;
  try {
    std::size_t used = 0;
    const std::string parts[] = {text.substr(0, first), text.substr(first + 1, second - first - 1), text.substr(second + 1)};
    double* values[] = {&from, &to, &step};
    for (int i = 0; i < 3; ++i) {
      *values[i] = std::stod(parts[i], &used);
      if (used != parts[i].size() || !std::isfinite(*values[i])) throw fail();
    }
  } catch (const std::logic_error&) {
    throw fail();
  }
  if (!(from <= to && step > 0.0 && (to - from) / step < 50.0)) throw fail();
  std::vector<double> levels;
  for (double level = from; level <= to + 1e-9 * step; level += step) levels.push_back(level);
  return levels;
}

void checkOptions(const ListenOptions& options) {
  if (options.scene == !options.wav_file.empty()) throw UsageError("--wav FILE or --scene: give exactly one");
  if (options.trials < 1 || options.trials > kMaxTrials) {
    throw UsageError(fmt::format("--trials: must be in [1, {}], got {}", kMaxTrials, options.trials));
  }
  checkSceneSoundOptions(options.snr_dB, options.rt60_s);
  if (std::string problem = OutputDirectory::problemWith(options.common.out_dir); !problem.empty()) {
    throw UsageError(problem);
  }
}

ResolvedListen resolveListen(const ListenOptions& options) {
  checkOptions(options);
  ResolvedListen run;
  run.robot = loadCommonParameters(options.common);
  run.pair = sound::microphonePair(
      run.robot.requireMicrophones(options.common.params_file.string(), "doggy listen needs the microphones"));
  if (!options.snr_sweep.empty()) run.sweep_snr_dB = parseSweep(options.snr_sweep);
  for (const double level : run.sweep_snr_dB) {
    if (level < -20.0 || level > 100.0) throw UsageError(fmt::format("--snr-sweep: levels must be in [-20, 100] dB, got {}", level));
  }
  requireGnuplot();
  if (options.scene) {
    try {
      run.sound = sceneSound(options.sound, run.pair.sample_rate_Hz);
    } catch (const std::runtime_error& error) {
      throw UsageError(error.what());
    }
  } else {
    run.recording = sound::readStereoWav(options.wav_file, run.pair.sample_rate_Hz);
  }
  return run;
}

// --- --wav ------------------------------------------------------------------------------------

PngPlot anglesPlot(const std::string& title) {
  PngPlot plot;
  plot.name = "angles";
  plot.commands = fmt::format(
      "# Every localised sound: eq. (6.1)'s angle from the broadside against its onset time; the\n"
      "# point's colour is the GCC-PHAT confidence.\n"
      "set title {} noenhanced\nset grid\nset xlabel 'onset time, s'\nset ylabel 'angle from the broadside, deg'\n"
      "set yrange [-90:90]\nset cbrange [0:1]\nset cblabel 'confidence'\n"
      "plot data_file using 1:2:3 with points pt 7 ps 1.2 palette title 'sounds'\n",
      gnuplotString(title));
  return plot;
}

int listenToFile(const ListenOptions& options, const ResolvedListen& run, spdlog::logger& log) {
  const sound::StereoSignal& recording = *run.recording;
  log.info("listen: {}: {:.2f} s of two channels at {} Hz; the first {:.2f} s learn the room's noise floor, a sound "
           "within them is not localised",
           options.wav_file.string(), recording.duration_s(), run.pair.sample_rate_Hz,
           sound::LocaliserSettings{}.onset.warm_up_s);
  std::vector<std::string> names = {"angles.csv", "summary.json"};
  for (std::string& name : plotFileNames("angles")) names.push_back(std::move(name));
  OutputDirectory out = OutputDirectory::create(options.common.out_dir, names);
  const Clock::time_point started = Clock::now();
  const std::vector<HeardSound> heard = listenInBlocks(recording, run.pair);
  const double processing_s = secondsSince(started);
  AtomicFile file = out.open("angles.csv");
  CsvWriter csv(file, {"onset_time_s", "delay_s", "angle_deg", "bearing_deg", "confidence", "level_dB", "available_s"});
  PlotData data({"onset_time_s", "angle_deg", "confidence"});
  for (const HeardSound& sound : heard) {
    const sound::DirectionEstimate& e = sound.estimate;
    csv.add(e.onset_time_s).add(e.delay_s).add(degrees(e.angle_rad)).add(degrees(e.body_bearing_rad)).add(e.confidence);
    csv.add(e.level_above_floor_dB).add(sound.available_s).endRow();
    data.addRow({e.onset_time_s, degrees(e.angle_rad), e.confidence});
  }
  file.commit();
  if (data.rows() > 0) {
    if (const std::string messages = renderPlot(out, anglesPlot("doggy listen: " + options.wav_file.filename().string()), data);
        !messages.empty()) {
      log.warn("listen: gnuplot: {}", distinctLines(messages));
    }
  } else {
    log.info("listen: no sound found, angles.png not drawn");
  }
  Summary summary;
  summary["command"] = "listen";
  summary["version"] = doggyVersion();
  summary["params"] = options.common.params_file.string();
  summary["wav"] = options.wav_file.string();
  summary["audio_s"] = recording.duration_s();
  summary["sample_rate_Hz"] = run.pair.sample_rate_Hz;
  summary["sounds"] = heard.size();
  summary["processing_s"] = processing_s;
  summary["realtime_factor"] = processing_s > 0.0 ? recording.duration_s() / processing_s : 0.0;
  summary["status"] = "ok";
  writeSummary(out, summary);
  out.commit();
  log.info("listen: {} sounds in {:.2f} s, {:.0f}x real time; wrote {}", heard.size(), recording.duration_s(),
           summary["realtime_factor"].get<double>(), out.path().string());
  return kExitOk;
}

// --- --scene ----------------------------------------------------------------------------------

std::vector<SceneTrial> sceneTrials(const ListenOptions& options, const ResolvedListen& run, double snr_dB,
                                    spdlog::logger& log) {
  SceneTrialSettings settings;
  settings.snr_dB = snr_dB;
  settings.rt60_s = options.rt60_s;
  settings.base_to_yaw_m = run.robot.geometry.base_to_yaw_m;
  std::vector<SceneTrial> trials;
  Clock::time_point last_report = Clock::now();
  for (int index = 0; index < options.trials; ++index) {
    trials.push_back(runSceneTrial(run.pair, *run.sound, settings, options.seed, index));
    if (secondsSince(last_report) >= kProgressInterval_s) {
      log.info("listen: SNR {} dB: [{}/{}]", snr_dB, index + 1, options.trials);
      last_report = Clock::now();
    }
  }
  return trials;
}

void writeTrialRows(CsvWriter& csv, const std::vector<SceneTrial>& trials, double snr_dB) {
  for (const SceneTrial& t : trials) {
    csv.add(std::int64_t{t.index}).add(snr_dB).add(degrees(t.yaw_rad)).add(t.range_m).add(degrees(t.truth_bearing_rad));
    csv.add(degrees(t.truth_angle_rad)).add(std::int64_t{t.behind ? 1 : 0}).add(std::int64_t{t.detected ? 1 : 0});
    const double nan = std::numeric_limits<double>::quiet_NaN();
    csv.add(t.detected ? degrees(t.estimate.angle_rad) : nan).add(t.detected ? degrees(t.error_rad) : nan);
    csv.add(t.detected ? t.estimate.confidence : nan).add(std::int64_t{t.onsets}).endRow();
  }
}

void addStatistics(nlohmann::ordered_json& json, const SceneStatistics& s) {
  json["trials"] = s.trials;
  json["detected"] = s.detected;
  json["median_angle_error_deg"] = degrees(s.median_angle_error_rad);
  json["p90_angle_error_deg"] = degrees(s.p90_angle_error_rad);
  json["outlier_rate_10deg"] = s.outlier_rate_10deg;
  json["detected_rate"] = s.detected_rate;
  json["realtime_factor"] = s.realtime_factor;
}

PngPlot estimatePlot(const std::string& title) {
  PngPlot plot;
  plot.name = "estimate_vs_truth";
  plot.width_px = 900;
  plot.height_px = 900;
  plot.commands = fmt::format(
      "# Each scene's estimate (eq. (6.1), from the broadside) against the truth folded onto the front\n"
      "# (two microphones cannot tell front from back); the diagonal is a perfect estimate.\n"
      "set title {} noenhanced\nset size square\nset grid\nset xrange [-90:90]\nset yrange [-90:90]\n"
      "set xlabel 'true angle from the broadside, deg'\nset ylabel 'estimated angle, deg'\n"
      "plot x with lines lc 'grey' title 'estimate = truth', \\\n"
      "     data_file using 1:($3 < 0.5 ? $2 : 1/0) with points pt 7 ps 0.7 title 'source in front', \\\n"
      "     data_file using 1:($3 > 0.5 ? $2 : 1/0) with points pt 6 ps 0.9 title 'source behind'\n",
      gnuplotString(title));
  return plot;
}

PngPlot snrPlot(const std::string& title) {
  PngPlot plot;
  plot.name = "error_vs_snr";
  plot.commands = fmt::format(
      "# The angle error over the scenes at each SNR: median and p90 (left axis), the share of\n"
      "# estimates more than 10 deg off and the share of scenes detected (right axis).\n"
      "set title {} noenhanced\nset grid\nset xlabel 'SNR, dB'\nset ylabel 'angle error, deg'\nset y2label 'rate'\n"
      "set y2range [0:1]\nset ytics nomirror\nset y2tics\nset logscale y\n"
      "plot data_file using 1:2 with linespoints pt 7 title 'median', \\\n"
      "     data_file using 1:3 with linespoints pt 5 title 'p90', \\\n"
      "     data_file using 1:4 axes x1y2 with linespoints pt 6 title '> 10 deg', \\\n"
      "     data_file using 1:5 axes x1y2 with linespoints pt 4 title 'detected'\n",
      gnuplotString(title));
  return plot;
}

void render(const OutputDirectory& out, const PngPlot& plot, const PlotData& data, spdlog::logger& log) {
  if (data.rows() == 0) {
    log.info("listen: no data for {}.png, not drawn", plot.name);
    return;
  }
  if (const std::string messages = renderPlot(out, plot, data); !messages.empty()) {
    log.warn("listen: gnuplot: {}", distinctLines(messages));
  }
}

int listenToScenes(const ListenOptions& options, const ResolvedListen& run, spdlog::logger& log) {
  log.info("listen: {} scenes of a {} at SNR {} dB, RT60 {} s, seed {}", options.trials, options.sound, options.snr_dB,
           options.rt60_s, options.seed);
  std::vector<std::string> names = {"angles.csv", "summary.json"};
  for (const char* plot : {"estimate_vs_truth", "error_vs_snr"}) {
    for (std::string& name : plotFileNames(plot)) names.push_back(std::move(name));
  }
  OutputDirectory out = OutputDirectory::create(options.common.out_dir, names);
  const Clock::time_point started = Clock::now();
  const std::vector<SceneTrial> trials = sceneTrials(options, run, options.snr_dB, log);
  AtomicFile file = out.open("angles.csv");
  CsvWriter csv(file, {"trial", "snr_dB", "yaw_deg", "range_m", "truth_bearing_deg", "truth_angle_deg", "behind",
                       "detected", "estimate_angle_deg", "error_deg", "confidence", "onsets"});
  writeTrialRows(csv, trials, options.snr_dB);
  PlotData estimates({"truth_angle_deg", "estimate_angle_deg", "behind"});
  for (const SceneTrial& t : trials) {
    if (t.detected) estimates.addRow({degrees(t.truth_angle_rad), degrees(t.estimate.angle_rad), t.behind ? 1.0 : 0.0});
  }
  const SceneStatistics statistics = sceneStatistics(trials);
  nlohmann::ordered_json sweep = nlohmann::ordered_json::array();
  PlotData by_snr({"snr_dB", "median_error_deg", "p90_error_deg", "outlier_rate_10deg", "detected_rate"});
  for (const double level : run.sweep_snr_dB) {
    const std::vector<SceneTrial> level_trials = sceneTrials(options, run, level, log);
    writeTrialRows(csv, level_trials, level);
    const SceneStatistics s = sceneStatistics(level_trials);
    nlohmann::ordered_json row = {{"snr_dB", level}};
    addStatistics(row, s);
    sweep.push_back(std::move(row));
    by_snr.addRow({level, degrees(s.median_angle_error_rad), degrees(s.p90_angle_error_rad), s.outlier_rate_10deg,
                   s.detected_rate});
    log.info("listen: SNR {} dB: median {:.2f} deg, p90 {:.2f} deg, {:.1f} % > 10 deg, {:.1f} % detected", level,
             degrees(s.median_angle_error_rad), degrees(s.p90_angle_error_rad), 100.0 * s.outlier_rate_10deg,
             100.0 * s.detected_rate);
  }
  file.commit();
  const std::string title = fmt::format("doggy listen --scene: {} {}s, RT60 {} s, seed {}", options.trials,
                                        options.sound, options.rt60_s, options.seed);
  render(out, estimatePlot(fmt::format("{}, SNR {} dB", title, options.snr_dB)), estimates, log);
  if (!run.sweep_snr_dB.empty()) render(out, snrPlot(title), by_snr, log);
  Summary summary;
  summary["command"] = "listen";
  summary["version"] = doggyVersion();
  summary["params"] = options.common.params_file.string();
  summary["mode"] = "scene";
  summary["sound"] = options.sound;
  summary["seed"] = options.seed;
  summary["snr_dB"] = options.snr_dB;
  summary["rt60_s"] = options.rt60_s;
  addStatistics(summary, statistics);
  summary["snr_sweep"] = std::move(sweep);
  summary["wall_time_s"] = secondsSince(started);
  summary["status"] = "ok";
  writeSummary(out, summary);
  out.commit();
  log.info("listen: {} scenes: median {:.2f} deg, p90 {:.2f} deg, {:.1f} % > 10 deg, {:.1f} % detected, {:.0f}x real "
           "time; wrote {}",
           options.trials, degrees(statistics.median_angle_error_rad), degrees(statistics.p90_angle_error_rad),
           100.0 * statistics.outlier_rate_10deg, 100.0 * statistics.detected_rate, statistics.realtime_factor,
           out.path().string());
  return kExitOk;
}

}  // namespace

int runListen(const ListenOptions& options, const CommandStreams& streams) {
  return runCommand<robot::ParameterError, sound::SoundFileError, UsageError, PlotError>(
      "listen", streams, [&options] { return resolveListen(options); },
      [&](const ResolvedListen& run) {
        const std::shared_ptr<spdlog::logger> log = makeCommandLogger("listen", streams.err);
        return options.scene ? listenToScenes(options, run, *log) : listenToFile(options, run, *log);
      });
}

Subcommand addListenCommand(CLI::App& parent) {
  CLI::App* command = parent.add_subcommand(
      "listen",
      "Localise sounds with the two microphones on the yaw body (thesis §6.2: onsets over an adaptive noise floor, "
      "the frequency-learning filter, GCC-PHAT, eq. (6.1)): a two-channel WAV file (--wav), or statistics over "
      "synthetic scenes in a reverberant room (--scene); write angles.csv, summary.json and the plots.");
  auto options = std::make_shared<ListenOptions>();
  addCommonOptions(*command, options->common, "doggy-out/listen");
  command->add_option("--wav", options->wav_file,
                      "a two-channel WAV file, left then right (another sample rate is resampled to the microphones')")
      ->type_name("FILE");
  command->add_flag("--scene", options->scene,
                    "synthetic scenes instead of a file: one sound per trial from 3-6 m all round the robot in a "
                    "14 x 14 x 3.5 m room, the robot's yaw random, diffuse noise");
  command->add_option("--trials", options->trials, fmt::format("--scene: number of scenes, in [1, {}]; default: 100", kMaxTrials))
      ->type_name("N");
  command->add_option("--seed", options->seed, "--scene: seed of the scenes; default: 1")
      ->type_name("N")
      ->check(nonNegativeInteger());
  addSceneSoundOptions(*command, options->sound, options->snr_dB, options->rt60_s, "--scene: ");
  command
      ->add_option("--snr-sweep", options->snr_sweep,
                   "--scene: also run the trials at each SNR from A to B dB in steps of STEP, and plot the error "
                   "against the SNR (error_vs_snr.png); default: none")
      ->type_name("A:B:STEP");
  command->footer(
      "The same options give the same angles.csv (--scene) and figures (but the times).\n"
      "Exit status: 0 success (no sound found in a file is an outcome: no rows); 1 an output or a plot could not be "
      "written; 2 bad option value, a folder that cannot be written, an unusable WAV file (unreadable, mono, empty, "
      "silent, clipped), a parameter file without microphones, or speech without espeak-ng (nothing is written).");
  return Subcommand{command, [options](const CommandStreams& streams) { return runListen(*options, streams); }};
}

}  // namespace doggy::experiments
