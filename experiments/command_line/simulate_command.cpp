#include "simulate_command.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <numbers>
#include <optional>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "calibration_log_csv.hpp"
#include "command_support.hpp"
#include "csv_writer.hpp"
#include "doggy/robot/dynamics.hpp"
#include "doggy/robot/parameters.hpp"
#include "doggy/robot/plant.hpp"
#include "json_summary.hpp"
#include "logging.hpp"
#include "output_directory.hpp"
#include "plot.hpp"
#include "version.hpp"
#include "yaml_text.hpp"

namespace doggy::experiments {
namespace {

using robot::BearingModel;
using robot::PlantSample;
using robot::PlantState;

/// Everything a run needs, validated before anything is written.
struct ResolvedRun {
  robot::RobotParameters parameters;
  PwmInput input;
  std::size_t intervals = 0;  // sample periods simulated; the CSV has intervals + 1 rows
  double sample_time_s = 0.0;
  std::filesystem::path params_file;
  std::filesystem::path out_dir;
};

/// The simulated time: whole sample periods, the last one possibly past the input's duration.
double simulatedDuration_s(const ResolvedRun& run) {
  return static_cast<double>(run.intervals) * run.sample_time_s;
}

ResolvedRun resolveRun(const SimulateOptions& options) {
  if (options.model != "rigid" && options.model != "bearing") {
    throw UsageError(fmt::format("--model: must be rigid or bearing, got '{}'", options.model));
  }
  if (std::string problem = OutputDirectory::problemWith(options.common.out_dir);
      !problem.empty()) {
    throw UsageError(problem);
  }
  robot::RobotParameters parameters = loadCommonParameters(options.common);
  const double sample_time_s = parameters.sample_time_s;
  PwmInput input = PwmInput::resolve(options.input, sample_time_s);
  requireGnuplot();
  // The tolerance keeps 10 s / 4 ms at 2500 intervals despite rounding in the division.
  const double intervals = std::ceil(input.duration_s() / sample_time_s - 1e-9);
  return ResolvedRun{std::move(parameters),
                     std::move(input),
                     static_cast<std::size_t>(std::max(intervals, 1.0)),
                     sample_time_s,
                     absoluteOrAsGiven(options.common.params_file),
                     options.common.out_dir};
}

// --- config.yaml ------------------------------------------------------------------------------

std::string configYaml(const SimulateOptions& options, const ResolvedRun& run) {
  const PwmInput& input = run.input;
  std::string yaml = fmt::format(
      "# doggy simulate: the fully resolved configuration of this run (doggy {}).\n"
      "# The same options give the same simulation.csv (the sensor noise is seeded).\n"
      "command: simulate\n"
      "doggy_version: {}\n"
      "options:                 # every option, defaults included, as doggy simulate spells it\n"
      "  params: {}\n"
      "  out: {}\n"
      "  input: {}\n"
      "  duration_s: {}{}\n"
      "  amplitude_pwm: {}\n"
      "  model: {}\n"
      "  coriolis: \"{}\"\n"
      "  static_friction: \"{}\"\n"
      "  sensor_noise: \"{}\"\n"
      "  seed: {}\n"
      "run:\n"
      "  input_kind: {}\n"
      "  sample_time_s: {}\n"
      "  samples: {}               # CSV rows, the initial state at t = 0 included\n"
      "  simulated_duration_s: {}  # whole samples\n",
      doggyVersion(), doggyVersion(), yamlString(run.params_file.string()),
      yamlString(absoluteOrAsGiven(run.out_dir).string()),
      yamlString(input.isProfile() ? absoluteOrAsGiven(input.profileFile()).string()
                                   : input.name()),
      input.duration_s(),
      options.input.duration_s
          ? ""
          : (input.isProfile() ? "  # default: the profile's length" : "  # default"),
      input.isProfile() ? std::string("null  # not used with a profile file")
                        : fmt::format("{}", input.amplitude_pwm()),
      options.model, onOff(options.coriolis), onOff(options.static_friction),
      onOff(options.sensor_noise), options.seed, input.isProfile() ? "profile_file" : "excitation",
      run.sample_time_s, run.intervals + 1, static_cast<double>(run.intervals) * run.sample_time_s);
  if (input.isProfile()) yaml += fmt::format("  profile_rows: {}\n", input.profile().rows());
  yaml += "robot_parameters:\n";
  yaml += indentLines(robot::formatParameters(run.parameters), "  ");
  return yaml;
}

// --- simulation.csv ---------------------------------------------------------------------------

std::vector<std::string> csvColumns() {
  std::vector<std::string> columns = timeAndPlantStateColumns();
  for (const char* name :
       {"pwm_command_{}", "pwm_applied_{}", "current_{}_A", "motor_torque_{}_Nm"}) {
    for (int motor = 1; motor <= 3; ++motor) {
      columns.push_back(fmt::format(fmt::runtime(name), motor));
    }
  }
  columns.emplace_back("power_W");
  columns.emplace_back("brake_duty");
  for (int motor = 1; motor <= 3; ++motor) {
    columns.push_back(fmt::format("encoder_counts_{}", motor));
  }
  for (const char* gyro : {"body", "head"}) {
    for (const char* axis : {"x", "y", "z"}) {
      columns.push_back(fmt::format("gyro_{}_{}_rad_per_s", gyro, axis));
    }
  }
  return columns;
}

void writeCsvRow(CsvWriter& csv, const PlantSample& sample) {
  csv.add(sample.time_s);
  for (Eigen::Index i = 0; i < sample.state.size(); ++i) csv.add(sample.state[i]);
  csv.add(sample.pwm_command);
  csv.add(sample.pwm_applied);
  csv.add(sample.current_A);
  csv.add(sample.motor_torque_Nm);
  csv.add(sample.electrical_power_W);
  csv.add(sample.brake_duty);
  for (const std::int64_t count : sample.sensors.encoder_counts) csv.add(count);
  csv.add(sample.sensors.body_gyro_rad_per_s);
  csv.add(sample.sensors.head_gyro_rad_per_s);
  csv.endRow();
}

// --- summary statistics -----------------------------------------------------------------------

class RunStatistics {
 public:
  explicit RunStatistics(const robot::JointParameters& joints)
      : lower_rad_(joints.lower_limit_rad), upper_rad_(joints.upper_limit_rad) {}

  void add(const PlantSample& sample) {
    ++samples_;
    for (Eigen::Index joint = 0; joint < 3; ++joint) {
      const double q = sample.state[kLinkQ + joint];
      max_abs_q_rad_[joint] = std::max(max_abs_q_rad_[joint], std::abs(q));
      // |q| over the limit on q's side of zero (the shipped ranges contain zero).
      const double side_limit = q >= 0.0 ? upper_rad_[joint] : lower_rad_[joint];
      limit_fraction_[joint] = std::max(limit_fraction_[joint], std::abs(q) / std::abs(side_limit));
      if (q < lower_rad_[joint] || q > upper_rad_[joint]) within_limits_ = false;
      peak_current_A_[joint] =
          std::max({peak_current_A_[joint], std::abs(sample.peak_current_A[joint]),
                    std::abs(sample.current_A[joint])});
    }
    for (Eigen::Index bearing = 0; bearing < BearingModel::kBearingDof; ++bearing) {
      max_bearing_rad_ =
          std::max(max_bearing_rad_, std::abs(sample.state[BearingModel::kQ + bearing]));
    }
    last_state_ = sample.state;
    last_time_s_ = sample.time_s;
  }

  std::size_t samples() const { return samples_; }
  double lastTime_s() const { return last_time_s_; }
  const PlantState& lastState() const { return last_state_; }
  const Eigen::Vector3d& maxAbsQ_rad() const { return max_abs_q_rad_; }
  const Eigen::Vector3d& limitFraction() const { return limit_fraction_; }
  bool withinLimits() const { return within_limits_; }
  const Eigen::Vector3d& peakCurrent_A() const { return peak_current_A_; }
  double maxBearingDeflection_rad() const { return max_bearing_rad_; }

 private:
  Eigen::Vector3d lower_rad_;
  Eigen::Vector3d upper_rad_;
  std::size_t samples_ = 0;
  Eigen::Vector3d max_abs_q_rad_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d limit_fraction_ = Eigen::Vector3d::Zero();
  bool within_limits_ = true;
  Eigen::Vector3d peak_current_A_ = Eigen::Vector3d::Zero();
  double max_bearing_rad_ = 0.0;
  PlantState last_state_ = PlantState::Zero();
  double last_time_s_ = 0.0;
};

nlohmann::ordered_json toJson(const Eigen::Vector3d& values) {
  return nlohmann::ordered_json::array({values[0], values[1], values[2]});
}

double finalEnergy_J(const SimulateOptions& options, const ResolvedRun& run,
                     const PlantState& state) {
  const robot::ModelEffects effects{options.coriolis, options.static_friction};
  if (options.model == "rigid") {
    return robot::RigidModel(run.parameters, effects).energy_J(robot::toRigidState(state));
  }
  return BearingModel(run.parameters, effects).energy_J(state);
}

// --- simulation.png ---------------------------------------------------------------------------

PlotData makePlotData() {
  return PlotData({"time_s", "q1_deg", "q2_deg", "q3_deg", "theta1_deg", "theta2_deg", "theta3_deg",
                   "dq1_deg_per_s", "dq2_deg_per_s", "dq3_deg_per_s", "dtheta1_deg_per_s",
                   "dtheta2_deg_per_s", "dtheta3_deg_per_s"});
}

void addPlotRow(PlotData& data, const PlantSample& sample) {
  const auto& x = sample.state;
  const double k = kDegreesPerRadian;
  data.addRow({sample.time_s, k * x[kLinkQ], k * x[kLinkQ + 1], k * x[kLinkQ + 2], k * x[kTheta],
               k * x[kTheta + 1], k * x[kTheta + 2], k * x[kLinkQd], k * x[kLinkQd + 1],
               k * x[kLinkQd + 2], k * x[kThetad], k * x[kThetad + 1], k * x[kThetad + 2]});
}

PngPlot makePlot(const SimulateOptions& options, const ResolvedRun& run) {
  const PwmInput& input = run.input;
  const std::string what =
      input.isProfile() ? fmt::format("profile {}", input.profileFile().filename().string())
                        : fmt::format("{} (amplitude {} pwm)", input.name(), input.amplitude_pwm());
  const std::string title = fmt::format(
      "doggy simulate: {}, {} model, Coriolis {}, static friction {}, sensor noise {}, seed {}",
      what, options.model, onOff(options.coriolis), onOff(options.static_friction),
      onOff(options.sensor_noise), options.seed);
  PngPlot plot;
  plot.name = "simulation";
  plot.width_px = 1500;
  plot.height_px = 800;
  plot.commands = fmt::format(
      R"gp(# Motor and link states as in thesis Fig. 4.8: link q solid, motor theta dashed.
# Columns of simulation.dat: 1 time_s, 2-4 q1..q3 (deg), 5-7 theta1..theta3 (deg),
# 8-10 dq1..dq3 (deg/s), 11-13 dtheta1..dtheta3 (deg/s); joints 1, 2, 3 = yaw, pitch, roll.
array joint_name[3] = ["yaw", "pitch", "roll"]
array joint_color[3] = ["#d62728", "#2ca02c", "#1f77b4"]  # red, green, blue as in the thesis
set multiplot layout 2,3 rowsfirst title {} noenhanced font ",12"
set grid
# Headroom above the curves for the legend.
set offsets 0, 0, graph 0.3, graph 0.05
set key top center horizontal samplen 3
set xlabel "time (s)"
set xrange [0:{}]
{}unset multiplot
)gp",
      gnuplotString(title), static_cast<double>(run.intervals) * run.sample_time_s,
      jointStatePanelsGnuplot());
  return plot;
}

// --- the run ----------------------------------------------------------------------------------

std::string describeInput(const PwmInput& input) {
  if (input.isProfile()) {
    return fmt::format("profile {} ({} rows)", input.profileFile().string(),
                       input.profile().rows());
  }
  return fmt::format("{} (amplitude {} pwm)", input.name(), input.amplitude_pwm());
}

void logRunStart(const SimulateOptions& options, const ResolvedRun& run, spdlog::logger& log) {
  const PwmInput& input = run.input;
  log.info(
      "simulate: {} for {} s ({} samples of {} ms), {} model, Coriolis {}, static friction "
      "{}, sensor noise {}, seed {}, parameters {}, output {}",
      describeInput(input), simulatedDuration_s(run), run.intervals + 1, run.sample_time_s * 1e3,
      options.model, onOff(options.coriolis), onOff(options.static_friction),
      onOff(options.sensor_noise), options.seed, run.params_file.string(), run.out_dir.string());
  if (input.isProfile() && input.profile().minimumRowSpacing_s() < run.sample_time_s - 1e-9) {
    log.warn(
        "simulate: {} has rows closer than one sample ({} ms); only the last row before "
        "each sample takes effect",
        input.profileFile().string(), run.sample_time_s * 1e3);
  }
}

robot::PlantOptions plantOptions(const SimulateOptions& options) {
  robot::PlantOptions plant_options;
  plant_options.bearing = options.model == "bearing";
  plant_options.effects = robot::ModelEffects{options.coriolis, options.static_friction};
  plant_options.sensor_noise = options.sensor_noise;
  plant_options.seed = options.seed;
  return plant_options;
}

/// Everything the run keeps of each plant sample: its simulation.csv row, the summary's
/// statistics, the plot's row and its log.csv row.
struct SampleRecorder {
  SampleRecorder(AtomicFile& csv_file, const ResolvedRun& run)
      : csv(csv_file, csvColumns()), statistics(run.parameters.joints) {}

  void record(const PlantSample& sample) {
    writeCsvRow(csv, sample);
    statistics.add(sample);
    addPlotRow(plot_data, sample);
    if (!calibration_log.samples.empty()) calibration_log.samples.back().pwm = sample.pwm_command;
    calibration::CalibrationSample row;
    row.time_s = sample.time_s;
    row.encoder_counts = sample.sensors.encoder_counts;
    row.body_gyro_rad_per_s = sample.sensors.body_gyro_rad_per_s;
    row.head_gyro_rad_per_s = sample.sensors.head_gyro_rad_per_s;
    row.current_A = sample.current_A;
    calibration_log.samples.push_back(row);  // pwm: set by the next sample (0 in the last row)
    true_states.push_back(sample.state);
  }

  CsvWriter csv;
  RunStatistics statistics;
  PlotData plot_data = makePlotData();
  // log.csv, the calibration log (docs/calibration.md): row n is the readings at t_n and the
  // pwm held from t_n on, which the next plant sample reports as its command.
  calibration::CalibrationLog calibration_log;
  TrueStates true_states;
};

/// How the sample loop ended: the plant's last status and the loop's wall time.
struct LoopOutcome {
  robot::PlantStatus status = robot::PlantStatus::kOk;
  double wall_time_s = 0.0;
};

/// The plant from rest at t = 0 under the input, every sample recorded, until run.intervals
/// sample periods are simulated or the plant fails.
LoopOutcome runPlant(robot::Plant& plant, const ResolvedRun& run, SampleRecorder& recorder,
                     spdlog::logger& log) {
  const double simulated_s = simulatedDuration_s(run);
  const Clock::time_point loop_started = Clock::now();
  robot::PlantStatus status = plant.reset(PlantState::Zero(), 0.0);
  if (status == robot::PlantStatus::kOk) recorder.record(plant.last());
  std::size_t next_progress_decile = 1;
  bool report_progress = false;
  for (std::size_t n = 0; n < run.intervals && status == robot::PlantStatus::kOk; ++n) {
    status = plant.step(run.input.commandAt(static_cast<double>(n) * run.sample_time_s));
    if (status != robot::PlantStatus::kOk) break;
    recorder.record(plant.last());
    if ((n + 1) * 10 >= next_progress_decile * run.intervals && next_progress_decile < 10) {
      // Only runs expected to take more than a few seconds report progress (decided at the
      // first tenth); a short one is over before anyone looks.
      if (next_progress_decile == 1) report_progress = secondsSince(loop_started) > 0.3;
      if (report_progress) {
        log.info("simulate: {} % (t = {:.2f} s of {} s, {:.1f} s elapsed)",
                 next_progress_decile * 10, plant.last().time_s, simulated_s,
                 secondsSince(loop_started));
      }
      ++next_progress_decile;
    }
  }
  return LoopOutcome{status, secondsSince(loop_started)};
}

/// The simulated time of the samples recorded (0 if none were).
double recordedDuration_s(const RunStatistics& statistics) {
  return statistics.samples() > 0 ? statistics.lastTime_s() : 0.0;
}

Summary simulationSummary(const SimulateOptions& options, const ResolvedRun& run,
                          const RunStatistics& statistics, const LoopOutcome& outcome,
                          const robot::Plant& plant) {
  const PwmInput& input = run.input;
  const bool ok = outcome.status == robot::PlantStatus::kOk;
  const double duration_s = recordedDuration_s(statistics);
  Summary summary;
  summary["command"] = "simulate";
  summary["doggy_version"] = std::string(doggyVersion());
  summary["status"] = ok ? "ok" : robot::toString(outcome.status);
  summary["message"] = ok ? std::string() : plant.message();
  summary["input"] =
      input.isProfile() ? absoluteOrAsGiven(input.profileFile()).string() : input.name();
  summary["amplitude_pwm"] = input.isProfile() ? nlohmann::ordered_json(nullptr)
                                               : nlohmann::ordered_json(input.amplitude_pwm());
  summary["model"] = options.model;
  summary["effects"] = {{"coriolis", options.coriolis},
                        {"static_friction", options.static_friction},
                        {"sensor_noise", options.sensor_noise}};
  summary["seed"] = options.seed;
  summary["sample_time_s"] = run.sample_time_s;
  summary["samples"] = statistics.samples();
  summary["duration_s"] = duration_s;
  summary["max_abs_q_rad"] = toJson(statistics.maxAbsQ_rad());
  summary["joint_lower_limit_rad"] = toJson(run.parameters.joints.lower_limit_rad);
  summary["joint_upper_limit_rad"] = toJson(run.parameters.joints.upper_limit_rad);
  summary["joint_limit_fraction"] = toJson(statistics.limitFraction());
  summary["within_joint_limits"] = statistics.withinLimits();
  summary["peak_current_A"] = toJson(statistics.peakCurrent_A());
  summary["current_limit_A"] = run.parameters.motor.current_limit_A;
  summary["max_bearing_deflection_rad"] = statistics.maxBearingDeflection_rad();
  summary["final_energy_J"] = finalEnergy_J(options, run, statistics.lastState());
  summary["wall_time_s"] = outcome.wall_time_s;
  summary["realtime_factor"] = outcome.wall_time_s > 0.0 ? duration_s / outcome.wall_time_s : 0.0;
  return summary;
}

/// Every file doggy simulate writes (the output set; a plant failure writes them all too).
std::vector<std::string> simulateOutputs() {
  std::vector<std::string> names = {"config.yaml", "simulation.csv", "log.csv", "summary.json"};
  for (std::string& name : plotFileNames("simulation")) names.push_back(std::move(name));
  return names;
}

int simulate(const SimulateOptions& options, const ResolvedRun& run, spdlog::logger& log,
             Clock::time_point started) {
  logRunStart(options, run, log);
  robot::Plant plant(run.parameters, plantOptions(options));

  OutputDirectory out = OutputDirectory::create(run.out_dir, simulateOutputs());
  out.writeFile("config.yaml", configYaml(options, run));

  AtomicFile csv_file = out.open("simulation.csv");
  SampleRecorder recorder(csv_file, run);
  const LoopOutcome outcome = runPlant(plant, run, recorder, log);
  csv_file.commit();
  out.writeFile("log.csv", formatCalibrationLog(recorder.calibration_log, &recorder.true_states));

  const RunStatistics& statistics = recorder.statistics;
  const bool ok = outcome.status == robot::PlantStatus::kOk;
  if (!ok) {
    log.error("simulate: the plant stopped after t = {} s: {}: {}", statistics.lastTime_s(),
              robot::toString(outcome.status), plant.message());
  }
  writeSummary(out, simulationSummary(options, run, statistics, outcome, plant));

  if (!statistics.withinLimits()) {
    const Eigen::Vector3d& fraction = statistics.limitFraction();
    log.warn(
        "simulate: a joint left its range (max |q| / limit: yaw {:.2f}, pitch {:.2f}, roll "
        "{:.2f}); the plant has no end stops, so the motion past the limit is not physical",
        fraction[0], fraction[1], fraction[2]);
  }

  const std::string gnuplot_messages = renderPlot(out, makePlot(options, run), recorder.plot_data);
  if (!gnuplot_messages.empty()) log.warn("simulate: gnuplot: {}", distinctLines(gnuplot_messages));
  out.commit();

  const double duration_s = recordedDuration_s(statistics);
  const double wall_time_s = outcome.wall_time_s;
  log.info(
      "simulate: wrote {} (config.yaml, simulation.csv, log.csv, summary.json, simulation.png) in "
      "{:.2f} s; simulating {} s took {:.2f} s ({:.1f}x real time)",
      out.path().string(), secondsSince(started), duration_s, wall_time_s,
      wall_time_s > 0.0 ? duration_s / wall_time_s : 0.0);
  return ok ? kExitOk : kExitFailure;
}

}  // namespace

int runSimulate(const SimulateOptions& options, const CommandStreams& streams) {
  const Clock::time_point started = Clock::now();
  return runCommand<robot::ParameterError, PwmProfileError, UsageError, PlotError>(
      "simulate", streams, [&options] { return resolveRun(options); },
      [&](const ResolvedRun& run) {
        const std::shared_ptr<spdlog::logger> log = makeCommandLogger("simulate", streams.err);
        return simulate(options, run, *log, started);
      });
}

Subcommand addSimulateCommand(CLI::App& parent) {
  CLI::App* command = parent.add_subcommand(
      "simulate",
      "Simulate the robot in open loop (the SUNDIALS plant of thesis §5.5) under a pwm "
      "excitation or profile, and write config.yaml, simulation.csv, summary.json and "
      "simulation.png into --out.");
  auto options = std::make_shared<SimulateOptions>();
  addCommonOptions(*command, options->common, kSimulateDefaultOutDir);

  CLI::Option* input_option =
      command
          ->add_option_function<std::string>(
              "--input", [options](const std::string& value) { options->input.input = value; },
              "pwm input: a built-in excitation, chirp (default; 0.5-8 Hz logarithmic sine sweep on "
              "all joints, phase-shifted), steps (+a/-a doublets of 0.25 s each, one joint at a "
              "time), zero, or calibration (the calibration motion of thesis ch. 4: per joint a "
              "multisine of 0.4-11.5 Hz that identifies every parameter; 60 s, amplitude 0.3 by "
              "default), or the path of a pwm profile CSV (header time_s,pwm_1,pwm_2,pwm_3; "
              "times in s from 0, strictly increasing; duties in [-1, 1], zero-order held)")
          ->type_name("NAME|FILE");
  command
      ->add_option_function<std::string>(
          "--excitation", [options](const std::string& value) { options->input.input = value; },
          "the same as --input (e.g. --excitation calibration)")
      ->type_name("NAME|FILE")
      ->excludes(input_option);
  command
      ->add_option_function<double>(
          "--duration", [options](const double& value) { options->input.duration_s = value; },
          fmt::format("simulated time in s, in (0, {}]; default: 10 for a built-in excitation (60 for "
                      "calibration), the profile's length (last time + one 4 ms sample) for a file",
                      kMaxDuration_s))
      ->type_name("SECONDS");
  addChoiceOption(*command, "--model", options->model, {"rigid", "bearing"},
                  "plant model: rigid (12 states, eq. (3.6)) or bearing (flexible yaw bearing, 16 "
                  "states, eq. (3.20)); default: bearing");
  addOnOffOption(*command, "--coriolis", options->coriolis,
                 "Coriolis and centrifugal terms in the plant (neglected by the thesis' model); "
                 "default: on");
  addOnOffOption(*command, "--static-friction", options->static_friction,
                 "Stribeck break-away friction in the plant instead of pure Coulomb friction; "
                 "default: off");
  addOnOffOption(*command, "--sensor-noise", options->sensor_noise,
                 "white noise on the gyroscopes (bias and encoder quantisation stay); default: on");
  command
      ->add_option("--seed", options->seed,
                   "seed of the sensor noise, a non-negative integer; default: 1")
      ->type_name("N")
      ->check(nonNegativeInteger());
  command
      ->add_option_function<double>(
          "--amplitude", [options](const double& value) { options->input.amplitude_pwm = value; },
          "amplitude of the built-in excitations, pwm duty in (0, 1]; default: 0.15 (0.3 for "
          "calibration; both keep the joints inside their limits)")
      ->type_name("PWM");
  command->footer(
      "Outputs in --out: config.yaml (every option and the robot parameters), simulation.csv "
      "(one row per 4 ms sample from t = 0: state, pwm command and applied pwm, currents, "
      "torques, power, sensor readings), log.csv (the encoder and gyro log in the calibration "
      "format of docs/calibration.md, with the true states: doggy calibrate --log reads it), summary.json (see experiments/command_line/simulate_command.hpp "
      "for its keys), simulation.png with simulation.dat and simulation.gp (edit the script and "
      "run 'gnuplot simulation.gp' in that folder to restyle).\n"
      "Exit status: 0 success; 1 the plant failed (what was simulated up to the failure is "
      "written and summary.json's status names the failure) or an output could not be written; "
      "2 bad option value, parameter file or profile file, an --out that cannot be written, or "
      "gnuplot missing (nothing is written, the output folder is not created).");

  return Subcommand{
      command, [options](const CommandStreams& streams) { return runSimulate(*options, streams); }};
}

}  // namespace doggy::experiments
