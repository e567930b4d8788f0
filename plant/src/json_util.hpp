#pragma once
// Internal: reading Params from JSON with errors that name the key and what was expected.
#include <cmath>
#include <initializer_list>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "hal/config_error.hpp"

namespace rowfeed::plant::detail {

inline std::string key_path(const std::string& where, std::string_view key) {
  return where.empty() ? std::string(key) : where + "." + std::string(key);
}

inline void require_object(const nlohmann::json& j, const std::string& where) {
  if (!j.is_object()) throw hal::ConfigError(where + ": expected an object");
}

/// Every key of j must be in `known` (catches typos in config files); keys starting with
/// '_' are notes ("_source": "seed 001 §2.1") and are skipped.
inline void check_keys(const nlohmann::json& j, const std::string& where,
                       std::initializer_list<std::string_view> known) {
  require_object(j, where);
  for (auto it = j.begin(); it != j.end(); ++it) {
    bool ok = !it.key().empty() && it.key()[0] == '_';
    for (auto k : known) ok = ok || it.key() == k;
    if (!ok) {
      std::string list;
      for (auto k : known) list += (list.empty() ? "" : ", ") + std::string(k);
      throw hal::ConfigError(key_path(where, it.key()) + ": unknown key (expected one of: " + list + ")");
    }
  }
}

/// Reads a finite number into out when the key is present; min/max bound it.
inline void read(const nlohmann::json& j, const std::string& where, std::string_view key, double& out,
                 double min = -HUGE_VAL, double max = HUGE_VAL) {
  auto it = j.find(std::string(key));
  if (it == j.end()) return;
  if (!it->is_number()) throw hal::ConfigError(key_path(where, key) + ": expected a number");
  double v = it->get<double>();
  if (!std::isfinite(v) || v < min || v > max)
    throw hal::ConfigError(key_path(where, key) + ": expected a number in [" + std::to_string(min) + ", " +
                           std::to_string(max) + "], got " + it->dump());
  out = v;
}

inline void read(const nlohmann::json& j, const std::string& where, std::string_view key, int& out,
                 int min = -1000000000, int max = 1000000000) {
  auto it = j.find(std::string(key));
  if (it == j.end()) return;
  if (!it->is_number_integer()) throw hal::ConfigError(key_path(where, key) + ": expected an integer");
  auto v = it->get<long long>();
  if (v < min || v > max)
    throw hal::ConfigError(key_path(where, key) + ": expected an integer in [" + std::to_string(min) + ", " +
                           std::to_string(max) + "], got " + it->dump());
  out = static_cast<int>(v);
}

inline void read(const nlohmann::json& j, const std::string& where, std::string_view key, bool& out) {
  auto it = j.find(std::string(key));
  if (it == j.end()) return;
  if (!it->is_boolean()) throw hal::ConfigError(key_path(where, key) + ": expected true or false");
  out = it->get<bool>();
}

/// The sub-object at key, or nullptr when absent; throws when present but not an object.
inline const nlohmann::json* sub(const nlohmann::json& j, const std::string& where, std::string_view key) {
  auto it = j.find(std::string(key));
  if (it == j.end()) return nullptr;
  if (!it->is_object()) throw hal::ConfigError(key_path(where, key) + ": expected an object");
  return &*it;
}

}  // namespace rowfeed::plant::detail
