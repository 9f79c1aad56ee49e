// A JSON document checked against a JSON Schema (draft 2020-12), the subset that
// web/ui/report.schema.json uses: type, enum, minimum, properties, required,
// additionalProperties (false or a schema), items, minItems, maxItems and $ref to "#/$defs/NAME".
// Any other keyword is reported as unsupported rather than ignored, so a schema cannot promise a
// check that is not made. The web UI holds the same checker in JavaScript
// (web/ui/report_schema.js).
#pragma once

#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

namespace pipeslam {

struct SchemaCheck {
  // "<where in the document>: <what is wrong>", e.g. "/map/cooperative: unknown key 'ghost'".
  std::vector<std::string> errors;
  // The schema locations of the properties the document wrote, e.g.
  // "#/properties/methods/properties/baseline" or "#/$defs/method/properties/ape".
  std::set<std::string> properties_used;
};

// Checks `value` against the schema at `schema_ref` ("#" for the root, "#/$defs/NAME" for a
// definition) of `root_schema`, adding to `check`.
void CheckAgainstSchema(const nlohmann::json& root_schema, const nlohmann::json& value,
                        SchemaCheck& check, const std::string& schema_ref = "#");

// Every property location the schema declares (the same spelling as properties_used).
std::set<std::string> SchemaProperties(const nlohmann::json& root_schema);

}  // namespace pipeslam
