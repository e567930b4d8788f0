#include "rig/production.hpp"

#include <cstdio>
#include <fstream>
#include <memory>
#include <set>
#include <sstream>
#include <tuple>

#include "common/config_error.hpp"
#include "rig/feeder_run.hpp"

namespace rowfeed::rig {

namespace {

// FNV-1a, 64 bit: a digest to compare, not a secret.
struct Fnv {
  std::uint64_t h = 1469598103934665603ull;
  void add(const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  }
  template <class T>
  void add(const T& v) {
    add(&v, sizeof v);
  }
  std::string hex() const {
    char b[20];
    std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(h));
    return b;
  }
};

// The plant as far as the sim world shows it: where the axes are (bit for bit), the plant's
// time, and every cell's record. Equal digests: the same world.
std::string plant_digest(Rig& rig) {
  if (!rig.sim()) return "-";
  Fnv f;
  const PlantReport p = *rig.plant_report();
  f.add(rig.sim()->plant_time().count());
  for (const auto* a : {&p.horizontal, &p.vertical, &p.spread}) {
    f.add(a->lost_steps);
    f.add(a->position_mm);
  }
  f.add(p.rows_decided);
  for (const plant::CellRecord& c : p.cells) {
    f.add(c.tray);
    f.add(c.row);
    f.add(c.column);
    f.add(static_cast<int>(c.fate));
    f.add(c.pick.grip_force_n);
    f.add(c.pick.pull_out_force_n);
    f.add(c.landing_error_mm);
  }
  if (p.places) {
    f.add(p.places->in_cells);
    f.add(p.places->on_needles);
  }
  return f.hex();
}

// `unsettled_at_start`: the cell's seedling was still in its cell or on the needles when this
// controller started (a row in flight at a restart).
std::string fate_name(plant::Fate f, bool unsettled_at_start) {
  // A seedling still pending when its row ended never left its cell; one that was lifted
  // before the power loss and came off the needles during the recovery fell where the arm
  // stood, into a cup or not: neither a drop of the sequence nor a miss of it.
  if (f == plant::Fate::pending) return "left_in_tray";
  if (unsettled_at_start && (f == plant::Fate::success || f == plant::Fate::missed_cup)) return "dropped_in_recovery";
  return plant::to_string(f);
}

// The alarm list as last seen, to turn its changes into raise / acknowledge / clear records.
class AlarmWatch {
 public:
  void scan(const firmware::AlarmList& alarms, hal::Duration now, std::vector<AlarmRecord>& out) {
    const double t = hal::to_seconds(now);
    for (const firmware::Alarm& a : alarms.list()) {
      Seen* s = find(a.name);
      if (!s) {
        seen_.push_back({a.name, false, false});
        s = &seen_.back();
      }
      if (a.active && !s->active) out.push_back({a.name, "raise", a.text, t});
      if (a.acknowledged && !s->acknowledged) out.push_back({a.name, "acknowledge", a.text, t});
      if (!a.active && s->active) out.push_back({a.name, "clear", a.text, t});
      s->active = a.active;
      s->acknowledged = a.acknowledged;
      s->listed = true;
    }
    // Gone from the list: cleared (if it was still active) and acknowledged.
    for (Seen& s : seen_) {
      if (!s.listed && (s.active || s.acknowledged)) {
        if (s.active) out.push_back({s.name, "clear", "", t});
        s.active = s.acknowledged = false;
      }
      s.listed = false;
    }
  }

 private:
  struct Seen {
    std::string name;
    bool active = false, acknowledged = false, listed = false;
  };
  Seen* find(const std::string& name) {
    for (Seen& s : seen_)
      if (s.name == name) return &s;
    return nullptr;
  }
  std::vector<Seen> seen_;
};

// One controller start on the rig: its program and task.
struct Controller {
  sequences::Recipe recipe;
  std::unique_ptr<sequences::FeederProgram> program;
  std::unique_ptr<firmware::CyclicTask> task;

  // `image`: the image it starts from (warm), or the cold start's (its recipe only is read).
  Controller(Rig& rig, const std::string& image, bool warm, int trays)
      : recipe(sequences::Recipe::from_json(
            parse_json(firmware::RetainArea::value_in(image, "recipe"), "retained recipe"), "retained recipe")) {
    program = std::make_unique<sequences::FeederProgram>(recipe, rig.image(), rig.io(), rig.alarms(), trays);
    if (warm)
      program->warm_restart(image);
    else
      program->set_recipe_source(firmware::RetainArea::value_in(image, "recipe"));
    task = std::make_unique<firmware::CyclicTask>(rig.make_task(*program));
    program->start();
  }
};

}  // namespace

std::string config_digest(const ConfigFolder& config) {
  Fnv f;
  for (const char* name : {"symbols.json", "sim.json", "machine.json", "plant_models.json", "plc.json"}) {
    const std::string path = config.file(name);
    std::ifstream in(path, std::ios::binary);
    std::ostringstream text;
    if (in) text << in.rdbuf();
    if (!in && !in.eof()) text << "(absent)";
    const std::string t = text.str();
    f.add(t.data(), t.size());
  }
  return f.hex();
}

ProductionResult run_production(const ConfigFolder& config, const ProductionOptions& opt) {
  if (opt.world.on_pick) throw ConfigError("--picks: not with --retain");
  BackendChoice backend = opt.backend;
  if (backend.hal == "modbus") {
    // The seedlings are scored by the server's world; it must step with the scan.
    backend.lockstep = true;
    backend.plant_server = true;
  }

  // The cold start's recipe (checked against the tray), as the text the image retains.
  const std::string recipe_path =
      opt.recipe_file.empty() ? config.file("recipes/tray" + std::to_string(opt.world.tray_cells) + ".json")
                              : opt.recipe_file;
  const sequences::Recipe file_recipe = load_recipe(config, opt.recipe_file, opt.world.tray_cells);
  const std::string recipe_text = load_json_file(recipe_path).dump();

  // The file is read before anything is built on it: a warm start of a modbus run must not
  // rebuild the server's world.
  LogIdentity id{opt.world.tray_cells, opt.world.trays, opt.world.seed, opt.world.plug, backend.hal, {},
                 backend.hal == "sim" ? config_digest(config) : "-", {}};
  for (const std::string& f : opt.world.faults) id.faults += (id.faults.empty() ? "" : ";") + f;
  // The program's retained layout and a cold start's image, from a program that never runs.
  auto probe_rig = std::make_unique<Rig>(config, opt.world, BackendChoice{});
  auto probe = std::make_unique<sequences::FeederProgram>(file_recipe, probe_rig->image(), probe_rig->io(),
                                                          probe_rig->alarms(), opt.world.trays);
  probe->set_recipe_source(recipe_text);
  id.retained_layout = probe->retained().layout();
  const std::string cold_image = probe->retained().image();
  if (opt.before_start) opt.before_start(*probe);
  ProductionLog log(opt.log_path, id, opt.cold);
  const std::optional<RetainedCommit> last = log.retained();
  ProductionResult res;
  res.warm = !opt.cold && last.has_value();
  if (res.warm && !opt.recipe_file.empty())
    throw ConfigError("--recipe: a warm start runs the recipe its retained data holds (--cold starts anew)");
  if (res.warm) {
    // A run that had finished is not started again (that would only add an empty controller
    // start to its log); an image this program cannot take is refused before any replay.
    probe->warm_restart(last->image);
    if (probe->finished()) {
      res.already_finished = res.finished = true;
      res.segment = last->segment;
      res.rows_done = probe->counters().rows;
      res.rows_interrupted = probe->counters().interrupted_rows;
      res.trays_done = probe->counters().trays;
      res.sim_s = static_cast<double>(last->sim_ns) * 1e-9;
      return res;
    }
  }
  probe.reset();
  probe_rig.reset();

  backend.keep_plant_world = res.warm;
  Rig rig(config, opt.world, backend);
  std::uint64_t scan = 0;

  if (res.warm && rig.sim()) {
    // The world's checkpoint is its replay: every controller start again, to where the next began.
    const std::vector<Segment> segments = log.segments();
    for (std::size_t i = 0; i < segments.size(); ++i) {
      const std::uint64_t end = i + 1 < segments.size() ? segments[i + 1].start_scan : last->scan;
      if (i > 0) rig.restart_controller();
      if (segments[i].start_scan != scan || end < scan)
        throw ProductionLogError(opt.log_path + ": controller start " + std::to_string(segments[i].segment) +
                                 " begins at scan " + std::to_string(segments[i].start_scan) + ", the replay is at " +
                                 std::to_string(scan) + ": the file is not consistent");
      Controller c(rig, segments[i].image, segments[i].warm, opt.world.trays);
      for (; scan < end; ++scan) c.task->scan();
      ++res.replayed_segments;
    }
    res.replayed_scans = scan;
    const std::string digest = plant_digest(rig);
    if (digest != last->plant_digest)
      throw ProductionLogError(opt.log_path + ": the simulated world replayed to scan " + std::to_string(scan) +
                               " is not the one committed there (digest " + digest + ", committed " +
                               last->plant_digest + "): another build of rowfeed; it is left as it is");
  }
  if (res.warm) {
    if (rig.sim()) rig.restart_controller();
    scan = last->scan;
  }

  Controller live(rig, res.warm ? last->image : cold_image, res.warm, opt.world.trays);
  sequences::FeederProgram& program = *live.program;
  firmware::CyclicTask& task = *live.task;

  // At a warm start: the cells the plant had not settled (in their cell or on the needles);
  // only those of the row in flight are looked up.
  std::set<std::tuple<int, int, int>> unsettled;  // tray, row, column
  if (res.warm) {
    if (auto plant = rig.plant_report())
      for (const plant::CellRecord& c : plant->cells)
        if (c.fate == plant::Fate::pending) unsettled.insert({c.tray, c.row, c.column});
  }
  auto commit_point = [&] {
    return RetainedCommit{program.retained().image(), res.segment, scan,
                          static_cast<std::int64_t>(task.now().count()), plant_digest(rig)};
  };
  res.segment = log.begin_segment(res.warm, commit_point());
  program.retained().mark_committed();
  int commits = 0;
  auto commit = [&](const std::vector<SeedlingRecord>& seedlings, const std::vector<AlarmRecord>& alarm_records) {
    ++commits;
    log.commit(seedlings, alarm_records, commit_point(), [&] {
      if (opt.inside_commit) opt.inside_commit(commits);
    });
    program.retained().mark_committed();
  };
  if (res.warm) {
    // The new controller starts with no alarm: what was still raised is cleared by the restart.
    std::vector<AlarmRecord> cleared = log.open_alarms();
    for (AlarmRecord& a : cleared) {
      a.time_s = hal::to_seconds(task.now());
      a.text = "cleared by the controller's restart (was: " + a.text + ")";
    }
    if (!cleared.empty()) commit({}, cleared);
  }

  AlarmWatch alarms;
  std::size_t events_logged = 0;
  const hal::Duration end = task.now() + hal::from_seconds(opt.max_time_s);
  std::optional<firmware::Alarm> first_alarm;
  int scans_after_alarm = 0;
  while (task.now() < end) {
    task.scan();
    ++scan;
    std::vector<SeedlingRecord> seedlings;
    std::vector<AlarmRecord> alarm_records;
    alarms.scan(rig.alarms(), task.now(), alarm_records);
    const auto& events = program.row_events();
    if (events_logged < events.size()) {
      const PlantReport plant = *rig.plant_report();
      for (; events_logged < events.size(); ++events_logged) {
        const sequences::RowEvent& e = events[events_logged];
        const bool interrupted = e.kind == sequences::RowEvent::Kind::interrupted;
        for (const plant::CellRecord& c : plant.cells) {
          if (c.tray != e.tray || c.row != e.row) continue;
          const bool was_unsettled = interrupted && unsettled.count({c.tray, c.row, c.column}) > 0;
          seedlings.push_back({c.tray, c.row, c.column, fate_name(c.fate, was_unsettled), c.pick.grip_force_n,
                               c.pick.pull_out_force_n, c.landing_error_mm, interrupted ? "interrupted" : "done",
                               hal::to_seconds(e.at)});
        }
      }
    }
    if (program.retained().changed() || !seedlings.empty() || !alarm_records.empty()) commit(seedlings, alarm_records);
    if (opt.after_scan) opt.after_scan(task.now(), program);
    if (!first_alarm) first_alarm = rig.alarms().first_active();
    if (first_alarm && (rig.io().in_safe_state() || ++scans_after_alarm > 100)) break;
    if (program.finished()) break;
  }
  res.commits = commits;
  res.sim_s = hal::to_seconds(task.now());
  res.rows_done = program.counters().rows;
  res.rows_interrupted = program.counters().interrupted_rows;
  res.trays_done = program.counters().trays;
  res.finished = program.finished();
  if (first_alarm) res.alarm = first_alarm->name + ": " + first_alarm->text;
  return res;
}

}  // namespace rowfeed::rig
