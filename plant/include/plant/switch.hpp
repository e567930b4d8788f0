#pragma once
/// \file Limit switches and proximity sensors: an actuation point on a position, a direction,
/// hysteresis, deterministic contact bounce, NO/NC wiring and sensor faults.
#include <array>
#include <cstdint>
#include <limits>
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "plant/fault.hpp"

namespace rowfeed::plant {

/// splitmix64: the plant's only random source, seeded explicitly.
class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) : s_(seed) {}
  std::uint64_t next();
  /// Uniform in [0, 1), 53 bits.
  double uniform();
 private:
  std::uint64_t s_;
};

struct SwitchParams {
  enum class Closes { at_or_below, at_or_above };
  double actuation_mm = 0.0;    ///< position where the contact makes
  Closes closes = Closes::at_or_below;
  double hysteresis_mm = 0.5;   ///< releases this far back from the actuation point
  bool normally_closed = false; ///< NC wiring: the PLC input reads true while NOT actuated
  int bounce_toggles = 4;       ///< chatter toggles after each change; the contact then rests in the new state
  double bounce_time_s = 0.002; ///< the burst spans up to this time
  static SwitchParams from_json(const nlohmann::json& j, const std::string& where);
  /// Same, with the keys absent from j taken from base.
  static SwitchParams from_json(const nlohmann::json& j, const std::string& where, const SwitchParams& base);
};

class Switch {
 public:
  using Params = SwitchParams;
  static constexpr int kMaxToggles = 16;
  Switch(Params p, std::uint64_t seed);
  /// Update with the actuating position at simulated time t_s; returns signal().
  bool step(double t_s, double position_mm) {
    // Same position, no burst running, no fault to come: nothing can change (the contact
    // rests in the mechanical state, as the full update would leave it).
    if (position_mm == last_position_mm_ && settled()) {
      t_s_ = t_s;
      return signal_;
    }
    // Moved, but not across the point that would change the mechanical state: the full update
    // would only note the time and the position (a moving axis's switches, every sub-step).
    if (settled() && !crosses(position_mm)) {
      t_s_ = t_s;
      last_position_mm_ = position_mm;
      return signal_;
    }
    return update(t_s, position_mm);
  }
  /// Mechanical state (hysteresis applied, before bounce, wiring and faults).
  bool actuated() const { return actuated_; }
  /// Contact closed now (bounce applied; NO: closed when actuated).
  bool contact_closed() const { return contact_; }
  /// What the PLC input reads (wiring and faults applied).
  bool signal() const { return signal_; }
  /// Simulated time of the last mechanical change, s: where the position crossed the
  /// actuation (or release) point, interpolated between the two updates around it (the
  /// bounce is timed from here). -1 before the first change.
  double edge_s() const { return edge_s_; }
  /// step() with the last position changes nothing: no burst running, no fault set.
  bool settled() const { return toggles_left_ == 0 && fault_.kind == FaultKind::none; }
  void set_fault(ActiveFault f) { fault_ = f; }
  const Params& params() const { return p_; }
  void set_actuation_mm(double mm) {
    p_.actuation_mm = mm;
    last_position_mm_ = std::numeric_limits<double>::quiet_NaN();
  }
  /// Initialise without bounce (machine start-up).
  void reset(double t_s, double position_mm);

 private:
  bool update(double t_s, double position_mm);
  /// At position_mm the mechanical state would change (update()'s test; NaN: false).
  bool crosses(double position_mm) const {
    if (p_.closes == Params::Closes::at_or_below)
      return actuated_ ? position_mm > p_.actuation_mm + p_.hysteresis_mm : position_mm <= p_.actuation_mm;
    return actuated_ ? position_mm < p_.actuation_mm - p_.hysteresis_mm : position_mm >= p_.actuation_mm;
  }
  void start_bounce(double t_s);
  bool electrical(bool contact) const;
  Params p_;
  SplitMix64 rng_;
  ActiveFault fault_;
  bool actuated_ = false, contact_ = false, signal_ = false;
  std::array<double, kMaxToggles> toggle_at_s_{};
  int toggles_left_ = 0, next_toggle_ = 0;
  double t_s_ = 0.0;
  double edge_s_ = -1.0;
  double last_position_mm_ = std::numeric_limits<double>::quiet_NaN();
};

}  // namespace rowfeed::plant
