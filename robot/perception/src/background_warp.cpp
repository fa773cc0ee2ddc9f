#include "doggy/perception/background_warp.hpp"

#include <cmath>
#include <optional>
#include <stdexcept>

#include "doggy/perception/projection.hpp"

namespace doggy::perception {
namespace {

constexpr double kMaxNormalisedRadiusSquared = 4.0;

}  // namespace

cv::Mat normalisedPixelGrid(const robot::CameraParameters& camera) {
  cv::Mat grid(camera.image_size_px.y(), camera.image_size_px.x(), CV_64FC2);
  for (int row = 0; row < grid.rows; ++row) {
    auto* cell = grid.ptr<cv::Vec2d>(row);
    for (int column = 0; column < grid.cols; ++column) {
      const std::optional<Eigen::Vector2d> x = pixelToNormalised(camera, {column, row});
      cell[column] = x ? cv::Vec2d(x->x(), x->y()) : cv::Vec2d(NAN, NAN);
    }
  }
  return grid;
}

void viewWarpMaps(const PosedCamera& from, const PosedCamera& to, const cv::Mat& to_grid, cv::Mat& map_x_px,
                  cv::Mat& map_y_px, double scene_distance_m) {
  const int width = to.parameters.image_size_px.x(), height = to.parameters.image_size_px.y();
  if (to_grid.type() != CV_64FC2 || to_grid.cols != width || to_grid.rows != height || !(scene_distance_m > 0.0)) {
    throw std::invalid_argument("viewWarpMaps: the grid is not the camera's, or the distance is not positive");
  }
  // A point along the unit ray n of `to` at distance d, in `from` coordinates and divided by d:
  // R_from_to n + R_Wfrom^T (c_to − c_from) / d (d = ∞ drops the translation: directions only).
  const Eigen::Matrix3d from_from_to = from.world_from_camera.linear().transpose() * to.world_from_camera.linear();
  const Eigen::Vector3d baseline_per_distance =
      from.world_from_camera.linear().transpose() *
      (to.world_from_camera.translation() - from.world_from_camera.translation()) / scene_distance_m;
  map_x_px.create(height, width, CV_32FC1);
  map_y_px.create(height, width, CV_32FC1);
  constexpr float kOutside = -1e6f;
  for (int row = 0; row < height; ++row) {
    const auto* cell = to_grid.ptr<cv::Vec2d>(row);
    auto* mx = map_x_px.ptr<float>(row);
    auto* my = map_y_px.ptr<float>(row);
    for (int column = 0; column < width; ++column) {
      const Eigen::Vector3d ray = Eigen::Vector3d(cell[column][0], cell[column][1], 1.0).normalized();
      const Eigen::Vector3d p = from_from_to * ray + baseline_per_distance;
      const Eigen::Vector2d normalised(p.x() / p.z(), p.y() / p.z());
      // Behind `from`, a NaN ray, or beyond 63° off its axis, where the distortion polynomial
      // has no meaning (the image corners are at 39°).
      if (!(p.z() > 1e-6 && normalised.squaredNorm() < kMaxNormalisedRadiusSquared)) {
        mx[column] = my[column] = kOutside;
        continue;
      }
      const Eigen::Vector2d pixel = distortToPixel(from.parameters, normalised);
      mx[column] = static_cast<float>(pixel.x());
      my[column] = static_cast<float>(pixel.y());
    }
  }
}

}  // namespace doggy::perception
