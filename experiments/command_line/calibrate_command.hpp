#pragma once
// `doggy calibrate`: identifies the robot model from an encoder and gyro log (thesis ch. 4,
// robot/calibration on Ceres) and evaluates the result, into --out:
//
// - parameters.yaml  the identified parameter file (robot/doggy.yaml format: `--params` of every
//                    other command loads it). Written only when the calibration converged with
//                    a finite covariance (summary.json: identified).
// - summary.json     command, doggy_version, status (calibration::toString: "converged", "not
//                    converged", "numerical failure"), message, log, model, coriolis, samples,
//                    duration_s, residuals, unknowns, initial_cost, final_cost, iterations,
//                    solve_time_s, covariance_time_s, total_time_s, covariance_available,
//                    model_check (calibration::ModelCheck: mismatch, message,
//                    standard_deviation_action "none"|"widened"|"withheld", ..., groups;
//                    docs/calibration.md "Model check"), parameters {name: {value,
//                    standard_deviation (as reported: null when withheld),
//                    standard_deviation_if_model_fits, initial_value}}, with --truth
//                    relative_error {name: |value − true| / |true|, null for a true 0},
//                    absolute_error (the biases and rotation-vector components, which can be 0),
//                    z_score {name: (value − true) / σ} and z_score_if_model_fits (with σ of
//                    (JᵀJ)⁻¹ as it is), validation {rms per signal}, estimator {vs_calibration,
//                    vs_truth: RMS and max of the position and velocity errors in deg and deg/s}.
// - solver_report.txt  Ceres' account of the solve: one line per continuation stage, then the
//                    final solve's full report (iterations, times per part, the linear solver).
// - states.csv       the calibrated state of every sample (bearing layout of eq. (3.19); the
//                    bearing columns are 0 for the rigid model).
// - validation.dat / validation.png   Fig. 4.2/4.3: from the first calibrated state, the whole
//                    motion predicted by the identified model under the logged pwm (the plant of
//                    robot/plant, no noise, the Coriolis terms as calibrated), against the
//                    measured encoders and gyros.
// - estimator.dat / estimator.png     Fig. 4.5/4.6: the firmware's Kalman filter (the same code
//                    as on the microcontroller, configured from the identified parameters) run
//                    over the log, against the calibrated states (and the true ones if the log
//                    has them): link angles and rates, and per sample the largest |x_KF − x| over
//                    the position and the velocity coordinates with the thesis' bounds.
//
// Exit status: kExitOk when the calibration converged and identified every parameter; kExitFailure
// when it did not converge, or converged where JᵀJ is singular (a parameter at 0 or infinity:
// not identified) — summary.json says why, no parameters.yaml is written — or an output cannot be written; kExitUsage for a bad
// option, an unusable log (named file, line and problem) or parameter file — nothing written.

#include <filesystem>
#include <optional>
#include <string>

#include "command.hpp"
#include "common_options.hpp"

namespace doggy::experiments {

inline const std::filesystem::path kCalibrateDefaultOutDir = "doggy-out/calibrate";

/// Thesis §4.4.1 (Fig. 4.6): the firmware's Kalman filter against SLoM's calibrated states,
/// "positions < 0.041°; velocities < 0.2° s⁻¹" (estimator.png marks them).
inline constexpr double kThesisKalmanPositionBound_deg = 0.041;
inline constexpr double kThesisKalmanVelocityBound_deg_per_s = 0.2;

struct CalibrateOptions {
  /// --params: the initial guess, and every constant the calibration does not estimate.
  CommonOptions common{robot::defaultParameterFile(), kCalibrateDefaultOutDir};
  std::filesystem::path log_file;  ///< required
  std::string model = "bearing";   ///< "rigid" (§4.2) or "bearing" (§4.3)
  /// The Coriolis and centrifugal terms in the calibrated model: the robot has them (and so has
  /// doggy simulate's default plant); off only for a log of a plant without them.
  bool coriolis = true;
  std::filesystem::path truth_file;  ///< optional: the parameter file the log was simulated with
  /// Start each estimated dynamics parameter this fraction off the --params value, alternately
  /// up and down (×(1 + f), ×(1 − f), …), the gyro biases at 0 and the mounting rotations at
  /// the identity (the rigid model's body IMU excepted): a synthetic log's truth as a wrong guess.
  double perturb = 0.0;
  bool continuation = false;         ///< a first solve at process noise ×30 (a poor guess)
  int max_iterations = 100;          ///< of the final Levenberg–Marquardt solve
  int threads = 0;                   ///< 0: every core
};

Subcommand addCalibrateCommand(CLI::App& parent);
int runCalibrate(const CalibrateOptions& options, const CommandStreams& streams);

}  // namespace doggy::experiments
