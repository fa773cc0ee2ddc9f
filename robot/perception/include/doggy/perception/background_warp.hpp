#pragma once
// Carrying an image into the view of a camera that moved: for each pixel of the new view, the
// pixel of the old view that saw the same scene point. The detector warps its running background
// with it when the yaw pans the rig (detection.hpp), the renderer smears its background over the
// exposure with it (scene_renderer.hpp).
//
// The distortion is handled as the renderer and the detector treat it everywhere: a pixel is
// undistorted to its normalised ray (pixelToNormalised, once per pixel), the ray is moved, and the
// point is distorted into the old camera (distortToPixel). For a pure rotation R (old camera from
// new camera) and a scene at infinity this is the infinite homography K R K⁻¹ between the
// undistorted images. The cameras also translate as the yaw turns (they sit off the yaw axis): a
// point at a finite distance then moves by its parallax, which the warp gets right for points at
// the assumed `scene_distance_m` from the new camera's centre.

#include <limits>

#include <opencv2/core.hpp>

#include "doggy/perception/camera_geometry.hpp"
#include "doggy/robot/parameters.hpp"

namespace doggy::perception {

/// The normalised coordinates (x/z, y/z) of every pixel centre of `camera` (CV_64FC2, the image's
/// size; NaN where the distortion cannot be inverted).
cv::Mat normalisedPixelGrid(const robot::CameraParameters& camera);

/// The maps (CV_32FC1, `to`'s image size, for cv::remap) from the pixels of the camera `to` to
/// those of the camera `from` that see the same point, the scene being at `scene_distance_m`
/// along each ray from `to`'s centre (infinity: directions only, the infinite homography).
/// `to_grid` is normalisedPixelGrid(to.parameters). A pixel whose point is behind `from` maps to
/// (−1e6, −1e6), outside any image.
void viewWarpMaps(const PosedCamera& from, const PosedCamera& to, const cv::Mat& to_grid, cv::Mat& map_x_px,
                  cv::Mat& map_y_px, double scene_distance_m = std::numeric_limits<double>::infinity());

/// The default lattice spacing of interpolatedViewWarpMaps: within 2e-3 px of the exact maps
/// for a frame's turn at 3 rad/s (test_moving_camera; 6e-3 px at 8 px), with a 16th of the
/// exact maps' projections.
constexpr int kWarpNodeSpacing_px = 4;

/// viewWarpMaps computed exactly only on a lattice of pixels every `node_spacing_px` (and the
/// last row and column), bilinear in between: the maps are smooth (a rotation and a mild
/// distortion), so a cell's interior is within a small fraction of a pixel of the exact maps
/// at a fraction of the cost. A cell with a corner outside (behind `from`, or too far off its
/// axis) is computed exactly pixel by pixel, so that the maps' edge stays where it was.
void interpolatedViewWarpMaps(const PosedCamera& from, const PosedCamera& to, const cv::Mat& to_grid,
                              cv::Mat& map_x_px, cv::Mat& map_y_px,
                              double scene_distance_m = std::numeric_limits<double>::infinity(),
                              int node_spacing_px = kWarpNodeSpacing_px);

}  // namespace doggy::perception
