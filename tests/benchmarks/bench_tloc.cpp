// TLOC solve times on the thesis' Table 5.1 task, horizon 1 s = 250 steps (issue target: one
// iteration ≤ 0.5 ms median, the four-iteration solve ≤ 2 ms, p99 reported).
// Run: build/release/bin/doggy_benchmarks --benchmark_filter=Tloc
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <string>
#include <vector>

#include "doggy/problems/batting_problem.hpp"
#include "doggy/solvers/tloc.hpp"
#include "support/test_parameters.hpp"
#include "support/thesis_task.hpp"

namespace {

using namespace doggy;

double percentile99(const std::vector<double>& v) {
  std::vector<double> s = v;
  std::sort(s.begin(), s.end());
  return s[static_cast<std::size_t>(0.99 * static_cast<double>(s.size() - 1))];
}

void BM_Tloc(benchmark::State& state) {
  problems::BattingProblem problem(test::shippedParameters(), test::configWithHorizon(1.0), test::thesisTask());
  solvers::TlocSettings settings;
  settings.iterations = static_cast<int>(state.range(0));
  settings.linearisation = state.range(1) != 0 ? solvers::Linearisation::kExact : solvers::Linearisation::kContinuous;
  solvers::TlocSolver solver(settings);
  solver.setup(problem);
  for (auto _ : state) {
    const auto& result = solver.solve(problems::State::Zero());
    benchmark::DoNotOptimize(result.cost);
  }
  state.SetLabel(std::string(settings.iterations == 1 ? "one iteration" : "four iterations") +
                 (state.range(1) != 0 ? ", exact Jacobians" : ", linearise-then-discretise"));
}

// One TLOC iteration on its own (linearise, quadratise, Riccati, roll out): the four-iteration
// solve minus the one-iteration solve, over three — both from the same initial prediction, so the
// difference is exactly three iterations. Manual time, one pair of solves per benchmark iteration.
void BM_TlocIteration(benchmark::State& state) {
  problems::BattingProblem problem(test::shippedParameters(), test::configWithHorizon(1.0), test::thesisTask());
  solvers::TlocSettings one, four;
  one.iterations = 1;
  four.iterations = 4;
  solvers::TlocSolver solver_one(one), solver_four(four);
  solver_one.setup(problem);
  solver_four.setup(problem);
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(solver_four.solve(problems::State::Zero()).cost);
    const auto t1 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(solver_one.solve(problems::State::Zero()).cost);
    const auto t2 = std::chrono::steady_clock::now();
    const double four_s = std::chrono::duration<double>(t1 - t0).count();
    const double one_s = std::chrono::duration<double>(t2 - t1).count();
    state.SetIterationTime(std::max(0.0, (four_s - one_s) / 3.0));
  }
  state.SetLabel("one iteration, linearise-then-discretise ((4 − 1 iterations) / 3)");
}
BENCHMARK(BM_TlocIteration)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(10)
    ->ComputeStatistics("p99", percentile99)
    ->ReportAggregatesOnly(true);

// The improved mode as registered ("tloc-ls": exact Jacobians, line search, up to 20 iterations).
void BM_TlocImproved(benchmark::State& state) {
  problems::BattingProblem problem(test::shippedParameters(), test::configWithHorizon(1.0), test::thesisTask());
  const auto solver = solvers::makeSolver("tloc-ls");
  solver->setup(problem);
  int iterations = 0;
  for (auto _ : state) {
    const auto& result = solver->solve(problems::State::Zero());
    iterations = result.iterations;
    benchmark::DoNotOptimize(result.cost);
  }
  state.SetLabel("tloc-ls, " + std::to_string(iterations) + " iterations");
}

BENCHMARK(BM_TlocImproved)->Unit(benchmark::kMillisecond)->Repetitions(5)->ReportAggregatesOnly(true);

BENCHMARK(BM_Tloc)
    ->Args({1, 0})->Args({4, 0})->Args({1, 1})->Args({4, 1})
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(10)
    ->ComputeStatistics("p99", percentile99)
    ->ReportAggregatesOnly(true);

}  // namespace
