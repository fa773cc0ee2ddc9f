// Motor and driver model (thesis §2.3, §3.2.1): derived constants and the small functions shared
// with the firmware, against the thesis' numbers and against each other.
#include <gtest/gtest.h>

#include "doggy/fw/motor_driver.hpp"
#include "support/test_parameters.hpp"

namespace {

using doggy::fw::MotorDriverConstants;

MotorDriverConstants<double> constants() { return doggy::test::shippedParameters().driver(); }

TEST(MotorDriver, DerivedConstantsMatchTheParameterPage) {
  const auto c = constants();
  EXPECT_NEAR(c.pwm_per_volt_torque_Nm_per_V, 3.990, 5e-4);   // k_pwm, eq. (3.11)
  EXPECT_NEAR(c.back_emf_torque_Nm_s_per_rad, 20.38, 5e-3);   // k_mi
  EXPECT_NEAR(c.pwm_band, 0.2, 1e-12);                         // Δp_max, eq. (2.5)
  EXPECT_NEAR(c.torque_limit_Nm, 25.5, 0.05);                  // τ_lim, eq. (5.7)
  EXPECT_NEAR(c.max_power_W, 800.0, 1e-9);                     // P_max, eq. (2.8)
  EXPECT_NEAR(1.0 / c.back_emf_pwm_s_per_rad, 6.27, 5e-3);     // free-running speed at p = 1
}

TEST(MotorDriver, LimitationKeepsThePwmInTheBandAroundPwmZero) {
  const auto c = constants();
  const double velocity = 2.0;  // rad/s, p0 = 0.319
  const double p0 = doggy::fw::pwmZero(c, velocity);
  EXPECT_NEAR(p0, 0.15959 * 2.0, 1e-12);
  EXPECT_DOUBLE_EQ(doggy::fw::limitPwm(c, 0.4, velocity), 0.4);           // inside the band
  EXPECT_NEAR(doggy::fw::limitPwm(c, 1.0, velocity), p0 + 0.2, 1e-12);    // eq. (2.6), upper
  EXPECT_NEAR(doggy::fw::limitPwm(c, -1.0, velocity), p0 - 0.2, 1e-12);   // eq. (2.6), lower
  // eq. (2.7) is the clamp to [-1, 1]: at high speed p0 + 0.2 exceeds 1.
  EXPECT_DOUBLE_EQ(doggy::fw::limitPwm(c, 1.0, 6.0), 1.0);
  EXPECT_DOUBLE_EQ(doggy::fw::limitPwm(c, -1.0, -6.0), -1.0);
}

TEST(MotorDriver, CurrentAtTheBandEdgeIsTheCurrentLimit) {
  const auto c = constants();
  for (double velocity : {-5.0, -1.0, 0.0, 0.5, 3.0}) {
    const double p = doggy::fw::limitPwm(c, 1.0, velocity);
    EXPECT_NEAR(doggy::fw::motorCurrent_A(c, p, velocity), 5.0, 1e-9) << velocity;
    const double pn = doggy::fw::limitPwm(c, -1.0, velocity);
    EXPECT_NEAR(doggy::fw::motorCurrent_A(c, pn, velocity), -5.0, 1e-9) << velocity;
  }
}

TEST(MotorDriver, TorqueAndPwmAreInverse) {
  const auto c = constants();
  for (double velocity : {-3.0, 0.0, 1.7}) {
    for (double torque : {-20.0, 0.0, 4.5, 25.0}) {
      const double p = doggy::fw::pwmFromTorque(c, torque, velocity);
      EXPECT_NEAR(doggy::fw::torqueFromPwm_Nm(c, p, velocity), torque, 1e-12);
    }
  }
}

TEST(MotorDriver, TorqueIsGearTimesTorqueConstantTimesCurrent) {
  // eq. (3.7)-(3.10): τ_m = r_g k_τ I with k_τ = k_e / r_g = U_max k_pv / r_g.
  const auto& parameters = doggy::test::shippedParameters();
  const auto c = constants();
  const double k_tau = parameters.motor.supply_voltage_V * parameters.motor.back_emf_pwm_s_per_rad /
                       parameters.motor.gear_ratio;
  EXPECT_NEAR(k_tau, 0.1213, 5e-5);
  const double p = 0.3, velocity = 0.8;
  EXPECT_NEAR(doggy::fw::torqueFromPwm_Nm(c, p, velocity),
              parameters.motor.gear_ratio * k_tau * doggy::fw::motorCurrent_A(c, p, velocity), 1e-12);
}

TEST(MotorDriver, ElectricalPowerIsVoltageTimesCurrent) {
  const auto c = constants();
  const double p = -0.35, velocity = 1.2;
  const double voltage = p * c.supply_voltage_V;
  EXPECT_NEAR(doggy::fw::electricalPower_W(c, p, velocity),
              voltage * doggy::fw::motorCurrent_A(c, p, velocity), 1e-9);
}

TEST(MotorDriver, BrakeResistorDissipatesOnlyFedBackPower) {
  EXPECT_DOUBLE_EQ(doggy::fw::brakeResistorDuty(50.0, 32.0, 10.0), 0.0);
  EXPECT_DOUBLE_EQ(doggy::fw::brakeResistorDuty(0.0, 32.0, 10.0), 0.0);
  EXPECT_NEAR(doggy::fw::brakeResistorDuty(-51.2, 32.0, 10.0), 0.5, 1e-12);  // 102.4 W full duty
  EXPECT_DOUBLE_EQ(doggy::fw::brakeResistorDuty(-500.0, 32.0, 10.0), 1.0);
}

TEST(MotorDriver, FloatInstantiationForTheFirmwareAgreesWithDouble) {
  const auto& parameters = doggy::test::shippedParameters();
  const auto cf = parameters.driver<float>();
  const auto cd = parameters.driver<double>();
  EXPECT_NEAR(static_cast<double>(doggy::fw::limitPwm(cf, 0.9f, 1.5f)), doggy::fw::limitPwm(cd, 0.9, 1.5), 1e-6);
  EXPECT_NEAR(static_cast<double>(cf.torque_limit_Nm), cd.torque_limit_Nm, 1e-4);
}

}  // namespace
