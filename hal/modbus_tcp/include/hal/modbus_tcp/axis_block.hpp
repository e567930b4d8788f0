#pragma once
/// \file An AxisCommand in the Modbus axis command block (io_map.hpp, docs/modbus.md): one
/// slot is the op code (u16) then p1..p4, AxisCommand::params(), each one `format` value.
/// The client (ModbusBackend) encodes, the plant-server decodes.
#include <cstdint>

#include "hal/axis_command.hpp"
#include "hal/modbus_tcp/io_map.hpp"

namespace rowfeed::hal::modbus_tcp {

/// Registers one command slot occupies in format `f`.
int command_slot_registers(Format f);
/// Offset of slot k (0 .. kMaxAxisCommands - 1) from the start of the command block (after
/// the sequence and count words).
int command_slot_offset(Format f, int k);
/// Writes `c` into the slot at `slot` (command_slot_registers(f) registers).
void encode_command(const AxisCommand& c, Format f, bool little, std::uint16_t* slot);
/// Reads the slot at `slot`; an unknown op code gives AxisCommand::Op::none.
AxisCommand decode_command(const std::uint16_t* slot, Format f, bool little);

}  // namespace rowfeed::hal::modbus_tcp
