#include "rig/production_log.hpp"

#include <fcntl.h>
#include <sqlite3.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <map>

namespace rowfeed::rig {

namespace {

constexpr const char* kSchema = R"(
CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE retained(id INTEGER PRIMARY KEY CHECK(id = 1), image TEXT NOT NULL, segment INTEGER NOT NULL,
  scan INTEGER NOT NULL, sim_ns INTEGER NOT NULL, plant_digest TEXT NOT NULL);
CREATE TABLE segments(segment INTEGER PRIMARY KEY, start TEXT NOT NULL CHECK(start IN ('cold', 'warm')),
  start_scan INTEGER NOT NULL, image TEXT NOT NULL);
CREATE TABLE seedlings(seq INTEGER PRIMARY KEY, tray INTEGER NOT NULL, row INTEGER NOT NULL,
  col INTEGER NOT NULL, fate TEXT NOT NULL, grip_n REAL NOT NULL, pull_out_n REAL NOT NULL,
  landing_error_mm REAL NOT NULL, row_end TEXT NOT NULL, time_s REAL NOT NULL, segment INTEGER NOT NULL,
  UNIQUE(tray, row, col));
CREATE TABLE alarms(seq INTEGER PRIMARY KEY, name TEXT NOT NULL, event TEXT NOT NULL, text TEXT NOT NULL,
  time_s REAL NOT NULL, segment INTEGER NOT NULL);
CREATE TABLE counters(fate TEXT PRIMARY KEY, n INTEGER NOT NULL);
)";

// A prepared statement, finalized on scope exit.
class Stmt {
 public:
  Stmt(sqlite3* db, const char* sql, const std::string& path) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &s_, nullptr) != SQLITE_OK)
      throw ProductionLogError(path + ": " + sqlite3_errmsg(db));
  }
  ~Stmt() { sqlite3_finalize(s_); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;
  Stmt& bind(int i, const std::string& v) {
    sqlite3_bind_text(s_, i, v.c_str(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Stmt& bind(int i, long long v) {
    sqlite3_bind_int64(s_, i, v);
    return *this;
  }
  Stmt& bind(int i, double v) {
    sqlite3_bind_double(s_, i, v);
    return *this;
  }
  /// true: a row; false: done. Throws on an error.
  bool step(const std::string& path) {
    const int rc = sqlite3_step(s_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) {
      sqlite3_reset(s_);
      return false;
    }
    throw ProductionLogError(path + ": " + sqlite3_errmsg(db_));
  }
  std::string text(int col) const {
    const unsigned char* t = sqlite3_column_text(s_, col);
    return t ? std::string(reinterpret_cast<const char*>(t), static_cast<std::size_t>(sqlite3_column_bytes(s_, col)))
             : std::string();
  }
  long long integer(int col) const { return sqlite3_column_int64(s_, col); }
  double real(int col) const { return sqlite3_column_double(s_, col); }

 private:
  sqlite3* db_;
  sqlite3_stmt* s_ = nullptr;
};

std::map<std::string, std::string> identity_meta(const LogIdentity& id) {
  return {{"format", "rowfeed-production-" + std::to_string(ProductionLog::kFormat)},
          {"tray_cells", std::to_string(id.tray_cells)},
          {"trays", std::to_string(id.trays)},
          {"seed", std::to_string(id.seed)},
          {"plug", id.plug},
          {"hal", id.hal},
          {"retained_layout", id.retained_layout},
          {"config_digest", id.config_digest},
          {"faults", id.faults}};
}

std::string describe(const std::map<std::string, std::string>& m) {
  auto get = [&m](const char* k) {
    auto it = m.find(k);
    return it == m.end() ? std::string("?") : it->second;
  };
  const std::string faults = get("faults");
  return get("trays") + " tray(s) of " + get("tray_cells") + " cells, seed " + get("seed") + ", plug " + get("plug") +
         " on " + get("hal") + (faults.empty() || faults == "?" ? "" : ", faults " + faults);
}

sqlite3* open_db(const std::string& path, int flags) {
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(path.c_str(), &db, flags, nullptr) != SQLITE_OK) {
    const std::string why = db ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close(db);
    throw ProductionLogError(path + ": cannot open: " + why);
  }
  sqlite3_extended_result_codes(db, 1);
  // Another process holding the file (a second controller on it) waits a little, then fails.
  sqlite3_busy_timeout(db, 2000);
  return db;
}

// The meta table of an existing file; throws when it is not a RowFeed production log or is
// corrupt (read only: nothing is written before this passes).
std::map<std::string, std::string> read_meta(sqlite3* db, const std::string& path) {
  std::string corrupt;
  try {
    Stmt check(db, "PRAGMA quick_check", path);
    while (check.step(path))
      if (check.text(0) != "ok" && corrupt.empty()) corrupt = check.text(0);
  } catch (const ProductionLogError&) {
    throw ProductionLogError(path + ": cannot be read as a RowFeed production log (" + sqlite3_errmsg(db) +
                             "): corrupt, or another kind of file; it is left as it is");
  }
  if (!corrupt.empty())
    throw ProductionLogError(path + ": the database is corrupt (" + corrupt + "); it is left as it is");
  std::map<std::string, std::string> meta;
  try {
    Stmt q(db, "SELECT key, value FROM meta", path);
    while (q.step(path)) meta[q.text(0)] = q.text(1);
  } catch (const ProductionLogError&) {
    throw ProductionLogError(path + ": not a RowFeed production log (no meta table)");
  }
  const auto it = meta.find("format");
  if (it == meta.end() || it->second.rfind("rowfeed-production-", 0) != 0)
    throw ProductionLogError(path + ": not a RowFeed production log");
  const std::string want = "rowfeed-production-" + std::to_string(ProductionLog::kFormat);
  if (it->second != want)
    throw ProductionLogError(path + ": written in format '" + it->second + "', this build reads '" + want +
                             "'; it is left as it is");
  return meta;
}

}  // namespace

ProductionLog::ProductionLog(const std::string& path, const LogIdentity& id, bool cold) : path_(path) {
  std::error_code ec;
  const bool exists = std::filesystem::exists(path, ec);
  if (exists && !std::filesystem::is_regular_file(path, ec))
    throw ProductionLogError(path + ": is not a regular file");
  db_ = open_db(path, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  try {
    // Two controllers on one log would interleave their commits and resume each other's
    // rows. flock is separate from SQLite's own fcntl locks, and a killed process loses it.
    lock_fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (lock_fd_ < 0) throw ProductionLogError(path + ": cannot open: " + std::strerror(errno));
    if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0)
      throw ProductionLogError(path + ": another controller is running on this log (it is locked); it is left as it is");
    const auto want = identity_meta(id);
    bool fresh = !exists || std::filesystem::file_size(path, ec) == 0;
    if (!fresh) {
      const auto have = read_meta(db_, path);
      if (!cold) {
        for (const auto& [key, value] : want) {
          const auto it = have.find(key);
          if (it != have.end() && it->second == value) continue;
          if (key == "retained_layout")
            throw ProductionLogError(path + ": its retained data was written by a program with other retained "
                                            "variables; it is left as it is (--cold starts anew)");
          if (key == "config_digest")
            throw ProductionLogError(path + ": written with another configuration (the simulated world could not "
                                            "be replayed); it is left as it is (--cold starts anew)");
          throw ProductionLogError(path + ": holds a run of " + describe(have) + "; this run is " + describe(want) +
                                   " (--cold starts anew)");
        }
      }
    }
    exec("PRAGMA journal_mode=WAL");
    exec("PRAGMA synchronous=FULL");
    if (fresh || cold) {
      exec("BEGIN IMMEDIATE");
      if (!fresh)
        exec("DROP TABLE IF EXISTS meta; DROP TABLE IF EXISTS retained; DROP TABLE IF EXISTS segments; "
             "DROP TABLE IF EXISTS seedlings; DROP TABLE IF EXISTS alarms; DROP TABLE IF EXISTS counters;");
      exec(kSchema);
      Stmt ins(db_, "INSERT INTO meta(key, value) VALUES(?, ?)", path_);
      for (const auto& [key, value] : want) {
        ins.bind(1, key).bind(2, value);
        ins.step(path_);
      }
      exec("COMMIT");
    }
  } catch (...) {
    sqlite3_close(db_);
    if (lock_fd_ >= 0) ::close(lock_fd_);
    throw;
  }
}

ProductionLog::~ProductionLog() {
  sqlite3_close(db_);
  ::close(lock_fd_);
}

void ProductionLog::exec(const char* sql) {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    const std::string why = err ? err : sqlite3_errmsg(db_);
    sqlite3_free(err);
    sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
    throw ProductionLogError(path_ + ": " + why);
  }
}

std::optional<RetainedCommit> ProductionLog::retained() const {
  Stmt q(db_, "SELECT image, segment, scan, sim_ns, plant_digest FROM retained WHERE id = 1", path_);
  if (!q.step(path_)) return std::nullopt;
  return RetainedCommit{q.text(0), static_cast<int>(q.integer(1)), static_cast<std::uint64_t>(q.integer(2)),
                        q.integer(3), q.text(4)};
}

std::vector<Segment> ProductionLog::segments() const {
  std::vector<Segment> out;
  Stmt q(db_, "SELECT segment, start, start_scan, image FROM segments ORDER BY segment", path_);
  while (q.step(path_))
    out.push_back({static_cast<int>(q.integer(0)), q.text(1) == "warm", static_cast<std::uint64_t>(q.integer(2)),
                   q.text(3)});
  return out;
}

std::vector<AlarmRecord> ProductionLog::open_alarms() const {
  std::vector<AlarmRecord> out;
  Stmt q(db_,
         "SELECT name, text, event FROM alarms a WHERE seq = (SELECT MAX(seq) FROM alarms b WHERE b.name = a.name) "
         "AND event != 'clear' ORDER BY (SELECT MIN(seq) FROM alarms c WHERE c.name = a.name)",
         path_);
  while (q.step(path_)) out.push_back({q.text(0), "clear", q.text(1), 0.0});
  return out;
}

namespace {
void put_retained(sqlite3* db, const std::string& path, const RetainedCommit& r) {
  Stmt up(db,
          "INSERT INTO retained(id, image, segment, scan, sim_ns, plant_digest) VALUES(1, ?, ?, ?, ?, ?) "
          "ON CONFLICT(id) DO UPDATE SET image = excluded.image, segment = excluded.segment, scan = excluded.scan, "
          "sim_ns = excluded.sim_ns, plant_digest = excluded.plant_digest",
          path);
  up.bind(1, r.image).bind(2, static_cast<long long>(r.segment)).bind(3, static_cast<long long>(r.scan));
  up.bind(4, static_cast<long long>(r.sim_ns)).bind(5, r.plant_digest);
  up.step(path);
}

long long next_seq(sqlite3* db, const std::string& path, const char* table) {
  Stmt q(db, (std::string("SELECT COALESCE(MAX(seq), 0) + 1 FROM ") + table).c_str(), path);
  q.step(path);
  return q.integer(0);
}
}  // namespace

int ProductionLog::begin_segment(bool warm, const RetainedCommit& at) {
  try {
    exec("BEGIN IMMEDIATE");
    Stmt q(db_, "SELECT COALESCE(MAX(segment), 0) + 1 FROM segments", path_);
    q.step(path_);
    const int segment = static_cast<int>(q.integer(0));
    Stmt ins(db_, "INSERT INTO segments(segment, start, start_scan, image) VALUES(?, ?, ?, ?)", path_);
    ins.bind(1, static_cast<long long>(segment)).bind(2, std::string(warm ? "warm" : "cold"));
    ins.bind(3, static_cast<long long>(at.scan)).bind(4, at.image);
    ins.step(path_);
    RetainedCommit r = at;
    r.segment = segment;
    put_retained(db_, path_, r);
    exec("COMMIT");
    return segment;
  } catch (const ProductionLogError& e) {
    sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
    throw ProductionLogError(std::string(e.what()) + " (the controller start was not recorded)",
                             ProductionLogError::Kind::write_failed);
  }
}

void ProductionLog::commit(const std::vector<SeedlingRecord>& seedlings, const std::vector<AlarmRecord>& alarms,
                           const RetainedCommit& retained, const std::function<void()>& inside) {
  try {
    exec("BEGIN IMMEDIATE");
    long long seq = next_seq(db_, path_, "seedlings");
    Stmt ins(db_,
             "INSERT INTO seedlings(seq, tray, row, col, fate, grip_n, pull_out_n, landing_error_mm, row_end, time_s, "
             "segment) VALUES(?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
             path_);
    Stmt count(db_, "INSERT INTO counters(fate, n) VALUES(?, 1) ON CONFLICT(fate) DO UPDATE SET n = n + 1", path_);
    for (const SeedlingRecord& s : seedlings) {
      ins.bind(1, seq++).bind(2, static_cast<long long>(s.tray)).bind(3, static_cast<long long>(s.row));
      ins.bind(4, static_cast<long long>(s.column)).bind(5, s.fate).bind(6, s.grip_n).bind(7, s.pull_out_n);
      ins.bind(8, s.landing_error_mm).bind(9, s.row_end).bind(10, s.time_s);
      ins.bind(11, static_cast<long long>(retained.segment));
      ins.step(path_);
      count.bind(1, s.fate);
      count.step(path_);
    }
    seq = next_seq(db_, path_, "alarms");
    Stmt al(db_, "INSERT INTO alarms(seq, name, event, text, time_s, segment) VALUES(?, ?, ?, ?, ?, ?)", path_);
    for (const AlarmRecord& a : alarms) {
      al.bind(1, seq++).bind(2, a.name).bind(3, a.event).bind(4, a.text).bind(5, a.time_s);
      al.bind(6, static_cast<long long>(retained.segment));
      al.step(path_);
    }
    put_retained(db_, path_, retained);
    if (inside) inside();
    exec("COMMIT");
  } catch (const ProductionLogError& e) {
    sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
    throw ProductionLogError(std::string(e.what()) + " (the commit was rolled back)",
                             ProductionLogError::Kind::write_failed);
  } catch (...) {
    sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
    throw;
  }
}

LogContents read_production_log(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw ProductionLogError(path + (std::filesystem::exists(path, ec) ? ": is not a regular file" : ": no such file"));
  sqlite3* db = open_db(path, SQLITE_OPEN_READONLY);
  LogContents c;
  try {
    for (const auto& kv : read_meta(db, path)) c.meta.push_back(kv);
    {
      Stmt q(db,
             "SELECT tray, row, col, fate, grip_n, pull_out_n, landing_error_mm, row_end, time_s FROM seedlings "
             "ORDER BY seq",
             path);
      while (q.step(path))
        c.seedlings.push_back({static_cast<int>(q.integer(0)), static_cast<int>(q.integer(1)),
                               static_cast<int>(q.integer(2)), q.text(3), q.real(4), q.real(5), q.real(6), q.text(7),
                               q.real(8)});
    }
    {
      Stmt q(db, "SELECT name, event, text, time_s FROM alarms ORDER BY seq", path);
      while (q.step(path)) c.alarms.push_back({q.text(0), q.text(1), q.text(2), q.real(3)});
    }
    {
      Stmt q(db, "SELECT fate, n FROM counters ORDER BY fate", path);
      while (q.step(path)) c.counters.emplace_back(q.text(0), q.integer(1));
    }
    {
      Stmt q(db, "SELECT segment, start, start_scan, image FROM segments ORDER BY segment", path);
      while (q.step(path))
        c.segments.push_back({static_cast<int>(q.integer(0)), q.text(1) == "warm",
                              static_cast<std::uint64_t>(q.integer(2)), q.text(3)});
    }
    {
      Stmt q(db, "SELECT image, segment, scan, sim_ns, plant_digest FROM retained WHERE id = 1", path);
      if (q.step(path))
        c.retained = RetainedCommit{q.text(0), static_cast<int>(q.integer(1)), static_cast<std::uint64_t>(q.integer(2)),
                                    q.integer(3), q.text(4)};
    }
  } catch (...) {
    sqlite3_close(db);
    throw;
  }
  sqlite3_close(db);
  return c;
}

}  // namespace rowfeed::rig
