#include "doggy/calibration/calibration.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <utility>

#include <ceres/ceres.h>
#include <fmt/format.h>

#include <Eigen/Geometry>
#include <Eigen/QR>
#include <Eigen/Cholesky>

#include "doggy/calibration/calibration_model_check.hpp"
#include "doggy/calibration/calibration_residuals.hpp"
#include "doggy/fw/motor_driver.hpp"
#include "doggy/robot/kinematics.hpp"
#include "doggy/robot/sensors.hpp"

namespace doggy::calibration {

const char* toString(CalibrationStatus status) {
  switch (status) {
    case CalibrationStatus::kConverged:
      return "converged";
    case CalibrationStatus::kNotConverged:
      return "not converged";
    case CalibrationStatus::kNumericalFailure:
      return "numerical failure";
    case CalibrationStatus::kInvalidInput:
      return "invalid input";
  }
  return "invalid";
}

std::vector<std::pair<std::string, double>> estimatedValues(const robot::RobotParameters& parameters,
                                                            CalibrationModelKind model) {
  std::vector<std::pair<std::string, double>> values;
  const auto add_dynamics = [&](const auto& lambda) {
    for (Eigen::Index i = 0; i < lambda.size(); ++i) {
      values.emplace_back(dynamicsParameterName(model, static_cast<int>(i)), std::exp(lambda(i)));
    }
  };
  if (model == CalibrationModelKind::kRigid) {
    add_dynamics(logDynamicsParameters<3>(parameters));
  } else {
    add_dynamics(logDynamicsParameters<5>(parameters));
  }
  const auto add3 = [&](const std::string& key, const Eigen::Vector3d& v) {
    for (int i = 0; i < 3; ++i) values.emplace_back(key + "[" + std::to_string(i) + "]", v(i));
  };
  add3("sensors.body_gyro.bias_rad_per_s", parameters.sensors.body_gyro.bias_rad_per_s);
  add3("sensors.head_gyro.bias_rad_per_s", parameters.sensors.head_gyro.bias_rad_per_s);
  add3("sensors.body_gyro.mounting_rotation_rad", parameters.sensors.body_gyro.mounting_rotation_rad);
  add3("sensors.head_gyro.mounting_rotation_rad", parameters.sensors.head_gyro.mounting_rotation_rad);
  return values;
}

const ParameterEstimate* CalibrationResult::find(const std::string& name) const {
  for (const ParameterEstimate& e : estimates) {
    if (e.name == name) return &e;
  }
  return nullptr;
}

namespace {

/// The covariance of the global unknowns (the last `global_size` tangent columns of the
/// Jacobian of `options`' parameter blocks, after `samples` state blocks of `state_size`
/// columns each): Cov_pp = S⁻¹ with S = H_pp − H_px H_xx⁻¹ H_xp the Schur complement of the
/// states in H = JᵀJ.
///
/// H's state part is block tridiagonal (a residual touches one state, or two neighbours) with
/// an arrow of global columns, so H is accumulated as blocks — D_n = H_{n,n}, C_n = H_{n,n+1},
/// B_n = H_{n,p}, G = H_pp — straight from the Jacobian's rows, and the states are eliminated one
/// after the other (block Gaussian elimination down the chain):
///   S_0 = D_0,  S_{n+1} = D_{n+1} − C_nᵀ S_n⁻¹ C_n,  B̃_{n+1} = B_{n+1} − C_nᵀ S_n⁻¹ B̃_n,
///   S = G − Σ_n B̃_nᵀ S_n⁻¹ B̃_n.
/// About 0.5 G floating-point operations for a 60 s bearing log; a general sparse JᵀJ and
/// factorisation took 6–12 s, ceres::Covariance (sparse QR of J) 7–11 s, for the same numbers.
struct GlobalCovariance {
  bool ok = false;
  std::string message;
  Eigen::MatrixXd matrix;
};

/// The blocks of H = JᵀJ that globalCovariance eliminates (its comment names them).
struct NormalEquationBlocks {
  std::vector<Eigen::MatrixXd> d;  ///< D_n = H_{n,n}
  std::vector<Eigen::MatrixXd> c;  ///< C_n = H_{n,n+1}
  std::vector<Eigen::MatrixXd> b;  ///< B_n = H_{n,p}
  Eigen::MatrixXd g;               ///< G = H_pp
};

/// H's blocks accumulated from the Jacobian's rows, one row at a time: its state entries (one
/// state n, or n and n + 1) and its global entries. An error message if a row does not fit the
/// structure.
std::optional<std::string> accumulateNormalEquations(const ceres::CRSMatrix& crs, std::size_t samples, int state_size,
                                                     int global_size, NormalEquationBlocks& h) {
  using Eigen::MatrixXd;
  const int k = state_size;
  const int p = global_size;
  const int global_first = static_cast<int>(samples) * k;
  h.d.assign(samples, MatrixXd::Zero(k, k));
  h.c.assign(samples, MatrixXd::Zero(k, k));
  h.b.assign(samples, MatrixXd::Zero(k, p));
  h.g = MatrixXd::Zero(p, p);
  Eigen::VectorXd first_state(k), second_state(k), global(p);
  for (int row = 0; row < crs.num_rows; ++row) {
    first_state.setZero();
    second_state.setZero();
    global.setZero();
    int n = -1;
    bool has_second = false, has_global = false;
    for (int at = crs.rows[static_cast<std::size_t>(row)]; at < crs.rows[static_cast<std::size_t>(row) + 1]; ++at) {
      const int column = crs.cols[static_cast<std::size_t>(at)];
      const double value = crs.values[static_cast<std::size_t>(at)];
      if (column >= global_first) {
        global(column - global_first) = value;
        has_global = true;
        continue;
      }
      const int state = column / k;
      if (n < 0) n = state;
      if (state == n) {
        first_state(column - state * k) = value;
      } else if (state == n + 1) {
        second_state(column - state * k) = value;
        has_second = true;
      } else if (state == n - 1) {  // the columns of a row need not come in order
        second_state = first_state;
        first_state.setZero();
        first_state(column - state * k) = value;
        n = state;
        has_second = true;
      } else {
        return "a residual couples states that are not neighbours";
      }
    }
    if (has_global) h.g.noalias() += global * global.transpose();
    if (n < 0) continue;
    const auto index = static_cast<std::size_t>(n);
    h.d[index].noalias() += first_state * first_state.transpose();
    if (has_global) h.b[index].noalias() += first_state * global.transpose();
    if (has_second) {
      if (index + 1 >= samples) return "a residual couples the last state with a state after it";
      h.d[index + 1].noalias() += second_state * second_state.transpose();
      h.c[index].noalias() += first_state * second_state.transpose();
      if (has_global) h.b[index + 1].noalias() += second_state * global.transpose();
    }
  }
  return std::nullopt;
}

/// The states eliminated down the chain: S = G − Σ_n B̃_nᵀ S_n⁻¹ B̃_n, and its inverse.
GlobalCovariance eliminateStates(const NormalEquationBlocks& h, std::size_t samples, int global_size) {
  using Eigen::MatrixXd;
  GlobalCovariance result;
  MatrixXd schur = h.g;
  MatrixXd s = h.d[0];
  MatrixXd coupled = h.b[0];  // B̃_n
  for (std::size_t n = 0; n < samples; ++n) {
    const Eigen::LLT<MatrixXd> llt(s);
    if (llt.info() != Eigen::Success) {
      result.message = "JᵀJ at the solution is not positive definite: a state or parameter the log does not excite";
      return result;
    }
    const MatrixXd s_inverse_coupled = llt.solve(coupled);
    schur.noalias() -= coupled.transpose() * s_inverse_coupled;
    if (n + 1 == samples) break;
    const MatrixXd s_inverse_c = llt.solve(h.c[n]);
    s = h.d[n + 1];
    s.noalias() -= h.c[n].transpose() * s_inverse_c;
    MatrixXd next = h.b[n + 1];
    next.noalias() -= h.c[n].transpose() * s_inverse_coupled;
    coupled = std::move(next);
  }
  const Eigen::LLT<MatrixXd> schur_llt(schur);
  if (schur_llt.info() != Eigen::Success) {
    result.message = "the Schur complement of the states is not positive definite: a parameter the log does not excite";
    return result;
  }
  result.matrix = schur_llt.solve(MatrixXd::Identity(global_size, global_size));
  result.ok = result.matrix.allFinite();
  if (!result.ok) result.message = "the covariance is not finite: a parameter the log does not excite";
  return result;
}

GlobalCovariance globalCovariance(ceres::Problem& problem, const ceres::Problem::EvaluateOptions& options,
                                  std::size_t samples, int state_size, int global_size) {
  GlobalCovariance result;
  ceres::CRSMatrix crs;
  if (!problem.Evaluate(options, nullptr, nullptr, nullptr, &crs)) {
    result.message = "the Jacobian at the solution could not be evaluated";
    return result;
  }
  if (crs.num_cols != static_cast<int>(samples) * state_size + global_size) {
    result.message = "the Jacobian's columns are not the states and the global unknowns";
    return result;
  }
  NormalEquationBlocks h;
  if (auto problem_found = accumulateNormalEquations(crs, samples, state_size, global_size, h)) {
    result.message = *problem_found;
    return result;
  }
  return eliminateStates(h, samples, global_size);
}

// The model check's settings (docs/calibration.md, "Model check").
constexpr int kModelCheckLags = 20;                        ///< L of the whiteness test: 80 ms
constexpr int kModelCheckCorrelationWindow = 500;          ///< the longest lag τ looks at: 2 s
constexpr double kModelCheckFalseAlarmProbability = 1e-3;  ///< of the whole test on a matching log

using Clock = std::chrono::steady_clock;
double secondsSince(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

bool positiveFinite(double v) { return std::isfinite(v) && v > 0.0; }

/// The first problem with the options and initial parameters, or nothing.
std::optional<std::string> findSetupProblem(const robot::RobotParameters& initial, const CalibrationOptions& o,
                                            double body_gyro_std, double head_gyro_std) {
  if (o.substeps < 1) return "options: substeps must be at least 1, got " + std::to_string(o.substeps);
  if (o.max_iterations < 1) return "options: max_iterations must be at least 1";
  if (o.threads < 1) return "options: threads must be at least 1";
  const ProcessNoise& p = o.process_noise;
  if (!positiveFinite(p.link_angle_rad) || !positiveFinite(p.link_rate_rad_per_s) ||
      !positiveFinite(p.motor_angle_rad) || !positiveFinite(p.motor_rate_rad_per_s)) {
    return "options: every process-noise standard deviation must be positive and finite";
  }
  if (!positiveFinite(body_gyro_std) || !positiveFinite(head_gyro_std)) {
    return "gyro noise standard deviation must be positive (set it in the options or in "
           "sensors.*_gyro.noise_std_rad_per_s)";
  }
  if (!positiveFinite(initial.sample_time_s)) return "parameters: sample_time_s must be positive";
  if (!positiveFinite(initial.encoderResolution_rad())) return "parameters: encoder resolution must be positive";
  return std::nullopt;
}

/// Among the mounting rotations the rigid model cannot tell apart, R Rz(α) for every α (the yaw
/// body turns about its z axis alone), the one closest to `initial`: α maximises
/// trace(Rᵢᵀ R Rz(α)) = (M00 + M11) cos α + (M01 − M10) sin α + M22 with M = Rᵢᵀ R. The solver's
/// right perturbations hold the rotation about z only to first order, so without this the held
/// part would depend on the path the iteration took.
Eigen::Vector4d closestInYawOrbit(const Eigen::Vector4d& rotation_wxyz, const Eigen::Vector4d& initial_wxyz) {
  const auto matrix = [](const Eigen::Vector4d& q) { return Eigen::Quaterniond(q(0), q(1), q(2), q(3)).toRotationMatrix(); };
  const Eigen::Matrix3d m = matrix(initial_wxyz).transpose() * matrix(rotation_wxyz);
  const double alpha = std::atan2(m(0, 1) - m(1, 0), m(0, 0) + m(1, 1));
  const Eigen::Quaterniond turned = Eigen::Quaterniond(rotation_wxyz(0), rotation_wxyz(1), rotation_wxyz(2), rotation_wxyz(3)) *
                                    Eigen::Quaterniond(Eigen::AngleAxisd(alpha, Eigen::Vector3d::UnitZ()));
  return Eigen::Vector4d(turned.w(), turned.x(), turned.y(), turned.z());
}

/// The rotation the parameter file gets (and the covariance describes): for the body IMU with
/// its yaw part held, the representative closest to the initial rotation.
Eigen::Vector4d reportedRotation(const Eigen::Vector4d& rotation, bool is_body, bool about_z,
                                 const Eigen::Vector4d& initial_body_rotation) {
  return is_body && !about_z ? closestInYawOrbit(rotation, initial_body_rotation) : rotation;
}

/// The unknowns of eq. (4.3): the storage Ceres' parameter blocks point into, so it must stay
/// where it is while the problem lives.
///
/// The member order is part of the numbers: Ceres keeps the blocks of one elimination group
/// (LinearSolver::kSparseSchur) in address order, and that order breaks the ties of the
/// fill-reducing ordering. The states (on the heap) come first, then these members in
/// declaration order: the order the stack gave them when they were locals of calibrateModel,
/// so the Schur results are the same to the last bit.
template <int NL>
struct Unknowns {
  using Dynamics = CalibrationDynamics<NL>;
  static constexpr int kStates = Dynamics::kStates;

  std::vector<double> states;  ///< x_n for n = 0 … N−1, kStates entries each
  Eigen::Vector3d body_bias;
  Eigen::Vector3d head_bias;
  Eigen::Vector4d body_rotation;  ///< unit quaternion (w, x, y, z)
  Eigen::Vector4d head_rotation;
  typename Dynamics::LogParameters lambda;

  double* state(std::size_t n) { return &states[n * kStates]; }
  /// The blocks that are not states, in the order of CalibrationResult::estimates.
  std::vector<double*> globalBlocks() {
    return {lambda.data(), body_bias.data(), head_bias.data(), body_rotation.data(), head_rotation.data()};
  }
};

/// The joint angles the encoders read at sample n, rad.
Eigen::Vector3d encoderAngles_rad(const CalibrationLog& log, std::size_t n, double resolution_rad) {
  const auto angle = [&](int i) {
    return static_cast<double>(log.samples[n].encoder_counts[static_cast<std::size_t>(i)]) * resolution_rad;
  };
  return Eigen::Vector3d(angle(0), angle(1), angle(2));
}

/// The states to start from when the options give none: θ from the encoders, θ̇ by central
/// differences, the links where their motors are (belt undeflected), the bearing at rest; then
/// the link rates from the gyros: the least-squares solution of both IMUs' eq. (4.5)/(4.6) with
/// the initial biases and rotations at q = θ. Starting the links at the motors' rates instead
/// (an undeflected belt) invites the local minimum of an infinitely stiff belt.
template <int NL>
std::vector<double> measuredStates(const CalibrationLog& log, const robot::RobotParameters& initial,
                                   const robot::SerialChain<NL>& chain) {
  using Model = typename CalibrationDynamics<NL>::Model;
  using State = typename Model::State;
  constexpr int kStates = Model::kStates;
  const std::size_t samples = log.samples.size();
  const double resolution_rad = initial.encoderResolution_rad();
  const double sample_time_s = initial.sample_time_s;
  std::vector<double> states(samples * kStates, 0.0);
  for (std::size_t n = 0; n < samples; ++n) {
    const std::size_t prev = n == 0 ? 0 : n - 1, next = n + 1 == samples ? n : n + 1;
    const double span_s = static_cast<double>(next - prev) * sample_time_s;
    const Eigen::Vector3d theta = encoderAngles_rad(log, n, resolution_rad);
    const Eigen::Vector3d theta_prev = encoderAngles_rad(log, prev, resolution_rad);
    const Eigen::Vector3d theta_next = encoderAngles_rad(log, next, resolution_rad);
    Eigen::Map<State> x(&states[n * kStates]);
    for (int i = 0; i < 3; ++i) {
      const double thetad = (theta_next(i) - theta_prev(i)) / span_s;
      x(Model::kTheta + i) = theta(i);
      x(Model::kThetad + i) = thetad;
      x(Model::kQ + Model::kBearingDof + i) = theta(i);
      x(Model::kQd + Model::kBearingDof + i) = thetad;
    }
  }
  const Eigen::Vector3d& body_bias = initial.sensors.body_gyro.bias_rad_per_s;
  const Eigen::Vector3d& head_bias = initial.sensors.head_gyro.bias_rad_per_s;
  const Eigen::Matrix3d body_mounting = robot::rotationFromVector(initial.sensors.body_gyro.mounting_rotation_rad);
  const Eigen::Matrix3d head_mounting = robot::rotationFromVector(initial.sensors.head_gyro.mounting_rotation_rad);
  for (std::size_t n = 0; n < samples; ++n) {
    Eigen::Map<State> x(&states[n * kStates]);
    const Eigen::Matrix<double, NL, 1> q = x.template segment<NL>(Model::kQ);
    Eigen::Matrix<double, 6, NL> maps;
    maps.template topRows<3>() = body_mounting * robot::bodyAngularVelocityMap(chain, q);
    maps.template bottomRows<3>() = head_mounting * robot::headAngularVelocityMap(chain, q);
    Eigen::Matrix<double, 6, 1> rates;
    rates << log.samples[n].body_gyro_rad_per_s - body_bias, log.samples[n].head_gyro_rad_per_s - head_bias;
    const Eigen::Matrix<double, NL, 1> qd = maps.colPivHouseholderQr().solve(rates);
    if (qd.allFinite()) x.template segment<NL>(Model::kQd) = qd;
  }
  return states;
}

/// `given` (CalibrationOptions::initial_states) copied into `states`, or why it cannot be.
template <int NL>
std::optional<std::string> copyGivenStates(const std::vector<Eigen::VectorXd>& given, std::vector<double>& states) {
  using State = typename CalibrationDynamics<NL>::State;
  constexpr int kStates = CalibrationDynamics<NL>::kStates;
  const std::size_t samples = states.size() / kStates;
  if (given.size() != samples) return "options: initial_states must have one state per sample";
  for (std::size_t n = 0; n < samples; ++n) {
    if (given[n].size() != kStates || !given[n].allFinite()) {
      return "options: initial_states[" + std::to_string(n) + "] must have " + std::to_string(kStates) +
             " finite entries";
    }
    Eigen::Map<State>{&states[n * kStates]} = given[n];
  }
  return std::nullopt;
}

/// 1/σ per state entry of the nominal process noise Σ.
template <int NL>
typename CalibrationDynamics<NL>::State inverseProcessStd(const ProcessNoise& noise) {
  using Model = typename CalibrationDynamics<NL>::Model;
  typename Model::State inverse_std;
  inverse_std.template segment<NL>(Model::kQ).setConstant(1.0 / noise.link_angle_rad);
  inverse_std.template segment<NL>(Model::kQd).setConstant(1.0 / noise.link_rate_rad_per_s);
  inverse_std.template segment<3>(Model::kTheta).setConstant(1.0 / noise.motor_angle_rad);
  inverse_std.template segment<3>(Model::kThetad).setConstant(1.0 / noise.motor_rate_rad_per_s);
  return inverse_std;
}

/// The residual blocks of each kind, in sample order (the model check reads them back).
struct ResidualBlocks {
  std::vector<ceres::ResidualBlockId> encoder, body_gyro, head_gyro, dynamics;
};

/// Per sample: the encoder residual, both gyro residuals, and the dynamics residual to the next
/// sample (which reads `inverse_process_std` at each evaluation: the continuation scales it).
template <int NL>
ResidualBlocks addResiduals(ceres::Problem& problem, const CalibrationLog& log, const robot::RobotParameters& initial,
                            const robot::SerialChain<NL>& chain, const DynamicsModelCache<NL>& cache,
                            const typename CalibrationDynamics<NL>::State& inverse_process_std, double body_gyro_std,
                            double head_gyro_std, Unknowns<NL>& unknowns) {
  constexpr int kStates = CalibrationDynamics<NL>::kStates;
  const std::size_t samples = log.samples.size();
  const double resolution_rad = initial.encoderResolution_rad();
  const double quantisation_std_rad = resolution_rad / std::sqrt(12.0);
  ResidualBlocks blocks;
  for (std::size_t n = 0; n < samples; ++n) {
    const CalibrationSample& s = log.samples[n];
    double* x = unknowns.state(n);
    problem.AddParameterBlock(x, kStates);
    blocks.encoder.push_back(problem.AddResidualBlock(
        new EncoderResidual<NL>(encoderAngles_rad(log, n, resolution_rad), quantisation_std_rad), nullptr, x));
    blocks.body_gyro.push_back(
        problem.AddResidualBlock(new GyroResidual<NL>(chain, Gyro::kBody, s.body_gyro_rad_per_s, body_gyro_std),
                                 nullptr, x, unknowns.body_bias.data(), unknowns.body_rotation.data()));
    blocks.head_gyro.push_back(
        problem.AddResidualBlock(new GyroResidual<NL>(chain, Gyro::kHead, s.head_gyro_rad_per_s, head_gyro_std),
                                 nullptr, x, unknowns.head_bias.data(), unknowns.head_rotation.data()));
    if (n + 1 < samples) {
      blocks.dynamics.push_back(problem.AddResidualBlock(new DynamicsResidual<NL>(cache, s.pwm, inverse_process_std),
                                                         nullptr, x, unknowns.state(n + 1), unknowns.lambda.data()));
    }
  }
  return blocks;
}

/// Solver options for one solve: built afresh each time because Ceres' preprocessor edits the
/// ordering in place (it drops the blocks that are constant in that solve).
template <int NL>
ceres::Solver::Options solverOptions(const CalibrationOptions& options, Unknowns<NL>& unknowns, int max_iterations,
                                     double function_tolerance) {
  ceres::Solver::Options solver;
  solver.minimizer_type = ceres::TRUST_REGION;
  solver.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  solver.initial_trust_region_radius = 1e10;
  solver.max_num_iterations = max_iterations;
  solver.function_tolerance = function_tolerance;
  solver.gradient_tolerance = options.gradient_tolerance;
  solver.parameter_tolerance = options.parameter_tolerance;
  solver.num_threads = options.threads;
  solver.minimizer_progress_to_stdout = options.progress_to_stdout;
  solver.logging_type = options.progress_to_stdout ? ceres::PER_MINIMIZER_ITERATION : ceres::SILENT;
  solver.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  switch (options.linear_solver) {
    case LinearSolver::kSparseNormalCholesky:
      solver.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
      break;
    case LinearSolver::kSparseNormalCholeskyEigen:
      solver.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
      solver.sparse_linear_algebra_library_type = ceres::EIGEN_SPARSE;
      break;
    case LinearSolver::kSparseSchur: {
      // The even states form an independent set (a dynamics residual couples n and n + 1
      // only), so Ceres can eliminate them block by block before factorising the rest.
      solver.linear_solver_type = ceres::SPARSE_SCHUR;
      auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
      const std::size_t samples = unknowns.states.size() / Unknowns<NL>::kStates;
      for (std::size_t n = 0; n < samples; ++n) ordering->AddElementToGroup(unknowns.state(n), n % 2 == 0 ? 0 : 1);
      for (double* block : unknowns.globalBlocks()) ordering->AddElementToGroup(block, 1);
      solver.linear_solver_ordering = ordering;
      break;
    }
  }
  return solver;
}

/// The continuation stages (CalibrationOptions::continuation), then the final solve at the
/// nominal Σ; puts the iterations, the solver report, the solve time, the final cost and the
/// status into `result`.
template <int NL>
void solveInStages(ceres::Problem& problem, const CalibrationOptions& options, Unknowns<NL>& unknowns,
                   const typename CalibrationDynamics<NL>::State& nominal_inverse_process_std,
                   typename CalibrationDynamics<NL>::State& inverse_process_std, CalibrationResult& result) {
  const Clock::time_point solve_start = Clock::now();
  ceres::Solver::Summary summary;
  bool failed = false;
  for (const ContinuationStage& stage : options.continuation) {
    inverse_process_std = nominal_inverse_process_std / stage.process_noise_scale;
    if (stage.hold_dynamics_parameters) {
      problem.SetParameterBlockConstant(unknowns.lambda.data());
    } else {
      problem.SetParameterBlockVariable(unknowns.lambda.data());
    }
    // A stage only has to bring the next one into its basin: a loose tolerance.
    ceres::Solve(solverOptions<NL>(options, unknowns, stage.max_iterations, 1e-6), &problem, &summary);
    result.iterations += static_cast<int>(summary.iterations.size()) - 1;  // iteration 0 is the start
    result.solver_report += "stage (process noise × " + std::to_string(stage.process_noise_scale) +
                            (stage.hold_dynamics_parameters ? ", dynamics held" : "") + "): " + summary.BriefReport() + " " +
                            summary.message + "\n";
    if (summary.termination_type == ceres::FAILURE || summary.termination_type == ceres::USER_FAILURE) {
      failed = true;
      break;
    }
  }
  if (!failed) {
    inverse_process_std = nominal_inverse_process_std;
    problem.SetParameterBlockVariable(unknowns.lambda.data());
    ceres::Solve(solverOptions<NL>(options, unknowns, options.max_iterations, options.function_tolerance), &problem,
                 &summary);
    result.iterations += static_cast<int>(summary.iterations.size()) - 1;
    result.solver_report += summary.FullReport();
  }
  result.solve_time_s = secondsSince(solve_start);
  result.final_cost = summary.final_cost;
  switch (summary.termination_type) {
    case ceres::CONVERGENCE:
      result.status = CalibrationStatus::kConverged;
      result.message = summary.BriefReport();
      break;
    case ceres::NO_CONVERGENCE:
      result.status = CalibrationStatus::kNotConverged;
      result.message = "no convergence within " + std::to_string(options.max_iterations) + " iterations: " + summary.message;
      break;
    default:
      result.status = CalibrationStatus::kNumericalFailure;
      result.message = "Ceres failed: " + summary.message;
      break;
  }
}

/// The identified parameters (`initial` with every estimate put in) and the estimates, their
/// standard deviations still NaN. Normalises the solution's rotations.
template <int NL>
void putIdentifiedParameters(const robot::RobotParameters& initial,
                             const typename CalibrationDynamics<NL>::LogParameters& initial_lambda, bool body_about_z,
                             Unknowns<NL>& unknowns, CalibrationResult& result) {
  constexpr int kParameters = CalibrationDynamics<NL>::kParameters;
  constexpr CalibrationModelKind kKind = NL == 3 ? CalibrationModelKind::kRigid : CalibrationModelKind::kBearing;
  robot::RobotParameters& identified = result.parameters;
  identified = withLogDynamicsParameters<NL>(initial, unknowns.lambda);
  unknowns.body_rotation.normalize();
  unknowns.head_rotation.normalize();
  const Eigen::Vector4d initial_body_rotation = quaternionFromRotationVector(initial.sensors.body_gyro.mounting_rotation_rad);
  identified.sensors.body_gyro.bias_rad_per_s = unknowns.body_bias;
  identified.sensors.head_gyro.bias_rad_per_s = unknowns.head_bias;
  identified.sensors.body_gyro.mounting_rotation_rad =
      rotationVectorFromQuaternion(reportedRotation(unknowns.body_rotation, true, body_about_z, initial_body_rotation));
  identified.sensors.head_gyro.mounting_rotation_rad = rotationVectorFromQuaternion(unknowns.head_rotation);

  const double nan = std::numeric_limits<double>::quiet_NaN();
  // Names and order from estimatedValues; the dynamics parameters as exp(λ) exactly.
  const std::vector<std::pair<std::string, double>> initial_values = estimatedValues(initial, kKind);
  const std::vector<std::pair<std::string, double>> identified_values = estimatedValues(identified, kKind);
  for (std::size_t i = 0; i < initial_values.size(); ++i) {
    const int index = static_cast<int>(i);
    result.estimates.push_back(ParameterEstimate{
        initial_values[i].first, index < kParameters ? std::exp(initial_lambda(index)) : initial_values[i].second,
        index < kParameters ? std::exp(unknowns.lambda(index)) : identified_values[i].second, nan, nan});
  }
}

/// The standard deviations of the estimates from the marginal covariance of the global unknowns,
/// the states marginalised: the block of (JᵀJ)⁻¹ at the solution (Gauss–Newton; the residuals
/// are whitened), by eliminating the states down the chain (globalCovariance).
template <int NL>
void putStandardDeviations(ceres::Problem& problem, const CalibrationOptions& options,
                           const robot::RobotParameters& initial, bool body_about_z, Unknowns<NL>& unknowns,
                           CalibrationResult& result) {
  constexpr int kStates = CalibrationDynamics<NL>::kStates;
  constexpr int kParameters = CalibrationDynamics<NL>::kParameters;
  const std::size_t samples = unknowns.states.size() / kStates;
  const std::vector<double*> global_blocks = unknowns.globalBlocks();
  ceres::Problem::EvaluateOptions evaluate_options;
  evaluate_options.num_threads = options.threads;
  for (std::size_t n = 0; n < samples; ++n) evaluate_options.parameter_blocks.push_back(unknowns.state(n));
  evaluate_options.parameter_blocks.insert(evaluate_options.parameter_blocks.end(), global_blocks.begin(),
                                           global_blocks.end());
  std::vector<int> global_offsets;  // tangent column of each global block within Cov_pp
  int global_size = 0;
  for (double* block : global_blocks) {
    global_offsets.push_back(global_size);
    global_size += problem.ParameterBlockTangentSize(block);
  }
  const GlobalCovariance covariance = globalCovariance(problem, evaluate_options, samples, kStates, global_size);
  if (!covariance.ok) {
    result.covariance_message = covariance.message;
    return;
  }
  const auto block_of = [&](std::size_t index, int size) {
    return covariance.matrix.block(global_offsets[index], global_offsets[index], size, size);
  };
  result.covariance_available = true;
  const Eigen::MatrixXd lambda_covariance = block_of(0, kParameters);
  std::size_t e = 0;
  for (int i = 0; i < kParameters; ++i, ++e) {
    // ϑ = e^λ: σ_ϑ = ϑ σ_λ to first order.
    result.estimates[e].standard_deviation = std::exp(unknowns.lambda(i)) * std::sqrt(lambda_covariance(i, i));
  }
  for (std::size_t bias = 1; bias <= 2; ++bias) {
    const Eigen::MatrixXd c = block_of(bias, 3);
    for (int i = 0; i < 3; ++i, ++e) result.estimates[e].standard_deviation = std::sqrt(c(i, i));
  }
  const Eigen::Vector4d initial_body_rotation = quaternionFromRotationVector(initial.sensors.body_gyro.mounting_rotation_rad);
  struct Rotation {
    Eigen::Vector4d* value;
    bool is_body;
    bool about_z;
    std::size_t block;
  };
  const Rotation rotations[2] = {{&unknowns.body_rotation, true, body_about_z, 3}, {&unknowns.head_rotation, false, true, 4}};
  for (const auto& [rotation, is_body, about_z, block] : rotations) {
    const MountingRotationManifold manifold(about_z);
    const int tangent = manifold.TangentSize();
    const Eigen::MatrixXd tangent_covariance = block_of(block, tangent);
    // The parameter file stores a rotation vector φ: Cov_φ = J Cov_δ Jᵀ with J = ∂φ/∂δ of
    // φ(reported(R Exp(δ))) at δ = 0 (central differences; the map is smooth away from π).
    Eigen::MatrixXd jac(3, tangent);
    for (int k = 0; k < tangent; ++k) {
      constexpr double h = 1e-6;
      double dp[3] = {0.0, 0.0, 0.0}, dm[3] = {0.0, 0.0, 0.0};
      dp[k] = h;
      dm[k] = -h;
      Eigen::Vector4d plus, minus;
      manifold.Plus(rotation->data(), dp, plus.data());
      manifold.Plus(rotation->data(), dm, minus.data());
      jac.col(k) = (rotationVectorFromQuaternion(reportedRotation(plus, is_body, about_z, initial_body_rotation)) -
                    rotationVectorFromQuaternion(reportedRotation(minus, is_body, about_z, initial_body_rotation))) /
                   (2.0 * h);
    }
    const Eigen::Matrix3d vector_covariance = jac * tangent_covariance * jac.transpose();
    for (int i = 0; i < 3; ++i, ++e) result.estimates[e].standard_deviation = std::sqrt(vector_covariance(i, i));
  }
}

/// The calibrated states, and the samples at which the driver's current limit would have cut
/// into the logged pwm (CalibrationResult::current_limited_samples).
template <int NL>
void putStatesAndCurrentLimitDiagnostic(const CalibrationLog& log, Unknowns<NL>& unknowns, CalibrationResult& result) {
  using Model = typename CalibrationDynamics<NL>::Model;
  using State = typename Model::State;
  const std::size_t samples = log.samples.size();
  const fw::MotorDriverConstants<double> driver = result.parameters.driver();
  result.states.reserve(samples);
  for (std::size_t n = 0; n < samples; ++n) {
    const Eigen::Map<const State> x(unknowns.state(n));
    result.states.emplace_back(x);
    bool limited = false;
    for (int i = 0; i < 3; ++i) {
      const double pwm = log.samples[n].pwm(i);
      limited = limited || fw::limitPwm(driver, pwm, x(Model::kThetad + i)) != pwm;
    }
    if (limited) ++result.current_limited_samples;
  }
}

/// The normalised residuals of `blocks` (each block `size` long) at the current unknowns, as one
/// series per channel: series[c][n] is entry c of block n.
std::vector<std::vector<double>> residualSeries(ceres::Problem& problem, const std::vector<ceres::ResidualBlockId>& blocks,
                                                int size, int threads) {
  ceres::Problem::EvaluateOptions evaluate;
  evaluate.residual_blocks = blocks;
  evaluate.num_threads = threads;
  std::vector<double> residuals;
  std::vector<std::vector<double>> series(static_cast<std::size_t>(size));
  if (!problem.Evaluate(evaluate, nullptr, &residuals, nullptr, nullptr)) return {};
  for (auto& channel : series) channel.reserve(blocks.size());
  for (std::size_t n = 0; n < blocks.size(); ++n) {
    for (int c = 0; c < size; ++c) {
      series[static_cast<std::size_t>(c)].push_back(residuals[n * static_cast<std::size_t>(size) + static_cast<std::size_t>(c)]);
    }
  }
  return series;
}

/// The statistics of one group of channels (ResidualGroupCheck), before the verdict.
ResidualGroupCheck groupStatistics(const std::string& name, const std::vector<std::vector<double>>& channels) {
  ResidualGroupCheck group;
  group.name = name;
  group.measurement = name.rfind("dynamics.", 0) != 0;
  group.channels = static_cast<int>(channels.size());
  double square_sum = 0.0;
  for (const std::vector<double>& series : channels) {
    group.count += series.size();
    for (const double v : series) square_sum += v * v;
  }
  group.rms = group.count > 0 ? std::sqrt(square_sum / static_cast<double>(group.count)) : 0.0;
  group.rms_bound = 1.0;
  if (!group.measurement) return group;
  // The smooth misfit a model error leaves shows in the measurements (the dynamics residuals
  // are smooth even for a matching model: they are the smoother's estimate of the process
  // noise, correlated through the states).
  group.autocorrelation_sum = -std::numeric_limits<double>::infinity();
  for (const std::vector<double>& series : channels) {
    const std::vector<double> rho = autocorrelation(series, kModelCheckCorrelationWindow);
    double sum = 0.0;
    for (int k = 0; k < kModelCheckLags; ++k) sum += rho[static_cast<std::size_t>(k)];
    group.autocorrelation_sum = std::max(group.autocorrelation_sum, sum);
    if (std::abs(rho.front()) > std::abs(group.lag1_autocorrelation)) group.lag1_autocorrelation = rho.front();
    const CorrelationTime tau = integratedCorrelationTime(rho);
    group.correlation_time = std::max(group.correlation_time, tau.tau);
    group.correlation_time_resolved = group.correlation_time_resolved && tau.resolved;
  }
  return group;
}

/// The groups of the model check: the three measurements, then the dynamics residual per state
/// block (ResidualGroupCheck::name).
template <int NL>
std::vector<std::pair<std::string, std::vector<std::vector<double>>>> residualGroups(ceres::Problem& problem,
                                                                                      const ResidualBlocks& blocks,
                                                                                      int threads) {
  using Model = typename CalibrationDynamics<NL>::Model;
  std::vector<std::pair<std::string, std::vector<std::vector<double>>>> groups;
  groups.emplace_back("encoder", residualSeries(problem, blocks.encoder, 3, threads));
  groups.emplace_back("body_gyro", residualSeries(problem, blocks.body_gyro, 3, threads));
  groups.emplace_back("head_gyro", residualSeries(problem, blocks.head_gyro, 3, threads));
  const std::vector<std::vector<double>> dynamics = residualSeries(problem, blocks.dynamics, Model::kStates, threads);
  if (dynamics.empty()) return {};
  const auto block = [&](const char* name, int first, int size) {
    if (size == 0) return;
    groups.emplace_back(std::string("dynamics.") + name,
                        std::vector<std::vector<double>>(dynamics.begin() + first, dynamics.begin() + first + size));
  };
  block("bearing_angle", Model::kQ, Model::kBearingDof);
  block("bearing_rate", Model::kQd, Model::kBearingDof);
  block("link_angle", Model::kQ + Model::kBearingDof, Model::kMotors);
  block("link_rate", Model::kQd + Model::kBearingDof, Model::kMotors);
  block("motor_angle", Model::kTheta, Model::kMotors);
  block("motor_rate", Model::kThetad, Model::kMotors);
  return groups;
}

/// The verdict on the groups (ModelCheck::mismatch and the one-line message).
void decideModelCheck(ModelCheck& check) {
  std::string failed;
  for (ResidualGroupCheck& group : check.groups) {
    const bool white = !group.measurement || group.autocorrelation_sum <= check.whiteness_bound;
    group.passed = group.rms <= group.rms_bound && white;
    if (group.passed) continue;
    check.mismatch = true;
    if (!failed.empty()) failed += ", ";
    failed += group.measurement ? fmt::format("{} (rms {:.3g}, autocorrelation sum {:.3g})", group.name, group.rms,
                                              group.autocorrelation_sum)
                                : fmt::format("{} (rms {:.3g} of Σ)", group.name, group.rms);
  }
  check.message = check.mismatch ? "the model or the stated noise does not fit the log: " + failed
                                 : "the residuals are the assumed white noise and the states follow the model within Σ";
}

/// The model-mismatch test at the solution (ModelCheck; docs/calibration.md, "Model check").
template <int NL>
ModelCheck checkModel(ceres::Problem& problem, const ResidualBlocks& blocks, const CalibrationOptions& options,
                      const CalibrationResult& result) {
  ModelCheck check;
  check.lags = kModelCheckLags;
  check.correlation_window = kModelCheckCorrelationWindow;
  check.false_alarm_probability = kModelCheckFalseAlarmProbability;
  const auto groups = residualGroups<NL>(problem, blocks, options.threads);
  if (groups.empty()) {
    check.message = "the residuals at the solution could not be evaluated";
    return check;
  }
  int statistical_tests = 0;  // per measurement group its rms, per measurement channel its whiteness
  for (const auto& [name, channels] : groups) {
    check.groups.push_back(groupStatistics(name, channels));
    if (check.groups.back().measurement) statistical_tests += 1 + check.groups.back().channels;
  }
  // One false-alarm probability for all the statistical tests together (Bonferroni).
  const double z = normalQuantile(1.0 - kModelCheckFalseAlarmProbability / statistical_tests);
  const auto samples = static_cast<double>(blocks.encoder.size());
  check.whiteness_bound = z * std::sqrt(kModelCheckLags / samples);
  for (ResidualGroupCheck& group : check.groups) {
    // rms² of n unit-variance values has standard deviation √(2/n).
    if (group.measurement) group.rms_bound = std::sqrt(1.0 + z * std::sqrt(2.0 / static_cast<double>(group.count)));
  }
  const double degrees_of_freedom = static_cast<double>(result.residuals) - static_cast<double>(result.unknowns);
  check.reduced_chi_square = 2.0 * result.final_cost / degrees_of_freedom;
  decideModelCheck(check);
  check.computed = true;
  return check;
}

/// The σ the model check can stand behind (ModelCheck::standard_deviation_action). A measurement
/// group whose residuals have variance rms² (in units of the assumed one) and correlation time τ
/// (1 if they passed the whiteness test) carries the information of count / (rms² τ) samples of
/// the assumed noise: σ scale with √(rms² τ) of the worst group. That holds for a misfit that
/// behaves like noise: smaller than the noise (rms² ≤ 2), with the states following the model
/// within Σ and τ resolved; else σ are withheld.
void applyModelCheck(ModelCheck& check, CalibrationResult& result) {
  for (ParameterEstimate& e : result.estimates) e.standard_deviation_if_model_fits = e.standard_deviation;
  if (!check.computed || !check.mismatch) return;
  double variance_ratio = 1.0;  // the largest rms² τ, at least 1: the check never shrinks σ
  bool widenable = true;
  for (const ResidualGroupCheck& group : check.groups) {
    if (!group.measurement) {
      widenable = widenable && group.rms <= group.rms_bound;
      continue;
    }
    // τ of a series the whiteness test passed is noise (its estimate sums ρ_k while they are
    // positive, by chance too): such a group counts as white, τ = 1.
    const bool white = group.autocorrelation_sum <= check.whiteness_bound;
    const double tau = white ? 1.0 : group.correlation_time;
    variance_ratio = std::max(variance_ratio, group.rms * group.rms * tau);
    widenable = widenable && group.rms * group.rms <= 2.0 && (white || group.correlation_time_resolved);
  }
  if (!widenable) {
    check.standard_deviation_action = "withheld";
    check.standard_deviation_scale = std::numeric_limits<double>::quiet_NaN();
    for (ParameterEstimate& e : result.estimates) e.standard_deviation = std::numeric_limits<double>::quiet_NaN();
    return;
  }
  check.standard_deviation_scale = std::sqrt(variance_ratio);
  // A correlated misfit far below the assumed noise (a noise-free log) leaves σ as they are.
  if (variance_ratio <= 1.0) return;
  check.standard_deviation_action = "widened";
  for (ParameterEstimate& e : result.estimates) e.standard_deviation *= check.standard_deviation_scale;
}

template <int NL>
CalibrationResult calibrateModel(const CalibrationLog& log, const robot::RobotParameters& initial,
                                 const CalibrationOptions& options, double body_gyro_std, double head_gyro_std,
                                 Clock::time_point start) {
  using Dynamics = CalibrationDynamics<NL>;
  using State = typename Dynamics::State;

  // --- set-up: the unknowns at their start
  CalibrationResult result;
  result.parameters = initial;
  Unknowns<NL> unknowns;
  unknowns.lambda = logDynamicsParameters<NL>(initial);
  if (!unknowns.lambda.allFinite()) {
    result.message = "parameters: every calibrated dynamics parameter must be positive";
    return result;
  }
  const typename Dynamics::LogParameters initial_lambda = unknowns.lambda;
  unknowns.body_bias = initial.sensors.body_gyro.bias_rad_per_s;
  unknowns.head_bias = initial.sensors.head_gyro.bias_rad_per_s;
  unknowns.body_rotation = quaternionFromRotationVector(initial.sensors.body_gyro.mounting_rotation_rad);
  unknowns.head_rotation = quaternionFromRotationVector(initial.sensors.head_gyro.mounting_rotation_rad);
  const robot::SerialChain<NL> chain = robot::makeChain<NL>(initial);
  unknowns.states = measuredStates<NL>(log, initial, chain);
  if (!options.initial_states.empty()) {
    if (auto problem = copyGivenStates<NL>(options.initial_states, unknowns.states)) {
      result.message = *problem;
      return result;
    }
  }

  // --- the problem
  const DynamicsModelCache<NL> cache(initial, options.substeps, options.coriolis);
  const State nominal_inverse_process_std = inverseProcessStd<NL>(options.process_noise);
  State inverse_process_std = nominal_inverse_process_std;  // what the residuals read; the stages scale it
  ceres::Problem problem;
  const ResidualBlocks residual_blocks =
      addResiduals<NL>(problem, log, initial, chain, cache, inverse_process_std, body_gyro_std, head_gyro_std, unknowns);
  using BodyYaw = CalibrationOptions::BodyYawRotation;
  const bool body_about_z = options.body_gyro_rotation_about_yaw == BodyYaw::kEstimate ||
                            (options.body_gyro_rotation_about_yaw == BodyYaw::kAutomatic && NL == 5);
  problem.SetManifold(unknowns.body_rotation.data(), new MountingRotationManifold(body_about_z));
  problem.SetManifold(unknowns.head_rotation.data(), new MountingRotationManifold(true));
  result.residuals = static_cast<std::size_t>(problem.NumResiduals());
  result.unknowns = static_cast<std::size_t>(problem.NumParameters()) - 2 - (body_about_z ? 0 : 1);
  {
    std::string solver_problem;
    if (!solverOptions<NL>(options, unknowns, options.max_iterations, options.function_tolerance).IsValid(&solver_problem)) {
      result.message = "solver options: " + solver_problem;
      return result;
    }
  }

  // --- the solve
  {
    double cost = 0.0;
    problem.Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr);
    result.initial_cost = cost;
  }
  solveInStages<NL>(problem, options, unknowns, nominal_inverse_process_std, inverse_process_std, result);

  // --- finalise: the identified parameters, the covariance at the solution, the states and the
  // current-limit diagnostic
  putIdentifiedParameters<NL>(initial, initial_lambda, body_about_z, unknowns, result);
  if (result.status == CalibrationStatus::kConverged) {
    result.model_check = checkModel<NL>(problem, residual_blocks, options, result);
  }
  if (result.status == CalibrationStatus::kConverged && options.compute_covariance) {
    const Clock::time_point covariance_start = Clock::now();
    putStandardDeviations<NL>(problem, options, initial, body_about_z, unknowns, result);
    applyModelCheck(result.model_check, result);
    result.covariance_time_s = secondsSince(covariance_start);
  } else if (options.compute_covariance) {
    result.covariance_message = "not computed: the calibration did not converge";
  }
  putStatesAndCurrentLimitDiagnostic<NL>(log, unknowns, result);
  result.total_time_s = secondsSince(start);
  return result;
}

}  // namespace

CalibrationResult calibrate(const CalibrationLog& log, const robot::RobotParameters& initial,
                            const CalibrationOptions& options) {
  const Clock::time_point start = Clock::now();
  CalibrationResult invalid;
  invalid.parameters = initial;
  invalid.status = CalibrationStatus::kInvalidInput;
  const double body_gyro_std = options.body_gyro_noise_std_rad_per_s > 0.0
                                   ? options.body_gyro_noise_std_rad_per_s
                                   : initial.sensors.body_gyro.noise_std_rad_per_s;
  const double head_gyro_std = options.head_gyro_noise_std_rad_per_s > 0.0
                                   ? options.head_gyro_noise_std_rad_per_s
                                   : initial.sensors.head_gyro.noise_std_rad_per_s;
  if (auto problem = findSetupProblem(initial, options, body_gyro_std, head_gyro_std)) {
    invalid.message = *problem;
    return invalid;
  }
  if (auto problem = findLogProblem(log, initial.sample_time_s)) {
    invalid.message = "log: " + *problem;
    return invalid;
  }
  try {
    return options.model == CalibrationModelKind::kRigid
               ? calibrateModel<3>(log, initial, options, body_gyro_std, head_gyro_std, start)
               : calibrateModel<5>(log, initial, options, body_gyro_std, head_gyro_std, start);
  } catch (const std::exception& e) {
    // Only a model that cannot be built from the initial parameters gets here (e.g. a link
    // inertia that is not positive definite); that is bad input, not a crash.
    invalid.message = std::string("parameters: ") + e.what();
    return invalid;
  }
}

}  // namespace doggy::calibration
