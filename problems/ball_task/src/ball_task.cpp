// From a thrown ball to a batting task (ball_task.hpp).

#include "doggy/ball_task/ball_task.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <vector>

#include <Eigen/LU>
#include <fmt/format.h>

#include "doggy/ball/hitting_region.hpp"

namespace doggy::ball_task {
namespace {

constexpr double kLandingSearch_s = 5.0;
constexpr int kGaussNewtonIterations = 30;
constexpr int kStepHalvings = 12;
constexpr double kLandingTolerance_m = 1e-6;
constexpr double kBoundSlack = 1e-9;  // relative: a bound this close counts as active
constexpr double kInfinity = std::numeric_limits<double>::infinity();

/// An orthonormal basis (t1, t2) of the plane ⟂ n, as the columns of a 3×2 matrix.
Eigen::Matrix<double, 3, 2> tangentBasis(const Eigen::Vector3d& n) {
  const Eigen::Vector3d helper = std::abs(n.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  const Eigen::Vector3d t1 = helper.cross(n).normalized();
  Eigen::Matrix<double, 3, 2> basis;
  basis << t1, n.cross(t1);
  return basis;
}

/// The feasible tangential rebound velocities (sticking, within the speed bound) in tangent
/// coordinates: the intersection of the friction disc |w − centre| ≤ friction_radius and the
/// speed disc |w| ≤ speed_radius.
struct FeasibleSet {
  Eigen::Vector2d centre;
  double friction_radius = 0.0;
  double speed_radius = 0.0;

  bool inFriction(const Eigen::Vector2d& w) const { return (w - centre).norm() <= friction_radius * (1.0 + kBoundSlack); }
  bool inSpeed(const Eigen::Vector2d& w) const { return w.norm() <= speed_radius * (1.0 + kBoundSlack); }
  bool empty() const { return centre.norm() > friction_radius + speed_radius; }

  /// The nearest point of the set (exact: inside, onto one disc, or the nearer corner).
  Eigen::Vector2d project(const Eigen::Vector2d& w) const {
    if (inFriction(w) && inSpeed(w)) return w;
    const Eigen::Vector2d onto_friction = centre + friction_radius * (w - centre).normalized();
    if (!inFriction(w) && inSpeed(onto_friction)) return onto_friction;
    const Eigen::Vector2d onto_speed = speed_radius * w.normalized();
    if (!inSpeed(w) && inFriction(onto_speed)) return onto_speed;
    return nearerCorner(w);
  }

  /// The two circles' intersection point nearer to w.
  Eigen::Vector2d nearerCorner(const Eigen::Vector2d& w) const {
    const double d = centre.norm();
    const Eigen::Vector2d e = centre / d, e_perp(-e.y(), e.x());
    const double x = (d * d + speed_radius * speed_radius - friction_radius * friction_radius) / (2.0 * d);
    const double h = std::sqrt(std::max(0.0, speed_radius * speed_radius - x * x));
    const Eigen::Vector2d a = x * e + h * e_perp, b = x * e - h * e_perp;
    return (a - w).norm() <= (b - w).norm() ? a : b;
  }
};

/// The landing problem of one contact: the rebound as a function of the tangential velocity w.
struct LandingProblem {
  const ball::BallState& contact;
  Eigen::Matrix<double, 3, 2> basis;
  double rebound_normal_mps = 0.0;
  Eigen::Vector3d normal;
  Eigen::Vector3d target_m;
  const ball::BallProperties& ball;

  Eigen::Vector3d rebound(const Eigen::Vector2d& w) const { return rebound_normal_mps * normal + basis * w; }

  std::optional<ball::DescendingCrossing> land(const Eigen::Vector2d& w) const {
    return ball::descendingCrossing({contact.position_m, rebound(w)}, target_m.z(), ball, kLandingSearch_s);
  }

  double error(const std::optional<ball::DescendingCrossing>& landing) const {
    return landing ? (landing->state.position_m.head<2>() - target_m.head<2>()).norm() : kInfinity;
  }

  /// The drag-free rebound through the target with the fixed normal speed: (Δ/T − gT/2)·n = v_n,
  /// a quadratic in the flight time T; of its positive roots the one needing the smaller |w|.
  Eigen::Vector2d dragFreeGuess() const {
    const Eigen::Vector3d delta = target_m - contact.position_m;
    const double a = -0.5 * ball.gravity().dot(normal), b = -rebound_normal_mps, c = delta.dot(normal);
    std::vector<double> times;
    const double discriminant = b * b - 4.0 * a * c;
    if (std::abs(a) > 1e-12 && discriminant >= 0.0) {
      for (const double sign : {-1.0, 1.0}) times.push_back((-b + sign * std::sqrt(discriminant)) / (2.0 * a));
    }
    Eigen::Vector2d best = basis.transpose() * contact.velocity_m_per_s;
    double best_norm = kInfinity;
    for (const double t : times) {
      if (!(t > 0.0)) continue;
      const Eigen::Vector2d w = basis.transpose() * (delta / t - 0.5 * ball.gravity() * t);
      if (w.norm() < best_norm) best = w, best_norm = w.norm();
    }
    return best;
  }
};

/// One damped, projected Gauss–Newton step from w; false when no step lowers the error.
bool improve(const LandingProblem& problem, const FeasibleSet& set, Eigen::Vector2d& w,
             std::optional<ball::DescendingCrossing>& landing) {
  const Eigen::Vector2d residual = landing->state.position_m.head<2>() - problem.target_m.head<2>();
  const Eigen::Matrix2d jacobian = landing->landing_wrt_velocity * problem.basis;
  const Eigen::Vector2d step = -jacobian.fullPivLu().solve(residual);
  const double error = residual.norm();
  double length = 1.0;
  for (int halving = 0; halving < kStepHalvings; ++halving, length *= 0.5) {
    const Eigen::Vector2d trial = set.project(w + length * step);
    std::optional<ball::DescendingCrossing> trial_landing = problem.land(trial);
    if (problem.error(trial_landing) < error) {
      w = trial;
      landing = std::move(trial_landing);
      return true;
    }
  }
  return false;
}

std::string degrees(double radians) { return fmt::format("{:.1f}°", radians * 180.0 / std::numbers::pi); }

}  // namespace

std::string_view statusName(HitStatus status) {
  switch (status) {
    case HitStatus::kHit: return "hit";
    case HitStatus::kMissesRegion: return "misses_region";
    case HitStatus::kOutsideJointLimits: return "outside_joint_limits";
    case HitStatus::kTooSoon: return "too_soon";
    case HitStatus::kHeadTooSlow: return "head_too_slow";
    case HitStatus::kBeyondFriction: return "beyond_friction";
    case HitStatus::kTargetUnreachable: return "target_unreachable";
    case HitStatus::kTaskCheckFailed: return "task_check_failed";
  }
  return "invalid";
}

HeadVelocityChoice chooseHeadVelocity(const ball::BallState& ball_at_contact, const Eigen::Vector3d& normal,
                                      const Eigen::Vector3d& target_m, const ball::BallParameters& ball) {
  const ball::ImpactProperties& impact_properties = ball.impact;
  const double incoming_normal_mps = ball_at_contact.velocity_m_per_s.dot(normal);
  const LandingProblem problem{ball_at_contact, tangentBasis(normal), -impact_properties.normal_restitution * incoming_normal_mps,
                               normal, target_m, ball.ball};
  const FeasibleSet set{problem.basis.transpose() * ball_at_contact.velocity_m_per_s,
                        // shrunk by the slack, so that a v_d on the bound still sticks after rounding
                        (1.0 - 4.0 * kBoundSlack) * impact_properties.friction_coefficient *
                            (1.0 + impact_properties.normal_restitution) * std::max(0.0, -incoming_normal_mps),
                        ball.hitting.max_head_speed_mps};
  HeadVelocityChoice choice;
  choice.landing_error_m = kInfinity;
  if (set.empty()) {  // no head speed within the bound makes the contact stick
    choice.speed_bound_active = true;
    return choice;
  }
  Eigen::Vector2d w = set.project(problem.dragFreeGuess());
  choice.landing = problem.land(w);
  if (!choice.landing) choice.landing = problem.land(w = set.project(set.centre));
  while (choice.landing && problem.error(choice.landing) > kLandingTolerance_m &&
         choice.iterations < kGaussNewtonIterations && improve(problem, set, w, choice.landing)) {
    ++choice.iterations;
  }
  choice.head_velocity_mps = problem.basis * w;
  choice.rebound = impact(ball_at_contact.velocity_m_per_s, choice.head_velocity_mps, normal, impact_properties,
                          ball.ball.mass_kg);
  choice.landing_error_m = problem.error(choice.landing);
  choice.speed_bound_active = !set.inSpeed(w * (1.0 + 2.0 * kBoundSlack)) && w.norm() > 0.0;
  choice.friction_bound_active = !set.inFriction(set.centre + (w - set.centre) * (1.0 + 2.0 * kBoundSlack));
  return choice;
}

HitPlanner::HitPlanner(const ball::BallParameters& ball, const robot::RobotParameters& robot,
                       const problems::BattingConfig& batting)
    : ball_(ball), robot_(robot), batting_(batting), region_(ball::makeHittingRegion(robot, ball)) {
  longest_lead_s_ = std::min(ball.hitting.lead_time_s.max, batting.horizon_s - robot.sample_time_s);
  if (!(longest_lead_s_ >= ball.hitting.lead_time_s.min)) {
    throw std::invalid_argument(fmt::format(
        "the batting horizon of {} s cannot hold the shortest lead time of {} s", batting.horizon_s,
        ball.hitting.lead_time_s.min));
  }
}

HitPlan HitPlanner::plan(const ball::BallState& release, const Eigen::Vector3d& target_m) const {
  HitPlan plan;
  plan.contact = ball::firstContactSphereCrossing(release, region_, ball_.ball);
  if (!plan.contact) {
    plan.status = HitStatus::kMissesRegion;
    plan.reason = "the ball never touches the contact sphere of the reachable head positions";
    return plan;
  }
  plan.joint_angles_rad = ball::jointAnglesTowards(robot_, plan.contact->normal);
  if (!plan.joint_angles_rad) {
    plan.status = HitStatus::kOutsideJointLimits;
    plan.reason = fmt::format("the first touch needs the head {} from vertical: outside the joint limits",
                              degrees(std::acos(std::clamp(plan.contact->normal.z(), -1.0, 1.0))));
    return plan;
  }
  chooseTiming(plan);
  if (plan.status == HitStatus::kTooSoon) return plan;
  chooseVelocity(plan, target_m);
  if (plan.status == HitStatus::kHit) checkTask(plan);
  return plan;
}

void HitPlanner::chooseTiming(HitPlan& plan) const {
  const ball::HittingLimits& limits = ball_.hitting;
  const double contact_s = plan.contact->time_s;
  plan.issue_time_s = std::max(limits.tracking_time_s, contact_s - longest_lead_s_);
  plan.task.hit_time_s = contact_s - plan.issue_time_s;
  plan.task.position_m = plan.contact->head_centre_m;
  plan.status = HitStatus::kHit;
  if (plan.task.hit_time_s < limits.lead_time_s.min) {
    plan.status = HitStatus::kTooSoon;
    plan.reason = fmt::format("the contact {:.3f} s after the release leaves t_d = {:.3f} s after the tracking time: "
                              "below the shortest lead time {} s",
                              contact_s, plan.task.hit_time_s, limits.lead_time_s.min);
  }
}

void HitPlanner::chooseVelocity(HitPlan& plan, const Eigen::Vector3d& target_m) const {
  plan.choice = chooseHeadVelocity(plan.contact->ball, plan.contact->normal, target_m, ball_);
  const HeadVelocityChoice& choice = *plan.choice;
  plan.task.velocity_mps = choice.head_velocity_mps;
  if (choice.landing_error_m <= ball_.hitting.max_landing_error_m) return;
  const std::string missed = std::isfinite(choice.landing_error_m)
                                 ? fmt::format("the best rebound lands {:.2f} m from the target", choice.landing_error_m)
                                 : std::string("the rebound does not come down through the target's height");
  if (choice.speed_bound_active) {
    plan.status = HitStatus::kHeadTooSlow;
    plan.reason = fmt::format("{} with |v_d| at its bound {} m/s", missed, ball_.hitting.max_head_speed_mps);
  } else if (choice.friction_bound_active) {
    plan.status = HitStatus::kBeyondFriction;
    plan.reason = fmt::format("{} with the tangential rebound at the friction bound", missed);
  } else {
    plan.status = HitStatus::kTargetUnreachable;
    plan.reason = missed;
  }
  plan.reason += fmt::format(" (limit {} m)", ball_.hitting.max_landing_error_m);
}

void HitPlanner::checkTask(HitPlan& plan) const {
  try {
    problems::validateTask(plan.task, robot_.geometry, batting_.horizon_s, robot_.sample_time_s,
                           batting_.task_tolerances);
  } catch (const problems::TaskError& error) {
    plan.status = HitStatus::kTaskCheckFailed;
    plan.reason = error.what();
  }
}

}  // namespace doggy::ball_task
