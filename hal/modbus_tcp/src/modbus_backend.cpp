#include "hal/modbus_tcp/modbus_backend.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <map>

#include <modbus/modbus.h>
#include <spdlog/spdlog.h>

#include "common/config_error.hpp"
#include "hal/modbus_tcp/axis_block.hpp"

namespace rowfeed::hal::modbus_tcp {

namespace {

std::shared_ptr<spdlog::logger> log() {
  auto l = spdlog::get("hal");
  return l ? l : spdlog::default_logger();
}

struct InPoint final : DigitalInput {
  Point p;
  bool v = false;
  bool value() const override { return v; }
};
struct InAnalog final : AnalogInput {
  AnalogPoint p;
  double v = 0.0;
  double value() const override { return v; }
};
struct OutPoint final : DigitalOutput {
  Point p;
  bool safe = false;
  bool v = false;
  void set(bool on) override { v = on; }
  bool value() const override { return v; }
};
struct OutAnalog final : AnalogOutput {
  AnalogPoint p;
  double safe = 0.0;
  double v = 0.0;
  void set(double x) override { v = x; }
  double value() const override { return v; }
};

// The controller side of the handshake: a command set is written with sequence sent + 1
// and stays in the block, unchanged, until the status block's sequence says it was executed;
// only then may the next set (the next up to kMaxAxisCommands queued commands) go out. While
// a set is unacknowledged the axis reports busy and not done: the status block still
// describes the motion before it.
struct RemoteAxis final : AxisCommandQueue {
  std::string name;
  AxisBlock block;
  AxisStatus latched;
  std::uint16_t acked = 0;   // sequence the controller last executed (status +1)
  std::uint16_t sent = 0;    // sequence of the set in the block
  bool synced = false;       // sent is known on this connection (after its first read)
  bool pending = false;      // the set in the block is not acknowledged yet
  std::chrono::steady_clock::time_point pending_since{};
  std::vector<std::uint16_t> regs;  // the command block as last written
  AxisStatus status() const override {
    AxisStatus s = latched;
    if (pending) {
      s.busy = true;
      s.done = false;
    }
    return s;
  }
  // A new connection: the controller's sequence is learnt from its status block.
  void resync(std::uint16_t executed) {
    acked = sent = executed;
    pending = false;
    synced = true;
    regs.assign(static_cast<std::size_t>(command_block_registers(block.format)), 0);
    regs[0] = executed;
  }
};

// One read request: a contiguous range of one table.
struct ReadRange {
  Table table;
  int start = 0, count = 0;
  std::vector<std::uint16_t> regs;
  std::vector<std::uint8_t> bits;
};

bool is_bit(Table t) { return t == Table::coil || t == Table::discrete_input; }

}  // namespace

struct ModbusBackend::Impl {
  modbus_t* ctx = nullptr;
  std::vector<std::unique_ptr<InPoint>> din;
  std::vector<std::unique_ptr<InAnalog>> ain;
  std::vector<std::unique_ptr<OutPoint>> dout;
  std::vector<std::unique_ptr<OutAnalog>> aout;
  std::vector<std::unique_ptr<RemoteAxis>> axes;
  std::vector<ReadRange> ranges;

  ~Impl() { close(); }
  void close() {
    if (ctx) {
      modbus_close(ctx);
      modbus_free(ctx);
      ctx = nullptr;
    }
  }
  // Index of the range holding (table, address): the ranges cover every input point.
  const ReadRange& range_of(Table t, int address) const {
    for (const auto& r : ranges)
      if (r.table == t && address >= r.start && address < r.start + r.count) return r;
    throw ConfigError("internal: no read range for an input");
  }
  std::uint16_t reg(Table t, int address) const {
    const auto& r = range_of(t, address);
    return r.regs[static_cast<std::size_t>(address - r.start)];
  }
  bool bit(Table t, int address) const {
    const auto& r = range_of(t, address);
    return r.bits[static_cast<std::size_t>(address - r.start)] != 0;
  }
};

Endpoint Endpoint::parse(std::string_view text) {
  const auto colon = text.rfind(':');
  Endpoint e;
  if (colon == std::string_view::npos || colon == 0)
    throw ConfigError("--endpoint: expected HOST:PORT, got '" + std::string(text) + "'");
  e.host = std::string(text.substr(0, colon));
  const auto port = text.substr(colon + 1);
  int p = 0;
  auto [ptr, ec] = std::from_chars(port.data(), port.data() + port.size(), p);
  if (ec != std::errc{} || ptr != port.data() + port.size() || p < 1 || p > 65535)
    throw ConfigError("--endpoint: port must be 1..65535, got '" + std::string(port) + "'");
  e.port = p;
  return e;
}

ModbusBackend::ModbusBackend(const hal::SymbolTable& symbols, IoMap map, Endpoint endpoint, bool lockstep,
                             std::string origin)
    : symbols_(symbols),
      map_(std::move(map)),
      endpoint_(std::move(endpoint)),
      lockstep_(lockstep),
      origin_(std::move(origin)),
      impl_(std::make_unique<Impl>()) {
  if (lockstep_) {
    map_.response_timeout_ms = std::max(map_.response_timeout_ms, kLockstepResponseTimeoutMs);
    map_.watchdog_ms = std::max(map_.watchdog_ms, kLockstepWatchdogMs);
  }
}

ModbusBackend::~ModbusBackend() = default;

Status ModbusBackend::init() {
  try {
    map_.check_covers(symbols_, origin_);
    if (lockstep_ && !map_.lockstep_step) throw ConfigError(origin_ + ": lockstep: missing (needed by --lockstep)");
    auto& I = *impl_;
    std::map<Table, std::vector<std::pair<int, int>>> spans;  // table -> (address, count)
    for (const auto& [name, p] : map_.digital_inputs) {
      auto d = std::make_unique<InPoint>();
      d->p = p;
      spans[p.table].push_back({p.address, 1});
      I.din.push_back(std::move(d));
    }
    for (const auto& [name, p] : map_.analog_inputs) {
      auto d = std::make_unique<InAnalog>();
      d->p = p;
      spans[p.point.table].push_back({p.point.address, registers_of(p.format)});
      I.ain.push_back(std::move(d));
    }
    for (const auto& [name, p] : map_.digital_outputs) {
      auto d = std::make_unique<OutPoint>();
      d->p = p;
      if (const Symbol* s = symbols_.find(name)) d->safe = s->safe_value != 0.0;
      d->v = d->safe;
      I.dout.push_back(std::move(d));
    }
    for (const auto& [name, p] : map_.analog_outputs) {
      auto d = std::make_unique<OutAnalog>();
      d->p = p;
      if (const Symbol* s = symbols_.find(name)) d->safe = s->safe_value;
      d->v = d->safe;
      I.aout.push_back(std::move(d));
    }
    for (const auto& [name, b] : map_.axes) {
      auto a = std::make_unique<RemoteAxis>();
      a->name = name;
      a->block = b;
      spans[b.status.table].push_back({b.status.address, status_block_registers(b.format)});
      I.axes.push_back(std::move(a));
    }
    if (map_.lockstep_ack) spans[map_.lockstep_ack->table].push_back({map_.lockstep_ack->address, 1});
    if (lockstep_ && map_.lockstep_period)
      spans[map_.lockstep_period->table].push_back({map_.lockstep_period->address, 2});
    // Merge into ranges: gaps up to 8 registers / 32 bits are read along rather than split.
    for (auto& [table, v] : spans) {
      std::sort(v.begin(), v.end());
      const bool bits = is_bit(table);
      const int limit = bits ? MODBUS_MAX_READ_BITS : MODBUS_MAX_READ_REGISTERS;
      const int gap = bits ? 32 : 8;
      for (const auto& [addr, n] : v) {
        if (!I.ranges.empty() && I.ranges.back().table == table &&
            addr <= I.ranges.back().start + I.ranges.back().count + gap &&
            addr + n - I.ranges.back().start <= limit) {
          auto& r = I.ranges.back();
          r.count = std::max(r.count, addr + n - r.start);
        } else {
          I.ranges.push_back(ReadRange{table, addr, n, {}, {}});
        }
      }
    }
    for (auto& r : I.ranges) {
      if (is_bit(r.table)) r.bits.assign(static_cast<std::size_t>(r.count), 0);
      else r.regs.assign(static_cast<std::size_t>(r.count), 0);
    }
  } catch (const ConfigError& e) {
    status_ = Status::bad(ErrorKind::config, e.what());
    return status_;
  }
  status_ = Status::good(State::inactive);
  ensure_connected();
  return status_;
}

bool ModbusBackend::connected() const { return impl_->ctx != nullptr; }

bool ModbusBackend::ensure_connected() {
  if (impl_->ctx) return true;
  const auto now = Clock::now();
  if (now < next_connect_) return false;
  modbus_t* ctx = modbus_new_tcp(endpoint_.host.c_str(), endpoint_.port);
  if (!ctx) return false;
  modbus_set_slave(ctx, map_.unit_id);
  const int us = map_.response_timeout_ms * 1000;
  modbus_set_response_timeout(ctx, static_cast<std::uint32_t>(us / 1000000), static_cast<std::uint32_t>(us % 1000000));
  modbus_set_byte_timeout(ctx, static_cast<std::uint32_t>(us / 1000000), static_cast<std::uint32_t>(us % 1000000));
  if (modbus_connect(ctx) == -1) {
    modbus_free(ctx);
    ++stats_.connect_failures;
    backoff_ms_ = backoff_ms_ == 0 ? map_.reconnect_min_ms : std::min(2 * backoff_ms_, map_.reconnect_max_ms);
    next_connect_ = now + std::chrono::milliseconds(backoff_ms_);
    return false;
  }
  ++stats_.connects;
  backoff_ms_ = 0;
  impl_->ctx = ctx;
  ack_known_ = false;
  for (auto& a : impl_->axes) a->synced = a->pending = false;
  log()->info("modbus: connected to {}:{}", endpoint_.host, endpoint_.port);
  return true;
}

void ModbusBackend::drop_link(const char* what) {
  ++stats_.failures;
  log()->warn("modbus: {} failed: {}; link closed", what, modbus_strerror(errno));
  impl_->close();
  for (auto& a : impl_->axes) a->synced = a->pending = false;
  backoff_ms_ = backoff_ms_ == 0 ? map_.reconnect_min_ms : std::min(2 * backoff_ms_, map_.reconnect_max_ms);
  next_connect_ = Clock::now() + std::chrono::milliseconds(backoff_ms_);
}

void ModbusBackend::fail(ErrorKind kind, std::string why) {
  if (status_.state == State::error) return;
  // A configuration error is the caller's to report (one line, exit 2); faults at run time
  // are logged as they happen.
  if (kind != ErrorKind::config) log()->error("modbus: {}", why);
  status_ = Status::bad(kind, std::move(why));
}

bool ModbusBackend::read_inputs() {
  auto& I = *impl_;
  for (auto& r : I.ranges) {
    int rc = -1;
    ++stats_.requests;
    switch (r.table) {
      case Table::discrete_input: rc = modbus_read_input_bits(I.ctx, r.start, r.count, r.bits.data()); break;
      case Table::coil: rc = modbus_read_bits(I.ctx, r.start, r.count, r.bits.data()); break;
      case Table::input_register: rc = modbus_read_input_registers(I.ctx, r.start, r.count, r.regs.data()); break;
      case Table::holding_register: rc = modbus_read_registers(I.ctx, r.start, r.count, r.regs.data()); break;
    }
    if (rc != r.count) {
      if (rc == -1 && errno > MODBUS_ENOBASE && errno < EMBXGTAR + 1) {
        ++stats_.exceptions;
        fail(ErrorKind::device, origin_ + ": device answered " + modbus_strerror(errno) + " reading " +
                                    to_string(r.table) + " " + std::to_string(r.start));
        return false;
      }
      drop_link("read");
      return false;
    }
  }
  return true;
}

void ModbusBackend::read(Duration, Duration period) {
  const auto now = Clock::now();
  const bool up = ensure_connected();
  // In error the inputs are still read once the link is back (a reset button on the device
  // must be seen), but the state stays error, outputs safe, until a fault reset.
  if (up && read_inputs()) {
    last_fresh_ = now;
    ++stats_.exchanges;
    auto& I = *impl_;
    const bool little = map_.word_order_little;
    for (auto& d : I.din) d->v = I.bit(d->p.table, d->p.address);
    for (auto& d : I.ain) {
      std::uint16_t regs[4];
      for (int i = 0; i < registers_of(d->p.format); ++i) regs[i] = I.reg(d->p.point.table, d->p.point.address + i);
      d->v = to_engineering(d->p, decode(regs, d->p.format, little));
    }
    for (auto& a : I.axes) {
      const int n = registers_of(a->block.format);
      std::uint16_t regs[2 + 8];
      for (int i = 0; i < 2 + 2 * n; ++i) regs[i] = I.reg(a->block.status.table, a->block.status.address + i);
      AxisStatus s;
      s.busy = regs[0] & 1u;
      s.done = regs[0] & 2u;
      s.error = regs[0] & 4u;
      s.homed = regs[0] & 8u;
      s.code = static_cast<AxisError>((regs[0] >> 8) & 0xffu);
      a->acked = regs[1];
      if (!a->synced) a->resync(regs[1]);
      else if (a->pending && a->acked == a->sent) a->pending = false;
      s.commanded_position_mm = decode(regs + 2, a->block.format, little);
      s.commanded_speed_mm_s = decode(regs + 2 + n, a->block.format, little);
      a->latched = s;
    }
    if (lockstep_ && map_.lockstep_period) {
      // The server steps its plant by its own period; a controller scanning at another one
      // would run the firmware's timers against a plant that is faster or slower than they.
      const auto at = map_.lockstep_period->address;
      const std::uint32_t server_us = (static_cast<std::uint32_t>(I.reg(Table::input_register, at)) << 16) |
                                      I.reg(Table::input_register, at + 1);
      const auto ours_us = std::chrono::duration_cast<std::chrono::microseconds>(period).count();
      if (server_us != 0 && ours_us > 0 && static_cast<std::int64_t>(server_us) != ours_us)
        fail(ErrorKind::config, origin_ + ": lockstep: the plant-server at " + endpoint_.host + ":" +
                                    std::to_string(endpoint_.port) + " steps its plant by " +
                                    std::to_string(server_us) + " us, this controller scans every " +
                                    std::to_string(ours_us) + " us (scan_period_ms in plc.json)");
    }
    if (map_.lockstep_ack) {
      ack_ = I.reg(map_.lockstep_ack->table, map_.lockstep_ack->address);
      ack_known_ = true;
    }
  }
  if (status_.state == State::active) {
    for (const auto& a : impl_->axes) {
      if (a->pending && now - a->pending_since > std::chrono::milliseconds(map_.watchdog_ms) && last_fresh_ == now)
        fail(ErrorKind::device, origin_ + ": axis " + a->name + ": command set " + std::to_string(a->sent) +
                                    " not acknowledged within " + std::to_string(map_.watchdog_ms) +
                                    " ms (status block +1 still " + std::to_string(a->acked) + ")");
      if (a->queue.size() > kMaxQueuedCommands)
        fail(ErrorKind::device, origin_ + ": axis " + a->name + ": " + std::to_string(a->queue.size()) +
                                    " commands waiting for the controller");
    }
  }
  if (status_.state == State::active && now - last_fresh_ > std::chrono::milliseconds(map_.watchdog_ms)) {
    const auto age = std::chrono::duration_cast<std::chrono::milliseconds>(now - last_fresh_).count();
    if (connected())
      fail(ErrorKind::timeout, origin_ + ": inputs from " + endpoint_.host + ":" + std::to_string(endpoint_.port) +
                                   " are " + std::to_string(age) + " ms old (watchdog " +
                                   std::to_string(map_.watchdog_ms) + " ms)");
    else
      fail(ErrorKind::connection, origin_ + ": link to " + endpoint_.host + ":" + std::to_string(endpoint_.port) +
                                      " down for " + std::to_string(age) + " ms (watchdog " +
                                      std::to_string(map_.watchdog_ms) + " ms)");
  }
}

bool ModbusBackend::write_outputs(bool safe, bool preempt) {
  auto& I = *impl_;
  if (!I.ctx) return false;
  const bool little = map_.word_order_little;
  std::map<int, std::uint8_t> coils;
  std::map<int, std::uint16_t> holding;
  for (auto& d : I.dout) coils[d->p.address] = (safe ? d->safe : d->v) ? 1 : 0;
  for (auto& d : I.aout) {
    std::uint16_t regs[4];
    encode(to_raw(d->p, safe ? d->safe : d->v), d->p.format, little, regs);
    for (int i = 0; i < registers_of(d->p.format); ++i) holding[d->p.point.address + i] = regs[i];
  }
  for (auto& a : I.axes) {
    // Not active: only stop, reset and set_position go out; motion is dropped.
    if (safe)
      a->queue.erase(std::remove_if(a->queue.begin(), a->queue.end(),
                                    [](const AxisCommand& c) { return c.is_motion(); }),
                     a->queue.end());
    if (!a->synced) continue;  // the controller's sequence is not known yet on this link
    stats_.max_axis_queue = std::max<std::uint64_t>(stats_.max_axis_queue, a->queue.size());
    if ((!a->pending || preempt) && !a->queue.empty()) {
      const int count = std::min<int>(kMaxAxisCommands, static_cast<int>(a->queue.size()));
      std::fill(a->regs.begin(), a->regs.end(), std::uint16_t{0});
      a->sent = static_cast<std::uint16_t>(a->sent + 1);
      a->regs[0] = a->sent;
      a->regs[1] = static_cast<std::uint16_t>(count);
      for (int k = 0; k < count; ++k)
        encode_command(a->queue[static_cast<std::size_t>(k)], a->block.format, little,
                       a->regs.data() + command_slot_offset(a->block.format, k));
      a->queue.erase(a->queue.begin(), a->queue.begin() + count);
      a->pending = true;
      a->pending_since = Clock::now();
    }
    const auto& regs = a->regs;
    for (std::size_t i = 0; i < regs.size(); ++i) holding[a->block.command.address + static_cast<int>(i)] = regs[i];
  }

  // Contiguous runs, each one request.
  auto runs = [](const auto& m, int limit) {
    std::vector<std::pair<int, int>> out;  // start, count
    for (const auto& [addr, v] : m) {
      (void)v;
      if (!out.empty() && out.back().first + out.back().second == addr && out.back().second < limit)
        ++out.back().second;
      else
        out.push_back({addr, 1});
    }
    return out;
  };
  for (auto [start, count] : runs(coils, MODBUS_MAX_WRITE_BITS)) {
    std::vector<std::uint8_t> v;
    for (int i = 0; i < count; ++i) v.push_back(coils[start + i]);
    ++stats_.requests;
    if (modbus_write_bits(I.ctx, start, count, v.data()) != count) {
      drop_link("write coils");
      return false;
    }
  }
  auto send = [&](int start, int count) {
    std::vector<std::uint16_t> v;
    for (int i = 0; i < count; ++i) v.push_back(holding.at(start + i));
    ++stats_.requests;
    if (modbus_write_registers(I.ctx, start, count, v.data()) != count) {
      drop_link("write registers");
      return false;
    }
    return true;
  };
  for (auto [start, count] : runs(holding, MODBUS_MAX_WRITE_REGISTERS))
    if (!send(start, count)) return false;
  // The step request goes last, alone: the server advances when it sees it.
  if (lockstep_ && map_.lockstep_step && ack_known_) {
    const int at = map_.lockstep_step->address;
    holding[at] = static_cast<std::uint16_t>(ack_ + 1);
    if (!send(at, 1)) return false;
  }
  return true;
}

void ModbusBackend::write(Duration, Duration) {
  if (!write_outputs(status_.state != State::active)) {
    // Commands that could not be sent are dropped: they would arrive late otherwise.
    for (auto& a : impl_->axes) a->queue.clear();
  }
}

Status ModbusBackend::activate() {
  if (status_.state == State::unconfigured || status_.error == ErrorKind::config) return status_;
  if (status_.state == State::error) return status_;
  next_connect_ = {};
  backoff_ms_ = 0;
  if (!ensure_connected() || !read_inputs()) {
    status_ = Status::bad(ErrorKind::connection, origin_ + ": cannot reach " + endpoint_.host + ":" +
                                                     std::to_string(endpoint_.port));
    return status_;
  }
  status_ = Status::good(State::active);
  last_fresh_ = Clock::now();
  read(Duration{}, Duration{});
  return status_;
}

Status ModbusBackend::deactivate() {
  if (status_.error == ErrorKind::config) return status_;
  for (auto& a : impl_->axes) {
    a->queue.clear();
    a->queue.push_back(AxisCommand::stop(0.0));
  }
  if (impl_->ctx) {
    const bool lock = lockstep_;
    lockstep_ = false;  // a reset must not advance a lockstep plant
    write_outputs(true, /*preempt=*/true);  // the stop replaces a set still pending
    lockstep_ = lock;
  }
  for (auto& a : impl_->axes) a->queue.clear();
  status_ = Status::good(State::inactive);
  return status_;
}

namespace {
template <class V>
auto* find_named(V& v, const auto& names, std::string_view symbol) {
  std::size_t i = 0;
  for (const auto& [name, p] : names) {
    (void)p;
    if (name == symbol) return v[i].get();
    ++i;
  }
  return static_cast<decltype(v[0].get())>(nullptr);
}
}  // namespace

DigitalInput* ModbusBackend::digital_input(std::string_view s) { return find_named(impl_->din, map_.digital_inputs, s); }
DigitalOutput* ModbusBackend::digital_output(std::string_view s) {
  return find_named(impl_->dout, map_.digital_outputs, s);
}
AnalogInput* ModbusBackend::analog_input(std::string_view s) { return find_named(impl_->ain, map_.analog_inputs, s); }
AnalogOutput* ModbusBackend::analog_output(std::string_view s) {
  return find_named(impl_->aout, map_.analog_outputs, s);
}
PulseAxis* ModbusBackend::pulse_axis(std::string_view s) { return find_named(impl_->axes, map_.axes, s); }

}  // namespace rowfeed::hal::modbus_tcp
