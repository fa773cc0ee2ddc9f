#pragma once
// The extended Kalman filter of one tracked ball: state x = (p, v, c_d) in W, the flight of
// robot/ball (quadratic drag, RK4) as the motion model with its exact discrete Jacobian, and a
// triangulated candidate (StereoCandidate: position and covariance) as the measurement.
// docs/perception.md ("The tracker") gives the model and the process noise.

#include <Eigen/Core>

#include "doggy/ball/ball_parameters.hpp"
#include "doggy/ball/flight.hpp"

namespace doggy::perception {

using BallVector = Eigen::Matrix<double, 7, 1>;
using BallCovariance = Eigen::Matrix<double, 7, 7>;

/// What the filter does not model, as noise.
struct BallProcessNoise {
  /// Spectral density of a white acceleration on (p, v) (spin, wind, c_d's dependence on the
  /// Reynolds number): velocity variance grows by q per second, m²/s³.
  double acceleration_m2_per_s3 = 0.01;
  /// Random walk of c_d (the coefficient drifts with speed along the flight), 1/s.
  double drag_coefficient_per_s = 1e-4;
};

/// The filter's state and covariance at one time.
struct BallEstimate {
  double time_s = 0.0;
  BallVector mean = BallVector::Zero();
  BallCovariance covariance = BallCovariance::Identity();

  ball::BallState state() const { return {mean.head<3>(), mean.segment<3>(3)}; }
  double dragCoefficient() const { return mean(6); }
};

/// The ball's properties with c_d replaced by `drag_coefficient` (clamped at 0: negative drag is
/// no flight).
ball::BallProperties withDrag(const ball::BallProperties& ball, double drag_coefficient);

/// Discrete process noise over `dt_s` for the white acceleration (the integrated-velocity form
/// q [dt³/3 I, dt²/2 I; dt²/2 I, dt I]) and the c_d random walk.
BallCovariance processNoise(const BallProcessNoise& noise, double dt_s, bool drag_estimated);

/// x(t + dt) = Φ_dt(x) and P ← F P Fᵀ + Q with F = ∂Φ/∂(x, c_d) of robot/ball's RK4. With
/// `drag_estimated` false c_d stays where it is with zero variance (the no-drag ablation pins it
/// at 0).
BallEstimate predict(const BallEstimate& estimate, double dt_s, const ball::BallProperties& ball,
                     const BallProcessNoise& noise, bool drag_estimated);

/// The innovation of a position measurement z with covariance R against `predicted`.
struct Innovation {
  Eigen::Vector3d residual_m = Eigen::Vector3d::Zero();
  Eigen::Matrix3d covariance_m2 = Eigen::Matrix3d::Identity();  ///< S = H P Hᵀ + R
  double mahalanobis2 = 0.0;                                    ///< rᵀ S⁻¹ r
  double logDeterminant = 0.0;                                  ///< log det(2π S)
};

Innovation innovation(const BallEstimate& predicted, const Eigen::Vector3d& z_m, const Eigen::Matrix3d& r_m2);

/// The Kalman update with the position measurement (Joseph form, so P stays symmetric and
/// positive definite over hundreds of updates).
BallEstimate update(const BallEstimate& predicted, const Eigen::Vector3d& z_m, const Eigen::Matrix3d& r_m2);

}  // namespace doggy::perception
