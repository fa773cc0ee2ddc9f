// Flexible-joint dynamics (thesis eq. (3.6), (3.14), (3.20)): the right-hand side against the
// equations written out directly, analytic Jacobians against finite differences (with and
// without the plant-only effects), and the power balance of the exact (Coriolis) model.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "doggy/robot/dynamics.hpp"
#include "support/finite_difference.hpp"
#include "support/test_parameters.hpp"

namespace {

using doggy::robot::BearingModel;
using doggy::robot::ModelEffects;
using doggy::robot::RigidModel;
using doggy::test::centralJacobian;
using doggy::test::relativeError;
using doggy::test::shippedParameters;
using doggy::test::uniformVector;

template <typename Model>
typename Model::State randomState(std::mt19937_64& g) {
  using State = typename Model::State;
  State lo = State::Constant(-2.0), hi = State::Constant(2.0);
  // Positions inside the joint ranges, small bearing angles, velocities up to a few rad/s.
  for (int i = 0; i < Model::kLinkDof; ++i) {
    const bool bearing = i < Model::kBearingDof;
    lo(i) = bearing ? -0.02 : -0.5;
    hi(i) = bearing ? 0.02 : 0.5;
  }
  State x = uniformVector<State>(g, lo, hi);
  // Motor angles close to the link angles (belt deflection of a few degrees).
  for (int i = 0; i < 3; ++i) x(Model::kTheta + i) = x(Model::kBearingDof + i) + 0.05 * (x(Model::kTheta + i) / 2.0);
  return x;
}

TEST(Friction, SigmoidIsEquation3_14) {
  for (double v : {-1.0, -0.01, -0.001, 0.0, 0.002, 0.05, 2.0}) {
    const double thesis = 2.0 * 1.8 * (1.0 / (1.0 + std::exp(-400.0 * v)) - 0.5);
    double slope = 0.0;
    EXPECT_NEAR(doggy::robot::sigmoidFriction_Nm(1.8, 400.0, v, &slope), thesis, 1e-12);
    const double h = 1e-7;
    const double fd = (doggy::robot::sigmoidFriction_Nm(1.8, 400.0, v + h) -
                       doggy::robot::sigmoidFriction_Nm(1.8, 400.0, v - h)) / (2 * h);
    EXPECT_NEAR(slope, fd, 1e-5 * std::max(1.0, std::abs(fd)));
  }
}

TEST(Friction, StribeckReducesToCoulombAndHasTheRightDerivative) {
  for (double v : {-0.5, -0.02, -0.003, 0.0, 0.004, 0.03, 1.0}) {
    EXPECT_NEAR(doggy::robot::stribeckFriction_Nm(1.2, 1.2, 0.02, 400.0, v),
                doggy::robot::sigmoidFriction_Nm(1.2, 400.0, v), 1e-14);
    double slope = 0.0;
    doggy::robot::stribeckFriction_Nm(1.2, 1.6, 0.02, 400.0, v, &slope);
    const double h = 1e-7;
    const double fd = (doggy::robot::stribeckFriction_Nm(1.2, 1.6, 0.02, 400.0, v + h) -
                       doggy::robot::stribeckFriction_Nm(1.2, 1.6, 0.02, 400.0, v - h)) / (2 * h);
    EXPECT_NEAR(slope, fd, 1e-5 * std::max(1.0, std::abs(fd)));
  }
  // Break-away friction is larger than the sliding friction just above standstill.
  EXPECT_GT(doggy::robot::stribeckFriction_Nm(1.2, 1.6, 0.02, 400.0, 0.01),
            doggy::robot::sigmoidFriction_Nm(1.2, 400.0, 0.01));
}

TEST(Dynamics, RigidRightHandSideIsEquation3_6) {
  const auto& p = shippedParameters();
  const RigidModel model(p);
  std::mt19937_64 g(1);
  const RigidModel::State x = randomState<RigidModel>(g);
  const Eigen::Vector3d u(3.0, -7.5, 1.25);
  const Eigen::Vector3d q = x.segment<3>(0), qd = x.segment<3>(3), th = x.segment<3>(6), thd = x.segment<3>(9);
  const auto& j = p.joints;
  const Eigen::Vector3d tau_c = j.belt_stiffness_Nm_per_rad.cwiseProduct(q - th) +
                                j.belt_damping_Nms_per_rad.cwiseProduct(qd - thd);  // eq. (2.2)
  Eigen::Vector3d tau_fm;
  for (int i = 0; i < 3; ++i)
    tau_fm(i) = 2.0 * j.coulomb_friction_Nm(i) * (1.0 / (1.0 + std::exp(-400.0 * thd(i))) - 0.5);
  RigidModel::State expected;
  expected << qd, -model.chain().massMatrix(q).inverse() * tau_c, thd,
      (tau_c + u - tau_fm).cwiseQuotient(j.motor_inertia_kgm2);
  EXPECT_LT(relativeError(model.derivative(x, u), expected), 1e-12);
}

TEST(Dynamics, BearingMotorRowsUseOnlyTheBeltTorques) {  // eq. (3.20): τ_cfb,3..5 ≡ τ_c
  const auto& p = shippedParameters();
  const BearingModel bearing(p);
  const RigidModel rigid(p);
  std::mt19937_64 g(2);
  const RigidModel::State xr = randomState<RigidModel>(g);
  BearingModel::State xb = BearingModel::State::Zero();
  xb.segment<3>(2) = xr.segment<3>(0);
  xb.segment<3>(7) = xr.segment<3>(3);
  xb.tail<6>() = xr.tail<6>();
  const Eigen::Vector3d u(1.0, 2.0, -3.0);
  EXPECT_LT(relativeError(bearing.derivative(xb, u).tail<3>(), rigid.derivative(xr, u).tail<3>()), 1e-13);
  // With the bearing at rest the bearing joints are still accelerated through M_fb.
  EXPECT_GT(bearing.derivative(xb, u).segment<2>(5).norm(), 0.0);
}

template <typename Model>
void expectJacobiansMatchFiniteDifferences(const ModelEffects& effects, std::uint64_t seed, double tolerance) {
  const Model model(shippedParameters(), effects);
  std::mt19937_64 g(seed);
  for (int i = 0; i < 20; ++i) {
    const typename Model::State x = randomState<Model>(g);
    const Eigen::Vector3d u = uniformVector<Eigen::Vector3d>(g, Eigen::Vector3d::Constant(-25), Eigen::Vector3d::Constant(25));
    typename Model::State f;
    typename Model::StateMatrix a;
    typename Model::InputMatrix b;
    model.derivativeAndJacobians(x, u, f, a, b);
    EXPECT_LT(relativeError(f, model.derivative(x, u)), 1e-13);
    const auto fd_a = centralJacobian([&](const typename Model::State& v) { return model.derivative(v, u); }, x, 1e-7);
    const auto fd_b = centralJacobian([&](const Eigen::Vector3d& v) { return model.derivative(x, v); }, u, 1e-5);
    EXPECT_LT(relativeError(a, fd_a), tolerance) << "sample " << i << "\nanalytic\n" << a << "\nfd\n" << fd_a;
    EXPECT_LT(relativeError(b, fd_b), tolerance);
  }
}

TEST(Dynamics, RigidJacobiansMatchFiniteDifferences) {
  expectJacobiansMatchFiniteDifferences<RigidModel>({}, 3, 1e-6);
}
TEST(Dynamics, BearingJacobiansMatchFiniteDifferences) {
  expectJacobiansMatchFiniteDifferences<BearingModel>({}, 4, 1e-6);
}
TEST(Dynamics, PlantEffectJacobiansMatchFiniteDifferences) {
  expectJacobiansMatchFiniteDifferences<RigidModel>({.coriolis = true, .static_friction = true}, 5, 1e-6);
  expectJacobiansMatchFiniteDifferences<BearingModel>({.coriolis = true, .static_friction = true}, 6, 1e-6);
}

/// jacobianProduct, the structured (scale · ∂f/∂x) · P of the discretisations, against the plain
/// dense product: for the rigid and the bearing model, with and without the plant effects, with
/// the held pwm's back EMF on the motor rows' θ̇ entries, for 12/16 and 3 columns.
template <typename Model>
void expectJacobianProductIsTheDenseProduct(const ModelEffects& effects, std::uint64_t seed) {
  const Model model(shippedParameters(), effects);
  std::mt19937_64 g(seed);
  for (int i = 0; i < 10; ++i) {
    const typename Model::State x = randomState<Model>(g);
    const Eigen::Vector3d u = uniformVector<Eigen::Vector3d>(g, Eigen::Vector3d::Constant(-25), Eigen::Vector3d::Constant(25));
    typename Model::State f;
    typename Model::StateMatrix a;
    typename Model::InputMatrix b;
    model.derivativeAndJacobians(x, u, f, a, b);
    a.template middleCols<3>(Model::kThetad) -= 0.7 * b;  // the held pwm's back EMF, as DiscreteModel does
    const auto p = uniformVector<typename Model::StateMatrix>(g, Model::StateMatrix::Constant(-1.0),
                                                              Model::StateMatrix::Constant(1.0));
    const auto p_input = uniformVector<typename Model::InputMatrix>(g, Model::InputMatrix::Constant(-1.0),
                                                                    Model::InputMatrix::Constant(1.0));
    const double scale = 0.002;
    const typename Model::StateMatrix dense = (scale * a) * p;
    const typename Model::InputMatrix dense_input = (scale * a) * p_input;
    EXPECT_LT((Model::jacobianProduct(a, scale, p) - dense).norm(), 1e-13 * dense.norm()) << i;
    EXPECT_LT((Model::jacobianProduct(a, scale, p_input) - dense_input).norm(), 1e-13 * dense_input.norm()) << i;
  }
}

TEST(Dynamics, JacobianProductIsTheDenseProduct) {
  expectJacobianProductIsTheDenseProduct<RigidModel>({}, 11);
  expectJacobianProductIsTheDenseProduct<RigidModel>({.coriolis = true, .static_friction = true}, 12);
  expectJacobianProductIsTheDenseProduct<BearingModel>({}, 13);
  expectJacobianProductIsTheDenseProduct<BearingModel>({.coriolis = true, .static_friction = true}, 14);
}

/// ∂f/∂τ_cfb against central differences over the stiffness of each link coordinate (models
/// rebuilt from perturbed parameters): τ_c,L = k_L δ_L + …, so ∂f/∂k_L = δ_L ∂f/∂τ_c,L.
template <typename Model>
void expectCouplingJacobianMatchesFiniteDifferences(const ModelEffects& effects, std::uint64_t seed) {
  const doggy::robot::RobotParameters& p = shippedParameters();
  const Model model(p, effects);
  std::mt19937_64 g(seed);
  for (int i = 0; i < 10; ++i) {
    const typename Model::State x = randomState<Model>(g);
    const Eigen::Vector3d u = uniformVector<Eigen::Vector3d>(g, Eigen::Vector3d::Constant(-25), Eigen::Vector3d::Constant(25));
    typename Model::State f;
    typename Model::StateMatrix a;
    typename Model::InputMatrix b;
    typename Model::CouplingMatrix coupling;
    model.derivativeAndJacobians(x, u, f, a, b, &coupling);
    typename Model::LinkVector deflection = x.template segment<Model::kLinkDof>(Model::kQ);  // δ of eq. (3.18)
    deflection.template tail<3>() -= x.template segment<3>(Model::kTheta);
    for (int link = 0; link < Model::kLinkDof; ++link) {
      const bool bearing = link < Model::kBearingDof;
      const int motor = std::max(link - Model::kBearingDof, 0);  // the belt's motor (unused for the bearing)
      const auto with_stiffness = [&](const Eigen::Matrix<double, 1, 1>& k) {
        doggy::robot::RobotParameters changed = p;
        (bearing ? changed.bearing.stiffness_Nm_per_rad(link) : changed.joints.belt_stiffness_Nm_per_rad(motor)) = k(0);
        return Model(changed, effects).derivative(x, u);
      };
      const double k = bearing ? p.bearing.stiffness_Nm_per_rad(link) : p.joints.belt_stiffness_Nm_per_rad(motor);
      const Eigen::MatrixXd fd = centralJacobian(with_stiffness, Eigen::Matrix<double, 1, 1>(k), 1e-4 * k);
      EXPECT_LT(relativeError(deflection(link) * coupling.col(link), fd), 1e-7) << "link " << link;
    }
  }
}

TEST(Dynamics, CouplingTorqueJacobianMatchesFiniteDifferences) {
  expectCouplingJacobianMatchesFiniteDifferences<RigidModel>({}, 7);
  expectCouplingJacobianMatchesFiniteDifferences<BearingModel>({.coriolis = true}, 8);
}

template <typename Model>
void expectPowerBalance(std::uint64_t seed) {
  // For the exact Lagrangian model (Coriolis on) dE/dt = θ̇ᵀ(u − τ_fm) − Σ d (relative velocity)²:
  // input power minus friction and damper losses. dE/dt is taken along the flow by a central
  // difference of E, so this checks M(q), c(q, q̇) and the coupling independently of the code.
  const Model model(shippedParameters(), {.coriolis = true});
  std::mt19937_64 g(seed);
  for (int i = 0; i < 20; ++i) {
    const typename Model::State x = randomState<Model>(g);
    const Eigen::Vector3d u = uniformVector<Eigen::Vector3d>(g, Eigen::Vector3d::Constant(-10), Eigen::Vector3d::Constant(10));
    const typename Model::State f = model.derivative(x, u);
    const double h = 1e-6;
    const double de_dt = (model.energy_J(x + h * f) - model.energy_J(x - h * f)) / (2 * h);
    const Eigen::Vector3d thd = x.template segment<3>(Model::kThetad);
    typename Model::LinkVector rate = x.template segment<Model::kLinkDof>(Model::kQd);
    rate.template tail<3>() -= thd;
    typename Model::LinkVector damping;
    if constexpr (Model::kBearingDof > 0) {
      damping << shippedParameters().bearing.damping_Nms_per_rad, shippedParameters().joints.belt_damping_Nms_per_rad;
    } else {
      damping = shippedParameters().joints.belt_damping_Nms_per_rad;
    }
    const double expected = thd.dot(u - model.motorFriction_Nm(thd)) - rate.dot(damping.cwiseProduct(rate));
    EXPECT_NEAR(de_dt, expected, 1e-6 * std::max(1.0, std::abs(expected)));
  }
}

TEST(Dynamics, CoriolisModelConservesPowerBalance) {
  expectPowerBalance<RigidModel>(7);
  expectPowerBalance<BearingModel>(8);
}

TEST(Dynamics, TrigonometricInertiaEqualsTheChain) {
  // The rigid model's M(q) and ∂M/∂q come from the trigonometric polynomial; the serial chain
  // (poses and Jacobians) is the independent reference, over the whole circle of every joint.
  const RigidModel model(shippedParameters());
  std::mt19937_64 generator(7);
  const Eigen::Vector3d pi = Eigen::Vector3d::Constant(3.141592653589793);
  double worst = 0.0, worst_derivative = 0.0;
  for (int trial = 0; trial < 500; ++trial) {
    const Eigen::Vector3d q = uniformVector<Eigen::Vector3d>(generator, -pi, pi);
    Eigen::Matrix3d m, m_chain;
    std::array<Eigen::Matrix3d, 3> dm, dm_chain;
    model.massMatrixAndDerivatives(q, m, dm);
    model.chain().massMatrixAndDerivatives(q, m_chain, dm_chain);
    const double scale = m_chain.cwiseAbs().maxCoeff();
    worst = std::max(worst, (m - m_chain).cwiseAbs().maxCoeff() / scale);
    worst = std::max(worst, (model.massMatrix(q) - m_chain).cwiseAbs().maxCoeff() / scale);
    for (std::size_t k = 0; k < 3; ++k) {
      worst_derivative = std::max(worst_derivative, (dm[k] - dm_chain[k]).cwiseAbs().maxCoeff() / scale);
    }
  }
  EXPECT_LT(worst, 1e-12);
  EXPECT_LT(worst_derivative, 1e-12);
}

}  // namespace
