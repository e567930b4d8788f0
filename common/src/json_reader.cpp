#include "common/json_reader.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "common/nearest.hpp"

namespace rowfeed {

namespace {

std::string fmt(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", x);
  return b;
}

std::string type_name(const nlohmann::json& v) {
  if (v.is_number_float() && !std::isfinite(v.get<double>())) return fmt(v.get<double>());
  return v.dump();
}

// "a number in [1, 1000] mm" / "a number >= 0" / "a finite number".
std::string range_text(const char* what, double min, double max, std::string_view unit) {
  std::string s = what;
  const bool lo = std::isfinite(min), hi = std::isfinite(max);
  if (lo && hi) s += " in [" + fmt(min) + ", " + fmt(max) + "]";
  else if (lo) s += " >= " + fmt(min);
  else if (hi) s += " <= " + fmt(max);
  else if (std::string_view(what) == "a number") s = "a finite number";
  if (!unit.empty()) s += " (" + std::string(unit) + ")";
  return s;
}

bool is_note(std::string_view key) { return !key.empty() && key.front() == '_'; }

}  // namespace

JsonReader::JsonReader(const nlohmann::json& j, std::string where)
    : j_(j), where_(std::move(where)), nested_(where_.find(": ") != std::string::npos) {
  if (!j_.is_object()) fail("expected an object, got " + type_name(j_));
}

std::string JsonReader::where(std::string_view key) const {
  return where_ + (nested_ ? "." : ": ") + std::string(key);
}

void JsonReader::fail(std::string_view what) const { throw ConfigError(where_ + ": " + std::string(what)); }

void JsonReader::fail(std::string_view key, std::string_view what) const {
  throw ConfigError(where(key) + ": " + std::string(what));
}

void JsonReader::mark(std::string_view key) {
  if (std::find(known_.begin(), known_.end(), key) == known_.end()) known_.emplace_back(key);
}

JsonReader& JsonReader::known(std::initializer_list<std::string_view> keys) {
  for (auto k : keys) mark(k);
  return *this;
}

bool JsonReader::has(std::string_view key) {
  mark(key);
  return j_.contains(key);
}

JsonReader& JsonReader::required(std::string_view key) {
  if (!has(key)) fail(key, "missing");
  return *this;
}

JsonReader& JsonReader::required(std::initializer_list<std::string_view> keys) {
  for (auto k : keys) required(k);
  return *this;
}

const nlohmann::json* JsonReader::get(std::string_view key) {
  mark(key);
  auto it = j_.find(key);
  return it == j_.end() ? nullptr : &*it;
}

double JsonReader::number(const nlohmann::json& v, const std::string& where, double min, double max,
                          std::string_view unit) {
  const double x = v.is_number() ? v.get<double>() : 0.0;
  if (!v.is_number() || !std::isfinite(x) || x < min || x > max)
    throw ConfigError(where + ": expected " + range_text("a number", min, max, unit) + ", got " + type_name(v));
  return x;
}

int JsonReader::integer(const nlohmann::json& v, const std::string& where, int min, int max,
                        std::string_view unit) {
  bool ok = false;
  if (v.is_number_unsigned()) {
    const auto u = v.get<std::uint64_t>();  // compared as integers: a 64-bit value must not wrap
    ok = max >= 0 && u <= static_cast<std::uint64_t>(max) && static_cast<long long>(u) >= min;
  } else if (v.is_number_integer()) {
    ok = v.get<long long>() >= min && v.get<long long>() <= max;
  } else if (v.is_number_float()) {
    const double x = v.get<double>();
    ok = std::isfinite(x) && x == std::floor(x) && x >= min && x <= max;
  }
  if (!ok) {
    const bool lo = min != std::numeric_limits<int>::min(), hi = max != std::numeric_limits<int>::max();
    throw ConfigError(where + ": expected " +
                      range_text("an integer", lo ? min : -kInf, hi ? max : kInf, unit) + ", got " +
                      type_name(v));
  }
  return v.is_number_float() ? static_cast<int>(v.get<double>()) : static_cast<int>(v.get<long long>());
}

std::string JsonReader::element(const std::string& where, std::size_t index) {
  return where + "[" + std::to_string(index) + "]";
}

bool JsonReader::read(std::string_view key, double& out, double min, double max, std::string_view unit) {
  const auto* v = get(key);
  if (!v) return false;
  out = number(*v, where(key), min, max, unit);
  return true;
}

bool JsonReader::read_positive(std::string_view key, double& out, std::string_view unit) {
  const auto* v = get(key);
  if (!v) return false;
  if (!v->is_number() || !std::isfinite(v->get<double>()) || !(v->get<double>() > 0.0))
    fail(key, "expected a number > 0" + (unit.empty() ? std::string{} : " (" + std::string(unit) + ")") +
                  ", got " + type_name(*v));
  out = v->get<double>();
  return true;
}

bool JsonReader::read(std::string_view key, int& out, int min, int max, std::string_view unit) {
  const auto* v = get(key);
  if (!v) return false;
  out = integer(*v, where(key), min, max, unit);
  return true;
}

bool JsonReader::read(std::string_view key, std::uint64_t& out) {
  const auto* v = get(key);
  if (!v) return false;
  if (!v->is_number_unsigned() && !(v->is_number_integer() && v->get<long long>() >= 0))
    fail(key, "expected an unsigned integer (0 .. 2^64-1), got " + type_name(*v));
  out = v->get<std::uint64_t>();
  return true;
}

bool JsonReader::read(std::string_view key, bool& out) {
  const auto* v = get(key);
  if (!v) return false;
  if (!v->is_boolean()) fail(key, "expected true or false, got " + type_name(*v));
  out = v->get<bool>();
  return true;
}

bool JsonReader::read(std::string_view key, std::string& out) {
  const auto* v = get(key);
  if (!v) return false;
  if (!v->is_string()) fail(key, "expected a string, got " + type_name(*v));
  out = v->get<std::string>();
  return true;
}

void JsonReader::fail_choice(std::string_view key, const std::string& got,
                             const std::vector<std::string_view>& names) const {
  std::string list;
  for (std::size_t k = 0; k < names.size(); ++k)
    list += (k == 0 ? "" : k + 1 == names.size() ? " or " : ", ") + ("\"" + std::string(names[k]) + "\"");
  fail(key, "expected " + list + ", got \"" + got + "\"");
}

std::optional<JsonReader> JsonReader::sub(std::string_view key) {
  const auto* v = get(key);
  if (!v) return std::nullopt;
  return JsonReader(*v, where(key));
}

const nlohmann::json* JsonReader::array(std::string_view key, std::size_t min_size) {
  const auto* v = get(key);
  if (!v) return nullptr;
  if (!v->is_array())
    fail(key, "expected an array" +
                  (min_size > 0 ? " of at least " + std::to_string(min_size) + " element(s)" : std::string{}) +
                  ", got " + type_name(*v));
  if (v->size() < min_size)
    fail(key, "expected an array of at least " + std::to_string(min_size) + " element(s), got " +
                  std::to_string(v->size()));
  return v;
}

std::vector<std::pair<std::string, const nlohmann::json*>> JsonReader::entries() {
  std::vector<std::pair<std::string, const nlohmann::json*>> out;
  for (auto it = j_.begin(); it != j_.end(); ++it) {
    if (is_note(it.key())) continue;
    mark(it.key());
    out.emplace_back(it.key(), &*it);
  }
  return out;
}

void JsonReader::finish() const {
  for (auto it = j_.begin(); it != j_.end(); ++it) {
    const std::string& k = it.key();
    if (is_note(k) || std::find(known_.begin(), known_.end(), k) != known_.end()) continue;
    const auto near = nearest_names(k, known_, 1);
    std::string hint;
    if (!near.empty()) {
      hint = " (did you mean '" + near.front() + "'?)";
    } else if (known_.empty()) {
      hint = " (no keys expected here)";
    } else {
      for (const auto& n : known_) hint += (hint.empty() ? " (expected one of: " : ", ") + n;
      hint += ")";
    }
    fail(k, "unknown key '" + k + "'" + hint);
  }
}

void JsonReader::check_keys(std::initializer_list<std::string_view> keys) {
  known(keys);
  finish();
}

}  // namespace rowfeed
