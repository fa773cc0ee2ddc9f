// The batting task check (thesis §5.4): the ball tracker hands over (t_d, p_d, v_d); before a
// solver spends its iterations on it, the task must be one the robot can fulfil at all.

#include "doggy/problems/task.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include <fmt/format.h>

#include "doggy/robot/kinematics.hpp"

namespace doggy::problems {
namespace {

// The hit-time bounds are computed (horizon − T_s); a task placed exactly on a bound must not
// fail on the rounding of that subtraction.
constexpr double kTimeSlack_s = 1e-9;

/// Ten significant digits: the given numbers read as written (1.010069, 0.996), while the
/// rounding noise of derived ones (horizon − T_s) is hidden.
std::string number(double value) { return fmt::format("{:.10g}", value); }

/// A small error amount, e.g. "0.0123".
std::string amount(double value) { return fmt::format("{:.3g}", value); }

std::string vector(const Eigen::Vector3d& v) {
  return fmt::format("({}, {}, {})", number(v.x()), number(v.y()), number(v.z()));
}

[[noreturn]] void fail(const std::string& problem) { throw TaskError("task: " + problem); }

}  // namespace

void validateTask(const HitTask& task, const robot::Geometry& geometry, double horizon_s,
                  double sample_time_s, const TaskTolerances& tolerances) {
  if (!(sample_time_s > 0.0) || !std::isfinite(sample_time_s)) {
    throw std::invalid_argument("validateTask: the sample time must be positive and finite");
  }
  if (!std::isfinite(horizon_s)) {
    throw std::invalid_argument("validateTask: the horizon must be finite");
  }

  if (!std::isfinite(task.hit_time_s)) fail(fmt::format("t_d = {} s is not finite", task.hit_time_s));
  if (!task.position_m.allFinite()) fail(fmt::format("p_d = {} m is not finite", vector(task.position_m)));
  if (!task.velocity_mps.allFinite()) {
    fail(fmt::format("v_d = {} m/s is not finite", vector(task.velocity_mps)));
  }

  // The hit step n_d must be a stage of the horizon (1 ≤ n_d ≤ N − 1): at n = 0 the state is
  // given, not optimised, and at n = N only the terminal cost acts.
  const double earliest_s = sample_time_s;
  const double latest_s = horizon_s - sample_time_s;
  if (task.hit_time_s < earliest_s - kTimeSlack_s || task.hit_time_s > latest_s + kTimeSlack_s) {
    fail(fmt::format("t_d = {} s is outside the horizon [{} s, {} s]", number(task.hit_time_s),
                     number(earliest_s), number(latest_s)));
  }

  // Every head position lies on the sphere of radius roll_to_head_m about the pitch/roll pivot
  // (eq. (3.1)); a p_d off it cannot be reached by any joint angles.
  const Eigen::Vector3d pivot_m = robot::pitchRollPivot(geometry);
  const double radius_m = geometry.roll_to_head_m;
  const Eigen::Vector3d offset_m = task.position_m - pivot_m;
  const double distance_m = offset_m.norm();
  const double off_sphere_m = std::abs(distance_m - radius_m);
  if (!(off_sphere_m <= tolerances.sphere_distance_m)) {
    fail(fmt::format(
        "p_d = {} m is {} m off the reachable head sphere (radius {} m about {} m; tolerance {} m)",
        vector(task.position_m), amount(off_sphere_m), number(radius_m), vector(pivot_m),
        number(tolerances.sphere_distance_m)));
  }

  // The head moves on that sphere, so its velocity (eq. (5.6)) has no radial component.
  const double radial_mps = task.velocity_mps.dot(offset_m / distance_m);
  if (!(std::abs(radial_mps) <= tolerances.radial_velocity_mps)) {
    fail(fmt::format(
        "v_d has a radial component of {} m/s; it must be tangent to the head sphere "
        "(tolerance {} m/s)",
        amount(radial_mps), number(tolerances.radial_velocity_mps)));
  }
}

int hitStep(const HitTask& task, double sample_time_s) {
  return static_cast<int>(std::lround(task.hit_time_s / sample_time_s));
}

}  // namespace doggy::problems
