#include "firmware/alarms.hpp"

#include <algorithm>

namespace rowfeed::firmware {

void AlarmList::raise(std::string name, std::string text, Duration now) {
  auto it = std::find_if(alarms_.begin(), alarms_.end(),
                         [&](const Alarm& a) { return a.name == name; });
  if (it == alarms_.end()) {
    alarms_.push_back(Alarm{std::move(name), std::move(text), now, false, true});
    return;
  }
  if (it->active) return;
  it->text = std::move(text);
  it->raised_at = now;
  it->acknowledged = false;
  it->active = true;
}

void AlarmList::clear(std::string_view name) {
  auto it = std::find_if(alarms_.begin(), alarms_.end(),
                         [&](const Alarm& a) { return a.name == name; });
  if (it == alarms_.end()) return;
  if (it->acknowledged) {
    alarms_.erase(it);
  } else {
    it->active = false;
  }
}

void AlarmList::acknowledge_all() {
  std::erase_if(alarms_, [](const Alarm& a) { return !a.active; });
  for (auto& a : alarms_) a.acknowledged = true;
}

bool AlarmList::any_active() const {
  return std::any_of(alarms_.begin(), alarms_.end(), [](const Alarm& a) { return a.active; });
}

bool AlarmList::any_unacknowledged() const {
  return std::any_of(alarms_.begin(), alarms_.end(),
                     [](const Alarm& a) { return !a.acknowledged; });
}

bool AlarmList::is_active(std::string_view name) const {
  return std::any_of(alarms_.begin(), alarms_.end(),
                     [&](const Alarm& a) { return a.active && a.name == name; });
}

bool AlarmList::is_listed(std::string_view name) const {
  return std::any_of(alarms_.begin(), alarms_.end(), [&](const Alarm& a) { return a.name == name; });
}

std::optional<Alarm> AlarmList::first_active() const {
  for (const auto& a : alarms_) {
    if (a.active) return a;
  }
  return std::nullopt;
}

}  // namespace rowfeed::firmware
