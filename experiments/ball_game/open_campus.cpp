#include "open_campus.hpp"

#include <cmath>
#include <numbers>

#include <fmt/format.h>

#include "game_perception.hpp"

namespace doggy::experiments {
namespace {

// The audience stood all round the robot: throwers anywhere the yaw can face (±150°), kept
// 10° inside it (the game's rest pose keeps that margin too).
constexpr double kAudienceHalfRange_rad = 140.0 * std::numbers::pi / 180.0;
// "at least 3 m, best is between 6 m and 10 m" (thesis §6.1).
constexpr ball::Range kThrowDistance_m{3.0, 10.0};
// Children throw from lower down than the shipped file's adults.
constexpr ball::Range kReleaseHeight_m{1.0, 2.0};
// Longer throws take longer.
constexpr ball::Range kFlightTime_s{0.6, 1.2};
// The public aims worse than the shipped file's 80 %.
constexpr double kAimedFraction = 0.6;

double number(const nlohmann::ordered_json& figures, const char* key) {
  const auto& value = figures.at(key);
  return value.is_number() ? value.get<double>() : std::nan("");
}

}  // namespace

OpenCampusScenario openCampusScenario(const ball::BallParameters& shipped, const GameSettings& defaults) {
  OpenCampusScenario scenario{shipped, defaults};
  ball::ThrowRanges& throws = scenario.ball.throws;
  throws.azimuth_half_range_rad = kAudienceHalfRange_rad;
  throws.distance_m = kThrowDistance_m;
  throws.release_height_m = kReleaseHeight_m;
  throws.flight_time_s = kFlightTime_s;
  throws.aimed_fraction = kAimedFraction;
  // The clutter scene, with the candidate model measured on its rendered images.
  scenario.game.model = measuredCandidateModel(perception::SyntheticScene::kClutter);
  return scenario;
}

std::string openCampusReport(const OpenCampusScenario& scenario, const nlohmann::ordered_json& figures,
                             std::uint64_t seed, double wall_time_s) {
  const ball::ThrowRanges& t = scenario.ball.throws;
  const int throws = figures.at("throws").get<int>();
  std::string report = fmt::format(
      "# doggy reproduce open-campus\n\n"
      "The Open Campus day of thesis §6.1 in simulation: {} throws (seed {}) from an audience all round the "
      "robot (azimuth within ±{:.0f}°), {:.0f}–{:.0f} m away, released {:.1f}–{:.1f} m high, flights of "
      "{:.1f}–{:.1f} s, {:.0f} % of them aimed at the robot; the clutter scene (leaves, the thrower's head, round "
      "things) in the cameras' view; the game of `doggy play` (docs/game.md) with the default solver. "
      "{} throws in {:.0f} s of wall time.\n\n",
      throws, seed, t.azimuth_half_range_rad * 180.0 / std::numbers::pi, t.distance_m.min, t.distance_m.max,
      t.release_height_m.min, t.release_height_m.max, t.flight_time_s.min, t.flight_time_s.max,
      100.0 * t.aimed_fraction, throws, wall_time_s);
  report += "| the thesis' account of the day (§6.1) | the simulation |\n|---|---|\n";
  report += fmt::format(
      "| \"a great amount of ball hits, when the trajectory was towards the intersection of the robot's "
      "workspace\" | {} of {} throws reachable (the planner hits them on their true flight); {} of them hit: hit "
      "rate {:.3f}; {} balls touched the waiting head |\n",
      figures.at("reachable_throws").get<int>(), throws, figures.at("hits_of_reachable").get<int>(),
      number(figures, "hit_rate"), figures.at("touches").get<int>() - figures.at("hits").get<int>());
  report += fmt::format(
      "| \"Most balls were hit back randomly\" (a P-controller on the motor positions, no rebound planned) | "
      "the rebound is planned: {:.3f} of the hits land within 0.5 m of the thrower, median landing error "
      "{:.2f} m, p90 {:.2f} m |\n",
      number(figures, "landing_within_0_5m_rate"), number(figures, "median_landing_error_m"),
      number(figures, "p90_landing_error_m"));
  report += fmt::format(
      "| \"leaves were sometimes recognized as valid trajectories, leading to a motion of the robot\" | {:.1f} false "
      "tracks (leaves, the thrower's head, ghost pairings confirmed as balls) per 100 throws; {} tasks issued "
      "from them, in {} throws; the ball itself tracked in {:.3f} of the reachable throws |\n",
      number(figures, "false_tracks_per_100_throws"), figures.at("tasks_from_clutter").get<int>(),
      figures.at("throws_moved_by_clutter").get<int>(), number(figures, "tracked_rate"));
  report += fmt::format(
      "| \"The robot ran for 7 hours\" | {} throws, {} divergences (a joint out of its range, a runaway command), "
      "{} failed and {} refused solves; the robot back at rest after {:.3f} of the throws |\n",
      throws, figures.at("divergences").get<int>(), figures.at("failed_solves").get<int>(),
      figures.at("refused_policies").get<int>(), number(figures, "returned_to_rest_rate"));
  report +=
      "| \"The USB connection broke several times. A reset handled this problem.\" | not simulated here: the "
      "game runs the ideal link (the firmware's link-loss fallback is docs/firmware.md's) |\n";
  report += fmt::format(
      "| (computation) | solve time median {:.1f} ms, p99 {:.1f} ms; {} solves over the 20 ms camera period |\n",
      1e3 * number(figures, "solve_time_median_s"), 1e3 * number(figures, "solve_time_p99_s"),
      figures.at("camera_period_misses").get<int>());
  return report;
}

}  // namespace doggy::experiments
