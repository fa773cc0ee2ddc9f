#include "reproduce_command.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <stdexcept>
#include <system_error>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <spdlog/spdlog.h>

#include "bat_outputs.hpp"
#include "calibrate_command.hpp"
#include "closed_loop.hpp"
#include "command_support.hpp"
#include "doggy/ball/ball_parameters.hpp"
#include "open_campus.hpp"
#include "reproduce_delay.hpp"
#include "reproduce_open_campus.hpp"
#include "doggy/calibration/calibration.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "doggy/problems/random_tasks.hpp"
#include "doggy/robot/parameters.hpp"
#include "doggy/solvers/solver_registry.hpp"
#include "excitation.hpp"
#include "json_summary.hpp"
#include "logging.hpp"
#include "output_directory.hpp"
#include "plot.hpp"
#include "simulate_command.hpp"
#include "task_options.hpp"
#include "version.hpp"
#include "yaml_text.hpp"

namespace doggy::experiments {
namespace {

const std::filesystem::path kReproduceDefaultOutRoot = "doggy-out/reproduce";
constexpr double kDefaultRandomGoalsDuration_s = 14.0;
// The wrong initial guess of the published calibration figures (scripts/calibration-figures.sh,
// docs/calibration.md): every estimated dynamics parameter 20 % off the truth.
constexpr double kCalibrationPerturbation = 0.2;

// random-goals (thesis §5.5.1): the documented choices of the goal generator
// (problems/random_tasks.hpp).
const problems::RandomTaskRanges kGoalRanges{};

// Thesis §5.5.1: mean absolute errors over the 8 goals of Fig. 5.4.
const Eigen::Vector3d kThesisMeanPositionError_m(0.0043, 0.0031, 0.0032);
const Eigen::Vector3d kThesisMeanVelocityError_mps(0.1221, 0.0350, 0.0664);
constexpr int kThesisGoals = 8;

// Thesis §4.4.1, Fig. 4.5: the filter's bearing positions "within a range of ±1°" (its bounds
// against SLoM's states: calibrate_command.hpp).
constexpr double kThesisBearingRange_deg = 1.0;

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

/// The task of Tables 5.1 and 5.2 (and of doggy reproduce delay).
problems::HitTask diagonalTask() {
  return makeTask(0.6, Eigen::Vector3d(0.0, 0.0, 2.0233), Eigen::Vector3d(1.7629, 1.7629, 0.0));
}

Table makeTable(const std::string& name) {
  const problems::HitTask diagonal = diagonalTask();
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
  double duration_s = kDefaultRandomGoalsDuration_s;  // random-goals
  double calibration_duration_s = 0.0;  // the calibration log
  std::vector<std::uint64_t> seeds;  // random-goals --seeds, in order; empty: the one --seed
};

/// Longest --seeds range: 1000 runs of 14 s of MPC are about an hour with tloc.
constexpr std::uint64_t kMaxSeeds = 1000;
/// Most open-campus throws: 100 000 are about 15 hours on the 2-core machine.
constexpr int kMaxOpenCampusThrows = 100000;

/// --seeds "A-B": A ≤ B, non-negative integers, at most kMaxSeeds of them (UsageError).
std::vector<std::uint64_t> parseSeedRange(const std::string& text) {
  const auto fail = [&text](const std::string& why) {
    return UsageError(fmt::format("--seeds: expected A-B with 0 <= A <= B and at most {} seeds, got '{}' ({})",
                                  kMaxSeeds, text, why));
  };
  const std::size_t dash = text.find('-');
  if (dash == std::string::npos || dash == 0 || dash + 1 == text.size()) throw fail("no A-B");
  std::uint64_t bounds[2] = {0, 0};
  const std::string parts[2] = {text.substr(0, dash), text.substr(dash + 1)};
  for (int i = 0; i < 2; ++i) {
    const std::string& part = parts[i];
    const char* end = part.data() + part.size();
    const auto [at, error] = std::from_chars(part.data(), end, bounds[i]);
    if (error != std::errc() || at != end) throw fail("'" + part + "' is not a non-negative integer in range");
  }
  if (bounds[0] > bounds[1]) throw fail("A > B");
  if (bounds[1] - bounds[0] >= kMaxSeeds) throw fail("too many seeds");
  std::vector<std::uint64_t> seeds;
  for (std::uint64_t s = bounds[0];; ++s) {
    seeds.push_back(s);
    if (s == bounds[1]) break;
  }
  return seeds;
}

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
  std::vector<std::uint64_t> seeds;
  if (!options.seeds.empty()) {
    if (options.name != "random-goals") throw UsageError("--seeds: only with random-goals");
    seeds = parseSeedRange(options.seeds);
  }
  if (options.solver != "tloc" && options.name != "random-goals") {
    throw UsageError("--solver: only with random-goals (the tables are the thesis' TLOC)");
  }
  if (options.throws && options.name != "open-campus" && options.name != "all") {
    throw UsageError("--throws: only with open-campus (or all)");
  }
  if (options.throws && (*options.throws < 1 || *options.throws > kMaxOpenCampusThrows)) {
    throw UsageError(fmt::format("--throws: must be in [1, {}], got {}", kMaxOpenCampusThrows, *options.throws));
  }
  if (solvers::findSolver(options.solver) == nullptr) {
    throw UsageError(fmt::format("--solver: unknown solver '{}' (known: {})", options.solver,
                                 fmt::join(solvers::registeredSolverNames(), ", ")));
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
  if (options.name == "open-campus" || options.name == "all") {
    parameters.requireCameras(options.common.params_file.string(),
                              "doggy reproduce open-campus needs the camera rig; robot/doggy.yaml has one");
  }
  requireGnuplot();
  return ResolvedReproduce{options.name,
                           std::move(parameters),
                           std::move(config),
                           absoluteOrAsGiven(options.common.params_file),
                           absoluteOrAsGiven(config_file),
                           out_dir,
                           options.duration_s.value_or(kDefaultRandomGoalsDuration_s),
                           options.duration_s.value_or(defaultExcitationDuration_s(Excitation::kCalibration)),
                           std::move(seeds)};
}

// --- shared outputs ---------------------------------------------------------------------------

/// The duration_s line of config.yaml: the value `name` runs with (random-goals' run, the
/// calibration log), or for all both defaults.
std::string durationYaml(const ReproduceOptions& options, const ResolvedReproduce& run, const std::string& name) {
  if (name == "calibration") return fmt::format("{}{}", run.calibration_duration_s, options.duration_s ? "" : "  # default");
  if (name == "all") {
    return options.duration_s
               ? fmt::format("{}  # random-goals and calibration", *options.duration_s)
               : fmt::format("null  # default: {} (random-goals), {} (calibration)", run.duration_s,
                             run.calibration_duration_s);
  }
  return fmt::format("{}{}", run.duration_s, options.duration_s ? "" : "  # default (random-goals only)");
}

/// The commands the calibration entry runs in-process, as a user would type them.
std::string calibrationSimulateCommand(const ReproduceOptions& options, const ResolvedReproduce& run,
                                       const std::filesystem::path& out_dir) {
  return fmt::format("doggy simulate --excitation calibration --model bearing --coriolis off --sensor-noise on "
                     "--duration {} --seed {} --params {} --out {}",
                     run.calibration_duration_s, options.seed, run.params_file.string(),
                     (out_dir / "simulate").string());
}

std::string calibrationCalibrateCommand(const ResolvedReproduce& run, const std::filesystem::path& out_dir) {
  return fmt::format("doggy calibrate --log {} --model bearing --coriolis off --perturb {} --params {} --truth {} --out {}",
                     (out_dir / "simulate" / "log.csv").string(), kCalibrationPerturbation, run.params_file.string(),
                     run.params_file.string(), (out_dir / "calibrate").string());
}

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
      "  duration_s: {}\n",
      doggyVersion(), doggyVersion(), name, yamlString(run.params_file.string()),
      yamlString(absoluteOrAsGiven(out_dir).string()), yamlString(run.config_file.string()), options.seed,
      durationYaml(options, run, name));
  if (name == "random-goals") {
    yaml += fmt::format("  solver: {}\n", options.solver);
    if (!run.seeds.empty()) yaml += fmt::format("  seeds: [{}, {}]\n", run.seeds.front(), run.seeds.back());
  }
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
  if (name == "calibration") {
    yaml += fmt::format(
        "calibration:             # scripts/calibration-figures.sh's bearing case, in-process\n"
        "  excitation: calibration\n"
        "  duration_s: {}\n"
        "  model: bearing         # simulated and identified\n"
        "  coriolis: \"off\"       # in the plant and the calibrated model: a log the model fits (docs/calibration.md)\n"
        "  sensor_noise: \"on\"\n"
        "  sensor_noise_seed: {}  # --seed\n"
        "  perturb: {}           # the initial guess: every estimated dynamics parameter this fraction off\n"
        "  truth: {}\n"
        "  simulate: {}\n"
        "  calibrate: {}\n",
        run.calibration_duration_s, options.seed, kCalibrationPerturbation, yamlString(run.params_file.string()),
        yamlString(calibrationSimulateCommand(options, run, out_dir)),
        yamlString(calibrationCalibrateCommand(run, out_dir)));
  }
  yaml += "robot_parameters:\n";
  yaml += indentLines(robot::formatParameters(run.parameters), "  ");
  if (name == "calibration") return yaml;  // no batting task in it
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

/// The files of every reproduce part: the output set's core.
const std::vector<std::string> kReportOutputs = {"config.yaml", "report.md", "summary.json"};

/// Every file a table writes: the core and each row's trajectory and plot.
std::vector<std::string> tableOutputs(const Table& table) {
  std::vector<std::string> names = kReportOutputs;
  for (const TableRow& row : table.rows) {
    names.push_back(row.id + ".csv");
    for (std::string& name : plotFileNames(row.id)) names.push_back(std::move(name));
  }
  return names;
}

/// Every file random-goals writes, with one seed or many (one folder may hold either).
std::vector<std::string> randomGoalsOutputs() {
  std::vector<std::string> names = kReportOutputs;
  for (const char* name : {"goals.csv", "random-goals.csv", "solves.csv", "seeds.csv"}) names.emplace_back(name);
  for (std::string& name : plotFileNames("random-goals")) names.push_back(std::move(name));
  return names;
}

/// Runs one table into `out_dir`; returns whether every run was ok.
bool reproduceTable(const ReproduceOptions& options, const ResolvedReproduce& run, const std::string& name,
                    const std::filesystem::path& out_dir, spdlog::logger& log) {
  const Clock::time_point started = Clock::now();
  const Table table = makeTable(name);
  OutputDirectory out = OutputDirectory::create(out_dir, tableOutputs(table));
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
    entry["policy_guard"] = policyGuardJson(result);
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
  out.commit();
  return ok;
}

// --- random goals -----------------------------------------------------------------------------

GoalSequenceSettings randomGoalsSettings(const ResolvedReproduce& run, const std::string& solver) {
  GoalSequenceSettings settings;
  settings.loop = mpcSettings(true, true, false);
  settings.loop.solver = solver;
  settings.loop.duration_s = run.duration_s;
  return settings;
}

/// One random-goals run: the goals of `seed` in one continuous MPC run.
GoalSequenceResult runRandomGoals(const ResolvedReproduce& run, const GoalSequenceSettings& settings,
                                  std::uint64_t seed) {
  problems::RandomTaskGenerator generator(run.parameters, seed, kGoalRanges);
  return runGoalSequence(run.parameters, run.config, [&generator] { return generator.next(); }, settings);
}

/// The first line of a random-goals report: whether the run succeeded, its failed solves and its
/// limit figures.
std::string runStatusLine(const ClosedLoopResult& result) {
  const double excess_rad = result.jointLimitExcess_rad();
  return fmt::format("Status: **{}**: {} of {} solves failed{}; {} policies refused by the guard{}; max |u| "
                     "commanded {:.3g} N m ({:.3g} N m over τ_lim); joint range {}.",
                     result.ok() ? "ok" : result.status(), result.failed_solves, result.solves.size(),
                     result.failed_solves > 0 ? " (first: " + result.first_solver_failure + ")" : std::string(),
                     result.refused_policies,
                     result.refused_policies > 0
                         ? fmt::format(" (the previous policy went on {} times, the pose was held {} times; first: {})",
                                       result.kept_policies, result.hold_pose_entries, result.first_refusal)
                         : std::string(),
                     result.maxAbsTorqueCommand_Nm(), std::max(0.0, result.max_torque_over_limit_Nm),
                     excess_rad > 0.0 ? fmt::format("exceeded by {:.3g} rad", excess_rad) : std::string("kept"));
}

nlohmann::ordered_json goalJson(const GoalOutcome& g) {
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
  return entry;
}

/// goals.csv's row of goal `number` (counted from 1).
std::string goalCsvRow(std::size_t number, const GoalOutcome& g) {
  return fmt::format("{},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},"
                     "{:.9g},{:.9g},{:.9g}\n",
                     number, g.issue_time_s, g.hit_time_s, g.task.hit_time_s, g.task.position_m.x(),
                     g.task.position_m.y(), g.task.position_m.z(), g.task.velocity_mps.x(),
                     g.task.velocity_mps.y(), g.task.velocity_mps.z(), g.position_error_m.x(),
                     g.position_error_m.y(), g.position_error_m.z(), g.velocity_error_mps.x(),
                     g.velocity_error_mps.y(), g.velocity_error_mps.z());
}

/// The goals the run reached (those it ended before are left out): their mean absolute errors,
/// compared with the thesis' Fig. 5.4, and their records for summary.json and goals.csv.
struct ReachedGoals {
  int count = 0;
  Eigen::Vector3d mean_abs_position_error_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d mean_abs_velocity_error_mps = Eigen::Vector3d::Zero();
  nlohmann::ordered_json per_goal = nlohmann::ordered_json::array();
  std::string goals_csv =
      "goal,issue_time_s,hit_time_s,t_d_s,p_d_x_m,p_d_y_m,p_d_z_m,v_d_x_mps,v_d_y_mps,v_d_z_mps,"
      "error_x_m,error_y_m,error_z_m,error_vx_mps,error_vy_mps,error_vz_mps\n";
  std::vector<double> hit_times_s;
};

/// Logs each reached goal's errors as it tallies them (with `log_goals`).
ReachedGoals tallyReachedGoals(const GoalSequenceResult& sequence, const std::string& name, spdlog::logger& log,
                               bool log_goals = true) {
  ReachedGoals goals;
  Eigen::Vector3d sum_p = Eigen::Vector3d::Zero();
  Eigen::Vector3d sum_v = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < sequence.goals.size(); ++i) {
    const GoalOutcome& g = sequence.goals[i];
    if (!g.reached) continue;
    ++goals.count;
    sum_p += g.position_error_m.cwiseAbs();
    sum_v += g.velocity_error_mps.cwiseAbs();
    goals.hit_times_s.push_back(g.hit_time_s);
    if (log_goals) log.info("reproduce {}: goal {} issued at t = {:.3f} s, t_d = {:.3f} s: position error {} mm, velocity "
             "error {} m/s",
             name, i + 1, g.issue_time_s, g.task.hit_time_s, formatTriple(g.position_error_m, 1e3, "{:.2f}"),
             formatTriple(g.velocity_error_mps, 1.0, "{:.3f}"));
    goals.per_goal.push_back(goalJson(g));
    goals.goals_csv += goalCsvRow(i + 1, g);
  }
  const double count = std::max(goals.count, 1);
  goals.mean_abs_position_error_m = sum_p / count;
  goals.mean_abs_velocity_error_mps = sum_v / count;
  return goals;
}

std::string randomGoalsReport(const ReproduceOptions& options, const ResolvedReproduce& run,
                              const GoalSequenceSettings& settings, const ReachedGoals& goals,
                              const std::string& status_line) {
  return fmt::format(
      "# Random goals (thesis §5.5.1, Fig. 5.4)\n\n"
      "{}\n\n"
      "{} s of random goals in one continuous MPC run ({}, nominal plant, full model), seed {}. Each goal: "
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
      status_line, run.duration_s, options.solver, options.seed, 100.0 * kGoalRanges.joint_range_fraction,
      kGoalRanges.min_speed_mps,
      kGoalRanges.max_speed_mps, kGoalRanges.min_hit_time_s, kGoalRanges.max_hit_time_s,
      settings.return_position_rad, settings.return_velocity_rad_per_s, settings.max_wait_after_hit_s, kEstimateNote,
      goals.count, kThesisGoals, fmtVector(goals.mean_abs_position_error_m), fmtVector(kThesisMeanPositionError_m),
      fmtVector(goals.mean_abs_velocity_error_mps), fmtVector(kThesisMeanVelocityError_mps));
}

/// summary.json without its wall time.
Summary randomGoalsSummary(const std::string& name, const ReproduceOptions& options, const ClosedLoopResult& result,
                           ReachedGoals& goals) {
  Summary summary = summaryHead(name, result.ok(), options);
  summary["message"] = result.message();
  summary["solver"] = options.solver;
  summary["duration_s"] = result.samples.empty() ? 0.0 : result.samples.back().time_s;
  summary["solves"] = result.solves.size();
  summary["failed_solves"] = result.failed_solves;
  summary["policy_guard"] = policyGuardJson(result);
  summary["max_abs_torque_command_Nm"] = result.maxAbsTorqueCommand_Nm();
  summary["max_torque_over_limit_Nm"] = result.max_torque_over_limit_Nm;
  summary["max_joint_limit_excess_rad"] = result.jointLimitExcess_rad();
  summary["goals"] = goals.count;
  summary["thesis_goals"] = kThesisGoals;
  summary["mean_abs_position_error_m"] = toJson(goals.mean_abs_position_error_m);
  summary["mean_abs_velocity_error_mps"] = toJson(goals.mean_abs_velocity_error_mps);
  summary["thesis_mean_abs_position_error_m"] = toJson(kThesisMeanPositionError_m);
  summary["thesis_mean_abs_velocity_error_mps"] = toJson(kThesisMeanVelocityError_mps);
  summary["per_goal"] = std::move(goals.per_goal);
  return summary;
}

bool reproduceRandomGoals(const ReproduceOptions& options, const ResolvedReproduce& run,
                          const std::filesystem::path& out_dir, spdlog::logger& log) {
  const std::string name = "random-goals";
  const Clock::time_point started = Clock::now();
  OutputDirectory out = OutputDirectory::create(out_dir, randomGoalsOutputs());
  out.writeFile("config.yaml", configYaml(options, run, name, out_dir));

  const GoalSequenceSettings settings = randomGoalsSettings(run, options.solver);
  log.info("reproduce {}: {} s of random goals (seed {}), mpc {}, nominal plant", name, run.duration_s,
           options.seed, options.solver);
  const GoalSequenceResult sequence = runRandomGoals(run, settings, options.seed);
  const ClosedLoopResult& result = sequence.run;
  const bool ok = result.ok();
  if (!ok) log.error("reproduce {}: {}: {}", name, result.status(), result.message());

  ReachedGoals goals = tallyReachedGoals(sequence, name, log);
  const Eigen::Vector3d& mean_p = goals.mean_abs_position_error_m;
  const Eigen::Vector3d& mean_v = goals.mean_abs_velocity_error_mps;
  out.writeFile("goals.csv", goals.goals_csv);
  writeTrajectory(out, result, name + ".csv");
  writeSolves(out, result, "solves.csv");
  renderLogged(out,
               batPlot(name,
                       fmt::format("doggy reproduce random-goals: {} goals in {} s (seed {}), mpc {}, nominal "
                                   "plant; mean |error| position {} mm, velocity {} m/s",
                                   goals.count, run.duration_s, options.seed, options.solver,
                                   formatTriple(mean_p, 1e3, "{:.2f}"),
                                   formatTriple(mean_v, 1.0, "{:.3f}")),
                       goals.hit_times_s, result),
               batPlotData(result), log);
  out.writeFile("report.md", randomGoalsReport(options, run, settings, goals, runStatusLine(result)));

  Summary summary = randomGoalsSummary(name, options, result, goals);
  summary["wall_time_s"] = secondsSince(started);
  writeSummary(out, summary);
  out.commit();
  log.info("reproduce {}: {} goals, mean |error| position {} mm, velocity {} m/s (thesis: {} goals, {} mm, {} m/s)",
           name, goals.count, formatTriple(mean_p, 1e3, "{:.2f}"), formatTriple(mean_v, 1.0, "{:.3f}"), kThesisGoals,
           formatTriple(kThesisMeanPositionError_m, 1e3, "{:.2f}"),
           formatTriple(kThesisMeanVelocityError_mps, 1.0, "{:.3f}"));
  return ok;
}

// --- random goals over many seeds -------------------------------------------------------------

/// One seed's run, as seeds.csv and summary.json give it.
struct SeedOutcome {
  std::uint64_t seed = 0;
  std::string status;
  std::size_t solves = 0;
  int failed_solves = 0;
  int refused_policies = 0;
  int hold_pose_entries = 0;
  int first_policy_resolves = 0;
  int goals = 0;
  Eigen::Vector3d mean_abs_position_error_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d mean_abs_velocity_error_mps = Eigen::Vector3d::Zero();
  double max_abs_torque_command_Nm = 0.0;
  double max_torque_over_limit_Nm = 0.0;
  double max_joint_limit_excess_rad = 0.0;
};

SeedOutcome seedOutcome(std::uint64_t seed, const GoalSequenceResult& sequence, spdlog::logger& log) {
  const ClosedLoopResult& result = sequence.run;
  const ReachedGoals goals = tallyReachedGoals(sequence, "random-goals", log, false);
  return SeedOutcome{seed,
                     result.ok() ? "ok" : result.status(),
                     result.solves.size(),
                     result.failed_solves,
                     result.refused_policies,
                     result.hold_pose_entries,
                     result.first_policy_resolves,
                     goals.count,
                     goals.mean_abs_position_error_m,
                     goals.mean_abs_velocity_error_mps,
                     result.maxAbsTorqueCommand_Nm(),
                     std::max(0.0, result.max_torque_over_limit_Nm),
                     result.jointLimitExcess_rad()};
}

std::string seedsCsv(const std::vector<SeedOutcome>& outcomes) {
  std::string csv =
      "seed,status,solves,failed_solves,refused_policies,hold_pose_entries,goals,mean_abs_error_x_m,mean_abs_error_y_m,mean_abs_error_z_m,"
      "mean_abs_error_vx_mps,mean_abs_error_vy_mps,mean_abs_error_vz_mps,max_abs_torque_command_Nm,"
      "max_torque_over_limit_Nm,max_joint_limit_excess_rad\n";
  for (const SeedOutcome& o : outcomes) {
    csv += fmt::format("{},{},{},{},{},{},{},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g}\n",
                       o.seed, o.status, o.solves, o.failed_solves, o.refused_policies, o.hold_pose_entries, o.goals, o.mean_abs_position_error_m.x(),
                       o.mean_abs_position_error_m.y(), o.mean_abs_position_error_m.z(),
                       o.mean_abs_velocity_error_mps.x(), o.mean_abs_velocity_error_mps.y(),
                       o.mean_abs_velocity_error_mps.z(), o.max_abs_torque_command_Nm, o.max_torque_over_limit_Nm,
                       o.max_joint_limit_excess_rad);
  }
  return csv;
}

/// The figures over all seeds: the failed ones, and the worst of each column.
struct SeedTotals {
  int failed_seeds = 0;
  int failed_solves = 0;
  int refused_policies = 0;
  int hold_pose_entries = 0;
  int first_policy_resolves = 0;
  double max_abs_torque_command_Nm = 0.0;
  double max_torque_over_limit_Nm = 0.0;
  double max_joint_limit_excess_rad = 0.0;
  Eigen::Vector3d worst_position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d worst_velocity_mps = Eigen::Vector3d::Zero();
};

SeedTotals seedTotals(const std::vector<SeedOutcome>& outcomes) {
  SeedTotals t;
  for (const SeedOutcome& o : outcomes) {
    t.failed_seeds += o.status == "ok" ? 0 : 1;
    t.failed_solves += o.failed_solves;
    t.refused_policies += o.refused_policies;
    t.hold_pose_entries += o.hold_pose_entries;
    t.first_policy_resolves += o.first_policy_resolves;
    t.max_abs_torque_command_Nm = std::max(t.max_abs_torque_command_Nm, o.max_abs_torque_command_Nm);
    t.max_torque_over_limit_Nm = std::max(t.max_torque_over_limit_Nm, o.max_torque_over_limit_Nm);
    t.max_joint_limit_excess_rad = std::max(t.max_joint_limit_excess_rad, o.max_joint_limit_excess_rad);
    t.worst_position_m = t.worst_position_m.cwiseMax(o.mean_abs_position_error_m);
    t.worst_velocity_mps = t.worst_velocity_mps.cwiseMax(o.mean_abs_velocity_error_mps);
  }
  return t;
}

std::string seedsReport(const ReproduceOptions& options, const ResolvedReproduce& run,
                        const std::vector<SeedOutcome>& outcomes, const SeedTotals& t) {
  std::string md = fmt::format(
      "# Random goals over seeds {}–{} (thesis §5.5.1)\n\n"
      "Status: **{}**: {} of {} seeds failed, {} solves failed in all; the policy guard refused {} policies and held "
      "the pose {} times ({} refused first policies solved again); max |u| commanded {:.3g} N m ({:.3g} N m over τ_lim); joint range {}. Worst per-axis mean "
      "error over the seeds: {} mm, {} m/s.\n\n"
      "Each seed: {} s of random goals in one continuous MPC run ({}, nominal plant, full model), as "
      "`doggy reproduce random-goals --seed S` runs it. Per seed: seeds.csv.\n\n"
      "| seed | status | failed solves | refused / held | goals | mean \\|Δp\\| x/y/z (mm) | mean \\|Δv\\| x/y/z "
      "(m/s) | max \\|u\\| (N m) | joint excess (rad) |\n|---|---|---|---|---|---|---|---|---|\n",
      run.seeds.front(), run.seeds.back(), t.failed_seeds == 0 ? "ok" : "failure", t.failed_seeds, outcomes.size(),
      t.failed_solves, t.refused_policies, t.hold_pose_entries, t.first_policy_resolves, t.max_abs_torque_command_Nm,
      t.max_torque_over_limit_Nm,
      t.max_joint_limit_excess_rad > 0.0 ? fmt::format("exceeded by up to {:.3g} rad", t.max_joint_limit_excess_rad)
                                         : std::string("kept in every seed"),
      formatTriple(t.worst_position_m, 1e3, "{:.2f}"), formatTriple(t.worst_velocity_mps, 1.0, "{:.3f}"),
      run.duration_s, options.solver);
  for (const SeedOutcome& o : outcomes) {
    md += fmt::format("| {} | {} | {} of {} | {} / {} | {} | {} | {} | {:.3g} | {:.3g} |\n", o.seed, o.status,
                      o.failed_solves, o.solves, o.refused_policies, o.hold_pose_entries, o.goals, formatTriple(o.mean_abs_position_error_m, 1e3, "{:.2f}"),
                      formatTriple(o.mean_abs_velocity_error_mps, 1.0, "{:.3f}"), o.max_abs_torque_command_Nm,
                      o.max_joint_limit_excess_rad);
  }
  return md;
}

Summary seedsSummary(const ReproduceOptions& options, const ResolvedReproduce& run,
                     const std::vector<SeedOutcome>& outcomes, const SeedTotals& t) {
  Summary summary = summaryHead("random-goals", t.failed_seeds == 0, options);
  summary["solver"] = options.solver;
  summary["seeds"] = {run.seeds.front(), run.seeds.back()};
  summary["failed_seeds"] = t.failed_seeds;
  summary["failed_solves"] = t.failed_solves;
  summary["refused_policies"] = t.refused_policies;
  summary["hold_pose_entries"] = t.hold_pose_entries;
  summary["first_policy_resolves"] = t.first_policy_resolves;
  summary["max_abs_torque_command_Nm"] = t.max_abs_torque_command_Nm;
  summary["max_torque_over_limit_Nm"] = t.max_torque_over_limit_Nm;
  summary["max_joint_limit_excess_rad"] = t.max_joint_limit_excess_rad;
  summary["worst_mean_abs_position_error_m"] = toJson(t.worst_position_m);
  summary["worst_mean_abs_velocity_error_mps"] = toJson(t.worst_velocity_mps);
  nlohmann::ordered_json per_seed = nlohmann::ordered_json::array();
  for (const SeedOutcome& o : outcomes) {
    per_seed.push_back({{"seed", o.seed},
                        {"status", o.status},
                        {"solves", o.solves},
                        {"failed_solves", o.failed_solves},
                        {"refused_policies", o.refused_policies},
                        {"hold_pose_entries", o.hold_pose_entries},
                        {"first_policy_resolves", o.first_policy_resolves},
                        {"goals", o.goals},
                        {"mean_abs_position_error_m", toJson(o.mean_abs_position_error_m)},
                        {"mean_abs_velocity_error_mps", toJson(o.mean_abs_velocity_error_mps)},
                        {"max_abs_torque_command_Nm", o.max_abs_torque_command_Nm},
                        {"max_torque_over_limit_Nm", o.max_torque_over_limit_Nm},
                        {"max_joint_limit_excess_rad", o.max_joint_limit_excess_rad}});
  }
  summary["per_seed"] = std::move(per_seed);
  return summary;
}

bool reproduceRandomGoalSeeds(const ReproduceOptions& options, const ResolvedReproduce& run,
                              const std::filesystem::path& out_dir, spdlog::logger& log) {
  const Clock::time_point started = Clock::now();
  const GoalSequenceSettings settings = randomGoalsSettings(run, options.solver);
  std::vector<SeedOutcome> outcomes;
  for (const std::uint64_t seed : run.seeds) {
    outcomes.push_back(seedOutcome(seed, runRandomGoals(run, settings, seed), log));
    const SeedOutcome& o = outcomes.back();
    const double elapsed_s = secondsSince(started);
    const double eta_s = elapsed_s / static_cast<double>(outcomes.size()) *
                         static_cast<double>(run.seeds.size() - outcomes.size());
    const std::string line = fmt::format(
        "reproduce random-goals: [{}/{}] seed {}: {}, {} of {} solves failed, {} refused, mean |error| {} mm, {} m/s; "
        "ETA {}",
        outcomes.size(), run.seeds.size(), seed, o.status, o.failed_solves, o.solves, o.refused_policies,
        formatTriple(o.mean_abs_position_error_m, 1e3, "{:.2f}"), formatTriple(o.mean_abs_velocity_error_mps, 1.0, "{:.3f}"),
        durationText(eta_s));
    if (o.status == "ok") {
      log.info("{}", line);
    } else {
      log.error("{}", line);
    }
  }
  const SeedTotals totals = seedTotals(outcomes);
  OutputDirectory out = OutputDirectory::create(out_dir, randomGoalsOutputs());
  out.writeFile("config.yaml", configYaml(options, run, "random-goals", out_dir));
  out.writeFile("seeds.csv", seedsCsv(outcomes));
  out.writeFile("report.md", seedsReport(options, run, outcomes, totals));
  Summary summary = seedsSummary(options, run, outcomes, totals);
  summary["wall_time_s"] = secondsSince(started);
  writeSummary(out, summary);
  out.commit();
  log.info("reproduce random-goals: {} of {} seeds failed, {} solves failed, {} policies refused", totals.failed_seeds,
           outcomes.size(), totals.failed_solves, totals.refused_policies);
  return totals.failed_seeds == 0;
}

// --- calibration and state estimation (thesis ch. 4) --------------------------------------------

/// A summary.json the sub-commands wrote: the one record of their results. Null when there is
/// none (the command stopped before writing it) or it does not parse.
nlohmann::ordered_json readSummaryFile(const std::filesystem::path& file) {
  std::ifstream stream(file, std::ios::binary);
  if (!stream) return nullptr;
  nlohmann::ordered_json summary = nlohmann::ordered_json::parse(stream, nullptr, false);
  return summary.is_discarded() ? nlohmann::ordered_json(nullptr) : summary;
}

/// `value` (a number or null) in `format`, times `scale`, or "—".
std::string formatJsonNumber(const nlohmann::ordered_json& value, const char* format, double scale = 1.0) {
  if (!value.is_number()) return "—";
  return fmt::format(fmt::runtime(format), scale * value.get<double>());
}

std::string formatJsonTriple(const nlohmann::ordered_json& values, const char* format, double scale) {
  if (!values.is_array() || values.size() != 3) return "—";
  return fmt::format("({}, {}, {})", formatJsonNumber(values[0], format, scale),
                     formatJsonNumber(values[1], format, scale), formatJsonNumber(values[2], format, scale));
}

/// `summary[key]…` along `keys`, or null where a key is missing.
nlohmann::ordered_json jsonAt(const nlohmann::ordered_json& summary, std::initializer_list<const char*> keys) {
  const nlohmann::ordered_json* node = &summary;
  for (const char* key : keys) {
    if (!node->is_object() || !node->contains(key)) return nullptr;
    node = &(*node)[key];
  }
  return *node;
}

/// doggy simulate's options for the calibration log: scripts/calibration-figures.sh's bearing case
/// (the thesis' model neglects the Coriolis terms: plant and calibrated model leave them out),
/// seeded by --seed.
SimulateOptions calibrationSimulateOptions(const ReproduceOptions& options, const ResolvedReproduce& run,
                                           const std::filesystem::path& out_dir) {
  SimulateOptions simulate;
  simulate.common.params_file = options.common.params_file;
  simulate.common.out_dir = out_dir / "simulate";
  simulate.input.input = "calibration";
  simulate.input.duration_s = run.calibration_duration_s;
  simulate.model = "bearing";
  simulate.coriolis = false;
  simulate.static_friction = false;
  simulate.sensor_noise = true;
  simulate.seed = options.seed;
  return simulate;
}

/// doggy calibrate's options: the bearing model from a guess 20 % off the parameters the log was
/// simulated with, which are the truth it is compared with.
CalibrateOptions calibrationCalibrateOptions(const ReproduceOptions& options, const std::filesystem::path& out_dir) {
  CalibrateOptions calibrate;
  calibrate.common.params_file = options.common.params_file;
  calibrate.common.out_dir = out_dir / "calibrate";
  calibrate.log_file = out_dir / "simulate" / "log.csv";
  calibrate.model = "bearing";
  calibrate.coriolis = false;  // as the log's plant: the model fits the log
  calibrate.truth_file = options.common.params_file;
  calibrate.perturb = kCalibrationPerturbation;
  return calibrate;
}

/// The parameter table (true, initial, estimate, σ, error, z) from calibrate's summary.json, and
/// its extremes.
struct ParameterTable {
  std::string markdown;
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  nlohmann::ordered_json max_relative_error = nullptr;  // {name, value}
  nlohmann::ordered_json max_abs_z_score = nullptr;     // {name, value}
  int within_3_sigma = 0;
  int count = 0;
};

ParameterTable parameterTable(const robot::RobotParameters& truth, const nlohmann::ordered_json& calibrated) {
  ParameterTable table;
  table.markdown =
      "| parameter | true | initial | estimate | σ | relative error | z = (estimate − true) / σ |\n"
      "|---|---|---|---|---|---|---|\n";
  double largest_relative = -1.0, largest_z = -1.0;
  for (const auto& [name, true_value] : calibration::estimatedValues(truth, calibration::CalibrationModelKind::kBearing)) {
    const nlohmann::ordered_json estimate = jsonAt(calibrated, {"parameters", name.c_str()});
    if (estimate.is_null()) continue;
    const nlohmann::ordered_json relative = jsonAt(calibrated, {"relative_error", name.c_str()});
    const nlohmann::ordered_json absolute = jsonAt(calibrated, {"absolute_error", name.c_str()});
    const nlohmann::ordered_json z = jsonAt(calibrated, {"z_score", name.c_str()});
    ++table.count;
    if (relative.is_number() && relative.get<double>() > largest_relative) {
      largest_relative = relative.get<double>();
      table.max_relative_error = {{"name", name}, {"value", relative}};
    }
    if (z.is_number()) {
      if (std::abs(z.get<double>()) <= 3.0) ++table.within_3_sigma;
      if (std::abs(z.get<double>()) > largest_z) {
        largest_z = std::abs(z.get<double>());
        table.max_abs_z_score = {{"name", name}, {"value", z}};
      }
    }
    // A true value of 0 (a bias, a rotation-vector component) has no relative error: its
    // absolute error stands in the column instead.
    const std::string error = relative.is_number() ? formatJsonNumber(relative, "{:.2e}")
                              : absolute.is_number() ? formatJsonNumber(absolute, "{:.2e}") + " (absolute)"
                                                     : "—";
    table.markdown += fmt::format("| `{}` | {:.6g} | {} | {} | {} | {} | {} |\n", name, true_value,
                                  formatJsonNumber(estimate["initial_value"], "{:.6g}"),
                                  formatJsonNumber(estimate["value"], "{:.6g}"),
                                  formatJsonNumber(estimate["standard_deviation"], "{:.3g}"), error,
                                  formatJsonNumber(z, "{:+.2f}"));
    table.rows.push_back({{"name", name},
                          {"true_value", true_value},
                          {"initial_value", estimate["initial_value"]},
                          {"value", estimate["value"]},
                          {"standard_deviation", estimate["standard_deviation"]},
                          {"relative_error", relative},
                          {"absolute_error", absolute},
                          {"z_score", z}});
  }
  return table;
}

/// "within" or "above" a thesis bound, for the report.
std::string againstBound(const nlohmann::ordered_json& ours, double bound) {
  if (!ours.is_number()) return "";
  return ours.get<double>() < bound ? " (within the thesis' bound)" : " (above the thesis' bound)";
}

/// A command run in-process: its exit status, its wall time and the summary.json it wrote (null
/// when it did not run or wrote none).
struct CommandRun {
  int exit_status = kExitFailure;
  double wall_time_s = 0.0;
  nlohmann::ordered_json summary = nullptr;
};

/// The calibration entry's two commands and what they add up to.
struct CalibrationOutcome {
  CommandRun simulate;
  CommandRun calibrate;  // only on a complete log
  bool identified = false;
  bool ok = false;
  std::string message;  // "" or why it failed
};

/// "" when the log was simulated and the model identified, else which command failed and how.
std::string calibrationFailure(const CalibrationOutcome& outcome) {
  const nlohmann::ordered_json& simulated = outcome.simulate.summary;
  const nlohmann::ordered_json& calibrated = outcome.calibrate.summary;
  std::string message;
  if (outcome.simulate.exit_status != kExitOk) {
    message = fmt::format("doggy simulate exited with status {} ({}); no calibration", outcome.simulate.exit_status,
                          jsonAt(simulated, {"status"}).is_string() ? jsonAt(simulated, {"status"}).get<std::string>()
                                                                    : "no summary.json");
  } else if (!outcome.ok) {
    message = fmt::format("doggy calibrate exited with status {}: {}, not identified{}", outcome.calibrate.exit_status,
                          jsonAt(calibrated, {"status"}).is_string() ? jsonAt(calibrated, {"status"}).get<std::string>()
                                                                     : "no summary.json",
                          jsonAt(calibrated, {"covariance_message"}).is_string()
                              ? " (" + jsonAt(calibrated, {"covariance_message"}).get<std::string>() + ")"
                              : "");
  }
  return message;
}

/// 1. the calibration log, as `doggy simulate` writes it; 2. the calibration, as `doggy calibrate`
/// runs it (only on a complete log).
CalibrationOutcome runCalibrationCommands(const ReproduceOptions& options, const ResolvedReproduce& run,
                                          const std::filesystem::path& out_dir, spdlog::logger& log,
                                          const CommandStreams& streams) {
  CalibrationOutcome outcome;
  log.info("reproduce calibration: {}", calibrationSimulateCommand(options, run, out_dir));
  const Clock::time_point simulate_started = Clock::now();
  outcome.simulate.exit_status = runSimulate(calibrationSimulateOptions(options, run, out_dir), streams);
  outcome.simulate.wall_time_s = secondsSince(simulate_started);
  outcome.simulate.summary = readSummaryFile(out_dir / "simulate" / "summary.json");

  if (outcome.simulate.exit_status == kExitOk) {
    log.info("reproduce calibration: {}", calibrationCalibrateCommand(run, out_dir));
    const Clock::time_point calibrate_started = Clock::now();
    outcome.calibrate.exit_status = runCalibrate(calibrationCalibrateOptions(options, out_dir), streams);
    outcome.calibrate.wall_time_s = secondsSince(calibrate_started);
    outcome.calibrate.summary = readSummaryFile(out_dir / "calibrate" / "summary.json");
  }
  outcome.identified = jsonAt(outcome.calibrate.summary, {"identified"}) == true;
  outcome.ok = outcome.simulate.exit_status == kExitOk && outcome.calibrate.exit_status == kExitOk &&
               outcome.identified;
  outcome.message = calibrationFailure(outcome);
  if (!outcome.ok) log.error("reproduce calibration: {}", outcome.message);
  return outcome;
}

/// What report.md and summary.json take from the commands' summary.json files.
struct CalibrationFigures {
  ParameterTable parameters;
  nlohmann::ordered_json validation;  // the prediction from x₀ (Fig. 4.2/4.3)
  nlohmann::ordered_json estimator;   // the Kalman filter's errors (Fig. 4.5/4.6)
  nlohmann::ordered_json position_max_deg;        // the filter against the calibrated states
  nlohmann::ordered_json velocity_max_deg_per_s;  // the filter against the calibrated states
  nlohmann::ordered_json bearing_deflection_rad;  // the simulated motion's largest (Fig. 4.5)
};

CalibrationFigures calibrationFigures(const ResolvedReproduce& run, const CalibrationOutcome& outcome) {
  CalibrationFigures figures;
  figures.parameters = parameterTable(run.parameters, outcome.calibrate.summary);
  figures.validation = jsonAt(outcome.calibrate.summary, {"validation"});
  figures.estimator = jsonAt(outcome.calibrate.summary, {"estimator"});
  figures.position_max_deg = jsonAt(figures.estimator, {"vs_calibration", "position_max_deg"});
  figures.velocity_max_deg_per_s = jsonAt(figures.estimator, {"vs_calibration", "velocity_max_deg_per_s"});
  figures.bearing_deflection_rad = jsonAt(outcome.simulate.summary, {"max_bearing_deflection_rad"});
  return figures;
}

std::string calibrationReportIntro(const ReproduceOptions& options, const ResolvedReproduce& run,
                                   const std::filesystem::path& out_dir) {
  return fmt::format(
      "# Calibration and state estimation (thesis ch. 4: Fig. 4.2/4.3, 4.5/4.6)\n\n"
      "The model with the flexible yaw bearing (thesis §4.3) identified from a {} s calibration log and checked as "
      "the thesis checks it: the whole motion predicted from the first calibrated state x₀ under the logged pwm, "
      "against the encoders and gyros (Fig. 4.2/4.3), and the firmware's Kalman filter (§4.4, the code of the "
      "microcontroller) run over the log, against the calibrated and the true states (Fig. 4.5/4.6). The thesis "
      "calibrated the real robot with SLoM; its log and its calibrated values were never published, so the log here "
      "is simulated from our parameters, which are then the truth the estimate is compared with.\n\n{}\n\n"
      "Settings: calibration excitation (per joint a multisine of 0.4–11.5 Hz), {} s, bearing plant without the "
      "Coriolis terms (as the thesis' model), gyro noise on with seed {}; the bearing model, also without them (a "
      "model that fits its log), identified from a guess {:.0f} % off (`--perturb {}`: every estimated dynamics parameter off alternately up "
      "and down, the gyro biases at 0, the IMU rotations at the identity). Everything resolved: `config.yaml`. The "
      "commands, run in-process:\n\n```sh\n{}\n{}\n```\n\n",
      run.calibration_duration_s, kEstimateNote, run.calibration_duration_s, options.seed,
      100.0 * kCalibrationPerturbation, kCalibrationPerturbation, calibrationSimulateCommand(options, run, out_dir),
      calibrationCalibrateCommand(run, out_dir));
}

/// How the two commands went, and what calibrate/ holds.
std::string calibrationStatusParagraph(const CalibrationOutcome& outcome) {
  const nlohmann::ordered_json& simulated = outcome.simulate.summary;
  const nlohmann::ordered_json& calibrated = outcome.calibrate.summary;
  return fmt::format(
      "Status: **{}**{}. Simulation: {} samples in {:.1f} s (`simulate/`). Calibration: {}, {} iterations, {} s "
      "solve and covariance, {:.1f} s for the whole command (`calibrate/`: {}).\n\n",
      outcome.ok ? "identified" : "failure", outcome.message.empty() ? "" : ": " + outcome.message,
      formatJsonNumber(jsonAt(simulated, {"samples"}), "{:.0f}"), outcome.simulate.wall_time_s,
      jsonAt(calibrated, {"status"}).is_string() ? jsonAt(calibrated, {"status"}).get<std::string>() : "not run",
      formatJsonNumber(jsonAt(calibrated, {"iterations"}), "{:.0f}"),
      formatJsonNumber(jsonAt(calibrated, {"total_time_s"}), "{:.1f}"), outcome.calibrate.wall_time_s,
      outcome.identified
          ? "parameters.yaml, summary.json, solver_report.txt, states.csv, the plots"
          : "summary.json and solver_report.txt; doggy calibrate writes the parameter file, the states and "
            "the plots only for an identified model");
}

std::string parameterSection(const ParameterTable& parameters) {
  std::string markdown = "## Parameters (ϑ_calib of eq. (4.2) with k_b, d_b of the bearing)\n\n";
  if (parameters.count > 0) {
    markdown += fmt::format(
        "{}; the largest relative error is {} (`{}`), the largest |z| {} (`{}`). σ from (JᵀJ)⁻¹ at the solution, "
        "the states marginalised, as `doggy calibrate` reports them (widened or withheld where its model check "
        "fails: `model_check` in calibrate/summary.json).\n\n{}\n",
        parameters.max_abs_z_score.is_null()
            ? std::string("No σ: the covariance does not exist at this estimate")
            : fmt::format("{} of {} true values lie within 3 σ of the estimate", parameters.within_3_sigma,
                          parameters.count),
        formatJsonNumber(jsonAt(parameters.max_relative_error, {"value"}), "{:.2e}"),
        jsonAt(parameters.max_relative_error, {"name"}).is_string()
            ? jsonAt(parameters.max_relative_error, {"name"}).get<std::string>()
            : "—",
        formatJsonNumber(jsonAt(parameters.max_abs_z_score, {"value"}), "{:.2f}", 1.0),
        jsonAt(parameters.max_abs_z_score, {"name"}).is_string()
            ? jsonAt(parameters.max_abs_z_score, {"name"}).get<std::string>()
            : "—",
        parameters.markdown);
  } else {
    markdown += "No estimate (see the status above).\n\n";
  }
  return markdown;
}

/// The prediction's and the filter's errors beside the thesis' statements in §4.2–4.4.
std::string thesisComparisonSection(const CalibrationOutcome& outcome, const CalibrationFigures& figures) {
  const double deg = kDegreesPerRadian;
  return fmt::format(
      "## Our figures beside the thesis'\n\n"
      "The thesis' figures are its statements in §4.2–4.4 (its plots are not reproduced here); angles in degrees.\n\n"
      "| | ours | thesis |\n|---|---|---|\n"
      "| prediction from x₀ (Fig. 4.2/4.3): motor angle θ RMS against the encoders / ° | {} | the predicted motor "
      "positions drift from the measured ones (accumulated velocity error); the model \"still fits the motors "
      "behavior\" |\n"
      "| prediction: body gyro ω₁ RMS per axis / ° s⁻¹ | {} | large deviations in ω₁, worse with the bearing model "
      "than without |\n"
      "| prediction: head gyro ω₂ RMS per axis / ° s⁻¹ | {} | larger errors where a joint reverses quickly |\n"
      "| Kalman filter − calibrated states (Fig. 4.6), positions: max / RMS | {} / {} °{} | < {} ° (against SLoM's "
      "states) |\n"
      "| Kalman filter − calibrated states, velocities: max / RMS | {} / {} ° s⁻¹{} | < {} ° s⁻¹ |\n"
      "| Kalman filter − true states, positions: max / RMS | {} / {} ° | no ground truth on the robot |\n"
      "| Kalman filter − true states, velocities: max / RMS | {} / {} ° s⁻¹ | — |\n"
      "| bearing deflection q_b (Fig. 4.5) / ° | max {} (the true states) | within ±{} ° (the filter's estimate) |\n"
      "| measurements gated / filter resets | {} / {} | — |\n\n"
      "The estimator's errors are over the link, bearing and motor coordinates.{}\n\n{}"
      "The simulated motion (joint and motor states, as Fig. 4.8): `simulate/simulation.png`.\n",
      formatJsonTriple(jsonAt(figures.validation, {"motor_angle_rms_rad"}), "{:.2g}", deg),
      formatJsonTriple(jsonAt(figures.validation, {"body_gyro_rms_rad_per_s"}), "{:.3g}", deg),
      formatJsonTriple(jsonAt(figures.validation, {"head_gyro_rms_rad_per_s"}), "{:.3g}", deg),
      formatJsonNumber(figures.position_max_deg, "{:.3g}"),
      formatJsonNumber(jsonAt(figures.estimator, {"vs_calibration", "position_rms_deg"}), "{:.3g}"),
      againstBound(figures.position_max_deg, kThesisKalmanPositionBound_deg), kThesisKalmanPositionBound_deg,
      formatJsonNumber(figures.velocity_max_deg_per_s, "{:.3g}"),
      formatJsonNumber(jsonAt(figures.estimator, {"vs_calibration", "velocity_rms_deg_per_s"}), "{:.3g}"),
      againstBound(figures.velocity_max_deg_per_s, kThesisKalmanVelocityBound_deg_per_s),
      kThesisKalmanVelocityBound_deg_per_s,
      formatJsonNumber(jsonAt(figures.estimator, {"vs_truth", "position_max_deg"}), "{:.3g}"),
      formatJsonNumber(jsonAt(figures.estimator, {"vs_truth", "position_rms_deg"}), "{:.3g}"),
      formatJsonNumber(jsonAt(figures.estimator, {"vs_truth", "velocity_max_deg_per_s"}), "{:.3g}"),
      formatJsonNumber(jsonAt(figures.estimator, {"vs_truth", "velocity_rms_deg_per_s"}), "{:.3g}"),
      formatJsonNumber(figures.bearing_deflection_rad, "{:.3g}", deg), kThesisBearingRange_deg,
      formatJsonNumber(jsonAt(figures.estimator, {"measurements_gated"}), "{:.0f}"),
      formatJsonNumber(jsonAt(figures.estimator, {"resets"}), "{:.0f}"),
      figures.velocity_max_deg_per_s.is_number() &&
              figures.velocity_max_deg_per_s.get<double>() >= kThesisKalmanVelocityBound_deg_per_s
          ? " Our calibration motion reaches 11.5 Hz, a harder motion than the thesis' Fig. 4.5; docs/calibration.md "
            "finds the velocity maximum at its fastest reversals, where the filter's constant M₀ and its "
            "input-as-noise model lag."
          : "",
      outcome.identified
          ? "![validation: measured (solid) and predicted from x₀ (dashed), Fig. 4.2/4.3](calibrate/validation.png)\n\n"
            "![estimator: the firmware's Kalman filter against the calibrated and the true states, Fig. 4.5/4.6]"
            "(calibrate/estimator.png)\n\n"
          : "No prediction and no estimator figure: they need an identified model.\n\n");
}

/// summary.json without its wall time.
Summary calibrationSummary(const ReproduceOptions& options, const ResolvedReproduce& run,
                           const CalibrationOutcome& outcome, const CalibrationFigures& figures) {
  const nlohmann::ordered_json& simulated = outcome.simulate.summary;
  const nlohmann::ordered_json& calibrated = outcome.calibrate.summary;
  Summary summary = summaryHead("calibration", outcome.ok, options);
  summary["message"] = outcome.message;
  summary["model"] = "bearing";
  summary["duration_s"] = run.calibration_duration_s;
  summary["perturb"] = kCalibrationPerturbation;
  summary["effects"] = {{"coriolis", false}, {"static_friction", false}, {"sensor_noise", true}};
  summary["simulate"] = {{"exit_status", outcome.simulate.exit_status},
                         {"status", jsonAt(simulated, {"status"})},
                         {"samples", jsonAt(simulated, {"samples"})},
                         {"max_bearing_deflection_rad", figures.bearing_deflection_rad},
                         {"wall_time_s", outcome.simulate.wall_time_s}};
  summary["calibrate"] = {{"exit_status", outcome.calibrate.exit_status},
                          {"status", jsonAt(calibrated, {"status"})},
                          {"identified", outcome.identified},
                          {"iterations", jsonAt(calibrated, {"iterations"})},
                          {"total_time_s", jsonAt(calibrated, {"total_time_s"})},
                          {"wall_time_s", outcome.calibrate.wall_time_s}};
  summary["parameters"] = figures.parameters.rows;
  summary["max_relative_error"] = figures.parameters.max_relative_error;
  summary["max_abs_z_score"] = figures.parameters.max_abs_z_score;
  summary["within_3_sigma"] = figures.parameters.within_3_sigma;
  summary["validation"] = figures.validation;
  summary["estimator"] = figures.estimator;
  summary["thesis_estimator_position_max_deg"] = kThesisKalmanPositionBound_deg;
  summary["thesis_estimator_velocity_max_deg_per_s"] = kThesisKalmanVelocityBound_deg_per_s;
  summary["thesis_bearing_range_deg"] = kThesisBearingRange_deg;
  return summary;
}

bool reproduceCalibration(const ReproduceOptions& options, const ResolvedReproduce& run,
                          const std::filesystem::path& out_dir, spdlog::logger& log, const CommandStreams& streams) {
  const std::string name = "calibration";
  const Clock::time_point started = Clock::now();
  // Its folders simulate/ and calibrate/ are the two commands' own output sets.
  OutputDirectory out = OutputDirectory::create(out_dir, kReportOutputs);
  out.writeFile("config.yaml", configYaml(options, run, name, out_dir));

  const CalibrationOutcome outcome = runCalibrationCommands(options, run, out_dir, log, streams);
  const CalibrationFigures figures = calibrationFigures(run, outcome);
  out.writeFile("report.md", calibrationReportIntro(options, run, out_dir) + calibrationStatusParagraph(outcome) +
                                 parameterSection(figures.parameters) + thesisComparisonSection(outcome, figures));

  Summary summary = calibrationSummary(options, run, outcome, figures);
  summary["wall_time_s"] = secondsSince(started);
  writeSummary(out, summary);
  out.commit();
  log.info("reproduce {}: {}; {} of {} true values within 3 σ; Kalman filter vs calibrated states: max {} deg, {} "
           "deg/s (thesis < {} deg, < {} deg/s)",
           name, outcome.ok ? "identified" : "failure", figures.parameters.within_3_sigma, figures.parameters.count,
           formatJsonNumber(figures.position_max_deg, "{:.3g}"),
           formatJsonNumber(figures.velocity_max_deg_per_s, "{:.3g}"),
           kThesisKalmanPositionBound_deg, kThesisKalmanVelocityBound_deg_per_s);
  return outcome.ok;
}

/// Where in the thesis a part's result stands, for the index.
std::string thesisSection(const std::string& name) {
  if (name == "calibration") return "ch. 4, Fig. 4.2/4.3, 4.5/4.6";
  if (name == "random-goals") return "§5.5.1, Fig. 5.4";
  if (name == "open-campus") return "§6.1";
  if (name == "delay") return "ch. 7 (future work), Table 5.1's task";
  return makeTable(name).section + ", Table " + name.substr(std::string_view("table-").size());
}

bool reproduceOne(const ReproduceOptions& options, const ResolvedReproduce& run, const std::string& name,
                  const std::filesystem::path& out_dir, spdlog::logger& log, const CommandStreams& streams) {
  if (name == "open-campus") {
    return reproduceOpenCampus({run.parameters, run.config, ball::defaultBallFile(), options.seed,
                                options.throws.value_or(kOpenCampusThrows), name},
                               out_dir, log);
  }
  if (name == "delay") {
    // Table 5.1's last row, the full controller model: the delay and its compensation vary.
    return reproduceDelay(run.parameters, run.config, diagonalTask(), mpcSettings(true, true, false), options.seed,
                          configYaml(options, run, name, out_dir), out_dir, log);
  }
  if (name == "random-goals" && !run.seeds.empty()) return reproduceRandomGoalSeeds(options, run, out_dir, log);
  if (name == "random-goals") return reproduceRandomGoals(options, run, out_dir, log);
  if (name == "calibration") return reproduceCalibration(options, run, out_dir, log, streams);
  return reproduceTable(options, run, name, out_dir, log);
}

int reproduce(const ReproduceOptions& options, const ResolvedReproduce& run, spdlog::logger& log,
              const CommandStreams& streams, Clock::time_point started) {
  log.info("reproduce {}: parameters {}, config {}, output {}", run.name, run.params_file.string(),
           run.config_file.string(), run.out_dir.string());
  bool ok = true;
  if (run.name != "all") {
    ok = reproduceOne(options, run, run.name, run.out_dir, log, streams);
  } else {
    // Each part's folder is its own output set, published as the part ends.
    OutputDirectory out = OutputDirectory::create(run.out_dir, kReportOutputs);
    std::string index = fmt::format(
        "# doggy reproduce all\n\nThe results of the thesis the platform reproduces, each in its folder: the "
        "calibration and state estimation of chapter 4 and the simulation results of §5.5. Settings: seed {}, "
        "duration {}; everything resolved in `config.yaml`, each part's in its own.\n\n{}\n\n"
        "| name | thesis | status | wall time / s |\n|---|---|---|---|\n",
        options.seed,
        options.duration_s ? fmt::format("{} s (random-goals and calibration)", *options.duration_s)
                           : fmt::format("the defaults ({} s random goals, {} s calibration log)", run.duration_s,
                                         run.calibration_duration_s),
        kEstimateNote);
    nlohmann::ordered_json parts = nlohmann::ordered_json::array();
    for (const std::string& name : reproduceNames()) {
      if (name == "all") continue;
      const Clock::time_point part_started = Clock::now();
      const bool part_ok = reproduceOne(options, run, name, run.out_dir / name, log, streams);
      const double seconds = secondsSince(part_started);
      ok = ok && part_ok;
      index += fmt::format("| [{0}]({0}/report.md) | {1} | {2} | {3:.1f} |\n", name, thesisSection(name),
                           part_ok ? "ok" : "failure", seconds);
      parts.push_back({{"name", name}, {"status", part_ok ? "ok" : "failure"}, {"wall_time_s", seconds}});
    }
    const double wall_time_s = secondsSince(started);
    index += fmt::format("\nTotal wall time: {:.1f} s{}.\n", wall_time_s,
                         wall_time_s >= 60.0 ? " (" + durationText(wall_time_s) + ")" : "");
    out.writeFile("report.md", index);
    out.writeFile("config.yaml", configYaml(options, run, "all", run.out_dir));
    Summary summary = summaryHead("all", ok, options);
    summary["parts"] = std::move(parts);
    summary["wall_time_s"] = wall_time_s;
    writeSummary(out, summary);
    out.commit();
  }
  log.info("reproduce {}: wrote {} in {:.2f} s", run.name, run.out_dir.string(), secondsSince(started));
  return ok ? kExitOk : kExitFailure;
}

}  // namespace

const std::vector<std::string>& reproduceNames() {
  static const std::vector<std::string> names = {"table-5.1",   "table-5.2",   "table-5.3", "random-goals",
                                                 "calibration", "open-campus", "delay", "all"};
  return names;
}

int runReproduce(const ReproduceOptions& options, const CommandStreams& streams) {
  const Clock::time_point started = Clock::now();
  return runCommand<robot::ParameterError, problems::ConfigError, problems::TaskError, UsageError, PlotError>(
      "reproduce", streams, [&options] { return resolveReproduce(options); },
      [&](const ResolvedReproduce& run) {
        const std::shared_ptr<spdlog::logger> log = makeCommandLogger("reproduce", streams.err);
        return reproduce(options, run, *log, streams, started);
      });
}

Subcommand addReproduceCommand(CLI::App& parent) {
  CLI::App* command = parent.add_subcommand(
      "reproduce",
      "Regenerate a thesis result (table-5.1, table-5.2, table-5.3, random-goals of §5.5; calibration: the "
      "calibration and estimator figures of ch. 4; open-campus: the ball game of §6.1; delay: the delay "
      "compensation of ch. 7's future work; or all of them) into --out: "
      "report.md (our figures beside the thesis'), summary.json, config.yaml, CSVs and plots.");
  auto options = std::make_shared<ReproduceOptions>();
  addCommonOptions(*command, options->common, kReproduceDefaultOutRoot / "<name>");
  options->common.out_dir.clear();  // resolved per name
  command->add_option("name", options->name,
                      "table-5.1, table-5.2, table-5.3, random-goals, calibration (thesis ch. 4: a simulated "
                      "calibration log of the bearing plant identified from a guess 20 % off, its prediction "
                      "and the firmware's Kalman filter over it; 31 s on the 2-core machine), open-campus (the ball game "
                      "of §6.1: the audience all round, throws from 3-10 m, leaves in view; --throws), delay (Table 5.1's "
                      "task with a delay of 0-5 samples, without and with delay compensation, ch. 7) or all (each "
                      "into a subfolder with an index report.md)")
      ->required()
      ->type_name("NAME");
  command
      ->add_option("--config", options->config_file,
                   fmt::format("batting config file (YAML in the problems/batting.yaml layout); default: {}",
                               problems::defaultBattingConfigFile().string()))
      ->type_name("FILE");
  command
      ->add_option("--seed", options->seed,
                   "seed of random-goals' goals and of the calibration log's sensor noise, a non-negative "
                   "integer; default: 1")
      ->type_name("N")
      ->check(nonNegativeInteger());
  command
      ->add_option("--seeds", options->seeds,
                   fmt::format("random-goals over the seeds A to B (inclusive, at most {}): seeds.csv and a report.md "
                               "of every seed's status, failed solves, limit figures and mean errors instead of one "
                               "run's files",
                               kMaxSeeds))
      ->type_name("A-B")
      ->excludes("--seed");
  command
      ->add_option("--solver", options->solver,
                   "random-goals' solver, a registered name (doggy bat --help lists them); default: tloc")
      ->type_name("NAME");
  command
      ->add_option_function<double>(
          "--duration", [options](const double& value) { options->duration_s = value; },
          fmt::format("simulated time in s, in (0, 3600], of random-goals (default: {}) and of the calibration "
                      "log (default: {}); with all, of both",
                      kDefaultRandomGoalsDuration_s, defaultExcitationDuration_s(Excitation::kCalibration)))
      ->type_name("SECONDS");
  command
      ->add_option_function<int>(
          "--throws", [options](const int& value) { options->throws = value; },
          fmt::format("open-campus' number of throws, in [1, {}]; default: {}", kMaxOpenCampusThrows, kOpenCampusThrows))
      ->type_name("N");
  command->footer(
      "Exit status: 0 success; 1 a run reported a solver or plant failure, a game a divergence, or the calibration did not identify "
      "the model (everything is written), or an output could not be written; 2 unknown name, bad option value, "
      "parameter file or batting config, an --out that cannot be written, or gnuplot missing (nothing written). "
      "See experiments/command_line/reproduce_command.hpp for the files and summary keys.");
  return Subcommand{command, [options](const CommandStreams& streams) { return runReproduce(*options, streams); }};
}

}  // namespace doggy::experiments
