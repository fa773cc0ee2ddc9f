// NLopt solve times on the thesis' Table 5.1 task, horizon 1 s = 250 steps, 51 torque knots
// (20 ms apart), from rest. The time includes the warm start (a "tloc-ls" solve) and the TVLQR
// step; the label gives the status, the objective evaluations and the hit error.
// Run: build/release/bin/doggy_benchmarks --benchmark_filter=Nlopt
#include <benchmark/benchmark.h>

#include <cstdio>
#include <string>

#include "doggy/problems/batting_problem.hpp"
#include "doggy/solvers/nlopt.hpp"
#include "support/test_parameters.hpp"
#include "support/thesis_task.hpp"

namespace {

using namespace doggy;

// "nlopt" (hit as cost) and "nlopt-hit" (hit as equalities), as registered.
void BM_Nlopt(benchmark::State& state) {
  problems::BattingProblem problem(test::shippedParameters(), test::configWithHorizon(1.0), test::thesisTask());
  const char* name = state.range(0) != 0 ? "nlopt-hit" : "nlopt";
  const auto solver = solvers::makeSolver(name);
  solver->setup(problem);
  const solvers::SolveResult* result = nullptr;
  for (auto _ : state) {
    result = &solver->solve(problems::State::Zero());
    benchmark::DoNotOptimize(result->cost);
  }
  const auto& report = dynamic_cast<const solvers::NloptSolver&>(*solver).report();
  char label[200];
  std::snprintf(label, sizeof label, "%s: %s, %d evaluations, hit error %.4f mm / %.5f m/s", name,
                solvers::toString(result->status), result->iterations, 1e3 * report.hit_position_error_m.norm(),
                report.hit_velocity_error_mps.norm());
  state.SetLabel(label);
}

BENCHMARK(BM_Nlopt)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Repetitions(3)->ReportAggregatesOnly(true);

}  // namespace
