#include <catch2/catch.hpp>

#include <cstring>

#include "fakes.hpp"
#include "firmware/process_image.hpp"
#include "common/config_error.hpp"

using namespace rowfeed;
using firmware::ProcessImage;
using firmware::test::addr;

TEST_CASE("process image: areas sized from the symbol table, at least 64 bytes", "[image]") {
  const auto table = firmware::test::test_symbols();
  ProcessImage img(table);
  CHECK(img.area_size(hal::Area::input) == 64);
  CHECK(img.area_size(hal::Area::marker) == 64);
  CHECK(img.area_size(hal::Area::variable) == 204);  // VD200 covers VB200..VB203
  CHECK(img.area_size(hal::Area::analog_output) == 64);
  // Everything starts at 0.
  CHECK(img.get_dword(addr("VD200")) == 0u);
  CHECK_FALSE(img.get_bit(addr("I0.0")));
}

TEST_CASE("process image: S7 overlap of bits, bytes, words and dwords", "[image]") {
  ProcessImage img(firmware::test::test_symbols());

  SECTION("a bit address is a bit of its byte") {
    img.set_bit(addr("I0.3"), true);
    CHECK(img.get_byte(addr("IB0")) == 0x08);
    img.set_bit(addr("I0.7"), true);
    CHECK(img.get_byte(addr("IB0")) == 0x88);
    img.set_bit(addr("I0.3"), false);
    CHECK(img.get_byte(addr("IB0")) == 0x80);
  }
  SECTION("MB10 <-> M10.0..M10.7") {
    img.set_byte(addr("MB10"), 0xA5);  // 1010 0101
    const bool expected[8] = {true, false, true, false, false, true, false, true};
    for (int b = 0; b < 8; ++b) {
      INFO("bit " << b);
      CHECK(img.get_bit(addr("M10." + std::to_string(b))) == expected[b]);
    }
  }
  SECTION("MW10 covers MB10 (high) and MB11 (low)") {
    img.set_word(addr("MW10"), 0x1234);
    CHECK(img.get_byte(addr("MB10")) == 0x12);
    CHECK(img.get_byte(addr("MB11")) == 0x34);
    CHECK(img.get_bit(addr("M10.4")));       // 0x12 = 0001 0010
    CHECK(img.get_bit(addr("M10.1")));
    CHECK_FALSE(img.get_bit(addr("M10.0")));
    CHECK(img.get_bit(addr("M11.2")));       // 0x34 = 0011 0100
    CHECK_FALSE(img.get_bit(addr("M11.0")));
    img.set_bit(addr("M11.7"), true);
    CHECK(img.get_word(addr("MW10")) == 0x12B4);
    img.set_bit(addr("M10.0"), true);
    CHECK(img.get_word(addr("MW10")) == 0x13B4);
    // MW11 straddles: MB11 high, MB12 low.
    img.set_byte(addr("MB12"), 0x56);
    CHECK(img.get_word(addr("MW11")) == 0xB456);
  }
  SECTION("MD20 covers MB20..MB23, MW20 and MW22") {
    img.set_dword(addr("MD20"), 0x01020304u);
    CHECK(img.get_byte(addr("MB20")) == 0x01);
    CHECK(img.get_byte(addr("MB23")) == 0x04);
    CHECK(img.get_word(addr("MW20")) == 0x0102);
    CHECK(img.get_word(addr("MW22")) == 0x0304);
  }
  SECTION("the areas are separate") {
    img.set_byte(addr("QB0"), 0xFF);
    CHECK(img.get_byte(addr("IB0")) == 0);
    CHECK(img.get_byte(addr("MB0")) == 0);
    CHECK(img.get_byte(addr("VB0")) == 0);
  }
}

TEST_CASE("process image: numbers by width and by type", "[image]") {
  ProcessImage img(firmware::test::test_symbols());

  // REAL in a dword is IEEE 754 single, big-endian: 1.5 = 0x3FC00000.
  img.set_real(addr("MD20"), 1.5);
  CHECK(img.get_dword(addr("MD20")) == 0x3FC00000u);
  CHECK(img.get_byte(addr("MB20")) == 0x3F);
  CHECK(img.get_real(addr("MD20")) == 1.5);
  // 0.1 is stored as a float: the value read back is the float nearest 0.1.
  img.set_real(addr("MD24"), 0.1);
  CHECK(img.get_real(addr("MD24")) == static_cast<double>(0.1f));

  // A word read as a number is an INT: two's complement.
  img.set_real(addr("MW30"), -2.0);
  CHECK(img.get_word(addr("MW30")) == 0xFFFE);
  CHECK(img.get_real(addr("MW30")) == -2.0);
  img.set_typed(addr("MW30"), hal::DataType::INT, 40000.0);
  CHECK(img.get_real(addr("MW30")) == 32767.0);
  img.set_typed(addr("MW30"), hal::DataType::INT, -2.5);  // rounds half away from zero
  CHECK(img.get_real(addr("MW30")) == -3.0);
  CHECK(img.get_typed(addr("MW30"), hal::DataType::WORD) == 65533.0);

  img.set_typed(addr("VD200"), hal::DataType::DINT, -100000.0);
  CHECK(img.get_dword(addr("VD200")) == static_cast<std::uint32_t>(-100000));
  CHECK(img.get_typed(addr("VD200"), hal::DataType::DINT) == -100000.0);

  // Analog words keep the engineering value exactly (not rounded to counts).
  img.set_real(addr("AIW16"), 12.345);
  CHECK(img.get_real(addr("AIW16")) == 12.345);
  CHECK(img.get_word(addr("AIW16")) == 12);
}

TEST_CASE("process image: addresses outside an area are refused", "[image]") {
  ProcessImage img(firmware::test::test_symbols());
  CHECK_THROWS_AS(img.get_bit(addr("I64.0")), rowfeed::ConfigError);
  CHECK_THROWS_AS(img.set_word(addr("MW63"), 1), rowfeed::ConfigError);  // MB63 ok, MB64 not
  CHECK_NOTHROW(img.set_word(addr("MW62"), 1));
  try {
    img.get_dword(addr("VD202"));
    FAIL("no throw");
  } catch (const rowfeed::ConfigError& e) {
    CHECK_THAT(e.what(), Catch::Contains("VD202") && Catch::Contains("204 bytes"));
  }
}

TEST_CASE("process image: references by symbol name", "[image]") {
  ProcessImage img(firmware::test::test_symbols());
  auto start = img.bit("I_START");
  CHECK(start.address() == addr("I1.2"));
  start = true;
  CHECK(img.get_byte(addr("IB1")) == 0x04);
  CHECK(static_cast<bool>(start));
  start.set(false);
  CHECK_FALSE(start.get());
  // The reference reads the image's byte, whoever wrote it, and writes only its own bit.
  img.set_byte(addr("IB1"), 0xFF);
  CHECK(start.get());
  start = false;
  CHECK(img.get_byte(addr("IB1")) == 0xFB);

  auto rod = img.real("AI_ROD_MM");
  rod = 48.75;
  CHECK(img.get_real(addr("AIW16")) == 48.75);
  CHECK(static_cast<double>(rod) == 48.75);

  auto count = img.real("MW_COUNT");  // INT: rounds and saturates
  count = -7.4;
  CHECK(count.get() == -7.0);
  CHECK(img.get_word(addr("MW40")) == 0xFFF9);

  auto speed = img.real("MD_SPEED");
  speed = 250.0;
  CHECK(img.get_dword(addr("MD20")) == 0x437A0000u);  // 250.0f

  try {
    img.bit("I_STRAT");
    FAIL("no throw");
  } catch (const rowfeed::ConfigError& e) {
    CHECK_THAT(e.what(), Catch::Contains("I_STRAT") && Catch::Contains("I_START"));
  }
  CHECK_THROWS_AS(img.bit("AI_ROD_MM"), rowfeed::ConfigError);  // a REAL is not a bit
  CHECK_THROWS_AS(img.real("I_START"), rowfeed::ConfigError);   // a BOOL is not a number
}

TEST_CASE("process image: a forced bit wins over HAL and program writes", "[image][force]") {
  ProcessImage img(firmware::test::test_symbols());
  const auto i03 = addr("I0.3");
  img.force(i03, 1.0);
  CHECK(img.is_forced(i03));
  CHECK(img.get_bit(i03));
  img.set_bit(i03, false);                // the HAL's read delivers 0
  CHECK(img.get_bit(i03));
  img.set_byte(addr("IB0"), 0x00);        // a byte write over it
  CHECK(img.get_byte(addr("IB0")) == 0x08);
  img.set_word(addr("IW0"), 0x0001);      // a word write over it
  CHECK(img.get_word(addr("IW0")) == 0x0801);

  auto q = img.bit("Q_ROD_EXTEND");
  img.force(q.address(), 0.0);
  q = true;                               // the program sets it
  CHECK_FALSE(q.get());
  CHECK(img.forced().size() == 2);

  img.unforce(i03);
  CHECK_FALSE(img.is_forced(i03));
  CHECK(img.get_bit(i03));                // the last value stays until the next write
  img.set_bit(i03, false);
  CHECK_FALSE(img.get_bit(i03));

  img.unforce_all();
  CHECK(img.forced().empty());
  q = true;
  CHECK(q.get());
}

TEST_CASE("process image: forcing words and REALs", "[image][force]") {
  ProcessImage img(firmware::test::test_symbols());
  SECTION("an INT word survives writes to its bytes and bits") {
    img.force(addr("MW40"), 500.0);  // MW_COUNT is INT: 500 = 0x01F4
    img.set_word(addr("MW40"), 0);
    CHECK(img.get_word(addr("MW40")) == 0x01F4);
    img.set_byte(addr("MB41"), 0);
    CHECK(img.get_byte(addr("MB41")) == 0xF4);
    img.set_bit(addr("M40.0"), true);
    CHECK(img.get_word(addr("MW40")) == 0x01F4);
    img.set_byte(addr("MB42"), 7);  // the neighbour is not forced
    CHECK(img.get_byte(addr("MB42")) == 7);
    REQUIRE(img.forced_value(addr("MW40")).has_value());
    CHECK(*img.forced_value(addr("MW40")) == 500.0);
  }
  SECTION("a REAL symbol is forced as a float") {
    img.force("MD_SPEED", 2.5);
    CHECK(img.get_dword(addr("MD20")) == 0x40200000u);
    img.set_real(addr("MD20"), 9.0);
    CHECK(img.get_real(addr("MD20")) == 2.5);
  }
  SECTION("an analog input") {
    img.force("AI_ROD_MM", 3.25);
    img.set_real(addr("AIW16"), 9.0);
    CHECK(img.real("AI_ROD_MM").get() == 3.25);
  }
  SECTION("overlapping forces: the later one wins") {
    img.force(addr("MB10"), 0.0);
    img.force(addr("M10.0"), 1.0);
    img.set_byte(addr("MB10"), 0xFF);
    CHECK(img.get_byte(addr("MB10")) == 0x01);
  }
  SECTION("forcing again replaces the value; clear() keeps forces") {
    img.force(addr("M5.5"), 1.0);
    img.force(addr("M5.5"), 0.0);
    CHECK(img.forced().size() == 1);
    img.force(addr("V3.1"), 1.0);
    img.set_byte(addr("MB5"), 0xFF);
    img.clear();
    CHECK(img.get_byte(addr("MB5")) == 0x00);
    CHECK(img.get_byte(addr("VB3")) == 0x02);
  }
  CHECK_THROWS_AS(img.force("NO_SUCH", 1.0), rowfeed::ConfigError);
  CHECK_THROWS_AS(img.force(addr("M64.0"), 1.0), rowfeed::ConfigError);
}
