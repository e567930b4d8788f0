#pragma once
/// \file The production log and the retained memory of a production run, in one SQLite file.
///
/// Tables: `meta` (the format, the run's world, the program's retained layout, the
/// configuration's digest), `retained` (one row: the image, the scan and simulated time of
/// the commit, the plant's digest there), `segments` (one row per controller start: cold or
/// warm, its first scan, the image it started from), `seedlings` (one record per cell:
/// tray, row, column, fate, grip, time; UNIQUE per cell), `alarms` (raise, acknowledge,
/// clear), `counters` (seedlings per fate). Record numbers (`seq`) count 1, 2, 3… per table.
///
/// Durability: WAL journal, `synchronous=FULL`. A commit is one transaction, and it is
/// durable once commit() returns: the WAL is fsynced at every commit, so a committed record
/// survives a process kill and a power cut alike; a transaction cut short by either is rolled
/// back as a whole when the file is next opened.
#include <cstdint>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

struct sqlite3;

namespace rowfeed::rig {

/// A log file that cannot be used: not a RowFeed production log, another format version,
/// another run, corrupt, or a failed write. The message names the file; nothing was written.
class ProductionLogError : public std::runtime_error {
 public:
  /// refused: the file is not one this run may use (bad input, exit 2); write_failed: a
  /// commit did not happen (disk full, I/O error: a run-time failure, exit 4).
  enum class Kind { refused, write_failed };
  explicit ProductionLogError(const std::string& what, Kind kind = Kind::refused)
      : std::runtime_error(what), kind_(kind) {}
  Kind kind() const { return kind_; }

 private:
  Kind kind_;
};

/// What a log file belongs to; a warm start must find the same.
struct LogIdentity {
  int tray_cells = 72;
  int trays = 1;
  std::uint64_t seed = 1;
  std::string plug, hal;
  std::string retained_layout;  ///< firmware::RetainArea::layout()
  std::string config_digest;    ///< the configuration folder's files (sim: the world replays from them)
  std::string faults;           ///< the plant faults injected, in order, ';'-separated
};

/// One seedling's record: the cell and what became of it.
struct SeedlingRecord {
  int tray = 0, row = 0, column = 0;
  /// success, not_picked (S1), broken (S2), missed_cup (S3), empty, left_in_tray (a row given
  /// up after a restart whose seedling was never lifted)
  std::string fate;
  double grip_n = 0, pull_out_n = 0, landing_error_mm = 0;
  std::string row_end;  ///< done | interrupted
  double time_s = 0;    ///< simulated time the row ended
};

struct AlarmRecord {
  std::string name, event, text;  ///< event: raise | acknowledge | clear
  double time_s = 0;
};

/// The retained state as last committed.
struct RetainedCommit {
  std::string image;
  int segment = 0;
  std::uint64_t scan = 0;  ///< scans since the world began (all segments)
  std::int64_t sim_ns = 0;
  std::string plant_digest;
};

struct Segment {
  int segment = 0;
  bool warm = false;
  std::uint64_t start_scan = 0;
  std::string image;  ///< the image the controller started from (the recipe included)
};

class ProductionLog {
 public:
  static constexpr int kFormat = 1;
  /// Opens or creates `path`. A new or `cold` file gets `id` (cold: the log and the retained
  /// data of an existing RowFeed log are cleared in one transaction). A warm open checks the
  /// format and that `id` matches. One controller at a time: the file is locked (flock) while
  /// the object lives; a second one is refused. Throws ProductionLogError (nothing written)
  /// otherwise.
  ProductionLog(const std::string& path, const LogIdentity& id, bool cold);
  ~ProductionLog();
  ProductionLog(const ProductionLog&) = delete;
  ProductionLog& operator=(const ProductionLog&) = delete;

  /// The last commit, empty for a file with no controller start yet.
  std::optional<RetainedCommit> retained() const;
  std::vector<Segment> segments() const;
  /// Alarms whose last record is not a clear (name and text), in the order first raised.
  std::vector<AlarmRecord> open_alarms() const;

  /// A controller starts: its segment and, as the retained state, `at` (one transaction).
  int begin_segment(bool warm, const RetainedCommit& at);
  /// One transaction: the records, the counters per fate, the retained state.
  /// `inside` runs after the statements and before COMMIT (crash tests).
  void commit(const std::vector<SeedlingRecord>& seedlings, const std::vector<AlarmRecord>& alarms,
              const RetainedCommit& retained, const std::function<void()>& inside = {});

  const std::string& path() const { return path_; }

 private:
  void exec(const char* sql);
  void fail(const std::string& what) const;
  sqlite3* db_ = nullptr;
  int lock_fd_ = -1;  ///< holds the flock; the kernel drops it when the process dies
  std::string path_;
};

/// Reads a log file for `rowfeed log` (read only). Throws ProductionLogError.
struct LogContents {
  std::vector<std::pair<std::string, std::string>> meta;
  std::vector<SeedlingRecord> seedlings;  ///< in record order
  std::vector<AlarmRecord> alarms;
  std::vector<std::pair<std::string, long long>> counters;
  std::vector<Segment> segments;
  std::optional<RetainedCommit> retained;
};
LogContents read_production_log(const std::string& path);

}  // namespace rowfeed::rig
