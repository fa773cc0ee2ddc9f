// `doggy tune` end to end (experiments/command_line/tune_command.hpp) on the tiny tuning: its start
// objective recomputed independently from `doggy bench`'s results.csv on the same tasks, the best
// row of history.csv is the result in summary.json and weights.yaml (which the batting config
// loader reads back), the search does not depend on --jobs, and user errors exit 2 with nothing
// written. (The file's checks and the objective's formula: test_tune_config.)
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "support/cli_fixture.hpp"

namespace {

namespace fs = std::filesystem;
using namespace doggy::test;

const fs::path kTuneFolder = fs::path(DOGGY_SOURCE_DIR) / "experiments" / "tune";
const fs::path kTiny = kTuneFolder / "tiny.yaml";

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

class DoggyTune : public TempFolderTest {
 protected:
  DoggyTune() : TempFolderTest("doggy-tune") {}

  CliResult tune(const fs::path& out, std::vector<std::string> extra = {}, const fs::path& config = kTiny) const {
    std::vector<std::string> arguments = {"tune", "--config", config.string(), "--out", out.string()};
    arguments.insert(arguments.end(), extra.begin(), extra.end());
    return runCli(arguments);
  }
};

/// The column `name` of a CSV file's rows, as numbers.
std::vector<double> column(const std::string& csv, const std::string& name) {
  const std::vector<std::string> lines = splitLines(csv);
  const std::vector<std::string> header = splitFields(lines.at(0));
  const auto at = static_cast<std::size_t>(std::find(header.begin(), header.end(), name) - header.begin());
  EXPECT_LT(at, header.size()) << name;
  std::vector<double> values;
  for (std::size_t i = 1; i < lines.size(); ++i) values.push_back(std::stod(splitFields(lines[i]).at(at)));
  return values;
}

TEST_F(DoggyTune, TheTinyTuningWritesTheBestOfItsHistoryAndJudgesItOnTheHeldOutTasks) {
  const CliResult result = tune(path("out"));
  ASSERT_EQ(result.status, doggy::experiments::kExitOk) << result.err;
  const nlohmann::json summary = nlohmann::json::parse(readFile(path("out") / "summary.json"));
  EXPECT_EQ(summary["status"], "ok");
  EXPECT_EQ(summary["algorithm"], "cobyla");
  EXPECT_EQ(summary["evaluations"], 6);

  // The best row of the history is the result (history.csv holds 9 significant digits).
  const auto close = [](double a, double b) { return std::abs(a - b) <= 1e-8 * std::abs(b); };
  const std::string history = readFile(path("out") / "history.csv");
  const std::vector<double> objectives = column(history, "objective");
  ASSERT_EQ(objectives.size(), 6u);
  const auto best = static_cast<std::size_t>(std::min_element(objectives.begin(), objectives.end()) - objectives.begin());
  EXPECT_TRUE(close(summary["training"]["tuned"]["objective"].get<double>(), objectives[best]));
  const auto weights = doggy::problems::loadBattingConfig(path("out") / "weights.yaml");
  EXPECT_DOUBLE_EQ(weights.weights.hit_position_per_m2, summary["parameters"]["w_p"]["tuned"].get<double>());
  EXPECT_DOUBLE_EQ(weights.weights.torque_per_Nm2, summary["parameters"]["w_u"]["tuned"].get<double>());
  EXPECT_TRUE(close(weights.weights.hit_position_per_m2, column(history, "w_p")[best]));
  EXPECT_TRUE(close(weights.weights.torque_per_Nm2, column(history, "w_u")[best]));
  // The first evaluation is the start (the shipped weights, inside the ranges).
  EXPECT_DOUBLE_EQ(column(history, "w_p")[0], 1e7);
  EXPECT_DOUBLE_EQ(column(history, "w_u")[0], 1e-3);

  // The start's training objective, recomputed from doggy bench's results on the same tasks.
  const CliResult bench = runCli({"bench", "--tasks", (fs::path(DOGGY_SOURCE_DIR) / "experiments/sweeps/tiny-tasks.csv").string(),
                                  "--solvers", "tloc", "--repeats", "1", "--out", path("bench").string()});
  // task-001's open-loop policy at the shipped weights plans the pitch 0.57 rad past its range (as
  // the plant ran it before the policy guard: 0.57 rad, 710 N m, |Δp| 290 mm); the guard refuses
  // it, the robot holds its pose: the row is unsuccessful, and bench, whose runs all ran, exits 0.
  ASSERT_EQ(bench.status, doggy::experiments::kExitOk) << bench.err;
  EXPECT_NE(bench.err.find("the policy guard refused 1 of 1 policies"), std::string::npos) << bench.err;
  const std::string results = readFile(path("bench") / "results.csv");
  const std::vector<double> dp = column(results, "position_error_m"), dv = column(results, "velocity_error_mps"),
                            torque = column(results, "plant_max_torque_over_limit_Nm"),
                            joint = column(results, "plant_max_joint_limit_violation_rad");
  const std::vector<double> success = column(results, "success");
  double expected = 0.0;
  for (std::size_t i = 0; i < dp.size(); ++i) {
    // An unsuccessful run scores the miss (tune_config.hpp: 0.1 m, 1 m/s).
    const double position_m = success[i] > 0.5 ? dp[i] : 0.1, velocity_mps = success[i] > 0.5 ? dv[i] : 1.0;
    expected += position_m / 1e-3 + velocity_mps / 1e-2 + torque[i] + 1e3 * joint[i];
  }
  expected /= static_cast<double>(dp.size());
  EXPECT_NEAR(summary["training"]["start"]["objective"].get<double>(), expected, 1e-6 * expected);
  EXPECT_NEAR(objectives[0], expected, 1e-6 * expected);

  // Held out: both weight sets on the two held-out tasks, and the ratio of their objectives.
  EXPECT_EQ(summary["held_out"]["start"]["evaluations"], 2);
  EXPECT_EQ(summary["held_out"]["tuned"]["evaluations"], 2);
  EXPECT_NEAR(summary["held_out_improvement"].get<double>(),
              summary["held_out"]["start"]["objective"].get<double>() /
                  summary["held_out"]["tuned"]["objective"].get<double>(),
              1e-12);
  for (const char* file : {"report.md", "tune.png", "tune.dat", "tune.gp"}) {
    EXPECT_TRUE(fs::exists(path("out") / file)) << file;
  }
}

// evaluation: game: the start's training objective is the documented formula over what `doggy
// play` measures on the same throws (an independent path), and the figures are the game's.
TEST_F(DoggyTune, AGameTuningScoresTheGameDoggyPlayMeasures) {
  const CliResult result = tune(path("out"), {}, kTuneFolder / "tiny-game.yaml");
  ASSERT_EQ(result.status, doggy::experiments::kExitOk) << result.err;
  const nlohmann::json summary = nlohmann::json::parse(readFile(path("out") / "summary.json"));
  EXPECT_EQ(summary["evaluation"], "game");
  EXPECT_EQ(summary["evaluations"], 2);
  EXPECT_EQ(summary["game"]["held_out_seed"], 4);
  const nlohmann::json& start = summary["training"]["start"];
  for (const char* name : {"objective", "throws", "reachable_throws", "hit_rate", "landing_within_0_5m_rate",
                           "median_landing_error_m", "divergences"}) {
    EXPECT_TRUE(start.contains(name)) << name;
  }
  const CliResult play = runCli({"play", "--throws", "3", "--seed", "3", "--perception", "model", "--out", path("play").string()});
  ASSERT_EQ(play.status, 0) << play.err;
  const nlohmann::json game = nlohmann::json::parse(readFile(path("play") / "summary.json"));
  ASSERT_GT(game["reachable_throws"].get<int>(), 0);
  EXPECT_EQ(start["hit_rate"], game["hit_rate"]);
  EXPECT_EQ(start["median_landing_error_m"], game["median_landing_error_m"]);
  // j = (1 − hit rate)/0.01 + median landing error/0.01 m + 1000 · divergences/throws
  const double expected = (1.0 - game["hit_rate"].get<double>()) / 0.01 +
                          game["median_landing_error_m"].get<double>() / 0.01 +
                          1000.0 * game["divergences"].get<double>() / 3.0;
  EXPECT_NEAR(start["objective"].get<double>(), expected, 1e-9 * expected);
  const std::string history = readFile(path("out") / "history.csv");
  EXPECT_NEAR(column(history, "objective")[0], expected, 1e-8 * expected);
  EXPECT_EQ(column(history, "hit_rate").size(), 2U);
  EXPECT_EQ(summary["held_out"]["start"]["throws"], 3);
  EXPECT_NE(readFile(path("out") / "report.md").find("held-out throws"), std::string::npos);
}

TEST_F(DoggyTune, TheSearchDoesNotDependOnTheJobCount) {
  ASSERT_EQ(tune(path("one"), {"--jobs", "1"}).status, doggy::experiments::kExitOk);
  ASSERT_EQ(tune(path("two"), {"--jobs", "2"}).status, doggy::experiments::kExitOk);
  EXPECT_EQ(column(readFile(path("one") / "history.csv"), "objective"),
            column(readFile(path("two") / "history.csv"), "objective"));
  EXPECT_EQ(readFile(path("one") / "weights.yaml"), readFile(path("two") / "weights.yaml"));
}

TEST_F(DoggyTune, UserErrorsExitTwoAndWriteNothing) {
  const auto expectUsage = [this](const CliResult& result, const std::string& fragment) {
    EXPECT_EQ(result.status, doggy::experiments::kExitUsage) << result.err;
    EXPECT_EQ(countLines(result.err), 1u) << result.err;
    EXPECT_NE(result.err.find(fragment), std::string::npos) << result.err;
    EXPECT_FALSE(fs::exists(path("out"))) << result.err;
  };
  expectUsage(tune(path("out"), {}, path("missing.yaml")), "cannot open tune file");
  expectUsage(tune(path("out"), {"--jobs", "-1"}), "--jobs");
  // The tiny tuning's file, its task sets by absolute path: it is written into the temporary folder.
  const std::string anywhere =
      replaced(replaced(readFile(kTiny), "../sweeps/tiny-tasks.csv", (kTuneFolder / "../sweeps/tiny-tasks.csv").string()),
               "tiny-held-out.csv", (kTuneFolder / "tiny-held-out.csv").string());
  const std::string one_parameter = replaced(anywhere, "  - name: w_u\n    range: [1.0e-4, 1.0e-1]\n    scale: log\n", "");
  const fs::path one = writeFile("one.yaml", replaced(one_parameter, "algorithm: cobyla", "algorithm: bobyqa"));
  expectUsage(tune(path("out"), {}, one), "bobyqa needs at least two parameters");
  const fs::path bad = writeFile("bad.yaml", replaced(anywhere, "name: w_p", "name: w_q"));
  expectUsage(tune(path("out"), {}, bad), "unknown parameter 'w_q'");
}

}  // namespace
