#include "firmware/process_image.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <string>

#include "common/config_error.hpp"

namespace rowfeed::firmware {
namespace {

std::uint32_t width_bytes(hal::Width w) {
  switch (w) {
    case hal::Width::bit:
    case hal::Width::byte: return 1;
    case hal::Width::word: return 2;
    case hal::Width::dword: return 4;
  }
  return 1;
}

std::uint32_t type_bytes(hal::DataType t) {
  switch (t) {
    case hal::DataType::BOOL:
    case hal::DataType::BYTE: return 1;
    case hal::DataType::WORD:
    case hal::DataType::INT: return 2;
    case hal::DataType::DWORD:
    case hal::DataType::DINT:
    case hal::DataType::REAL: return 4;
  }
  return 1;
}

// How an address is read as a number when no symbol says otherwise.
hal::DataType default_type(hal::Width w) {
  switch (w) {
    case hal::Width::bit: return hal::DataType::BOOL;
    case hal::Width::byte: return hal::DataType::BYTE;
    case hal::Width::word: return hal::DataType::INT;
    case hal::Width::dword: return hal::DataType::REAL;
  }
  return hal::DataType::BOOL;
}

// Round half away from zero and clamp to T; NaN -> 0. std::round is exact and portable.
template <class T>
T saturate(double v) {
  if (std::isnan(v)) return T{0};
  const double r = std::round(v);
  constexpr double lo = static_cast<double>(std::numeric_limits<T>::min());
  constexpr double hi = static_cast<double>(std::numeric_limits<T>::max());
  if (r <= lo) return std::numeric_limits<T>::min();
  if (r >= hi) return std::numeric_limits<T>::max();
  return static_cast<T>(r);
}

int area_index(hal::Area a) { return static_cast<int>(a); }

const char* area_name(hal::Area a) {
  switch (a) {
    case hal::Area::input: return "I";
    case hal::Area::output: return "Q";
    case hal::Area::marker: return "M";
    case hal::Area::variable: return "V";
    case hal::Area::analog_input: return "AI";
    case hal::Area::analog_output: return "AQ";
  }
  return "?";
}

bool same_operand(const hal::Address& a, const hal::Address& b) {
  return a.area == b.area && a.width == b.width && a.byte == b.byte &&
         (a.width != hal::Width::bit || a.bit == b.bit);
}

}  // namespace

BitRef::BitRef(ProcessImage& image, const hal::Address& address) : image_(&image), address_(address) {
  image.check(address, 1);
  if (!image.is_analog(address.area)) {
    byte_ = &image.bytes_[static_cast<std::size_t>(address.area)][address.byte];
    mask_ = static_cast<std::uint8_t>(1u << address.bit);
  }
}

double RealRef::get() const { return image_->get_typed(address_, type_); }
void RealRef::set(double value) { image_->set_typed(address_, type_, value); }

ProcessImage::ProcessImage(const hal::SymbolTable& symbols) : symbols_(symbols) {
  std::uint32_t need[6] = {kMinAreaBytes, kMinAreaBytes, kMinAreaBytes,
                           kMinAreaBytes, kMinAreaBytes, kMinAreaBytes};
  for (const auto& s : symbols_.symbols()) {
    const auto end = s.address.byte + std::max(width_bytes(s.address.width), type_bytes(s.type));
    auto& n = need[area_index(s.address.area)];
    n = std::max(n, end);
  }
  for (int i = 0; i < 4; ++i) bytes_[i].assign(need[i], 0);
  for (int i = 0; i < 2; ++i) analog_[i].assign(need[4 + i], 0.0);
}

void ProcessImage::outside(const hal::Address& a, std::uint64_t size) const {
  throw rowfeed::ConfigError("address " + a.str() + " is outside the " + area_name(a.area) + " area (" +
                             std::to_string(size) + " bytes)");
}

std::uint64_t ProcessImage::read_uint(const hal::Address& a, std::uint32_t bytes) const {
  const auto& area = bytes_[area_index(a.area)];
  std::uint64_t v = 0;
  for (std::uint32_t i = 0; i < bytes; ++i) v = (v << 8) | area[a.byte + i];
  return v;
}

void ProcessImage::write_uint(const hal::Address& a, std::uint32_t bytes, std::uint64_t v) {
  auto& area = bytes_[area_index(a.area)];
  for (std::uint32_t i = 0; i < bytes; ++i) {
    area[a.byte + bytes - 1 - i] = static_cast<std::uint8_t>(v & 0xFFu);
    v >>= 8;
  }
}

bool ProcessImage::get_bit(const hal::Address& a) const {
  check(a, 1);
  if (is_analog(a.area)) return analog_[area_index(a.area) - 4][a.byte] != 0.0;
  return ((bytes_[area_index(a.area)][a.byte] >> a.bit) & 1u) != 0;
}

void ProcessImage::set_bit(const hal::Address& a, bool on) {
  hal::Address b = a;
  b.width = hal::Width::bit;
  if (is_analog(a.area)) {
    set_typed(b, hal::DataType::BOOL, on ? 1.0 : 0.0);
    return;
  }
  // set_typed's BOOL case without its conversions: the input image is written every scan.
  check(b, 1);
  write_bit(b, on);
  if (!forced_.empty()) reimpose(a.area, a.byte, 1);
}

std::uint8_t ProcessImage::get_byte(const hal::Address& a) const {
  check(a, 1);
  if (is_analog(a.area)) return saturate<std::uint8_t>(analog_[area_index(a.area) - 4][a.byte]);
  return static_cast<std::uint8_t>(read_uint(a, 1));
}

void ProcessImage::set_byte(const hal::Address& a, std::uint8_t v) {
  set_typed(a, hal::DataType::BYTE, v);
}

std::uint16_t ProcessImage::get_word(const hal::Address& a) const {
  check(a, 2);
  if (is_analog(a.area)) {
    return static_cast<std::uint16_t>(saturate<std::int16_t>(analog_[area_index(a.area) - 4][a.byte]));
  }
  return static_cast<std::uint16_t>(read_uint(a, 2));
}

void ProcessImage::set_word(const hal::Address& a, std::uint16_t v) {
  if (is_analog(a.area)) {
    set_typed(a, hal::DataType::INT, static_cast<std::int16_t>(v));
  } else {
    set_typed(a, hal::DataType::WORD, v);
  }
}

std::uint32_t ProcessImage::get_dword(const hal::Address& a) const {
  check(a, 4);
  if (is_analog(a.area)) {
    return static_cast<std::uint32_t>(saturate<std::int32_t>(analog_[area_index(a.area) - 4][a.byte]));
  }
  return static_cast<std::uint32_t>(read_uint(a, 4));
}

void ProcessImage::set_dword(const hal::Address& a, std::uint32_t v) {
  if (is_analog(a.area)) {
    set_typed(a, hal::DataType::DINT, static_cast<std::int32_t>(v));
  } else {
    set_typed(a, hal::DataType::DWORD, v);
  }
}

double ProcessImage::get_real(const hal::Address& a) const {
  return get_typed(a, is_analog(a.area) ? hal::DataType::REAL : default_type(a.width));
}

void ProcessImage::set_real(const hal::Address& a, double v) {
  set_typed(a, is_analog(a.area) ? hal::DataType::REAL : default_type(a.width), v);
}

double ProcessImage::get_typed(const hal::Address& a, hal::DataType type) const {
  const std::uint32_t n = type_bytes(type);
  check(a, n);
  if (is_analog(a.area)) {
    const double v = analog_[area_index(a.area) - 4][a.byte];
    return type == hal::DataType::BOOL ? (v != 0.0 ? 1.0 : 0.0) : v;
  }
  switch (type) {
    case hal::DataType::BOOL: return get_bit(a) ? 1.0 : 0.0;
    case hal::DataType::BYTE:
    case hal::DataType::WORD:
    case hal::DataType::DWORD: return static_cast<double>(read_uint(a, n));
    case hal::DataType::INT:
      return static_cast<std::int16_t>(static_cast<std::uint16_t>(read_uint(a, 2)));
    case hal::DataType::DINT:
      return static_cast<std::int32_t>(static_cast<std::uint32_t>(read_uint(a, 4)));
    case hal::DataType::REAL:
      return std::bit_cast<float>(static_cast<std::uint32_t>(read_uint(a, 4)));
  }
  return 0.0;
}

void ProcessImage::set_typed(const hal::Address& a, hal::DataType type, double v) {
  write_raw(a, type, v);
  if (!forced_.empty()) reimpose(a.area, a.byte, type_bytes(type));
}

void ProcessImage::write_raw(const hal::Address& a, hal::DataType type, double v) {
  const std::uint32_t n = type_bytes(type);
  check(a, n);
  if (is_analog(a.area)) {
    double& cell = analog_[area_index(a.area) - 4][a.byte];
    switch (type) {
      case hal::DataType::BOOL: cell = v != 0.0 ? 1.0 : 0.0; break;
      case hal::DataType::REAL: cell = v; break;
      case hal::DataType::BYTE: cell = saturate<std::uint8_t>(v); break;
      case hal::DataType::WORD: cell = saturate<std::uint16_t>(v); break;
      case hal::DataType::INT: cell = saturate<std::int16_t>(v); break;
      case hal::DataType::DWORD: cell = saturate<std::uint32_t>(v); break;
      case hal::DataType::DINT: cell = saturate<std::int32_t>(v); break;
    }
    return;
  }
  switch (type) {
    case hal::DataType::BOOL: write_bit(a, v != 0.0); break;
    case hal::DataType::BYTE: write_uint(a, 1, saturate<std::uint8_t>(v)); break;
    case hal::DataType::WORD: write_uint(a, 2, saturate<std::uint16_t>(v)); break;
    case hal::DataType::INT:
      write_uint(a, 2, static_cast<std::uint16_t>(saturate<std::int16_t>(v)));
      break;
    case hal::DataType::DWORD: write_uint(a, 4, saturate<std::uint32_t>(v)); break;
    case hal::DataType::DINT:
      write_uint(a, 4, static_cast<std::uint32_t>(saturate<std::int32_t>(v)));
      break;
    case hal::DataType::REAL:
      write_uint(a, 4, std::bit_cast<std::uint32_t>(static_cast<float>(v)));
      break;
  }
}

void ProcessImage::reimpose(hal::Area area, std::uint32_t first, std::uint32_t bytes) {
  const std::uint32_t last = first + bytes;  // exclusive
  for (const auto& f : forced_) {
    if (f.address.area != area) continue;
    const std::uint32_t f_first = f.address.byte;
    const std::uint32_t f_last = f_first + type_bytes(f.type);
    if (f_first < last && first < f_last) write_raw(f.address, f.type, f.value);
  }
}

void ProcessImage::force(const hal::Address& a, double value) {
  hal::DataType type = is_analog(a.area) && a.width != hal::Width::bit ? hal::DataType::REAL
                                                                       : default_type(a.width);
  if (a.width != hal::Width::bit) {
    if (const hal::Symbol* s = symbols_.find(a); s != nullptr && s->type != hal::DataType::BOOL) {
      type = s->type;
    }
  }
  check(a, type_bytes(type));
  std::erase_if(forced_, [&](const ForcedValue& f) { return same_operand(f.address, a); });
  if (type == hal::DataType::BOOL) value = value != 0.0 ? 1.0 : 0.0;
  forced_.push_back(ForcedValue{a, value, type});
  reimpose(a.area, a.byte, type_bytes(type));
}

void ProcessImage::force(std::string_view symbol, double value) {
  force(symbols_.at(symbol).address, value);
}

void ProcessImage::unforce(const hal::Address& a) {
  std::erase_if(forced_, [&](const ForcedValue& f) { return same_operand(f.address, a); });
}

void ProcessImage::unforce_all() { forced_.clear(); }

bool ProcessImage::is_forced(const hal::Address& a) const {
  return std::any_of(forced_.begin(), forced_.end(),
                     [&](const ForcedValue& f) { return same_operand(f.address, a); });
}

std::optional<double> ProcessImage::forced_value(const hal::Address& a) const {
  for (const auto& f : forced_) {
    if (same_operand(f.address, a)) return f.value;
  }
  return std::nullopt;
}

BitRef ProcessImage::bit(std::string_view symbol) {
  const hal::Symbol& s = symbols_.at(symbol);
  if (s.type != hal::DataType::BOOL || s.address.width != hal::Width::bit) {
    throw rowfeed::ConfigError("symbol " + s.name + " is " + hal::to_string(s.type) + " at " +
                           s.address.str() + ", not a BOOL bit; use real()");
  }
  return BitRef(*this, s.address);
}

RealRef ProcessImage::real(std::string_view symbol) {
  const hal::Symbol& s = symbols_.at(symbol);
  if (s.type == hal::DataType::BOOL) {
    throw rowfeed::ConfigError("symbol " + s.name + " is a BOOL at " + s.address.str() +
                           ", not a number; use bit()");
  }
  return RealRef(*this, s.address, s.type);
}

void ProcessImage::clear() {
  for (auto& area : bytes_) std::fill(area.begin(), area.end(), std::uint8_t{0});
  for (auto& area : analog_) std::fill(area.begin(), area.end(), 0.0);
  for (const auto& f : forced_) write_raw(f.address, f.type, f.value);
}

}  // namespace rowfeed::firmware
