// `doggy play`: a short game's output set, its summary consistent with throws.csv, and bad input
// refused with one line, exit 2 and nothing written.

#include <cmath>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "game_perception.hpp"
#include "support/cli_fixture.hpp"

namespace {

using doggy::test::readFile;
using doggy::test::runCli;
using doggy::test::splitFields;
using doggy::test::splitLines;

class PlayCommand : public doggy::test::TempFolderTest {
 protected:
  PlayCommand() : TempFolderTest("doggy-play") {}
};

std::size_t column(const std::vector<std::string>& header, const std::string& name) {
  const auto it = std::find(header.begin(), header.end(), name);
  EXPECT_NE(it, header.end()) << name;
  return static_cast<std::size_t>(it - header.begin());
}

TEST_F(PlayCommand, AShortGameIsConsistentWithItsThrowsTable) {
  const auto result =
      runCli({"play", "--throws", "6", "--seed", "1", "--perception", "model", "--out", path("out").string()});
  ASSERT_EQ(result.status, 0) << result.err;
  for (const char* name : {"throws.csv", "summary.json", "hit_map.png", "landing.png", "prediction_error.png"}) {
    EXPECT_TRUE(std::filesystem::exists(path("out") / name)) << name;
  }
  const nlohmann::json summary = nlohmann::json::parse(readFile(path("out") / "summary.json"));
  for (const char* key : {"throws", "reachable_throws", "hit_rate", "landing_within_0_5m_rate", "median_landing_error_m",
                          "divergences", "solve_time_p99_s", "camera_period_misses"}) {
    EXPECT_TRUE(summary.contains(key)) << key;
  }
  const std::vector<std::string> lines = splitLines(readFile(path("out") / "throws.csv"));
  ASSERT_EQ(lines.size(), 7U);
  const std::vector<std::string> header = splitFields(lines[0]);
  int reachable = 0, hits = 0, reachable_hits = 0, within = 0, divergences = 0, misses = 0;
  for (std::size_t row = 1; row < lines.size(); ++row) {
    const std::vector<std::string> f = splitFields(lines[row]);
    ASSERT_EQ(f.size(), header.size()) << lines[row];
    const bool is_reachable = f[column(header, "reachable")] == "1", hit = f[column(header, "hit")] == "1";
    reachable += is_reachable ? 1 : 0;
    hits += hit ? 1 : 0;
    reachable_hits += hit && is_reachable ? 1 : 0;
    if (hit && f[column(header, "landed")] == "1") within += std::stod(f[column(header, "landing_error_m")]) <= 0.5 ? 1 : 0;
    divergences += f[column(header, "divergence")] == "1" ? 1 : 0;
    misses += std::stoi(f[column(header, "camera_period_misses")]);
  }
  EXPECT_EQ(summary["throws"].get<int>(), 6);
  EXPECT_EQ(summary["reachable_throws"].get<int>(), reachable);
  EXPECT_EQ(summary["hits"].get<int>(), hits);
  ASSERT_GT(reachable, 0);
  EXPECT_DOUBLE_EQ(summary["hit_rate"].get<double>(), static_cast<double>(reachable_hits) / reachable);
  if (hits > 0) {
    EXPECT_DOUBLE_EQ(summary["landing_within_0_5m_rate"].get<double>(), static_cast<double>(within) / hits);
  }
  EXPECT_EQ(summary["divergences"].get<int>(), divergences);
  EXPECT_EQ(summary["divergences"].get<int>(), 0);
  EXPECT_EQ(summary["camera_period_misses"].get<int>(), misses);
  // The candidate model: its measured defaults for the plain scene; it draws no images, so the
  // image figures of perception_measured are null.
  EXPECT_EQ(summary["perception"], "model");
  EXPECT_DOUBLE_EQ(summary["sigma_px"].get<double>(), doggy::experiments::kMeasuredPlainModel.centroid_sigma_px);
  EXPECT_DOUBLE_EQ(summary["occlusion"].get<double>(), doggy::experiments::kMeasuredPlainModel.miss_probability);
  const nlohmann::json& measured = summary["perception_measured"];
  EXPECT_GT(measured["frames"].get<int>(), 0);
  EXPECT_EQ(measured["false_candidates_per_frame"].get<double>(), 0.0);  // the plain scene: the ball alone
  EXPECT_TRUE(measured["ball_miss_rate"].is_null());
  EXPECT_TRUE(measured["centroid_rms_x_px"].is_null());
}

// The default perception is the whole image pipeline: every frame rendered and detected, and the
// image figures of perception_measured filled in (throw 1 of seed 1 is reachable).
TEST_F(PlayCommand, TheDefaultPerceptionIsTheRenderedImages) {
  const auto result = runCli({"play", "--throws", "1", "--seed", "1", "--out", path("out").string()});
  ASSERT_EQ(result.status, 0) << result.err;
  const nlohmann::json summary = nlohmann::json::parse(readFile(path("out") / "summary.json"));
  EXPECT_EQ(summary["perception"], "images");
  const nlohmann::json& measured = summary["perception_measured"];
  EXPECT_GT(measured["whole_ball_images"].get<int>(), 20);
  EXPECT_LT(measured["ball_miss_rate"].get<double>(), 0.1);
  EXPECT_LT(measured["centroid_rms_x_px"].get<double>(), 0.5);
}

TEST_F(PlayCommand, BadInputIsOneLineExitTwoAndNothingWritten) {
  const std::filesystem::path bad_ball = writeFile("ball.yaml", "ball: 3\n");
  // The shipped parameters without their cameras section (the last one of the file).
  const std::string shipped = readFile(std::filesystem::path(DOGGY_SOURCE_DIR) / "robot" / "doggy.yaml");
  const std::filesystem::path no_cameras = writeFile("nocam.yaml", shipped.substr(0, shipped.find("\ncameras:") + 1));
  const std::vector<std::vector<std::string>> cases = {
      {"--throws", "0"},         {"--seed", "-1"},           {"--solver", "magic"},
      {"--scene", "forest"},     {"--perception", "dreams"}, {"--plant", "wooden"},
      {"--firmware", "pil"},     {"--camera-latency-s", "-0.1"}, {"--freeze-at", "0"},
      {"--sigma-px", "0"},       {"--occlusion", "1"},       {"--max-hit-sigma-m", "0"},
      {"--min-update-lead-s", "-1"}, {"--threads", "-1"},    {"--ball", bad_ball.string()},
      {"--params", no_cameras.string()}, {"--config", bad_ball.string()},
      {"--solvers", "tloc,magic"},       {"--solvers", "tloc,tloc"}, {"--solvers", "tloc", "--solver", "tloc"},
      {"--solvers", "tloc,tloc-ls", "--video", "game.mp4"},
  };
  for (const auto& extra : cases) {
    std::vector<std::string> arguments = {"play", "--throws", "2", "--out", path("out").string()};
    arguments.insert(arguments.end(), extra.begin(), extra.end());
    const auto result = runCli(arguments);
    EXPECT_EQ(result.status, 2) << extra[0] << " " << extra.back() << ": " << result.err;
    EXPECT_EQ(doggy::test::countLines(result.err), 1U) << result.err;
    EXPECT_FALSE(std::filesystem::exists(path("out"))) << extra[0];
  }
  const auto without = runCli({"play", "--params", no_cameras.string(), "--out", path("out").string()});
  EXPECT_NE(without.err.find("cameras"), std::string::npos) << without.err;
}

// --solvers: the same throws with each solver, one row each in solvers.csv, every game's rows in
// throws.csv (by solver), summary.json's solvers list; ipopt gets the camera period as deadline.
TEST_F(PlayCommand, SolversPlayTheSameThrowsAndAreComparedInOneTable) {
  const auto result =
      runCli({"play", "--throws", "2", "--seed", "3", "--perception", "model", "--solvers", "tloc,ipopt", "--out",
              path("out").string()});
  ASSERT_EQ(result.status, 0) << result.err;
  const std::vector<std::string> table = splitLines(readFile(path("out") / "solvers.csv"));
  ASSERT_EQ(table.size(), 3U);
  const std::vector<std::string> header = splitFields(table[0]);
  EXPECT_EQ(splitFields(table[1])[column(header, "solver")], "tloc");
  EXPECT_EQ(splitFields(table[1])[column(header, "deadline_s")], "nan");
  EXPECT_EQ(splitFields(table[2])[column(header, "solver")], "ipopt");
  EXPECT_EQ(std::stod(splitFields(table[2])[column(header, "deadline_s")]), 0.02);
  const std::vector<std::string> throws = splitLines(readFile(path("out") / "throws.csv"));
  ASSERT_EQ(throws.size(), 5U);
  const std::vector<std::string> throw_header = splitFields(throws[0]);
  EXPECT_EQ(splitFields(throws[1])[column(throw_header, "solver")], "tloc");
  EXPECT_EQ(splitFields(throws[4])[column(throw_header, "solver")], "ipopt");
  const nlohmann::json summary = nlohmann::json::parse(readFile(path("out") / "summary.json"));
  ASSERT_EQ(summary["solvers"].size(), 2U);
  EXPECT_EQ(summary["solvers"][1]["solver"], "ipopt");
  EXPECT_EQ(summary["solver"], "tloc");
  // The first solver's figures are the summary's top level.
  EXPECT_EQ(summary["hit_rate"], summary["solvers"][0]["hit_rate"]);
}

TEST_F(PlayCommand, HelpHasAnExitStatusParagraph) {
  const auto result = runCli({"play", "--help"});
  EXPECT_EQ(result.status, 0);
  EXPECT_NE(result.out.find("Exit status: 0 success"), std::string::npos);
}

}  // namespace
