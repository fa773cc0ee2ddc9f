#include "bench_run.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <exception>
#include <memory>

#include "doggy/solvers/solver_registry.hpp"

#ifndef DOGGY_DEFAULT_TASK_SET_FILE
#error "DOGGY_DEFAULT_TASK_SET_FILE must name experiments/tasks/default.csv (experiments/CMakeLists.txt sets it)"
#endif

namespace doggy::experiments {
namespace {

template <typename Vector>
bool sameVectors(const std::vector<Vector>& a, const std::vector<Vector>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].size() != b[i].size() || !sameBits(a[i].data(), b[i].data(), static_cast<std::size_t>(a[i].size()))) {
      return false;
    }
  }
  return true;
}

nlohmann::ordered_json numberOrNull(double value) {
  return std::isfinite(value) ? nlohmann::ordered_json(value) : nlohmann::ordered_json(nullptr);
}

}  // namespace

double percentile(std::vector<double> values, double p) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(values.begin(), values.end());
  const double position = p * static_cast<double>(values.size() - 1);
  const auto lower = static_cast<std::size_t>(std::floor(position));
  const auto upper = static_cast<std::size_t>(std::ceil(position));
  return values[lower] + (values[upper] - values[lower]) * (position - static_cast<double>(lower));
}

bool sameBits(const double* a, const double* b, std::size_t count) {
  return std::memcmp(a, b, count * sizeof(double)) == 0;
}

bool sameSolution(const solvers::SolveResult& a, const solvers::SolveResult& b) {
  return a.status == b.status && a.iterations == b.iterations && sameBits(&a.cost, &b.cost, 1) &&
         sameVectors(a.states, b.states) && sameVectors(a.inputs, b.inputs) &&
         sameVectors(a.policy.u_ff, b.policy.u_ff) && sameVectors(a.policy.gain, b.policy.gain) &&
         sameVectors(a.policy.x_ref, b.policy.x_ref);
}

std::filesystem::path defaultTaskSetFile() { return DOGGY_DEFAULT_TASK_SET_FILE; }

bool runsOneAtATime(const std::string& solver) {
  const solvers::SolverEntry* row = solvers::findSolver(solver);
  return row != nullptr && !row->traits.reentrant;
}

namespace {

/// `repeats` solves from x0, each on a fresh problem and solver without warm start: the first
/// result and every solve time. Whether the repeats agree bit for bit goes into `identical`.
solvers::SolveResult solveRepeatedly(const robot::RobotParameters& model_parameters,
                                     const problems::BattingConfig& config, const ClosedLoopSettings& settings,
                                     const problems::TaskSetEntry& entry, int repeats, std::vector<double>& times_s,
                                     bool& identical) {
  const problems::InitialState x0 = entry.initial_state.value_or(problems::InitialState::Zero());
  std::optional<solvers::SolveResult> first;
  for (int r = 0; r < repeats; ++r) {
    problems::BattingProblem problem(model_parameters, config, entry.task);
    const std::unique_ptr<solvers::Solver> solver = solvers::makeSolver(settings.solver, settings.solver_overrides);
    solver->setup(problem);
    const solvers::SolveResult& solved = solver->solve(x0);
    times_s.push_back(solved.solve_time_s);
    if (!first) {
      first = solved;
    } else if (!sameSolution(*first, solved)) {
      identical = false;
    }
  }
  return std::move(*first);
}

void recordSolve(const solvers::SolveResult& first, const std::vector<double>& times_s, BenchRow& row) {
  row.status = solvers::toString(first.status);
  row.message = first.message;
  row.iterations = first.iterations;
  row.solve_time_s = percentile(times_s, 0.5);
  row.solve_time_min_s = *std::min_element(times_s.begin(), times_s.end());
  row.solve_time_max_s = *std::max_element(times_s.begin(), times_s.end());
  row.cost = first.cost;
  row.predicted_joint_violation_rad = first.max_joint_limit_violation_rad;
  row.predicted_torque_violation_Nm = first.max_torque_violation_Nm;
  row.policy_finite = solvers::hasPolicy(first.status) && first.policy.steps() > 0 && first.policy.allFinite();
}

void recordPlantRun(const ClosedLoopResult& loop, BenchRow& row) {
  row.plant_status = robot::toString(loop.plant_status);
  row.closed_loop_solves = static_cast<int>(loop.solves.size());
  row.closed_loop_failed_solves = loop.failed_solves;
  row.closed_loop_refused_policies = loop.refused_policies;
  row.closed_loop_hold_pose_entries = loop.hold_pose_entries;
  for (const ClosedLoopSolve& solve : loop.solves) row.closed_loop_solve_times_s.push_back(solve.solve_time_s);
  if (!loop.solves.empty()) {
    row.closed_loop_solve_time_p50_s = loop.solve_time_p50_s;
    row.closed_loop_solve_time_p99_s = loop.solve_time_p99_s;
  }
  row.closed_loop_missed_periods = loop.missed_periods;
  // The run's solve at t = 0 starts from the same state without warm start: it must be the
  // solution measured above, or the plant ran a policy other than the one benchmarked (unless
  // the guard refused it and the loop solved it again: kFirstPolicyIterationFactor).
  if (!loop.solves.empty() && loop.first_policy_resolves == 0) {
    const ClosedLoopSolve& s0 = loop.solves.front();
    row.repeats_identical = row.repeats_identical && s0.status == row.status && s0.iterations == row.iterations &&
                            sameBits(&s0.cost, &row.cost, 1);
  }
  row.plant_joint_violation_rad = loop.jointLimitExcess_rad();
  row.plant_torque_over_limit_Nm = loop.max_torque_over_limit_Nm;
  if (loop.position_error_m) row.position_error_m = loop.position_error_m->norm();
  if (loop.velocity_error_mps) row.velocity_error_mps = loop.velocity_error_mps->norm();
  if (!loop.samples.empty()) {
    double sum_of_squares = 0.0;
    for (const ClosedLoopSample& sample : loop.samples) sum_of_squares += sample.torque_command_Nm.squaredNorm();
    row.rms_torque_command_Nm = std::sqrt(sum_of_squares / (3.0 * static_cast<double>(loop.samples.size())));
    row.max_abs_torque_command_Nm = loop.maxAbsTorqueCommand_Nm();
  }
  row.success = loop.ok();
  if (!loop.ok()) row.message = loop.message();
}

}  // namespace

BenchRow runBenchEvaluation(const robot::RobotParameters& plant_parameters,
                            const robot::RobotParameters& model_parameters, const problems::BattingConfig& config,
                            const ClosedLoopSettings& settings, const problems::TaskSetEntry& entry, int repeats,
                            std::optional<ClosedLoopResult>* trajectory) {
  BenchRow row;
  row.task = entry.id;
  row.solver = settings.solver;
  // A solver or a plant run that throws is a failed row like any other failure, so one bad
  // solver on one task does not cost the results of all the others.
  try {
    std::vector<double> times_s;
    const solvers::SolveResult first =
        solveRepeatedly(model_parameters, config, settings, entry, repeats, times_s, row.repeats_identical);
    recordSolve(first, times_s, row);
    if (!solvers::hasPolicy(first.status)) return row;
  } catch (const std::exception& error) {
    row.status = "exception";
    row.message = error.what();
    return row;
  }
  ClosedLoopSettings run_settings = settings;
  run_settings.initial_state = entry.initial_state;
  ClosedLoopResult loop;
  try {
    loop = runClosedLoop(plant_parameters, config, entry.task, run_settings);
  } catch (const std::exception& error) {
    row.status = "exception";
    row.message = error.what();
    return row;
  }
  recordPlantRun(loop, row);
  if (trajectory != nullptr) *trajectory = std::move(loop);
  return row;
}

nlohmann::ordered_json benchRowMetrics(const BenchRow& r) {
  nlohmann::ordered_json j;
  j["status"] = r.status;
  j["success"] = r.success;
  j["plant_status"] = r.plant_status;
  j["iterations"] = r.iterations;
  j["solve_time_s"] = numberOrNull(r.solve_time_s);
  j["solve_time_min_s"] = numberOrNull(r.solve_time_min_s);
  j["solve_time_max_s"] = numberOrNull(r.solve_time_max_s);
  j["repeats_identical"] = r.repeats_identical;
  j["cost"] = numberOrNull(r.cost);
  j["predicted_max_joint_limit_violation_rad"] = numberOrNull(r.predicted_joint_violation_rad);
  j["predicted_max_torque_violation_Nm"] = numberOrNull(r.predicted_torque_violation_Nm);
  j["plant_max_joint_limit_violation_rad"] = numberOrNull(r.plant_joint_violation_rad);
  j["plant_max_torque_over_limit_Nm"] = numberOrNull(r.plant_torque_over_limit_Nm);
  j["position_error_m"] = numberOrNull(r.position_error_m);
  j["velocity_error_mps"] = numberOrNull(r.velocity_error_mps);
  j["policy_finite"] = r.policy_finite;
  j["closed_loop_solves"] = r.closed_loop_solves;
  j["closed_loop_failed_solves"] = r.closed_loop_failed_solves;
  j["closed_loop_refused_policies"] = r.closed_loop_refused_policies;
  j["closed_loop_hold_pose_entries"] = r.closed_loop_hold_pose_entries;
  j["rms_torque_command_Nm"] = numberOrNull(r.rms_torque_command_Nm);
  j["max_abs_torque_command_Nm"] = numberOrNull(r.max_abs_torque_command_Nm);
  j["message"] = r.message;
  return j;
}

const std::vector<std::string>& wallClockMetricNames() {
  static const std::vector<std::string> names = {"solve_time_s", "solve_time_min_s", "solve_time_max_s"};
  return names;
}

}  // namespace doggy::experiments
