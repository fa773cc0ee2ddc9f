#pragma once
// Motor and H-bridge driver model of thesis §2.3 and §3.2.1.
//
// This header is shared by the host (robot model, plant, controllers; T = double) and the
// microcontroller firmware (T = float). It therefore uses no heap, no exceptions, no Eigen and
// no standard library beyond what a freestanding build has: every function is a pure,
// constexpr-friendly computation on scalars of one joint.
//
// Conventions: θ̇ is the motor velocity on the link side in rad/s (the thesis' eq. (2.4) writes
// θ̇_m but means the link-side θ̇, see docs/parameters.md, "Thesis typos"); p is the pwm duty in
// [-1, 1]; torques are link-side N m.

namespace doggy::fw {

/// The constants of one motor and its driver, link side. Build them from the base parameters with
/// `makeMotorDriverConstants` so the derived ones are never stored twice.
template <typename T>
struct MotorDriverConstants {
  T supply_voltage_V;                // U_max, thesis §2.3
  T resistance_ohm;                  // R_m, eq. (2.5)
  T current_limit_A;                 // I_max, §2.3.1
  T back_emf_pwm_s_per_rad;          // k_pv, eq. (2.4)
  T pwm_per_volt_torque_Nm_per_V;    // k_pwm = U_max k_pv / R_m, eq. (3.11)
  T back_emf_torque_Nm_s_per_rad;    // k_mi = k_pwm U_max k_pv, eq. (3.11)
  T pwm_band;                        // Δp_max = I_max R_m / U_max, eq. (2.5)
  T max_power_W;                     // P_max = U_max² / R_m, eq. (2.8)
  T torque_limit_Nm;                 // τ_lim = Δp_max k_pwm U_max, eq. (5.7)
};

/// Derives every dependent constant from the four base ones (thesis eqs. (2.5), (2.8), (3.11),
/// (5.7)). With an ideal DC motor the torque constant equals the back-EMF constant, so
/// k_pwm = r_g k_τ / R_m = U_max k_pv / R_m and the gear ratio cancels (docs/parameters.md, `motor`).
template <typename T>
constexpr MotorDriverConstants<T> makeMotorDriverConstants(T supply_voltage_V, T resistance_ohm,
                                                           T current_limit_A,
                                                           T back_emf_pwm_s_per_rad) {
  MotorDriverConstants<T> c{};
  c.supply_voltage_V = supply_voltage_V;
  c.resistance_ohm = resistance_ohm;
  c.current_limit_A = current_limit_A;
  c.back_emf_pwm_s_per_rad = back_emf_pwm_s_per_rad;
  c.pwm_per_volt_torque_Nm_per_V = supply_voltage_V * back_emf_pwm_s_per_rad / resistance_ohm;
  c.back_emf_torque_Nm_s_per_rad =
      c.pwm_per_volt_torque_Nm_per_V * supply_voltage_V * back_emf_pwm_s_per_rad;
  c.pwm_band = current_limit_A * resistance_ohm / supply_voltage_V;
  c.max_power_W = supply_voltage_V * supply_voltage_V / resistance_ohm;
  c.torque_limit_Nm = c.pwm_band * c.pwm_per_volt_torque_Nm_per_V * supply_voltage_V;
  return c;
}

template <typename T>
constexpr T clampScalar(T value, T lower, T upper) {
  return value < lower ? lower : (value > upper ? upper : value);
}

/// pwm zero p_0: the duty at which the back EMF cancels the supply and no current flows,
/// thesis eq. (2.4).
template <typename T>
constexpr T pwmZero(const MotorDriverConstants<T>& c, T motor_velocity_rad_per_s) {
  return c.back_emf_pwm_s_per_rad * motor_velocity_rad_per_s;
}

/// Current limitation: the commanded duty is confined to p_0 ± Δp_max (eq. (2.6)) and then to the
/// duty range [-1, 1] (eq. (2.7), read as the clamp min(1, max(-1, p̃))).
template <typename T>
constexpr T limitPwm(const MotorDriverConstants<T>& c, T pwm_set, T motor_velocity_rad_per_s) {
  const T p0 = pwmZero(c, motor_velocity_rad_per_s);
  const T limited = clampScalar(pwm_set, p0 - c.pwm_band, p0 + c.pwm_band);
  return clampScalar(limited, T(-1), T(1));
}

/// Motor current from the applied duty, eq. (2.3).
template <typename T>
constexpr T motorCurrent_A(const MotorDriverConstants<T>& c, T pwm, T motor_velocity_rad_per_s) {
  return c.supply_voltage_V * (pwm - pwmZero(c, motor_velocity_rad_per_s)) / c.resistance_ohm;
}

/// Link-side motor torque τ_m from the applied duty, eq. (3.12): k_pwm U_max p − k_mi θ̇.
template <typename T>
constexpr T torqueFromPwm_Nm(const MotorDriverConstants<T>& c, T pwm, T motor_velocity_rad_per_s) {
  return c.pwm_per_volt_torque_Nm_per_V * c.supply_voltage_V * pwm -
         c.back_emf_torque_Nm_s_per_rad * motor_velocity_rad_per_s;
}

/// The duty that produces a link-side torque, the inverse of eq. (3.12):
/// p = (τ_m + k_mi θ̇) / (k_pwm U_max). No limitation is applied here.
template <typename T>
constexpr T pwmFromTorque(const MotorDriverConstants<T>& c, T torque_Nm, T motor_velocity_rad_per_s) {
  return (torque_Nm + c.back_emf_torque_Nm_s_per_rad * motor_velocity_rad_per_s) /
         (c.pwm_per_volt_torque_Nm_per_V * c.supply_voltage_V);
}

/// Electrical power a motor draws (positive) or feeds back as a generator (negative),
/// eq. (2.8): P_i = P_max p_i (p_i − p_0,i).
template <typename T>
constexpr T electricalPower_W(const MotorDriverConstants<T>& c, T pwm, T motor_velocity_rad_per_s) {
  return c.max_power_W * pwm * (pwm - pwmZero(c, motor_velocity_rad_per_s));
}

/// Duty of the brake resistor that dissipates the power fed back by the motors (§2.3.2): when the
/// total power P = Σ P_i of eq. (2.9) is negative, the resistor (U_max² / R_brake at full duty)
/// is switched on for the fraction −P / (U_max² / R_brake), at most 1.
template <typename T>
constexpr T brakeResistorDuty(T total_power_W, T supply_voltage_V, T brake_resistance_ohm) {
  if (!(total_power_W < T(0))) return T(0);
  const T full_duty_power_W = supply_voltage_V * supply_voltage_V / brake_resistance_ohm;
  return clampScalar(-total_power_W / full_duty_power_W, T(0), T(1));
}

}  // namespace doggy::fw
