#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include "hal/address.hpp"
#include "common/config_error.hpp"
#include "hal/symbol_table.hpp"

using namespace rowfeed::hal;
using rowfeed::ConfigError;
using rowfeed::load_json_file;

TEST_CASE("S7 addresses parse and print canonically", "[hal][address]") {
  auto a = parse_address("I0.3");
  REQUIRE(a);
  CHECK(a->area == Area::input);
  CHECK(a->width == Width::bit);
  CHECK(a->byte == 0);
  CHECK(a->bit == 3);
  CHECK(parse_address("vw100")->str() == "VW100");
  CHECK(parse_address("MD20")->size_bytes() == 4);
  CHECK(parse_address("AIW16")->area == Area::analog_input);
  CHECK(parse_address("Q1.7")->str() == "Q1.7");
}

TEST_CASE("bad addresses are refused with a reason", "[hal][address]") {
  std::string why;
  CHECK_FALSE(parse_address("I0.8", &why));
  CHECK(why.find("bit must be 0..7") != std::string::npos);
  CHECK_FALSE(parse_address("X1.0", &why));
  CHECK_FALSE(parse_address("I0", &why));
  CHECK_FALSE(parse_address("AIW3", &why));
  CHECK(why.find("even") != std::string::npos);
}

TEST_CASE("the project's symbol table loads", "[hal][symbols]") {
  auto t = SymbolTable::load(ROWFEED_SOURCE_DIR "/config/symbols.json");
  const Symbol& home = t.at("I_H_HOME");
  CHECK(home.address.str() == "I0.0");
  CHECK(home.type == DataType::BOOL);
  CHECK(t.at("Q_LAMP_FAULT").safe_value == 1.0);
  CHECK(t.at("AI_ROD_MM").unit == "mm");
  CHECK(t.in_area(Area::input).size() == 14);
}

TEST_CASE("symbol table errors name the entry and the key", "[hal][symbols]") {
  auto j = nlohmann::json::parse(R"({"symbols":[{"name":"A","address":"I0.0","type":"BOOL"},
                                               {"name":"B","address":"I0.0","type":"BOOL"}]})");
  REQUIRE_THROWS_WITH(SymbolTable::from_json(j, "t.json"),
                      Catch::Contains("t.json") && Catch::Contains("overlaps 'A'"));
  j = nlohmann::json::parse(R"({"symbols":[{"name":"W","address":"MW10","type":"BOOL"}]})");
  REQUIRE_THROWS_WITH(SymbolTable::from_json(j, "t.json"),
                      Catch::Contains("symbols[0] (W)") && Catch::Contains("does not fit"));
  j = nlohmann::json::parse(R"({"symbols":[{"name":"W","type":"BOOL"}]})");
  REQUIRE_THROWS_WITH(SymbolTable::from_json(j, "t.json"), Catch::Contains("symbols[0] (W).address: missing"));
  j = nlohmann::json::parse(R"({"symbols":[{"name":"W","address":"I0.1","type":"BOOL","safe":true}]})");
  REQUIRE_THROWS_WITH(SymbolTable::from_json(j, "t.json"), Catch::Contains("only for outputs"));
  // Unknown keys are refused, named with the nearest known one; '_' keys are notes.
  j = nlohmann::json::parse(R"({"_about": "x", "symbols":[{"name":"W","address":"I0.1","type":"BOOL","_why":"y",
                                 "filter":6.4}]})");
  REQUIRE_THROWS_WITH(SymbolTable::from_json(j, "t.json"),
                      Catch::Contains("t.json: symbols[0] (W).filter: unknown key 'filter' (did you mean 'filter_ms'?)"));
  j = nlohmann::json::parse(R"({"_about": "x", "symbol":[]})");
  REQUIRE_THROWS_WITH(SymbolTable::from_json(j, "t.json"), Catch::Contains("t.json: symbols: missing"));
}

TEST_CASE("unknown names get the nearest ones", "[hal][symbols]") {
  auto t = SymbolTable::load(ROWFEED_SOURCE_DIR "/config/symbols.json");
  REQUIRE_THROWS_WITH(t.at("I_H_HOM"), Catch::Contains("nearest: I_H_HOME"));
  auto near = t.nearest("Q_ROD");
  REQUIRE(near.size() >= 2);
  CHECK(near[0].rfind("Q_ROD", 0) == 0);
}

TEST_CASE("word symbols overlap their bytes", "[hal][symbols]") {
  SymbolTable t;
  t.add({"W", *parse_address("MW10"), DataType::WORD, {}, {}, 0});
  CHECK_THROWS_AS(t.add({"B", *parse_address("MB11"), DataType::BYTE, {}, {}, 0}), ConfigError);
  CHECK_NOTHROW(t.add({"C", *parse_address("MB12"), DataType::BYTE, {}, {}, 0}));
  CHECK_THROWS_AS(t.add({"D", *parse_address("M10.4"), DataType::BOOL, {}, {}, 0}), ConfigError);
}

TEST_CASE("missing files and bad JSON say where", "[hal][config]") {
  REQUIRE_THROWS_WITH(load_json_file("/nonexistent/x.json"), Catch::Contains("cannot open"));
}
