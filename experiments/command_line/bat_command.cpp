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

#include "bat_outputs.hpp"
#include "closed_loop.hpp"
#include "command_support.hpp"
#include "csv_writer.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "doggy/robot/parameters.hpp"
#include "doggy/solvers/solver.hpp"
#include "doggy/solvers/solver_registry.hpp"
#include "json_summary.hpp"
#include "logging.hpp"
#include "output_directory.hpp"
#include "plant_variant.hpp"
#include "qemu_link.hpp"
#include "plot.hpp"
#include "version.hpp"
#include "yaml_text.hpp"

namespace doggy::experiments {

namespace {
// The m4 preset's images doggy pil runs (firmware/hal/mps2_an386/CMakeLists.txt).
constexpr const char* kPilImage = "doggy_fw_mps2_an386";
constexpr const char* kHardCodedImage = "doggy_fw_hardcoded";
}  // namespace
namespace {

const std::vector<std::string> kModes = {"mpc", "open-loop"};
const std::vector<std::string> kFirmwareLoops = {"ideal", "sil"};
const std::vector<std::string>& kPlants = plantVariantNames();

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

/// The option values that need no file: mode, plant, solver, delay and gains (UsageError).
void checkBatChoices(const BatOptions& options) {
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
  if (options.solve_deadline_s && options.mode != "mpc") {
    throw UsageError("--solve-deadline-s: only with --mode mpc (the camera period is MPC's)");
  }
  const bool compiled_in = options.gains == "compiled-in";
  if (!compiled_in && options.gains != "stream") {
    throw UsageError(fmt::format("--gains: must be stream or compiled-in, got '{}'", options.gains));
  }
  if (compiled_in && options.firmware == "ideal") {
    throw UsageError("--gains compiled-in: the gains are compiled into the firmware; use --firmware sil or doggy pil");
  }
  if (compiled_in && options.mode != "open-loop") {
    throw UsageError("--gains compiled-in: the firmware plays one policy solved before t = 0; use --mode open-loop");
  }
}

/// --firmware into the settings: ideal, sil, or (doggy pil) the Cortex-M4 image in QEMU, which
/// must be able to start before anything runs.
void resolveFirmwareLoop(const BatOptions& options, bool compiled_in, ClosedLoopSettings& settings) {
  if (options.firmware == "pil") {
    settings.firmware = FirmwareLoop::kPil;
    QemuLinkOptions qemu;
    qemu.image = !options.pil_image.empty() ? options.pil_image
                 : compiled_in              ? m4FirmwareImage(kHardCodedImage)
                                            : m4FirmwareImage(kPilImage);
    qemu.qemu = options.qemu;
    if (findQemu(qemu.qemu).empty()) {
      throw UsageError(fmt::format("{}: not found; install the Debian package qemu-system-arm", qemu.qemu));
    }
    std::error_code ignored;
    if (!std::filesystem::is_regular_file(qemu.image, ignored)) {
      throw UsageError(fmt::format(
          "the firmware image {} does not exist; build it with {} (or name one with --image)", qemu.image.string(),
          compiled_in ? "'doggy export --format header --out DIR' (same task flags) and 'cmake --preset m4 "
                        "-DDOGGY_POLICY_HEADER_DIR=DIR && cmake --build --preset m4' (docs/firmware.md)"
                      : "'cmake --preset m4 && cmake --build --preset m4'"));
    }
    if (const std::string problem = firmwareImageProblem(qemu.image); !problem.empty()) {
      throw UsageError(fmt::format("--image: {} {}", qemu.image.string(), problem));
    }
    settings.firmware_transport = [qemu] { return std::make_unique<QemuLink>(qemu); };
  } else if (std::find(kFirmwareLoops.begin(), kFirmwareLoops.end(), options.firmware) != kFirmwareLoops.end()) {
    settings.firmware = options.firmware == "sil" ? FirmwareLoop::kSil : FirmwareLoop::kIdeal;
  } else {
    throw UsageError(fmt::format("--firmware: must be ideal or sil, got '{}' (processor in the loop: doggy pil)",
                                 options.firmware));
  }
}

void checkBatDuration(const BatOptions& options, const problems::Task& task) {
  if (!options.duration_s) return;
  const double duration_s = *options.duration_s;
  if (!std::isfinite(duration_s) || duration_s <= 0.0 || duration_s > 3600.0) {
    throw UsageError(fmt::format("--duration: must be in (0, 3600] s, got {}", duration_s));
  }
  if (task && duration_s < task->hit_time_s) {
    throw UsageError(fmt::format("--duration: {} s ends before the hit at t_d = {} s", duration_s,
                                 task->hit_time_s));
  }
}

ResolvedBat resolveBat(const BatOptions& options) {
  checkBatChoices(options);
  const bool compiled_in = options.gains == "compiled-in";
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
  settings.delay_compensation = options.delay_compensation;
  settings.solve_deadline_s = options.solve_deadline_s;
  settings.duration_s = options.duration_s;
  settings.plant = plantVariantOptions(options.plant, options.seed);
  settings.plant.sensor_noise = options.sensor_noise;
  settings.model = ModelVariant{options.model_damping, options.model_friction};
  settings.compiled_in_policy = compiled_in;
  resolveFirmwareLoop(options, compiled_in, settings);
  checkBatDuration(options, task);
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
      "  delay_compensation: \"{}\"\n"
      "  solve_deadline_s: {}\n"
      "  plant: {}\n"
      "  model_damping: \"{}\"\n"
      "  model_friction: \"{}\"\n"
      "  duration_s: {}{}\n"
      "  seed: {}\n"
      "  firmware: {}\n"
      "  gains: {}\n"
      "  sensor_noise: \"{}\"\n"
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
      yamlString(options.solver), options.mode, options.delay_samples, onOff(options.delay_compensation),
      options.solve_deadline_s ? fmt::format("{}", *options.solve_deadline_s) : std::string("null"),
      yamlString(options.plant),
      onOff(options.model_damping), onOff(options.model_friction), run.duration_s,
      options.duration_s ? "" : (task ? "  # default: t_d + 1 s" : "  # default: the horizon"), options.seed,
      options.firmware, options.gains, onOff(options.sensor_noise),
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

// --- summary.json -----------------------------------------------------------------------------

Summary makeSummary(const BatOptions& options, const ResolvedBat& run, const ClosedLoopResult& result,
                    double wall_time_s) {
  const problems::Task& task = run.task;
  Summary summary;
  summary["command"] = options.firmware == "pil" ? "pil" : "bat";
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
  summary["delay_compensation"] = options.delay_compensation;
  summary["solve_deadline_s"] = options.solve_deadline_s ? nlohmann::ordered_json(*options.solve_deadline_s)
                                                         : nlohmann::ordered_json(nullptr);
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
  summary["solve_time_p50_s"] = result.solve_time_p50_s;
  summary["solve_time_p99_s"] = result.solve_time_p99_s;
  summary["missed_periods"] = result.missed_periods;
  summary["solves"] = result.solves.size();
  summary["failed_solves"] = result.failed_solves;
  summary["policy_guard"] = policyGuardJson(result);
  int iterations = 0;
  for (const ClosedLoopSolve& s : result.solves) iterations += s.iterations;
  summary["iterations_total"] = iterations;
  summary["wall_time_s"] = wall_time_s;
  summary["firmware"] = options.firmware;
  summary["gains"] = options.gains;
  summary["sensor_noise"] = options.sensor_noise;
  if (result.firmware) summary["firmware_report"] = firmwareReportJson(*result.firmware);
  if (result.firmware && options.firmware == "pil") {
    summary["max_instructions_per_step"] = result.firmware->max_instructions_per_step;
    summary["median_instructions_per_step"] = result.firmware->median_instructions_per_step;
  }
  return summary;
}

// --- bat.png ----------------------------------------------------------------------------------

PngPlot makePlot(const BatOptions& options, const ResolvedBat& run, const ClosedLoopResult& result) {
  const std::string line1 = fmt::format("doggy bat: {} {}, plant {}, model {}{} — {}", options.mode, options.solver,
                                        options.plant, describeModel(run.settings.model),
                                        options.delay_samples > 0 && options.mode == "mpc"
                                            ? fmt::format(", delay {} samples ({})", options.delay_samples,
                                                          options.delay_compensation ? "compensated" : "uncompensated")
                                            : std::string(),
                                        describeTask(run.task));
  const std::vector<double> hit_times_s =
      run.task ? std::vector<double>{run.task->hit_time_s} : std::vector<double>{};
  return batPlot("bat", line1, hit_times_s, result);
}

// --- the run ----------------------------------------------------------------------------------

/// Every file doggy bat (and pil) writes: the output set.
std::vector<std::string> batOutputs() {
  std::vector<std::string> names = {"config.yaml", "trajectory.csv", "solves.csv", "summary.json"};
  for (std::string& name : plotFileNames("bat")) names.push_back(std::move(name));
  return names;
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

  OutputDirectory out = OutputDirectory::create(run.out_dir, batOutputs());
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
  const std::string gnuplot_messages = renderPlot(out, makePlot(options, run, result), batPlotData(result));
  if (!gnuplot_messages.empty()) log.warn("bat: gnuplot: {}", distinctLines(gnuplot_messages));
  out.commit();  // a failed run's set too: summary.json's status names the failure

  log.info("bat: {}; {} solves (median {:.2f} ms, p99 {:.2f} ms, max {:.2f} ms, {} missed the {:.0f} ms period), "
           "{} failed; wrote {} (config.yaml, trajectory.csv, solves.csv, summary.json, bat.png) in {:.2f} s",
           formatErrors(result), result.solves.size(), 1e3 * result.solve_time_median_s,
           1e3 * result.solve_time_p99_s, 1e3 * result.solve_time_max_s, result.missed_periods,
           1e3 * run.settings.update_period_samples * run.parameters.sample_time_s, result.failed_solves,
           out.path().string(), secondsSince(started));
  return result.ok() ? kExitOk : kExitFailure;
}

}  // namespace

int runBat(const BatOptions& options, const CommandStreams& streams) {
  const Clock::time_point started = Clock::now();
  const char* name = options.firmware == "pil" ? "pil" : "bat";  // doggy pil shares this run
  return runCommand<robot::ParameterError, problems::ConfigError, problems::TaskError, UsageError, PlotError>(
      name, streams, [&options] { return resolveBat(options); },
      [&](const ResolvedBat& run) {
        const std::shared_ptr<spdlog::logger> log = makeCommandLogger(name, streams.err);
        return bat(options, run, *log, started);
      });
}

namespace {
// The options doggy bat and doggy pil share (pil: the task flags and --out as bat).
void addBatOptions(CLI::App* command, const std::shared_ptr<BatOptions>& options, const std::filesystem::path& out_dir,
                   bool firmware_choice) {
  addCommonOptions(*command, options->common, out_dir);
  addTaskOptions(*command, options->task);
  command
      ->add_option("--config", options->config_file,
                   fmt::format("batting config file (horizon, model substeps, cost weights; YAML in the "
                               "problems/batting.yaml layout); default: {}",
                               problems::defaultBattingConfigFile().string()))
      ->type_name("FILE");
  addChoiceOption(*command, "--solver", options->solver, solvers::registeredSolverNames(),
                  "solver: " + solvers::solverHelpText() + "; default: tloc");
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
  addOnOffOption(*command, "--delay-compensation", options->delay_compensation,
                 "with --delay-samples N > 0: predict the state N samples ahead with the controller's model under "
                 "the policy running meanwhile, solve from it, and start the new policy at its step 0 N samples "
                 "after the state was read (sil/pil: GAINS from that sample; N at most 5); off: the uncompensated "
                 "delay; default: on");
  command
      ->add_option_function<double>(
          "--solve-deadline-s", [options](const double& value) { options->solve_deadline_s = value; },
          "mpc: the camera period (0.02 s) is a deadline: a solve longer than it is not used (the previous "
          "shifted policy keeps running) and ipopt/nlopt get this wall-clock budget, in (0, 0.02] s; default: "
          "none (every solve is used, as in the thesis' simulations; the misses are counted)")
      ->type_name("SECONDS")
      ->check(finiteNumber());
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
                   "seed of the plant's sensor noise (matters with --sensor-noise on and --firmware sil), a "
                   "non-negative integer; default: 1")
      ->type_name("N")
      ->check(nonNegativeInteger());
  if (firmware_choice) {
    addChoiceOption(*command, "--firmware", options->firmware, kFirmwareLoops,
                    "who runs the 250 Hz loop: ideal (the thesis' simulations: the policy on the true plant state), "
                    "sil (software in the loop: the firmware core with its Kalman filter, gain schedule, current "
                    "limit and fallback, fed by the plant's encoders and gyros over the link protocol; the solver "
                    "starts from the firmware's estimate and its gains apply from the next sample); processor in "
                    "the loop is 'doggy pil'; default: ideal");
  }
  addChoiceOption(*command, "--gains", options->gains, {"stream", "compiled-in"},
                  "with the firmware in the loop: stream (the PC sends the next 2 N_up steps every 20 ms) or "
                  "compiled-in (the thesis' hard-coded gains, §5.5.4: the open-loop policy from rest, solved before "
                  "t = 0 as doggy export solves it, played from the firmware's memory, then its position "
                  "controller; needs --mode open-loop; doggy pil runs the image built with doggy export --format "
                  "header, docs/firmware.md); default: stream");
  addOnOffOption(*command, "--sensor-noise", options->sensor_noise,
                 "white noise on the plant's gyros (bias and encoder quantisation are always there); default: off");
}
}  // namespace

Subcommand addBatCommand(CLI::App& parent) {
  CLI::App* command = parent.add_subcommand(
      "bat",
      "Run one batting task in closed loop (thesis §5.5): a solver (--solver, the thesis' TLOC by default) drives the simulated plant "
      "(current-limited, zero-order hold at 250 Hz) by MPC (Pseudo Code 1) or a precomputed open-loop "
      "policy (Pseudo Code 2), and write config.yaml, trajectory.csv, solves.csv, summary.json and "
      "bat.png into --out. With --firmware sil the firmware core runs the 250 Hz loop.");
  auto options = std::make_shared<BatOptions>();
  addBatOptions(command, options, kBatDefaultOutDir, true);
  command->footer(
      "Outputs in --out: config.yaml (every option, the robot parameters and the batting config), "
      "trajectory.csv (one row per 4 ms sample from t = 0: plant state, commanded torque u and pwm, applied "
      "pwm, current, produced motor torque, head position and velocity), solves.csv (one row per solve: time, "
      "status, iterations, solve time, cost), summary.json (status, achieved head position and velocity at "
      "t_d and their errors, torque and joint-limit margins, solve times; see "
      "experiments/command_line/bat_command.hpp for every key), bat.png with bat.dat and bat.gp (positions, "
      "velocities and torques per joint, t_d marked; edit the script and run 'gnuplot bat.gp' in that "
      "folder to restyle).\n"
      "Exit status: 0 success; 1 a solve or the plant failed (all outputs are written and summary.json's "
      "status names the failure) or an output could not be written; 2 bad option value, parameter file, "
      "batting config or task, an --out that cannot be written, or gnuplot missing (nothing is written, the "
      "output folder is not created).");

  return Subcommand{command, [options](const CommandStreams& streams) { return runBat(*options, streams); }};
}

Subcommand addPilCommand(CLI::App& parent) {
  CLI::App* command = parent.add_subcommand(
      "pil",
      "Processor in the loop: doggy bat with the Cortex-M4 firmware image running in QEMU (mps2-an386) as the "
      "microcontroller. Each 4 ms sample the PC plays the plant's sensors to it over its UART (SENSORS) and applies "
      "the pwm it answers (ACTUATION), in lockstep, and sends gains every 20 ms as doggy bat --firmware sil does. "
      "QEMU counts instructions (-icount): summary.json gives max_instructions_per_step and "
      "median_instructions_per_step.");
  auto options = std::make_shared<BatOptions>();
  options->firmware = "pil";
  options->common.out_dir = kPilDefaultOutDir;
  addBatOptions(command, options, kPilDefaultOutDir, false);
  command->add_option("--image", options->pil_image,
                      fmt::format("the firmware ELF; default: {} ({} with --gains compiled-in)",
                                  m4FirmwareImage(kPilImage).string(), m4FirmwareImage(kHardCodedImage).string()))
      ->type_name("FILE");
  command->add_option("--qemu", options->qemu, "the QEMU program (a path or a name in PATH); default: qemu-system-arm")
      ->type_name("PROGRAM");
  command->footer(
      "Outputs in --out as doggy bat (config.yaml, trajectory.csv, solves.csv, summary.json, bat.png), with the "
      "firmware's report and the instruction counts in summary.json.\n"
      "Exit status: 0 success; 1 a solve, the plant or the link to QEMU failed; 2 bad option value, parameter "
      "file, batting config or task, QEMU or the image missing (nothing is written).");
  return Subcommand{command, [options](const CommandStreams& streams) { return runBat(*options, streams); }};
}

}  // namespace doggy::experiments
