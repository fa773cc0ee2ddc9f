// Reading, validating and writing robot/doggy.yaml.
//
// The schema reader (`Field`, `Keys`: key paths in every message, unknown keys rejected) is
// shared with the batting config in doggy/robot/yaml_schema.hpp; this file holds the layout of
// doggy.yaml and the checks that need more than one value.

#include "doggy/robot/parameters.hpp"

#include <array>
#include <cmath>
#include <cstddef>
#include <iterator>
#include <map>
#include <numbers>
#include <optional>
#include <string_view>
#include <utility>

#include <Eigen/Eigenvalues>
#include <fmt/format.h>

#include "doggy/robot/yaml_schema.hpp"

#ifndef DOGGY_DEFAULT_PARAMETER_FILE
#error "DOGGY_DEFAULT_PARAMETER_FILE must name robot/doggy.yaml (robot/CMakeLists.txt sets it)"
#endif

namespace doggy::robot {
namespace {

using yaml::Field;
using yaml::Keys;
using yaml::Range;
using yaml::formatNumber;
using yaml::formatVector;

constexpr yaml::FileKind kFileKind{"parameter file", "YAML document of parameters"};

// Rounding slack for the inertia checks. The shipped parts have moments of 1e-3 kg m² and more,
// so this only forgives rounding of the written digits (e.g. a thin rod with Ixx = Izz exactly).
constexpr double kInertiaTolerance_kgm2 = 1e-12;
// Sanity ranges that catch unit mistakes (deg for rad, deg/s for rad/s), not physical limits.
constexpr double kMaxGyroBias_rad_per_s = 1.0;
constexpr double kMaxMountingRotation_rad = 0.5;
constexpr double kMaxSampleTime_s = 0.1;

// Plausible ranges of the physical quantities (docs/parameters.md lists them beside each key):
// wide around a robot of Doggy's kind — a metre tall, kilograms, tens of volts and newton
// metres — so that a unit slip (mm for m, g for kg) or a typo (1e308 kg) is refused while any
// real variant of the robot passes. (lower, upper] for quantities that must be positive.
using yaml::Interval;
constexpr Interval kLength_m{0.0, 5.0, true};
constexpr Interval kSupplyVoltage_V{0.0, 1000.0, true};
constexpr Interval kResistance_ohm{0.0, 1e4, true};
constexpr Interval kCurrent_A{0.0, 1000.0, true};
constexpr Interval kBackEmf_pwm_s_per_rad{0.0, 100.0, true};
constexpr Interval kGearRatio{0.0, 1e4, true};
constexpr Interval kMotorInertia_kgm2{0.0, 100.0, true};
constexpr Interval kBeltStiffness_Nm_per_rad{0.0, 1e6, true};
constexpr Interval kBeltDamping_Nms_per_rad{0.0, 1e4};
constexpr Interval kFriction_Nm{0.0, 1000.0};
constexpr Interval kSigmoidSlope_s_per_rad{0.0, 1e6, true};
constexpr Interval kJointLimit_rad{-2.0 * std::numbers::pi, 2.0 * std::numbers::pi};
constexpr Interval kBearingStiffness_Nm_per_rad{0.0, 1e8, true};
constexpr Interval kBearingDamping_Nms_per_rad{0.0, 1e5};
constexpr Interval kMass_kg{0.0, 100.0, true};
constexpr Interval kCentreOfMass_m{-5.0, 5.0};
constexpr Interval kInertiaEntry_kgm2{-100.0, 100.0};
constexpr Interval kStribeckVelocity_rad_per_s{0.0, 100.0, true};
constexpr int kMaxEncoderCountsPerRev = 10000000;
constexpr Interval kGyroNoise_rad_per_s{0.0, 1.0};
// The camera rig: ranges that catch a unit slip (mm for m, degrees for radians, a frame period
// for a rate), not the limits of any camera.
constexpr int kMaxImageSide_px = 100000;
constexpr Interval kFocalLength_px{0.0, 1e5, true};
constexpr Interval kDistortion{-10.0, 10.0};
constexpr Interval kCameraPosition_m{-5.0, 5.0};
constexpr Interval kPanRoll_rad{-std::numbers::pi, std::numbers::pi};
constexpr double kMaxTilt_rad = 0.5 * std::numbers::pi;  // exclusive: the angles are singular there
constexpr Interval kFrameRate_Hz{0.0, 10000.0, true};
// The microphones: audio rates from telephone quality to studio converters, the speed of sound
// and air temperatures of any room or open air a robot is shown in (a unit slip, K for °C or
// km/h for m/s, falls outside).
constexpr Interval kSampleRate_Hz{8000.0, 384000.0};
constexpr Interval kSpeedOfSound_mps{300.0, 400.0};
constexpr Interval kAirTemperature_C{-40.0, 60.0};
constexpr Interval kMicrophonePosition_m{-5.0, 5.0};
constexpr double kMinMicrophoneSpacing_m = 0.01;  // closer than 1 cm: a delay below a sample

constexpr yaml::NameTable<BodyFrame, 3> kFrameNames{{
    {BodyFrame::kYaw, "yaw"},
    {BodyFrame::kPitch, "pitch"},
    {BodyFrame::kRoll, "roll"},
}};

// --- the sections of doggy.yaml, in file order ------------------------------------------------

double readSampleTime(const Field& field) {
  const double sample_time_s = field.number(Range::kPositive);
  if (sample_time_s > kMaxSampleTime_s) {
    field.fail(fmt::format("must be at most {} s, got {}", kMaxSampleTime_s, sample_time_s));
  }
  return sample_time_s;
}

Geometry readGeometry(const Field& field) {
  return field.mapping([](Keys& keys) {
    Geometry geometry;
    geometry.base_to_yaw_m = keys["base_to_yaw_m"].number(kLength_m);
    geometry.yaw_to_pitch_forward_m = keys["yaw_to_pitch_forward_m"].number(kLength_m);
    geometry.yaw_to_pitch_up_m = keys["yaw_to_pitch_up_m"].number(kLength_m);
    geometry.pitch_to_roll_x_m = keys["pitch_to_roll_x_m"].number(kLength_m);
    geometry.pitch_to_roll_z_m = keys["pitch_to_roll_z_m"].number(kLength_m);
    geometry.roll_to_head_m = keys["roll_to_head_m"].number(kLength_m);
    return geometry;
  });
}

MotorParameters readMotor(const Field& field) {
  return field.mapping([](Keys& keys) {
    MotorParameters motor;
    motor.supply_voltage_V = keys["supply_voltage_V"].number(kSupplyVoltage_V);
    motor.resistance_ohm = keys["resistance_ohm"].number(kResistance_ohm);
    motor.current_limit_A = keys["current_limit_A"].number(kCurrent_A);
    motor.back_emf_pwm_s_per_rad = keys["back_emf_pwm_s_per_rad"].number(kBackEmf_pwm_s_per_rad);
    motor.gear_ratio = keys["gear_ratio"].number(kGearRatio);
    motor.brake_resistance_ohm = keys["brake_resistance_ohm"].number(kResistance_ohm);
    return motor;
  });
}

JointParameters readJoints(const Field& field) {
  return field.mapping([](Keys& keys) {
    JointParameters joints;
    joints.motor_inertia_kgm2 = keys["motor_inertia_kgm2"].vector<3>(kMotorInertia_kgm2);
    joints.belt_stiffness_Nm_per_rad =
        keys["belt_stiffness_Nm_per_rad"].vector<3>(kBeltStiffness_Nm_per_rad);
    joints.belt_damping_Nms_per_rad =
        keys["belt_damping_Nms_per_rad"].vector<3>(kBeltDamping_Nms_per_rad);
    joints.coulomb_friction_Nm = keys["coulomb_friction_Nm"].vector<3>(kFriction_Nm);
    joints.friction_sigmoid_slope_s_per_rad =
        keys["friction_sigmoid_slope_s_per_rad"].number(kSigmoidSlope_s_per_rad);
    const Field lower_limit = keys["lower_limit_rad"];
    joints.lower_limit_rad = lower_limit.vector<3>(kJointLimit_rad);
    joints.upper_limit_rad = keys["upper_limit_rad"].vector<3>(kJointLimit_rad);
    for (Eigen::Index joint = 0; joint < 3; ++joint) {
      if (!(joints.lower_limit_rad[joint] < joints.upper_limit_rad[joint])) {
        lower_limit.element(static_cast<std::size_t>(joint))
            .fail(fmt::format("must be below upper_limit_rad[{}] = {}, got {}", joint,
                              joints.upper_limit_rad[joint], joints.lower_limit_rad[joint]));
      }
    }
    return joints;
  });
}

BearingParameters readBearing(const Field& field) {
  return field.mapping([](Keys& keys) {
    BearingParameters bearing;
    bearing.stiffness_Nm_per_rad = keys["stiffness_Nm_per_rad"].vector<2>(kBearingStiffness_Nm_per_rad);
    bearing.damping_Nms_per_rad = keys["damping_Nms_per_rad"].vector<2>(kBearingDamping_Nms_per_rad);
    return bearing;
  });
}

BodyFrame readFrame(const Field& field) {
  const std::string name = field.text();
  for (const auto& [frame, frame_name] : kFrameNames) {
    if (name == frame_name) return frame;
  }
  field.fail(fmt::format("must be one of yaw, pitch, roll, got '{}'", name));
}

/// The inertia about the centre of mass must belong to some mass distribution: positive
/// semidefinite with principal moments obeying the triangle inequality. A violation usually means
/// a typo or an entry about the wrong point, which would make M(q) indefinite later.
Mat3 readInertia(const Field& field) {
  const Eigen::Matrix<double, 6, 1> entries = field.vector<6>(kInertiaEntry_kgm2);
  constexpr std::array<std::string_view, 3> kDiagonalNames{"Ixx", "Iyy", "Izz"};
  for (Eigen::Index axis = 0; axis < 3; ++axis) {
    if (entries[axis] < 0.0) {
      field.element(static_cast<std::size_t>(axis))
          .fail(fmt::format("{} must be non-negative (negative inertia), got {}",
                            kDiagonalNames[static_cast<std::size_t>(axis)], entries[axis]));
    }
  }
  for (Eigen::Index axis = 0; axis < 3; ++axis) {
    const Eigen::Index first = (axis + 1) % 3;
    const Eigen::Index second = (axis + 2) % 3;
    if (entries[first] + entries[second] < entries[axis] - kInertiaTolerance_kgm2) {
      const auto name = [&](Eigen::Index index) {
        return kDiagonalNames[static_cast<std::size_t>(index)];
      };
      field.fail(fmt::format("violates the triangle inequality {} + {} >= {} ({} + {} < {})",
                             name(first), name(second), name(axis), entries[first], entries[second],
                             entries[axis]));
    }
  }
  Mat3 inertia;
  inertia << entries[0], entries[3], entries[4],  //
      entries[3], entries[1], entries[5],         //
      entries[4], entries[5], entries[2];
  const Vec3 moments = Eigen::SelfAdjointEigenSolver<Mat3>(inertia, Eigen::EigenvaluesOnly)
                           .eigenvalues();  // ascending
  if (moments[0] < -kInertiaTolerance_kgm2) {
    field.fail(
        fmt::format("must be positive semidefinite, smallest principal moment is {}", moments[0]));
  }
  if (moments[0] + moments[1] < moments[2] - kInertiaTolerance_kgm2) {
    field.fail(
        fmt::format("principal moments {}, {}, {} violate the triangle inequality (no mass "
                    "distribution has them)",
                    moments[0], moments[1], moments[2]));
  }
  return inertia;
}

std::vector<InertialPart> readParts(const Field& field) {
  const std::vector<Field> items = field.elements("a sequence of parts");
  if (items.empty()) field.fail("must list at least one part");
  std::vector<InertialPart> parts;
  std::map<std::string, std::string> path_of_name;
  for (const Field& item : items) {
    parts.push_back(item.mapping([&path_of_name](Keys& keys) {
      InertialPart part;
      const Field name = keys["name"];
      part.name = name.text();
      if (part.name.empty()) name.fail("must not be empty");
      const auto [known, is_new] = path_of_name.emplace(part.name, name.keyPath());
      if (!is_new) {
        name.fail(fmt::format("duplicate part name '{}' (also {})", part.name, known->second));
      }
      part.frame = readFrame(keys["frame"]);
      part.mass_kg = keys["mass_kg"].number(kMass_kg);
      part.com_m = keys["com_m"].vector<3>(kCentreOfMass_m);
      part.inertia_about_com_kgm2 = readInertia(keys["inertia_about_com_kgm2"]);
      return part;
    }));
  }
  return parts;
}

PlantEffectParameters readPlantEffects(const Field& field, const Vec3& coulomb_friction_Nm) {
  return field.mapping([&coulomb_friction_Nm](Keys& keys) {
    PlantEffectParameters effects;
    const Field static_friction = keys["static_friction_Nm"];
    effects.static_friction_Nm = static_friction.vector<3>(kFriction_Nm);
    // The Stribeck curve falls from break-away to sliding friction; μ_s < μ_c would invert it.
    for (Eigen::Index joint = 0; joint < 3; ++joint) {
      if (effects.static_friction_Nm[joint] < coulomb_friction_Nm[joint]) {
        static_friction.element(static_cast<std::size_t>(joint))
            .fail(fmt::format("must be at least joints.coulomb_friction_Nm[{}] = {}, got {}", joint,
                              coulomb_friction_Nm[joint], effects.static_friction_Nm[joint]));
      }
    }
    effects.stribeck_velocity_rad_per_s =
        keys["stribeck_velocity_rad_per_s"].number(kStribeckVelocity_rad_per_s);
    return effects;
  });
}

GyroParameters readGyro(const Field& field) {
  return field.mapping([](Keys& keys) {
    GyroParameters gyro;
    const Field mounting = keys["mounting_rotation_rad"];
    gyro.mounting_rotation_rad = mounting.vector<3>(Range::kAnyFinite);
    if (!(gyro.mounting_rotation_rad.norm() < kMaxMountingRotation_rad)) {
      mounting.fail(fmt::format("rotation angle (norm) must be below {} rad, got {}",
                                kMaxMountingRotation_rad, gyro.mounting_rotation_rad.norm()));
    }
    const Field bias = keys["bias_rad_per_s"];
    gyro.bias_rad_per_s = bias.vector<3>(Range::kAnyFinite);
    for (Eigen::Index axis = 0; axis < 3; ++axis) {
      if (!(std::abs(gyro.bias_rad_per_s[axis]) < kMaxGyroBias_rad_per_s)) {
        bias.element(static_cast<std::size_t>(axis))
            .fail(fmt::format("magnitude must be below {} rad/s, got {}", kMaxGyroBias_rad_per_s,
                              gyro.bias_rad_per_s[axis]));
      }
    }
    gyro.noise_std_rad_per_s = keys["noise_std_rad_per_s"].number(kGyroNoise_rad_per_s);
    return gyro;
  });
}

SensorParameters readSensors(const Field& field) {
  return field.mapping([](Keys& keys) {
    SensorParameters sensors;
    sensors.encoder_counts_per_motor_rev = keys["encoder_counts_per_motor_rev"].integer(1, kMaxEncoderCountsPerRev);
    sensors.body_gyro = readGyro(keys["body_gyro"]);
    sensors.head_gyro = readGyro(keys["head_gyro"]);
    return sensors;
  });
}

Eigen::Vector2i readImageSize(const Field& field) {
  const std::vector<Field> items = field.elements("a sequence [width, height]");
  if (items.size() != 2) field.fail(fmt::format("expected 2 numbers [width, height], got {}", items.size()));
  return {items[0].integer(1, kMaxImageSide_px), items[1].integer(1, kMaxImageSide_px)};
}

CameraParameters readCamera(const Field& field) {
  return field.mapping([](Keys& keys) {
    CameraParameters camera;
    camera.image_size_px = readImageSize(keys["image_size_px"]);
    camera.focal_length_px = keys["focal_length_px"].vector<2>(kFocalLength_px);
    // The principal point must lie in the image: a value outside is a slip of units or axes.
    const Field principal = keys["principal_point_px"];
    camera.principal_point_px = principal.vector<2>(Range::kAnyFinite);
    for (Eigen::Index axis = 0; axis < 2; ++axis) {
      const double size_px = camera.image_size_px[axis];
      if (!(camera.principal_point_px[axis] >= 0.0 && camera.principal_point_px[axis] <= size_px)) {
        principal.element(static_cast<std::size_t>(axis))
            .fail(fmt::format("must lie in the image, [0, {}] px, got {}", size_px, camera.principal_point_px[axis]));
      }
    }
    camera.distortion_k1_k2_p1_p2_k3 = keys["distortion_k1_k2_p1_p2_k3"].vector<5>(kDistortion);
    camera.position_m = keys["position_m"].vector<3>(kCameraPosition_m);
    const Field angles = keys["pan_tilt_roll_rad"];
    camera.pan_tilt_roll_rad = angles.vector<3>(kPanRoll_rad);
    if (!(std::abs(camera.pan_tilt_roll_rad[1]) < kMaxTilt_rad)) {
      angles.element(1).fail(fmt::format("tilt must be in (-pi/2, pi/2), got {}", camera.pan_tilt_roll_rad[1]));
    }
    return camera;
  });
}

CameraRigParameters readCameras(const Field& field) {
  return field.mapping([](Keys& keys) {
    CameraRigParameters rig;
    rig.frame_rate_Hz = keys["frame_rate_Hz"].number(kFrameRate_Hz);
    const Field exposure = keys["exposure_s"];
    rig.exposure_s = exposure.number(Range::kPositive);
    if (!(rig.exposure_s <= 1.0 / rig.frame_rate_Hz)) {
      exposure.fail(fmt::format("must be at most one frame period, 1/frame_rate_Hz = {} s, got {}",
                                1.0 / rig.frame_rate_Hz, rig.exposure_s));
    }
    rig.left = readCamera(keys["left"]);
    const Field right = keys["right"];
    rig.right = readCamera(right);
    // Triangulation divides by the baseline: two cameras at one point are no stereo rig.
    if (!((rig.right.position_m - rig.left.position_m).norm() > 0.0)) {
      right.fail("position_m must differ from left.position_m (a stereo rig needs a baseline)");
    }
    return rig;
  });
}

std::vector<Vec3> readMicrophonePositions(const Field& field) {
  const std::vector<Field> items = field.elements("a sequence of 2 or 3 positions [x, y, z]");
  if (items.size() != 2 && items.size() != 3) {
    field.fail(fmt::format("expected 2 or 3 microphones (left, right, optional third), got {}", items.size()));
  }
  std::vector<Vec3> positions_m;
  for (const Field& item : items) positions_m.push_back(item.vector<3>(kMicrophonePosition_m));
  // Eq. (6.1) divides by the spacing; two microphones at one point measure no delay.
  for (std::size_t first = 0; first < positions_m.size(); ++first) {
    for (std::size_t second = first + 1; second < positions_m.size(); ++second) {
      const double spacing_m = (positions_m[first] - positions_m[second]).norm();
      if (!(spacing_m >= kMinMicrophoneSpacing_m)) {
        items[second].fail(fmt::format("must be at least {} m from microphone {}, got {} m",
                                       kMinMicrophoneSpacing_m, first, spacing_m));
      }
    }
  }
  return positions_m;
}

MicrophoneArrayParameters readMicrophones(const Field& field) {
  return field.mapping([&field](Keys& keys) {
    MicrophoneArrayParameters microphones;
    microphones.positions_m = readMicrophonePositions(keys["positions_m"]);
    microphones.sample_rate_Hz = keys["sample_rate_Hz"].number(kSampleRate_Hz);
    const std::optional<Field> speed = keys.optional("speed_of_sound_mps");
    const std::optional<Field> temperature = keys.optional("air_temperature_C");
    if (speed.has_value() == temperature.has_value()) {
      field.fail("give exactly one of speed_of_sound_mps and air_temperature_C");
    }
    if (speed) {
      microphones.speed_of_sound_mps = speed->number(kSpeedOfSound_mps);
    } else {
      microphones.air_temperature_C = temperature->number(kAirTemperature_C);
      microphones.speed_of_sound_mps = speedOfSound_mps(*microphones.air_temperature_C);
    }
    return microphones;
  });
}

RobotParameters readRobotParameters(const Field& root) {
  return root.mapping([](Keys& keys) {
    RobotParameters parameters;
    parameters.sample_time_s = readSampleTime(keys["sample_time_s"]);
    parameters.geometry = readGeometry(keys["geometry"]);
    parameters.motor = readMotor(keys["motor"]);
    parameters.joints = readJoints(keys["joints"]);
    parameters.bearing = readBearing(keys["bearing"]);
    parameters.parts = readParts(keys["parts"]);
    parameters.plant_effects =
        readPlantEffects(keys["plant_effects"], parameters.joints.coulomb_friction_Nm);
    parameters.sensors = readSensors(keys["sensors"]);
    if (const std::optional<Field> cameras = keys.optional("cameras")) parameters.cameras = readCameras(*cameras);
    if (const std::optional<Field> microphones = keys.optional("microphones")) {
      parameters.microphones = readMicrophones(*microphones);
    }
    return parameters;
  });
}

// --- writing ----------------------------------------------------------------------------------

std::string formatInertia(const Mat3& inertia) {
  Eigen::Matrix<double, 6, 1> entries;
  entries << inertia(0, 0), inertia(1, 1), inertia(2, 2), inertia(0, 1), inertia(0, 2),
      inertia(1, 2);
  return formatVector(entries);
}

void appendGyro(std::string& out, std::string_view name, const GyroParameters& gyro) {
  fmt::format_to(std::back_inserter(out),
                 "  {}:\n"
                 "    mounting_rotation_rad: {}\n"
                 "    bias_rad_per_s: {}\n"
                 "    noise_std_rad_per_s: {}\n",
                 name, formatVector(gyro.mounting_rotation_rad), formatVector(gyro.bias_rad_per_s),
                 formatNumber(gyro.noise_std_rad_per_s));
}

// formatParameters, one section of robot/doggy.yaml each, in the file's order.

void appendGeometry(std::string& out, const Geometry& geometry) {
  fmt::format_to(std::back_inserter(out),
                 "geometry:\n"
                 "  base_to_yaw_m: {}\n"
                 "  yaw_to_pitch_forward_m: {}\n"
                 "  yaw_to_pitch_up_m: {}\n"
                 "  pitch_to_roll_x_m: {}\n"
                 "  pitch_to_roll_z_m: {}\n"
                 "  roll_to_head_m: {}\n"
                 "\n",
                 formatNumber(geometry.base_to_yaw_m),
                 formatNumber(geometry.yaw_to_pitch_forward_m),
                 formatNumber(geometry.yaw_to_pitch_up_m), formatNumber(geometry.pitch_to_roll_x_m),
                 formatNumber(geometry.pitch_to_roll_z_m), formatNumber(geometry.roll_to_head_m));
}

void appendMotor(std::string& out, const MotorParameters& motor) {
  fmt::format_to(std::back_inserter(out),
                 "motor:\n"
                 "  supply_voltage_V: {}\n"
                 "  resistance_ohm: {}\n"
                 "  current_limit_A: {}\n"
                 "  back_emf_pwm_s_per_rad: {}\n"
                 "  gear_ratio: {}\n"
                 "  brake_resistance_ohm: {}\n"
                 "\n",
                 formatNumber(motor.supply_voltage_V), formatNumber(motor.resistance_ohm),
                 formatNumber(motor.current_limit_A), formatNumber(motor.back_emf_pwm_s_per_rad),
                 formatNumber(motor.gear_ratio), formatNumber(motor.brake_resistance_ohm));
}

void appendJoints(std::string& out, const JointParameters& joints) {
  fmt::format_to(
      std::back_inserter(out),
      "joints:                               # [yaw, pitch, roll]\n"
      "  motor_inertia_kgm2: {}\n"
      "  belt_stiffness_Nm_per_rad: {}\n"
      "  belt_damping_Nms_per_rad: {}\n"
      "  coulomb_friction_Nm: {}\n"
      "  friction_sigmoid_slope_s_per_rad: {}\n"
      "  lower_limit_rad: {}\n"
      "  upper_limit_rad: {}\n"
      "\n",
      formatVector(joints.motor_inertia_kgm2), formatVector(joints.belt_stiffness_Nm_per_rad),
      formatVector(joints.belt_damping_Nms_per_rad), formatVector(joints.coulomb_friction_Nm),
      formatNumber(joints.friction_sigmoid_slope_s_per_rad), formatVector(joints.lower_limit_rad),
      formatVector(joints.upper_limit_rad));
}

void appendBearing(std::string& out, const BearingParameters& bearing) {
  fmt::format_to(std::back_inserter(out),
                 "bearing:                              # [about JB1, about JB2]\n"
                 "  stiffness_Nm_per_rad: {}\n"
                 "  damping_Nms_per_rad: {}\n"
                 "\n",
                 formatVector(bearing.stiffness_Nm_per_rad),
                 formatVector(bearing.damping_Nms_per_rad));
}

void appendParts(std::string& out, const std::vector<InertialPart>& parts) {
  auto to = std::back_inserter(out);
  fmt::format_to(to, "# inertia_about_com_kgm2 = [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]\n");
  // An empty list must still be written as a list, so reading it back reports the missing parts.
  fmt::format_to(to, "{}", parts.empty() ? "parts: []\n" : "parts:\n");
  for (const InertialPart& part : parts) {
    fmt::format_to(to,
                   "  - name: {}\n"
                   "    frame: {}\n"
                   "    mass_kg: {}\n"
                   "    com_m: {}\n"
                   "    inertia_about_com_kgm2: {}\n",
                   yaml::formatText(part.name),
                   yaml::nameOf(part.frame, kFrameNames, "invalid_frame"),
                   formatNumber(part.mass_kg), formatVector(part.com_m),
                   formatInertia(part.inertia_about_com_kgm2));
  }
}

/// plant_effects, then the sensors section with both gyros.
void appendPlantEffectsAndSensors(std::string& out, const PlantEffectParameters& effects,
                                  const SensorParameters& sensors) {
  fmt::format_to(std::back_inserter(out),
                 "\n"
                 "plant_effects:\n"
                 "  static_friction_Nm: {}\n"
                 "  stribeck_velocity_rad_per_s: {}\n"
                 "\n"
                 "sensors:\n"
                 "  encoder_counts_per_motor_rev: {}\n",
                 formatVector(effects.static_friction_Nm),
                 formatNumber(effects.stribeck_velocity_rad_per_s),
                 sensors.encoder_counts_per_motor_rev);
  appendGyro(out, "body_gyro", sensors.body_gyro);
  appendGyro(out, "head_gyro", sensors.head_gyro);
}

void appendCamera(std::string& out, std::string_view name, const CameraParameters& camera) {
  fmt::format_to(std::back_inserter(out),
                 "  {}:\n"
                 "    image_size_px: [{}, {}]\n"
                 "    focal_length_px: {}\n"
                 "    principal_point_px: {}\n"
                 "    distortion_k1_k2_p1_p2_k3: {}\n"
                 "    position_m: {}\n"
                 "    pan_tilt_roll_rad: {}\n",
                 name, camera.image_size_px[0], camera.image_size_px[1], formatVector(camera.focal_length_px),
                 formatVector(camera.principal_point_px), formatVector(camera.distortion_k1_k2_p1_p2_k3),
                 formatVector(camera.position_m), formatVector(camera.pan_tilt_roll_rad));
}

/// The optional cameras section, last in the file (nothing when the parameters have none).
void appendCameras(std::string& out, const std::optional<CameraRigParameters>& cameras) {
  if (!cameras) return;
  fmt::format_to(std::back_inserter(out),
                 "\n"
                 "cameras:                              # the stereo camera on the yaw body\n"
                 "  frame_rate_Hz: {}\n"
                 "  exposure_s: {}\n",
                 formatNumber(cameras->frame_rate_Hz), formatNumber(cameras->exposure_s));
  appendCamera(out, "left", cameras->left);
  appendCamera(out, "right", cameras->right);
}

/// The optional microphones section, after the cameras (nothing when the parameters have none).
void appendMicrophones(std::string& out, const std::optional<MicrophoneArrayParameters>& microphones) {
  if (!microphones) return;
  auto to = std::back_inserter(out);
  fmt::format_to(to,
                 "\n"
                 "microphones:                          # on the yaw body: left, right[, third]\n"
                 "  sample_rate_Hz: {}\n",
                 formatNumber(microphones->sample_rate_Hz));
  if (microphones->air_temperature_C) {
    fmt::format_to(to, "  air_temperature_C: {}\n", formatNumber(*microphones->air_temperature_C));
  } else {
    fmt::format_to(to, "  speed_of_sound_mps: {}\n", formatNumber(microphones->speed_of_sound_mps));
  }
  fmt::format_to(to, "  positions_m:\n");
  for (const Vec3& position_m : microphones->positions_m) fmt::format_to(to, "    - {}\n", formatVector(position_m));
}

}  // namespace

double speedOfSound_mps(double air_temperature_C) {
  constexpr double kSpeedAtZeroCelsius_mps = 331.3;
  constexpr double kZeroCelsius_K = 273.15;
  return kSpeedAtZeroCelsius_mps * std::sqrt(1.0 + air_temperature_C / kZeroCelsius_K);
}

const MicrophoneArrayParameters& RobotParameters::requireMicrophones(const std::string& source,
                                                                     const std::string& why) const {
  if (!microphones) throw ParameterError(fmt::format("{}: microphones: missing key ({})", source, why));
  return *microphones;
}

const CameraRigParameters& RobotParameters::requireCameras(const std::string& source, const std::string& why) const {
  if (!cameras) throw ParameterError(fmt::format("{}: cameras: missing key ({})", source, why));
  return *cameras;
}

double RobotParameters::encoderResolution_rad() const {
  return 2.0 * std::numbers::pi /
         (static_cast<double>(sensors.encoder_counts_per_motor_rev) * motor.gear_ratio);
}

std::filesystem::path defaultParameterFile() { return DOGGY_DEFAULT_PARAMETER_FILE; }

RobotParameters loadParameters(const std::filesystem::path& file) {
  const std::string text =
      yaml::rethrowAs<ParameterError>([&file] { return yaml::readFile(file, kFileKind); });
  return parseParameters(text, file.string());
}

RobotParameters parseParameters(const std::string& yaml_text, const std::string& source_name) {
  return yaml::rethrowAs<ParameterError>([&] {
    return yaml::readDocument(yaml_text, source_name, kFileKind, readRobotParameters);
  });
}

std::string formatParameters(const RobotParameters& parameters) {
  std::string out;
  fmt::format_to(std::back_inserter(out),
                 "# Doggy robot parameters in the layout of robot/doggy.yaml (SI units, link side).\n"
                 "# Numbers carry 17 significant digits so reading this file back is exact.\n"
                 "\n"
                 "sample_time_s: {}\n"
                 "\n",
                 formatNumber(parameters.sample_time_s));
  appendGeometry(out, parameters.geometry);
  appendMotor(out, parameters.motor);
  appendJoints(out, parameters.joints);
  appendBearing(out, parameters.bearing);
  appendParts(out, parameters.parts);
  appendPlantEffectsAndSensors(out, parameters.plant_effects, parameters.sensors);
  appendCameras(out, parameters.cameras);
  appendMicrophones(out, parameters.microphones);
  return out;
}

}  // namespace doggy::robot
