#include "hal/modbus_tcp/axis_block.hpp"

namespace rowfeed::hal::modbus_tcp {

int command_slot_registers(Format f) { return 1 + AxisCommand::kParams * registers_of(f); }

int command_slot_offset(Format f, int k) { return 2 + k * command_slot_registers(f); }

void encode_command(const AxisCommand& c, Format f, bool little, std::uint16_t* slot) {
  const int n = registers_of(f);
  slot[0] = static_cast<std::uint16_t>(c.op);
  const auto p = c.params();
  for (int i = 0; i < AxisCommand::kParams; ++i) encode(p[static_cast<std::size_t>(i)], f, little, slot + 1 + i * n);
}

AxisCommand decode_command(const std::uint16_t* slot, Format f, bool little) {
  const int n = registers_of(f);
  std::array<double, AxisCommand::kParams> p{};
  for (int i = 0; i < AxisCommand::kParams; ++i) p[static_cast<std::size_t>(i)] = decode(slot + 1 + i * n, f, little);
  return AxisCommand::from_params(slot[0], p);
}

}  // namespace rowfeed::hal::modbus_tcp
