#include "hal/config_error.hpp"

#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

namespace rowfeed::hal {

nlohmann::json load_json_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot open file");
  std::stringstream text;
  text << in.rdbuf();
  try {
    return nlohmann::json::parse(text.str());
  } catch (const nlohmann::json::parse_error& e) {
    // e.byte is the offset; turn it into line:column for a person.
    const std::string s = text.str();
    std::size_t line = 1, col = 1;
    for (std::size_t i = 0; i + 1 < e.byte && i < s.size(); ++i) {
      if (s[i] == '\n') { ++line; col = 1; } else { ++col; }
    }
    throw ConfigError(path + ":" + std::to_string(line) + ":" + std::to_string(col) +
                      ": not valid JSON");
  }
}

}  // namespace rowfeed::hal
