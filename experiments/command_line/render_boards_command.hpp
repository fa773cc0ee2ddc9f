#pragma once
// `doggy render-boards`: chessboard image pairs as the --params rig sees a board at random poses
// (robot/perception's renderer: every pixel traced back through the camera model), to try
// `doggy calibrate-cameras` on images whose truth is known. Into --out:
//
// - left-NNN.png, right-NNN.png  8-bit grey images of each camera's size, one pair per pose
// - boards.csv       pair, left_image, right_image, the board pose in W (board_x_m, board_y_m,
//                    board_z_m: the first inner corner; board_rx_rad, board_ry_rad, board_rz_rad:
//                    the rotation vector of R_W_B), board_distance_m (from the left camera)
// - summary.json     command, doggy_version, params, pattern {inner_columns, inner_rows,
//                    square_m}, pairs, seed, render {supersampling, blur_sigma_px,
//                    noise_std_grey}
//
// The rig is at yaw 0 with the bearing at rest. Exit status: kExitOk; kExitFailure when an
// output cannot be written; kExitUsage for a bad option or parameter file (no cameras section)
// — nothing written.

#include <cstdint>
#include <filesystem>

#include "camera_calibration_options.hpp"
#include "command.hpp"
#include "common_options.hpp"

namespace doggy::experiments {

inline const std::filesystem::path kRenderBoardsDefaultOutDir = "doggy-out/render-boards";

struct RenderBoardsOptions {
  CommonOptions common{robot::defaultParameterFile(), kRenderBoardsDefaultOutDir};
  ChessboardOptions board{"9x6", 0.06};
  int pairs = 12;
  std::uint64_t seed = 1;
};

Subcommand addRenderBoardsCommand(CLI::App& parent);
int runRenderBoards(const RenderBoardsOptions& options, const CommandStreams& streams);

}  // namespace doggy::experiments
