// `doggy track`: the output set with its columns, the figures within their targets on a small
// plain run, a recorded throw (`doggy throw`'s images) tracked through --left/--right with its
// overlay video, and bad input (options, files, recordings) refused with one line, exit 2 and
// nothing written.

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "support/cli_fixture.hpp"

namespace {

using doggy::test::readFile;
using doggy::test::runCli;
using doggy::test::splitFields;
using doggy::test::splitLines;

class TrackCommand : public doggy::test::TempFolderTest {
 protected:
  TrackCommand() : TempFolderTest("doggy-track") {}
  void writeImages(const std::string& folder, int count, int cols, int rows) {
    std::filesystem::create_directories(path(folder));
    for (int i = 0; i < count; ++i) {
      cv::imwrite((path(folder) / ("frame-" + std::to_string(i) + ".png")).string(), cv::Mat(rows, cols, CV_8UC1, cv::Scalar(90)));
    }
  }
};

TEST_F(TrackCommand, WritesTheOutputSetAndTracksCleanThrows) {
  const auto result = runCli({"track", "--throws", "10", "--seed", "2", "--out", path("out").string()});
  ASSERT_EQ(result.status, 0) << result.err;
  for (const char* name : {"tracks.csv", "predictions.csv", "summary.json", "prediction_error.png"}) {
    EXPECT_TRUE(std::filesystem::exists(path("out") / name)) << name;
  }
  const std::vector<std::string> lines = splitLines(readFile(path("out") / "predictions.csv"));
  ASSERT_GT(lines.size(), 100U);
  const std::size_t width = splitFields(lines[0]).size();
  for (std::size_t i = 1; i < lines.size(); ++i) ASSERT_EQ(splitFields(lines[i]).size(), width) << lines[i];
  const nlohmann::json summary = nlohmann::json::parse(readFile(path("out") / "summary.json"));
  EXPECT_EQ(summary["throws"], 10);
  EXPECT_GE(summary["tracked_rate"].get<double>(), 0.9);
  EXPECT_EQ(summary["false_tracks_per_100_throws"].get<double>(), 0.0);
  EXPECT_LT(summary["hit_point_error_m_at_300ms"]["median"].get<double>(), 0.03);
  // Without the drag model the prediction is worse.
  EXPECT_GT(summary["no_drag"]["hit_point_error_m_at_300ms"]["median"].get<double>(),
            summary["hit_point_error_m_at_300ms"]["median"].get<double>());
}

// The whole pipeline: throws rendered as stereo images, the image detector, the tracker. Three
// clutter throws (about 4 s each); every one whose ball reaches the hitting region is tracked,
// no leaf or head becomes a track, and the hit 300 ms ahead is predicted within centimetres.
TEST_F(TrackCommand, RenderedThrowsThroughTheImageDetectorAreTracked) {
  const auto result = runCli({"track", "--throws", "3", "--seed", "1", "--scene", "clutter", "--detections", "images",
                              "--out", path("images").string()});
  ASSERT_EQ(result.status, 0) << result.err;
  const nlohmann::json summary = nlohmann::json::parse(readFile(path("images") / "summary.json"));
  ASSERT_GT(summary["throws_with_impact"].get<int>(), 0);
  EXPECT_EQ(summary["tracked_rate"].get<double>(), 1.0);
  EXPECT_EQ(summary["false_tracks_per_100_throws"].get<double>(), 0.0);
  EXPECT_LT(summary["hit_point_error_m_at_300ms"]["p95"].get<double>(), 0.03);
}

TEST_F(TrackCommand, BadInputIsOneLineExitTwoAndNothingWritten) {
  const std::filesystem::path bad_ball = writeFile("ball.yaml", "ball: 3\n");
  writeImages("left", 3, 640, 480);
  writeImages("right", 3, 640, 480);
  writeImages("small", 3, 320, 240);
  writeImages("two", 2, 640, 480);
  const std::vector<std::vector<std::string>> cases = {
      {"--throws", "0"},
      {"--seed", "-1"},
      {"--scene", "forest"},
      {"--detections", "pictures"},
      {"--sigma-px", "0"},
      {"--occlusion", "1"},
      {"--max-hit-sigma-m", "-1"},
      {"--ball", bad_ball.string()},
      {"--params", path("missing.yaml").string()},
      {"--config", bad_ball.string()},
      {"--left", path("left").string()},
      {"--left", path("left").string(), "--right", path("nothing").string()},
      {"--left", path("left").string(), "--right", path("small").string()},
      {"--left", path("left").string(), "--right", path("two").string()},
      {"--left", path("left").string(), "--right", path("right").string(), "--yaw-rad", "7"},
      {"--left", path("left").string(), "--right", path("corrupt").string()},
      {"--overlay"},
      {"--overlay", "--detections", "synthetic"},
  };
  writeImages("corrupt", 3, 640, 480);
  writeFile("corrupt/frame-1.png", "not a png");
  for (const auto& extra : cases) {
    std::vector<std::string> arguments = {"track", "--out", path("out").string()};
    arguments.insert(arguments.end(), extra.begin(), extra.end());
    const auto result = runCli(arguments);
    EXPECT_EQ(result.status, 2) << extra[0] << " " << extra.back();
    EXPECT_EQ(doggy::test::countLines(result.err), 1U) << result.err;
    EXPECT_FALSE(std::filesystem::exists(path("out"))) << extra[0];
  }
}

// A throw recorded as PNG pairs by `doggy throw` (clutter: leaves, the thrower, round things),
// tracked through --left/--right without its truth: one ball track, its last predicted hit
// within 1 cm of the true ball at the predicted time (truth.csv, the recording's clock shifted
// by the first frame's time), the overlay video with one frame per pair.
TEST_F(TrackCommand, ARecordedThrowIsTrackedAndItsOverlayWritten) {
  ASSERT_EQ(runCli({"throw", "--seed", "1", "--scene", "clutter", "--out", path("throw").string()}).status, 0);
  const auto result = runCli({"track", "--left", (path("throw") / "left-").string(), "--right",
                              (path("throw") / "right-").string(), "--overlay", "--out", path("rec").string()});
  ASSERT_EQ(result.status, 0) << result.err;
  const nlohmann::json summary = nlohmann::json::parse(readFile(path("rec") / "summary.json"));
  EXPECT_EQ(summary["detections"], "recording");
  EXPECT_EQ(summary["status"], "tracked");
  EXPECT_EQ(summary["confirmed_tracks"].get<int>(), 1);
  const std::vector<std::string> truth = splitLines(readFile(path("throw") / "truth.csv"));
  const int frames = summary["frames"].get<int>();
  ASSERT_EQ(static_cast<int>(truth.size()), frames + 1);
  const double clock_offset_s = std::stod(splitFields(truth[1])[1]);
  const double impact_s = summary["last_prediction"]["impact_time_s"].get<double>() + clock_offset_s;
  bool compared = false;
  for (std::size_t row = 2; row < truth.size(); ++row) {
    const auto a = splitFields(truth[row - 1]), b = splitFields(truth[row]);
    const double ta = std::stod(a[1]), tb = std::stod(b[1]);
    if (impact_s < ta || impact_s > tb) continue;
    const double w = (impact_s - ta) / (tb - ta);  // 20 ms apart: linear is within 0.5 mm here
    double squared = 0.0;
    for (std::size_t axis = 0; axis < 3; ++axis) {
      const double truth_m = (1.0 - w) * std::stod(a[3 + axis]) + w * std::stod(b[3 + axis]);
      const double e = summary["last_prediction"]["impact_m"][axis].get<double>() - truth_m;
      squared += e * e;
    }
    EXPECT_LT(std::sqrt(squared), 0.01);
    compared = true;
  }
  EXPECT_TRUE(compared) << "the predicted impact time is outside the recording";
  const std::vector<std::string> rows = splitLines(readFile(path("rec") / "tracks.csv"));
  EXPECT_EQ(static_cast<int>(rows.size()), frames + 1);
  EXPECT_TRUE(std::filesystem::exists(path("rec") / "predictions.png"));
  cv::VideoCapture overlay((path("rec") / "overlay.mp4").string());
  ASSERT_TRUE(overlay.isOpened());
  int read = 0;
  for (cv::Mat frame; overlay.read(frame); ++read) ASSERT_EQ(frame.size(), cv::Size(640, 480));
  EXPECT_EQ(read, frames);
}

TEST_F(TrackCommand, HelpHasAnExitStatusParagraph) {
  const auto result = runCli({"track", "--help"});
  EXPECT_EQ(result.status, 0);
  EXPECT_NE(result.out.find("Exit status: 0 success"), std::string::npos);
}

}  // namespace
