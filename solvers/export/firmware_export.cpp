#include "doggy/solvers/firmware_export.hpp"

#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <fmt/format.h>

#include "doggy/robot/discrete_model.hpp"
#include "doggy/robot/dynamics.hpp"
#include "doggy/robot/sensors.hpp"

namespace doggy::solvers {

namespace {

float toFloat(double value, const char* what) {
  const auto f = static_cast<float>(value);
  if (!std::isfinite(f)) throw std::invalid_argument(fmt::format("firmware export: {} is not a finite float32 ({})", what, value));
  return f;
}

// Infinite-horizon discrete LQR by iterating the Riccati difference equation to its fixed
// point: K = (R + BᵀPB)⁻¹ BᵀPA, P = Q + Aᵀ P (A − B K).
Gain infiniteHorizonLqr(const robot::RigidModel::StateMatrix& a, const robot::RigidModel::InputMatrix& b,
                        const robot::RigidModel::StateMatrix& q, const Eigen::Matrix3d& r) {
  robot::RigidModel::StateMatrix p = q;
  Gain k = Gain::Zero();
  for (int iteration = 0; iteration < 200000; ++iteration) {
    const Eigen::Matrix3d s = r + b.transpose() * p * b;
    k = s.ldlt().solve(b.transpose() * p * a);
    const robot::RigidModel::StateMatrix next = q + a.transpose() * p * (a - b * k);
    const double change = (next - p).norm();
    p = 0.5 * (next + next.transpose());
    if (change <= 1e-10 * p.norm()) {
      const auto closed_loop = (a - b * k).eval();
      const double radius = closed_loop.eigenvalues().cwiseAbs().maxCoeff();
      if (!(radius < 1.0) || !k.allFinite()) break;
      return k;
    }
  }
  throw std::invalid_argument("firmware export: the fallback LQR did not converge to a stabilising gain");
}

// The Kalman filter's model (thesis §4.4): M_0 = M_fb(0) of the bearing chain, the springs and
// the gyro mountings.
void setEstimatorModel(const robot::RobotParameters& parameters, fw::EstimatorConfig& e) {
  const robot::BearingModel bearing(parameters);
  const robot::BearingModel::LinkMatrix m0 = bearing.massMatrix(robot::BearingModel::LinkVector::Zero());
  const robot::BearingModel::LinkMatrix m0_inverse = m0.ldlt().solve(robot::BearingModel::LinkMatrix::Identity());
  for (int i = 0; i < fw::kBearingLinkCoordinates; ++i) {
    for (int j = 0; j < fw::kBearingLinkCoordinates; ++j) {
      e.link_inertia_inverse_per_kgm2[i][j] = toFloat(m0_inverse(i, j), "M_0⁻¹");
    }
  }
  for (int i = 0; i < 2; ++i) {
    e.stiffness_Nm_per_rad[i] = toFloat(parameters.bearing.stiffness_Nm_per_rad[i], "k_b");
    e.damping_Nms_per_rad[i] = toFloat(parameters.bearing.damping_Nms_per_rad[i], "d_b");
  }
  for (int i = 0; i < 3; ++i) {
    e.stiffness_Nm_per_rad[2 + i] = toFloat(parameters.joints.belt_stiffness_Nm_per_rad[i], "k_s");
    e.damping_Nms_per_rad[2 + i] = toFloat(parameters.joints.belt_damping_Nms_per_rad[i], "d_s");
  }
  const Eigen::Matrix3d body = robot::rotationFromVector(parameters.sensors.body_gyro.mounting_rotation_rad);
  const Eigen::Matrix3d head = robot::rotationFromVector(parameters.sensors.head_gyro.mounting_rotation_rad);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      e.body_gyro_mounting[i][j] = toFloat(body(i, j), "the body gyro's mounting");
      e.head_gyro_mounting[i][j] = toFloat(head(i, j), "the head gyro's mounting");
    }
    e.body_gyro_bias_rad_per_s[i] = toFloat(parameters.sensors.body_gyro.bias_rad_per_s[i], "the body gyro's bias");
    e.head_gyro_bias_rad_per_s[i] = toFloat(parameters.sensors.head_gyro.bias_rad_per_s[i], "the head gyro's bias");
  }
}

// The Kalman filter's noise: Σ_x, Σ_0 from the tuning, Σ_meas from the sensors, the gate.
void setEstimatorNoise(const robot::RobotParameters& parameters, const FirmwareTuning& tuning,
                       fw::EstimatorConfig& e) {
  constexpr int kQ = 0, kQd = 5, kTheta = 10, kThetad = 13;
  for (int i = 0; i < 5; ++i) {
    const bool bearing_coordinate = i < 2;
    e.process_noise_std[kQ + i] = toFloat(bearing_coordinate ? tuning.bearing_angle_process_std_rad : tuning.link_angle_process_std_rad, "Σ_x");
    e.process_noise_std[kQd + i] = toFloat(bearing_coordinate ? tuning.bearing_rate_process_std_rad_per_s : tuning.link_rate_process_std_rad_per_s, "Σ_x");
    e.initial_std[kQ + i] = toFloat(tuning.initial_angle_std_rad, "Σ_0");
    e.initial_std[kQd + i] = toFloat(tuning.initial_rate_std_rad_per_s, "Σ_0");
  }
  for (int i = 0; i < 3; ++i) {
    e.process_noise_std[kTheta + i] = toFloat(tuning.motor_angle_process_std_rad, "Σ_x");
    e.process_noise_std[kThetad + i] = toFloat(tuning.motor_rate_process_std_rad_per_s, "Σ_x");
    e.initial_std[kTheta + i] = toFloat(tuning.initial_angle_std_rad, "Σ_0");
    e.initial_std[kThetad + i] = toFloat(tuning.initial_rate_std_rad_per_s, "Σ_0");
  }
  // An encoder's error is its quantisation, uniform over one count: variance resolution²/12.
  e.encoder_noise_std_rad = toFloat(parameters.encoderResolution_rad() / std::sqrt(12.0), "the encoder noise");
  // A gyro without noise in the parameters still gets a floor: Σ_meas must stay positive.
  e.body_gyro_noise_std_rad_per_s = toFloat(std::max(parameters.sensors.body_gyro.noise_std_rad_per_s, 1e-4), "the gyro noise");
  e.head_gyro_noise_std_rad_per_s = toFloat(std::max(parameters.sensors.head_gyro.noise_std_rad_per_s, 1e-4), "the gyro noise");
  e.gate_sigma = toFloat(tuning.gate_sigma, "the innovation gate");
  e.max_variance = toFloat(tuning.max_variance, "the divergence bound");
}

void setFallbackGain(const robot::RobotParameters& parameters, const FirmwareTuning& tuning, fw::FirmwareConfig& c) {
  const Gain k = fallbackLqrGain(parameters, tuning);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < fw::kControlStates; ++j) c.fallback_gain[i][j] = toFloat(k(i, j), "the fallback gain");
  }
  for (float& v : c.rest_state) v = 0.0F;
}

// The joint-range guard: the range of the parameter file, the tuning's margins and the brake
// deceleration the firmware may count on.
void setJointRangeGuard(const robot::RobotParameters& parameters, const FirmwareTuning& tuning, fw::FirmwareConfig& c) {
  const Eigen::Vector3d brake_deceleration_rad_per_s2 = guaranteedBrakeDeceleration_rad_per_s2(parameters);
  fw::JointRangeGuardConfig& guard = c.joint_range;
  for (int i = 0; i < fw::kJoints; ++i) {
    guard.lower_limit_rad[i] = toFloat(parameters.joints.lower_limit_rad(i), "a lower joint limit");
    guard.upper_limit_rad[i] = toFloat(parameters.joints.upper_limit_rad(i), "an upper joint limit");
    guard.margin_rad[i] = toFloat(tuning.joint_range_margin_rad[static_cast<std::size_t>(i)], "a joint-range margin");
    guard.brake_deceleration_rad_per_s2[i] = toFloat(brake_deceleration_rad_per_s2(i), "a brake deceleration");
  }
  if (!fw::usableJointRangeGuard(guard)) {
    throw std::invalid_argument("firmware export: a joint-range margin is negative or wider than half the joint's range");
  }
}

}  // namespace

// Fallback: LQR about the rest pose (thesis §5.5.4, footnote 3: a position controller).
Gain fallbackLqrGain(const robot::RobotParameters& parameters, const FirmwareTuning& tuning) {
  robot::RobotParameters frictionless = parameters;
  frictionless.joints.coulomb_friction_Nm.setZero();
  const robot::DiscreteModel<3> model(robot::RigidModel(frictionless), parameters.sample_time_s);
  robot::RigidModel::StateMatrix a;
  robot::RigidModel::InputMatrix b;
  model.linearisedDiscretisation(robot::RigidModel::State::Zero(), robot::RigidModel::Input::Zero(), a, b);
  robot::RigidModel::State weights;
  weights << Eigen::Vector3d::Constant(tuning.fallback_angle_weight_per_rad2),
      Eigen::Vector3d::Constant(tuning.fallback_rate_weight_s2_per_rad2),
      Eigen::Vector3d::Constant(tuning.fallback_angle_weight_per_rad2),
      Eigen::Vector3d::Constant(tuning.fallback_rate_weight_s2_per_rad2);
  return infiniteHorizonLqr(a, b, weights.asDiagonal().toDenseMatrix(),
                            Eigen::Matrix3d::Identity() * tuning.fallback_input_weight_per_Nm2);
}


Eigen::Vector3d guaranteedBrakeDeceleration_rad_per_s2(const robot::RobotParameters& parameters) {
  // M(q) does not depend on the yaw q1 (the first joint turns the whole chain about a fixed
  // axis; gravity is compensated and not modelled), so a grid over pitch and roll covers every pose.
  constexpr int kGridPoints = 61;
  const robot::RigidModel model(parameters);
  const double torque_limit_Nm = parameters.torqueLimit_Nm();
  Eigen::Vector3d worst = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  for (int a = 0; a < kGridPoints; ++a) {
    for (int b = 0; b < kGridPoints; ++b) {
      const auto along = [&](int joint, int step) {
        const double lower = parameters.joints.lower_limit_rad(joint), upper = parameters.joints.upper_limit_rad(joint);
        return lower + (upper - lower) * step / (kGridPoints - 1);
      };
      robot::RigidModel::LinkMatrix inertia = model.massMatrix(Eigen::Vector3d(0.0, along(1, a), along(2, b)));
      inertia.diagonal() += parameters.joints.motor_inertia_kgm2;
      const Eigen::Matrix3d acceleration_per_torque = inertia.inverse();
      for (int i = 0; i < 3; ++i) {
        double deceleration = torque_limit_Nm * acceleration_per_torque(i, i);
        for (int j = 0; j < 3; ++j) {
          if (j == i) continue;
          const double other_torque_Nm = torque_limit_Nm + parameters.joints.coulomb_friction_Nm(j);
          deceleration -= std::abs(acceleration_per_torque(i, j)) * other_torque_Nm;
        }
        worst(i) = std::min(worst(i), deceleration);
      }
    }
  }
  if (!(worst.minCoeff() > 0.0)) {
    throw std::invalid_argument(fmt::format("firmware export: full torque cannot brake every joint whatever the others do "
                                            "(worst decelerations {}, {}, {} rad/s²)", worst(0), worst(1), worst(2)));
  }
  return worst;
}

fw::FirmwareConfig firmwareConfig(const robot::RobotParameters& parameters, const FirmwareTuning& tuning) {
  fw::FirmwareConfig c{};
  c.sample_time_s = toFloat(parameters.sample_time_s, "the sample time");
  c.encoder_resolution_rad = toFloat(parameters.encoderResolution_rad(), "the encoder resolution");
  c.supply_voltage_V = toFloat(parameters.motor.supply_voltage_V, "U_max");
  c.resistance_ohm = toFloat(parameters.motor.resistance_ohm, "R_m");
  c.current_limit_A = toFloat(parameters.motor.current_limit_A, "I_max");
  c.back_emf_pwm_s_per_rad = toFloat(parameters.motor.back_emf_pwm_s_per_rad, "k_pv");
  c.brake_resistance_ohm = toFloat(parameters.motor.brake_resistance_ohm, "the brake resistance");
  setEstimatorModel(parameters, c.estimator);
  setEstimatorNoise(parameters, tuning, c.estimator);
  setFallbackGain(parameters, tuning, c);
  setJointRangeGuard(parameters, tuning, c);
  c.bumpless_decay_per_sample = toFloat(std::exp(-parameters.sample_time_s / tuning.bumpless_time_constant_s), "the bumpless decay");
  if (tuning.link_timeout_s <= 0.0 || tuning.recovery_frames < 1 || tuning.recovery_frames > 255) {
    throw std::invalid_argument("firmware export: the link timeout must be positive and recovery_frames in [1, 255]");
  }
  c.link_timeout_samples = static_cast<std::uint32_t>(std::lround(tuning.link_timeout_s / parameters.sample_time_s));
  c.recovery_frames = static_cast<std::uint8_t>(tuning.recovery_frames);
  return c;
}

fw::GainStep gainStep(const AffinePolicy& policy, int n) {
  if (n < 0 || n >= policy.steps()) throw std::out_of_range(fmt::format("gainStep: step {} of {}", n, policy.steps()));
  const auto j = static_cast<std::size_t>(n);
  fw::GainStep step{};
  for (int i = 0; i < fw::kJoints; ++i) {
    step.u_ff_Nm[i] = static_cast<float>(policy.u_ff[j](i));
    for (int s = 0; s < fw::kControlStates; ++s) step.gain[i][s] = static_cast<float>(policy.gain[j](i, s));
  }
  for (int s = 0; s < fw::kControlStates; ++s) step.x_ref[s] = static_cast<float>(policy.x_ref[j](s));
  return step;
}

fw::GainsMessage gainsMessage(const AffinePolicy& policy, int first_index, int count, std::uint32_t first_sample) {
  if (policy.steps() == 0) throw std::invalid_argument("gainsMessage: an empty policy");
  if (count < 1 || count > fw::kMaxGainStepsPerFrame || first_index < 0) {
    throw std::invalid_argument(fmt::format("gainsMessage: {} steps from {} (1..{} per frame)", count, first_index,
                                            fw::kMaxGainStepsPerFrame));
  }
  fw::GainsMessage message;
  message.first_sample = first_sample;
  message.count = static_cast<std::uint8_t>(count);
  for (int i = 0; i < count; ++i) {
    message.steps[i] = gainStep(policy, std::min(first_index + i, policy.steps() - 1));
  }
  return message;
}

namespace {
// A float as an exact C++17 hexadecimal literal.
std::string hex(float value) {
  if (std::isnan(value)) return "__builtin_nanf(\"\")";
  if (std::isinf(value)) return value > 0 ? "__builtin_inff()" : "-__builtin_inff()";
  char buffer[40];
  std::snprintf(buffer, sizeof(buffer), "%aF", static_cast<double>(value));
  return buffer;
}

template <std::size_t N>
std::string list(const float (&values)[N]) {
  std::string out = "{";
  for (std::size_t i = 0; i < N; ++i) out += (i ? ", " : "") + hex(values[i]);
  return out + "}";
}

template <std::size_t R, std::size_t C>
std::string list(const float (&values)[R][C]) {
  std::string out = "{";
  for (std::size_t i = 0; i < R; ++i) out += (i ? ", " : "") + list(values[i]);
  return out + "}";
}
}  // namespace

std::string firmwareConfigHeader(const fw::FirmwareConfig& c, const std::string& name) {
  const fw::EstimatorConfig& e = c.estimator;
  std::string h = "// Generated by `doggy export`; the firmware's robot model (firmware_config.hpp).\n#pragma once\n"
                  "#include \"doggy/fw/firmware_config.hpp\"\n\n";
  h += fmt::format("inline doggy::fw::FirmwareConfig {}() {{\n  doggy::fw::FirmwareConfig c{{}};\n", name);
  const auto field = [&h](const std::string& member, const std::string& value) {
    h += fmt::format("  c.{} = {};\n", member, value);
  };
  const auto vector = [&field](const std::string& member, const float* values, int size) {
    for (int i = 0; i < size; ++i) field(fmt::format("{}[{}]", member, i), hex(values[i]));
  };
  const auto matrix = [&field](const std::string& member, const float* values, int rows, int columns) {
    for (int i = 0; i < rows; ++i) {
      for (int j = 0; j < columns; ++j) field(fmt::format("{}[{}][{}]", member, i, j), hex(values[i * columns + j]));
    }
  };
  field("sample_time_s", hex(c.sample_time_s));
  field("encoder_resolution_rad", hex(c.encoder_resolution_rad));
  field("supply_voltage_V", hex(c.supply_voltage_V));
  field("resistance_ohm", hex(c.resistance_ohm));
  field("current_limit_A", hex(c.current_limit_A));
  field("back_emf_pwm_s_per_rad", hex(c.back_emf_pwm_s_per_rad));
  field("brake_resistance_ohm", hex(c.brake_resistance_ohm));
  matrix("estimator.link_inertia_inverse_per_kgm2", &e.link_inertia_inverse_per_kgm2[0][0], 5, 5);
  vector("estimator.stiffness_Nm_per_rad", e.stiffness_Nm_per_rad, 5);
  vector("estimator.damping_Nms_per_rad", e.damping_Nms_per_rad, 5);
  matrix("estimator.body_gyro_mounting", &e.body_gyro_mounting[0][0], 3, 3);
  matrix("estimator.head_gyro_mounting", &e.head_gyro_mounting[0][0], 3, 3);
  vector("estimator.body_gyro_bias_rad_per_s", e.body_gyro_bias_rad_per_s, 3);
  vector("estimator.head_gyro_bias_rad_per_s", e.head_gyro_bias_rad_per_s, 3);
  vector("estimator.process_noise_std", e.process_noise_std, 16);
  vector("estimator.initial_std", e.initial_std, 16);
  field("estimator.encoder_noise_std_rad", hex(e.encoder_noise_std_rad));
  field("estimator.body_gyro_noise_std_rad_per_s", hex(e.body_gyro_noise_std_rad_per_s));
  field("estimator.head_gyro_noise_std_rad_per_s", hex(e.head_gyro_noise_std_rad_per_s));
  field("estimator.gate_sigma", hex(e.gate_sigma));
  field("estimator.max_variance", hex(e.max_variance));
  matrix("fallback_gain", &c.fallback_gain[0][0], 3, 12);
  vector("rest_state", c.rest_state, 12);
  field("bumpless_decay_per_sample", hex(c.bumpless_decay_per_sample));
  vector("joint_range.lower_limit_rad", c.joint_range.lower_limit_rad, 3);
  vector("joint_range.upper_limit_rad", c.joint_range.upper_limit_rad, 3);
  vector("joint_range.margin_rad", c.joint_range.margin_rad, 3);
  vector("joint_range.brake_deceleration_rad_per_s2", c.joint_range.brake_deceleration_rad_per_s2, 3);
  field("link_timeout_samples", fmt::format("{}U", c.link_timeout_samples));
  field("recovery_frames", fmt::format("{}U", static_cast<unsigned>(c.recovery_frames)));
  h += "  return c;\n}\n";
  return h;
}

std::string gainScheduleHeader(const AffinePolicy& policy, const std::string& name) {
  std::string h = "// Generated by `doggy export`: a whole gain schedule compiled in (thesis §5.5.4).\n#pragma once\n"
                  "#include \"doggy/fw/messages.hpp\"\n\n";
  h += fmt::format("inline constexpr unsigned {}_steps = {}U;\n", name, policy.steps());
  h += fmt::format("static const doggy::fw::GainStep {}[{}] = {{\n", name, std::max(policy.steps(), 1));
  for (int n = 0; n < policy.steps(); ++n) {
    const fw::GainStep s = gainStep(policy, n);
    h += fmt::format("  {{{}, {}, {}}},\n", list(s.u_ff_Nm), list(s.gain), list(s.x_ref));
  }
  h += "};\n";
  return h;
}

}  // namespace doggy::solvers
