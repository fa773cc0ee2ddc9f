#pragma once
// `doggy throw`: one throw (the throw generator's, robot/ball) rendered as the stereo rig at rest
// sees it (robot/perception's scene renderer), run through the ball detector, and scored against
// the truth. Into --out, as one output set:
//
// - left-NNNN.png, right-NNNN.png  8-bit BGR images, one pair per frame (or, with --video,
//                                  left.avi and right.avi: Motion JPEG at the frame rate)
// - truth.csv        per frame: the time, the ball's position and velocity, its true pixel centre,
//                    radius and whether it is whole in each image
// - detections.csv   per frame: each image's detections and the stereo candidates with their
//                    triangulated position and covariance diagonal
// - summary.json     the throw, the lighting, the detection rate and false detections per image,
//                    the centroid and triangulation RMS errors, the wall times and pairs per second
//
// docs/perception.md lists every column. Exit status: kExitOk; kExitFailure when an output
// cannot be written; kExitUsage for a bad option, parameter file (no cameras section) or ball
// file — one line, nothing written.

#include <cstdint>
#include <filesystem>
#include <string>

#include "command.hpp"
#include "common_options.hpp"

namespace doggy::experiments {

inline const std::filesystem::path kThrowDefaultOutDir = "doggy-out/throw";

struct ThrowOptions {
  CommonOptions common{robot::defaultParameterFile(), kThrowDefaultOutDir};
  std::uint64_t seed = 1;
  std::string scene = "plain";
  std::filesystem::path ball_file;  ///< empty = ball::defaultBallFile()
  bool video = false;
};

Subcommand addThrowCommand(CLI::App& parent);
int runThrow(const ThrowOptions& options, const CommandStreams& streams);

}  // namespace doggy::experiments
