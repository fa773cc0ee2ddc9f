#pragma once
// The results database of a sweep (issue 7): one SQLite file (Debian's libsqlite3), one row per
// closed-loop evaluation, each written in its own transaction, so that a sweep killed at any point
// loses no finished row and, restarted, skips every key it finds (none computed twice).
//
//   evaluations(key TEXT PRIMARY KEY,   -- the evaluation's identity (its resolved settings, hashed
//                                       --   or spelled out by the sweep): the resume key
//               settings TEXT,          -- JSON: every resolved setting of the run
//               metrics TEXT,           -- JSON: every metric of the run
//               status TEXT,            -- "ok" or the run's failure
//               wall_time_s REAL,       -- the evaluation's own wall-clock time
//               finished_utc TEXT)      -- ISO 8601, when the row was written
//   meta(name TEXT PRIMARY KEY, value TEXT)  -- the sweep's description (e.g. its config), once
//
// The database runs in WAL mode (readers, e.g. a report, never block the writer) with
// synchronous=FULL: a committed row survives a crash or a kill. Shards of one sweep write one
// file each; merge() combines them, refusing two rows of one key that disagree.
//
// Issue 15 (sweeps resumable from any kill, safe against a second writer):
//  - A new database is created whole: its tables (in WAL mode already) in a temporary file beside
//    it (`<db>.new-XXXXXX`), linked into place only while the name is free. A kill during
//    creation leaves no database or a complete one; an empty (0-byte) file, which holds nothing
//    SQLite would read, is taken as a fresh database and replaced.
//  - One writer per database: SweepStoreLock, an exclusive flock(2) on `<db>.lock` holding the
//    owner's pid and start time, held for the writer's life; a second writer is refused with
//    SweepStoreBusy ("in use by process N since <UTC time>"). Readers take no lock.
//  - kReadOnly opens with SQLITE_OPEN_READONLY and a `mode=ro` URI, and with `immutable=1` for a
//    WAL-mode file that has no -wal beside it (no writer has it open), so that reading creates no
//    -wal or -shm file (with a -wal there, a writer's or a killed one's, it shares those files).

#include <cstddef>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

struct sqlite3;

namespace doggy::experiments {

/// A database that cannot be opened, is not a sweep database, or failed a statement; the
/// message names the file and what SQLite said.
class SweepStoreError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The database's lock is held by another writer (SweepStoreLock); what() is
/// "<db>: in use by process N since <UTC time>" (" on HOST" after N when it is another machine).
class SweepStoreBusy : public SweepStoreError {
 public:
  SweepStoreBusy(const std::filesystem::path& db, long pid, std::string since_utc, std::string host);
  long pid;               ///< the owner's process id, 0 when it could not be read
  std::string since_utc;  ///< when the owner took the lock, ISO 8601 UTC; "" when unknown
  std::string host;       ///< the owner's host name when it is not this one, else ""
};

/// The one writer's exclusive advisory lock on a sweep database: flock(2) on `<db>.lock` (a
/// separate file: SQLite's own POSIX locks on the database are not disturbed, and it works before
/// the database exists), which holds "PID UTC-TIME HOST" of the owner. Held for the object's
/// life (the kernel drops it when the process dies, however it dies); on release the lock file is
/// removed. A kill leaves the file, unlocked: the next writer takes it over. On acquiring it also
/// removes what a killed creation left (`<db>.new-*`, SweepStore's temporary files).
class SweepStoreLock {
 public:
  /// Takes the lock without waiting. Throws SweepStoreBusy when another writer holds it (also one
  /// in this process), SweepStoreError when the lock file cannot be created or locked.
  static SweepStoreLock acquire(const std::filesystem::path& db);
  /// `<db>.lock`.
  static std::filesystem::path lockFile(const std::filesystem::path& db);

  SweepStoreLock(SweepStoreLock&& other) noexcept;
  SweepStoreLock& operator=(SweepStoreLock&& other) noexcept;
  SweepStoreLock(const SweepStoreLock&) = delete;
  SweepStoreLock& operator=(const SweepStoreLock&) = delete;
  ~SweepStoreLock();

 private:
  SweepStoreLock(std::filesystem::path file, int fd) : file_(std::move(file)), fd_(fd) {}
  void release() noexcept;
  std::filesystem::path file_;
  int fd_ = -1;
};

struct SweepRow {
  std::string key;
  std::string settings_json;
  std::string metrics_json;
  std::string status;
  double wall_time_s = 0.0;
  std::string finished_utc;  ///< set by insert()
};

enum class SweepStoreAccess {
  kReadWrite,  ///< creates the file with its tables, whole, if missing or empty (0 bytes)
  kReadOnly,   ///< the file must exist and be a sweep database; nothing is written to it or beside it
};

class SweepStore {
 public:
  /// Opens `path`. Throws SweepStoreError (also for kReadOnly on a missing file or a database
  /// without the sweep tables). A writer (kReadWrite) should hold the SweepStoreLock of `path`.
  explicit SweepStore(const std::filesystem::path& path, SweepStoreAccess access = SweepStoreAccess::kReadWrite);
  ~SweepStore();
  SweepStore(const SweepStore&) = delete;
  SweepStore& operator=(const SweepStore&) = delete;

  const std::filesystem::path& path() const { return path_; }

  /// Writes one row in its own transaction (committed when this returns). A key that is already
  /// there is an error (SweepStoreError): a sweep asks contains()/keys() first.
  void insert(SweepRow row);
  /// Writes several rows in one transaction (group commit: one sync for all of them, so a
  /// writer whose workers finish faster than the disk syncs keeps up). Same checks as insert();
  /// on an error none of them is written.
  void insert(std::vector<SweepRow> rows);
  bool contains(const std::string& key) const;
  /// Every key, for resuming.
  std::set<std::string> keys() const;
  std::size_t size() const;
  /// Every row, ordered by key.
  std::vector<SweepRow> rows() const;

  /// The meta value `name`, if set.
  std::optional<std::string> meta(const std::string& name) const;
  /// Sets `name` once: a second, different value for it throws SweepStoreError (a database of
  /// another sweep must not be resumed by this one); the same value again is fine.
  void setMetaOnce(const std::string& name, const std::string& value);
  /// Every meta value by name.
  std::map<std::string, std::string> allMeta() const;

  /// Adds every row of `source` to this database in one transaction. The meta values both have
  /// must agree (else the two are different sweeps: SweepStoreError), the source's others are
  /// copied. Rows whose key is here already must agree in settings, metrics and status, else
  /// SweepStoreError (nothing added). Returns how many rows were added.
  std::size_t merge(const SweepStore& source);

 private:
  void execute(const char* sql) const;
  std::filesystem::path path_;
  sqlite3* db_ = nullptr;
};

}  // namespace doggy::experiments
