#include "plant/switch.hpp"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "common/json_reader.hpp"

namespace rowfeed::plant {

std::uint64_t SplitMix64::next() {
  std::uint64_t z = (s_ += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

double SplitMix64::uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }

SwitchParams SwitchParams::from_json(const nlohmann::json& j, const std::string& where) {
  return from_json(j, where, SwitchParams{});
}

SwitchParams SwitchParams::from_json(const nlohmann::json& j, const std::string& where, const SwitchParams& base) {
  JsonReader r(j, where);
  r.check_keys({"actuation_mm", "closes", "hysteresis_mm", "normally_closed",
                                "bounce_toggles", "bounce_time_s"});
  SwitchParams p = base;
  r.read("actuation_mm", p.actuation_mm);
  r.read("closes", p.closes, {{"at_or_below", Closes::at_or_below}, {"at_or_above", Closes::at_or_above}});
  r.read("hysteresis_mm", p.hysteresis_mm, 0.0, 1000.0);
  r.read("normally_closed", p.normally_closed);
  r.read("bounce_toggles", p.bounce_toggles, 0, Switch::kMaxToggles);
  r.read("bounce_time_s", p.bounce_time_s, 0.0, 1.0);
  return p;
}

Switch::Switch(Params p, std::uint64_t seed) : p_(p), rng_(seed) {
  p_.bounce_toggles = std::clamp(p_.bounce_toggles, 0, kMaxToggles);
}

bool Switch::electrical(bool made) const {
  return p_.normally_closed ? !made : made;
}

void Switch::reset(double t_s, double position_mm) {
  t_s_ = t_s;
  actuated_ = p_.closes == Params::Closes::at_or_below ? position_mm <= p_.actuation_mm
                                                       : position_mm >= p_.actuation_mm;
  toggles_left_ = 0;
  last_position_mm_ = position_mm;
  contact_ = electrical(actuated_);
  signal_ = contact_;
  if (fault_.active(t_s)) update(t_s, position_mm);
}

void Switch::start_bounce(double t_s) {
  const int n = p_.bounce_toggles;
  for (int i = 0; i < n; ++i) toggle_at_s_[static_cast<std::size_t>(i)] = t_s + rng_.uniform() * p_.bounce_time_s;
  std::sort(toggle_at_s_.begin(), toggle_at_s_.begin() + n);
  toggles_left_ = n;
  next_toggle_ = 0;
}

bool Switch::update(double t_s, double position_mm) {
  const double t0 = t_s_, x0 = last_position_mm_;
  t_s_ = t_s;
  last_position_mm_ = position_mm;
  bool was = actuated_;
  double at_mm = p_.actuation_mm;  // the point whose crossing changes the state
  if (p_.closes == Params::Closes::at_or_below) {
    if (!actuated_ && position_mm <= p_.actuation_mm) actuated_ = true;
    else if (actuated_ && position_mm > (at_mm = p_.actuation_mm + p_.hysteresis_mm)) actuated_ = false;
  } else {
    if (!actuated_ && position_mm >= p_.actuation_mm) actuated_ = true;
    else if (actuated_ && position_mm < (at_mm = p_.actuation_mm - p_.hysteresis_mm)) actuated_ = false;
  }
  // The contact makes (or breaks) at the change, then chatters n times; when the burst is
  // over it always rests in the mechanical state. The change is placed where the position
  // crossed the point, interpolated between the last two updates, not at the update.
  bool made = p_.normally_closed ? !contact_ : contact_;
  if (actuated_ != was) {
    made = actuated_;
    double te = t_s;
    if (position_mm != x0 && std::isfinite(x0) && t_s > t0)
      te = std::clamp(t0 + (at_mm - x0) / (position_mm - x0) * (t_s - t0), t0, t_s);
    edge_s_ = te;
    start_bounce(te);
  }
  while (toggles_left_ > 0 && toggle_at_s_[static_cast<std::size_t>(next_toggle_)] <= t_s) {
    made = !made;
    ++next_toggle_;
    if (--toggles_left_ == 0) made = actuated_;
  }
  if (toggles_left_ == 0) made = actuated_;
  contact_ = electrical(made);

  if (fault_.active(t_s)) {
    switch (fault_.kind) {
      case FaultKind::stuck_on: signal_ = true; break;
      case FaultKind::stuck_off: signal_ = false; break;
      case FaultKind::broken_wire: signal_ = false; break;  // 0 V whatever the wiring
      default: signal_ = contact_; break;
    }
  } else {
    signal_ = contact_;
  }
  return signal_;
}

}  // namespace rowfeed::plant
