#pragma once
/// \file The alarm list, with the two-part life of a PLC alarm: a condition that comes and
/// goes (raise / clear) and an operator acknowledgement. An alarm leaves the list only when
/// its condition is gone AND it has been acknowledged.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "hal/clock.hpp"

namespace rowfeed::firmware {

using hal::Duration;

struct Alarm {
  std::string name;           ///< stable identifier, e.g. "SCAN_WATCHDOG"
  std::string text;           ///< for the operator
  Duration raised_at{};       ///< simulated time of the last raise
  bool acknowledged = false;  ///< the operator has seen it
  bool active = false;        ///< the condition is present
};

class AlarmList {
 public:
  /// Condition present. Idempotent while active (time and text of the first raise kept).
  /// Raising a cleared but unacknowledged alarm re-activates it with the new time and text.
  void raise(std::string name, std::string text, Duration now);
  /// Condition gone. An alarm already acknowledged leaves the list; otherwise it stays,
  /// inactive, until acknowledged.
  void clear(std::string_view name);
  /// Operator acknowledgement: marks every alarm acknowledged and removes the inactive ones.
  void acknowledge_all();

  bool any_active() const;
  bool any_unacknowledged() const;
  bool is_active(std::string_view name) const;
  /// Listed at all (active, or inactive awaiting acknowledgement).
  bool is_listed(std::string_view name) const;
  const std::vector<Alarm>& list() const { return alarms_; }
  /// The oldest active alarm (list order is raise order).
  std::optional<Alarm> first_active() const;

 private:
  std::vector<Alarm> alarms_;
};

}  // namespace rowfeed::firmware
