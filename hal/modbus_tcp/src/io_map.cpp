#include "hal/modbus_tcp/io_map.hpp"

#include <bit>
#include <cmath>
#include <set>

#include <nlohmann/json.hpp>

#include "hal/config_error.hpp"

namespace rowfeed::hal::modbus_tcp {

namespace {

[[noreturn]] void fail(const std::string& origin, const std::string& key, const std::string& what) {
  throw ConfigError(origin + ": " + key + ": " + what);
}

Table parse_table(const nlohmann::json& j, const std::string& origin, const std::string& key) {
  if (!j.is_string()) fail(origin, key, "expected a string");
  const std::string s = j.get<std::string>();
  if (s == "coil") return Table::coil;
  if (s == "discrete_input") return Table::discrete_input;
  if (s == "holding_register") return Table::holding_register;
  if (s == "input_register") return Table::input_register;
  fail(origin, key, "expected coil, discrete_input, holding_register or input_register, got '" + s + "'");
}

Format parse_format(const nlohmann::json& j, const std::string& origin, const std::string& key) {
  if (!j.is_string()) fail(origin, key, "expected a string");
  const std::string s = j.get<std::string>();
  if (s == "int16") return Format::int16;
  if (s == "uint16") return Format::uint16;
  if (s == "float32") return Format::float32;
  if (s == "float64") return Format::float64;
  fail(origin, key, "expected int16, uint16, float32 or float64, got '" + s + "'");
}

int parse_int(const nlohmann::json& j, const char* name, int def, int lo, int hi, const std::string& origin,
              const std::string& key) {
  if (!j.contains(name)) return def;
  const auto& v = j[name];
  if (!v.is_number_integer() || v.get<long long>() < lo || v.get<long long>() > hi)
    fail(origin, key + "." + name, "expected an integer in " + std::to_string(lo) + ".." + std::to_string(hi));
  return v.get<int>();
}

Point parse_point(const nlohmann::json& j, const std::string& origin, const std::string& key) {
  if (!j.is_object()) fail(origin, key, "expected an object {\"table\": ..., \"address\": N}");
  if (!j.contains("table")) fail(origin, key + ".table", "missing");
  if (!j.contains("address")) fail(origin, key + ".address", "missing");
  Point p;
  p.table = parse_table(j["table"], origin, key + ".table");
  p.address = parse_int(j, "address", 0, 0, 65535, origin, key);
  return p;
}

bool is_bit(Table t) { return t == Table::coil || t == Table::discrete_input; }

}  // namespace

const char* to_string(Table t) {
  switch (t) {
    case Table::coil: return "coil";
    case Table::discrete_input: return "discrete_input";
    case Table::holding_register: return "holding_register";
    case Table::input_register: return "input_register";
  }
  return "?";
}

int registers_of(Format f) {
  switch (f) {
    case Format::int16:
    case Format::uint16: return 1;
    case Format::float32: return 2;
    case Format::float64: return 4;
  }
  return 1;
}
int command_block_registers(Format f) { return 2 + kMaxAxisCommands * (1 + 4 * registers_of(f)); }
int status_block_registers(Format f) { return 2 + 2 * registers_of(f); }

void encode(double v, Format f, bool little, std::uint16_t* regs) {
  switch (f) {
    case Format::int16: {
      const double r = std::clamp(std::nearbyint(v), -32768.0, 32767.0);
      regs[0] = static_cast<std::uint16_t>(static_cast<std::int16_t>(r));
      return;
    }
    case Format::uint16:
      regs[0] = static_cast<std::uint16_t>(std::clamp(std::nearbyint(v), 0.0, 65535.0));
      return;
    case Format::float32: {
      const auto u = std::bit_cast<std::uint32_t>(static_cast<float>(v));
      const std::uint16_t hi = static_cast<std::uint16_t>(u >> 16), lo = static_cast<std::uint16_t>(u);
      regs[0] = little ? lo : hi;
      regs[1] = little ? hi : lo;
      return;
    }
    case Format::float64: {
      const auto u = std::bit_cast<std::uint64_t>(v);
      for (int i = 0; i < 4; ++i) {
        const auto w = static_cast<std::uint16_t>(u >> (16 * (3 - i)));
        regs[little ? 3 - i : i] = w;
      }
      return;
    }
  }
}

double decode(const std::uint16_t* regs, Format f, bool little) {
  switch (f) {
    case Format::int16: return static_cast<double>(static_cast<std::int16_t>(regs[0]));
    case Format::uint16: return static_cast<double>(regs[0]);
    case Format::float32: {
      const std::uint32_t hi = little ? regs[1] : regs[0], lo = little ? regs[0] : regs[1];
      return static_cast<double>(std::bit_cast<float>((hi << 16) | lo));
    }
    case Format::float64: {
      std::uint64_t u = 0;
      for (int i = 0; i < 4; ++i) u = (u << 16) | regs[little ? 3 - i : i];
      return std::bit_cast<double>(u);
    }
  }
  return 0.0;
}

// Identity scaling is skipped so that a float64 value crosses the wire bit for bit.
double to_engineering(const AnalogPoint& p, double raw) {
  if (p.scale == 1.0 && p.offset == 0.0) return raw;
  return raw * p.scale + p.offset;
}
double to_raw(const AnalogPoint& p, double value) {
  if (p.scale == 1.0 && p.offset == 0.0) return value;
  return (value - p.offset) / p.scale;
}

IoMap IoMap::from_json(const nlohmann::json& j, const std::string& origin) {
  if (!j.is_object()) throw ConfigError(origin + ": expected a JSON object");
  static const std::set<std::string> kKeys{"unit_id", "response_timeout_ms", "watchdog_ms",
                                           "reconnect_min_ms", "reconnect_max_ms", "word_order",
                                           "digital_inputs", "digital_outputs", "analog_inputs",
                                           "analog_outputs", "axes", "lockstep"};
  for (const auto& [k, v] : j.items())
    if (!kKeys.count(k) && k.rfind('_', 0) != 0) fail(origin, k, "unknown key");
  IoMap m;
  m.unit_id = parse_int(j, "unit_id", 1, 0, 255, origin, "");
  m.response_timeout_ms = parse_int(j, "response_timeout_ms", 50, 1, 60000, origin, "");
  m.watchdog_ms = parse_int(j, "watchdog_ms", 200, 1, 600000, origin, "");
  m.reconnect_min_ms = parse_int(j, "reconnect_min_ms", 20, 1, 600000, origin, "");
  m.reconnect_max_ms = parse_int(j, "reconnect_max_ms", 1000, m.reconnect_min_ms, 600000, origin, "");
  if (j.contains("word_order")) {
    const auto& w = j["word_order"];
    if (!w.is_string() || (w != "big" && w != "little")) fail(origin, "word_order", "expected \"big\" or \"little\"");
    m.word_order_little = w == "little";
  }

  // Each output table address may carry one symbol; registers by their whole span.
  std::map<std::pair<Table, int>, std::string> used;
  auto claim = [&](Point p, int n, const std::string& key) {
    for (int i = 0; i < n; ++i) {
      auto [it, fresh] = used.emplace(std::pair{p.table, p.address + i}, key);
      if (!fresh) fail(origin, key, std::string("address ") + to_string(p.table) + " " +
                                        std::to_string(p.address + i) + " already used by " + it->second);
    }
    if (p.address + n > 65536) fail(origin, key, "block runs past address 65535");
  };
  auto section = [&](const char* name) -> const nlohmann::json* {
    if (!j.contains(name)) return nullptr;
    if (!j[name].is_object()) fail(origin, name, "expected an object keyed by symbol");
    return &j[name];
  };

  if (auto* s = section("digital_inputs"))
    for (const auto& [name, v] : s->items()) {
      const std::string key = std::string("digital_inputs.") + name;
      Point p = parse_point(v, origin, key);
      if (!is_bit(p.table)) fail(origin, key + ".table", "a digital input needs a coil or discrete_input");
      claim(p, 1, key);
      m.digital_inputs.emplace(name, p);
    }
  if (auto* s = section("digital_outputs"))
    for (const auto& [name, v] : s->items()) {
      const std::string key = std::string("digital_outputs.") + name;
      Point p = parse_point(v, origin, key);
      if (p.table != Table::coil) fail(origin, key + ".table", "a digital output needs a coil");
      claim(p, 1, key);
      m.digital_outputs.emplace(name, p);
    }
  auto analog = [&](const char* sec, bool output, auto& dest) {
    if (auto* s = section(sec))
      for (const auto& [name, v] : s->items()) {
        const std::string key = std::string(sec) + "." + name;
        AnalogPoint a;
        a.point = parse_point(v, origin, key);
        if (output ? a.point.table != Table::holding_register : is_bit(a.point.table))
          fail(origin, key + ".table", output ? "an analog output needs a holding_register"
                                              : "an analog input needs an input_register or holding_register");
        if (v.contains("format")) a.format = parse_format(v["format"], origin, key + ".format");
        for (auto [k, ptr] : {std::pair{"scale", &a.scale}, std::pair{"offset", &a.offset}})
          if (v.contains(k)) {
            if (!v[k].is_number()) fail(origin, key + "." + k, "expected a number");
            *ptr = v[k].template get<double>();
          }
        if (a.scale == 0.0 || !std::isfinite(a.scale)) fail(origin, key + ".scale", "expected a finite non-zero number");
        claim(a.point, registers_of(a.format), key);
        dest.emplace(name, a);
      }
  };
  analog("analog_inputs", false, m.analog_inputs);
  analog("analog_outputs", true, m.analog_outputs);

  if (auto* s = section("axes"))
    for (const auto& [name, v] : s->items()) {
      const std::string key = std::string("axes.") + name;
      if (!v.is_object()) fail(origin, key, "expected an object with command, status, format");
      if (!v.contains("command")) fail(origin, key + ".command", "missing");
      if (!v.contains("status")) fail(origin, key + ".status", "missing");
      AxisBlock b;
      if (v.contains("format")) b.format = parse_format(v["format"], origin, key + ".format");
      if (b.format != Format::float32 && b.format != Format::float64)
        fail(origin, key + ".format", "an axis block needs float32 or float64");
      b.command = parse_point(v["command"], origin, key + ".command");
      b.status = parse_point(v["status"], origin, key + ".status");
      if (b.command.table != Table::holding_register)
        fail(origin, key + ".command.table", "the command block needs holding_register");
      if (is_bit(b.status.table)) fail(origin, key + ".status.table", "the status block needs registers");
      claim(b.command, command_block_registers(b.format), key + ".command");
      claim(b.status, status_block_registers(b.format), key + ".status");
      m.axes.emplace(name, b);
    }

  if (j.contains("lockstep")) {
    const auto& l = j["lockstep"];
    if (!l.is_object() || !l.contains("step") || !l.contains("ack"))
      fail(origin, "lockstep", "expected {\"step\": {...}, \"ack\": {...}}");
    Point st = parse_point(l["step"], origin, "lockstep.step");
    Point ak = parse_point(l["ack"], origin, "lockstep.ack");
    if (st.table != Table::holding_register) fail(origin, "lockstep.step.table", "needs holding_register");
    if (is_bit(ak.table)) fail(origin, "lockstep.ack.table", "needs registers");
    claim(st, 1, "lockstep.step");
    claim(ak, 1, "lockstep.ack");
    m.lockstep_step = st;
    m.lockstep_ack = ak;
  }
  return m;
}

IoMap IoMap::load(const std::filesystem::path& file) {
  return from_json(load_json_file(file.string()), file.string());
}

void IoMap::check_covers(const SymbolTable& symbols, const std::string& origin) const {
  std::string missing;
  for (const auto& s : symbols.symbols()) {
    const bool bit = s.address.width == Width::bit;
    bool ok = true;
    if (s.address.area == Area::input && bit) ok = digital_inputs.count(s.name) > 0;
    else if (s.address.area == Area::output && bit) ok = digital_outputs.count(s.name) > 0;
    else if (s.address.area == Area::analog_input) ok = analog_inputs.count(s.name) > 0;
    else if (s.address.area == Area::analog_output) ok = analog_outputs.count(s.name) > 0;
    if (!ok) missing += (missing.empty() ? "" : ", ") + s.name;
  }
  if (!missing.empty()) throw ConfigError(origin + ": no Modbus address for symbol(s) " + missing);
}

}  // namespace rowfeed::hal::modbus_tcp
