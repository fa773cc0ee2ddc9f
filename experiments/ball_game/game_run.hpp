#pragma once
// A whole game: the throws played on a pool of threads (experiments/closed_loop/evaluation_pool.hpp),
// each throw independent (the robot starts every throw at rest facing its thrower), with
// progress reported on the calling thread.

#include <cstddef>
#include <cstdint>
#include <functional>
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

}  // namespace doggy::experiments
