#pragma once
/// \file The symbol table: each signal's name, its S7-style address and its data type, as
/// in STEP 7-Micro/WIN SMART's symbol table. Loaded from JSON; code refers to names only.
///
/// JSON form (config/symbols.json):
///   {"symbols": [ {"name": "I_H_HOME", "address": "I0.0", "type": "BOOL",
///                  "comment": "horizontal home switch (position A)"},
///                 {"name": "Q_ROD_EXTEND", "address": "Q0.4", "type": "BOOL", "safe": false},
///                 {"name": "AIW_ROD_MM", "address": "AIW16", "type": "REAL", "unit": "mm"} ]}
/// `safe` (outputs only) is the state the output takes on any fault; default false / 0.
/// `filter_ms` (digital inputs only) is the input delay filter the runtime applies before the
/// program sees the bit, as the S7-200 SMART's configurable input filters: 0.2, 0.4, 0.8, 1.6,
/// 3.2, 6.4 or 12.8 ms, or 0 for none (an input the remote I/O already filters). Default 6.4 ms,
/// the S7-200 SMART's factory setting.
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "hal/address.hpp"
#include "hal/clock.hpp"

namespace rowfeed::hal {

enum class DataType { BOOL, BYTE, WORD, DWORD, INT, DINT, REAL };

struct Symbol {
  std::string name;
  Address address;
  DataType type = DataType::BOOL;
  std::string comment;
  std::string unit;          ///< engineering unit of analog values ("mm", "N"), may be empty
  double safe_value = 0.0;   ///< outputs: value on fault (0/1 for BOOL)
  /// Digital inputs: a change reaches the process image only once the input has read the new
  /// state for this long without interruption (0: at once).
  Duration input_filter = kDefaultInputFilter;

  static constexpr Duration kDefaultInputFilter = std::chrono::microseconds(6400);
  /// The filter times an S7-200 SMART digital input can be set to, plus 0 (none).
  static constexpr double kInputFilterChoicesMs[] = {0.0, 0.2, 0.4, 0.8, 1.6, 3.2, 6.4, 12.8};
};

class SymbolTable {
 public:
  SymbolTable() = default;
  /// Build from parsed JSON; `origin` names the file in error messages.
  /// Throws ConfigError naming the entry and key on a duplicate name or address, a bad
  /// address, an unknown type, or a type that does not fit the address width.
  static SymbolTable from_json(const nlohmann::json& j, const std::string& origin);
  static SymbolTable load(const std::filesystem::path& file);

  const Symbol* find(std::string_view name) const;
  const Symbol* find(const Address& address) const;
  /// Like find(), but throws ConfigError("unknown symbol X; nearest: …").
  const Symbol& at(std::string_view name) const;
  const std::vector<Symbol>& symbols() const { return symbols_; }
  /// Symbols of one area, in table order.
  std::vector<const Symbol*> in_area(Area a) const;
  /// Up to `n` names closest to `name` (prefix match first, then edit distance).
  std::vector<std::string> nearest(std::string_view name, std::size_t n = 3) const;

  void add(Symbol s);  ///< throws ConfigError on a duplicate

 private:
  std::vector<Symbol> symbols_;
};

const char* to_string(DataType t);
std::optional<DataType> parse_data_type(std::string_view s);

}  // namespace rowfeed::hal
