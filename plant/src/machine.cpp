#include "plant/machine.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <string_view>

#include "common/json_reader.hpp"
#include "plant/sin_cos.hpp"

namespace rowfeed::plant {

namespace {

using Closes = SwitchParams::Closes;

SwitchParams limit(double at_mm, Closes closes, double hysteresis_mm, int toggles) {
  SwitchParams s;
  s.actuation_mm = at_mm;
  s.closes = closes;
  s.hysteresis_mm = hysteresis_mm;
  s.bounce_toggles = toggles;
  return s;
}

std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t stream) {
  SplitMix64 g(seed ^ (0xA0761D6478BD642FULL * (stream + 1)));
  return g.next();
}

struct Target {
  std::string_view name;
  std::array<FaultKind, 3> kinds;
};
constexpr FaultKind N = FaultKind::none;
constexpr std::array<Target, 16> kTargets{{
    {"h_home", {FaultKind::stuck_on, FaultKind::stuck_off, FaultKind::broken_wire}},
    {"h_end", {FaultKind::stuck_on, FaultKind::stuck_off, FaultKind::broken_wire}},
    {"v_home", {FaultKind::stuck_on, FaultKind::stuck_off, FaultKind::broken_wire}},
    {"v_low", {FaultKind::stuck_on, FaultKind::stuck_off, FaultKind::broken_wire}},
    {"rod_retracted", {FaultKind::stuck_on, FaultKind::stuck_off, FaultKind::broken_wire}},
    {"rod_extended", {FaultKind::stuck_on, FaultKind::stuck_off, FaultKind::broken_wire}},
    {"spread_gathered", {FaultKind::stuck_on, FaultKind::stuck_off, FaultKind::broken_wire}},
    {"spread_open", {FaultKind::stuck_on, FaultKind::stuck_off, FaultKind::broken_wire}},
    {"tray_present", {FaultKind::stuck_on, FaultKind::stuck_off, FaultKind::broken_wire}},
    {"tray_indexed", {FaultKind::stuck_on, FaultKind::stuck_off, FaultKind::broken_wire}},
    {"rod_pot", {FaultKind::broken_wire, N, N}},
    {"horizontal", {FaultKind::jammed, FaultKind::slow, N}},
    {"vertical", {FaultKind::jammed, FaultKind::slow, N}},
    {"spread", {FaultKind::jammed, FaultKind::slow, N}},
    {"rod", {FaultKind::jammed, FaultKind::slow, N}},
    {"tray_changer", {FaultKind::jammed, FaultKind::slow, N}},
}};

}  // namespace

namespace {
// std::llround's value (ties away from zero) as a double, without the libm call.
double round_half_away(double x) {
  const double r = detail::nearest_whole(x);  // ties to even; |x - r| is exact
  return std::fabs(x - r) == 0.5 ? x + std::copysign(0.5, x) : r;
}
}  // namespace

double mean_count_offset(double x0_pulses, double x1_pulses) {
  const double c0 = round_half_away(x0_pulses);
  const double c1 = round_half_away(x1_pulses);
  if (c0 == c1) return 0.0;
  // n edges at c0 + s (j - 1/2), j = 1..n; before edge j the count is short of c1 by s (n - j + 1):
  // the mean's shortfall is s times the time before each edge, summed, over the interval.
  const double s = c1 > c0 ? 1.0 : -1.0;
  const double n = std::abs(c1 - c0);
  const double before = (n * (c0 - x0_pulses) + s * 0.5 * n * n) / (x1_pulses - x0_pulses);
  return -s * std::clamp(before, 0.0, n);
}

MachineParams::MachineParams() {
  // Horizontal drive unit: the timing-belt module whose pull was measured (TIAN et al. 2023 §2.1).
  horizontal.belt.carriage_mass_kg = 6.0;  // arm + vertical unit + claws (assumption)
  // A 24/min cycle moves this 6 kg at ~1 g: a NEMA 34 class motor, 3 N m (assumption).
  horizontal.motor.holding_torque_n_m = 3.0;
  horizontal.belt.load_force_n = 20.0;     // TIAN et al. 2023 §2.1: measured pull <= 20 N
  horizontal.belt.min_mm = -5.0;           // overtravel behind A
  horizontal.belt.max_mm = 710.0;          // last row of any tray is at <= 656.25 mm
  // Vertical drive unit: lifts the arm; + = down, so gravity pulls +.
  vertical.belt.carriage_mass_kg = 3.0;    // arm + claws + push rod (assumption)
  vertical.motor.holding_torque_n_m = 3.0; // lifts 3 kg at ~1 g against gravity (assumption)
  vertical.belt.load_force_n = 0.0;
  vertical.belt.coulomb_friction_n = 3.0;
  vertical.belt.gravity_fraction = 1.0;
  vertical.belt.brake_when_disabled = true;  // a vertical belt axis needs one (assumption)
  vertical.belt.min_mm = -5.0;
  vertical.belt.max_mm = 120.0;
  // Switches (positions in each one's own coordinate; see the header).
  h_home = limit(0.5, Closes::at_or_below, 0.5, 4);
  h_end = limit(700.0, Closes::at_or_above, 0.5, 4);
  v_home = limit(0.5, Closes::at_or_below, 0.5, 4);
  v_low = limit(110.0, Closes::at_or_above, 0.5, 4);
  rod_retracted = limit(0.5, Closes::at_or_below, 0.3, 2);
  rod_extended = limit(49.5, Closes::at_or_above, 0.3, 2);
  spread_gathered = limit(1.0, Closes::at_or_below, 0.5, 4);
  spread_open = limit(1.0, Closes::at_or_above, 0.5, 4);  // measured back from full travel
  tray_present = limit(0.0, Closes::at_or_below, 5.0, 0);  // proximity sensor: no bounce
  tray_indexed = limit(1.0, Closes::at_or_below, 1.0, 4);
}

MachineParams Machine::params_from_json(const nlohmann::json& j, const std::string& where) {
  JsonReader r(j, where);
  r.check_keys({"horizontal", "vertical", "spread", "rod", "claw", "tray_changer", "cups",
                                "first_row_x_mm", "raised_tip_height_mm", "pot_noise_mm", "sensors"});
  MachineParams p;
  if (auto s = r.sub("horizontal")) p.horizontal = DriveAxisParams::from_json(s->json(), s->where(), p.horizontal);
  if (auto s = r.sub("vertical")) p.vertical = DriveAxisParams::from_json(s->json(), s->where(), p.vertical);
  if (auto s = r.sub("spread")) p.spread = SpreadParams::from_json(s->json(), s->where());
  if (auto s = r.sub("rod")) p.rod = PushRodParams::from_json(s->json(), s->where());
  if (auto s = r.sub("claw")) p.claw = ClawDesign::from_json(s->json(), s->where());
  if (auto s = r.sub("tray_changer")) p.tray_changer = TrayChangerParams::from_json(s->json(), s->where());
  if (auto s = r.sub("cups")) p.cups = CupParams::from_json(s->json(), s->where());
  r.read("first_row_x_mm", p.first_row_x_mm, 0.0, 5000.0);
  r.read("raised_tip_height_mm", p.raised_tip_height_mm, 0.0, 1000.0);
  r.read("pot_noise_mm", p.pot_noise_mm, 0.0, 10.0);
  if (auto s = r.sub("sensors")) {
    s->check_keys({"h_home", "h_end", "v_home", "v_low", "rod_retracted", "rod_extended",
                                "spread_gathered", "spread_open", "tray_present", "tray_indexed"});
    auto one = [&](std::string_view name, SwitchParams& out) {
      if (auto e = s->sub(name)) out = SwitchParams::from_json(e->json(), e->where(), out);
    };
    one("h_home", p.h_home);
    one("h_end", p.h_end);
    one("v_home", p.v_home);
    one("v_low", p.v_low);
    one("rod_retracted", p.rod_retracted);
    one("rod_extended", p.rod_extended);
    one("spread_gathered", p.spread_gathered);
    one("spread_open", p.spread_open);
    one("tray_present", p.tray_present);
    one("tray_indexed", p.tray_indexed);
  }
  return p;
}

Machine::Machine(Params p, int tray_cells, int trays_in_magazine, std::uint64_t seed)
    : p_(std::move(p)),
      layout_(tray_layout(tray_cells)),
      horizontal_(p_.horizontal, 0.0),
      vertical_(p_.vertical, 0.0),
      spread_(p_.spread, layout_.columns, layout_.column_pitch_mm),
      rod_(p_.rod, 0.0),
      changer_(p_.tray_changer, layout_, trays_in_magazine),
      h_home_(p_.h_home, derive_seed(seed, 0)),
      h_end_(p_.h_end, derive_seed(seed, 1)),
      v_home_(p_.v_home, derive_seed(seed, 2)),
      v_low_(p_.v_low, derive_seed(seed, 3)),
      rod_retracted_(p_.rod_retracted, derive_seed(seed, 4)),
      rod_extended_(p_.rod_extended, derive_seed(seed, 5)),
      spread_gathered_(p_.spread_gathered, derive_seed(seed, 6)),
      spread_open_(p_.spread_open, derive_seed(seed, 7)),
      tray_present_(p_.tray_present, derive_seed(seed, 8)),
      tray_indexed_(p_.tray_indexed, derive_seed(seed, 9)),
      noise_(derive_seed(seed, 10)) {
  spread_open_.set_actuation_mm(spread_.max_travel_mm() - p_.spread_open.actuation_mm);
  plate_z_raised_mm_ = p_.raised_tip_height_mm + needle_pose(p_.claw, 0.0).tip_below_plate_mm;
  state_.t_s = 0.0;
  state_.horizontal = horizontal_.state();
  state_.vertical = vertical_.state();
  state_.spread = spread_.state().drive;
  state_.rod = rod_.state();
  state_.claw_lateral_mm = spread_.state().claw_lateral_mm;
  state_.tray = changer_.state();
  update_claw_pose();
  h_home_.reset(0.0, state_.horizontal.position_mm);
  h_end_.reset(0.0, state_.horizontal.position_mm);
  v_home_.reset(0.0, state_.vertical.position_mm);
  v_low_.reset(0.0, state_.vertical.position_mm);
  rod_retracted_.reset(0.0, state_.rod.rod_mm);
  rod_extended_.reset(0.0, state_.rod.rod_mm);
  spread_gathered_.reset(0.0, spread_.state().travel_mm);
  spread_open_.reset(0.0, spread_.state().travel_mm);
  tray_present_.reset(0.0, state_.tray.present_gap_mm);
  tray_indexed_.reset(0.0, state_.tray.stop_gap_mm);
  horizontal_.set_rest_shortcut(p_.rest_shortcut);
  vertical_.set_rest_shortcut(p_.rest_shortcut);
  spread_.drive().set_rest_shortcut(p_.rest_shortcut);
  step(0.0, MachineCommands{});
}

bool Machine::quiescent(const MachineCommands& cmd) const {
  if (!p_.rest_shortcut || p_.pot_noise_mm > 0.0 || pot_fault_.kind != FaultKind::none) return false;
  if (!horizontal_.resting_for({cmd.horizontal_steps, cmd.drives_enabled, 0.0, cmd.horizontal_offset_steps}) ||
      !vertical_.resting_for({cmd.vertical_steps, cmd.drives_enabled, 0.0, cmd.vertical_offset_steps}) ||
      !spread_.drive().resting_for({cmd.spread_steps, cmd.drives_enabled, 0.0, cmd.spread_offset_steps}))
    return false;
  PushRodInputs ri;
  ri.extend = cmd.rod_extend;
  ri.retract = cmd.rod_retract;
  if (!rod_.still(ri) || !changer_.still(cmd.tray_advance)) return false;
  for (const Switch* s : {&h_home_, &h_end_, &v_home_, &v_low_, &rod_retracted_, &rod_extended_, &spread_gathered_,
                          &spread_open_, &tray_present_, &tray_indexed_})
    if (!s->settled()) return false;
  return true;
}

double Machine::stable_substep_s() const {
  return std::min({horizontal_.params().stable_substep_s(), vertical_.params().stable_substep_s(),
                   spread_.drive().params().stable_substep_s()});
}

void Machine::idle(double dt_s, int n) {
  for (int i = 0; i < n; ++i) state_.t_s += dt_s;
  // The switches are told the positions held until now, so that an edge after the batch is
  // interpolated from here, not from the batch's start.
  step_switches(state_.t_s);
}

void Machine::step_switches(double t) {
  Sensors& s = state_.sensors;
  const double travel = spread_.state().travel_mm;
  s.h_home = h_home_.step(t, state_.horizontal.position_mm);
  s.h_end = h_end_.step(t, state_.horizontal.position_mm);
  s.v_home = v_home_.step(t, state_.vertical.position_mm);
  s.v_low = v_low_.step(t, state_.vertical.position_mm);
  s.rod_retracted = rod_retracted_.step(t, state_.rod.rod_mm);
  s.rod_extended = rod_extended_.step(t, state_.rod.rod_mm);
  s.spread_gathered = spread_gathered_.step(t, travel);
  s.spread_open = spread_open_.step(t, travel);
  s.tray_present = tray_present_.step(t, state_.tray.present_gap_mm);
  s.tray_indexed = tray_indexed_.step(t, state_.tray.stop_gap_mm);
}

void Machine::update_claw_pose() {
  if (state_.rod.rod_mm != pose_rod_mm_) {
    pose_ = needle_pose(p_.claw, state_.rod.rod_mm);
    pose_rod_mm_ = state_.rod.rod_mm;
  }
  const NeedlePose& n = pose_;
  state_.claw.tip_gap_mm = n.tip_gap_mm;
  state_.claw.beta_deg = n.beta_deg;
  state_.claw.tip_below_plate_mm = n.tip_below_plate_mm;
  state_.claw.tip_z_mm = plate_z_raised_mm_ - state_.vertical.position_mm - n.tip_below_plate_mm;
}

const MachineState& Machine::step(double dt_s, const MachineCommands& cmd) {
  const double t = state_.t_s + dt_s;
  horizontal_.set_time(t);
  vertical_.set_time(t);
  spread_.drive().set_time(t);
  rod_.set_time(t);
  changer_.set_time(t);

  if (dt_s > 0.0) {
    // An axis at rest returns its state unchanged: nothing to copy.
    const DriveAxisInputs h{cmd.horizontal_steps, cmd.drives_enabled, 0.0, cmd.horizontal_offset_steps};
    if (!horizontal_.resting_for(h)) state_.horizontal = horizontal_.step(dt_s, h);
    const DriveAxisInputs v{cmd.vertical_steps, cmd.drives_enabled, 0.0, cmd.vertical_offset_steps};
    if (!vertical_.resting_for(v)) state_.vertical = vertical_.step(dt_s, v);
    if (!spread_.drive().resting_for({cmd.spread_steps, cmd.drives_enabled, 0.0, cmd.spread_offset_steps})) {
      const SpreadState& sp = spread_.step(dt_s, {cmd.spread_steps, cmd.drives_enabled, cmd.spread_offset_steps});
      state_.spread = sp.drive;
      std::copy(sp.claw_lateral_mm.begin(), sp.claw_lateral_mm.end(), state_.claw_lateral_mm.begin());
    }
    PushRodInputs ri;
    ri.extend = cmd.rod_extend;
    ri.retract = cmd.rod_retract;
    if (!rod_.still(ri)) state_.rod = rod_.step(dt_s, ri);
    if (!changer_.still(cmd.tray_advance)) state_.tray = changer_.step(dt_s, cmd.tray_advance);
  }
  state_.t_s = t;
  update_claw_pose();

  step_switches(t);
  Sensors& s = state_.sensors;
  double pot = state_.rod.rod_mm;
  if (p_.pot_noise_mm > 0.0) pot += (2.0 * noise_.uniform() - 1.0) * p_.pot_noise_mm;
  s.rod_pot_mm = pot_fault_.active(t) ? 0.0 : pot;
  return state_;
}

void Machine::inject(const FaultSpec& f) {
  const std::string where = "fault '" + f.target + ":" + std::string(to_string(f.kind)) + "'";
  const Target* target = nullptr;
  for (const auto& t : kTargets)
    if (t.name == f.target) target = &t;
  if (!target) {
    std::string names;
    for (const auto& t : kTargets) names += (names.empty() ? "" : ", ") + std::string(t.name);
    throw rowfeed::ConfigError(where + ": unknown target '" + f.target + "' (expected one of: " + names + ")");
  }
  if (f.kind == FaultKind::none || std::find(target->kinds.begin(), target->kinds.end(), f.kind) == target->kinds.end()) {
    std::string kinds;
    for (auto k : target->kinds)
      if (k != FaultKind::none) kinds += (kinds.empty() ? "" : ", ") + std::string(to_string(k));
    throw rowfeed::ConfigError(where + ": target '" + f.target + "' takes " + kinds);
  }
  const ActiveFault a{f.kind, f.at_s};
  const std::string& n = f.target;
  if (n == "h_home") h_home_.set_fault(a);
  else if (n == "h_end") h_end_.set_fault(a);
  else if (n == "v_home") v_home_.set_fault(a);
  else if (n == "v_low") v_low_.set_fault(a);
  else if (n == "rod_retracted") rod_retracted_.set_fault(a);
  else if (n == "rod_extended") rod_extended_.set_fault(a);
  else if (n == "spread_gathered") spread_gathered_.set_fault(a);
  else if (n == "spread_open") spread_open_.set_fault(a);
  else if (n == "tray_present") tray_present_.set_fault(a);
  else if (n == "tray_indexed") tray_indexed_.set_fault(a);
  else if (n == "rod_pot") pot_fault_ = a;
  else if (n == "horizontal") horizontal_.set_fault(a);
  else if (n == "vertical") vertical_.set_fault(a);
  else if (n == "spread") spread_.drive().set_fault(a);
  else if (n == "rod") rod_.set_fault(a);
  else if (n == "tray_changer") changer_.set_fault(a);
}

std::vector<std::pair<std::string, std::string>> Machine::list_faults() {
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& t : kTargets)
    for (auto k : t.kinds)
      if (k != FaultKind::none) out.emplace_back(std::string(t.name), std::string(to_string(k)));
  return out;
}

CellPosition Machine::cell(int row, int column) const {
  return changer_.current().cell(row, column, p_.first_row_x_mm, changer_.state().offset_mm);
}

}  // namespace rowfeed::plant
