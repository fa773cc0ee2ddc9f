// Kinematics and link inertia (thesis §3.1, §3.3, Appendix A): the chain product against the
// printed closed forms, Jacobians against finite differences, gyro maps against Appendix A.3 and
// against finite differences of the frame rotations, M(q) against the kinetic energy computed
// independently from finite differences of body positions and orientations.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include <Eigen/Eigenvalues>

#include "doggy/robot/kinematics.hpp"
#include "support/finite_difference.hpp"
#include "support/test_parameters.hpp"

namespace {

using doggy::robot::BearingChain;
using doggy::robot::RigidChain;
using doggy::test::centralJacobian;
using doggy::test::relativeError;
using doggy::test::shippedParameters;
using doggy::test::uniformVector;
using Vec3 = Eigen::Vector3d;
using Vec5 = Eigen::Matrix<double, 5, 1>;

constexpr int kSamples = 200;

Vec3 randomJointAngles(std::mt19937_64& g) {
  const auto& j = shippedParameters().joints;
  return uniformVector<Vec3>(g, j.lower_limit_rad, j.upper_limit_rad);
}

Vec5 randomBearingAngles(std::mt19937_64& g) {
  Vec5 q;
  q.head<2>() = uniformVector<Eigen::Vector2d>(g, Eigen::Vector2d::Constant(-0.05), Eigen::Vector2d::Constant(0.05));
  q.tail<3>() = randomJointAngles(g);
  return q;
}

TEST(Kinematics, UprightHeadIsAtTheThesisPosition) {
  const RigidChain chain = doggy::robot::makeRigidChain(shippedParameters());
  const Vec3 head = chain.headPosition(Vec3::Zero());
  EXPECT_NEAR(head.x(), 0.0, 1e-12);
  EXPECT_NEAR(head.y(), 0.0, 1e-12);
  EXPECT_NEAR(head.z(), 2.023269, 1e-9);  // Table 5.1: (0, 0, 2.0233) m
}

TEST(Kinematics, RigidChainProductEqualsEquation3_1) {
  const auto& p = shippedParameters();
  const RigidChain chain = doggy::robot::makeRigidChain(p);
  std::mt19937_64 g(1);
  for (int i = 0; i < kSamples; ++i) {
    // Over the whole circle, not only the joint range: the identity is kinematic.
    const Vec3 q = uniformVector<Vec3>(g, Vec3::Constant(-std::numbers::pi), Vec3::Constant(std::numbers::pi));
    EXPECT_LT((chain.headPosition(q) - doggy::robot::headPositionClosedForm(p.geometry, q)).norm(), 1e-12);
  }
}

TEST(Kinematics, BearingChainProductEqualsCorrectedEquation3_15) {
  const auto& p = shippedParameters();
  const BearingChain chain = doggy::robot::makeBearingChain(p);
  std::mt19937_64 g(2);
  for (int i = 0; i < kSamples; ++i) {
    const Vec5 q = uniformVector<Vec5>(g, Vec5::Constant(-std::numbers::pi), Vec5::Constant(std::numbers::pi));
    EXPECT_LT((chain.headPosition(q) - doggy::robot::headPositionClosedForm(p.geometry, q)).norm(), 1e-12);
  }
}

TEST(Kinematics, BearingChainAtZeroBearingEqualsRigidChain) {
  const auto& p = shippedParameters();
  const RigidChain rigid = doggy::robot::makeRigidChain(p);
  const BearingChain bearing = doggy::robot::makeBearingChain(p);
  std::mt19937_64 g(3);
  for (int i = 0; i < 20; ++i) {
    const Vec3 q = randomJointAngles(g);
    Vec5 q_fb;
    q_fb << 0.0, 0.0, q;
    EXPECT_LT((rigid.headPosition(q) - bearing.headPosition(q_fb)).norm(), 1e-14);
    EXPECT_LT(relativeError(rigid.massMatrix(q), bearing.massMatrix(q_fb).bottomRightCorner<3, 3>()), 1e-14);
  }
}

TEST(Kinematics, HeadStaysOnTheReachableSphere) {
  const auto& p = shippedParameters();
  const RigidChain chain = doggy::robot::makeRigidChain(p);
  const Vec3 pivot = doggy::robot::pitchRollPivot(p.geometry);
  EXPECT_NEAR(pivot.z(), 1.0132, 1e-12);
  std::mt19937_64 g(4);
  for (int i = 0; i < kSamples; ++i) {
    EXPECT_NEAR((chain.headPosition(randomJointAngles(g)) - pivot).norm(), 1.010069, 1e-12);
  }
}

TEST(Kinematics, HeadJacobianMatchesFiniteDifferences) {
  const auto& p = shippedParameters();
  const RigidChain rigid = doggy::robot::makeRigidChain(p);
  const BearingChain bearing = doggy::robot::makeBearingChain(p);
  std::mt19937_64 g(5);
  for (int i = 0; i < 50; ++i) {
    const Vec3 q = randomJointAngles(g);
    const auto fd = centralJacobian([&](const Vec3& x) { return rigid.headPosition(x); }, q);
    EXPECT_LT(relativeError(rigid.headJacobian(q), fd), 1e-9);
    const Vec5 q_fb = randomBearingAngles(g);
    const auto fd_fb = centralJacobian([&](const Vec5& x) { return bearing.headPosition(x); }, q_fb);
    EXPECT_LT(relativeError(bearing.headJacobian(q_fb), fd_fb), 1e-9);
  }
}

TEST(Kinematics, HeadVelocityIsTheTimeDerivativeOfPosition) {  // eq. (5.6)
  const RigidChain chain = doggy::robot::makeRigidChain(shippedParameters());
  std::mt19937_64 g(6);
  for (int i = 0; i < 20; ++i) {
    const Vec3 q = randomJointAngles(g);
    const Vec3 qd = uniformVector<Vec3>(g, Vec3::Constant(-3.0), Vec3::Constant(3.0));
    const double h = 1e-6;
    const Vec3 fd = (chain.headPosition(q + h * qd) - chain.headPosition(q - h * qd)) / (2 * h);
    EXPECT_LT((doggy::robot::headVelocity(chain, q, qd) - fd).norm(), 1e-8);
  }
}

TEST(Kinematics, HeadVelocityDerivativeMatchesFiniteDifferences) {
  const auto& p = shippedParameters();
  const RigidChain rigid = doggy::robot::makeRigidChain(p);
  const BearingChain bearing = doggy::robot::makeBearingChain(p);
  std::mt19937_64 g(14);
  for (int i = 0; i < 20; ++i) {
    const Vec3 q = randomJointAngles(g);
    const Vec3 qd = uniformVector<Vec3>(g, Vec3::Constant(-3.0), Vec3::Constant(3.0));
    const auto fd = centralJacobian([&](const Vec3& x) { return Vec3(rigid.headJacobian(x) * qd); }, q);
    EXPECT_LT(relativeError(rigid.headVelocityJacobianWrtAngles(q, qd), fd), 1e-8);
    const Vec5 q5 = randomBearingAngles(g);
    const Vec5 qd5 = uniformVector<Vec5>(g, Vec5::Constant(-3.0), Vec5::Constant(3.0));
    const auto fd5 = centralJacobian([&](const Vec5& x) { return Vec3(bearing.headJacobian(x) * qd5); }, q5);
    EXPECT_LT(relativeError(bearing.headVelocityJacobianWrtAngles(q5, qd5), fd5), 1e-8);
  }
}

// ω (in the frame's own coordinates) from finite differences of its rotation: Rᵀ Ṙ = [ω]×.
template <int N>
Vec3 angularVelocityByFiniteDifference(const doggy::robot::SerialChain<N>& chain, int joint,
                                       const Eigen::Matrix<double, N, 1>& q,
                                       const Eigen::Matrix<double, N, 1>& qd) {
  const double h = 1e-6;
  auto rotation = [&](const Eigen::Matrix<double, N, 1>& x) -> Eigen::Matrix3d {
    const auto poses = chain.poses(x);
    return joint < N ? poses.rotation[static_cast<std::size_t>(joint)] : Eigen::Matrix3d(poses.head.linear());
  };
  const Eigen::Matrix3d r = rotation(q);
  const Eigen::Matrix3d r_dot = (rotation(q + h * qd) - rotation(q - h * qd)) / (2 * h);
  const Eigen::Matrix3d w = r.transpose() * r_dot;
  return {w(2, 1), w(0, 2), w(1, 0)};
}

TEST(Kinematics, GyroMapsMatchFiniteDifferencesOfFrameRotations) {
  const auto& p = shippedParameters();
  const RigidChain rigid = doggy::robot::makeRigidChain(p);
  const BearingChain bearing = doggy::robot::makeBearingChain(p);
  std::mt19937_64 g(7);
  for (int i = 0; i < 20; ++i) {
    const Vec5 q = randomBearingAngles(g);
    const Vec5 qd = uniformVector<Vec5>(g, Vec5::Constant(-2.0), Vec5::Constant(2.0));
    EXPECT_LT((doggy::robot::bodyAngularVelocityMap(bearing, q) * qd -
               angularVelocityByFiniteDifference(bearing, 2, q, qd)).norm(), 1e-8);
    EXPECT_LT((doggy::robot::headAngularVelocityMap(bearing, q) * qd -
               angularVelocityByFiniteDifference(bearing, 5, q, qd)).norm(), 1e-8);
    const Vec3 qr = q.tail<3>(), qdr = qd.tail<3>();
    EXPECT_LT((doggy::robot::headAngularVelocityMap(rigid, qr) * qdr -
               angularVelocityByFiniteDifference(rigid, 3, qr, qdr)).norm(), 1e-8);
  }
}

TEST(Kinematics, HeadGyroMapEqualsAppendixA16) {
  const RigidChain chain = doggy::robot::makeRigidChain(shippedParameters());
  std::mt19937_64 g(8);
  for (int i = 0; i < 50; ++i) {
    const Vec3 q = randomJointAngles(g);
    const double s2 = std::sin(q(1)), c2 = std::cos(q(1)), s3 = std::sin(q(2)), c3 = std::cos(q(2));
    Eigen::Matrix3d a16;
    a16 << -s2, 0, -1, -c2 * s3, c3, 0, c2 * c3, s3, 0;
    EXPECT_LT(relativeError(doggy::robot::headAngularVelocityMap(chain, q), a16), 1e-14);
  }
}

TEST(Kinematics, BodyGyroMapOfTheRigidModelSeesOnlyYaw) {  // eq. (A.14)
  const RigidChain chain = doggy::robot::makeRigidChain(shippedParameters());
  Eigen::Matrix3d a14;
  a14 << 0, 0, 0, 0, 0, 0, 1, 0, 0;
  EXPECT_LT(relativeError(doggy::robot::bodyAngularVelocityMap(chain, Vec3(0.3, -0.2, 0.1)), a14), 1e-15);
}

TEST(Kinematics, BearingGyroMapsEqualAppendixA15AndCorrectedA17) {
  // A.15 (body IMU, bearing columns) as printed. A.17 (head IMU, bearing columns) has a sign typo
  // in its (3,1) entry: the chain (checked above against finite differences of the rotations)
  // gives + s_b2 c2 c3 where the thesis prints − s_b2 c2 c3, the mirror of the (2,1) entry.
  const BearingChain chain = doggy::robot::makeBearingChain(shippedParameters());
  std::mt19937_64 g(13);
  for (int i = 0; i < 50; ++i) {
    const Vec5 q = randomBearingAngles(g);
    const double sb2 = std::sin(q(1)), cb2 = std::cos(q(1));
    const double s1 = std::sin(q(2)), c1 = std::cos(q(2)), s2 = std::sin(q(3)), c2 = std::cos(q(3));
    const double s3 = std::sin(q(4)), c3 = std::cos(q(4));
    Eigen::Matrix<double, 3, 2> a15, a17;
    a15 << s1 * cb2, -c1, c1 * cb2, s1, sb2, 0;
    a17 << cb2 * s1 * c2 - sb2 * s2, -c1 * c2,                                  //
        cb2 * c1 * c3 - cb2 * s1 * s2 * s3 - sb2 * c2 * s3, s1 * c3 + c1 * s2 * s3,  //
        cb2 * c1 * s3 + cb2 * s1 * s2 * c3 + sb2 * c2 * c3, s1 * s3 - c1 * s2 * c3;
    EXPECT_LT(relativeError(doggy::robot::bodyAngularVelocityMap(chain, q).leftCols<2>(), a15), 1e-14);
    EXPECT_LT(relativeError(doggy::robot::headAngularVelocityMap(chain, q).leftCols<2>(), a17), 1e-14);
    // The joint columns of the bearing model's maps are A.14 and A.16 unchanged.
    EXPECT_LT(relativeError(doggy::robot::bodyAngularVelocityMap(chain, q).rightCols<3>().col(0),
                            Eigen::Vector3d::UnitZ()), 1e-14);
  }
}

// --- link inertia ---------------------------------------------------------------------------

template <int N>
double kineticEnergyByFiniteDifferences(const doggy::robot::SerialChain<N>& chain,
                                        const Eigen::Matrix<double, N, 1>& q,
                                        const Eigen::Matrix<double, N, 1>& qd) {
  const double h = 1e-6;
  const auto plus = chain.poses(q + h * qd), minus = chain.poses(q - h * qd), now = chain.poses(q);
  double energy = 0.0;
  for (const auto& body : chain.bodies()) {
    const auto j = static_cast<std::size_t>(body.joint);
    auto com = [&](const auto& poses) -> Vec3 { return poses.rotation[j] * body.com_m + poses.origin_m[j]; };
    const Vec3 v = (com(plus) - com(minus)) / (2 * h);
    const Eigen::Matrix3d w = now.rotation[j].transpose() * (plus.rotation[j] - minus.rotation[j]) / (2 * h);
    const Vec3 omega_body(w(2, 1), w(0, 2), w(1, 0));
    energy += 0.5 * body.mass_kg * v.squaredNorm() + 0.5 * omega_body.dot(body.inertia_about_com_kgm2 * omega_body);
  }
  return energy;
}

TEST(LinkInertia, IsSymmetricPositiveDefiniteOverTheJointRange) {
  const auto& p = shippedParameters();
  const RigidChain rigid = doggy::robot::makeRigidChain(p);
  const BearingChain bearing = doggy::robot::makeBearingChain(p);
  std::mt19937_64 g(9);
  for (int i = 0; i < kSamples; ++i) {
    const Eigen::Matrix3d m = rigid.massMatrix(randomJointAngles(g));
    EXPECT_LT((m - m.transpose()).cwiseAbs().maxCoeff(), 1e-14);
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(m).eigenvalues().minCoeff(), 1e-3);
    const Eigen::Matrix<double, 5, 5> mfb = bearing.massMatrix(randomBearingAngles(g));
    EXPECT_LT((mfb - mfb.transpose()).cwiseAbs().maxCoeff(), 1e-14);
    EXPECT_GT((Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 5, 5>>(mfb).eigenvalues().minCoeff()), 1e-3);
  }
}

TEST(LinkInertia, MatchesKineticEnergyFromBodyVelocities) {
  const auto& p = shippedParameters();
  const RigidChain rigid = doggy::robot::makeRigidChain(p);
  const BearingChain bearing = doggy::robot::makeBearingChain(p);
  std::mt19937_64 g(10);
  for (int i = 0; i < 50; ++i) {
    const Vec3 q = randomJointAngles(g);
    const Vec3 qd = uniformVector<Vec3>(g, Vec3::Constant(-3.0), Vec3::Constant(3.0));
    const double t = 0.5 * qd.dot(rigid.massMatrix(q) * qd);
    EXPECT_NEAR(t, kineticEnergyByFiniteDifferences(rigid, q, qd), 1e-8 * std::max(1.0, t));
    const Vec5 q_fb = randomBearingAngles(g);
    const Vec5 qd_fb = uniformVector<Vec5>(g, Vec5::Constant(-3.0), Vec5::Constant(3.0));
    const double t_fb = 0.5 * qd_fb.dot(bearing.massMatrix(q_fb) * qd_fb);
    EXPECT_NEAR(t_fb, kineticEnergyByFiniteDifferences(bearing, q_fb, qd_fb), 1e-8 * std::max(1.0, t_fb));
  }
}

TEST(LinkInertia, YawInertiaAtRestIsPlausible) {
  // Sanity of the estimated bodies: the upright yaw inertia is the yaw body's 0.25 kg m² plus the
  // small contributions of the pitch body, rod and head close to the axis.
  const RigidChain chain = doggy::robot::makeRigidChain(shippedParameters());
  const Eigen::Matrix3d m = chain.massMatrix(Vec3::Zero());
  EXPECT_GT(m(0, 0), 0.25);
  EXPECT_LT(m(0, 0), 0.40);
  EXPECT_GT(m(1, 1), 0.4);  // pitch carries the head at 1.01 m: 0.4·1.01² + rod ≈ 0.45
}

template <int N>
void expectMassMatrixDerivativesMatchFiniteDifferences(const doggy::robot::SerialChain<N>& chain,
                                                       const Eigen::Matrix<double, N, 1>& q) {
  using JointMatrix = typename doggy::robot::SerialChain<N>::JointMatrix;
  JointMatrix m;
  std::array<JointMatrix, static_cast<std::size_t>(N)> dm;
  chain.massMatrixAndDerivatives(q, m, dm);
  EXPECT_LT(relativeError(m, chain.massMatrix(q)), 1e-15);
  for (int k = 0; k < N; ++k) {
    const double h = 1e-6;
    Eigen::Matrix<double, N, 1> qp = q, qm = q;
    qp(k) += h;
    qm(k) -= h;
    const JointMatrix fd = (chain.massMatrix(qp) - chain.massMatrix(qm)) / (2 * h);
    EXPECT_LT(relativeError(dm[static_cast<std::size_t>(k)], fd), 1e-9) << "k = " << k;
  }
}

TEST(LinkInertia, DerivativesMatchFiniteDifferences) {
  const auto& p = shippedParameters();
  const RigidChain rigid = doggy::robot::makeRigidChain(p);
  const BearingChain bearing = doggy::robot::makeBearingChain(p);
  std::mt19937_64 g(11);
  for (int i = 0; i < 20; ++i) {
    expectMassMatrixDerivativesMatchFiniteDifferences(rigid, randomJointAngles(g));
    expectMassMatrixDerivativesMatchFiniteDifferences(bearing, randomBearingAngles(g));
  }
}

TEST(LinkInertia, CoriolisEqualsTheLagrangianDefinition) {
  // c = Ṁ q̇ − ½ ∂(q̇ᵀ M q̇)/∂q, both terms by finite differences of M alone.
  const BearingChain chain = doggy::robot::makeBearingChain(shippedParameters());
  std::mt19937_64 g(12);
  for (int i = 0; i < 20; ++i) {
    const Vec5 q = randomBearingAngles(g);
    const Vec5 qd = uniformVector<Vec5>(g, Vec5::Constant(-3.0), Vec5::Constant(3.0));
    const double h = 1e-6;
    const Eigen::Matrix<double, 5, 5> m_dot = (chain.massMatrix(q + h * qd) - chain.massMatrix(q - h * qd)) / (2 * h);
    Vec5 grad;  // ∂(½ q̇ᵀ M q̇)/∂q
    for (int k = 0; k < 5; ++k) {
      Vec5 qp = q, qm = q;
      qp(k) += h;
      qm(k) -= h;
      grad(k) = 0.5 * qd.dot((chain.massMatrix(qp) - chain.massMatrix(qm)) * qd) / (2 * h);
    }
    const Vec5 expected = m_dot * qd - grad;
    Eigen::Matrix<double, 5, 5> m;
    std::array<Eigen::Matrix<double, 5, 5>, 5> dm;
    chain.massMatrixAndDerivatives(q, m, dm);
    Eigen::Matrix<double, 5, 5> dc_dqd;
    const Vec5 c = BearingChain::coriolis(dm, qd, &dc_dqd);
    EXPECT_LT((c - expected).norm(), 1e-7);
    const auto fd = centralJacobian([&](const Vec5& v) { return BearingChain::coriolis(dm, v); }, qd);
    EXPECT_LT(relativeError(dc_dqd, fd), 1e-9);
  }
}


template <typename Chain>
void expectCoriolisAngleJacobianMatchesFiniteDifferences(const Chain& chain, const typename Chain::JointVector& q,
                                                         const typename Chain::JointVector& qd) {
  using JointVector = typename Chain::JointVector;
  const auto coriolis_at = [&](const JointVector& v) {
    typename Chain::JointMatrix m;
    std::array<typename Chain::JointMatrix, Chain::kJointCount> dm;
    chain.massMatrixAndDerivatives(v, m, dm);
    return Chain::coriolis(dm, qd);
  };
  const auto fd = centralJacobian(coriolis_at, q, 1e-6);
  EXPECT_LT(relativeError(chain.coriolisAngleJacobian(q, qd), fd), 1e-8) << "analytic\n"
                                                                         << chain.coriolisAngleJacobian(q, qd)
                                                                         << "\nfd\n"
                                                                         << fd;
}

TEST(LinkInertia, CoriolisAngleJacobianMatchesFiniteDifferences) {
  // ∂c/∂q in closed form (the Newton–Euler form of c, differentiated) against central
  // differences of c = Ṁ q̇ − ½ ∂(q̇ᵀ M q̇)/∂q built from the analytic ∂M/∂q.
  const auto& p = shippedParameters();
  const RigidChain rigid = doggy::robot::makeRigidChain(p);
  const BearingChain bearing = doggy::robot::makeBearingChain(p);
  std::mt19937_64 g(13);
  for (int i = 0; i < 20; ++i) {
    expectCoriolisAngleJacobianMatchesFiniteDifferences(
        rigid, randomJointAngles(g), uniformVector<Vec3>(g, Vec3::Constant(-3.0), Vec3::Constant(3.0)));
    // Bearing angles and rates as large as the links' here: every term of the sums is exercised.
    expectCoriolisAngleJacobianMatchesFiniteDifferences(
        bearing, uniformVector<Vec5>(g, Vec5::Constant(-1.0), Vec5::Constant(1.0)),
        uniformVector<Vec5>(g, Vec5::Constant(-3.0), Vec5::Constant(3.0)));
  }
}

}  // namespace
