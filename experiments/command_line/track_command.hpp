#pragma once
// `doggy track`: the ball tracker end to end. With --detections synthetic (the default), N throws
// from the throw generator seen through the synthetic candidate source (robot/perception:
// the true ball and, in the clutter scene, leaves, the thrower's head and static round objects,
// projected with centroid noise and triangulated), tracked (robot/perception/tracker.hpp), the
// first touch of the hitting region predicted and the batting task re-issued at every frame from
// a trusted track (problems/ball_task/tracked_task.hpp); writes tracks.csv, predictions.csv,
// summary.json (tracked rate, false tracks, triangulation RMS, the hit point and time errors
// 300 ms before impact with c_d estimated and without the drag model, frames per second) and
// prediction_error.png into --out, as one output set. With --left and --right it reads recorded
// image pairs (folders or videos) for the image detector, the seam for the image pipeline.
//
// Exit status: kExitOk; kExitFailure when an output or the plot cannot be written; kExitUsage for
// a bad option, ball file, parameter file, batting config or image input, and for --left/--right,
// whose tracking is not implemented yet — one line on the error stream, nothing written.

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
  std::filesystem::path ball_file;    ///< empty = ball::defaultBallFile()
  std::filesystem::path config_file;  ///< empty = problems::defaultBattingConfigFile()
};

/// Declares `track` on `parent` and returns how to run it.
Subcommand addTrackCommand(CLI::App& parent);

/// Runs `track`; errors and the log go to `streams.err`. Returns the exit status.
int runTrack(const TrackOptions& options, const CommandStreams& streams);

}  // namespace doggy::experiments
