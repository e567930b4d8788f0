#include "plant/seedling_handling.hpp"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "common/json_reader.hpp"
#include "plant/sin_cos.hpp"

namespace rowfeed::plant {

namespace {
constexpr double kG_mm_s2 = 9810.0;
constexpr double kPi = 3.14159265358979323846;
constexpr int kSampleEvery = 5;  // record the needle path every 5 sub-steps (0.5 ms)
// The carried plugs swing at 5 Hz and their leaves at ~2 Hz (semi-implicit Euler, w dt ~ 0.03):
// stepped every 1 ms of machine sub-steps, with the arm's and claws' accelerations averaged
// over it. What is averaged away (the rotors' 300 Hz ringing) moves a 5 Hz pendulum by
// (5/300)^2 of its amplitude. The step before a release is taken at the release.
constexpr double kSwingStep_s = 1e-3;
}  // namespace

const char* to_string(Fate f) {
  switch (f) {
    case Fate::empty: return "empty";
    case Fate::pending: return "pending";
    case Fate::not_picked: return "not_picked";
    case Fate::broken: return "broken";
    case Fate::missed_cup: return "missed_cup";
    case Fate::success: return "success";
  }
  return "?";
}

DropParams DropParams::from_json(const nlohmann::json& j, const std::string& where) {
  JsonReader r(j, where);
  r.check_keys({"swing_length_mm", "grip_frequency_hz", "damping_ratio", "plug_mass_g", "plug_entry_width_mm",
                      "foliage_span_per_height", "leaf_stiffness_n_per_mm", "release_fraction",
                      "release_scatter_per_mm"});
  DropParams p;
  // Ranges a real plug on the needles can have, with units (a grip frequency of 0 Hz would
  // be a pendulum that never swings back).
  r.read("swing_length_mm", p.swing_length_mm, 1.0, 200.0, "mm");
  r.read("grip_frequency_hz", p.grip_frequency_hz, 0.5, 50.0, "Hz");
  r.read("damping_ratio", p.damping_ratio, 0.0, 2.0);
  r.read("plug_mass_g", p.plug_mass_g, 1.0, 500.0, "g");
  r.read("plug_entry_width_mm", p.plug_entry_width_mm, 5.0, 200.0, "mm");
  r.read("foliage_span_per_height", p.foliage_span_per_height, 0.0, 5.0);
  r.read("leaf_stiffness_n_per_mm", p.leaf_stiffness_n_per_mm, 0.0, 1.0, "N/mm");
  r.read("release_fraction", p.release_fraction, 0.0, 1.0);
  r.read("release_scatter_per_mm", p.release_scatter_per_mm, 0.0, 1.0, "per mm");
  return p;
}

void SeedlingHandling::ensure_tray(Machine& m) {
  Tray& tray = m.tray();
  if (tray.serial() == tray_serial_) return;
  tray_serial_ = tray.serial();
  const TrayLayout& lay = tray.layout();
  if (tray.seedlings().empty())
    tray.set_seedlings(draw_seedlings(lay, population_, run_seed_,
                                      static_cast<std::uint64_t>(tray.serial())));
  tray_base_ = cells_.size();
  for (int r = 0; r < lay.rows; ++r)
    for (int c = 0; c < lay.columns; ++c) {
      CellRecord rec;
      rec.tray = tray.serial();
      rec.row = r;
      rec.column = c;
      rec.fate = tray.seedlings()[static_cast<std::size_t>(tray.index(r, c))].present ? Fate::pending
                                                                                    : Fate::empty;
      if (rec.fate != Fate::empty) ++drawn_;
      cells_.push_back(rec);
    }
  if (claws_.size() != static_cast<std::size_t>(lay.columns)) claws_.assign(lay.columns, Claw{});
}

void SeedlingHandling::observe(Machine& m, double dt_s) {
  t_s_ += dt_s;
  ensure_tray(m);
  const MachineState& st = m.state();
  const double tip_z = st.claw.tip_z_mm;

  switch (phase_) {
    case Phase::idle:
      if (st.rod.rod_mm < 0.5) rod_started_ = false;
      if (!rod_started_ && st.rod.rod_mm >= 0.5) {
        rod_started_ = true;
        clamp_start_depth_mm_ = -tip_z;
      }
      if (tip_z < 0.0 && m.tray().layout().rows > 0) {
        const double x = st.horizontal.position_mm;
        const double first = m.row_x_mm(0), last = m.row_x_mm(m.tray().layout().rows - 1);
        const double pitch = m.tray().layout().row_pitch_mm;
        if (x > first - pitch && x < last + pitch && st.tray.indexed) start_pick(m);
      }
      break;
    case Phase::in_cells:
      if (!rod_started_ && st.rod.rod_mm >= 0.5) {
        rod_started_ = true;
        clamp_start_depth_mm_ = -tip_z;
      }
      max_depth_mm_ = std::max(max_depth_mm_, -tip_z);
      grip_rod_mm_ = std::max(grip_rod_mm_, st.rod.rod_mm);
      if (++sample_skip_ >= kSampleEvery || tip_z >= 0.0) {
        sample_skip_ = 0;
        // Depth as inserted plus the lift since: the tips are at depth - lift (= -tip_z).
        const double lift = std::max(0.0, max_depth_mm_ + tip_z);
        const double depth = lift > 0.0 ? max_depth_mm_ : -tip_z;
        for (auto& c : claws_)
          c.path.push_back({t_s_ - entry_t_s_, depth, st.claw.tip_gap_mm, st.claw.beta_deg, lift});
      }
      if (tip_z >= 0.0) finish_pick(m);
      break;
    case Phase::carrying: {
      swing_due_s_ += dt_s;
      const bool releasing = st.rod.rod_mm < grip_rod_mm_ * (1.0 - drop_.release_fraction);
      if (swing_due_s_ > 0.0 && (swing_due_s_ >= kSwingStep_s * (1.0 - 1e-9) || releasing)) {
        carry(m, swing_due_s_);
        swing_due_s_ = 0.0;
        arm_speed_prev_mm_s_ = st.horizontal.speed_mm_s;
      }
      if (releasing) release(m);
      return;
    }
  }
  arm_speed_prev_mm_s_ = st.horizontal.speed_mm_s;
  swing_due_s_ = 0.0;
}

void SeedlingHandling::start_pick(const Machine& m) {
  const MachineState& st = m.state();
  const TrayLayout& lay = m.tray().layout();
  // The row the needles came down over; off by more than the opening, they hit the tray web.
  int row = static_cast<int>(std::lround((st.horizontal.position_mm - m.row_x_mm(0)) / lay.row_pitch_mm));
  row = std::clamp(row, 0, lay.rows - 1);
  const bool aligned = std::abs(st.horizontal.position_mm - m.row_x_mm(row)) < lay.cell_top_mm / 2 - 2.0;
  pick_row_ = row;
  phase_ = Phase::in_cells;
  entry_t_s_ = t_s_;
  max_depth_mm_ = 0.0;
  grip_rod_mm_ = st.rod.rod_mm;
  sample_skip_ = 0;
  for (std::size_t i = 0; i < claws_.size(); ++i) {
    Claw& c = claws_[i];
    c = Claw{};
    const CellPosition cell = m.cell(row, static_cast<int>(i));
    const bool over = aligned && i < st.claw_lateral_mm.size() &&
                      std::abs(st.claw_lateral_mm[i] - cell.y_mm) < lay.cell_top_mm / 2 - 2.0;
    const std::size_t idx = tray_base_ + static_cast<std::size_t>(row * lay.columns + static_cast<int>(i));
    if (idx < cells_.size()) cells_[idx].decided = true;
    c.cell = idx < cells_.size() && cells_[idx].fate == Fate::pending ? static_cast<int>(idx) : -1;
    if (c.cell >= 0 && !over) {
      // Needles on the tray web: the plug stays in its cell.
      cells_[idx].fate = Fate::not_picked;
      c.cell = -1;
    }
  }
}

void SeedlingHandling::finish_pick(const Machine& m) {
  const TrayLayout& lay = m.tray().layout();
  std::vector<PickConditions> conds;
  std::vector<Seedling> seeds;
  std::vector<std::size_t> who;
  for (std::size_t i = 0; i < claws_.size(); ++i) {
    Claw& c = claws_[i];
    if (c.cell < 0) continue;
    PickConditions pc;
    pc.tray_cells = lay.cells;
    pc.cell_top_mm = lay.cell_top_mm;
    pc.cell_bottom_mm = lay.cell_bottom_mm;
    pc.cell_depth_mm = lay.cell_depth_mm;
    pc.needle_diameter_mm = m.params().claw.needle_diameter_mm;
    pc.path = std::move(c.path);  // c.path is cleared below
    pc.insertion_depth_mm = max_depth_mm_;
    pc.clamp_start_depth_mm = clamp_start_depth_mm_;
    // Mean tip speed from the surface to the deepest point.
    double t_deep = 0.0;
    for (const auto& s : pc.path)
      if (s.tip_depth_mm >= max_depth_mm_ - 1e-9) {
        t_deep = s.t_s;
        break;
      }
    pc.insertion_speed_mm_s = t_deep > 0 ? max_depth_mm_ / t_deep : 0.0;
    conds.push_back(std::move(pc));
    const auto& cell = cells_[static_cast<std::size_t>(c.cell)];
    seeds.push_back(m.tray().seedlings()[static_cast<std::size_t>(m.tray().index(cell.row, cell.column))]);
    who.push_back(i);
  }
  const auto outcomes = model_.pick_row(conds, seeds);
  bool any = false;
  const MachineState& st = m.state();
  for (std::size_t k = 0; k < who.size(); ++k) {
    Claw& c = claws_[who[k]];
    CellRecord& rec = cells_[static_cast<std::size_t>(c.cell)];
    rec.pick = outcomes[k];
    rec.insertion_depth_mm = conds[k].insertion_depth_mm;
    rec.clamp_start_mm = conds[k].clamp_start_depth_mm;
    rec.insertion_speed_mm_s = conds[k].insertion_speed_mm_s;
    if (!outcomes[k].lifted) {
      rec.fate = Fate::not_picked;
      c.cell = -1;
    } else if (outcomes[k].broken) {
      rec.fate = Fate::broken;
      c.cell = -1;
    } else {
      c.carrying = true;
      any = true;
      // Better-rooted plugs sit stiffer on the needles.
      c.omega0 = 2.0 * kPi * drop_.grip_frequency_hz * std::sqrt(std::max(0.05, seeds[k].root_binding));
      c.half_span_mm = 0.5 * drop_.foliage_span_per_height * seeds[k].height_mm;
      c.lateral_prev_mm = who[k] < st.claw_lateral_mm.size() ? st.claw_lateral_mm[who[k]] : 0.0;
    }
    c.path.clear();
    c.path.shrink_to_fit();
  }
  // Leaves interlock where the neighbours' spans overlap at the tray pitch.
  for (std::size_t i = 0; i + 1 < claws_.size(); ++i)
    claws_[i].leaves_linked_right = claws_[i].carrying && claws_[i + 1].carrying &&
                                    claws_[i].half_span_mm + claws_[i + 1].half_span_mm > lay.column_pitch_mm;
  ++rows_decided_;
  phase_ = any ? Phase::carrying : Phase::idle;
}

void SeedlingHandling::carry(const Machine& m, double dt_s) {
  const MachineState& st = m.state();
  const double l_mm = drop_.swing_length_mm;
  const double ax = (st.horizontal.speed_mm_s - arm_speed_prev_mm_s_) / dt_s;
  const double ml = drop_.plug_mass_g * 1e-3 * l_mm * 1e-3;  // kg m
  std::vector<double>& leaf_force_n = leaf_force_n_;
  leaf_force_n.assign(claws_.size(), 0.0);  // sized once per claw count: no allocation here
  // Each swing's sin and cos once a swing step: the leaves use the sin, the swing both.
  std::vector<double>& sin_y = swing_y_sin_;
  sin_y.resize(claws_.size());
  std::vector<double>& cos_y = swing_y_cos_;
  cos_y.resize(claws_.size());
  for (std::size_t i = 0; i < claws_.size(); ++i)
    if (claws_[i].carrying) {
      const detail::SinCos sy = detail::sin_cos(claws_[i].theta_y);
      sin_y[i] = sy.sin;
      cos_y[i] = sy.cos;
    }
  for (std::size_t i = 0; i + 1 < claws_.size(); ++i) {
    Claw& a = claws_[i];
    Claw& b = claws_[i + 1];
    if (!a.leaves_linked_right) continue;
    const double ya = st.claw_lateral_mm[i] + l_mm * sin_y[i];
    const double yb = st.claw_lateral_mm[i + 1] + l_mm * sin_y[i + 1];
    const double sep = yb - ya;
    if (sep > a.half_span_mm + b.half_span_mm) {
      a.leaves_linked_right = false;  // pulled apart: the leaves let go
      continue;
    }
    const double f = drop_.leaf_stiffness_n_per_mm * std::max(0.0, sep - m.tray().layout().column_pitch_mm);
    leaf_force_n[i] += f;
    leaf_force_n[i + 1] -= f;
  }
  for (std::size_t i = 0; i < claws_.size(); ++i) {
    Claw& c = claws_[i];
    if (!c.carrying) continue;
    const double y = st.claw_lateral_mm[i];
    const double vy = (y - c.lateral_prev_mm) / dt_s;
    const double ay = (vy - c.lateral_speed_prev_mm_s) / dt_s;
    c.lateral_prev_mm = y;
    c.lateral_speed_prev_mm_s = vy;
    const double w2 = c.omega0 * c.omega0, zw = 2.0 * drop_.damping_ratio * c.omega0;
    // Semi-implicit Euler: stable and accurate for w0 dt << 1 (w0 ~ 33 rad/s, dt = kSwingStep_s).
    const detail::SinCos sx = detail::sin_cos(c.theta_x);
    c.omega_x += dt_s * (-w2 * sx.sin - zw * c.omega_x - ax / l_mm * sx.cos);
    c.theta_x += dt_s * c.omega_x;
    c.omega_y += dt_s * (-w2 * sin_y[i] - zw * c.omega_y - ay / l_mm * cos_y[i] + leaf_force_n[i] / ml);
    c.theta_y += dt_s * c.omega_y;
  }
}

void SeedlingHandling::release(const Machine& m) {
  const MachineState& st = m.state();
  const double l_mm = drop_.swing_length_mm;
  const auto& cups = m.params().cups;
  const double clearance = 0.5 * (cups.mouth_diameter_mm - drop_.plug_entry_width_mm);
  for (std::size_t i = 0; i < claws_.size(); ++i) {
    Claw& c = claws_[i];
    if (!c.carrying) continue;
    CellRecord& rec = cells_[static_cast<std::size_t>(c.cell)];
    const Seedling& s = m.tray().serial() == rec.tray
                            ? m.tray().seedlings()[static_cast<std::size_t>(m.tray().index(rec.row, rec.column))]
                            : Seedling{};
    const double x = st.horizontal.position_mm + l_mm * std::sin(c.theta_x) + s.offset_x_mm;
    const double y = st.claw_lateral_mm[i] + l_mm * std::sin(c.theta_y) + s.offset_y_mm - m.cup_lateral_mm(static_cast<int>(i));
    const double vx = st.horizontal.speed_mm_s + l_mm * c.omega_x * std::cos(c.theta_x);
    const double vy = c.lateral_speed_prev_mm_s + l_mm * c.omega_y * std::cos(c.theta_y);
    // The plug's floor: below the tips by what the needles left under them.
    const double bottom_z = st.claw.tip_z_mm - std::max(0.0, m.tray().layout().cell_depth_mm - max_depth_mm_);
    const double fall_mm = std::max(0.0, bottom_z - cups.mouth_z_mm);
    // A particle plug model hands over how the plug left the needles: its downward speed,
    // and how long after the opening it came off (it rides with the claw until then).
    const double v0 = rec.pick.release_speed_mm_s;
    const double t_fall = v0 == 0.0 ? std::sqrt(2.0 * fall_mm / kG_mm_s2)
                                    : (std::sqrt(v0 * v0 + 2.0 * kG_mm_s2 * fall_mm) - v0) / kG_mm_s2;
    // While it rides on, the plug goes where the arm goes (its swing is kept as it is now).
    const double t_ride = rec.pick.release_delay_s;
    Random scatter(s.seed ^ 0x5CA77E5ull);
    const double sd = drop_.release_scatter_per_mm * fall_mm;
    const double ex = x + st.horizontal.speed_mm_s * t_ride + vx * t_fall + sd * scatter.normal();
    const double ey = y + c.lateral_speed_prev_mm_s * t_ride + vy * t_fall + sd * scatter.normal();
    rec.landing_error_mm = std::sqrt(ex * ex + ey * ey);
    rec.swing_deg = std::max(std::abs(c.theta_x), std::abs(c.theta_y)) * 180.0 / kPi;
    const bool tangled = c.leaves_linked_right || (i > 0 && claws_[i - 1].leaves_linked_right);
    const bool tilted = rec.swing_deg > 35.0;  // a plug this tilted catches the cup rim
    const bool stuck = rec.pick.stuck_on_needles;  // carried on past the cup
    rec.fate = (rec.landing_error_mm > clearance || tangled || tilted || stuck) ? Fate::missed_cup
                                                                               : Fate::success;
    c.carrying = false;
    c.cell = -1;
  }
  phase_ = Phase::idle;
  rod_started_ = st.rod.rod_mm >= 0.5;
}

Score SeedlingHandling::score() const {
  Score s;
  for (const auto& c : cells_) {
    if (!c.decided || c.fate == Fate::pending) continue;
    ++s.cells;
    if (c.fate == Fate::empty) continue;
    ++s.seedlings;
    switch (c.fate) {
      case Fate::not_picked: ++s.not_picked; break;
      case Fate::broken: ++s.broken; break;
      case Fate::missed_cup: ++s.missed_cup; break;
      case Fate::success: ++s.success; break;
      default: break;
    }
  }
  return s;
}

SeedlingPlaces SeedlingHandling::places() const {
  SeedlingPlaces p;
  p.drawn = drawn_;
  for (const auto& c : cells_) {
    switch (c.fate) {
      case Fate::empty: break;
      case Fate::pending: ++p.in_cells; break;
      case Fate::success: ++p.in_cups; break;
      default: ++p.failed; break;
    }
  }
  for (const auto& c : claws_)
    if (c.carrying && c.cell >= 0) {
      --p.in_cells;
      ++p.on_needles;
    }
  return p;
}

std::string SeedlingHandling::conservation_error() const {
  auto where = [this](std::size_t i) {
    const CellRecord& c = cells_[i];
    return "tray " + std::to_string(c.tray) + " row " + std::to_string(c.row) + " column " + std::to_string(c.column);
  };
  std::vector<char> carried(cells_.size(), 0);
  for (std::size_t k = 0; k < claws_.size(); ++k) {
    const Claw& c = claws_[k];
    if (!c.carrying) continue;
    if (c.cell < 0 || static_cast<std::size_t>(c.cell) >= cells_.size())
      return "claw " + std::to_string(k) + " carries a seedling of no cell";
    const auto i = static_cast<std::size_t>(c.cell);
    if (phase_ != Phase::carrying) return "claw " + std::to_string(k) + " carries " + where(i) + " outside a carry";
    if (cells_[i].fate != Fate::pending)
      return where(i) + " is on claw " + std::to_string(k) + "'s needles and also " + to_string(cells_[i].fate);
    if (carried[i]++) return where(i) + " is on two claws";
  }
  int present = 0;
  for (std::size_t i = 0; i < cells_.size(); ++i) {
    const CellRecord& c = cells_[i];
    if (c.fate != Fate::empty) ++present;
    // A decided cell still pending is under the needles of the row being picked, or on them.
    if (c.fate == Fate::pending && c.decided && !carried[i] &&
        !(phase_ == Phase::in_cells && c.row == pick_row_ && i >= tray_base_))
      return where(i) + " was picked but is in no place (not in its cell, not on the needles, no fate)";
    if (c.fate != Fate::pending && c.fate != Fate::empty && !c.decided) return where(i) + " has a fate but was never picked";
  }
  if (present != drawn_)
    return std::to_string(drawn_) + " seedlings were drawn but " + std::to_string(present) + " are accounted for";
  return {};
}

}  // namespace rowfeed::plant
