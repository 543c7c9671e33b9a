// ParseJson and DumpJson: every text nlohmann refuses is one InputError
// naming its source, and a string that is not UTF-8 can still be answered.
#include "engine/core/json_text.h"

#include <gtest/gtest.h>

#include <string>

#include "engine/core/error.h"

namespace cairn {
namespace {

std::string ErrorOf(const std::string& text) {
  try {
    ParseJson(text, "doc.json");
  } catch (const InputError& error) {
    return error.what();
  }
  return "parsed";
}

TEST(ParseJson, ASyntaxErrorNamesTheSourceLineAndColumn) {
  EXPECT_EQ(ErrorOf("{\"a\": 1,\n"),
            "doc.json: not valid JSON (parse error at line 2, column 1: syntax error while parsing "
            "object key - unexpected end of input; expected string literal)");
}

TEST(ParseJson, ANumberTooLargeForADoubleIsAnInputErrorNotACrash) {
  // nlohmann throws out_of_range.406 here, not parse_error: a reader that
  // caught only parse_error ended the process (the plan and project fuzz
  // targets' first finding).
  EXPECT_EQ(ErrorOf("{\"x\": 1e999999}"),
            "doc.json: not valid JSON (number overflow parsing '1e999999')");
}

TEST(ParseJson, AVeryLongMessageIsCutToOneReadableLine) {
  const std::string message = ErrorOf("[" + std::string(5000, '9') + "e99999]");
  EXPECT_LT(message.size(), 260u) << message;
  EXPECT_EQ(message.rfind("doc.json: not valid JSON (number overflow parsing '999", 0), 0u)
      << message;
  EXPECT_EQ(message.find('\n'), std::string::npos);
}

TEST(ParseJson, ValidTextParses) {
  EXPECT_EQ(ParseJson("{\"a\": [1, 2]}", "doc.json").at("a").at(1), 2);
}

TEST(DumpJson, BytesThatAreNotUtf8BecomeTheReplacementCharacter) {
  const nlohmann::json value{{"error", std::string("method 'GET\x85' not allowed")}};
  EXPECT_THROW(value.dump(), nlohmann::json::type_error);  // what the web API crashed on
  EXPECT_EQ(DumpJson(value), "{\"error\":\"method 'GET\xEF\xBF\xBD' not allowed\"}");
}

}  // namespace
}  // namespace cairn
