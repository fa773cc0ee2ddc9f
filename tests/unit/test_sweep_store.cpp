// The sweep results database (issue 7, experiments/campaigns/sweep_store.hpp): rows survive reopening
// and a killed writer, a key is never written twice, a database of another sweep is refused,
// shards merge into what one writer would have written, and bad files get a clear error. Issue 15:
// a database is created whole (a kill during creation leaves none or a complete one), the
// writer's lock is exclusive and names its owner, and reading leaves no -wal/-shm beside the file.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "support/cli_fixture.hpp"
#include "sweep_store.hpp"

namespace {

namespace fs = std::filesystem;
using doggy::experiments::SweepRow;
using doggy::experiments::SweepStore;
using doggy::experiments::SweepStoreAccess;
using doggy::experiments::SweepStoreBusy;
using doggy::experiments::SweepStoreError;
using doggy::experiments::SweepStoreLock;

std::vector<std::string> filesIn(const fs::path& folder) {
  std::vector<std::string> names;
  for (const fs::directory_entry& entry : fs::directory_iterator(folder)) names.push_back(entry.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

class SweepStoreTest : public doggy::test::TempFolderTest {
 protected:
  SweepStoreTest() : TempFolderTest("doggy-sweep-store") {}
};

SweepRow row(int i) {
  return SweepRow{"eval-" + std::to_string(1000 + i), "{\"w_p\": " + std::to_string(i) + "}",
                  "{\"position_error_m\": " + std::to_string(0.001 * i) + "}", "ok", 0.1 * i, ""};
}

TEST_F(SweepStoreTest, RowsSurviveReopeningAndAKeyIsWrittenOnce) {
  {
    SweepStore store(path("sweep.sqlite"));
    for (int i = 0; i < 5; ++i) store.insert(row(i));
    EXPECT_THROW(store.insert(row(2)), SweepStoreError);
    store.setMetaOnce("config", "grid: w_p");
    store.setMetaOnce("config", "grid: w_p");  // the same again is fine
  }
  SweepStore again(path("sweep.sqlite"));
  EXPECT_EQ(again.size(), 5U);
  EXPECT_TRUE(again.contains("eval-1003"));
  EXPECT_FALSE(again.contains("eval-1005"));
  const std::vector<SweepRow> rows = again.rows();
  ASSERT_EQ(rows.size(), 5U);
  EXPECT_EQ(rows[3].settings_json, row(3).settings_json);
  EXPECT_EQ(rows[3].metrics_json, row(3).metrics_json);
  EXPECT_DOUBLE_EQ(rows[3].wall_time_s, 0.3);
  EXPECT_EQ(rows[3].finished_utc.size(), 20U);  // 2026-12-13T06:00:00Z
  EXPECT_EQ(again.meta("config"), "grid: w_p");
  EXPECT_THROW(again.setMetaOnce("config", "random: w_v"), SweepStoreError);  // another sweep's database
}

// A writer killed at random points: every row it committed is there, intact, and the database
// opens and takes more rows.
TEST_F(SweepStoreTest, AKilledWriterLosesNoCommittedRow) {
  const fs::path file = path("killed.sqlite");
  for (int attempt = 0; attempt < 5; ++attempt) {
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      try {
        SweepStore store(file);
        for (int i = 0;; ++i) {
          const SweepRow r = row(attempt * 100000 + i);
          if (!store.contains(r.key)) store.insert(r);
        }
      } catch (...) {
      }
      std::_Exit(3);
    }
    ::usleep(static_cast<useconds_t>(20000 + 15000 * attempt));
    ::kill(child, SIGKILL);
    int status = 0;
    ASSERT_EQ(::waitpid(child, &status, 0), child);
    ASSERT_TRUE(WIFSIGNALED(status)) << "the writer stopped by itself";
  }
  SweepStore store(file);
  const std::vector<SweepRow> rows = store.rows();
  EXPECT_GT(rows.size(), 5U);
  for (const SweepRow& r : rows) {
    const int i = std::stoi(r.key.substr(5)) - 1000;
    EXPECT_EQ(r.settings_json, row(i).settings_json) << r.key;
    EXPECT_EQ(r.metrics_json, row(i).metrics_json) << r.key;
  }
  store.insert(row(-1));
  EXPECT_EQ(store.size(), rows.size() + 1);
}

TEST_F(SweepStoreTest, ShardsMergeIntoWhatOneWriterWrites) {
  SweepStore whole(path("whole.sqlite"));
  SweepStore first(path("shard-1.sqlite"));
  SweepStore second(path("shard-2.sqlite"));
  for (int i = 0; i < 10; ++i) {
    whole.insert(row(i));
    (i % 2 == 0 ? first : second).insert(row(i));
  }
  SweepStore merged(path("merged.sqlite"));
  EXPECT_EQ(merged.merge(first), 5U);
  EXPECT_EQ(merged.merge(second), 5U);
  EXPECT_EQ(merged.merge(second), 0U);  // merging twice adds nothing
  const std::vector<SweepRow> a = whole.rows(), b = merged.rows();
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].key, b[i].key);
    EXPECT_EQ(a[i].settings_json, b[i].settings_json);
    EXPECT_EQ(a[i].metrics_json, b[i].metrics_json);
  }
  // A shard that disagrees about a key is refused whole.
  SweepStore conflicting(path("conflict.sqlite"));
  SweepRow changed = row(3);
  changed.metrics_json = "{\"position_error_m\": 9}";
  conflicting.insert(changed);
  conflicting.insert(row(42));
  EXPECT_THROW(merged.merge(conflicting), SweepStoreError);
  EXPECT_FALSE(merged.contains(row(42).key));
}

TEST_F(SweepStoreTest, AGroupOfRowsIsWrittenWholeOrNotAtAll) {
  SweepStore store(path("group.sqlite"));
  store.insert(std::vector<SweepRow>{row(0), row(1), row(2)});
  EXPECT_EQ(store.size(), 3U);
  // A group with a key that is there already: none of its rows is written.
  EXPECT_THROW(store.insert(std::vector<SweepRow>{row(3), row(1), row(4)}), SweepStoreError);
  EXPECT_EQ(store.size(), 3U);
  EXPECT_FALSE(store.contains(row(3).key));
  // A group with one key twice likewise.
  EXPECT_THROW(store.insert(std::vector<SweepRow>{row(5), row(5)}), SweepStoreError);
  EXPECT_FALSE(store.contains(row(5).key));
  store.insert(std::vector<SweepRow>{});  // nothing to write is no error
  store.insert(std::vector<SweepRow>{row(3), row(4)});
  SweepStore again(path("group.sqlite"));
  ASSERT_EQ(again.size(), 5U);
  EXPECT_EQ(again.rows()[4].metrics_json, row(4).metrics_json);
}

TEST_F(SweepStoreTest, ADatabaseOfAnotherSweepIsNotMerged) {
  SweepStore ours(path("ours.sqlite"));
  ours.setMetaOnce("sweep", "grid: w_p");
  ours.insert(row(0));
  SweepStore theirs(path("theirs.sqlite"));
  theirs.setMetaOnce("sweep", "grid: w_u");
  theirs.setMetaOnce("robot_parameters", "doggy.yaml");
  theirs.insert(row(1));
  EXPECT_THROW(ours.merge(theirs), SweepStoreError);
  EXPECT_FALSE(ours.contains(row(1).key));
  // One of the same sweep is merged, and the meta it has that ours lacks comes with it.
  SweepStore shard(path("shard.sqlite"));
  shard.setMetaOnce("sweep", "grid: w_p");
  shard.setMetaOnce("robot_parameters", "doggy.yaml");
  shard.insert(row(2));
  EXPECT_EQ(ours.merge(shard), 1U);
  EXPECT_EQ(ours.meta("robot_parameters"), "doggy.yaml");
}

TEST_F(SweepStoreTest, AFileThatIsNotADatabaseIsAClearError) {
  std::ofstream(path("notes.sqlite")) << "these are not the rows you are looking for\n";
  try {
    SweepStore store(path("notes.sqlite"));
    FAIL() << "opened a text file";
  } catch (const SweepStoreError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("notes.sqlite"), std::string::npos) << message;
    EXPECT_NE(message.find("not a database"), std::string::npos) << message;
  }
  EXPECT_THROW(SweepStore(path("no-such-folder") / "x.sqlite"), SweepStoreError);
}

// Issue 15: a writer killed while creating the database left a 0-byte file without the tables.
// Killed at random points of its creation, it now leaves no database or a complete one, and the
// next writer's lock removes its temporary file.
TEST_F(SweepStoreTest, AWriterKilledWhileCreatingLeavesNoDatabaseOrAWholeOne) {
  const fs::path file = path("new.sqlite");
  std::mt19937 random(15);
  int absent = 0, whole = 0;
  for (int attempt = 0; attempt < 24; ++attempt) {
    std::error_code ignored;
    for (const std::string& name : filesIn(root_)) fs::remove(path(name), ignored);
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      try {
        SweepStore store(file);
      } catch (...) {
      }
      ::pause();  // created: wait for the kill
      std::_Exit(3);
    }
    ::usleep(static_cast<useconds_t>(std::uniform_int_distribution<int>(0, 30000)(random)));
    ::kill(child, SIGKILL);
    int status = 0;
    ASSERT_EQ(::waitpid(child, &status, 0), child);
    if (!fs::exists(file)) {
      ++absent;
      continue;
    }
    ++whole;
    try {
      EXPECT_EQ(SweepStore(file, SweepStoreAccess::kReadOnly).size(), 0U);
    } catch (const SweepStoreError& error) {
      ADD_FAILURE() << "attempt " << attempt << ": a killed creation left " << fs::file_size(file)
                    << " bytes that are not a sweep database: " << error.what();
    }
  }
  EXPECT_GT(absent + whole, 0);
  // The next writer cleans up after a killed creation and leaves one file (and a file of the
  // user's that merely starts alike).
  std::ofstream(path("new.sqlite.new-backup.sqlite")) << "mine";
  {
    const SweepStoreLock lock = SweepStoreLock::acquire(file);
    SweepStore store(file);
    store.insert(row(1));
  }
  EXPECT_EQ(filesIn(root_), (std::vector<std::string>{"new.sqlite", "new.sqlite.new-backup.sqlite"}));
}

TEST_F(SweepStoreTest, AnEmptyFileIsAFreshDatabase) {
  const fs::path file = path("empty.sqlite");
  std::ofstream(file).close();
  std::ofstream(path("empty.sqlite-wal")) << "stale";  // SQLite drops a -wal beside an empty file
  {
    SweepStore store(file);
    store.insert(row(7));
  }
  EXPECT_EQ(SweepStore(file, SweepStoreAccess::kReadOnly).rows().at(0).key, row(7).key);
  EXPECT_EQ(filesIn(root_), std::vector<std::string>{"empty.sqlite"});
}

// Issue 15: one writer per database. The lock is exclusive (across processes and within one),
// names its owner's process and start time, and ends with its owner.
TEST_F(SweepStoreTest, TheWritersLockIsExclusiveAndNamesItsOwner) {
  const fs::path file = path("locked.sqlite");
  {
    const SweepStoreLock lock = SweepStoreLock::acquire(file);
    EXPECT_TRUE(fs::exists(SweepStoreLock::lockFile(file)));
    try {
      SweepStoreLock::acquire(file);
      ADD_FAILURE() << "locked twice";
    } catch (const SweepStoreBusy& busy) {
      EXPECT_EQ(busy.pid, static_cast<long>(::getpid()));
      EXPECT_EQ(busy.since_utc.size(), 20U) << busy.since_utc;  // 2026-12-22T01:00:00Z
      EXPECT_NE(std::string(busy.what()).find(fmt::format("in use by process {} since {}", ::getpid(), busy.since_utc)),
                std::string::npos)
          << busy.what();
    }
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      int code = 1;
      try {
        SweepStoreLock::acquire(file);
      } catch (const SweepStoreBusy& busy) {
        code = busy.pid == static_cast<long>(::getppid()) ? 0 : 2;
      } catch (...) {
        code = 3;
      }
      std::_Exit(code);
    }
    int status = 0;
    ASSERT_EQ(::waitpid(child, &status, 0), child);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0) << "another process took the lock (1), or named another owner (2)";
  }
  EXPECT_FALSE(fs::exists(SweepStoreLock::lockFile(file)));
  // A killed owner's lock file is taken over.
  const pid_t owner = ::fork();
  ASSERT_GE(owner, 0);
  if (owner == 0) {
    const SweepStoreLock lock = SweepStoreLock::acquire(file);
    ::pause();
    std::_Exit(0);
  }
  while (!fs::exists(SweepStoreLock::lockFile(file)) || fs::file_size(SweepStoreLock::lockFile(file)) == 0) ::usleep(1000);
  EXPECT_THROW(SweepStoreLock::acquire(file), SweepStoreBusy);
  ::kill(owner, SIGKILL);
  ASSERT_EQ(::waitpid(owner, nullptr, 0), owner);
  EXPECT_TRUE(fs::exists(SweepStoreLock::lockFile(file)));
  EXPECT_NO_THROW(SweepStoreLock::acquire(file));
}

// Issue 15: reading a closed database (and one a writer has open) created -wal and -shm files
// beside it and, read-only, left them there.
TEST_F(SweepStoreTest, ReadingLeavesNothingBesideTheDatabase) {
  const fs::path file = path("read.sqlite");
  {
    SweepStore store(file);
    store.setMetaOnce("sweep", "grid: w_p");
    store.insert(row(1));
  }
  EXPECT_EQ(filesIn(root_), std::vector<std::string>{"read.sqlite"});
  {
    const SweepStore reader(file, SweepStoreAccess::kReadOnly);
    EXPECT_EQ(reader.size(), 1U);
    EXPECT_EQ(reader.meta("sweep"), "grid: w_p");
  }
  EXPECT_EQ(filesIn(root_), std::vector<std::string>{"read.sqlite"});
  {
    // A reader beside a writer sees its committed rows.
    SweepStore writer(file);
    writer.insert(row(2));
    const SweepStore reader(file, SweepStoreAccess::kReadOnly);
    EXPECT_EQ(reader.size(), 2U);
    writer.insert(row(3));
    EXPECT_EQ(reader.size(), 3U);
  }
  EXPECT_EQ(filesIn(root_), std::vector<std::string>{"read.sqlite"});
  EXPECT_EQ(SweepStore(file, SweepStoreAccess::kReadOnly).size(), 3U);
  // Not a database: refused, and nothing created beside it.
  std::ofstream(path("text.sqlite")) << "text\n";
  EXPECT_THROW(SweepStore(path("text.sqlite"), SweepStoreAccess::kReadOnly), SweepStoreError);
  EXPECT_EQ(filesIn(root_), (std::vector<std::string>{"read.sqlite", "text.sqlite"}));
}

}  // namespace
