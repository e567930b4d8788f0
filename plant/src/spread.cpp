#include "plant/spread.hpp"

#include <algorithm>

#include "common/json_reader.hpp"

namespace rowfeed::plant {

SpreadParams::SpreadParams() {
  drive.belt.carriage_mass_kg = 1.0;  // replaced by the claws' effective mass in Spread()
  drive.belt.load_force_n = 20.0;     // TIAN et al. 2023 §2.1: timing-belt module pull <= 20 N
  drive.belt.coulomb_friction_n = 2.0;
}

SpreadParams SpreadParams::from_json(const nlohmann::json& j, const std::string& where) {
  JsonReader r(j, where);
  r.check_keys({"cup_pitch_mm", "claw_mass_kg", "drive"});
  SpreadParams p;
  r.read("cup_pitch_mm", p.cup_pitch_mm, 1.0, 1000.0);
  r.read("claw_mass_kg", p.claw_mass_kg, 1e-3, 100.0);
  if (auto d = r.sub("drive")) {
    if (auto b = d->sub("belt"); b && b->has("carriage_mass_kg"))
      b->fail("carriage_mass_kg", "not settable for the spread (derived from claw_mass_kg and the claw count)");
    p.drive = DriveAxisParams::from_json(d->json(), d->where(), p.drive);
  }
  return p;
}

namespace {
DriveAxisParams spread_drive(const SpreadParams& p, int claws) {
  DriveAxisParams d = p.drive;
  // The chain moves claw i by i/(n-1) of the outer claw's travel: kinetic energy gives an
  // effective mass of m * sum (i/(n-1))^2 at the outer claw.
  double sum = 0.0;
  for (int i = 1; i < claws; ++i) {
    const double f = static_cast<double>(i) / (claws - 1);
    sum += f * f;
  }
  d.belt.carriage_mass_kg = p.claw_mass_kg * std::max(sum, 1.0);
  d.belt.gravity_fraction = 0.0;
  return d;
}
}  // namespace

Spread::Spread(Params p, int claws, double tray_pitch_mm)
    : p_(p),
      claws_(std::max(claws, 2)),
      tray_pitch_mm_(tray_pitch_mm),
      max_travel_mm_((claws_ - 1) * (p.cup_pitch_mm - tray_pitch_mm)),
      drive_(spread_drive(p, claws_), 0.0) {
  // Gathered: the claws touch at the tray pitch; open: every limit bolt at the cup pitch.
  drive_.set_travel(0.0, max_travel_mm_);
  state_.claw_lateral_mm.assign(static_cast<std::size_t>(claws_), 0.0);
  for (int i = 0; i < claws_; ++i) state_.claw_lateral_mm[static_cast<std::size_t>(i)] = i * tray_pitch_mm_;
  state_.pitch_mm = tray_pitch_mm_;
  state_.drive = drive_.state();
}

const SpreadState& Spread::step(double dt_s, const SpreadInputs& in) {
  DriveAxisInputs di;
  di.commanded_microsteps = in.commanded_microsteps;
  di.enabled = in.enabled;
  di.mean_offset_microsteps = in.mean_offset_microsteps;
  if (drive_.resting_for(di)) return state_;
  state_.drive = drive_.step(dt_s, di);
  state_.travel_mm = std::clamp(state_.drive.position_mm, 0.0, max_travel_mm_);
  state_.pitch_mm = tray_pitch_mm_ + state_.travel_mm / (claws_ - 1);
  for (int i = 0; i < claws_; ++i) state_.claw_lateral_mm[static_cast<std::size_t>(i)] = i * state_.pitch_mm;
  return state_;
}

}  // namespace rowfeed::plant
