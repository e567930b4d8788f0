#include "pick_record.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>

#include "hal/config_error.hpp"

namespace rowfeed::tools {

namespace {
using nlohmann::json;
using hal::ConfigError;

const json& member(const json& j, const std::string& where, const char* key) {
  if (!j.is_object()) throw ConfigError(where + ": expected an object");
  auto it = j.find(key);
  if (it == j.end()) throw ConfigError(where + "." + key + ": missing");
  return *it;
}

double number(const json& j, const std::string& where, const char* key) {
  const json& v = member(j, where, key);
  if (!v.is_number() || !std::isfinite(v.get<double>()))
    throw ConfigError(where + "." + key + ": expected a finite number, got " + v.dump());
  return v.get<double>();
}

bool boolean(const json& j, const std::string& where, const char* key) {
  const json& v = member(j, where, key);
  if (!v.is_boolean()) throw ConfigError(where + "." + key + ": expected true or false, got " + v.dump());
  return v.get<bool>();
}
}  // namespace

json to_json(const PickRecord& r) {
  const auto& c = r.conditions;
  json path = json::array();
  for (const auto& s : c.path)
    path.push_back({s.t_s, s.tip_depth_mm, s.tip_gap_mm, s.needle_angle_deg, s.lift_mm});
  const auto& s = r.seedling;
  const auto& o = r.outcome;
  return {{"conditions",
           {{"tray_cells", c.tray_cells},
            {"cell_top_mm", c.cell_top_mm},
            {"cell_bottom_mm", c.cell_bottom_mm},
            {"cell_depth_mm", c.cell_depth_mm},
            {"needle_diameter_mm", c.needle_diameter_mm},
            {"insertion_depth_mm", c.insertion_depth_mm},
            {"clamp_start_depth_mm", c.clamp_start_depth_mm},
            {"insertion_speed_mm_s", c.insertion_speed_mm_s},
            {"path", path}}},
          {"seedling",
           {{"present", s.present},
            {"moisture_pct", s.moisture_pct},
            {"height_mm", s.height_mm},
            {"root_binding", s.root_binding},
            {"offset_x_mm", s.offset_x_mm},
            {"offset_y_mm", s.offset_y_mm},
            {"seed", s.seed}}},
          {"outcome",
           {{"lifted", o.lifted},
            {"broken", o.broken},
            {"mass_lost_fraction", o.mass_lost_fraction},
            {"pull_out_force_n", o.pull_out_force_n},
            {"grip_force_n", o.grip_force_n},
            {"root_damage", o.root_damage},
            {"release_speed_mm_s", o.release_speed_mm_s},
            {"release_delay_s", o.release_delay_s},
            {"stuck_on_needles", o.stuck_on_needles}}}};
}

PickRecord pick_record_from_json(const json& j, const std::string& where) {
  PickRecord r;
  const std::string wc = where + ".conditions";
  const json& c = member(j, where, "conditions");
  auto& pc = r.conditions;
  const double cells = number(c, wc, "tray_cells");
  if (cells != 72 && cells != 105 && cells != 128)
    throw ConfigError(wc + ".tray_cells: expected 72, 105 or 128, got " + member(c, wc, "tray_cells").dump());
  pc.tray_cells = static_cast<int>(cells);
  pc.cell_top_mm = number(c, wc, "cell_top_mm");
  pc.cell_bottom_mm = number(c, wc, "cell_bottom_mm");
  pc.cell_depth_mm = number(c, wc, "cell_depth_mm");
  pc.needle_diameter_mm = number(c, wc, "needle_diameter_mm");
  pc.insertion_depth_mm = number(c, wc, "insertion_depth_mm");
  pc.clamp_start_depth_mm = number(c, wc, "clamp_start_depth_mm");
  pc.insertion_speed_mm_s = number(c, wc, "insertion_speed_mm_s");
  if (!(pc.cell_top_mm > 0 && pc.cell_bottom_mm > 0 && pc.cell_depth_mm > 0 && pc.needle_diameter_mm > 0))
    throw ConfigError(wc + ": cell sizes and needle_diameter_mm must be > 0");
  const json& path = member(c, wc, "path");
  if (!path.is_array() || path.empty()) throw ConfigError(wc + ".path: expected a non-empty array");
  double t_prev = -HUGE_VAL;
  for (std::size_t k = 0; k < path.size(); ++k) {
    const std::string wk = wc + ".path[" + std::to_string(k) + "]";
    const json& p = path[k];
    if (!p.is_array() || p.size() != 5)
      throw ConfigError(wk + ": expected [t_s, tip_depth_mm, tip_gap_mm, needle_angle_deg, lift_mm]");
    double v[5];
    for (std::size_t a = 0; a < 5; ++a) {
      if (!p[a].is_number() || !std::isfinite(p[a].get<double>()))
        throw ConfigError(wk + ": expected 5 finite numbers, got " + p.dump());
      v[a] = p[a].get<double>();
    }
    if (v[0] < t_prev) throw ConfigError(wk + ": t_s goes backwards");
    t_prev = v[0];
    pc.path.push_back({v[0], v[1], v[2], v[3], v[4]});
  }
  const std::string ws = where + ".seedling";
  const json& s = member(j, where, "seedling");
  auto& sd = r.seedling;
  sd.present = boolean(s, ws, "present");
  sd.moisture_pct = number(s, ws, "moisture_pct");
  sd.height_mm = number(s, ws, "height_mm");
  sd.root_binding = number(s, ws, "root_binding");
  sd.offset_x_mm = number(s, ws, "offset_x_mm");
  sd.offset_y_mm = number(s, ws, "offset_y_mm");
  const json& seed = member(s, ws, "seed");
  if (!seed.is_number_unsigned() && !(seed.is_number_integer() && seed.get<long long>() >= 0))
    throw ConfigError(ws + ".seed: expected an unsigned integer, got " + seed.dump());
  sd.seed = seed.get<std::uint64_t>();
  if (j.contains("outcome")) {
    const std::string wo = where + ".outcome";
    const json& o = j["outcome"];
    auto& po = r.outcome;
    po.lifted = boolean(o, wo, "lifted");
    po.broken = boolean(o, wo, "broken");
    po.mass_lost_fraction = number(o, wo, "mass_lost_fraction");
    po.pull_out_force_n = number(o, wo, "pull_out_force_n");
    po.grip_force_n = number(o, wo, "grip_force_n");
    po.root_damage = number(o, wo, "root_damage");
    po.release_speed_mm_s = number(o, wo, "release_speed_mm_s");
    po.release_delay_s = number(o, wo, "release_delay_s");
    po.stuck_on_needles = boolean(o, wo, "stuck_on_needles");
  }
  return r;
}

namespace {
json parse_line(const std::string& text, const std::string& where) {
  try {
    return json::parse(text);
  } catch (const json::parse_error& e) {
    throw ConfigError(where + ": not JSON (" + e.what() + ")");
  }
}
}  // namespace

PickRecord load_pick_record(const std::string& path, int line) {
  if (line < 1) throw ConfigError("--pick: expected a line number >= 1, got " + std::to_string(line));
  std::ifstream f(path);
  if (!f) throw ConfigError(path + ": cannot read");
  std::string text;
  for (int k = 1; k <= line; ++k)
    if (!std::getline(f, text))
      throw ConfigError(path + ": has " + std::to_string(k - 1) + " pick records, no line " + std::to_string(line));
  const std::string where = path + ":" + std::to_string(line);
  return pick_record_from_json(parse_line(text, where), where);
}

std::vector<std::pair<PickRecord, std::string>> load_pick_records(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw ConfigError(path + ": cannot read");
  std::vector<std::pair<PickRecord, std::string>> out;
  std::string text;
  for (int line = 1; std::getline(f, text); ++line) {
    if (text.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string where = path + ":" + std::to_string(line);
    const json j = parse_line(text, where);
    std::string plug;
    if (j.is_object() && j.contains("plug")) {
      if (!j["plug"].is_string()) throw ConfigError(where + ".plug: expected a string");
      plug = j["plug"].get<std::string>();
    }
    out.emplace_back(pick_record_from_json(j, where), plug);
  }
  return out;
}

SurrogateCheck check_surrogate(const plant::dem::SurrogateTable& table,
                               const std::vector<PickRecord>& records) {
  SurrogateCheck c;
  std::vector<double> rm, tm, rp, tp;
  for (const auto& r : records) {
    if (!r.seedling.present) continue;
    const auto v = table.read(r.conditions, r.seedling);
    rm.push_back(r.outcome.mass_lost_fraction);
    tm.push_back(v[2]);
    rp.push_back(r.outcome.pull_out_force_n);
    tp.push_back(v[3]);
    c.recorded_lifted += r.outcome.lifted ? 1 : 0;
    c.recorded_broken += r.outcome.broken ? 1 : 0;
    c.table_lifted += v[0];
    c.table_broken += v[1];
  }
  c.picks = static_cast<int>(rm.size());
  if (c.picks == 0) return c;
  const double n = c.picks;
  auto mean = [n](const std::vector<double>& a) {
    double s = 0;
    for (double x : a) s += x;
    return s / n;
  };
  auto rms = [n](const std::vector<double>& a, const std::vector<double>& b) {
    double s = 0;
    for (std::size_t k = 0; k < a.size(); ++k) s += (a[k] - b[k]) * (a[k] - b[k]);
    return std::sqrt(s / n);
  };
  c.recorded_mass_lost = mean(rm);
  c.table_mass_lost = mean(tm);
  c.rms_mass_lost = rms(tm, rm);
  c.recorded_pull_out_n = mean(rp);
  c.table_pull_out_n = mean(tp);
  c.rms_pull_out_n = rms(tp, rp);
  double sab = 0, saa = 0, sbb = 0;
  for (std::size_t k = 0; k < rp.size(); ++k) {
    const double a = rp[k] - c.recorded_pull_out_n, b = tp[k] - c.table_pull_out_n;
    sab += a * b;
    saa += a * a;
    sbb += b * b;
  }
  c.pull_out_correlation = saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : 0.0;
  return c;
}

}  // namespace rowfeed::tools
