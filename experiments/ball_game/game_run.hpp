#pragma once
// A whole game: the throws played on a pool of threads (experiments/closed_loop/evaluation_pool.hpp),
// each throw independent (the robot starts every throw at rest facing its thrower), with
// progress reported on the calling thread; and a game as one evaluation of a sweep or a tuning
// (`evaluation: game`, docs/sweeps.md), played as `doggy play --perception model` plays it.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <memory>
#include <string>
#include <vector>

#include "doggy/ball/throws.hpp"
#include "game_throw.hpp"

namespace doggy::experiments {

/// The seed of throw `index`'s camera phase and candidate noise in a game of seed `seed`.
std::uint64_t throwSeed(std::uint64_t seed, std::size_t index);

/// What a game's caller may hook in (every member optional).
struct GameHooks {
  /// Makes throw i's recorder, on the worker that plays it (the video).
  std::function<std::unique_ptr<GameRecorder>(int index)> recorder;
  /// On the calling thread, for every finished throw, in finishing order.
  std::function<void(std::size_t index)> finished;
  /// On the calling thread after throws finish: the throws done so far and the hits among them.
  std::function<void(std::size_t done, std::size_t total, int hits)> progress;
};

/// Plays every throw (outcome i for throw i) on `threads` threads; `takes_turns`: the solver is
/// not reentrant (one throw at a time).
std::vector<ThrowOutcome> playGame(const GameThrowRunner& runner, const std::vector<ball::Throw>& throws,
                                   std::uint64_t seed, std::size_t threads, bool takes_turns,
                                   const GameHooks& hooks = {});

/// Throws 0 … count−1 of the throw generator with `seed` (ball::ThrowError for a ball file whose
/// throws cannot be made).
std::vector<ball::Throw> gameThrows(const GameModels& models, int count, std::uint64_t seed);

/// `settings` with `solver`: a solver that is not real time but has a deadline (Ipopt, NLopt)
/// solves within the camera period, with its best answer so far when the period ends.
GameSettings withSolver(GameSettings settings, const std::string& solver, double camera_period_s);

/// The settings of a game evaluation: the loop's solver (withSolver), iteration override and
/// plant, the measured candidate model of `scene` ("plain" or "clutter"), and the game's defaults
/// otherwise: `doggy play --perception model` with its default options.
GameSettings gameEvaluationSettings(const ClosedLoopSettings& loop, const std::string& scene,
                                    const robot::RobotParameters& robot);

/// Plays `throws` on `threads` threads (outcome i for throw i). Throws std::invalid_argument for
/// settings GameThrowRunner refuses.
std::vector<ThrowOutcome> playGameThrows(const GameModels& models, const GameSettings& settings,
                                         const std::vector<ball::Throw>& throws, std::uint64_t seed, std::size_t threads);
/// The same, and the game's figures (gameFigures, docs/game.md).
nlohmann::ordered_json playGameFigures(const GameModels& models, const GameSettings& settings,
                                       const std::vector<ball::Throw>& throws, std::uint64_t seed, std::size_t threads);

/// The figures of gameFigures that are wall-clock measurements (solve times, camera-period
/// misses): the only ones two runs of one game may differ in with a real-time solver.
const std::vector<std::string>& gameWallClockFigureNames();

}  // namespace doggy::experiments
