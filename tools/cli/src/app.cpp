#include "tools/cli/app.hpp"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>


namespace rowfeed::tools {

namespace {

std::string fmt(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", x);
  return b;
}

std::string unit_text(const std::string& unit) { return unit.empty() ? "" : " " + unit; }

// "" or why `text` is not a finite number in [min, max].
std::string check_number(const std::string& text, double min, double max, const std::string& unit, double* out) {
  const std::string range = "[" + fmt(min) + ", " + fmt(max) + "]" + unit_text(unit);
  if (text.empty()) return "expected a number in " + range + ", got an empty value";
  // Decimal only: strtod would also take hexadecimal (0x18 = 24).
  if (text.find_first_of("xX") != std::string::npos)
    return "'" + text + "' is not a decimal number (expected one in " + range + ")";
  char* end = nullptr;
  errno = 0;
  const double x = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0' || text.find_first_of(" \t") != std::string::npos)
    return "'" + text + "' is not a number (expected one in " + range + ")";
  if (!std::isfinite(x) || errno == ERANGE) return text + " is not a finite number (expected one in " + range + ")";
  if (x < min || x > max) return text + " not in " + range;
  if (out) *out = x;
  return {};
}

}  // namespace

CLI::Validator number_in(double min, double max, const std::string& unit) {
  return CLI::Validator(
      [min, max, unit](std::string& text) { return check_number(text, min, max, unit, nullptr); },
      "NUMBER in [" + fmt(min) + ", " + fmt(max) + "]" + unit_text(unit));
}

CLI::Validator integer_in(long long min, long long max, const std::string& unit) {
  const std::string range = std::to_string(min) + ".." + std::to_string(max) + unit_text(unit);
  return CLI::Validator(
      [min, max, range](std::string& text) -> std::string {
        std::size_t k = text.size() > 1 && text[0] == '-' ? 1 : 0;
        const bool digits = k < text.size() && text.find_first_not_of("0123456789", k) == std::string::npos;
        if (!digits) return "'" + text + "' is not a whole number (expected " + range + ")";
        errno = 0;
        const long long v = std::strtoll(text.c_str(), nullptr, 10);
        if (errno == ERANGE || v < min || v > max) return text + " not in " + range;
        return {};
      },
      "INT in " + range);
}

CLI::Validator seed_value() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        const bool digits = !text.empty() && text.find_first_not_of("0123456789") == std::string::npos;
        errno = 0;
        if (digits) (void)std::strtoull(text.c_str(), nullptr, 10);
        if (!digits || errno == ERANGE) return "'" + text + "' is not a seed (a whole number 0..18446744073709551615)";
        return {};
      },
      "SEED 0..2^64-1");
}

CLI::Option* add_number_list(CLI::App& cmd, const std::string& name, std::vector<double>& out,
                             const std::string& help, double min, double max, const std::string& unit) {
  std::string shown;
  for (double x : out) shown += (shown.empty() ? "" : ",") + fmt(x);
  auto parse = [min, max, unit](const std::string& text, std::vector<double>* values) -> std::string {
    std::vector<double> v;
    std::size_t start = 0;
    for (;;) {
      const std::size_t comma = text.find(',', start);
      const std::string item = text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
      double x = 0;
      if (std::string why = check_number(item, min, max, unit, &x); !why.empty())
        return "item " + std::to_string(v.size() + 1) + " of '" + text + "': " + why;
      v.push_back(x);
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    if (values) *values = std::move(v);
    return {};
  };
  return cmd
      .add_option_function<std::string>(
          name, [&out, parse](const std::string& text) { parse(text, &out); }, help)
      ->check(CLI::Validator([parse](std::string& text) { return parse(text, nullptr); },
                             "N[,N...] in [" + fmt(min) + ", " + fmt(max) + "]" + unit_text(unit)))
      ->default_str(shown);
}

void add_common_options(CLI::App& cmd, CommonOptions& o) {
  cmd.add_option("--config-dir", o.config_dir, "folder with symbols.json, sim.json, machine.json")
      ->capture_default_str()
      ->each([&o](const std::string&) { o.config_dir_given = true; });
  cmd.add_option("--log-level", o.log_level, "trace, debug, info, warn, error, off")
      ->capture_default_str()
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}));
}

void apply_log_level(const std::string& level) {
  // One logger per layer; libraries look theirs up by name.
  for (const char* layer : {"firmware", "hal", "plant", "sequences", "tools"}) {
    auto log = spdlog::get(layer);
    if (!log) log = spdlog::stderr_color_mt(layer);
    log->set_level(spdlog::level::from_str(level));
  }
}

std::string shown_config_dir(const CommonOptions& o) {
  return !o.config_dir_given && o.config_dir == ROWFEED_CONFIG_DIR ? std::string("config") : o.config_dir;
}

std::string shown_config_file(const CommonOptions& o, const std::string& name) {
  return (std::filesystem::path(shown_config_dir(o)) / name).string();
}

void add_backend_options(CLI::App& cmd, rig::BackendChoice& b, bool lockstep_flag) {
  const std::vector<std::string> kinds(std::begin(rig::BackendChoice::kinds), std::end(rig::BackendChoice::kinds));
  cmd.add_option("--hal", b.hal, "backend: sim or modbus")->check(CLI::IsMember(kinds))->capture_default_str();
  cmd.add_option("--endpoint", b.endpoint, "modbus: the server's HOST:PORT")->capture_default_str();
  cmd.add_option("--io-map", b.io_map, "modbus: I/O map JSON (default: config/io_map.json)");
  if (lockstep_flag)
    cmd.add_flag("--lockstep", b.lockstep, "modbus: step the server's plant once per scan (deterministic)");
  cmd.add_option("--connect-timeout", b.connect_timeout_s, "modbus: seconds to wait for the server at start")
      ->check(number_in(0.0, 3600.0, "s"))
      ->capture_default_str();
}

}  // namespace rowfeed::tools
