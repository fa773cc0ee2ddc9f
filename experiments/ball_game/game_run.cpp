#include "game_run.hpp"

#include "bench_run.hpp"
#include "doggy/solvers/solver_registry.hpp"
#include "evaluation_pool.hpp"
#include "game_outputs.hpp"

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

std::vector<ball::Throw> gameThrows(const GameModels& models, int count, std::uint64_t seed) {
  const ball::ThrowGenerator generator(models.ball, models.robot);
  std::vector<ball::Throw> throws;
  for (int i = 0; i < count; ++i) throws.push_back(generator.generate(seed, i));
  return throws;
}

GameSettings withSolver(GameSettings settings, const std::string& solver, double camera_period_s) {
  settings.loop.solver = solver;
  const solvers::SolverEntry* entry = solvers::findSolver(solver);
  if (entry != nullptr && !entry->traits.real_time && entry->traits.has_deadline) {
    settings.loop.solver_overrides.deadline_s = camera_period_s;
  }
  return settings;
}

GameSettings gameEvaluationSettings(const ClosedLoopSettings& loop, const std::string& scene,
                                    const robot::RobotParameters& robot) {
  GameSettings settings;
  settings.loop = loop;
  settings.loop.mode = ClosedLoopMode::kMpc;
  settings.perception = GamePerception::kModel;  // campaigns of many games: the measured model
  settings.model = measuredCandidateModel(scene == "clutter" ? perception::SyntheticScene::kClutter
                                                             : perception::SyntheticScene::kPlain);
  const double camera_period_s = robot.cameras ? 1.0 / robot.cameras->frame_rate_Hz : 0.02;
  return withSolver(std::move(settings), loop.solver, camera_period_s);
}

std::vector<ThrowOutcome> playGameThrows(const GameModels& models, const GameSettings& settings,
                                         const std::vector<ball::Throw>& throws, std::uint64_t seed, std::size_t threads) {
  const GameThrowRunner runner(models, settings);
  return playGame(runner, throws, seed, threads, runsOneAtATime(settings.loop.solver));
}

nlohmann::ordered_json playGameFigures(const GameModels& models, const GameSettings& settings,
                                       const std::vector<ball::Throw>& throws, std::uint64_t seed, std::size_t threads) {
  return gameFigures(playGameThrows(models, settings, throws, seed, threads), 1.0 / models.robot.cameras->frame_rate_Hz);
}

const std::vector<std::string>& gameWallClockFigureNames() {
  static const std::vector<std::string> names = {"solve_time_median_s", "solve_time_p99_s", "solve_time_max_s",
                                                 "camera_period_misses"};
  return names;
}

}  // namespace doggy::experiments
