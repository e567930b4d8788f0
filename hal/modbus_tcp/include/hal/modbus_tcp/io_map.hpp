#pragma once
/// \file The Modbus I/O map: which coil, discrete input or register carries each symbol.
///
/// JSON form (config/io_map.json):
///   {"unit_id": 1, "response_timeout_ms": 50, "watchdog_ms": 200,
///    "reconnect_min_ms": 20, "reconnect_max_ms": 1000, "word_order": "big",
///    "digital_inputs":  {"I_H_HOME": {"table": "discrete_input", "address": 0}, ...},
///    "digital_outputs": {"Q_ROD_EXTEND": {"table": "coil", "address": 0}, ...},
///    "analog_inputs":   {"AI_ROD_MM": {"table": "input_register", "address": 0,
///                                      "format": "float64", "scale": 1.0, "offset": 0.0}},
///    "analog_outputs":  {},
///    "axes": {"horizontal": {"command": {"table": "holding_register", "address": 0},
///                            "status":  {"table": "input_register", "address": 10},
///                            "format": "float64"}},
///    "lockstep": {"step": {"table": "holding_register", "address": 120},
///                 "ack":  {"table": "input_register", "address": 120}}}
/// Addresses are 0-based protocol addresses (coil 00001 = address 0).
/// Analog: engineering value = raw * scale + offset; formats int16, uint16, float32, float64
/// (floats in IEEE 754, registers most significant word first unless word_order "little").
///
/// Axis command block (registers from `command.address`):
///   +0 sequence (u16, the client increments it for each new set of commands)
///   +1 count of commands in the set (0..kMaxAxisCommands)
///   then per command: op (u16, AxisOp) and 4 parameters (the PulseAxis call's arguments in
///   order, mm / mm/s / mm/s^2), each one `format` value (axis_block.hpp encodes them).
/// Axis status block: +0 status word (bit 0 busy, 1 done, 2 error, 3 homed, bits 8..15 the
///   AxisError code), +1 sequence last executed, then commanded position (mm) and commanded
///   speed (mm/s), each one `format` value.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "hal/axis_command.hpp"
#include "hal/symbol_table.hpp"

namespace rowfeed::hal::modbus_tcp {

enum class Table { coil, discrete_input, holding_register, input_register };
enum class Format { int16, uint16, float32, float64 };
/// The command block's op codes: the shared axis command set (hal/axis_command.hpp).
using AxisOp = hal::AxisCommand::Op;

/// Commands in one axis command set (the block's room).
inline constexpr int kMaxAxisCommands = 2;
/// Commands an axis may have waiting for acknowledged sets before the backend gives up.
inline constexpr std::size_t kMaxQueuedCommands = 64;

struct Point {
  Table table = Table::coil;
  int address = 0;
};

struct AnalogPoint {
  Point point;
  Format format = Format::float32;
  double scale = 1.0;   ///< engineering units per raw count (floats: per unit)
  double offset = 0.0;  ///< engineering value at raw 0
};

struct AxisBlock {
  Point command;  ///< holding registers
  Point status;   ///< input or holding registers
  Format format = Format::float32;
};

/// Registers one value of `f` occupies.
int registers_of(Format f);
/// Registers of an axis command / status block in format `f`.
int command_block_registers(Format f);
int status_block_registers(Format f);

struct IoMap {
  int unit_id = 1;
  int response_timeout_ms = 50;
  int watchdog_ms = 200;     ///< inputs older than this: ErrorKind::timeout
  int reconnect_min_ms = 20;
  int reconnect_max_ms = 1000;
  bool word_order_little = false;
  std::map<std::string, Point, std::less<>> digital_inputs, digital_outputs;
  std::map<std::string, AnalogPoint, std::less<>> analog_inputs, analog_outputs;
  std::map<std::string, AxisBlock, std::less<>> axes;
  std::optional<Point> lockstep_step, lockstep_ack;
  /// Optional: two input registers where the lockstep server publishes the period it steps
  /// its plant by, us (high word first); the client refuses to run at another scan period.
  std::optional<Point> lockstep_period;

  /// Throws ConfigError naming `origin` and the key on a bad entry, a table that does not fit
  /// the direction (an output on a discrete input), or two symbols on one address.
  static IoMap from_json(const nlohmann::json& j, const std::string& origin);
  static IoMap load(const std::filesystem::path& file);
  /// Throws ConfigError when a BOOL I/Q or AIW/AQW symbol of `symbols` has no entry.
  void check_covers(const SymbolTable& symbols, const std::string& origin) const;
};

const char* to_string(Table t);

/// Word codec shared by the client and the server.
void encode(double v, Format f, bool little, std::uint16_t* regs);
double decode(const std::uint16_t* regs, Format f, bool little);
/// Raw <-> engineering with the point's scale (floats are scaled too).
double to_engineering(const AnalogPoint& p, double raw);
double to_raw(const AnalogPoint& p, double value);

}  // namespace rowfeed::hal::modbus_tcp
