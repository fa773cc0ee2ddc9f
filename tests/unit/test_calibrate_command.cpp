// `doggy simulate --excitation calibration` and `doggy calibrate` as a user runs them (issue 6):
// a synthetic log from the plant, calibrated from a wrong initial guess, recovers the parameters;
// the identified file drives `doggy bat`; a calibration that does not converge writes no
// parameter file. (The log file's reader: test_calibration_log.) Built twice: the default
// suite, and with DOGGY_CALIBRATION_SLOW_TESTS the 60 s hidden-truth runs of issue 15 (label
// slow): a robot that is not the shipped one, simulated with doggy simulate's default plant
// (bearing, Coriolis terms) and calibrated from the shipped file.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "doggy/calibration/calibration.hpp"
#include "doggy/robot/parameters.hpp"
#include "support/cli_fixture.hpp"

namespace {

namespace fs = std::filesystem;
using doggy::test::readFile;
using doggy::test::runCli;

class DoggyCalibrate : public doggy::test::TempFolderTest {
 protected:
  DoggyCalibrate() : TempFolderTest("doggy-calibrate") {}

  // A noise-free log of the rigid plant (no Coriolis: the thesis' model) under the calibration
  // excitation; encoder quantisation stays, as on the robot.
  fs::path simulateLog(double duration_s) {
    const auto r = runCli({"simulate", "--excitation", "calibration", "--model", "rigid", "--coriolis", "off",
                           "--sensor-noise", "off", "--duration", std::to_string(duration_s), "--out",
                           path("sim").string()});
    EXPECT_EQ(r.status, 0) << r.err;
    return path("sim") / "log.csv";
  }

};

#ifndef DOGGY_CALIBRATION_SLOW_TESTS

TEST_F(DoggyCalibrate, RecoversTheRigidModelAndTheResultDrivesBat) {
  const fs::path log = simulateLog(8.0);
  // From a guess 20 % off (the biases at 0, the head IMU's rotation at the identity).
  // The model without the Coriolis terms, as the log's plant (--coriolis off: a matching model).
  const auto r = runCli({"calibrate", "--log", log.string(), "--model", "rigid", "--coriolis", "off", "--perturb", "0.2",
                         "--truth", doggy::robot::defaultParameterFile().string(), "--out", path("cal").string()});
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json summary = nlohmann::json::parse(readFile(path("cal") / "summary.json"));
  EXPECT_EQ(summary["status"], "converged");
  EXPECT_EQ(summary["coriolis"], false);
  ASSERT_FALSE(summary["relative_error"].empty());
  for (const auto& [name, error] : summary["relative_error"].items()) {
    ASSERT_FALSE(error.is_null()) << name;  // no true value of the shipped file is 0
    EXPECT_LT(error.get<double>(), 1e-3) << name;  // the 0.1 % (encoder quantisation is the only noise)
  }
  EXPECT_EQ(summary["relative_error"].size(), summary["parameters"].size());
  for (const auto& [name, error] : summary["absolute_error"].items()) EXPECT_LT(error.get<double>(), 1e-4) << name;
  for (const auto& [name, z] : summary["z_score"].items()) {
    if (!z.is_null()) {
      EXPECT_LT(std::abs(z.get<double>()), 3.0) << name;
    }
  }
  for (const char* file : {"parameters.yaml", "states.csv", "validation.png", "estimator.png"}) {
    EXPECT_TRUE(fs::exists(path("cal") / file)) << file;
  }
  // The prediction from the first state follows the encoders to a fraction of a degree.
  for (const auto& rms : summary["validation"]["motor_angle_rms_rad"]) EXPECT_LT(rms.get<double>(), 1e-3);
  // The firmware's Kalman filter against the true states of the log.
  EXPECT_LT(summary["estimator"]["vs_truth"]["position_rms_deg"].get<double>(), 0.1);

  // The camera rig is no part of the model: it is carried through as --params has it.
  const doggy::robot::RobotParameters identified = doggy::robot::loadParameters(path("cal") / "parameters.yaml");
  const doggy::robot::RobotParameters shipped = doggy::robot::loadParameters(doggy::robot::defaultParameterFile());
  ASSERT_TRUE(identified.cameras.has_value());
  EXPECT_EQ(identified.cameras->right.pan_tilt_roll_rad, shipped.cameras->right.pan_tilt_roll_rad);
  EXPECT_EQ(identified.cameras->left.distortion_k1_k2_p1_p2_k3, shipped.cameras->left.distortion_k1_k2_p1_p2_k3);

  // The identified file is a parameter file: doggy bat runs with it.
  const auto bat = runCli({"bat", "--params", (path("cal") / "parameters.yaml").string(), "--out", path("bat").string()});
  ASSERT_EQ(bat.status, 0) << bat.err;
  const nlohmann::json hit = nlohmann::json::parse(readFile(path("bat") / "summary.json"));
  EXPECT_EQ(hit["status"], "ok");
}

TEST_F(DoggyCalibrate, ACalibrationThatDoesNotConvergeWritesNoParameterFile) {
  const fs::path log = simulateLog(2.0);
  const auto r = runCli({"calibrate", "--log", log.string(), "--model", "rigid", "--perturb", "0.2",
                         "--max-iterations", "1", "--out", path("cal").string()});
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_FALSE(fs::exists(path("cal") / "parameters.yaml"));
  const nlohmann::json summary = nlohmann::json::parse(readFile(path("cal") / "summary.json"));
  EXPECT_NE(summary["status"], "converged");
  EXPECT_NE(r.err.find("no parameters.yaml written"), std::string::npos) << r.err;
}

#else  // DOGGY_CALIBRATION_SLOW_TESTS

/// Issue 15's hidden truth: the shipped parameters with stiffness, damping, Coulomb friction and
/// motor inertia moved by 6–15 % (scripts/calibration-hidden-truth.sh writes the same file).
doggy::robot::RobotParameters hiddenTruth() {
  doggy::robot::RobotParameters p = doggy::robot::loadParameters(doggy::robot::defaultParameterFile());
  p.joints.motor_inertia_kgm2.array() *= Eigen::Array3d(1.08, 0.93, 1.12);
  p.joints.belt_stiffness_Nm_per_rad.array() *= Eigen::Array3d(0.90, 1.07, 0.94);
  p.joints.belt_damping_Nms_per_rad.array() *= Eigen::Array3d(1.12, 0.91, 1.06);
  p.joints.coulomb_friction_Nm.array() *= Eigen::Array3d(0.93, 1.10, 0.88);
  p.bearing.stiffness_Nm_per_rad.array() *= Eigen::Array2d(1.09, 0.92);
  p.bearing.damping_Nms_per_rad.array() *= Eigen::Array2d(0.87, 1.15);
  return p;
}

class DoggyCalibrateHiddenTruth : public DoggyCalibrate {
 protected:
  /// The hidden-truth file, and its 60 s calibration log from doggy simulate's default plant
  /// (bearing with the Coriolis terms, gyro noise seed 1).
  fs::path simulateHiddenTruthLog() {
    {
      std::ofstream file(path("truth.yaml"));
      file << doggy::robot::formatParameters(hiddenTruth());
    }
    const auto r = runCli({"simulate", "--params", path("truth.yaml").string(), "--excitation", "calibration", "--out",
                           path("sim").string()});
    EXPECT_EQ(r.status, 0) << r.err;
    return path("sim") / "log.csv";
  }

  /// doggy calibrate from the shipped file (`extra` added), compared with the hidden truth.
  nlohmann::json calibrate(const fs::path& log, const std::string& out, const std::vector<std::string>& extra = {}) {
    std::vector<std::string> arguments = {"calibrate", "--log", log.string(), "--model", "bearing", "--truth",
                                          path("truth.yaml").string(), "--out", path(out).string()};
    arguments.insert(arguments.end(), extra.begin(), extra.end());
    const auto r = runCli(arguments);
    EXPECT_EQ(r.status, 0) << r.err;
    return nlohmann::json::parse(readFile(path(out) / "summary.json"));
  }
};

/// The largest |(estimate − true) / σ| over the parameters with σ `sigma_key`; -1 if none has one.
double largestAbsZ(const nlohmann::json& summary, const char* sigma_key) {
  const std::map<std::string, double> truth = [&] {
    std::map<std::string, double> values;
    for (const auto& [name, value] :
         doggy::calibration::estimatedValues(hiddenTruth(), doggy::calibration::CalibrationModelKind::kBearing)) {
      values[name] = value;
    }
    return values;
  }();
  double largest = -1.0;
  for (const auto& [name, parameter] : summary["parameters"].items()) {
    if (parameter[sigma_key].is_null()) continue;
    largest = std::max(largest, std::abs(parameter["value"].get<double>() - truth.at(name)) / parameter[sigma_key].get<double>());
  }
  return largest;
}

TEST_F(DoggyCalibrateHiddenTruth, TheCoriolisModelIsWithinFivePercentAndItsSigmaHold) {
  const fs::path log = simulateHiddenTruthLog();
  const nlohmann::json summary = calibrate(log, "cal");  // --coriolis on: the default
  ASSERT_EQ(summary["status"], "converged");
  EXPECT_EQ(summary["coriolis"], true);
  double worst_relative = 0.0;
  for (const auto& [name, error] : summary["relative_error"].items()) {
    if (name.rfind("sensors.", 0) == 0) continue;  // the dynamics parameters (the sensors' by |z| below)
    worst_relative = std::max(worst_relative, error.get<double>());
    EXPECT_LE(error.get<double>(), 0.05) << name;
  }
  double worst_z = 0.0;
  for (const auto& [name, z] : summary["z_score"].items()) {
    ASSERT_FALSE(z.is_null()) << name;
    worst_z = std::max(worst_z, std::abs(z.get<double>()));
    EXPECT_LE(std::abs(z.get<double>()), 4.0) << name;
  }
  const nlohmann::json& check = summary["model_check"];
  EXPECT_EQ(check["mismatch"], false) << check["message"];
  EXPECT_EQ(check["standard_deviation_action"], "none");
  const double seconds = summary["total_time_s"].get<double>();
  std::printf("hidden truth, Coriolis model: largest relative error %.4f, largest |z| %.2f, %d iterations, "
              "calibration %.1f s (solve %.1f s)\n",
              worst_relative, worst_z, summary["iterations"].get<int>(), seconds, summary["solve_time_s"].get<double>());
  EXPECT_LT(seconds, 60.0);
}

TEST_F(DoggyCalibrateHiddenTruth, TheModelCheckWithholdsSigmaOfAModelWithoutTheCoriolisTerms) {
  const fs::path log = simulateHiddenTruthLog();
  const nlohmann::json summary = calibrate(log, "cal", {"--coriolis", "off"});
  ASSERT_EQ(summary["status"], "converged");
  // The issue: σ of (JᵀJ)⁻¹ put the truth tens of σ away.
  const double z_if_model_fits = largestAbsZ(summary, "standard_deviation_if_model_fits");
  EXPECT_GT(z_if_model_fits, 10.0);
  const nlohmann::json& check = summary["model_check"];
  EXPECT_EQ(check["mismatch"], true);
  EXPECT_NE(check["standard_deviation_action"], "none");
  // Every σ it still states holds the truth within 4 σ.
  EXPECT_LE(largestAbsZ(summary, "standard_deviation"), 4.0);
  std::printf("hidden truth, model without Coriolis: largest |z| %.1f with the sigma of (J^T J)^-1; the model check: "
              "%s; sigma %s\n",
              z_if_model_fits, check["message"].get<std::string>().c_str(),
              check["standard_deviation_action"].get<std::string>().c_str());
}

#endif  // DOGGY_CALIBRATION_SLOW_TESTS

}  // namespace
