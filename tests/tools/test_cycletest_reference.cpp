// The cycle test's JSON report, byte for byte, against the reference result kept in
// tests/data/cycletest_72_seed1.json: the same configuration and seed give the same report,
// so a change that is meant to move no number (a refactoring, a new layout) is checked to
// move none. The run goes through the CLI's own code path (`rowfeed cycletest` registered on
// a CLI::App and parsed), as the program runs it.
//
// A change that alters results on purpose (a model, a recipe, the configuration, the JSON's
// form) regenerates the reference deliberately, and says so in its commit message:
//
//   build/tools/rowfeed cycletest --tray 72 --rates 16,20,24 --trays 2 --seed 1 --json tests/data/cycletest_72_seed1.json
#include <catch2/catch.hpp>

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "tools/cli/commands.hpp"

namespace {

const char* const kReference = ROWFEED_SOURCE_DIR "/tests/data/cycletest_72_seed1.json";
const char* const kRegenerate =
    "if this change alters results on purpose, regenerate the reference deliberately (and say so in the "
    "commit):\n  build/tools/rowfeed cycletest --tray 72 --rates 16,20,24 --trays 2 --seed 1 --json "
    "tests/data/cycletest_72_seed1.json";

std::string read_all(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  REQUIRE(f.good());
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> v;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) v.push_back(l);
  return v;
}

/// "" when the texts are equal; otherwise where they first differ, both lines quoted.
std::string first_difference(const std::string& want, const std::string& got) {
  if (want == got) return "";
  const auto a = lines(want), b = lines(got);
  for (std::size_t i = 0; i < std::max(a.size(), b.size()); ++i) {
    const std::string x = i < a.size() ? "'" + a[i] + "'" : "(end of file)";
    const std::string y = i < b.size() ? "'" + b[i] + "'" : "(end of file)";
    if (x != y)
      return "first difference at line " + std::to_string(i + 1) + ":\n  reference:  " + x + "\n  this build: " + y;
  }
  return "the texts differ in their line ends only (" + std::to_string(want.size()) + " vs " +
         std::to_string(got.size()) + " bytes)";
}

}  // namespace

TEST_CASE("cycletest reference: 72 cells at 16/20/24 per minute over 2 trays with seed 1 gives the kept JSON byte for byte") {
  const std::string out =
      (std::filesystem::temp_directory_path() / ("rowfeed_cycletest_ref_" + std::to_string(getpid()) + ".json")).string();
  CLI::App app{"rowfeed"};
  rowfeed::tools::register_cycletest(app);
  const std::vector<std::string> args = {"rowfeed", "cycletest", "--tray", "72", "--rates", "16,20,24", "--trays", "2",
                                         "--seed", "1", "--json", out, "--config-dir", ROWFEED_SOURCE_DIR "/config",
                                         "--log-level", "off", "--no-progress"};
  std::vector<const char*> argv;
  for (const auto& a : args) argv.push_back(a.c_str());
  REQUIRE_NOTHROW(app.parse(static_cast<int>(argv.size()), argv.data()));
  const std::string got = read_all(out);
  std::filesystem::remove(out);
  const std::string diff = first_difference(read_all(kReference), got);
  INFO(diff << "\n" << kRegenerate);
  CHECK(diff.empty());
}
