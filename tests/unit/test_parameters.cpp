// Tests of the parameter file reader and writer (robot/src/parameters.cpp).
//
// Every broken file is made from the shipped robot/doggy.yaml by one edit, so each test shows
// exactly which mistake it is about and the tests follow the file when it changes.

#include "doggy/robot/parameters.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <fstream>
#include <functional>
#include <numbers>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <unistd.h>

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

namespace doggy::robot {
namespace {

const std::string kSourceName = "mutated.yaml";

std::filesystem::path shippedFile() {
  return std::filesystem::path(DOGGY_SOURCE_DIR) / "robot" / "doggy.yaml";
}

std::string readText(const std::filesystem::path& file) {
  std::ifstream stream(file);
  std::ostringstream text;
  text << stream.rdbuf();
  return text.str();
}

std::string shippedText() { return readText(shippedFile()); }

/// The shipped file after `edit` was applied to its YAML tree (comments are lost, values kept).
std::string editedText(const std::function<void(YAML::Node&)>& edit) {
  YAML::Node root = YAML::Load(shippedText());
  edit(root);
  YAML::Emitter emitter;
  emitter << root;
  return emitter.c_str();
}

/// The shipped file with the first occurrence of `from` replaced by `to`.
std::string replacedText(const std::string& from, const std::string& to) {
  std::string text = shippedText();
  const std::size_t position = text.find(from);
  EXPECT_NE(position, std::string::npos) << "doggy.yaml no longer contains '" << from << "'";
  if (position != std::string::npos) text.replace(position, from.size(), to);
  return text;
}

/// The message of the ParameterError that parsing `text` throws; fails the test otherwise.
std::string errorMessageOf(const std::string& text) {
  try {
    parseParameters(text, kSourceName);
  } catch (const ParameterError& error) {
    return error.what();
  } catch (const std::exception& error) {
    ADD_FAILURE() << "expected ParameterError, got another exception: " << error.what();
    return {};
  }
  ADD_FAILURE() << "expected ParameterError, but the text was accepted";
  return {};
}

/// The message must read "<file>: <key path>: <problem…>" on one line.
void expectError(const std::string& message, const std::string& key_path,
                 const std::string& problem) {
  const std::string prefix = kSourceName + ": " + key_path + ": ";
  EXPECT_EQ(message.rfind(prefix, 0), 0u)
      << "message: " << message << "\nexpected prefix: " << prefix;
  EXPECT_NE(message.find(problem), std::string::npos)
      << "message: " << message << "\nexpected to contain: " << problem;
  EXPECT_EQ(message.find('\n'), std::string::npos) << "message is not one line: " << message;
}

void expectRejected(const std::function<void(YAML::Node&)>& edit, const std::string& key_path,
                    const std::string& problem) {
  expectError(errorMessageOf(editedText(edit)), key_path, problem);
}

/// A file in the temporary directory, unique per test and process (ctest runs tests in parallel).
std::filesystem::path temporaryFile(const std::string& name) {
  const auto* test = ::testing::UnitTest::GetInstance()->current_test_info();
  return std::filesystem::temp_directory_path() /
         (std::string("doggy_") + test->name() + "_" + std::to_string(::getpid()) + "_" + name);
}

void writeText(const std::filesystem::path& file, const std::string& text) {
  std::ofstream stream(file, std::ios::binary);
  stream << text;
}

void expectIdentical(const RobotParameters& expected, const RobotParameters& actual) {
  EXPECT_EQ(expected.sample_time_s, actual.sample_time_s);

  EXPECT_EQ(expected.geometry.base_to_yaw_m, actual.geometry.base_to_yaw_m);
  EXPECT_EQ(expected.geometry.yaw_to_pitch_forward_m, actual.geometry.yaw_to_pitch_forward_m);
  EXPECT_EQ(expected.geometry.yaw_to_pitch_up_m, actual.geometry.yaw_to_pitch_up_m);
  EXPECT_EQ(expected.geometry.pitch_to_roll_x_m, actual.geometry.pitch_to_roll_x_m);
  EXPECT_EQ(expected.geometry.pitch_to_roll_z_m, actual.geometry.pitch_to_roll_z_m);
  EXPECT_EQ(expected.geometry.roll_to_head_m, actual.geometry.roll_to_head_m);

  EXPECT_EQ(expected.motor.supply_voltage_V, actual.motor.supply_voltage_V);
  EXPECT_EQ(expected.motor.resistance_ohm, actual.motor.resistance_ohm);
  EXPECT_EQ(expected.motor.current_limit_A, actual.motor.current_limit_A);
  EXPECT_EQ(expected.motor.back_emf_pwm_s_per_rad, actual.motor.back_emf_pwm_s_per_rad);
  EXPECT_EQ(expected.motor.gear_ratio, actual.motor.gear_ratio);
  EXPECT_EQ(expected.motor.brake_resistance_ohm, actual.motor.brake_resistance_ohm);

  EXPECT_EQ(expected.joints.motor_inertia_kgm2, actual.joints.motor_inertia_kgm2);
  EXPECT_EQ(expected.joints.belt_stiffness_Nm_per_rad, actual.joints.belt_stiffness_Nm_per_rad);
  EXPECT_EQ(expected.joints.belt_damping_Nms_per_rad, actual.joints.belt_damping_Nms_per_rad);
  EXPECT_EQ(expected.joints.coulomb_friction_Nm, actual.joints.coulomb_friction_Nm);
  EXPECT_EQ(expected.joints.friction_sigmoid_slope_s_per_rad,
            actual.joints.friction_sigmoid_slope_s_per_rad);
  EXPECT_EQ(expected.joints.lower_limit_rad, actual.joints.lower_limit_rad);
  EXPECT_EQ(expected.joints.upper_limit_rad, actual.joints.upper_limit_rad);

  EXPECT_EQ(expected.bearing.stiffness_Nm_per_rad, actual.bearing.stiffness_Nm_per_rad);
  EXPECT_EQ(expected.bearing.damping_Nms_per_rad, actual.bearing.damping_Nms_per_rad);

  ASSERT_EQ(expected.parts.size(), actual.parts.size());
  for (std::size_t index = 0; index < expected.parts.size(); ++index) {
    SCOPED_TRACE("parts[" + std::to_string(index) + "]");
    EXPECT_EQ(expected.parts[index].name, actual.parts[index].name);
    EXPECT_EQ(expected.parts[index].frame, actual.parts[index].frame);
    EXPECT_EQ(expected.parts[index].mass_kg, actual.parts[index].mass_kg);
    EXPECT_EQ(expected.parts[index].com_m, actual.parts[index].com_m);
    EXPECT_EQ(expected.parts[index].inertia_about_com_kgm2,
              actual.parts[index].inertia_about_com_kgm2);
  }

  EXPECT_EQ(expected.plant_effects.static_friction_Nm, actual.plant_effects.static_friction_Nm);
  EXPECT_EQ(expected.plant_effects.stribeck_velocity_rad_per_s,
            actual.plant_effects.stribeck_velocity_rad_per_s);

  EXPECT_EQ(expected.sensors.encoder_counts_per_motor_rev,
            actual.sensors.encoder_counts_per_motor_rev);
  for (const auto& [expected_gyro, actual_gyro] :
       {std::pair{&expected.sensors.body_gyro, &actual.sensors.body_gyro},
        std::pair{&expected.sensors.head_gyro, &actual.sensors.head_gyro}}) {
    EXPECT_EQ(expected_gyro->mounting_rotation_rad, actual_gyro->mounting_rotation_rad);
    EXPECT_EQ(expected_gyro->bias_rad_per_s, actual_gyro->bias_rad_per_s);
    EXPECT_EQ(expected_gyro->noise_std_rad_per_s, actual_gyro->noise_std_rad_per_s);
  }

  ASSERT_EQ(expected.microphones.has_value(), actual.microphones.has_value());
  if (expected.microphones) {
    EXPECT_EQ(expected.microphones->positions_m, actual.microphones->positions_m);
    EXPECT_EQ(expected.microphones->sample_rate_Hz, actual.microphones->sample_rate_Hz);
    EXPECT_EQ(expected.microphones->speed_of_sound_mps, actual.microphones->speed_of_sound_mps);
    EXPECT_EQ(expected.microphones->air_temperature_C, actual.microphones->air_temperature_C);
  }

  ASSERT_EQ(expected.cameras.has_value(), actual.cameras.has_value());
  if (!expected.cameras) return;
  EXPECT_EQ(expected.cameras->frame_rate_Hz, actual.cameras->frame_rate_Hz);
  EXPECT_EQ(expected.cameras->exposure_s, actual.cameras->exposure_s);
  for (const auto& [expected_camera, actual_camera] :
       {std::pair{&expected.cameras->left, &actual.cameras->left}, std::pair{&expected.cameras->right, &actual.cameras->right}}) {
    EXPECT_EQ(expected_camera->image_size_px, actual_camera->image_size_px);
    EXPECT_EQ(expected_camera->focal_length_px, actual_camera->focal_length_px);
    EXPECT_EQ(expected_camera->principal_point_px, actual_camera->principal_point_px);
    EXPECT_EQ(expected_camera->distortion_k1_k2_p1_p2_k3, actual_camera->distortion_k1_k2_p1_p2_k3);
    EXPECT_EQ(expected_camera->position_m, actual_camera->position_m);
    EXPECT_EQ(expected_camera->pan_tilt_roll_rad, actual_camera->pan_tilt_roll_rad);
  }
}

// --- the shipped file ---------------------------------------------------------------------------

TEST(ShippedParameters, DefaultFileIsTheOneInTheSourceTree) {
  EXPECT_TRUE(std::filesystem::equivalent(defaultParameterFile(), shippedFile()));
}

TEST(ShippedParameters, LoadsWithTheDocumentedValues) {
  const RobotParameters parameters = loadParameters(defaultParameterFile());

  EXPECT_EQ(parameters.sample_time_s, 0.004);
  EXPECT_EQ(parameters.geometry.roll_to_head_m, 1.010069);
  EXPECT_EQ(parameters.motor.supply_voltage_V, 32.0);
  EXPECT_NEAR(parameters.motor.gear_ratio, 75.0 / 14.0 * 110.0 / 14.0, 1e-12);
  EXPECT_EQ(parameters.joints.belt_stiffness_Nm_per_rad, Vec3(200.0, 230.0, 230.0));
  EXPECT_EQ(parameters.bearing.stiffness_Nm_per_rad, Vec2(8000.0, 8000.0));
  EXPECT_EQ(parameters.sensors.encoder_counts_per_motor_rev, 2000);
  EXPECT_EQ(parameters.sensors.head_gyro.bias_rad_per_s, Vec3(-0.005, 0.007, 0.002));

  ASSERT_EQ(parameters.parts.size(), 4u);
  EXPECT_EQ(parameters.parts[0].name, "yaw_body");
  EXPECT_EQ(parameters.parts[0].frame, BodyFrame::kYaw);
  EXPECT_EQ(parameters.parts[1].frame, BodyFrame::kPitch);
  EXPECT_EQ(parameters.parts[3].name, "head");
  EXPECT_EQ(parameters.parts[3].frame, BodyFrame::kRoll);
  EXPECT_EQ(parameters.parts[1].mass_kg, 1.2);
  const Mat3& rod_inertia = parameters.parts[2].inertia_about_com_kgm2;
  EXPECT_EQ(rod_inertia(0, 0), 0.010202394);
  EXPECT_EQ(rod_inertia(1, 1), 0.0);
  EXPECT_EQ(rod_inertia, rod_inertia.transpose());

  // Derived constants quoted in docs/parameters.md.
  EXPECT_NEAR(parameters.k_pwm(), 3.990, 5e-4);
  EXPECT_NEAR(parameters.k_mi(), 20.38, 5e-3);
  EXPECT_NEAR(parameters.torqueLimit_Nm(), 25.5, 0.05);
  EXPECT_DOUBLE_EQ(parameters.maxPower_W(), 800.0);
  EXPECT_NEAR(parameters.encoderResolution_rad(), 7.46e-5, 5e-8);
}

TEST(ShippedParameters, EncoderResolutionIsOneCountOnTheLinkSide) {
  RobotParameters parameters;
  parameters.sensors.encoder_counts_per_motor_rev = 4;
  parameters.motor.gear_ratio = 2.0;
  EXPECT_DOUBLE_EQ(parameters.encoderResolution_rad(), 2.0 * std::numbers::pi / 8.0);
}

// --- writing ------------------------------------------------------------------------------------

TEST(FormatParameters, RoundTripOfTheShippedFileIsExact) {
  const RobotParameters shipped = loadParameters(defaultParameterFile());
  const std::string text = formatParameters(shipped);
  const RobotParameters reread = parseParameters(text, "formatted.yaml");
  expectIdentical(shipped, reread);
  EXPECT_EQ(formatParameters(reread), text);
  EXPECT_NE(text.find("frame: pitch"), std::string::npos);
}

TEST(FormatParameters, RoundTripKeepsEveryBitAndAwkwardNames) {
  RobotParameters parameters = loadParameters(defaultParameterFile());
  // Values whose shortest decimal form is long, and extremes of the plausible ranges.
  parameters.sample_time_s = 0.1 / 3.0;
  parameters.motor.gear_ratio = std::nextafter(42.0, 43.0);
  parameters.geometry.base_to_yaw_m = 1e-300;
  parameters.joints.belt_stiffness_Nm_per_rad = Vec3(0.1 + 0.2, std::nextafter(1e6, 0.0), 5e-324);
  parameters.joints.lower_limit_rad[0] = -std::nextafter(2.0, 0.0);
  parameters.parts[0].com_m = Vec3(-0.0, 1.0 / 7.0, -2.0 / 3.0);
  parameters.parts[0].name = "null";
  parameters.parts[1].name = "arm: left # spare";
  parameters.parts[2].name = "'quoted' \"twice\"";
  parameters.parts[3].name = "42";
  parameters.parts[3].frame = BodyFrame::kPitch;

  const RobotParameters reread = parseParameters(formatParameters(parameters), "formatted.yaml");
  expectIdentical(parameters, reread);
  EXPECT_TRUE(std::signbit(reread.parts[0].com_m[0]));
}

TEST(FormatParameters, WrittenFileLoadsFromDisk) {
  const RobotParameters shipped = loadParameters(defaultParameterFile());
  const std::filesystem::path file = temporaryFile("written.yaml");
  writeText(file, formatParameters(shipped));
  expectIdentical(shipped, loadParameters(file));
  std::filesystem::remove(file);
}

// --- the optional cameras section ---------------------------------------------------------------

TEST(CameraParameters, ShippedRigLoadsWithTheDocumentedValues) {
  const RobotParameters parameters = loadParameters(defaultParameterFile());
  ASSERT_TRUE(parameters.cameras.has_value());
  const CameraRigParameters& rig = *parameters.cameras;
  EXPECT_EQ(rig.frame_rate_Hz, 50.0);  // thesis §2.5
  EXPECT_EQ(rig.exposure_s, 0.004);
  EXPECT_EQ(rig.left.image_size_px, Eigen::Vector2i(640, 480));
  EXPECT_EQ(rig.left.focal_length_px, Vec2(492.0, 491.2));
  EXPECT_NEAR((rig.left.position_m - rig.right.position_m).norm(), 0.25, 1e-12);  // the baseline
  // 66.1° horizontal field of view: 2 atan(w / 2 f).
  EXPECT_NEAR(2.0 * std::atan(320.0 / rig.left.focal_length_px[0]) * 180.0 / std::numbers::pi, 66.08, 0.01);
  EXPECT_EQ(&parameters.requireCameras("x.yaml", "needed"), &*parameters.cameras);
}

// Parameter files without the section (older calibrations) still load, and write back without
// it; a command that needs the cameras gets one line naming the file and the key.
TEST(CameraParameters, SectionIsOptionalAndRoundTripsWhenAbsent) {
  const std::string text = editedText([](YAML::Node& root) { root.remove("cameras"); });
  const RobotParameters parameters = parseParameters(text, kSourceName);
  EXPECT_FALSE(parameters.cameras.has_value());
  const std::string written = formatParameters(parameters);
  EXPECT_EQ(written.find("cameras"), std::string::npos);
  expectIdentical(parameters, parseParameters(written, "formatted.yaml"));
  try {
    parameters.requireCameras("old.yaml", "doggy calibrate-cameras needs the camera rig");
    ADD_FAILURE() << "requireCameras accepted parameters without cameras";
  } catch (const ParameterError& error) {
    EXPECT_STREQ(error.what(), "old.yaml: cameras: missing key (doggy calibrate-cameras needs the camera rig)");
  }
}

TEST(CameraParameters, RoundTripKeepsEveryBit) {
  RobotParameters parameters = loadParameters(defaultParameterFile());
  parameters.cameras->right.pan_tilt_roll_rad = Vec3(std::nextafter(0.1, 1.0), -1.0 / 3.0, 2.0 / 7.0);
  parameters.cameras->left.focal_length_px[1] = 0.1 + 0.2;
  parameters.cameras->exposure_s = 1.0 / 300.0;
  expectIdentical(parameters, parseParameters(formatParameters(parameters), "formatted.yaml"));
}

TEST(CameraParameters, BadValuesAreRefusedNamingTheKey) {
  expectRejected([](YAML::Node& root) { root["cameras"].remove("exposure_s"); }, "cameras.exposure_s", "missing key");
  expectRejected([](YAML::Node& root) { root["cameras"]["left"]["shutter_s"] = 0.1; }, "cameras.left.shutter_s",
                 "unknown key");
  expectRejected([](YAML::Node& root) { root["cameras"]["exposure_s"] = 0.05; }, "cameras.exposure_s",
                 "must be at most one frame period");
  expectRejected([](YAML::Node& root) { root["cameras"]["frame_rate_Hz"] = 0; }, "cameras.frame_rate_Hz",
                 "must be positive");
  expectRejected([](YAML::Node& root) { root["cameras"]["frame_rate_Hz"] = 1e5; }, "cameras.frame_rate_Hz",
                 "must be in (0, 10000]");
  expectRejected([](YAML::Node& root) { root["cameras"]["right"]["focal_length_px"][0] = -490; },
                 "cameras.right.focal_length_px[0]", "must be positive");
  expectRejected([](YAML::Node& root) { root["cameras"]["right"]["focal_length_px"][1] = 1e6; },
                 "cameras.right.focal_length_px[1]", "must be in (0, 100000]");
  expectRejected([](YAML::Node& root) { root["cameras"]["left"]["principal_point_px"][1] = 500; },
                 "cameras.left.principal_point_px[1]", "must lie in the image, [0, 480] px, got 500");
  expectRejected([](YAML::Node& root) { root["cameras"]["left"]["image_size_px"][0] = 640.5; },
                 "cameras.left.image_size_px[0]", "expected an integer");
  expectRejected([](YAML::Node& root) { root["cameras"]["left"]["image_size_px"].push_back(3); },
                 "cameras.left.image_size_px", "expected 2 numbers");
  expectRejected([](YAML::Node& root) { root["cameras"]["left"]["distortion_k1_k2_p1_p2_k3"].push_back(0.0); },
                 "cameras.left.distortion_k1_k2_p1_p2_k3", "6");
  expectRejected([](YAML::Node& root) { root["cameras"]["left"]["position_m"][2] = 180; },  // mm for m
                 "cameras.left.position_m[2]", "must be in [-5, 5]");
  expectRejected([](YAML::Node& root) { root["cameras"]["left"]["pan_tilt_roll_rad"][1] = 25; },  // degrees
                 "cameras.left.pan_tilt_roll_rad[1]", "must be in [-3.14");
  expectRejected([](YAML::Node& root) { root["cameras"]["left"]["pan_tilt_roll_rad"][1] = 1.6; },
                 "cameras.left.pan_tilt_roll_rad[1]", "tilt must be in (-pi/2, pi/2)");
  expectRejected([](YAML::Node& root) { root["cameras"]["right"]["position_m"] = root["cameras"]["left"]["position_m"]; },
                 "cameras.right", "must differ from left.position_m");
}

// --- one test per kind of broken file -----------------------------------------------------------

TEST(ParameterErrors, MissingKey) {
  expectRejected([](YAML::Node& root) { root["joints"].remove("belt_stiffness_Nm_per_rad"); },
                 "joints.belt_stiffness_Nm_per_rad", "missing key");
  expectRejected(
      [](YAML::Node& root) { root["sensors"]["head_gyro"].remove("noise_std_rad_per_s"); },
      "sensors.head_gyro.noise_std_rad_per_s", "missing key");
  expectRejected([](YAML::Node& root) { root.remove("plant_effects"); }, "plant_effects",
                 "missing key");
}

TEST(ParameterErrors, UnknownKey) {
  expectRejected([](YAML::Node& root) { root["sample_time"] = 0.004; }, "sample_time",
                 "unknown key");
  expectRejected([](YAML::Node& root) { root["parts"][1]["mass_kgg"] = 1.2; }, "parts[1].mass_kgg",
                 "unknown key");
  expectRejected([](YAML::Node& root) { root["sensors"]["body_gyro"]["drift"] = 0.0; },
                 "sensors.body_gyro.drift", "unknown key");
}

TEST(ParameterErrors, MisspeltKeyIsReportedAsMissing) {
  const std::string message =
      errorMessageOf(replacedText("  resistance_ohm: 1.28", "  resistence_ohm: 1.28"));
  expectError(message, "motor.resistance_ohm", "missing key");
}

TEST(ParameterErrors, DuplicateKey) {
  expectError(
      errorMessageOf(replacedText("  gear_ratio:", "  current_limit_A: 5.0\n  gear_ratio:")),
      "motor.current_limit_A", "duplicate key");
}

TEST(ParameterErrors, WrongVectorLength) {
  expectRejected([](YAML::Node& root) { root["joints"]["motor_inertia_kgm2"].push_back(0.25); },
                 "joints.motor_inertia_kgm2", "expected a sequence of 3 numbers, got 4");
  expectRejected([](YAML::Node& root) { root["bearing"]["damping_Nms_per_rad"].push_back(8.0); },
                 "bearing.damping_Nms_per_rad", "expected a sequence of 2 numbers, got 3");
  expectRejected(
      [](YAML::Node& root) {
        root["parts"][2]["inertia_about_com_kgm2"] = std::vector<double>{0.01, 0.0, 0.01};
      },
      "parts[2].inertia_about_com_kgm2", "expected a sequence of 6 numbers, got 3");
  expectRejected([](YAML::Node& root) { root["parts"][0]["com_m"] = "0.15"; }, "parts[0].com_m",
                 "expected a sequence of 3 numbers, got '0.15'");
}

TEST(ParameterErrors, StringInsteadOfNumber) {
  expectRejected([](YAML::Node& root) { root["motor"]["supply_voltage_V"] = "high"; },
                 "motor.supply_voltage_V", "expected a number, got 'high'");
  expectRejected([](YAML::Node& root) { root["joints"]["coulomb_friction_Nm"][2] = "1.0 Nm"; },
                 "joints.coulomb_friction_Nm[2]", "expected a number");
  // Quoted, a number is a string in YAML.
  expectError(errorMessageOf(replacedText("supply_voltage_V: 32.0", "supply_voltage_V: \"32.0\"")),
              "motor.supply_voltage_V", "expected a number, got the string \"32.0\"");
}

TEST(ParameterErrors, NonFiniteValue) {
  expectError(errorMessageOf(replacedText("resistance_ohm: 1.28", "resistance_ohm: .nan")),
              "motor.resistance_ohm", "must be finite, got .nan");
  expectError(errorMessageOf(replacedText("roll_to_head_m: 1.010069", "roll_to_head_m: .inf")),
              "geometry.roll_to_head_m", "must be finite");
  expectError(errorMessageOf(
                  replacedText("lower_limit_rad: [-2.6179938779914944", "lower_limit_rad: [-.inf")),
              "joints.lower_limit_rad[0]", "must be finite");
  expectError(errorMessageOf(replacedText("mass_kg: 6.0", "mass_kg: 1e400")), "parts[0].mass_kg",
              "must be finite");
}

TEST(ParameterErrors, NegativeMass) {
  // The example of the header and the brief, verbatim.
  EXPECT_EQ(errorMessageOf(editedText([](YAML::Node& root) { root["parts"][1]["mass_kg"] = -1; })),
            "mutated.yaml: parts[1].mass_kg: must be positive, got -1");
  expectRejected([](YAML::Node& root) { root["parts"][3]["mass_kg"] = 0; }, "parts[3].mass_kg",
                 "must be positive, got 0");
}

TEST(ParameterErrors, NegativeInertiaDiagonal) {
  expectRejected([](YAML::Node& root) { root["parts"][0]["inertia_about_com_kgm2"][1] = -0.2; },
                 "parts[0].inertia_about_com_kgm2[1]",
                 "Iyy must be non-negative (negative inertia)");
}

TEST(ParameterErrors, InertiaTriangleInequalityViolated) {
  expectRejected(
      [](YAML::Node& root) {
        root["parts"][0]["inertia_about_com_kgm2"] =
            std::vector<double>{0.10, 0.10, 0.25, 0.0, 0.0, 0.0};
      },
      "parts[0].inertia_about_com_kgm2", "triangle inequality Ixx + Iyy >= Izz");
}

TEST(ParameterErrors, InertiaNotPositiveSemidefinite) {
  // The diagonal is fine; the off-diagonal Ixy makes one principal moment negative.
  expectRejected(
      [](YAML::Node& root) {
        root["parts"][1]["inertia_about_com_kgm2"] =
            std::vector<double>{1.0, 1.0, 1.0, 1.5, 0.0, 0.0};
      },
      "parts[1].inertia_about_com_kgm2", "positive semidefinite");
}

TEST(ParameterErrors, InertiaPrincipalMomentsViolateTriangleInequality) {
  // Principal moments 0.1, 0.1, 1.0 turned by 45° about x: the diagonal alone looks plausible.
  expectRejected(
      [](YAML::Node& root) {
        root["parts"][1]["inertia_about_com_kgm2"] =
            std::vector<double>{0.1, 0.55, 0.55, 0.0, 0.0, 0.45};
      },
      "parts[1].inertia_about_com_kgm2", "principal moments");
}

TEST(ParameterErrors, LowerLimitNotBelowUpperLimit) {
  expectRejected(
      [](YAML::Node& root) {
        root["joints"]["lower_limit_rad"][1] = root["joints"]["upper_limit_rad"][1];
      },
      "joints.lower_limit_rad[1]", "must be below upper_limit_rad[1]");
  expectRejected([](YAML::Node& root) { root["joints"]["lower_limit_rad"][2] = 3.0; },
                 "joints.lower_limit_rad[2]", "must be below upper_limit_rad[2]");
}

TEST(ParameterErrors, BadFrameName) {
  expectRejected([](YAML::Node& root) { root["parts"][2]["frame"] = "pich"; }, "parts[2].frame",
                 "must be one of yaw, pitch, roll, got 'pich'");
}

/// A syntax error reads "<file>: line <n>, column <m>: invalid YAML: <what the parser says>".
void expectSyntaxError(const std::string& text, const std::string& line_and_column_prefix) {
  const std::string message = errorMessageOf(text);
  EXPECT_EQ(message.rfind(kSourceName + ": " + line_and_column_prefix, 0), 0u) << message;
  EXPECT_NE(message.find(": invalid YAML: "), std::string::npos) << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
}

TEST(ParameterErrors, YamlSyntaxError) {
  const std::string text = replacedText("  gear_ratio: 42.091836734693878", "  gear_ratio: 42: 0");
  const auto gear_ratio_line =
      1 + std::count(text.begin(),
                     text.begin() + static_cast<std::ptrdiff_t>(text.find("gear_ratio")), '\n');
  expectSyntaxError(text, "line " + std::to_string(gear_ratio_line) + ", column ");
  // An unclosed bracket is only noticed further down; the message still names a line.
  expectSyntaxError(replacedText("com_m: [0.0, 0.0, 0.15]", "com_m: [0.0, 0.0, 0.15"), "line ");
}

TEST(ParameterErrors, MissingFile) {
  const std::filesystem::path file = temporaryFile("does-not-exist.yaml");
  try {
    loadParameters(file);
    ADD_FAILURE() << "a missing file was accepted";
  } catch (const ParameterError& error) {
    EXPECT_EQ(std::string(error.what()), file.string() + ": cannot open parameter file");
  }
  EXPECT_THROW(loadParameters(std::filesystem::temp_directory_path()), ParameterError);
}

TEST(ParameterErrors, FileNameIsTheOneThePassedPath) {
  const std::filesystem::path file = temporaryFile("broken.yaml");
  writeText(file, replacedText("  mass_kg: 1.2", "  mass_kg: -1"));
  try {
    loadParameters(file);
    ADD_FAILURE() << "a negative mass was accepted";
  } catch (const ParameterError& error) {
    EXPECT_EQ(std::string(error.what()),
              file.string() + ": parts[1].mass_kg: must be positive, got -1");
  }
  std::filesystem::remove(file);
}

// --- the remaining range checks -----------------------------------------------------------------

// Issue 15 §4: masses of 1e308 kg were accepted; every physical quantity has a plausible range
// (docs/parameters.md, "Accepted ranges").
TEST(ParameterErrors, ImplausibleValuesAreRefused) {
  expectRejected([](YAML::Node& root) { root["parts"][0]["mass_kg"] = 1e308; }, "parts[0].mass_kg",
                 "must be in (0, 100], got 1e+308");
  expectRejected([](YAML::Node& root) { root["geometry"]["roll_to_head_m"] = 1010.069; }, "geometry.roll_to_head_m",
                 "must be in (0, 5], got 1010.069");  // mm for m
  expectRejected([](YAML::Node& root) { root["joints"]["upper_limit_rad"][0] = 150; }, "joints.upper_limit_rad[0]",
                 "must be in [-6.283185307179586, 6.283185307179586], got 150");  // degrees for radians
  expectRejected([](YAML::Node& root) { root["sensors"]["encoder_counts_per_motor_rev"] = 100000000; },
                 "sensors.encoder_counts_per_motor_rev", "must be an integer in [1, 10000000], got 100000000");
  expectRejected([](YAML::Node& root) { root["bearing"]["stiffness_Nm_per_rad"][1] = 1e9; },
                 "bearing.stiffness_Nm_per_rad[1]", "must be in (0, 100000000], got 1000000000");
}

TEST(ParameterErrors, OtherRanges) {
  expectRejected([](YAML::Node& root) { root["sample_time_s"] = 0.2; }, "sample_time_s",
                 "must be at most 0.1");
  expectRejected([](YAML::Node& root) { root["sample_time_s"] = 0; }, "sample_time_s",
                 "must be positive");
  expectRejected([](YAML::Node& root) { root["geometry"]["yaw_to_pitch_up_m"] = -0.2334; },
                 "geometry.yaw_to_pitch_up_m", "must be positive");
  expectRejected([](YAML::Node& root) { root["joints"]["belt_stiffness_Nm_per_rad"][0] = 0; },
                 "joints.belt_stiffness_Nm_per_rad[0]", "must be positive");
  expectRejected([](YAML::Node& root) { root["joints"]["belt_damping_Nms_per_rad"][1] = -1.2; },
                 "joints.belt_damping_Nms_per_rad[1]", "must be non-negative");
  expectRejected([](YAML::Node& root) { root["bearing"]["damping_Nms_per_rad"][0] = -8; },
                 "bearing.damping_Nms_per_rad[0]", "must be non-negative");
  expectRejected([](YAML::Node& root) { root["plant_effects"]["static_friction_Nm"][0] = 1.0; },
                 "plant_effects.static_friction_Nm[0]",
                 "must be at least joints.coulomb_friction_Nm[0]");
  expectRejected([](YAML::Node& root) { root["plant_effects"]["stribeck_velocity_rad_per_s"] = 0; },
                 "plant_effects.stribeck_velocity_rad_per_s", "must be positive");
  expectRejected(
      [](YAML::Node& root) { root["sensors"]["body_gyro"]["noise_std_rad_per_s"] = -0.1; },
      "sensors.body_gyro.noise_std_rad_per_s", "must be non-negative");
  expectRejected([](YAML::Node& root) { root["sensors"]["head_gyro"]["bias_rad_per_s"][1] = -1.5; },
                 "sensors.head_gyro.bias_rad_per_s[1]", "magnitude must be below 1");
  expectRejected(
      [](YAML::Node& root) {
        root["sensors"]["body_gyro"]["mounting_rotation_rad"] = std::vector<double>{0.3, 0.3, 0.3};
      },
      "sensors.body_gyro.mounting_rotation_rad", "must be below 0.5");
}

TEST(ParameterErrors, EncoderCountsMustBeAPositiveInteger) {
  expectRejected([](YAML::Node& root) { root["sensors"]["encoder_counts_per_motor_rev"] = 0; },
                 "sensors.encoder_counts_per_motor_rev", "at least 1");
  expectRejected([](YAML::Node& root) { root["sensors"]["encoder_counts_per_motor_rev"] = 2000.5; },
                 "sensors.encoder_counts_per_motor_rev", "expected an integer");
}

TEST(ParameterErrors, PartsMustBeNamedUniquely) {
  expectRejected([](YAML::Node& root) { root["parts"] = YAML::Load("[]"); }, "parts",
                 "at least one part");
  expectRejected([](YAML::Node& root) { root["parts"][3]["name"] = "yaw_body"; }, "parts[3].name",
                 "duplicate part name 'yaw_body' (also parts[0].name)");
  expectRejected([](YAML::Node& root) { root["parts"][1]["name"] = ""; }, "parts[1].name",
                 "must not be empty");
}

TEST(ParameterErrors, DocumentMustBeOneMapping) {
  EXPECT_EQ(errorMessageOf(""), kSourceName + ": empty parameter file");
  EXPECT_EQ(errorMessageOf("[1, 2]"), kSourceName + ": expected a mapping of keys, got a sequence");
  EXPECT_NE(errorMessageOf(shippedText() + "---\nsample_time_s: 0.004\n").find("got 2"),
            std::string::npos);
  expectRejected([](YAML::Node& root) { root["geometry"] = YAML::Node(YAML::NodeType::Null); },
                 "geometry", "expected a mapping of keys, got an empty value");
}

TEST(ParameterErrors, LineBreaksInTheFileDoNotBreakTheMessage) {
  expectRejected([](YAML::Node& root) { root["parts"][2]["frame"] = "roll\nyaw"; },
                 "parts[2].frame", "must be one of");
}

// Whatever is cut from the file, the reader answers with a one-line ParameterError (or, for a cut
// that happens to leave a valid file, with parameters), never with another exception.
TEST(ParameterErrors, EveryTruncationAndLineDeletionIsHandled) {
  const std::string text = shippedText();
  std::vector<std::string> lines;
  std::istringstream stream(text);
  for (std::string line; std::getline(stream, line);) lines.push_back(line);

  // True when the text is rejected; a rejection must still be one line naming the file.
  const auto isRejectedOnOneLine = [](const std::string& broken) {
    try {
      parseParameters(broken, kSourceName);
      return false;
    } catch (const ParameterError& error) {
      const std::string message = error.what();
      EXPECT_EQ(message.rfind(kSourceName + ": ", 0), 0u) << message;
      EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    } catch (...) {
      ADD_FAILURE() << "an exception other than ParameterError escaped for:\n" << broken;
    }
    return true;
  };

  for (std::size_t cut = 0; cut < text.size(); cut += 3) {
    isRejectedOnOneLine(text.substr(0, cut));
  }

  // Every key is required, so losing any line that holds one must be rejected.
  for (std::size_t removed = 0; removed < lines.size(); ++removed) {
    const std::string& line = lines[removed];
    const std::size_t first_character = line.find_first_not_of(' ');
    if (first_character == std::string::npos || line[first_character] == '#') continue;
    std::string without_line;
    for (std::size_t index = 0; index < lines.size(); ++index) {
      if (index != removed) without_line += lines[index] + "\n";
    }
    EXPECT_TRUE(isRejectedOnOneLine(without_line)) << "accepted without line: " << line;
  }
}

}  // namespace
}  // namespace doggy::robot

// --- the optional microphones section ---------------------------------------------------------

namespace doggy::robot {
namespace {

TEST(MicrophoneParameters, ShippedPairLoadsWithTheDocumentedValues) {
  const RobotParameters parameters = loadParameters(defaultParameterFile());
  const MicrophoneArrayParameters& microphones = parameters.requireMicrophones("x.yaml", "needed");
  ASSERT_EQ(microphones.positions_m.size(), 2u);
  EXPECT_NEAR(microphones.pairDistance_m(), 0.30, 1e-12);
  EXPECT_EQ(microphones.sample_rate_Hz, 48000.0);
  ASSERT_TRUE(microphones.air_temperature_C.has_value());
  EXPECT_EQ(*microphones.air_temperature_C, 20.0);
  // c = 331.3 sqrt(1 + 20/273.15) = 343.21 m/s, the textbook value at 20 °C.
  EXPECT_NEAR(microphones.speed_of_sound_mps, 343.21, 0.01);
  EXPECT_EQ(microphones.speed_of_sound_mps, speedOfSound_mps(20.0));
  EXPECT_EQ(speedOfSound_mps(0.0), 331.3);
}

TEST(MicrophoneParameters, SectionIsOptionalAndRequireNamesTheKey) {
  const RobotParameters parameters =
      parseParameters(editedText([](YAML::Node& root) { root.remove("microphones"); }), kSourceName);
  EXPECT_FALSE(parameters.microphones.has_value());
  EXPECT_EQ(formatParameters(parameters).find("microphones"), std::string::npos);
  try {
    parameters.requireMicrophones("old.yaml", "doggy listen needs the microphones");
    ADD_FAILURE() << "requireMicrophones accepted parameters without microphones";
  } catch (const ParameterError& error) {
    EXPECT_STREQ(error.what(), "old.yaml: microphones: missing key (doggy listen needs the microphones)");
  }
}

TEST(MicrophoneParameters, SpeedOfSoundOrTemperatureAndAThirdMicrophoneRoundTrip) {
  RobotParameters parameters = loadParameters(defaultParameterFile());
  expectIdentical(parameters, parseParameters(formatParameters(parameters), "formatted.yaml"));
  parameters.microphones->air_temperature_C.reset();
  parameters.microphones->speed_of_sound_mps = 340.0 + 1.0 / 3.0;
  parameters.microphones->positions_m.push_back(Vec3(-0.1, 0.0, 0.3));
  const RobotParameters read_back = parseParameters(formatParameters(parameters), "formatted.yaml");
  expectIdentical(parameters, read_back);
  EXPECT_EQ(read_back.microphones->positions_m.size(), 3u);
  const RobotParameters with_speed = parseParameters(editedText([](YAML::Node& root) {
                                                       root["microphones"].remove("air_temperature_C");
                                                       root["microphones"]["speed_of_sound_mps"] = 336.0;
                                                     }),
                                                     kSourceName);
  EXPECT_EQ(with_speed.microphones->speed_of_sound_mps, 336.0);
  EXPECT_FALSE(with_speed.microphones->air_temperature_C.has_value());
}

TEST(MicrophoneParameters, BadValuesAreRefusedNamingTheKey) {
  expectRejected([](YAML::Node& root) { root["microphones"].remove("sample_rate_Hz"); }, "microphones.sample_rate_Hz",
                 "missing key");
  expectRejected([](YAML::Node& root) { root["microphones"]["sample_rate_Hz"] = 48; }, "microphones.sample_rate_Hz",
                 "must be in [8000, 384000]");
  expectRejected([](YAML::Node& root) { root["microphones"]["gain_dB"] = 3; }, "microphones.gain_dB", "unknown key");
  expectRejected([](YAML::Node& root) { root["microphones"].remove("air_temperature_C"); }, "microphones",
                 "give exactly one of speed_of_sound_mps and air_temperature_C");
  expectRejected([](YAML::Node& root) { root["microphones"]["speed_of_sound_mps"] = 343.0; }, "microphones",
                 "give exactly one of");
  expectRejected([](YAML::Node& root) { root["microphones"]["air_temperature_C"] = 293.15; },  // K for °C
                 "microphones.air_temperature_C", "must be in [-40, 60]");
  expectRejected(
      [](YAML::Node& root) {
        root["microphones"].remove("air_temperature_C");
        root["microphones"]["speed_of_sound_mps"] = 1235.0;  // km/h for m/s
      },
      "microphones.speed_of_sound_mps", "must be in [300, 400]");
  expectRejected([](YAML::Node& root) { root["microphones"]["positions_m"].remove(1); }, "microphones.positions_m",
                 "expected 2 or 3 microphones");
  expectRejected([](YAML::Node& root) { root["microphones"]["positions_m"][1][2] = 250; },  // mm for m
                 "microphones.positions_m[1][2]", "must be in [-5, 5]");
  expectRejected([](YAML::Node& root) { root["microphones"]["positions_m"][1][1] = 0.15; },
                 "microphones.positions_m[1]", "must be at least 0.01 m from microphone 0");
  expectRejected([](YAML::Node& root) { root["microphones"]["positions_m"][0].push_back(1.0); },
                 "microphones.positions_m[0]", "4");
  expectRejected([](YAML::Node& root) { root["microphones"] = 3; }, "microphones", "");
}

}  // namespace
}  // namespace doggy::robot
