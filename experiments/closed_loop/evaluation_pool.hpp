#pragma once
// The one pool that `doggy bench`, `doggy sweep` and `doggy tune` run their evaluations on.
//
// `threads` workers take the jobs 0..count−1 in order; each job writes its own result slot (the
// caller's), so the workers share nothing but read-only inputs. The calling thread is the only
// one that sees finished jobs: `finished` receives, on it, every job finished since its last
// call (in finishing order), so it can log, count and write to a database without locks.
//
// A job for which `takesTurns(i)` holds waits for its turn before it starts, one such job at a
// time: the solvers that are not reentrant (bench_run.hpp, runsOneAtATime; Ipopt's MUMPS is not
// thread-safe). Taking the turn before
// the job starts keeps the wait out of its measured solve times.
//
// The first exception of a job stops the pool: jobs not yet started are not started, the
// finished ones are still handed to `finished`, and the exception is rethrown once every worker
// has joined. An exception of `finished` stops the pool the same way and propagates.

#include <cstddef>
#include <functional>
#include <vector>

namespace doggy::experiments {

struct EvaluationJobs {
  std::size_t count = 0;
  /// Runs job i on a worker thread.
  std::function<void(std::size_t)> run;
  /// Whether job i must take turns with the other such jobs; empty: none does.
  std::function<bool(std::size_t)> takesTurns;
};

/// Runs `jobs` on min(threads, count) worker threads (at least one) and returns when all have
/// finished and been handed to `finished`.
void runEvaluationPool(const EvaluationJobs& jobs, std::size_t threads,
                       const std::function<void(const std::vector<std::size_t>&)>& finished);

}  // namespace doggy::experiments
