// The ball–head impact: momentum along the normal and the restitution relation to round-off, the
// friction bound, sticking and sliding.

#include <random>

#include <gtest/gtest.h>

#include "doggy/ball_task/impact.hpp"

namespace {

using doggy::ball_task::impact;
using doggy::ball_task::ImpactResult;

constexpr double kMass = 0.03;
const doggy::ball::ImpactProperties kFoam{0.2, 0.6, 0.5};  // head radius, e, μ

Eigen::Vector3d randomVector(std::mt19937_64& random, double scale) {
  std::normal_distribution<double> normal(0.0, scale);
  return {normal(random), normal(random), normal(random)};
}

TEST(Impact, MomentumRestitutionAndFrictionBoundOverRandomImpacts) {
  std::mt19937_64 random(11);
  int sticking = 0, sliding = 0;
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d n = randomVector(random, 1.0).normalized();
    const Eigen::Vector3d head = randomVector(random, 1.5);
    Eigen::Vector3d ball = randomVector(random, 5.0);
    if ((ball - head).dot(n) > 0.0) ball -= 2.0 * (ball - head).dot(n) * n;  // make it approach
    const ImpactResult r = impact(ball, head, n, kFoam, kMass);
    ASSERT_TRUE(r.approaching);
    const double scale = 1e-14 * (1.0 + ball.norm() + head.norm());
    // Momentum change along n is the normal impulse; the tangential one is ⟂ n.
    EXPECT_NEAR(kMass * (r.rebound_velocity_m_per_s - ball).dot(n), r.normal_impulse_Ns, kMass * scale);
    EXPECT_NEAR(r.tangential_impulse_Ns.dot(n), 0.0, kMass * scale);
    // Restitution: the relative normal velocity reversed and scaled by e.
    EXPECT_NEAR((r.rebound_velocity_m_per_s - head).dot(n), -kFoam.normal_restitution * (ball - head).dot(n), scale);
    // Coulomb: |J_t| ≤ μ J_n.
    EXPECT_LE(r.tangential_impulse_Ns.norm(), kFoam.friction_coefficient * r.normal_impulse_Ns * (1.0 + 1e-12));
    const Eigen::Vector3d slip_after = (r.rebound_velocity_m_per_s - head) - (r.rebound_velocity_m_per_s - head).dot(n) * n;
    if (r.sticking) {
      ++sticking;
      EXPECT_LT(slip_after.norm(), scale);  // the tangential slip stopped
    } else {
      ++sliding;
      // Sliding: the bound is reached and the slip keeps its direction.
      EXPECT_NEAR(r.tangential_impulse_Ns.norm(), kFoam.friction_coefficient * r.normal_impulse_Ns, kMass * scale);
      const Eigen::Vector3d slip_before = (ball - head) - (ball - head).dot(n) * n;
      EXPECT_GT(slip_after.dot(slip_before), 0.0);
    }
  }
  EXPECT_GT(sticking, 100);
  EXPECT_GT(sliding, 100);
}

TEST(Impact, HeadOnBounceOfAStillHead) {
  const Eigen::Vector3d n = Eigen::Vector3d::UnitX();
  const ImpactResult r = impact({-5.0, 0.0, 0.0}, Eigen::Vector3d::Zero(), n, kFoam, kMass);
  EXPECT_TRUE(r.sticking);
  EXPECT_NEAR(r.rebound_velocity_m_per_s.x(), 3.0, 1e-15);  // e · 5 m/s
  EXPECT_NEAR(r.normal_impulse_Ns, kMass * 1.6 * 5.0, 1e-15);
}

TEST(Impact, StickingAndSlidingAtTheConeBoundary) {
  // Normal speed 5 m/s: J_n/m = 8 m/s, so the slip stops if it is at most μ · 8 = 4 m/s.
  const Eigen::Vector3d n = Eigen::Vector3d::UnitX();
  const ImpactResult inside = impact({-5.0, 3.9, 0.0}, Eigen::Vector3d::Zero(), n, kFoam, kMass);
  EXPECT_TRUE(inside.sticking);
  EXPECT_NEAR(inside.rebound_velocity_m_per_s.y(), 0.0, 1e-15);
  const ImpactResult outside = impact({-5.0, 4.1, 0.0}, Eigen::Vector3d::Zero(), n, kFoam, kMass);
  EXPECT_FALSE(outside.sticking);
  EXPECT_NEAR(outside.rebound_velocity_m_per_s.y(), 0.1, 1e-14);
  // Sticking to a moving head: the ball leaves with the head's tangential velocity.
  const ImpactResult carried = impact({-5.0, 0.0, 0.0}, {0.0, 1.5, -0.5}, n, kFoam, kMass);
  EXPECT_TRUE(carried.sticking);
  EXPECT_NEAR(carried.rebound_velocity_m_per_s.y(), 1.5, 1e-15);
  EXPECT_NEAR(carried.rebound_velocity_m_per_s.z(), -0.5, 1e-15);
}

TEST(Impact, ASeparatingBallIsLeftAlone) {
  const ImpactResult r = impact({1.0, 2.0, 0.0}, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX(), kFoam, kMass);
  EXPECT_FALSE(r.approaching);
  EXPECT_EQ(r.rebound_velocity_m_per_s, Eigen::Vector3d(1.0, 2.0, 0.0));
  EXPECT_EQ(r.normal_impulse_Ns, 0.0);
}

}  // namespace
