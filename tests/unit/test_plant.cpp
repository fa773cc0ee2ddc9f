// The CVODE plant of thesis §5.5: agreement with a fine fixed-step RK4 integration of the same
// right-hand side and zero-order-hold input, the current limitation of §2.3.1 (eq. (2.6), (2.7))
// acting continuously, energy dissipation of the exact model with the motors braking, status
// reporting for non-finite input and solver failure, and the sensor readings.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "doggy/fw/motor_driver.hpp"
#include "doggy/robot/dynamics.hpp"
#include "doggy/robot/parameters.hpp"
#include "doggy/robot/plant.hpp"
#include "doggy/robot/sensors.hpp"

namespace {

using doggy::robot::BearingModel;
using doggy::robot::ModelEffects;
using doggy::robot::Plant;
using doggy::robot::PlantOptions;
using doggy::robot::PlantState;
using doggy::robot::PlantStatus;
using doggy::robot::RigidModel;
using doggy::robot::RobotParameters;
using Eigen::Vector3d;

const RobotParameters& parameters() {
  static const RobotParameters p = doggy::robot::loadParameters(doggy::robot::defaultParameterFile());
  return p;
}

PlantOptions makeOptions(bool bearing, bool coriolis, bool noise = false) {
  PlantOptions o;
  o.bearing = bearing;
  o.effects.coriolis = coriolis;
  o.sensor_noise = noise;
  return o;
}

// Plant-layout indices (eq. (3.19)).
constexpr int kQ = BearingModel::kQ;
constexpr int kQd = BearingModel::kQd;
constexpr int kTheta = BearingModel::kTheta;
constexpr int kThetad = BearingModel::kThetad;

/// A moving state with belt deflections (and a bearing deflection in bearing mode).
PlantState movingState(bool bearing) {
  PlantState x = PlantState::Zero();
  const Vector3d q(0.3, -0.2, 0.1), qd(0.5, -0.3, 0.4);
  x.segment<3>(kQ + 2) = q;
  x.segment<3>(kQd + 2) = qd;
  x.segment<3>(kTheta) = q + Vector3d(0.02, -0.015, 0.01);
  x.segment<3>(kThetad) = qd + Vector3d(0.1, 0.1, -0.1);
  if (bearing) {
    x.segment<2>(kQ) << 2e-4, -1e-4;
    x.segment<2>(kQd) << 0.01, -0.005;
  }
  return x;
}

/// Per-joint sines of amplitude 0.3 (above Δp_max = 0.2, so the limitation engages near rest).
Vector3d sinePwm(double t) {
  const double w = 2.0 * std::numbers::pi;
  return 0.3 * Vector3d(std::sin(w * 2.0 * t), std::sin(w * 3.0 * t + 1.0), std::sin(w * 5.0 * t + 2.0));
}

/// Classic RK4 over one sample with the command held (the zero-order hold of the plant).
PlantState rk4Sample(const Plant& plant, PlantState x, const Vector3d& pwm, int substeps) {
  const double h = plant.sampleTime_s() / substeps;
  for (int s = 0; s < substeps; ++s) {
    const PlantState k1 = plant.rightHandSide(x, pwm);
    const PlantState k2 = plant.rightHandSide(x + 0.5 * h * k1, pwm);
    const PlantState k3 = plant.rightHandSide(x + 0.5 * h * k2, pwm);
    const PlantState k4 = plant.rightHandSide(x + h * k3, pwm);
    x += (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
  return x;
}

double modelEnergy(const PlantOptions& o, const PlantState& x) {
  if (o.bearing) return BearingModel(parameters(), o.effects).energy_J(x);
  return RigidModel(parameters(), o.effects).energy_J(doggy::robot::toRigidState(x));
}

// ---------------------------------------------------------------------------------------------

TEST(PlantLayout, RigidConversionRoundTripsAndDropsTheBearing) {
  const PlantState x = movingState(false);
  const RigidModel::State r = doggy::robot::toRigidState(x);
  EXPECT_EQ(r.segment<3>(RigidModel::kQ), x.segment<3>(kQ + 2));
  EXPECT_EQ(r.segment<3>(RigidModel::kQd), x.segment<3>(kQd + 2));
  EXPECT_EQ(r.segment<6>(RigidModel::kTheta), x.segment<6>(kTheta));
  EXPECT_EQ(doggy::robot::fromRigidState(r), x);
}

TEST(PlantRightHandSide, IsTheModelDrivenByTheLimitedMotorTorque) {
  const auto driver = parameters().driver();
  for (bool bearing : {false, true}) {
    const PlantOptions o = makeOptions(bearing, true);
    const Plant plant(parameters(), o);
    const BearingModel bearing_model(parameters(), o.effects);
    const RigidModel rigid_model(parameters(), o.effects);
    PlantState x = movingState(bearing);
    x.segment<3>(kThetad) = Vector3d(0.5, -3.0, 7.0);  // band, band, and the ±1 clamp of (2.7)
    const Vector3d pwm(0.9, 0.1, 1.0);
    Vector3d u;
    for (int i = 0; i < 3; ++i) {
      const double v = x(kThetad + i);
      u(i) = doggy::fw::torqueFromPwm_Nm(driver, doggy::fw::limitPwm(driver, pwm(i), v), v);
    }
    const PlantState expected =
        bearing ? PlantState(bearing_model.derivative(x, u))
                : doggy::robot::fromRigidState(rigid_model.derivative(doggy::robot::toRigidState(x), u));
    EXPECT_LT((plant.rightHandSide(x, pwm) - expected).cwiseAbs().maxCoeff(), 1e-12) << bearing;
    // At the current limit a larger command changes nothing.
    x.segment<3>(kThetad).setZero();
    EXPECT_EQ(plant.rightHandSide(x, Vector3d(0.3, -0.3, 0.25)),
              plant.rightHandSide(x, Vector3d(0.9, -1.0, 0.6)));
    EXPECT_NE(plant.rightHandSide(x, Vector3d(0.1, 0.0, 0.0)), plant.rightHandSide(x, Vector3d(0.15, 0.0, 0.0)));
  }
}

// ---------------------------------------------------------------------------------------------
// 1. CVODE against a fine RK4 with the same zero-order hold.

struct AgreementCase {
  bool bearing;
  bool coriolis;
};

class PlantAgreement : public ::testing::TestWithParam<AgreementCase> {};

TEST_P(PlantAgreement, MatchesFineRk4WithTheSameZeroOrderHold) {
  const AgreementCase c = GetParam();
  Plant plant(parameters(), makeOptions(c.bearing, c.coriolis));
  const PlantState x0 = movingState(c.bearing);
  ASSERT_EQ(plant.reset(x0), PlantStatus::kOk);
  const double ts = plant.sampleTime_s();
  const int samples = static_cast<int>(std::lround(0.5 / ts));
  const int substeps = static_cast<int>(std::lround(ts / 2e-5));  // h = 0.02 ms

  PlantState reference = x0;
  double angle_error = 0.0, velocity_error = 0.0;
  int limited_samples = 0;
  for (int k = 0; k < samples; ++k) {
    const Vector3d pwm = sinePwm(k * ts);
    ASSERT_EQ(plant.step(pwm), PlantStatus::kOk) << plant.message();
    reference = rk4Sample(plant, reference, pwm, substeps);
    const PlantState e = (plant.last().state - reference).cwiseAbs();
    angle_error = std::max({angle_error, e.segment<5>(kQ).maxCoeff(), e.segment<3>(kTheta).maxCoeff()});
    velocity_error = std::max({velocity_error, e.segment<5>(kQd).maxCoeff(), e.segment<3>(kThetad).maxCoeff()});
    if ((plant.last().pwm_applied - pwm).cwiseAbs().maxCoeff() > 1e-6) ++limited_samples;
  }
  EXPECT_NEAR(plant.last().time_s, 0.5, 1e-12);
  // The profile drives the motors into the limitation (so the comparison covers it).
  EXPECT_GT(limited_samples, 5);
  // The trajectories move by tenths of a radian and holding the previous command instead shifts
  // them by ~1e-2 rad within 0.5 s. Observed: ~1e-8 rad and ~3e-7 rad/s (CVODE at rtol 1e-8
  // against RK4, whose own step-halving difference is ~2e-7 here).
  std::printf("[ figure ] plant vs RK4 at 0.02 ms over 0.5 s (%s): max angle error %.2g rad, velocity error %.2g rad/s\n",
              GetParam().bearing ? (GetParam().coriolis ? "bearing, Coriolis" : "bearing") : (GetParam().coriolis ? "rigid, Coriolis" : "rigid"),
              angle_error, velocity_error);
  EXPECT_LT(angle_error, 1e-7);
  EXPECT_LT(velocity_error, 2e-6);
}

std::string agreementCaseName(const ::testing::TestParamInfo<AgreementCase>& param_info) {
  return std::string(param_info.param.bearing ? "Bearing" : "Rigid") +
         (param_info.param.coriolis ? "Coriolis" : "NoCoriolis");
}

INSTANTIATE_TEST_SUITE_P(Models, PlantAgreement,
                         ::testing::Values(AgreementCase{false, false}, AgreementCase{false, true},
                                           AgreementCase{true, false}, AgreementCase{true, true}),
                         agreementCaseName);

// ---------------------------------------------------------------------------------------------
// 2. With pwm = 0 the back EMF brakes (p is held between 0 and p0, so τ_m θ̇ ≤ 0): the energy of
// the exact (Coriolis) model can only fall.

TEST(PlantEnergy, FallsMonotonicallyWithZeroPwm) {
  for (bool bearing : {false, true}) {
    const PlantOptions o = makeOptions(bearing, true);
    Plant plant(parameters(), o);
    PlantState x0 = movingState(bearing);
    x0.segment<3>(kTheta) = x0.segment<3>(kQ + 2) + Vector3d(0.05, -0.04, 0.03);
    x0.segment<3>(kThetad) << 1.5, -1.0, 1.2;  // beyond Δp_max/k_pv: the band is active at first
    ASSERT_EQ(plant.reset(x0), PlantStatus::kOk);
    const double e0 = modelEnergy(o, x0);
    double previous = e0, worst_rise = 0.0;
    const int samples = static_cast<int>(std::lround(2.0 / plant.sampleTime_s()));
    for (int k = 0; k < samples; ++k) {
      ASSERT_EQ(plant.step(Vector3d::Zero()), PlantStatus::kOk) << plant.message();
      const double e = modelEnergy(o, plant.last().state);
      worst_rise = std::max(worst_rise, e - previous);
      previous = e;
    }
    // Observed: the energy falls at every sample (largest change −3e-7 J) from E0 ≈ 1.26 J to
    // ~3e-5 E0 in 2 s.
    EXPECT_LE(worst_rise, 1e-10 * e0) << (bearing ? "bearing" : "rigid");
    EXPECT_LT(previous, 1e-3 * e0) << (bearing ? "bearing" : "rigid") << ": E0 = " << e0;
  }
}

// ---------------------------------------------------------------------------------------------
// 3. Bang-bang commands: the limitation holds |I| ≤ I_max inside every interval, and reaches it.

TEST(PlantCurrentLimit, BangBangNeverExceedsImax) {
  const double i_max = parameters().motor.current_limit_A;
  Plant plant(parameters(), makeOptions(true, true));
  ASSERT_EQ(plant.reset(PlantState::Zero()), PlantStatus::kOk);
  const int samples_per_switch = static_cast<int>(std::lround(0.04 / plant.sampleTime_s()));
  const int samples = static_cast<int>(std::lround(1.0 / plant.sampleTime_s()));
  double largest_peak = 0.0;
  for (int k = 0; k < samples; ++k) {
    const double sign = (k / samples_per_switch) % 2 == 0 ? 1.0 : -1.0;
    const Vector3d pwm = sign * Vector3d(1.0, -1.0, 1.0);
    ASSERT_EQ(plant.step(pwm), PlantStatus::kOk) << plant.message();
    const auto& s = plant.last();
    EXPECT_LE(s.peak_current_A.maxCoeff(), i_max + 1e-9) << "k = " << k;
    EXPECT_LE(s.current_A.cwiseAbs().maxCoeff(), i_max + 1e-9) << "k = " << k;
    EXPECT_GE((s.peak_current_A - s.current_A.cwiseAbs()).minCoeff(), 0.0);
    largest_peak = std::max(largest_peak, s.peak_current_A.maxCoeff());
  }
  EXPECT_GT(largest_peak, i_max - 1e-6);
}

// ---------------------------------------------------------------------------------------------
// 4. Statuses.

TEST(PlantStatusReporting, NonFiniteCommandLeavesTheStateUnchanged) {
  Plant plant(parameters(), makeOptions(true, false));
  ASSERT_EQ(plant.reset(movingState(true), 1.5), PlantStatus::kOk);
  ASSERT_EQ(plant.step(Vector3d(0.1, 0.0, 0.0)), PlantStatus::kOk);
  const PlantState state = plant.last().state;
  const double time = plant.last().time_s;
  EXPECT_NEAR(time, 1.5 + plant.sampleTime_s(), 1e-15);
  EXPECT_EQ(plant.step(Vector3d(0.1, std::nan(""), 0.0)), PlantStatus::kNonFiniteCommand);
  EXPECT_EQ(plant.step(Vector3d(std::numeric_limits<double>::infinity(), 0.0, 0.0)), PlantStatus::kNonFiniteCommand);
  EXPECT_FALSE(plant.message().empty());
  EXPECT_EQ(plant.last().state, state);
  EXPECT_EQ(plant.last().time_s, time);
  EXPECT_EQ(plant.step(Vector3d::Zero()), PlantStatus::kOk);  // and it carries on
  EXPECT_NEAR(plant.last().time_s, time + plant.sampleTime_s(), 1e-15);
}

TEST(PlantStatusReporting, NonFiniteInitialState) {
  Plant plant(parameters(), makeOptions(true, false));
  PlantState x = PlantState::Zero();
  x(kThetad + 1) = std::nan("");
  EXPECT_EQ(plant.reset(x), PlantStatus::kNonFiniteState);
  EXPECT_FALSE(plant.message().empty());
  EXPECT_THROW(plant.step(Vector3d::Zero()), std::logic_error);  // no successful reset yet
  EXPECT_EQ(plant.reset(PlantState::Zero(), std::nan("")), PlantStatus::kNonFiniteState);
}

TEST(PlantStatusReporting, StepBeforeResetThrows) {
  Plant plant(parameters(), makeOptions(false, false));
  EXPECT_THROW(plant.step(Vector3d::Zero()), std::logic_error);
}

TEST(PlantStatusReporting, SolverFailureIsReportedAndTheLastSampleKept) {
  Plant plant(parameters(), makeOptions(true, false));
  PlantState x = movingState(true);
  x.segment<3>(kThetad).setConstant(1e308);  // finite, but the belt torque overflows
  ASSERT_EQ(plant.reset(x), PlantStatus::kOk);
  EXPECT_EQ(plant.step(Vector3d::Zero()), PlantStatus::kSolverFailure);
  EXPECT_NE(plant.message().find("CV_"), std::string::npos) << plant.message();
  EXPECT_EQ(plant.last().state, x);
  EXPECT_EQ(plant.last().time_s, 0.0);
  // A reset recovers.
  ASSERT_EQ(plant.reset(movingState(true)), PlantStatus::kOk);
  EXPECT_EQ(plant.step(Vector3d::Zero()), PlantStatus::kOk) << plant.message();
}

TEST(PlantStatusReporting, RigidPlantRejectsABearingDeflection) {
  Plant plant(parameters(), makeOptions(false, false));
  EXPECT_THROW(plant.reset(movingState(true)), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// 5. Rigid mode, sample bookkeeping and sensors.

TEST(PlantSample, RigidKeepsTheBearingAtZeroAndReportsConsistentQuantities) {
  const auto driver = parameters().driver();
  const PlantOptions o = makeOptions(false, true);
  Plant plant(parameters(), o);
  ASSERT_EQ(plant.reset(movingState(false)), PlantStatus::kOk);
  EXPECT_EQ(plant.last().pwm_command, Vector3d::Zero());
  const RigidModel model(parameters(), o.effects);
  const doggy::robot::SensorModel<3> ideal(model, 99, false);
  const double resolution = parameters().encoderResolution_rad();
  for (int k = 0; k < 100; ++k) {
    const Vector3d pwm = sinePwm(k * plant.sampleTime_s()) * 2.0;
    ASSERT_EQ(plant.step(pwm), PlantStatus::kOk) << plant.message();
    const auto& s = plant.last();
    EXPECT_EQ(s.state.segment<2>(kQ), Eigen::Vector2d::Zero());
    EXPECT_EQ(s.state.segment<2>(kQd), Eigen::Vector2d::Zero());
    EXPECT_EQ(s.pwm_command, pwm);
    double power = 0.0;
    for (int i = 0; i < 3; ++i) {
      const double v = s.state(kThetad + i);
      EXPECT_EQ(s.pwm_applied(i), doggy::fw::limitPwm(driver, pwm(i), v));
      EXPECT_EQ(s.current_A(i), doggy::fw::motorCurrent_A(driver, s.pwm_applied(i), v));
      EXPECT_EQ(s.motor_torque_Nm(i), doggy::fw::torqueFromPwm_Nm(driver, s.pwm_applied(i), v));
      power += doggy::fw::electricalPower_W(driver, s.pwm_applied(i), v);
      // Encoders: a mid-tread quantiser of θ.
      EXPECT_LE(std::abs(s.sensors.encoder_angle_rad(i) - s.state(kTheta + i)), 0.5 * resolution + 1e-15);
    }
    EXPECT_DOUBLE_EQ(s.electrical_power_W, power);
    EXPECT_EQ(s.brake_duty, doggy::fw::brakeResistorDuty(power, parameters().motor.supply_voltage_V,
                                                         parameters().motor.brake_resistance_ohm));
    // Noise off: the gyros are the ideal readings (mounting and bias included).
    const RigidModel::State xr = doggy::robot::toRigidState(s.state);
    EXPECT_EQ(s.sensors.body_gyro_rad_per_s, ideal.bodyGyroIdeal(xr));
    EXPECT_EQ(s.sensors.head_gyro_rad_per_s, ideal.headGyroIdeal(xr));
  }
  // Decelerating motors feed power back and the brake resistor takes it (§2.3.2).
  PlantState fast = movingState(false);
  fast.segment<3>(kThetad).setConstant(1.5);
  ASSERT_EQ(plant.reset(fast), PlantStatus::kOk);
  ASSERT_EQ(plant.step(Vector3d::Constant(0.1)), PlantStatus::kOk);
  EXPECT_LT(plant.last().electrical_power_W, 0.0);
  EXPECT_GT(plant.last().brake_duty, 0.0);
  EXPECT_EQ(plant.last().brake_duty,
            doggy::fw::brakeResistorDuty(plant.last().electrical_power_W, parameters().motor.supply_voltage_V,
                                         parameters().motor.brake_resistance_ohm));
}

std::vector<Vector3d> gyroSequence(std::uint64_t seed) {
  PlantOptions o = makeOptions(false, false, true);
  o.seed = seed;
  Plant plant(parameters(), o);
  EXPECT_EQ(plant.reset(movingState(false)), PlantStatus::kOk);
  std::vector<Vector3d> readings{plant.last().sensors.head_gyro_rad_per_s};
  for (int k = 0; k < 20; ++k) {
    EXPECT_EQ(plant.step(sinePwm(k * plant.sampleTime_s())), PlantStatus::kOk);
    readings.push_back(plant.last().sensors.head_gyro_rad_per_s);
  }
  return readings;
}

TEST(PlantSensors, SeedDeterminesTheNoise) {
  const auto a = gyroSequence(7);
  EXPECT_EQ(a, gyroSequence(7));
  const auto b = gyroSequence(8);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) EXPECT_NE(a[k], b[k]) << k;
}

TEST(PlantSensors, ResetRestartsTheRunExactly) {
  Plant plant(parameters(), makeOptions(true, true, true));
  auto run = [&plant] {
    EXPECT_EQ(plant.reset(movingState(true)), PlantStatus::kOk);
    for (int k = 0; k < 20; ++k) EXPECT_EQ(plant.step(sinePwm(k * plant.sampleTime_s())), PlantStatus::kOk);
    return std::make_pair(plant.last().state, plant.last().sensors.body_gyro_rad_per_s);
  };
  const auto first = run();
  EXPECT_EQ(run(), first);
}

TEST(PlantLifetime, MovedPlantKeepsWorking) {
  Plant a(parameters(), makeOptions(true, false));
  ASSERT_EQ(a.reset(movingState(true)), PlantStatus::kOk);
  ASSERT_EQ(a.step(Vector3d(0.1, 0.1, 0.1)), PlantStatus::kOk);
  Plant b(std::move(a));
  ASSERT_EQ(b.step(Vector3d(0.1, 0.1, 0.1)), PlantStatus::kOk) << b.message();
  Plant c(parameters(), makeOptions(false, false));
  c = std::move(b);
  ASSERT_EQ(c.step(Vector3d(0.1, 0.1, 0.1)), PlantStatus::kOk) << c.message();
  EXPECT_NEAR(c.last().time_s, 3 * c.sampleTime_s(), 1e-15);
  EXPECT_TRUE(c.options().bearing);
}

}  // namespace
