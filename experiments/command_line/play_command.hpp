#pragma once
// `doggy play`: the ball game in closed loop (experiments/ball_game, docs/game.md). N throws of
// the throw generator (--seed), each seen by the stereo camera on the moving yaw body (the
// candidate model of robot/perception, or rendered images through the detector: --perception),
// tracked, predicted, planned into a task at every camera frame, hit by the MPC (--solver) on the plant (--plant) with the firmware (--firmware), the
// contact and the rebound simulated; the throws run on every core. Writes throws.csv,
// summary.json, hit_map.png, landing.png and prediction_error.png into --out, as one output set;
// with --video NAME.mp4 also the game's video (experiments/ball_game/game_video.hpp).
//
// Exit status: kExitOk; kExitFailure when an output or a plot cannot be written; kExitUsage for a
// bad option, ball file, parameter file (or one without cameras) or batting config — one line on
// the error stream, nothing written.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "command.hpp"
#include "common_options.hpp"

namespace doggy::experiments {

struct PlayOptions {
  CommonOptions common;
  std::uint64_t seed = 1;
  int throws = 100;
  std::string solver = "tloc";
  /// --solvers: play the same throws with each (comma-separated names); empty: --solver alone.
  std::string solvers;
  std::string scene = "plain";
  std::string perception = "images";
  std::string plant = "nominal";
  std::string firmware = "ideal";
  double camera_latency_s = 0.02;
  std::optional<double> freeze_at_s;
  /// Empty: the scene's measured candidate model (game_perception.hpp).
  std::optional<double> sigma_px, occlusion;
  double max_hit_sigma_m = 0.05;
  double min_update_lead_s = 0.04;
  int threads = 0;  ///< 0: every core
  std::filesystem::path ball_file;    ///< empty = ball::defaultBallFile()
  std::filesystem::path config_file;  ///< empty = problems::defaultBattingConfigFile()
  std::optional<std::string> video;  ///< the game's video, a bare .mp4 name written into --out
};

/// Declares `play` on `parent` and returns how to run it.
Subcommand addPlayCommand(CLI::App& parent);

/// Runs `play`; errors and the log go to `streams.err`. Returns the exit status.
int runPlay(const PlayOptions& options, const CommandStreams& streams);

}  // namespace doggy::experiments
