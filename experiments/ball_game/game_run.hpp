#pragma once
// A whole game: the throws played on a pool of threads (experiments/closed_loop/evaluation_pool.hpp),
// each throw independent (the robot starts every throw at rest facing its thrower), with
// progress reported on the calling thread.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "doggy/ball/throws.hpp"
#include "game_throw.hpp"

namespace doggy::experiments {

/// The seed of throw `index`'s camera phase and candidate noise in a game of seed `seed`.
std::uint64_t throwSeed(std::uint64_t seed, std::size_t index);

/// Called on the calling thread with the throws done so far and the hits among them.
using GameProgress = std::function<void(std::size_t done, std::size_t total, int hits)>;

/// Plays every throw (outcome i for throw i) on `threads` threads; `takes_turns`: the solver is
/// not reentrant (one throw at a time). `progress` (if set) is called after throws finish.
std::vector<ThrowOutcome> playGame(const GameThrowRunner& runner, const std::vector<ball::Throw>& throws,
                                   std::uint64_t seed, std::size_t threads, bool takes_turns,
                                   const GameProgress& progress = {});

}  // namespace doggy::experiments
