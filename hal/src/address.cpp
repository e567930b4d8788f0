#include "hal/address.hpp"

#include <cctype>
#include <charconv>

namespace rowfeed::hal {

namespace {

struct Prefix {
  std::string_view text;
  Area area;
  Width width;
};

// Longest prefixes first so that "AIW" is not read as "A…".
constexpr Prefix kPrefixes[] = {
    {"AIW", Area::analog_input, Width::word}, {"AQW", Area::analog_output, Width::word},
    {"IB", Area::input, Width::byte},         {"IW", Area::input, Width::word},
    {"ID", Area::input, Width::dword},        {"QB", Area::output, Width::byte},
    {"QW", Area::output, Width::word},        {"QD", Area::output, Width::dword},
    {"MB", Area::marker, Width::byte},        {"MW", Area::marker, Width::word},
    {"MD", Area::marker, Width::dword},       {"VB", Area::variable, Width::byte},
    {"VW", Area::variable, Width::word},      {"VD", Area::variable, Width::dword},
    {"I", Area::input, Width::bit},           {"Q", Area::output, Width::bit},
    {"M", Area::marker, Width::bit},          {"V", Area::variable, Width::bit},
};

const char* area_letter(Area a) {
  switch (a) {
    case Area::input: return "I";
    case Area::output: return "Q";
    case Area::marker: return "M";
    case Area::variable: return "V";
    case Area::analog_input: return "AI";
    case Area::analog_output: return "AQ";
  }
  return "?";
}

bool fail(std::string* why, std::string text) {
  if (why) *why = std::move(text);
  return false;
}

bool parse_uint(std::string_view s, std::uint32_t& out) {
  if (s.empty()) return false;
  for (char c : s)
    if (!std::isdigit(static_cast<unsigned char>(c))) return false;
  auto r = std::from_chars(s.data(), s.data() + s.size(), out);
  return r.ec == std::errc{} && r.ptr == s.data() + s.size();
}

}  // namespace

std::uint32_t Address::size_bytes() const {
  switch (width) {
    case Width::bit:
    case Width::byte: return 1;
    case Width::word: return 2;
    case Width::dword: return 4;
  }
  return 1;
}

std::string Address::str() const {
  std::string s = area_letter(area);
  switch (width) {
    case Width::bit: return s + std::to_string(byte) + "." + std::to_string(bit);
    case Width::byte: s += "B"; break;
    case Width::word: s += "W"; break;
    case Width::dword: s += "D"; break;
  }
  return s + std::to_string(byte);
}

std::optional<Address> parse_address(std::string_view text, std::string* why) {
  std::string up(text);
  for (char& c : up) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  std::string_view t(up);
  for (const Prefix& p : kPrefixes) {
    if (t.substr(0, p.text.size()) != p.text) continue;
    std::string_view rest = t.substr(p.text.size());
    Address a;
    a.area = p.area;
    a.width = p.width;
    if (p.width == Width::bit) {
      auto dot = rest.find('.');
      std::uint32_t bit = 0;
      if (dot == std::string_view::npos || !parse_uint(rest.substr(0, dot), a.byte) ||
          !parse_uint(rest.substr(dot + 1), bit)) {
        fail(why, "'" + std::string(text) + "': a bit address is AREA BYTE.BIT, e.g. I0.3");
        return std::nullopt;
      }
      if (bit > 7) {
        fail(why, "'" + std::string(text) + "': bit must be 0..7");
        return std::nullopt;
      }
      a.bit = static_cast<std::uint8_t>(bit);
    } else if (!parse_uint(rest, a.byte)) {
      fail(why, "'" + std::string(text) + "': expected a byte offset after " +
                    std::string(p.text));
      return std::nullopt;
    }
    if ((p.area == Area::analog_input || p.area == Area::analog_output) && a.byte % 2 != 0) {
      fail(why, "'" + std::string(text) + "': analog words start on even bytes");
      return std::nullopt;
    }
    if (a.byte > 65535) {
      fail(why, "'" + std::string(text) + "': byte offset beyond 65535");
      return std::nullopt;
    }
    return a;
  }
  fail(why, "'" + std::string(text) +
                "': not an S7 address (I, Q, M, V bits; IB/IW/ID, QB.., MB.., VB..; AIW, AQW)");
  return std::nullopt;
}

}  // namespace rowfeed::hal
