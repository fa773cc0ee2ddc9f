#pragma once
// Pairs of image detections that can be one ball (docs/perception.md, "Stereo matching and
// gates"): every left detection with every right one, kept when
//   1. the right centre is within max_epipolar_px of the left centre's epipolar line
//      (epipolarDistance_px: both synchronised cameras see the ball at the same instant);
//   2. the triangulated point lies between min_depth_m and max_depth_m in front of the left camera;
//   3. both image radii agree with sphereImageRadius_px of a ball of `ball_radius_m` at that point
//      within radius_tolerance (a leaf or a head of the ball's image size is at the wrong depth
//      for its size, unless it is as large as the ball).
// Each kept pair is triangulated with the centroid noise centroid_sigma_px (triangulate()).

#include <vector>

#include "doggy/perception/camera_geometry.hpp"
#include "doggy/perception/detection.hpp"
#include "doggy/perception/stereo_frame.hpp"

namespace doggy::perception {

/// Why a pair was refused, or kAccepted.
enum class PairVerdict { kAccepted, kEpipolar, kTriangulation, kDepth, kRadius };

/// The verdict on one pair and, if accepted, its candidate.
PairVerdict judgePair(const StereoPose& poses, const ImageDetection& left, const ImageDetection& right,
                      double ball_radius_m, const DetectorSettings& settings, StereoCandidate* candidate = nullptr);

/// Every accepted pair of `left` × `right`, in the order of the left detections.
std::vector<StereoCandidate> matchStereo(const StereoPose& poses, const std::vector<ImageDetection>& left,
                                         const std::vector<ImageDetection>& right, double ball_radius_m,
                                         const DetectorSettings& settings);

}  // namespace doggy::perception
