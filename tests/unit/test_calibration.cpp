// The calibration of thesis ch. 4 (robot/calibration): every residual's Jacobian and the
// parameter sensitivities of F (with and without the Coriolis terms) against finite differences
// of the project's model, the SO(3) manifold, the log checks and statuses, truth recovery from
// synthetic logs of the CVODE plant (noise-free: 0.1 %; with sensor noise: every true value
// within 3 reported standard deviations), and the model check (its statistics on series of known
// correlation; passing on a log the model fits, failing without the plant's Coriolis terms,
// widening σ by the ratio of an understated noise). Built twice: the default suite, and with DOGGY_CALIBRATION_SLOW_TESTS the 60 s,
// 15 000-sample timing run (label slow).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "doggy/calibration/calibration.hpp"
#include "doggy/calibration/calibration_excitation.hpp"
#include "doggy/calibration/calibration_model_check.hpp"
#include "doggy/calibration/calibration_residuals.hpp"
#include "doggy/robot/kinematics.hpp"
#include "doggy/robot/plant.hpp"
#include "doggy/robot/sensors.hpp"
#include "support/finite_difference.hpp"
#include "support/test_parameters.hpp"

namespace {

using doggy::calibration::CalibrationDynamics;
using doggy::calibration::CalibrationLog;
using doggy::calibration::CalibrationModelKind;
using doggy::calibration::CalibrationOptions;
using doggy::calibration::CalibrationResult;
using doggy::calibration::CalibrationSample;
using doggy::calibration::CalibrationStatus;
using doggy::calibration::Gyro;
using doggy::robot::RobotParameters;
using doggy::test::centralJacobian;
using doggy::test::relativeError;
using doggy::test::shippedParameters;

// --- synthetic logs from the CVODE plant --------------------------------------------------------

struct SyntheticLog {
  bool coriolis = false;  // the plant's Coriolis terms
  CalibrationLog log;
  std::vector<doggy::robot::PlantState> truth;  // plant layout, per sample
  double peak_current_A = 0.0;
  double max_joint_limit_fraction = 0.0;
};

/// The calibration excitation run through the plant (`bearing` on or off, gyro noise on or off;
/// the encoders are always quantised, the gyros always biased and rotated), sampled as the
/// firmware logs it: the readings at t_n and the pwm then held over [t_n, t_n + T_s).
SyntheticLog simulateLog(const RobotParameters& truth, bool bearing, bool noise, double duration_s,
                         std::uint64_t seed = 7, bool coriolis = false) {
  doggy::robot::PlantOptions options;
  options.bearing = bearing;
  options.effects.coriolis = coriolis;
  options.sensor_noise = noise;
  options.seed = seed;
  doggy::robot::Plant plant(truth, options);
  EXPECT_EQ(plant.reset(doggy::robot::PlantState::Zero()), doggy::robot::PlantStatus::kOk);
  const double ts = truth.sample_time_s;
  const auto samples = static_cast<std::size_t>(std::llround(duration_s / ts)) + 1;
  SyntheticLog out;
  out.coriolis = coriolis;
  for (std::size_t n = 0; n < samples; ++n) {
    const doggy::robot::PlantSample& last = plant.last();
    CalibrationSample s;
    s.time_s = static_cast<double>(n) * ts;
    s.pwm = doggy::calibration::calibrationExcitationPwm(s.time_s, duration_s);
    s.encoder_counts = last.sensors.encoder_counts;
    s.body_gyro_rad_per_s = last.sensors.body_gyro_rad_per_s;
    s.head_gyro_rad_per_s = last.sensors.head_gyro_rad_per_s;
    out.log.samples.push_back(s);
    out.truth.push_back(last.state);
    out.peak_current_A = std::max(out.peak_current_A, last.peak_current_A.cwiseAbs().maxCoeff());
    for (int i = 0; i < 3; ++i) {
      const double q = last.state(doggy::robot::BearingModel::kQ + 2 + i);
      const double limit = q > 0 ? truth.joints.upper_limit_rad(i) : truth.joints.lower_limit_rad(i);
      out.max_joint_limit_fraction = std::max(out.max_joint_limit_fraction, q / limit);
    }
    if (n + 1 < samples) {
      EXPECT_EQ(plant.step(s.pwm), doggy::robot::PlantStatus::kOk);
    }
  }
  return out;
}

/// The calibration's options for `model` with the model's Coriolis terms as the log's plant had
/// them: a matching model.
CalibrationOptions matchingOptions(const SyntheticLog& log, CalibrationModelKind model = CalibrationModelKind::kRigid) {
  CalibrationOptions options;
  options.model = model;
  options.coriolis = log.coriolis;
  return options;
}

/// The initial guess: every dynamics parameter off by 15–30 %, the biases zero, the mounting
/// rotations turned by about 1° away from the truth. The body IMU's rotation about the yaw axis,
/// which the rigid model cannot see, is perturbed only when `perturb_body_yaw`.
RobotParameters perturbedGuess(const RobotParameters& truth, bool bearing, bool perturb_body_yaw) {
  RobotParameters p = truth;
  p.motor.resistance_ohm *= 1.25;           // k_pwm × 0.8
  p.motor.back_emf_pwm_s_per_rad *= 1.2;    // with it k_mi × 0.96 … the pair moves apart
  p.joints.motor_inertia_kgm2.array() *= Eigen::Array3d(1.2, 0.8, 1.25);
  p.joints.coulomb_friction_Nm.array() *= Eigen::Array3d(0.75, 1.3, 1.2);
  p.joints.belt_stiffness_Nm_per_rad.array() *= Eigen::Array3d(0.8, 1.2, 1.15);
  p.joints.belt_damping_Nms_per_rad.array() *= Eigen::Array3d(1.3, 0.7, 1.25);
  if (bearing) {
    p.bearing.stiffness_Nm_per_rad.array() *= Eigen::Array2d(1.2, 0.8);
    p.bearing.damping_Nms_per_rad.array() *= Eigen::Array2d(0.8, 1.25);
  }
  p.sensors.body_gyro.bias_rad_per_s.setZero();
  p.sensors.head_gyro.bias_rad_per_s.setZero();
  const auto turned = [](const Eigen::Vector3d& rotation_vector, const Eigen::Vector3d& right) {
    const Eigen::Matrix3d r = doggy::robot::rotationFromVector(rotation_vector) * doggy::robot::rotationFromVector(right);
    const Eigen::AngleAxisd aa(r);
    return Eigen::Vector3d(aa.angle() * aa.axis());
  };
  p.sensors.body_gyro.mounting_rotation_rad =
      turned(truth.sensors.body_gyro.mounting_rotation_rad, Eigen::Vector3d(0.015, -0.02, perturb_body_yaw ? 0.02 : 0.0));
  p.sensors.head_gyro.mounting_rotation_rad =
      turned(truth.sensors.head_gyro.mounting_rotation_rad, Eigen::Vector3d(-0.02, 0.01, 0.015));
  return p;
}

/// The true value of every estimate, by name.
std::vector<double> trueValues(const CalibrationResult& result, const RobotParameters& truth, bool bearing) {
  std::vector<double> values;
  Eigen::VectorXd lambda = bearing ? Eigen::VectorXd(doggy::calibration::logDynamicsParameters<5>(truth))
                                   : Eigen::VectorXd(doggy::calibration::logDynamicsParameters<3>(truth));
  for (Eigen::Index i = 0; i < lambda.size(); ++i) values.push_back(std::exp(lambda(i)));
  for (const Eigen::Vector3d* v : {&truth.sensors.body_gyro.bias_rad_per_s, &truth.sensors.head_gyro.bias_rad_per_s,
                                   &truth.sensors.body_gyro.mounting_rotation_rad,
                                   &truth.sensors.head_gyro.mounting_rotation_rad}) {
    for (int i = 0; i < 3; ++i) values.push_back((*v)(i));
  }
  EXPECT_EQ(values.size(), result.estimates.size());
  return values;
}

void printEstimates(const CalibrationResult& result, const std::vector<double>& truth) {
  std::printf("status %s, cost %.6g -> %.6g, %d iterations, solve %.2f s, covariance %.2f s, total %.2f s, "
              "%zu residuals, %zu unknowns, %zu current-limited samples\n",
              doggy::calibration::toString(result.status), result.initial_cost, result.final_cost, result.iterations,
              result.solve_time_s, result.covariance_time_s, result.total_time_s, result.residuals, result.unknowns,
              result.current_limited_samples);
  const doggy::calibration::ModelCheck& check = result.model_check;
  std::printf("model check: %s; sigma %s (x%.3g); reduced chi-square %.4g\n", check.message.c_str(),
              check.standard_deviation_action.c_str(), check.standard_deviation_scale, check.reduced_chi_square);
  for (const auto& g : check.groups) {
    std::printf("  %-24s rms %8.4g (bound %.4g) autocorrelation sum %8.3g (bound %.3g) tau %6.2f%s %s\n", g.name.c_str(),
                g.rms, g.rms_bound, g.autocorrelation_sum, check.whiteness_bound, g.correlation_time,
                g.correlation_time_resolved ? "" : " (unresolved)", g.passed ? "ok" : "FAILED");
  }
  for (std::size_t i = 0; i < result.estimates.size(); ++i) {
    const auto& e = result.estimates[i];
    std::printf("  %-44s true %12.6g initial %12.6g estimate %12.6g sigma %10.3g  rel.err %9.2e  z %6.2f\n",
                e.name.c_str(), truth[i], e.initial_value, e.value, e.standard_deviation,
                std::abs(e.value - truth[i]) / std::abs(truth[i]), (e.value - truth[i]) / e.standard_deviation);
  }
}

void expectFiniteSummary(const CalibrationResult& result, std::size_t samples, int states) {
  ASSERT_EQ(result.status, CalibrationStatus::kConverged) << result.message << "\n" << result.solver_report;
  EXPECT_TRUE(result.covariance_available) << result.covariance_message;
  EXPECT_LT(result.final_cost, result.initial_cost);
  EXPECT_GT(result.iterations, 0);
  EXPECT_EQ(result.states.size(), samples);
  EXPECT_EQ(result.states.front().size(), states);
  EXPECT_EQ(result.current_limited_samples, 0U);
  // The identified parameters are a valid parameter file.
  EXPECT_NO_THROW(doggy::robot::parseParameters(doggy::robot::formatParameters(result.parameters), "identified"));
}

/// Every true value inside 3 reported standard deviations, and the deviations small enough to
/// mean something (a huge σ would pass any z-test).
void expectWithinThreeSigma(const CalibrationResult& result, const std::vector<double>& true_values, int dynamics_parameters,
                            double max_relative_dynamics_std) {
  double worst_z = 0.0;
  for (std::size_t i = 0; i < result.estimates.size(); ++i) {
    const auto& e = result.estimates[i];
    ASSERT_TRUE(std::isfinite(e.standard_deviation) && e.standard_deviation > 0.0) << e.name;
    const double z = (e.value - true_values[i]) / e.standard_deviation;
    worst_z = std::max(worst_z, std::abs(z));
    EXPECT_LT(std::abs(z), 3.0) << e.name;
    if (static_cast<int>(i) < dynamics_parameters) {
      EXPECT_LT(e.standard_deviation / e.value, max_relative_dynamics_std) << e.name;
    }
  }
  std::printf("largest |z| %.2f\n", worst_z);
}

#ifndef DOGGY_CALIBRATION_SLOW_TESTS

// --- derivatives -----------------------------------------------------------------------------

/// A random moving state (bearing deflections an order of magnitude smaller, as on the robot).
template <int NL>
typename doggy::robot::FlexibleJointModel<NL>::State randomState(std::mt19937_64& g) {
  using Model = doggy::robot::FlexibleJointModel<NL>;
  std::uniform_real_distribution<double> d(-1.0, 1.0);
  typename Model::State x;
  for (int k = 0; k < x.size(); ++k) x(k) = 0.4 * d(g);
  for (int k = 0; k < Model::kBearingDof; ++k) {
    x(Model::kQ + k) *= 0.02;
    x(Model::kQd + k) *= 0.2;
  }
  return x;
}

template <int NL>
void expectDynamicsJacobians(std::uint64_t seed, bool coriolis) {
  using Dynamics = CalibrationDynamics<NL>;
  using LogParameters = typename Dynamics::LogParameters;
  const RobotParameters& p = shippedParameters();
  const LogParameters lambda = doggy::calibration::logDynamicsParameters<NL>(p);
  const Dynamics dynamics(p, lambda, 4, coriolis);
  EXPECT_EQ(dynamics.coriolis(), coriolis);
  // The same F as the project's discrete model with the pwm held.
  const doggy::robot::DiscreteModel<NL> reference(
      doggy::robot::FlexibleJointModel<NL>(p, doggy::robot::ModelEffects{.coriolis = coriolis, .static_friction = false}),
      p.sample_time_s, 4, doggy::robot::InputHold::kPwm);
  std::mt19937_64 g(seed);
  std::uniform_real_distribution<double> d(-1.0, 1.0);
  for (int trial = 0; trial < 8; ++trial) {
    const auto x = randomState<NL>(g);
    const Eigen::Vector3d pwm(0.2 * d(g), 0.2 * d(g), 0.2 * d(g));
    typename Dynamics::StateMatrix a;
    typename Dynamics::ParameterJacobian j;
    const auto next = dynamics.stepWithJacobians(x, pwm, a, j);
    const Eigen::Vector3d u = p.k_pwm() * p.motor.supply_voltage_V * pwm - p.k_mi() * x.template segment<3>(Dynamics::Model::kThetad);
    EXPECT_LT(relativeError(next, reference.step(x, u)), 1e-14);
    EXPECT_LT(relativeError(next, dynamics.step(x, pwm)), 1e-14);
    const auto fd_a = centralJacobian([&](const typename Dynamics::State& v) { return dynamics.step(v, pwm); }, x, 1e-7);
    // ∂F/∂λ through models rebuilt from the perturbed parameter file: independent of the
    // sensitivity propagation and of how the parameters enter f.
    const auto fd_j =
        centralJacobian([&](const LogParameters& l) { return Dynamics(p, l, 4, coriolis).step(x, pwm); }, lambda, 1e-6);
    EXPECT_LT(relativeError(a, fd_a), 1e-7) << "NL " << NL << ", Coriolis " << coriolis;
    EXPECT_LT(relativeError(j, fd_j), 1e-7) << "NL " << NL << ", Coriolis " << coriolis << "\n" << (j - fd_j);
  }
}

TEST(CalibrationDynamics, JacobiansAreTheDerivativesOfTheDiscreteModel) {
  for (const bool coriolis : {false, true}) {
    expectDynamicsJacobians<3>(1, coriolis);
    expectDynamicsJacobians<5>(2, coriolis);
  }
}

template <int NL>
void expectGyroModel(std::uint64_t seed) {
  using Model = doggy::robot::FlexibleJointModel<NL>;
  const RobotParameters& p = shippedParameters();
  const Model model(p);
  const doggy::robot::SensorModel<NL> sensors(model, 1, false);
  std::mt19937_64 g(seed);
  for (int trial = 0; trial < 8; ++trial) {
    const auto x = randomState<NL>(g);
    for (const Gyro gyro : {Gyro::kBody, Gyro::kHead}) {
      const auto& gp = gyro == Gyro::kBody ? p.sensors.body_gyro : p.sensors.head_gyro;
      const Eigen::Vector4d rotation = doggy::calibration::quaternionFromRotationVector(gp.mounting_rotation_rad);
      Eigen::Matrix<double, 3, Model::kStates> d_state;
      Eigen::Matrix<double, 3, 4> d_rotation;
      const Eigen::Vector3d predicted =
          doggy::calibration::predictGyro<NL>(model.chain(), gyro, x, rotation, gp.bias_rad_per_s, &d_state, &d_rotation);
      // The same reading as the project's sensor model (eq. (4.5)/(4.6)).
      const Eigen::Vector3d reference = gyro == Gyro::kBody ? sensors.bodyGyroIdeal(x) : sensors.headGyroIdeal(x);
      EXPECT_LT(relativeError(predicted, reference), 1e-14);
      const auto fd_state = centralJacobian(
          [&](const typename Model::State& v) {
            return doggy::calibration::predictGyro<NL>(model.chain(), gyro, v, rotation, gp.bias_rad_per_s, nullptr, nullptr);
          },
          x, 1e-7);
      EXPECT_LT(relativeError(d_state, fd_state), 1e-8);
      // Along the sphere (what the manifold's tangent sees): d/dδ of R Exp(δ) at δ = 0.
      const doggy::calibration::MountingRotationManifold manifold(true);
      Eigen::Matrix<double, 4, 3, Eigen::RowMajor> plus_jacobian;
      manifold.PlusJacobian(rotation.data(), plus_jacobian.data());
      const auto fd_tangent = centralJacobian(
          [&](const Eigen::Vector3d& delta) {
            Eigen::Vector4d moved;
            manifold.Plus(rotation.data(), delta.data(), moved.data());
            return doggy::calibration::predictGyro<NL>(model.chain(), gyro, x, moved, gp.bias_rad_per_s, nullptr, nullptr);
          },
          Eigen::Vector3d::Zero().eval(), 1e-7);
      EXPECT_LT(relativeError(d_rotation * plus_jacobian, fd_tangent), 1e-8);
    }
  }
}

TEST(CalibrationGyroModel, EqualsTheSensorModelWithJacobians) {
  expectGyroModel<3>(3);
  expectGyroModel<5>(4);
}

/// Every cost function's Jacobian blocks against central differences of its own residual.
void expectCostFunctionJacobians(const ceres::CostFunction& cost, std::vector<Eigen::VectorXd> blocks,
                                 double tolerance, const std::vector<const ceres::Manifold*>& manifolds = {}) {
  const int residual_size = cost.num_residuals();
  const std::vector<int32_t>& sizes = cost.parameter_block_sizes();
  ASSERT_EQ(sizes.size(), blocks.size());
  const auto evaluate = [&](const std::vector<Eigen::VectorXd>& values) {
    std::vector<const double*> pointers;
    for (const auto& v : values) pointers.push_back(v.data());
    Eigen::VectorXd r(residual_size);
    EXPECT_TRUE(cost.Evaluate(pointers.data(), r.data(), nullptr));
    return r;
  };
  std::vector<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> jac;
  std::vector<double*> jac_pointers;
  for (const int size : sizes) jac.emplace_back(residual_size, size);
  for (auto& m : jac) jac_pointers.push_back(m.data());
  std::vector<const double*> pointers;
  for (const auto& v : blocks) pointers.push_back(v.data());
  Eigen::VectorXd r(residual_size);
  ASSERT_TRUE(cost.Evaluate(pointers.data(), r.data(), jac_pointers.data()));
  EXPECT_LT(relativeError(r, evaluate(blocks)), 1e-15);
  for (std::size_t b = 0; b < blocks.size(); ++b) {
    const ceres::Manifold* manifold = b < manifolds.size() ? manifolds[b] : nullptr;
    if (manifold == nullptr) {
      const auto fd = centralJacobian(
          [&](const Eigen::VectorXd& v) {
            auto moved = blocks;
            moved[b] = v;
            return evaluate(moved);
          },
          blocks[b], 1e-7);
      EXPECT_LT(relativeError(jac[b], fd), tolerance) << "block " << b;
    } else {
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> plus(manifold->AmbientSize(), manifold->TangentSize());
      manifold->PlusJacobian(blocks[b].data(), plus.data());
      const auto fd = centralJacobian(
          [&](const Eigen::VectorXd& delta) {
            auto moved = blocks;
            manifold->Plus(blocks[b].data(), delta.data(), moved[b].data());
            return evaluate(moved);
          },
          Eigen::VectorXd::Zero(manifold->TangentSize()).eval(), 1e-7);
      EXPECT_LT(relativeError(jac[b] * plus, fd), tolerance) << "block " << b << " (tangent space)";
    }
  }
}

template <int NL>
void expectResidualJacobians(std::uint64_t seed) {
  using Dynamics = CalibrationDynamics<NL>;
  using Model = typename Dynamics::Model;
  const RobotParameters& p = shippedParameters();
  std::mt19937_64 g(seed);
  const doggy::calibration::DynamicsModelCache<NL> cache(p, 4, true);
  typename Dynamics::State inverse_std;
  for (int k = 0; k < inverse_std.size(); ++k) inverse_std(k) = 10.0 + k;  // distinct, to catch a row mix-up
  const doggy::calibration::DynamicsResidual<NL> dynamics(cache, Eigen::Vector3d(0.1, -0.05, 0.15), inverse_std);
  const Eigen::VectorXd x0 = randomState<NL>(g), x1 = randomState<NL>(g);
  const Eigen::VectorXd lambda = doggy::calibration::logDynamicsParameters<NL>(p);
  expectCostFunctionJacobians(dynamics, {x0, x1, lambda}, 1e-7);

  const doggy::calibration::EncoderResidual<NL> encoder(Eigen::Vector3d(0.1, 0.2, -0.3), 2e-5);
  expectCostFunctionJacobians(encoder, {x0}, 1e-7);

  const Model model(p);
  const doggy::calibration::MountingRotationManifold manifold(true);
  for (const Gyro gyro : {Gyro::kBody, Gyro::kHead}) {
    const doggy::calibration::GyroResidual<NL> residual(model.chain(), gyro, Eigen::Vector3d(0.3, -0.2, 0.1), 0.002);
    const Eigen::VectorXd bias = Eigen::Vector3d(0.004, -0.006, 0.003);
    const Eigen::VectorXd rotation = doggy::calibration::quaternionFromRotationVector(Eigen::Vector3d(0.02, -0.015, 0.3));
    expectCostFunctionJacobians(residual, {x0, bias, rotation}, 1e-7, {nullptr, nullptr, &manifold});
  }
}

TEST(CalibrationResiduals, JacobiansMatchFiniteDifferences) {
  expectResidualJacobians<3>(5);
  expectResidualJacobians<5>(6);
}


// --- the SO(3) manifold, parameters, excitation -----------------------------------------------

TEST(MountingRotationManifold, PlusMinusAndTheirJacobiansAreConsistent) {
  const Eigen::Vector4d x = doggy::calibration::quaternionFromRotationVector(Eigen::Vector3d(0.3, -0.2, 0.5));
  for (const bool about_z : {true, false}) {
    const doggy::calibration::MountingRotationManifold manifold(about_z);
    const int t = manifold.TangentSize();
    EXPECT_EQ(t, about_z ? 3 : 2);
    const Eigen::Vector3d delta(0.01, -0.02, 0.015);
    Eigen::Vector4d moved;
    ASSERT_TRUE(manifold.Plus(x.data(), delta.data(), moved.data()));
    EXPECT_NEAR(moved.norm(), 1.0, 1e-15);
    Eigen::Vector3d back = Eigen::Vector3d::Zero();
    ASSERT_TRUE(manifold.Minus(moved.data(), x.data(), back.data()));
    EXPECT_LT((back.head(t) - delta.head(t)).norm(), 1e-14);
    // R ⊞ δ = R Exp(δ): the rotation matrices agree, with δz dropped when it is held.
    const Eigen::Vector3d used(delta(0), delta(1), about_z ? delta(2) : 0.0);
    const Eigen::Matrix3d expected = Eigen::Quaterniond(x(0), x(1), x(2), x(3)).toRotationMatrix() *
                                     doggy::robot::rotationFromVector(used);
    EXPECT_LT((Eigen::Quaterniond(moved(0), moved(1), moved(2), moved(3)).toRotationMatrix() - expected).norm(), 1e-14);
    Eigen::Matrix<double, 4, Eigen::Dynamic, Eigen::RowMajor> plus(4, t);
    Eigen::Matrix<double, Eigen::Dynamic, 4, Eigen::RowMajor> minus(t, 4);
    manifold.PlusJacobian(x.data(), plus.data());
    manifold.MinusJacobian(x.data(), minus.data());
    EXPECT_LT((minus * plus - Eigen::MatrixXd::Identity(t, t)).norm(), 1e-14);
    const auto fd = centralJacobian(
        [&](const Eigen::VectorXd& d) {
          Eigen::Vector4d out;
          manifold.Plus(x.data(), d.data(), out.data());
          return out;
        },
        Eigen::VectorXd::Zero(t).eval(), 1e-7);
    EXPECT_LT(relativeError(plus, fd), 1e-8);
  }
  // The rotation-vector conversions invert each other, small angles included.
  for (const Eigen::Vector3d& v : {Eigen::Vector3d(0.02, -0.015, 0.01), Eigen::Vector3d(1e-9, 2e-9, -1e-9),
                                  Eigen::Vector3d(1.0, -2.0, 0.5)}) {
    EXPECT_LT((doggy::calibration::rotationVectorFromQuaternion(doggy::calibration::quaternionFromRotationVector(v)) - v).norm(),
              1e-15 * std::max(1.0, v.norm()) + 1e-24);
  }
}

TEST(CalibrationParameters, LogParametersRoundTripThroughTheParameterFile) {
  const RobotParameters& p = shippedParameters();
  auto lambda = doggy::calibration::logDynamicsParameters<5>(p);
  lambda.array() += 0.1;  // every parameter × e^0.1
  const RobotParameters changed = doggy::calibration::withLogDynamicsParameters<5>(p, lambda);
  const double factor = std::exp(0.1);
  EXPECT_NEAR(changed.k_pwm() / p.k_pwm(), factor, 1e-14);
  EXPECT_NEAR(changed.k_mi() / p.k_mi(), factor, 1e-14);
  EXPECT_NEAR(changed.bearing.damping_Nms_per_rad(1) / p.bearing.damping_Nms_per_rad(1), factor, 1e-14);
  EXPECT_EQ(changed.motor.supply_voltage_V, p.motor.supply_voltage_V);  // U_max is not calibrated
  // What the calibration writes reads back as the same numbers.
  const RobotParameters reread = doggy::robot::parseParameters(doggy::robot::formatParameters(changed), "changed");
  EXPECT_LT((doggy::calibration::logDynamicsParameters<5>(reread) - lambda).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_EQ(doggy::calibration::dynamicsParameterName(CalibrationModelKind::kBearing, 17), "bearing.damping_Nms_per_rad[1]");
  EXPECT_EQ(doggy::calibration::dynamicsParameterName(CalibrationModelKind::kRigid, 0), "k_pwm_Nm_per_V");
  EXPECT_THROW(doggy::calibration::dynamicsParameterName(CalibrationModelKind::kRigid, 14), std::out_of_range);
}

TEST(CalibrationExcitation, StaysInsideTheJointRangesAndBelowTheCurrentLimit) {
  const RobotParameters& p = shippedParameters();
  const double a = doggy::calibration::kDefaultCalibrationAmplitude_pwm;
  for (double t = 0.0; t <= 20.0; t += 0.001) {
    EXPECT_LE(doggy::calibration::calibrationExcitationPwm(t, 20.0).cwiseAbs().maxCoeff(), a + 1e-15);
  }
  EXPECT_EQ(doggy::calibration::calibrationExcitationPwm(0.0, 20.0), Eigen::Vector3d::Zero());
  EXPECT_LT(doggy::calibration::calibrationExcitationPwm(20.0, 20.0).norm(), 1e-15);
  EXPECT_EQ(doggy::calibration::calibrationExcitationPwm(-1.0, 20.0), Eigen::Vector3d::Zero());
  const SyntheticLog log = simulateLog(p, true, false, 20.0);
  std::printf("20 s calibration motion: peak current %.2f A (limit %.1f A), joints up to %.0f %% of their range\n",
              log.peak_current_A, p.motor.current_limit_A, 100.0 * log.max_joint_limit_fraction);
  EXPECT_LT(log.peak_current_A, 0.8 * p.motor.current_limit_A);
  EXPECT_LT(log.max_joint_limit_fraction, 0.5);
}

// --- the model check's statistics ---------------------------------------------------------------

/// An AR(1) series x_n = φ x_{n−1} + e_n of unit-variance white e: ρ_k = φ^k and
/// τ = (1 + φ) / (1 − φ).
std::vector<double> autoregressiveSeries(double phi, std::size_t samples, std::uint64_t seed) {
  std::mt19937_64 g(seed);
  std::normal_distribution<double> noise;
  std::vector<double> series(samples);
  double x = noise(g) / std::sqrt(1.0 - phi * phi);  // started in its stationary distribution
  for (double& v : series) {
    v = x;
    x = phi * x + noise(g);
  }
  return series;
}

TEST(CalibrationModelCheck, StatisticsOfSeriesOfKnownCorrelation) {
  using doggy::calibration::autocorrelation;
  using doggy::calibration::integratedCorrelationTime;
  constexpr std::size_t kSamples = 200000;
  // White noise: every ρ_k within 4.5 standard deviations (1/√N) of 0, their sum within
  // 4.5 √(L/N) (the whiteness bound's statistic), τ = 1.
  const std::vector<double> white = autoregressiveSeries(0.0, kSamples, 21);
  const std::vector<double> rho_white = autocorrelation(white, 20);
  double sum = 0.0;
  for (const double rho : rho_white) {
    EXPECT_LT(std::abs(rho), 4.5 / std::sqrt(kSamples));
    sum += rho;
  }
  EXPECT_LT(std::abs(sum), 4.5 * std::sqrt(20.0 / kSamples));
  EXPECT_LT(integratedCorrelationTime(autocorrelation(white, 500)).tau, 1.05);
  // AR(1), φ = 0.8: ρ_k = 0.8^k, τ = 9.
  const std::vector<double> rho = autocorrelation(autoregressiveSeries(0.8, kSamples, 22), 500);
  for (const int k : {1, 2, 5, 10}) EXPECT_NEAR(rho[static_cast<std::size_t>(k - 1)], std::pow(0.8, k), 0.01) << k;
  const auto tau = integratedCorrelationTime(rho);
  EXPECT_TRUE(tau.resolved);
  EXPECT_NEAR(tau.tau, 9.0, 0.5);
  // A correlation that outlasts the window: τ is a lower bound, and says so.
  const auto long_tau = integratedCorrelationTime(autocorrelation(autoregressiveSeries(0.999, kSamples, 23), 50));
  EXPECT_FALSE(long_tau.resolved);
  EXPECT_GT(long_tau.tau, 50.0);
  // Negatively correlated (the smoother's own trace in the encoder residuals): τ is not below 1.
  EXPECT_EQ(integratedCorrelationTime(autocorrelation(autoregressiveSeries(-0.5, kSamples, 24), 50)).tau, 1.0);
  // A constant series has no correlation to speak of.
  for (const double r : autocorrelation(std::vector<double>(100, 3.0), 5)) EXPECT_EQ(r, 0.0);
  // The normal quantiles the bounds use.
  EXPECT_NEAR(doggy::calibration::normalQuantile(0.975), 1.959963984540054, 1e-10);
  EXPECT_NEAR(doggy::calibration::normalQuantile(1e-3), -3.090232306167814, 1e-10);
  EXPECT_NEAR(doggy::calibration::normalQuantile(1.0 - 1e-3 / 12.0), 3.764823649533927, 1e-9);
  EXPECT_EQ(doggy::calibration::normalQuantile(0.5), 0.0);
  EXPECT_THROW(doggy::calibration::normalQuantile(1.0), std::invalid_argument);
}

// --- bad input and statuses ---------------------------------------------------------------------

TEST(CalibrationLog, ProblemsAreFoundWithTheirRow) {
  const double ts = shippedParameters().sample_time_s;
  CalibrationLog good;
  for (int n = 0; n < 20; ++n) {
    CalibrationSample s;
    s.time_s = n * ts;
    good.samples.push_back(s);
  }
  EXPECT_FALSE(doggy::calibration::findLogProblem(good, ts).has_value());
  const auto problem = [&](auto change) {
    CalibrationLog bad = good;
    change(bad);
    return doggy::calibration::findLogProblem(bad, ts).value_or("");
  };
  EXPECT_NE(problem([](CalibrationLog& l) { l.samples.resize(3); }).find("3 samples"), std::string::npos);
  EXPECT_NE(problem([](CalibrationLog& l) { l.samples[5].time_s = l.samples[4].time_s; }).find("row 5"), std::string::npos);
  EXPECT_NE(problem([ts](CalibrationLog& l) { l.samples[7].time_s += 0.5 * ts; }).find("row 7"), std::string::npos);
  EXPECT_NE(problem([](CalibrationLog& l) { l.samples[9].head_gyro_rad_per_s(1) = std::nan(""); }).find("row 9: head gyro"),
            std::string::npos);
  EXPECT_NE(problem([](CalibrationLog& l) { l.samples[2].pwm(0) = 1.5; }).find("row 2: pwm"), std::string::npos);
  EXPECT_NE(problem([](CalibrationLog& l) { l.samples[4].current_A = Eigen::Vector3d::Zero(); }).find("row 4: currents"),
            std::string::npos);  // currents in some rows only: the first row that differs from row 0
  EXPECT_NE(problem([](CalibrationLog& l) { l.samples[3].body_gyro_rad_per_s(0) = INFINITY; }).find("row 3: body gyro"),
            std::string::npos);
}

TEST(CalibrationStatus, BadInputIsAStatusNotAnException) {
  const RobotParameters& p = shippedParameters();
  const SyntheticLog synthetic = simulateLog(p, false, false, 0.2);
  const auto status_of = [&](const CalibrationLog& log, const RobotParameters& params, const CalibrationOptions& options) {
    CalibrationResult result;
    EXPECT_NO_THROW(result = doggy::calibration::calibrate(log, params, options));
    EXPECT_FALSE(result.message.empty());
    return result.status;
  };
  CalibrationLog non_monotonic = synthetic.log;
  non_monotonic.samples[10].time_s = 0.0;
  EXPECT_EQ(status_of(non_monotonic, p, {}), CalibrationStatus::kInvalidInput);
  EXPECT_EQ(status_of(CalibrationLog{}, p, {}), CalibrationStatus::kInvalidInput);
  CalibrationOptions zero_substeps;
  zero_substeps.substeps = 0;
  EXPECT_EQ(status_of(synthetic.log, p, zero_substeps), CalibrationStatus::kInvalidInput);
  CalibrationOptions negative_noise;
  negative_noise.process_noise.motor_rate_rad_per_s = -1.0;
  EXPECT_EQ(status_of(synthetic.log, p, negative_noise), CalibrationStatus::kInvalidInput);
  RobotParameters silent_gyro = p;
  silent_gyro.sensors.head_gyro.noise_std_rad_per_s = 0.0;  // and no override: cannot whiten
  EXPECT_EQ(status_of(synthetic.log, silent_gyro, {}), CalibrationStatus::kInvalidInput);
  RobotParameters no_friction = p;
  no_friction.joints.coulomb_friction_Nm(1) = 0.0;  // ln 0: not a positive parameter
  EXPECT_EQ(status_of(synthetic.log, no_friction, {}), CalibrationStatus::kInvalidInput);
  CalibrationOptions wrong_states;
  wrong_states.initial_states.assign(3, Eigen::VectorXd::Zero(12));
  EXPECT_EQ(status_of(synthetic.log, p, wrong_states), CalibrationStatus::kInvalidInput);
}

TEST(CalibrationStatus, ARunThatStopsEarlyIsNotConverged) {
  const RobotParameters& truth = shippedParameters();
  const SyntheticLog synthetic = simulateLog(truth, false, false, 1.0);
  CalibrationOptions options = matchingOptions(synthetic);
  options.continuation.clear();
  options.max_iterations = 1;
  const CalibrationResult result = doggy::calibration::calibrate(synthetic.log, perturbedGuess(truth, false, false), options);
  EXPECT_EQ(result.status, CalibrationStatus::kNotConverged) << result.message;
  EXPECT_NE(result.message.find("no convergence"), std::string::npos);
  EXPECT_FALSE(result.covariance_available);
  EXPECT_TRUE(std::isnan(result.estimates.front().standard_deviation));
}

// --- truth recovery -------------------------------------------------------------------------------

TEST(CalibrationRecovery, RigidNoiseFreeLogRecoversEveryParameterToATenthOfAPercent) {
  const RobotParameters& truth = shippedParameters();
  const SyntheticLog synthetic = simulateLog(truth, false, false, 5.0);
  CalibrationOptions options = matchingOptions(synthetic);
  // The gyros are noise-free here: say so (the encoders' quantisation is the only noise left).
  options.body_gyro_noise_std_rad_per_s = 1e-5;
  options.head_gyro_noise_std_rad_per_s = 1e-5;
  const CalibrationResult result = doggy::calibration::calibrate(synthetic.log, perturbedGuess(truth, false, false), options);
  const std::vector<double> true_values = trueValues(result, truth, false);
  printEstimates(result, true_values);
  expectFiniteSummary(result, synthetic.log.samples.size(), 12);
  double worst = 0.0;
  for (std::size_t i = 0; i < result.estimates.size(); ++i) {
    const double relative = std::abs(result.estimates[i].value - true_values[i]) / std::abs(true_values[i]);
    worst = std::max(worst, relative);
    EXPECT_LT(relative, 1e-3) << result.estimates[i].name;
  }
  std::printf("largest relative error %.2e\n", worst);
  // The states too: the link angles the encoders never saw, to the belt's quantisation level.
  double worst_link_angle_rad = 0.0;
  for (std::size_t n = 0; n < synthetic.truth.size(); ++n) {
    const auto truth_state = doggy::robot::toRigidState(synthetic.truth[n]);
    worst_link_angle_rad = std::max(worst_link_angle_rad, (result.states[n].head<3>() - truth_state.head<3>()).cwiseAbs().maxCoeff());
  }
  std::printf("largest link-angle error %.2e rad\n", worst_link_angle_rad);
  EXPECT_LT(worst_link_angle_rad, 1e-4);
}

TEST(CalibrationRecovery, RigidNoisyLogHasEveryTrueValueWithinThreeSigma) {
  const RobotParameters& truth = shippedParameters();
  const SyntheticLog synthetic = simulateLog(truth, false, true, 5.0);
  const CalibrationResult result =
      doggy::calibration::calibrate(synthetic.log, perturbedGuess(truth, false, false), matchingOptions(synthetic));
  const std::vector<double> true_values = trueValues(result, truth, false);
  printEstimates(result, true_values);
  expectFiniteSummary(result, synthetic.log.samples.size(), 12);
  expectWithinThreeSigma(result, true_values, doggy::calibration::DynamicsParameterLayout<3>::kSize, 2e-3);
}

TEST(CalibrationRecovery, BearingNoisyLogHasEveryTrueValueWithinThreeSigma) {
  const RobotParameters& truth = shippedParameters();
  // 6 s: the bearing damping d_b, the least-excited parameter (σ ≈ 5 %), comes out low by 1–2 σ
  // (here z −1.7 and −1.3): the states take up part of the bearing's decay within their
  // allowance Σ, a bias of the joint estimate of states and parameters (docs/calibration.md;
  // on 60 s logs −1.2 σ on average since the links' Σ is 1e-7 rad).
  const SyntheticLog synthetic = simulateLog(truth, true, true, 6.0);
  CalibrationOptions options = matchingOptions(synthetic);
  options.model = CalibrationModelKind::kBearing;
  options.progress_to_stdout = std::getenv("DOGGY_CALIBRATION_PROGRESS") != nullptr;
  // With the bearing the body IMU's rotation about the yaw axis is estimated too (perturbed here).
  const CalibrationResult result = doggy::calibration::calibrate(synthetic.log, perturbedGuess(truth, true, true), options);
  const std::vector<double> true_values = trueValues(result, truth, true);
  printEstimates(result, true_values);
  expectFiniteSummary(result, synthetic.log.samples.size(), 16);
  expectWithinThreeSigma(result, true_values, doggy::calibration::DynamicsParameterLayout<5>::kSize, 0.1);
}

// --- the model check on logs of a plant with the Coriolis terms -----------------------------------

/// The calibration of a rigid-plant log with the Coriolis terms (gyro noise on, 5 s), with or
/// without them in the model.
CalibrationResult calibrateCoriolisLog(bool coriolis_in_model, double body_gyro_noise_std_rad_per_s = 0.0) {
  const RobotParameters& truth = shippedParameters();
  static const SyntheticLog synthetic = simulateLog(truth, false, true, 5.0, 7, true);
  CalibrationOptions options = matchingOptions(synthetic);
  options.coriolis = coriolis_in_model;
  options.body_gyro_noise_std_rad_per_s = body_gyro_noise_std_rad_per_s;
  const CalibrationResult result = doggy::calibration::calibrate(synthetic.log, perturbedGuess(truth, false, false), options);
  printEstimates(result, trueValues(result, truth, false));
  return result;
}

TEST(CalibrationModelCheck, PassesWhenTheModelHasThePlantsCoriolisTerms) {
  const CalibrationResult result = calibrateCoriolisLog(true);
  expectFiniteSummary(result, 1251, 12);
  ASSERT_TRUE(result.model_check.computed);
  EXPECT_FALSE(result.model_check.mismatch) << result.model_check.message;
  EXPECT_EQ(result.model_check.standard_deviation_action, "none");
  for (const auto& e : result.estimates) EXPECT_EQ(e.standard_deviation, e.standard_deviation_if_model_fits) << e.name;
  expectWithinThreeSigma(result, trueValues(result, shippedParameters(), false),
                         doggy::calibration::DynamicsParameterLayout<3>::kSize, 2e-3);
}

TEST(CalibrationModelCheck, FiresWhenTheModelLacksTheCoriolisTerms) {
  const CalibrationResult result = calibrateCoriolisLog(false);
  ASSERT_EQ(result.status, CalibrationStatus::kConverged) << result.message;
  ASSERT_TRUE(result.model_check.computed);
  EXPECT_TRUE(result.model_check.mismatch);
  EXPECT_NE(result.model_check.message.find("does not fit"), std::string::npos) << result.model_check.message;
  // The misfit is smooth: the measurements' residuals are correlated far beyond the bound.
  for (const auto& group : result.model_check.groups) {
    if (group.name == "encoder") {
      EXPECT_GT(group.autocorrelation_sum, result.model_check.whiteness_bound);
    }
  }
  EXPECT_NE(result.model_check.standard_deviation_action, "none");
  EXPECT_TRUE(std::isfinite(result.estimates.front().standard_deviation_if_model_fits));
}

TEST(CalibrationModelCheck, WidensSigmaByTheNoiseRatioWhenTheGyroNoiseIsUnderstated) {
  // The body gyro's noise stated 20 % low (1.6 instead of 2 mrad/s): its residuals come out
  // white with rms 1.25, and every σ is widened by that ratio; the model fits.
  const CalibrationResult result = calibrateCoriolisLog(true, 0.0016);
  ASSERT_EQ(result.status, CalibrationStatus::kConverged) << result.message;
  EXPECT_TRUE(result.model_check.mismatch);
  ASSERT_EQ(result.model_check.standard_deviation_action, "widened") << result.model_check.message;
  EXPECT_NEAR(result.model_check.standard_deviation_scale, 1.25, 0.05);
  for (const auto& e : result.estimates) {
    EXPECT_NEAR(e.standard_deviation, result.model_check.standard_deviation_scale * e.standard_deviation_if_model_fits,
                1e-12 * e.standard_deviation)
        << e.name;
  }
}

#else  // DOGGY_CALIBRATION_SLOW_TESTS

/// A 60 s log at 250 Hz (15 001 samples): every true value inside 3 reported standard
/// deviations. Its time is printed, not asserted (a speed target is measured, not a test's
/// pass condition): scripts/calibration-figures.sh reports the timings.
TEST(CalibrationSlow, SixtySecondLogHasEveryTrueValueWithinThreeSigma) {
  const RobotParameters& truth = shippedParameters();
  const SyntheticLog synthetic = simulateLog(truth, false, true, 60.0);
  ASSERT_EQ(synthetic.log.samples.size(), 15001U);
  const CalibrationResult result =
      doggy::calibration::calibrate(synthetic.log, perturbedGuess(truth, false, false), matchingOptions(synthetic));
  const std::vector<double> true_values = trueValues(result, truth, false);
  printEstimates(result, true_values);
  expectFiniteSummary(result, synthetic.log.samples.size(), 12);
  expectWithinThreeSigma(result, true_values, doggy::calibration::DynamicsParameterLayout<3>::kSize, 1e-3);
  std::printf("60 s log: %d iterations, solve %.2f s, covariance %.2f s, total %.2f s\n", result.iterations,
              result.solve_time_s, result.covariance_time_s, result.total_time_s);
}

TEST(CalibrationSlow, LinearSolvers) {
  const RobotParameters& truth = shippedParameters();
  const SyntheticLog synthetic = simulateLog(truth, false, true, 60.0);
  double final_cost = -1.0;
  for (const auto solver : {doggy::calibration::LinearSolver::kSparseNormalCholesky,
                            doggy::calibration::LinearSolver::kSparseNormalCholeskyEigen,
                            doggy::calibration::LinearSolver::kSparseSchur}) {
    CalibrationOptions options = matchingOptions(synthetic);
    options.linear_solver = solver;
    options.compute_covariance = false;
    const CalibrationResult result = doggy::calibration::calibrate(synthetic.log, perturbedGuess(truth, false, false), options);
    std::printf("solver %d: %s, %d iterations, solve %.2f s, final cost %.8g\n%s\n", static_cast<int>(solver),
                doggy::calibration::toString(result.status), result.iterations, result.solve_time_s, result.final_cost,
                result.solver_report.c_str());
    EXPECT_EQ(result.status, CalibrationStatus::kConverged);
    if (final_cost < 0.0) final_cost = result.final_cost;
    EXPECT_NEAR(result.final_cost, final_cost, 1e-6 * final_cost);  // the same minimum
  }
}

#endif  // DOGGY_CALIBRATION_SLOW_TESTS

}  // namespace
