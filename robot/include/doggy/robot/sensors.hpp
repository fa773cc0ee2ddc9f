#pragma once
// Sensor models (thesis §2.3, §2.4, §4.3): quantised motor encoders and the two gyroscopes,
// body IMU I1 (eq. (4.5)) and head IMU I2 (eq. (4.6)), each with its mounting rotation, constant
// bias and white noise. Seeded: the same seed gives the same readings.

#include <array>
#include <cstdint>
#include <random>

#include "doggy/robot/dynamics.hpp"

namespace doggy::robot {

struct SensorReadings {
  std::array<std::int64_t, 3> encoder_counts{};    ///< motor encoder counts (motor side)
  Eigen::Vector3d encoder_angle_rad = Eigen::Vector3d::Zero();  ///< counts · resolution, link side
  Eigen::Vector3d body_gyro_rad_per_s = Eigen::Vector3d::Zero();  ///< ^{I1}ω_1
  Eigen::Vector3d head_gyro_rad_per_s = Eigen::Vector3d::Zero();  ///< ^{I2}ω_2
};

/// Rotation matrix of a rotation vector (axis · angle, rad).
Eigen::Matrix3d rotationFromVector(const Eigen::Vector3d& rotation_vector_rad);

/// Encoder count of a link-side motor angle: round(θ / resolution) (a mid-tread quantiser, so the
/// error is within ± half a count).
std::int64_t encoderCount(double motor_angle_rad, double resolution_rad);

template <int NL>
class SensorModel {
 public:
  using Model = FlexibleJointModel<NL>;
  using State = typename Model::State;

  /// `noise` false gives bias and quantisation but no random noise.
  SensorModel(const Model& model, std::uint64_t seed, bool noise = true);

  /// Noise-free gyro readings of eq. (4.5) and (4.6) (mounting rotation and bias included).
  Eigen::Vector3d bodyGyroIdeal(const State& x) const;
  Eigen::Vector3d headGyroIdeal(const State& x) const;

  /// One sample of every sensor (advances the noise generator).
  SensorReadings measure(const State& x);

 private:
  const Model* model_;
  Eigen::Matrix3d body_mounting_;
  Eigen::Matrix3d head_mounting_;
  bool noise_;
  std::mt19937_64 generator_;
  std::normal_distribution<double> unit_normal_{0.0, 1.0};
};

extern template class SensorModel<3>;
extern template class SensorModel<5>;

}  // namespace doggy::robot
