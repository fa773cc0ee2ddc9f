#pragma once
// The ball model, its impact on the head, the throw generator's ranges and the hitting limits:
// the in-memory form of robot/ball/ball.yaml (docs/ball.md lists every key).
//
// Units are SI and in every name; the world frame W is the chain's base frame (z up, the robot
// bats to its front along +x). Gravity points along −z of W.

#include <filesystem>
#include <stdexcept>
#include <string>

#include <Eigen/Core>

namespace doggy::ball {

/// Thrown for a ball file that cannot be used; `what()` is one line naming the file and the key,
/// e.g. "robot/ball/ball.yaml: ball.mass_kg: must be in (0, 10], got -1".
class BallFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A closed range [min, max] of a drawn quantity.
struct Range {
  double min = 0.0;
  double max = 0.0;
};

/// The ball in flight: a sphere with quadratic drag, a = g − (ρ c_d A / 2m) |v| v.
struct BallProperties {
  double diameter_m = 0.0;
  double mass_kg = 0.0;
  double drag_coefficient = 0.0;
  double air_density_kg_per_m3 = 0.0;
  double gravity_m_per_s2 = 0.0;  ///< |g|; g = (0, 0, −|g|) in W

  double radius_m() const { return 0.5 * diameter_m; }
  /// k in a_drag = −k c_d |v| v: ρ A / (2 m), A the cross-section, 1/m.
  double dragFactor_per_m() const;
  Eigen::Vector3d gravity() const { return {0.0, 0.0, -gravity_m_per_s2}; }
};

/// The impact of the ball on the head (problems/ball_task/impact.hpp).
struct ImpactProperties {
  double head_radius_m = 0.0;         ///< the head sphere's radius (thesis §2.1: 0.20 m)
  double normal_restitution = 0.0;    ///< e ∈ [0, 1]
  double friction_coefficient = 0.0;  ///< μ ≥ 0
};

/// Where the rebound should land: at the thrower's release point, or at a fixed point.
enum class ReturnTarget { kThrower, kPoint };

/// The throw generator's ranges (throws.hpp).
struct ThrowRanges {
  Range distance_m;               ///< thrower's horizontal distance from the yaw axis
  double azimuth_half_range_rad = 0.0;  ///< thrower's azimuth about +x, uniform in ±this
  Range release_height_m;
  Range flight_time_s;            ///< release to the aim point
  double aimed_fraction = 0.0;    ///< share of throws aimed through the hitting region
  Range aim_polar_range_rad;      ///< aimed: polar angle (from +z) of the aimed head direction
  double aim_azimuth_half_range_rad = 0.0;  ///< aimed: its azimuth about the thrower's
  double miss_clearance_m = 0.0;  ///< not aimed: aim point outside the contact sphere by this
  ReturnTarget return_target = ReturnTarget::kThrower;
  Eigen::Vector3d return_target_point_m = Eigen::Vector3d::Zero();
};

/// What a hit may demand (problems/ball_task/ball_task.hpp).
struct HittingLimits {
  double tracking_time_s = 0.0;   ///< release → the tracker's first prediction (the task's t = 0)
  Range lead_time_s;              ///< the range of t_d of an issued task
  double max_head_speed_mps = 0.0;     ///< |v_d| bound
  double max_landing_error_m = 0.0;    ///< a hit landing farther from the target is not issued
};

struct BallParameters {
  BallProperties ball;
  ImpactProperties impact;
  ThrowRanges throws;
  HittingLimits hitting;
};

/// The ball file shipped with the source tree (robot/ball/ball.yaml).
std::filesystem::path defaultBallFile();

/// Loads and validates a ball file: every key present, finite and in range, no unknown key.
/// Throws BallFileError with one line naming the file and the key.
BallParameters loadBallParameters(const std::filesystem::path& file);

/// Parses YAML text; `source_name` names it in error messages.
BallParameters parseBallParameters(const std::string& yaml_text, const std::string& source_name);

}  // namespace doggy::ball
