#pragma once
// The camera model (OpenCV's pinhole model with radial and tangential distortion) and what the
// ball detector needs of it: a world point's pixel with its Jacobian, a pixel's ray, and the
// image radius of a sphere. docs/perception.md has the equations.

#include <optional>

#include <Eigen/Core>

#include "doggy/perception/camera_geometry.hpp"
#include "doggy/robot/parameters.hpp"

namespace doggy::perception {

/// A world point's image in one camera.
struct Projection {
  Eigen::Vector2d pixel_px = Eigen::Vector2d::Zero();
  /// ∂pixel/∂point_W, px per m (the distortion included).
  Eigen::Matrix<double, 2, 3> jacobian_px_per_m = Eigen::Matrix<double, 2, 3>::Zero();
  double depth_m = 0.0;  ///< the point's z in the camera frame
};

/// The smallest depth project() accepts: closer points (or points behind the camera) have no
/// usable image.
inline constexpr double kMinimumDepth_m = 1e-6;

/// Distortion of normalised coordinates (x', y') = (X/Z, Y/Z) to pixels, u = f_x x'' + c_x,
/// v = f_y y'' + c_y; `jacobian` (optional) receives ∂(u, v)/∂(x', y').
Eigen::Vector2d distortToPixel(const robot::CameraParameters& camera, const Eigen::Vector2d& normalised,
                               Eigen::Matrix2d* jacobian = nullptr);

/// The normalised coordinates (x', y') whose distorted image is `pixel_px` (Newton's method on
/// distortToPixel); nothing when it does not converge (far outside the lens' valid field).
std::optional<Eigen::Vector2d> pixelToNormalised(const robot::CameraParameters& camera,
                                                 const Eigen::Vector2d& pixel_px);

/// The pixel of a world point and ∂pixel/∂point_W; nothing for a point less than
/// kMinimumDepth_m in front of the camera.
std::optional<Projection> project(const PosedCamera& camera, const Eigen::Vector3d& point_W_m);

/// True when the pixel lies inside the image, [0, width) × [0, height) (pixel centres at
/// integer coordinates, OpenCV's convention).
bool isInImage(const robot::CameraParameters& camera, const Eigen::Vector2d& pixel_px);

/// The unit direction, in world coordinates, of the ray through `pixel_px`; nothing where
/// pixelToNormalised fails.
std::optional<Eigen::Vector3d> pixelRay_W(const PosedCamera& camera, const Eigen::Vector2d& pixel_px);

/// The image radius, in px, of a sphere of `radius_m` centred at `centre_W_m`: half the mean of
/// the outline's widths along the two image axes through the projected centre (the outline is
/// the tangent cone of half-angle asin(r/d), projected with the distortion). On the optical axis
/// without distortion it is f·tan(asin(r/d)). Nothing when the camera is inside the sphere or
/// the outline is not in front of the camera.
std::optional<double> sphereImageRadius_px(const PosedCamera& camera, const Eigen::Vector3d& centre_W_m,
                                           double radius_m);

}  // namespace doggy::perception
