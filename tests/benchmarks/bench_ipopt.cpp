// Ipopt solve times on the thesis' Table 5.1 task, horizon 1 s = 250 steps, from rest, with the
// registered settings (adaptive finite-difference Hessian, TLOC warm start). The time includes
// the warm start and the TVLQR step; the label gives the status, the Ipopt iterations, the
// dynamics defect and the hit error of Ipopt's answer.
// Run: build/release/bin/doggy_benchmarks --benchmark_filter=Ipopt
#include <benchmark/benchmark.h>

#include <cstdio>

#include "doggy/problems/batting_problem.hpp"
#include "doggy/solvers/ipopt.hpp"
#include "support/test_parameters.hpp"
#include "support/thesis_task.hpp"

namespace {

using namespace doggy;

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
  char label[240];
  std::snprintf(label, sizeof label, "%s: %s, %d iterations, defect %.1e, hit error %.2e m / %.2e m/s, cost %.6g",
                name, solvers::toString(result->status), result->iterations, report.max_dynamics_defect,
                report.hit_position_error_m.norm(), report.hit_velocity_error_mps.norm(), result->cost);
  state.SetLabel(label);
}

BENCHMARK(BM_Ipopt)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Repetitions(3)->ReportAggregatesOnly(true);

}  // namespace
