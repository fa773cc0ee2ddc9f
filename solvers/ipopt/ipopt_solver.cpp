// The Ipopt solver: MultipleShootingNlp behind Ipopt's TNLP interface, the warm start, the
// deadline, the status mapping and the TVLQR policy about the answer (see ipopt.hpp).
#include "doggy/solvers/ipopt.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <mutex>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <utility>

#include <IpIpoptApplication.hpp>
#include <IpIpoptData.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTimingStatistics.hpp>
#include <IpTNLP.hpp>

#include "doggy/solvers/rollout.hpp"
#include "doggy/solvers/tvlqr.hpp"
#include "doggy/solvers/warm_start.hpp"

namespace doggy::solvers {
namespace {

// MUMPS, the linear solver of Debian's Ipopt 3.11, is not thread-safe and Ipopt 3.11 does not
// guard it (coin-or/Ipopt#733: only 3.14 tries to): solves in parallel threads crash. One solve
// at a time per process, whoever calls.
std::mutex& mumpsMutex() {
  static std::mutex mutex;
  return mutex;
}

using Clock = std::chrono::steady_clock;

double secondsBetween(Clock::time_point from, Clock::time_point to) {
  return std::chrono::duration<double>(to - from).count();
}

// Adds the wall time of its scope to `total_s` (the profile of IpoptReport).
class ScopedTimer {
 public:
  explicit ScopedTimer(double& total_s) : total_s_(total_s), start_(Clock::now()) {}
  ~ScopedTimer() { total_s_ += secondsBetween(start_, Clock::now()); }
  ScopedTimer(const ScopedTimer&) = delete;
  ScopedTimer& operator=(const ScopedTimer&) = delete;

 private:
  double& total_s_;
  Clock::time_point start_;
};

// The linear solver's share of Ipopt's own timing statistics (wall clock): the augmented
// system's solves, which in Debian's Ipopt 3.11 hold MUMPS' analysis, factorisation and back
// solves (its LinearSystemFactorization timer stays at zero for MUMPS).
double linearSolverTime_s(const Ipopt::IpoptData* ip_data) {
  if (ip_data == nullptr) return 0.0;
  // Ipopt 3.11 offers TimingStats() non-const only; it is only read here.
  return const_cast<Ipopt::IpoptData*>(ip_data)->TimingStats().StdAugSystemSolverMultiSolve().TotalWallclockTime();
}

const char* returnStatusName(Ipopt::ApplicationReturnStatus status) {
  switch (status) {
    case Ipopt::Solve_Succeeded: return "Solve_Succeeded";
    case Ipopt::Solved_To_Acceptable_Level: return "Solved_To_Acceptable_Level";
    case Ipopt::Infeasible_Problem_Detected: return "Infeasible_Problem_Detected";
    case Ipopt::Search_Direction_Becomes_Too_Small: return "Search_Direction_Becomes_Too_Small";
    case Ipopt::Diverging_Iterates: return "Diverging_Iterates";
    case Ipopt::User_Requested_Stop: return "User_Requested_Stop";
    case Ipopt::Feasible_Point_Found: return "Feasible_Point_Found";
    case Ipopt::Maximum_Iterations_Exceeded: return "Maximum_Iterations_Exceeded";
    case Ipopt::Restoration_Failed: return "Restoration_Failed";
    case Ipopt::Error_In_Step_Computation: return "Error_In_Step_Computation";
    case Ipopt::Maximum_CpuTime_Exceeded: return "Maximum_CpuTime_Exceeded";
    case Ipopt::Not_Enough_Degrees_Of_Freedom: return "Not_Enough_Degrees_Of_Freedom";
    case Ipopt::Invalid_Problem_Definition: return "Invalid_Problem_Definition";
    case Ipopt::Invalid_Option: return "Invalid_Option";
    case Ipopt::Invalid_Number_Detected: return "Invalid_Number_Detected";
    case Ipopt::Unrecoverable_Exception: return "Unrecoverable_Exception";
    case Ipopt::NonIpopt_Exception_Thrown: return "NonIpopt_Exception_Thrown";
    case Ipopt::Insufficient_Memory: return "Insufficient_Memory";
    case Ipopt::Internal_Error: return "Internal_Error";
  }
  return "unknown Ipopt status";
}

// Ipopt's TNLP over the transcription. Ipopt passes new_x = true whenever the point differs from
// the one of the previous evaluation call, so setPoint (which clears the caches) runs once per
// point and F and its Jacobians are evaluated once per point.
class ShootingTnlp final : public Ipopt::TNLP {
 public:
  ShootingTnlp(MultipleShootingNlp& nlp, const IpoptSettings& settings) : nlp_(nlp), settings_(settings) {}

  /// Per solve: the starting point z, and when Ipopt must stop (nullopt: never). `reserve_s` is
  /// the time to keep after the last iteration for the policy.
  void prepare(const std::vector<double>* start, std::optional<Clock::time_point> deadline, double reserve_s) {
    start_ = start;
    deadline_ = deadline;
    reserve_s_ = reserve_s;
    objective_per_iteration_.clear();
    stopped_for_deadline_ = false;
    exact_next_ = false;
    last_mode_ = ShootingHessian::kGaussNewton;
    have_solution_ = false;
    last_callback_ = Clock::now();
    profile_ = Profile{};
    nlp_.resetCurvatureTime();
  }
  /// Where the time of the last solve went (IpoptReport's fields of the same names).
  struct Profile {
    double evaluation_time_s = 0.0;
    double hessian_time_s = 0.0;  // all of eval_h, the curvature included
    double linear_solver_time_s = 0.0;
    int curvature_evaluations = 0;
  };
  const Profile& profile() const { return profile_; }
  const std::vector<double>& solution() const { return solution_; }
  bool haveSolution() const { return have_solution_; }
  const std::vector<double>& objectivePerIteration() const { return objective_per_iteration_; }
  bool stoppedForDeadline() const { return stopped_for_deadline_; }

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac_g, Ipopt::Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    n = nlp_.variableCount();
    m = nlp_.constraintCount();
    nnz_jac_g = nlp_.jacobianNonZeros();
    nnz_h_lag = settings_.hessian == IpoptHessian::kLimitedMemory ? 0 : nlp_.hessianNonZeros();
    index_style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Ipopt::Index /*n*/, Ipopt::Number* x_l, Ipopt::Number* x_u, Ipopt::Index /*m*/,
                       Ipopt::Number* g_l, Ipopt::Number* g_u) override {
    nlp_.variableBounds(x_l, x_u, kInfinity);
    nlp_.constraintBounds(g_l, g_u);
    return true;
  }

  bool get_starting_point(Ipopt::Index n, bool init_x, Ipopt::Number* x, bool init_z, Ipopt::Number* /*z_L*/,
                          Ipopt::Number* /*z_U*/, Ipopt::Index /*m*/, bool init_lambda,
                          Ipopt::Number* /*lambda*/) override {
    // Only the primal point is known (warm_start_init_point stays "no").
    if (init_z || init_lambda || !init_x || start_ == nullptr) return false;
    std::copy(start_->begin(), start_->begin() + n, x);
    return true;
  }

  bool eval_f(Ipopt::Index /*n*/, const Ipopt::Number* x, bool new_x, Ipopt::Number& obj_value) override {
    const ScopedTimer timer(profile_.evaluation_time_s);
    if (new_x) nlp_.setPoint(x);
    obj_value = nlp_.objective();
    return std::isfinite(obj_value);
  }

  bool eval_grad_f(Ipopt::Index /*n*/, const Ipopt::Number* x, bool new_x, Ipopt::Number* grad_f) override {
    const ScopedTimer timer(profile_.evaluation_time_s);
    if (new_x) nlp_.setPoint(x);
    return nlp_.objectiveGradient(grad_f);
  }

  bool eval_g(Ipopt::Index /*n*/, const Ipopt::Number* x, bool new_x, Ipopt::Index /*m*/,
              Ipopt::Number* g) override {
    const ScopedTimer timer(profile_.evaluation_time_s);
    if (new_x) nlp_.setPoint(x);
    return nlp_.constraints(g);
  }

  bool eval_jac_g(Ipopt::Index /*n*/, const Ipopt::Number* x, bool new_x, Ipopt::Index /*m*/,
                  Ipopt::Index /*nele_jac*/, Ipopt::Index* i_row, Ipopt::Index* j_col,
                  Ipopt::Number* values) override {
    if (values == nullptr) {
      nlp_.jacobianStructure(i_row, j_col);
      return true;
    }
    const ScopedTimer timer(profile_.evaluation_time_s);
    if (new_x) nlp_.setPoint(x);
    return nlp_.jacobianValues(values);
  }

  bool eval_h(Ipopt::Index /*n*/, const Ipopt::Number* x, bool new_x, Ipopt::Number obj_factor,
              Ipopt::Index /*m*/, const Ipopt::Number* lambda, bool /*new_lambda*/, Ipopt::Index /*nele_hess*/,
              Ipopt::Index* i_row, Ipopt::Index* j_col, Ipopt::Number* values) override {
    if (settings_.hessian == IpoptHessian::kLimitedMemory) return false;
    if (values == nullptr) {
      nlp_.hessianStructure(i_row, j_col);
      return true;
    }
    const ScopedTimer timer(profile_.hessian_time_s);
    if (new_x) nlp_.setPoint(x);
    const ShootingHessian mode = nextHessian();
    last_mode_ = mode;
    if (mode != ShootingHessian::kGaussNewton) ++profile_.curvature_evaluations;
    return nlp_.hessianValues(mode, obj_factor, lambda, values);
  }

  void finalize_solution(Ipopt::SolverReturn /*status*/, Ipopt::Index n, const Ipopt::Number* x,
                         const Ipopt::Number* /*z_L*/, const Ipopt::Number* /*z_U*/, Ipopt::Index /*m*/,
                         const Ipopt::Number* /*g*/, const Ipopt::Number* /*lambda*/, Ipopt::Number /*obj_value*/,
                         const Ipopt::IpoptData* ip_data, Ipopt::IpoptCalculatedQuantities* /*ip_cq*/) override {
    profile_.linear_solver_time_s = linearSolverTime_s(ip_data);
    solution_.assign(x, x + n);
    have_solution_ = true;
  }

  bool intermediate_callback(Ipopt::AlgorithmMode /*mode*/, Ipopt::Index iter, Ipopt::Number obj_value,
                             Ipopt::Number inf_pr, Ipopt::Number /*inf_du*/, Ipopt::Number /*mu*/,
                             Ipopt::Number /*d_norm*/, Ipopt::Number regularization_size,
                             Ipopt::Number /*alpha_du*/, Ipopt::Number /*alpha_pr*/, Ipopt::Index /*ls_trials*/,
                             const Ipopt::IpoptData* /*ip_data*/,
                             Ipopt::IpoptCalculatedQuantities* /*ip_cq*/) override {
    // Iteration 0 is the starting point; SolveResult keeps the objective after each iteration.
    if (iter > 0) objective_per_iteration_.push_back(obj_value);
    // The adaptive Hessian takes the exact (unconvexified) curvature for the next step once the
    // iterate is nearly feasible, unless Ipopt had to correct the inertia of the last exact one
    // (regularization_size is the δ_w added to the Hessian for the step that led here).
    exact_next_ = inf_pr <= settings_.exact_hessian_violation &&
                  !(last_mode_ == ShootingHessian::kFiniteDifference && regularization_size > 0.0);
    const Clock::time_point now = Clock::now();
    const double iteration_s = secondsBetween(last_callback_, now);
    last_callback_ = now;
    // Debian's Ipopt 3.11 has no wall-time limit: stop when one more iteration (as long as the
    // last) and the policy would not fit before the deadline.
    if (deadline_ && secondsBetween(now, *deadline_) < iteration_s + reserve_s_) {
      stopped_for_deadline_ = true;
      return false;
    }
    return true;
  }

 private:
  static constexpr double kInfinity = 1e20;  // beyond Ipopt's nlp_{lower,upper}_bound_inf (1e19)

  // The Hessian for the step from the current iterate (IpoptHessian).
  ShootingHessian nextHessian() const {
    // The step from iterate k follows the callback of iteration k: k iterations are done.
    const int done = static_cast<int>(objective_per_iteration_.size());
    if (done < settings_.gauss_newton_iterations) return ShootingHessian::kGaussNewton;
    switch (settings_.hessian) {
      case IpoptHessian::kFiniteDifference: return ShootingHessian::kFiniteDifference;
      case IpoptHessian::kConvexifiedFiniteDifference: return ShootingHessian::kConvexifiedFiniteDifference;
      case IpoptHessian::kAdaptiveFiniteDifference:
        return exact_next_ ? ShootingHessian::kFiniteDifference : ShootingHessian::kConvexifiedFiniteDifference;
      case IpoptHessian::kGaussNewton:
      case IpoptHessian::kLimitedMemory: break;
    }
    return ShootingHessian::kGaussNewton;
  }

  MultipleShootingNlp& nlp_;
  const IpoptSettings& settings_;
  bool exact_next_ = false;
  ShootingHessian last_mode_ = ShootingHessian::kGaussNewton;
  const std::vector<double>* start_ = nullptr;
  std::optional<Clock::time_point> deadline_;
  double reserve_s_ = 0.0;
  Clock::time_point last_callback_;
  std::vector<double> objective_per_iteration_;
  std::vector<double> solution_;
  bool have_solution_ = false;
  bool stopped_for_deadline_ = false;
  Profile profile_;
};

}  // namespace

const char* toString(IpoptHessian hessian) {
  switch (hessian) {
    case IpoptHessian::kGaussNewton: return "gauss-newton";
    case IpoptHessian::kFiniteDifference: return "finite-difference";
    case IpoptHessian::kConvexifiedFiniteDifference: return "convexified-finite-difference";
    case IpoptHessian::kAdaptiveFiniteDifference: return "adaptive-finite-difference";
    case IpoptHessian::kLimitedMemory: return "limited-memory";
  }
  return "unknown";
}

struct IpoptSolver::Impl {
  explicit Impl(const WarmStartSettings& warm_start_settings) : warm_start(warm_start_settings) {}

  std::unique_ptr<MultipleShootingNlp> nlp;
  Ipopt::SmartPtr<ShootingTnlp> tnlp;
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app;
  WarmStartChain warm_start;
  std::vector<double> start;          // z of the starting point
  std::vector<State> states, iterate_states;
  std::vector<Input> inputs, iterate_inputs;
  double policy_time_estimate_s = 0.0;  // reserve for the deadline (the last measured TVLQR step)
  problems::ProblemData answer_data;    // the command damping referenced to the answer (zero)
};

IpoptSolver::IpoptSolver(IpoptSettings settings) : settings_(std::move(settings)) {
  if (settings_.max_iterations < 1) throw std::invalid_argument("IpoptSolver: max_iterations must be at least 1");
  if (!(settings_.tolerance > 0.0) || !(settings_.constraint_tolerance > 0.0) ||
      !std::isfinite(settings_.tolerance) || !std::isfinite(settings_.constraint_tolerance)) {
    throw std::invalid_argument("IpoptSolver: the tolerances must be positive and finite");
  }
  if (!(settings_.exact_hessian_violation >= 0.0)) {
    throw std::invalid_argument("IpoptSolver: exact_hessian_violation must not be negative");
  }
  if (settings_.gauss_newton_iterations < 0) {
    throw std::invalid_argument("IpoptSolver: gauss_newton_iterations must not be negative");
  }
  if (!(settings_.deadline_s >= 0.0) || !std::isfinite(settings_.deadline_s)) {
    throw std::invalid_argument("IpoptSolver: deadline_s must be finite and non-negative (0 = none)");
  }
  if (settings_.warm_start.solver.starts_with("ipopt")) {
    throw std::invalid_argument("IpoptSolver: the warm-start solver must not be Ipopt itself");
  }
  impl_ = std::make_unique<Impl>(settings_.warm_start);
}

IpoptSolver::~IpoptSolver() = default;

std::string_view IpoptSolver::name() const { return settings_.hit_as_equality ? "ipopt-hit" : "ipopt"; }

namespace {

// The Ipopt application with the solver's options; throws std::invalid_argument if Ipopt rejects
// one of settings.ipopt_options.
Ipopt::SmartPtr<Ipopt::IpoptApplication> makeIpoptApplication(const IpoptSettings& settings) {
  // No console journal at all: Ipopt stays silent whatever the options say.
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = new Ipopt::IpoptApplication(/*create_console_out=*/false);
  Ipopt::OptionsList& options = *app->Options();
  options.SetIntegerValue("print_level", 0);
  options.SetStringValue("sb", "yes");
  options.SetIntegerValue("max_iter", settings.max_iterations);
  options.SetNumericValue("tol", settings.tolerance);
  options.SetNumericValue("constr_viol_tol", settings.constraint_tolerance);
  // Ipopt's acceptable level would otherwise stop with defects up to 1e-2.
  options.SetNumericValue("acceptable_constr_viol_tol", settings.constraint_tolerance);
  options.SetStringValue("hessian_approximation",
                         settings.hessian == IpoptHessian::kLimitedMemory ? "limited-memory" : "exact");
  // The adaptive barrier update: fewer iterations from a warm start (docs/solvers.md, "The Ipopt
  // Hessian, measured"); its default quality-function oracle, not probing (docs/performance.md,
  // "Ipopt, profiled").
  options.SetStringValue("mu_strategy", "adaptive");
  // The starting point is a warm start: keep it close rather than 1 % of the range inside.
  options.SetNumericValue("bound_push", 1e-6);
  options.SetNumericValue("bound_frac", 1e-6);
  if (!settings.ipopt_options.empty()) {
    std::istringstream extra(settings.ipopt_options);
    bool accepted = false;
    std::string why;
    try {
      accepted = options.ReadFromStream(*app->Jnlst(), extra);
    } catch (const Ipopt::IpoptException& error) {  // an unknown option name
      why = ": " + error.Message();
    }
    if (!accepted) {
      throw std::invalid_argument("IpoptSolver: Ipopt rejected ipopt_options '" + settings.ipopt_options + "'" + why);
    }
  }
  // An empty stream instead of Initialize()'s default, which would read ./ipopt.opt.
  std::istringstream no_options_file;
  if (app->Initialize(no_options_file) != Ipopt::Solve_Succeeded) {
    throw std::runtime_error("IpoptSolver: Ipopt failed to initialise");
  }
  return app;
}

}  // namespace

void IpoptSolver::doSetup(const problems::BattingProblem& problem) {
  Impl& d = *impl_;
  d.nlp = std::make_unique<MultipleShootingNlp>(problem, settings_.hit_as_equality);
  d.start.assign(static_cast<std::size_t>(d.nlp->variableCount()), 0.0);
  d.answer_data = problem.makeData();
  d.tnlp = new ShootingTnlp(*d.nlp, settings_);
  d.app = makeIpoptApplication(settings_);
  d.warm_start.setup(problem);

  // The deadline keeps back the time of the TVLQR step; measure it once on the rest trajectory.
  const Clock::time_point start = Clock::now();
  AffinePolicy policy;
  if (rollOutZeroTorque(problem, State::Zero(), d.states, d.inputs)) {
    tvlqrPolicy(problem, d.states, d.inputs, policy);
  }
  d.policy_time_estimate_s = secondsBetween(start, Clock::now());
}

namespace {

// Ipopt's return status as a SolveStatus, with a message for the non-success ones.
SolveStatus solveStatusOf(Ipopt::ApplicationReturnStatus status, bool stopped_for_deadline, std::string& message) {
  switch (status) {
    case Ipopt::Solve_Succeeded: return SolveStatus::kConverged;
    case Ipopt::Solved_To_Acceptable_Level:
      message = "Ipopt: Solved_To_Acceptable_Level";
      return SolveStatus::kConverged;
    case Ipopt::Maximum_Iterations_Exceeded: return SolveStatus::kMaxIterations;
    case Ipopt::Infeasible_Problem_Detected:
      message = "Ipopt: Infeasible_Problem_Detected (converged to a point of local infeasibility)";
      return SolveStatus::kInfeasible;
    case Ipopt::User_Requested_Stop:
      if (stopped_for_deadline) return SolveStatus::kDeadline;
      [[fallthrough]];
    default:
      message = std::string("Ipopt: ") + returnStatusName(status);
      return SolveStatus::kNumericalFailure;
  }
}

}  // namespace

bool IpoptSolver::startingPoint(const State& x0, const WarmStart& warm_start, SolveResult& result) {
  Impl& d = *impl_;
  // The policy's rollout, else the warm-start solver's prediction, else zero torques.
  const StartingGuess guess = d.warm_start.start(x0, warm_start, AfterFailedPolicy::kTrySolver, d.states, d.inputs);
  if (!guess.finite) {
    result.status = SolveStatus::kNumericalFailure;
    result.message = "the zero-torque rollout from x0 is not finite";
    return false;
  }
  switch (guess.source) {
    case WarmStartSource::kPolicy: report_.warm_start = "policy"; break;
    case WarmStartSource::kSolver: report_.warm_start = d.warm_start.solverName(); break;
    case WarmStartSource::kZeroTorque: report_.warm_start = "zero torques"; break;
  }
  d.nlp->setInitialState(x0);
  d.nlp->pack(d.states, d.inputs, d.start.data());
  return true;
}

void IpoptSolver::runIpopt(std::optional<std::chrono::steady_clock::time_point> deadline, SolveResult& result) {
  Impl& d = *impl_;
  // Twice the TVLQR time: a policy about an infeasible iterate is recomputed about its rollout.
  d.tnlp->prepare(&d.start, deadline, 2.0 * d.policy_time_estimate_s);
  std::unique_lock<std::mutex> mumps_lock(mumpsMutex());
  const Ipopt::ApplicationReturnStatus status = d.app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(Ipopt::GetRawPtr(d.tnlp)));
  mumps_lock.unlock();
  report_.ipopt_status = static_cast<int>(status);
  report_.ipopt_status_name = returnStatusName(status);
  result.cost_per_iteration = d.tnlp->objectivePerIteration();
  result.iterations = static_cast<int>(result.cost_per_iteration.size());
  result.status = solveStatusOf(status, d.tnlp->stoppedForDeadline(), result.message);
  const ShootingTnlp::Profile& profile = d.tnlp->profile();
  report_.evaluation_time_s = profile.evaluation_time_s;
  report_.curvature_time_s = d.nlp->curvatureTime_s();
  report_.cost_hessian_time_s = profile.hessian_time_s - report_.curvature_time_s;
  report_.linear_solver_time_s = profile.linear_solver_time_s;
  report_.curvature_evaluations = profile.curvature_evaluations;
}

void IpoptSolver::measureAnswer(SolveResult& result) {
  Impl& d = *impl_;
  d.nlp->setPoint(d.tnlp->solution().data());
  report_.smooth_objective = d.nlp->objective();
  report_.max_dynamics_defect = d.nlp->maxDynamicsDefect();
  report_.hit_position_error_m = d.nlp->hitPositionError_m();
  report_.hit_velocity_error_mps = d.nlp->hitVelocityError_mps();
  d.nlp->unpack(d.tnlp->solution().data(), d.iterate_states, d.iterate_inputs);
  if (result.status == SolveStatus::kMaxIterations || result.status == SolveStatus::kDeadline) {
    char detail[160];
    std::snprintf(detail, sizeof detail, "Ipopt: %s after %d iterations, largest dynamics defect %.3g",
                  report_.ipopt_status_name.c_str(), result.iterations, report_.max_dynamics_defect);
    result.message = detail;
  }
  result.states = d.iterate_states;
  result.inputs = d.iterate_inputs;
}

void IpoptSolver::policyAboutAnswer(const State& x0, std::chrono::steady_clock::time_point ipopt_end,
                                    SolveResult& result) {
  Impl& d = *impl_;
  // TVLQR about the answer. Where the answer still has defects (Ipopt stopped early) a
  // prediction would not be a trajectory of F: the reported prediction is then the policy's
  // rollout from x0 and the gains are recomputed about it.
  std::string failure;
  bool ok = tvlqrPolicy(problem(), d.iterate_states, d.iterate_inputs, result.policy, &failure);
  d.policy_time_estimate_s = secondsBetween(ipopt_end, Clock::now());
  if (ok && report_.max_dynamics_defect > settings_.constraint_tolerance) {
    ok = rollOut(problem(), x0, result.policy, result.states, result.inputs);
    if (!ok) failure = "the policy's rollout from x0 is not finite";
    if (ok) ok = tvlqrPolicy(problem(), result.states, result.inputs, result.policy, &failure);
    if (!ok) {
      result.states = d.iterate_states;
      result.inputs = d.iterate_inputs;
    }
  }
  if (!ok) {
    result.status = SolveStatus::kNumericalFailure;
    result.message = "TVLQR about Ipopt's answer: " + failure;
  }
}

void IpoptSolver::doSolve(const State& x0, const WarmStart& warm_start, SolveResult& result) {
  Impl& d = *impl_;
  report_ = IpoptReport{};
  const Clock::time_point solve_start = Clock::now();
  std::optional<Clock::time_point> deadline;
  if (settings_.deadline_s > 0.0) {
    deadline = solve_start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(settings_.deadline_s));
  }
  if (!startingPoint(x0, warm_start, result)) return;
  const Clock::time_point ipopt_start = Clock::now();
  report_.warm_start_time_s = secondsBetween(solve_start, ipopt_start);

  runIpopt(deadline, result);
  const Clock::time_point ipopt_end = Clock::now();
  report_.ipopt_time_s = secondsBetween(ipopt_start, ipopt_end);
  if (!d.tnlp->haveSolution()) {
    // Ipopt stopped before it had an iterate (an evaluation failed at the start or setup failed).
    if (hasPolicy(result.status)) result.status = SolveStatus::kNumericalFailure;
    if (result.message.empty()) result.message = std::string("Ipopt: ") + report_.ipopt_status_name;
    result.message += " (no iterate)";
    result.states = d.states;
    result.inputs = d.inputs;
    return;
  }

  measureAnswer(result);  // Ipopt's answer, measured on its own terms
  if (hasPolicy(result.status)) policyAboutAnswer(x0, ipopt_end, result);
  report_.policy_time_s = secondsBetween(ipopt_end, Clock::now());

  // The full thesis cost, as every solver reports it, so that costs compare across solvers. The
  // command damping is a property of an iteration, not of a trajectory: referenced to the
  // answer's own inputs it is zero.
  d.answer_data.setCommandReference(result.inputs);
  result.cost = problem().totalCost(result.states, result.inputs, d.answer_data);
}

}  // namespace doggy::solvers
