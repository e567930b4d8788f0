#pragma once
/// \file A production run with retained memory: the feeder program on a Rig, its VAR RETAIN
/// and the production log committed together to a SQLite file (production_log.hpp), so that
/// a run killed at any moment continues where its last commit left it.
///
/// Commits: at the end of every scan in which the retained image changed (a row starts or
/// ends, the tray change moves on a phase, a counter moves) or a log record was made (a row's
/// seedlings, an alarm raised, acknowledged or cleared). The end of a scan is where the
/// program's state is consistent; one transaction holds the image and the records.
///
/// A warm start (the file holds a run) restores the image, homes, gives up the row that was in
/// flight (FeederProgram::warm_restart) and goes on. Where the machine is:
/// - `--hal sim`: the plant died with the process. Its checkpoint is its replay: the world is
///   rebuilt from the same configuration and seed and every recorded controller start is run
///   again, each to the scan where the next one began, the last to the last commit; there the
///   plant's digest must equal the committed one. The controller's power loss is then applied
///   (outputs off, pulse trains stopped) and the new controller starts.
/// - `--hal modbus` against the plant-server: the machine lived on in the server; the run
///   connects to it as it is (no world rebuilt) and reads its seedlings through the back door.
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "rig/production_log.hpp"
#include "rig/rig.hpp"
#include "sequences/feeder.hpp"

namespace rowfeed::rig {

struct ProductionOptions {
  std::string log_path;
  bool cold = false;        ///< start anew: clear the file's retained data and log
  WorldChoice world;        ///< tray_cells, trays, seed, plug, faults (a warm start must name the same)
  BackendChoice backend;    ///< sim, or modbus against `plant-server --lockstep`
  std::string recipe_file;  ///< cold start only (empty: config/recipes/tray<N>.json)
  double max_time_s = 3600.0;  ///< simulated seconds this controller runs before giving up
  /// Crash tests: after every scan of the live controller (not during a replay), and inside
  /// every commit of this process after its statements and before COMMIT (n counts from 1).
  std::function<void(hal::Duration now, const sequences::FeederProgram&)> after_scan;
  std::function<void(int n)> inside_commit;
  /// Called with a program like the live one before anything is written to the file (a
  /// caller's checks of what its hooks name: step names).
  std::function<void(const sequences::FeederProgram&)> before_start;
};

struct ProductionResult {
  bool warm = false;
  int segment = 0;             ///< this controller start's number in the file
  int replayed_segments = 0;   ///< sim: controller starts run again to rebuild the world
  std::uint64_t replayed_scans = 0;
  int rows_done = 0, rows_interrupted = 0, trays_done = 0;
  bool finished = false;
  bool already_finished = false;  ///< warm: the file's run had finished; nothing was run or written
  int commits = 0;
  double sim_s = 0;
  std::optional<std::string> alarm;  ///< NAME: text of the alarm that stopped the run
};

/// Throws ProductionLogError (the file), ConfigError (options, configuration),
/// firmware::RetainError (an image this program cannot take).
ProductionResult run_production(const ConfigFolder& config, const ProductionOptions& opt);

/// A digest of the configuration files a sim world is built from.
std::string config_digest(const ConfigFolder& config);

}  // namespace rowfeed::rig
