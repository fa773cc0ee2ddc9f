// The one evaluation pool of bench, sweep and tune (experiments/closed_loop/evaluation_pool.hpp):
// every job runs once and reaches the calling thread once, jobs that take turns never overlap,
// and a failing job or consumer stops the pool without losing what had finished.

#include "evaluation_pool.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <numeric>
#include <set>
#include <stdexcept>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace {

using doggy::experiments::EvaluationJobs;
using doggy::experiments::runEvaluationPool;

TEST(EvaluationPool, RunsEveryJobOnceAndHandsEachToTheCallingThreadOnce) {
  for (const std::size_t threads : {1U, 2U, 4U, 64U}) {
    constexpr std::size_t kJobs = 200;
    std::vector<std::atomic<int>> runs(kJobs);
    EvaluationJobs jobs;
    jobs.count = kJobs;
    jobs.run = [&](std::size_t i) { ++runs[i]; };
    std::vector<std::size_t> seen;
    const std::thread::id caller = std::this_thread::get_id();
    runEvaluationPool(jobs, threads, [&](const std::vector<std::size_t>& finished) {
      EXPECT_EQ(std::this_thread::get_id(), caller);
      EXPECT_FALSE(finished.empty());
      seen.insert(seen.end(), finished.begin(), finished.end());
    });
    std::sort(seen.begin(), seen.end());
    std::vector<std::size_t> all(kJobs);
    std::iota(all.begin(), all.end(), 0);
    EXPECT_EQ(seen, all) << threads << " threads";
    for (std::size_t i = 0; i < kJobs; ++i) EXPECT_EQ(runs[i].load(), 1) << "job " << i;
  }
}

TEST(EvaluationPool, NoJobsIsNoCall) {
  EvaluationJobs jobs;
  jobs.run = [](std::size_t) { FAIL() << "no job to run"; };
  bool called = false;
  runEvaluationPool(jobs, 4, [&](const std::vector<std::size_t>&) { called = true; });
  EXPECT_FALSE(called);
}

TEST(EvaluationPool, JobsThatTakeTurnsNeverOverlapWhileTheOthersRunBesideThem) {
  std::atomic<int> turn_takers_inside{0};
  std::atomic<int> most_turn_takers_inside{0};
  std::atomic<int> inside{0};
  std::atomic<int> most_inside{0};
  EvaluationJobs jobs;
  jobs.count = 40;
  jobs.takesTurns = [](std::size_t i) { return i % 2 == 0; };
  jobs.run = [&](std::size_t i) {
    const int now = ++inside;
    most_inside = std::max(most_inside.load(), now);
    if (i % 2 == 0) {
      const int takers = ++turn_takers_inside;
      most_turn_takers_inside = std::max(most_turn_takers_inside.load(), takers);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    if (i % 2 == 0) --turn_takers_inside;
    --inside;
  };
  runEvaluationPool(jobs, 4, [](const std::vector<std::size_t>&) {});
  EXPECT_EQ(most_turn_takers_inside.load(), 1);
  EXPECT_GT(most_inside.load(), 1);  // the others still ran side by side
}

TEST(EvaluationPool, AFailingJobStopsThePoolHandsOnWhatFinishedAndRethrows) {
  std::atomic<int> started{0};
  std::set<std::size_t> seen;
  EvaluationJobs jobs;
  jobs.count = 1000;
  jobs.run = [&](std::size_t i) {
    ++started;
    if (i == 5) throw std::runtime_error("job 5 failed");
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  };
  EXPECT_THROW(
      {
        try {
          runEvaluationPool(jobs, 2, [&](const std::vector<std::size_t>& finished) {
            seen.insert(finished.begin(), finished.end());
          });
        } catch (const std::runtime_error& error) {
          EXPECT_STREQ(error.what(), "job 5 failed");
          throw;
        }
      },
      std::runtime_error);
  EXPECT_EQ(seen.count(5), 0U);
  EXPECT_LT(started.load(), 1000);  // jobs not yet started were not started
  for (std::size_t i = 0; i < 5; ++i) EXPECT_EQ(seen.count(i), 1U) << "job " << i << " finished before the failure";
}

TEST(EvaluationPool, AFailingConsumerStopsThePoolAndPropagates) {
  std::atomic<int> started{0};
  EvaluationJobs jobs;
  jobs.count = 1000;
  jobs.run = [&](std::size_t) {
    ++started;
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  };
  EXPECT_THROW(runEvaluationPool(jobs, 2, [](const std::vector<std::size_t>&) { throw std::logic_error("disk full"); }),
               std::logic_error);
  EXPECT_LT(started.load(), 1000);
}

}  // namespace
