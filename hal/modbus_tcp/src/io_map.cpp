#include "hal/modbus_tcp/io_map.hpp"

#include <bit>
#include <cmath>
#include <set>

#include <nlohmann/json.hpp>

#include "common/json_reader.hpp"

namespace rowfeed::hal::modbus_tcp {

namespace {

void read_table(JsonReader& r, Table& t) {
  r.read("table", t, {{"coil", Table::coil}, {"discrete_input", Table::discrete_input},
                      {"holding_register", Table::holding_register}, {"input_register", Table::input_register}});
}

void read_format(JsonReader& r, Format& f) {
  r.read("format", f, {{"int16", Format::int16}, {"uint16", Format::uint16}, {"float32", Format::float32},
                       {"float64", Format::float64}});
}

// {"table": ..., "address": N} plus the point's `extra` keys, read by the caller.
Point read_point(JsonReader& r) {
  Point p;
  r.required({"table", "address"});
  read_table(r, p.table);
  r.read("address", p.address, 0, 65535);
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
  JsonReader r(j, origin);
  r.known({"digital_inputs", "digital_outputs", "analog_inputs", "analog_outputs", "axes", "lockstep"});
  IoMap m;
  r.read("unit_id", m.unit_id, 0, 255);
  r.read("response_timeout_ms", m.response_timeout_ms, 1, 60000, "ms");
  r.read("watchdog_ms", m.watchdog_ms, 1, 600000, "ms");
  r.read("reconnect_min_ms", m.reconnect_min_ms, 1, 600000, "ms");
  r.read("reconnect_max_ms", m.reconnect_max_ms, m.reconnect_min_ms, 600000, "ms");
  r.read("word_order", m.word_order_little, {{"big", false}, {"little", true}});
  r.finish();

  // Each output table address may carry one symbol; registers by their whole span.
  std::map<std::pair<Table, int>, std::string> used;
  auto claim = [&](Point p, int n, const JsonReader& at) {
    for (int i = 0; i < n; ++i) {
      // The key path without the file name: "digital_outputs.Q_ROD_EXTEND".
      auto [it, fresh] = used.emplace(std::pair{p.table, p.address + i}, at.where().substr(origin.size() + 2));
      if (!fresh) at.fail(std::string("address ") + to_string(p.table) + " " + std::to_string(p.address + i) +
                          " already used by " + it->second);
    }
    if (p.address + n > 65536) at.fail("block runs past address 65535");
  };
  // A section keyed by symbol; each entry an object.
  auto section = [&](const char* name, auto&& each) {
    if (auto s = r.sub(name))
      for (const auto& [symbol, v] : s->entries()) {
        JsonReader e(*v, s->where(symbol));
        each(symbol, e);
      }
  };

  section("digital_inputs", [&](const std::string& name, JsonReader& e) {
    Point p = read_point(e);
    e.finish();
    if (!is_bit(p.table)) e.fail("table", "a digital input needs a coil or discrete_input");
    claim(p, 1, e);
    m.digital_inputs.emplace(name, p);
  });
  section("digital_outputs", [&](const std::string& name, JsonReader& e) {
    Point p = read_point(e);
    e.finish();
    if (p.table != Table::coil) e.fail("table", "a digital output needs a coil");
    claim(p, 1, e);
    m.digital_outputs.emplace(name, p);
  });
  auto analog = [&](const char* sec, bool output, auto& dest) {
    section(sec, [&](const std::string& name, JsonReader& e) {
      AnalogPoint a;
      a.point = read_point(e);
      read_format(e, a.format);
      e.read("scale", a.scale);
      e.read("offset", a.offset);
      e.finish();
      if (output ? a.point.table != Table::holding_register : is_bit(a.point.table))
        e.fail("table", output ? "an analog output needs a holding_register"
                               : "an analog input needs an input_register or holding_register");
      if (a.scale == 0.0) e.fail("scale", "expected a finite non-zero number");
      claim(a.point, registers_of(a.format), e);
      dest.emplace(name, a);
    });
  };
  analog("analog_inputs", false, m.analog_inputs);
  analog("analog_outputs", true, m.analog_outputs);

  section("axes", [&](const std::string& name, JsonReader& e) {
    AxisBlock b;
    e.required({"command", "status"});
    read_format(e, b.format);
    auto command = e.sub("command");
    auto status = e.sub("status");
    e.finish();
    if (b.format != Format::float32 && b.format != Format::float64)
      e.fail("format", "an axis block needs float32 or float64");
    b.command = read_point(*command);
    command->finish();
    b.status = read_point(*status);
    status->finish();
    if (b.command.table != Table::holding_register)
      command->fail("table", "the command block needs holding_register");
    if (is_bit(b.status.table)) status->fail("table", "the status block needs registers");
    claim(b.command, command_block_registers(b.format), *command);
    claim(b.status, status_block_registers(b.format), *status);
    m.axes.emplace(name, b);
  });

  if (auto l = r.sub("lockstep")) {
    l->required({"step", "ack"});
    auto step = l->sub("step");
    auto ack = l->sub("ack");
    auto period = l->sub("period");
    l->finish();
    if (period) {
      Point pe = read_point(*period);
      period->finish();
      if (pe.table != Table::input_register) period->fail("table", "needs input_register");
      claim(pe, 2, *period);
      m.lockstep_period = pe;
    }
    Point st = read_point(*step);
    step->finish();
    Point ak = read_point(*ack);
    ack->finish();
    if (st.table != Table::holding_register) step->fail("table", "needs holding_register");
    if (is_bit(ak.table)) ack->fail("table", "needs registers");
    claim(st, 1, *step);
    claim(ak, 1, *ack);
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
