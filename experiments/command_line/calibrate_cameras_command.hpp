#pragma once
// `doggy calibrate-cameras`: the stereo calibration from chessboard image pairs
// (robot/perception on OpenCV), into --out:
//
// - parameters.yaml  the --params file with its cameras section replaced: both cameras'
//                    intrinsics as calibrated, the left camera's pose on the yaw body as given
//                    (a chessboard cannot show where the rig sits on the robot), the right
//                    camera's pose from the left one and the estimated stereo extrinsics.
// - summary.json     command, doggy_version, params, left_images, right_images, pattern
//                    {inner_columns, inner_rows, square_m}, pairs {total, used, skipped: [the
//                    pairs' left file names without a board in both images]}, rms_px {left,
//                    right, stereo}, left and right {estimated, given: focal_length_px,
//                    principal_point_px, distortion_k1_k2_p1_p2_k3, position_m,
//                    pan_tilt_roll_rad}, baseline_m {estimated, given}, left_pose: "given",
//                    status ("calibrated", or "invalid result" when the calibrated rig is no
//                    valid parameter file), message (the loader's one line then, else "").
//
// Exit status: kExitOk calibrated; kExitFailure when the result is no valid parameter file
// (summary.json alone is written, its message names the key; no parameters.yaml, none of an
// earlier run either) or an output cannot be written; kExitUsage for a bad option, a
// parameter file without cameras, image sets that do not pair up, an unreadable image or one of
// another size than its camera's, or too few pairs with the board in both images (fewer than
// half, or than 3) — one line naming the file, nothing written.

#include <filesystem>

#include "camera_calibration_options.hpp"
#include "command.hpp"
#include "common_options.hpp"

namespace doggy::experiments {

inline const std::filesystem::path kCalibrateCamerasDefaultOutDir = "doggy-out/calibrate-cameras";

struct CalibrateCamerasOptions {
  CommonOptions common{robot::defaultParameterFile(), kCalibrateCamerasDefaultOutDir};
  std::filesystem::path left;   ///< a folder, or a folder and a file-name prefix
  std::filesystem::path right;
  ChessboardOptions board;
};

Subcommand addCalibrateCamerasCommand(CLI::App& parent);
int runCalibrateCameras(const CalibrateCamerasOptions& options, const CommandStreams& streams);

}  // namespace doggy::experiments
