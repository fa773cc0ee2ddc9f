// `doggy simulate --excitation calibration` and `doggy calibrate` as a user runs them (issue 6):
// a synthetic log from the plant, calibrated from a wrong initial guess, recovers the parameters;
// the identified file drives `doggy bat`; a calibration that does not converge writes no
// parameter file. (The log file's reader: test_calibration_log.)
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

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

TEST_F(DoggyCalibrate, RecoversTheRigidModelAndTheResultDrivesBat) {
  const fs::path log = simulateLog(8.0);
  // From a guess 20 % off (the biases at 0, the head IMU's rotation at the identity).
  const auto r = runCli({"calibrate", "--log", log.string(), "--model", "rigid", "--perturb", "0.2", "--truth",
                         doggy::robot::defaultParameterFile().string(), "--out", path("cal").string()});
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json summary = nlohmann::json::parse(readFile(path("cal") / "summary.json"));
  EXPECT_EQ(summary["status"], "converged");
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

}  // namespace
