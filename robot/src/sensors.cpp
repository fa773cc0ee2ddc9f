#include "doggy/robot/sensors.hpp"

#include <cmath>

#include <Eigen/Geometry>

namespace doggy::robot {

Eigen::Matrix3d rotationFromVector(const Eigen::Vector3d& rotation_vector_rad) {
  const double angle = rotation_vector_rad.norm();
  if (angle < 1e-15) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, rotation_vector_rad / angle).toRotationMatrix();
}

std::int64_t encoderCount(double motor_angle_rad, double resolution_rad) {
  return static_cast<std::int64_t>(std::llround(motor_angle_rad / resolution_rad));
}

template <int NL>
SensorModel<NL>::SensorModel(const Model& model, std::uint64_t seed, bool noise)
    : model_(&model),
      body_mounting_(rotationFromVector(model.parameters().sensors.body_gyro.mounting_rotation_rad)),
      head_mounting_(rotationFromVector(model.parameters().sensors.head_gyro.mounting_rotation_rad)),
      noise_(noise),
      generator_(seed) {}

namespace {
// eq. (4.5)/(4.6): the frame's angular velocity ω = G(q) q̇, seen through the IMU's mounting
// rotation, plus the constant bias.
template <int NL>
Eigen::Vector3d gyroReading(const Eigen::Matrix<double, 3, NL>& angular_velocity_map,
                            const typename FlexibleJointModel<NL>::State& x, const Eigen::Matrix3d& mounting,
                            const GyroParameters& gyro) {
  return mounting * (angular_velocity_map * x.template segment<NL>(FlexibleJointModel<NL>::kQd)) + gyro.bias_rad_per_s;
}
}  // namespace

template <int NL>
Eigen::Vector3d SensorModel<NL>::bodyGyroIdeal(const State& x) const {
  return gyroReading<NL>(bodyAngularVelocityMap(model_->chain(), x.template segment<NL>(Model::kQ)), x,
                         body_mounting_, model_->parameters().sensors.body_gyro);
}

template <int NL>
Eigen::Vector3d SensorModel<NL>::headGyroIdeal(const State& x) const {
  return gyroReading<NL>(headAngularVelocityMap(model_->chain(), x.template segment<NL>(Model::kQ)), x,
                         head_mounting_, model_->parameters().sensors.head_gyro);
}

template <int NL>
SensorReadings SensorModel<NL>::measure(const State& x) {
  const RobotParameters& p = model_->parameters();
  const double resolution = p.encoderResolution_rad();
  SensorReadings r;
  for (int i = 0; i < 3; ++i) {
    const auto count = encoderCount(x(Model::kTheta + i), resolution);
    r.encoder_counts[static_cast<std::size_t>(i)] = count;
    r.encoder_angle_rad(i) = static_cast<double>(count) * resolution;
  }
  r.body_gyro_rad_per_s = bodyGyroIdeal(x);
  r.head_gyro_rad_per_s = headGyroIdeal(x);
  if (noise_) {
    for (int i = 0; i < 3; ++i) r.body_gyro_rad_per_s(i) += p.sensors.body_gyro.noise_std_rad_per_s * unit_normal_(generator_);
    for (int i = 0; i < 3; ++i) r.head_gyro_rad_per_s(i) += p.sensors.head_gyro.noise_std_rad_per_s * unit_normal_(generator_);
  }
  return r;
}

template class SensorModel<3>;
template class SensorModel<5>;

}  // namespace doggy::robot
