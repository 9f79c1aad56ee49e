#include "json_schema.h"

#include <gtest/gtest.h>

#include <fstream>

namespace pipeslam {
namespace {

const nlohmann::json kSchema = nlohmann::json::parse(R"({
  "type": "object",
  "additionalProperties": false,
  "required": ["name", "runs"],
  "properties": {
    "name": {"type": "string", "enum": ["a", "b"]},
    "count": {"type": "integer", "minimum": 0},
    "runs": {"type": "array", "items": {"$ref": "#/$defs/run"}},
    "free": {"type": "object", "additionalProperties": {"type": "number"}},
    "pair": {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2}
  },
  "$defs": {
    "run": {"type": "object", "additionalProperties": false, "required": ["rmse"],
            "properties": {"rmse": {"type": "number"}, "note": {"type": "string"}}}
  }
})");

SchemaCheck Check(const std::string& document) {
  SchemaCheck check;
  CheckAgainstSchema(kSchema, nlohmann::json::parse(document), check);
  return check;
}

TEST(JsonSchema, ADocumentThatFitsHasNoErrorsAndNamesThePropertiesItUsed) {
  const SchemaCheck c = Check(R"({"name": "a", "count": 3, "runs": [{"rmse": 0.1}, {"rmse": 2}],
                                 "free": {"x": 1.5}})");
  EXPECT_TRUE(c.errors.empty()) << c.errors.front();
  EXPECT_EQ(c.properties_used,
            (std::set<std::string>{"#/properties/name", "#/properties/count", "#/properties/runs",
                                   "#/properties/free", "#/$defs/run/properties/rmse"}));
}

TEST(JsonSchema, EachKindOfMismatchIsReportedWhereItIs) {
  const auto one = [](const std::string& doc) {
    const SchemaCheck c = Check(doc);
    return c.errors.size() == 1 ? c.errors[0] : "(" + std::to_string(c.errors.size()) + " errors)";
  };
  EXPECT_EQ(one(R"({"name": "a", "runs": [], "extra": 1})"), "/: unknown key 'extra'");
  EXPECT_EQ(one(R"({"name": "a"})"), "/: missing key 'runs'");
  EXPECT_EQ(one(R"({"name": "c", "runs": []})"), "/name: \"c\" is not one of [\"a\",\"b\"]");
  EXPECT_EQ(one(R"({"name": "a", "runs": [], "count": 1.5})"),
            "/count: expected \"integer\", found number");
  EXPECT_EQ(one(R"({"name": "a", "runs": [], "count": -1})"), "/count: -1 is below the minimum 0");
  EXPECT_EQ(one(R"({"name": "a", "runs": [{"rmse": 1}, {"rmse": "x"}]})"),
            "/runs/1/rmse: expected \"number\", found string");
  EXPECT_EQ(one(R"({"name": "a", "runs": [{"rmse": 1, "rsme": 2}]})"),
            "/runs/0: unknown key 'rsme'");
  EXPECT_EQ(one(R"({"name": "a", "runs": [], "free": {"x": true}})"),
            "/free/x: expected \"number\", found boolean");
  EXPECT_EQ(one(R"({"name": "a", "runs": [], "pair": [1, 2]})"), "(0 errors)");
  EXPECT_EQ(one(R"({"name": "a", "runs": [], "pair": [1]})"),
            "/pair: 1 items, fewer than the minimum 2");
  EXPECT_EQ(one(R"({"name": "a", "runs": [], "pair": [1, 2, 3]})"),
            "/pair: 3 items, more than the maximum 2");
}

TEST(JsonSchema, AKeywordTheCheckerDoesNotKnowIsAnErrorNotIgnored) {
  const nlohmann::json schema = {{"type", "string"}, {"pattern", "^a"}};
  SchemaCheck c;
  CheckAgainstSchema(schema, "b", c);
  ASSERT_EQ(c.errors.size(), 1u);
  EXPECT_NE(c.errors[0].find("'pattern'"), std::string::npos);
  const nlohmann::json dangling = {{"$ref", "#/$defs/none"}};
  SchemaCheck d;
  CheckAgainstSchema(dangling, 1, d);
  ASSERT_EQ(d.errors.size(), 1u);
  EXPECT_NE(d.errors[0].find("does not exist"), std::string::npos);
}

TEST(JsonSchema, SchemaPropertiesListsEveryDeclaredPropertyOnce) {
  EXPECT_EQ(SchemaProperties(kSchema),
            (std::set<std::string>{"#/properties/name", "#/properties/count", "#/properties/runs",
                                   "#/properties/free", "#/properties/pair",
                                   "#/$defs/run/properties/rmse", "#/$defs/run/properties/note"}));
}

// The report's schema is well formed for this checker at the top of each definition: an empty
// object reports only missing keys (no unsupported keyword, no dangling $ref). The report tests
// (tests/mission/report_schema_test.cpp) reach every property below.
TEST(JsonSchema, TheReportSchemaUsesOnlyWhatTheCheckerSupports) {
  std::ifstream in(std::string(PIPESLAM_WEB_DIR) + "/report.schema.json");
  ASSERT_TRUE(in) << "web/ui/report.schema.json";
  const nlohmann::json schema = nlohmann::json::parse(in);
  std::vector<std::string> refs = {"#"};
  for (const auto& [name, unused] : schema["$defs"].items()) refs.push_back("#/$defs/" + name);
  for (const std::string& ref : refs) {
    SchemaCheck c;
    CheckAgainstSchema(schema, nlohmann::json::object(), c, ref);
    for (const std::string& e : c.errors) {
      EXPECT_EQ(e.find("schema"), std::string::npos) << ref << ": " << e;
    }
  }
}

}  // namespace
}  // namespace pipeslam
