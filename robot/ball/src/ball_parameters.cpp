// Reading and validating robot/ball/ball.yaml through the shared schema reader
// (doggy/robot/yaml_schema.hpp: key paths in every message, unknown keys rejected).

#include "doggy/ball/ball_parameters.hpp"

#include <cmath>
#include <numbers>

#include <fmt/format.h>

#include "doggy/robot/yaml_schema.hpp"

#ifndef DOGGY_DEFAULT_BALL_FILE
#error "DOGGY_DEFAULT_BALL_FILE must name robot/ball/ball.yaml (robot/CMakeLists.txt sets it)"
#endif

namespace doggy::ball {
namespace {

using robot::yaml::Field;
using robot::yaml::Interval;
using robot::yaml::Keys;

constexpr robot::yaml::FileKind kFileKind{"ball file", "YAML document of ball parameters"};

// Plausible ranges: wide around a thrown toy ball and a person throwing it, so that a unit slip
// (mm for m, g for kg, degrees for radians) is refused while any real variant passes.
constexpr Interval kDiameter_m{0.0, 1.0, true};
constexpr Interval kMass_kg{0.0, 10.0, true};
constexpr Interval kDragCoefficient{0.0, 2.0};
constexpr Interval kAirDensity_kg_per_m3{0.0, 2.0};
constexpr Interval kGravity_m_per_s2{0.0, 20.0, true};
constexpr Interval kUnit{0.0, 1.0};
constexpr Interval kFriction{0.0, 2.0};
constexpr Interval kDistance_m{0.0, 50.0, true};
constexpr Interval kHalfAngle_rad{0.0, std::numbers::pi};
constexpr Interval kHeight_m{0.0, 10.0, true};
constexpr Interval kFlightTime_s{0.0, 5.0, true};
constexpr Interval kPolar_rad{0.0, 0.5 * std::numbers::pi};
constexpr Interval kClearance_m{0.0, 10.0, true};
constexpr Interval kPoint_m{-50.0, 50.0};
constexpr Interval kTime_s{0.0, 5.0};
constexpr Interval kSpeed_mps{0.0, 20.0, true};

constexpr robot::yaml::NameTable<ReturnTarget, 2> kTargetNames{{
    {ReturnTarget::kThrower, "thrower"},
    {ReturnTarget::kPoint, "point"},
}};

/// A [min, max] pair, both in `interval`, min ≤ max.
Range readRange(const Field& field, const Interval& interval) {
  const Eigen::Vector2d values = field.vector<2>(interval);
  if (!(values[0] <= values[1])) {
    field.fail(fmt::format("must be [min, max] with min <= max, got [{}, {}]", values[0], values[1]));
  }
  return Range{values[0], values[1]};
}

BallProperties readBall(const Field& field) {
  return field.mapping([](Keys& keys) {
    BallProperties ball;
    ball.diameter_m = keys["diameter_m"].number(kDiameter_m);
    ball.mass_kg = keys["mass_kg"].number(kMass_kg);
    ball.drag_coefficient = keys["drag_coefficient"].number(kDragCoefficient);
    ball.air_density_kg_per_m3 = keys["air_density_kg_per_m3"].number(kAirDensity_kg_per_m3);
    ball.gravity_m_per_s2 = keys["gravity_m_per_s2"].number(kGravity_m_per_s2);
    return ball;
  });
}

ImpactProperties readImpact(const Field& field) {
  return field.mapping([](Keys& keys) {
    ImpactProperties impact;
    impact.head_radius_m = keys["head_radius_m"].number(kDiameter_m);
    impact.normal_restitution = keys["normal_restitution"].number(kUnit);
    impact.friction_coefficient = keys["friction_coefficient"].number(kFriction);
    return impact;
  });
}

ThrowRanges readThrows(const Field& field) {
  return field.mapping([](Keys& keys) {
    ThrowRanges throws;
    throws.distance_m = readRange(keys["distance_m"], kDistance_m);
    throws.azimuth_half_range_rad = keys["azimuth_half_range_rad"].number(kHalfAngle_rad);
    throws.release_height_m = readRange(keys["release_height_m"], kHeight_m);
    throws.flight_time_s = readRange(keys["flight_time_s"], kFlightTime_s);
    throws.aimed_fraction = keys["aimed_fraction"].number(kUnit);
    throws.aim_polar_range_rad = readRange(keys["aim_polar_range_rad"], kPolar_rad);
    throws.aim_azimuth_half_range_rad = keys["aim_azimuth_half_range_rad"].number(kHalfAngle_rad);
    throws.miss_clearance_m = keys["miss_clearance_m"].number(kClearance_m);
    throws.return_target = keys["return_target"].choice(kTargetNames);
    throws.return_target_point_m = keys["return_target_point_m"].vector<3>(kPoint_m);
    return throws;
  });
}

HittingLimits readHitting(const Field& field) {
  return field.mapping([](Keys& keys) {
    HittingLimits hitting;
    hitting.tracking_time_s = keys["tracking_time_s"].number(kTime_s);
    hitting.lead_time_s = readRange(keys["lead_time_s"], Interval{0.0, 5.0, true});
    hitting.max_head_speed_mps = keys["max_head_speed_mps"].number(kSpeed_mps);
    hitting.max_landing_error_m = keys["max_landing_error_m"].number(kClearance_m);
    return hitting;
  });
}

BallParameters readRoot(const Field& root) {
  return root.mapping([](Keys& keys) {
    BallParameters parameters;
    parameters.ball = readBall(keys["ball"]);
    parameters.impact = readImpact(keys["impact"]);
    parameters.throws = readThrows(keys["throws"]);
    parameters.hitting = readHitting(keys["hitting"]);
    return parameters;
  });
}

}  // namespace

double BallProperties::dragFactor_per_m() const {
  const double area_m2 = std::numbers::pi * radius_m() * radius_m();
  return air_density_kg_per_m3 * area_m2 / (2.0 * mass_kg);
}

std::filesystem::path defaultBallFile() { return DOGGY_DEFAULT_BALL_FILE; }

BallParameters parseBallParameters(const std::string& yaml_text, const std::string& source_name) {
  return robot::yaml::rethrowAs<BallFileError>(
      [&] { return robot::yaml::readDocument(yaml_text, source_name, kFileKind, readRoot); });
}

BallParameters loadBallParameters(const std::filesystem::path& file) {
  return robot::yaml::rethrowAs<BallFileError>([&] {
    const std::string text = robot::yaml::readFile(file, kFileKind);
    return parseBallParameters(text, file.string());
  });
}

}  // namespace doggy::ball
