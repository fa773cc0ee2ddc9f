#pragma once
// The calibration of thesis chapter 4 (§4.2 rigid, §4.3 flexible bearing) on Ceres: the
// least-squares estimate of eq. (4.1) over the parameters ϑ_calib of eq. (4.2) and the state of
// every sample (eq. (4.3)), from a log of pwm duties, motor encoder counts and the two gyros.
//
// Unknowns: λ = ln(k_pwm, k_mi, b_m, μ_fm, k_s, d_s[, k_b, d_b]) (calibration_model.hpp says why
// logarithms), the gyro biases ω_1,0 and ω_2,0, the two mounting rotations (unit quaternions on
// MountingRotationManifold; in the rigid model the body IMU's rotation about the yaw axis is
// unobservable and held, see there), and x_n for n = 0 … N−1 (12 or 16 entries).
// Residuals: calibration_residuals.hpp. Friction slope, link inertia, geometry, U_max and the
// encoder resolution are taken from the initial parameters and not estimated.
//
// Solver: Levenberg–Marquardt with a sparse normal-equations Cholesky factorisation (SuiteSparse
// CHOLMOD); the state blocks make the problem banded (each dynamics residual couples x_n, x_{n+1}
// and the parameters). The README of this folder lists the measured alternatives.
//
// Numerical outcomes are a status, never an exception: bad input (an unusable log, bad options)
// is CalibrationStatus::kInvalidInput with the reason; a solve that stops without converging is
// kNotConverged and its parameters must not be used as identified.

#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "doggy/calibration/calibration_log.hpp"
#include "doggy/calibration/calibration_model.hpp"
#include "doggy/robot/parameters.hpp"

namespace doggy::calibration {

/// Standard deviations of the process noise of the dynamics residual x_{n+1} − F(x_n, p_n) per
/// sample (Σ of §4.2, diagonal): how far one 4 ms step may depart from the model. Small values
/// trust the model (an output-error fit), larger ones let the states follow the measurements
/// where the model is wrong. The defaults suit logs from the plant and model errors of the size
/// of the RK4 discretisation; a real robot with unmodelled effects (the thesis' bearing, play)
/// may need larger ones. The link angles' allowance is 10 times tighter than the motors': at
/// 1e-6 rad the bearing angles (about 1e-3 rad) could bend enough to take up part of the
/// bearing's decay, and d_b came out low by 1.9 σ on average (docs/calibration.md).
struct ProcessNoise {
  double link_angle_rad = 1e-7;            ///< q (and q_b)
  double link_rate_rad_per_s = 1e-4;       ///< q̇ (and q̇_b)
  double motor_angle_rad = 1e-6;           ///< θ
  double motor_rate_rad_per_s = 1e-4;      ///< θ̇
};

/// The sparse linear solver inside each Levenberg–Marquardt step.
enum class LinearSolver {
  kSparseNormalCholesky,       ///< JᵀJ factorised by SuiteSparse CHOLMOD (the default: fastest measured)
  kSparseNormalCholeskyEigen,  ///< the same with Eigen's SimplicialLDLT
  kSparseSchur,                ///< every other state eliminated first (an independent set), the rest by CHOLMOD
};

/// One stage of the continuation that precedes the final solve: a Levenberg–Marquardt run with
/// the process noise Σ scaled up (so the states may leave the model to follow the measurements),
/// optionally with the dynamics parameters held. Why: with the nominal, tight Σ the dynamics
/// residuals are nearly constraints and the problem is as nonlinear as a long simulation; from
/// parameters 20–30 % off, started there, the solver ran into minima such as an infinitely stiff
/// belt. Held parameters and a loose Σ first make the states a smoothing of the measurements
/// (a convex-like problem), which then pulls the parameters into the right basin.
struct ContinuationStage {
  double process_noise_scale = 1.0;
  bool hold_dynamics_parameters = false;
  int max_iterations = 20;
};

struct CalibrationOptions {
  CalibrationModelKind model = CalibrationModelKind::kRigid;
  /// The Coriolis and centrifugal terms c(q, q̇) of the link inertia in the calibrated model
  /// (M q̈ + c + τ_c = 0 in place of the second row of eq. (3.6)/(3.20)). The thesis neglects
  /// them; the robot has them, and its log calibrated without them gives biased estimates whose
  /// standard deviations are far too small (docs/calibration.md). Off only for a log of a plant
  /// without them.
  bool coriolis = true;
  /// RK4 substeps of F per 4 ms sample: the model's default (1 ms). Fewer bias the estimates
  /// (docs/calibration.md): the fit absorbs F's discretisation error into the parameters.
  int substeps = robot::kDefaultSubsteps;
  ProcessNoise process_noise{};
  /// White-noise standard deviation of each gyro, rad/s; 0 takes the parameter file's
  /// sensors.*_gyro.noise_std_rad_per_s.
  double body_gyro_noise_std_rad_per_s = 0.0;
  double head_gyro_noise_std_rad_per_s = 0.0;
  /// Estimate the body IMU's mounting rotation about the yaw body's z axis. Automatic: only with
  /// the bearing model, whose rocking makes it observable (the rigid model cannot see it).
  enum class BodyYawRotation { kAutomatic, kEstimate, kHold } body_gyro_rotation_about_yaw = BodyYawRotation::kAutomatic;
  /// The states to start from (one per sample, the model's layout), e.g. a Kalman filter's
  /// estimates; empty: from the measurements (θ from the encoders, θ̇ by differences, q = θ,
  /// q̇ from the gyros, the bearing at rest).
  std::vector<Eigen::VectorXd> initial_states;
  /// The stages before the final solve (at Σ itself), in order; empty: the final solve alone.
  std::vector<ContinuationStage> continuation = {{1000.0, true, 20}, {30.0, false, 30}};
  int max_iterations = 100;  ///< of the final solve
  /// Relative cost change that counts as converged. Below 1e-9 the last iterations move no
  /// estimate by more than 0.01 σ (measured on a 60 s bearing log: 12 iterations at 1e-12,
  /// 10 at 1e-9, the same estimates to 0.0098 σ).
  double function_tolerance = 1e-9;
  double gradient_tolerance = 1e-14;
  double parameter_tolerance = 1e-10;  ///< relative step size that counts as converged
  int threads = 2;
  LinearSolver linear_solver = LinearSolver::kSparseNormalCholesky;
  bool compute_covariance = true;
  bool progress_to_stdout = false;
};

enum class CalibrationStatus {
  kConverged,         ///< Ceres reported convergence; the parameters are the estimate
  kNotConverged,      ///< the iteration limit was reached first; the parameters are not an estimate
  kNumericalFailure,  ///< the solver failed (non-finite model, failed factorisation)
  kInvalidInput,      ///< the log, the initial parameters or the options are unusable (message says why)
};
const char* toString(CalibrationStatus status);

/// One identified scalar: the unknowns of eq. (4.2), named like the parameter-file keys, with the
/// SI unit in the name (k_pwm and k_mi are derived constants: their file keys are
/// motor.resistance_ohm and motor.back_emf_pwm_s_per_rad, which `parameters` holds).
struct ParameterEstimate {
  std::string name;
  double initial_value = 0.0;
  double value = 0.0;
  /// From (JᵀJ)⁻¹ at the solution, the states marginalised (the inverse Schur complement;
  /// identical to ceres::Covariance, which it replaced for speed) (dynamics parameters: σ_λ · ϑ, the delta method
  /// through ϑ = e^λ; rotation vectors: the tangent covariance mapped through the logarithm
  /// map). NaN when the covariance was not computed or is unavailable.
  double standard_deviation = 0.0;
  /// σ from (JᵀJ)⁻¹ as it is, before the model check widened or withheld it: the standard
  /// deviation if the model fits the log (equal to standard_deviation when the check passed).
  double standard_deviation_if_model_fits = 0.0;
};

/// One kind of residual in the model-mismatch test (ModelCheck): its normalised residuals
/// (residual / σ, as the cost functions whiten them), one series per channel in sample order.
struct ResidualGroupCheck {
  /// "encoder", "body_gyro", "head_gyro" (3 channels each: the measurements), or "dynamics." and
  /// the state block: "bearing_angle", "bearing_rate" (bearing model only), "link_angle",
  /// "link_rate", "motor_angle", "motor_rate".
  std::string name;
  bool measurement = false;
  int channels = 0;
  std::size_t count = 0;  ///< scalar residuals
  /// RMS of the normalised residuals. For a measurement, 1 when its model and noise level fit
  /// (a little less: the fit takes up some of the noise). For the dynamics, Σ is an allowance,
  /// not a noise level: far below 1 when the model fits, above 1 where it cannot follow the
  /// states.
  double rms = 0.0;
  double rms_bound = 0.0;  ///< measurements: 1 + z √(2/count) on rms²; dynamics: 1
  /// Measurements only: the largest over the channels of Σ_{k=1}^{L} ρ_k, the lag-1 … L
  /// autocorrelations summed; about 0 ± √(L/N) for white noise, positive for a smooth misfit.
  double autocorrelation_sum = 0.0;
  double lag1_autocorrelation = 0.0;  ///< ρ_1 of the channel with the largest |ρ_1|
  double correlation_time = 1.0;      ///< measurements: the largest τ over the channels
  bool correlation_time_resolved = true;  ///< τ found within ModelCheck::correlation_window
  bool passed = true;  ///< rms within its bound and (measurements) autocorrelation_sum within the whiteness bound
};

/// The model-mismatch test at the solution: are the normalised residuals the white,
/// unit-variance noise that (JᵀJ)⁻¹ assumes, and do the states follow the model within Σ?
/// docs/calibration.md ("Model check") says how it is decided and what is done with σ.
struct ModelCheck {
  bool computed = false;
  std::string message;  ///< the verdict in one line
  int lags = 0;                          ///< L of the whiteness test
  int correlation_window = 0;            ///< the longest lag the correlation time looks at
  double false_alarm_probability = 0.0;  ///< of the whole test on a log the model fits (Bonferroni)
  double whiteness_bound = 0.0;          ///< on autocorrelation_sum: z √(L/N)
  /// 2 × final cost / (residuals − unknowns), for information: below 1 where Σ is a loose
  /// allowance, far above 1 for a model that misses the log.
  double reduced_chi_square = 0.0;
  bool mismatch = false;  ///< some group failed: the σ of (JᵀJ)⁻¹ do not hold
  /// What was done with σ: "none" (the test passed, or failed with a misfit whose rms² τ is
  /// below 1 in every measurement: the assumed noise covers it); "widened", every σ ×
  /// standard_deviation_scale = √(rms² τ) of the worst measurement group (τ = 1 for a group that
  /// passed the whiteness test), when the misfit is
  /// smaller than the noise (every measurement rms² ≤ 2), the dynamics within Σ and τ resolved;
  /// "withheld" (σ NaN) otherwise: the error is then the model's, and no variance read off the
  /// residuals stands for it.
  std::string standard_deviation_action = "none";
  double standard_deviation_scale = 1.0;
  std::vector<ResidualGroupCheck> groups;
};

struct CalibrationResult {
  CalibrationStatus status = CalibrationStatus::kInvalidInput;
  std::string message;  ///< the reason for a non-converged status; Ceres' summary line otherwise
  /// The initial parameters with every identified value put in (motor resistance and k_pv from
  /// k_pwm, k_mi). Meaningful only with kConverged.
  robot::RobotParameters parameters;
  std::vector<ParameterEstimate> estimates;  ///< dynamics, biases (body, head), rotations (body, head)
  bool covariance_available = false;
  std::string covariance_message;  ///< why not, when it is unavailable
  ModelCheck model_check;          ///< computed for a converged solve
  double initial_cost = 0.0;  ///< ½‖F‖²_Σ at the start (nominal Σ)
  double final_cost = 0.0;
  int iterations = 0;  ///< Levenberg–Marquardt iterations, all stages
  double solve_time_s = 0.0;       ///< Ceres' minimisation, wall clock
  double covariance_time_s = 0.0;  ///< the covariance, wall clock
  double total_time_s = 0.0;       ///< set-up, solve, covariance and result
  std::size_t residuals = 0;       ///< scalar residuals
  std::size_t unknowns = 0;        ///< scalar unknowns in the tangent spaces
  /// Samples at which the driver's current limit (eq. (2.6)) would have cut into the logged pwm
  /// with the identified k_pv and Δp_max at the calibrated θ̇: the model assumes it never did, so
  /// a large count means the log's pwm was not the applied duty.
  std::size_t current_limited_samples = 0;
  /// The calibrated state x_n of every sample, in the model's layout (12 or 16 entries, eq. (3.4)
  /// or (3.19)).
  std::vector<Eigen::VectorXd> states;
  std::string solver_report;  ///< one line per continuation stage, then the final solve's FullReport()

  /// The estimate called `name`, or nullptr.
  const ParameterEstimate* find(const std::string& name) const;
};

/// The values calibrate() estimates for `model`, as `parameters` holds them, in the names and
/// the order of CalibrationResult::estimates: the dynamics parameters (dynamicsParameterName),
/// then the biases and mounting rotations of the body and head gyros ("sensors.body_gyro.
/// bias_rad_per_s[0]" …). With the parameter file a log was simulated with, they are the truth
/// an estimate is compared with (`doggy calibrate --truth`).
std::vector<std::pair<std::string, double>> estimatedValues(const robot::RobotParameters& parameters,
                                                            CalibrationModelKind model);

/// Calibrates `initial` (which also supplies everything not estimated) from `log`.
CalibrationResult calibrate(const CalibrationLog& log, const robot::RobotParameters& initial,
                            const CalibrationOptions& options = {});

}  // namespace doggy::calibration
