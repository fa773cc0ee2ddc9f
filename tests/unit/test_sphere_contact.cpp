// The first touch of the ball and the moving head within one plant sample (sphere_contact.hpp):
// the Hermite head path against its end conditions and its speed bound against sampling; the
// touch against the closed form of a straight flight onto a still head; a 10 m/s grazing pass
// that starts and ends the sample apart (no tunnelling) and a near miss 0.1 mm wide; and random
// flights with drag and gravity against moving heads, against a brute-force search at 2 µs
// refined by bisection.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "doggy/ball/sphere_contact.hpp"

namespace {

using doggy::ball::BallProperties;
using doggy::ball::BallState;
using doggy::ball::HeadPath;
using Eigen::Vector3d;

constexpr double kHeadRadius_m = 0.20;
constexpr double kSample_s = 0.004;

BallProperties foamBall() {
  BallProperties ball;
  ball.diameter_m = 0.09;
  ball.mass_kg = 0.03;
  ball.drag_coefficient = 0.4;
  ball.air_density_kg_per_m3 = 1.2;
  ball.gravity_m_per_s2 = 9.81;
  return ball;
}

BallProperties vacuumBall() {
  BallProperties ball = foamBall();
  ball.drag_coefficient = 0.0;
  ball.gravity_m_per_s2 = 0.0;
  return ball;
}

HeadPath stillHead(const Vector3d& position_m) {
  HeadPath head;
  head.end_time_s = kSample_s;
  head.start_position_m = head.end_position_m = position_m;
  return head;
}

TEST(HeadPath, MeetsItsEndConditionsAndItsSpeedBoundHolds) {
  std::mt19937_64 random(7);
  std::normal_distribution<double> normal(0.0, 1.0);
  const auto vector = [&] { return Vector3d(normal(random), normal(random), normal(random)); };
  for (int trial = 0; trial < 200; ++trial) {
    HeadPath head;
    head.start_time_s = 1.0;
    head.end_time_s = 1.0 + kSample_s;
    head.start_position_m = vector();
    head.end_position_m = head.start_position_m + 0.01 * vector();
    head.start_velocity_mps = 3.0 * vector();
    head.end_velocity_mps = 3.0 * vector();
    EXPECT_LT((head.position_m(head.start_time_s) - head.start_position_m).norm(), 1e-12);
    EXPECT_LT((head.position_m(head.end_time_s) - head.end_position_m).norm(), 1e-12);
    EXPECT_LT((head.velocity_mps(head.start_time_s) - head.start_velocity_mps).norm(), 1e-9);
    EXPECT_LT((head.velocity_mps(head.end_time_s) - head.end_velocity_mps).norm(), 1e-9);
    double sampled_max_mps = 0.0;
    for (int i = 0; i <= 1000; ++i) {
      const double t = head.start_time_s + kSample_s * i / 1000.0;
      sampled_max_mps = std::max(sampled_max_mps, head.velocity_mps(t).norm());
      // The velocity is the position's derivative (central differences).
      if (i > 0 && i < 1000) {
        const double dt = 1e-7;
        const Vector3d difference = (head.position_m(t + dt) - head.position_m(t - dt)) / (2.0 * dt);
        EXPECT_LT((difference - head.velocity_mps(t)).norm(), 1e-5 * (1.0 + head.velocity_mps(t).norm()));
      }
    }
    EXPECT_GE(head.maxSpeed_mps(), sampled_max_mps * (1.0 - 1e-12));
  }
}

TEST(SphereContact, AStraightFlightOntoAStillHeadTouchesWhenTheClosedFormSays) {
  const BallProperties ball = vacuumBall();
  const double speed_mps = 10.0;
  const double contact_distance_m = kHeadRadius_m + ball.radius_m();
  // The gap closes within this sample: it starts 3 cm short of the touch.
  const BallState start{Vector3d(contact_distance_m + 0.03, 0.0, 1.5), Vector3d(-speed_mps, 0.0, 0.0)};
  const auto contact = doggy::ball::firstContact(start, stillHead(Vector3d(0.0, 0.0, 1.5)), kHeadRadius_m, ball);
  ASSERT_TRUE(contact.has_value());
  EXPECT_NEAR(contact->time_s, 0.03 / speed_mps, 1e-10);
  EXPECT_LT((contact->normal - Vector3d::UnitX()).norm(), 1e-12);
  EXPECT_NEAR((contact->ball.position_m - contact->head_position_m).norm(), contact_distance_m, 2e-7);
}

TEST(SphereContact, AFastGrazingPassIsFoundThoughBothEndsOfTheSampleAreApart) {
  const BallProperties ball = vacuumBall();
  const double contact_distance_m = kHeadRadius_m + ball.radius_m();
  // 10 m/s along x at a lateral offset just inside the contact distance: the ball covers 40 mm in
  // the sample, centred on the closest approach, and the overlap lasts about 2 ms.
  const double offset_m = contact_distance_m - 1e-4;
  const BallState start{Vector3d(0.02, offset_m, 1.5), Vector3d(-10.0, 0.0, 0.0)};
  const HeadPath head = stillHead(Vector3d(0.0, 0.0, 1.5));
  const double start_gap_m = (start.position_m - head.start_position_m).norm() - contact_distance_m;
  ASSERT_GT(start_gap_m, 0.0);
  BallState end;
  const auto touch = doggy::ball::firstContact(start, head, kHeadRadius_m, ball, &end);
  ASSERT_TRUE(touch.has_value());
  // Closed form: x² + offset² = D² on the way in.
  const double x_touch_m = std::sqrt(contact_distance_m * contact_distance_m - offset_m * offset_m);
  // The advancement stops within kContactGap_m of the touch; the gap closes at the normal speed
  // 10 m/s · x/D there (0.3 m/s for this glancing pass), which sets the time's resolution.
  const double normal_speed_mps = 10.0 * x_touch_m / contact_distance_m;
  EXPECT_NEAR(touch->time_s, (0.02 - x_touch_m) / 10.0, 1.01 * doggy::ball::kContactGap_m / normal_speed_mps);
  EXPECT_LE(touch->time_s, (0.02 - x_touch_m) / 10.0);  // never after the touch

  // 0.1 mm outside: no touch, and the ball's state at the end of the sample comes back.
  const BallState miss{Vector3d(0.02, contact_distance_m + 1e-4, 1.5), Vector3d(-10.0, 0.0, 0.0)};
  const auto none = doggy::ball::firstContact(miss, head, kHeadRadius_m, ball, &end);
  EXPECT_FALSE(none.has_value());
  EXPECT_NEAR(end.position_m.x(), 0.02 - 10.0 * kSample_s, 1e-12);
}

TEST(SphereContact, ABallAlreadyTouchingTouchesAtTheStart) {
  const BallProperties ball = foamBall();
  const BallState start{Vector3d(0.0, 0.0, 1.5 + kHeadRadius_m), Vector3d(0.0, 0.0, -1.0)};
  const auto contact = doggy::ball::firstContact(start, stillHead(Vector3d(0.0, 0.0, 1.5)), kHeadRadius_m, ball);
  ASSERT_TRUE(contact.has_value());
  EXPECT_EQ(contact->time_s, 0.0);
}

// The first time the gap reaches zero by sampling every 2 µs from the start and bisecting the
// first sign change (the ball flown from the start to each time); nothing if it never does.
std::optional<double> bruteForceTouch_s(const BallState& start, const HeadPath& head, const BallProperties& ball) {
  const double distance_m = kHeadRadius_m + ball.radius_m();
  const auto gap = [&](double t) {
    return (doggy::ball::fly(start, t - head.start_time_s, ball, 1e-4).position_m - head.position_m(t)).norm() - distance_m;
  };
  const int samples = 2000;
  double previous = head.start_time_s;
  for (int i = 1; i <= samples; ++i) {
    const double t = head.start_time_s + kSample_s * i / samples;
    if (gap(t) <= 0.0) {
      double low = previous, high = t;
      for (int k = 0; k < 60; ++k) {
        const double middle = 0.5 * (low + high);
        (gap(middle) <= 0.0 ? high : low) = middle;
      }
      return high;
    }
    previous = t;
  }
  return std::nullopt;
}

TEST(SphereContact, RandomFlightsAgainstMovingHeadsAgreeWithABruteForceSearch) {
  const BallProperties ball = foamBall();
  std::mt19937_64 random(11);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  int touches = 0, misses = 0;
  for (int trial = 0; trial < 300; ++trial) {
    HeadPath head;
    head.start_time_s = 0.5;
    head.end_time_s = 0.5 + kSample_s;
    head.start_velocity_mps = Vector3d(3.0 * uniform(random), 3.0 * uniform(random), uniform(random));
    head.end_velocity_mps = head.start_velocity_mps + Vector3d(uniform(random), uniform(random), uniform(random));
    head.start_position_m = Vector3d(0.3, 0.0, 1.8);
    head.end_position_m = head.start_position_m + 0.5 * kSample_s * (head.start_velocity_mps + head.end_velocity_mps);
    // A ball 0–8 cm outside the contact distance, flying at 4–10 m/s roughly towards the head.
    const Vector3d direction = Vector3d(1.0, 0.3 * uniform(random), 0.3 * uniform(random)).normalized();
    const double gap_m = 0.04 + 0.04 * uniform(random);
    BallState start;
    start.position_m = head.start_position_m + (kHeadRadius_m + ball.radius_m() + gap_m) * direction +
                       Vector3d(0.0, 0.1 * uniform(random), 0.1 * uniform(random));
    start.velocity_m_per_s = -(7.0 + 3.0 * uniform(random)) * direction;
    const auto found = doggy::ball::firstContact(start, head, kHeadRadius_m, ball);
    const auto expected = bruteForceTouch_s(start, head, ball);
    ASSERT_EQ(found.has_value(), expected.has_value()) << "trial " << trial;
    if (!found) {
      ++misses;
      continue;
    }
    ++touches;
    EXPECT_NEAR(found->time_s, *expected, 1e-7) << "trial " << trial;
  }
  EXPECT_GT(touches, 30);
  EXPECT_GT(misses, 30);
}

TEST(SphereContact, ABackwardSampleOrANonPositiveRadiusIsRefused) {
  HeadPath head = stillHead(Vector3d::Zero());
  head.end_time_s = head.start_time_s;
  EXPECT_THROW((void)doggy::ball::firstContact(BallState{}, head, kHeadRadius_m, foamBall()), std::invalid_argument);
  EXPECT_THROW((void)doggy::ball::firstContact(BallState{}, stillHead(Vector3d::Zero()), 0.0, foamBall()),
               std::invalid_argument);
}

}  // namespace
