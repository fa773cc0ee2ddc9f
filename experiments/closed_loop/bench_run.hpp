#pragma once
// One benchmark evaluation, shared by `doggy bench` and `doggy sweep` so that both measure the
// same thing in one place: a solver solves one task from its initial state (`repeats` times, each
// on a fresh problem and solver without warm start; the results must agree bit for bit), then its
// policy runs in closed loop in the plant (runClosedLoop, closed_loop.hpp) with the given
// settings. The row holds every metric `doggy bench` reports (bench_command.hpp lists them).

#include <cstddef>
#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "closed_loop.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "doggy/problems/task_set.hpp"
#include "doggy/robot/parameters.hpp"
#include "doggy/solvers/solver.hpp"

namespace doggy::experiments {

/// The built-in task set of `doggy bench` and of a sweep's or tuning's task set named "default":
/// experiments/tasks/default.csv of the source tree (written by `doggy tasks generate --n 10
/// --seed 1`).
std::filesystem::path defaultTaskSetFile();

/// One (task, solver) evaluation. NaN marks a number the run did not produce.
struct BenchRow {
  std::string task;
  std::string solver;
  std::string status;   ///< solvers::toString of the first solve, or "exception" when the solver threw
  std::string message;  ///< the solver's or the plant's detail, for the logs and summaries
  bool success = false;
  std::string plant_status = "not run";
  int iterations = 0;
  double solve_time_s = std::numeric_limits<double>::quiet_NaN();  ///< median of the repeats
  double solve_time_min_s = std::numeric_limits<double>::quiet_NaN();
  double solve_time_max_s = std::numeric_limits<double>::quiet_NaN();
  bool repeats_identical = true;
  double cost = std::numeric_limits<double>::quiet_NaN();
  double predicted_joint_violation_rad = std::numeric_limits<double>::quiet_NaN();
  double predicted_torque_violation_Nm = std::numeric_limits<double>::quiet_NaN();
  double plant_joint_violation_rad = std::numeric_limits<double>::quiet_NaN();
  double plant_torque_over_limit_Nm = std::numeric_limits<double>::quiet_NaN();
  double position_error_m = std::numeric_limits<double>::quiet_NaN();
  double velocity_error_mps = std::numeric_limits<double>::quiet_NaN();
  bool policy_finite = false;
  int closed_loop_solves = 0;
  int closed_loop_failed_solves = 0;
  int closed_loop_refused_policies = 0;   ///< by the policy guard (closed_loop.hpp)
  int closed_loop_hold_pose_entries = 0;
  /// The plant run's solves: every wall time (s), their p50 and p99, and how many missed the
  /// camera period (ClosedLoopResult::missed_periods; MPC only). Wall-clock figures.
  std::vector<double> closed_loop_solve_times_s;
  double closed_loop_solve_time_p50_s = std::numeric_limits<double>::quiet_NaN();
  double closed_loop_solve_time_p99_s = std::numeric_limits<double>::quiet_NaN();
  int closed_loop_missed_periods = 0;
  /// The run did not succeed only because the policy guard refused a policy and the robot held
  /// its pose: the safety layer at work, a result of the solver, not a failed run.
  bool heldByTheGuard() const {
    return !success && plant_status == "ok" && closed_loop_failed_solves == 0 && closed_loop_hold_pose_entries > 0;
  }
  /// Torque use of the plant run: the RMS over the samples and the three motors of the commanded
  /// torque u_k, and its largest |u_k,i| (N m). A sweep trades the hit error against these.
  double rms_torque_command_Nm = std::numeric_limits<double>::quiet_NaN();
  double max_abs_torque_command_Nm = std::numeric_limits<double>::quiet_NaN();
};

/// Runs one evaluation: `settings` names the solver (settings.solver, settings.solver_overrides),
/// the mode, the plant and the duration; its initial_state is replaced by the task's.
/// `model_parameters` = controllerParameters(plant_parameters, settings.model). A solver that
/// throws, or a closed-loop run that throws, is a row with status "exception", never an abort.
/// `trajectory` (optional) receives the closed-loop result when the plant ran.
BenchRow runBenchEvaluation(const robot::RobotParameters& plant_parameters,
                            const robot::RobotParameters& model_parameters, const problems::BattingConfig& config,
                            const ClosedLoopSettings& settings, const problems::TaskSetEntry& entry, int repeats,
                            std::optional<ClosedLoopResult>* trajectory = nullptr);

/// Whether runs of `solver` must take turns: the solver is not reentrant (its registry row's
/// trait; Ipopt's MUMPS is not thread-safe, solvers/ipopt holds a process-wide lock around it),
/// so a caller running evaluations in parallel takes a turn before such a run starts, keeping the
/// wait out of its measured solve times.
bool runsOneAtATime(const std::string& solver);

/// The row as JSON, keys named as results.csv's columns (bench_command.hpp) without task and
/// solver, plus message, rms_torque_command_Nm and max_abs_torque_command_Nm; NaN is null.
nlohmann::ordered_json benchRowMetrics(const BenchRow& row);

/// The keys of benchRowMetrics that are wall-clock measurements: the only ones that differ
/// between two runs of one evaluation.
const std::vector<std::string>& wallClockMetricNames();

/// The p-quantile (p in [0, 1]) with linear interpolation between order statistics; NaN for no
/// values.
double percentile(std::vector<double> values, double p);

/// Bitwise equality of doubles (NaN equals the same NaN, −0 differs from +0): "identical
/// solutions" means the same numbers, not close ones.
bool sameBits(const double* a, const double* b, std::size_t count);

/// Two solve results with bit-identical status, iterations, cost, prediction and policy.
bool sameSolution(const solvers::SolveResult& a, const solvers::SolveResult& b);

}  // namespace doggy::experiments
