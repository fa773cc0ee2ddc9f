#include "sweep_store.hpp"

#include <chrono>
#include <ctime>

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

SweepStore::SweepStore(const std::filesystem::path& path, SweepStoreAccess access) : path_(path) {
  const bool read_only = access == SweepStoreAccess::kReadOnly;
  const int flags = (read_only ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE) | SQLITE_OPEN_NOMUTEX;
  if (sqlite3_open_v2(path.c_str(), &db_, flags, nullptr) != SQLITE_OK) {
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
