// The NLopt solver: single shooting over piecewise-linear torque knots (see nlopt.hpp).
#include "doggy/solvers/nlopt.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <new>
#include <sstream>
#include <stdexcept>
#include <utility>

#include <Eigen/Cholesky>
#include <nlopt.hpp>

#include "doggy/robot/kinematics.hpp"
#include "doggy/solvers/tvlqr.hpp"
#include "doggy/solvers/warm_start.hpp"

namespace doggy::solvers {
namespace {

constexpr int kX = problems::Model::kStates;
constexpr int kU = problems::Model::kInputs;
// n T_s / h is computed in floating point: a sample that falls on a knot must be assigned to it,
// not to the interval before it because of a rounding error of 1e-16.
constexpr double kTimeRounding = 1e-9;

using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

std::string number(double value) {
  std::ostringstream s;
  s.precision(6);
  s << value;
  return s.str();
}

const char* resultName(nlopt::result result) {
  switch (result) {
    case nlopt::SUCCESS: return "NLOPT_SUCCESS";
    case nlopt::STOPVAL_REACHED: return "NLOPT_STOPVAL_REACHED";
    case nlopt::FTOL_REACHED: return "NLOPT_FTOL_REACHED";
    case nlopt::XTOL_REACHED: return "NLOPT_XTOL_REACHED";
    case nlopt::MAXEVAL_REACHED: return "NLOPT_MAXEVAL_REACHED";
    case nlopt::MAXTIME_REACHED: return "NLOPT_MAXTIME_REACHED";
    case nlopt::FAILURE: return "NLOPT_FAILURE";
    case nlopt::INVALID_ARGS: return "NLOPT_INVALID_ARGS";
    case nlopt::OUT_OF_MEMORY: return "NLOPT_OUT_OF_MEMORY";
    case nlopt::ROUNDOFF_LIMITED: return "NLOPT_ROUNDOFF_LIMITED";
    case nlopt::FORCED_STOP: return "NLOPT_FORCED_STOP";
    default: return "NLOPT_UNKNOWN";
  }
}

}  // namespace

std::string validateNloptSettings(const NloptSettings& s) {
  const auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (!positive(s.knot_spacing_s)) return "knot_spacing_s must be positive and finite, got " + number(s.knot_spacing_s);
  if (!positive(s.smooth_max_sharpness)) {
    return "smooth_max_sharpness must be positive and finite, got " + number(s.smooth_max_sharpness);
  }
  if (!positive(s.joint_limit_tolerance_rad)) {
    return "joint_limit_tolerance_rad must be positive and finite, got " + number(s.joint_limit_tolerance_rad);
  }
  if (!positive(s.hit_position_tolerance_m)) {
    return "hit_position_tolerance_m must be positive and finite, got " + number(s.hit_position_tolerance_m);
  }
  if (!positive(s.hit_velocity_tolerance_mps)) {
    return "hit_velocity_tolerance_mps must be positive and finite, got " + number(s.hit_velocity_tolerance_mps);
  }
  if (!std::isfinite(s.relative_tolerance) || s.relative_tolerance < 0.0) {
    return "relative_tolerance must be finite and non-negative, got " + number(s.relative_tolerance);
  }
  if (s.max_evaluations < 1) return "max_evaluations must be at least 1, got " + std::to_string(s.max_evaluations);
  if (!std::isfinite(s.deadline_s) || s.deadline_s < 0.0) {
    return "deadline_s must be finite and non-negative (0 = none), got " + number(s.deadline_s);
  }
  if (s.hit_as_equality && s.algorithm == NloptAlgorithm::kMma) {
    return "hit_as_equality needs LD_SLSQP: LD_MMA takes no equality constraints";
  }
  if (s.warm_start.solver.starts_with("nlopt")) {
    return "warm_start.solver must not be NLopt itself, got '" + s.warm_start.solver + "'";
  }
  return {};
}

// The C callbacks NLopt calls. NLopt sees y = z / τ_lim and the objective times `scale`.
struct NloptSolver::NloptCallbacks {
  NloptSolver* solver = nullptr;
  double scale = 1.0;
  int evaluations = 0, gradient_evaluations = 0;

  /// z from y into the solver's scratch; false (and NLopt told to stop) if the rollout fails.
  static bool rollout(NloptCallbacks& c, const double* y) {
    NloptSolver& s = *c.solver;
    for (Eigen::Index i = 0; i < s.scratch_knots_.size(); ++i) s.scratch_knots_(i) = s.torque_limit_Nm_ * y[i];
    return s.evaluate(s.x0_, s.scratch_knots_.data());
  }

  static double objective(unsigned n, const double* y, double* gradient, void* data) {
    auto& c = *static_cast<NloptCallbacks*>(data);
    NloptSolver& s = *c.solver;
    ++c.evaluations;
    if (!rollout(c, y)) {
      // A diverging rollout is no point to step to: +∞ makes SLSQP's line search back off, and
      // the final check reports it if the answer is such a point.
      if (gradient != nullptr) std::fill(gradient, gradient + n, 0.0);
      if (s.cost_log_ != nullptr) s.cost_log_->push_back(std::numeric_limits<double>::infinity());
      return HUGE_VAL;
    }
    if (s.cost_log_ != nullptr) s.cost_log_->push_back(s.full_cost_);
    if (gradient != nullptr) {
      ++c.gradient_evaluations;
      s.objectiveGradient(gradient);
      for (unsigned i = 0; i < n; ++i) gradient[i] *= c.scale * s.torque_limit_Nm_;
    }
    return c.scale * s.objective_value_;
  }

  static void joints(unsigned m, double* values, unsigned n, const double* y, double* gradient, void* data) {
    auto& c = *static_cast<NloptCallbacks*>(data);
    NloptSolver& s = *c.solver;
    if (!rollout(c, y)) {
      std::fill(values, values + m, HUGE_VAL);
      if (gradient != nullptr) std::fill(gradient, gradient + std::size_t{m} * n, 0.0);
      return;
    }
    s.jointValues(values, gradient);
    if (gradient != nullptr) {
      for (std::size_t i = 0; i < std::size_t{m} * n; ++i) gradient[i] *= s.torque_limit_Nm_;
    }
  }

  static void hit(unsigned m, double* values, unsigned n, const double* y, double* gradient, void* data) {
    auto& c = *static_cast<NloptCallbacks*>(data);
    NloptSolver& s = *c.solver;
    if (!rollout(c, y)) {
      std::fill(values, values + m, HUGE_VAL);
      if (gradient != nullptr) std::fill(gradient, gradient + std::size_t{m} * n, 0.0);
      return;
    }
    s.hitValues(values, gradient);
    if (gradient != nullptr) {
      for (std::size_t i = 0; i < std::size_t{m} * n; ++i) gradient[i] *= s.torque_limit_Nm_;
    }
  }
};

namespace {
// The settings' warm start, once the settings are known to be usable (before the chain makes
// its solver).
WarmStartSettings validatedWarmStart(const NloptSettings& settings) {
  const std::string problem = validateNloptSettings(settings);
  if (!problem.empty()) throw std::invalid_argument("NloptSolver: " + problem);
  return settings.warm_start;
}
}  // namespace

NloptSolver::NloptSolver(NloptSettings settings)
    : settings_(std::move(settings)), warm_start_(validatedWarmStart(settings_)) {
  name_ = settings_.hit_as_equality ? "nlopt-hit" : "nlopt";
  if (settings_.algorithm == NloptAlgorithm::kMma) name_ += "-mma";
}

NloptSolver::~NloptSolver() = default;

std::string_view NloptSolver::name() const { return name_; }

void NloptSolver::doSetup(const problems::BattingProblem& problem) {
  const double h = settings_.knot_spacing_s;
  if (h < problem.sampleTime_s() * (1.0 - kTimeRounding)) {
    throw std::invalid_argument("NloptSolver: knot_spacing_s = " + number(h) + " s is below the sample time " +
                                number(problem.sampleTime_s()) + " s (knots between samples would have no effect)");
  }
  steps_ = problem.horizonSteps();
  layOutKnots(problem);
  setUpLimitsAndHit(problem);
  groupJointConstraints(problem.sampleTime_s());
  allocateWorkspace();
  answer_data_ = problem.makeData();
  warm_start_.setup(problem);
}

void NloptSolver::layOutKnots(const problems::BattingProblem& problem) {
  const double sample_time_s = problem.sampleTime_s();
  const double h = settings_.knot_spacing_s;
  const auto steps = static_cast<std::size_t>(steps_);

  // Knots: the fewest whose span covers the last input sample u_{N−1}.
  const double last_sample = static_cast<double>(steps_ - 1) * sample_time_s / h;
  knots_ = static_cast<int>(std::ceil(last_sample - kTimeRounding)) + 1;
  knots_ = std::max(knots_, 1);
  knot_index_.assign(steps, 0);
  weight_.assign(steps, 0.0);
  for (std::size_t n = 0; n < steps; ++n) {
    const double position = static_cast<double>(n) * sample_time_s / h;
    const int k = std::clamp(static_cast<int>(std::floor(position + kTimeRounding)), 0, std::max(knots_ - 2, 0));
    knot_index_[n] = k;
    weight_[n] = knots_ == 1 ? 0.0 : std::clamp(position - static_cast<double>(k), 0.0, 1.0);
  }

  // Least-squares fit of knots to inputs: (WᵀW)⁻¹Wᵀ with W the interpolation matrix. WᵀW is
  // positive definite because every knot's support (t_{k−1}, t_{k+1}) is at least 2 T_s wide
  // (h ≥ T_s) and so holds a sample that weights it.
  const auto k_size = static_cast<Eigen::Index>(knots_);
  Eigen::MatrixXd w = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(steps), k_size);
  for (std::size_t n = 0; n < steps; ++n) {
    const auto row = static_cast<Eigen::Index>(n);
    const int k = knot_index_[n];
    w(row, k) += 1.0 - weight_[n];
    w(row, std::min(k + 1, knots_ - 1)) += weight_[n];
  }
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(w.transpose() * w);
  fit_projection_ = ldlt.solve(w.transpose());
}

void NloptSolver::setUpLimitsAndHit(const problems::BattingProblem& problem) {
  // Joint limits in normalised coordinates about the centre of each range.
  const problems::HardConstraints limits = problem.hardConstraints(settings_.hit_as_equality);
  joint_centre_rad_ = 0.5 * (limits.joint_upper_rad + limits.joint_lower_rad);
  joint_half_range_rad_ = 0.5 * (limits.joint_upper_rad - limits.joint_lower_rad);
  torque_limit_Nm_ = limits.torque_limit_Nm;
  if (!(torque_limit_Nm_ > 0.0) || !std::isfinite(torque_limit_Nm_)) {
    throw std::invalid_argument("NloptSolver: the torque limit must be positive, got " + number(torque_limit_Nm_) + " N m");
  }
  hit_step_ = problem.hitStep();
  hit_constraints_ = limits.hit_as_equality && hit_step_ >= 0;
  objective_terms_ = problems::CostSelection::smoothTask(!hit_constraints_);
  if (!hit_constraints_) return;
  // The head moves on a sphere about the pitch/roll pivot (which lies on the yaw axis), so
  // f_kin(q) has rank 2 and f_vel = J q̇ is tangent to the sphere: the six equalities
  // f_kin = p_d, f_vel = v_d have a Jacobian of rank ≤ 4 everywhere, which SLSQP's equality
  // subproblem rejects (NLOPT_ROUNDOFF_LIMITED at the first iteration on the Table 5.1 task),
  // and the task check lets p_d lie 1 mm off the sphere, which would make them inconsistent.
  // The independent part is the tangential one: T_dᵀ(f_kin − p_d) = 0, T_dᵀ(f_vel − v_d) = 0 with
  // T_d an orthonormal basis of the tangent plane at p_d; on the sphere near p_d these imply
  // f_kin = p_d and f_vel = v_d up to the task's own off-sphere part.
  const Eigen::Vector3d normal =
      (problem.task()->position_m - robot::pitchRollPivot(problem.parameters().geometry)).normalized();
  Eigen::Index least = 0;
  normal.cwiseAbs().minCoeff(&least);
  const Eigen::Vector3d first = normal.cross(Eigen::Vector3d::Unit(least)).normalized();
  hit_tangent_.col(0) = first;
  hit_tangent_.col(1) = normal.cross(first);
}

void NloptSolver::groupJointConstraints(double sample_time_s) {
  // The joint-limit constraints over the states x_1..x_N (x_0 is given, not a variable).
  const double h = settings_.knot_spacing_s;
  groups_.clear();
  switch (settings_.joint_limits) {
    case JointLimitConstraints::kIntervalSmoothMax: {
      // The state at t ∈ (t_k, t_{k+1}] belongs to interval k; the last interval also takes the
      // states beyond the last knot.
      const int intervals = std::max(knots_ - 1, 1);
      int first = 1, current = -1;
      for (int n = 1; n <= steps_ + 1; ++n) {
        int interval = intervals;  // sentinel past the end closes the last group
        if (n <= steps_) {
          const double position = static_cast<double>(n) * sample_time_s / h;
          interval = std::clamp(static_cast<int>(std::ceil(position - kTimeRounding)) - 1, 0, intervals - 1);
        }
        if (interval != current) {
          if (current >= 0) {
            for (int i = 0; i < 3; ++i) groups_.push_back({i, first, n - 1, 0});
          }
          current = interval;
          first = n;
        }
      }
      break;
    }
    case JointLimitConstraints::kEverySample:
      for (int n = 1; n <= steps_; ++n) {
        for (int i = 0; i < 3; ++i) {
          groups_.push_back({i, n, n, +1});
          groups_.push_back({i, n, n, -1});
        }
      }
      break;
    case JointLimitConstraints::kAtKnots: {
      int previous = 0;
      for (int k = 1; k < knots_; ++k) {
        const int n = std::clamp(static_cast<int>(std::lround(static_cast<double>(k) * h / sample_time_s)), 1, steps_);
        if (n == previous) continue;
        previous = n;
        for (int i = 0; i < 3; ++i) {
          groups_.push_back({i, n, n, +1});
          groups_.push_back({i, n, n, -1});
        }
      }
      break;
    }
  }
}

void NloptSolver::allocateWorkspace() {
  const auto steps = static_cast<std::size_t>(steps_);
  const Eigen::Index variables = 3 * static_cast<Eigen::Index>(knots_);
  states_.assign(steps + 1, State::Zero());
  inputs_.assign(steps, Input::Zero());
  a_.assign(steps, problems::StateMatrix::Zero());
  b_.assign(steps, problems::Model::InputMatrix::Zero());
  sensitivity_ = Eigen::MatrixXd::Zero(kX, variables);
  next_sensitivity_ = Eigen::MatrixXd::Zero(kX, variables);
  joint_sensitivity_ = Eigen::MatrixXd::Zero(3 * static_cast<Eigen::Index>(steps + 1), variables);
  hit_sensitivity_ = Eigen::MatrixXd::Zero(kX, variables);
  cached_knots_ = Eigen::VectorXd::Zero(variables);
  scratch_knots_ = Eigen::VectorXd::Zero(variables);
  start_knots_ = Eigen::VectorXd::Zero(variables);
  values_valid_ = jacobians_valid_ = sensitivities_valid_ = false;
}

std::vector<Input> NloptSolver::interpolate(const Eigen::VectorXd& knots_Nm) const {
  if (knots_Nm.size() != 3 * knots_) throw std::invalid_argument("NloptSolver::interpolate: need 3 × knotCount() values");
  std::vector<Input> inputs(static_cast<std::size_t>(steps_));
  for (std::size_t n = 0; n < inputs.size(); ++n) {
    const int k = knot_index_[n];
    const int k1 = std::min(k + 1, knots_ - 1);
    inputs[n] = (1.0 - weight_[n]) * knots_Nm.segment<3>(3 * k) + weight_[n] * knots_Nm.segment<3>(3 * k1);
  }
  return inputs;
}

Eigen::VectorXd NloptSolver::fitKnots(const std::vector<Input>& inputs) const {
  if (inputs.size() != static_cast<std::size_t>(steps_)) {
    throw std::invalid_argument("NloptSolver::fitKnots: need one input per step of the horizon");
  }
  Eigen::MatrixXd u(static_cast<Eigen::Index>(steps_), 3);
  for (std::size_t n = 0; n < inputs.size(); ++n) u.row(static_cast<Eigen::Index>(n)) = inputs[n].transpose();
  const Eigen::MatrixXd fitted = fit_projection_ * u;  // K × 3
  Eigen::VectorXd knots(3 * knots_);
  for (Eigen::Index k = 0; k < knots_; ++k) knots.segment<3>(3 * k) = fitted.row(k).transpose();
  return knots;
}

bool NloptSolver::evaluate(const State& x0, const double* knots_Nm) {
  const Eigen::Map<const Eigen::VectorXd> z(knots_Nm, cached_knots_.size());
  if (values_valid_ && x0 == x0_ && z == cached_knots_) return rollout_finite_;
  x0_ = x0;
  cached_knots_ = z;
  values_valid_ = true;
  jacobians_valid_ = sensitivities_valid_ = false;
  rollout_finite_ = false;

  const auto& f = problem().dynamics();
  problems::CostSelection full_terms = problems::CostSelection::all();
  full_terms.command_damping = false;  // a property of TLOC's iteration, not of the task
  states_[0] = x0;
  double objective = 0.0, full = 0.0;
  for (std::size_t n = 0; n < static_cast<std::size_t>(steps_); ++n) {
    const int k = knot_index_[n];
    const int k1 = std::min(k + 1, knots_ - 1);
    const Input u = (1.0 - weight_[n]) * cached_knots_.segment<3>(3 * k) + weight_[n] * cached_knots_.segment<3>(3 * k1);
    inputs_[n] = u;
    const State& x = states_[n];
    objective += problem().stageCost(static_cast<int>(n), x, u, objective_terms_);
    full += problem().stageCost(static_cast<int>(n), x, u, full_terms);
    states_[n + 1] = f.step(x, u);
    if (!states_[n + 1].allFinite()) return false;
  }
  const double terminal = problem().terminalCost(states_[static_cast<std::size_t>(steps_)]);
  objective_value_ = objective + terminal;
  full_cost_ = full + terminal;
  rollout_finite_ = std::isfinite(objective_value_) && std::isfinite(full_cost_);
  return rollout_finite_;
}

void NloptSolver::ensureJacobians() {
  if (jacobians_valid_) return;
  const auto& f = problem().dynamics();
  // The states stay those of evaluate() (the returned F(x_n, u_n) equals them to rounding): the
  // Jacobians belong to the trajectory the values came from.
  for (std::size_t n = 0; n < static_cast<std::size_t>(steps_); ++n) {
    f.stepWithJacobians(states_[n], inputs_[n], a_[n], b_[n]);
  }
  jacobians_valid_ = true;
}

void NloptSolver::ensureSensitivities() {
  if (sensitivities_valid_) return;
  ensureJacobians();
  // S_{n+1} = A_n S_n + B_n ∂u_n/∂z, S_0 = 0. Causality: x_{n+1} depends on the knots up to
  // k_n + 1 only, so only those columns are multiplied (they grow with n; the rest stay zero).
  sensitivity_.setZero();
  next_sensitivity_.setZero();
  hit_sensitivity_.setZero();
  for (std::size_t n = 0; n < static_cast<std::size_t>(steps_); ++n) {
    const int k = knot_index_[n];
    const int k1 = std::min(k + 1, knots_ - 1);
    const Eigen::Index columns = 3 * (k1 + 1);
    next_sensitivity_.leftCols(columns).noalias() = a_[n] * sensitivity_.leftCols(columns);
    next_sensitivity_.middleCols<kU>(3 * k) += (1.0 - weight_[n]) * b_[n];
    next_sensitivity_.middleCols<kU>(3 * k1) += weight_[n] * b_[n];
    sensitivity_.swap(next_sensitivity_);
    const auto state = static_cast<Eigen::Index>(n + 1);
    joint_sensitivity_.block(3 * state, 0, 3, columns) = sensitivity_.topLeftCorner(3, columns);
    if (static_cast<int>(n + 1) == hit_step_) hit_sensitivity_ = sensitivity_;
  }
  sensitivities_valid_ = true;
}

void NloptSolver::objectiveGradient(double* gradient_per_Nm) {
  ensureJacobians();
  Eigen::Map<Eigen::VectorXd> g(gradient_per_Nm, cached_knots_.size());
  g.setZero();
  // The adjoint: λ_N = ∂ℓ_N/∂x_N; ∂J/∂u_n = ∂ℓ_n/∂u_n + B_nᵀλ_{n+1}; λ_n = ∂ℓ_n/∂x_n + A_nᵀλ_{n+1}.
  problems::CostExpansion e;
  problem().terminalExpansion(states_[static_cast<std::size_t>(steps_)], e);
  State lambda = e.lx;
  for (std::size_t n = static_cast<std::size_t>(steps_); n-- > 0;) {
    problem().stageExpansion(static_cast<int>(n), states_[n], inputs_[n], e, objective_terms_);
    const Input du = e.lu + b_[n].transpose() * lambda;
    lambda = e.lx + a_[n].transpose() * lambda;
    const int k = knot_index_[n];
    const int k1 = std::min(k + 1, knots_ - 1);
    g.segment<3>(3 * k) += (1.0 - weight_[n]) * du;
    g.segment<3>(3 * k1) += weight_[n] * du;
  }
}

void NloptSolver::jointValues(double* values, double* jacobian_per_Nm) {
  if (jacobian_per_Nm != nullptr) ensureSensitivities();
  const Eigen::Index variables = cached_knots_.size();
  const double rho = settings_.smooth_max_sharpness;
  Eigen::Map<RowMajorMatrix> jac(jacobian_per_Nm, jacobian_per_Nm != nullptr ? static_cast<Eigen::Index>(groups_.size()) : 0,
                                 variables);
  for (std::size_t j = 0; j < groups_.size(); ++j) {
    const ConstraintGroup& group = groups_[j];
    const int i = group.joint;
    const double half = joint_half_range_rad_(i);
    // v = ±(q_i − q_c,i)/q_half,i − 1 over the group's samples and sides; KS_ρ(v) = m + ln Σ e^{ρ(v−m)}/ρ
    // with m = max v (shifted so no exponential overflows). A single entry gives v itself.
    const auto entry = [&](int n, int side) {
      return side * (states_[static_cast<std::size_t>(n)](i) - joint_centre_rad_(i)) / half - 1.0;
    };
    const int side_first = group.side < 0 ? -1 : 1;
    const int side_last = group.side > 0 ? 1 : -1;
    // Sides run +1 then −1 (both), or just the one given.
    double m = -std::numeric_limits<double>::infinity();
    for (int n = group.first_state; n <= group.last_state; ++n) {
      for (int side = side_first; side >= side_last; side -= 2) m = std::max(m, entry(n, side));
    }
    double sum = 0.0;
    for (int n = group.first_state; n <= group.last_state; ++n) {
      for (int side = side_first; side >= side_last; side -= 2) sum += std::exp(rho * (entry(n, side) - m));
    }
    values[j] = m + std::log(sum) / rho;
    if (jacobian_per_Nm == nullptr) continue;
    auto row = jac.row(static_cast<Eigen::Index>(j));
    row.setZero();
    for (int n = group.first_state; n <= group.last_state; ++n) {
      for (int side = side_first; side >= side_last; side -= 2) {
        const double weight = std::exp(rho * (entry(n, side) - m)) / sum;
        row += (weight * side / half) * joint_sensitivity_.row(3 * static_cast<Eigen::Index>(n) + i);
      }
    }
  }
}

void NloptSolver::hitValues(double* values, double* jacobian_per_Nm) {
  if (!hit_constraints_) return;
  if (jacobian_per_Nm != nullptr) ensureSensitivities();
  const problems::HitTask& task = *problem().task();
  const State& x = states_[static_cast<std::size_t>(hit_step_)];
  const Eigen::Vector3d q = x.head<3>(), qd = x.segment<3>(3);
  const auto& chain = problem().dynamics().model().chain();
  const auto jacobian = chain.headJacobian(q);
  const Eigen::Matrix<double, 2, 3> t = hit_tangent_.transpose();
  Eigen::Map<Eigen::Vector4d> c(values);
  c.head<2>() = t * (chain.headPosition(q) - task.position_m);  // eq. (3.1)
  c.tail<2>() = t * (jacobian * qd - task.velocity_mps);         // eq. (5.6)
  if (jacobian_per_Nm == nullptr) return;
  Eigen::Map<Eigen::Matrix<double, 4, Eigen::Dynamic, Eigen::RowMajor>> jac(jacobian_per_Nm, 4, cached_knots_.size());
  jac.topRows<2>() = (t * jacobian) * hit_sensitivity_.topRows<3>();
  jac.bottomRows<2>() = (t * chain.headVelocityJacobianWrtAngles(q, qd)) * hit_sensitivity_.topRows<3>() +
                        (t * jacobian) * hit_sensitivity_.middleRows<3>(3);
}

double NloptSolver::objective(const State& x0, const Eigen::VectorXd& knots_Nm, Eigen::VectorXd* gradient) {
  if (knots_Nm.size() != cached_knots_.size() || cached_knots_.size() == 0) {
    throw std::invalid_argument("NloptSolver::objective: need 3 × knotCount() knots, after setup()");
  }
  if (!evaluate(x0, knots_Nm.data())) return std::numeric_limits<double>::quiet_NaN();
  if (gradient != nullptr) {
    gradient->resize(knots_Nm.size());
    objectiveGradient(gradient->data());
  }
  return objective_value_;
}

Eigen::VectorXd NloptSolver::jointLimitConstraints(const State& x0, const Eigen::VectorXd& knots_Nm,
                                                   Eigen::MatrixXd* jacobian) {
  if (knots_Nm.size() != cached_knots_.size() || cached_knots_.size() == 0) {
    throw std::invalid_argument("NloptSolver::jointLimitConstraints: need 3 × knotCount() knots, after setup()");
  }
  const auto m = static_cast<Eigen::Index>(groups_.size());
  Eigen::VectorXd values = Eigen::VectorXd::Constant(m, std::numeric_limits<double>::quiet_NaN());
  if (!evaluate(x0, knots_Nm.data())) return values;
  RowMajorMatrix jac(jacobian != nullptr ? m : 0, knots_Nm.size());
  jointValues(values.data(), jacobian != nullptr ? jac.data() : nullptr);
  if (jacobian != nullptr) *jacobian = jac;
  return values;
}

Eigen::VectorXd NloptSolver::hitConstraints(const State& x0, const Eigen::VectorXd& knots_Nm, Eigen::MatrixXd* jacobian) {
  if (knots_Nm.size() != cached_knots_.size() || cached_knots_.size() == 0) {
    throw std::invalid_argument("NloptSolver::hitConstraints: need 3 × knotCount() knots, after setup()");
  }
  if (!hit_constraints_) return {};
  Eigen::VectorXd values = Eigen::VectorXd::Constant(4, std::numeric_limits<double>::quiet_NaN());
  if (!evaluate(x0, knots_Nm.data())) return values;
  RowMajorMatrix jac(jacobian != nullptr ? 4 : 0, knots_Nm.size());
  hitValues(values.data(), jacobian != nullptr ? jac.data() : nullptr);
  if (jacobian != nullptr) *jacobian = jac;
  return values;
}

void NloptSolver::startingKnots(const State& x0, const WarmStart& warm_start, Eigen::VectorXd& knots_Nm) {
  // The policy rolled out from the new x0 (beyond its end it holds its last gain, as TLOC does),
  // else the warm-start solver, else zero knots; inputs_ and states_ serve as scratch. A policy
  // whose rollout fails goes straight to zero knots.
  const StartingGuess guess = warm_start_.start(x0, warm_start, AfterFailedPolicy::kZeroTorque, states_, inputs_);
  values_valid_ = false;
  switch (guess.source) {
    case WarmStartSource::kPolicy:
      knots_Nm = fitKnots(inputs_);
      report_.warm_start = "the warm-start policy";
      break;
    case WarmStartSource::kSolver:
      knots_Nm = fitKnots(inputs_);
      report_.warm_start = warm_start_.solverName();
      break;
    case WarmStartSource::kZeroTorque:
      knots_Nm.setZero();
      report_.warm_start = "zero knots";
      if (guess.policy_rollout_failed) {
        report_.warm_start = "zero knots (the warm-start policy's rollout was not finite)";
      } else if (guess.solver_result != nullptr) {
        const SolveResult& failed = *guess.solver_result;
        report_.warm_start = "zero knots (" + warm_start_.solverName() + " failed: " + toString(failed.status) +
                             (failed.message.empty() ? "" : ", " + failed.message) + ")";
      }
      break;
  }
  // NLopt needs a start inside the bounds: a least-squares knot can overshoot τ_lim next to a
  // sharp change of the inputs, and the thesis' four TLOC steps can exceed τ_lim themselves.
  knots_Nm = knots_Nm.cwiseMax(-torque_limit_Nm_).cwiseMin(torque_limit_Nm_);
}

struct NloptSolver::NloptRun {
  bool ran = false;                        // NLopt ran (else the starting knots stand)
  nlopt::result outcome = nlopt::FAILURE;
  std::string failure;                     // why NLopt failed, empty if it did not
};

NloptSolver::NloptRun NloptSolver::runNlopt(std::vector<double>& y, double scale, double remaining_s,
                                           double relative_tolerance, SolveResult& result) {
  NloptRun run;
  NloptCallbacks callbacks;
  callbacks.solver = this;
  callbacks.scale = scale;
  cost_log_ = &result.cost_per_iteration;
  try {
    nlopt::opt opt(settings_.algorithm == NloptAlgorithm::kMma ? nlopt::LD_MMA : nlopt::LD_SLSQP,
                   static_cast<unsigned>(y.size()));
    opt.set_lower_bounds(-1.0);  // |z| ≤ τ_lim, so |u_n| ≤ τ_lim at every sample
    opt.set_upper_bounds(1.0);
    opt.set_min_objective(&NloptCallbacks::objective, &callbacks);
    if (!groups_.empty()) {
      std::vector<double> tolerance(groups_.size());
      for (std::size_t j = 0; j < groups_.size(); ++j) {
        tolerance[j] = settings_.joint_limit_tolerance_rad / joint_half_range_rad_(groups_[j].joint);
      }
      opt.add_inequality_mconstraint(&NloptCallbacks::joints, &callbacks, tolerance);
    }
    if (hit_constraints_) {
      const double p = settings_.hit_position_tolerance_m, v = settings_.hit_velocity_tolerance_mps;
      opt.add_equality_mconstraint(&NloptCallbacks::hit, &callbacks, {p, p, v, v});
    }
    opt.set_ftol_rel(relative_tolerance);
    opt.set_maxeval(std::max(1, settings_.max_evaluations - report_.evaluations));
    if (remaining_s > 0.0) opt.set_maxtime(remaining_s);
    double minimum = 0.0;
    run.ran = true;
    run.outcome = opt.optimize(y, minimum);
    report_.nlopt_result = resultName(run.outcome);
  } catch (const nlopt::roundoff_limited&) {
    report_.nlopt_result = "NLOPT_ROUNDOFF_LIMITED";
    run.failure = "NLopt stopped, roundoff-limited (SLSQP: a singular least-squares subproblem or no descent along "
                  "the search direction)";
  } catch (const nlopt::forced_stop&) {
    report_.nlopt_result = "NLOPT_FORCED_STOP";
    run.failure = "NLopt was stopped (an evaluation raised an exception)";
  } catch (const std::bad_alloc&) {
    report_.nlopt_result = "NLOPT_OUT_OF_MEMORY";
    run.failure = "NLopt ran out of memory";
  } catch (const std::invalid_argument& e) {
    report_.nlopt_result = "NLOPT_INVALID_ARGS";
    run.failure = std::string("NLopt rejected the problem: ") + e.what();
  } catch (const std::exception& e) {
    report_.nlopt_result = "NLOPT_FAILURE";
    // NLopt's SLSQP reports incompatible linearised constraints and the LSQ subproblem's
    // iteration limit as one generic failure.
    run.failure = std::string("NLopt failed (SLSQP: incompatible linearised constraints or the QP's iteration "
                              "limit): ") + e.what();
  }
  cost_log_ = nullptr;
  report_.evaluations += callbacks.evaluations;
  report_.gradient_evaluations += callbacks.gradient_evaluations;
  result.iterations = report_.evaluations;
  return run;
}

// SLSQP's tolerance test looks at the objective's change only, so it can stop short of the hit
// equalities or the joint range (e.g. on Table 5.1 with nlopt-hit: 9 evaluations, 0.57 mm off).
// Such an answer is restarted from where it stopped, with a fresh quasi-Newton matrix and a
// hundredfold tighter tolerance, at most twice and within the evaluation and time budgets.
NloptSolver::NloptRun NloptSolver::runNloptUntilFeasible(const State& x0, std::vector<double>& y, double scale,
                                                        const std::function<double()>& remaining_s,
                                                        SolveResult& result) {
  constexpr int kInfeasibleRestarts = 2;
  double tolerance = settings_.relative_tolerance;
  NloptRun run = runNlopt(y, scale, remaining_s(), tolerance, result);
  for (int restart = 0; restart < kInfeasibleRestarts; ++restart) {
    const bool at_tolerance = run.failure.empty() && (run.outcome == nlopt::FTOL_REACHED || run.outcome == nlopt::XTOL_REACHED);
    const bool budget_left = report_.evaluations < settings_.max_evaluations &&
                             (settings_.deadline_s <= 0.0 || remaining_s() > 0.0);
    if (!at_tolerance || !budget_left) break;
    const Eigen::VectorXd knots = knotsOf(y);
    if (!evaluate(x0, knots.data())) break;
    measureHit();
    if (infeasibility().empty()) break;
    tolerance *= 1e-2;
    ++report_.infeasible_restarts;
    run = runNlopt(y, scale, remaining_s(), tolerance, result);
  }
  return run;
}

Eigen::VectorXd NloptSolver::knotsOf(const std::vector<double>& y) const {
  Eigen::VectorXd knots(static_cast<Eigen::Index>(y.size()));
  for (std::size_t i = 0; i < y.size(); ++i) knots(static_cast<Eigen::Index>(i)) = torque_limit_Nm_ * std::clamp(y[i], -1.0, 1.0);
  return knots;
}

void NloptSolver::measureHit() {
  if (hit_step_ < 0) return;
  const problems::HitTask& task = *problem().task();
  const State& x = states_[static_cast<std::size_t>(hit_step_)];
  const auto& chain = problem().dynamics().model().chain();
  report_.hit_position_error_m = chain.headPosition(x.head<3>()) - task.position_m;
  report_.hit_velocity_error_mps = chain.headJacobian(x.head<3>()) * x.segment<3>(3) - task.velocity_mps;
}

std::string NloptSolver::infeasibility() const {
  double joint_violation_rad = 0.0, torque_violation_Nm = 0.0;
  measureViolations(problem().hardConstraints(), states_, inputs_, joint_violation_rad, torque_violation_Nm);
  std::string violation;
  if (joint_violation_rad > settings_.joint_limit_tolerance_rad) {
    violation = "the joint limits are exceeded by " + number(joint_violation_rad) + " rad (tolerance " +
                number(settings_.joint_limit_tolerance_rad) + " rad)";
  }
  if (hit_constraints_) {
    // Against what the equalities demand: the tangential parts (see doSetup).
    const double p = (hit_tangent_.transpose() * report_.hit_position_error_m).cwiseAbs().maxCoeff();
    const double v = (hit_tangent_.transpose() * report_.hit_velocity_error_mps).cwiseAbs().maxCoeff();
    if (p > settings_.hit_position_tolerance_m || v > settings_.hit_velocity_tolerance_mps) {
      violation += std::string(violation.empty() ? "" : "; ") + "the hit misses by " + number(p) + " m, " + number(v) +
                   " m/s (tolerances " + number(settings_.hit_position_tolerance_m) + " m, " +
                   number(settings_.hit_velocity_tolerance_mps) + " m/s)";
    }
  }
  return violation;
}

void NloptSolver::judgeAnswer(const NloptRun& run, SolveResult& result) {
  if (!run.failure.empty()) {
    result.status = SolveStatus::kNumericalFailure;
    result.message = run.failure;
    return;
  }
  switch (run.outcome) {
    case nlopt::SUCCESS:
    case nlopt::STOPVAL_REACHED:
    case nlopt::FTOL_REACHED:
    case nlopt::XTOL_REACHED: result.status = SolveStatus::kConverged; break;
    case nlopt::MAXEVAL_REACHED: result.status = SolveStatus::kMaxIterations; break;
    case nlopt::MAXTIME_REACHED: result.status = SolveStatus::kDeadline; break;
    default:
      result.status = SolveStatus::kNumericalFailure;
      result.message = std::string("NLopt returned ") + resultName(run.outcome);
      return;
  }

  // NLopt's feasibility is its own (the smooth max, the tolerances, and SLSQP can stop at an
  // infeasible point): measure the answer at every sample.
  const std::string violation = infeasibility();
  if (violation.empty()) return;
  if (result.status == SolveStatus::kConverged) {
    result.status = SolveStatus::kInfeasible;
    result.message = std::string(resultName(run.outcome)) + " at an infeasible point: " + violation;
    return;
  }
  result.message = violation;  // the budget ended before feasibility: usable, but say so
}

void NloptSolver::doSolve(const State& x0, const WarmStart& warm_start, SolveResult& result) {
  const auto start = std::chrono::steady_clock::now();
  const auto elapsed_s = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
  report_ = NloptReport{};
  values_valid_ = false;
  result.states.clear();  // a failure before the answer must not leave the last solve's trajectory
  result.inputs.clear();

  startingKnots(x0, warm_start, start_knots_);
  report_.warm_start_time_s = elapsed_s();
  if (!evaluate(x0, start_knots_.data())) {
    result.status = SolveStatus::kNumericalFailure;
    result.message = "the rollout of the starting knots (" + report_.warm_start + ") is not finite";
    return;
  }
  report_.start_objective = objective_value_;
  report_.start_cost = full_cost_;

  const auto variables = static_cast<unsigned>(start_knots_.size());
  std::vector<double> y(variables);
  for (unsigned i = 0; i < variables; ++i) y[i] = start_knots_(i) / torque_limit_Nm_;

  // Scaled so NLopt starts at objective 1: the hit weight makes the raw value span 10⁰…10⁷
  // between a converged warm start and zero knots, and SLSQP's first quasi-Newton step (the
  // identity as Hessian) and its line search work best on an O(1) objective. The floor of 1 (a
  // cost of order one per horizon) keeps a start at zero cost (hit as constraint, zero knots
  // from rest) from scaling the objective by 10¹², which makes SLSQP's subproblem fail.
  const double scale = 1.0 / std::max(objective_value_, 1.0);
  NloptRun run;
  const auto remaining_s = [&] { return settings_.deadline_s > 0.0 ? settings_.deadline_s - elapsed_s() : 0.0; };
  if (settings_.deadline_s > 0.0 && remaining_s() <= 0.0) {
    run.outcome = nlopt::MAXTIME_REACHED;  // the warm start used the whole budget: its answer stands
    report_.nlopt_result = "not run (the warm start used the deadline)";
  } else {
    run = runNloptUntilFeasible(x0, y, scale, remaining_s, result);
  }

  // The answer: NLopt leaves its best point in y, also when it throws (nlopt_optimize writes
  // into the vector before the C++ wrapper raises).
  const Eigen::VectorXd knots = run.ran ? knotsOf(y) : start_knots_;
  const bool finite = evaluate(x0, knots.data());
  result.states = states_;
  result.inputs = inputs_;
  report_.final_objective = objective_value_;
  if (!finite) {
    result.status = SolveStatus::kNumericalFailure;
    result.message = run.failure.empty() ? "the rollout of NLopt's answer is not finite" : run.failure;
    return;
  }
  measureHit();
  // The full thesis cost (barriers included, the command damping referenced to the answer itself
  // and so zero), so that costs compare across solvers; NLopt minimised the smooth part.
  answer_data_.setCommandReference(inputs_);
  result.cost = problem().totalCost(states_, inputs_, answer_data_);

  judgeAnswer(run, result);
  if (!hasPolicy(result.status)) return;
  // The feedback policy by the shared TVLQR step about the answer.
  std::string tvlqr_failure;
  if (!tvlqrPolicy(problem(), states_, inputs_, result.policy, &tvlqr_failure)) {
    result.status = SolveStatus::kNumericalFailure;
    result.message = "TVLQR about NLopt's answer failed: " + tvlqr_failure;
  }
}

}  // namespace doggy::solvers
