// The ball game's video (experiments/ball_game/game_video.hpp, `doggy play --video`): one frame
// per camera period of every throw's run, the throws in throw order whatever order they finish
// in, frames of the left camera's size plus the 640 px panel; bad names refused with exit 2.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/videoio.hpp>

#include "doggy/ball/ball_parameters.hpp"
#include "doggy/ball/throws.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "doggy/robot/parameters.hpp"
#include "game_throw.hpp"
#include "game_video.hpp"
#include "support/cli_fixture.hpp"

namespace {

using doggy::experiments::GameModels;
using doggy::experiments::GameRecorder;
using doggy::experiments::GameSettings;
using doggy::experiments::GameThrowRunner;
using doggy::experiments::GameVideo;
using doggy::test::readFile;
using doggy::test::runCli;

class GameVideoTest : public doggy::test::TempFolderTest {
 protected:
  GameVideoTest() : TempFolderTest("doggy-game-video") {}
};

GameModels shippedModels() {
  GameModels models;
  models.robot = doggy::robot::loadParameters(doggy::robot::defaultParameterFile());
  models.ball = doggy::ball::loadBallParameters(doggy::ball::defaultBallFile());
  models.batting = doggy::problems::loadBattingConfig(doggy::problems::defaultBattingConfigFile());
  return models;
}

/// Passes every call on to the video's recorder and counts what the video should hold: the run's
/// samples on the camera's clock (the phase of the game's first frame), before and after the
/// contact alike.
class CountingRecorder : public GameRecorder {
 public:
  CountingRecorder(GameRecorder& video, int period_samples) : video_(video), period_samples_(period_samples) {}
  void begin(const doggy::ball::Throw& thrown, int index, const Eigen::Vector3d& rest) override {
    video_.begin(thrown, index, rest);
  }
  void sample(int k, const doggy::experiments::ClosedLoopSample& s, const doggy::ball::BallState& ball) override {
    samples_.push_back(k);
    video_.sample(k, s, ball);
  }
  void frame(const doggy::experiments::GameFrameView& view) override {
    if (!phase_) phase_ = view.sample % period_samples_;
    ++game_frames_;
    video_.frame(view);
  }
  void contact(const doggy::ball::SphereContact& c, bool hit) override { video_.contact(c, hit); }
  void end(const doggy::experiments::ThrowOutcome& outcome) override { video_.end(outcome); }

  int expectedFrames() const {
    int frames = 0;
    for (const int k : samples_) frames += phase_ && k % period_samples_ == *phase_ ? 1 : 0;
    return frames;
  }
  int gameFrames() const { return game_frames_; }

 private:
  GameRecorder& video_;
  int period_samples_;
  std::vector<int> samples_;
  std::optional<int> phase_;
  int game_frames_ = 0;
};

int readBack(const std::filesystem::path& file, cv::Size expected_size) {
  cv::VideoCapture capture(file.string());
  EXPECT_TRUE(capture.isOpened()) << file;
  int frames = 0;
  for (cv::Mat frame; capture.read(frame); ++frames) {
    EXPECT_EQ(frame.size(), expected_size) << "frame " << frames;
  }
  return frames;
}

// Two throws recorded, the second finishing first: nothing is appended until the first is in,
// then both; each throw holds one frame per camera period of its run
// (more than the game's camera frames when the ball was touched: the rebound is filmed too).
TEST_F(GameVideoTest, ThrowsAreAppendedInThrowOrderWithOneFramePerCameraPeriod) {
  const GameModels models = shippedModels();
  const GameSettings settings;
  const GameThrowRunner runner(models, settings);
  const doggy::ball::ThrowGenerator generator(models.ball, models.robot);
  const std::filesystem::path file = path("game.mp4");
  GameVideo video(file, "game.mp4", doggy::experiments::gameVideoSetup(models, settings, 1), 2);
  EXPECT_EQ(video.size(), cv::Size(1280, 480));
  std::vector<int> frames;
  bool any_touch = false;
  for (int index = 0; index < 2; ++index) {
    const auto recorder = video.recorder(index);
    CountingRecorder counting(*recorder, settings.loop.update_period_samples);
    const auto outcome = runner.play(generator.generate(1, index), index, 7, &counting);
    EXPECT_EQ(recorder->frames(), counting.expectedFrames()) << "throw " << index;
    EXPECT_GE(recorder->frames(), counting.gameFrames());
    if (outcome.touched) {
      any_touch = true;
      EXPECT_GT(recorder->frames(), counting.gameFrames()) << "the rebound is not filmed";
    }
    frames.push_back(recorder->frames());
  }
  EXPECT_TRUE(any_touch) << "neither throw touched the head: the rebound's frames are not tested";
  video.finished(1);
  EXPECT_EQ(video.frames(), 0) << "throw 1 appended before throw 0";
  video.finished(0);
  EXPECT_EQ(video.frames(), frames[0] + frames[1]);
  video.close();
  EXPECT_EQ(readBack(file, video.size()), frames[0] + frames[1]);
  // The temporaries are gone: the folder holds the video alone.
  int files = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(path(""))) ++files;
  EXPECT_EQ(files, 1);
}

// A 2-throw game on two threads: the video is in the output set, OpenCV reads back as many frames
// as summary.json counts, of 1280 × 480 px.
TEST_F(GameVideoTest, PlayWritesTheVideoIntoItsOutputSet) {
  const auto result = runCli({"play", "--throws", "2", "--seed", "1", "--threads", "2", "--perception", "model", "--video",
                              "game.mp4", "--out", path("out").string()});
  ASSERT_EQ(result.status, 0) << result.err;
  const nlohmann::json summary = nlohmann::json::parse(readFile(path("out") / "summary.json"));
  EXPECT_EQ(summary["video"], "game.mp4");
  const int frames = summary["video_frames"].get<int>();
  EXPECT_GT(frames, 2 * 40) << "fewer frames than two throws' flights at 50 Hz";
  EXPECT_EQ(readBack(path("out") / "game.mp4", cv::Size(1280, 480)), frames);
  EXPECT_NE(readFile(path("out") / ".doggy-outputs").find("game.mp4"), std::string::npos);
}

TEST_F(GameVideoTest, BadVideoNamesAreOneLineExitTwoAndNothingWritten) {
  for (const std::string& name : {std::string("game.avi"), std::string("game"), std::string("sub/game.mp4"),
                                  std::string("/tmp/game.mp4"), std::string("../game.mp4"), std::string(".mp4"),
                                  std::string(".hidden.mp4"), std::string("")}) {
    const auto result = runCli({"play", "--throws", "2", "--video", name, "--out", path("out").string()});
    EXPECT_EQ(result.status, 2) << "'" << name << "': " << result.err;
    EXPECT_EQ(doggy::test::countLines(result.err), 1U) << result.err;
    EXPECT_NE(result.err.find("--video"), std::string::npos) << result.err;
    EXPECT_FALSE(std::filesystem::exists(path("out"))) << name;
  }
}

}  // namespace
