#include "react_command.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "command_support.hpp"
#include "sound_options.hpp"
#include "csv_writer.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "doggy/solvers/solver_registry.hpp"
#include "json_summary.hpp"
#include "logging.hpp"
#include "output_directory.hpp"
#include "plot.hpp"
#include "sound_reaction.hpp"
#include "version.hpp"

namespace doggy::experiments {
namespace {

constexpr int kMaxTrials = 10000;
constexpr double kProgressInterval_s = 10.0;
constexpr double kWithin_rad = 10.0 * std::numbers::pi / 180.0;

double degrees(double angle_rad) { return angle_rad * 180.0 / std::numbers::pi; }

struct ResolvedReact {
  ReactionModels models;
  ReactionSettings settings;
  std::filesystem::path config_file;
};

void checkOptions(const ReactOptions& options) {
  if (options.trials < 1 || options.trials > kMaxTrials) {
    throw UsageError(fmt::format("--trials: must be in [1, {}], got {}", kMaxTrials, options.trials));
  }
  checkSceneSoundOptions(options.snr_dB, options.rt60_s);
  if (!(options.people_within_deg > 0.0 && options.people_within_deg <= 180.0)) {
    throw UsageError(fmt::format("--people-within-deg: must be in (0, 180], got {}", options.people_within_deg));
  }
  if (std::string problem = OutputDirectory::problemWith(options.common.out_dir); !problem.empty()) {
    throw UsageError(problem);
  }
}

ResolvedReact resolveReact(const ReactOptions& options) {
  checkOptions(options);
  ResolvedReact run;
  run.models.robot = loadCommonParameters(options.common);
  run.models.robot.requireMicrophones(options.common.params_file.string(), "doggy react needs the microphones");
  run.config_file = options.config_file.empty() ? problems::defaultBattingConfigFile() : options.config_file;
  run.models.batting = problems::loadBattingConfig(run.config_file);
  run.settings.scene.snr_dB = options.snr_dB;
  run.settings.scene.rt60_s = options.rt60_s;
  run.settings.scene.base_to_yaw_m = run.models.robot.geometry.base_to_yaw_m;
  run.settings.people_within_rad = options.people_within_deg * std::numbers::pi / 180.0;
  run.settings.loop.solver = options.solver;
  run.settings.loop.firmware = options.firmware == "sil" ? FirmwareLoop::kSil : FirmwareLoop::kIdeal;
  run.settings.facing_limit_rad = facingLimit_rad(run.models, run.settings);
  requireGnuplot();
  try {
    run.settings.sound = sceneSound(options.sound, run.models.robot.microphones->sample_rate_Hz);
  } catch (const std::runtime_error& error) {
    throw UsageError(error.what());
  }
  return run;
}

std::vector<std::string> trialColumns() {
  return {"trial", "person_bearing_deg", "person_range_m", "reachable", "start_yaw_deg", "behind_at_start", "first_angle_deg",
          "first_goal_yaw_deg", "second_yaw_deg", "second_angle_deg", "resolved", "front_at_first", "decision",
          "decision_correct", "turns", "final_goal_yaw_deg", "final_yaw_deg", "error_deg", "detection_delay_s",
          "solve_wait_s", "solve_s", "latency_s", "run_status", "refused_policies"};
}

void writeTrial(CsvWriter& csv, const ReactionTrial& t) {
  csv.add(std::int64_t{t.index}).add(degrees(t.person_bearing_rad)).add(t.person_range_m);
  csv.add(std::int64_t{t.reachable ? 1 : 0}).add(degrees(t.start_yaw_rad));
  csv.add(std::int64_t{t.behind_at_start ? 1 : 0}).add(degrees(t.first_angle_rad)).add(degrees(t.first_goal_yaw_rad));
  csv.add(degrees(t.second_yaw_rad)).add(degrees(t.second_angle_rad)).add(std::int64_t{t.decision.resolved ? 1 : 0});
  csv.add(std::int64_t{t.decision.front_at_first ? 1 : 0}).addText(toString(t.action));
  csv.add(std::int64_t{t.decision_correct ? 1 : 0}).add(std::int64_t{t.turns}).add(degrees(t.final_goal_yaw_rad));
  csv.add(degrees(t.final_yaw_rad)).add(degrees(t.error_rad)).add(t.detection_delay_s).add(t.solve_wait_s);
  csv.add(t.solve_s).add(t.latency_s);
  std::string status = t.run_status;
  std::replace(status.begin(), status.end(), ' ', '-');
  csv.addText(status).add(std::int64_t{t.refused_policies}).endRow();
}

Summary reactSummary(const ReactOptions& options, const ResolvedReact& run, const std::vector<ReactionTrial>& trials) {
  std::vector<double> errors_deg, latencies_s, detection_s;
  int reachable = 0, within_all = 0;
  int within = 0, resolved = 0, correct = 0, behind = 0, turned_again = 0, unheard = 0, not_ok = 0, refused = 0;
  for (const ReactionTrial& t : trials) {
    within_all += std::abs(t.error_rad) <= kWithin_rad ? 1 : 0;
    resolved += t.decision.resolved ? 1 : 0;
    correct += t.decision_correct ? 1 : 0;
    behind += t.behind_at_start ? 1 : 0;
    turned_again += t.action == FrontBackAction::kBehindTurned ? 1 : 0;
    unheard += t.action == FrontBackAction::kNotHeard ? 1 : 0;
    not_ok += t.run_status == "ok" ? 0 : 1;
    refused += t.refused_policies;
    if (t.turns > 0) {
      latencies_s.push_back(t.latency_s);
      detection_s.push_back(t.detection_delay_s);
    }
    // The figures of the turns: over the people the controller can face.
    if (!t.reachable) continue;
    ++reachable;
    errors_deg.push_back(std::abs(degrees(t.error_rad)));
    within += std::abs(t.error_rad) <= kWithin_rad ? 1 : 0;
  }
  const double n = static_cast<double>(std::max(reachable, 1));
  const double all = static_cast<double>(trials.size());
  Summary summary;
  summary["command"] = "react";
  summary["version"] = doggyVersion();
  summary["params"] = options.common.params_file.string();
  summary["config"] = run.config_file.string();
  summary["seed"] = options.seed;
  summary["sound"] = options.sound;
  summary["snr_dB"] = options.snr_dB;
  summary["rt60_s"] = options.rt60_s;
  summary["people_within_deg"] = options.people_within_deg;
  summary["solver"] = options.solver;
  summary["firmware"] = options.firmware;
  summary["trials"] = trials.size();
  summary["facing_limit_deg"] = degrees(run.settings.facing_limit_rad);
  summary["reachable_trials"] = reachable;
  summary["turn_within_10deg_rate"] = within / n;
  summary["turn_within_10deg_rate_all"] = static_cast<double>(within_all) / static_cast<double>(trials.size());
  summary["front_back_resolved_rate"] = resolved / all;
  summary["front_back_correct_rate"] = correct / all;
  summary["behind_at_start"] = behind;
  summary["turned_again"] = turned_again;
  summary["not_heard"] = unheard;
  summary["median_final_yaw_error_deg"] = lowerQuantile(errors_deg, 0.5);
  summary["p90_final_yaw_error_deg"] = lowerQuantile(errors_deg, 0.9);
  summary["latency_s"] = lowerQuantile(latencies_s, 0.9);
  summary["latency_median_s"] = lowerQuantile(latencies_s, 0.5);
  summary["detection_delay_p90_s"] = lowerQuantile(detection_s, 0.9);
  summary["runs_not_ok"] = not_ok;
  summary["refused_policies"] = refused;
  return summary;
}

PngPlot reactionPlot(const std::string& title) {
  PngPlot plot;
  plot.name = "reaction";
  plot.width_px = 900;
  plot.height_px = 900;
  plot.commands = fmt::format(
      "# Where the robot ended facing against where the person stood (base frame), by how it decided\n"
      "# front or back; the band is +-10 deg.\n"
      "set title {} noenhanced\nset size square\nset grid\nset xrange [-180:180]\nset yrange [-180:180]\n"
      "set xlabel 'person bearing, deg'\nset ylabel 'final yaw, deg'\n"
      "plot x with lines lc 'grey' title 'facing the person', x+10 with lines dt 2 lc 'grey' notitle, \\\n"
      "     x-10 with lines dt 2 lc 'grey' notitle, \\\n"
      "     data_file using 1:($3 < 0.5 ? $2 : 1/0) with points pt 7 ps 0.8 title 'in front: one turn', \\\n"
      "     data_file using 1:($3 > 0.5 && $3 < 1.5 ? $2 : 1/0) with points pt 5 ps 0.8 title 'behind: turned again', \\\n"
      "     data_file using 1:($3 > 1.5 ? $2 : 1/0) with points pt 6 ps 1.0 title 'unresolved or not heard'\n",
      gnuplotString(title));
  return plot;
}

double actionCode(FrontBackAction action) {
  switch (action) {
    case FrontBackAction::kFront: return 0.0;
    case FrontBackAction::kBehindTurned: return 1.0;
    default: return 2.0;
  }
}

int react(const ReactOptions& options, const ResolvedReact& run, spdlog::logger& log, Clock::time_point started) {
  log.info("react: {} people clapping ({}) within ±{}°, SNR {} dB, RT60 {} s, solver {}, firmware {}; facing limit ±{:.0f}°",
           options.trials, options.sound, options.people_within_deg, options.snr_dB, options.rt60_s, options.solver,
           options.firmware, degrees(run.settings.facing_limit_rad));
  std::vector<std::string> names = {"trials.csv", "summary.json"};
  for (std::string& name : plotFileNames("reaction")) names.push_back(std::move(name));
  OutputDirectory out = OutputDirectory::create(options.common.out_dir, names);
  std::vector<ReactionTrial> trials;
  Clock::time_point last_report = Clock::now();
  for (int index = 0; index < options.trials; ++index) {
    trials.push_back(runReactionTrial(run.models, run.settings, options.seed, index));
    if (secondsSince(last_report) >= kProgressInterval_s) {
      log.info("react: [{}/{}]", index + 1, options.trials);
      last_report = Clock::now();
    }
  }
  AtomicFile file = out.open("trials.csv");
  CsvWriter csv(file, trialColumns());
  PlotData data({"person_bearing_deg", "final_yaw_deg", "action"});
  for (const ReactionTrial& t : trials) {
    writeTrial(csv, t);
    data.addRow({degrees(t.person_bearing_rad), degrees(t.final_yaw_rad), actionCode(t.action)});
  }
  file.commit();
  if (const std::string messages =
          renderPlot(out, reactionPlot(fmt::format("doggy react: {} people, seed {}", options.trials, options.seed)), data);
      !messages.empty()) {
    log.warn("react: gnuplot: {}", distinctLines(messages));
  }
  Summary summary = reactSummary(options, run, trials);
  summary["wall_time_s"] = secondsSince(started);
  summary["status"] = "ok";
  writeSummary(out, summary);
  out.commit();
  log.info("react: {:.1f} % within 10 deg, front/back resolved {:.1f} %, latency p90 {:.1f} ms; wrote {} in {}",
           100.0 * summary["turn_within_10deg_rate"].get<double>(), 100.0 * summary["front_back_resolved_rate"].get<double>(),
           1e3 * summary["latency_s"].get<double>(), out.path().string(), durationText(secondsSince(started)));
  return kExitOk;
}

}  // namespace

int runReact(const ReactOptions& options, const CommandStreams& streams) {
  const Clock::time_point started = Clock::now();
  return runCommand<robot::ParameterError, problems::ConfigError, UsageError, PlotError>(
      "react", streams, [&options] { return resolveReact(options); },
      [&](const ResolvedReact& run) {
        const std::shared_ptr<spdlog::logger> log = makeCommandLogger("react", streams.err);
        return react(options, run, *log, started);
      });
}

Subcommand addReactCommand(CLI::App& parent) {
  CLI::App* command = parent.add_subcommand(
      "react",
      "The sound reaction in closed loop (thesis §6.2): people at random bearings clap, the robot at rest localises "
      "the clap with its two microphones, turns toward it, listens again to tell front from back and turns again if "
      "the person was behind; every turn a yaw goal for the MPC on the plant; write trials.csv, summary.json and "
      "reaction.png.");
  auto options = std::make_shared<ReactOptions>();
  addCommonOptions(*command, options->common, "doggy-out/react");
  command->add_option("--trials", options->trials, fmt::format("number of people, one after the other, in [1, {}]; default: 20", kMaxTrials))
      ->type_name("N");
  command->add_option("--seed", options->seed, "seed of the people, their sounds and the noise; default: 1")
      ->type_name("N")
      ->check(nonNegativeInteger());
  addSceneSoundOptions(*command, options->sound, options->snr_dB, options->rt60_s, "");
  command->add_option("--people-within-deg", options->people_within_deg,
                      "the people stand at bearings uniform in +-this many degrees from the robot's rest heading, in "
                      "(0, 180]; default: 180 (all round)")
      ->type_name("DEG");
  addChoiceOption(*command, "--solver", options->solver, solvers::registeredSolverNames(),
                  "solver of the MPC: " + solvers::solverHelpText() + "; default: tloc");
  addChoiceOption(*command, "--firmware", options->firmware, {"ideal", "sil"},
                  "who runs the 250 Hz loop: ideal (the policy on the true state) or sil (the firmware core in this "
                  "process); default: ideal");
  addBattingConfigOption(*command, options->config_file, "horizon, cost weights");
  command->footer(
      "The same options give the same trials.csv and figures (but the solve times and the latency).\n"
      "Exit status: 0 success; 1 an output or a plot could not be written; 2 bad option value, a folder that cannot "
      "be written, a parameter file without microphones, a bad batting config, or speech without espeak-ng (nothing "
      "is written).");
  return Subcommand{command, [options](const CommandStreams& streams) { return runReact(*options, streams); }};
}

}  // namespace doggy::experiments
