#pragma once
// Throws, deterministic by seed and index: a thrower in front of the robot (+x of W, within the
// throws section's distance and azimuth ranges), the release height and a flight time drawn
// uniformly; an aim point — for an aimed throw on the head-centre sphere in the joint-reachable
// cap facing the thrower, for a deliberate miss outside the contact sphere — and the release
// velocity that carries the ball (with drag) through the aim point at that flight time, found by
// Newton's method on the flight Jacobian (shooting). An aimed throw is kept only if it passes
// through the hitting region (hitting_region.hpp), a miss only if it does not; otherwise the
// draw is repeated, from the same random stream, so a seed and an index name one throw.

#include <cstdint>
#include <optional>
#include <stdexcept>

#include <Eigen/Core>

#include "doggy/ball/ball_parameters.hpp"
#include "doggy/ball/flight.hpp"
#include "doggy/ball/hitting_region.hpp"
#include "doggy/robot/parameters.hpp"

namespace doggy::ball {

/// A throws section that yields no throw of the asked kind within the draws allowed (e.g. an aim
/// range the joint limits cannot reach). `what()` is one line naming the section.
class ThrowError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Throw {
  std::uint64_t seed = 0;
  int index = 0;
  Eigen::Vector3d thrower_m = Eigen::Vector3d::Zero();  ///< the release point
  BallState release;
  double flight_time_s = 0.0;                            ///< release → aim point
  Eigen::Vector3d aim_point_m = Eigen::Vector3d::Zero();
  bool aimed = false;                                    ///< aimed through the hitting region
  Eigen::Vector3d return_target_m = Eigen::Vector3d::Zero();
  int draws = 1;                                         ///< draws until the throw was kept
};

/// The release velocity that brings a ball released at `release_point_m` through `aim_point_m`
/// after `flight_time_s`, with drag: Newton on p(T; v_0) − aim with ∂p/∂v_0 from the flight
/// Jacobian, from the drag-free parabola's velocity. Nothing if it does not converge to 1e-9 m
/// within 20 iterations.
std::optional<Eigen::Vector3d> releaseVelocityThrough(const Eigen::Vector3d& release_point_m,
                                                      const Eigen::Vector3d& aim_point_m, double flight_time_s,
                                                      const BallProperties& ball);

class ThrowGenerator {
 public:
  ThrowGenerator(const BallParameters& ball, const robot::RobotParameters& robot);

  /// Throw `index` (≥ 0) of the stream `seed`; independent of every other index. Throws
  /// ThrowError if no draw of the chosen kind succeeds within kMaxDraws.
  Throw generate(std::uint64_t seed, int index) const;

  static constexpr int kMaxDraws = 200;

 private:
  BallParameters ball_;
  robot::RobotParameters robot_;
  HittingRegion region_;
};

}  // namespace doggy::ball
