// The terminal stepper driven by a script through a whole row: break on a step, force a
// limit switch, watch it trip the step's supervision alarm, ack, reset, continue.
#include <catch2/catch.hpp>

#include "support/options.hpp"

#include <sstream>
#include <string>
#include <vector>

#include "tools/stepper/stepper_session.hpp"

using namespace rowfeed::tools;

namespace {

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> v;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) v.push_back(l);
  return v;
}

/// The output lines of the command `cmd` (after its "> cmd" echo, up to the next echo).
std::vector<std::string> reply(const std::vector<std::string>& out, const std::string& cmd, int nth = 1) {
  for (std::size_t i = 0; i < out.size(); ++i)
    if (out[i] == "> " + cmd && --nth == 0) {
      std::vector<std::string> r;
      for (std::size_t j = i + 1; j < out.size() && out[j].rfind("> ", 0) != 0; ++j) r.push_back(out[j]);
      return r;
    }
  FAIL("command not echoed: " << cmd);
  return {};
}

double status_time(const std::string& status) {
  REQUIRE(status.rfind("t=", 0) == 0);
  return std::stod(status.substr(2));
}

}  // namespace

TEST_CASE("stepper script: break, force a limit switch, supervision alarm, ack, reset, continue") {
  StepperSession s(rowfeed::test::config(), {});
  std::istringstream script(R"(write Q_LAMP_FAULT 1
scan
start
break step RELEASE
run
steps
force I_ROD_RETR 0
image
run
why
alarms
ack
unforce I_ROD_RETRACTED
reset
alarms
start
delete
mode step
run
next
mode auto
run 1 cycles
steps
)");
  std::ostringstream out_text;
  run_script(s, script, out_text);
  const auto out = lines(out_text.str());
  INFO(out_text.str());

  // write: one scan's value; the program writes the lamp again in that very scan.
  auto r = reply(out, "write Q_LAMP_FAULT 1");
  CHECK(r.at(0).rfind("write Q_LAMP_FAULT=1: once, for the next scan only", 0) == 0);
  CHECK(r.at(1) == "t=0.000 s | IDLE (0.000 s) | changed: Q_LAMP_FAULT 0->1");
  r = reply(out, "scan");
  CHECK(r.at(1).find("Q_LAMP_FAULT 1->0") != std::string::npos);

  r = reply(out, "run");
  CHECK(r.at(0) == "stopped: break 1: step RELEASE active");
  CHECK(r.at(1).find("| RELEASE (0.000 s) |") != std::string::npos);
  const double t_release = status_time(r.at(1));
  // The rod reached its end switch before the drop: it is extended (50 mm stroke, TIAN et al. 2023).
  CHECK(r.at(1).find("AI_ROD_MM 0->50") != std::string::npos);

  r = reply(out, "steps");
  CHECK(r.at(0) == "active RELEASE: elapsed 0.000 s, supervision 1.500 s (ROD_RETRACT_TIMEOUT)");

  // A unique prefix names the signal; the force is marked F in the status and the image.
  r = reply(out, "force I_ROD_RETR 0");
  CHECK(r.at(0) == "force I_ROD_RETRACTED=0: held until unforce (marked F)");
  CHECK(r.at(1).find("changed: I_ROD_RETRACTED 0->0F") != std::string::npos);
  r = reply(out, "image");
  CHECK(std::find(r.begin(), r.end(), "  I0.4    I_ROD_RETRACTED             0 F (forced)") != r.end());

  // The rod retracts, but the forced switch stays open: RELEASE's supervision (1.5 s) trips
  // at the first 1 ms scan whose step time exceeds it.
  r = reply(out, "run", 2);
  CHECK(r.at(0) == "stopped: alarm ROD_RETRACT_TIMEOUT: push rod did not retract (I_ROD_RETRACTED)");
  CHECK(r.at(1).find("| RELEASE (1.501 s) |") != std::string::npos);
  // RELEASE became active in the break's scan; its entry (and step time 0) is the next scan.
  CHECK(status_time(r.at(1)) == Approx(t_release + 0.001 + 1.501).margin(1e-6));
  CHECK(r.at(1).find("AI_ROD_MM 50->0") != std::string::npos);  // the rod did retract

  r = reply(out, "why");
  CHECK(r.at(1) == "  RELEASE -> DROP_DWELL: I_ROD_RETRACTED=0  -> false: I_ROD_RETRACTED");
  r = reply(out, "alarms");
  CHECK(r.at(0).rfind("  ROD_RETRACT_TIMEOUT active, unacked, raised at ", 0) == 0);
  r = reply(out, "ack");
  CHECK(r.at(0).rfind("alarms acknowledged", 0) == 0);
  r = reply(out, "unforce I_ROD_RETRACTED");
  CHECK(r.at(0) == "unforced I_ROD_RETRACTED");
  CHECK(r.at(1).find("I_ROD_RETRACTED 0F->0") != std::string::npos);

  // Fault reset: the machine left the sequence for IDLE (it must be homed again).
  r = reply(out, "reset");
  CHECK(r.at(0) == "fault reset: 0 alarms active");
  CHECK(r.at(1).find("| IDLE (") != std::string::npos);
  CHECK(reply(out, "alarms", 2).at(0) == "no alarms");

  // Step mode: run stops at the first ready transition; next fires exactly it.
  r = reply(out, "run", 3);
  REQUIRE(r.at(0).rfind("stopped: step mode: ", 0) == 0);
  const std::string ready = r.at(0).substr(20, r.at(0).find(" is ready") - 20);
  r = reply(out, "next");
  CHECK(r.at(0) == "fired: " + ready);

  // Continue: the interrupted row 0 is picked again after homing and finishes.
  r = reply(out, "run 1 cycles");
  CHECK(r.at(0) == "stopped: 1 cycles done");
  r = reply(out, "steps", 2);
  CHECK(r.at(1) == "mode auto, homed yes, running yes, row 1, rows done 1");
}

TEST_CASE("stepper: names complete by unique prefix, unknown names get the nearest") {
  StepperSession s(rowfeed::test::config(), {});
  CHECK(s.execute("xyzzy") == "unknown command 'xyzzy'; nearest: why, scan, next\n");
  CHECK(s.execute("st") == "ambiguous command 'st': steps, start, stop\n");
  CHECK(s.execute("force I_NOPE 1").rfind("unknown signal 'I_NOPE'; nearest: ", 0) == 0);
  CHECK(s.execute("force I_H 1") == "ambiguous signal 'I_H': I_H_HOME, I_H_END\n");
  CHECK(s.complete("bre") == std::vector<std::string>{"break"});
  CHECK(s.complete("break step LOW") == std::vector<std::string>{"LOWER", "LOWER_DROP"});
  CHECK(s.complete("watch I_SPREAD_") == std::vector<std::string>{"I_SPREAD_GATHERED", "I_SPREAD_OPEN"});
  CHECK(s.complete("mode m") == std::vector<std::string>{"manual"});
  // Jog only in manual mode, and it moves the axis: 10 mm at the jog speed of 50 mm/s.
  CHECK(s.execute("jog horizontal 10").rfind("jog needs manual mode", 0) == 0);
  s.execute("mode manual");
  CHECK(s.execute("jog hor 10").rfind("jog horizontal 10 mm: moving", 0) == 0);
  s.execute("run for 1s");
  CHECK(s.sim().rig.sim()->state().horizontal.position_mm == Approx(10.0).margin(0.1));
}

TEST_CASE("stepper: break when a signal takes a value") {
  StepperSession s(rowfeed::test::config(), {});
  s.execute("start");
  CHECK(s.execute("break when AI_ROD_MM > 25").rfind("break 1: when AI_ROD_MM>25\n", 0) == 0);
  const auto out = lines(s.execute("run"));
  CHECK(out.at(0) == "stopped: break 1: AI_ROD_MM>25");
  // The rod first passes 25 mm in GRIP (extending to the grip stroke).
  CHECK(out.at(1).find("| GRIP (") != std::string::npos);
  CHECK(s.sim().rig.image().get_value(*s.sim().rig.config().symbols.find("AI_ROD_MM")) > 25.0);
}
