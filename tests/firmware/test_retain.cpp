// firmware::RetainArea: VAR RETAIN restored on a warm start, cleared on a cold one, and an
// image of another layout refused whole.
#include <catch2/catch.hpp>

#include <string>

#include "firmware/retain.hpp"

using rowfeed::firmware::RetainArea;
using rowfeed::firmware::RetainError;

namespace {
struct Vars {
  int row = 3, tray = 0;
  bool in_flight = false;
  std::string recipe = "{\"a\": 1}";
  RetainArea area;
  Vars() {
    area.declare("row", row);
    area.declare("tray", tray);
    area.declare("in_flight", in_flight);
    area.declare("recipe", recipe);
  }
};
}  // namespace

TEST_CASE("a retained image restores every variable of the same layout, text escapes included", "[retain]") {
  Vars a;
  a.row = -2147483647 - 1;
  a.tray = 7;
  a.in_flight = true;
  a.recipe = "line one\nback\\slash=\"x\"\n";
  const std::string image = a.area.image();
  Vars b;
  b.area.restore(image);
  CHECK(b.row == a.row);
  CHECK(b.tray == 7);
  CHECK(b.in_flight);
  CHECK(b.recipe == a.recipe);
  CHECK(b.area.image() == image);
  CHECK(RetainArea::value_in(image, "recipe") == a.recipe);
  CHECK(b.area.layout() == "row:int;tray:int;in_flight:bool;recipe:text;");
}

TEST_CASE("changed() follows every variable against the last commit, restore or clear", "[retain]") {
  Vars v;
  CHECK_FALSE(v.area.changed());
  v.row = 4;
  CHECK(v.area.changed());
  v.area.mark_committed();
  CHECK_FALSE(v.area.changed());
  v.recipe += " ";
  CHECK(v.area.changed());
  v.area.clear();  // cold start: the declared values
  CHECK(v.row == 3);
  CHECK(v.recipe == "{\"a\": 1}");
  CHECK_FALSE(v.area.changed());
}

TEST_CASE("an image of another layout, or an unreadable one, is refused and nothing changes", "[retain]") {
  Vars v;
  v.row = 9;
  const std::string good = v.area.image();
  const char* bad[] = {
      "row=1\ntray=0\nin_flight=0\n",                     // a variable missing
      "row=1\ntray=0\nin_flight=0\nrecipe=x\nextra=1\n",  // one this program does not retain
      "tray=0\nrow=1\nin_flight=0\nrecipe=x\n",           // out of order
      "row=1.5\ntray=0\nin_flight=0\nrecipe=x\n",         // not an int
      "row=99999999999\ntray=0\nin_flight=0\nrecipe=x\n", // out of an int's range
      "row=1\ntray=0\nin_flight=2\nrecipe=x\n",           // not a bool
      "row=1\ntray=0\nin_flight=0\nrecipe=x\\q\n",        // an unknown escape
      "row=1\ntray=0\nin_flight=0\nrecipe=x",             // cut short
      "row\n",                                            // no '='
  };
  for (const char* image : bad) {
    INFO(image);
    CHECK_THROWS_AS(v.area.restore(image), RetainError);
    CHECK(v.row == 9);
    CHECK(v.area.image() == good);
  }
  CHECK_THROWS_AS(RetainArea::value_in(good, "nothing"), RetainError);
}

TEST_CASE("a retained name is declared once, of letters, digits, '_' and '.'", "[retain]") {
  RetainArea area;
  int a = 0, b = 0;
  area.declare("counters.rows", a);
  CHECK_THROWS_AS(area.declare("counters.rows", b), std::logic_error);
  CHECK_THROWS_AS(area.declare("bad name", b), std::logic_error);
  CHECK_THROWS_AS(area.declare("a=b", b), std::logic_error);
}
