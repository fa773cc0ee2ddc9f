// doggy throw through the command line: the files and their columns, the scores in summary.json
// against truth.csv and detections.csv, the video pair read back, and every bad input refused
// with one line and nothing written.

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "doggy/robot/parameters.hpp"
#include "support/cli_fixture.hpp"

namespace {

namespace fs = std::filesystem;
using doggy::test::readFile;
using doggy::test::runCli;
using doggy::test::splitFields;
using doggy::test::splitLines;

class ThrowCommand : public doggy::test::TempFolderTest {
 protected:
  ThrowCommand() : TempFolderTest("doggy-throw") {}
};

void expectRefused(const doggy::test::CliResult& r, const std::string& message, const fs::path& out) {
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find(message), std::string::npos) << r.err;
  EXPECT_EQ(doggy::test::countLines(r.err), 1u) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(ThrowCommand, WritesImagesTruthDetectionsAndSummary) {
  const auto r = runCli({"throw", "--seed", "3", "--out", path("plain").string()});
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json summary = nlohmann::json::parse(readFile(path("plain") / "summary.json"));
  const int frames = summary["frames"];
  const std::vector<std::string> truth = splitLines(readFile(path("plain") / "truth.csv"));
  ASSERT_EQ(truth.size(), static_cast<std::size_t>(frames) + 1);
  EXPECT_EQ(truth.front().rfind("frame,time_s,released,ball_x_m", 0), 0u);
  for (int frame : {0, frames - 1}) {
    const cv::Mat image = cv::imread((path("plain") / fmt::format("left-{:04d}.png", frame)).string());
    EXPECT_EQ(image.cols, 640);
    EXPECT_EQ(image.type(), CV_8UC3);
  }
  // The detection rate in summary.json from detections.csv: frames whose left image has a
  // detection marked as the ball, over the frames with the ball whole in the left image.
  int whole = 0, found = 0;
  const std::vector<std::string> detections = splitLines(readFile(path("plain") / "detections.csv"));
  for (std::size_t row = 1; row < truth.size(); ++row) {
    const std::vector<std::string> t = splitFields(truth[row]);
    if (row == 1 || t[12] != "1") continue;  // left_whole; the first frame only starts the background
    ++whole;
    for (const std::string& line : detections) {
      const std::vector<std::string> d = splitFields(line);
      if (d[0] == t[0] && d[2] == "left" && d.back() == "1") {
        ++found;
        break;
      }
    }
  }
  EXPECT_GT(whole, 10);
  EXPECT_DOUBLE_EQ(summary["detection"]["detection_rate"]["left"].get<double>(), static_cast<double>(found) / whole);
  EXPECT_GE(summary["detection"]["detection_rate"]["left"].get<double>(), 0.95);
  EXPECT_GT(summary["stereo_pairs_per_s_detection"].get<double>(), 0.0);
}

TEST_F(ThrowCommand, VideoPairReadsBack) {
  const auto r = runCli({"throw", "--seed", "2", "--scene", "clutter", "--video", "--out", path("video").string()});
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json summary = nlohmann::json::parse(readFile(path("video") / "summary.json"));
  EXPECT_FALSE(fs::exists(path("video") / "left-0000.png"));
  for (const char* name : {"left.avi", "right.avi"}) {
    cv::VideoCapture capture((path("video") / name).string(), cv::CAP_FFMPEG);
    ASSERT_TRUE(capture.isOpened()) << name;
    int frames = 0;
    for (cv::Mat frame; capture.read(frame);) {
      EXPECT_EQ(frame.cols, 640);
      ++frames;
    }
    EXPECT_EQ(frames, summary["frames"].get<int>()) << name;
  }
}

TEST_F(ThrowCommand, BadInputIsRefusedWithOneLine) {
  expectRefused(runCli({"throw", "--scene", "forest", "--out", path("a").string()}), "--scene: must be plain or clutter",
                path("a"));
  const auto bad_seed = runCli({"throw", "--seed", "-4", "--out", path("b").string()});
  EXPECT_EQ(bad_seed.status, 2);
  EXPECT_FALSE(fs::exists(path("b")));
  doggy::robot::RobotParameters old = doggy::robot::loadParameters(doggy::robot::defaultParameterFile());
  old.cameras.reset();
  const fs::path file = writeFile("old.yaml", doggy::robot::formatParameters(old));
  expectRefused(runCli({"throw", "--params", file.string(), "--out", path("c").string()}),
                file.string() + ": cameras: missing key", path("c"));
  const fs::path ball = writeFile("ball.yaml", "ball:\n  diameter_m: -1\n");
  expectRefused(runCli({"throw", "--ball", ball.string(), "--out", path("d").string()}), ball.string(), path("d"));
}

}  // namespace
