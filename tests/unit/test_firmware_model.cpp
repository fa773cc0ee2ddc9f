// The firmware core against the robot model it stands in for (thesis §4.4, §5.5.4): its gyro
// maps against the serial chain, its Kalman filter on the continuous-time plant with the bearing
// and sensor noise, the exporter's fallback LQR driving the plant to rest through the firmware,
// and float32 delta-form gains reproducing a double-precision policy over a whole trajectory.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>

#include "doggy/fw/estimator.hpp"
#include "doggy/fw/firmware.hpp"
#include "doggy/fw/gyro_model.hpp"
#include "doggy/robot/kinematics.hpp"
#include "doggy/robot/plant.hpp"
#include "doggy/solvers/firmware_export.hpp"
#include "doggy/solvers/solver.hpp"
#include "support/test_parameters.hpp"
#include "support/thesis_task.hpp"

namespace {

using doggy::robot::BearingModel;
using doggy::test::shippedParameters;
namespace fw = doggy::fw;

TEST(FirmwareGyroModel, MapsMatchTheRobotChain) {  // eq. (4.5), (4.6) in float
  const doggy::robot::BearingChain chain = doggy::robot::makeBearingChain(shippedParameters());
  std::mt19937_64 g(2);
  std::uniform_real_distribution<double> bearing(-0.05, 0.05), joint(-2.5, 2.5);
  double worst = 0.0;
  for (int trial = 0; trial < 2000; ++trial) {
    doggy::robot::BearingChain::JointVector q;
    q << bearing(g), bearing(g), joint(g), joint(g), joint(g);
    float qf[5];
    for (int i = 0; i < 5; ++i) qf[i] = static_cast<float>(q(i));
    const fw::GyroMaps maps = fw::gyroMaps(qf);
    const Eigen::Matrix<double, 3, 5> body = doggy::robot::bodyAngularVelocityMap(chain, q);
    const Eigen::Matrix<double, 3, 5> head = doggy::robot::headAngularVelocityMap(chain, q);
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 5; ++j) {
        worst = std::max({worst, std::abs(static_cast<double>(maps.body[i][j]) - body(i, j)),
                          std::abs(static_cast<double>(maps.head[i][j]) - head(i, j))});
      }
    }
  }
  EXPECT_LT(worst, 2e-6);
}

// Runs the firmware's filter on the bearing plant with sensor noise under a pwm excitation and
// returns the RMS estimation errors of (bearing angles, link angles, link rates, motor angles,
// motor rates).
Eigen::Matrix<double, 5, 1> estimationErrorRms(double seconds, bool noise) {
  const auto& p = shippedParameters();
  const fw::FirmwareConfig config = doggy::solvers::firmwareConfig(p);
  auto filter = std::make_unique<fw::KalmanFilter>();
  filter->configure(config.estimator, config.sample_time_s);
  doggy::robot::PlantOptions options;
  options.bearing = true;
  options.sensor_noise = noise;
  options.seed = 4;
  doggy::robot::Plant plant(p, options);
  EXPECT_EQ(plant.reset(doggy::robot::PlantState::Zero()), doggy::robot::PlantStatus::kOk);
  Eigen::Matrix<double, 5, 1> sum = Eigen::Matrix<double, 5, 1>::Zero();
  const int samples = static_cast<int>(seconds / p.sample_time_s);
  for (int k = 0; k < samples; ++k) {
    const auto& now = plant.last();
    fw::KalmanFilter::Measurement z{};
    for (int i = 0; i < 3; ++i) {
      z.motor_angle_rad[i] = static_cast<float>(now.sensors.encoder_angle_rad(i));
      z.body_gyro_rad_per_s[i] = static_cast<float>(now.sensors.body_gyro_rad_per_s(i));
      z.head_gyro_rad_per_s[i] = static_cast<float>(now.sensors.head_gyro_rad_per_s(i));
    }
    const auto report = filter->step(z);
    EXPECT_FALSE(report.diverged) << "sample " << k;
    const float* x = filter->state();
    const auto err = [&](int index) { return static_cast<double>(x[index]) - now.state(index); };
    for (int i = 0; i < 2; ++i) sum(0) += err(BearingModel::kQ + i) * err(BearingModel::kQ + i) / 2.0;
    for (int i = 2; i < 5; ++i) sum(1) += err(BearingModel::kQ + i) * err(BearingModel::kQ + i) / 3.0;
    for (int i = 2; i < 5; ++i) sum(2) += err(BearingModel::kQd + i) * err(BearingModel::kQd + i) / 3.0;
    for (int i = 0; i < 3; ++i) sum(3) += err(BearingModel::kTheta + i) * err(BearingModel::kTheta + i) / 3.0;
    for (int i = 0; i < 3; ++i) sum(4) += err(BearingModel::kThetad + i) * err(BearingModel::kThetad + i) / 3.0;
    // A batting-like excitation: up to 60 % of the current band, three frequencies.
    const double t = now.time_s;
    const Eigen::Vector3d pwm(0.12 * std::sin(2 * M_PI * 0.7 * t), 0.10 * std::sin(2 * M_PI * 1.3 * t + 1.0),
                              0.10 * std::sin(2 * M_PI * 2.1 * t + 2.0));
    EXPECT_EQ(plant.step(pwm), doggy::robot::PlantStatus::kOk);
  }
  return (sum / samples).cwiseSqrt();
}

TEST(FirmwareKalmanFilter, TracksTheBearingPlantFromEncodersAndGyros) {
  const Eigen::Matrix<double, 5, 1> rms = estimationErrorRms(6.0, true);
  std::printf("KF RMS error: bearing %.2e rad, q %.2e rad, qd %.2e rad/s, theta %.2e rad, thetad %.2e rad/s\n",
              rms(0), rms(1), rms(2), rms(3), rms(4));
  // The thesis saw < 0.041° (7e-4 rad) and < 0.2 °/s (3.5e-3 rad/s) against SLoM's states; here
  // against the truth (measured: 6.4e-5, 1.7e-4, 2.4e-3, 2.1e-5, 1.0e-2; bounds twice that).
  EXPECT_LT(rms(0), 1.3e-4);
  EXPECT_LT(rms(1), 3.5e-4);
  EXPECT_LT(rms(2), 5e-3);
  EXPECT_LT(rms(3), 5e-5);   // the encoder's quantisation is 2.2e-5 RMS
  EXPECT_LT(rms(4), 0.02);
}

TEST(FirmwareKalmanFilter, GatesAnOutlierAndDetectsDivergence) {
  const fw::FirmwareConfig config = doggy::solvers::firmwareConfig(shippedParameters());
  fw::KalmanFilter filter;
  filter.configure(config.estimator, config.sample_time_s);
  fw::KalmanFilter::Measurement z{};
  for (int i = 0; i < 3; ++i) {
    z.body_gyro_rad_per_s[i] = config.estimator.body_gyro_bias_rad_per_s[i];
    z.head_gyro_rad_per_s[i] = config.estimator.head_gyro_bias_rad_per_s[i];
  }
  for (int k = 0; k < 50; ++k) EXPECT_EQ(filter.step(z).gated, 0U);
  fw::KalmanFilter::Measurement spike = z;
  spike.head_gyro_rad_per_s[1] = 30.0F;                 // a glitch of 30 rad/s
  spike.body_gyro_rad_per_s[0] = std::nanf("");         // and a NaN
  const auto report = filter.step(spike);
  EXPECT_EQ(report.gated, 2U);
  for (int i = 0; i < fw::kEstimatorStates; ++i) EXPECT_LT(std::abs(filter.state()[i]), 1e-3F);

  // A filter whose variances exceed the bound is declared diverged and restarts.
  fw::EstimatorConfig tight = config.estimator;
  tight.max_variance = 1e-7F;
  filter.configure(tight, config.sample_time_s);
  EXPECT_TRUE(filter.step(z).diverged);
}

// The exporter's fallback LQR, run by the firmware on the plant, brings the robot to rest.
TEST(FirmwareFallback, BringsTheBearingPlantToRest) {
  const auto& p = shippedParameters();
  const fw::FirmwareConfig config = doggy::solvers::firmwareConfig(p);
  auto firmware = std::make_unique<fw::Firmware>(1, &config);
  doggy::robot::PlantOptions options;
  options.bearing = true;
  doggy::robot::Plant plant(p, options);
  doggy::robot::RigidModel::State start = doggy::robot::RigidModel::State::Zero();
  start.segment<3>(doggy::robot::RigidModel::kQ) << 0.6, -0.4, 0.3;
  start.segment<3>(doggy::robot::RigidModel::kTheta) << 0.6, -0.4, 0.3;
  ASSERT_EQ(plant.reset(doggy::robot::fromRigidState(start)), doggy::robot::PlantStatus::kOk);
  // Fallback on request (MODE): the position controller of §5.5.4, footnote 3.
  std::vector<std::uint8_t> frame(64);
  const std::size_t n = fw::encodeMessageFrame<fw::Firmware::kMaxPayload>(
      fw::MessageType::kMode, 0, 7, fw::ModeMessage{fw::Mode::kFallback}, frame.data(), frame.size());
  firmware->receive(frame.data(), n);
  for (int k = 0; k < 750; ++k) {  // 3 s
    fw::SensorSample s;
    for (int i = 0; i < 3; ++i) {
      s.encoder_counts[i] = static_cast<std::int32_t>(plant.last().sensors.encoder_counts[static_cast<std::size_t>(i)]);
      s.body_gyro_rad_per_s[i] = static_cast<float>(plant.last().sensors.body_gyro_rad_per_s(i));
      s.head_gyro_rad_per_s[i] = static_cast<float>(plant.last().sensors.head_gyro_rad_per_s(i));
    }
    const fw::StepOutput out = firmware->step(s);
    ASSERT_EQ(out.mode, fw::Mode::kFallback);
    ASSERT_EQ(plant.step(Eigen::Vector3d(out.pwm[0], out.pwm[1], out.pwm[2])), doggy::robot::PlantStatus::kOk);
  }
  const auto x = doggy::robot::toRigidState(plant.last().state);
  EXPECT_LT(x.segment<3>(doggy::robot::RigidModel::kQ).cwiseAbs().maxCoeff(), 0.02) << x.transpose();
  EXPECT_LT(x.segment<3>(doggy::robot::RigidModel::kQd).cwiseAbs().maxCoeff(), 0.05) << x.transpose();
}

// Float32 delta-form gains reproduce the double-precision policy's commands over the whole
// Table 5.1 trajectory (the tolerance: 1e-3 N m, against τ_lim ≈ 25.5 N m).
TEST(FirmwareExport, Float32GainsReproduceTheDoublePolicyOverATrajectory) {
  const auto& p = shippedParameters();
  doggy::problems::BattingProblem problem(p, doggy::test::configWithHorizon(1.0), doggy::test::thesisTask());
  auto solver = doggy::solvers::makeSolver("tloc-ls");
  solver->setup(problem);
  const auto& solved = solver->solve(doggy::solvers::State::Zero());
  ASSERT_TRUE(doggy::solvers::hasPolicy(solved.status));
  const doggy::solvers::AffinePolicy& policy = solved.policy;
  double worst = 0.0;
  std::mt19937_64 g(9);
  std::normal_distribution<double> perturbation(0.0, 0.01);
  for (int n = 0; n < policy.steps(); ++n) {
    // Along the predicted trajectory and 1 cm-ish off it (the feedback part matters too).
    for (int variant = 0; variant < 2; ++variant) {
      doggy::solvers::State x = solved.states[static_cast<std::size_t>(n)];
      if (variant == 1) {
        for (Eigen::Index i = 0; i < x.size(); ++i) x(i) += perturbation(g);
      }
      const doggy::solvers::Input u = policy.evaluate(n, x);
      const fw::GainStep step = doggy::solvers::gainStep(policy, n);
      for (int i = 0; i < 3; ++i) {
        float uf = step.u_ff_Nm[i];
        for (int j = 0; j < 12; ++j) uf += step.gain[i][j] * (static_cast<float>(x(j)) - step.x_ref[j]);
        worst = std::max(worst, std::abs(static_cast<double>(uf) - u(i)));
      }
    }
  }
  std::printf("float32 vs double policy: max |Δu| = %.3e N m over %d steps\n", worst, policy.steps());
  EXPECT_LT(worst, 1e-3);
}

TEST(FirmwareExport, HeadersHoldTheExactFloats) {
  const fw::FirmwareConfig config = doggy::solvers::firmwareConfig(shippedParameters());
  const std::string header = doggy::solvers::firmwareConfigHeader(config, "compiledInConfig");
  char expected[64];
  std::snprintf(expected, sizeof(expected), "c.sample_time_s = %aF;", static_cast<double>(config.sample_time_s));
  EXPECT_NE(header.find(expected), std::string::npos);
  std::snprintf(expected, sizeof(expected), "c.fallback_gain[2][11] = %aF;", static_cast<double>(config.fallback_gain[2][11]));
  EXPECT_NE(header.find(expected), std::string::npos);  std::snprintf(expected, sizeof(expected), "c.joint_range.brake_deceleration_rad_per_s2[2] = %aF;",
                static_cast<double>(config.joint_range.brake_deceleration_rad_per_s2[2]));
  EXPECT_NE(header.find(expected), std::string::npos);
}

// The joint-range guard's numbers: the range of the parameter file, the tuning's margins, and a
// brake deceleration no better than full torque on the joint's own inertia at its lightest
// pose, nor worse than the worst case the PC computed (yaw, with the roll's coupling, the worst).
TEST(FirmwareExport, JointRangeGuardComesFromTheParameterFile) {
  const auto& p = shippedParameters();
  doggy::solvers::FirmwareTuning tuning;
  tuning.joint_range_margin_rad = {0.05, 0.04, 0.03};
  const fw::FirmwareConfig config = doggy::solvers::firmwareConfig(p, tuning);
  const Eigen::Vector3d deceleration = doggy::solvers::guaranteedBrakeDeceleration_rad_per_s2(p);
  std::printf("guaranteed brake decelerations: %.2f, %.2f, %.2f rad/s²\n", deceleration(0), deceleration(1), deceleration(2));
  const doggy::robot::RigidModel model(p);
  const Eigen::Matrix3d inertia_at_zero = model.massMatrix(Eigen::Vector3d::Zero());
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(config.joint_range.lower_limit_rad[i], static_cast<float>(p.joints.lower_limit_rad(i)));
    EXPECT_EQ(config.joint_range.upper_limit_rad[i], static_cast<float>(p.joints.upper_limit_rad(i)));
    EXPECT_EQ(config.joint_range.margin_rad[i], static_cast<float>(tuning.joint_range_margin_rad[static_cast<std::size_t>(i)]));
    EXPECT_EQ(config.joint_range.brake_deceleration_rad_per_s2[i], static_cast<float>(deceleration(i)));
    EXPECT_GT(deceleration(i), 0.0);
    EXPECT_LT(deceleration(i), p.torqueLimit_Nm() / (inertia_at_zero(i, i) + p.joints.motor_inertia_kgm2(i)));
  }
  EXPECT_TRUE(fw::usableJointRangeGuard(config.joint_range));
  // Measured: 8.1, 29.1, 21.1 rad/s² (the yaw carries the roll's coupling, M_13 up to 0.39 kg m²).
  EXPECT_NEAR(deceleration(0), 8.1, 0.1);
  EXPECT_NEAR(deceleration(1), 29.1, 0.1);
  EXPECT_NEAR(deceleration(2), 21.1, 0.1);

  doggy::solvers::FirmwareTuning too_wide;
  too_wide.joint_range_margin_rad = {0.04, 0.04, 0.7};  // more than half the roll's ±0.61 rad
  EXPECT_THROW(doggy::solvers::firmwareConfig(p, too_wide), std::invalid_argument);
  too_wide.joint_range_margin_rad = {-0.01, 0.04, 0.04};
  EXPECT_THROW(doggy::solvers::firmwareConfig(p, too_wide), std::invalid_argument);
}

}  // namespace
