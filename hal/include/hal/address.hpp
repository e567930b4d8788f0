#pragma once
/// \file S7-style operand addresses: I0.0, Q0.1, M10.3, MB4, MW10, MD20, VB0, VW100, VD200,
/// AIW16, AQW32. An address names bytes of an area; a bit address also names the bit 0..7.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace rowfeed::hal {

enum class Area { input, output, marker, variable, analog_input, analog_output };
enum class Width { bit, byte, word, dword };

struct Address {
  Area area = Area::marker;
  Width width = Width::bit;
  std::uint32_t byte = 0;  ///< first byte in the area
  std::uint8_t bit = 0;    ///< 0..7, only for Width::bit

  /// Bytes the operand covers (a bit counts as its byte).
  std::uint32_t size_bytes() const;
  std::string str() const;  ///< canonical text, e.g. "I0.3", "VW100"
  friend bool operator==(const Address&, const Address&) = default;
};

/// Parse an address; std::nullopt and a reason in `why` when the text is not one.
std::optional<Address> parse_address(std::string_view text, std::string* why = nullptr);

}  // namespace rowfeed::hal
