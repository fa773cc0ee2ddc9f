// The predicted first touch of the contact sphere (hit_prediction.hpp).

#include "doggy/perception/hit_prediction.hpp"

#include <cmath>

namespace doggy::perception {

double HitPrediction::pointSigma_m() const { return std::sqrt(point_covariance_m2.trace()); }

std::optional<HitPrediction> predictFirstTouch(const BallEstimate& estimate, const ball::HittingRegion& region,
                                               const ball::BallProperties& ball, const BallProcessNoise& noise,
                                               bool drag_estimated) {
  const std::optional<ball::ContactSphereCrossing> crossing =
      ball::firstContactSphereCrossing(estimate.state(), region, withDrag(ball, estimate.dragCoefficient()));
  if (!crossing) return std::nullopt;
  const BallEstimate at = predict(estimate, crossing->time_s, ball, noise, drag_estimated);
  const Eigen::Vector3d n = (crossing->ball.position_m - region.pivot_m).normalized();
  const Eigen::Vector3d v = crossing->ball.velocity_m_per_s;
  const double closing = n.dot(v);  // < 0: the ball comes in
  const Eigen::Matrix3d along = Eigen::Matrix3d::Identity() - v * n.transpose() / closing;
  const Eigen::Matrix3d p = at.covariance.topLeftCorner<3, 3>();
  HitPrediction result;
  result.time_s = estimate.time_s + crossing->time_s;
  result.ball = crossing->ball;
  result.point_covariance_m2 = along * p * along.transpose();
  result.time_sigma_s = std::sqrt(n.dot(p * n)) / std::abs(closing);
  return result;
}

}  // namespace doggy::perception
