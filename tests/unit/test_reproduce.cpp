// `doggy reproduce`, run in-process through runDoggy: table-5.2 in full (both rows: the files,
// report.md with our and the thesis' figures, the summary keys), random-goals shortened with
// --duration (finite mean errors within a loose bound), calibration on a shortened log (the
// sub-commands' folders, the parameter table and the thesis' estimator bounds in report.md, the
// summary keys, --seed reaching the log's noise), all shortened (the index links every part and
// states the total wall time), a calibration that does not identify (exit status 1, everything
// written), and the usage errors (an unknown name lists the
// names, a bad option: exit status 2, nothing written).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "command.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "doggy/robot/parameters.hpp"
#include "support/cli_fixture.hpp"

namespace {

namespace fs = std::filesystem;
using namespace doggy::test;  // runCli, readFile, countLines

// The calibration entry's log in the tests, s: a sixth of the default 60 s, the whole chapter-4
// path in about 5 s (the bearing model is identified from it with every true value within 3 σ).
const char* const kShortCalibrationLog_s = "10";

class DoggyReproduce : public TempFolderTest {
 protected:
  DoggyReproduce() : TempFolderTest("doggy-reproduce") {}
};

TEST_F(DoggyReproduce, Table52WritesReportSummaryCsvsAndPlots) {
  const fs::path out = path("table-5.2");
  const CliResult result = runCli({"reproduce", "table-5.2", "--out", out.string()});
  ASSERT_EQ(result.status, 0) << result.err;
  for (const char* file : {"report.md", "summary.json", "config.yaml", "bearing-not-simulated.csv",
                           "bearing-not-simulated.png", "bearing-simulated.csv", "bearing-simulated.png"}) {
    EXPECT_TRUE(fs::is_regular_file(out / file)) << file;
  }
  const std::string report = readFile(out / "report.md");
  // The thesis' figures of both rows and the note on the estimated parameters.
  for (const char* text : {"(-0.0011, -0.0023, 2.0233)", "(1.7112, 1.7008, 0.0059)", "(-0.0218, -0.0094, 2.0230)",
                           "(1.5557, 1.6203, 0.0487)", "estimates", "never published"}) {
    EXPECT_NE(report.find(text), std::string::npos) << text;
  }
  const nlohmann::json summary = nlohmann::json::parse(readFile(out / "summary.json"));
  for (const char* key : {"command", "name", "doggy_version", "status", "seed", "rows", "wall_time_s"}) {
    EXPECT_TRUE(summary.contains(key)) << key;
  }
  EXPECT_EQ(summary["command"], "reproduce");
  EXPECT_EQ(summary["name"], "table-5.2");
  EXPECT_EQ(summary["status"], "ok");
  ASSERT_EQ(summary["rows"].size(), 2u);
  for (const nlohmann::json& row : summary["rows"]) {
    for (const char* key : {"id", "label", "status", "achieved_position_m", "achieved_velocity_mps",
                            "thesis_position_m", "thesis_velocity_mps", "position_error_m", "velocity_error_mps"}) {
      EXPECT_TRUE(row.contains(key)) << key;
    }
    ASSERT_TRUE(row["achieved_position_m"].is_array());
    // Our figures are in the report too (4 decimals, as the thesis prints them).
    const std::string ours = fmt::format("({:.4f}, {:.4f}, {:.4f})", row["achieved_position_m"][0].get<double>(),
                                         row["achieved_position_m"][1].get<double>(),
                                         row["achieved_position_m"][2].get<double>());
    EXPECT_NE(report.find(ours), std::string::npos) << ours;
    // The task is hit to within a few millimetres in either plant.
    for (std::size_t i = 0; i < 3; ++i) {
      EXPECT_LT(std::abs(row["position_error_m"][i].get<double>()), 0.01) << row["id"];
    }
  }
  EXPECT_NE(result.err.find("row 2/2"), std::string::npos) << result.err;
}

TEST_F(DoggyReproduce, ShortRandomGoalsHaveFiniteBoundedMeanErrors) {
  const fs::path out = path("random-goals");
  const CliResult result =
      runCli({"reproduce", "random-goals", "--out", out.string(), "--duration", "3", "--seed", "1"});
  ASSERT_EQ(result.status, 0) << result.err;
  for (const char* file : {"report.md", "summary.json", "config.yaml", "goals.csv", "random-goals.csv",
                           "random-goals.png"}) {
    EXPECT_TRUE(fs::is_regular_file(out / file)) << file;
  }
  const nlohmann::json summary = nlohmann::json::parse(readFile(out / "summary.json"));
  for (const char* key : {"goals", "mean_abs_position_error_m", "mean_abs_velocity_error_mps", "per_goal"}) {
    EXPECT_TRUE(summary.contains(key)) << key;
  }
  EXPECT_GE(summary["goals"].get<int>(), 2);
  EXPECT_EQ(summary["per_goal"].size(), summary["goals"].get<std::size_t>());
  for (std::size_t i = 0; i < 3; ++i) {
    const double p = summary["mean_abs_position_error_m"][i].get<double>();
    const double v = summary["mean_abs_velocity_error_mps"][i].get<double>();
    EXPECT_TRUE(std::isfinite(p) && std::isfinite(v));
    EXPECT_LT(p, 0.02) << i;  // loose bounds: measured below 0.005 m and 0.15 m/s
    EXPECT_LT(v, 0.5) << i;
  }
  const std::string report = readFile(out / "report.md");
  for (const char* text : {"(0.0043, 0.0031, 0.0032)", "(0.1221, 0.0350, 0.0664)", "estimates"}) {
    EXPECT_NE(report.find(text), std::string::npos) << text;
  }
  // The run's status and its failed solves come first, before any figure.
  EXPECT_EQ(report.find("Status: **ok**: 0 of "), report.find('\n') + 2) << report.substr(0, 300);
  EXPECT_EQ(summary["failed_solves"], 0);
  EXPECT_EQ(summary["solver"], "tloc");
}

// --seeds A-B: one run per seed, each seed's status, failed solves and limit figures in
// seeds.csv, summary.json and report.md, whose first lines say how many seeds and solves failed.
// Seeds 1-3 are all ok since the thesis TLOC damps its diverging steps (issue 15; seed 3 had a
// failed solve before). With one RK4 substep per sample tloc-ls's solves fail: every failed seed
// and solve must be reported, not hidden behind the mean errors.
TEST_F(DoggyReproduce, RandomGoalsOverSeedsReportEverySeedAndItsFailedSolves) {
  const fs::path out = path("seeds");
  const CliResult result =
      runCli({"reproduce", "random-goals", "--seeds", "1-3", "--duration", "4", "--out", out.string()});
  EXPECT_EQ(result.status, 0) << result.err;
  const std::string csv = readFile(out / "seeds.csv");
  EXPECT_EQ(countLines(csv), 4u) << csv;
  EXPECT_NE(csv.find("\n3,ok,200,0,"), std::string::npos) << csv;
  const nlohmann::json summary = nlohmann::json::parse(readFile(out / "summary.json"));
  EXPECT_EQ(summary["status"], "ok");
  EXPECT_EQ(summary["failed_seeds"], 0);
  ASSERT_EQ(summary["per_seed"].size(), 3u);
  EXPECT_EQ(summary["per_seed"][2]["seed"], 3);
  EXPECT_NE(readFile(out / "report.md").find("Status: **ok**: 0 of 3 seeds failed, 0 solves failed in all"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(out / "random-goals.csv"));  // the per-seed runs' files are not kept

  std::string text = readFile(doggy::problems::defaultBattingConfigFile());
  const std::size_t at = text.find("substeps: 2");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 11, "substeps: 1");
  const fs::path config = path("one-substep.yaml");
  std::ofstream(config) << text;
  const fs::path failing = path("failing-seeds");
  const CliResult failed = runCli({"reproduce", "random-goals", "--seeds", "1-2", "--duration", "1", "--solver",
                                   "tloc-ls", "--config", config.string(), "--out", failing.string()});
  EXPECT_EQ(failed.status, doggy::experiments::kExitFailure) << failed.err;
  const nlohmann::json failures = nlohmann::json::parse(readFile(failing / "summary.json"));
  EXPECT_EQ(failures["status"], "failure");
  EXPECT_EQ(failures["failed_seeds"], 2);
  EXPECT_GT(failures["failed_solves"].get<int>(), 0);
  const std::string report = readFile(failing / "report.md");
  EXPECT_NE(report.find("Status: **failure**: 2 of 2 seeds failed, "), std::string::npos) << report.substr(0, 400);
}

// Seed 53's eleventh goal lies near the roll limit: with w_x = 100 the thesis TLOC planned the
// roll 31 mrad past its range and the plant went there; w_x = 1000 keeps it inside.
TEST_F(DoggyReproduce, TheThesisTlocKeepsTheRollRangeOnSeed53) {
  const fs::path out = path("seed-53");
  const CliResult result = runCli({"reproduce", "random-goals", "--seed", "53", "--out", out.string()});
  EXPECT_EQ(result.status, 0) << result.err;
  const nlohmann::json summary = nlohmann::json::parse(readFile(out / "summary.json"));
  EXPECT_EQ(summary["status"], "ok");
  EXPECT_EQ(summary["max_joint_limit_excess_rad"].get<double>(), 0.0);
  EXPECT_EQ(summary["policy_guard"]["refused_policies"], 0);
}

// Seed 78's first goal: the thesis' four iterations from u = 0 leave a 347 N m feed-forward
// (> 10 τ_lim) that the guard refuses. With no policy yet to fall back on the loop used to hold
// the pose, and the run failed; now it solves again, with four times the iterations, while the
// robot waits at rest.
TEST_F(DoggyReproduce, ARefusedFirstPolicyIsSolvedAgainNotHeld) {
  const fs::path out = path("seed-78");
  const CliResult result =
      runCli({"reproduce", "random-goals", "--seed", "78", "--duration", "1", "--out", out.string()});
  EXPECT_EQ(result.status, 0) << result.err;
  const nlohmann::json summary = nlohmann::json::parse(readFile(out / "summary.json"));
  EXPECT_EQ(summary["status"], "ok");
  EXPECT_EQ(summary["policy_guard"]["first_policy_resolves"], 1);
  EXPECT_EQ(summary["policy_guard"]["refused_policies"], 0);
  EXPECT_EQ(summary["policy_guard"]["hold_pose_entries"], 0);
}

TEST_F(DoggyReproduce, BadSeedRangesAndSolversWriteNothing) {
  const fs::path out = path("bad-seeds");
  for (const std::vector<std::string>& arguments :
       {std::vector<std::string>{"reproduce", "random-goals", "--seeds", "5-3"},
        {"reproduce", "random-goals", "--seeds", "0-1000"},
        {"reproduce", "random-goals", "--seeds", "a-b"},
        {"reproduce", "random-goals", "--seeds", "-3"},
        {"reproduce", "random-goals", "--seeds", "1-99999999999999999999999"},
        {"reproduce", "table-5.1", "--seeds", "1-2"},
        {"reproduce", "random-goals", "--solver", "tlocc"},
        {"reproduce", "table-5.1", "--solver", "tloc-ls"}}) {
    std::vector<std::string> with_out = arguments;
    with_out.insert(with_out.end(), {"--out", out.string()});
    const CliResult result = runCli(with_out);
    EXPECT_EQ(result.status, doggy::experiments::kExitUsage) << arguments[3];
    EXPECT_EQ(countLines(result.err), 1u) << result.err;
    EXPECT_FALSE(fs::exists(out)) << arguments[3];
  }
}

TEST_F(DoggyReproduce, CalibrationWritesTheChapter4FiguresAndSummary) {
  const fs::path out = path("calibration");
  // A shortened log keeps the test quick; the default (60 s) is what `doggy reproduce all` runs.
  const CliResult result =
      runCli({"reproduce", "calibration", "--out", out.string(), "--duration", kShortCalibrationLog_s, "--seed", "3"});
  ASSERT_EQ(result.status, 0) << result.err;
  for (const char* file : {"report.md", "summary.json", "config.yaml", "simulate/log.csv", "simulate/summary.json",
                           "calibrate/summary.json", "calibrate/parameters.yaml", "calibrate/validation.png",
                           "calibrate/estimator.png"}) {
    EXPECT_TRUE(fs::is_regular_file(out / file)) << file;
  }
  const nlohmann::json summary = nlohmann::json::parse(readFile(out / "summary.json"));
  for (const char* key : {"command", "name", "doggy_version", "status", "seed", "message", "model", "duration_s",
                          "perturb", "effects", "simulate", "calibrate", "parameters", "max_relative_error",
                          "max_abs_z_score", "within_3_sigma", "validation", "estimator",
                          "thesis_estimator_position_max_deg", "thesis_estimator_velocity_max_deg_per_s",
                          "thesis_bearing_range_deg", "wall_time_s"}) {
    EXPECT_TRUE(summary.contains(key)) << key;
  }
  EXPECT_EQ(summary["command"], "reproduce");
  EXPECT_EQ(summary["name"], "calibration");
  EXPECT_EQ(summary["status"], "ok");
  EXPECT_EQ(summary["seed"], 3);
  EXPECT_EQ(summary["model"], "bearing");
  EXPECT_DOUBLE_EQ(summary["perturb"].get<double>(), 0.2);
  EXPECT_EQ(summary["calibrate"]["identified"], true);
  // The seed is the log's noise seed: the simulate command ran with it.
  const nlohmann::json simulated = nlohmann::json::parse(readFile(out / "simulate" / "summary.json"));
  EXPECT_EQ(simulated["seed"], 3);
  EXPECT_EQ(simulated["effects"]["coriolis"], false);
  EXPECT_EQ(simulated["effects"]["sensor_noise"], true);
  EXPECT_DOUBLE_EQ(simulated["duration_s"].get<double>(), summary["duration_s"].get<double>());
  // One row per estimated parameter, as calibrate/summary.json lists them.
  const nlohmann::json calibrated = nlohmann::json::parse(readFile(out / "calibrate" / "summary.json"));
  ASSERT_EQ(summary["parameters"].size(), calibrated["parameters"].size());
  for (const nlohmann::json& row : summary["parameters"]) {
    for (const char* key : {"name", "true_value", "initial_value", "value", "standard_deviation", "relative_error",
                            "z_score"}) {
      EXPECT_TRUE(row.contains(key)) << key;
    }
    EXPECT_TRUE(calibrated["parameters"].contains(row["name"].get<std::string>())) << row["name"];
  }
  EXPECT_TRUE(summary["estimator"]["vs_truth"].contains("position_max_deg"));
  const std::string report = readFile(out / "report.md");
  for (const char* text : {"| parameter | true | initial | estimate | σ | relative error |", "k_pwm", "0.041", "0.2",
                           "calibrate/validation.png", "calibrate/estimator.png", "seed 3", "--perturb 0.2",
                           "estimates"}) {
    EXPECT_NE(report.find(text), std::string::npos) << text;
  }
  const std::string config = readFile(out / "config.yaml");
  EXPECT_NE(config.find("sensor_noise_seed: 3"), std::string::npos) << config;
}

TEST_F(DoggyReproduce, AllLinksEveryPartAndStatesTheTotalWallTime) {
  const fs::path out = path("all");
  // --duration shortens random-goals and the calibration log alike, --throws the open campus.
  const CliResult result =
      runCli({"reproduce", "all", "--out", out.string(), "--duration", "2", "--throws", "2"});
  ASSERT_EQ(result.status, 0) << result.err;
  const std::string index = readFile(out / "report.md");
  const nlohmann::json summary = nlohmann::json::parse(readFile(out / "summary.json"));
  ASSERT_EQ(summary["parts"].size(), 7u);
  for (const char* part : {"table-5.1", "table-5.2", "table-5.3", "random-goals", "calibration", "open-campus", "delay"}) {
    EXPECT_NE(index.find(fmt::format("[{0}]({0}/report.md)", part)), std::string::npos) << part;
    EXPECT_TRUE(fs::is_regular_file(out / part / "report.md")) << part;
    EXPECT_TRUE(fs::is_regular_file(out / part / "summary.json")) << part;
  }
  EXPECT_TRUE(fs::is_regular_file(out / "calibration" / "calibrate" / "estimator.png"));
  EXPECT_NE(index.find("Total wall time: "), std::string::npos) << index;
  EXPECT_EQ(summary["status"], "ok");
  EXPECT_TRUE(summary["wall_time_s"].is_number());
}

// The Open Campus day: a short game's report sets the figures beside the thesis' account, and
// summary.json agrees with throws.csv's rows.
TEST_F(DoggyReproduce, OpenCampusReportsTheGameBesideTheThesisAccount) {
  const fs::path out = path("open-campus");
  const CliResult result = runCli({"reproduce", "open-campus", "--throws", "6", "--out", out.string()});
  ASSERT_EQ(result.status, 0) << result.err;
  const std::string report = readFile(out / "report.md");
  for (const char* text : {"a great amount of ball hits", "Most balls were hit back randomly", "leaves", "7 hours"}) {
    EXPECT_NE(report.find(text), std::string::npos) << text;
  }
  const nlohmann::json summary = nlohmann::json::parse(readFile(out / "summary.json"));
  EXPECT_EQ(summary["name"], "open-campus");
  EXPECT_EQ(summary["throws"].get<int>(), 6);
  EXPECT_EQ(splitLines(readFile(out / "throws.csv")).size(), 7u);
  EXPECT_EQ(runCli({"reproduce", "table-5.1", "--throws", "3", "--out", path("t").string()}).status,
            doggy::experiments::kExitUsage);
  EXPECT_EQ(runCli({"reproduce", "open-campus", "--throws", "0", "--out", path("t").string()}).status,
            doggy::experiments::kExitUsage);
  EXPECT_FALSE(fs::exists(path("t")));
}

TEST_F(DoggyReproduce, ACalibrationThatDoesNotIdentifyExitsOneWithEverythingWritten) {
  // A bearing with (almost) no damping: the log does not excite d_b, which the calibration drives
  // to 0 where JᵀJ is singular, so the model is not identified.
  std::string parameters = readFile(doggy::robot::defaultParameterFile());
  const std::string damping = "damping_Nms_per_rad: [8.0, 8.0]";
  const std::size_t at = parameters.find(damping);
  ASSERT_NE(at, std::string::npos) << "the bearing damping of robot/doggy.yaml moved";
  parameters.replace(at, damping.size(), "damping_Nms_per_rad: [1.0e-6, 1.0e-6]");
  const fs::path params = path("undamped-bearing.yaml");
  std::ofstream(params) << parameters;
  const fs::path out = path("not-identified");
  const CliResult result =
      runCli({"reproduce", "calibration", "--params", params.string(), "--duration", "2", "--out", out.string()});
  EXPECT_EQ(result.status, doggy::experiments::kExitFailure) << result.err;
  for (const char* file : {"report.md", "summary.json", "config.yaml", "simulate/log.csv", "calibrate/summary.json"}) {
    EXPECT_TRUE(fs::is_regular_file(out / file)) << file;
  }
  EXPECT_FALSE(fs::exists(out / "calibrate" / "parameters.yaml"));
  const nlohmann::json summary = nlohmann::json::parse(readFile(out / "summary.json"));
  EXPECT_EQ(summary["status"], "failure");
  EXPECT_EQ(summary["calibrate"]["identified"], false);
  EXPECT_EQ(summary["calibrate"]["exit_status"], doggy::experiments::kExitFailure);
  EXPECT_FALSE(summary["message"].get<std::string>().empty());
  const std::string report = readFile(out / "report.md");
  EXPECT_NE(report.find("**failure**"), std::string::npos) << report;
  EXPECT_EQ(report.find("calibrate/estimator.png"), std::string::npos) << "a link to a figure that is not there";
}

TEST_F(DoggyReproduce, ABadCalibrationOptionWritesNothing) {
  const fs::path out = path("bad-calibration");
  for (const std::vector<std::string>& arguments :
       {std::vector<std::string>{"reproduce", "calibration", "--duration", "-1", "--out", out.string()},
        std::vector<std::string>{"reproduce", "calibration", "--params", path("missing.yaml").string(), "--out",
                                 out.string()}}) {
    const CliResult result = runCli(arguments);
    EXPECT_EQ(result.status, doggy::experiments::kExitUsage) << result.err;
    EXPECT_EQ(countLines(result.err), 1u) << result.err;
    EXPECT_FALSE(fs::exists(out));
  }
}

TEST_F(DoggyReproduce, AnUnknownNameListsTheNames) {
  const fs::path out = path("nope");
  const CliResult result = runCli({"reproduce", "table-9.9", "--out", out.string()});
  EXPECT_EQ(result.status, doggy::experiments::kExitUsage);
  EXPECT_EQ(countLines(result.err), 1u) << result.err;
  for (const char* name : {"table-5.1", "table-5.2", "table-5.3", "random-goals", "calibration", "open-campus", "delay", "all"}) {
    EXPECT_NE(result.err.find(name), std::string::npos) << result.err;
  }
  EXPECT_FALSE(fs::exists(out));
  EXPECT_EQ(runCli({"reproduce", "random-goals", "--duration", "0", "--out", out.string()}).status,
            doggy::experiments::kExitUsage);
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
