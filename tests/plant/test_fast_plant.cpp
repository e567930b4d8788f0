// The plant as the simulation runs it (0.25 ms sub-steps, axes at rest held instead of
// integrated, quiet scans batched) against a fine-step reference (0.01 ms, every sub-step
// integrated) over one whole pick-and-drop cycle of the 72-cell machine. Both are given the
// pulse trains as the sim backend gives them: the count at each sub-step's end and its
// edges' timing within the sub-step (mean_count_offset); the rod's outputs change on the
// sub-step grid, as the firmware's outputs change at scan boundaries.
#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "plant/machine.hpp"
#include "profile.hpp"

using namespace rowfeed::plant;

namespace {

struct Move {
  std::int64_t MachineCommands::*axis;
  double MachineCommands::*offset;
  double start_s, from_mm, to_mm, speed_mm_s, accel_mm_s2;
};

// One row as the feeder program runs it at 24/min (speeds reduced where a move is too short
// to reach the recipe's): to the row, down to the cells, grip, up, back to A while the claws
// spread, down to the drop, release, gather and rise, then a rest.
struct Cycle {
  std::vector<Move> moves;
  double rod_extend_from_s = 0.56, rod_extend_to_s = 0.80;
  double rod_retract_from_s = 1.72, rod_retract_to_s = 1.95;
  double end_s = 2.7;
  explicit Cycle(double max_spread_mm) {
    using C = MachineCommands;
    constexpr auto H = &C::horizontal_steps, V = &C::vertical_steps, S = &C::spread_steps;
    constexpr auto HO = &C::horizontal_offset_steps, VO = &C::vertical_offset_steps, SO = &C::spread_offset_steps;
    moves = {{H, HO, 0.02, 0.0, 150.0, 1000.0, 8000.0},
             {V, VO, 0.33, 0.0, 85.0, 800.0, 8000.0},
             {V, VO, 0.84, 85.0, 0.0, 800.0, 8000.0},
             {H, HO, 1.07, 150.0, 0.0, 1000.0, 8000.0},
             {S, SO, 1.07, 0.0, max_spread_mm, 730.0, 4000.0},
             {V, VO, 1.56, 0.0, 30.0, 400.0, 8000.0},
             {S, SO, 1.97, max_spread_mm, 0.0, 730.0, 4000.0},
             {V, VO, 1.97, 30.0, 0.0, 400.0, 8000.0}};
  }
  /// The commands of the sub-step (t_s - dt_s, t_s].
  MachineCommands at(double t_s, double dt_s, const Machine& m) const {
    MachineCommands c;
    c.drives_enabled = true;
    for (const Move& mv : moves) {
      if (t_s < mv.start_s) continue;
      const double per_mm = mv.axis == &MachineCommands::horizontal_steps ? m.params().horizontal_steps_per_mm()
                            : mv.axis == &MachineCommands::vertical_steps ? m.params().vertical_steps_per_mm()
                                                                          : m.params().spread_steps_per_mm();
      const test::Trapezoid tr{mv.to_mm - mv.from_mm, mv.speed_mm_s, mv.accel_mm_s2, mv.start_s, mv.from_mm};
      c.*(mv.axis) = tr.steps(t_s, per_mm);
      c.*(mv.offset) = mean_count_offset(tr.position_mm(t_s - dt_s) * per_mm, tr.position_mm(t_s) * per_mm);
    }
    // On the sub-step grid: the sub-step's middle decides (its ends are where rounding is).
    const double mid = t_s - 0.5 * dt_s;
    c.rod_extend = mid >= rod_extend_from_s && mid < rod_extend_to_s;
    c.rod_retract = mid >= rod_retract_from_s && mid < rod_retract_to_s;
    return c;
  }
};

constexpr int kSensors = 10;
std::array<bool, kSensors> signals(const Sensors& s) {
  return {s.h_home, s.h_end, s.v_home, s.v_low, s.rod_retracted, s.rod_extended, s.spread_gathered, s.spread_open,
          s.tray_present, s.tray_indexed};
}

// The first edge of each contact change: an edge after 3 ms without one (a bounce burst
// lasts up to 2 ms; its toggles are timed from the first edge by the same draws in both runs).
struct Edges {
  std::array<std::vector<double>, kSensors> leading;
  std::array<double, kSensors> last_edge_s{};
  std::array<bool, kSensors> before{};
  std::array<std::vector<double>, kSensors> crossings;  // Switch::edge_s(): where the position crossed
  int all = 0;
  void start(const Machine& m) {
    before = signals(m.state().sensors);
    last_edge_s.fill(-1.0);
  }
  void see(double t_s, const Machine& m) {
    const auto now = signals(m.state().sensors);
    const auto sw = m.switches();
    for (int i = 0; i < kSensors; ++i) {
      const auto k = static_cast<std::size_t>(i);
      const double e = sw[k]->edge_s();
      if (e >= 0.0 && (crossings[k].empty() || crossings[k].back() != e)) crossings[k].push_back(e);
      if (now[k] == before[k]) continue;
      ++all;
      if (last_edge_s[k] < 0.0 || t_s - last_edge_s[k] > 3e-3) leading[k].push_back(t_s);
      last_edge_s[k] = t_s;
      before[k] = now[k];
    }
  }
};

MachineParams params(bool fast) {
  MachineParams p;
  p.rest_shortcut = fast;
  return p;
}

}  // namespace

struct Worst {
  double mm[4] = {0, 0, 0, 0};  // horizontal, vertical, spread, rod
  void see(const MachineState& a, const MachineState& b) {
    const double err[4] = {a.horizontal.position_mm - b.horizontal.position_mm,
                           a.vertical.position_mm - b.vertical.position_mm,
                           a.spread.position_mm - b.spread.position_mm, a.rod.rod_mm - b.rod.rod_mm};
    for (int i = 0; i < 4; ++i) mm[i] = std::max(mm[i], std::abs(err[i]));
  }
};

// The worst difference of matching edges: as the signal is sampled at sub-step ends
// (`crossing` false; with bounce timed from the crossing, a toggle can hide the first make
// from a coarser sampling, so this is compared between equal sub-steps only) or where the
// position crossed the switch's point (true).
double worst_edge_s(const Edges& a, const Edges& b, bool crossing) {
  double worst = 0.0;
  for (int i = 0; i < kSensors; ++i) {
    const auto s = static_cast<std::size_t>(i);
    const auto& ea = crossing ? a.crossings[s] : a.leading[s];
    const auto& eb = crossing ? b.crossings[s] : b.leading[s];
    INFO("sensor " << i);
    REQUIRE(ea.size() == eb.size());
    for (std::size_t e = 0; e < ea.size(); ++e) worst = std::max(worst, std::abs(ea[e] - eb[e]));
  }
  return worst;
}

TEST_CASE("the fast plant follows the fully integrated plant and a fine-step reference through a whole cycle",
          "[machine][accuracy]") {
  constexpr double kFast = 2.5e-4, kFine = 1e-5;  // the sim backend's default sub-step
  constexpr int kFinePerFast = 25, kFastPerScan = 4;
  // fast: as the simulation runs (0.25 ms, shortcuts); plain: 0.25 ms, every sub-step
  // integrated (the model before the shortcuts); fine: 0.01 ms, every sub-step integrated.
  Machine fast(params(true), 72, 1, 7), plain(params(false), 72, 1, 7), fine(params(false), 72, 1, 7);
  const Cycle cycle(210.0);  // the 72-cell spread's full travel: 5 x (85 - 43) mm
  Edges fast_edges, plain_edges, fine_edges;
  fast_edges.start(fast);
  plain_edges.start(plain);
  fine_edges.start(fine);
  Worst vs_plain, vs_fine, plain_vs_fine;
  int quiet_steps = 0, scan_reads = 0, scan_reads_differ = 0;
  const int n = static_cast<int>(std::lround(cycle.end_s / kFast));
  for (int k = 1; k <= n; ++k) {
    const double t = k * kFast;
    const MachineCommands c = cycle.at(t, kFast, fast);
    // As the sim backend does: a scan whose sub-steps change nothing runs as a batch.
    if (fast.quiescent(c)) {
      fast.idle(kFast, 1);
      ++quiet_steps;
    } else {
      fast.step(kFast, c);
    }
    plain.step(kFast, c);
    fast_edges.see(t, fast);
    plain_edges.see(t, plain);
    for (int j = 1; j <= kFinePerFast; ++j) {
      const double tf = (k - 1) * kFast + j * kFine;
      fine.step(kFine, cycle.at(tf, kFine, fine));
      fine_edges.see(tf, fine);
    }
    if (k % kFastPerScan == 0) {  // a scan boundary (1 ms)
      ++scan_reads;
      if (signals(fast.state().sensors) != signals(fine.state().sensors)) ++scan_reads_differ;
    }
    vs_plain.see(fast.state(), plain.state());
    vs_fine.see(fast.state(), fine.state());
    plain_vs_fine.see(plain.state(), fine.state());
  }
  auto line = [](const Worst& w) {
    return "horizontal " + std::to_string(w.mm[0]) + ", vertical " + std::to_string(w.mm[1]) + ", spread " +
           std::to_string(w.mm[2]) + ", rod " + std::to_string(w.mm[3]) + " mm";
  };
  INFO("fast - plain: " << line(vs_plain));
  INFO("fast - fine: " << line(vs_fine));
  INFO("plain - fine: " << line(plain_vs_fine));
  INFO("edges, fast - fine: " << worst_edge_s(fast_edges, fine_edges, true) * 1e3 << " ms where the position crossed");
  // What the shortcuts cost: within 0.01 mm of the same model integrated at every sub-step,
  // every switch edge in the same sub-step.
  for (double mm : vs_plain.mm) CHECK(mm <= 0.01);
  CHECK(worst_edge_s(fast_edges, plain_edges, false) <= kFast + 1e-9);
  // The bar against 0.01 ms sub-steps: every axis within 0.01 mm over the whole cycle
  // and every switch edge within 0.1 ms. Measured (this test's messages): horizontal 0.0071,
  // vertical 0.0049, spread 0.0049, rod 0.0000 mm, edges 0.015 ms where the position crossed
  // (at 0.1 ms sub-steps: 0.0040 / 0.0020 / 0.0018 / 0 mm and 0.005 ms; at 0.35 ms the
  // vertical axis is off by 0.0101 mm, hence the sim backend's 0.6 of the stability limit).
  // Before (a plain kick-drift step fed the end-of-sub-step count, the rod's lag stepped
  // explicitly) it was 0.105 / 0.079 / 0.072 / 0.045 mm and 0.18 ms at 0.1 ms.
  for (double mm : vs_fine.mm) CHECK(mm <= 0.01);
  CHECK(worst_edge_s(fast_edges, fine_edges, true) <= 1e-4);
  // What the PLC's inputs read at each scan (every 1 ms): the same in both, but where a
  // contact's bounce toggle falls within the edges' difference of the scan's instant.
  INFO("scan reads that differ: " << scan_reads_differ << " of " << scan_reads);
  CHECK(scan_reads_differ <= scan_reads / 1000);
  // The cycle did its work on all three, and the shortcuts had stretches to take.
  CHECK(fast.state().horizontal.position_mm == Approx(0.0).margin(0.2));
  CHECK(fine.state().vertical.lost_steps == 0);
  CHECK(fast.state().vertical.lost_steps == 0);
  CHECK(quiet_steps > 1000);
  CHECK(fine_edges.all > 20);
}

TEST_CASE("a pulse train's mean count over a sub-step places each edge at its time", "[machine]") {
  CHECK(mean_count_offset(2.2, 2.4) == 0.0);                             // no edge
  CHECK(mean_count_offset(0.4, 1.4) == Approx(-0.1).margin(1e-12));     // up: the edge 10 % in
  CHECK(mean_count_offset(1.4, 0.4) == Approx(0.9).margin(1e-12));      // down: the edge 90 % in
  CHECK(mean_count_offset(0.0, 2.0) == Approx(-1.0).margin(1e-12));     // two edges, at 1/4 and 3/4
  CHECK(mean_count_offset(-0.4, -1.4) == Approx(0.1).margin(1e-12));    // negative counts
  // The counts as the pulse generator rounds them (llround: half away from zero): no edge
  // between 0.5 and 1.4, both count 1.
  CHECK(mean_count_offset(0.5, 1.4) == 0.0);
  CHECK(mean_count_offset(-0.5, -1.4) == 0.0);
  // The means over 1000 sub-steps of x = 0.37 t add up to the staircase's integral,
  // int_0^1000 round(0.37 t) dt = (1 + ... + 369 + 370 / 2) / 0.37.
  double sum = 0.0;
  for (int k = 0; k < 1000; ++k) {
    const double x0 = 0.37 * k, x1 = 0.37 * (k + 1);
    sum += static_cast<double>(std::llround(x1)) + mean_count_offset(x0, x1);
  }
  CHECK(sum == Approx((369.0 * 370.0 / 2.0 + 185.0) / 0.37).epsilon(1e-9));
}
