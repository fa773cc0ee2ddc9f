// A command's files in --out are one set (issue 15 §2): a failed run leaves nothing of an earlier
// set that the next step would consume (export's policy.frames, calibrate's parameters.yaml), an
// output error leaves the earlier set as it was, SIGTERM and SIGINT leave no temporary and either
// the whole earlier set or the whole new one, files doggy did not write stay, and an unwritable
// --out is refused before anything runs. The signal tests run the command in a forked child and
// stop it at seeded random moments of its compute and write phases; one holds a signal over the
// commit to check that it waits for the whole set.
#include <gtest/gtest.h>

#include <grp.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "command.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "doggy/problems/random_tasks.hpp"
#include "doggy/problems/task_set.hpp"
#include "doggy/robot/parameters.hpp"
#include "interrupt_cleanup.hpp"
#include "output_directory.hpp"
#include "support/cli_fixture.hpp"

namespace {

namespace fs = std::filesystem;
using namespace doggy::test;  // runCli, readFile, countLines, TempFolderTest

/// Every entry of `folder`, hidden ones included: name → contents ("<folder>" for a folder).
using Snapshot = std::map<std::string, std::string>;

Snapshot snapshot(const fs::path& folder) {
  Snapshot files;
  for (const fs::directory_entry& entry : fs::directory_iterator(folder)) {
    files[entry.path().filename().string()] = entry.is_directory() ? "<folder>" : readFile(entry.path());
  }
  return files;
}

std::vector<std::string> namesOf(const Snapshot& files) {
  std::vector<std::string> names;
  for (const auto& [name, contents] : files) names.push_back(name);
  return names;
}

/// The names whose entry differs between `a` and `b` (added, removed or changed).
std::vector<std::string> changedEntries(const Snapshot& a, const Snapshot& b) {
  std::vector<std::string> names;
  for (const auto& [name, contents] : a) {
    if (!b.contains(name) || b.at(name) != contents) names.push_back(name);
  }
  for (const auto& [name, contents] : b) {
    if (!a.contains(name)) names.push_back(name);
  }
  return names;
}

/// Puts `files` back as the whole content of `folder`.
void restore(const fs::path& folder, const Snapshot& files) {
  fs::remove_all(folder);
  fs::create_directories(folder);
  for (const auto& [name, contents] : files) std::ofstream(folder / name, std::ios::binary) << contents;
}

/// Entry names and their inode, size and modification time: what changes when a file is written.
std::string listing(const fs::path& folder) {
  std::string text;
  std::error_code error;
  for (fs::directory_iterator it(folder, error), end; !error && it != end; it.increment(error)) {
    struct stat info {};
    if (::lstat(it->path().c_str(), &info) != 0) continue;
    text += fmt::format("{} {} {} {}\n", it->path().filename().string(), info.st_ino, info.st_size,
                        info.st_mtim.tv_nsec);
  }
  return text;
}

/// Names doggy uses while it writes: no interrupted run may leave one.
std::vector<std::string> temporariesIn(const Snapshot& files) {
  std::vector<std::string> found;
  for (const auto& [name, contents] : files) {
    if (name.find(".tmp-") != std::string::npos || name.rfind(".doggy-staging", 0) == 0) found.push_back(name);
  }
  return found;
}

/// `now` is exactly `earlier`, or has the names of `fresh` and no file of `earlier` where the two
/// runs differ (a file both runs write identically, such as a plot's script, counts as either).
void expectEarlierOrNewSet(const Snapshot& now, const Snapshot& earlier, const Snapshot& fresh) {
  EXPECT_EQ(temporariesIn(now), std::vector<std::string>{});
  if (now == earlier) return;
  EXPECT_EQ(namesOf(now), namesOf(fresh)) << "neither the earlier set nor the new one";
  for (const auto& [name, contents] : now) {
    const auto old = earlier.find(name);
    const auto reference = fresh.find(name);
    const bool only_in_earlier = old != earlier.end() && contents == old->second &&
                                 (reference == fresh.end() || reference->second != old->second);
    EXPECT_FALSE(only_in_earlier) << name << " is the earlier run's, beside files of the new run";
  }
}

class OutputSets : public TempFolderTest {
 protected:
  OutputSets() : TempFolderTest("doggy-outsets") {}

  void SetUp() override {
    TempFolderTest::SetUp();
    doggy::problems::BattingConfig config =
        doggy::problems::loadBattingConfig(doggy::problems::defaultBattingConfigFile());
    config.horizon_s = 0.8;  // a short horizon keeps the bench fast
    config_file_ = writeFile("short.yaml", doggy::problems::formatBattingConfig(config));
    const doggy::robot::RobotParameters parameters =
        doggy::robot::loadParameters(doggy::robot::defaultParameterFile());
    for (const std::uint64_t seed : {3U, 4U}) {
      writeFile(fmt::format("tasks-{}.csv", seed),
                doggy::problems::formatTaskSet(doggy::problems::randomTaskSet(parameters, 2, seed)));
    }
  }

  std::vector<std::string> bench(const fs::path& out, std::uint64_t task_seed) const {
    return {"bench",    "--solvers", "tloc", "--config", config_file_.string(), "--tasks",
            path(fmt::format("tasks-{}.csv", task_seed)).string(), "--out", out.string()};
  }

  static std::vector<std::string> simulate(const fs::path& out, int seed) {
    return {"simulate", "--duration", "2", "--seed", std::to_string(seed), "--out", out.string()};
  }

  /// Runs `arguments` in a child process and stops it with `signal`: `delay_ms` after the start,
  /// or, with `after_first_write`, that long after the output folder first changes. Returns the
  /// child's wait status.
  static int stopChild(const std::vector<std::string>& arguments, const fs::path& out, int signal, int delay_ms,
                       bool after_first_write) {
    const std::string before = listing(out);
    const pid_t child = ::fork();
    if (child == 0) {
      std::signal(SIGINT, SIG_DFL);
      std::signal(SIGTERM, SIG_DFL);
      ::_exit(runCli(arguments).status);
    }
    EXPECT_GT(child, 0);
    if (after_first_write) {
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
      int status = 0;
      while (listing(out) == before && std::chrono::steady_clock::now() < deadline) {
        if (::waitpid(child, &status, WNOHANG) == child) return status;
        std::this_thread::sleep_for(std::chrono::microseconds(500));
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
    ::kill(child, signal);
    int status = 0;
    EXPECT_EQ(::waitpid(child, &status, 0), child);
    return status;
  }

  /// Stops `next` (run into a folder holding the set of `earlier`) at seeded random moments with
  /// SIGTERM and SIGINT; after each, the folder holds the earlier set or the whole new one.
  void expectSignalsLeaveWholeSets(const std::vector<std::string>& earlier, const std::vector<std::string>& next,
                                   const fs::path& out, const fs::path& reference, int write_phase_ms) {
    ASSERT_EQ(runCli(earlier).status, 0);
    const Snapshot earlier_set = snapshot(out);
    std::vector<std::string> fresh_arguments = next;
    std::replace(fresh_arguments.begin(), fresh_arguments.end(), out.string(), reference.string());
    ASSERT_EQ(runCli(fresh_arguments).status, 0);
    const Snapshot fresh = snapshot(reference);
    std::mt19937 random(20240615);
    int stopped = 0;
    for (const int signal : {SIGTERM, SIGINT}) {
      for (int round = 0; round < 4; ++round) {
        const bool compute_phase = round == 0;
        const int delay_ms = std::uniform_int_distribution<int>(0, compute_phase ? 150 : write_phase_ms)(random);
        SCOPED_TRACE(fmt::format("signal {}, {} ms after the {}", signal, delay_ms,
                                 compute_phase ? "start" : "first write"));
        restore(out, earlier_set);
        const int status = stopChild(next, out, signal, delay_ms, !compute_phase);
        if (WIFSIGNALED(status)) {
          EXPECT_EQ(WTERMSIG(status), signal);
          ++stopped;
        } else {
          EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "status " << status;
        }
        expectEarlierOrNewSet(snapshot(out), earlier_set, fresh);
      }
    }
    EXPECT_GE(stopped, 4) << "too few signals landed while the command ran";
  }

  fs::path config_file_;
};

// --- a failed run leaves nothing of the earlier set ---------------------------------------------

// Before: the refused export exited 1 with a summary saying there is no policy, beside the
// earlier export's policy.frames and policy.csv, which doggy deploy would have played.
TEST_F(OutputSets, AFailedExportLeavesNoEarlierPolicy) {
  const fs::path out = path("export");
  ASSERT_EQ(runCli({"export", "--out", out.string()}).status, 0);
  ASSERT_TRUE(fs::exists(out / "policy.frames"));
  const CliResult refused = runCli({"export", "--solver", "tloc", "--v-d", "5,5,0", "--out", out.string()});
  EXPECT_EQ(refused.status, doggy::experiments::kExitFailure) << refused.err;
  const nlohmann::json summary = nlohmann::json::parse(readFile(out / "summary.json"));
  EXPECT_EQ(summary["status"], "policy refused");
  EXPECT_EQ(summary["files"], nlohmann::json::array());
  EXPECT_FALSE(fs::exists(out / "policy.frames"));
  EXPECT_FALSE(fs::exists(out / "policy.csv"));
  EXPECT_EQ(namesOf(snapshot(out)), (std::vector<std::string>{".doggy-outputs", "summary.json"}));
}

// Before: a header export into a folder of a frames export left the earlier policy.frames.
TEST_F(OutputSets, AnExportInTheOtherFormatRemovesTheEarlierFormatsFiles) {
  const fs::path out = path("export");
  ASSERT_EQ(runCli({"export", "--out", out.string()}).status, 0);
  ASSERT_EQ(runCli({"export", "--format", "header", "--out", out.string()}).status, 0);
  EXPECT_EQ(namesOf(snapshot(out)), (std::vector<std::string>{".doggy-outputs", "doggy_config.h", "doggy_gains.h",
                                                              "policy.csv", "summary.json"}));
}

// Before: the calibration that did not converge left the earlier run's parameters.yaml (and its
// states.csv and plots) beside its own summary.json, with only a warning.
TEST_F(OutputSets, AFailedCalibrationLeavesNoEarlierParameterFile) {
  ASSERT_EQ(runCli({"simulate", "--excitation", "calibration", "--model", "rigid", "--coriolis", "off",
                    "--sensor-noise", "off", "--duration", "2", "--out", path("sim").string()})
                .status,
            0);
  const fs::path log = path("sim") / "log.csv";
  const fs::path out = path("cal");
  const CliResult identified = runCli({"calibrate", "--log", log.string(), "--model", "rigid", "--perturb", "0",
                                       "--out", out.string()});
  ASSERT_EQ(identified.status, 0) << identified.err;
  ASSERT_TRUE(fs::exists(out / "parameters.yaml"));
  const CliResult failed = runCli({"calibrate", "--log", log.string(), "--model", "rigid", "--perturb", "0.2",
                                   "--max-iterations", "1", "--out", out.string()});
  EXPECT_EQ(failed.status, doggy::experiments::kExitFailure) << failed.err;
  EXPECT_EQ(nlohmann::json::parse(readFile(out / "summary.json"))["identified"], false);
  EXPECT_EQ(namesOf(snapshot(out)),
            (std::vector<std::string>{".doggy-outputs", "solver_report.txt", "summary.json"}));
}

// An output error (here a link planted where the plot goes) stops the run before it publishes:
// the earlier set stays exactly as it was. Before: config.yaml, simulation.csv, log.csv and
// summary.json were already replaced by the new run's when the plot was refused.
TEST_F(OutputSets, AnOutputErrorLeavesTheEarlierSetAsItWas) {
  const fs::path out = path("sim");
  ASSERT_EQ(runCli(simulate(out, 1)).status, 0);
  const fs::path victim = writeFile("victim.png", "keep me");
  fs::remove(out / "simulation.png");
  fs::create_symlink(victim, out / "simulation.png");
  const Snapshot earlier = snapshot(out);
  const CliResult refused = runCli(simulate(out, 2));
  EXPECT_EQ(refused.status, doggy::experiments::kExitFailure) << refused.err;
  EXPECT_NE(refused.err.find((out / "simulation.png").string() + ": is a symbolic link"), std::string::npos)
      << refused.err;
  EXPECT_EQ(changedEntries(snapshot(out), earlier), std::vector<std::string>{});
  EXPECT_TRUE(fs::is_symlink(fs::symlink_status(out / "simulation.png")));
}

// --- which files are the earlier set's ------------------------------------------------------------

// The manifest names the earlier set: a file it lists that the new run does not write goes; a file
// doggy did not write stays, and so does a listed name that is no longer a regular file. In a
// folder without a manifest (an older doggy's), the names the command writes stand for the set.
TEST_F(OutputSets, AManifestListedStaleFileIsRemovedAndAForeignFileKept) {
  const fs::path out = path("export");
  ASSERT_EQ(runCli({"export", "--out", out.string()}).status, 0);
  writeFile("export/notes.txt", "mine");
  fs::remove(out / "policy.csv");
  fs::create_directory(out / "policy.csv");  // listed in the manifest, but now the user's folder
  const CliResult refused = runCli({"export", "--solver", "tloc", "--v-d", "5,5,0", "--out", out.string()});
  EXPECT_EQ(refused.status, doggy::experiments::kExitFailure) << refused.err;
  EXPECT_EQ(namesOf(snapshot(out)),
            (std::vector<std::string>{".doggy-outputs", "notes.txt", "policy.csv", "summary.json"}));
  EXPECT_EQ(readFile(out / "notes.txt"), "mine");

  // An older doggy's folder: no manifest, an earlier policy.frames and a file of the user's.
  const fs::path legacy = path("legacy");
  fs::create_directory(legacy);
  writeFile("legacy/policy.frames", "frames of an older doggy");
  writeFile("legacy/policy.frames.bak", "the user's copy");
  const CliResult legacy_refused =
      runCli({"export", "--solver", "tloc", "--v-d", "5,5,0", "--out", legacy.string()});
  EXPECT_EQ(legacy_refused.status, doggy::experiments::kExitFailure) << legacy_refused.err;
  EXPECT_EQ(namesOf(snapshot(legacy)),
            (std::vector<std::string>{".doggy-outputs", "policy.frames.bak", "summary.json"}));
}

// --- signals ------------------------------------------------------------------------------------

// Before: SIGTERM during the run left a 3 MB .simulation.csv.tmp-PID-1, and during the write phase
// a new config.yaml and simulation.csv beside the earlier summary.json and plot.
TEST_F(OutputSets, SigtermOrSigintToSimulateLeavesTheEarlierOrTheNewSet) {
  expectSignalsLeaveWholeSets(simulate(path("sim"), 1), simulate(path("sim"), 2), path("sim"), path("reference"),
                              600);
}

// Before: SIGINT or SIGTERM in the write phase left the new results.csv and summary.json beside
// the earlier run's plots, and .errors.png.tmp-PID files.
TEST_F(OutputSets, SigtermOrSigintToBenchLeavesTheEarlierOrTheNewSet) {
  expectSignalsLeaveWholeSets(bench(path("bench"), 3), bench(path("bench"), 4), path("bench"), path("reference"),
                              600);
}

// A signal that comes while the set is being published waits for it: here commit() runs with the
// signals held (as it holds them itself) and the signal is taken by another thread's handler,
// which only notes it. The folder ends with the whole new set, and then the signal ends the process.
TEST_F(OutputSets, ASignalWhileTheSetIsPublishedActsOnceTheSetIsWhole) {
  const fs::path out = path("out");
  const pid_t child = ::fork();
  if (child == 0) {
    std::signal(SIGTERM, SIG_DFL);
    doggy::experiments::OutputDirectory dir = doggy::experiments::OutputDirectory::create(out);
    dir.writeFile("a.txt", "a");
    dir.writeFile("b.txt", "b");
    std::atomic<bool> done{false};
    std::thread other([&done] {
      while (!done) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    });
    {
      const doggy::experiments::DeferredInterrupts held;
      ::kill(::getpid(), SIGTERM);
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      dir.commit();
    }
    done = true;
    other.join();
    ::_exit(0);
  }
  ASSERT_GT(child, 0);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGTERM) << "status " << status;
  EXPECT_EQ(namesOf(snapshot(out)), (std::vector<std::string>{".doggy-outputs", "a.txt", "b.txt"}));
  EXPECT_EQ(readFile(out / "b.txt"), "b");
}

// --- an unwritable --out is refused up front ----------------------------------------------------

/// `doggy <arguments>` as a user without write permission on the test's folders: in-process,
/// or, when the tests run as root (who may write anywhere), in a child as the user nobody.
CliResult runCliUnprivileged(const fs::path& root, const std::vector<std::string>& arguments) {
  if (::geteuid() != 0) return runCli(arguments);
  fs::permissions(root, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec |
                            fs::perms::others_read | fs::perms::others_exec);
  int pipe_fds[2];
  EXPECT_EQ(::pipe(pipe_fds), 0);
  const pid_t child = ::fork();
  if (child == 0) {
    ::close(pipe_fds[0]);
    constexpr uid_t kNobody = 65534;
    if (::setgroups(0, nullptr) != 0 || ::setgid(kNobody) != 0 || ::setuid(kNobody) != 0) ::_exit(99);
    const CliResult result = runCli(arguments);
    const std::string text = std::to_string(result.status) + "\n" + result.err;
    static_cast<void>(::write(pipe_fds[1], text.data(), text.size()));
    ::_exit(0);
  }
  ::close(pipe_fds[1]);
  std::string text;
  char buffer[4096];
  for (ssize_t count; (count = ::read(pipe_fds[0], buffer, sizeof buffer)) > 0;) {
    text.append(buffer, static_cast<std::size_t>(count));
  }
  ::close(pipe_fds[0]);
  int status = 0;
  EXPECT_EQ(::waitpid(child, &status, 0), child);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "the unprivileged child failed: " << status;
  CliResult result;
  const std::size_t newline = text.find('\n');
  if (newline == std::string::npos) return result;
  result.status = std::stoi(text.substr(0, newline));
  result.err = text.substr(newline + 1);
  return result;
}

// Before: doggy bench ran every task and solver and only then failed (exit 1) on the first file.
TEST_F(OutputSets, BenchRefusesAnUnwritableOutBeforeRunningAnything) {
  const fs::path out = path("locked");
  fs::create_directory(out);
  fs::permissions(out, fs::perms::owner_read | fs::perms::owner_exec | fs::perms::group_read |
                           fs::perms::group_exec | fs::perms::others_read | fs::perms::others_exec);
  const CliResult locked = runCliUnprivileged(root_, bench(out, 3));
  EXPECT_EQ(locked.status, doggy::experiments::kExitUsage) << locked.err;
  EXPECT_EQ(countLines(locked.err), 1U) << locked.err;
  EXPECT_NE(locked.err.find(fmt::format("doggy bench: --out {}: the folder is not writable", out.string())),
            std::string::npos)
      << locked.err;
  // A folder still to be created, below one that does not take new files.
  const fs::path below = out / "run" / "1";
  const CliResult nested = runCliUnprivileged(root_, bench(below, 3));
  EXPECT_EQ(nested.status, doggy::experiments::kExitUsage) << nested.err;
  EXPECT_EQ(countLines(nested.err), 1U) << nested.err;
  EXPECT_NE(nested.err.find(fmt::format("--out {}: cannot be created: {} is not writable", below.string(),
                                        out.string())),
            std::string::npos)
      << nested.err;
  EXPECT_TRUE(fs::is_empty(out));
}

}  // namespace
