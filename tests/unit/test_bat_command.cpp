// `doggy bat`, run in-process through runDoggy: a short closed-loop run of the thesis task into a
// temporary folder (exit status 0, the result files, the summary keys, the CSV layouts, the
// config.yaml round trip of the batting config), a short wait run, the --help text, and the
// user errors (bad task, malformed task flags, bad config or parameter file, bad durations):
// exit status 2, one line "doggy bat: …", nothing written.
//
// To stay fast, the runs use the shipped batting config with a 0.8 s horizon (written into the
// temporary folder and passed with --config) and end 0.1 s after t_d.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <stdlib.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cli.hpp"
#include "command.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "support/cli_fixture.hpp"
#include "task_options.hpp"

namespace {

namespace fs = std::filesystem;

using namespace doggy::test;  // runCli, readFile, splitLines, splitFields, countLines

class DoggyBat : public doggy::test::TempFolderTest {
 protected:
  DoggyBat() : TempFolderTest("doggy-bat") {}

  void SetUp() override {
    TempFolderTest::SetUp();
    doggy::problems::BattingConfig config =
        doggy::problems::loadBattingConfig(doggy::problems::defaultBattingConfigFile());
    config.horizon_s = 0.8;
    config_file_ = writeFile("short.yaml", doggy::problems::formatBattingConfig(config));
  }

  /// `doggy bat` into `out` with `extra` and, unless `extra` sets them, the short config and run.
  CliResult runBat(const fs::path& out, const std::vector<std::string>& extra = {}) const {
    std::vector<std::string> arguments = {"bat", "--out", out.string()};
    const auto given = [&extra](const char* option) {
      return std::find(extra.begin(), extra.end(), option) != extra.end();
    };
    if (!given("--config")) {
      arguments.push_back("--config");
      arguments.push_back(config_file_.string());
    }
    if (!given("--duration")) {
      arguments.push_back("--duration");
      arguments.push_back("0.7");
    }
    arguments.insert(arguments.end(), extra.begin(), extra.end());
    return runCli(arguments);
  }

  /// A user error: exit status 2, exactly one line "doggy bat: …" containing `fragment`, and
  /// no output folder.
  void expectUsageError(const std::vector<std::string>& extra, const std::string& fragment) const {
    const fs::path out = path("rejected");
    const CliResult result = runBat(out, extra);
    EXPECT_EQ(result.status, doggy::experiments::kExitUsage) << result.err;
    EXPECT_EQ(countLines(result.err), 1u) << result.err;
    EXPECT_EQ(result.err.rfind("doggy bat: ", 0), 0u) << result.err;
    EXPECT_NE(result.err.find(fragment), std::string::npos) << "expected '" << fragment << "' in " << result.err;
    EXPECT_FALSE(fs::exists(out)) << "an output folder was created for " << result.err;
  }

  fs::path config_file_;
};

// --- a short run, end to end -----------------------------------------------------------------

TEST_F(DoggyBat, WritesConfigCsvSummaryAndPlot) {
  const fs::path out = path("out/nested");
  const CliResult result = runBat(out);
  ASSERT_EQ(result.status, 0) << result.err;
  for (const char* file :
       {"config.yaml", "trajectory.csv", "solves.csv", "summary.json", "bat.png", "bat.dat", "bat.gp"}) {
    EXPECT_TRUE(fs::is_regular_file(out / file)) << file;
  }
  for (const fs::directory_entry& entry : fs::directory_iterator(out)) {
    const std::string name = entry.path().filename().string();
    if (name != ".doggy-outputs") {
      EXPECT_NE(name.front(), '.') << "temporary file left: " << entry.path();
    }
  }

  // summary.json: the documented keys, in order, and the thesis task at its defaults.
  const nlohmann::json summary = nlohmann::json::parse(readFile(out / "summary.json"));
  for (const char* key :
       {"command", "doggy_version", "status", "message", "task", "solver", "mode", "plant", "model", "delay_samples",
        "update_period_samples", "seed", "sample_time_s", "horizon_s", "duration_s", "samples", "hit_sample",
        "achieved_position_m", "achieved_velocity_mps", "position_error_m", "velocity_error_mps",
        "position_error_norm_m", "velocity_error_norm_mps", "max_torque_over_limit_nm", "torque_limit_nm",
        "min_joint_limit_margin_rad", "solve_time_s", "solve_time_max_s", "solve_time_total_s", "solves",
        "failed_solves", "iterations_total", "wall_time_s"}) {
    EXPECT_TRUE(summary.contains(key)) << key;
  }
  EXPECT_EQ(summary["command"], "bat");
  EXPECT_EQ(summary["status"], "ok") << summary["message"];
  EXPECT_EQ(summary["solver"], "tloc");
  EXPECT_EQ(summary["mode"], "mpc");
  EXPECT_EQ(summary["plant"], "nominal");
  EXPECT_EQ(summary["model"]["belt_damping"], true);
  EXPECT_EQ(summary["model"]["coulomb_friction"], true);
  EXPECT_EQ(summary["task"]["kind"], "hit");
  EXPECT_DOUBLE_EQ(summary["task"]["hit_time_s"].get<double>(), 0.6);
  EXPECT_EQ(summary["task"]["position_m"], nlohmann::json::array({0.0, 0.0, 2.0233}));
  EXPECT_EQ(summary["task"]["velocity_mps"], nlohmann::json::array({1.7629, 1.7629, 0.0}));
  EXPECT_EQ(summary["hit_sample"], 150);
  EXPECT_EQ(summary["samples"], 176);
  EXPECT_EQ(summary["solves"], 35);
  EXPECT_EQ(summary["failed_solves"], 0);
  for (const char* key : {"achieved_position_m", "achieved_velocity_mps", "position_error_m", "velocity_error_mps"}) {
    ASSERT_TRUE(summary[key].is_array()) << key;
    EXPECT_EQ(summary[key].size(), 3u) << key;
  }
  for (int i = 0; i < 3; ++i) {
    const auto index = static_cast<std::size_t>(i);
    EXPECT_NEAR(summary["position_error_m"][index].get<double>(),
                summary["achieved_position_m"][index].get<double>() -
                    summary["task"]["position_m"][index].get<double>(),
                1e-12);
  }
  EXPECT_LT(summary["position_error_norm_m"].get<double>(), 3e-3);
  EXPECT_LT(summary["velocity_error_norm_mps"].get<double>(), 0.015);
  EXPECT_GE(summary["max_torque_over_limit_nm"].get<double>(), 0.0);
  EXPECT_GT(summary["min_joint_limit_margin_rad"].get<double>(), 0.0);
  EXPECT_GT(summary["solve_time_s"].get<double>(), 0.0);
  EXPECT_GE(summary["solve_time_max_s"].get<double>(), summary["solve_time_s"].get<double>());

  // trajectory.csv: one row per sample from t = 0, named columns with units; the hit row holds
  // the achieved head position.
  const std::vector<std::string> rows = splitLines(readFile(out / "trajectory.csv"));
  ASSERT_EQ(rows.size(), 177u);
  const std::vector<std::string> header = splitFields(rows[0]);
  ASSERT_EQ(header.size(), 1u + 16u + 15u + 6u + 3u + 12u + 1u);
  EXPECT_EQ(header[0], "time_s");
  for (const char* column : {"q1_rad", "dtheta3_rad_per_s", "torque_command_1_Nm", "pwm_command_2",
                             "pwm_applied_3", "current_1_A", "motor_torque_2_Nm", "head_x_m", "head_vz_mps",
                             "policy_solve", "policy_index"}) {
    EXPECT_NE(std::find(header.begin(), header.end(), column), header.end()) << column;
  }
  const std::vector<std::string> hit_row = splitFields(rows[151]);
  ASSERT_EQ(hit_row.size(), header.size());
  EXPECT_NEAR(std::stod(hit_row[0]), 0.6, 1e-9);
  const auto head_x = static_cast<std::size_t>(std::find(header.begin(), header.end(), "head_x_m") - header.begin());
  EXPECT_NEAR(std::stod(hit_row[head_x]), summary["achieved_position_m"][0].get<double>(), 1e-8);

  // solves.csv: one row per camera period.
  const std::vector<std::string> solves = splitLines(readFile(out / "solves.csv"));
  ASSERT_EQ(solves.size(), 36u);
  EXPECT_EQ(solves[0].rfind("solve,sample,time_s,task,hit_time_s,status,applied,iterations,solve_time_s,cost", 0),
            0u);
  EXPECT_EQ(splitFields(solves[1])[5], "max iterations");  // the thesis' four iterations
  EXPECT_EQ(splitFields(solves[35])[3], "wait");            // after t_d the task is "wait"

  // config.yaml: valid YAML with the resolved options; its batting config reads back.
  const YAML::Node config = YAML::LoadFile((out / "config.yaml").string());
  EXPECT_EQ(config["command"].as<std::string>(), "bat");
  EXPECT_EQ(config["options"]["solver"].as<std::string>(), "tloc");
  EXPECT_EQ(config["options"]["mode"].as<std::string>(), "mpc");
  EXPECT_DOUBLE_EQ(config["options"]["t_d_s"].as<double>(), 0.6);
  EXPECT_TRUE(config["robot_parameters"].IsMap());
  YAML::Emitter batting;
  batting << config["batting_config"];
  const doggy::problems::BattingConfig reread =
      doggy::problems::parseBattingConfig(batting.c_str(), "config.yaml batting_config");
  EXPECT_DOUBLE_EQ(reread.horizon_s, 0.8);

  // The progress log names the errors.
  EXPECT_NE(result.err.find("position error"), std::string::npos) << result.err;
}

TEST_F(DoggyBat, WaitRunsWithoutAHit) {
  const fs::path out = path("wait");
  const CliResult result = runBat(out, {"--wait", "--duration", "0.1", "--mode", "open-loop"});
  ASSERT_EQ(result.status, 0) << result.err;
  const nlohmann::json summary = nlohmann::json::parse(readFile(out / "summary.json"));
  EXPECT_EQ(summary["status"], "ok");
  EXPECT_EQ(summary["task"]["kind"], "wait");
  EXPECT_TRUE(summary["hit_sample"].is_null());
  EXPECT_TRUE(summary["position_error_m"].is_null());
  EXPECT_EQ(summary["solves"], 1);
  // Waiting at rest stays at rest.
  EXPECT_NEAR(summary["min_joint_limit_margin_rad"].get<double>(), 35.0 * 3.14159265358979 / 180.0, 1e-3);
}

TEST_F(DoggyBat, HelpDocumentsEveryOptionWithUnitsAndDefaults) {
  const CliResult result = runCli({"bat", "--help"});
  EXPECT_EQ(result.status, 0);
  for (const char* text :
       {"--params", "--out", "--config", "--t-d", "--p-d", "--v-d", "--wait", "--solver", "--mode",
        "--delay-samples", "--delay-compensation", "--solve-deadline-s", "--plant", "--model-damping", "--model-friction", "--duration", "--seed",
        "default: doggy-out/bat", "default: 0.6", "default: 0,0,2.0233", "default: 1.7629,1.7629,0",
        "default: tloc", "default: mpc", "default: nominal", "default: on", "in s", "in m", "in m/s",
        "trajectory.csv", "solves.csv", "summary.json", "bat.png", "Exit status"}) {
    EXPECT_NE(result.out.find(text), std::string::npos) << text;
  }
  const CliResult top = runCli({"--help"});
  EXPECT_NE(top.out.find("bat"), std::string::npos);
}

// --- user errors -----------------------------------------------------------------------------

TEST_F(DoggyBat, AnUnreachableTaskIsAUsageError) {
  expectUsageError({"--p-d", "0,0,2.5"}, "task: p_d = (0, 0, 2.5) m is");
  expectUsageError({"--v-d", "0,0,1"}, "task: v_d has a radial component");
  expectUsageError({"--t-d", "0.9", "--duration", "1.5"}, "task: t_d = 0.9 s is outside the horizon");
}

TEST_F(DoggyBat, MalformedTaskFlagsAreUsageErrors) {
  expectUsageError({"--p-d", "0,0"}, "--p-d: expected three finite numbers X,Y,Z in m");
  expectUsageError({"--p-d", "0,0,2.0233,1"}, "got 4 values");
  expectUsageError({"--p-d", "0,zero,2.0233"}, "'zero' is not a finite number");
  expectUsageError({"--p-d", "0,,2.0233"}, "'' is not a finite number");
  expectUsageError({"--p-d", "0,0,2.0233x"}, "'2.0233x' is not a finite number");
  expectUsageError({"--v-d", "1.7629,1.7629,nan"}, "--v-d: expected three finite numbers X,Y,Z in m/s");
  expectUsageError({"--t-d", "soon"}, "--t-d");
  expectUsageError({"--wait", "--t-d", "0.5"}, "--wait");
}

TEST(TaskOptions, ParsesThreeNumbersStrictly) {
  using doggy::experiments::parseVector3;
  EXPECT_EQ(parseVector3("0,0,2.0233", "--p-d", "m"), Eigen::Vector3d(0.0, 0.0, 2.0233));
  EXPECT_EQ(parseVector3(" 1.5 , -2e-1,+3 ", "--p-d", "m"), Eigen::Vector3d(1.5, -0.2, 3.0));
  for (const char* bad : {"", "1,2", "1,2,3,", ",1,2", "1;2;3", "1,2,inf", "0x1,2,3", "1 2,3,4"}) {
    EXPECT_THROW((void)parseVector3(bad, "--p-d", "m"), doggy::experiments::UsageError) << bad;
  }
}

TEST_F(DoggyBat, BadConfigParametersAndOptionsAreUsageErrors) {
  const fs::path bad_config = writeFile("bad.yaml", "horizon_s: -1\n");
  expectUsageError({"--config", bad_config.string()}, "bad.yaml");
  const fs::path bad_params = writeFile("params.yaml", "geometry: 1\n");
  expectUsageError({"--params", bad_params.string()}, "params.yaml");
  expectUsageError({"--solver", "snopt"}, "--solver");
  expectUsageError({"--mode", "closed"}, "--mode");
  expectUsageError({"--plant", "rigid"}, "--plant");
  expectUsageError({"--delay-samples", "-1"}, "--delay-samples");
  expectUsageError({"--duration", "0.3"}, "--duration: 0.3 s ends before the hit at t_d = 0.6 s");
  expectUsageError({"--duration", "0"}, "--duration: must be in (0, 3600] s");
  expectUsageError({"--model-damping", "maybe"}, "--model-damping");
  expectUsageError({"--mode", "open-loop", "--delay-samples", "2"}, "--delay-samples: only with --mode mpc");
  expectUsageError({"--gains", "flash"}, "--gains");
  expectUsageError({"--mode", "open-loop", "--gains", "compiled-in"}, "use --firmware sil or doggy pil");
  expectUsageError({"--firmware", "sil", "--gains", "compiled-in"}, "use --mode open-loop");
  expectUsageError({"--delay-compensation", "maybe"}, "--delay-compensation");
  expectUsageError({"--delay-samples", "-2", "--delay-compensation", "on"}, "--delay-samples");
  expectUsageError({"--solve-deadline-s", "0.05"}, "the solve deadline must be in (0, 0.02] s");
  expectUsageError({"--solve-deadline-s", "soon"}, "--solve-deadline-s");
  expectUsageError({"--mode", "open-loop", "--solve-deadline-s", "0.01"}, "--solve-deadline-s: only with --mode mpc");
  expectUsageError({"--firmware", "sil", "--delay-samples", "6"}, "a compensated delay must be at most");
}

TEST_F(DoggyBat, ASolverFailureWritesTheOutputsAndExitsWithOne) {
  // One RK4 step per 4 ms sample is unstable near standstill (the friction sigmoid's eigenvalue,
  // robot/discrete_model.hpp): tloc-ls's Riccati recursion fails there. (The thesis' TLOC damps
  // such a diverging step instead of failing since issue 15.)
  std::string text = readFile(doggy::problems::defaultBattingConfigFile());
  const std::size_t at = text.find("substeps: 2");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 11, "substeps: 1");
  const fs::path config = writeFile("diverging.yaml", text);
  const fs::path out = path("failed");
  const CliResult result =
      runBat(out, {"--config", config.string(), "--duration", "0.6", "--t-d", "0.5", "--solver", "tloc-ls"});
  EXPECT_EQ(result.status, doggy::experiments::kExitFailure) << result.err;
  for (const char* file : {"config.yaml", "trajectory.csv", "solves.csv", "summary.json", "bat.png"}) {
    EXPECT_TRUE(fs::is_regular_file(out / file)) << file;
  }
  const nlohmann::json summary = nlohmann::json::parse(readFile(out / "summary.json"));
  EXPECT_EQ(summary["status"], "solver failure");
  EXPECT_GT(summary["failed_solves"].get<int>(), 0);
  EXPECT_NE(summary["message"].get<std::string>().find("numerical failure"), std::string::npos) << summary["message"];
  EXPECT_NE(result.err.find("[error] bat: solver failure"), std::string::npos) << result.err;
}

TEST_F(DoggyBat, AFileWhereTheOutputFolderShouldBeIsAUsageError) {
  const fs::path file = writeFile("occupied", "x");
  const CliResult result = runBat(file);
  EXPECT_EQ(result.status, doggy::experiments::kExitUsage) << result.err;
  EXPECT_EQ(countLines(result.err), 1u) << result.err;
  EXPECT_EQ(readFile(file), "x");
}

}  // namespace
