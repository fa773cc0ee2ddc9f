// Ipopt solve times on the thesis' Table 5.1 task, horizon 1 s = 250 steps, from rest, with the
// registered settings (adaptive finite-difference Hessian, tloc-ls warm start). The time includes
// the warm start and the TVLQR step; the label gives the status, the Ipopt iterations, the
// dynamics defect and the hit error of Ipopt's answer, the counters the profile of the last solve.
// Run: build/release/bin/doggy_benchmarks --benchmark_filter='BM_Ipopt/'
//
// BM_IpoptHessian measures docs/solvers.md's table "The Ipopt Hessian, measured": one solve of
// each Hessian choice on the same task, from each warm start; the counter `ipopt_iterations` and
// the label give the figures (200 = max_iter, Maximum_Iterations_Exceeded). About two minutes:
// build/release/bin/doggy_benchmarks --benchmark_filter=IpoptHessian
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <iterator>
#include <string>

#include "doggy/problems/batting_problem.hpp"
#include "doggy/solvers/ipopt.hpp"
#include "support/test_parameters.hpp"
#include "support/thesis_task.hpp"

namespace {

using namespace doggy;

// The profile of the last solve (docs/performance.md, "Ipopt, profiled"), in ms: Ipopt's time per
// iteration and its split into our evaluations (F, its Jacobians, the costs), the constraint
// curvature, the cost Hessian, MUMPS and Ipopt itself (the rest of Ipopt's time).
void setProfileCounters(benchmark::State& state, const solvers::SolveResult& result,
                        const solvers::IpoptReport& report) {
  const double iterations = std::max(1, result.iterations);
  const double ipopt_itself_s = report.ipopt_time_s - report.evaluation_time_s - report.cost_hessian_time_s -
                                report.curvature_time_s - report.linear_solver_time_s;
  state.counters["ipopt_iterations"] = result.iterations;
  state.counters["curvature_evaluations"] = report.curvature_evaluations;
  state.counters["warm_start_ms"] = 1e3 * report.warm_start_time_s;
  state.counters["ipopt_ms"] = 1e3 * report.ipopt_time_s;
  state.counters["ms_per_iteration"] = 1e3 * report.ipopt_time_s / iterations;
  state.counters["evaluations_ms"] = 1e3 * report.evaluation_time_s;
  state.counters["curvature_ms"] = 1e3 * report.curvature_time_s;
  state.counters["cost_hessian_ms"] = 1e3 * report.cost_hessian_time_s;
  state.counters["mumps_ms"] = 1e3 * report.linear_solver_time_s;
  state.counters["ipopt_itself_ms"] = 1e3 * ipopt_itself_s;
  state.counters["policy_ms"] = 1e3 * report.policy_time_s;
}

// "ipopt" (hit as cost) and "ipopt-hit" (hit as equalities), as registered.
void BM_Ipopt(benchmark::State& state) {
  problems::BattingProblem problem(test::shippedParameters(), test::configWithHorizon(1.0), test::thesisTask());
  const char* name = state.range(0) != 0 ? "ipopt-hit" : "ipopt";
  const auto solver = solvers::makeSolver(name);
  solver->setup(problem);
  const solvers::SolveResult* result = nullptr;
  for (auto _ : state) {
    result = &solver->solve(problems::State::Zero());
    benchmark::DoNotOptimize(result->cost);
  }
  const auto& report = dynamic_cast<const solvers::IpoptSolver&>(*solver).lastReport();
  setProfileCounters(state, *result, report);
  char label[240];
  std::snprintf(label, sizeof label, "%s: %s, %d iterations, defect %.1e, hit error %.2e m / %.2e m/s, cost %.6g",
                name, solvers::toString(result->status), result->iterations, report.max_dynamics_defect,
                report.hit_position_error_m.norm(), report.hit_velocity_error_mps.norm(), result->cost);
  state.SetLabel(label);
}

BENCHMARK(BM_Ipopt)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Repetitions(3)->ReportAggregatesOnly(true);

// The rows of the Hessian table: a Hessian and the Gauss–Newton iterations before it.
struct HessianRow {
  const char* name;
  solvers::IpoptHessian hessian;
  int gauss_newton_iterations;
};
constexpr HessianRow kHessianRows[] = {
    {"kGaussNewton", solvers::IpoptHessian::kGaussNewton, 0},
    {"kFiniteDifference", solvers::IpoptHessian::kFiniteDifference, 0},
    {"kConvexifiedFiniteDifference", solvers::IpoptHessian::kConvexifiedFiniteDifference, 0},
    {"kAdaptiveFiniteDifference", solvers::IpoptHessian::kAdaptiveFiniteDifference, 0},
    {"kAdaptiveFiniteDifference after 10 Gauss-Newton (default)", solvers::IpoptHessian::kAdaptiveFiniteDifference, 10},
    {"kLimitedMemory", solvers::IpoptHessian::kLimitedMemory, 0},
};
// The warm starts of the table's columns: tloc / tloc-ls / zero torques.
const char* const kWarmStarts[] = {"tloc", "tloc-ls", ""};

// Arguments: the row, ipopt (0) or ipopt-hit (1), the warm start.
void BM_IpoptHessian(benchmark::State& state) {
  const HessianRow& row = kHessianRows[state.range(0)];
  problems::BattingProblem problem(test::shippedParameters(), test::configWithHorizon(1.0), test::thesisTask());
  solvers::IpoptSettings settings;
  settings.hit_as_equality = state.range(1) != 0;
  settings.hessian = row.hessian;
  settings.gauss_newton_iterations = row.gauss_newton_iterations;
  settings.warm_start = solvers::WarmStartSettings{kWarmStarts[state.range(2)]};
  solvers::IpoptSolver solver(settings);
  solver.setup(problem);
  const solvers::SolveResult* result = nullptr;
  for (auto _ : state) {
    result = &solver.solve(problems::State::Zero());
    benchmark::DoNotOptimize(result->cost);
  }
  state.counters["ipopt_iterations"] = result->iterations;
  const std::string warm = *kWarmStarts[state.range(2)] != '\0' ? kWarmStarts[state.range(2)] : "zero torques";
  char label[240];
  std::snprintf(label, sizeof label, "%s, %s, from %s: %s, %d iterations, defect %.1e", row.name,
                settings.hit_as_equality ? "ipopt-hit" : "ipopt", warm.c_str(),
                solver.lastReport().ipopt_status_name.c_str(), result->iterations,
                solver.lastReport().max_dynamics_defect);
  state.SetLabel(label);
}

BENCHMARK(BM_IpoptHessian)
    ->ArgsProduct({{0, 1, 2, 3, 4, 5}, {0, 1}, {0, 1, 2}})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

// The Ipopt configurations measured in docs/performance.md ("Ipopt, profiled"): the registered
// one (ten Gauss–Newton iterations first, mu_oracle quality-function), its alternatives, then
// single Ipopt options on top of it; all from the registered tloc-ls warm start on Table 5.1.
// One solve per row (--benchmark_repetitions for medians); the counters give the iterations and
// the profile, the label Ipopt's status, the answer's hit error and objective.
// Run: build/release/bin/doggy_benchmarks --benchmark_filter=IpoptConfiguration
struct ConfigurationRow {
  const char* name;
  int gauss_newton_iterations;
  const char* ipopt_options;
};
constexpr ConfigurationRow kConfigurationRows[] = {
    {"registered: 10 Gauss-Newton first, mu_oracle quality-function", 10, ""},
    {"10 Gauss-Newton first, mu_oracle probing", 10, "mu_oracle probing"},
    {"no Gauss-Newton, mu_oracle quality-function", 0, ""},
    {"no Gauss-Newton, mu_oracle probing", 0, "mu_oracle probing"},
    {"registered, mu_oracle loqo", 10, "mu_oracle loqo"},
    {"registered, nlp_scaling_method none", 10, "nlp_scaling_method none"},
    {"registered, mumps_permuting_scaling 0, mumps_scaling 0", 10, "mumps_permuting_scaling 0\nmumps_scaling 0"},
    {"registered, mumps_pivot_order 0 (AMD)", 10, "mumps_pivot_order 0"},
    {"registered, mumps_pivot_order 6 (QAMD)", 10, "mumps_pivot_order 6"},
    {"registered, mumps_pivtol 1e-8", 10, "mumps_pivtol 1e-8"},
};

// Arguments: the row, ipopt (0) or ipopt-hit (1).
void BM_IpoptConfiguration(benchmark::State& state) {
  const ConfigurationRow& row = kConfigurationRows[state.range(0)];
  problems::BattingProblem problem(test::shippedParameters(), test::configWithHorizon(1.0), test::thesisTask());
  solvers::IpoptSettings settings;
  settings.hit_as_equality = state.range(1) != 0;
  settings.gauss_newton_iterations = row.gauss_newton_iterations;
  settings.ipopt_options = row.ipopt_options;
  solvers::IpoptSolver solver(settings);
  solver.setup(problem);
  const solvers::SolveResult* result = nullptr;
  for (auto _ : state) {
    result = &solver.solve(problems::State::Zero());
    benchmark::DoNotOptimize(result->cost);
  }
  const solvers::IpoptReport& report = solver.lastReport();
  setProfileCounters(state, *result, report);
  char label[240];
  std::snprintf(label, sizeof label, "%s, %s: %s, %d iterations, hit error %.2e m / %.2e m/s, objective %.6g", row.name,
                settings.hit_as_equality ? "ipopt-hit" : "ipopt", report.ipopt_status_name.c_str(),
                result->iterations, report.hit_position_error_m.norm(), report.hit_velocity_error_mps.norm(),
                report.smooth_objective);
  state.SetLabel(label);
}

BENCHMARK(BM_IpoptConfiguration)
    ->ArgsProduct({benchmark::CreateDenseRange(0, std::size(kConfigurationRows) - 1, 1), {0, 1}})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

}  // namespace
