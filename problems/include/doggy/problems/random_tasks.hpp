#pragma once
// Random feasible batting tasks, as thesis §5.5.1 draws its goals: joint angles q uniform in
// `joint_range_fraction` of each joint's range (the fraction of the lower and of the upper
// limit, about the zero pose), p_d = the rigid head centre at q (so on the reachable head
// sphere, inside the joint limits), v_d tangent to the sphere at p_d in a uniformly random
// tangent direction (a normal 3-vector projected onto the tangent plane) with a speed uniform in
// [min_speed_mps, max_speed_mps] (the speeds a ball return needs), and t_d uniform in
// [min_hit_time_s, max_hit_time_s]. One source of these tasks for `doggy reproduce random-goals`,
// `doggy tasks generate` and `doggy bench --random`: the same seed gives the same tasks.

#include <cstdint>
#include <random>

#include <Eigen/Core>

#include "doggy/problems/task.hpp"
#include "doggy/problems/task_set.hpp"
#include "doggy/robot/kinematics.hpp"
#include "doggy/robot/parameters.hpp"

namespace doggy::problems {

/// The ranges tasks are drawn from (the defaults are doggy's choices for thesis §5.5.1).
struct RandomTaskRanges {
  double joint_range_fraction = 0.7;
  double min_hit_time_s = 0.3;
  double max_hit_time_s = 0.7;
  double min_speed_mps = 0.5;
  double max_speed_mps = 2.0;
};

class RandomTaskGenerator {
 public:
  /// Throws std::invalid_argument for ranges that are not finite, a fraction outside (0, 1],
  /// non-positive or reversed hit-time or speed ranges.
  RandomTaskGenerator(const robot::RobotParameters& parameters, std::uint64_t seed, const RandomTaskRanges& ranges = {});

  /// The next task; `joint_angles_rad`, if given, receives the q it was drawn from.
  HitTask next(Eigen::Vector3d* joint_angles_rad = nullptr);

  const RandomTaskRanges& ranges() const { return ranges_; }

 private:
  RandomTaskRanges ranges_;
  robot::RigidChain chain_;
  Eigen::Vector3d pivot_m_;
  Eigen::Vector3d lower_rad_;
  Eigen::Vector3d upper_rad_;
  std::mt19937_64 random_;
  std::normal_distribution<double> normal_{0.0, 1.0};
};

/// The id of task `index` (0-based) of a generated set of `count`: "task-001", …, zero-padded to
/// three digits or to the digits of `count` if more.
std::string generatedTaskId(int index, int count);

/// `count` tasks of a RandomTaskGenerator seeded with `seed`, ids generatedTaskId, rest starts.
/// Throws std::invalid_argument for a count below 1.
TaskSet randomTaskSet(const robot::RobotParameters& parameters, int count, std::uint64_t seed,
                      const RandomTaskRanges& ranges = {});

}  // namespace doggy::problems
