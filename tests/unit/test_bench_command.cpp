// `doggy bench` and `doggy tasks generate`, run in-process through runDoggy: a small benchmark of
// tloc and nlopt on two tasks (every output file, the results.csv layout, the summary.json keys
// and their consistency with the rows, the task set written back), tloc by MPC from a task's
// initial state, a solver failure (a row, exit status 1, everything written), the user errors
// (exit status 2, one line, nothing written; an unknown solver lists the registered ones), and
// the task-set generator's file (ids, reproducibility, --force, the shipped default set).
//
// To stay fast, the runs use the shipped batting config with a 0.8 s horizon.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "bench_command.hpp"
#include "command.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "doggy/problems/random_tasks.hpp"
#include "doggy/problems/task_set.hpp"
#include "doggy/robot/parameters.hpp"
#include "doggy/solvers/solver.hpp"
#include "support/cli_fixture.hpp"

namespace {

namespace fs = std::filesystem;

using namespace doggy::test;  // runCli, readFile, splitLines, splitFields, countLines

const std::vector<std::string> kResultColumns = {"task",
                                                 "solver",
                                                 "status",
                                                 "success",
                                                 "plant_status",
                                                 "iterations",
                                                 "solve_time_s",
                                                 "solve_time_min_s",
                                                 "solve_time_max_s",
                                                 "repeats_identical",
                                                 "cost",
                                                 "predicted_max_joint_limit_violation_rad",
                                                 "predicted_max_torque_violation_Nm",
                                                 "plant_max_joint_limit_violation_rad",
                                                 "plant_max_torque_over_limit_Nm",
                                                 "position_error_m",
                                                 "velocity_error_mps",
                                                 "policy_finite",
                                                 "closed_loop_solves",
                                                 "closed_loop_failed_solves",
                                                 "closed_loop_refused_policies",
                                                 "closed_loop_hold_pose_entries",
                                                 "closed_loop_solve_time_p50_s",
                                                 "closed_loop_solve_time_p99_s",
                                                 "closed_loop_missed_periods"};

double number(const std::map<std::string, std::string>& row, const std::string& column) {
  return std::stod(row.at(column));
}

class DoggyBench : public TempFolderTest {
 protected:
  DoggyBench() : TempFolderTest("doggy-bench") {}

  void SetUp() override {
    TempFolderTest::SetUp();
    parameters_ = doggy::robot::loadParameters(doggy::robot::defaultParameterFile());
    config_ = doggy::problems::loadBattingConfig(doggy::problems::defaultBattingConfigFile());
    config_.horizon_s = 0.8;
    config_file_ = writeFile("short.yaml", doggy::problems::formatBattingConfig(config_));
    // Seed 4: two tasks on which the thesis tloc, open loop, is inside the policy guard (on seed
    // 3 its task-002 policy is refused since w_x = 1000).
    tasks_ = doggy::problems::randomTaskSet(parameters_, 2, 4);
    tasks_file_ = writeFile("tasks.csv", doggy::problems::formatTaskSet(tasks_));
  }

  /// `doggy bench` into `out` with `extra`, the short config and the two tasks unless `extra`
  /// names its own.
  CliResult runBench(const fs::path& out, const std::vector<std::string>& extra) const {
    std::vector<std::string> arguments = {"bench", "--out", out.string()};
    const auto given = [&extra](const char* option) {
      return std::find(extra.begin(), extra.end(), option) != extra.end();
    };
    if (!given("--config")) arguments.insert(arguments.end(), {"--config", config_file_.string()});
    if (!given("--tasks") && !given("--random")) arguments.insert(arguments.end(), {"--tasks", tasks_file_.string()});
    arguments.insert(arguments.end(), extra.begin(), extra.end());
    return runCli(arguments);
  }

  /// A user error: exit status 2, exactly one line "doggy bench: …" containing `fragment`, and
  /// no output folder.
  void expectUsageError(const std::vector<std::string>& extra, const std::string& fragment) const {
    const fs::path out = path("rejected");
    const CliResult result = runBench(out, extra);
    EXPECT_EQ(result.status, doggy::experiments::kExitUsage) << result.err;
    EXPECT_EQ(countLines(result.err), 1u) << result.err;
    EXPECT_EQ(result.err.rfind("doggy bench: ", 0), 0u) << result.err;
    EXPECT_NE(result.err.find(fragment), std::string::npos) << "expected '" << fragment << "' in " << result.err;
    EXPECT_FALSE(fs::exists(out)) << "an output folder was created for " << result.err;
  }

  doggy::robot::RobotParameters parameters_;
  doggy::problems::BattingConfig config_;
  doggy::problems::TaskSet tasks_;
  fs::path config_file_;
  fs::path tasks_file_;
};

// --- a small benchmark, end to end ------------------------------------------------------------

TEST_F(DoggyBench, TlocAndNloptOnTwoTasksWriteEveryOutput) {
  const fs::path out = path("out/nested");
  const CliResult result = runBench(out, {"--solvers", "tloc,nlopt", "--repeats", "2"});
  ASSERT_EQ(result.status, 0) << result.err;
  for (const char* file :
       {"results.csv", "summary.md", "summary.json", "tasks.csv", "config.yaml", "errors.png", "errors.dat", "errors.gp",
        "solve_times.png", "solve_times.dat", "solve_times.gp", "trajectories.png", "trajectories.dat",
        "trajectories.gp"}) {
    EXPECT_TRUE(fs::is_regular_file(out / file)) << file;
  }
  for (const fs::directory_entry& entry : fs::directory_iterator(out)) {
    const std::string name = entry.path().filename().string();
    if (name != ".doggy-outputs") {
      EXPECT_NE(name.front(), '.') << "temporary file left: " << entry.path();
    }
  }
  // Progress: one line per (task, solver) with done/total and the ETA. Two jobs finish in either
  // order, so each count and each run is looked for on its own, not as a pair.
  for (const char* count : {"[1/4] ", "[2/4] ", "[3/4] ", "[4/4] "}) {
    EXPECT_NE(result.err.find(count), std::string::npos) << count << "\n" << result.err;
  }
  for (const char* run : {"] task-001 tloc:", "] task-001 nlopt:", "] task-002 tloc:", "] task-002 nlopt:"}) {
    EXPECT_NE(result.err.find(run), std::string::npos) << run << "\n" << result.err;
  }
  EXPECT_NE(result.err.find("ETA"), std::string::npos) << result.err;

  // results.csv: the documented header, one row per (task, solver), tasks outer, solvers inner.
  const std::vector<std::string> lines = splitLines(readFile(out / "results.csv"));
  ASSERT_EQ(lines.size(), 5u);
  EXPECT_EQ(splitFields(lines[0]), kResultColumns);
  const auto rows = readCsvRows(out / "results.csv");
  const std::vector<std::pair<std::string, std::string>> order = {
      {"task-001", "tloc"}, {"task-001", "nlopt"}, {"task-002", "tloc"}, {"task-002", "nlopt"}};
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto& row = rows[i];
    SCOPED_TRACE(order[i].first + " " + order[i].second);
    EXPECT_EQ(row.at("task"), order[i].first);
    EXPECT_EQ(row.at("solver"), order[i].second);
    EXPECT_EQ(row.at("status"), order[i].second == "tloc" ? "max iterations" : "converged");
    EXPECT_EQ(row.at("success"), "1");
    EXPECT_EQ(row.at("plant_status"), "ok");
    EXPECT_EQ(row.at("repeats_identical"), "1");
    EXPECT_EQ(row.at("policy_finite"), "1");
    EXPECT_EQ(row.at("closed_loop_solves"), "1");  // open loop: one solve at t = 0
    EXPECT_EQ(row.at("closed_loop_failed_solves"), "0");
    EXPECT_GT(number(row, "iterations"), 0);
    EXPECT_LE(number(row, "solve_time_min_s"), number(row, "solve_time_s"));
    EXPECT_LE(number(row, "solve_time_s"), number(row, "solve_time_max_s"));
    EXPECT_GT(number(row, "solve_time_min_s"), 0.0);
    for (const char* column :
         {"cost", "predicted_max_joint_limit_violation_rad", "predicted_max_torque_violation_Nm",
          "plant_max_joint_limit_violation_rad", "plant_max_torque_over_limit_Nm", "position_error_m",
          "velocity_error_mps"}) {
      EXPECT_TRUE(std::isfinite(number(row, column))) << column;
      EXPECT_GE(number(row, column), 0.0) << column;
    }
    if (order[i].second == "nlopt") {
      // Hard constraints: the prediction stays inside the limits, and the plant hits the goal.
      EXPECT_EQ(number(row, "predicted_max_torque_violation_Nm"), 0.0);
      EXPECT_LT(number(row, "position_error_m"), 3e-3);
      EXPECT_LT(number(row, "velocity_error_mps"), 0.02);
    }
  }

  // summary.json: the keys per solver, and figures that follow from the rows.
  const nlohmann::json summary = nlohmann::json::parse(readFile(out / "summary.json"));
  for (const char* key : {"command", "doggy_version", "status", "message", "mode", "plant", "repeats", "task_source",
                          "tasks", "solver_names", "solvers", "failures", "wall_time_s"}) {
    EXPECT_TRUE(summary.contains(key)) << key;
  }
  EXPECT_EQ(summary["command"], "bench");
  EXPECT_EQ(summary["status"], "ok");
  EXPECT_EQ(summary["mode"], "open-loop");
  EXPECT_EQ(summary["plant"], "nominal");
  EXPECT_EQ(summary["repeats"], 2);
  EXPECT_EQ(summary["tasks"], 2);
  EXPECT_EQ(summary["solver_names"], nlohmann::json::array({"tloc", "nlopt"}));
  EXPECT_TRUE(summary["failures"].empty());
  for (const char* solver : {"tloc", "nlopt"}) {
    SCOPED_TRACE(solver);
    const nlohmann::json& s = summary["solvers"][solver];
    for (const char* key :
         {"tasks", "successes", "success_rate", "finite_policy_rate", "statuses", "median_solve_time_s",
          "p90_solve_time_s", "max_solve_time_s", "median_position_error_m", "p90_position_error_m",
          "max_position_error_m", "median_velocity_error_mps", "p90_velocity_error_mps", "max_velocity_error_mps",
          "max_torque_over_limit_nm", "max_joint_limit_violation_rad", "max_predicted_torque_violation_nm",
          "max_predicted_joint_limit_violation_rad", "time_ratio_to_tloc", "repeats_identical"}) {
      EXPECT_TRUE(s.contains(key)) << key;
    }
    EXPECT_EQ(s["success_rate"], 1.0);
    EXPECT_EQ(s["finite_policy_rate"], 1.0);
    std::vector<double> position, velocity, times, torque;
    for (const auto& row : rows) {
      if (row.at("solver") != solver) continue;
      position.push_back(number(row, "position_error_m"));
      velocity.push_back(number(row, "velocity_error_mps"));
      times.push_back(number(row, "solve_time_s"));
      torque.push_back(number(row, "plant_max_torque_over_limit_Nm"));
    }
    ASSERT_EQ(position.size(), 2u);
    // The median of two is their mean; the CSV holds 9 significant digits.
    EXPECT_NEAR(s["median_position_error_m"].get<double>(), 0.5 * (position[0] + position[1]), 1e-8 * position[0] + 1e-12);
    EXPECT_NEAR(s["median_velocity_error_mps"].get<double>(), 0.5 * (velocity[0] + velocity[1]), 1e-8);
    EXPECT_NEAR(s["median_solve_time_s"].get<double>(), 0.5 * (times[0] + times[1]), 1e-8);
    EXPECT_NEAR(s["max_position_error_m"].get<double>(), std::max(position[0], position[1]), 1e-8);
    EXPECT_NEAR(s["max_torque_over_limit_nm"].get<double>(), std::max(torque[0], torque[1]), 1e-6);
    // Finite errors for both; nlopt's converged hard-constrained solve hits the goal. tloc's
    // four open-loop iterations (Pseudo Code 2) are not converged on these tasks, so its errors
    // here are not small (centimetres to decimetres); MpcStarts… shows tloc by MPC hitting it.
    EXPECT_TRUE(std::isfinite(s["max_position_error_m"].get<double>()));
    EXPECT_TRUE(std::isfinite(s["max_velocity_error_mps"].get<double>()));
    if (std::string(solver) == "nlopt") {
      EXPECT_LT(s["max_position_error_m"].get<double>(), 3e-3);
      EXPECT_LT(s["max_velocity_error_mps"].get<double>(), 0.02);
    }
  }
  EXPECT_EQ(summary["solvers"]["tloc"]["time_ratio_to_tloc"], 1.0);
  EXPECT_GT(summary["solvers"]["nlopt"]["time_ratio_to_tloc"].get<double>(), 1.0);
  EXPECT_EQ(summary["solvers"]["tloc"]["statuses"]["max iterations"], 2);
  EXPECT_EQ(summary["solvers"]["nlopt"]["statuses"]["converged"], 2);

  // summary.md: one table row per solver.
  const std::string markdown = readFile(out / "summary.md");
  EXPECT_NE(markdown.find("| tloc | 2/2 (100 %) | 100 % |"), std::string::npos) << markdown;
  EXPECT_NE(markdown.find("| nlopt | 2/2 (100 %) | 100 % |"), std::string::npos) << markdown;
  EXPECT_NE(markdown.find("Every run succeeded."), std::string::npos) << markdown;

  // tasks.csv is the task set that ran, bit for bit.
  const doggy::problems::TaskSet ran = doggy::problems::loadTaskSet(out / "tasks.csv", parameters_, config_);
  EXPECT_EQ(doggy::problems::formatTaskSet(ran), doggy::problems::formatTaskSet(tasks_));

  // config.yaml: the options as resolved and the batting config.
  const YAML::Node config = YAML::LoadFile((out / "config.yaml").string());
  EXPECT_EQ(config["command"].as<std::string>(), "bench");
  EXPECT_EQ(config["options"]["solvers"].as<std::string>(), "tloc,nlopt");
  EXPECT_EQ(config["options"]["repeats"].as<int>(), 2);
  EXPECT_EQ(config["options"]["mode"].as<std::string>(), "open-loop");
  EXPECT_EQ(config["options"]["plot_task"].as<std::string>(), "task-001");
  EXPECT_DOUBLE_EQ(config["run"]["duration_s"].as<double>(), 0.8);  // open loop: the horizon
  EXPECT_DOUBLE_EQ(config["batting_config"]["horizon_s"].as<double>(), 0.8);
  EXPECT_TRUE(config["robot_parameters"]);

  // trajectories.dat: time and, per solver, q1..q3 and u1..u3 over the horizon from t = 0.
  const std::vector<std::string> dat = splitLines(readFile(out / "trajectories.dat"));
  ASSERT_GE(dat.size(), 3u);
  EXPECT_EQ(dat[0].rfind("# time_s tloc_q1_deg", 0), 0u) << dat[0];
  EXPECT_NE(dat[0].find("nlopt_u3_Nm"), std::string::npos) << dat[0];
  EXPECT_EQ(dat.size(), 1u + 201u);  // 0.8 s = 200 samples, t = 0 included
}

TEST_F(DoggyBench, MpcStartsFromTheTaskInitialStateAndTlocHitsTheGoal) {
  // The first task from a pose off zero (motors at the link angles: no belt pre-tension).
  doggy::problems::TaskSet tasks = tasks_;
  doggy::problems::InitialState x0 = doggy::problems::InitialState::Zero();
  x0.segment<3>(0) << 0.1, -0.05, 0.15;
  x0.segment<3>(6) = x0.segment<3>(0);
  tasks[0].initial_state = x0;
  const fs::path file = writeFile("from-pose.csv", doggy::problems::formatTaskSet(tasks));
  const fs::path out = path("mpc");
  const CliResult result = runBench(out, {"--tasks", file.string(), "--solvers", "tloc", "--mode", "mpc", "--repeats", "1"});
  ASSERT_EQ(result.status, 0) << result.err;
  const auto rows = readCsvRows(out / "results.csv");
  ASSERT_EQ(rows.size(), 2u);
  for (const auto& row : rows) {
    SCOPED_TRACE(row.at("task"));
    EXPECT_EQ(row.at("success"), "1");
    EXPECT_GT(number(row, "closed_loop_solves"), 10);  // re-solved every 20 ms
    EXPECT_LT(number(row, "position_error_m"), 3e-3);
    EXPECT_LT(number(row, "velocity_error_mps"), 0.02);
  }
  // The plant starts where the task says: row 0 of the plot task's trajectories is x0's q.
  const std::vector<std::string> dat = splitLines(readFile(out / "trajectories.dat"));
  ASSERT_GE(dat.size(), 2u);
  std::istringstream first_row(dat[1]);
  double time_s = -1.0;
  Eigen::Vector3d q_deg;
  first_row >> time_s >> q_deg[0] >> q_deg[1] >> q_deg[2];
  EXPECT_EQ(time_s, 0.0);
  for (Eigen::Index i = 0; i < 3; ++i) EXPECT_NEAR(q_deg[i], x0[i] * 180.0 / std::numbers::pi, 1e-6) << i;
  const nlohmann::json summary = nlohmann::json::parse(readFile(out / "summary.json"));
  EXPECT_EQ(summary["mode"], "mpc");
}

TEST_F(DoggyBench, ASolverFailureIsARowAndExitStatusOne) {
  // A motor spinning at 10^6 rad/s at t = 0: TLOC's prediction diverges.
  doggy::problems::TaskSet tasks = tasks_;
  doggy::problems::InitialState wild = doggy::problems::InitialState::Zero();
  wild[9] = 1e6;
  tasks[1].initial_state = wild;
  const fs::path file = writeFile("wild.csv", doggy::problems::formatTaskSet(tasks));
  const fs::path out = path("failure");
  const CliResult result = runBench(out, {"--tasks", file.string(), "--solvers", "tloc", "--repeats", "1"});
  EXPECT_EQ(result.status, doggy::experiments::kExitFailure) << result.err;
  for (const char* file_name : {"results.csv", "summary.md", "summary.json", "tasks.csv", "config.yaml"}) {
    EXPECT_TRUE(fs::is_regular_file(out / file_name)) << file_name;
  }
  const auto rows = readCsvRows(out / "results.csv");
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].at("success"), "1");
  EXPECT_EQ(rows[1].at("success"), "0");
  EXPECT_EQ(rows[1].at("status"), "numerical failure");
  EXPECT_EQ(rows[1].at("plant_status"), "not run");
  EXPECT_EQ(rows[1].at("policy_finite"), "0");
  EXPECT_EQ(rows[1].at("position_error_m"), "nan");
  const nlohmann::json summary = nlohmann::json::parse(readFile(out / "summary.json"));
  EXPECT_EQ(summary["status"], "failure");
  EXPECT_EQ(summary["solvers"]["tloc"]["success_rate"], 0.5);
  EXPECT_EQ(summary["solvers"]["tloc"]["finite_policy_rate"], 0.5);
  ASSERT_EQ(summary["failures"].size(), 1u);
  EXPECT_EQ(summary["failures"][0]["task"], "task-002");
  EXPECT_EQ(summary["failures"][0]["status"], "numerical failure");
  EXPECT_NE(readFile(out / "summary.md").find("task-002 / tloc: status numerical failure"), std::string::npos);
}

// --- user errors ------------------------------------------------------------------------------

TEST_F(DoggyBench, AnUnknownSolverListsTheRegisteredOnes) {
  std::string registered;
  for (const std::string& name : doggy::solvers::registeredSolverNames()) {
    if (!registered.empty()) registered += ", ";
    registered += name;
  }
  expectUsageError({"--solvers", "tloc,fast"}, "--solvers: unknown solver 'fast' (registered: " + registered + ")");
  expectUsageError({"--solvers", "tloc,,nlopt"}, "--solvers: empty solver name");
  expectUsageError({"--solvers", "tloc,tloc"}, "--solvers: 'tloc' is listed twice");
}

TEST_F(DoggyBench, AMalformedOrMissingTaskFileWritesNothing) {
  const fs::path bad = writeFile("bad.csv", "id,t_d_s,p_d_x_m,p_d_y_m,p_d_z_m,v_d_x_mps,v_d_y_mps,v_d_z_mps\n"
                                            "a,0.6,0,0,2.0233,1.7629,1.7629,0\n"
                                            "b,0.6,zero,0,2.0233,1.7629,1.7629,0\n");
  expectUsageError({"--tasks", bad.string()}, bad.string() + ":3: p_d_x_m (column 3): not a number: 'zero'");
  expectUsageError({"--tasks", path("missing.csv").string()}, "missing.csv: cannot open task-set file");
  // t_d = 0.85 s fits the shipped 1 s horizon but not the 0.8 s one of --config.
  const fs::path late = writeFile("late.csv", "id,t_d_s,p_d_x_m,p_d_y_m,p_d_z_m,v_d_x_mps,v_d_y_mps,v_d_z_mps\n"
                                              "a,0.85,0,0,2.0233,1.7629,1.7629,0\n");
  expectUsageError({"--tasks", late.string()}, "late.csv:2: task 'a': task: t_d = 0.85 s is outside the horizon");
}

TEST_F(DoggyBench, SkippedRowsAreLoggedAndListedAndTheRestRuns) {
  const fs::path mixed = writeFile("mixed.csv", "id,t_d_s,p_d_x_m,p_d_y_m,p_d_z_m,v_d_x_mps,v_d_y_mps,v_d_z_mps\n"
                                                "a,0.6,0,0,2.0233,1.7629,1.7629,0\n"
                                                "b,0.6,zero,0,2.0233,1.7629,1.7629,0\n"
                                                "c,0.6,0,0,2.0233\n");
  const fs::path out = path("skipped");
  const CliResult result =
      runBench(out, {"--tasks", mixed.string(), "--on-bad-row", "skip", "--solvers", "tloc", "--repeats", "1"});
  EXPECT_EQ(result.status, doggy::experiments::kExitOk) << result.err;
  EXPECT_NE(result.err.find("skipped task row (--on-bad-row skip): " + mixed.string() + ":3: p_d_x_m"),
            std::string::npos) << result.err;
  EXPECT_NE(result.err.find(mixed.string() + ":4: expected 8 values"), std::string::npos) << result.err;
  const nlohmann::json summary = nlohmann::json::parse(readFile(out / "summary.json"));
  ASSERT_EQ(summary["skipped_rows"].size(), 2u);
  EXPECT_EQ(summary["tasks"], 1);
  EXPECT_EQ(readCsvRows(out / "results.csv").size(), 1u);
  // All rows bad: nothing to run is a usage error, as is an unknown policy.
  const fs::path bad = writeFile("all-bad.csv", "id,t_d_s,p_d_x_m,p_d_y_m,p_d_z_m,v_d_x_mps,v_d_y_mps,v_d_z_mps\n"
                                                "b,0.6,zero,0,2.0233,1.7629,1.7629,0\n");
  expectUsageError({"--tasks", bad.string(), "--on-bad-row", "skip"}, "no usable tasks after the header (all 1 rows skipped");
  expectUsageError({"--on-bad-row", "ignore"}, "--on-bad-row");
}

TEST_F(DoggyBench, ParallelJobsGiveTheSameResultsAsOne) {
  const auto run = [&](const char* jobs) {
    const fs::path out = path(std::string("jobs-") + jobs);
    const CliResult result = runBench(out, {"--solvers", "tloc,tloc-ls", "--repeats", "1", "--jobs", jobs});
    EXPECT_EQ(result.status, doggy::experiments::kExitOk) << result.err;
    return readCsvRows(out / "results.csv");
  };
  const auto serial = run("1");
  const auto parallel = run("2");
  ASSERT_EQ(serial.size(), 4u);
  ASSERT_EQ(parallel.size(), serial.size());
  for (std::size_t i = 0; i < serial.size(); ++i) {
    for (const auto& [column, value] : serial[i]) {
      if (column.find("time") != std::string::npos) continue;  // wall-clock figures differ
      EXPECT_EQ(parallel[i].at(column), value) << "row " << i << ", " << column;
    }
  }
  expectUsageError({"--jobs", "-1"}, "--jobs: must be in [0, 256]");
}

TEST_F(DoggyBench, BadNumbersAndCombinationsAreUsageErrors) {
  expectUsageError({"--repeats", "0"}, "--repeats: must be in [1, 100], got 0");
  expectUsageError({"--repeats", "x"}, "--repeats");
  expectUsageError({"--random", "0"}, "--random: must be in [1, 10000], got 0");
  expectUsageError({"--random", "2", "--tasks", tasks_file_.string()}, "excludes");
  expectUsageError({"--tasks", tasks_file_.string(), "--seed", "3"}, "requires");
  expectUsageError({"--seed", "-1", "--random", "2"}, "--seed");
  expectUsageError({"--mode", "closed"}, "--mode");
  expectUsageError({"--plant", "stiff"}, "--plant");
  expectUsageError({"--plot-task", "nope"}, "--plot-task: no task 'nope' in the task set (ids: task-001, task-002)");
  expectUsageError({"--params", path("missing.yaml").string()}, "missing.yaml");
  // A horizon too short for the generator's hit times (up to 0.7 s).
  doggy::problems::BattingConfig short_config = config_;
  short_config.horizon_s = 0.4;
  const fs::path tiny = writeFile("tiny.yaml", doggy::problems::formatBattingConfig(short_config));
  expectUsageError({"--random", "20", "--config", tiny.string()}, "does not fit the batting config");
  const fs::path file = writeFile("a-file", "x");
  const CliResult result = runCli({"bench", "--out", file.string(), "--tasks", tasks_file_.string()});
  EXPECT_EQ(result.status, doggy::experiments::kExitUsage) << result.err;
  EXPECT_EQ(readFile(file), "x");
}

TEST_F(DoggyBench, HelpNamesEveryRegisteredSolverAndTheDefaults) {
  const CliResult result = runCli({"bench", "--help"});
  EXPECT_EQ(result.status, 0) << result.err;
  for (const std::string& name : doggy::solvers::registeredSolverNames()) {
    EXPECT_NE(result.out.find(name), std::string::npos) << name;
  }
  EXPECT_NE(result.out.find("default: tloc,tloc-ls,ipopt,nlopt"), std::string::npos) << result.out;
  EXPECT_NE(result.out.find(doggy::experiments::defaultTaskSetFile().string()), std::string::npos) << result.out;
  EXPECT_NE(result.out.find("default: open-loop"), std::string::npos) << result.out;
  EXPECT_NE(result.out.find("default: 3"), std::string::npos) << result.out;
}

// --- doggy tasks generate ---------------------------------------------------------------------

class DoggyTasksGenerate : public TempFolderTest {
 protected:
  DoggyTasksGenerate()
      : TempFolderTest("doggy-tasks"),
        parameters_(doggy::robot::loadParameters(doggy::robot::defaultParameterFile())),
        config_(doggy::problems::loadBattingConfig(doggy::problems::defaultBattingConfigFile())) {}

  doggy::robot::RobotParameters parameters_;
  doggy::problems::BattingConfig config_;
};

TEST_F(DoggyTasksGenerate, WritesNFeasibleTasksThatReadBackAsTheGeneratorsSet) {
  const fs::path file = path("sets/seven.csv");
  const CliResult result = runCli({"tasks", "generate", "--n", "7", "--seed", "4", "--out", file.string()});
  ASSERT_EQ(result.status, 0) << result.err;
  const doggy::problems::TaskSet tasks = doggy::problems::loadTaskSet(file, parameters_, config_);
  ASSERT_EQ(tasks.size(), 7u);
  EXPECT_EQ(tasks.front().id, "task-001");
  EXPECT_EQ(tasks.back().id, "task-007");
  EXPECT_EQ(doggy::problems::formatTaskSet(tasks),
            doggy::problems::formatTaskSet(doggy::problems::randomTaskSet(parameters_, 7, 4)));
  EXPECT_NE(readFile(file).find("# doggy task set, written by: doggy tasks generate --n 7 --seed 4"), std::string::npos);
}

TEST_F(DoggyTasksGenerate, TheSameSeedGivesTheSameFileAndAnotherSeedAnother) {
  ASSERT_EQ(runCli({"tasks", "generate", "--n", "5", "--seed", "9", "--out", path("a.csv").string()}).status, 0);
  ASSERT_EQ(runCli({"tasks", "generate", "--n", "5", "--seed", "9", "--out", path("b.csv").string()}).status, 0);
  ASSERT_EQ(runCli({"tasks", "generate", "--n", "5", "--seed", "10", "--out", path("c.csv").string()}).status, 0);
  EXPECT_EQ(readFile(path("a.csv")), readFile(path("b.csv")));
  const std::vector<std::string> a = splitLines(readFile(path("a.csv")));
  const std::vector<std::string> c = splitLines(readFile(path("c.csv")));
  EXPECT_NE(a.back(), c.back());
}

TEST_F(DoggyTasksGenerate, RefusesAnExistingFileUnlessForced) {
  const fs::path file = writeFile("existing.csv", "keep me");
  CliResult result = runCli({"tasks", "generate", "--n", "3", "--out", file.string()});
  EXPECT_EQ(result.status, doggy::experiments::kExitUsage);
  EXPECT_EQ(countLines(result.err), 1u) << result.err;
  EXPECT_NE(result.err.find("exists; pass --force to replace it"), std::string::npos) << result.err;
  EXPECT_EQ(readFile(file), "keep me");
  result = runCli({"tasks", "generate", "--n", "3", "--out", file.string(), "--force"});
  ASSERT_EQ(result.status, 0) << result.err;
  EXPECT_EQ(doggy::problems::loadTaskSet(file, parameters_, config_).size(), 3u);
}

TEST_F(DoggyTasksGenerate, BadOptionsWriteNothing) {
  const fs::path file = path("none.csv");
  for (const std::vector<std::string>& extra :
       std::vector<std::vector<std::string>>{{"--n", "0"}, {"--n", "many"}, {"--n", "100001"}, {"--seed", "-2"}}) {
    std::vector<std::string> arguments = {"tasks", "generate", "--out", file.string()};
    arguments.insert(arguments.end(), extra.begin(), extra.end());
    const CliResult result = runCli(arguments);
    EXPECT_EQ(result.status, doggy::experiments::kExitUsage) << extra[0] << " " << extra[1];
    EXPECT_EQ(countLines(result.err), 1u) << result.err;
    EXPECT_EQ(result.err.rfind("doggy tasks generate: ", 0), 0u) << result.err;
    EXPECT_FALSE(fs::exists(file));
  }
  const CliResult folder = runCli({"tasks", "generate", "--out", root_.string()});
  EXPECT_EQ(folder.status, doggy::experiments::kExitUsage);
  EXPECT_NE(folder.err.find("is a folder"), std::string::npos) << folder.err;
  const CliResult no_out = runCli({"tasks", "generate"});
  EXPECT_EQ(no_out.status, doggy::experiments::kExitUsage);
  EXPECT_NE(no_out.err.find("--out"), std::string::npos) << no_out.err;
  const CliResult no_subcommand = runCli({"tasks"});
  EXPECT_EQ(no_subcommand.status, doggy::experiments::kExitUsage);
}

// The built-in task set is exactly what its documented command writes.
TEST_F(DoggyTasksGenerate, TheShippedDefaultSetIsTheOutputOfItsCommand) {
  const fs::path file = path("default.csv");
  ASSERT_EQ(runCli({"tasks", "generate", "--n", "10", "--seed", "1", "--out", file.string()}).status, 0);
  EXPECT_EQ(readFile(doggy::experiments::defaultTaskSetFile()), readFile(file));
}

}  // namespace
