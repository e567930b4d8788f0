#include "hal/symbol_table.hpp"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "common/json_reader.hpp"
#include "common/nearest.hpp"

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
  JsonReader top(j, origin);
  const nlohmann::json* list = top.required("symbols").array("symbols");
  top.finish();
  SymbolTable table;
  for (std::size_t index = 0; index < list->size(); ++index) {
    JsonReader e((*list)[index], JsonReader::element(top.where("symbols"), index));
    e.known({"name", "address", "type", "comment", "unit", "safe", "filter_ms"});
    Symbol s;
    e.required("name").read("name", s.name);
    if (s.name.empty()) e.fail("name", "is empty");
    // From here on the entry is named by its symbol too: "FILE: symbols[3] (I_H_HOME).type".
    JsonReader w(e.json(), e.where() + " (" + s.name + ")");
    w.known({"name", "address", "type", "comment", "unit", "safe", "filter_ms"});
    w.finish();
    w.required({"address", "type"});
    std::string text, why;
    w.read("address", text);
    auto addr = parse_address(text, &why);
    if (!addr) w.fail("address", why);
    s.address = *addr;
    w.read("type", text);
    auto type = parse_data_type(text);
    if (!type) w.fail("type", "expected BOOL, BYTE, WORD, DWORD, INT, DINT or REAL, got \"" + text + "\"");
    s.type = *type;
    if (!fits(s.type, s.address))
      w.fail("type " + std::string(to_string(s.type)) + " does not fit address " + s.address.str());
    w.read("comment", s.comment);
    w.read("unit", s.unit);
    if (const auto* v = w.get("safe")) {
      if (s.address.area != Area::output && s.address.area != Area::analog_output)
        w.fail("safe", "only for outputs");
      if (v->is_boolean()) s.safe_value = v->get<bool>() ? 1.0 : 0.0;
      else if (v->is_number()) s.safe_value = JsonReader::number(*v, w.where("safe"));
      else w.fail("safe", "expected true, false or a finite number, got " + v->dump());
    }
    if (const auto* v = w.get("filter_ms")) {
      if (s.address.area != Area::input || s.type != DataType::BOOL)
        w.fail("filter_ms", "only for digital inputs");
      const auto* choice = std::end(Symbol::kInputFilterChoicesMs);
      if (v->is_number())
        choice = std::find_if(std::begin(Symbol::kInputFilterChoicesMs), std::end(Symbol::kInputFilterChoicesMs),
                              [x = v->get<double>()](double c) { return std::abs(x - c) < 1e-9; });
      if (choice == std::end(Symbol::kInputFilterChoicesMs))
        w.fail("filter_ms", "expected one of 0, 0.2, 0.4, 0.8, 1.6, 3.2, 6.4, 12.8 (ms: the S7-200 SMART's "
                            "input filter times; 0 = none), got " + v->dump());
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
  std::vector<std::string> names;
  names.reserve(symbols_.size());
  for (const auto& s : symbols_) names.push_back(s.name);
  return nearest_names(name, names, n);
}

}  // namespace rowfeed::hal
