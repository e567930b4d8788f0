// The fault campaign (rowfeed faults): every plant fault at chosen steps of the sequence, each
// run judged, the same figures whatever the number of worker threads.
#include <catch2/catch.hpp>

#include <algorithm>
#include <set>

#include "support/config.hpp"
#include "tools/reports/fault_campaign.hpp"

using namespace rowfeed;

TEST_CASE("every fault at the pick, the return and the tray change: detected or harmless", "[faults]") {
  tools::CampaignOptions o;
  o.steps = {"TO_ROW", "GRIP", "RETURN", "TRAY_CHANGE"};
  const tools::Campaign c = tools::run_fault_campaign(test::config(), o);
  REQUIRE(c.steps.size() == 4);
  REQUIRE(c.runs.size() == (41 + 1) * 4);  // every plant fault, and the I/O link lost
  CHECK(c.reference_rows == 24);
  CHECK(c.hangs() == 0);
  CHECK(c.crashes() == 0);
  for (const auto& r : c.runs) {
    INFO(r.fault << " in " << r.step << ": " << r.alarm_text);
    CHECK(r.verdict != tools::Verdict::missed);
    // A detected fault takes the outputs safe in the scan after the alarm.
    if (r.verdict == tools::Verdict::detected) CHECK(r.scans_to_safe.has_value());
    CHECK(r.places.drawn == r.places.in_cells + r.places.on_needles + r.places.in_cups + r.places.failed);
  }
  // Sensors that are read only at an edge the fault never reaches are harmless, not detected:
  // a sticky I_ROD_EXTENDED that reads open is never needed (the grip ends on the potentiometer).
  for (const auto& r : c.runs)
    if (r.fault == "rod_extended:stuck_off") CHECK(r.verdict == tools::Verdict::harmless);
  // A drive that follows 30 % of its pulses from rest at home lets go of its switch at
  // 1.5 / 0.3 = 5 mm by the pulses instead of 1.5: H_LOST_STEPS on leaving for the next row.
  // I_TRAY_INDEXED sticking closed mid-change closes sooner than the tray's 270 mm from the
  // present sensor to the stop allows.
  for (const auto& r : c.runs) {
    if (r.fault == "horizontal:slow" && r.step == "RETURN") CHECK(r.alarm == "H_LOST_STEPS");
    if (r.fault == "vertical:slow" && r.step == "TO_ROW") CHECK(r.alarm == "V_LOST_STEPS");
    if (r.fault == "tray_indexed:stuck_on" && r.step == "TRAY_CHANGE") CHECK(r.alarm == "TRAY_INDEX_EARLY");
    // The link's loss is the backend's error state, read in the next scan: safe at once.
    if (r.fault == "link:lost") {
      CHECK(r.alarm == "HAL_FAULT");
      CHECK(r.scans_to_safe == std::optional<std::uint64_t>(1));
    }
  }
  // The rod jammed mid-grip: the extension's supervision (rod_supervision_s, 1.5 s from the
  // step's start) raises ROD_EXTEND_TIMEOUT and the next 1 ms scan is safe.
  const auto grip = std::find_if(c.steps.begin(), c.steps.end(), [](const auto& s) { return s.step == "GRIP"; });
  REQUIRE(grip != c.steps.end());
  for (const auto& r : c.runs)
    if (r.fault == "rod:jammed" && r.step == "GRIP") {
      CHECK(r.alarm == "ROD_EXTEND_TIMEOUT");
      REQUIRE(r.scans_to_safe);
      const double expected = (grip->from_s + 1.5 - r.at_s) * 1000.0 + 1.0;
      CHECK(static_cast<double>(*r.scans_to_safe) == Approx(expected).margin(3.0));
    }
}

TEST_CASE("a campaign gives the same runs on one worker and on three", "[faults]") {
  tools::CampaignOptions o;
  o.only = {"h_home", "rod:jammed", "tray_present"};
  o.steps = {"HORIZONTAL_FAST", "LOWER", "TRAY_CHANGE"};
  o.jobs = 1;
  const auto one = tools::to_json(tools::run_fault_campaign(test::config(), o)).dump();
  o.jobs = 3;
  const auto three = tools::to_json(tools::run_fault_campaign(test::config(), o)).dump();
  CHECK(one == three);
  CHECK(one.find("\"MISSED\"") == std::string::npos);
}

TEST_CASE("a campaign refuses a fault or a step it does not know", "[faults]") {
  tools::CampaignOptions o;
  o.only = {"h_hom"};
  CHECK_THROWS_WITH(tools::run_fault_campaign(test::config(), o), Catch::Contains("unknown fault 'h_hom'"));
  o.only = {};
  o.steps = {"PICK"};
  CHECK_THROWS_WITH(tools::run_fault_campaign(test::config(), o), Catch::Contains("no step 'PICK'"));
}
