#pragma once
// The batting task of thesis §5.4: be at the head position p_d with the head velocity v_d at the
// time t_d — or, with no task, wait (return to and hold the rest pose).

#include <optional>
#include <stdexcept>
#include <string>

#include <Eigen/Core>

#include "doggy/robot/parameters.hpp"

namespace doggy::problems {

/// A task that cannot be used; `what()` is one line saying which part is wrong and why.
class TaskError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Hit the ball at `hit_time_s` (t_d, from the start of the horizon) with the head centre at
/// `position_m` (p_d, world frame) moving at `velocity_mps` (v_d).
struct HitTask {
  double hit_time_s = 0.0;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_mps = Eigen::Vector3d::Zero();
};

/// No value: wait.
using Task = std::optional<HitTask>;

/// Tolerances of the task check.
struct TaskTolerances {
  double sphere_distance_m = 1e-3;   ///< |‖p_d − pivot‖ − r| allowed
  double radial_velocity_mps = 1e-3; ///< |v_d · n| allowed (v_d tangent to the sphere)
};

/// Throws TaskError unless p_d lies on the reachable head sphere (radius roll_to_head_m about the
/// pitch/roll pivot) within tolerance, v_d is tangent to it, every value is finite, and
/// t_d ∈ [sample_time_s, horizon_s − sample_time_s] so the hit step lies inside the horizon.
void validateTask(const HitTask& task, const robot::Geometry& geometry, double horizon_s,
                  double sample_time_s, const TaskTolerances& tolerances = {});

/// The step index n_d = round(t_d / T_s) of the hit.
int hitStep(const HitTask& task, double sample_time_s);

}  // namespace doggy::problems
