#pragma once
/// \file The one exception type for refused configuration, recipes and commands, and the one
/// way a configuration file is read from disk. Every message names the file (or source), the
/// key and what was expected.
#include <stdexcept>
#include <string>

#include <nlohmann/json_fwd.hpp>

namespace rowfeed {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Read and parse a JSON file. Throws ConfigError naming the file: "FILE: cannot open file",
/// "FILE: is a directory, not a file", "FILE: cannot read file", "FILE:LINE:COL: not valid
/// JSON (…)", or "FILE: number out of range (…)" for a number JSON cannot hold (1e999).
nlohmann::json load_json_file(const std::string& path);

}  // namespace rowfeed
