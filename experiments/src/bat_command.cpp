#include "bat_command.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <optional>
#include <stdexcept>
#include <string_view>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "closed_loop.hpp"
#include "csv_writer.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "doggy/robot/parameters.hpp"
#include "doggy/solvers/solver.hpp"
#include "json_summary.hpp"
#include "logging.hpp"
#include "output_directory.hpp"
#include "plot.hpp"
#include "version.hpp"
#include "yaml_text.hpp"

namespace doggy::experiments {
namespace {

using Clock = std::chrono::steady_clock;

constexpr double kDegreesPerRadian = 180.0 / std::numbers::pi;
constexpr Eigen::Index kLinkQ = robot::BearingModel::kQ + robot::BearingModel::kBearingDof;
constexpr Eigen::Index kLinkQd = robot::BearingModel::kQd + robot::BearingModel::kBearingDof;
constexpr Eigen::Index kTheta = robot::BearingModel::kTheta;
constexpr Eigen::Index kThetad = robot::BearingModel::kThetad;

const std::vector<std::string> kModes = {"mpc", "open-loop"};
const std::vector<std::string> kPlants = {"nominal", "bearing", "coriolis", "bearing+coriolis"};

double secondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

/// Everything a run needs, validated before anything is written.
struct ResolvedBat {
  robot::RobotParameters parameters;
  problems::BattingConfig config;
  problems::Task task;
  ClosedLoopSettings settings;
  double duration_s = 0.0;
  int samples = 0;  // sample periods simulated; the CSV has samples + 1 rows
  std::filesystem::path params_file;
  std::filesystem::path config_file;
  std::filesystem::path out_dir;
};

std::filesystem::path configFile(const BatOptions& options) {
  return options.config_file.empty() ? problems::defaultBattingConfigFile() : options.config_file;
}

robot::PlantOptions plantOptions(const std::string& plant, std::uint64_t seed) {
  robot::PlantOptions options = nominalPlantOptions();
  options.bearing = plant == "bearing" || plant == "bearing+coriolis";
  options.effects.coriolis = plant == "coriolis" || plant == "bearing+coriolis";
  options.seed = seed;
  return options;
}

ResolvedBat resolveBat(const BatOptions& options) {
  if (std::find(kModes.begin(), kModes.end(), options.mode) == kModes.end()) {
    throw UsageError(fmt::format("--mode: must be mpc or open-loop, got '{}'", options.mode));
  }
  if (std::find(kPlants.begin(), kPlants.end(), options.plant) == kPlants.end()) {
    throw UsageError(fmt::format("--plant: must be nominal, bearing, coriolis or bearing+coriolis, got '{}'",
                                 options.plant));
  }
  const std::vector<std::string> solvers = solvers::registeredSolverNames();
  if (std::find(solvers.begin(), solvers.end(), options.solver) == solvers.end()) {
    std::string known;
    for (const std::string& name : solvers) known += (known.empty() ? "" : ", ") + name;
    throw UsageError(fmt::format("--solver: unknown solver '{}' (known: {})", options.solver, known));
  }
  if (options.delay_samples < 0) {
    throw UsageError(fmt::format("--delay-samples: must be 0 or more, got {}", options.delay_samples));
  }
  if (options.delay_samples > 0 && options.mode != "mpc") {
    throw UsageError("--delay-samples: only with --mode mpc (the open-loop policy is computed before t = 0)");
  }
  if (std::string problem = OutputDirectory::problemWith(options.common.out_dir); !problem.empty()) {
    throw UsageError(problem);
  }
  problems::Task task = resolveTask(options.task);
  robot::RobotParameters parameters = loadCommonParameters(options.common);
  const std::filesystem::path config_file = configFile(options);
  problems::BattingConfig config = problems::loadBattingConfig(config_file);
  if (task) {
    problems::validateTask(*task, parameters.geometry, config.horizon_s, parameters.sample_time_s,
                           config.task_tolerances);
  }

  ClosedLoopSettings settings;
  settings.solver = options.solver;
  settings.mode = options.mode == "mpc" ? ClosedLoopMode::kMpc : ClosedLoopMode::kOpenLoop;
  settings.computation_delay_samples = options.delay_samples;
  settings.duration_s = options.duration_s;
  settings.plant = plantOptions(options.plant, options.seed);
  settings.model = ModelVariant{options.model_damping, options.model_friction};

  if (options.duration_s) {
    const double duration_s = *options.duration_s;
    if (!std::isfinite(duration_s) || duration_s <= 0.0 || duration_s > 3600.0) {
      throw UsageError(fmt::format("--duration: must be in (0, 3600] s, got {}", duration_s));
    }
    if (task && duration_s < task->hit_time_s) {
      throw UsageError(fmt::format("--duration: {} s ends before the hit at t_d = {} s", duration_s,
                                   task->hit_time_s));
    }
  }
  try {
    validateClosedLoop(parameters, config, task, settings);
  } catch (const std::invalid_argument& error) {
    throw UsageError(error.what());
  }
  requireGnuplot();

  const double duration_s = closedLoopDuration_s(task, config, settings);
  const int samples = static_cast<int>(std::lround(duration_s / parameters.sample_time_s));
  return ResolvedBat{std::move(parameters),
                     std::move(config),
                     std::move(task),
                     std::move(settings),
                     duration_s,
                     samples,
                     absoluteOrAsGiven(options.common.params_file),
                     absoluteOrAsGiven(config_file),
                     options.common.out_dir};
}

std::string describeModel(const ModelVariant& model) {
  return fmt::format("damping {}, friction {}", onOff(model.belt_damping), onOff(model.coulomb_friction));
}

// --- config.yaml ------------------------------------------------------------------------------

std::string yamlVector(const Eigen::Vector3d& v) { return fmt::format("[{}, {}, {}]", v.x(), v.y(), v.z()); }

std::string configYaml(const BatOptions& options, const ResolvedBat& run, int horizon_steps) {
  const problems::Task& task = run.task;
  std::string yaml = fmt::format(
      "# doggy bat: the fully resolved configuration of this run (doggy {}).\n"
      "command: bat\n"
      "doggy_version: {}\n"
      "options:                 # every option, defaults included, as doggy bat spells it\n"
      "  params: {}\n"
      "  out: {}\n"
      "  config: {}\n"
      "  wait: {}\n",
      doggyVersion(), doggyVersion(), yamlString(run.params_file.string()),
      yamlString(absoluteOrAsGiven(run.out_dir).string()), yamlString(run.config_file.string()),
      task ? "false" : "true");
  if (task) {
    yaml += fmt::format("  t_d_s: {}\n  p_d_m: {}\n  v_d_mps: {}\n", task->hit_time_s,
                        yamlVector(task->position_m), yamlVector(task->velocity_mps));
  } else {
    yaml += "  t_d_s: null\n  p_d_m: null\n  v_d_mps: null\n";
  }
  yaml += fmt::format(
      "  solver: {}\n"
      "  mode: {}\n"
      "  delay_samples: {}\n"
      "  plant: {}\n"
      "  model_damping: \"{}\"\n"
      "  model_friction: \"{}\"\n"
      "  duration_s: {}{}\n"
      "  seed: {}\n"
      "run:\n"
      "  sample_time_s: {}\n"
      "  samples: {}               # CSV rows, the initial state at t = 0 included\n"
      "  simulated_duration_s: {}  # whole samples\n"
      "  update_period_samples: {}  # N_up (mpc)\n"
      "  horizon_steps: {}\n"
      "  hit_sample: {}\n"
      "  plant_bearing: {}\n"
      "  plant_coriolis: {}\n"
      "  plant_static_friction: {}\n"
      "  plant_sensor_noise: {}\n"
      "  torque_limit_Nm: {}\n",
      yamlString(options.solver), options.mode, options.delay_samples, yamlString(options.plant),
      onOff(options.model_damping), onOff(options.model_friction), run.duration_s,
      options.duration_s ? "" : (task ? "  # default: t_d + 1 s" : "  # default: the horizon"), options.seed,
      run.parameters.sample_time_s, run.samples + 1, static_cast<double>(run.samples) * run.parameters.sample_time_s,
      run.settings.update_period_samples, horizon_steps,
      task ? fmt::format("{}", problems::hitStep(*task, run.parameters.sample_time_s)) : std::string("null"),
      run.settings.plant.bearing, run.settings.plant.effects.coriolis, run.settings.plant.effects.static_friction,
      run.settings.plant.sensor_noise, run.parameters.torqueLimit_Nm());
  yaml += "robot_parameters:\n";
  yaml += indentLines(robot::formatParameters(run.parameters), "  ");
  yaml += "batting_config:\n";
  yaml += indentLines(problems::formatBattingConfig(run.config), "  ");
  return yaml;
}

// --- trajectory.csv and solves.csv ------------------------------------------------------------

std::vector<std::string> trajectoryColumns() {
  std::vector<std::string> columns = {
      "time_s",           "q_b1_rad",      "q_b2_rad",          "q1_rad",
      "q2_rad",           "q3_rad",        "dq_b1_rad_per_s",   "dq_b2_rad_per_s",
      "dq1_rad_per_s",    "dq2_rad_per_s", "dq3_rad_per_s",     "theta1_rad",
      "theta2_rad",       "theta3_rad",    "dtheta1_rad_per_s", "dtheta2_rad_per_s",
      "dtheta3_rad_per_s"};
  for (const char* name : {"torque_command_{}_Nm", "pwm_command_{}", "pwm_applied_{}", "current_{}_A",
                           "motor_torque_{}_Nm"}) {
    for (int motor = 1; motor <= 3; ++motor) columns.push_back(fmt::format(fmt::runtime(name), motor));
  }
  for (const char* name : {"head_x_m", "head_y_m", "head_z_m", "head_vx_mps", "head_vy_mps", "head_vz_mps",
                           "policy_solve", "policy_index"}) {
    columns.emplace_back(name);
  }
  return columns;
}

void addVector(CsvWriter& csv, const Eigen::Vector3d& values) {
  for (Eigen::Index i = 0; i < 3; ++i) csv.add(values[i]);
}

void writeTrajectory(const OutputDirectory& out, const ClosedLoopResult& result) {
  AtomicFile file = out.open("trajectory.csv");
  CsvWriter csv(file, trajectoryColumns());
  for (const ClosedLoopSample& s : result.samples) {
    csv.add(s.time_s);
    for (Eigen::Index i = 0; i < s.state.size(); ++i) csv.add(s.state[i]);
    addVector(csv, s.torque_command_Nm);
    addVector(csv, s.pwm_command);
    addVector(csv, s.pwm_applied);
    addVector(csv, s.current_A);
    addVector(csv, s.motor_torque_Nm);
    addVector(csv, s.head_position_m);
    addVector(csv, s.head_velocity_mps);
    csv.add(static_cast<std::int64_t>(s.policy_solve));
    csv.add(static_cast<std::int64_t>(s.policy_index));
    csv.endRow();
  }
  file.commit();
}

void writeSolves(const OutputDirectory& out, const ClosedLoopResult& result) {
  // The status is text, so this table is written directly (same number format as CsvWriter).
  std::string text =
      "solve,sample,time_s,task,hit_time_s,status,applied,iterations,solve_time_s,cost,"
      "predicted_max_torque_violation_Nm,predicted_max_joint_limit_violation_rad\n";
  for (std::size_t i = 0; i < result.solves.size(); ++i) {
    const ClosedLoopSolve& s = result.solves[i];
    text += fmt::format("{},{},{:.9g},{},{:.9g},{},{},{},{:.9g},{:.9g},{:.9g},{:.9g}\n", i, s.sample, s.time_s,
                        s.hit_task ? "hit" : "wait", s.hit_time_s, s.status, s.applied ? 1 : 0, s.iterations,
                        s.solve_time_s, s.cost, s.predicted_max_torque_violation_Nm,
                        s.predicted_max_joint_limit_violation_rad);
  }
  out.writeFile("solves.csv", text);
}

// --- summary.json -----------------------------------------------------------------------------

nlohmann::ordered_json toJson(const Eigen::Vector3d& values) {
  return nlohmann::ordered_json::array({values[0], values[1], values[2]});
}

nlohmann::ordered_json toJson(const std::optional<Eigen::Vector3d>& values) {
  return values ? toJson(*values) : nlohmann::ordered_json(nullptr);
}

nlohmann::ordered_json normJson(const std::optional<Eigen::Vector3d>& values) {
  return values ? nlohmann::ordered_json(values->norm()) : nlohmann::ordered_json(nullptr);
}

Summary makeSummary(const BatOptions& options, const ResolvedBat& run, const ClosedLoopResult& result,
                    double wall_time_s) {
  const problems::Task& task = run.task;
  Summary summary;
  summary["command"] = "bat";
  summary["doggy_version"] = std::string(doggyVersion());
  summary["status"] = result.status();
  summary["message"] = result.message();
  if (task) {
    summary["task"] = {{"kind", "hit"},
                       {"hit_time_s", task->hit_time_s},
                       {"position_m", toJson(task->position_m)},
                       {"velocity_mps", toJson(task->velocity_mps)}};
  } else {
    summary["task"] = {{"kind", "wait"}, {"hit_time_s", nullptr}, {"position_m", nullptr}, {"velocity_mps", nullptr}};
  }
  summary["solver"] = options.solver;
  summary["mode"] = options.mode;
  summary["plant"] = options.plant;
  summary["model"] = {{"belt_damping", options.model_damping}, {"coulomb_friction", options.model_friction}};
  summary["delay_samples"] = options.delay_samples;
  summary["update_period_samples"] = run.settings.update_period_samples;
  summary["seed"] = options.seed;
  summary["sample_time_s"] = result.sample_time_s;
  summary["horizon_s"] = run.config.horizon_s;
  summary["duration_s"] = result.samples.empty() ? 0.0 : result.samples.back().time_s;
  summary["samples"] = result.samples.size();
  summary["hit_sample"] = task ? nlohmann::ordered_json(result.hit_sample) : nlohmann::ordered_json(nullptr);
  summary["achieved_position_m"] = toJson(result.achieved_position_m);
  summary["achieved_velocity_mps"] = toJson(result.achieved_velocity_mps);
  summary["position_error_m"] = toJson(result.position_error_m);
  summary["velocity_error_mps"] = toJson(result.velocity_error_mps);
  summary["position_error_norm_m"] = normJson(result.position_error_m);
  summary["velocity_error_norm_mps"] = normJson(result.velocity_error_mps);
  summary["max_torque_over_limit_nm"] = result.max_torque_over_limit_Nm;
  summary["torque_limit_nm"] = result.torque_limit_Nm;
  summary["min_joint_limit_margin_rad"] = result.min_joint_limit_margin_rad;
  summary["solve_time_s"] = result.solve_time_median_s;
  summary["solve_time_max_s"] = result.solve_time_max_s;
  summary["solve_time_total_s"] = result.solve_time_total_s;
  summary["solves"] = result.solves.size();
  summary["failed_solves"] = result.failed_solves;
  int iterations = 0;
  for (const ClosedLoopSolve& s : result.solves) iterations += s.iterations;
  summary["iterations_total"] = iterations;
  summary["wall_time_s"] = wall_time_s;
  return summary;
}

// --- bat.png ----------------------------------------------------------------------------------

PlotData makePlotData(const ClosedLoopResult& result) {
  PlotData data({"time_s", "q1_deg", "q2_deg", "q3_deg", "theta1_deg", "theta2_deg", "theta3_deg",
                 "dq1_deg_per_s", "dq2_deg_per_s", "dq3_deg_per_s", "dtheta1_deg_per_s", "dtheta2_deg_per_s",
                 "dtheta3_deg_per_s", "u1_Nm", "u2_Nm", "u3_Nm", "tau_m1_Nm", "tau_m2_Nm", "tau_m3_Nm"});
  const double k = kDegreesPerRadian;
  for (const ClosedLoopSample& s : result.samples) {
    const auto& x = s.state;
    const auto& u = s.torque_command_Nm;
    const auto& tau = s.motor_torque_Nm;
    data.addRow({s.time_s, k * x[kLinkQ], k * x[kLinkQ + 1], k * x[kLinkQ + 2], k * x[kTheta], k * x[kTheta + 1],
                 k * x[kTheta + 2], k * x[kLinkQd], k * x[kLinkQd + 1], k * x[kLinkQd + 2], k * x[kThetad],
                 k * x[kThetad + 1], k * x[kThetad + 2], u[0], u[1], u[2], tau[0], tau[1], tau[2]});
  }
  return data;
}

std::string formatTriple(const Eigen::Vector3d& v, double scale, const char* format) {
  return fmt::format("({}, {}, {})", fmt::format(fmt::runtime(format), scale * v.x()),
                     fmt::format(fmt::runtime(format), scale * v.y()), fmt::format(fmt::runtime(format), scale * v.z()));
}

PngPlot makePlot(const BatOptions& options, const ResolvedBat& run, const ClosedLoopResult& result) {
  const std::string line1 = fmt::format("doggy bat: {} {}, plant {}, model {}{} — {}", options.mode, options.solver,
                                        options.plant, describeModel(run.settings.model),
                                        options.delay_samples > 0 && options.mode == "mpc"
                                            ? fmt::format(", delay {} samples", options.delay_samples)
                                            : std::string(),
                                        describeTask(run.task));
  std::string line2;
  if (result.position_error_m && result.velocity_error_mps) {
    line2 = fmt::format("at t_d: position error {} mm, velocity error {} m/s; status {}",
                        formatTriple(*result.position_error_m, 1e3, "{:.2f}"),
                        formatTriple(*result.velocity_error_mps, 1.0, "{:.3f}"), result.status());
  } else {
    line2 = fmt::format("status {}", result.status());
  }
  const double end_s = result.samples.empty() ? 1.0 : std::max(result.samples.back().time_s, 1e-3);
  const std::string hit_marker =
      run.task ? fmt::format("set arrow 1 from {0}, graph 0 to {0}, graph 1 nohead dt 4 lw 1 lc rgb \"black\"\n"
                             "set label 1 \"t_d\" at {0}, graph 0.05 offset 0.5, 0\n",
                             run.task->hit_time_s)
               : std::string();
  PngPlot plot;
  plot.name = "bat";
  plot.width_px = 1600;
  plot.height_px = 1100;
  plot.commands = fmt::format(
      R"gp(# Joint positions, velocities and torques as in thesis Fig. 5.4-5.6.
# Columns of bat.dat: 1 time_s, 2-4 q1..q3 (deg), 5-7 theta1..theta3 (deg), 8-10 dq1..dq3
# (deg/s), 11-13 dtheta1..dtheta3 (deg/s), 14-16 commanded u1..u3 (N m), 17-19 produced
# tau_m1..tau_m3 (N m); joints 1, 2, 3 = yaw, pitch, roll.
array joint_name[3] = ["yaw", "pitch", "roll"]
array joint_color[3] = ["#d62728", "#2ca02c", "#1f77b4"]  # red, green, blue as in the thesis
tau_lim = {}
set multiplot layout 3,3 rowsfirst title {} . "\n" . {} noenhanced font ",11"
set grid
set offsets 0, 0, graph 0.3, graph 0.05
set key top center horizontal samplen 3
set xrange [0:{}]
{}set xlabel "time (s)"
set ylabel "position (deg)"
do for [j = 1:3] {{
  set title sprintf("%s position", joint_name[j])
  plot data_file using 1:(column(1 + j)) with lines lw 1.5 lc rgb joint_color[j] title "link q", \
       data_file using 1:(column(4 + j)) with lines lw 1.5 dt 2 lc rgb joint_color[j] title "motor θ"
}}
set ylabel "velocity (deg/s)"
do for [j = 1:3] {{
  set title sprintf("%s velocity", joint_name[j])
  plot data_file using 1:(column(7 + j)) with lines lw 1.5 lc rgb joint_color[j] title "link dq/dt", \
       data_file using 1:(column(10 + j)) with lines lw 1.5 dt 2 lc rgb joint_color[j] title "motor dθ/dt"
}}
set ylabel "torque (N m)"
do for [j = 1:3] {{
  set title sprintf("%s torque", joint_name[j])
  plot data_file using 1:(column(13 + j)) with lines lw 1.5 lc rgb joint_color[j] title "commanded u", \
       data_file using 1:(column(16 + j)) with lines lw 1.5 dt 2 lc rgb "black" title "produced τ_m", \
       tau_lim with lines dt 3 lc rgb "gray40" title "±τ_{{lim}}", \
       -tau_lim with lines dt 3 lc rgb "gray40" notitle
}}
unset multiplot
)gp",
      result.torque_limit_Nm, gnuplotString(line1), gnuplotString(line2), end_s, hit_marker);
  return plot;
}

// --- the run ----------------------------------------------------------------------------------

/// gnuplot repeats a warning per panel; one log line with each distinct message is enough.
std::string distinctLines(std::string_view text) {
  std::vector<std::string_view> lines;
  std::size_t start = 0;
  while (start < text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(start, end - start);
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.remove_suffix(1);
    if (!line.empty() && std::find(lines.begin(), lines.end(), line) == lines.end()) lines.push_back(line);
    start = end + 1;
  }
  std::string joined;
  for (const std::string_view line : lines) {
    if (!joined.empty()) joined += "; ";
    joined += line;
  }
  return joined;
}

std::string formatErrors(const ClosedLoopResult& result) {
  if (!result.position_error_m || !result.velocity_error_mps) return "no hit sample";
  return fmt::format("position error {} mm (|e| = {:.2f} mm), velocity error {} m/s (|e| = {:.3f} m/s)",
                     formatTriple(*result.position_error_m, 1e3, "{:.2f}"), 1e3 * result.position_error_m->norm(),
                     formatTriple(*result.velocity_error_mps, 1.0, "{:.3f}"), result.velocity_error_mps->norm());
}

int bat(const BatOptions& options, const ResolvedBat& run, spdlog::logger& log, Clock::time_point started) {
  log.info("bat: {}; {} {}, plant {}, model {}, delay {} samples, {} s ({} samples), parameters {}, config {}, "
           "output {}",
           describeTask(run.task), options.mode, options.solver, options.plant, describeModel(run.settings.model),
           options.delay_samples, run.duration_s, run.samples + 1, run.params_file.string(),
           run.config_file.string(), run.out_dir.string());

  const Clock::time_point loop_started = Clock::now();
  const ClosedLoopResult result = runClosedLoop(run.parameters, run.config, run.task, run.settings);
  const double wall_time_s = secondsSince(loop_started);
  const int horizon_steps = static_cast<int>(std::lround(run.config.horizon_s / run.parameters.sample_time_s));

  const OutputDirectory out = OutputDirectory::create(run.out_dir);
  out.writeFile("config.yaml", configYaml(options, run, horizon_steps));
  writeTrajectory(out, result);
  writeSolves(out, result);
  writeSummary(out, makeSummary(options, run, result, wall_time_s));

  if (!result.ok()) log.error("bat: {}: {}", result.status(), result.message());
  if (result.max_torque_over_limit_Nm > 0.0) {
    log.warn("bat: the commanded torque exceeded tau_lim = {:.2f} N m by up to {:.2f} N m (the plant's current "
             "limit cut it)",
             result.torque_limit_Nm, result.max_torque_over_limit_Nm);
  }
  if (result.min_joint_limit_margin_rad < 0.0) {
    log.warn("bat: a joint left its range by {:.4f} rad (the plant has no end stops)",
             -result.min_joint_limit_margin_rad);
  }
  const std::string gnuplot_messages = renderPlot(out, makePlot(options, run, result), makePlotData(result));
  if (!gnuplot_messages.empty()) log.warn("bat: gnuplot: {}", distinctLines(gnuplot_messages));

  log.info("bat: {}; {} solves (median {:.2f} ms, max {:.2f} ms), {} failed; wrote {} (config.yaml, "
           "trajectory.csv, solves.csv, summary.json, bat.png) in {:.2f} s",
           formatErrors(result), result.solves.size(), 1e3 * result.solve_time_median_s,
           1e3 * result.solve_time_max_s, result.failed_solves, out.path().string(), secondsSince(started));
  return result.ok() ? kExitOk : kExitFailure;
}

CLI::Validator nonNegativeInteger() {
  return CLI::Validator(
      [](std::string& value) -> std::string {
        if (value.empty() || value.find_first_not_of("0123456789") != std::string::npos) {
          return fmt::format("must be a non-negative integer, got '{}'", value);
        }
        return {};
      },
      "");
}

}  // namespace

int runBat(const BatOptions& options, const CommandStreams& streams) {
  const Clock::time_point started = Clock::now();
  const auto fail = [&streams](const std::exception& error, int status) {
    streams.err << "doggy bat: " << error.what() << '\n';
    return status;
  };
  std::optional<ResolvedBat> run;
  try {
    run.emplace(resolveBat(options));
  } catch (const robot::ParameterError& error) {
    return fail(error, kExitUsage);
  } catch (const problems::ConfigError& error) {
    return fail(error, kExitUsage);
  } catch (const problems::TaskError& error) {
    return fail(error, kExitUsage);
  } catch (const UsageError& error) {
    return fail(error, kExitUsage);
  } catch (const PlotError& error) {
    return fail(error, kExitUsage);
  }
  const std::shared_ptr<spdlog::logger> log = makeCommandLogger("bat", streams.err);
  try {
    return bat(options, *run, *log, started);
  } catch (const OutputError& error) {
    return fail(error, kExitFailure);
  } catch (const PlotError& error) {
    return fail(error, kExitFailure);
  } catch (const std::exception& error) {
    streams.err << "doggy bat: internal error: " << error.what() << '\n';
    return kExitFailure;
  }
}

Subcommand addBatCommand(CLI::App& parent) {
  CLI::App* command = parent.add_subcommand(
      "bat",
      "Run one batting task in closed loop (thesis §5.5): the TLOC solver drives the simulated plant "
      "(current-limited, zero-order hold at 250 Hz) by MPC (Pseudo Code 1) or a precomputed open-loop "
      "policy (Pseudo Code 2), and write config.yaml, trajectory.csv, solves.csv, summary.json and "
      "bat.png into --out.");
  auto options = std::make_shared<BatOptions>();
  addCommonOptions(*command, options->common, kBatDefaultOutDir);
  addTaskOptions(*command, options->task);
  command
      ->add_option("--config", options->config_file,
                   fmt::format("batting config file (horizon, model substeps, cost weights; YAML in the "
                               "problems/batting.yaml layout); default: {}",
                               problems::defaultBattingConfigFile().string()))
      ->type_name("FILE");
  addChoiceOption(*command, "--solver", options->solver, solvers::registeredSolverNames(),
                  "solver: tloc (the thesis' TLOC, 4 full iterations per solve, Pseudo Code 2) or tloc-ls "
                  "(TLOC with regularisation, line search and a convergence test, up to 20 iterations); "
                  "default: tloc");
  addChoiceOption(*command, "--mode", options->mode, kModes,
                  "mpc: re-solve every camera period (20 ms = 5 samples) from the measured state, warm-started "
                  "with the shifted previous policy (Pseudo Code 1); open-loop: solve once at t = 0 and run "
                  "that policy unchanged (Pseudo Code 2); default: mpc");
  command
      ->add_option("--delay-samples", options->delay_samples,
                   "computation and transfer delay in 4 ms samples (mpc only): after each solve the previous "
                   "shifted policy runs N samples longer, then the new one takes over at its step N; 0 = the "
                   "thesis' zero-delay simulation; default: 0")
      ->type_name("N")
      ->check(nonNegativeInteger());
  addChoiceOption(*command, "--plant", options->plant, kPlants,
                  "simulated plant: nominal (rigid, no Coriolis, as the thesis' §5.5 plant), bearing (flexible "
                  "yaw bearing, eq. (3.20), Table 5.2), coriolis (rigid with Coriolis terms), bearing+coriolis; "
                  "default: nominal");
  addOnOffOption(*command, "--model-damping", options->model_damping,
                 "belt damping d_s in the controller's model (off: d_s = 0, Table 5.1); default: on");
  addOnOffOption(*command, "--model-friction", options->model_friction,
                 "Coulomb friction mu_fm in the controller's model (off: mu_fm = 0, Table 5.1); default: on");
  command
      ->add_option_function<double>(
          "--duration", [options](const double& value) { options->duration_s = value; },
          "simulated time in s, in (0, 3600] and not before t_d; default: t_d + 1 s, or the horizon with "
          "--wait")
      ->type_name("SECONDS");
  command
      ->add_option("--seed", options->seed,
                   "seed of the plant's sensor noise (the controller reads the ideal state, so it does not "
                   "change the run yet), a non-negative integer; default: 1")
      ->type_name("N")
      ->check(nonNegativeInteger());
  command->footer(
      "Outputs in --out: config.yaml (every option, the robot parameters and the batting config), "
      "trajectory.csv (one row per 4 ms sample from t = 0: plant state, commanded torque u and pwm, applied "
      "pwm, current, produced motor torque, head position and velocity), solves.csv (one row per solve: time, "
      "status, iterations, solve time, cost), summary.json (status, achieved head position and velocity at "
      "t_d and their errors, torque and joint-limit margins, solve times; see "
      "experiments/src/bat_command.hpp for every key), bat.png with bat.dat and bat.gp (positions, "
      "velocities and torques per joint, t_d marked; edit the script and run 'gnuplot bat.gp' in that "
      "folder to restyle).\n"
      "Exit status: 0 success; 1 a solve or the plant failed (all outputs are written and summary.json's "
      "status names the failure) or an output could not be written; 2 bad option value, parameter file, "
      "batting config or task, or gnuplot missing (nothing is written, the output folder is not created).");

  return Subcommand{command, [options](const CommandStreams& streams) { return runBat(*options, streams); }};
}

}  // namespace doggy::experiments
