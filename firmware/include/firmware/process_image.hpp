#pragma once
/// \file The process image: the I, Q, M and V byte areas of an S7-200 SMART-style CPU plus the
/// analog words AIW/AQW, and the forcing table.
///
/// Byte areas follow S7 addressing: I0.3 is bit 3 of IB0; MW10 covers MB10 (high byte) and
/// MB11 (low byte), MD20 covers MB20..MB23, big-endian. The analog areas hold one double per
/// word address in the symbol's engineering unit (the HAL delivers scaled values), not raw
/// counts.
///
/// Forcing: a forced address reads its forced value whatever the HAL or the program write,
/// and the output binding sends the forced value to the HAL. Forces are re-imposed after
/// every write that touches their bytes, so overlapping reads agree (forcing M10.0 shows in
/// MB10 and MW10). Unforcing leaves the last value in place until the next write.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

#include "hal/clock.hpp"
#include "hal/symbol_table.hpp"

namespace rowfeed::firmware {

using hal::Duration;

class ProcessImage;

/// A BOOL operand bound by symbol name; cheap to copy, valid while its image lives.
/// Assigning one BitRef to another is deleted (it would be ambiguous between rebinding and
/// copying the value): write `a = b.get();`.
class BitRef {
 public:
  /// Throws ConfigError when the address lies outside its area (checked here once, not on
  /// every get and set).
  BitRef(ProcessImage& image, const hal::Address& address);
  BitRef(const BitRef&) = default;
  BitRef& operator=(const BitRef&) = delete;

  bool get() const;  // inline, after ProcessImage
  void set(bool on);
  operator bool() const { return get(); }
  BitRef& operator=(bool on) {
    set(on);
    return *this;
  }
  const hal::Address& address() const { return address_; }

 private:
  ProcessImage* image_;
  hal::Address address_;
  // The bit's byte in a byte area (the areas never move after construction), nullptr on the
  // analog areas, which take ProcessImage's own path.
  std::uint8_t* byte_ = nullptr;
  std::uint8_t mask_ = 0;
};

/// A numeric operand (REAL, analog word, or an integer type read as a number) bound by
/// symbol name. Values are in the symbol's unit; integer types round and saturate on set().
class RealRef {
 public:
  RealRef(ProcessImage& image, const hal::Address& address, hal::DataType type)
      : image_(&image), address_(address), type_(type) {}
  RealRef(const RealRef&) = default;
  RealRef& operator=(const RealRef&) = delete;

  double get() const;
  void set(double value);
  operator double() const { return get(); }
  RealRef& operator=(double value) {
    set(value);
    return *this;
  }
  const hal::Address& address() const { return address_; }
  hal::DataType type() const { return type_; }

 private:
  ProcessImage* image_;
  hal::Address address_;
  hal::DataType type_;
};

/// One entry of the forcing table.
struct ForcedValue {
  hal::Address address;
  double value = 0.0;  ///< 0/1 for bits; the number for words and REALs
  hal::DataType type = hal::DataType::BOOL;  ///< how `value` is stored at `address`
};

class ProcessImage {
 public:
  /// Sizes every area to cover the table's symbols, at least `kMinAreaBytes` each. The table
  /// is copied.
  explicit ProcessImage(const hal::SymbolTable& symbols);
  // BitRef/RealRef point at the image: no copies, no moves.
  ProcessImage(const ProcessImage&) = delete;
  ProcessImage& operator=(const ProcessImage&) = delete;

  static constexpr std::uint32_t kMinAreaBytes = 64;

  // Raw access. Byte/word/dword read at address.byte whatever the address's own width.
  // An address outside its area throws ConfigError naming it. On the analog areas the
  // integer accessors convert the stored value (rounded, saturated; word = INT, dword = DINT).
  bool get_bit(const hal::Address& a) const;
  void set_bit(const hal::Address& a, bool on);
  std::uint8_t get_byte(const hal::Address& a) const;
  void set_byte(const hal::Address& a, std::uint8_t v);
  std::uint16_t get_word(const hal::Address& a) const;  ///< big-endian: byte n is the high byte
  void set_word(const hal::Address& a, std::uint16_t v);
  std::uint32_t get_dword(const hal::Address& a) const;
  void set_dword(const hal::Address& a, std::uint32_t v);

  /// The operand as a number, typed by its width: bit 0/1, byte unsigned, word INT (signed),
  /// dword REAL (IEEE 754 single); analog areas: the stored engineering value.
  double get_real(const hal::Address& a) const;
  void set_real(const hal::Address& a, double v);

  /// The operand as a number, typed by `type` (INT/DINT signed, WORD/DWORD/BYTE unsigned,
  /// REAL a float). set_typed rounds and saturates integers.
  double get_typed(const hal::Address& a, hal::DataType type) const;
  void set_typed(const hal::Address& a, hal::DataType type, double v);
  double get_value(const hal::Symbol& s) const { return get_typed(s.address, s.type); }
  void set_value(const hal::Symbol& s, double v) { set_typed(s.address, s.type, v); }

  /// Force `a` to `value` (bits: value != 0). Words and dwords are stored by the type of the
  /// symbol at that address, or by width (word INT, dword REAL; analog words REAL) when no
  /// symbol names it.
  /// Forcing an address again replaces its value.
  void force(const hal::Address& a, double value);
  void force(std::string_view symbol, double value);  ///< throws ConfigError if unknown
  void unforce(const hal::Address& a);
  void unforce_all();
  bool is_forced(const hal::Address& a) const;  ///< this exact address is in the table
  std::optional<double> forced_value(const hal::Address& a) const;
  const std::vector<ForcedValue>& forced() const { return forced_; }

  const hal::SymbolTable& symbols() const { return symbols_; }
  /// Throws ConfigError "unknown symbol X; nearest: ..." or when X is not a BOOL.
  BitRef bit(std::string_view symbol);
  /// Throws ConfigError when unknown or a BOOL.
  RealRef real(std::string_view symbol);

  std::uint32_t area_size(hal::Area area) const {  ///< bytes
    const auto i = static_cast<std::size_t>(area);
    return static_cast<std::uint32_t>(i < 4 ? bytes_[i].size() : i < 6 ? analog_[i - 4].size() : 0);
  }
  /// Every area to 0 (a cold restart); forces are re-imposed.
  void clear();

 private:
  bool is_analog(hal::Area a) const {
    return a == hal::Area::analog_input || a == hal::Area::analog_output;
  }
  // Every bit the scan touches passes here: inline, with the throw out of line.
  void check(const hal::Address& a, std::uint32_t bytes) const {
    const std::uint64_t size = area_size(a.area);
    const std::uint64_t need = is_analog(a.area) ? 1 : bytes;
    if (static_cast<std::uint64_t>(a.byte) + need > size || a.bit > 7) outside(a, size);
  }
  [[noreturn]] void outside(const hal::Address& a, std::uint64_t size) const;
  // A non-analog BOOL at a checked address.
  void write_bit(const hal::Address& a, bool on) {
    auto& byte = bytes_[static_cast<std::size_t>(a.area)][a.byte];
    const auto mask = static_cast<std::uint8_t>(1u << a.bit);
    byte = on ? static_cast<std::uint8_t>(byte | mask) : static_cast<std::uint8_t>(byte & ~mask);
  }
  std::uint64_t read_uint(const hal::Address& a, std::uint32_t bytes) const;
  void write_uint(const hal::Address& a, std::uint32_t bytes, std::uint64_t v);
  void write_raw(const hal::Address& a, hal::DataType type, double v);
  void reimpose(hal::Area area, std::uint32_t first, std::uint32_t bytes);

  hal::SymbolTable symbols_;
  std::vector<std::uint8_t> bytes_[4];  // I, Q, M, V
  std::vector<double> analog_[2];       // AIW, AQW, indexed by byte address
  std::vector<ForcedValue> forced_;

  friend class BitRef;
};

// The scan reads and writes its bits through these: inline, on the byte found at binding.
inline bool BitRef::get() const { return byte_ ? (*byte_ & mask_) != 0 : image_->get_bit(address_); }
inline void BitRef::set(bool on) {
  // A force on any address may cover this bit: then the image's own path re-imposes it.
  if (byte_ && image_->forced_.empty())
    *byte_ = on ? static_cast<std::uint8_t>(*byte_ | mask_) : static_cast<std::uint8_t>(*byte_ & ~mask_);
  else
    image_->set_bit(address_, on);
}

}  // namespace rowfeed::firmware
