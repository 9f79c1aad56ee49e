#include "json_schema.h"

#include <algorithm>
#include <stdexcept>

namespace pipeslam {

namespace {

const std::set<std::string>& KnownKeywords() {
  static const std::set<std::string> known = {
      "$schema", "$id",      "$defs",   "title",      "description",          "type",
      "enum",    "minimum",  "$ref",    "properties", "additionalProperties", "required",
      "items",   "minItems", "maxItems"};
  return known;
}

bool HasType(const nlohmann::json& v, const std::string& type) {
  if (type == "object") return v.is_object();
  if (type == "array") return v.is_array();
  if (type == "string") return v.is_string();
  if (type == "boolean") return v.is_boolean();
  if (type == "null") return v.is_null();
  if (type == "integer") return v.is_number_integer();
  if (type == "number") return v.is_number();
  return false;
}

// The schema a "$ref" names (its location is the ref itself); null when there is none.
const nlohmann::json* Resolve(const nlohmann::json& root, const std::string& ref) {
  if (ref == "#") return &root;
  const std::string prefix = "#/$defs/";
  if (ref.rfind(prefix, 0) != 0) return nullptr;
  const std::string name = ref.substr(prefix.size());
  if (!root.contains("$defs") || !root["$defs"].contains(name)) return nullptr;
  return &root["$defs"][name];
}

class Checker {
 public:
  Checker(const nlohmann::json& root, SchemaCheck& out) : root_(root), out_(out) {}

  void Check(const nlohmann::json& schema, const std::string& at, const nlohmann::json& v,
             const std::string& where) {
    if (!schema.is_object()) return Fail(where, "the schema at " + at + " is not an object");
    for (const auto& [key, unused] : schema.items()) {
      if (!KnownKeywords().count(key))
        Fail(where,
             "the schema at " + at + " uses '" + key + "', which this checker does not support");
    }
    if (schema.contains("$ref")) {
      const std::string ref = schema["$ref"].get<std::string>();
      const nlohmann::json* target = Resolve(root_, ref);
      if (!target)
        return Fail(where, "the schema at " + at + " refers to " + ref + ", which does not exist");
      Check(*target, ref, v, where);
    }
    if (schema.contains("type")) {
      const nlohmann::json& t = schema["type"];
      const bool ok = t.is_string()
                          ? HasType(v, t.get<std::string>())
                          : std::any_of(t.begin(), t.end(), [&](const nlohmann::json& one) {
                              return HasType(v, one.get<std::string>());
                            });
      if (!ok) return Fail(where, "expected " + t.dump() + ", found " + std::string(v.type_name()));
    }
    if (schema.contains("enum") &&
        std::find(schema["enum"].begin(), schema["enum"].end(), v) == schema["enum"].end()) {
      Fail(where, v.dump() + " is not one of " + schema["enum"].dump());
    }
    if (schema.contains("minimum") && v.is_number() &&
        v.get<double>() < schema["minimum"].get<double>()) {
      Fail(where, v.dump() + " is below the minimum " + schema["minimum"].dump());
    }
    if (v.is_array()) {
      if (schema.contains("minItems") && v.size() < schema["minItems"].get<std::size_t>())
        Fail(where, std::to_string(v.size()) + " items, fewer than the minimum " +
                        schema["minItems"].dump());
      if (schema.contains("maxItems") && v.size() > schema["maxItems"].get<std::size_t>())
        Fail(where, std::to_string(v.size()) + " items, more than the maximum " +
                        schema["maxItems"].dump());
    }
    if (v.is_object()) CheckObject(schema, at, v, where);
    if (v.is_array() && schema.contains("items")) {
      for (std::size_t i = 0; i < v.size(); ++i) {
        Check(schema["items"], at + "/items", v[i], where + "/" + std::to_string(i));
      }
    }
  }

 private:
  void CheckObject(const nlohmann::json& schema, const std::string& at, const nlohmann::json& v,
                   const std::string& where) {
    static const nlohmann::json kNoProperties = nlohmann::json::object();
    const nlohmann::json& properties =
        schema.contains("properties") ? schema["properties"] : kNoProperties;
    for (const auto& [key, value] : v.items()) {
      if (properties.contains(key)) {
        const std::string location = at + "/properties/" + key;
        out_.properties_used.insert(location);
        Check(properties[key], location, value, where + "/" + key);
      } else if (schema.contains("additionalProperties")) {
        const nlohmann::json& extra = schema["additionalProperties"];
        if (extra.is_boolean() && !extra.get<bool>()) {
          Fail(where, "unknown key '" + key + "'");
        } else if (extra.is_object()) {
          Check(extra, at + "/additionalProperties", value, where + "/" + key);
        }
      }
    }
    if (schema.contains("required")) {
      for (const auto& key : schema["required"]) {
        if (!v.contains(key.get<std::string>()))
          Fail(where, "missing key '" + key.get<std::string>() + "'");
      }
    }
  }

  void Fail(const std::string& where, const std::string& what) {
    out_.errors.push_back((where.empty() ? "/" : where) + ": " + what);
  }

  const nlohmann::json& root_;
  SchemaCheck& out_;
};

void CollectProperties(const nlohmann::json& schema, const std::string& at,
                       std::set<std::string>& out) {
  if (!schema.is_object()) return;
  if (schema.contains("properties")) {
    for (const auto& [key, sub] : schema["properties"].items()) {
      out.insert(at + "/properties/" + key);
      CollectProperties(sub, at + "/properties/" + key, out);
    }
  }
  if (schema.contains("items")) CollectProperties(schema["items"], at + "/items", out);
  if (schema.contains("additionalProperties")) {
    CollectProperties(schema["additionalProperties"], at + "/additionalProperties", out);
  }
}

}  // namespace

void CheckAgainstSchema(const nlohmann::json& root_schema, const nlohmann::json& value,
                        SchemaCheck& check, const std::string& schema_ref) {
  const nlohmann::json* schema = Resolve(root_schema, schema_ref);
  if (!schema) {
    check.errors.push_back("/: the schema has no " + schema_ref);
    return;
  }
  Checker(root_schema, check).Check(*schema, schema_ref, value, "");
}

std::set<std::string> SchemaProperties(const nlohmann::json& root_schema) {
  std::set<std::string> out;
  CollectProperties(root_schema, "#", out);
  if (root_schema.contains("$defs")) {
    for (const auto& [name, def] : root_schema["$defs"].items()) {
      CollectProperties(def, "#/$defs/" + name, out);
    }
  }
  return out;
}

}  // namespace pipeslam
