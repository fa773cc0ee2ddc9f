#include "doggy/perception/projection.hpp"

#include <array>
#include <cmath>

namespace doggy::perception {
namespace {

constexpr int kMaxNewtonIterations = 30;
constexpr double kNewtonTolerance = 1e-14;  // in normalised coordinates: ~1e-11 px

}  // namespace

Eigen::Vector2d distortToPixel(const robot::CameraParameters& camera, const Eigen::Vector2d& normalised,
                               Eigen::Matrix2d* jacobian) {
  const auto& d = camera.distortion_k1_k2_p1_p2_k3;
  const double k1 = d[0], k2 = d[1], p1 = d[2], p2 = d[3], k3 = d[4];
  const double x = normalised.x(), y = normalised.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
  const double yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
  const Eigen::Vector2d& f = camera.focal_length_px;
  if (jacobian != nullptr) {
    const double radial_slope = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2);  // ∂radial/∂r²
    const double cross = 2.0 * x * y * radial_slope + 2.0 * p1 * x + 2.0 * p2 * y;
    Eigen::Matrix2d distortion;
    distortion << radial + 2.0 * x * x * radial_slope + 2.0 * p1 * y + 6.0 * p2 * x, cross,  //
        cross, radial + 2.0 * y * y * radial_slope + 6.0 * p1 * y + 2.0 * p2 * x;
    *jacobian = f.asDiagonal() * distortion;
  }
  return {f.x() * xd + camera.principal_point_px.x(), f.y() * yd + camera.principal_point_px.y()};
}

std::optional<Eigen::Vector2d> pixelToNormalised(const robot::CameraParameters& camera,
                                                 const Eigen::Vector2d& pixel_px) {
  // Start at the undistorted pinhole answer; the distortion is a small change of it.
  Eigen::Vector2d x = (pixel_px - camera.principal_point_px).cwiseQuotient(camera.focal_length_px);
  for (int iteration = 0; iteration < kMaxNewtonIterations; ++iteration) {
    Eigen::Matrix2d jacobian;
    const Eigen::Vector2d residual = distortToPixel(camera, x, &jacobian) - pixel_px;
    const Eigen::Vector2d step = jacobian.partialPivLu().solve(residual);
    if (!step.allFinite()) return std::nullopt;
    x -= step;
    if (step.norm() < kNewtonTolerance) return x;
  }
  // No convergence: accept only a residual below a thousandth of a pixel.
  if ((distortToPixel(camera, x) - pixel_px).norm() < 1e-3) return x;
  return std::nullopt;
}

std::optional<Projection> project(const PosedCamera& camera, const Eigen::Vector3d& point_W_m) {
  const Eigen::Matrix3d camera_from_world = camera.world_from_camera.linear().transpose();
  const Eigen::Vector3d p = camera_from_world * (point_W_m - camera.world_from_camera.translation());
  if (!(p.z() >= kMinimumDepth_m)) return std::nullopt;
  const double inverse_depth = 1.0 / p.z();
  const Eigen::Vector2d normalised(p.x() * inverse_depth, p.y() * inverse_depth);
  Projection out;
  Eigen::Matrix2d pixel_per_normalised;
  out.pixel_px = distortToPixel(camera.parameters, normalised, &pixel_per_normalised);
  Eigen::Matrix<double, 2, 3> normalised_per_point;  // ∂(X/Z, Y/Z)/∂(X, Y, Z)
  normalised_per_point << inverse_depth, 0.0, -normalised.x() * inverse_depth,  //
      0.0, inverse_depth, -normalised.y() * inverse_depth;
  out.jacobian_px_per_m = pixel_per_normalised * normalised_per_point * camera_from_world;
  out.depth_m = p.z();
  return out;
}

bool isInImage(const robot::CameraParameters& camera, const Eigen::Vector2d& pixel_px) {
  // Pixel centres at integers: the image covers [−0.5, size − 0.5) in each axis.
  return pixel_px.x() >= -0.5 && pixel_px.y() >= -0.5 && pixel_px.x() < camera.image_size_px.x() - 0.5 &&
         pixel_px.y() < camera.image_size_px.y() - 0.5;
}

std::optional<Eigen::Vector3d> pixelRay_W(const PosedCamera& camera, const Eigen::Vector2d& pixel_px) {
  const std::optional<Eigen::Vector2d> normalised = pixelToNormalised(camera.parameters, pixel_px);
  if (!normalised) return std::nullopt;
  return (camera.world_from_camera.linear() * normalised->homogeneous()).normalized();
}

std::optional<double> sphereImageRadius_px(const PosedCamera& camera, const Eigen::Vector3d& centre_W_m,
                                           double radius_m) {
  const Eigen::Vector3d camera_centre = camera.world_from_camera.translation();
  const Eigen::Vector3d to_centre = centre_W_m - camera_centre;
  const double distance_m = to_centre.norm();
  if (!(radius_m > 0.0 && distance_m > radius_m)) return std::nullopt;
  const std::optional<Projection> centre = project(camera, centre_W_m);
  if (!centre) return std::nullopt;
  // The outline is the circle of tangent rays at half-angle α = asin(r/d) about the centre ray;
  // take its points in the planes of the camera's x and y axes through the centre ray.
  const double half_angle = std::asin(radius_m / distance_m);
  const Eigen::Vector3d axis = to_centre / distance_m;
  double width_sum_px = 0.0;
  for (int image_axis = 0; image_axis < 2; ++image_axis) {
    const Eigen::Vector3d across =
        axis.cross(camera.world_from_camera.linear().col(image_axis)).normalized();  // ⟂ to the axis
    std::array<Eigen::Vector2d, 2> ends;
    for (int side = 0; side < 2; ++side) {
      const Eigen::AngleAxisd turn(side == 0 ? half_angle : -half_angle, across);
      const std::optional<Projection> end = project(camera, camera_centre + distance_m * (turn * axis));
      if (!end) return std::nullopt;
      ends[static_cast<std::size_t>(side)] = end->pixel_px;
    }
    width_sum_px += (ends[0] - ends[1]).norm();
  }
  return width_sum_px / 4.0;
}

}  // namespace doggy::perception
