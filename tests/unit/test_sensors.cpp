// Sensor models (thesis §2.3, eq. (4.5), (4.6)): encoder quantisation, gyro mounting rotation,
// bias and seeded noise.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "doggy/robot/sensors.hpp"
#include "support/test_parameters.hpp"

namespace {

using doggy::robot::BearingModel;
using doggy::robot::RigidModel;
using doggy::robot::SensorModel;
using doggy::test::shippedParameters;

TEST(Sensors, RotationFromVectorIsRodrigues) {
  const Eigen::Vector3d r(0.02, -0.3, 0.1), v(0.4, 1.0, -2.0);
  const double angle = r.norm();
  const Eigen::Vector3d k = r / angle;
  const Eigen::Vector3d rodrigues =
      v * std::cos(angle) + k.cross(v) * std::sin(angle) + k * k.dot(v) * (1 - std::cos(angle));
  EXPECT_LT((doggy::robot::rotationFromVector(r) * v - rodrigues).norm(), 1e-14);
  EXPECT_TRUE(doggy::robot::rotationFromVector(Eigen::Vector3d::Zero()).isIdentity());
}

TEST(Sensors, EncoderErrorIsWithinHalfACount) {
  const double resolution = shippedParameters().encoderResolution_rad();
  EXPECT_NEAR(resolution, 7.46e-5, 1e-7);  // 2π / (2000 · 42.09)
  std::mt19937_64 g(1);
  std::uniform_real_distribution<double> angle(-3.0, 3.0);
  const RigidModel model(shippedParameters());
  SensorModel<3> sensors(model, 1, false);
  for (int i = 0; i < 1000; ++i) {
    RigidModel::State x = RigidModel::State::Zero();
    x.segment<3>(RigidModel::kTheta) = Eigen::Vector3d(angle(g), angle(g), angle(g));
    const auto r = sensors.measure(x);
    for (int j = 0; j < 3; ++j) {
      EXPECT_LE(std::abs(r.encoder_angle_rad(j) - x(RigidModel::kTheta + j)), 0.5 * resolution * (1 + 1e-9));
      EXPECT_DOUBLE_EQ(r.encoder_angle_rad(j), static_cast<double>(r.encoder_counts[static_cast<std::size_t>(j)]) * resolution);
    }
  }
}

TEST(Sensors, RigidBodyGyroSeesTheYawRateThroughItsMounting) {  // eq. (4.5) with A.14
  const auto& p = shippedParameters();
  const RigidModel model(p);
  const SensorModel<3> sensors(model, 1, false);
  RigidModel::State x = RigidModel::State::Zero();
  x.segment<3>(RigidModel::kQ) << 0.2, -0.4, 0.1;
  x.segment<3>(RigidModel::kQd) << 1.5, -0.7, 2.0;
  const Eigen::Vector3d expected =
      doggy::robot::rotationFromVector(p.sensors.body_gyro.mounting_rotation_rad) * Eigen::Vector3d(0, 0, 1.5) +
      p.sensors.body_gyro.bias_rad_per_s;
  EXPECT_LT((sensors.bodyGyroIdeal(x) - expected).norm(), 1e-14);
}

TEST(Sensors, HeadGyroIsTheHeadAngularVelocityThroughItsMounting) {  // eq. (4.6)
  const auto& p = shippedParameters();
  const BearingModel model(p);
  const SensorModel<5> sensors(model, 1, false);
  BearingModel::State x = BearingModel::State::Zero();
  x.segment<5>(BearingModel::kQ) << 0.01, -0.005, 0.2, -0.4, 0.1;
  x.segment<5>(BearingModel::kQd) << 0.3, -0.2, 1.5, -0.7, 2.0;
  const Eigen::Vector3d omega = doggy::robot::headAngularVelocityMap(model.chain(), x.segment<5>(0)) * x.segment<5>(5);
  const Eigen::Vector3d expected =
      doggy::robot::rotationFromVector(p.sensors.head_gyro.mounting_rotation_rad) * omega + p.sensors.head_gyro.bias_rad_per_s;
  EXPECT_LT((sensors.headGyroIdeal(x) - expected).norm(), 1e-14);
}

TEST(Sensors, NoiseHasTheConfiguredSpreadAndIsSeeded) {
  const auto& p = shippedParameters();
  const RigidModel model(p);
  SensorModel<3> a(model, 42), b(model, 42), c(model, 43);
  const RigidModel::State x = RigidModel::State::Zero();
  const Eigen::Vector3d ideal = a.headGyroIdeal(x);
  const int n = 20000;
  double sum = 0.0, sum_sq = 0.0;
  bool any_different = false;
  for (int i = 0; i < n; ++i) {
    const auto ra = a.measure(x), rb = b.measure(x), rc = c.measure(x);
    ASSERT_EQ(ra.head_gyro_rad_per_s, rb.head_gyro_rad_per_s);
    ASSERT_EQ(ra.body_gyro_rad_per_s, rb.body_gyro_rad_per_s);
    any_different = any_different || ra.head_gyro_rad_per_s != rc.head_gyro_rad_per_s;
    const double e = ra.head_gyro_rad_per_s.x() - ideal.x();
    sum += e;
    sum_sq += e * e;
  }
  EXPECT_TRUE(any_different);
  const double mean = sum / n, std_dev = std::sqrt(sum_sq / n - mean * mean);
  EXPECT_NEAR(mean, 0.0, 4 * p.sensors.head_gyro.noise_std_rad_per_s / std::sqrt(n));
  EXPECT_NEAR(std_dev, p.sensors.head_gyro.noise_std_rad_per_s, 0.03 * p.sensors.head_gyro.noise_std_rad_per_s);
}

}  // namespace
