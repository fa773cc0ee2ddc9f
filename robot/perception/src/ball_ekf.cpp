// The ball's extended Kalman filter (ball_ekf.hpp).

#include "doggy/perception/ball_ekf.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Cholesky>

namespace doggy::perception {

ball::BallProperties withDrag(const ball::BallProperties& ball, double drag_coefficient) {
  ball::BallProperties result = ball;
  result.drag_coefficient = std::max(0.0, drag_coefficient);
  return result;
}

BallCovariance processNoise(const BallProcessNoise& noise, double dt_s, bool drag_estimated) {
  const double q = noise.acceleration_m2_per_s3;
  const Eigen::Matrix3d identity = Eigen::Matrix3d::Identity();
  BallCovariance result = BallCovariance::Zero();
  result.block<3, 3>(0, 0) = q * dt_s * dt_s * dt_s / 3.0 * identity;
  result.block<3, 3>(0, 3) = q * dt_s * dt_s / 2.0 * identity;
  result.block<3, 3>(3, 0) = q * dt_s * dt_s / 2.0 * identity;
  result.block<3, 3>(3, 3) = q * dt_s * identity;
  if (drag_estimated) result(6, 6) = noise.drag_coefficient_per_s * dt_s;
  return result;
}

BallEstimate predict(const BallEstimate& estimate, double dt_s, const ball::BallProperties& ball,
                     const BallProcessNoise& noise, bool drag_estimated) {
  ball::FlightJacobian jacobian;
  const ball::BallState next = ball::fly(estimate.state(), dt_s, withDrag(ball, estimate.dragCoefficient()), jacobian);
  BallCovariance f = BallCovariance::Identity();
  f.topLeftCorner<6, 6>() = jacobian.wrt_state;
  // Negative c_d is clamped in the flight, so it has no influence there either.
  if (drag_estimated && estimate.dragCoefficient() > 0.0) f.block<6, 1>(0, 6) = jacobian.wrt_drag_coefficient;
  BallEstimate result;
  result.time_s = estimate.time_s + dt_s;
  result.mean << next.position_m, next.velocity_m_per_s, estimate.dragCoefficient();
  result.covariance = f * estimate.covariance * f.transpose() + processNoise(noise, dt_s, drag_estimated);
  if (!drag_estimated) {
    result.covariance.row(6).setZero();
    result.covariance.col(6).setZero();
  }
  return result;
}

Innovation innovation(const BallEstimate& predicted, const Eigen::Vector3d& z_m, const Eigen::Matrix3d& r_m2) {
  Innovation result;
  result.residual_m = z_m - predicted.mean.head<3>();
  result.covariance_m2 = predicted.covariance.topLeftCorner<3, 3>() + r_m2;
  const Eigen::LLT<Eigen::Matrix3d> llt(result.covariance_m2);
  result.mahalanobis2 = result.residual_m.dot(llt.solve(result.residual_m));
  const Eigen::Matrix3d l = llt.matrixL();
  result.logDeterminant = 3.0 * std::log(2.0 * std::numbers::pi) + 2.0 * l.diagonal().array().log().sum();
  return result;
}

BallEstimate update(const BallEstimate& predicted, const Eigen::Vector3d& z_m, const Eigen::Matrix3d& r_m2) {
  const Innovation inn = innovation(predicted, z_m, r_m2);
  const Eigen::Matrix<double, 7, 3> pht = predicted.covariance.leftCols<3>();
  const Eigen::Matrix<double, 7, 3> gain = inn.covariance_m2.llt().solve(pht.transpose()).transpose();
  Eigen::Matrix<double, 3, 7> h = Eigen::Matrix<double, 3, 7>::Zero();
  h.leftCols<3>().setIdentity();
  const BallCovariance i_kh = BallCovariance::Identity() - gain * h;
  BallEstimate result = predicted;
  result.mean += gain * inn.residual_m;
  result.covariance = i_kh * predicted.covariance * i_kh.transpose() + gain * r_m2 * gain.transpose();
  result.covariance = 0.5 * (result.covariance + result.covariance.transpose());
  return result;
}

}  // namespace doggy::perception
