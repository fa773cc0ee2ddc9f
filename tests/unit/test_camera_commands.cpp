// `doggy render-boards` and `doggy calibrate-cameras` as a user runs them: boards rendered with a
// rig that is not the shipped one, calibrated from the shipped file, recover that rig; every bad
// input is one line naming the file, exit status 2, nothing written.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "doggy/robot/parameters.hpp"
#include "support/cli_fixture.hpp"

namespace {

namespace fs = std::filesystem;
using doggy::robot::RobotParameters;
using doggy::test::readFile;
using doggy::test::runCli;

constexpr int kPairs = 10;

RobotParameters shipped() { return doggy::robot::loadParameters(doggy::robot::defaultParameterFile()); }

/// The shipped robot with another right camera: 0.27 m baseline, turned 1°, other intrinsics.
RobotParameters truth() {
  RobotParameters parameters = shipped();
  auto& right = parameters.cameras->right;
  right.focal_length_px = {497.0, 496.1};
  right.principal_point_px = {325.0, 236.0};
  right.position_m = {0.121, -0.145, 0.176};
  right.pan_tilt_roll_rad += Eigen::Vector3d(0.0175, 0.003, -0.004);
  return parameters;
}

class CameraCommands : public doggy::test::TempFolderTest {
 protected:
  CameraCommands() : TempFolderTest("doggy-camera-commands") {}

  // One rendered set for the whole suite (rendering takes seconds).
  static void SetUpTestSuite() {
    std::string pattern = (fs::temp_directory_path() / "doggy-rendered-boards-XXXXXX").string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    boards_ = pattern;
    std::ofstream(boards_ / "truth.yaml") << doggy::robot::formatParameters(truth());
    const auto r = runCli({"render-boards", "--params", (boards_ / "truth.yaml").string(), "--pairs",
                           std::to_string(kPairs), "--seed", "5", "--out", (boards_ / "set").string()});
    ASSERT_EQ(r.status, 0) << r.err;
  }
  static void TearDownTestSuite() {
    std::error_code ignored;
    fs::remove_all(boards_, ignored);
  }

  static fs::path image(const char* camera, int pair) {
    return boards_ / "set" / (std::string(camera) + "-00" + std::to_string(pair) + ".png");
  }

  /// A folder with copies of the rendered `camera` images.
  fs::path copyImages(const std::string& folder, const char* camera, int count) const {
    fs::create_directories(path(folder));
    for (int pair = 0; pair < count; ++pair) fs::copy_file(image(camera, pair), path(folder) / image(camera, pair).filename());
    return path(folder);
  }

  doggy::test::CliResult calibrate(const fs::path& left, const fs::path& right,
                                   const std::vector<std::string>& more = {}) const {
    std::vector<std::string> arguments = {"calibrate-cameras", "--left",     left.string(), "--right", right.string(),
                                          "--pattern",         "9x6",        "--square-m",  "0.06",    "--out",
                                          path("cal").string()};
    arguments.insert(arguments.end(), more.begin(), more.end());
    return runCli(arguments);
  }

  /// Exit 2, one line starting with "doggy calibrate-cameras: " and containing `text`, no --out.
  void expectRefused(const doggy::test::CliResult& r, const std::string& text) const {
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_EQ(r.err.rfind("doggy calibrate-cameras: ", 0), 0u) << r.err;
    EXPECT_NE(r.err.find(text), std::string::npos) << r.err;
    EXPECT_EQ(doggy::test::countLines(r.err), 1u) << r.err;
    EXPECT_FALSE(fs::exists(path("cal")));
  }

  static fs::path boards_;
};

fs::path CameraCommands::boards_;

TEST_F(CameraCommands, RenderedBoardsRecoverTheRigTheyWereRenderedWith) {
  const auto r = calibrate(boards_ / "set" / "left-", boards_ / "set" / "right-");
  ASSERT_EQ(r.status, 0) << r.err;
  const RobotParameters result = doggy::robot::loadParameters(path("cal") / "parameters.yaml");
  const RobotParameters expected = truth(), given = shipped();
  const auto& rig = *result.cameras;
  for (const auto& [estimated, true_camera] :
       {std::pair{&rig.left, &expected.cameras->left}, std::pair{&rig.right, &expected.cameras->right}}) {
    for (int axis = 0; axis < 2; ++axis) {
      EXPECT_NEAR(estimated->focal_length_px[axis] / true_camera->focal_length_px[axis], 1.0, 0.005);
    }
  }
  EXPECT_LT((rig.right.position_m - expected.cameras->right.position_m).norm(), 1e-3);
  EXPECT_NEAR((rig.right.position_m - rig.left.position_m).norm(),
              (expected.cameras->right.position_m - expected.cameras->left.position_m).norm(), 1e-3);
  // The left pose is the given one; everything but the cameras is the --params file's.
  EXPECT_EQ(rig.left.position_m, given.cameras->left.position_m);
  EXPECT_EQ(rig.left.pan_tilt_roll_rad, given.cameras->left.pan_tilt_roll_rad);
  RobotParameters without_cameras = result, given_without = given;
  without_cameras.cameras.reset();
  given_without.cameras.reset();
  EXPECT_EQ(doggy::robot::formatParameters(without_cameras), doggy::robot::formatParameters(given_without));

  const nlohmann::json summary = nlohmann::json::parse(readFile(path("cal") / "summary.json"));
  EXPECT_EQ(summary["command"], "calibrate-cameras");
  EXPECT_EQ(summary["pairs"]["used"], kPairs);
  EXPECT_EQ(summary["pairs"]["total"], kPairs);
  for (const char* camera : {"left", "right", "stereo"}) EXPECT_LT(summary["rms_px"][camera].get<double>(), 0.3) << camera;
  EXPECT_NEAR(summary["baseline_m"]["given"].get<double>(), 0.25, 1e-12);
  EXPECT_EQ(summary["left_pose"], "given");
  EXPECT_EQ(summary["status"], "calibrated");
}

TEST_F(CameraCommands, AFolderOfImagesIsReadWhole) {
  const auto r = calibrate(copyImages("l", "left", kPairs), copyImages("r", "right", kPairs));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::exists(path("cal") / "parameters.yaml"));
}

// Real cameras deliver JPEG as often as PNG; the images are read the same way.
TEST_F(CameraCommands, JpegImagesCalibrateAsPngDo) {
  for (const char* camera : {"left", "right"}) {
    fs::create_directories(path(camera));
    for (int pair = 0; pair < kPairs; ++pair) {
      const cv::Mat grey = cv::imread(image(camera, pair).string(), cv::IMREAD_GRAYSCALE);
      ASSERT_TRUE(cv::imwrite((path(camera) / (std::to_string(pair) + ".jpg")).string(), grey,
                              {cv::IMWRITE_JPEG_QUALITY, 95}));
    }
  }
  const auto r = calibrate(path("left"), path("right"));
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json summary = nlohmann::json::parse(readFile(path("cal") / "summary.json"));
  EXPECT_EQ(summary["pairs"]["used"], kPairs);
  EXPECT_LT(summary["rms_px"]["stereo"].get<double>(), 0.3);
}

// Any image size works when the parameter file says it: an 800 x 600 rig, rendered and calibrated.
TEST_F(CameraCommands, AnImageSizeThatMatchesTheRigIsAccepted) {
  RobotParameters larger = shipped();
  for (auto* camera : {&larger.cameras->left, &larger.cameras->right}) {
    camera->image_size_px = {800, 600};
    camera->focal_length_px *= 1.25;
    camera->principal_point_px *= 1.25;
  }
  const fs::path file = writeFile("larger.yaml", doggy::robot::formatParameters(larger));
  const auto rendered = runCli({"render-boards", "--params", file.string(), "--pairs", "6", "--out", path("set").string()});
  ASSERT_EQ(rendered.status, 0) << rendered.err;
  const auto r = calibrate(path("set") / "left-", path("set") / "right-", {"--params", file.string()});
  ASSERT_EQ(r.status, 0) << r.err;
  const RobotParameters result = doggy::robot::loadParameters(path("cal") / "parameters.yaml");
  EXPECT_EQ(result.cameras->left.image_size_px, Eigen::Vector2i(800, 600));
  EXPECT_NEAR(result.cameras->left.focal_length_px[0] / larger.cameras->left.focal_length_px[0], 1.0, 0.005);
  // The shipped 640 x 480 rig refuses these images, naming the first.
  fs::remove_all(path("cal"));
  expectRefused(calibrate(path("set") / "left-", path("set") / "right-"),
                "left-000.png: 800x600 px, but cameras.left.image_size_px");
}

TEST_F(CameraCommands, AParameterFileWithoutCamerasIsRefused) {
  RobotParameters old = shipped();
  old.cameras.reset();
  const fs::path file = writeFile("old.yaml", doggy::robot::formatParameters(old));
  expectRefused(calibrate(boards_ / "set" / "left-", boards_ / "set" / "right-", {"--params", file.string()}),
                file.string() + ": cameras: missing key");
  const auto r = runCli({"render-boards", "--params", file.string(), "--out", path("cal").string()});
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("cameras: missing key"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("cal")));
}

TEST_F(CameraCommands, ImageSetsThatDoNotPairUpAreRefused) {
  const fs::path left = copyImages("l", "left", kPairs);
  const fs::path right = copyImages("r", "right", kPairs - 1);
  expectRefused(calibrate(left, right), "left-009.png: has no partner");
  expectRefused(calibrate(path("empty-prefix-"), right), "--left");
  expectRefused(calibrate(left / "nothing-", right), "no PNG or JPEG images");
}

TEST_F(CameraCommands, UnreadableAndMisSizedImagesAreRefusedByName) {
  const fs::path left = copyImages("l", "left", 4);
  const fs::path right = copyImages("r", "right", 4);
  writeFile("l/left-004.png", "not a picture");
  fs::copy_file(image("right", 4), right / "right-004.png");
  expectRefused(calibrate(left, right), "left-004.png: cannot read the image");
  fs::remove(left / "left-004.png");
  cv::imwrite((left / "left-004.png").string(), cv::Mat(240, 320, CV_8U, cv::Scalar(128)));
  expectRefused(calibrate(left, right), "left-004.png: 320x240 px, but cameras.left.image_size_px");
}

TEST_F(CameraCommands, TooFewBoardsAreRefusedAndSomeMissingAreSkipped) {
  const fs::path left = copyImages("l", "left", kPairs);
  const fs::path right = copyImages("r", "right", kPairs);
  const cv::Mat blank(480, 640, CV_8U, cv::Scalar(110));
  for (int pair = 0; pair < 6; ++pair) cv::imwrite((right / image("right", pair).filename()).string(), blank);
  expectRefused(calibrate(left, right), "right-000.png: no 9x6 chessboard found (the board is in both images of 4 of 10");
  // With four blank pairs the other six calibrate, and the summary names the skipped ones.
  for (int pair = 0; pair < 2; ++pair) fs::copy_file(image("right", pair), right / image("right", pair).filename(), fs::copy_options::overwrite_existing);
  const auto r = calibrate(left, right);
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json summary = nlohmann::json::parse(readFile(path("cal") / "summary.json"));
  EXPECT_EQ(summary["pairs"]["used"], 6);
  EXPECT_EQ(summary["pairs"]["skipped"].size(), 4u);
  EXPECT_EQ(summary["pairs"]["skipped"][0], "left-002.png");
}

TEST_F(CameraCommands, BadBoardOptionsAreRefused) {
  const fs::path left = boards_ / "set" / "left-", right = boards_ / "set" / "right-";
  const auto with_pattern = [&](const std::string& pattern, const std::string& square) {
    return runCli({"calibrate-cameras", "--left", left.string(), "--right", right.string(), "--pattern", pattern,
                   "--square-m", square, "--out", path("cal").string()});
  };
  expectRefused(with_pattern("9x9", "0.06"), "--pattern: one count must be odd");
  expectRefused(with_pattern("nine", "0.06"), "--pattern: must be COLSxROWS");
  expectRefused(with_pattern("9x6", "60"), "--square-m: the square must be in (0, 1] m");
}

}  // namespace
