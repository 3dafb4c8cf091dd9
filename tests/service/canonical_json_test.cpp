// canonical_json: the fingerprint of an idempotent request (issue 38). Equal documents, however
// written, give one text; different ones never do.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "service/api/server.hpp"

namespace {

using boxdem::service::api::canonical_json;
using nlohmann::json;

std::string canon(const std::string& text) {
  return canonical_json(json::parse(text));
}

TEST(CanonicalJson, IntegralNumbersAreOneNumberHoweverWritten) {
  EXPECT_EQ(canon(R"({"seed": 1})"), R"({"seed":1})");
  for (const char* same :
       {R"({"seed": 1.0})", R"({"seed": 1e0})", R"({"seed": 10E-1})", R"({"seed": 0.1e1})"}) {
    EXPECT_EQ(canon(same), R"({"seed":1})") << same;
  }
  EXPECT_EQ(canon("-0.0"), "0");
  EXPECT_EQ(canon("[-3.0, 2.5, 0.25e1]"), "[-3,2.5,2.5]");
  EXPECT_EQ(canon("1e18"), "1000000000000000000");
  EXPECT_EQ(canon("0.1"), canon("1e-1"));
  EXPECT_NE(canon("1"), canon("1.5"));
  EXPECT_NE(canon("1"), canon("\"1\""));
  EXPECT_NE(canon("1"), canon("true"));
}

TEST(CanonicalJson, KeysSortedWhitespaceAndEscapesGone) {
  EXPECT_EQ(canon(R"({ "b": [1, {"d": 2, "c": 3}], "a": "\u0041\u00e9" })"),
            "{\"a\":\"A\xc3\xa9\",\"b\":[1,{\"c\":3,\"d\":2}]}");
  EXPECT_NE(canon(R"({"a": {"b": 1}})"), canon(R"({"a": {"b": 2}})"));
  // Large values outside int64 stay what they were.
  EXPECT_EQ(canon("18446744073709551615"), "18446744073709551615");
  EXPECT_EQ(canon("1e300"), json(1e300).dump());
}

}  // namespace
