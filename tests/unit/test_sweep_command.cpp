// `doggy sweep` end to end, in-process through runDoggy: the tiny grid's rows (settings, every
// bench metric), resuming (nothing computed twice), the same rows whatever the job count and the
// shard split, merge and compare, the meta guard against another sweep's database, the report's
// files, the user errors (exit 2, one line, nothing written), and a sweep killed with SIGKILL at
// random points and restarted, which must end with the rows of an uninterrupted run. Issue 15:
// an empty --db file is a fresh database, a second writer is refused while the first runs (and
// the rows stay intact), reading commands leave no -wal/-shm beside the databases, and merge and
// compare show their own exit statuses.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "bench_run.hpp"
#include "command.hpp"
#include "support/cli_fixture.hpp"
#include "sweep_config.hpp"
#include "sweep_store.hpp"

namespace {

namespace fs = std::filesystem;
using namespace doggy::test;
using doggy::experiments::SweepRow;
using doggy::experiments::SweepStore;
using doggy::experiments::SweepStoreAccess;

const fs::path kTinyConfig = fs::path(DOGGY_SOURCE_DIR) / "experiments" / "sweeps" / "tiny.yaml";
const fs::path kTinyGameConfig = fs::path(DOGGY_SOURCE_DIR) / "experiments" / "sweeps" / "tiny-game.yaml";

/// The names in `folder`, sorted.
std::vector<std::string> filesIn(const fs::path& folder) {
  std::vector<std::string> names;
  for (const fs::directory_entry& entry : fs::directory_iterator(folder)) names.push_back(entry.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

/// The names in `folder` that end in -wal, -shm or .lock.
std::vector<std::string> leftovers(const fs::path& folder) {
  std::vector<std::string> names;
  for (const std::string& name : filesIn(folder)) {
    for (const std::string suffix : {"-wal", "-shm", ".lock"}) {
      if (name.size() > suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0) {
        names.push_back(name);
      }
    }
  }
  return names;
}

/// key → (settings, status, metrics without the wall-clock ones).
std::map<std::string, std::string> deterministicRows(const fs::path& db) {
  std::map<std::string, std::string> rows;
  for (const SweepRow& row : SweepStore(db, SweepStoreAccess::kReadOnly).rows()) {
    nlohmann::json metrics = nlohmann::json::parse(row.metrics_json);
    for (const std::string& name : doggy::experiments::wallClockMetricNames()) metrics.erase(name);
    rows[row.key] = row.settings_json + "|" + row.status + "|" + metrics.dump();
  }
  return rows;
}

class DoggySweep : public TempFolderTest {
 protected:
  DoggySweep() : TempFolderTest("doggy-sweep") {}

  CliResult sweep(const fs::path& db, std::vector<std::string> extra = {}, const fs::path& config = kTinyConfig) const {
    std::vector<std::string> arguments = {"sweep", "--config", config.string(), "--db", db.string()};
    arguments.insert(arguments.end(), extra.begin(), extra.end());
    return runCli(arguments);
  }

  void expectUsageError(const std::vector<std::string>& arguments, const std::string& fragment,
                        const fs::path& must_not_exist) const {
    const CliResult result = runCli(arguments);
    EXPECT_EQ(result.status, doggy::experiments::kExitUsage) << result.err;
    EXPECT_EQ(countLines(result.err), 1u) << result.err;
    EXPECT_EQ(result.err.rfind("doggy sweep", 0), 0u) << result.err;
    EXPECT_NE(result.err.find(fragment), std::string::npos) << "expected '" << fragment << "' in " << result.err;
    EXPECT_FALSE(fs::exists(must_not_exist)) << result.err;
  }
};

TEST_F(DoggySweep, TheTinyGridWritesOneRowPerEvaluationWithSettingsAndBenchMetrics) {
  const fs::path db = path("tiny.sqlite");
  const CliResult result = sweep(db, {"--jobs", "2", "--progress-interval", "0"});
  ASSERT_EQ(result.status, 0) << result.err;
  EXPECT_NE(result.err.find("[8/8]"), std::string::npos) << result.err;
  EXPECT_NE(result.err.find("evaluations/s"), std::string::npos) << result.err;
  const SweepStore store(db, SweepStoreAccess::kReadOnly);
  ASSERT_EQ(store.size(), 8U);  // 2 x 2 grid x 2 tasks
  EXPECT_TRUE(store.meta("sweep").has_value());
  EXPECT_EQ(store.meta("evaluations"), "8");
  std::set<std::pair<double, double>> weights;
  for (const SweepRow& row : store.rows()) {
    const nlohmann::json settings = nlohmann::json::parse(row.settings_json);
    const nlohmann::json metrics = nlohmann::json::parse(row.metrics_json);
    EXPECT_EQ(settings["solver"], "tloc");
    EXPECT_EQ(settings["plant"], "nominal");
    EXPECT_EQ(settings["mode"], "open-loop");
    const double w_p = settings["batting_config"]["weights"]["hit_position_per_m2"];
    const double w_u = settings["batting_config"]["weights"]["torque_per_Nm2"];
    EXPECT_EQ(settings["parameters"]["w_p"].get<double>(), w_p);
    weights.emplace(w_p, w_u);
    for (const char* name : {"status", "success", "plant_status", "iterations", "solve_time_s", "cost",
                             "predicted_max_joint_limit_violation_rad", "plant_max_torque_over_limit_Nm",
                             "position_error_m", "velocity_error_mps", "policy_finite", "closed_loop_solves",
                             "rms_torque_command_Nm"}) {
      EXPECT_TRUE(metrics.contains(name)) << name;
    }
    EXPECT_EQ(metrics["iterations"], 4);  // the thesis' tloc
    EXPECT_EQ(row.status, metrics["success"].get<bool>() ? "ok" : row.status);
    EXPECT_GT(row.wall_time_s, 0.0);
    EXPECT_EQ(row.key, doggy::experiments::stableHash(row.settings_json));
  }
  EXPECT_EQ(weights.size(), 4U);
}

TEST_F(DoggySweep, ResumingComputesNothingTwiceAndRowsDoNotDependOnJobsOrShards) {
  const fs::path whole = path("whole.sqlite");
  ASSERT_EQ(sweep(whole, {"--jobs", "1"}).status, 0);
  const CliResult again = sweep(whole, {"--jobs", "2"});
  ASSERT_EQ(again.status, 0) << again.err;
  EXPECT_NE(again.err.find("8 already in"), std::string::npos) << again.err;
  EXPECT_NE(again.err.find("0 to run"), std::string::npos) << again.err;

  const fs::path two_jobs = path("two-jobs.sqlite");
  ASSERT_EQ(sweep(two_jobs, {"--jobs", "2"}).status, 0);
  EXPECT_EQ(deterministicRows(two_jobs), deterministicRows(whole));

  // Three shards of 3, 3 and 2 (index % 3), merged.
  std::vector<std::string> shards;
  for (int k = 1; k <= 3; ++k) {
    shards.push_back(path(fmt::format("shard-{}.sqlite", k)).string());
    ASSERT_EQ(sweep(shards.back(), {"--shard", fmt::format("{}/3", k)}).status, 0);
    EXPECT_EQ(SweepStore(shards.back(), SweepStoreAccess::kReadOnly).size(), k == 3 ? 2U : 3U);
  }
  const fs::path merged = path("merged.sqlite");
  std::vector<std::string> merge = {"sweep", "merge", "--db", merged.string()};
  merge.insert(merge.end(), shards.begin(), shards.end());
  const CliResult merge_result = runCli(merge);
  ASSERT_EQ(merge_result.status, 0) << merge_result.err;
  EXPECT_EQ(deterministicRows(merged), deterministicRows(whole));
  const CliResult same = runCli({"sweep", "compare", whole.string(), merged.string()});
  EXPECT_EQ(same.status, 0) << same.out;
  const CliResult different = runCli({"sweep", "compare", whole.string(), shards[0]});
  EXPECT_EQ(different.status, 1) << different.out;
  EXPECT_NE(different.out.find("only in"), std::string::npos) << different.out;
}

TEST_F(DoggySweep, ADatabaseOfAnotherSweepIsRefused) {
  const fs::path db = path("tiny.sqlite");
  ASSERT_EQ(sweep(db, {"--shard", "1/4"}).status, 0);
  const fs::path other_config = writeFile("other.yaml", readFile(kTinyConfig) + "repeats: 2\n");
  fs::copy_file(fs::path(kTinyConfig).parent_path() / "tiny-tasks.csv", path("tiny-tasks.csv"));
  const std::size_t rows = SweepStore(db, SweepStoreAccess::kReadOnly).size();
  const CliResult refused = sweep(db, {}, other_config);
  EXPECT_EQ(refused.status, doggy::experiments::kExitUsage) << refused.err;
  EXPECT_NE(refused.err.find("another sweep"), std::string::npos) << refused.err;
  EXPECT_EQ(SweepStore(db, SweepStoreAccess::kReadOnly).size(), rows);
  // Merging databases of two sweeps is refused as well, before anything is written.
  const fs::path other = path("other.sqlite");
  ASSERT_EQ(sweep(other, {"--shard", "1/4"}, other_config).status, 0);
  expectUsageError({"sweep", "merge", "--db", path("m.sqlite").string(), db.string(), other.string()},
                   "different sweeps", path("m.sqlite"));
}

TEST_F(DoggySweep, BadInputIsOneLineAndWritesNothing) {
  const fs::path db = path("x.sqlite");
  const std::string config = kTinyConfig.string();
  expectUsageError({"sweep", "--config", config, "--db", db.string(), "--shard", "3/2"}, "--shard", db);
  expectUsageError({"sweep", "--config", config, "--db", db.string(), "--shard", "1-2"}, "K/N", db);
  expectUsageError({"sweep", "--config", config, "--db", db.string(), "--shard", "0/2"}, "--shard", db);
  expectUsageError({"sweep", "--config", config, "--db", db.string(), "--jobs", "-1"}, "--jobs", db);
  expectUsageError({"sweep", "--db", db.string()}, "--config", db);
  expectUsageError({"sweep", "--config", path("none.yaml").string(), "--db", db.string()}, "none.yaml", db);
  fs::copy_file(fs::path(kTinyConfig).parent_path() / "tiny-tasks.csv", path("tiny-tasks.csv"));
  const fs::path bad = writeFile("bad.yaml", readFile(kTinyConfig) + "weights: heavy\n");
  expectUsageError({"sweep", "--config", bad.string(), "--db", db.string()}, "weights", db);
  expectUsageError({"sweep", "--config", config, "--db", path("no/such/folder/x.sqlite").string()}, "does not exist", db);
  // A file that is not a sweep database is neither resumed nor changed.
  const fs::path text = writeFile("notes.sqlite", "not a database\n");
  const CliResult refused = sweep(text);
  EXPECT_EQ(refused.status, doggy::experiments::kExitUsage) << refused.err;
  EXPECT_EQ(readFile(text), "not a database\n");
  expectUsageError({"sweep", "report", "--db", path("missing.sqlite").string(), "--out", path("r").string()},
                   "no database", path("r"));
  expectUsageError({"sweep", "report", "--db", text.string(), "--out", path("r").string()}, "not a sweep database",
                   path("r"));
  expectUsageError({"sweep", "merge", "--db", path("m.sqlite").string(), path("missing.sqlite").string()}, "no database",
                   path("m.sqlite"));
  expectUsageError({"sweep", "compare", text.string(), text.string()}, "not a sweep database", path("none"));
}

TEST_F(DoggySweep, TheReportWritesTheCsvPlotsAndTheParetoSet) {
  const fs::path db = path("tiny.sqlite");
  ASSERT_EQ(sweep(db).status, 0);
  const fs::path out = path("report");
  const CliResult result = runCli({"sweep", "report", "--db", db.string(), "--out", out.string()});
  ASSERT_EQ(result.status, 0) << result.err;
  for (const char* file : {"evaluations.csv", "tradeoffs.png", "tradeoffs.dat", "tradeoffs.gp", "sensitivity.png",
                           "sensitivity.dat", "sensitivity.gp", "summary.json", "report.md"}) {
    EXPECT_TRUE(fs::is_regular_file(out / file)) << file;
  }
  const std::vector<std::string> lines = splitLines(readFile(out / "evaluations.csv"));
  ASSERT_EQ(lines.size(), 9U);
  const std::vector<std::string> header = splitFields(lines[0]);
  for (const char* column : {"key", "status", "settings.parameters.w_p", "settings.batting_config.weights.torque_per_Nm2",
                             "settings.task.id", "metrics.position_error_m", "metrics.rms_torque_command_Nm"}) {
    EXPECT_NE(std::find(header.begin(), header.end(), column), header.end()) << column;
  }
  for (std::size_t i = 1; i < lines.size(); ++i) EXPECT_EQ(splitFields(lines[i]).size(), header.size()) << lines[i];

  const nlohmann::json summary = nlohmann::json::parse(readFile(out / "summary.json"));
  EXPECT_EQ(summary["command"], "sweep report");
  EXPECT_EQ(summary["evaluations"], 8);
  EXPECT_EQ(summary["configurations"], 4);
  EXPECT_EQ(summary["swept_parameters"], nlohmann::json::array({"w_p", "w_u"}));
  // The Pareto front: no configuration both more accurate and gentler than one on it, and the
  // most accurate configuration is on it.
  const nlohmann::json& front = summary["pareto"]["rms_torque"];
  ASSERT_FALSE(front.empty());
  EXPECT_EQ(front.back()["median_position_error_m"], summary["best"]["median_position_error_m"]);
  for (std::size_t i = 1; i < front.size(); ++i) {
    EXPECT_GT(front[i]["median_rms_torque_command_Nm"].get<double>(), front[i - 1]["median_rms_torque_command_Nm"].get<double>());
    EXPECT_LT(front[i]["median_position_error_m"].get<double>(), front[i - 1]["median_position_error_m"].get<double>());
  }
  EXPECT_TRUE(summary["sensitivity"].contains("w_p"));
  EXPECT_EQ(summary["sensitivity"]["w_p"]["bins"].size(), 2U);
  EXPECT_NE(readFile(out / "report.md").find("Pareto set"), std::string::npos);
}

// evaluation: game. Each row is a game of the sweep's throws; the row at the shipped weights must
// be what `doggy play` reports for the same throws (an independent path through the command
// line), a rerun with another job count gives the same rows (but the solve times), and the
// report ranks the games by hit rate and landing error.
TEST_F(DoggySweep, AGameSweepStoresWhatDoggyPlayMeasuresOnTheSameThrows) {
  const fs::path db = path("game.sqlite");
  const CliResult result = sweep(db, {"--jobs", "2"}, kTinyGameConfig);
  ASSERT_EQ(result.status, 0) << result.err;
  EXPECT_NE(result.err.find("a game of 3 throws"), std::string::npos) << result.err;
  const SweepStore store(db, SweepStoreAccess::kReadOnly);
  ASSERT_EQ(store.size(), 2U);
  nlohmann::json shipped;  // the row at the shipped w_p = 1e7
  for (const SweepRow& row : store.rows()) {
    const nlohmann::json settings = nlohmann::json::parse(row.settings_json);
    const nlohmann::json metrics = nlohmann::json::parse(row.metrics_json);
    EXPECT_EQ(settings["game"]["throws"], 3);
    EXPECT_EQ(row.status, "ok");
    for (const char* name : {"throws", "reachable_throws", "hit_rate", "landing_within_0_5m_rate",
                             "median_landing_error_m", "divergences", "solve_time_p99_s", "camera_period_misses"}) {
      EXPECT_TRUE(metrics.contains(name)) << name;
    }
    EXPECT_EQ(metrics["throws"], 3);
    if (settings["parameters"]["w_p"].get<double>() == 1e7) shipped = metrics;
  }
  ASSERT_FALSE(shipped.is_null());
  const CliResult play = runCli({"play", "--throws", "3", "--seed", "3", "--perception", "model", "--out", path("play").string()});
  ASSERT_EQ(play.status, 0) << play.err;
  const nlohmann::json summary = nlohmann::json::parse(readFile(path("play") / "summary.json"));
  EXPECT_GT(summary["reachable_throws"].get<int>(), 0);  // the test means something
  for (const char* name : {"reachable_throws", "hits", "hit_rate", "landing_within_0_5m_rate", "median_landing_error_m",
                           "median_contact_offset_m", "divergences", "solves", "refused_policies"}) {
    EXPECT_EQ(shipped[name], summary[name]) << name;
  }

  const fs::path again = path("again.sqlite");
  ASSERT_EQ(sweep(again, {"--jobs", "1"}, kTinyGameConfig).status, 0);
  const CliResult compare = runCli({"sweep", "compare", db.string(), again.string()});
  EXPECT_EQ(compare.status, 0) << compare.out << compare.err;

  const fs::path out = path("report");
  const CliResult report = runCli({"sweep", "report", "--db", db.string(), "--out", out.string()});
  ASSERT_EQ(report.status, 0) << report.err;
  for (const char* file : {"evaluations.csv", "tradeoffs.png", "sensitivity.png", "summary.json", "report.md"}) {
    EXPECT_TRUE(fs::is_regular_file(out / file)) << file;
  }
  const nlohmann::json report_summary = nlohmann::json::parse(readFile(out / "summary.json"));
  EXPECT_EQ(report_summary["evaluation"], "game");
  EXPECT_EQ(report_summary["configurations"], 2);
  const nlohmann::json& front = report_summary["pareto"]["hit_rate_landing_error"];
  ASSERT_FALSE(front.empty());
  for (std::size_t i = 1; i < front.size(); ++i) {  // by increasing landing error, each with a higher hit rate
    EXPECT_GT(front[i]["median_landing_error_m"].get<double>(), front[i - 1]["median_landing_error_m"].get<double>());
    EXPECT_GT(front[i]["hit_rate"].get<double>(), front[i - 1]["hit_rate"].get<double>());
  }
  EXPECT_EQ(report_summary["best"]["hit_rate"], front.back()["hit_rate"]);
  EXPECT_NE(readFile(out / "report.md").find("hit rate against landing error"), std::string::npos);
}

// SIGKILL at random points, a few times, then a restart to the end: the database must hold
// exactly the rows of an uninterrupted run — none lost, none twice (the key is the primary key,
// so a second computation could only show as a failed insert, i.e. a failed restart).
TEST_F(DoggySweep, ASweepKilledAtRandomPointsAndRestartedEndsWithTheUninterruptedRows) {
  const fs::path reference = path("reference.sqlite");
  ASSERT_EQ(sweep(reference, {"--jobs", "2"}).status, 0);
  const std::size_t total = SweepStore(reference, SweepStoreAccess::kReadOnly).size();
  const fs::path db = path("killed.sqlite");
  std::mt19937 random(20240607);
  int killed_midway = 0;
  for (int round = 0; round < 4; ++round) {
    const std::size_t before = fs::exists(db) ? SweepStore(db, SweepStoreAccess::kReadOnly).size() : 0;
    if (before == total) break;
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      const CliResult result = sweep(db, {"--jobs", "2"});
      ::_exit(result.status);
    }
    // Wait for this run's first new row (or the end), then kill it a random 0-80 ms later.
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (std::chrono::steady_clock::now() < deadline) {
      int status = 0;
      if (::waitpid(child, &status, WNOHANG) == child) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      try {
        if (fs::exists(db) && SweepStore(db, SweepStoreAccess::kReadOnly).size() > before) break;
      } catch (const doggy::experiments::SweepStoreError&) {
        // the child is creating the file
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(std::uniform_int_distribution<int>(0, 80)(random)));
    ::kill(child, SIGKILL);
    int status = 0;
    ASSERT_EQ(::waitpid(child, &status, 0), child);
    const std::size_t after = SweepStore(db, SweepStoreAccess::kReadOnly).size();
    if (WIFSIGNALED(status) && after < total) ++killed_midway;
    EXPECT_GE(after, before) << "rows lost in round " << round;
  }
  EXPECT_GE(killed_midway, 1) << "no kill landed inside the sweep";
  const CliResult finish = sweep(db, {"--jobs", "2"});
  ASSERT_EQ(finish.status, 0) << finish.err;
  EXPECT_EQ(deterministicRows(db), deterministicRows(reference));
}

// Issue 15: a sweep killed while creating its database used to leave a 0-byte file that the rerun
// refused ("not a sweep database"); an empty file is a fresh database.
TEST_F(DoggySweep, AnEmptyDbFileIsTakenAsAFreshDatabase) {
  const fs::path reference = path("reference.sqlite");
  ASSERT_EQ(sweep(reference, {"--jobs", "2"}).status, 0);
  const fs::path db = writeFile("empty.sqlite", "");
  ASSERT_EQ(fs::file_size(db), 0U);
  const CliResult result = sweep(db, {"--jobs", "2"});
  ASSERT_EQ(result.status, 0) << result.err;
  EXPECT_EQ(deterministicRows(db), deterministicRows(reference));
  EXPECT_EQ(filesIn(root_), (std::vector<std::string>{"empty.sqlite", "reference.sqlite"}));
  // An empty merge output likewise.
  const fs::path merged = writeFile("merged.sqlite", "");
  const CliResult merge = runCli({"sweep", "merge", "--db", merged.string(), reference.string()});
  ASSERT_EQ(merge.status, 0) << merge.err;
  EXPECT_EQ(deterministicRows(merged), deterministicRows(reference));
}

// Issue 15: two sweeps on one --db (1 s apart the second redid finished work and died with exit
// 1). The first holds the database's lock for its run: a second one, while the first is stopped
// half-way (SIGSTOP), is refused with exit 2 naming the first's process, and writes nothing;
// after the first ends a rerun proceeds, and the rows are those of one uninterrupted run.
TEST_F(DoggySweep, ASecondWriterIsRefusedWhileTheFirstRuns) {
  const fs::path reference = path("reference.sqlite");
  ASSERT_EQ(sweep(reference, {"--jobs", "2"}).status, 0);
  const std::size_t total = SweepStore(reference, SweepStoreAccess::kReadOnly).size();
  const fs::path db = path("shared.sqlite");
  const pid_t first = ::fork();
  ASSERT_GE(first, 0);
  if (first == 0) ::_exit(sweep(db, {"--jobs", "1"}).status);
  // Stop the first once it has written a row (it is half-way: 8 evaluations of ~50 ms each).
  bool running = false;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!running && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    try {
      running = fs::exists(db) && SweepStore(db, SweepStoreAccess::kReadOnly).size() > 0;
    } catch (const doggy::experiments::SweepStoreError&) {
    }
  }
  ASSERT_TRUE(running) << "the first sweep wrote no row";
  ASSERT_EQ(::kill(first, SIGSTOP), 0);
  const CliResult second = sweep(db, {"--jobs", "1"});
  ASSERT_EQ(::kill(first, SIGCONT), 0);
  EXPECT_EQ(second.status, doggy::experiments::kExitUsage) << second.err;
  EXPECT_EQ(countLines(second.err), 1U) << second.err;
  EXPECT_NE(second.err.find(fmt::format("--db {}: in use by process {} since 20", db.string(), first)), std::string::npos)
      << second.err;
  int status = 0;
  ASSERT_EQ(::waitpid(first, &status, 0), first);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "the first sweep failed: the second wrote into its database";
  EXPECT_EQ(deterministicRows(db), deterministicRows(reference));
  // The lock ends with its owner: a rerun proceeds (and finds everything done).
  const CliResult rerun = sweep(db, {"--jobs", "1"});
  ASSERT_EQ(rerun.status, 0) << rerun.err;
  EXPECT_NE(rerun.err.find(fmt::format("{} already in", total)), std::string::npos) << rerun.err;
  EXPECT_EQ(leftovers(root_), std::vector<std::string>{});
}

// Issue 15: two sweeps started together on one new --db (one used to exit 2 in the creation
// race). Each either runs (exit 0) or is refused as the second writer (exit 2, "in use by
// process"); none fails, and the database ends with the rows of one run.
TEST_F(DoggySweep, TwoSweepsStartedTogetherLeaveTheRowsIntact) {
  const fs::path reference = path("reference.sqlite");
  ASSERT_EQ(sweep(reference, {"--jobs", "2"}).status, 0);
  for (int round = 0; round < 3; ++round) {
    const fs::path db = path(fmt::format("together-{}.sqlite", round));
    std::vector<pid_t> children;
    for (int k = 0; k < 2; ++k) {
      const pid_t child = ::fork();
      ASSERT_GE(child, 0);
      if (child == 0) {
        const CliResult result = sweep(db, {"--jobs", "1"});
        std::ofstream(path(fmt::format("err-{}-{}.txt", round, k))) << result.err;
        ::_exit(result.status);
      }
      children.push_back(child);
    }
    int ran = 0;
    for (int k = 0; k < 2; ++k) {
      int status = 0;
      ASSERT_EQ(::waitpid(children[static_cast<std::size_t>(k)], &status, 0), children[static_cast<std::size_t>(k)]);
      ASSERT_TRUE(WIFEXITED(status));
      const std::string err = readFile(path(fmt::format("err-{}-{}.txt", round, k)));
      if (WEXITSTATUS(status) == 0) {
        ++ran;
      } else {
        EXPECT_EQ(WEXITSTATUS(status), doggy::experiments::kExitUsage) << err;
        EXPECT_NE(err.find("in use by process"), std::string::npos) << err;
      }
    }
    EXPECT_GE(ran, 1) << "round " << round;
    EXPECT_EQ(deterministicRows(db), deterministicRows(reference)) << "round " << round;
  }
  EXPECT_EQ(leftovers(root_), std::vector<std::string>{});
}

// Issue 15: refusals and read-only commands (compare, report, a refused merge's inputs, a sweep
// refusing a database of another sweep) left -wal and -shm files beside the databases.
TEST_F(DoggySweep, ReadingCommandsLeaveNoWalOrShmFilesBesideTheDatabases) {
  const fs::path db = path("tiny.sqlite");
  ASSERT_EQ(sweep(db, {"--shard", "1/2"}).status, 0);
  const fs::path other = path("other.sqlite");
  ASSERT_EQ(sweep(other, {"--shard", "2/2"}).status, 0);
  EXPECT_EQ(leftovers(root_), std::vector<std::string>{}) << "after the sweeps";

  EXPECT_EQ(runCli({"sweep", "compare", db.string(), other.string()}).status, 1);
  EXPECT_EQ(leftovers(root_), std::vector<std::string>{}) << "after sweep compare";

  const CliResult report = runCli({"sweep", "report", "--db", db.string(), "--out", path("report").string()});
  EXPECT_EQ(report.status, 0) << report.err;
  EXPECT_EQ(leftovers(root_), std::vector<std::string>{}) << "after sweep report";

  const fs::path text = writeFile("notes.sqlite", "not a database\n");
  const CliResult merge = runCli({"sweep", "merge", "--db", text.string(), db.string(), other.string()});
  EXPECT_EQ(merge.status, doggy::experiments::kExitUsage) << merge.err;
  EXPECT_EQ(leftovers(root_), std::vector<std::string>{}) << "after a refused sweep merge";

  const fs::path other_config = writeFile("other.yaml", readFile(kTinyConfig) + "repeats: 2\n");
  fs::copy_file(fs::path(kTinyConfig).parent_path() / "tiny-tasks.csv", path("tiny-tasks.csv"));
  EXPECT_EQ(sweep(db, {}, other_config).status, doggy::experiments::kExitUsage);
  EXPECT_EQ(leftovers(root_), std::vector<std::string>{}) << "after a refused sweep";
  EXPECT_EQ(SweepStore(db, SweepStoreAccess::kReadOnly).size(), 4U);
  EXPECT_EQ(leftovers(root_), std::vector<std::string>{}) << "after reading with SweepStore";
}

// Issue 15: `sweep merge --help` and `sweep compare --help` showed the sweep's own exit statuses.
TEST_F(DoggySweep, MergeAndCompareHelpShowTheirOwnExitStatuses) {
  const CliResult merge = runCli({"sweep", "merge", "--help"});
  EXPECT_EQ(merge.status, 0) << merge.err;
  EXPECT_NE(merge.out.find("Exit status: 0 every row of the inputs is in --db"), std::string::npos) << merge.out;
  const CliResult compare = runCli({"sweep", "compare", "--help"});
  EXPECT_EQ(compare.status, 0) << compare.err;
  EXPECT_NE(compare.out.find("Exit status: 0 the same evaluations; 1 different"), std::string::npos) << compare.out;
  for (const CliResult* help : {&merge, &compare}) {
    EXPECT_EQ(help->out.find("every evaluation of the shard"), std::string::npos) << help->out;
  }
}

}  // namespace
