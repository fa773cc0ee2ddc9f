#include "doggy/robot/plant.hpp"

#include <cmath>
#include <cstdlib>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>

#include <fmt/format.h>

// SUNDIALS is a C library; only its functions are used here, never its accessor macros
// (NV_Ith_S, SM_ELEMENT_D), which are C casts and would trip -Wold-style-cast.
#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include "doggy/fw/motor_driver.hpp"

namespace doggy::robot {

// ---------------------------------------------------------------------------------------------
// Layout conversion. The plant layout is that of eq. (3.19): (q_b1, q_b2, q1..3, q̇_b1, q̇_b2,
// q̇1..3, θ1..3, θ̇1..3); the rigid layout of eq. (3.4) is the same without the bearing entries.

RigidModel::State toRigidState(const PlantState& x) {
  RigidModel::State r;
  r.segment<3>(RigidModel::kQ) = x.segment<3>(BearingModel::kQ + BearingModel::kBearingDof);
  r.segment<3>(RigidModel::kQd) = x.segment<3>(BearingModel::kQd + BearingModel::kBearingDof);
  r.segment<6>(RigidModel::kTheta) = x.segment<6>(BearingModel::kTheta);
  return r;
}

PlantState fromRigidState(const RigidModel::State& x) {
  PlantState p = PlantState::Zero();
  p.segment<3>(BearingModel::kQ + BearingModel::kBearingDof) = x.segment<3>(RigidModel::kQ);
  p.segment<3>(BearingModel::kQd + BearingModel::kBearingDof) = x.segment<3>(RigidModel::kQd);
  p.segment<6>(BearingModel::kTheta) = x.segment<6>(RigidModel::kTheta);
  return p;
}

const char* toString(PlantStatus status) {
  switch (status) {
    case PlantStatus::kOk: return "ok";
    case PlantStatus::kNonFiniteCommand: return "non-finite command";
    case PlantStatus::kNonFiniteState: return "non-finite state";
    case PlantStatus::kSolverFailure: return "solver failure";
  }
  return "unknown";
}

namespace {

template <int NL>
typename FlexibleJointModel<NL>::State toModelState(const PlantState& x) {
  if constexpr (NL == 5) {
    return x;
  } else {
    return toRigidState(x);
  }
}

template <int NL>
PlantState toPlantState(const typename FlexibleJointModel<NL>::State& x) {
  if constexpr (NL == 5) {
    return x;
  } else {
    return fromRigidState(x);
  }
}

/// A model and the sensors reading its state. Neither copyable nor movable: the sensor model
/// keeps a pointer to the model next to it.
template <int NL>
struct Core {
  using Model = FlexibleJointModel<NL>;
  using State = typename Model::State;
  using StateMatrix = typename Model::StateMatrix;
  using InputMatrix = typename Model::InputMatrix;

  Core(const RobotParameters& parameters, const PlantOptions& options)
      : model(parameters, options.effects), sensors(model, options.seed, options.sensor_noise) {}
  Core(const Core&) = delete;
  Core& operator=(const Core&) = delete;

  Model model;
  SensorModel<NL> sensors;
};

/// The driver's current limitation and the motor torque of one evaluation (eq. (2.3)–(2.7),
/// (3.12)), per motor.
struct MotorEvaluation {
  Eigen::Vector3d pwm_applied;
  Eigen::Vector3d torque_Nm;
  Eigen::Vector3d current_A;
  Eigen::Vector3d dtorque_dthetad;  ///< ∂τ_m,i/∂θ̇_i through the limiter (chain rule)
};

MotorEvaluation evaluateMotors(const fw::MotorDriverConstants<double>& driver,
                               const Eigen::Vector3d& pwm_set, const Eigen::Vector3d& thetad) {
  MotorEvaluation e;
  for (int i = 0; i < 3; ++i) {
    const double v = thetad(i);
    const double p = fw::limitPwm(driver, pwm_set(i), v);
    e.pwm_applied(i) = p;
    e.torque_Nm(i) = fw::torqueFromPwm_Nm(driver, p, v);
    e.current_A(i) = fw::motorCurrent_A(driver, p, v);
    // Which branch of eq. (2.6)/(2.7) produced p decides ∂p/∂θ̇: on the band p0 ± Δp_max it
    // moves with p0 = k_pv θ̇ (eq. (2.4)); unlimited or clamped to ±1 it does not move at all.
    const double p0 = fw::pwmZero(driver, v);
    const double banded = fw::clampScalar(pwm_set(i), p0 - driver.pwm_band, p0 + driver.pwm_band);
    const bool band_active = pwm_set(i) > p0 + driver.pwm_band || pwm_set(i) < p0 - driver.pwm_band;
    const bool clamp_active = banded > 1.0 || banded < -1.0;
    const double dp_dv = (band_active && !clamp_active) ? driver.back_emf_pwm_s_per_rad : 0.0;
    // τ_m = k_pwm U_max p − k_mi θ̇ (eq. (3.12)); on the band the two terms cancel (k_mi =
    // k_pwm U_max k_pv, eq. (3.11)): a current-limited motor gives a velocity-independent torque.
    e.dtorque_dthetad(i) = -driver.back_emf_torque_Nm_s_per_rad +
                           driver.pwm_per_volt_torque_Nm_per_V * driver.supply_voltage_V * dp_dv;
  }
  return e;
}

// SUNDIALS' own return flags are int; CVODE marks "recoverable" RHS/Jacobian failures with > 0.
constexpr int kRecoverable = 1;
// Internal steps per sample before CVODE gives up: a sample of 4 ms normally takes a few tens.
constexpr long kMaxStepsPerSample = 20000;

/// The SUNDIALS objects of one plant, freed in reverse order of creation. A separate member so
/// that a constructor throwing half-way still frees what it created.
struct SolverMemory {
  SolverMemory() = default;
  SolverMemory(const SolverMemory&) = delete;
  SolverMemory& operator=(const SolverMemory&) = delete;
  ~SolverMemory() {
    if (cvode != nullptr) CVodeFree(&cvode);
    if (linear_solver != nullptr) SUNLinSolFree(linear_solver);
    if (jacobian != nullptr) SUNMatDestroy(jacobian);
    if (y != nullptr) N_VDestroy(y);
    if (context != nullptr) SUNContext_Free(&context);
  }

  SUNContext context = nullptr;  // one per plant: SUNDIALS contexts are not shared across threads
  void* cvode = nullptr;
  N_Vector y = nullptr;
  SUNMatrix jacobian = nullptr;
  SUNLinearSolver linear_solver = nullptr;
};

/// CVODE's flag names are malloc'd C strings.
std::string returnFlagName(int flag) {
  char* name = CVodeGetReturnFlagName(flag);
  std::string text = name != nullptr ? name : "unknown flag";
  std::free(name);
  return text;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

struct Plant::Impl {
  Impl(const RobotParameters& parameters, const PlantOptions& plant_options);
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  /// Calls f with the active Core<3> or Core<5>.
  template <typename F>
  decltype(auto) withCore(F&& f) {
    if (bearing) return f(*bearing);
    return f(*rigid);
  }
  template <typename F>
  decltype(auto) withCore(F&& f) const {
    if (bearing) return f(std::as_const(*bearing));
    return f(std::as_const(*rigid));
  }

  template <int NL>
  const Core<NL>& core() const {
    if constexpr (NL == 5) {
      return *bearing;
    } else {
      return *rigid;
    }
  }

  template <int NL>
  static int rhsCallback(sunrealtype t, N_Vector y, N_Vector ydot, void* user_data);
  template <int NL>
  static int jacobianCallback(sunrealtype t, N_Vector y, N_Vector fy, SUNMatrix jac,
                              void* user_data, N_Vector tmp1, N_Vector tmp2, N_Vector tmp3);
  static void errorHandler(int error_code, const char* module, const char* function, char* msg,
                           void* user_data);

  template <int NL>
  void fillSample(Core<NL>& core, const typename Core<NL>::State& x, double time_s,
                  const Eigen::Vector3d& pwm_command);
  void copyToSolver(const PlantState& x);
  PlantStatus fail(PlantStatus status, std::string text);

  PlantOptions options;
  fw::MotorDriverConstants<double> driver;
  double sample_time_s;
  double brake_resistance_ohm;
  std::optional<Core<3>> rigid;
  std::optional<Core<5>> bearing;
  int state_count;  // CVODE's state dimension: the model's own (12 or 16)

  // Integration of the current sample.
  Eigen::Vector3d held_pwm = Eigen::Vector3d::Zero();  // zero-order hold of p_set
  Eigen::Vector3d peak_current_A = Eigen::Vector3d::Zero();

  bool initialized = false;
  double reset_time_s = 0.0;
  std::int64_t steps_since_reset = 0;  // time = reset time + k T_s, without drift
  PlantSample sample;
  std::string message;
  std::string solver_message;  // last text from CVODE's error handler

  // Declared last, so destroyed first: CVODE's callbacks point into the members above.
  SolverMemory solver;
};

Plant::Impl::Impl(const RobotParameters& parameters, const PlantOptions& plant_options)
    : options(plant_options),
      driver(parameters.driver()),
      sample_time_s(parameters.sample_time_s),
      brake_resistance_ohm(parameters.motor.brake_resistance_ohm),
      state_count(plant_options.bearing ? BearingModel::kStates : RigidModel::kStates) {
  if (!(sample_time_s > 0.0) || !std::isfinite(sample_time_s)) {
    throw std::invalid_argument(
        fmt::format("Plant: sample time must be positive, got {}", sample_time_s));
  }
  if (!(options.relative_tolerance > 0.0) || !(options.absolute_tolerance > 0.0)) {
    throw std::invalid_argument("Plant: solver tolerances must be positive");
  }
  if (options.bearing) {
    bearing.emplace(parameters, options);
  } else {
    rigid.emplace(parameters, options);
  }

  // Everything CVODE needs is allocated here once; step() allocates nothing itself.
  const auto n = static_cast<sunindextype>(state_count);
  auto check = [this](bool ok, const char* what) {
    if (!ok) {
      throw std::runtime_error(
          fmt::format("Plant: SUNDIALS setup failed: {} ({})", what, solver_message));
    }
  };
  check(SUNContext_Create(nullptr, &solver.context) == 0, "SUNContext_Create");
  // BDF: the problem is stiff (friction sigmoid slope of eq. (3.14), bearing springs of §3.3).
  solver.cvode = CVodeCreate(CV_BDF, solver.context);
  check(solver.cvode != nullptr, "CVodeCreate");
  check(CVodeSetErrHandlerFn(solver.cvode, &Impl::errorHandler, this) == CV_SUCCESS,
        "CVodeSetErrHandlerFn");
  solver.y = N_VNew_Serial(n, solver.context);
  check(solver.y != nullptr, "N_VNew_Serial");
  N_VConst(0.0, solver.y);
  const CVRhsFn rhs = options.bearing ? &Impl::rhsCallback<5> : &Impl::rhsCallback<3>;
  const CVLsJacFn jac = options.bearing ? &Impl::jacobianCallback<5> : &Impl::jacobianCallback<3>;
  check(CVodeInit(solver.cvode, rhs, 0.0, solver.y) == CV_SUCCESS, "CVodeInit");
  check(CVodeSetUserData(solver.cvode, this) == CV_SUCCESS, "CVodeSetUserData");
  check(CVodeSStolerances(solver.cvode, options.relative_tolerance, options.absolute_tolerance) ==
            CV_SUCCESS,
        "CVodeSStolerances");
  solver.jacobian = SUNDenseMatrix(n, n, solver.context);
  check(solver.jacobian != nullptr, "SUNDenseMatrix");
  solver.linear_solver = SUNLinSol_Dense(solver.y, solver.jacobian, solver.context);
  check(solver.linear_solver != nullptr, "SUNLinSol_Dense");
  // Attaching a linear solver selects CVODE's default Newton iteration.
  check(CVodeSetLinearSolver(solver.cvode, solver.linear_solver, solver.jacobian) == CV_SUCCESS,
        "CVodeSetLinearSolver");
  check(CVodeSetJacFn(solver.cvode, jac) == CV_SUCCESS, "CVodeSetJacFn");
  check(CVodeSetMaxNumSteps(solver.cvode, kMaxStepsPerSample) == CV_SUCCESS, "CVodeSetMaxNumSteps");
}

void Plant::Impl::errorHandler(int error_code, const char* module, const char* function, char* msg,
                               void* user_data) {
  // Keep CVODE quiet on stderr; the text goes into message() when a step fails.
  auto* self = static_cast<Impl*>(user_data);
  self->solver_message = fmt::format("{} {} (code {}): {}", module != nullptr ? module : "?",
                                     function != nullptr ? function : "?", error_code,
                                     msg != nullptr ? msg : "");
}

template <int NL>
int Plant::Impl::rhsCallback(sunrealtype /*t*/, N_Vector y_vec, N_Vector ydot, void* user_data) {
  using State = typename Core<NL>::State;
  using Model = typename Core<NL>::Model;
  auto* self = static_cast<Impl*>(user_data);
  const Eigen::Map<const State> x(N_VGetArrayPointer(y_vec));
  Eigen::Map<State> f(N_VGetArrayPointer(ydot));
  // A Newton iterate can leave the finite range; a recoverable failure makes CVODE retry with a
  // smaller step instead of propagating NaN.
  if (!x.allFinite()) return kRecoverable;
  const Core<NL>& core = self->core<NL>();
  // The limitation acts on every evaluation, i.e. continuously in time like the driver (§2.3.1).
  // It bounds |I| by I_max as long as |θ̇| ≤ (1 + Δp_max)/k_pv (≈ 7.5 rad/s); beyond that the
  // ±1 clamp of eq. (2.7) wins and an overspeeding motor generates more, as on the hardware.
  const MotorEvaluation motors =
      evaluateMotors(self->driver, self->held_pwm, x.template segment<3>(Model::kThetad));
  f = core.model.derivative(x, motors.torque_Nm);
  if (!f.allFinite()) return kRecoverable;
  self->peak_current_A = self->peak_current_A.cwiseMax(motors.current_A.cwiseAbs());
  return 0;
}

template <int NL>
int Plant::Impl::jacobianCallback(sunrealtype /*t*/, N_Vector y_vec, N_Vector /*fy*/, SUNMatrix jac,
                                  void* user_data, N_Vector /*tmp1*/, N_Vector /*tmp2*/,
                                  N_Vector /*tmp3*/) {
  using C = Core<NL>;
  using Model = typename C::Model;
  auto* self = static_cast<Impl*>(user_data);
  const Eigen::Map<const typename C::State> x(N_VGetArrayPointer(y_vec));
  if (!x.allFinite()) return kRecoverable;
  const C& core = self->core<NL>();
  const MotorEvaluation motors =
      evaluateMotors(self->driver, self->held_pwm, x.template segment<3>(Model::kThetad));
  typename C::State f;
  typename C::StateMatrix a;
  typename C::InputMatrix b;
  core.model.derivativeAndJacobians(x, motors.torque_Nm, f, a, b);
  // d f/d x = A + B ∂u/∂x, and u_i = τ_m,i depends on x only through θ̇_i (eq. (3.12), (2.6)).
  for (int i = 0; i < 3; ++i) a.col(Model::kThetad + i) += b.col(i) * motors.dtorque_dthetad(i);
  if (!a.allFinite()) return kRecoverable;
  // SUNDIALS dense matrices are column-major with leading dimension n, as Eigen's default.
  Eigen::Map<typename C::StateMatrix> target(SUNDenseMatrix_Data(jac));
  target = a;
  return 0;
}

void Plant::Impl::copyToSolver(const PlantState& x) {
  sunrealtype* data = N_VGetArrayPointer(solver.y);
  if (options.bearing) {
    Eigen::Map<BearingModel::State> target(data);
    target = x;
  } else {
    Eigen::Map<RigidModel::State> target(data);
    target = toRigidState(x);
  }
}

template <int NL>
void Plant::Impl::fillSample(Core<NL>& core, const typename Core<NL>::State& x, double time_s,
                             const Eigen::Vector3d& pwm_command) {
  using Model = typename Core<NL>::Model;
  const Eigen::Vector3d thetad = x.template segment<3>(Model::kThetad);
  const MotorEvaluation motors = evaluateMotors(driver, pwm_command, thetad);
  sample.time_s = time_s;
  sample.state = toPlantState<NL>(x);
  sample.pwm_command = pwm_command;
  sample.pwm_applied = motors.pwm_applied;
  sample.current_A = motors.current_A;
  sample.peak_current_A = peak_current_A.cwiseMax(motors.current_A.cwiseAbs());
  sample.motor_torque_Nm = motors.torque_Nm;
  double power_W = 0.0;  // eq. (2.9): Σ P_i with P_i of eq. (2.8)
  for (int i = 0; i < 3; ++i) power_W += fw::electricalPower_W(driver, motors.pwm_applied(i), thetad(i));
  sample.electrical_power_W = power_W;
  sample.brake_duty = fw::brakeResistorDuty(power_W, driver.supply_voltage_V, brake_resistance_ohm);
  sample.sensors = core.sensors.measure(x);
}

PlantStatus Plant::Impl::fail(PlantStatus status, std::string text) {
  message = std::move(text);
  return status;
}

// ---------------------------------------------------------------------------------------------

Plant::Plant(const RobotParameters& parameters, const PlantOptions& options)
    : impl_(std::make_unique<Impl>(parameters, options)) {}
Plant::~Plant() = default;
Plant::Plant(Plant&&) noexcept = default;
Plant& Plant::operator=(Plant&&) noexcept = default;

PlantStatus Plant::reset(const PlantState& initial, double time_s) {
  Impl& m = *impl_;
  if (!initial.allFinite() || !std::isfinite(time_s)) {
    return m.fail(PlantStatus::kNonFiniteState,
                  fmt::format("reset: the initial state or time is not finite (t = {})", time_s));
  }
  if (!m.options.bearing &&
      ((initial.segment<BearingModel::kBearingDof>(BearingModel::kQ).array() != 0.0).any() ||
       (initial.segment<BearingModel::kBearingDof>(BearingModel::kQd).array() != 0.0).any())) {
    // The rigid model has no bearing: dropping a deflection silently would falsify the run.
    throw std::invalid_argument("Plant::reset: the rigid plant was given non-zero bearing entries");
  }
  m.initialized = true;
  m.reset_time_s = time_s;
  m.steps_since_reset = 0;
  m.held_pwm.setZero();
  m.peak_current_A.setZero();
  m.withCore([&](auto& core) {
    constexpr int nl = std::remove_reference_t<decltype(core)>::Model::kLinkDof;
    // A reset restarts the noise sequence too: a run is a function of (options, initial state,
    // commands) only, whatever the plant simulated before.
    core.sensors = SensorModel<nl>(core.model, m.options.seed, m.options.sensor_noise);
    m.fillSample(core, toModelState<nl>(initial), time_s, Eigen::Vector3d::Zero());
  });
  return PlantStatus::kOk;
}

PlantStatus Plant::step(const Eigen::Vector3d& pwm_command) {
  Impl& m = *impl_;
  if (!m.initialized) throw std::logic_error("Plant::step called before a successful reset()");
  if (!pwm_command.allFinite()) {
    return m.fail(PlantStatus::kNonFiniteCommand,
                  fmt::format("step: non-finite pwm command ({}, {}, {}) at t = {}", pwm_command(0),
                              pwm_command(1), pwm_command(2), m.sample.time_s));
  }
  const double t0 = m.sample.time_s;
  const double t1 = m.reset_time_s + static_cast<double>(m.steps_since_reset + 1) * m.sample_time_s;

  // The held input jumps at t0, so the BDF history from before t0 is invalid: restart there.
  m.copyToSolver(m.sample.state);
  m.held_pwm = pwm_command;
  m.peak_current_A.setZero();
  m.solver_message.clear();
  int flag = CVodeReInit(m.solver.cvode, t0, m.solver.y);
  // Never step past the next jump of the held input.
  if (flag == CV_SUCCESS) flag = CVodeSetStopTime(m.solver.cvode, t1);
  sunrealtype reached = t0;
  if (flag == CV_SUCCESS) flag = CVode(m.solver.cvode, t1, m.solver.y, &reached, CV_NORMAL);
  if (flag < 0) {
    return m.fail(PlantStatus::kSolverFailure,
                  fmt::format("CVODE failed with {} at t = {} (step from t = {} to {}){}{}",
                              returnFlagName(flag), reached, t0, t1,
                              m.solver_message.empty() ? "" : ": ", m.solver_message));
  }
  return m.withCore([&](auto& core) {
    using C = std::remove_reference_t<decltype(core)>;
    const Eigen::Map<const typename C::State> x(N_VGetArrayPointer(m.solver.y));
    if (!x.allFinite()) {
      return m.fail(PlantStatus::kSolverFailure,
                    fmt::format("CVODE returned a non-finite state at t = {} (step from t = {})",
                                reached, t0));
    }
    ++m.steps_since_reset;
    m.fillSample(core, typename C::State(x), t1, pwm_command);
    return PlantStatus::kOk;
  });
}

const PlantSample& Plant::last() const { return impl_->sample; }
const std::string& Plant::message() const { return impl_->message; }
const PlantOptions& Plant::options() const { return impl_->options; }
double Plant::sampleTime_s() const { return impl_->sample_time_s; }

PlantState Plant::rightHandSide(const PlantState& x, const Eigen::Vector3d& pwm_command) const {
  return impl_->withCore([&](const auto& core) {
    using C = std::remove_cvref_t<decltype(core)>;
    constexpr int nl = C::Model::kLinkDof;
    const typename C::State xm = toModelState<nl>(x);
    const MotorEvaluation motors =
        evaluateMotors(impl_->driver, pwm_command, xm.template segment<3>(C::Model::kThetad));
    return toPlantState<nl>(core.model.derivative(xm, motors.torque_Nm));
  });
}

}  // namespace doggy::robot
