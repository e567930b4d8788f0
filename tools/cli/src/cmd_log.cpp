// `rowfeed log FILE`: the production log of a run with --retain: its totals per fate beside
// the counters, its controller starts and alarms; --csv writes one line per seedling record.
#include <cstdio>
#include <map>
#include <memory>
#include <string>

#include "rig/production_log.hpp"
#include "tools/cli/app.hpp"
#include "tools/cli/commands.hpp"
#include "tools/reports/atomic_file.hpp"

namespace rowfeed::tools {

namespace {

struct LogOptions {
  std::string file, csv, alarms_csv;
};

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string number(double x, const char* f = "%.6g") {
  char b[40];
  std::snprintf(b, sizeof b, f, x);
  return b;
}

void print_log(const LogOptions& o) {
  rig::LogContents c;
  try {
    c = rig::read_production_log(o.file);
  } catch (const rig::ProductionLogError& e) {
    throw ConfigError(e.what());
  }
  std::map<std::string, std::string> meta(c.meta.begin(), c.meta.end());
  int warm = 0;
  for (const auto& s : c.segments) warm += s.warm ? 1 : 0;
  std::printf("production log %s: %s tray(s) of %s cells, seed %s, plug %s on %s\n", o.file.c_str(),
              meta["trays"].c_str(), meta["tray_cells"].c_str(), meta["seed"].c_str(), meta["plug"].c_str(),
              meta["hal"].c_str());
  std::printf("%zu controller start(s): %zu cold, %d warm; last commit at %.3f s simulated\n", c.segments.size(),
              c.segments.size() - static_cast<std::size_t>(warm), warm,
              c.retained ? static_cast<double>(c.retained->sim_ns) * 1e-9 : 0.0);
  std::map<std::string, long long> records, counters(c.counters.begin(), c.counters.end());
  std::map<std::string, long long> interrupted;
  for (const auto& s : c.seedlings) {
    ++records[s.fate];
    if (s.row_end == "interrupted") ++interrupted[s.fate];
  }
  for (const auto& [fate, n] : counters) records.emplace(fate, 0);
  std::printf("%-20s %8s %12s %9s\n", "fate", "records", "interrupted", "counter");
  long long total = 0, present = 0;
  for (const auto& [fate, n] : records) {
    std::printf("%-20s %8lld %12lld %9lld%s\n", fate.c_str(), n, interrupted[fate], counters[fate],
                n == counters[fate] ? "" : "  MISMATCH");
    total += n;
    if (fate != "empty") present += n;
  }
  std::printf("%-20s %8lld   (%lld seedlings present, %lld cells)\n", "total", total, present, total);
  std::printf("alarms: %zu record(s)\n", c.alarms.size());
  for (const auto& a : c.alarms)
    std::printf("  %10.3f s  %-11s %s: %s\n", a.time_s, a.event.c_str(), a.name.c_str(), a.text.c_str());
  if (!o.csv.empty()) {
    std::string text = "seq,tray,row,column,fate,grip_n,pull_out_n,landing_error_mm,row_end,time_s\n";
    long long seq = 0;
    for (const auto& s : c.seedlings)
      text += std::to_string(++seq) + "," + std::to_string(s.tray) + "," + std::to_string(s.row) + "," +
              std::to_string(s.column) + "," + csv_field(s.fate) + "," + number(s.grip_n) + "," + number(s.pull_out_n) +
              "," + number(s.landing_error_mm) + "," + csv_field(s.row_end) + "," + number(s.time_s, "%.4f") + "\n";
    write_file_atomic(o.csv, text);
  }
  if (!o.alarms_csv.empty()) {
    std::string text = "seq,time_s,event,name,text\n";
    long long seq = 0;
    for (const auto& a : c.alarms)
      text += std::to_string(++seq) + "," + number(a.time_s, "%.4f") + "," + csv_field(a.event) + "," +
              csv_field(a.name) + "," + csv_field(a.text) + "\n";
    write_file_atomic(o.alarms_csv, text);
  }
}

}  // namespace

void register_log(CLI::App& app) {
  auto o = std::make_shared<LogOptions>();
  auto* cmd = app.add_subcommand("log", "print the production log of a run with --retain, and export it as CSV");
  cmd->add_option("file", o->file, "the SQLite file given to run --retain")->required();
  cmd->add_option("--csv", o->csv, "write one line per seedling record to this CSV file");
  cmd->add_option("--alarms-csv", o->alarms_csv, "write one line per alarm record to this CSV file");
  cmd->callback([o] { print_log(*o); });
}

}  // namespace rowfeed::tools
