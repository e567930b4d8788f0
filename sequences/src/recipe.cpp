#include "sequences/recipe.hpp"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "hal/config_error.hpp"

namespace rowfeed::sequences {

using hal::ConfigError;

namespace {

// Reads keys of one object, each checked for type and range; unknown keys are refused
// so that a misspelt field does not silently fall back to its default.
class Reader {
 public:
  Reader(const nlohmann::json& j, std::string where) : j_(j), where_(std::move(where)) {
    if (!j_.is_object()) throw ConfigError(where_ + ": expected an object");
  }
  void number(const char* key, double& out, double lo, double hi) {
    seen(key);
    if (!j_.contains(key)) return;
    const auto& v = j_[key];
    if (!v.is_number()) throw ConfigError(where_ + "." + key + ": expected a number");
    const double x = v.get<double>();
    if (!(x >= lo && x <= hi))
      throw ConfigError(where_ + "." + key + ": " + fmt(x) + " is outside " + fmt(lo) + " .. " + fmt(hi));
    out = x;
  }
  void integer(const char* key, int& out, int lo, int hi) {
    double x = out;
    number(key, x, lo, hi);
    if (x != std::floor(x)) throw ConfigError(where_ + "." + key + ": expected a whole number");
    out = static_cast<int>(x);
  }
  void text(const char* key, std::string& out) {
    seen(key);
    if (!j_.contains(key)) return;
    if (!j_[key].is_string()) throw ConfigError(where_ + "." + key + ": expected a string");
    out = j_[key].get<std::string>();
  }
  void flag(const char* key, bool& out) {
    seen(key);
    if (!j_.contains(key)) return;
    if (!j_[key].is_boolean()) throw ConfigError(where_ + "." + key + ": expected true or false");
    out = j_[key].get<bool>();
  }
  void motion(const char* key, AxisMotion& m) {
    seen(key);
    if (!j_.contains(key)) return;
    Reader r(j_[key], where_ + "." + key);
    r.number("speed_mm_s", m.speed_mm_s, 1.0, 5000.0);
    r.number("accel_mm_s2", m.accel_mm_s2, 1.0, 100000.0);
    r.done();
  }
  void done() const {
    for (auto it = j_.begin(); it != j_.end(); ++it)
      if (std::find(seen_.begin(), seen_.end(), it.key()) == seen_.end())
        throw ConfigError(where_ + "." + it.key() + ": unknown field");
  }
  const std::string& where() const { return where_; }

 private:
  static std::string fmt(double x) {
    char b[32];
    std::snprintf(b, sizeof b, "%g", x);
    return b;
  }
  void seen(const char* key) { seen_.emplace_back(key); }
  const nlohmann::json& j_;
  std::string where_;
  std::vector<std::string> seen_;
};

}  // namespace

AxisMotion Recipe::at_rate(const AxisMotion& reference, const AxisMotion& limit) const {
  AxisMotion m = reference;
  if (scale_motion_with_rate) {
    const double k = rate_per_min / reference_rate_per_min;
    m.speed_mm_s *= k;
    m.accel_mm_s2 *= k * k;
  }
  m.speed_mm_s = std::min(m.speed_mm_s, limit.speed_mm_s);
  m.accel_mm_s2 = std::min(m.accel_mm_s2, limit.accel_mm_s2);
  return m;
}

Recipe Recipe::from_json(const nlohmann::json& j, const std::string& origin) {
  Recipe r;
  Reader in(j, origin);
  in.text("name", r.name);
  in.integer("tray_cells", r.tray_cells, 72, 128);
  if (r.tray_cells != 72 && r.tray_cells != 105 && r.tray_cells != 128)
    throw ConfigError(origin + ".tray_cells: expected 72, 105 or 128");
  in.integer("claws", r.claws, 1, 16);
  in.integer("rows", r.rows, 1, 64);
  in.number("tray_pitch_mm", r.tray_pitch_mm, 10, 100);
  in.number("cup_pitch_mm", r.cup_pitch_mm, 10, 200);
  in.number("row_pitch_mm", r.row_pitch_mm, 10, 100);
  in.number("first_row_x_mm", r.first_row_x_mm, 0, 1000);
  in.number("raised_tip_height_mm", r.raised_tip_height_mm, 0, 200);
  in.number("rate_per_min", r.rate_per_min, 0.1, 120);
  in.number("insertion_depth_mm", r.insertion_depth_mm, 5, 60);
  in.number("clamp_start_mm", r.clamp_start_mm, -20, 30);
  in.number("rod_coast_mm", r.rod_coast_mm, 0, 20);
  in.number("drop_height_mm", r.drop_height_mm, 0, 150);
  in.number("grip_dwell_s", r.grip_dwell_s, 0, 5);
  in.number("drop_dwell_s", r.drop_dwell_s, 0, 5);
  in.number("reference_rate_per_min", r.reference_rate_per_min, 0.1, 120);
  in.flag("scale_motion_with_rate", r.scale_motion_with_rate);
  in.motion("horizontal", r.horizontal);
  in.motion("vertical", r.vertical);
  in.motion("spread", r.spread);
  in.motion("horizontal_limit", r.horizontal_limit);
  in.motion("vertical_limit", r.vertical_limit);
  in.motion("spread_limit", r.spread_limit);
  in.number("move_supervision_s", r.move_supervision_s, 0.1, 60);
  in.number("rod_supervision_s", r.rod_supervision_s, 0.1, 60);
  in.number("tray_change_supervision_s", r.tray_change_supervision_s, 0.1, 120);
  in.done();
  if (r.cup_pitch_mm < r.tray_pitch_mm)
    throw ConfigError(origin + ".cup_pitch_mm: must not be below tray_pitch_mm");
  if (r.insertion_depth_mm <= r.clamp_start_mm)
    throw ConfigError(origin + ".insertion_depth_mm: must be deeper than clamp_start_mm");
  if (r.rod_stroke_mm() > 50.0)
    throw ConfigError(origin + ".insertion_depth_mm: needs " + std::to_string(r.rod_stroke_mm()) +
                      " mm of push-rod stroke from clamp_start_mm; the rod has 50 mm");
  return r;
}

Recipe Recipe::load(const std::string& path) { return from_json(hal::load_json_file(path), path); }

Recipe Recipe::for_tray(const std::string& config_dir, int tray_cells) {
  return load(config_dir + "/recipes/tray" + std::to_string(tray_cells) + ".json");
}

}  // namespace rowfeed::sequences
