#include "pixel_rays.hpp"

#include <algorithm>
#include <optional>

#include "doggy/perception/projection.hpp"

namespace doggy::perception::detail {

cv::Mat normalisedMap(const robot::CameraParameters& camera) {
  const int width = camera.image_size_px.x() + 2, height = camera.image_size_px.y() + 2;
  cv::Mat map(height, width, CV_64FC2);
  for (int row = 0; row < height; ++row) {
    for (int column = 0; column < width; ++column) {
      const std::optional<Eigen::Vector2d> x = pixelToNormalised(camera, {column - 1.0, row - 1.0});
      map.at<cv::Vec2d>(row, column) = x ? cv::Vec2d(x->x(), x->y()) : cv::Vec2d(NAN, NAN);
    }
  }
  return map;
}

cv::Vec2d interpolate(const cv::Mat& map, double x, double y) {
  // Map index = pixel + 1; x, y ∈ [−0.5, size − 0.5] keep the four neighbours inside the map.
  const double mx = x + 1.0, my = y + 1.0;
  const int ix = std::clamp(static_cast<int>(std::floor(mx)), 0, map.cols - 2);
  const int iy = std::clamp(static_cast<int>(std::floor(my)), 0, map.rows - 2);
  const double fx = mx - ix, fy = my - iy;
  const cv::Vec2d top = (1.0 - fx) * map.at<cv::Vec2d>(iy, ix) + fx * map.at<cv::Vec2d>(iy, ix + 1);
  const cv::Vec2d bottom = (1.0 - fx) * map.at<cv::Vec2d>(iy + 1, ix) + fx * map.at<cv::Vec2d>(iy + 1, ix + 1);
  return (1.0 - fy) * top + fy * bottom;
}

}  // namespace doggy::perception::detail
