#include "hal/symbol_table.hpp"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "hal/config_error.hpp"

namespace rowfeed::hal {

namespace {

struct TypeName {
  DataType type;
  const char* name;
};
constexpr TypeName kTypes[] = {{DataType::BOOL, "BOOL"},   {DataType::BYTE, "BYTE"},
                               {DataType::WORD, "WORD"},   {DataType::DWORD, "DWORD"},
                               {DataType::INT, "INT"},     {DataType::DINT, "DINT"},
                               {DataType::REAL, "REAL"}};

// Which widths a type may sit on. Analog words carry REAL engineering values or raw INT.
bool fits(DataType t, const Address& a) {
  const bool analog = a.area == Area::analog_input || a.area == Area::analog_output;
  switch (t) {
    case DataType::BOOL: return a.width == Width::bit && !analog;
    case DataType::BYTE: return a.width == Width::byte;
    case DataType::WORD:
    case DataType::INT: return a.width == Width::word;
    case DataType::DWORD:
    case DataType::DINT: return a.width == Width::dword;
    case DataType::REAL: return a.width == Width::dword || analog;
  }
  return false;
}

bool overlaps(const Address& a, const Address& b) {
  if (a.area != b.area) return false;
  if (a.width == Width::bit && b.width == Width::bit) return a.byte == b.byte && a.bit == b.bit;
  const auto a_end = a.byte + a.size_bytes(), b_end = b.byte + b.size_bytes();
  return a.byte < b_end && b.byte < a_end;
}

std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const bool same = std::toupper(static_cast<unsigned char>(a[i - 1])) ==
                        std::toupper(static_cast<unsigned char>(b[j - 1]));
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (same ? 0 : 1)});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

}  // namespace

const char* to_string(DataType t) {
  for (const auto& n : kTypes)
    if (n.type == t) return n.name;
  return "?";
}

std::optional<DataType> parse_data_type(std::string_view s) {
  for (const auto& n : kTypes)
    if (s == n.name) return n.type;
  return std::nullopt;
}

void SymbolTable::add(Symbol s) {
  if (find(s.name)) throw ConfigError("symbol '" + s.name + "' defined twice");
  for (const auto& other : symbols_) {
    // Bit symbols may share a byte with each other; whole-byte symbols may not overlap them.
    if (overlaps(other.address, s.address))
      throw ConfigError("symbol '" + s.name + "' at " + s.address.str() + " overlaps '" +
                        other.name + "' at " + other.address.str());
  }
  symbols_.push_back(std::move(s));
}

SymbolTable SymbolTable::from_json(const nlohmann::json& j, const std::string& origin) {
  if (!j.is_object() || !j.contains("symbols") || !j["symbols"].is_array())
    throw ConfigError(origin + ": expected an object with an array \"symbols\"");
  SymbolTable table;
  std::size_t index = 0;
  for (const auto& e : j["symbols"]) {
    const std::string where = origin + ": symbols[" + std::to_string(index++) + "]";
    if (!e.is_object()) throw ConfigError(where + ": expected an object");
    auto text = [&](const char* key, bool required) -> std::string {
      if (!e.contains(key)) {
        if (required) throw ConfigError(where + ": missing key \"" + key + "\"");
        return {};
      }
      if (!e[key].is_string())
        throw ConfigError(where + ": key \"" + key + "\" must be a string");
      return e[key].get<std::string>();
    };
    Symbol s;
    s.name = text("name", true);
    const std::string w = where + " (" + s.name + ")";
    if (s.name.empty()) throw ConfigError(where + ": \"name\" is empty");
    std::string why;
    auto addr = parse_address(text("address", true), &why);
    if (!addr) throw ConfigError(w + ": key \"address\": " + why);
    s.address = *addr;
    auto type = parse_data_type(text("type", true));
    if (!type)
      throw ConfigError(w + ": key \"type\": expected BOOL, BYTE, WORD, DWORD, INT, DINT or REAL");
    s.type = *type;
    if (!fits(s.type, s.address))
      throw ConfigError(w + ": type " + std::string(to_string(s.type)) +
                        " does not fit address " + s.address.str());
    s.comment = text("comment", false);
    s.unit = text("unit", false);
    if (e.contains("safe")) {
      if (s.address.area != Area::output && s.address.area != Area::analog_output)
        throw ConfigError(w + ": key \"safe\" is only for outputs");
      const auto& v = e["safe"];
      if (v.is_boolean()) s.safe_value = v.get<bool>() ? 1.0 : 0.0;
      else if (v.is_number()) s.safe_value = v.get<double>();
      else throw ConfigError(w + ": key \"safe\" must be a boolean or a number");
    }
    if (e.contains("filter_ms")) {
      if (s.address.area != Area::input || s.type != DataType::BOOL)
        throw ConfigError(w + ": key \"filter_ms\" is only for digital inputs");
      const auto& v = e["filter_ms"];
      const auto* choice = std::end(Symbol::kInputFilterChoicesMs);
      if (v.is_number())
        choice = std::find_if(std::begin(Symbol::kInputFilterChoicesMs), std::end(Symbol::kInputFilterChoicesMs),
                              [x = v.get<double>()](double c) { return std::abs(x - c) < 1e-9; });
      if (choice == std::end(Symbol::kInputFilterChoicesMs))
        throw ConfigError(w + ": key \"filter_ms\": expected one of 0, 0.2, 0.4, 0.8, 1.6, 3.2, 6.4, 12.8 "
                              "(the S7-200 SMART's input filter times; 0 = none)");
      s.input_filter = std::chrono::microseconds(static_cast<std::int64_t>(std::lround(*choice * 1000.0)));
    }
    try {
      table.add(std::move(s));
    } catch (const ConfigError& err) {
      throw ConfigError(origin + ": " + err.what());
    }
  }
  return table;
}

SymbolTable SymbolTable::load(const std::filesystem::path& file) {
  return from_json(load_json_file(file.string()), file.string());
}

const Symbol* SymbolTable::find(std::string_view name) const {
  for (const auto& s : symbols_)
    if (s.name == name) return &s;
  return nullptr;
}

const Symbol* SymbolTable::find(const Address& address) const {
  for (const auto& s : symbols_)
    if (s.address == address) return &s;
  return nullptr;
}

const Symbol& SymbolTable::at(std::string_view name) const {
  if (const Symbol* s = find(name)) return *s;
  std::string msg = "unknown symbol '" + std::string(name) + "'";
  auto near = nearest(name);
  if (!near.empty()) {
    msg += "; nearest:";
    for (const auto& n : near) msg += " " + n;
  }
  throw ConfigError(msg);
}

std::vector<const Symbol*> SymbolTable::in_area(Area a) const {
  std::vector<const Symbol*> out;
  for (const auto& s : symbols_)
    if (s.address.area == a) out.push_back(&s);
  return out;
}

std::vector<std::string> SymbolTable::nearest(std::string_view name, std::size_t n) const {
  std::vector<std::pair<std::size_t, std::string>> scored;
  for (const auto& s : symbols_) {
    std::size_t d = edit_distance(name, s.name);
    if (!name.empty() && s.name.size() >= name.size() &&
        edit_distance(name, std::string_view(s.name).substr(0, name.size())) == 0)
      d = 0;  // a prefix match ranks first
    scored.emplace_back(d, s.name);
  }
  std::stable_sort(scored.begin(), scored.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<std::string> out;
  for (const auto& [d, s] : scored) {
    if (out.size() == n) break;
    if (d <= std::max<std::size_t>(3, name.size() / 2)) out.push_back(s);
  }
  return out;
}

}  // namespace rowfeed::hal
