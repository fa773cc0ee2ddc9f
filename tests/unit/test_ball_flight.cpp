// The ball's flight with quadratic drag: the parabola without drag, the energy balance with drag,
// the RK4's convergence order, the flight Jacobian against finite differences, the landing
// crossing and its sensitivity.

#include <cmath>

#include <gtest/gtest.h>

#include "doggy/ball/ball_parameters.hpp"
#include "doggy/ball/flight.hpp"
#include "support/finite_difference.hpp"

namespace {

using doggy::ball::BallProperties;
using doggy::ball::BallState;
using doggy::ball::fly;
using doggy::ball::FlightJacobian;

BallProperties shippedBall() { return doggy::ball::loadBallParameters(doggy::ball::defaultBallFile()).ball; }

const BallState kThrow{{4.0, 0.5, 1.5}, {-5.0, -0.6, 4.5}};

Eigen::Matrix<double, 6, 1> packed(const BallState& s) {
  Eigen::Matrix<double, 6, 1> x;
  x << s.position_m, s.velocity_m_per_s;
  return x;
}

TEST(BallFlight, WithoutDragIsTheParabolaToRoundOff) {
  BallProperties ball = shippedBall();
  ball.drag_coefficient = 0.0;
  const double t = 0.9;
  const BallState end = fly(kThrow, t, ball);
  const Eigen::Vector3d parabola = kThrow.position_m + kThrow.velocity_m_per_s * t + 0.5 * ball.gravity() * t * t;
  EXPECT_LT((end.position_m - parabola).norm(), 1e-12);
  EXPECT_LT((end.velocity_m_per_s - (kThrow.velocity_m_per_s + ball.gravity() * t)).norm(), 1e-12);
}

TEST(BallFlight, DragSlowsTheBallAgainstItsVelocity) {
  const BallProperties ball = shippedBall();
  const Eigen::Vector3d a = doggy::ball::acceleration(ball, kThrow.velocity_m_per_s);
  const Eigen::Vector3d drag = a - ball.gravity();
  EXPECT_NEAR(drag.normalized().dot(-kThrow.velocity_m_per_s.normalized()), 1.0, 1e-14);
  EXPECT_NEAR(drag.norm(), ball.dragFactor_per_m() * ball.drag_coefficient * kThrow.velocity_m_per_s.squaredNorm(), 1e-12);
}

TEST(BallFlight, EnergyFallsByTheDragWork) {
  // W_drag = −∫ m k c_d |v|³ dt, by composite Simpson over the flight sampled every 0.5 ms.
  const BallProperties ball = shippedBall();
  const double duration = 1.0;
  const int intervals = 2000;
  const double h = duration / intervals;
  double integral = 0.0;
  BallState s = kThrow;
  for (int i = 0; i <= intervals; ++i) {
    const double weight = (i == 0 || i == intervals) ? 1.0 : (i % 2 == 1 ? 4.0 : 2.0);
    integral += weight * std::pow(s.velocity_m_per_s.norm(), 3);
    if (i < intervals) s = fly(s, h, ball, 1e-4);
  }
  const double drag_work = -ball.mass_kg * ball.dragFactor_per_m() * ball.drag_coefficient * integral * h / 3.0;
  const double change = doggy::ball::mechanicalEnergy_J(ball, fly(kThrow, duration, ball)) -
                        doggy::ball::mechanicalEnergy_J(ball, kThrow);
  EXPECT_LT(drag_work, -0.02);  // a real loss: a few per cent of the ~0.8 J
  EXPECT_NEAR(change, drag_work, 1e-9 * std::abs(drag_work) + 1e-12);
}

TEST(BallFlight, ConvergesWithOrderFour) {
  const BallProperties ball = shippedBall();
  const BallState reference = fly(kThrow, 1.0, ball, 1e-4);
  double previous = 0.0;
  for (const double step : {0.1, 0.05, 0.025}) {
    const double error = (fly(kThrow, 1.0, ball, step).position_m - reference.position_m).norm();
    if (previous > 0.0) {
      const double order = std::log2(previous / error);
      EXPECT_NEAR(order, 4.0, 0.3) << "step " << step;
    }
    previous = error;
  }
  // The default step is well inside the asymptotic range: below 1e-9 m after 1 s.
  EXPECT_LT((fly(kThrow, 1.0, ball).position_m - reference.position_m).norm(), 1e-9);
}

TEST(BallFlight, JacobianMatchesFiniteDifferences) {
  const BallProperties ball = shippedBall();
  FlightJacobian jacobian;
  fly(kThrow, 0.8, ball, jacobian);
  const auto of_state = [&](const Eigen::Matrix<double, 6, 1>& x) {
    return packed(fly(BallState{x.head<3>(), x.tail<3>()}, 0.8, ball));
  };
  const Eigen::MatrixXd fd_state = doggy::test::centralJacobian(of_state, packed(kThrow), 1e-5);
  EXPECT_LT(doggy::test::relativeError(jacobian.wrt_state, fd_state), 1e-8);
  const auto of_drag = [&](const Eigen::Matrix<double, 1, 1>& c) {
    BallProperties varied = ball;
    varied.drag_coefficient = c[0];
    return packed(fly(kThrow, 0.8, varied));
  };
  const Eigen::MatrixXd fd_drag =
      doggy::test::centralJacobian(of_drag, Eigen::Matrix<double, 1, 1>(ball.drag_coefficient), 1e-5);
  EXPECT_LT(doggy::test::relativeError(jacobian.wrt_drag_coefficient, fd_drag), 1e-8);
  EXPECT_GT(jacobian.wrt_drag_coefficient.norm(), 0.1);  // c_d matters: a tracker can observe it
}

TEST(BallFlight, ZeroDurationIsTheIdentity) {
  FlightJacobian jacobian;
  const BallState end = fly(kThrow, 0.0, shippedBall(), jacobian);
  EXPECT_EQ(end.position_m, kThrow.position_m);
  EXPECT_TRUE(jacobian.wrt_state.isIdentity());
  EXPECT_THROW(fly(kThrow, -1.0, shippedBall()), std::invalid_argument);
  EXPECT_THROW(fly(kThrow, 1.0, shippedBall(), 0.0), std::invalid_argument);
}

TEST(BallFlight, DescendingCrossingAndItsSensitivity) {
  const BallProperties ball = shippedBall();
  const auto crossing = doggy::ball::descendingCrossing(kThrow, 1.0, ball, 5.0);
  ASSERT_TRUE(crossing.has_value());
  EXPECT_NEAR(crossing->state.position_m.z(), 1.0, 1e-10);
  EXPECT_LT(crossing->state.velocity_m_per_s.z(), 0.0);
  const auto landing = [&](const Eigen::Vector3d& v) {
    return Eigen::Vector2d(doggy::ball::descendingCrossing({kThrow.position_m, v}, 1.0, ball, 5.0)->state.position_m.head<2>());
  };
  const Eigen::MatrixXd fd = doggy::test::centralJacobian(landing, kThrow.velocity_m_per_s, 1e-5);
  EXPECT_LT(doggy::test::relativeError(crossing->landing_wrt_velocity, fd), 1e-7);
  // A ball that never rises to the height does not cross it going down.
  EXPECT_FALSE(doggy::ball::descendingCrossing(kThrow, 10.0, ball, 5.0).has_value());
}

}  // namespace
