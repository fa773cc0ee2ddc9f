#include "doggy/perception/chessboard.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>
#include <random>
#include <stdexcept>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "doggy/perception/projection.hpp"
#include "pixel_rays.hpp"

namespace doggy::perception {
namespace {

using detail::interpolate;
using detail::normalisedMap;
using detail::Random;

/// The grey level of the board plane (or the background) along one ray of the camera frame.
double greyAlong(const Eigen::Vector3d& ray, const Eigen::Isometry3d& camera_from_board,
                 const ChessboardPattern& pattern, const RenderSettings& settings) {
  const Eigen::Vector3d normal = camera_from_board.linear().col(2);
  const Eigen::Vector3d origin = camera_from_board.translation();
  const double along = normal.dot(ray);
  if (!std::isfinite(along) || std::abs(along) < 1e-12) return settings.background_grey;
  const double distance = normal.dot(origin) / along;
  if (!(distance > 0.0)) return settings.background_grey;
  const Eigen::Vector3d on_board = camera_from_board.linear().transpose() * (distance * ray - origin);
  const double s = pattern.square_m;
  // Squares are numbered from the outer row and column, which start one square before the first
  // inner corner; square (0, 0) is black.
  const double u = on_board.x() / s + 1.0, v = on_board.y() / s + 1.0;
  const double columns = pattern.inner_columns + 1.0, rows = pattern.inner_rows + 1.0;
  if (u < -1.0 || v < -1.0 || u >= columns + 1.0 || v >= rows + 1.0) return settings.background_grey;
  if (u < 0.0 || v < 0.0 || u >= columns || v >= rows) return settings.white_grey;  // the margin
  const auto parity = (static_cast<long>(std::floor(u)) + static_cast<long>(std::floor(v))) % 2;
  return parity == 0 ? settings.black_grey : settings.white_grey;
}

cv::Mat renderOne(const cv::Mat& map, const robot::CameraParameters& camera, const Eigen::Isometry3d& camera_from_board,
                  const ChessboardPattern& pattern, const RenderSettings& settings) {
  const int width = camera.image_size_px.x(), height = camera.image_size_px.y();
  const int n = std::max(1, settings.supersampling);
  cv::Mat image(height, width, CV_64F);
  for (int row = 0; row < height; ++row) {
    for (int column = 0; column < width; ++column) {
      double sum = 0.0;
      for (int sy = 0; sy < n; ++sy) {
        for (int sx = 0; sx < n; ++sx) {
          const cv::Vec2d x = interpolate(map, column + (sx + 0.5) / n - 0.5, row + (sy + 0.5) / n - 0.5);
          sum += greyAlong(Eigen::Vector3d(x[0], x[1], 1.0), camera_from_board, pattern, settings);
        }
      }
      image.at<double>(row, column) = sum / (n * n);
    }
  }
  return image;
}

}  // namespace

std::string patternProblem(const ChessboardPattern& pattern) {
  if (pattern.inner_columns < 3 || pattern.inner_rows < 3 || pattern.inner_columns > 100 || pattern.inner_rows > 100) {
    return fmt::format("must have 3 to 100 inner corners per side, got {}x{}", pattern.inner_columns,
                       pattern.inner_rows);
  }
  if ((pattern.inner_columns + pattern.inner_rows) % 2 == 0) {
    return fmt::format(
        "one count must be odd and the other even (else a half-turned board looks the same and the corners' "
        "order is ambiguous), got {}x{}",
        pattern.inner_columns, pattern.inner_rows);
  }
  if (!(pattern.square_m > 0.0 && pattern.square_m <= 1.0)) {
    return fmt::format("the square must be in (0, 1] m, got {}", pattern.square_m);
  }
  return {};
}

std::vector<cv::Point3f> boardCorners(const ChessboardPattern& pattern) {
  std::vector<cv::Point3f> corners;
  for (int row = 0; row < pattern.inner_rows; ++row) {
    for (int column = 0; column < pattern.inner_columns; ++column) {
      corners.emplace_back(static_cast<float>(column * pattern.square_m), static_cast<float>(row * pattern.square_m),
                           0.0f);
    }
  }
  return corners;
}

std::vector<cv::Mat> renderChessboards(const PosedCamera& camera, const std::vector<Eigen::Isometry3d>& poses,
                                       const ChessboardPattern& pattern, const RenderSettings& settings,
                                       std::uint64_t seed) {
  const cv::Mat map = normalisedMap(camera.parameters);
  Random random(seed);
  std::vector<cv::Mat> images;
  for (const Eigen::Isometry3d& world_from_board : poses) {
    cv::Mat grey = renderOne(map, camera.parameters, camera.world_from_camera.inverse() * world_from_board, pattern,
                             settings);
    if (settings.blur_sigma_px > 0.0) cv::GaussianBlur(grey, grey, cv::Size(0, 0), settings.blur_sigma_px);
    cv::Mat image(grey.rows, grey.cols, CV_8U);
    for (int row = 0; row < grey.rows; ++row) {
      for (int column = 0; column < grey.cols; ++column) {
        const double value = grey.at<double>(row, column) + settings.noise_std_grey * random.normal();
        image.at<std::uint8_t>(row, column) = static_cast<std::uint8_t>(std::clamp(std::lround(value), 0L, 255L));
      }
    }
    images.push_back(image);
  }
  return images;
}

namespace {

/// True when every point of the board and its margin projects into `camera`'s image with
/// `margin_px` to spare.
bool seesWholeBoard(const PosedCamera& camera, const Eigen::Isometry3d& world_from_board,
                    const ChessboardPattern& pattern, double margin_px) {
  const double s = pattern.square_m;
  const double right = (pattern.inner_columns + 1) * s, bottom = (pattern.inner_rows + 1) * s;
  for (int i = 0; i <= 8; ++i) {  // the outline of the margin, sampled (distortion bends it)
    const double t = i / 8.0;
    for (const Eigen::Vector3d& corner :
         {Eigen::Vector3d(-2 * s + t * (right + 2 * s), -2 * s, 0), Eigen::Vector3d(-2 * s + t * (right + 2 * s), bottom, 0),
          Eigen::Vector3d(-2 * s, -2 * s + t * (bottom + 2 * s), 0), Eigen::Vector3d(right, -2 * s + t * (bottom + 2 * s), 0)}) {
      const std::optional<Projection> p = project(camera, world_from_board * corner);
      if (!p) return false;
      const Eigen::Vector2d& px = p->pixel_px;
      if (px.x() < margin_px || px.y() < margin_px || px.x() > camera.parameters.image_size_px.x() - 1 - margin_px ||
          px.y() > camera.parameters.image_size_px.y() - 1 - margin_px) {
        return false;
      }
    }
  }
  return true;
}

}  // namespace

std::vector<Eigen::Isometry3d> randomBoardPoses(const StereoPose& rig, const ChessboardPattern& pattern, int count,
                                                std::uint64_t seed) {
  constexpr double kDegree = std::numbers::pi / 180.0;
  constexpr int kTriesPerPose = 1000;
  constexpr double kMarginPx = 8.0;
  Random random(seed);
  const Eigen::Vector3d board_centre((pattern.inner_columns - 1) * pattern.square_m / 2.0,
                                     (pattern.inner_rows - 1) * pattern.square_m / 2.0, 0.0);
  const robot::CameraParameters& left = rig.left.parameters;
  std::vector<Eigen::Isometry3d> poses;
  for (int index = 0; index < count; ++index) {
    bool found = false;
    for (int attempt = 0; attempt < kTriesPerPose && !found; ++attempt) {
      // The board's centre on the ray of a random pixel of the left image, at a random depth.
      const Eigen::Vector2d pixel(random.uniform(0.15, 0.85) * left.image_size_px.x(),
                                  random.uniform(0.15, 0.85) * left.image_size_px.y());
      const double depth_m = random.uniform(0.8, 2.2);
      const Eigen::Vector2d x = (pixel - left.principal_point_px).cwiseQuotient(left.focal_length_px);
      const Eigen::Matrix3d turn = (Eigen::AngleAxisd(random.uniform(-35, 35) * kDegree, Eigen::Vector3d::UnitX()) *
                                    Eigen::AngleAxisd(random.uniform(-35, 35) * kDegree, Eigen::Vector3d::UnitY()) *
                                    Eigen::AngleAxisd(random.uniform(-15, 15) * kDegree, Eigen::Vector3d::UnitZ()))
                                       .toRotationMatrix();
      Eigen::Isometry3d left_from_board = Eigen::Isometry3d::Identity();
      left_from_board.linear() = turn;
      left_from_board.translation() = depth_m * x.homogeneous() - turn * board_centre;
      const Eigen::Isometry3d world_from_board = rig.left.world_from_camera * left_from_board;
      found = seesWholeBoard(rig.left, world_from_board, pattern, kMarginPx) &&
              seesWholeBoard(rig.right, world_from_board, pattern, kMarginPx);
      if (found) poses.push_back(world_from_board);
    }
    if (!found) {
      throw std::runtime_error(fmt::format("no pose of a {}x{} board of {} m squares found that both cameras see whole",
                                           pattern.inner_columns, pattern.inner_rows, pattern.square_m));
    }
  }
  return poses;
}

}  // namespace doggy::perception
