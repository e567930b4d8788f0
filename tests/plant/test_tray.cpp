#include <catch2/catch.hpp>

#include "common/config_error.hpp"
#include "plant/tray.hpp"

using namespace rowfeed::plant;

namespace {
// The changer tests pin the conveyor speed their timings are worked out for.
TrayChangerParams changer200() {
  TrayChangerParams p;
  p.speed_mm_s = 200.0;
  return p;
}
}  // namespace

TEST_CASE("tray layouts of SPEC §1", "[tray]") {
  auto t72 = tray_layout(72), t105 = tray_layout(105), t128 = tray_layout(128);
  CHECK(t72.rows * t72.columns == 72);
  CHECK(t105.rows * t105.columns == 105);
  CHECK(t128.rows * t128.columns == 128);
  CHECK(t72.columns == 6);
  CHECK(t105.columns == 7);
  CHECK(t128.columns == 8);
  CHECK(t72.row_pitch_mm == Approx(45.0));
  CHECK(t105.row_pitch_mm == Approx(36.0));
  CHECK(t128.row_pitch_mm == Approx(33.75));
  CHECK(t72.cell_top_mm == 42.0);
  CHECK(t72.cell_bottom_mm == 18.5);
  CHECK(t72.cell_depth_mm == 44.0);
  CHECK(t105.cell_top_mm == Approx(35.0));
  CHECK(t128.cell_top_mm == Approx(31.0));
  CHECK(t128.cell_bottom_mm == Approx(31.0 * 18.5 / 42.0));
  // the columns fit across the 280 mm tray
  CHECK(t128.columns * t128.column_pitch_mm <= 280.0);
  CHECK(t105.columns * t105.column_pitch_mm <= 280.0);
  CHECK(t72.columns * t72.column_pitch_mm <= 280.0);
  CHECK_THROWS_AS(tray_layout(50), rowfeed::ConfigError);
}

TEST_CASE("cell positions in machine coordinates", "[tray]") {
  Tray t(tray_layout(105), 0);
  auto c = t.cell(3, 2, 150.0);
  CHECK(c.x_mm == Approx(150.0 + 3 * 36.0));
  CHECK(c.y_mm == Approx(2 * 37.0));
  CHECK(c.bottom_z_mm == Approx(-40.0));
  auto last = t.cell(14, 6, 150.0, 10.0);
  CHECK(last.x_mm == Approx(150.0 + 14 * 36.0 + 10.0));
  CHECK(t.index(14, 6) == 104);
}

TEST_CASE("tray changer: release, next tray in, magazine runs out", "[tray]") {
  TrayChangerParams p = changer200();  // 200 mm/s, 60 mm gap
  TrayChanger ch(p, tray_layout(72), 2);
  constexpr double dt = 1e-3;
  CHECK(ch.state().indexed);
  CHECK(ch.state().present);
  CHECK(ch.state().trays_in_magazine == 1);
  CHECK(ch.current().serial() == 0);
  double t = 0.0;
  double left_at = -1.0, indexed_at = -1.0;
  bool was_indexed = true;
  for (; t < 5.0; t += dt) {
    const auto& s = ch.step(dt, true);
    if (left_at < 0 && !s.indexed) left_at = t;
    if (!was_indexed && s.indexed) { indexed_at = t; break; }
    was_indexed = s.indexed;
  }
  // leaves the 2 mm window in 10 ms; the next tray is length + gap = 600 mm behind: 3 s, and
  // counts as indexed as it enters the stop's 2 mm window, 10 ms before it touches the stop
  CHECK(left_at == Approx(0.01).margin(0.002));
  CHECK(indexed_at == Approx(3.0 - p.indexed_window_mm / p.speed_mm_s).margin(0.002));
  CHECK(ch.current().serial() == 1);
  CHECK(ch.state().trays_delivered == 2);
  CHECK(ch.state().trays_in_magazine == 0);
  // advance still on: the stop holds the new tray until the next rising edge
  for (int i = 0; i < 500; ++i) ch.step(dt, true);
  CHECK(ch.state().indexed);
  ch.step(dt, false);
  for (int i = 0; i < 5000; ++i) ch.step(dt, true);
  CHECK_FALSE(ch.state().indexed);
  CHECK_FALSE(ch.state().present);
  CHECK_FALSE(ch.state().has_tray);
  CHECK(ch.state().trays_delivered == 2);
}

TEST_CASE("present sensor sees the gap between trays", "[tray]") {
  TrayChanger ch(changer200(), tray_layout(72), 2);
  constexpr double dt = 1e-3;
  // sensor at mid tray (-270 mm): the trailing edge passes it after 270 mm (1.35 s), the
  // next leading edge after 270 + 60 mm (1.65 s)
  double off_at = -1, on_at = -1;
  for (double t = dt; t < 3.0; t += dt) {
    const auto& s = ch.step(dt, true);
    if (off_at < 0 && !s.present) off_at = t;
    if (off_at > 0 && on_at < 0 && s.present) on_at = t;
  }
  CHECK(off_at == Approx(1.35).margin(0.002));
  CHECK(on_at == Approx(1.65).margin(0.002));
}

TEST_CASE("no trays at all", "[tray]") {
  TrayChanger ch(TrayChangerParams{}, tray_layout(128), 0);
  CHECK_FALSE(ch.state().present);
  CHECK_FALSE(ch.state().indexed);
  for (int i = 0; i < 1000; ++i) ch.step(1e-3, true);
  CHECK_FALSE(ch.state().present);
}
