#include "doggy/perception/triangulation.hpp"

#include <cmath>

#include <Eigen/Dense>

#include "doggy/perception/projection.hpp"

namespace doggy::perception {
namespace {

constexpr int kMaxIterations = 20;
constexpr double kStepTolerance_m = 1e-12;
// Rays closer to parallel than this (sin of the angle between them) give no depth.
constexpr double kMinimumRaySine = 1e-9;

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return s;
}

/// The midpoint of the closest approach of the rays c_L + s d_L and c_R + t d_R (s, t > 0).
std::optional<Eigen::Vector3d> rayMidpoint(const Eigen::Vector3d& c_left, const Eigen::Vector3d& d_left,
                                           const Eigen::Vector3d& c_right, const Eigen::Vector3d& d_right) {
  const double cosine = d_left.dot(d_right);
  const double sine2 = 1.0 - cosine * cosine;  // the directions are unit vectors
  if (!(sine2 > kMinimumRaySine * kMinimumRaySine)) return std::nullopt;
  const Eigen::Vector3d w = c_left - c_right;
  const double s = (cosine * d_right.dot(w) - d_left.dot(w)) / sine2;
  const double t = (d_right.dot(w) - cosine * d_left.dot(w)) / sine2;
  if (!(s > 0.0 && t > 0.0)) return std::nullopt;
  return 0.5 * ((c_left + s * d_left) + (c_right + t * d_right));
}

struct Linearised {
  Eigen::Vector4d residual_px;
  Eigen::Matrix<double, 4, 3> jacobian;
};

std::optional<Linearised> linearise(const StereoPose& rig, const Eigen::Vector3d& point, const Eigen::Vector2d& left_px,
                                    const Eigen::Vector2d& right_px) {
  const std::optional<Projection> left = project(rig.left, point);
  const std::optional<Projection> right = project(rig.right, point);
  if (!left || !right) return std::nullopt;
  Linearised out;
  out.residual_px << left->pixel_px - left_px, right->pixel_px - right_px;
  out.jacobian << left->jacobian_px_per_m, right->jacobian_px_per_m;
  return out;
}

}  // namespace

std::optional<Triangulation> triangulate(const StereoPose& rig, const Eigen::Vector2d& left_px,
                                         const Eigen::Vector2d& right_px, double sigma_px) {
  const std::optional<Eigen::Vector3d> ray_left = pixelRay_W(rig.left, left_px);
  const std::optional<Eigen::Vector3d> ray_right = pixelRay_W(rig.right, right_px);
  if (!ray_left || !ray_right) return std::nullopt;
  std::optional<Eigen::Vector3d> start = rayMidpoint(rig.left.world_from_camera.translation(), *ray_left,
                                                     rig.right.world_from_camera.translation(), *ray_right);
  if (!start) return std::nullopt;
  Triangulation out;
  out.point_W_m = *start;
  // The midpoint minimises distances in space, not in the image; Gauss–Newton moves it to the
  // point whose pixels are closest to the measured ones (the maximum-likelihood point).
  for (; out.iterations <= kMaxIterations; ++out.iterations) {
    const std::optional<Linearised> at = linearise(rig, out.point_W_m, left_px, right_px);
    if (!at) return std::nullopt;
    const Eigen::Matrix3d normal = at->jacobian.transpose() * at->jacobian;
    const Eigen::Vector3d step = normal.ldlt().solve(at->jacobian.transpose() * at->residual_px);
    if (!step.allFinite()) return std::nullopt;
    if (step.norm() < kStepTolerance_m * std::max(1.0, out.point_W_m.norm())) break;
    out.point_W_m -= step;
  }
  if (out.iterations > kMaxIterations) return std::nullopt;
  const std::optional<Linearised> final_state = linearise(rig, out.point_W_m, left_px, right_px);
  if (!final_state) return std::nullopt;
  const Eigen::Matrix3d normal = final_state->jacobian.transpose() * final_state->jacobian;
  out.covariance_m2 = sigma_px * sigma_px * normal.inverse();
  out.reprojection_rms_px = std::sqrt(final_state->residual_px.squaredNorm() / 4.0);
  return out;
}

Eigen::Matrix3d essentialMatrix(const StereoPose& rig) {
  // x_R = R x_L + t with T_R_L = T_R_W T_W_L.
  const Eigen::Isometry3d right_from_left = rig.right.world_from_camera.inverse() * rig.left.world_from_camera;
  return skew(right_from_left.translation()) * right_from_left.linear();
}

std::optional<double> epipolarDistance_px(const StereoPose& rig, const Eigen::Vector2d& left_px,
                                          const Eigen::Vector2d& right_px) {
  const std::optional<Eigen::Vector2d> left = pixelToNormalised(rig.left.parameters, left_px);
  const std::optional<Eigen::Vector2d> right = pixelToNormalised(rig.right.parameters, right_px);
  if (!left || !right) return std::nullopt;
  const Eigen::Vector3d line_normalised = essentialMatrix(rig) * left->homogeneous();
  // The line in the right camera's ideal pixel coordinates u = K x̃: l_px = K⁻ᵀ l.
  const Eigen::Vector2d& f = rig.right.parameters.focal_length_px;
  const Eigen::Vector2d& c = rig.right.parameters.principal_point_px;
  const Eigen::Vector3d line_px(line_normalised.x() / f.x(), line_normalised.y() / f.y(),
                                line_normalised.z() - line_normalised.x() * c.x() / f.x() -
                                    line_normalised.y() * c.y() / f.y());
  const Eigen::Vector2d ideal_px = f.cwiseProduct(*right) + c;
  const double normal_length = line_px.head<2>().norm();
  if (!(normal_length > 0.0)) return std::nullopt;
  return std::abs(line_px.dot(ideal_px.homogeneous())) / normal_length;
}

}  // namespace doggy::perception
