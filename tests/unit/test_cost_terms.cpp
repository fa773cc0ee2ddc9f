// Tests of the cost terms (problems/src/cost_terms.cpp, thesis §5.4): one generic test looped over
// every term checks value, gradient and Hessian against central finite differences; the barrier
// shapes and the addition semantics have their own tests.

#include "doggy/problems/cost_terms.hpp"

#include <cmath>
#include <functional>
#include <memory>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "doggy/robot/kinematics.hpp"
#include "support/finite_difference.hpp"
#include "support/test_parameters.hpp"

namespace doggy::problems {
namespace {

using test::centralJacobian;
using test::relativeError;
using Vec3 = Eigen::Vector3d;

constexpr int kX = Model::kStates;  // 12
constexpr int kU = Model::kInputs;  // 3
using StateInput = Eigen::Matrix<double, kX + kU, 1>;  // z = (x, u)
using FullHessian = Eigen::Matrix<double, kX + kU, kX + kU>;

const robot::RobotParameters& parameters() { return test::shippedParameters(); }

const robot::RigidChain& chain() {
  static const robot::RigidChain rigid = robot::makeRigidChain(parameters());
  return rigid;
}

/// What a term may be aimed at: the hit position and velocity, and the damping reference.
struct Targets {
  Vec3 position_m = Vec3::Zero();
  Vec3 velocity_mps = Vec3::Zero();
  Input reference_Nm = Input::Zero();
};

/// One term under test. Gauss–Newton terms also state their residual r(x) and weight w (from the
/// term's definition, computed here independently of the term), so the test can check
/// lxx = 2w JᵣᵀJᵣ with Jᵣ by finite differences.
struct TermCase {
  std::string label;
  std::function<std::unique_ptr<CostTerm>(const Targets&)> make;
  std::function<Eigen::VectorXd(const State&, const Targets&)> residual;  // Gauss–Newton only
  double weight = 0.0;                                                     // Gauss–Newton only
};

Barrier barrier(BarrierShape shape, double steepness) {
  Barrier b;
  b.shape = shape;
  b.steepness = steepness;
  return b;
}

std::vector<TermCase> allTerms() {
  const auto& joints = parameters().joints;
  const double torque_limit_Nm = parameters().torqueLimit_Nm();
  std::vector<TermCase> cases;
  cases.push_back({"hit_position",
                   [](const Targets& t) { return std::make_unique<HitPositionCost>(chain(), t.position_m, 1e6); },
                   [](const State& x, const Targets& t) {
                     return Eigen::VectorXd(chain().headPosition(x.segment<3>(0)) - t.position_m);
                   },
                   1e6});
  cases.push_back({"hit_velocity",
                   [](const Targets& t) { return std::make_unique<HitVelocityCost>(chain(), t.velocity_mps, 1e5); },
                   [](const State& x, const Targets& t) {
                     const Vec3 q = x.segment<3>(0), qd = x.segment<3>(3);
                     return Eigen::VectorXd(chain().headJacobian(q) * qd - t.velocity_mps);  // eq. (5.6)
                   },
                   1e5});
  cases.push_back({"return", [](const Targets&) { return std::make_unique<ReturnCost>(10.0, 1.0); }, {}, 0.0});
  cases.push_back({"return to a rest pose",
                   [](const Targets&) { return std::make_unique<ReturnCost>(10.0, 1.0, Eigen::Vector3d(0.6, -0.2, 0.1)); },
                   {}, 0.0});
  cases.push_back({"torque", [](const Targets&) { return std::make_unique<TorqueCost>(1e-3); }, {}, 0.0});
  cases.push_back({"vibration", [](const Targets&) { return std::make_unique<VibrationCost>(50.0); }, {}, 0.0});
  for (const auto& [shape, steepness] : std::vector<std::pair<BarrierShape, double>>{
           {BarrierShape::kPower, 8.0}, {BarrierShape::kPower, 1.5}, {BarrierShape::kCosh, 8.0}}) {
    cases.push_back({"joint_barrier/" + std::string(shape == BarrierShape::kPower ? "power" : "cosh") + "/" +
                         std::to_string(steepness),
                     [&joints, shape = shape, steepness = steepness](const Targets&) {
                       return std::make_unique<JointLimitBarrier>(joints.lower_limit_rad, joints.upper_limit_rad,
                                                                  100.0, barrier(shape, steepness));
                     },
                     {},
                     0.0});
  }
  for (const auto& [shape, steepness] : std::vector<std::pair<BarrierShape, double>>{
           {BarrierShape::kPower, 4.0}, {BarrierShape::kPower, 1.0}, {BarrierShape::kCosh, 3.0}}) {
    cases.push_back({"torque_barrier/" + std::string(shape == BarrierShape::kPower ? "power" : "cosh") + "/" +
                         std::to_string(steepness),
                     [torque_limit_Nm, shape = shape, steepness = steepness](const Targets&) {
                       return std::make_unique<TorqueBarrier>(torque_limit_Nm, 500.0, barrier(shape, steepness));
                     },
                     {},
                     0.0});
  }
  cases.push_back({"command_damping",
                   [](const Targets& t) {
                     return std::make_unique<CommandDamping>(1e-2, t.reference_Nm);
                   },
                   {},
                   0.0});
  return cases;
}

// --- random draws -------------------------------------------------------------------------------

State randomState(std::mt19937_64& generator) {
  const auto& joints = parameters().joints;
  const Vec3 velocity_limit(3.0, 3.0, 3.0);
  State x;
  x.segment<3>(0) = test::uniformVector(generator, joints.lower_limit_rad, joints.upper_limit_rad);
  x.segment<3>(3) = test::uniformVector(generator, Vec3(-velocity_limit), velocity_limit);
  x.segment<3>(6) = x.segment<3>(0) + test::uniformVector(generator, Vec3(-0.1, -0.1, -0.1), Vec3(0.1, 0.1, 0.1));
  x.segment<3>(9) = test::uniformVector(generator, Vec3(-velocity_limit), velocity_limit);
  return x;
}

Input randomInput(std::mt19937_64& generator) {
  return test::uniformVector(generator, Vec3(-25.0, -25.0, -25.0), Vec3(25.0, 25.0, 25.0));
}

/// A target on the reachable head sphere moving tangentially to it, and a damping reference.
Targets randomTargets(std::mt19937_64& generator) {
  const Vec3 pivot = robot::pitchRollPivot(parameters().geometry);
  const Vec3 direction = test::uniformVector(generator, Vec3(-1, -1, -1), Vec3(1, 1, 1)).normalized();
  const Vec3 velocity = test::uniformVector(generator, Vec3(-3, -3, -3), Vec3(3, 3, 3));
  Targets t;
  t.position_m = pivot + parameters().geometry.roll_to_head_m * direction;
  t.velocity_mps = velocity - velocity.dot(direction) * direction;
  t.reference_Nm = randomInput(generator);
  return t;
}

// --- the expansion in one vector and one matrix over z = (x, u) ---------------------------------

State stateOf(const StateInput& z) { return z.head<kX>(); }
Input inputOf(const StateInput& z) { return z.tail<kU>(); }

CostExpansion expansionAt(const CostTerm& term, const StateInput& z) {
  CostExpansion e;
  term.addExpansion(stateOf(z), inputOf(z), e);
  return e;
}

StateInput gradientOf(const CostExpansion& e) {
  StateInput g;
  g << e.lx, e.lu;
  return g;
}

FullHessian hessianOf(const CostExpansion& e) {
  FullHessian h;
  h.topLeftCorner<kX, kX>() = e.lxx;
  h.topRightCorner<kX, kU>() = e.lux.transpose();
  h.bottomLeftCorner<kU, kX>() = e.lux;
  h.bottomRightCorner<kU, kU>() = e.luu;
  return h;
}

CostExpansion randomExpansion(std::mt19937_64& generator) {
  std::uniform_real_distribution<double> d(-5.0, 5.0);
  CostExpansion e;
  e.value = d(generator);
  for (Eigen::Index i = 0; i < kX; ++i) e.lx(i) = d(generator);
  for (Eigen::Index i = 0; i < kU; ++i) e.lu(i) = d(generator);
  for (Eigen::Index i = 0; i < e.lxx.size(); ++i) e.lxx(i) = d(generator);
  for (Eigen::Index i = 0; i < e.luu.size(); ++i) e.luu(i) = d(generator);
  for (Eigen::Index i = 0; i < e.lux.size(); ++i) e.lux(i) = d(generator);
  return e;
}

constexpr int kPoints = 25;
constexpr double kGradientTolerance = 1e-6;
constexpr double kHessianTolerance = 1e-5;

TEST(CostTerms, EveryTermMatchesFiniteDifferences) {
  std::set<std::string> names;
  for (const TermCase& c : allTerms()) {
    SCOPED_TRACE(c.label);
    std::mt19937_64 generator(2016);
    for (int point = 0; point < kPoints; ++point) {
      const Targets targets = randomTargets(generator);
      const std::unique_ptr<CostTerm> term = c.make(targets);
      names.insert(std::string(term->name()));
      StateInput z;
      z << randomState(generator), randomInput(generator);
      const CostExpansion e = expansionAt(*term, z);

      // The value, directly and through the expansion.
      const double value = term->value(stateOf(z), inputOf(z));
      ASSERT_TRUE(std::isfinite(value));
      EXPECT_NEAR(e.value, value, 1e-12 * std::max(1.0, std::abs(value))) << "point " << point;

      // Gradient against central differences of the value.
      const auto cost = [&term](const StateInput& v) {
        return Eigen::Matrix<double, 1, 1>(term->value(stateOf(v), inputOf(v)));
      };
      const Eigen::MatrixXd gradient_fd = centralJacobian(cost, z).transpose();
      EXPECT_LT(relativeError(gradientOf(e), gradient_fd), kGradientTolerance) << "point " << point;

      // Hessian against central differences of the (analytic, just checked) gradient.
      const auto gradient = [&term](const StateInput& v) { return gradientOf(expansionAt(*term, v)); };
      const Eigen::MatrixXd hessian_fd = centralJacobian(gradient, z);
      const FullHessian hessian = hessianOf(e);
      if (term->exactHessian()) {
        EXPECT_LT(relativeError(hessian, hessian_fd), kHessianTolerance) << "point " << point;
      } else {
        // Gauss–Newton: exact in u (the residual does not depend on u) ...
        EXPECT_LT(relativeError(hessian.bottomRows<kU>(), hessian_fd.bottomRows(kU)), kHessianTolerance);
        // ... and 2w JᵣᵀJᵣ in x, symmetric positive semidefinite.
        ASSERT_TRUE(c.residual) << "a Gauss–Newton term needs its residual in the test";
        const auto residual = [&c, &targets](const State& x) { return c.residual(x, targets); };
        const Eigen::MatrixXd residual_jacobian = centralJacobian(residual, stateOf(z));
        const Eigen::MatrixXd gauss_newton = 2.0 * c.weight * residual_jacobian.transpose() * residual_jacobian;
        EXPECT_LT(relativeError(e.lxx, gauss_newton), kHessianTolerance) << "point " << point;
        EXPECT_NEAR(value, c.weight * c.residual(stateOf(z), targets).squaredNorm(), 1e-9 * std::max(1.0, value));
        EXPECT_LT(relativeError(e.lxx, e.lxx.transpose()), 1e-14);
        const Eigen::SelfAdjointEigenSolver<StateMatrix> eigen(e.lxx);
        EXPECT_GE(eigen.eigenvalues().minCoeff(), -1e-9 * std::max(1.0, eigen.eigenvalues().maxCoeff()));

        // Where the residual vanishes, Gauss–Newton is the exact Hessian.
        Targets on_target = targets;
        const Vec3 q = z.segment<3>(0), qd = z.segment<3>(3);
        on_target.position_m = chain().headPosition(q);
        on_target.velocity_mps = robot::headVelocity(chain(), q, qd);
        const std::unique_ptr<CostTerm> exact_here = c.make(on_target);
        EXPECT_NEAR(exact_here->value(stateOf(z), inputOf(z)), 0.0, 1e-12);
        const auto exact_gradient = [&exact_here](const StateInput& v) {
          return gradientOf(expansionAt(*exact_here, v));
        };
        EXPECT_LT(relativeError(hessianOf(expansionAt(*exact_here, z)), centralJacobian(exact_gradient, z)),
                  kHessianTolerance)
            << "point " << point;
      }

      // addExpansion adds: into a prefilled expansion it changes it by exactly the term's part.
      const CostExpansion prefilled = randomExpansion(generator);
      CostExpansion sum = prefilled;
      term->addExpansion(stateOf(z), inputOf(z), sum);
      const double scale = std::max(1.0, std::abs(value));
      EXPECT_NEAR(sum.value - prefilled.value, e.value, 1e-12 * scale);
      EXPECT_LT(relativeError(sum.lx - prefilled.lx, e.lx), 1e-12);
      EXPECT_LT(relativeError(sum.lu - prefilled.lu, e.lu), 1e-12);
      EXPECT_LT(relativeError(sum.lxx - prefilled.lxx, e.lxx), 1e-12);
      EXPECT_LT(relativeError(sum.luu - prefilled.luu, e.luu), 1e-12);
      EXPECT_LT(relativeError(sum.lux - prefilled.lux, e.lux), 1e-12);
    }
  }
  // Every class of cost_terms.hpp took part.
  EXPECT_EQ(names, (std::set<std::string>{"hit_position", "hit_velocity", "return", "torque", "vibration",
                                          "joint_barrier", "torque_barrier", "command_damping"}));
}

TEST(CostTerms, ExpansionsOfSeveralTermsAccumulate) {
  std::mt19937_64 generator(5);
  const Targets targets = randomTargets(generator);
  const State x = randomState(generator);
  const Input u = randomInput(generator);
  std::vector<std::unique_ptr<CostTerm>> terms;
  for (const TermCase& c : allTerms()) terms.push_back(c.make(targets));

  CostExpansion total;
  double value_sum = 0.0;
  StateMatrix lxx_sum = StateMatrix::Zero();
  Input lu_sum = Input::Zero();
  for (const auto& term : terms) {
    term->addExpansion(x, u, total);
    CostExpansion single;
    term->addExpansion(x, u, single);
    value_sum += term->value(x, u);
    lxx_sum += single.lxx;
    lu_sum += single.lu;
  }
  EXPECT_NEAR(total.value, value_sum, 1e-12 * value_sum);
  EXPECT_LT(relativeError(total.lxx, lxx_sum), 1e-13);
  EXPECT_LT(relativeError(total.lu, lu_sum), 1e-13);

  total.setZero();
  EXPECT_EQ(total.value, 0.0);
  EXPECT_TRUE(total.lx.isZero() && total.lu.isZero() && total.lxx.isZero() && total.luu.isZero() &&
              total.lux.isZero());
}

TEST(CostTerms, BarriersReachTheirWeightAtTheLimits) {
  const auto& joints = parameters().joints;
  const double limit_Nm = parameters().torqueLimit_Nm();
  for (const BarrierShape shape : {BarrierShape::kPower, BarrierShape::kCosh}) {
    const JointLimitBarrier joint_barrier(joints.lower_limit_rad, joints.upper_limit_rad, 100.0, barrier(shape, 8.0));
    State x = State::Zero();
    x.segment<3>(0) = 0.5 * (joints.lower_limit_rad + joints.upper_limit_rad);
    EXPECT_NEAR(joint_barrier.value(x, Input::Zero()), 0.0, 1e-12);  // no cost at the range centre
    x.segment<3>(0) = joints.upper_limit_rad;
    EXPECT_NEAR(joint_barrier.value(x, Input::Zero()), 300.0, 1e-9);  // 100 per joint at its limit
    x(1) = joints.lower_limit_rad(1);
    EXPECT_NEAR(joint_barrier.value(x, Input::Zero()), 300.0, 1e-9);

    const TorqueBarrier torque_barrier(limit_Nm, 500.0, barrier(shape, 4.0));
    EXPECT_NEAR(torque_barrier.value(State::Zero(), Input(limit_Nm, -limit_Nm, 0.0)), 1000.0, 1e-9);  // eq. (5.7)
  }
}

TEST(CostTerms, ConstructorsRejectBadWeightsAndSteepness) {
  EXPECT_THROW(TorqueCost(-1.0), std::invalid_argument);
  EXPECT_THROW(ReturnCost(1.0, std::nan("")), std::invalid_argument);
  EXPECT_THROW(ReturnCost(1.0, 1.0, Eigen::Vector3d(0.0, std::nan(""), 0.0)), std::invalid_argument);
  EXPECT_THROW(HitPositionCost(chain(), Vec3::Zero(), -1.0), std::invalid_argument);
  EXPECT_THROW(TorqueBarrier(25.0, 1.0, barrier(BarrierShape::kPower, 0.5)), std::invalid_argument);
  EXPECT_THROW(TorqueBarrier(0.0, 1.0, barrier(BarrierShape::kPower, 2.0)), std::invalid_argument);
  EXPECT_THROW(JointLimitBarrier(Vec3(1, 1, 1), Vec3(0, 2, 2), 1.0, barrier(BarrierShape::kPower, 2.0)),
               std::invalid_argument);
}

// --- barrier shapes (thesis §5.4.2, Fig. 5.3) ---------------------------------------------------

TEST(Barrier, ShapesAreEvenAndOneAtTheLimits) {
  for (const BarrierShape shape : {BarrierShape::kPower, BarrierShape::kCosh}) {
    for (const double gamma : {1.0, 1.5, 4.0, 8.0}) {
      SCOPED_TRACE(testing::Message() << (shape == BarrierShape::kPower ? "power" : "cosh") << " γ = " << gamma);
      const Barrier b = barrier(shape, gamma);
      double first = 1.0, second = -1.0;
      EXPECT_EQ(b.evaluate(0.0, &first, &second), 0.0);
      EXPECT_EQ(first, 0.0);
      EXPECT_GE(second, 0.0);
      EXPECT_NEAR(b.evaluate(1.0), 1.0, 1e-14);
      EXPECT_NEAR(b.evaluate(-1.0), 1.0, 1e-14);
      for (const double z : {0.1, 0.37, 0.8, 0.99, 1.2}) {
        double first_plus = 0.0, second_plus = 0.0, first_minus = 0.0, second_minus = 0.0;
        EXPECT_DOUBLE_EQ(b.evaluate(z, &first_plus, &second_plus), b.evaluate(-z, &first_minus, &second_minus));
        EXPECT_DOUBLE_EQ(first_plus, -first_minus);  // b' odd
        EXPECT_DOUBLE_EQ(second_plus, second_minus);  // b'' even
        EXPECT_GT(first_plus, 0.0);                   // increasing in |z|
        EXPECT_GT(second_plus, 0.0);                  // convex
        EXPECT_LT(b.evaluate(z), b.evaluate(std::min(1.5, z + 0.05)));
      }
    }
  }
}

TEST(Barrier, DerivativesMatchFiniteDifferences) {
  std::mt19937_64 generator(11);
  std::uniform_real_distribution<double> draw(-1.1, 1.1);
  for (const BarrierShape shape : {BarrierShape::kPower, BarrierShape::kCosh}) {
    for (const double gamma : {1.0, 1.5, 2.7, 4.0, 8.0}) {
      SCOPED_TRACE(testing::Message() << (shape == BarrierShape::kPower ? "power" : "cosh") << " γ = " << gamma);
      const Barrier b = barrier(shape, gamma);
      for (int trial = 0; trial < 50; ++trial) {
        const double z = draw(generator);
        const double h = 1e-6;
        double first = 0.0, second = 0.0;
        b.evaluate(z, &first, &second);
        double first_plus = 0.0, first_minus = 0.0;
        const double value_plus = b.evaluate(z + h, &first_plus);
        const double value_minus = b.evaluate(z - h, &first_minus);
        EXPECT_NEAR(first, (value_plus - value_minus) / (2.0 * h), 1e-7 * std::max(1.0, std::abs(first))) << z;
        EXPECT_NEAR(second, (first_plus - first_minus) / (2.0 * h), 1e-6 * std::max(1.0, std::abs(second))) << z;
      }
    }
  }
}

TEST(Barrier, PowerShapeIsTheThesisPolynomial) {
  // γ_x = 8 gives z^16 (thesis §5.4.2); γ = 1 is the quadratic with b'' = 2 everywhere.
  const Barrier steep = barrier(BarrierShape::kPower, 8.0);
  for (const double z : {-0.9, -0.3, 0.5, 0.97}) EXPECT_NEAR(steep.evaluate(z), std::pow(z, 16), 1e-15);
  const Barrier quadratic = barrier(BarrierShape::kPower, 1.0);
  for (const double z : {-0.9, 0.0, 0.5}) {
    double first = 0.0, second = 0.0;
    EXPECT_NEAR(quadratic.evaluate(z, &first, &second), z * z, 1e-15);
    EXPECT_NEAR(first, 2.0 * z, 1e-15);
    EXPECT_NEAR(second, 2.0, 1e-15);
  }
  // The cosh shape against its defining formula.
  const Barrier smooth = barrier(BarrierShape::kCosh, 3.0);
  for (const double z : {-0.9, 0.2, 0.7}) {
    EXPECT_NEAR(smooth.evaluate(z), (std::cosh(3.0 * z) - 1.0) / (std::cosh(3.0) - 1.0), 1e-14);
  }
}

}  // namespace
}  // namespace doggy::problems
