#include "tools/reports/fault_campaign.hpp"

#include <algorithm>
#include <atomic>
#include <cstdarg>
#include <cstdio>
#include <map>
#include <mutex>
#include <thread>

#include "common/config_error.hpp"
#include "hal/sim/backdoor.hpp"
#include "plant/machine.hpp"
#include "rig/cycle_test.hpp"
#include "tools/reports/text.hpp"

namespace rowfeed::tools {

namespace {

rig::CycleTestOptions test_options(const CampaignOptions& o) {
  rig::CycleTestOptions t;
  t.tray_cells = o.tray_cells;
  t.trays = o.trays;
  t.seed = o.seed;
  t.check_conservation = true;
  return t;
}

std::string alarm_name(const std::string& text) { return text.substr(0, text.find(':')); }

// Not a plant fault: the I/O link drops (the HAL backend goes to its error state, as the Modbus
// backend does when its connection is lost), injected through the sim backend's back door.
constexpr const char* kLinkLost = "link:lost";

// The steps of the fault-free run, each with the span of its first occurrence.
std::vector<CampaignStep> timeline(const rig::ConfigFolder& config, const CampaignOptions& o, rig::RateResult& ref) {
  std::vector<CampaignStep> steps;
  std::map<std::string, std::size_t> seen;
  std::string last;
  std::size_t first = 0;  // the step in its first occurrence, or steps.size() when none
  hal::Duration prev{};
  bool changing = false;  // in the first tray change
  rig::CycleTestOptions t = test_options(o);
  t.on_scan = [&](hal::Duration now, const sequences::FeederProgram& p, rig::Rig&) {
    // The scan [prev, now] left the program in this step.
    const std::string& step = p.chain().active_name();
    if (step != last) {
      last = step;
      first = steps.size();
      if (!seen.count(step)) {
        seen[step] = steps.size();
        steps.push_back({step, hal::to_seconds(prev), hal::to_seconds(now)});
      }
    } else if (first < steps.size()) {
      steps[first].to_s = hal::to_seconds(now);
    }
    // The tray change runs beside the steps: its first span is a moment of its own.
    if (p.changing_tray()) {
      if (!seen.count("TRAY_CHANGE")) {
        seen["TRAY_CHANGE"] = steps.size();
        steps.push_back({"TRAY_CHANGE", hal::to_seconds(prev), hal::to_seconds(now)});
        changing = true;
      } else if (changing) {
        steps[seen["TRAY_CHANGE"]].to_s = hal::to_seconds(now);
      }
    } else {
      changing = false;
    }
    prev = now;
  };
  ref = rig::run_cycle_test(config, t, o.rate_per_min);
  if (ref.alarm) throw ConfigError("faults: the fault-free run did not finish: " + *ref.alarm);
  return steps;
}

FaultRun run_one(const rig::ConfigFolder& config, const CampaignOptions& o, const std::string& fault,
                 const CampaignStep& step, int reference_success) {
  FaultRun f;
  f.fault = fault;
  f.step = step.step;
  f.at_s = step.inject_s();
  rig::CycleTestOptions t = test_options(o);
  char at[64];
  std::snprintf(at, sizeof at, "@%.4f", f.at_s);
  const bool link = fault == kLinkLost;
  if (!link) t.faults = {fault + at};
  std::optional<std::uint64_t> onset;
  std::uint64_t scans = 0;
  t.on_scan = [&](hal::Duration now, const sequences::FeederProgram&, rig::Rig& rig) {
    ++scans;
    if (!onset && hal::to_seconds(now) > f.at_s) {
      onset = scans;
      if (link) hal::sim::SimBackdoor(*rig.sim()).fail_link(hal::ErrorKind::connection, "I/O link lost (fault campaign)");
    }
    if (onset && !f.scans_to_safe && rig.io().in_safe_state()) f.scans_to_safe = scans - *onset;
  };
  try {
    const rig::RateResult r = rig::run_cycle_test(config, t, o.rate_per_min);
    f.rows = r.rows;
    f.success = r.seedlings - r.pick_failures - r.broken - r.drop_failures;
    f.places = r.places.value_or(plant::SeedlingPlaces{});  // the campaign runs on the sim backend
    f.finished = !r.alarm;
    if (r.alarm) {
      f.alarm = alarm_name(*r.alarm);
      f.alarm_text = *r.alarm;
      f.hang = f.alarm == "TIMEOUT";
    }
    const bool firmware_alarm = r.alarm && !f.hang && f.alarm != "SEEDLING_CONSERVATION";
    if (firmware_alarm) f.verdict = Verdict::detected;
    else if (f.finished && f.success >= reference_success) f.verdict = Verdict::harmless;
    else f.verdict = Verdict::missed;
    if (f.verdict == Verdict::missed && f.alarm_text.empty())
      f.alarm_text = fmt("no alarm; %d successes against %d without the fault", f.success, reference_success);
  } catch (const std::exception& e) {
    f.crash = true;
    f.verdict = Verdict::missed;
    f.alarm_text = std::string("the run threw: ") + e.what();
  }
  return f;
}

}  // namespace

const char* to_string(Verdict v) {
  switch (v) {
    case Verdict::detected: return "detected";
    case Verdict::harmless: return "harmless";
    case Verdict::missed: return "MISSED";
  }
  return "?";
}

int Campaign::count(Verdict v) const {
  return static_cast<int>(std::count_if(runs.begin(), runs.end(), [v](const FaultRun& r) { return r.verdict == v; }));
}
int Campaign::hangs() const {
  return static_cast<int>(std::count_if(runs.begin(), runs.end(), [](const FaultRun& r) { return r.hang; }));
}
int Campaign::crashes() const {
  return static_cast<int>(std::count_if(runs.begin(), runs.end(), [](const FaultRun& r) { return r.crash; }));
}

Campaign run_fault_campaign(const rig::ConfigFolder& config, const CampaignOptions& o,
                            const CampaignProgress& progress) {
  std::vector<std::string> faults;
  auto names = plant::Machine::list_faults();
  names.emplace_back("link", "lost");
  for (const auto& [name, kind] : names) {
    const std::string f = name + ":" + kind;
    if (o.only.empty() || std::find(o.only.begin(), o.only.end(), name) != o.only.end() ||
        std::find(o.only.begin(), o.only.end(), f) != o.only.end())
      faults.push_back(f);
  }
  for (const auto& want : o.only) {
    const bool known = std::any_of(faults.begin(), faults.end(), [&](const std::string& f) {
      return f == want || f.substr(0, f.find(':')) == want;
    });
    if (!known) throw ConfigError("--only: unknown fault '" + want + "' (rowfeed run --list-faults names them)");
  }
  Campaign c;
  c.options = o;
  rig::RateResult ref;
  c.steps = timeline(config, o, ref);
  if (!o.steps.empty()) {
    std::vector<CampaignStep> kept;
    std::string names;
    for (const auto& s : c.steps) names += (names.empty() ? "" : ", ") + s.step;
    for (const auto& want : o.steps) {
      auto it = std::find_if(c.steps.begin(), c.steps.end(), [&](const CampaignStep& s) { return s.step == want; });
      if (it == c.steps.end()) throw ConfigError("--steps: the sequence has no step '" + want + "' (" + names + ")");
      // A step named twice is run once.
      if (std::none_of(kept.begin(), kept.end(), [&](const CampaignStep& k) { return k.step == want; }))
        kept.push_back(*it);
    }
    c.steps = std::move(kept);
  }
  c.reference_rows = ref.rows;
  c.reference_seedlings = ref.seedlings;
  c.reference_success = ref.seedlings - ref.pick_failures - ref.broken - ref.drop_failures;
  c.reference_sim_s = ref.sim_s;

  const std::size_t total = faults.size() * c.steps.size();
  c.runs.resize(total);
  std::atomic<std::size_t> next{0};
  std::atomic<int> done{0};
  std::mutex report;
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  const unsigned jobs = o.jobs > 0 ? static_cast<unsigned>(o.jobs) : cores;
  // Each run is its own world from the same seed: the results do not depend on the
  // number of workers or on which one ran what.
  auto work = [&] {
    for (std::size_t i; (i = next++) < total;) {
      c.runs[i] = run_one(config, o, faults[i / c.steps.size()], c.steps[i % c.steps.size()], c.reference_success);
      const int d = ++done;
      if (progress) {
        std::lock_guard<std::mutex> lock(report);
        progress(d, static_cast<int>(total));
      }
    }
  };
  std::vector<std::thread> pool;
  for (unsigned k = 1; k < std::min<std::size_t>(jobs, total); ++k) pool.emplace_back(work);
  work();
  for (auto& th : pool) th.join();
  return c;
}

std::string format_campaign(const Campaign& c) {
  std::string o;
  o += fmt("fault campaign: %d-cell trays x %d at %g/min, seed %llu: %zu faults x %zu steps = %zu runs\n",
           c.options.tray_cells, c.options.trays, c.options.rate_per_min,
           static_cast<unsigned long long>(c.options.seed), c.steps.empty() ? 0 : c.runs.size() / c.steps.size(),
           c.steps.size(), c.runs.size());
  o += fmt("fault-free: %d rows, %d of %d seedlings in their cups, %.1f s simulated\n", c.reference_rows,
           c.reference_success, c.reference_seedlings, c.reference_sim_s);
  o += "steps (fault injected in the middle of the first occurrence):";
  for (const auto& s : c.steps) o += " " + s.step;
  o += "\n";
  o += fmt("%-26s %8s %8s %6s %10s  %s\n", "fault", "detected", "harmless", "MISSED", "safe scans", "alarms");
  const std::size_t n = c.steps.size();
  for (std::size_t i = 0; n > 0 && i < c.runs.size(); i += n) {
    int det = 0, harm = 0, miss = 0;
    std::uint64_t worst = 0;
    std::vector<std::uint64_t> safe;
    std::map<std::string, int> alarms;
    for (std::size_t k = i; k < i + n; ++k) {
      const FaultRun& r = c.runs[k];
      det += r.verdict == Verdict::detected;
      harm += r.verdict == Verdict::harmless;
      miss += r.verdict == Verdict::missed;
      if (r.verdict == Verdict::detected) ++alarms[r.alarm];
      if (r.verdict == Verdict::detected && r.scans_to_safe) {
        safe.push_back(*r.scans_to_safe);
        worst = std::max(worst, *r.scans_to_safe);
      }
    }
    std::string names;
    for (const auto& [name, count] : alarms) names += (names.empty() ? "" : ", ") + name + " " + std::to_string(count);
    std::string safe_txt = "-";
    if (!safe.empty()) {
      std::sort(safe.begin(), safe.end());
      safe_txt = fmt("%llu/%llu", static_cast<unsigned long long>(safe[safe.size() / 2]),
                     static_cast<unsigned long long>(worst));
    }
    o += fmt("%-26s %8d %8d %6d %10s  %s\n", c.runs[i].fault.c_str(), det, harm, miss, safe_txt.c_str(), names.c_str());
  }
  o += "safe scans: from the fault's onset to the outputs' safe state, median/max over the detected runs\n";
  for (const auto& r : c.runs)
    if (r.verdict == Verdict::missed)
      o += fmt("MISSED %s in %s (t = %.3f s): %s\n", r.fault.c_str(), r.step.c_str(), r.at_s, r.alarm_text.c_str());
  const double all = std::max<std::size_t>(1, c.runs.size());
  o += fmt("total: %zu runs, %d detected, %d harmless, %d missed (%.1f %% detected or harmless), %d hangs, %d crashes\n",
           c.runs.size(), c.count(Verdict::detected), c.count(Verdict::harmless), c.count(Verdict::missed),
           100.0 * (c.count(Verdict::detected) + c.count(Verdict::harmless)) / all, c.hangs(), c.crashes());
  return o;
}

nlohmann::json to_json(const Campaign& c) {
  nlohmann::json steps = nlohmann::json::array();
  for (const auto& s : c.steps) steps.push_back({{"step", s.step}, {"from_s", s.from_s}, {"to_s", s.to_s}});
  nlohmann::json runs = nlohmann::json::array();
  for (const auto& r : c.runs) {
    nlohmann::json j = {{"fault", r.fault},       {"step", r.step},         {"at_s", r.at_s},
                        {"verdict", to_string(r.verdict)}, {"finished", r.finished}, {"hang", r.hang},
                        {"crash", r.crash},       {"rows", r.rows},         {"success", r.success},
                        {"places",
                         {{"drawn", r.places.drawn},
                          {"in_cells", r.places.in_cells},
                          {"on_needles", r.places.on_needles},
                          {"in_cups", r.places.in_cups},
                          {"failed", r.places.failed}}}};
    if (!r.alarm.empty()) j["alarm"] = r.alarm;
    if (!r.alarm_text.empty()) j["alarm_text"] = r.alarm_text;
    if (r.scans_to_safe) j["scans_to_safe"] = *r.scans_to_safe;
    runs.push_back(std::move(j));
  }
  return {{"tray", c.options.tray_cells},
          {"trays", c.options.trays},
          {"rate_per_min", c.options.rate_per_min},
          {"seed", c.options.seed},
          {"reference", {{"rows", c.reference_rows}, {"seedlings", c.reference_seedlings}, {"success", c.reference_success}}},
          {"steps", steps},
          {"runs", runs},
          {"totals",
           {{"runs", c.runs.size()},
            {"detected", c.count(Verdict::detected)},
            {"harmless", c.count(Verdict::harmless)},
            {"missed", c.count(Verdict::missed)},
            {"hangs", c.hangs()},
            {"crashes", c.crashes()}}}};
}

}  // namespace rowfeed::tools
