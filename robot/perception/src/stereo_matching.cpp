#include "doggy/perception/stereo_matching.hpp"

#include <cmath>
#include <optional>

#include "doggy/perception/projection.hpp"
#include "doggy/perception/triangulation.hpp"

namespace doggy::perception {

PairVerdict judgePair(const StereoPose& poses, const ImageDetection& left, const ImageDetection& right,
                      double ball_radius_m, const DetectorSettings& settings, StereoCandidate* candidate) {
  const std::optional<double> epipolar = epipolarDistance_px(poses, left.centre_px, right.centre_px);
  if (!epipolar || *epipolar > settings.max_epipolar_px) return PairVerdict::kEpipolar;
  const std::optional<Triangulation> point =
      triangulate(poses, left.centre_px, right.centre_px, settings.centroid_sigma_px);
  if (!point) return PairVerdict::kTriangulation;
  const Eigen::Vector3d from_left = point->point_W_m - poses.left.world_from_camera.translation();
  const double depth = from_left.dot(poses.left.world_from_camera.linear().col(2));
  if (depth < settings.min_depth_m || depth > settings.max_depth_m) return PairVerdict::kDepth;
  const std::optional<double> left_radius = sphereImageRadius_px(poses.left, point->point_W_m, ball_radius_m);
  const std::optional<double> right_radius = sphereImageRadius_px(poses.right, point->point_W_m, ball_radius_m);
  if (!left_radius || !right_radius) return PairVerdict::kRadius;
  if (std::abs(left.radius_px / *left_radius - 1.0) > settings.radius_tolerance ||
      std::abs(right.radius_px / *right_radius - 1.0) > settings.radius_tolerance) {
    return PairVerdict::kRadius;
  }
  if (candidate != nullptr) {
    candidate->position_W_m = point->point_W_m;
    candidate->covariance_m2 = point->covariance_m2;
    candidate->left = left;
    candidate->right = right;
    candidate->epipolar_distance_px = *epipolar;
  }
  return PairVerdict::kAccepted;
}

std::vector<StereoCandidate> matchStereo(const StereoPose& poses, const std::vector<ImageDetection>& left,
                                         const std::vector<ImageDetection>& right, double ball_radius_m,
                                         const DetectorSettings& settings) {
  std::vector<StereoCandidate> candidates;
  for (const ImageDetection& l : left) {
    for (const ImageDetection& r : right) {
      StereoCandidate candidate;
      if (judgePair(poses, l, r, ball_radius_m, settings, &candidate) == PairVerdict::kAccepted) {
        candidates.push_back(candidate);
      }
    }
  }
  return candidates;
}

}  // namespace doggy::perception
