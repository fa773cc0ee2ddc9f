// Random feasible batting tasks (random_tasks.hpp), moved here from `doggy reproduce
// random-goals` so that it, `doggy tasks generate` and `doggy bench --random` share one generator.

#include "doggy/problems/random_tasks.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <fmt/format.h>

namespace doggy::problems {
namespace {

void checkRanges(const RandomTaskRanges& r) {
  const bool finite = std::isfinite(r.joint_range_fraction) && std::isfinite(r.min_hit_time_s) &&
                      std::isfinite(r.max_hit_time_s) && std::isfinite(r.min_speed_mps) && std::isfinite(r.max_speed_mps);
  if (!finite) throw std::invalid_argument("RandomTaskGenerator: the ranges must be finite");
  if (!(r.joint_range_fraction > 0.0 && r.joint_range_fraction <= 1.0)) {
    throw std::invalid_argument(
        fmt::format("RandomTaskGenerator: the joint range fraction must be in (0, 1], got {}", r.joint_range_fraction));
  }
  if (!(r.min_hit_time_s > 0.0 && r.min_hit_time_s <= r.max_hit_time_s)) {
    throw std::invalid_argument(fmt::format("RandomTaskGenerator: bad hit-time range [{}, {}] s", r.min_hit_time_s,
                                            r.max_hit_time_s));
  }
  if (!(r.min_speed_mps > 0.0 && r.min_speed_mps <= r.max_speed_mps)) {
    throw std::invalid_argument(
        fmt::format("RandomTaskGenerator: bad speed range [{}, {}] m/s", r.min_speed_mps, r.max_speed_mps));
  }
}

}  // namespace

RandomTaskGenerator::RandomTaskGenerator(const robot::RobotParameters& parameters, std::uint64_t seed,
                                         const RandomTaskRanges& ranges)
    : ranges_(ranges),
      chain_(robot::makeRigidChain(parameters)),
      pivot_m_(robot::pitchRollPivot(parameters.geometry)),
      lower_rad_(ranges.joint_range_fraction * parameters.joints.lower_limit_rad),
      upper_rad_(ranges.joint_range_fraction * parameters.joints.upper_limit_rad),
      random_(seed) {
  checkRanges(ranges);
}

HitTask RandomTaskGenerator::next(Eigen::Vector3d* joint_angles_rad) {
  // The order of the draws is part of the contract: a seed names the same tasks in every run.
  robot::RigidChain::JointVector q;
  for (Eigen::Index i = 0; i < 3; ++i) q[i] = std::uniform_real_distribution<double>(lower_rad_[i], upper_rad_[i])(random_);
  const Eigen::Vector3d p = chain_.headPosition(q);
  const Eigen::Vector3d n = (p - pivot_m_).normalized();
  Eigen::Vector3d direction = Eigen::Vector3d::Zero();
  while (direction.norm() < 1e-6) {
    Eigen::Vector3d g;
    for (Eigen::Index i = 0; i < 3; ++i) g[i] = normal_(random_);
    direction = g - g.dot(n) * n;
  }
  const double speed = std::uniform_real_distribution<double>(ranges_.min_speed_mps, ranges_.max_speed_mps)(random_);
  const double t_d = std::uniform_real_distribution<double>(ranges_.min_hit_time_s, ranges_.max_hit_time_s)(random_);
  if (joint_angles_rad != nullptr) *joint_angles_rad = q;
  return HitTask{t_d, p, speed * direction.normalized()};
}

std::string generatedTaskId(int index, int count) {
  const int width = std::max(3, static_cast<int>(std::to_string(count).size()));
  return fmt::format("task-{:0{}}", index + 1, width);
}

TaskSet randomTaskSet(const robot::RobotParameters& parameters, int count, std::uint64_t seed,
                      const RandomTaskRanges& ranges) {
  if (count < 1) throw std::invalid_argument(fmt::format("randomTaskSet: the count must be at least 1, got {}", count));
  RandomTaskGenerator generator(parameters, seed, ranges);
  TaskSet tasks;
  tasks.reserve(static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i) tasks.push_back(TaskSetEntry{generatedTaskId(i, count), generator.next(), std::nullopt});
  return tasks;
}

}  // namespace doggy::problems
