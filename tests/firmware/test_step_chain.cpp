#include <catch2/catch.hpp>

#include <string>
#include <vector>

#include "firmware/step_chain.hpp"
#include "common/config_error.hpp"

using namespace rowfeed;
using namespace rowfeed::firmware;
using namespace std::chrono_literals;

namespace {

// Actions that log "<step>.<action>".
StepActions logged(std::vector<std::string>& log, const std::string& step) {
  return StepActions{[&log, step] { log.push_back(step + ".entry"); },
                     [&log, step] { log.push_back(step + ".active"); },
                     [&log, step] { log.push_back(step + ".exit"); }};
}

Term flag(const char* label, const bool& f) {
  return Term{label, [&f] { return f; }};
}

}  // namespace

TEST_CASE("step chain: entry, active and exit order", "[chain]") {
  std::vector<std::string> log;
  AlarmList alarms;
  StepChain c("pick");
  const int a = c.add_step("A", logged(log, "A"));
  const int b = c.add_step("B", logged(log, "B"));
  bool go = false;
  c.add_transition(a, b, {flag("go", go)});

  c.update(0ms, 1ms, alarms);
  CHECK(log == std::vector<std::string>{"A.entry", "A.active"});
  log.clear();
  c.update(1ms, 1ms, alarms);
  CHECK(log == std::vector<std::string>{"A.active"});
  log.clear();
  go = true;
  c.update(2ms, 1ms, alarms);  // A's transition fires: B is active at once ...
  CHECK(log == std::vector<std::string>{"A.active"});
  CHECK(c.active() == b);
  CHECK(c.active_name() == "B");
  CHECK(c.transitions_fired() == 1);
  log.clear();
  c.update(3ms, 1ms, alarms);  // ... and A's exit, B's entry run at the next update
  CHECK(log == std::vector<std::string>{"A.exit", "B.entry", "B.active"});
  CHECK(c.elapsed() == 0ms);
  CHECK(c.transitions_fired() == 1);
}

TEST_CASE("step chain: alternative branches fire in the order added", "[chain]") {
  AlarmList alarms;
  StepChain c("branch");
  const int a = c.add_step("A");
  const int b = c.add_step("B");
  const int d = c.add_step("C");
  bool to_b = false, to_c = false, ready = true;
  c.add_transition(a, b, {flag("ready", ready), flag("to_b", to_b)}, "A->B");
  c.add_transition(a, d, {flag("to_c", to_c)}, "A->C");

  SECTION("both ready: the first added wins") {
    to_b = to_c = true;
    c.update(0ms, 1ms, alarms);
    CHECK(c.active() == b);
    CHECK(c.last_fired() == 0);
  }
  SECTION("only the second ready") {
    to_c = true;
    c.update(0ms, 1ms, alarms);
    CHECK(c.active() == d);
  }
  SECTION("why(): every term of every outgoing transition, in order, with its value") {
    to_c = false;
    to_b = false;
    c.update(0ms, 1ms, alarms);
    CHECK(c.active() == a);
    const auto why = c.why();
    REQUIRE(why.size() == 3);
    CHECK(why[0].transition == "A->B");
    CHECK(why[0].term == "ready");
    CHECK(why[0].value);
    CHECK(why[1].term == "to_b");
    CHECK_FALSE(why[1].value);
    CHECK(why[2].transition == "A->C");
    CHECK_FALSE(why[2].value);
  }
}

TEST_CASE("step chain: step time is exact in ns after N scans", "[chain]") {
  AlarmList alarms;
  StepChain c("timing");
  c.add_step("wait");
  const Duration period{333'333};  // 1/3 ms, not a round number
  const Duration t0{7'000'001};
  for (int k = 0; k <= 1234; ++k) c.update(t0 + k * period, period, alarms);
  CHECK(c.elapsed() == 1234 * period);
  CHECK(c.elapsed().count() == 411'332'922);
}

TEST_CASE("step chain: a transition on elapsed time fires on the scan it holds", "[chain]") {
  AlarmList alarms;
  StepChain c("dwell");
  const int a = c.add_step("A");
  const int b = c.add_step("B");
  c.add_transition(a, b, {Term{"dwell 10 ms", [&c] { return c.elapsed() >= 10ms; }}});
  int k = 0;
  for (; c.active() == a && k < 100; ++k) c.update(k * 1ms, 1ms, alarms);
  CHECK(k == 11);  // scans at 0..10 ms; fired on the one at 10 ms
}

TEST_CASE("step chain: supervision raises the alarm once per activation", "[chain]") {
  AlarmList alarms;
  StepChain c("feed");
  const int a = c.add_step("lower", {}, 10ms, "LOWER_TIMEOUT", "arm did not reach C");
  const int b = c.add_step("grip");
  bool done = false;
  c.add_transition(a, b, {flag("at C", done)});

  for (int k = 0; k <= 10; ++k) c.update(k * 1ms, 1ms, alarms);
  CHECK_FALSE(alarms.is_listed("LOWER_TIMEOUT"));  // 10 ms is not more than 10 ms
  c.update(11ms, 1ms, alarms);
  REQUIRE(alarms.is_active("LOWER_TIMEOUT"));
  CHECK(alarms.first_active()->raised_at == 11ms);
  CHECK(alarms.first_active()->text == "arm did not reach C");

  // Clear and acknowledge it by hand: staying in the step must not raise it again.
  alarms.clear("LOWER_TIMEOUT");
  alarms.acknowledge_all();
  CHECK(alarms.list().empty());
  for (int k = 12; k < 50; ++k) c.update(k * 1ms, 1ms, alarms);
  CHECK(alarms.list().empty());

  // A new activation supervises afresh; leaving the step clears the alarm.
  c.jump(a);
  for (int k = 50; k <= 61; ++k) c.update(k * 1ms, 1ms, alarms);
  CHECK(alarms.is_active("LOWER_TIMEOUT"));
  CHECK(alarms.first_active()->raised_at == 61ms);
  done = true;
  c.update(62ms, 1ms, alarms);
  c.update(63ms, 1ms, alarms);
  CHECK(c.active() == b);
  CHECK_FALSE(alarms.is_active("LOWER_TIMEOUT"));
  CHECK(alarms.is_listed("LOWER_TIMEOUT"));  // until acknowledged
  alarms.acknowledge_all();
  CHECK(alarms.list().empty());
}

TEST_CASE("step chain: the default supervision alarm names chain and step", "[chain]") {
  AlarmList alarms;
  StepChain c("spread");
  c.add_step("open", {}, 1500us);
  c.update(0ms, 1ms, alarms);
  c.update(2ms, 1ms, alarms);
  REQUIRE(alarms.any_active());
  CHECK(alarms.first_active()->name == "spread.open.SUPERVISION");
  CHECK_THAT(alarms.first_active()->text, Catch::Contains("1.500 ms"));
}

TEST_CASE("step chain: single-step mode waits for next()", "[chain]") {
  std::vector<std::string> log;
  AlarmList alarms;
  StepChain c("manual");
  const int a = c.add_step("A", logged(log, "A"));
  const int b = c.add_step("B", logged(log, "B"));
  bool go = false;
  c.add_transition(a, b, {flag("go", go)});
  c.set_single_step(true);

  c.update(0ms, 1ms, alarms);
  c.next();  // nothing is ready: the press is dropped
  CHECK_FALSE(c.transition_ready());
  go = true;
  c.update(1ms, 1ms, alarms);
  CHECK(c.active() == a);
  CHECK(c.transition_ready());
  c.update(2ms, 1ms, alarms);
  c.update(3ms, 1ms, alarms);
  CHECK(c.active() == a);  // still waiting
  c.next();
  c.update(4ms, 1ms, alarms);
  CHECK(c.active() == b);
  CHECK_FALSE(c.transition_ready());

  SECTION("a press is lost when the transition stops being ready") {
    c.update(5ms, 1ms, alarms);
    c.add_transition(b, a, {flag("go", go)});
    c.update(6ms, 1ms, alarms);
    CHECK(c.transition_ready());
    c.next();
    go = false;
    c.update(7ms, 1ms, alarms);
    go = true;
    c.update(8ms, 1ms, alarms);
    CHECK(c.active() == b);
    CHECK(c.transition_ready());
  }
  SECTION("leaving single-step mode fires at once") {
    c.add_transition(b, a, {flag("go", go)});
    c.update(5ms, 1ms, alarms);
    CHECK(c.transition_ready());
    c.set_single_step(false);
    c.update(6ms, 1ms, alarms);
    CHECK(c.active() == a);
  }
}

TEST_CASE("step chain: reset and jump run exit and entry at the next update", "[chain]") {
  std::vector<std::string> log;
  AlarmList alarms;
  StepChain c("modes");
  const int a = c.add_step("A", logged(log, "A"));
  const int b = c.add_step("B", logged(log, "B"));
  const int d = c.add_step("C", logged(log, "C"));
  c.set_initial(b);
  CHECK(c.active() == b);
  c.update(0ms, 1ms, alarms);
  c.jump(d);
  CHECK(c.active() == d);
  log.clear();
  c.update(1ms, 1ms, alarms);
  CHECK(log == std::vector<std::string>{"B.exit", "C.entry", "C.active"});
  log.clear();
  c.jump(d);  // the same step: re-entered
  c.update(2ms, 1ms, alarms);
  CHECK(log == std::vector<std::string>{"C.exit", "C.entry", "C.active"});
  log.clear();
  c.reset();
  c.update(3ms, 1ms, alarms);
  CHECK(log == std::vector<std::string>{"C.exit", "B.entry", "B.active"});
  CHECK(c.active() == b);
  CHECK(c.step_id("A") == a);
  CHECK(c.step_id("nope") == -1);
  CHECK(c.transitions_fired() == 0);  // jumps are not transitions
}

TEST_CASE("step chain: configuration errors", "[chain]") {
  StepChain c("bad");
  const int a = c.add_step("A");
  CHECK_THROWS_AS(c.add_step("A"), rowfeed::ConfigError);
  CHECK_THROWS_AS(c.add_transition(a, 7, {}), rowfeed::ConfigError);
  CHECK_THROWS_AS(c.add_transition(a, a, {Term{"empty", {}}}), rowfeed::ConfigError);
  CHECK_THROWS_AS(c.jump(-1), rowfeed::ConfigError);
  CHECK_THROWS_AS(c.add_step("B", {}, -1ms), rowfeed::ConfigError);
  StepChain empty("empty");
  AlarmList alarms;
  CHECK_THROWS_AS(empty.update(0ms, 1ms, alarms), rowfeed::ConfigError);
}
