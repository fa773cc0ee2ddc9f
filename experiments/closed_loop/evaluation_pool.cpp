#include "evaluation_pool.hpp"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <thread>

namespace doggy::experiments {

void runEvaluationPool(const EvaluationJobs& jobs, std::size_t threads,
                       const std::function<void(const std::vector<std::size_t>&)>& finished) {
  if (jobs.count == 0) return;
  const std::size_t workers = std::clamp<std::size_t>(threads, 1, jobs.count);

  std::mutex mutex;  // guards done, active and error
  std::condition_variable changed;
  std::vector<std::size_t> done;
  std::size_t active = workers;
  std::exception_ptr error;
  std::atomic<std::size_t> next{0};
  std::atomic<bool> stop{false};
  std::mutex turn;

  const auto worker = [&] {
    try {
      for (std::size_t i = next++; i < jobs.count && !stop; i = next++) {
        std::unique_lock<std::mutex> my_turn(turn, std::defer_lock);
        if (jobs.takesTurns && jobs.takesTurns(i)) my_turn.lock();
        jobs.run(i);
        if (my_turn.owns_lock()) my_turn.unlock();
        const std::lock_guard<std::mutex> lock(mutex);
        done.push_back(i);
        changed.notify_one();
      }
    } catch (...) {
      stop = true;
      const std::lock_guard<std::mutex> lock(mutex);
      if (!error) error = std::current_exception();
    }
    const std::lock_guard<std::mutex> lock(mutex);
    --active;
    changed.notify_one();
  };

  {
    std::vector<std::jthread> pool;
    pool.reserve(workers);
    for (std::size_t w = 0; w < workers; ++w) pool.emplace_back(worker);
    try {
      for (;;) {
        std::unique_lock<std::mutex> lock(mutex);
        changed.wait(lock, [&] { return !done.empty() || active == 0; });
        std::vector<std::size_t> batch;
        batch.swap(done);
        const bool over = active == 0;
        lock.unlock();
        if (!batch.empty()) finished(batch);
        if (over && batch.empty()) break;
      }
    } catch (...) {
      stop = true;  // the workers finish their current jobs and join as the pool goes out of scope
      throw;
    }
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace doggy::experiments
