// Traces: the VCD read back by sigrok-cli matches the run's own record, transition for
// transition; the CSV and JSON Lines carry the same events.
#include <catch2/catch.hpp>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <tuple>

#include <unistd.h>

#include "support/config.hpp"
#include "tools/stepper/stepper_session.hpp"
#include "tools/reports/trace_recorder.hpp"

using namespace rowfeed::tools;

namespace {

using Transition = std::tuple<long long, std::string, int>;  // ms, wire, value

/// The run's own record of the bit channels, as the VCD states them.
class Collector final : public TraceWriter {
 public:
  explicit Collector(std::vector<Transition>& out, std::vector<TraceEvent>& all) : out_(out), all_(all) {}
  void begin(const std::vector<TraceChannel>& ch) override {
    ch_ = ch;
    forced_.assign(ch.size(), -1);
  }
  void event(const TraceEvent& e) override {
    all_.push_back(e);
    const auto& c = ch_[e.channel];
    if (!c.is_bit) {
      if (c.forceable && forced_[e.channel] != e.forced) {
        forced_[e.channel] = e.forced;
        out_.emplace_back(e.t_us / 1000, c.name + "_F", e.forced);
      }
      return;
    }
    out_.emplace_back(e.t_us / 1000, c.name, e.value != 0.0);
    if (forced_[e.channel] != e.forced) {
      forced_[e.channel] = e.forced;
      out_.emplace_back(e.t_us / 1000, c.name + "_F", e.forced);
    }
  }
  void end(std::int64_t) override {}

 private:
  std::vector<Transition>& out_;
  std::vector<TraceEvent>& all_;
  std::vector<TraceChannel> ch_;
  std::vector<int> forced_;
};

bool have_sigrok() {
  if (std::system("command -v sigrok-cli >/dev/null 2>&1") == 0) return true;
  const char* ci = std::getenv("CI");
  if (ci && std::string(ci) == "true" && geteuid() == 0)
    return std::system("DEBIAN_FRONTEND=noninteractive apt-get install -y -qq sigrok-cli >/dev/null 2>&1") == 0;
  return false;
}

/// Transitions of sigrok-cli's VCD output (it re-states every wire at #0, then changes).
std::vector<Transition> parse_sigrok_vcd(const std::string& path) {
  std::ifstream f(path);
  std::map<std::string, std::string> names;
  std::vector<Transition> out;
  std::string line;
  long long t = 0;
  while (std::getline(f, line)) {
    std::istringstream in(line);
    std::string tok;
    in >> tok;
    if (tok == "$var") {
      std::string type, width, id, name;
      in >> type >> width >> id >> name;
      names[id] = name;
    } else if (!tok.empty() && tok[0] == '#') {
      t = std::stoll(tok.substr(1));
      for (std::string v; in >> v;) out.emplace_back(t, names.at(v.substr(1)), v[0] == '1');
    }
  }
  return out;
}

}  // namespace

TEST_CASE("trace: a row with a force, in VCD, CSV and JSON Lines, sigrok-cli reads the VCD back") {
  const auto dir = std::filesystem::temp_directory_path() / ("rowfeed_trace_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const std::string vcd = (dir / "run.vcd").string(), csv = (dir / "run.csv").string(),
                    jsonl = (dir / "run.jsonl").string();
  std::vector<Transition> own;
  std::vector<TraceEvent> all;
  std::size_t sampled_from = 0;  // first plant-sample channel: horizontal, vertical, spread, rod, tip z, gap
  {
    StepperSession s(rowfeed::test::config(), {});
    TraceRecorder rec(s.sim().rig.image(), 100.0);
    sampled_from = s.sim().rig.config().symbols.symbols().size();
    REQUIRE(rec.channels().at(sampled_from + 3).name == "rod_mm");
    rec.add_writer(make_vcd_writer(vcd));
    rec.add_writer(make_csv_writer(csv));
    rec.add_writer(make_jsonl_writer(jsonl));
    rec.add_writer(std::make_unique<Collector>(own, all));
    s.set_trace(&rec);
    s.execute("start");
    s.execute("run to LOWER");
    s.execute("force Q_LAMP_FAULT 1");  // an output forced on: the lamp lights though the program says off
    s.execute("run 1 cycles");
    s.execute("unforce");
    s.execute("scan 5");
    rec.finish(s.sim().last_scan_time());
    s.set_trace(nullptr);
  }
  REQUIRE(!own.empty());
  // The force shows as its own wire, on then off.
  int forced_on = 0, forced_off = 0;
  for (const auto& [t, n, v] : own)
    if (n == "Q_LAMP_FAULT_F") (v ? forced_on : forced_off)++;
  CHECK(forced_on == 1);
  CHECK(forced_off == 2);  // its initial state at t = 0 and the unforce

  // CSV and JSON Lines: one line per event, after one header line.
  auto count_lines = [](const std::string& p) {
    std::ifstream f(p);
    std::size_t n = 0;
    for (std::string l; std::getline(f, l);) ++n;
    return n;
  };
  CHECK(count_lines(csv) == all.size() + 1);
  CHECK(count_lines(jsonl) == all.size() + 1);
  // Plant samples at 100 Hz of simulated time only; the rod reaches its 50 mm stroke (TIAN et al. 2023).
  double rod_max = 0;
  for (const auto& e : all)
    if (e.channel >= sampled_from) {
      CHECK(e.t_us % 10000 == 0);
      if (e.channel == sampled_from + 3) rod_max = std::max(rod_max, e.value);
    }
  CHECK(rod_max == Approx(50.0).margin(1.0));

  if (!have_sigrok()) {
    WARN("sigrok-cli not installed (scripts/deps.sh installs it): VCD read-back skipped");
    return;
  }
  const std::string back = (dir / "sigrok.vcd").string();
  const std::string cmd = "sigrok-cli -I vcd -i '" + vcd + "' -O vcd -o '" + back + "' >/dev/null 2>&1";
  REQUIRE(std::system(cmd.c_str()) == 0);
  auto theirs = parse_sigrok_vcd(back);
  // sigrok re-states every wire at #0; ours does too (the first scan emits every channel).
  std::sort(own.begin(), own.end());
  std::sort(theirs.begin(), theirs.end());
  REQUIRE(theirs.size() == own.size());
  CHECK(theirs == own);
  std::filesystem::remove_all(dir);
}
