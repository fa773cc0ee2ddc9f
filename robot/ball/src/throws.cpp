// The throw generator (throws.hpp).

#include "doggy/ball/throws.hpp"

#include <cmath>
#include <numbers>
#include <random>

#include <Eigen/LU>
#include <fmt/format.h>

namespace doggy::ball {
namespace {

constexpr int kShootingIterations = 20;
constexpr double kShootingTolerance_m = 1e-9;

double uniform(std::mt19937_64& random, double lower, double upper) {
  return std::uniform_real_distribution<double>(lower, upper)(random);
}

double uniform(std::mt19937_64& random, const Range& range) { return uniform(random, range.min, range.max); }

Eigen::Vector3d direction(double polar_rad, double azimuth_rad) {
  return {std::sin(polar_rad) * std::cos(azimuth_rad), std::sin(polar_rad) * std::sin(azimuth_rad),
          std::cos(polar_rad)};
}

/// One seed and index → one random stream, whatever other throws were drawn before.
std::mt19937_64 throwStream(std::uint64_t seed, int index) {
  std::seed_seq sequence{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32U),
                         static_cast<std::uint32_t>(index)};
  return std::mt19937_64(sequence);
}

}  // namespace

std::optional<Eigen::Vector3d> releaseVelocityThrough(const Eigen::Vector3d& release_point_m,
                                                      const Eigen::Vector3d& aim_point_m, double flight_time_s,
                                                      const BallProperties& ball) {
  // The drag-free parabola through the aim point: p_0 + v_0 T + g T²/2 = aim.
  Eigen::Vector3d velocity = (aim_point_m - release_point_m) / flight_time_s - 0.5 * ball.gravity() * flight_time_s;
  for (int iteration = 0; iteration < kShootingIterations; ++iteration) {
    FlightJacobian jacobian;
    const BallState end = fly(BallState{release_point_m, velocity}, flight_time_s, ball, jacobian);
    const Eigen::Vector3d miss_m = end.position_m - aim_point_m;
    if (miss_m.norm() <= kShootingTolerance_m) return velocity;
    velocity -= jacobian.wrt_state.block<3, 3>(0, 3).partialPivLu().solve(miss_m);
    if (!velocity.allFinite()) return std::nullopt;
  }
  return std::nullopt;
}

ThrowGenerator::ThrowGenerator(const BallParameters& ball, const robot::RobotParameters& robot)
    : ball_(ball), robot_(robot), region_(makeHittingRegion(robot, ball)) {}

Throw ThrowGenerator::generate(std::uint64_t seed, int index) const {
  const ThrowRanges& ranges = ball_.throws;
  std::mt19937_64 random = throwStream(seed, index);
  // The order of the draws is part of the contract: a seed and an index name the same throw.
  Throw result;
  result.seed = seed;
  result.index = index;
  result.aimed = uniform(random, 0.0, 1.0) < ranges.aimed_fraction;
  for (int draw = 1; draw <= kMaxDraws; ++draw) {
    const double distance_m = uniform(random, ranges.distance_m);
    const double azimuth_rad = uniform(random, -ranges.azimuth_half_range_rad, ranges.azimuth_half_range_rad);
    const double height_m = uniform(random, ranges.release_height_m);
    result.flight_time_s = uniform(random, ranges.flight_time_s);
    result.thrower_m = Eigen::Vector3d(distance_m * std::cos(azimuth_rad), distance_m * std::sin(azimuth_rad), height_m);
    if (result.aimed) {
      const double polar_rad = uniform(random, ranges.aim_polar_range_rad);
      const double offset_rad = uniform(random, -ranges.aim_azimuth_half_range_rad, ranges.aim_azimuth_half_range_rad);
      result.aim_point_m = region_.pivot_m + region_.head_centre_radius_m * direction(polar_rad, azimuth_rad + offset_rad);
    } else {
      const double polar_rad = uniform(random, 0.0, 0.5 * std::numbers::pi);
      const double offset_rad = uniform(random, -0.5 * std::numbers::pi, 0.5 * std::numbers::pi);
      result.aim_point_m = region_.pivot_m + (region_.contactRadius_m() + ranges.miss_clearance_m) *
                                                 direction(polar_rad, azimuth_rad + offset_rad);
    }
    const std::optional<Eigen::Vector3d> velocity =
        releaseVelocityThrough(result.thrower_m, result.aim_point_m, result.flight_time_s, ball_.ball);
    if (!velocity) continue;
    result.release = BallState{result.thrower_m, *velocity};
    const bool through = regionPassage(result.release, region_, robot_, ball_.ball) == RegionPassage::kThrough;
    if (through != result.aimed) continue;
    result.return_target_m =
        ranges.return_target == ReturnTarget::kThrower ? result.thrower_m : ranges.return_target_point_m;
    result.draws = draw;
    return result;
  }
  throw ThrowError(fmt::format("throws: no {} throw in {} draws (seed {}, index {}); widen the ranges",
                               result.aimed ? "aimed throw through the hitting region" : "throw missing the hitting region",
                               kMaxDraws, seed, index));
}

}  // namespace doggy::ball
