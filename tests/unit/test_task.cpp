// Tests of the batting task check (problems/src/task.cpp, thesis §5.4).

#include "doggy/problems/task.hpp"

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "doggy/robot/kinematics.hpp"
#include "support/test_parameters.hpp"

namespace doggy::problems {
namespace {

constexpr double kHorizon_s = 1.0;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

const robot::Geometry& geometry() { return test::shippedParameters().geometry; }
double sampleTime() { return test::shippedParameters().sample_time_s; }

/// The thesis' test goal of Table 5.1: upright head, moving diagonally at t_d = 0.6 s.
HitTask thesisTask() {
  HitTask task;
  task.hit_time_s = 0.6;
  task.position_m = {0.0, 0.0, 2.0233};
  task.velocity_mps = {1.7629, 1.7629, 0.0};
  return task;
}

/// The TaskError message validating `task` throws; fails the test otherwise.
std::string errorOf(const HitTask& task, const TaskTolerances& tolerances = {}) {
  try {
    validateTask(task, geometry(), kHorizon_s, sampleTime(), tolerances);
  } catch (const TaskError& error) {
    const std::string message = error.what();
    EXPECT_EQ(message.find('\n'), std::string::npos) << "not one line: " << message;
    EXPECT_EQ(message.rfind("task: ", 0), 0u) << message;
    return message;
  }
  ADD_FAILURE() << "expected TaskError, but the task was accepted";
  return {};
}

bool startsWith(const std::string& text, const std::string& prefix) { return text.rfind(prefix, 0) == 0; }
bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

TEST(Task, ThesisTasksValidate) {
  EXPECT_NO_THROW(validateTask(thesisTask(), geometry(), kHorizon_s, sampleTime()));
  HitTask sideways = thesisTask();
  sideways.velocity_mps = {1.7629, 0.0, 0.0};
  sideways.hit_time_s = 0.5;
  EXPECT_NO_THROW(validateTask(sideways, geometry(), kHorizon_s, sampleTime()));
}

TEST(Task, HitStepRoundsTheHitTime) {
  EXPECT_EQ(hitStep(thesisTask(), 0.004), 150);
  HitTask task = thesisTask();
  task.hit_time_s = 0.5;
  EXPECT_EQ(hitStep(task, 0.004), 125);
  task.hit_time_s = 0.5019;  // 125.475 steps
  EXPECT_EQ(hitStep(task, 0.004), 125);
  task.hit_time_s = 0.5021;  // 125.525 steps
  EXPECT_EQ(hitStep(task, 0.004), 126);
}

TEST(Task, PositionsAllOverTheSphereValidate) {
  // Head positions of the chain itself, with tangent velocities, over the joint range.
  const robot::RigidChain chain = robot::makeRigidChain(test::shippedParameters());
  std::mt19937_64 generator(7);
  const auto& joints = test::shippedParameters().joints;
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Vector3d q = test::uniformVector(generator, joints.lower_limit_rad, joints.upper_limit_rad);
    const Eigen::Vector3d qd = test::uniformVector(generator, Eigen::Vector3d(-3, -3, -3), Eigen::Vector3d(3, 3, 3));
    HitTask task;
    task.hit_time_s = 0.3;
    task.position_m = chain.headPosition(q);
    task.velocity_mps = robot::headVelocity(chain, q, qd);
    EXPECT_NO_THROW(validateTask(task, geometry(), kHorizon_s, sampleTime())) << "q = " << q.transpose();
  }
}

TEST(Task, PositionOffTheSphereFails) {
  HitTask task = thesisTask();
  task.position_m = {0.1, 0.0, 2.0};
  task.velocity_mps = {0.0, 1.0, 0.0};
  const double off_m = std::abs((task.position_m - Eigen::Vector3d(0.0, 0.0, 1.0132)).norm() - 1.010069);
  char expected_off[64];
  std::snprintf(expected_off, sizeof expected_off, "is %.3g m off the reachable head sphere", off_m);
  const std::string message = errorOf(task);
  EXPECT_TRUE(startsWith(message, "task: p_d = (0.1, 0, 2) m is ")) << message;
  EXPECT_TRUE(contains(message, expected_off)) << message;
  EXPECT_TRUE(contains(message, "(radius 1.010069 m about (0, 0, 1.0132) m")) << message;
}

TEST(Task, SphereToleranceIsHonoured) {
  HitTask task = thesisTask();
  task.position_m.z() = 2.0233 + 0.0005;  // 0.53 mm off the sphere
  EXPECT_NO_THROW(validateTask(task, geometry(), kHorizon_s, sampleTime()));
  TaskTolerances strict;
  strict.sphere_distance_m = 1e-4;
  EXPECT_TRUE(contains(errorOf(task, strict), "off the reachable head sphere"));
}

TEST(Task, RadialVelocityFails) {
  HitTask task = thesisTask();
  task.velocity_mps = {1.0, 0.0, 0.05};  // the upright head's radial direction is +z
  const std::string message = errorOf(task);
  EXPECT_TRUE(startsWith(message,
                         "task: v_d has a radial component of 0.05 m/s; it must be tangent to the head sphere"))
      << message;
  task.velocity_mps = {1.0, 0.0, 0.0005};  // within the 1 mm/s tolerance
  EXPECT_NO_THROW(validateTask(task, geometry(), kHorizon_s, sampleTime()));
}

TEST(Task, HitTimeOutsideTheHorizonFails) {
  HitTask task = thesisTask();
  task.hit_time_s = 1.2;
  EXPECT_EQ(errorOf(task).rfind("task: t_d = 1.2 s is outside the horizon [0.004 s, 0.996 s]", 0), 0u)
      << errorOf(task);
  for (const double t : {0.0, 0.002, -0.1, 0.999, 1.0}) {
    task.hit_time_s = t;
    EXPECT_TRUE(contains(errorOf(task), "is outside the horizon")) << "t_d = " << t;
  }
  for (const double t : {0.004, 0.996}) {  // the bounds themselves are inside
    task.hit_time_s = t;
    EXPECT_NO_THROW(validateTask(task, geometry(), kHorizon_s, sampleTime())) << "t_d = " << t;
  }
}

TEST(Task, NonFiniteValuesFail) {
  HitTask task = thesisTask();
  task.hit_time_s = kNaN;
  EXPECT_TRUE(startsWith(errorOf(task), "task: t_d = nan s is not finite")) << errorOf(task);

  task = thesisTask();
  task.position_m.x() = kNaN;
  EXPECT_TRUE(startsWith(errorOf(task), "task: p_d = (nan, 0, 2.0233) m is not finite")) << errorOf(task);

  task = thesisTask();
  task.velocity_mps.y() = kInf;
  EXPECT_TRUE(startsWith(errorOf(task), "task: v_d = (1.7629, inf, 0) m/s is not finite")) << errorOf(task);
}

}  // namespace
}  // namespace doggy::problems
