#pragma once
// Temporary folders, whole-file reads and the built `rowfeed` program, for tests of the tools.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace rowfeed::test {

/// A folder of this test process: $TMPDIR/rowfeed_NAME_PID, created.
inline std::filesystem::path temp_dir(const std::string& name) {
  const auto d = std::filesystem::temp_directory_path() / ("rowfeed_" + name + "_" + std::to_string(getpid()));
  std::filesystem::create_directories(d);
  return d;
}

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

/// The exit code of `rowfeed ARGS` (the built program) with the repo's configuration (unless
/// `with_config` is false: commands that read none, such as merge), its stdout and stderr
/// together in `out`.
inline int run_rowfeed(const std::string& args, std::string* out = nullptr, bool with_config = true) {
  const std::string log = (temp_dir("cli") / "out.txt").string();
  const std::string cmd = ROWFEED_BINARY_DIR "/tools/rowfeed " + args +
                          (with_config ? " --config-dir " ROWFEED_SOURCE_DIR "/config" : "") + " >'" + log + "' 2>&1";
  const int st = std::system(cmd.c_str());
  if (out) *out = slurp(log);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

}  // namespace rowfeed::test
