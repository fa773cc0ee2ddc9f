#pragma once
// `doggy track`: the ball tracker end to end (experiments/ball_tracking). With --throws, N throws
// from the throw generator through the synthetic candidate source or (--detections images) the
// rendered images and the image detector, scored against their truth: tracks.csv,
// predictions.csv, summary.json (tracked rate, false tracks, triangulation RMS, the hit point and
// time errors 300 ms before impact with c_d estimated and without the drag model, frames per
// second) and prediction_error.png. With --left and --right a stereo recording (folders or
// videos) instead: the same tables without truth, summary.json and predictions.png. --overlay
// adds overlay.mp4. One output set.
//
// Exit status: kExitOk; kExitFailure when an output or the plot cannot be written; kExitUsage for
// a bad option, ball file, parameter file, batting config or recording — one line on the error
// stream, nothing written.

#include <cstdint>
#include <filesystem>
#include <string>

#include "command.hpp"
#include "common_options.hpp"

namespace doggy::experiments {

struct TrackOptions {
  CommonOptions common;
  std::uint64_t seed = 1;
  int throws = 100;
  std::string scene = "plain";
  std::string detections = "synthetic";
  std::string plan = "every-frame";
  double sigma_px = 0.3;
  double occlusion = 0.05;
  double max_hit_sigma_m = 0.02;
  std::filesystem::path left, right;
  double yaw_rad = 0.0;  ///< recordings: the robot's yaw while they were taken
  bool overlay = false;  ///< also write overlay.mp4
  std::filesystem::path ball_file;    ///< empty = ball::defaultBallFile()
  std::filesystem::path config_file;  ///< empty = problems::defaultBattingConfigFile()
};

/// Declares `track` on `parent` and returns how to run it.
Subcommand addTrackCommand(CLI::App& parent);

/// Runs `track`; errors and the log go to `streams.err`. Returns the exit status.
int runTrack(const TrackOptions& options, const CommandStreams& streams);

}  // namespace doggy::experiments
