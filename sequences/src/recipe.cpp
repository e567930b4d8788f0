#include "sequences/recipe.hpp"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "common/json_reader.hpp"

namespace rowfeed::sequences {

namespace {

void read_motion(JsonReader& in, const char* key, AxisMotion& m) {
  if (auto r = in.sub(key)) {
    r->read("speed_mm_s", m.speed_mm_s, 1.0, 5000.0, "mm/s");
    r->read("accel_mm_s2", m.accel_mm_s2, 1.0, 100000.0, "mm/s^2");
    r->finish();
    r->required({"speed_mm_s", "accel_mm_s2"});
  }
}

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
  JsonReader in(j, origin);
  in.read("name", r.name);
  in.read("tray_cells", r.tray_cells, 72, 128);
  if (r.tray_cells != 72 && r.tray_cells != 105 && r.tray_cells != 128)
    in.fail("tray_cells", "expected 72, 105 or 128, got " + std::to_string(r.tray_cells));
  in.read("claws", r.claws, 1, 16);
  in.read("rows", r.rows, 1, 64);
  in.read("tray_pitch_mm", r.tray_pitch_mm, 10, 100);
  in.read("cup_pitch_mm", r.cup_pitch_mm, 10, 200);
  in.read("row_pitch_mm", r.row_pitch_mm, 10, 100);
  in.read("first_row_x_mm", r.first_row_x_mm, 0, 1000);
  in.read("raised_tip_height_mm", r.raised_tip_height_mm, 0, 200);
  in.read("rate_per_min", r.rate_per_min, 0.1, 120);
  in.read("insertion_depth_mm", r.insertion_depth_mm, 5, 60);
  in.read("clamp_start_mm", r.clamp_start_mm, -20, 30);
  in.read("rod_coast_mm", r.rod_coast_mm, 0, 20);
  in.read("drop_height_mm", r.drop_height_mm, 0, 150);
  in.read("grip_dwell_s", r.grip_dwell_s, 0, 5);
  in.read("drop_dwell_s", r.drop_dwell_s, 0, 5);
  in.read("reference_rate_per_min", r.reference_rate_per_min, 0.1, 120);
  in.read("scale_motion_with_rate", r.scale_motion_with_rate);
  read_motion(in, "horizontal", r.horizontal);
  read_motion(in, "vertical", r.vertical);
  read_motion(in, "spread", r.spread);
  read_motion(in, "horizontal_limit", r.horizontal_limit);
  read_motion(in, "vertical_limit", r.vertical_limit);
  read_motion(in, "spread_limit", r.spread_limit);
  in.read("move_supervision_s", r.move_supervision_s, 0.1, 60);
  in.read("rod_supervision_s", r.rod_supervision_s, 0.1, 60);
  in.read("tray_change_supervision_s", r.tray_change_supervision_s, 0.1, 120);
  in.read("tray_index_min_s", r.tray_index_min_s, 0.0, 60);
  in.finish();  // a misspelt key first: it is the likely cause of a missing one
  // The machine's geometry and motion must be given (a default tray pitch or stroke is a
  // silent guess); name, rod coast, dwells, motion scaling and supervision times are optional.
  in.required({"tray_cells", "claws", "rows", "tray_pitch_mm", "cup_pitch_mm", "row_pitch_mm", "first_row_x_mm",
               "raised_tip_height_mm", "rate_per_min", "insertion_depth_mm", "clamp_start_mm", "drop_height_mm",
               "horizontal", "vertical", "spread", "horizontal_limit", "vertical_limit", "spread_limit"});
  if (r.cup_pitch_mm < r.tray_pitch_mm)
    in.fail("cup_pitch_mm", "must not be below tray_pitch_mm");
  if (r.insertion_depth_mm <= r.clamp_start_mm)
    in.fail("insertion_depth_mm", "must be deeper than clamp_start_mm");
  if (r.rod_stroke_mm() > 50.0)
    in.fail("insertion_depth_mm", "needs " + std::to_string(r.rod_stroke_mm()) +
                                      " mm of push-rod stroke from clamp_start_mm; the rod has 50 mm");
  return r;
}

Recipe Recipe::load(const std::string& path) { return from_json(rowfeed::load_json_file(path), path); }

Recipe Recipe::for_tray(const std::string& config_dir, int tray_cells) {
  return load(config_dir + "/recipes/tray" + std::to_string(tray_cells) + ".json");
}

}  // namespace rowfeed::sequences
