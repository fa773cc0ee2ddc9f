#include "game_run.hpp"

#include "evaluation_pool.hpp"

namespace doggy::experiments {

std::uint64_t throwSeed(std::uint64_t seed, std::size_t index) {
  return seed * 1000003U + static_cast<std::uint64_t>(index);
}

std::vector<ThrowOutcome> playGame(const GameThrowRunner& runner, const std::vector<ball::Throw>& throws,
                                   std::uint64_t seed, std::size_t threads, bool takes_turns,
                                   const GameHooks& hooks) {
  std::vector<ThrowOutcome> outcomes(throws.size());
  EvaluationJobs jobs;
  jobs.count = throws.size();
  jobs.takesTurns = [takes_turns](std::size_t) { return takes_turns; };
  jobs.run = [&](std::size_t i) {
    const int index = static_cast<int>(i);
    const std::unique_ptr<GameRecorder> recorder = hooks.recorder ? hooks.recorder(index) : nullptr;
    outcomes[i] = runner.play(throws[i], index, throwSeed(seed, i), recorder.get());
  };
  std::size_t done = 0;
  int hits = 0;
  runEvaluationPool(jobs, threads, [&](const std::vector<std::size_t>& finished) {
    done += finished.size();
    for (const std::size_t i : finished) {
      hits += outcomes[i].hit ? 1 : 0;
      if (hooks.finished) hooks.finished(i);
    }
    if (hooks.progress) hooks.progress(done, throws.size(), hits);
  });
  return outcomes;
}

}  // namespace doggy::experiments
