#include "calibrate_command.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "calibration_log_csv.hpp"
#include "command_support.hpp"
#include "csv_writer.hpp"
#include "doggy/calibration/calibration.hpp"
#include "doggy/fw/estimator.hpp"
#include "doggy/robot/plant.hpp"
#include "doggy/solvers/firmware_export.hpp"
#include "json_summary.hpp"
#include "logging.hpp"
#include "output_directory.hpp"
#include "plot.hpp"
#include "version.hpp"
#include "yaml_text.hpp"

namespace doggy::experiments {
namespace {

using calibration::CalibrationModelKind;
using calibration::CalibrationResult;
using calibration::CalibrationStatus;
using robot::PlantState;

constexpr std::array<const char*, 3> kJointNames = {"yaw", "pitch", "roll"};
// The plant state of eq. (3.19): q = (q_b1, q_b2, q1..q3), q̇, θ, θ̇.
constexpr int kLinkQ = 2, kLinkQd = 7, kTheta = 10, kThetad = 13;

struct ResolvedCalibration {
  robot::RobotParameters initial;
  std::optional<robot::RobotParameters> truth;
  CalibrationLogFile log;
  CalibrationModelKind model = CalibrationModelKind::kBearing;
  std::filesystem::path out_dir;
};

ResolvedCalibration resolveCalibration(const CalibrateOptions& options) {
  if (options.model != "rigid" && options.model != "bearing") {
    throw UsageError(fmt::format("--model: must be rigid or bearing, got '{}'", options.model));
  }
  if (options.max_iterations < 1) {
    throw UsageError(fmt::format("--max-iterations: must be at least 1, got {}", options.max_iterations));
  }
  if (options.threads < 0 || options.threads > kMaxJobs) {
    throw UsageError(fmt::format("--threads: must be in [0, {}] (0: every core), got {}", kMaxJobs, options.threads));
  }
  if (std::string problem = OutputDirectory::problemWith(options.common.out_dir); !problem.empty()) {
    throw UsageError(problem);
  }
  if (!(options.perturb >= 0.0 && options.perturb < 1.0)) {
    throw UsageError(fmt::format("--perturb: must be in [0, 1), got {}", options.perturb));
  }
  ResolvedCalibration run;
  run.initial = loadCommonParameters(options.common);
  if (options.perturb > 0.0) {
    const auto perturbed = [&](auto lambda) {
      for (Eigen::Index i = 0; i < lambda.size(); ++i) lambda(i) += std::log1p(i % 2 == 0 ? options.perturb : -options.perturb);
      return lambda;
    };
    run.initial = options.model == "rigid"
                      ? calibration::withLogDynamicsParameters<3>(run.initial, perturbed(calibration::logDynamicsParameters<3>(run.initial)))
                      : calibration::withLogDynamicsParameters<5>(run.initial, perturbed(calibration::logDynamicsParameters<5>(run.initial)));
    // The sensors as if nothing were known: no bias, the IMUs mounted as drawn. The rigid model
    // cannot see the body IMU's rotation about the yaw axis (it is held at its start), so there
    // the body rotation keeps its --params value.
    run.initial.sensors.body_gyro.bias_rad_per_s.setZero();
    run.initial.sensors.head_gyro.bias_rad_per_s.setZero();
    run.initial.sensors.head_gyro.mounting_rotation_rad.setZero();
    if (options.model == "bearing") run.initial.sensors.body_gyro.mounting_rotation_rad.setZero();
  }
  if (!options.truth_file.empty()) run.truth = robot::loadParameters(options.truth_file);
  run.log = readCalibrationLog(options.log_file, run.initial.sample_time_s);
  run.model = options.model == "rigid" ? CalibrationModelKind::kRigid : CalibrationModelKind::kBearing;
  run.out_dir = options.common.out_dir;
  return run;
}

/// A calibrated state in the plant's bearing layout (the rigid model's bearing stays 0).
PlantState toPlantLayout(const Eigen::VectorXd& x) {
  if (x.size() == PlantState::RowsAtCompileTime) return x;
  return robot::fromRigidState(x);
}

bool isRelativeScale(const std::string& name) {
  // Biases and rotation-vector components can be 0: their error is absolute.
  return name.find("bias_rad_per_s") == std::string::npos && name.find("mounting_rotation_rad") == std::string::npos;
}

// --- validation (Fig. 4.2/4.3) ----------------------------------------------------------------------

struct Validation {
  bool ok = true;
  std::string message;
  // RMS of predicted − measured: motor angles θ (rad), body gyro, head gyro (rad/s), per axis.
  Eigen::Vector3d motor_angle_rms_rad = Eigen::Vector3d::Zero();
  Eigen::Vector3d body_gyro_rms_rad_per_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d head_gyro_rms_rad_per_s = Eigen::Vector3d::Zero();
  PlotData data{{"time_s", "theta1_meas_deg", "theta2_meas_deg", "theta3_meas_deg", "theta1_pred_deg",
                 "theta2_pred_deg", "theta3_pred_deg", "w1x_meas", "w1y_meas", "w1z_meas", "w1x_pred", "w1y_pred",
                 "w1z_pred", "w2x_meas", "w2y_meas", "w2z_meas", "w2x_pred", "w2y_pred", "w2z_pred"}};
};

Validation validate(const robot::RobotParameters& identified, CalibrationModelKind kind, bool coriolis,
                    const CalibrationResult& result, const calibration::CalibrationLog& log) {
  Validation v;
  robot::PlantOptions options;
  options.bearing = kind == CalibrationModelKind::kBearing;
  // The calibration's model: Coulomb friction, the Coriolis terms as calibrated.
  options.effects = robot::ModelEffects{.coriolis = coriolis, .static_friction = false};
  options.sensor_noise = false;
  robot::Plant plant(identified, options);
  robot::PlantStatus status = plant.reset(toPlantLayout(result.states.front()), log.samples.front().time_s);
  const double resolution_rad = identified.encoderResolution_rad();
  const double deg = kDegreesPerRadian;
  Eigen::Vector3d theta_sq = Eigen::Vector3d::Zero(), body_sq = Eigen::Vector3d::Zero(), head_sq = Eigen::Vector3d::Zero();
  std::size_t n = 0;
  for (; n < log.samples.size() && status == robot::PlantStatus::kOk; ++n) {
    const calibration::CalibrationSample& measured = log.samples[n];
    const robot::SensorReadings& predicted = plant.last().sensors;
    Eigen::Vector3d theta_measured, theta_predicted;
    for (int j = 0; j < 3; ++j) {
      theta_measured[j] = static_cast<double>(measured.encoder_counts[static_cast<std::size_t>(j)]) * resolution_rad;
      theta_predicted[j] = plant.last().state[kTheta + j];
    }
    theta_sq += (theta_predicted - theta_measured).cwiseAbs2();
    body_sq += (predicted.body_gyro_rad_per_s - measured.body_gyro_rad_per_s).cwiseAbs2();
    head_sq += (predicted.head_gyro_rad_per_s - measured.head_gyro_rad_per_s).cwiseAbs2();
    const Eigen::Vector3d& w1 = measured.body_gyro_rad_per_s;
    const Eigen::Vector3d& w2 = measured.head_gyro_rad_per_s;
    const Eigen::Vector3d& p1 = predicted.body_gyro_rad_per_s;
    const Eigen::Vector3d& p2 = predicted.head_gyro_rad_per_s;
    v.data.addRow({measured.time_s, deg * theta_measured[0], deg * theta_measured[1], deg * theta_measured[2],
                   deg * theta_predicted[0], deg * theta_predicted[1], deg * theta_predicted[2], deg * w1[0],
                   deg * w1[1], deg * w1[2], deg * p1[0], deg * p1[1], deg * p1[2], deg * w2[0], deg * w2[1],
                   deg * w2[2], deg * p2[0], deg * p2[1], deg * p2[2]});
    if (n + 1 < log.samples.size()) status = plant.step(measured.pwm);
  }
  if (status != robot::PlantStatus::kOk) {
    v.ok = false;
    v.message = fmt::format("the prediction stopped at sample {}: {}: {}", n, robot::toString(status), plant.message());
  }
  const double count = static_cast<double>(std::max<std::size_t>(n, 1));
  v.motor_angle_rms_rad = (theta_sq / count).cwiseSqrt();
  v.body_gyro_rms_rad_per_s = (body_sq / count).cwiseSqrt();
  v.head_gyro_rms_rad_per_s = (head_sq / count).cwiseSqrt();
  return v;
}

// --- the estimator's evaluation (Fig. 4.5/4.6) ---------------------------------------------------------

/// Position (q and θ, rad) and velocity (q̇ and θ̇, rad/s) errors of the Kalman filter against a
/// reference state sequence, over the link and motor coordinates (the bearing coordinates too
/// when the reference has them).
struct EstimatorErrors {
  double position_rms_rad = 0.0, position_max_rad = 0.0;
  double velocity_rms_rad_per_s = 0.0, velocity_max_rad_per_s = 0.0;
};

class ErrorAccumulator {
 public:
  explicit ErrorAccumulator(bool with_bearing) : with_bearing_(with_bearing) {}
  /// Adds one sample; returns its largest |position error| (rad) and |velocity error| (rad/s),
  /// the curves of thesis Fig. 4.6.
  std::pair<double, double> add(const PlantState& estimate, const PlantState& reference) {
    const PlantState e = estimate - reference;
    const int first = with_bearing_ ? 0 : static_cast<int>(kLinkQ);
    double sample_position_max = 0.0, sample_velocity_max = 0.0;
    const auto position_error = [&](double value) {
      position(value);
      sample_position_max = std::max(sample_position_max, std::abs(value));
    };
    const auto velocity_error = [&](double value) {
      velocity(value);
      sample_velocity_max = std::max(sample_velocity_max, std::abs(value));
    };
    for (int i = first; i < 5; ++i) position_error(e[i]);
    for (int i = first; i < 5; ++i) velocity_error(e[5 + i]);
    for (int i = 0; i < 3; ++i) position_error(e[kTheta + i]);
    for (int i = 0; i < 3; ++i) velocity_error(e[kThetad + i]);
    return {sample_position_max, sample_velocity_max};
  }
  EstimatorErrors result() const {
    EstimatorErrors r;
    r.position_rms_rad = position_count_ > 0 ? std::sqrt(position_sq_ / static_cast<double>(position_count_)) : 0.0;
    r.velocity_rms_rad_per_s = velocity_count_ > 0 ? std::sqrt(velocity_sq_ / static_cast<double>(velocity_count_)) : 0.0;
    r.position_max_rad = position_max_;
    r.velocity_max_rad_per_s = velocity_max_;
    return r;
  }

 private:
  void position(double e) {
    position_sq_ += e * e;
    ++position_count_;
    position_max_ = std::max(position_max_, std::abs(e));
  }
  void velocity(double e) {
    velocity_sq_ += e * e;
    ++velocity_count_;
    velocity_max_ = std::max(velocity_max_, std::abs(e));
  }
  bool with_bearing_;
  double position_sq_ = 0.0, velocity_sq_ = 0.0, position_max_ = 0.0, velocity_max_ = 0.0;
  std::size_t position_count_ = 0, velocity_count_ = 0;
};

struct EstimatorEvaluation {
  EstimatorErrors vs_calibration;
  std::optional<EstimatorErrors> vs_truth;
  std::uint32_t gated = 0;
  std::uint32_t resets = 0;
  PlotData data{{"time_s", "q1_kf_deg", "q2_kf_deg", "q3_kf_deg", "q1_cal_deg", "q2_cal_deg", "q3_cal_deg",
                 "dq1_kf_deg_per_s", "dq2_kf_deg_per_s", "dq3_kf_deg_per_s", "dq1_cal_deg_per_s", "dq2_cal_deg_per_s",
                 "dq3_cal_deg_per_s", "position_error_cal_deg", "velocity_error_cal_deg_per_s",
                 "position_error_true_deg", "velocity_error_true_deg_per_s"}};
};

/// One log row as the firmware's filter reads it (Firmware::step does the same with its sensors).
fw::KalmanFilter::Measurement kalmanMeasurement(const calibration::CalibrationSample& s, const fw::FirmwareConfig& config) {
  fw::KalmanFilter::Measurement z{};
  for (int j = 0; j < 3; ++j) {
    // As Firmware::step: the count in float times the resolution in float.
    z.motor_angle_rad[j] = static_cast<float>(s.encoder_counts[static_cast<std::size_t>(j)]) * config.encoder_resolution_rad;
    z.body_gyro_rad_per_s[j] = static_cast<float>(s.body_gyro_rad_per_s[j]);
    z.head_gyro_rad_per_s[j] = static_cast<float>(s.head_gyro_rad_per_s[j]);
  }
  return z;
}

/// The firmware's own Kalman filter, configured from `parameters` as doggy export configures the
/// microcontroller, over the whole log: its estimate after every sample (plant layout).
struct FilterRun {
  std::vector<PlantState> states;
  std::uint32_t gated = 0;
  std::uint32_t resets = 0;
};

FilterRun runKalmanFilter(const robot::RobotParameters& parameters, const calibration::CalibrationLog& log) {
  const fw::FirmwareConfig config = solvers::firmwareConfig(parameters);
  fw::KalmanFilter filter;
  filter.configure(config.estimator, config.sample_time_s);
  FilterRun run;
  run.states.reserve(log.samples.size());
  for (const calibration::CalibrationSample& s : log.samples) {
    const fw::KalmanFilter::StepReport report = filter.step(kalmanMeasurement(s, config));
    run.gated += report.gated;
    if (report.diverged) ++run.resets;
    PlantState x;
    for (int i = 0; i < PlantState::RowsAtCompileTime; ++i) x[i] = static_cast<double>(filter.state()[i]);
    run.states.push_back(x);
  }
  return run;
}

EstimatorEvaluation evaluateEstimator(const robot::RobotParameters& identified, CalibrationModelKind kind,
                                      const CalibrationResult& result, const CalibrationLogFile& file) {
  const FilterRun filter = runKalmanFilter(identified, file.log);
  EstimatorEvaluation evaluation;
  evaluation.gated = filter.gated;
  evaluation.resets = filter.resets;
  ErrorAccumulator vs_calibration(kind == CalibrationModelKind::kBearing);
  std::optional<ErrorAccumulator> vs_truth;
  if (file.true_states) vs_truth.emplace(true);
  const double deg = kDegreesPerRadian;
  for (std::size_t n = 0; n < file.log.samples.size(); ++n) {
    const PlantState& estimate = filter.states[n];
    const PlantState calibrated = toPlantLayout(result.states[n]);
    const auto [position_error_cal, velocity_error_cal] = vs_calibration.add(estimate, calibrated);
    // Without true states (a robot's log) their error columns are NaN, and the plot leaves them out.
    std::pair<double, double> error_true{std::numeric_limits<double>::quiet_NaN(),
                                         std::numeric_limits<double>::quiet_NaN()};
    if (vs_truth) error_true = vs_truth->add(estimate, (*file.true_states)[n]);
    evaluation.data.addRow({file.log.samples[n].time_s, deg * estimate[kLinkQ], deg * estimate[kLinkQ + 1],
                            deg * estimate[kLinkQ + 2], deg * calibrated[kLinkQ], deg * calibrated[kLinkQ + 1],
                            deg * calibrated[kLinkQ + 2], deg * estimate[kLinkQd], deg * estimate[kLinkQd + 1],
                            deg * estimate[kLinkQd + 2], deg * calibrated[kLinkQd], deg * calibrated[kLinkQd + 1],
                            deg * calibrated[kLinkQd + 2], deg * position_error_cal, deg * velocity_error_cal,
                            deg * error_true.first, deg * error_true.second});
  }
  evaluation.vs_calibration = vs_calibration.result();
  if (vs_truth) evaluation.vs_truth = vs_truth->result();
  return evaluation;
}

/// The filter's estimates as the calibration's initial states, in the layout of `kind` (rigid:
/// the bearing coordinates dropped).
std::vector<Eigen::VectorXd> kalmanFilterStates(const robot::RobotParameters& parameters, CalibrationModelKind kind,
                                                const calibration::CalibrationLog& log) {
  std::vector<Eigen::VectorXd> states;
  for (const PlantState& x : runKalmanFilter(parameters, log).states) {
    if (kind == CalibrationModelKind::kBearing) {
      states.emplace_back(x);
    } else {
      states.emplace_back(robot::toRigidState(x));
    }
  }
  return states;
}

nlohmann::ordered_json errorsJson(const EstimatorErrors& e) {
  return {{"position_rms_deg", kDegreesPerRadian * e.position_rms_rad},
          {"position_max_deg", kDegreesPerRadian * e.position_max_rad},
          {"velocity_rms_deg_per_s", kDegreesPerRadian * e.velocity_rms_rad_per_s},
          {"velocity_max_deg_per_s", kDegreesPerRadian * e.velocity_max_rad_per_s}};
}

nlohmann::ordered_json vectorJson(const Eigen::Vector3d& v) { return nlohmann::ordered_json::array({v[0], v[1], v[2]}); }

// --- plots -------------------------------------------------------------------------------------------

PngPlot validationPlot(const std::string& title) {
  PngPlot plot;
  plot.name = "validation";
  plot.width_px = 1500;
  plot.height_px = 1000;
  plot.commands = fmt::format(
      R"gp(# Thesis Fig. 4.2/4.3: measured (solid) against predicted from the first calibrated state (dashed).
# Columns of validation.dat: 1 time_s; 2-4 measured theta1..3 (deg), 5-7 predicted; 8-10 measured
# body gyro x, y, z (deg/s), 11-13 predicted; 14-16 measured head gyro x, y, z (deg/s), 17-19 predicted.
array axis_color[3] = ["#d62728", "#2ca02c", "#1f77b4"]
set multiplot layout 3,1 title {} noenhanced font ",12"
set grid
set key top right horizontal samplen 3
set xlabel "time (s)"
set ylabel "motor angle (deg)"
plot for [i=1:3] data_file using 1:(column(1+i)) with lines lc rgb axis_color[i] title sprintf("theta%d measured", i), \
     for [i=1:3] data_file using 1:(column(4+i)) with lines dt 2 lc rgb axis_color[i] title sprintf("theta%d predicted", i)
set ylabel "body gyro (deg/s)"
plot for [i=1:3] data_file using 1:(column(7+i)) with lines lc rgb axis_color[i] title sprintf("w1 %s measured", i==1?"x":i==2?"y":"z"), \
     for [i=1:3] data_file using 1:(column(10+i)) with lines dt 2 lc rgb axis_color[i] title sprintf("w1 %s predicted", i==1?"x":i==2?"y":"z")
set ylabel "head gyro (deg/s)"
plot for [i=1:3] data_file using 1:(column(13+i)) with lines lc rgb axis_color[i] title sprintf("w2 %s measured", i==1?"x":i==2?"y":"z"), \
     for [i=1:3] data_file using 1:(column(16+i)) with lines dt 2 lc rgb axis_color[i] title sprintf("w2 %s predicted", i==1?"x":i==2?"y":"z")
unset multiplot
)gp",
      gnuplotString(title));
  return plot;
}

PngPlot estimatorPlot(const std::string& title, bool with_truth) {
  PngPlot plot;
  plot.name = "estimator";
  plot.width_px = 1800;
  plot.height_px = 900;
  // The error panels draw |x_KF - x| on a log scale; an exact 0 (the first sample) is left out
  // rather than drawn at minus infinity.
  const std::string truth_position =
      with_truth ? ", \\\n     data_file using 1:(column(16) > 0 ? column(16) : NaN) with lines dt 2 lc rgb \"#000000\" "
                   "title \"KF - true\""
                 : "";
  const std::string truth_velocity =
      with_truth ? ", \\\n     data_file using 1:(column(17) > 0 ? column(17) : NaN) with lines dt 2 lc rgb \"#000000\" "
                   "title \"KF - true\""
                 : "";
  plot.commands = fmt::format(
      R"gp(# Thesis Fig. 4.5/4.6: the firmware's Kalman filter (solid) against the calibrated states (dashed),
# and (right) the largest |x_KF - x| per sample over the position and the velocity coordinates (link,
# bearing, motor) against the calibrated states and, in a simulated log, the true ones; the thesis'
# bounds against SLoM's states (< {0} deg, < {1} deg/s) dotted.
# Columns of estimator.dat: 1 time_s; 2-4 KF q1..q3 (deg), 5-7 calibrated; 8-10 KF dq1..dq3 (deg/s), 11-13 calibrated;
# 14 |KF - calibrated| positions (deg), 15 velocities (deg/s); 16-17 the same against the true states (NaN without).
array joint_name[3] = ["yaw", "pitch", "roll"]
array joint_color[3] = ["#d62728", "#2ca02c", "#1f77b4"]
set multiplot layout 2,2 columnsfirst title {2} noenhanced font ",12"
set grid
set key top right horizontal samplen 3
set xlabel "time (s)"
set ylabel "link angle q (deg)"
plot for [i=1:3] data_file using 1:(column(1+i)) with lines lc rgb joint_color[i] title sprintf("%s KF", joint_name[i]), \
     for [i=1:3] data_file using 1:(column(4+i)) with lines dt 2 lc rgb joint_color[i] title sprintf("%s calibrated", joint_name[i])
set ylabel "link rate dq (deg/s)"
plot for [i=1:3] data_file using 1:(column(7+i)) with lines lc rgb joint_color[i] title sprintf("%s KF", joint_name[i]), \
     for [i=1:3] data_file using 1:(column(10+i)) with lines dt 2 lc rgb joint_color[i] title sprintf("%s calibrated", joint_name[i])
set logscale y
set format y "%g"
set ylabel "max |x_KF - x|, positions (deg)" noenhanced
plot data_file using 1:(column(14) > 0 ? column(14) : NaN) with lines lw 2 lc rgb "#9467bd" title "KF - calibrated"{3}, \
     {0} with lines dt 3 lw 2 lc rgb "#7f7f7f" title "thesis bound"
set ylabel "max |x_KF - x|, velocities (deg/s)" noenhanced
plot data_file using 1:(column(15) > 0 ? column(15) : NaN) with lines lw 2 lc rgb "#9467bd" title "KF - calibrated"{4}, \
     {1} with lines dt 3 lw 2 lc rgb "#7f7f7f" title "thesis bound"
unset multiplot
)gp",
      kThesisKalmanPositionBound_deg, kThesisKalmanVelocityBound_deg_per_s, gnuplotString(title), truth_position,
      truth_velocity);
  return plot;
}

void writeStatesCsv(const OutputDirectory& out, const CalibrationResult& result, const calibration::CalibrationLog& log) {
  std::vector<std::string> columns = {"time_s"};
  for (const char* name : {"q_b1_rad", "q_b2_rad", "q1_rad", "q2_rad", "q3_rad", "dq_b1_rad_per_s", "dq_b2_rad_per_s",
                           "dq1_rad_per_s", "dq2_rad_per_s", "dq3_rad_per_s", "theta1_rad", "theta2_rad", "theta3_rad",
                           "dtheta1_rad_per_s", "dtheta2_rad_per_s", "dtheta3_rad_per_s"}) {
    columns.emplace_back(name);
  }
  AtomicFile file = out.open("states.csv");
  CsvWriter csv(file, columns);
  for (std::size_t n = 0; n < result.states.size(); ++n) {
    csv.add(log.samples[n].time_s);
    const PlantState x = toPlantLayout(result.states[n]);
    for (int i = 0; i < PlantState::RowsAtCompileTime; ++i) csv.add(x[i]);
    csv.endRow();
  }
  file.commit();
}

// --- the run ----------------------------------------------------------------------------------------

calibration::CalibrationOptions calibrationSettings(const CalibrateOptions& options, const ResolvedCalibration& run) {
  calibration::CalibrationOptions settings;
  settings.model = run.model;
  settings.coriolis = options.coriolis;
  settings.max_iterations = options.max_iterations;
  settings.threads = options.threads > 0 ? options.threads : static_cast<int>(std::max(1U, std::thread::hardware_concurrency()));
  // The states start from the firmware's Kalman filter run over the log with the initial guess,
  // closer to the solution than the calibration's own start (q = θ, q̇ from the gyros), which
  // needs the library's continuation (the states smoothed with the dynamics held, then the
  // process noise ×30) to reach the minimum. From this start and a guess 20 % off the final solve
  // alone reaches the same minimum in a third of the time (docs/calibration.md);
  // --continuation on puts the ×30 stage back for a poorer guess.
  settings.initial_states = kalmanFilterStates(run.initial, run.model, run.log.log);
  settings.continuation.clear();
  if (options.continuation) settings.continuation = {{30.0, false, 30}};
  return settings;
}

/// The log's span from its first to its last sample.
double logDuration_s(const calibration::CalibrationLog& samples) {
  return samples.samples.back().time_s - samples.samples.front().time_s;
}

nlohmann::ordered_json finiteOrNull(double value) {
  return std::isfinite(value) ? nlohmann::ordered_json(value) : nlohmann::ordered_json(nullptr);
}

/// summary.json's model_check (calibration::ModelCheck; keys in docs/calibration.md).
nlohmann::ordered_json modelCheckJson(const calibration::ModelCheck& check) {
  nlohmann::ordered_json groups = nlohmann::ordered_json::object();
  for (const calibration::ResidualGroupCheck& group : check.groups) {
    nlohmann::ordered_json g = {{"count", group.count}, {"rms", group.rms}, {"rms_bound", group.rms_bound}};
    if (group.measurement) {
      g["autocorrelation_sum"] = group.autocorrelation_sum;
      g["lag1_autocorrelation"] = group.lag1_autocorrelation;
      g["correlation_time"] = group.correlation_time;
      g["correlation_time_resolved"] = group.correlation_time_resolved;
    }
    g["passed"] = group.passed;
    groups[group.name] = g;
  }
  return {{"mismatch", check.mismatch},
          {"message", check.message},
          {"standard_deviation_action", check.standard_deviation_action},
          {"standard_deviation_scale", finiteOrNull(check.standard_deviation_scale)},
          {"lags", check.lags},
          {"correlation_window", check.correlation_window},
          {"false_alarm_probability", check.false_alarm_probability},
          {"whiteness_bound", check.whiteness_bound},
          {"reduced_chi_square", check.reduced_chi_square},
          {"groups", groups}};
}

/// summary.json's solver part: what was solved and how it went, the estimates with their σ.
Summary solverSummary(const CalibrateOptions& options, const ResolvedCalibration& run, const CalibrationResult& result) {
  const calibration::CalibrationLog& samples = run.log.log;
  Summary summary;
  summary["command"] = "calibrate";
  summary["doggy_version"] = std::string(doggyVersion());
  summary["status"] = calibration::toString(result.status);
  summary["message"] = result.message;
  summary["log"] = absoluteOrAsGiven(options.log_file).string();
  summary["model"] = options.model;
  summary["coriolis"] = options.coriolis;
  summary["samples"] = samples.samples.size();
  summary["duration_s"] = logDuration_s(samples);
  summary["residuals"] = result.residuals;
  summary["unknowns"] = result.unknowns;
  summary["initial_cost"] = result.initial_cost;
  summary["final_cost"] = result.final_cost;
  summary["iterations"] = result.iterations;
  summary["solve_time_s"] = result.solve_time_s;
  summary["covariance_time_s"] = result.covariance_time_s;
  summary["total_time_s"] = result.total_time_s;
  summary["covariance_available"] = result.covariance_available;
  if (!result.covariance_available) summary["covariance_message"] = result.covariance_message;
  if (result.model_check.computed) summary["model_check"] = modelCheckJson(result.model_check);
  nlohmann::ordered_json parameters = nlohmann::ordered_json::object();
  for (const calibration::ParameterEstimate& e : result.estimates) {
    parameters[e.name] = {{"value", e.value},
                          {"standard_deviation", finiteOrNull(e.standard_deviation)},
                          {"standard_deviation_if_model_fits", finiteOrNull(e.standard_deviation_if_model_fits)},
                          {"initial_value", e.initial_value}};
  }
  summary["parameters"] = parameters;
  return summary;
}

/// The estimate against --truth, into summary.json (truth, relative_error, absolute_error,
/// z_score with the reported σ, z_score_if_model_fits with σ of (JᵀJ)⁻¹ as it is); returns the
/// log line naming the worst parameters.
std::string addTruthComparison(Summary& summary, const CalibrateOptions& options, const ResolvedCalibration& run,
                               const CalibrationResult& result) {
  nlohmann::ordered_json relative = nlohmann::ordered_json::object();
  nlohmann::ordered_json absolute = nlohmann::ordered_json::object();
  nlohmann::ordered_json z_score = nlohmann::ordered_json::object();
  nlohmann::ordered_json z_score_if_model_fits = nlohmann::ordered_json::object();
  const auto z_of = [](double error, double sigma) {
    return std::isfinite(sigma) && sigma > 0.0 ? nlohmann::ordered_json(error / sigma) : nlohmann::ordered_json(nullptr);
  };
  for (const auto& [name, truth] : calibration::estimatedValues(*run.truth, run.model)) {
    const calibration::ParameterEstimate* e = result.find(name);
    if (e == nullptr) continue;
    // Relative to a true value of 0 there is none (null); biases and rotations, which can be
    // 0, also get their absolute error.
    relative[name] = truth != 0.0 ? nlohmann::ordered_json(std::abs(e->value - truth) / std::abs(truth))
                                  : nlohmann::ordered_json(nullptr);
    if (!isRelativeScale(name)) absolute[name] = std::abs(e->value - truth);
    z_score[name] = z_of(e->value - truth, e->standard_deviation);
    z_score_if_model_fits[name] = z_of(e->value - truth, e->standard_deviation_if_model_fits);
  }
  std::string worst_relative = "none", worst_z = "none";
  double largest_relative = 0.0, largest_z = 0.0;
  for (const auto& [name, value] : relative.items()) {
    if (!value.is_null() && value.get<double>() >= largest_relative) {
      largest_relative = value.get<double>();
      worst_relative = name;
    }
  }
  for (const auto& [name, value] : z_score.items()) {
    if (!value.is_null() && std::abs(value.get<double>()) >= largest_z) {
      largest_z = std::abs(value.get<double>());
      worst_z = name;
    }
  }
  summary["truth"] = absoluteOrAsGiven(options.truth_file).string();
  summary["relative_error"] = relative;
  summary["absolute_error"] = absolute;
  summary["z_score"] = z_score;
  summary["z_score_if_model_fits"] = z_score_if_model_fits;
  return fmt::format("calibrate: against --truth: largest relative error {:.3g} ({}), largest |z| {:.3g} ({})",
                     largest_relative, worst_relative, largest_z, worst_z);
}

/// Why the run identified nothing: the solver's failure, or a minimum without a covariance.
std::string notIdentifiedMessage(const CalibrationResult& result) {
  return result.status != CalibrationStatus::kConverged
             ? fmt::format("{}: {}", calibration::toString(result.status), result.message)
             : fmt::format("converged, but the estimate is not identified ({}); start from a "
                           "better guess or try --continuation on",
                           result.covariance_message);
}

/// Every file doggy calibrate can write: the output set.
std::vector<std::string> calibrateOutputs() {
  std::vector<std::string> names = {"solver_report.txt", "parameters.yaml", "states.csv", "summary.json"};
  for (const char* plot : {"validation", "estimator"}) {
    for (std::string& name : plotFileNames(plot)) names.push_back(std::move(name));
  }
  return names;
}

/// No estimate: a set of summary.json (the solver's figures) and solver_report.txt only, so that
/// no parameters.yaml of an earlier run stays to be taken for this one's.
int reportNotIdentified(OutputDirectory& out, const Summary& summary, const CalibrationResult& result,
                        spdlog::logger& log) {
  writeSummary(out, summary);
  out.commit();
  log.error("calibrate: {}; no parameters.yaml written (summary.json has the solver's figures)",
            notIdentifiedMessage(result));
  return kExitFailure;
}

nlohmann::ordered_json validationJson(const Validation& validation) {
  return {{"ok", validation.ok},
          {"message", validation.message},
          {"motor_angle_rms_rad", vectorJson(validation.motor_angle_rms_rad)},
          {"body_gyro_rms_rad_per_s", vectorJson(validation.body_gyro_rms_rad_per_s)},
          {"head_gyro_rms_rad_per_s", vectorJson(validation.head_gyro_rms_rad_per_s)}};
}

nlohmann::ordered_json estimatorJson(const EstimatorEvaluation& estimator) {
  nlohmann::ordered_json estimator_json{{"vs_calibration", errorsJson(estimator.vs_calibration)},
                                        {"measurements_gated", estimator.gated},
                                        {"resets", estimator.resets}};
  if (estimator.vs_truth) estimator_json["vs_truth"] = errorsJson(*estimator.vs_truth);
  return estimator_json;
}

/// validation.png (Fig. 4.2/4.3) and estimator.png (Fig. 4.5/4.6); gnuplot's complaints as a warning.
void renderCalibrationPlots(const CalibrateOptions& options, const OutputDirectory& out, const Validation& validation,
                            const EstimatorEvaluation& estimator, spdlog::logger& log) {
  const std::string what = fmt::format("doggy calibrate: {} model, {}", options.model, options.log_file.filename().string());
  std::string gnuplot_messages = renderPlot(out, validationPlot(what + " (measured solid, predicted dashed)"), validation.data);
  gnuplot_messages += renderPlot(
      out,
      estimatorPlot(what + ": Kalman filter (solid) and calibrated states (dashed); right: max |x_KF - x|" +
                        (estimator.vs_truth ? " against the calibrated and the true states" : " against the calibrated states"),
                    estimator.vs_truth.has_value()),
      estimator.data);
  if (!gnuplot_messages.empty()) log.warn("calibrate: gnuplot: {}", distinctLines(gnuplot_messages));
}

/// The model check's verdict and what it did with σ: a warning when it failed.
void logModelCheck(const calibration::ModelCheck& check, spdlog::logger& log) {
  if (!check.computed) return;
  if (!check.mismatch) {
    log.info("calibrate: model check passed: {}", check.message);
    return;
  }
  log.warn("calibrate: model check failed: {}", check.message);
  if (check.standard_deviation_action == "none") {
    log.info("calibrate: the standard deviations stand: the misfit is below the assumed noise (rms^2 tau <= 1 in "
             "every measurement group)");
  } else if (check.standard_deviation_action == "widened") {
    log.warn("calibrate: every standard deviation above is widened x{:.3g} (sqrt(rms^2 tau) of the worst "
             "measurement group); without the widening they hold only if the model fits",
             check.standard_deviation_scale);
  } else {
    log.warn("calibrate: the standard deviations are withheld: the misfit is the model's, not noise, and no "
             "variance read off the residuals stands for it (summary.json keeps standard_deviation_if_model_fits)");
  }
}

/// The estimates, the comparison with --truth (`truth_line`, empty without), the prediction's and
/// the filter's errors.
void logIdentified(const CalibrationResult& result, const std::string& truth_line, const Validation& validation,
                   const EstimatorEvaluation& estimator, spdlog::logger& log) {
  for (const calibration::ParameterEstimate& e : result.estimates) {
    log.info("calibrate:   {:<44} {:>14.6g} ± {:<10} (initial {:.6g})", e.name, e.value,
             std::isfinite(e.standard_deviation) ? fmt::format("{:.3g}", e.standard_deviation) : "withheld",
             e.initial_value);
  }
  logModelCheck(result.model_check, log);
  if (!truth_line.empty()) log.info("{}", truth_line);
  if (!validation.ok) log.warn("calibrate: validation: {}", validation.message);
  log.info("calibrate: prediction RMS: motor angles ({:.3g}, {:.3g}, {:.3g}) deg, body gyro {:.3g} deg/s, head gyro {:.3g} deg/s",
           kDegreesPerRadian * validation.motor_angle_rms_rad[0], kDegreesPerRadian * validation.motor_angle_rms_rad[1],
           kDegreesPerRadian * validation.motor_angle_rms_rad[2],
           kDegreesPerRadian * validation.body_gyro_rms_rad_per_s.norm() / std::sqrt(3.0),
           kDegreesPerRadian * validation.head_gyro_rms_rad_per_s.norm() / std::sqrt(3.0));
  log.info("calibrate: Kalman filter vs calibrated states: max {:.3g} deg, {:.3g} deg/s{}",
           kDegreesPerRadian * estimator.vs_calibration.position_max_rad,
           kDegreesPerRadian * estimator.vs_calibration.velocity_max_rad_per_s,
           estimator.vs_truth ? fmt::format("; vs the true states: max {:.3g} deg, {:.3g} deg/s",
                                            kDegreesPerRadian * estimator.vs_truth->position_max_rad,
                                            kDegreesPerRadian * estimator.vs_truth->velocity_max_rad_per_s)
                              : std::string());
}

int calibrateLog(const CalibrateOptions& options, const ResolvedCalibration& run, spdlog::logger& log,
                 Clock::time_point started) {
  const calibration::CalibrationLog& samples = run.log.log;
  const calibration::CalibrationOptions settings = calibrationSettings(options, run);
  log.info("calibrate: {} model from {} ({} samples, {:.1f} s); solving...", options.model,
           options.log_file.string(), samples.samples.size(), logDuration_s(samples));
  const CalibrationResult result = calibration::calibrate(samples, run.initial, settings);
  // Identified means converged with a finite covariance: a minimum where JᵀJ is singular (a
  // parameter driven to 0 or infinity, e.g. from a guess 40 % off) is no estimate either.
  const bool identified = result.status == CalibrationStatus::kConverged && result.covariance_available;

  Summary summary = solverSummary(options, run, result);
  const std::string truth_line = run.truth ? addTruthComparison(summary, options, run, result) : std::string();

  OutputDirectory out = OutputDirectory::create(run.out_dir, calibrateOutputs());
  out.writeFile("solver_report.txt", result.solver_report);
  summary["identified"] = identified;
  if (!identified) return reportNotIdentified(out, summary, result, log);

  out.writeFile("parameters.yaml", robot::formatParameters(result.parameters));
  writeStatesCsv(out, result, samples);
  const Validation validation = validate(result.parameters, run.model, options.coriolis, result, samples);
  const EstimatorEvaluation estimator = evaluateEstimator(result.parameters, run.model, result, run.log);
  summary["validation"] = validationJson(validation);
  summary["estimator"] = estimatorJson(estimator);
  writeSummary(out, summary);

  renderCalibrationPlots(options, out, validation, estimator, log);
  out.commit();
  logIdentified(result, truth_line, validation, estimator, log);
  log.info("calibrate: converged in {} iterations, cost {:.6g} -> {:.6g}, solve {:.2f} s; wrote {} (parameters.yaml, "
           "summary.json, solver_report.txt, states.csv, validation.png, estimator.png) in {:.2f} s",
           result.iterations, result.initial_cost, result.final_cost, result.solve_time_s, out.path().string(),
           secondsSince(started));
  return kExitOk;
}

}  // namespace

int runCalibrate(const CalibrateOptions& options, const CommandStreams& streams) {
  const Clock::time_point started = Clock::now();
  return runCommand<robot::ParameterError, CalibrationLogError, UsageError, PlotError>(
      "calibrate", streams,
      [&options] {
        requireGnuplot();
        return resolveCalibration(options);
      },
      [&](const ResolvedCalibration& run) {
        const std::shared_ptr<spdlog::logger> log = makeCommandLogger("calibrate", streams.err);
        return calibrateLog(options, run, *log, started);
      });
}

Subcommand addCalibrateCommand(CLI::App& parent) {
  CLI::App* command = parent.add_subcommand(
      "calibrate",
      "Identify the robot model from an encoder and gyro log (thesis ch. 4, on Ceres): the parameters of eq. (4.2) "
      "and every sample's state by sparse least squares, each parameter with its standard deviation (widened or "
      "withheld where a model check finds the residuals are not the white noise it assumes); then "
      "predict the motion with them (Fig. 4.2/4.3) and run the firmware's Kalman filter over the log (Fig. "
      "4.5/4.6). Writes parameters.yaml (the identified parameter file, for --params of every command), "
      "summary.json, states.csv and the plots into --out.");
  auto options = std::make_shared<CalibrateOptions>();
  addCommonOptions(*command, options->common, kCalibrateDefaultOutDir);
  command->add_option("--log", options->log_file,
                      "the log (CSV, docs/calibration.md: time_s, pwm_1..3, encoder_1..3, body_gyro_x/y/z_rad_per_s, "
                      "head_gyro_x/y/z_rad_per_s, optional current_1..3_A; one row every 4 ms); "
                      "doggy simulate writes one as log.csv; required")
      ->required()
      ->type_name("FILE");
  addChoiceOption(*command, "--model", options->model, {"rigid", "bearing"},
                  "the model identified: rigid (12 states, §4.2) or bearing (the flexible yaw bearing, 16 states, "
                  "§4.3, also k_b and d_b); default: bearing");
  addOnOffOption(*command, "--coriolis", options->coriolis,
                 "the Coriolis and centrifugal terms of the link inertia in the calibrated model: the robot has "
                 "them, and so has doggy simulate's default plant (the thesis' model neglects them); off only for a "
                 "log of a plant without them (doggy simulate --coriolis off); default: on");
  command->add_option("--truth", options->truth_file,
                      "the parameter file a synthetic log was simulated with: summary.json gets relative_error, "
                      "absolute_error, z_score and z_score_if_model_fits per parameter")
      ->type_name("FILE");
  command->add_option("--perturb", options->perturb,
                      "start from a wrong guess (to test a synthetic log's recovery): every estimated dynamics "
                      "parameter this fraction off its --params value, alternately up and down, the gyro biases "
                      "at 0 and the mounting rotations at the identity (the rigid model's body IMU excepted: its "
                      "yaw part is unobservable); in [0, 1); default: 0")
      ->type_name("FRACTION");
  addOnOffOption(*command, "--continuation", options->continuation,
                 "a first solve with the process noise 30 times larger (the states may leave the model) before "
                 "the final one: slower, for a poor initial guess; default: off");
  command->add_option("--max-iterations", options->max_iterations,
                      "Levenberg-Marquardt iterations of the final solve; default: 100")
      ->type_name("N");
  command->add_option("--threads", options->threads,
                      fmt::format("threads for Ceres, in [0, {}]; 0 = every core; default: 0", kMaxJobs))
      ->type_name("N");
  command->footer(
      "The --params file is the initial guess and supplies everything not estimated (geometry, inertia, "
      "friction slope, supply voltage, encoder resolution).\n"
      "Exit status: 0 converged; 1 the calibration did not converge (summary.json and solver_report.txt say why; "
      "no parameters.yaml is written, and none of an earlier run stays in --out) or an output could not be "
      "written; 2 bad option value, log or parameter file (the message names the file, line and problem; nothing "
      "is written), an --out that cannot be written, or gnuplot missing.");
  return Subcommand{command, [options](const CommandStreams& streams) { return runCalibrate(*options, streams); }};
}

}  // namespace doggy::experiments
