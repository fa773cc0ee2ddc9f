#include "sweep_store.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <sstream>
#include <system_error>
#include <thread>

#include <fmt/format.h>
#include <sqlite3.h>

namespace doggy::experiments {
namespace {

constexpr const char* kSchema =
    "CREATE TABLE IF NOT EXISTS evaluations ("
    "  key TEXT PRIMARY KEY NOT NULL,"
    "  settings TEXT NOT NULL,"
    "  metrics TEXT NOT NULL,"
    "  status TEXT NOT NULL,"
    "  wall_time_s REAL NOT NULL,"
    "  finished_utc TEXT NOT NULL);"
    "CREATE TABLE IF NOT EXISTS meta (name TEXT PRIMARY KEY NOT NULL, value TEXT NOT NULL);";

std::string utcNow() {
  const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm utc{};
  gmtime_r(&now, &utc);
  char text[32];
  std::strftime(text, sizeof(text), "%Y-%m-%dT%H:%M:%SZ", &utc);
  return text;
}

std::string errnoText(int error) { return std::error_code(error, std::generic_category()).message(); }

std::string hostName() {
  char name[256] = {};
  if (::gethostname(name, sizeof(name) - 1) != 0) return "";
  return name;
}

std::filesystem::path withSuffix(const std::filesystem::path& path, const char* suffix) {
  std::filesystem::path file = path;
  file += suffix;
  return file;
}

/// Syncs the folder holding `path`, so that a link or rename in it survives a crash.
void syncFolder(const std::filesystem::path& path) {
  const std::filesystem::path parent = path.parent_path().empty() ? std::filesystem::path(".") : path.parent_path();
  const int fd = ::open(parent.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

/// Whether `path` is an SQLite file in WAL mode (header bytes 18 and 19 are 2).
bool walModeFile(const std::filesystem::path& path) {
  std::ifstream file(path, std::ios::binary);
  char header[20] = {};
  if (!file.read(header, sizeof(header))) return false;
  return std::memcmp(header, "SQLite format 3", 16) == 0 && header[18] == 2 && header[19] == 2;
}

/// The `file:` URI of `path` for sqlite3_open_v2 with SQLITE_OPEN_URI, with `query`.
std::string fileUri(const std::filesystem::path& path, const char* query) {
  std::string uri = "file://";
  for (const char c : std::filesystem::absolute(path).lexically_normal().string()) {
    if (c == '%' || c == '?' || c == '#') {
      uri += fmt::format("%{:02X}", static_cast<unsigned char>(c));
    } else {
      uri += c;
    }
  }
  return uri + "?" + query;
}

void closeQuietly(sqlite3* db) { sqlite3_close(db); }

[[noreturn]] void sqliteFailure(sqlite3* db, const std::filesystem::path& path, const char* what) {
  const std::string message = db != nullptr ? sqlite3_errmsg(db) : "out of memory";
  closeQuietly(db);
  throw SweepStoreError(fmt::format("{}: {}: {}", path.string(), what, message));
}

/// Creates `path` with the sweep tables, whole (issue 15): the tables go into a temporary file
/// beside it, synced, then linked into place only if the name is still free (else the database
/// that appeared is used). An existing empty (0-byte) file holds nothing SQLite would read (it
/// even drops a -wal beside an empty file), so it is replaced, with any -wal and -shm of it.
/// Returns at once when `path` exists and is not empty.
void createWhole(const std::filesystem::path& path) {
  std::error_code error;
  const bool exists = std::filesystem::exists(path, error);
  if (exists && (!std::filesystem::is_regular_file(path, error) || std::filesystem::file_size(path, error) != 0)) return;

  std::string temporary = withSuffix(path, ".new-XXXXXX").string();
  const int fd = ::mkstemp(temporary.data());
  if (fd < 0) {
    throw SweepStoreError(fmt::format("{}: cannot create the database: {}", path.string(), errnoText(errno)));
  }
  ::close(fd);
  const auto discard = [&temporary] { ::unlink(temporary.c_str()); };
  try {
    sqlite3* db = nullptr;
    if (sqlite3_open_v2(temporary.c_str(), &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_NOMUTEX, nullptr) != SQLITE_OK) {
      sqliteFailure(db, path, "cannot create the database");
    }
    // In WAL mode from the start, so that no writer ever switches the journal mode (a kill
    // during a switch leaves a hot rollback journal, which a read-only opener cannot undo).
    // Closing checkpoints the tables into the file and removes its -wal and -shm; a kill leaves
    // only temporaries (`<db>.new-*`), which the next SweepStoreLock::acquire removes. SQLite
    // need not sync a file nobody sees: it is synced once below, before it is linked into place.
    char* message = nullptr;
    const std::string sql = std::string("PRAGMA journal_mode=WAL; PRAGMA synchronous=OFF; BEGIN;") + kSchema + "COMMIT;";
    if (sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &message) != SQLITE_OK) {
      const std::string text = message != nullptr ? message : sqlite3_errmsg(db);
      sqlite3_free(message);
      closeQuietly(db);
      throw SweepStoreError(fmt::format("{}: cannot create the database: {}", path.string(), text));
    }
    if (sqlite3_close(db) != SQLITE_OK) {
      throw SweepStoreError(fmt::format("{}: cannot create the database: closing the new file failed", path.string()));
    }
    const int sync_fd = ::open(temporary.c_str(), O_RDWR | O_CLOEXEC);
    if (sync_fd < 0 || ::fsync(sync_fd) != 0) {
      const int code = errno;
      if (sync_fd >= 0) ::close(sync_fd);
      throw SweepStoreError(fmt::format("{}: cannot create the database: {}", path.string(), errnoText(code)));
    }
    ::close(sync_fd);

    if (!exists) {
      if (::link(temporary.c_str(), path.c_str()) == 0) {
        discard();
        syncFolder(path);
        return;
      }
      const int code = errno;
      if (code != EEXIST) {
        // A file system without hard links: rename, as long as the name is free.
        if (std::filesystem::exists(path, error) || ::rename(temporary.c_str(), path.c_str()) != 0) {
          throw SweepStoreError(fmt::format("{}: cannot create the database: {}", path.string(), errnoText(code)));
        }
        syncFolder(path);
        return;
      }
    }
    // The name is taken: by an empty file (replaced) or by a database another writer made (used).
    if (std::filesystem::is_regular_file(path, error) && std::filesystem::file_size(path, error) == 0 && !error) {
      std::filesystem::remove(withSuffix(path, "-wal"), error);
      std::filesystem::remove(withSuffix(path, "-shm"), error);
      if (::rename(temporary.c_str(), path.c_str()) != 0) {
        throw SweepStoreError(fmt::format("{}: cannot replace the empty file: {}", path.string(), errnoText(errno)));
      }
      syncFolder(path);
      return;
    }
    discard();
  } catch (...) {
    discard();
    throw;
  }
}

// One prepared statement, finalised with its scope.
class Statement {
 public:
  Statement(sqlite3* db, const std::filesystem::path& path, const char* sql) : path_(&path) {
    if (sqlite3_prepare_v2(db, sql, -1, &statement_, nullptr) != SQLITE_OK) fail(db, "prepare");
  }
  ~Statement() { sqlite3_finalize(statement_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  void bind(int index, const std::string& text) {
    if (sqlite3_bind_text(statement_, index, text.c_str(), static_cast<int>(text.size()), SQLITE_TRANSIENT) != SQLITE_OK) {
      fail(sqlite3_db_handle(statement_), "bind");
    }
  }
  void bind(int index, double value) {
    if (sqlite3_bind_double(statement_, index, value) != SQLITE_OK) fail(sqlite3_db_handle(statement_), "bind");
  }
  /// true: a row is ready; false: done.
  bool step() {
    const int code = sqlite3_step(statement_);
    if (code == SQLITE_ROW) return true;
    if (code == SQLITE_DONE) return false;
    fail(sqlite3_db_handle(statement_), "step");
  }
  std::string text(int column) const {
    const unsigned char* value = sqlite3_column_text(statement_, column);
    return value != nullptr ? std::string(reinterpret_cast<const char*>(value)) : std::string();
  }
  double real(int column) const { return sqlite3_column_double(statement_, column); }

 private:
  [[noreturn]] void fail(sqlite3* db, const char* what) const {
    throw SweepStoreError(fmt::format("{}: {}: {}", path_->string(), what, sqlite3_errmsg(db)));
  }
  const std::filesystem::path* path_;
  sqlite3_stmt* statement_ = nullptr;
};

// One row into evaluations, inside the caller's transaction.
void insertRow(sqlite3* db, const std::filesystem::path& path, const SweepRow& row) {
  Statement insert(db, path,
                   "INSERT INTO evaluations (key, settings, metrics, status, wall_time_s, finished_utc) "
                   "VALUES (?1, ?2, ?3, ?4, ?5, ?6);");
  insert.bind(1, row.key);
  insert.bind(2, row.settings_json);
  insert.bind(3, row.metrics_json);
  insert.bind(4, row.status);
  insert.bind(5, row.wall_time_s);
  insert.bind(6, row.finished_utc);
  insert.step();
}

}  // namespace

// --- the lock -----------------------------------------------------------------------------------

SweepStoreBusy::SweepStoreBusy(const std::filesystem::path& db, long owner_pid, std::string since, std::string owner_host)
    : SweepStoreError(fmt::format("{}: in use by {}{}{}", db.string(),
                                  owner_pid > 0 ? fmt::format("process {}", owner_pid) : std::string("another process"),
                                  owner_host.empty() ? std::string() : " on " + owner_host,
                                  since.empty() ? std::string() : " since " + since)),
      pid(owner_pid),
      since_utc(std::move(since)),
      host(std::move(owner_host)) {}

std::filesystem::path SweepStoreLock::lockFile(const std::filesystem::path& db) { return withSuffix(db, ".lock"); }

namespace {

/// Whether `fd` is still the file at `path` (a releasing owner removes the lock file).
bool sameFile(int fd, const std::filesystem::path& path) {
  struct stat open_file {};
  struct stat named {};
  return ::fstat(fd, &open_file) == 0 && ::stat(path.c_str(), &named) == 0 && open_file.st_dev == named.st_dev &&
         open_file.st_ino == named.st_ino;
}

struct LockOwner {
  long pid = 0;
  std::string since_utc, host;
};

std::optional<LockOwner> readOwner(int fd) {
  char text[512] = {};
  const ssize_t n = ::pread(fd, text, sizeof(text) - 1, 0);
  if (n <= 0 || text[n - 1] != '\n') return std::nullopt;  // not (fully) written yet
  std::istringstream line(std::string(text, static_cast<std::size_t>(n)));
  LockOwner owner;
  if (!(line >> owner.pid >> owner.since_utc)) return std::nullopt;
  line >> owner.host;
  if (owner.host == hostName()) owner.host.clear();
  return owner;
}

/// Whether `name` is `prefix` + mkstemp's 6 characters, alone or with -wal, -shm or -journal:
/// a temporary of createWhole(), not a file of the user's that happens to start alike.
bool isCreationTemporary(const std::string& name, const std::string& prefix) {
  if (name.size() < prefix.size() + 6 || name.compare(0, prefix.size(), prefix) != 0) return false;
  for (std::size_t i = prefix.size(); i < prefix.size() + 6; ++i) {
    if (std::isalnum(static_cast<unsigned char>(name[i])) == 0) return false;
  }
  const std::string rest = name.substr(prefix.size() + 6);
  return rest.empty() || rest == "-wal" || rest == "-shm" || rest == "-journal";
}

}  // namespace

SweepStoreLock SweepStoreLock::acquire(const std::filesystem::path& db) {
  const std::filesystem::path file = lockFile(db);
  for (int attempt = 0;; ++attempt) {
    const int fd = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0644);
    if (fd < 0) {
      throw SweepStoreError(fmt::format("{}: cannot create the lock file {}: {}", db.string(), file.string(),
                                        errnoText(errno)));
    }
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int code = errno;
      if (code != EWOULDBLOCK) {
        ::close(fd);
        throw SweepStoreError(fmt::format("{}: cannot lock {}: {}", db.string(), file.string(), errnoText(code)));
      }
      // Held: the owner writes its line right after it takes the lock; wait a little for it.
      std::optional<LockOwner> owner = readOwner(fd);
      for (int i = 0; !owner && i < 100 && sameFile(fd, file); ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
        owner = readOwner(fd);
      }
      const bool still_there = sameFile(fd, file);
      ::close(fd);
      if (!still_there && attempt < 100) continue;  // released meanwhile: try again
      throw SweepStoreBusy(db, owner ? owner->pid : 0, owner ? owner->since_utc : "", owner ? owner->host : "");
    }
    if (!sameFile(fd, file)) {  // locked a file its owner removed on release: take the new one
      ::close(fd);
      if (attempt < 100) continue;
      throw SweepStoreError(fmt::format("{}: cannot lock {}: it keeps being replaced", db.string(), file.string()));
    }
    const std::string line = fmt::format("{} {} {}\n", static_cast<long>(::getpid()), utcNow(), hostName());
    if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, line.data(), line.size(), 0) != static_cast<ssize_t>(line.size())) {
      const int code = errno;
      ::unlink(file.c_str());
      ::close(fd);
      throw SweepStoreError(fmt::format("{}: cannot write the lock file {}: {}", db.string(), file.string(),
                                        errnoText(code)));
    }
    SweepStoreLock lock(file, fd);
    // What a killed creation left (only a lock holder creates, so these have no living owner).
    const std::filesystem::path folder = db.parent_path().empty() ? std::filesystem::path(".") : db.parent_path();
    const std::string stale_prefix = db.filename().string() + ".new-";
    std::error_code ignored;
    for (std::filesystem::directory_iterator it(folder, ignored), end; !ignored && it != end; it.increment(ignored)) {
      if (isCreationTemporary(it->path().filename().string(), stale_prefix)) std::filesystem::remove(it->path(), ignored);
    }
    return lock;
  }
}

SweepStoreLock::SweepStoreLock(SweepStoreLock&& other) noexcept : file_(std::move(other.file_)), fd_(other.fd_) {
  other.fd_ = -1;
}

SweepStoreLock& SweepStoreLock::operator=(SweepStoreLock&& other) noexcept {
  if (this != &other) {
    release();
    file_ = std::move(other.file_);
    fd_ = other.fd_;
    other.fd_ = -1;
  }
  return *this;
}

SweepStoreLock::~SweepStoreLock() { release(); }

void SweepStoreLock::release() noexcept {
  if (fd_ < 0) return;
  ::unlink(file_.c_str());  // while still holding it: a waiting writer then sees a new file
  ::close(fd_);
  fd_ = -1;
}

// --- the store ----------------------------------------------------------------------------------

SweepStore::SweepStore(const std::filesystem::path& path, SweepStoreAccess access) : path_(path) {
  const bool read_only = access == SweepStoreAccess::kReadOnly;
  if (!read_only) createWhole(path);
  // Reading creates nothing beside the file: mode=ro, and for a WAL-mode file without its -wal
  // immutable=1 (no writer has it open, and none was killed with rows in its -wal; opened
  // otherwise SQLite would create -wal and -shm and, read-only, leave them). With a -wal there (a
  // writer at work, or a killed one's) the reader shares the writer's -wal and -shm.
  std::error_code ignored;
  const std::string uri =
      read_only ? fileUri(path, walModeFile(path) && !std::filesystem::exists(withSuffix(path, "-wal"), ignored)
                                    ? "mode=ro&immutable=1"
                                    : "mode=ro")
                : std::string();
  const int flags = (read_only ? SQLITE_OPEN_READONLY | SQLITE_OPEN_URI : SQLITE_OPEN_READWRITE) | SQLITE_OPEN_NOMUTEX;
  if (sqlite3_open_v2(read_only ? uri.c_str() : path.c_str(), &db_, flags, nullptr) != SQLITE_OK) {
    const std::string message = db_ != nullptr ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    db_ = nullptr;
    throw SweepStoreError(fmt::format("{}: cannot open the database: {}", path.string(), message));
  }
  try {
    // A busy database (another process writing) is waited for, not failed.
    sqlite3_busy_timeout(db_, 10000);
    if (!read_only) {
      execute("PRAGMA journal_mode=WAL;");
      execute("PRAGMA synchronous=FULL;");
      execute(kSchema);
    }
    // A file of another kind fails here with SQLite's "file is not a database", a database
    // without the tables with "no such table".
    Statement check(db_, path_, "SELECT count(*) FROM evaluations, (SELECT count(*) FROM meta);");
    check.step();
  } catch (...) {
    sqlite3_close(db_);
    db_ = nullptr;
    throw;
  }
}

SweepStore::~SweepStore() { sqlite3_close(db_); }

void SweepStore::execute(const char* sql) const {
  char* error = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &error) != SQLITE_OK) {
    const std::string message = error != nullptr ? error : sqlite3_errmsg(db_);
    sqlite3_free(error);
    throw SweepStoreError(fmt::format("{}: {}", path_.string(), message));
  }
}

void SweepStore::insert(SweepRow row) {
  std::vector<SweepRow> rows;
  rows.push_back(std::move(row));
  insert(std::move(rows));
}

void SweepStore::insert(std::vector<SweepRow> rows) {
  for (SweepRow& row : rows) {
    if (contains(row.key)) {
      throw SweepStoreError(fmt::format("{}: the evaluation '{}' is there already", path_.string(), row.key));
    }
    row.finished_utc = utcNow();
  }
  execute("BEGIN IMMEDIATE;");
  try {
    for (const SweepRow& row : rows) insertRow(db_, path_, row);
    execute("COMMIT;");
  } catch (...) {
    sqlite3_exec(db_, "ROLLBACK;", nullptr, nullptr, nullptr);
    throw;
  }
}

bool SweepStore::contains(const std::string& key) const {
  Statement query(db_, path_, "SELECT 1 FROM evaluations WHERE key = ?1;");
  query.bind(1, key);
  return query.step();
}

std::set<std::string> SweepStore::keys() const {
  std::set<std::string> keys;
  Statement query(db_, path_, "SELECT key FROM evaluations;");
  while (query.step()) keys.insert(query.text(0));
  return keys;
}

std::size_t SweepStore::size() const {
  Statement query(db_, path_, "SELECT count(*) FROM evaluations;");
  query.step();
  return static_cast<std::size_t>(query.real(0));
}

std::vector<SweepRow> SweepStore::rows() const {
  std::vector<SweepRow> rows;
  Statement query(db_, path_,
                  "SELECT key, settings, metrics, status, wall_time_s, finished_utc FROM evaluations ORDER BY key;");
  while (query.step()) {
    rows.push_back(SweepRow{query.text(0), query.text(1), query.text(2), query.text(3), query.real(4), query.text(5)});
  }
  return rows;
}

std::optional<std::string> SweepStore::meta(const std::string& name) const {
  Statement query(db_, path_, "SELECT value FROM meta WHERE name = ?1;");
  query.bind(1, name);
  if (!query.step()) return std::nullopt;
  return query.text(0);
}

void SweepStore::setMetaOnce(const std::string& name, const std::string& value) {
  if (const std::optional<std::string> existing = meta(name)) {
    if (*existing != value) {
      throw SweepStoreError(fmt::format("{}: its {} differs from this sweep's: the database belongs to another sweep",
                                        path_.string(), name));
    }
    return;
  }
  Statement insert(db_, path_, "INSERT INTO meta (name, value) VALUES (?1, ?2);");
  insert.bind(1, name);
  insert.bind(2, value);
  insert.step();
}

std::map<std::string, std::string> SweepStore::allMeta() const {
  std::map<std::string, std::string> values;
  Statement query(db_, path_, "SELECT name, value FROM meta;");
  while (query.step()) values[query.text(0)] = query.text(1);
  return values;
}

std::size_t SweepStore::merge(const SweepStore& source) {
  const std::vector<SweepRow> incoming = source.rows();
  const std::map<std::string, std::string> own_meta = allMeta();
  execute("BEGIN IMMEDIATE;");
  std::size_t added = 0;
  try {
    for (const auto& [name, value] : source.allMeta()) {
      const auto own = own_meta.find(name);
      if (own == own_meta.end()) {
        Statement insert(db_, path_, "INSERT INTO meta (name, value) VALUES (?1, ?2);");
        insert.bind(1, name);
        insert.bind(2, value);
        insert.step();
      } else if (own->second != value) {
        throw SweepStoreError(fmt::format("{}: its {} differs from the one in {}: the databases belong to different sweeps",
                                          source.path().string(), name, path_.string()));
      }
    }
    for (const SweepRow& row : incoming) {
      Statement query(db_, path_, "SELECT settings, metrics, status FROM evaluations WHERE key = ?1;");
      query.bind(1, row.key);
      if (query.step()) {
        if (query.text(0) != row.settings_json || query.text(1) != row.metrics_json || query.text(2) != row.status) {
          throw SweepStoreError(fmt::format("{}: the evaluation '{}' differs from the one in {}", source.path().string(),
                                            row.key, path_.string()));
        }
        continue;
      }
      insertRow(db_, path_, row);
      ++added;
    }
    execute("COMMIT;");
  } catch (...) {
    sqlite3_exec(db_, "ROLLBACK;", nullptr, nullptr, nullptr);
    throw;
  }
  return added;
}

}  // namespace doggy::experiments
