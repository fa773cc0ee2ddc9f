#include "reproduce_command.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "bat_outputs.hpp"
#include "closed_loop.hpp"
#include "command_support.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "doggy/problems/random_tasks.hpp"
#include "doggy/robot/parameters.hpp"
#include "json_summary.hpp"
#include "logging.hpp"
#include "output_directory.hpp"
#include "plot.hpp"
#include "task_options.hpp"
#include "version.hpp"
#include "yaml_text.hpp"

namespace doggy::experiments {
namespace {

const std::filesystem::path kReproduceDefaultOutRoot = "doggy-out/reproduce";
constexpr double kDefaultRandomGoalsDuration_s = 14.0;

// random-goals (thesis §5.5.1): the documented choices of the goal generator
// (problems/random_tasks.hpp).
const problems::RandomTaskRanges kGoalRanges{};

// Thesis §5.5.1: mean absolute errors over the 8 goals of Fig. 5.4.
const Eigen::Vector3d kThesisMeanPositionError_m(0.0043, 0.0031, 0.0032);
const Eigen::Vector3d kThesisMeanVelocityError_mps(0.1221, 0.0350, 0.0664);
constexpr int kThesisGoals = 8;

const char* const kEstimateNote =
    "Our robot parameters (robot/doggy.yaml) are estimates: the calibrated values of the thesis "
    "were never published, so our figures differ from the thesis' figures.";

/// One row of a table: one closed-loop run and the thesis' figures for it.
struct TableRow {
  std::string id;     // file stem
  std::string label;  // the row's name in the report
  problems::HitTask task;
  ClosedLoopSettings settings;
  Eigen::Vector3d thesis_position_m;
  Eigen::Vector3d thesis_velocity_mps;
};

struct Table {
  std::string name;
  std::string title;
  std::string section;
  std::vector<TableRow> rows;
};

problems::HitTask makeTask(double t_d, const Eigen::Vector3d& p, const Eigen::Vector3d& v) {
  return problems::HitTask{t_d, p, v};
}

ClosedLoopSettings mpcSettings(bool damping, bool friction, bool bearing) {
  ClosedLoopSettings settings;
  settings.solver = "tloc";
  settings.mode = ClosedLoopMode::kMpc;
  settings.plant = nominalPlantOptions();
  settings.plant.bearing = bearing;
  settings.model = ModelVariant{damping, friction};
  return settings;
}

Table makeTable(const std::string& name) {
  const problems::HitTask diagonal =
      makeTask(0.6, Eigen::Vector3d(0.0, 0.0, 2.0233), Eigen::Vector3d(1.7629, 1.7629, 0.0));
  if (name == "table-5.1") {
    return Table{name,
                 "Table 5.1: controller model without/with belt damping and Coulomb friction",
                 "§5.5.2",
                 {{"damping-no_friction-no", "damping no, friction no", diagonal, mpcSettings(false, false, false),
                   {0.0041, 0.0295, 2.0228}, {1.6079, 1.5226, -0.0510}},
                  {"damping-no_friction-yes", "damping no, friction yes", diagonal, mpcSettings(false, true, false),
                   {0.0055, 0.0250, 2.0229}, {1.6384, 1.5354, -0.0469}},
                  {"damping-yes_friction-no", "damping yes, friction no", diagonal, mpcSettings(true, false, false),
                   {-0.0034, -0.0042, 2.0233}, {1.6605, 1.6458, 0.0124}},
                  {"damping-yes_friction-yes", "damping yes, friction yes", diagonal, mpcSettings(true, true, false),
                   {-0.0011, -0.0023, 2.0233}, {1.7112, 1.7008, 0.0059}}}};
  }
  if (name == "table-5.2") {
    return Table{name,
                 "Table 5.2: the flexible yaw bearing not simulated / simulated in the plant",
                 "§5.5.3",
                 {{"bearing-not-simulated", "bearing not simulated", diagonal, mpcSettings(true, true, false),
                   {-0.0011, -0.0023, 2.0233}, {1.7112, 1.7008, 0.0059}},
                  {"bearing-simulated", "bearing simulated", diagonal, mpcSettings(true, true, true),
                   {-0.0218, -0.0094, 2.0230}, {1.5557, 1.6203, 0.0487}}}};
  }
  // table-5.3: open loop (Pseudo Code 2).
  const problems::HitTask straight =
      makeTask(0.5, Eigen::Vector3d(0.0, 0.0, 2.0233), Eigen::Vector3d(1.7629, 0.0, 0.0));
  ClosedLoopSettings with_bearing = mpcSettings(true, true, true);
  with_bearing.mode = ClosedLoopMode::kOpenLoop;
  ClosedLoopSettings without_bearing = mpcSettings(true, true, false);
  without_bearing.mode = ClosedLoopMode::kOpenLoop;
  return Table{name,
               "Table 5.3 (simulation columns): open-loop policy, plant with / without the bearing",
               "§5.5.4",
               {{"open-loop_bearing", "simulation with bearing", straight, with_bearing,
                 {-0.0254, 0.0000, 2.0230}, {1.7539, 0.0004, 0.0379}},
                {"open-loop_no-bearing", "simulation without bearing", straight, without_bearing,
                 {0.0010, -0.0001, 2.0233}, {1.7546, 0.0006, -0.0017}}}};
}

std::string fmtVector(const Eigen::Vector3d& v) { return fmt::format("({:.4f}, {:.4f}, {:.4f})", v.x(), v.y(), v.z()); }

std::string describeSettings(const ClosedLoopSettings& s) {
  return fmt::format("{} {}, plant {}, model damping {}, friction {}", toString(s.mode), s.solver,
                     s.plant.bearing ? "bearing" : "nominal", onOff(s.model.belt_damping),
                     onOff(s.model.coulomb_friction));
}

/// Everything a run needs, validated before anything is written.
struct ResolvedReproduce {
  std::string name;
  robot::RobotParameters parameters;
  problems::BattingConfig config;
  std::filesystem::path params_file;
  std::filesystem::path config_file;
  std::filesystem::path out_dir;
  double duration_s = kDefaultRandomGoalsDuration_s;
};

ResolvedReproduce resolveReproduce(const ReproduceOptions& options) {
  const std::vector<std::string>& names = reproduceNames();
  if (std::find(names.begin(), names.end(), options.name) == names.end()) {
    std::string known;
    for (const std::string& n : names) known += (known.empty() ? "" : ", ") + n;
    throw UsageError(fmt::format("unknown name '{}' (known: {})", options.name, known));
  }
  const std::filesystem::path out_dir =
      options.common.out_dir.empty() ? kReproduceDefaultOutRoot / options.name : options.common.out_dir;
  if (std::string problem = OutputDirectory::problemWith(out_dir); !problem.empty()) throw UsageError(problem);
  if (options.duration_s) {
    const double d = *options.duration_s;
    if (!std::isfinite(d) || d <= 0.0 || d > 3600.0) {
      throw UsageError(fmt::format("--duration: must be in (0, 3600] s, got {}", d));
    }
  }
  robot::RobotParameters parameters = loadCommonParameters(options.common);
  const std::filesystem::path config_file =
      options.config_file.empty() ? problems::defaultBattingConfigFile() : options.config_file;
  problems::BattingConfig config = problems::loadBattingConfig(config_file);
  for (const std::string table : {"table-5.1", "table-5.2", "table-5.3"}) {
    if (options.name != table && options.name != "all") continue;
    for (const TableRow& row : makeTable(table).rows) {
      try {
        validateClosedLoop(parameters, config, row.task, row.settings);
      } catch (const std::invalid_argument& error) {
        throw UsageError(error.what());
      }
    }
  }
  requireGnuplot();
  return ResolvedReproduce{options.name,
                           std::move(parameters),
                           std::move(config),
                           absoluteOrAsGiven(options.common.params_file),
                           absoluteOrAsGiven(config_file),
                           out_dir,
                           options.duration_s.value_or(kDefaultRandomGoalsDuration_s)};
}

// --- shared outputs ---------------------------------------------------------------------------

std::string configYaml(const ReproduceOptions& options, const ResolvedReproduce& run, const std::string& name,
                       const std::filesystem::path& out_dir) {
  std::string yaml = fmt::format(
      "# doggy reproduce: the fully resolved configuration of this run (doggy {}).\n"
      "command: reproduce\n"
      "doggy_version: {}\n"
      "name: {}\n"
      "options:\n"
      "  params: {}\n"
      "  out: {}\n"
      "  config: {}\n"
      "  seed: {}\n"
      "  duration_s: {}{}\n",
      doggyVersion(), doggyVersion(), name, yamlString(run.params_file.string()),
      yamlString(absoluteOrAsGiven(out_dir).string()), yamlString(run.config_file.string()), options.seed,
      run.duration_s, options.duration_s ? "" : "  # default (random-goals only)");
  if (name == "random-goals") {
    yaml += fmt::format(
        "random_goals:\n"
        "  joint_range_fraction: {}\n"
        "  hit_time_s: [{}, {}]\n"
        "  speed_mps: [{}, {}]\n"
        "  return_position_rad: {}\n"
        "  return_velocity_rad_per_s: {}\n"
        "  max_wait_after_hit_s: {}\n",
        kGoalRanges.joint_range_fraction, kGoalRanges.min_hit_time_s, kGoalRanges.max_hit_time_s,
        kGoalRanges.min_speed_mps, kGoalRanges.max_speed_mps,
        GoalSequenceSettings{}.return_position_rad, GoalSequenceSettings{}.return_velocity_rad_per_s,
        GoalSequenceSettings{}.max_wait_after_hit_s);
  }
  yaml += "robot_parameters:\n";
  yaml += indentLines(robot::formatParameters(run.parameters), "  ");
  yaml += "batting_config:\n";
  yaml += indentLines(problems::formatBattingConfig(run.config), "  ");
  return yaml;
}

Summary summaryHead(const std::string& name, bool ok, const ReproduceOptions& options) {
  Summary summary;
  summary["command"] = "reproduce";
  summary["name"] = name;
  summary["doggy_version"] = std::string(doggyVersion());
  summary["status"] = ok ? "ok" : "failure";
  summary["seed"] = options.seed;
  return summary;
}

void renderLogged(const OutputDirectory& out, const PngPlot& plot, const PlotData& data, spdlog::logger& log) {
  const std::string messages = renderPlot(out, plot, data);
  if (!messages.empty()) log.warn("reproduce: gnuplot: {}", distinctLines(messages));
}

// --- the tables -------------------------------------------------------------------------------

/// Runs one table into `out_dir`; returns whether every run was ok.
bool reproduceTable(const ReproduceOptions& options, const ResolvedReproduce& run, const std::string& name,
                    const std::filesystem::path& out_dir, spdlog::logger& log) {
  const Clock::time_point started = Clock::now();
  const Table table = makeTable(name);
  const OutputDirectory out = OutputDirectory::create(out_dir);
  out.writeFile("config.yaml", configYaml(options, run, name, out_dir));

  bool ok = true;
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  std::string markdown = fmt::format(
      "# {}\n\nThesis {}: {}. Our figures from `doggy reproduce {}`; "
      "head position p(t_d) in m and velocity v(t_d) in m/s at the hit sample.\n\n{}\n\n"
      "| row | controller | p(t_d) ours / m | p(t_d) thesis / m | v(t_d) ours / m s⁻¹ | v(t_d) thesis / m s⁻¹ "
      "| status |\n|---|---|---|---|---|---|---|\n",
      table.title, table.section, describeTask(table.rows.front().task), name, kEstimateNote);
  for (std::size_t i = 0; i < table.rows.size(); ++i) {
    const TableRow& row = table.rows[i];
    log.info("reproduce {}: row {}/{} '{}' ({})", name, i + 1, table.rows.size(), row.label,
             describeSettings(row.settings));
    const Clock::time_point row_started = Clock::now();
    const ClosedLoopResult result = runClosedLoop(run.parameters, run.config, row.task, row.settings);
    const double wall_time_s = secondsSince(row_started);
    ok = ok && result.ok();
    writeTrajectory(out, result, row.id + ".csv");
    renderLogged(out,
                 batPlot(row.id, fmt::format("doggy reproduce {}: {} — {}", name, row.label, describeTask(row.task)),
                         {row.task.hit_time_s}, result),
                 batPlotData(result), log);
    log.info("reproduce {}: '{}': {}; {:.2f} s", name, row.label, formatErrors(result), wall_time_s);
    if (!result.ok()) log.error("reproduce {}: '{}': {}: {}", name, row.label, result.status(), result.message());

    const std::string ours_p = result.achieved_position_m ? fmtVector(*result.achieved_position_m) : "—";
    const std::string ours_v = result.achieved_velocity_mps ? fmtVector(*result.achieved_velocity_mps) : "—";
    markdown += fmt::format("| {} | {} | {} | {} | {} | {} | {} |\n", row.label, describeSettings(row.settings),
                            ours_p, fmtVector(row.thesis_position_m), ours_v, fmtVector(row.thesis_velocity_mps),
                            result.status());
    nlohmann::ordered_json entry;
    entry["id"] = row.id;
    entry["label"] = row.label;
    entry["status"] = result.status();
    entry["message"] = result.message();
    entry["achieved_position_m"] = toJson(result.achieved_position_m);
    entry["achieved_velocity_mps"] = toJson(result.achieved_velocity_mps);
    entry["thesis_position_m"] = toJson(row.thesis_position_m);
    entry["thesis_velocity_mps"] = toJson(row.thesis_velocity_mps);
    entry["position_error_m"] = toJson(result.position_error_m);
    entry["velocity_error_mps"] = toJson(result.velocity_error_mps);
    entry["wall_time_s"] = wall_time_s;
    rows.push_back(std::move(entry));
  }
  markdown += "\nPer row: `<row>.csv` (trajectory, the layout of `doggy bat`'s trajectory.csv) and `<row>.png` "
              "(joint positions, velocities and torques, t_d marked).\n\n";
  for (const TableRow& row : table.rows) markdown += fmt::format("![{}]({}.png)\n", row.label, row.id);
  out.writeFile("report.md", markdown);

  Summary summary = summaryHead(name, ok, options);
  summary["rows"] = std::move(rows);
  summary["wall_time_s"] = secondsSince(started);
  writeSummary(out, summary);
  return ok;
}

// --- random goals -----------------------------------------------------------------------------

bool reproduceRandomGoals(const ReproduceOptions& options, const ResolvedReproduce& run,
                          const std::filesystem::path& out_dir, spdlog::logger& log) {
  const std::string name = "random-goals";
  const Clock::time_point started = Clock::now();
  const OutputDirectory out = OutputDirectory::create(out_dir);
  out.writeFile("config.yaml", configYaml(options, run, name, out_dir));

  GoalSequenceSettings settings;
  settings.loop = mpcSettings(true, true, false);
  settings.loop.duration_s = run.duration_s;
  problems::RandomTaskGenerator goals(run.parameters, options.seed, kGoalRanges);
  log.info("reproduce {}: {} s of random goals (seed {}), mpc tloc, nominal plant", name, run.duration_s,
           options.seed);
  const GoalSequenceResult sequence =
      runGoalSequence(run.parameters, run.config, [&goals] { return goals.next(); }, settings);
  const ClosedLoopResult& result = sequence.run;
  const bool ok = result.ok();
  if (!ok) log.error("reproduce {}: {}: {}", name, result.status(), result.message());

  Eigen::Vector3d sum_p = Eigen::Vector3d::Zero();
  Eigen::Vector3d sum_v = Eigen::Vector3d::Zero();
  int reached = 0;
  nlohmann::ordered_json per_goal = nlohmann::ordered_json::array();
  std::string goals_csv =
      "goal,issue_time_s,hit_time_s,t_d_s,p_d_x_m,p_d_y_m,p_d_z_m,v_d_x_mps,v_d_y_mps,v_d_z_mps,"
      "error_x_m,error_y_m,error_z_m,error_vx_mps,error_vy_mps,error_vz_mps\n";
  std::vector<double> hit_times_s;
  for (std::size_t i = 0; i < sequence.goals.size(); ++i) {
    const GoalOutcome& g = sequence.goals[i];
    if (!g.reached) continue;
    ++reached;
    sum_p += g.position_error_m.cwiseAbs();
    sum_v += g.velocity_error_mps.cwiseAbs();
    hit_times_s.push_back(g.hit_time_s);
    log.info("reproduce {}: goal {} issued at t = {:.3f} s, t_d = {:.3f} s: position error {} mm, velocity "
             "error {} m/s",
             name, i + 1, g.issue_time_s, g.task.hit_time_s, formatTriple(g.position_error_m, 1e3, "{:.2f}"),
             formatTriple(g.velocity_error_mps, 1.0, "{:.3f}"));
    nlohmann::ordered_json entry;
    entry["issue_time_s"] = g.issue_time_s;
    entry["hit_time_s"] = g.hit_time_s;
    entry["t_d_s"] = g.task.hit_time_s;
    entry["p_d_m"] = toJson(g.task.position_m);
    entry["v_d_mps"] = toJson(g.task.velocity_mps);
    entry["achieved_position_m"] = toJson(g.achieved_position_m);
    entry["achieved_velocity_mps"] = toJson(g.achieved_velocity_mps);
    entry["position_error_m"] = toJson(g.position_error_m);
    entry["velocity_error_mps"] = toJson(g.velocity_error_mps);
    per_goal.push_back(std::move(entry));
    goals_csv += fmt::format("{},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},"
                             "{:.9g},{:.9g},{:.9g}\n",
                             i + 1, g.issue_time_s, g.hit_time_s, g.task.hit_time_s, g.task.position_m.x(),
                             g.task.position_m.y(), g.task.position_m.z(), g.task.velocity_mps.x(),
                             g.task.velocity_mps.y(), g.task.velocity_mps.z(), g.position_error_m.x(),
                             g.position_error_m.y(), g.position_error_m.z(), g.velocity_error_mps.x(),
                             g.velocity_error_mps.y(), g.velocity_error_mps.z());
  }
  const double count = std::max(reached, 1);
  const Eigen::Vector3d mean_p = sum_p / count;
  const Eigen::Vector3d mean_v = sum_v / count;
  out.writeFile("goals.csv", goals_csv);
  writeTrajectory(out, result, name + ".csv");
  renderLogged(out,
               batPlot(name,
                       fmt::format("doggy reproduce random-goals: {} goals in {} s (seed {}), mpc tloc, nominal "
                                   "plant; mean |error| position {} mm, velocity {} m/s",
                                   reached, run.duration_s, options.seed, formatTriple(mean_p, 1e3, "{:.2f}"),
                                   formatTriple(mean_v, 1.0, "{:.3f}")),
                       hit_times_s, result),
               batPlotData(result), log);

  std::string markdown = fmt::format(
      "# Random goals (thesis §5.5.1, Fig. 5.4)\n\n"
      "{} s of random goals in one continuous MPC run (tloc, nominal plant, full model), seed {}. Each goal: "
      "joint angles drawn uniformly inside {:.0f} % of every joint range and mapped through the rigid "
      "kinematics to p_d (on the reachable head sphere, inside the joint limits); v_d tangent to the sphere "
      "in a uniformly random tangent direction with a speed uniform in [{}, {}] m/s; t_d uniform in "
      "[{}, {}] s from the moment the goal is issued. The next goal is issued once the robot has returned "
      "(|q_i| < {} rad, |dq_i/dt| < {} rad/s) or {} s after the hit. The thesis' goals are not published, so "
      "only the mean errors compare.\n\n{}\n\n"
      "| | ours | thesis |\n|---|---|---|\n"
      "| goals | {} | {} |\n"
      "| mean \\|Δp\\| / m | {} | {} |\n"
      "| mean \\|Δv\\| / m s⁻¹ | {} | {} |\n\n"
      "Per goal: goals.csv; the whole run: random-goals.csv and random-goals.png (hit times marked).\n\n"
      "![random goals](random-goals.png)\n",
      run.duration_s, options.seed, 100.0 * kGoalRanges.joint_range_fraction, kGoalRanges.min_speed_mps,
      kGoalRanges.max_speed_mps, kGoalRanges.min_hit_time_s, kGoalRanges.max_hit_time_s,
      settings.return_position_rad, settings.return_velocity_rad_per_s, settings.max_wait_after_hit_s, kEstimateNote, reached, kThesisGoals, fmtVector(mean_p),
      fmtVector(kThesisMeanPositionError_m), fmtVector(mean_v), fmtVector(kThesisMeanVelocityError_mps));
  out.writeFile("report.md", markdown);

  Summary summary = summaryHead(name, ok, options);
  summary["message"] = result.message();
  summary["duration_s"] = result.samples.empty() ? 0.0 : result.samples.back().time_s;
  summary["goals"] = reached;
  summary["thesis_goals"] = kThesisGoals;
  summary["mean_abs_position_error_m"] = toJson(mean_p);
  summary["mean_abs_velocity_error_mps"] = toJson(mean_v);
  summary["thesis_mean_abs_position_error_m"] = toJson(kThesisMeanPositionError_m);
  summary["thesis_mean_abs_velocity_error_mps"] = toJson(kThesisMeanVelocityError_mps);
  summary["per_goal"] = std::move(per_goal);
  summary["wall_time_s"] = secondsSince(started);
  writeSummary(out, summary);
  log.info("reproduce {}: {} goals, mean |error| position {} mm, velocity {} m/s (thesis: {} goals, {} mm, {} m/s)",
           name, reached, formatTriple(mean_p, 1e3, "{:.2f}"), formatTriple(mean_v, 1.0, "{:.3f}"), kThesisGoals,
           formatTriple(kThesisMeanPositionError_m, 1e3, "{:.2f}"),
           formatTriple(kThesisMeanVelocityError_mps, 1.0, "{:.3f}"));
  return ok;
}

bool reproduceOne(const ReproduceOptions& options, const ResolvedReproduce& run, const std::string& name,
                  const std::filesystem::path& out_dir, spdlog::logger& log) {
  if (name == "random-goals") return reproduceRandomGoals(options, run, out_dir, log);
  return reproduceTable(options, run, name, out_dir, log);
}

int reproduce(const ReproduceOptions& options, const ResolvedReproduce& run, spdlog::logger& log,
              Clock::time_point started) {
  log.info("reproduce {}: parameters {}, config {}, output {}", run.name, run.params_file.string(),
           run.config_file.string(), run.out_dir.string());
  bool ok = true;
  if (run.name != "all") {
    ok = reproduceOne(options, run, run.name, run.out_dir, log);
  } else {
    const OutputDirectory out = OutputDirectory::create(run.out_dir);
    std::string index = fmt::format("# doggy reproduce all\n\nThe simulation results of thesis §5.5, each in its "
                                    "folder.\n\n{}\n\n| name | status | wall time / s |\n|---|---|---|\n",
                                    kEstimateNote);
    nlohmann::ordered_json parts = nlohmann::ordered_json::array();
    for (const std::string& name : reproduceNames()) {
      if (name == "all") continue;
      const Clock::time_point part_started = Clock::now();
      const bool part_ok = reproduceOne(options, run, name, run.out_dir / name, log);
      const double seconds = secondsSince(part_started);
      ok = ok && part_ok;
      index += fmt::format("| [{0}]({0}/report.md) | {1} | {2:.1f} |\n", name, part_ok ? "ok" : "failure", seconds);
      parts.push_back({{"name", name}, {"status", part_ok ? "ok" : "failure"}, {"wall_time_s", seconds}});
    }
    out.writeFile("report.md", index);
    out.writeFile("config.yaml", configYaml(options, run, "all", run.out_dir));
    Summary summary = summaryHead("all", ok, options);
    summary["parts"] = std::move(parts);
    summary["wall_time_s"] = secondsSince(started);
    writeSummary(out, summary);
  }
  log.info("reproduce {}: wrote {} in {:.2f} s", run.name, run.out_dir.string(), secondsSince(started));
  return ok ? kExitOk : kExitFailure;
}

}  // namespace

const std::vector<std::string>& reproduceNames() {
  static const std::vector<std::string> names = {"table-5.1", "table-5.2", "table-5.3", "random-goals", "all"};
  return names;
}

int runReproduce(const ReproduceOptions& options, const CommandStreams& streams) {
  const Clock::time_point started = Clock::now();
  return runCommand<robot::ParameterError, problems::ConfigError, problems::TaskError, UsageError, PlotError>(
      "reproduce", streams, [&options] { return resolveReproduce(options); },
      [&](const ResolvedReproduce& run) {
        const std::shared_ptr<spdlog::logger> log = makeCommandLogger("reproduce", streams.err);
        return reproduce(options, run, *log, started);
      });
}

Subcommand addReproduceCommand(CLI::App& parent) {
  CLI::App* command = parent.add_subcommand(
      "reproduce",
      "Regenerate a simulation result of thesis §5.5 (table-5.1, table-5.2, table-5.3, random-goals, or all) "
      "into --out: report.md (our figures beside the thesis'), summary.json, config.yaml, per-row CSVs and "
      "plots.");
  auto options = std::make_shared<ReproduceOptions>();
  addCommonOptions(*command, options->common, kReproduceDefaultOutRoot / "<name>");
  options->common.out_dir.clear();  // resolved per name
  command->add_option("name", options->name, "table-5.1, table-5.2, table-5.3, random-goals or all")
      ->required()
      ->type_name("NAME");
  command
      ->add_option("--config", options->config_file,
                   fmt::format("batting config file (YAML in the problems/batting.yaml layout); default: {}",
                               problems::defaultBattingConfigFile().string()))
      ->type_name("FILE");
  command
      ->add_option("--seed", options->seed,
                   "seed of random-goals' goals, a non-negative integer; default: 1")
      ->type_name("N")
      ->check(nonNegativeInteger());
  command
      ->add_option_function<double>(
          "--duration", [options](const double& value) { options->duration_s = value; },
          fmt::format("random-goals: simulated time in s, in (0, 3600]; default: {}", kDefaultRandomGoalsDuration_s))
      ->type_name("SECONDS");
  command->footer(
      "Exit status: 0 success; 1 a run reported a solver or plant failure (everything is written) or an output "
      "could not be written; 2 unknown name, bad option value, parameter file or batting config, or gnuplot "
      "missing (nothing written). See experiments/src/reproduce_command.hpp for the files and summary keys.");
  return Subcommand{command, [options](const CommandStreams& streams) { return runReproduce(*options, streams); }};
}

}  // namespace doggy::experiments
