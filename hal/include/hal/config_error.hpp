#pragma once
/// \file The one exception type for refused configuration, recipes and commands. The
/// message names the file (or source), the key and what was expected.
#include <stdexcept>
#include <string>

#include <nlohmann/json_fwd.hpp>

namespace rowfeed::hal {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Read and parse a JSON file; throws ConfigError("FILE: …") on a missing file or bad JSON
/// (with line and column).
nlohmann::json load_json_file(const std::string& path);

}  // namespace rowfeed::hal
