#include "doggy/perception/background_warp.hpp"

#include <cmath>
#include <optional>
#include <stdexcept>
#include <vector>

#include "doggy/perception/projection.hpp"

namespace doggy::perception {
namespace {

constexpr double kMaxNormalisedRadiusSquared = 4.0;
constexpr float kOutside = -1e6f;

/// The rigid motion between the two cameras, as it acts on a unit ray of `to`.
struct ViewMotion {
  /// A point along the unit ray n of `to` at distance d, in `from` coordinates and divided by d:
  /// R_from_to n + R_Wfrom^T (c_to − c_from) / d (d = ∞ drops the translation: directions only).
  Eigen::Matrix3d from_from_to;
  Eigen::Vector3d baseline_per_distance;
  const robot::CameraParameters* from_camera;

  /// The pixel of `from` that sees what the normalised ray (x, y) of `to` sees, or (kOutside,
  /// kOutside): behind `from`, a NaN ray, or beyond 63° off its axis, where the distortion
  /// polynomial has no meaning (the image corners are at 39°).
  cv::Vec2f pixelOf(const cv::Vec2d& normalised_to) const {
    const Eigen::Vector3d ray = Eigen::Vector3d(normalised_to[0], normalised_to[1], 1.0).normalized();
    const Eigen::Vector3d p = from_from_to * ray + baseline_per_distance;
    const Eigen::Vector2d normalised(p.x() / p.z(), p.y() / p.z());
    if (!(p.z() > 1e-6 && normalised.squaredNorm() < kMaxNormalisedRadiusSquared)) return {kOutside, kOutside};
    const Eigen::Vector2d pixel = distortToPixel(*from_camera, normalised);
    return {static_cast<float>(pixel.x()), static_cast<float>(pixel.y())};
  }
};

ViewMotion viewMotion(const PosedCamera& from, const PosedCamera& to, const cv::Mat& to_grid, double scene_distance_m) {
  const int width = to.parameters.image_size_px.x(), height = to.parameters.image_size_px.y();
  if (to_grid.type() != CV_64FC2 || to_grid.cols != width || to_grid.rows != height || !(scene_distance_m > 0.0)) {
    throw std::invalid_argument("viewWarpMaps: the grid is not the camera's, or the distance is not positive");
  }
  const Eigen::Matrix3d from_rotation_T = from.world_from_camera.linear().transpose();
  return {from_rotation_T * to.world_from_camera.linear(),
          from_rotation_T * (to.world_from_camera.translation() - from.world_from_camera.translation()) /
              scene_distance_m,
          &from.parameters};
}

/// The exact maps over the pixels [column_begin, column_end) × [row_begin, row_end).
void exactBlock(const ViewMotion& motion, const cv::Mat& to_grid, cv::Mat& map_x_px, cv::Mat& map_y_px,
                int column_begin, int column_end, int row_begin, int row_end) {
  for (int row = row_begin; row < row_end; ++row) {
    const auto* cell = to_grid.ptr<cv::Vec2d>(row);
    auto* mx = map_x_px.ptr<float>(row);
    auto* my = map_y_px.ptr<float>(row);
    for (int column = column_begin; column < column_end; ++column) {
      const cv::Vec2f pixel = motion.pixelOf(cell[column]);
      mx[column] = pixel[0];
      my[column] = pixel[1];
    }
  }
}

/// The lattice's coordinates along one axis of `size` pixels: every `spacing` pixels from 0,
/// and the last pixel.
std::vector<int> latticeNodes(int size, int spacing) {
  std::vector<int> nodes;
  for (int at = 0; at < size - 1; at += spacing) nodes.push_back(at);
  nodes.push_back(size - 1);
  return nodes;
}

/// The exact maps at the lattice's nodes (rows: `rows`, columns: `columns`).
struct LatticeMaps {
  std::vector<int> columns, rows;
  cv::Mat x_px, y_px;  // CV_32FC1, rows.size() × columns.size()
  cv::Mat cell_outside;  // CV_8UC1, one fewer each way: a corner of the cell is outside

  bool outside(int node_row, int node_column) const { return x_px.at<float>(node_row, node_column) == kOutside; }
  void markCellsOutside() {
    cell_outside.create(x_px.rows - 1, x_px.cols - 1, CV_8UC1);
    for (int j = 0; j < cell_outside.rows; ++j) {
      for (int i = 0; i < cell_outside.cols; ++i) {
        cell_outside.at<unsigned char>(j, i) =
            outside(j, i) || outside(j, i + 1) || outside(j + 1, i) || outside(j + 1, i + 1) ? 1 : 0;
      }
    }
  }
};

LatticeMaps latticeMaps(const ViewMotion& motion, const cv::Mat& to_grid, int spacing_px) {
  LatticeMaps lattice{latticeNodes(to_grid.cols, spacing_px), latticeNodes(to_grid.rows, spacing_px), {}, {}, {}};
  const int node_columns = static_cast<int>(lattice.columns.size()), node_rows = static_cast<int>(lattice.rows.size());
  lattice.x_px.create(node_rows, node_columns, CV_32FC1);
  lattice.y_px.create(node_rows, node_columns, CV_32FC1);
  for (int j = 0; j < node_rows; ++j) {
    for (int i = 0; i < node_columns; ++i) {
      const cv::Vec2f pixel = motion.pixelOf(to_grid.at<cv::Vec2d>(lattice.rows[static_cast<std::size_t>(j)],
                                                                   lattice.columns[static_cast<std::size_t>(i)]));
      lattice.x_px.at<float>(j, i) = pixel[0];
      lattice.y_px.at<float>(j, i) = pixel[1];
    }
  }
  lattice.markCellsOutside();
  return lattice;
}

/// The lattice's maps interpolated down to one pixel row (between node rows `node_row` and
/// `node_row` + 1), at the node columns.
void nodeColumnsAtRow(const LatticeMaps& lattice, int node_row, double row_fraction, std::vector<double>& x_px,
                      std::vector<double>& y_px) {
  const auto* x_top = lattice.x_px.ptr<float>(node_row);
  const auto* x_bottom = lattice.x_px.ptr<float>(node_row + 1);
  const auto* y_top = lattice.y_px.ptr<float>(node_row);
  const auto* y_bottom = lattice.y_px.ptr<float>(node_row + 1);
  for (std::size_t i = 0; i < x_px.size(); ++i) {
    x_px[i] = (1.0 - row_fraction) * static_cast<double>(x_top[i]) + row_fraction * static_cast<double>(x_bottom[i]);
    y_px[i] = (1.0 - row_fraction) * static_cast<double>(y_top[i]) + row_fraction * static_cast<double>(y_bottom[i]);
  }
}

/// Pixels [left, end) of one row, linear between the row's values at the cell's node columns
/// (double arithmetic: the float rounding of the result is the only one, as in the exact maps).
void linearCellRow(double x_left, double x_right, double y_left, double y_right, int left, int right, int end,
                   float* map_x_px, float* map_y_px) {
  const double per_column = 1.0 / (right - left);
  const double x_step = (x_right - x_left) * per_column, y_step = (y_right - y_left) * per_column;
  for (int column = left; column < end; ++column) {
    const double offset = column - left;
    map_x_px[column] = static_cast<float>(x_left + offset * x_step);
    map_y_px[column] = static_cast<float>(y_left + offset * y_step);
  }
}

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
  const ViewMotion motion = viewMotion(from, to, to_grid, scene_distance_m);
  map_x_px.create(to_grid.rows, to_grid.cols, CV_32FC1);
  map_y_px.create(to_grid.rows, to_grid.cols, CV_32FC1);
  exactBlock(motion, to_grid, map_x_px, map_y_px, 0, to_grid.cols, 0, to_grid.rows);
}

void interpolatedViewWarpMaps(const PosedCamera& from, const PosedCamera& to, const cv::Mat& to_grid,
                              cv::Mat& map_x_px, cv::Mat& map_y_px, double scene_distance_m, int node_spacing_px) {
  if (node_spacing_px < 1) throw std::invalid_argument("interpolatedViewWarpMaps: the node spacing must be positive");
  const ViewMotion motion = viewMotion(from, to, to_grid, scene_distance_m);
  map_x_px.create(to_grid.rows, to_grid.cols, CV_32FC1);
  map_y_px.create(to_grid.rows, to_grid.cols, CV_32FC1);
  if (to_grid.rows < 2 || to_grid.cols < 2) {  // no cells
    exactBlock(motion, to_grid, map_x_px, map_y_px, 0, to_grid.cols, 0, to_grid.rows);
    return;
  }
  const LatticeMaps lattice = latticeMaps(motion, to_grid, node_spacing_px);
  const int cell_rows = static_cast<int>(lattice.rows.size()) - 1;
  const int cell_columns = static_cast<int>(lattice.columns.size()) - 1;
  std::vector<double> row_x_px(lattice.columns.size()), row_y_px(lattice.columns.size());
  for (int j = 0; j < cell_rows; ++j) {
    const int top = lattice.rows[static_cast<std::size_t>(j)], bottom = lattice.rows[static_cast<std::size_t>(j) + 1];
    const int row_end = j + 1 == cell_rows ? bottom + 1 : bottom;
    for (int row = top; row < row_end; ++row) {
      nodeColumnsAtRow(lattice, j, static_cast<double>(row - top) / (bottom - top), row_x_px, row_y_px);
      auto* mx = map_x_px.ptr<float>(row);
      auto* my = map_y_px.ptr<float>(row);
      const auto* cell_outside = lattice.cell_outside.ptr<unsigned char>(j);
      for (int i = 0; i < cell_columns; ++i) {
        const auto at = static_cast<std::size_t>(i);
        const int left = lattice.columns[at], right = lattice.columns[at + 1];
        const int end = i + 1 == cell_columns ? right + 1 : right;
        if (cell_outside[i] != 0) {
          // The edge of the region where the warp has meaning runs through the cell: exact there.
          exactBlock(motion, to_grid, map_x_px, map_y_px, left, end, row, row + 1);
        } else {
          linearCellRow(row_x_px[at], row_x_px[at + 1], row_y_px[at], row_y_px[at + 1], left, right, end, mx, my);
        }
      }
    }
  }
}

}  // namespace doggy::perception
