#pragma once
// Where and when a tracked ball will first touch the contact sphere of the head (the hitting
// region, robot/ball/hitting_region.hpp), with the uncertainty of both: the track's estimate
// flown forward with its c_d, its covariance carried along by the flight Jacobian (plus the
// process noise over the flight), and the crossing time moving with the state (implicit function
// on |p − c| = R_c): dτ = −nᵀ dp / (nᵀ v), dp* = (I − v nᵀ/(nᵀ v)) dp.

#include <optional>

#include <Eigen/Core>

#include "doggy/ball/hitting_region.hpp"
#include "doggy/perception/ball_ekf.hpp"

namespace doggy::perception {

struct HitPrediction {
  double time_s = 0.0;  ///< on the estimate's clock (absolute), when the ball reaches the contact sphere
  ball::BallState ball;  ///< the ball then
  Eigen::Matrix3d point_covariance_m2 = Eigen::Matrix3d::Zero();  ///< of the ball centre on the sphere
  double time_sigma_s = 0.0;
  /// √trace of point_covariance_m2: the RMS radius of the hit point's uncertainty.
  double pointSigma_m() const;
};

/// The first touch predicted from `estimate`; nothing when the predicted flight never touches
/// the contact sphere (before the ground or kMaxContactSearch_s) or starts inside it.
std::optional<HitPrediction> predictFirstTouch(const BallEstimate& estimate, const ball::HittingRegion& region,
                                               const ball::BallProperties& ball, const BallProcessNoise& noise,
                                               bool drag_estimated);

}  // namespace doggy::perception
