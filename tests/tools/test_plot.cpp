// `rowfeed plot`: every kind gives well-formed SVG with its labels, and renders to PNG with
// rsvg-convert (librsvg2-bin) when it is installed.
#include <catch2/catch.hpp>

#include "support/options.hpp"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "tools/cli/make_plot.hpp"
#include "tools/reports/plot_svg.hpp"

using namespace rowfeed::tools;

namespace {

using rowfeed::test::common;

/// Well-formed enough for SVG: every element closed in order, attributes quoted.
bool well_formed(const std::string& s, std::string& why) {
  std::vector<std::string> open;
  for (std::size_t i = s.find('<'); i != std::string::npos; i = s.find('<', i + 1)) {
    const std::size_t end = s.find('>', i);
    if (end == std::string::npos) return why = "unterminated tag", false;
    const std::string tag = s.substr(i + 1, end - i - 1);
    if (tag.empty()) return why = "empty tag", false;
    if (tag[0] == '?' || tag[0] == '!') continue;
    const std::size_t quotes = static_cast<std::size_t>(std::count(tag.begin(), tag.end(), '"'));
    if (quotes % 2) return why = "odd quotes in <" + tag + ">", false;
    if (tag[0] == '/') {
      if (open.empty() || open.back() != tag.substr(1)) return why = "mismatched </" + tag.substr(1) + ">", false;
      open.pop_back();
    } else if (tag.back() != '/') {
      open.push_back(tag.substr(0, tag.find_first_of(" \n")));
    }
  }
  if (!open.empty()) return why = "unclosed <" + open.back() + ">", false;
  return true;
}

void check_renders(const std::string& svg, const std::string& name) {
  std::string why;
  INFO(name << ": " << why);
  REQUIRE(well_formed(svg, why));
  if (std::system("command -v rsvg-convert >/dev/null 2>&1") != 0) {
    WARN("rsvg-convert not installed (librsvg2-bin, scripts/deps.sh): PNG rendering skipped");
    return;
  }
  const auto dir = std::filesystem::temp_directory_path() / ("rowfeed_plot_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const auto in = dir / (name + ".svg"), out = dir / (name + ".png");
  std::ofstream(in) << svg;
  const std::string cmd = "rsvg-convert -o '" + out.string() + "' '" + in.string() + "' 2>/dev/null";
  REQUIRE(std::system(cmd.c_str()) == 0);
  std::ifstream png(out, std::ios::binary);
  char sig[8] = {};
  png.read(sig, 8);
  CHECK(std::string(sig + 1, 3) == "PNG");
  CHECK(std::filesystem::file_size(out) > 2000);
  std::filesystem::remove_all(dir);
}

bool has(const std::string& s, const std::string& what) { return s.find(what) != std::string::npos; }

}  // namespace

TEST_CASE("plot needle: tip height and gap over a cycle with the paper's 23.91 / 7.15 mm") {
  const auto svg = make_plot(common(), "needle", "", 72, 1, 1, {}, 0);
  CHECK(has(svg, ">23.91 mm open</text>"));
  CHECK(has(svg, ">7.15 mm closed</text>"));
  CHECK(has(svg, ">tip distance (mm)</text>"));
  CHECK(has(svg, ">time from the start of the cycle (s)</text>"));
  check_renders(svg, "needle");
}

TEST_CASE("plot timing: one lane per step, in the order the cycle runs them") {
  const auto svg = make_plot(common(), "timing", "", 72, 1, 1, {}, 0);
  const char* order[] = {">TO_ROW</text>", ">LOWER</text>", ">GRIP</text>", ">RISE</text>",
                         ">RETURN</text>", ">LOWER_DROP</text>", ">RELEASE</text>", ">GATHER</text>"};
  std::size_t at = 0;
  for (const char* s : order) {
    const std::size_t p = svg.find(s);
    REQUIRE(p != std::string::npos);
    CHECK(p > at);
    at = p;
  }
  check_renders(svg, "timing");
}

TEST_CASE("plot rates and traymap from a cycle test") {
  const auto rates = make_plot(common(), "rates", "", 72, 1, 1, {16, 24}, 0);
  CHECK(has(rates, ">picking rate (rows per minute)</text>"));
  CHECK(has(rates, ">HU et al. 2022 Table 7</text>"));
  check_renders(rates, "rates");
  const auto map = make_plot(common(), "traymap", "", 72, 1, 1, {}, 20);
  // A 72-cell tray is 12 rows x 6 columns: 72 cells plus the legend's 5 swatches.
  CHECK(std::count(map.begin(), map.end(), '\n') > 72);
  std::size_t cells = 0;
  for (std::size_t p = map.find("stroke-width=\"0.5\""); p != std::string::npos; p = map.find("stroke-width=\"0.5\"", p + 1))
    ++cells;
  CHECK(cells == 72 + 5);
  check_renders(map, "traymap");
}
