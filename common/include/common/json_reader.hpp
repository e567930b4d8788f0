#pragma once
/// \file The one checked reader for RowFeed's configuration files, with one policy:
///  - every value is checked for its type (and numbers for their range and finiteness: NaN
///    and infinities are refused); a key that is absent leaves the value as it was (the
///    default) unless required();
///  - an "integer" is a number without a fractional part;
///  - keys starting with '_' are notes ("_source": "TIAN et al. 2023 §2.1") and are skipped;
///  - finish() refuses every other key that was not read or declared, naming the nearest
///    known one ("did you mean …?");
///  - every message is "FILE: KEY.PATH: what was expected, got VALUE".
///
///   JsonReader r(load_json_file(path), path);
///   r.read("speed_mm_s", p.speed_mm_s, 1.0, 5000.0, "mm/s");
///   if (auto m = r.sub("motion")) { m->read("accel_mm_s2", p.accel, 1.0, 1e5, "mm/s^2"); m->finish(); }
///   r.finish();
///
/// `where` is the file (or source) name, optionally followed by ": " and the key path of the
/// object inside it, as where(key) of a parent reader gives it ("sim.json: axes.horizontal").
/// Keys below are joined to it with "." when it has a path, with ": " when it is a bare name.
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/config_error.hpp"

namespace rowfeed {

class JsonReader {
 public:
  static constexpr double kInf = std::numeric_limits<double>::infinity();

  /// Throws ConfigError unless j is an object.
  JsonReader(const nlohmann::json& j, std::string where);
  /// The reader keeps a reference: j must outlive it.
  JsonReader(nlohmann::json&&, std::string) = delete;

  const nlohmann::json& json() const { return j_; }
  /// This object's place: "file" or "file: a.b".
  const std::string& where() const { return where_; }
  /// The place of `key` in this object: "file: key" or "file: a.b.key".
  std::string where(std::string_view key) const;
  /// Throws ConfigError("WHERE: what").
  [[noreturn]] void fail(std::string_view what) const;
  /// Throws ConfigError("WHERE.KEY: what").
  [[noreturn]] void fail(std::string_view key, std::string_view what) const;

  /// Declares keys as known (for keys read by hand); returns *this.
  JsonReader& known(std::initializer_list<std::string_view> keys);
  /// Declares the key known and tells whether it is present.
  bool has(std::string_view key);
  /// The key must be present ("WHERE.KEY: missing"); declares it known.
  JsonReader& required(std::string_view key);
  JsonReader& required(std::initializer_list<std::string_view> keys);
  /// The raw value at key (declared known), nullptr when absent.
  const nlohmann::json* get(std::string_view key);

  // Each read() leaves `out` alone and returns false when the key is absent; when present the
  // value must have the type (and range), else ConfigError naming where, type, range and value.
  bool read(std::string_view key, double& out, double min = -kInf, double max = kInf,
            std::string_view unit = {});
  /// A number > 0 (and finite).
  bool read_positive(std::string_view key, double& out, std::string_view unit = {});
  bool read(std::string_view key, int& out, int min = std::numeric_limits<int>::min(),
            int max = std::numeric_limits<int>::max(), std::string_view unit = {});
  /// An integer >= 0 up to 2^64 - 1 (read exactly, not through a double).
  bool read(std::string_view key, std::uint64_t& out);
  bool read(std::string_view key, bool& out);
  bool read(std::string_view key, std::string& out);
  /// A string that must be one of the names; `out` gets its value.
  template <class T>
  bool read(std::string_view key, T& out, std::initializer_list<std::pair<std::string_view, T>> choices) {
    std::string s;
    if (!read(key, s)) return false;
    for (const auto& [name, value] : choices)
      if (s == name) {
        out = value;
        return true;
      }
    std::vector<std::string_view> names;
    for (const auto& c : choices) names.push_back(c.first);
    fail_choice(key, s, names);
  }

  /// The object at key as a reader, std::nullopt when absent; not an object: ConfigError.
  std::optional<JsonReader> sub(std::string_view key);
  /// The array at key, nullptr when absent; not an array (or fewer than min_size elements):
  /// ConfigError.
  const nlohmann::json* array(std::string_view key, std::size_t min_size = 0);
  /// Every entry of this object (a map keyed by names: symbols, signals) except notes, in
  /// key order; declares them all known.
  std::vector<std::pair<std::string, const nlohmann::json*>> entries();

  /// Refuses every key neither read nor declared, and not a note: "WHERE.k: unknown key 'k'
  /// (did you mean 'known'?)", or the list of known keys when none is near.
  void finish() const;
  /// known(keys), then finish().
  void check_keys(std::initializer_list<std::string_view> keys);

  // Checks of a single value outside an object (array elements); `where` names it.
  static double number(const nlohmann::json& v, const std::string& where, double min = -kInf,
                       double max = kInf, std::string_view unit = {});
  static int integer(const nlohmann::json& v, const std::string& where, int min = std::numeric_limits<int>::min(),
                     int max = std::numeric_limits<int>::max(), std::string_view unit = {});
  /// "file: a.b" + index -> "file: a.b[3]".
  static std::string element(const std::string& where, std::size_t index);

 private:
  [[noreturn]] void fail_choice(std::string_view key, const std::string& got,
                                const std::vector<std::string_view>& names) const;
  void mark(std::string_view key);

  const nlohmann::json& j_;
  std::string where_;
  bool nested_;  // where_ already has a key path
  std::vector<std::string> known_;
};

}  // namespace rowfeed
