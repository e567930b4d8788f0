#include "common/config_error.hpp"

#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

namespace rowfeed {

nlohmann::json load_json_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw ConfigError(path + ": is a directory, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path + ": cannot open file");
  std::stringstream text;
  text << in.rdbuf();
  if (in.bad()) throw ConfigError(path + ": cannot read file");
  const std::string s = text.str();
  try {
    return nlohmann::json::parse(s);
  } catch (const nlohmann::json::parse_error& e) {
    // e.byte is the 1-based offset of the offending character; turn it into line:column.
    std::size_t line = 1, col = 1;
    for (std::size_t i = 0; i + 1 < e.byte && i < s.size(); ++i) {
      if (s[i] == '\n') {
        ++line;
        col = 1;
      } else {
        ++col;
      }
    }
    std::string why = e.what();  // "[json.exception.parse_error.101] parse error at line 1, …: WHAT"
    if (auto k = why.rfind(": "); k != std::string::npos) why = why.substr(k + 2);
    throw ConfigError(path + ":" + std::to_string(line) + ":" + std::to_string(col) + ": not valid JSON (" +
                      why + ")");
  } catch (const nlohmann::json::exception& e) {
    // out_of_range 406: a number JSON text may hold but a double may not (1e999).
    std::string why = e.what();
    if (auto k = why.find("] "); k != std::string::npos) why = why.substr(k + 2);
    throw ConfigError(path + ": " + why);
  }
}

}  // namespace rowfeed
