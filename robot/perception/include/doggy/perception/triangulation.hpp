#pragma once
// Stereo geometry of a left/right pixel pair: the world point both pixels see, with its
// covariance, and the epipolar distance that tells whether two detections can be one ball.
// docs/perception.md has the equations.

#include <optional>

#include <Eigen/Core>

#include "doggy/perception/camera_geometry.hpp"

namespace doggy::perception {

/// A triangulated point.
struct Triangulation {
  Eigen::Vector3d point_W_m = Eigen::Vector3d::Zero();
  /// First-order covariance σ² (JᵀJ)⁻¹ for independent pixel noise of σ per coordinate, with J
  /// the 4 × 3 Jacobian of both cameras' pixels at the point, m².
  Eigen::Matrix3d covariance_m2 = Eigen::Matrix3d::Zero();
  /// RMS of the four pixel residuals at the point (0 for a pair that meets exactly), px.
  double reprojection_rms_px = 0.0;
  int iterations = 0;  ///< Gauss–Newton iterations after the midpoint start
};

/// The world point seen at `left_px` by `rig.left` and at `right_px` by `rig.right`: the midpoint
/// of the two rays' closest approach, refined by Gauss–Newton on the pixel reprojection error.
/// `sigma_px` (> 0) is the pixel noise per coordinate the covariance is for. Nothing when a pixel
/// cannot be undistorted, the rays are parallel or meet behind a camera, or the refinement does
/// not converge.
std::optional<Triangulation> triangulate(const StereoPose& rig, const Eigen::Vector2d& left_px,
                                         const Eigen::Vector2d& right_px, double sigma_px);

/// The distance, in px, of `right_px` from the epipolar line of `left_px` in the right image,
/// measured in the right camera's distortion-free pixel coordinates (both pixels undistorted
/// first): 0 for a pair that sees one point, whatever its depth. Nothing when a pixel cannot be
/// undistorted.
std::optional<double> epipolarDistance_px(const StereoPose& rig, const Eigen::Vector2d& left_px,
                                          const Eigen::Vector2d& right_px);

/// The essential matrix E = [t]× R of the pair (x_R = R x_L + t, camera coordinates): for
/// normalised homogeneous coordinates of one point, x̃_Rᵀ E x̃_L = 0.
Eigen::Matrix3d essentialMatrix(const StereoPose& rig);

}  // namespace doggy::perception
