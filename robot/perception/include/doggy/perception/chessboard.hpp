#pragma once
// Chessboards for the stereo calibration: the pattern, its corners, and a renderer that draws a
// board as a known camera sees it at a known pose. The renderer is the calibration's ground truth
// (tests, `doggy render-boards`): each pixel is traced back through the camera model (the
// distortion inverted by Newton's method) onto the board plane, averaged over sub-pixel samples,
// then blurred and given noise; so the image is as sharp and as distorted as the model says.

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "doggy/perception/camera_geometry.hpp"

namespace doggy::perception {

/// A chessboard of `inner_columns` × `inner_rows` inner corners (OpenCV's pattern size) and
/// squares of `square_m`; it has (columns + 1) × (rows + 1) squares and a white margin of one
/// square. The board frame B: origin at the first inner corner, x along a row, y down the
/// columns, z into the board (the printed side faces −z).
struct ChessboardPattern {
  int inner_columns = 0;
  int inner_rows = 0;
  double square_m = 0.0;
};

/// Why `pattern` cannot be used, or "": at least 3 × 3 inner corners, at most 100 per side, a
/// square in (0, 1] m, and one count odd and the other even (then the board is not symmetric
/// under a half turn, and every image names its corners in the same order).
std::string patternProblem(const ChessboardPattern& pattern);

/// The inner corners in the board frame, row by row (OpenCV's order): (c s, r s, 0).
std::vector<cv::Point3f> boardCorners(const ChessboardPattern& pattern);

/// Image quality of a rendered board.
struct RenderSettings {
  int supersampling = 4;         ///< samples per pixel along each axis
  double blur_sigma_px = 0.6;    ///< Gaussian blur (lens and sensor), px
  double noise_std_grey = 2.0;   ///< white noise on the 0–255 grey levels
  double black_grey = 30.0;      ///< printed black
  double white_grey = 220.0;     ///< paper
  double background_grey = 110.0;
};

/// Renders the board at `world_from_board` as `camera` sees it, in each of `poses`: 8-bit grey
/// images of the camera's size. Deterministic: the noise is drawn from `seed` (one stream for
/// all images, in order).
std::vector<cv::Mat> renderChessboards(const PosedCamera& camera, const std::vector<Eigen::Isometry3d>& poses,
                                       const ChessboardPattern& pattern, const RenderSettings& settings,
                                       std::uint64_t seed);

/// `count` board poses (world_from_board) that both cameras of `rig` see whole, with a margin:
/// 0.8–2.2 m in front of the left camera, spread over its image, tilted by up to 35° about the
/// image axes and turned by up to 15°, as one waves a board in front of a rig. Drawn from
/// `seed`; throws std::runtime_error when the rig sees no common region for the board.
std::vector<Eigen::Isometry3d> randomBoardPoses(const StereoPose& rig, const ChessboardPattern& pattern, int count,
                                                std::uint64_t seed);

}  // namespace doggy::perception
