// From a thrown ball to a batting task (ball_task.hpp).

#include "doggy/ball_task/ball_task.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <vector>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <fmt/format.h>

#include "doggy/ball/hitting_region.hpp"
#include "doggy/ball_task/contact.hpp"

namespace doggy::ball_task {
namespace {

constexpr double kLandingSearch_s = 5.0;
constexpr int kGaussNewtonIterations = 25;
constexpr int kStepHalvings = 12;
constexpr double kLandingTolerance_m = 1e-6;
constexpr double kDivergedSpeedFactor = 4.0;   // |v_d| beyond this × the bound: no use going on
constexpr double kImpactDifference_mps = 1e-6; // central-difference step of the impact map
constexpr double kInfinity = std::numeric_limits<double>::infinity();
// The contact grid: times in the front-hemisphere shell, angles around each circle. 10 times × 36
// angles put neighbouring contacts ~1–3 cm apart on the head for a ball crossing the shell in
// 20–60 ms; Gauss–Newton then needs only the right basin.
constexpr int kTimeSamples = 10;
constexpr int kAngleSamples = 36;
// The grid points refined (the most promising first) and the accepted ones after which to stop:
// neighbours of an accepted contact give nearly the same |v_d|.
constexpr int kMaxRefined = 16;
constexpr int kEnoughAccepted = 3;
// How long after the first touch the shell search follows the flight (a ball crossing the
// 0.22 m deep shell at 1 m/s takes 0.2 s).
constexpr double kShellSearch_s = 0.5;
// A landing this close counts as on the target when contacts are compared.
constexpr double kOnTarget_m = 1e-3;

std::string degrees(double radians) { return fmt::format("{:.1f}°", radians * 180.0 / std::numbers::pi); }

double landingError(const std::optional<ball::DescendingCrossing>& landing, const Eigen::Vector3d& target_m) {
  return landing ? (landing->state.position_m.head<2>() - target_m.head<2>()).norm() : kInfinity;
}

ImpactResult reboundWith(const Contact& contact, const Eigen::Vector3d& head_velocity_mps, const ball::BallParameters& ball) {
  return impact(contact.ball.velocity_m_per_s, head_velocity_mps, contact.normal, ball.impact, ball.ball.mass_kg);
}

std::optional<ball::DescendingCrossing> landRebound(const Contact& contact, const ImpactResult& rebound, double height_m,
                                                    const ball::BallParameters& ball) {
  if (!rebound.approaching) return std::nullopt;  // no impact: the ball flies on, nothing was batted
  return ball::descendingCrossing({contact.ball.position_m, rebound.rebound_velocity_m_per_s}, height_m, ball.ball,
                                  kLandingSearch_s);
}

/// The roots T > 0 of a T² + b T + c = 0 (a may vanish).
std::vector<double> positiveRoots(double a, double b, double c) {
  std::vector<double> roots;
  if (std::abs(a) < 1e-12) {
    if (std::abs(b) > 1e-12) roots.push_back(-c / b);
  } else if (const double disc = b * b - 4.0 * a * c; disc >= 0.0) {
    for (const double sign : {-1.0, 1.0}) roots.push_back((-b + sign * std::sqrt(disc)) / (2.0 * a));
  }
  std::erase_if(roots, [](double t) { return !(t > 0.0); });
  return roots;
}

/// One damped Gauss–Newton step from w (tangent coordinates); false when no step lowers the error.
bool improve(const Contact& contact, const Eigen::Vector3d& pivot_m, const Eigen::Vector3d& target_m,
             const ball::BallParameters& ball, const Eigen::Matrix<double, 3, 2>& basis, Eigen::Vector2d& w,
             HeadVelocityChoice& choice) {
  const std::optional<Eigen::Matrix2d> jacobian =
      landingJacobian(contact, pivot_m, basis * w, target_m.z(), ball);
  if (!jacobian) return false;
  const Eigen::Vector2d residual = choice.landing->state.position_m.head<2>() - target_m.head<2>();
  // Levenberg–Marquardt with a vanishing damping: Gauss–Newton, but defined at a singular J.
  const Eigen::Matrix2d normal = jacobian->transpose() * *jacobian;
  const Eigen::Vector2d step = -(normal + 1e-12 * (normal.trace() + 1e-12) * Eigen::Matrix2d::Identity())
                                    .fullPivLu()
                                    .solve(jacobian->transpose() * residual);
  double length = 1.0;
  for (int halving = 0; halving < kStepHalvings; ++halving, length *= 0.5) {
    const Eigen::Vector2d trial = w + length * step;
    const ImpactResult rebound = reboundWith(contact, basis * trial, ball);
    std::optional<ball::DescendingCrossing> landing = landRebound(contact, rebound, target_m.z(), ball);
    if (landingError(landing, target_m) < choice.landing_error_m) {
      w = trial;
      choice.rebound = rebound;
      choice.landing = std::move(landing);
      choice.landing_error_m = landingError(choice.landing, target_m);
      return true;
    }
  }
  return false;
}

// --- the planner's contact search ------------------------------------------------------------

/// A grid point: a contact, its joint angles and the drag-free |v_d| that orders the refinement.
struct Candidate {
  Contact contact;
  Eigen::Vector3d joint_angles_rad;
  Eigen::Vector3d start_mps;
  double guess_speed_mps = kInfinity;
};

/// What became of a refined candidate.
enum class Outcome { kAccepted, kTooFast, kTouchesEarlier, kOffTarget };

struct Refined {
  Candidate candidate;
  HeadVelocityChoice choice;
  double clearance_m = 0.0;
  Outcome outcome = Outcome::kOffTarget;
  double score() const {  // smaller is better; on target first, then the head speed
    return choice.head_velocity_mps.norm() + (choice.landing_error_m > kOnTarget_m ? 100.0 + choice.landing_error_m : 0.0);
  }
};

/// The contact times: from the first touch while the ball stays in the front-hemisphere shell,
/// kTimeSamples of them (the first touch itself and table times after it), none before `earliest_s`.
std::vector<double> shellTimes(const TabulatedFlight& flight, const ball::ContactSphereCrossing& first,
                               const ball::HittingRegion& region, double earliest_s, double& shell_end_s) {
  const double r = region.head_radius_m + region.ball_radius_m, big_r = region.head_centre_radius_m;
  const double inner = std::sqrt(big_r * big_r + r * r), outer = big_r + r;
  int last = static_cast<int>(std::ceil(first.time_s / flight.step_s()));
  while (last + 1 < flight.size()) {
    const double d = (flight.entry(last + 1).position_m - region.pivot_m).norm();
    if (d < inner || d > outer) break;
    ++last;
  }
  const int begin = static_cast<int>(std::ceil(first.time_s / flight.step_s()));
  shell_end_s = std::max(first.time_s, last * flight.step_s());
  std::vector<double> times{first.time_s};
  const int span = last - begin;
  for (int i = 0; i < kTimeSamples - 1 && span >= 0; ++i) {
    const int index = begin + (span * i) / std::max(1, kTimeSamples - 2);
    if (times.back() < index * flight.step_s()) times.push_back(index * flight.step_s());
  }
  std::erase_if(times, [earliest_s](double t) { return t < earliest_s; });
  return times;
}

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

Eigen::Matrix<double, 3, 2> tangentBasis(const Eigen::Vector3d& radial) {
  const Eigen::Vector3d n = radial.normalized();
  const Eigen::Vector3d helper = std::abs(n.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  const Eigen::Vector3d t1 = helper.cross(n).normalized();
  Eigen::Matrix<double, 3, 2> basis;
  basis << t1, n.cross(t1);
  return basis;
}

std::optional<Eigen::Vector3d> dragFreeHeadVelocity(const Contact& contact, const Eigen::Vector3d& pivot_m,
                                                    const Eigen::Vector3d& target_m, const ball::BallParameters& ball) {
  const double e = ball.impact.normal_restitution;
  const Eigen::Vector3d& n = contact.normal;
  const Eigen::Matrix<double, 3, 2> basis = tangentBasis(contact.head_centre_m - pivot_m);
  // Sticking: v' = v_d + e (v_d − v_b)·n n = M w + c0 with M = (I + e n nᵀ) B, c0 = −e (v_b·n) n.
  const Eigen::Matrix<double, 3, 2> m = (Eigen::Matrix3d::Identity() + e * n * n.transpose()) * basis;
  const Eigen::Vector3d c0 = -e * contact.ball.velocity_m_per_s.dot(n) * n;
  const Eigen::Vector3d plane_normal = m.col(0).cross(m.col(1));
  const Eigen::Vector3d delta = target_m - contact.ball.position_m, g = ball.ball.gravity();
  // plane_normal · (Δ/T − g T/2 − c0) = 0, times T.
  std::optional<Eigen::Vector3d> best;
  for (const double t : positiveRoots(-0.5 * plane_normal.dot(g), -plane_normal.dot(c0), plane_normal.dot(delta))) {
    const Eigen::Vector3d rebound = delta / t - 0.5 * g * t;
    if (!((rebound + g * t).z() < 0.0)) continue;  // must come down through the target's height
    const Eigen::Vector3d v = basis * (m.transpose() * m).ldlt().solve(m.transpose() * (rebound - c0));
    if (!best || v.norm() < best->norm()) best = v;
  }
  return best;
}

std::optional<Eigen::Matrix2d> landingJacobian(const Contact& contact, const Eigen::Vector3d& pivot_m,
                                               const Eigen::Vector3d& head_velocity_mps, double target_height_m,
                                               const ball::BallParameters& ball) {
  const Eigen::Matrix<double, 3, 2> basis = tangentBasis(contact.head_centre_m - pivot_m);
  const std::optional<ball::DescendingCrossing> landing =
      landRebound(contact, reboundWith(contact, head_velocity_mps, ball), target_height_m, ball);
  if (!landing) return std::nullopt;
  Eigen::Matrix<double, 3, 2> rebound_wrt_w;
  for (int j = 0; j < 2; ++j) {
    const Eigen::Vector3d h = kImpactDifference_mps * basis.col(j);
    rebound_wrt_w.col(j) = (reboundWith(contact, head_velocity_mps + h, ball).rebound_velocity_m_per_s -
                            reboundWith(contact, head_velocity_mps - h, ball).rebound_velocity_m_per_s) /
                           (2.0 * kImpactDifference_mps);
  }
  return Eigen::Matrix2d(landing->landing_wrt_velocity * rebound_wrt_w);
}

HeadVelocityChoice chooseHeadVelocity(const Contact& contact, const Eigen::Vector3d& pivot_m,
                                      const Eigen::Vector3d& target_m, const Eigen::Vector3d& start_mps,
                                      const ball::BallParameters& ball) {
  const Eigen::Matrix<double, 3, 2> basis = tangentBasis(contact.head_centre_m - pivot_m);
  Eigen::Vector2d w = basis.transpose() * start_mps;
  HeadVelocityChoice choice;
  choice.rebound = reboundWith(contact, basis * w, ball);
  choice.landing = landRebound(contact, choice.rebound, target_m.z(), ball);
  choice.landing_error_m = landingError(choice.landing, target_m);
  const double diverged_mps = kDivergedSpeedFactor * ball.hitting.max_head_speed_mps;
  while (choice.landing && choice.landing_error_m > kLandingTolerance_m && choice.iterations < kGaussNewtonIterations &&
         w.norm() < diverged_mps && improve(contact, pivot_m, target_m, ball, basis, w, choice)) {
    ++choice.iterations;
  }
  choice.head_velocity_mps = basis * w;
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

namespace {

/// Every joint-reachable grid point at `time_s`, with its drag-free start.
void addCandidates(const TabulatedFlight& flight, double time_s, const ball::HittingRegion& region,
                   const robot::RobotParameters& robot, const ball::BallParameters& ball, const Eigen::Vector3d& target_m,
                   std::vector<Candidate>& candidates) {
  const ball::BallState state = flight.at(time_s);
  const double r = region.head_radius_m + region.ball_radius_m;
  // At the first touch the ball sits on the contact sphere, to the bisection's round-off: the
  // circle is the radial point; clamp the distance onto the sphere so that it exists.
  Eigen::Vector3d ball_m = state.position_m;
  const double distance = (ball_m - region.pivot_m).norm();
  if (distance > region.contactRadius_m()) ball_m = region.pivot_m + (ball_m - region.pivot_m) * (region.contactRadius_m() / distance);
  const std::optional<ContactCircle> circle = contactCircle(ball_m, region.pivot_m, region.head_centre_radius_m, r);
  if (!circle) return;
  const int angles = circle->radius_m < 1e-6 ? 1 : kAngleSamples;
  for (int k = 0; k < angles; ++k) {
    Candidate c;
    c.contact.time_s = time_s;
    c.contact.ball = state;
    c.contact.circle_angle_rad = 2.0 * std::numbers::pi * k / kAngleSamples;
    c.contact.head_centre_m = circle->point(c.contact.circle_angle_rad);
    c.contact.normal = (state.position_m - c.contact.head_centre_m).normalized();
    c.contact.normal_dot_radial = c.contact.normal.dot((c.contact.head_centre_m - region.pivot_m).normalized());
    const std::optional<Eigen::Vector3d> q = ball::jointAnglesTowards(robot, c.contact.head_centre_m - region.pivot_m);
    if (!q) continue;
    c.joint_angles_rad = *q;
    const std::optional<Eigen::Vector3d> start = dragFreeHeadVelocity(c.contact, region.pivot_m, target_m, ball);
    c.start_mps = start.value_or(Eigen::Vector3d::Zero());
    c.guess_speed_mps = start ? start->norm() : kInfinity;
    candidates.push_back(std::move(c));
  }
}

Refined refine(const Candidate& candidate, const TabulatedFlight& flight, const ball::HittingRegion& region,
               const ball::BallParameters& ball, const Eigen::Vector3d& target_m) {
  Refined result{candidate, chooseHeadVelocity(candidate.contact, region.pivot_m, target_m, candidate.start_mps, ball)};
  const double bound = ball.hitting.max_head_speed_mps;
  if (result.choice.head_velocity_mps.norm() > bound) {
    // The exact landing needs more speed: the same direction at the bound may still land within
    // the accepted error.
    HeadVelocityChoice capped = result.choice;
    capped.head_velocity_mps *= bound / capped.head_velocity_mps.norm() * (1.0 - 1e-12);
    capped.rebound = reboundWith(candidate.contact, capped.head_velocity_mps, ball);
    capped.landing = landRebound(candidate.contact, capped.rebound, target_m.z(), ball);
    capped.landing_error_m = landingError(capped.landing, target_m);
    if (capped.landing_error_m > ball.hitting.max_landing_error_m) {
      result.outcome = result.choice.landing_error_m <= ball.hitting.max_landing_error_m ? Outcome::kTooFast
                                                                                         : Outcome::kOffTarget;
      return result;
    }
    result.choice = capped;
  }
  if (result.choice.landing_error_m > ball.hitting.max_landing_error_m) return result;
  const Contact& c = candidate.contact;
  const double window = std::min(kEarlierTouchWindow_s, c.time_s);
  result.clearance_m = earlierTouchClearance_m([&](double s) { return flight.at(c.time_s - s).position_m; },
                                               c.head_centre_m, result.choice.head_velocity_mps, region.pivot_m,
                                               region.head_radius_m + region.ball_radius_m, window, kEarlierTouchSample_s);
  const bool clear = result.choice.rebound.approaching && (result.clearance_m > 0.0 || window <= 0.0);
  result.outcome = clear ? Outcome::kAccepted : Outcome::kTouchesEarlier;
  return result;
}

}  // namespace

HitPlan HitPlanner::plan(const ball::BallState& release, const Eigen::Vector3d& target_m) const {
  HitPlan plan;
  plan.first_touch = ball::firstContactSphereCrossing(release, region_, ball_.ball);
  if (!plan.first_touch) {
    plan.status = HitStatus::kMissesRegion;
    plan.reason = "the ball never touches the contact sphere of the reachable head positions";
    return plan;
  }
  const TabulatedFlight flight(release, plan.first_touch->time_s + kShellSearch_s, ball_.ball);
  const double earliest_s = ball_.hitting.tracking_time_s + ball_.hitting.lead_time_s.min;
  double shell_end_s = 0.0;
  const std::vector<double> times = shellTimes(flight, *plan.first_touch, region_, earliest_s, shell_end_s);
  if (times.empty()) {
    plan.status = HitStatus::kTooSoon;
    plan.reason = fmt::format("the ball crosses the front of the head sphere {:.3f}–{:.3f} s after the release: "
                              "before the tracking time + the shortest lead time {:.3f} s",
                              plan.first_touch->time_s, shell_end_s, earliest_s);
    return plan;
  }
  std::vector<Candidate> candidates;
  for (const double t : times) addCandidates(flight, t, region_, robot_, ball_, target_m, candidates);
  if (candidates.empty()) {
    plan.status = HitStatus::kOutsideJointLimits;
    plan.reason = fmt::format("no contact point is inside the joint limits (the first touch needs the head {} from vertical)",
                              degrees(std::acos(std::clamp(plan.first_touch->normal.z(), -1.0, 1.0))));
    return plan;
  }
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const Candidate& a, const Candidate& b) { return a.guess_speed_mps < b.guess_speed_mps; });
  std::vector<Refined> refined;
  int accepted = 0;
  for (const Candidate& c : candidates) {
    if (static_cast<int>(refined.size()) >= kMaxRefined || accepted >= kEnoughAccepted) break;
    refined.push_back(refine(c, flight, region_, ball_, target_m));
    accepted += refined.back().outcome == Outcome::kAccepted ? 1 : 0;
  }
  plan.contacts_refined = static_cast<int>(refined.size());
  const auto best = [&refined](Outcome outcome) {
    const Refined* found = nullptr;
    for (const Refined& r : refined) {
      if (r.outcome == outcome && (!found || r.score() < found->score())) found = &r;
    }
    return found;
  };
  const Refined* chosen = best(Outcome::kAccepted);
  const Refined* shown = chosen;
  for (const Outcome o : {Outcome::kTooFast, Outcome::kTouchesEarlier, Outcome::kOffTarget}) shown = shown ? shown : best(o);
  plan.contact = shown->candidate.contact;
  plan.joint_angles_rad = shown->candidate.joint_angles_rad;
  plan.choice = shown->choice;
  plan.earlier_touch_clearance_m = shown->clearance_m;
  plan.task.position_m = plan.contact->head_centre_m;
  plan.task.velocity_mps = plan.choice->head_velocity_mps;
  setTiming(plan);
  if (chosen) {
    plan.status = HitStatus::kHit;
    checkTask(plan);
    return plan;
  }
  const std::string limit = fmt::format(" (limit {} m)", ball_.hitting.max_landing_error_m);
  if (shown->outcome == Outcome::kTooFast) {
    plan.status = HitStatus::kHeadTooSlow;
    plan.reason = fmt::format("the contacts that land on the target need |v_d| ≥ {:.2f} m/s, above the bound {} m/s",
                              shown->choice.head_velocity_mps.norm(), ball_.hitting.max_head_speed_mps);
  } else if (shown->outcome == Outcome::kTouchesEarlier) {
    plan.status = HitStatus::kTargetUnreachable;
    plan.reason = fmt::format("every contact that lands on the target touches the head earlier (clearance {:.3f} m)",
                              shown->clearance_m);
  } else {
    const std::string missed = std::isfinite(shown->choice.landing_error_m)
                                   ? fmt::format("the best rebound lands {:.2f} m from the target", shown->choice.landing_error_m)
                                   : std::string("no rebound comes down through the target's height");
    plan.status = shown->choice.rebound.sticking ? HitStatus::kTargetUnreachable : HitStatus::kBeyondFriction;
    plan.reason = missed + (shown->choice.rebound.sticking ? "" : " sliding on the friction bound") + limit;
  }
  return plan;
}

void HitPlanner::setTiming(HitPlan& plan) const {
  const double contact_s = plan.contact->time_s;
  plan.issue_time_s = std::max(ball_.hitting.tracking_time_s, contact_s - longest_lead_s_);
  plan.task.hit_time_s = contact_s - plan.issue_time_s;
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
