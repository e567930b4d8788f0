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
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "hal/address.hpp"

namespace rowfeed::hal {

enum class DataType { BOOL, BYTE, WORD, DWORD, INT, DINT, REAL };

struct Symbol {
  std::string name;
  Address address;
  DataType type = DataType::BOOL;
  std::string comment;
  std::string unit;          ///< engineering unit of analog values ("mm", "N"), may be empty
  double safe_value = 0.0;   ///< outputs: value on fault (0/1 for BOOL)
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
