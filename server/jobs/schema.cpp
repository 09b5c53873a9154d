#include "server/jobs/schema.h"

#include <cmath>

namespace facet::jobs {

json enum_param(const std::vector<std::string>& values, const std::string& def, const std::string& description) {
  return {{"type", "string"}, {"enum", values}, {"default", def}, {"description", description}};
}
json bool_param(bool def, const std::string& description) {
  return {{"type", "boolean"}, {"default", def}, {"description", description}};
}
json int_param(long long def, long long min, long long max, const std::string& description) {
  return {{"type", "integer"}, {"default", def}, {"minimum", min}, {"maximum", max}, {"description", description}};
}
json number_param(double def, double min, double max, const std::string& description) {
  return {{"type", "number"}, {"default", def}, {"minimum", min}, {"maximum", max}, {"description", description}};
}
json optional_int_param(long long min, long long max, const std::string& description) {
  return {{"type", "integer"}, {"minimum", min}, {"maximum", max}, {"description", description}};
}
json optional_number_param(double min, double max, const std::string& description, bool exclusive_min) {
  json j = {{"type", "number"}, {"maximum", max}, {"description", description}};
  j[exclusive_min ? "exclusiveMinimum" : "minimum"] = min;
  return j;
}
std::optional<double> parse_number(const std::string& text) {
  try {
    std::size_t used = 0;
    const double d = std::stod(text, &used);
    if (used != text.size() || !std::isfinite(d)) return std::nullopt;
    return d;
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

json vec3_param(const std::array<double, 3>& def, const std::string& description) {
  return {{"type", "array"}, {"items", {{"type", "number"}}}, {"minItems", 3}, {"maxItems", 3},
          {"default", def}, {"description", description}};
}

json points_param(std::size_t min_items, const std::string& description) {
  return {{"type", "array"},
          {"items", {{"type", "array"}, {"items", {{"type", "number"}}}, {"minItems", 3}, {"maxItems", 3}}},
          {"minItems", min_items},
          {"description", description}};
}

json object_param(const std::string& description, json properties) {
  return {{"type", "object"}, {"properties", std::move(properties)}, {"additionalProperties", false}, {"description", description}};
}

json params_schema(const std::string& title, const std::string& description, json properties) {
  return {{"$schema", "https://json-schema.org/draft/2020-12/schema"},
          {"title", title},
          {"description", description},
          {"type", "object"},
          {"properties", std::move(properties)},
          {"additionalProperties", false}};
}

namespace {
std::string join_errors(const std::vector<ParamError>& e) {
  std::string s;
  for (const auto& x : e) {
    if (!s.empty()) s += "; ";
    s += (x.pointer.empty() ? std::string("/") : x.pointer) + ": " + x.message;
  }
  return s;
}

std::string escape_pointer(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~') out += "~0";
    else if (c == '/') out += "~1";
    else out += c;
  }
  return out;
}

bool has_type(const json& value, const std::string& type) {
  if (type == "object") return value.is_object();
  if (type == "array") return value.is_array();
  if (type == "string") return value.is_string();
  if (type == "boolean") return value.is_boolean();
  if (type == "null") return value.is_null();
  if (type == "number") return value.is_number();
  if (type == "integer") {
    if (value.is_number_integer()) return true;
    if (!value.is_number_float()) return false;
    const double d = value.get<double>();
    return std::isfinite(d) && d == std::floor(d);
  }
  return false;
}
}  // namespace

ParamErrors::ParamErrors(std::vector<ParamError> e) : InvalidInput(join_errors(e)), errors(std::move(e)) {}

std::vector<ParamError> validate(const json& schema, const json& value, const std::string& pointer) {
  std::vector<ParamError> errors;
  auto err = [&](std::string msg) { errors.push_back({pointer, std::move(msg)}); };
  if (schema.contains("type")) {
    const json& t = schema["type"];
    bool ok = false;
    std::string names;
    for (const json& one : t.is_array() ? t : json::array({t})) {
      ok = ok || has_type(value, one.get<std::string>());
      names += (names.empty() ? "" : " or ") + one.get<std::string>();
    }
    if (!ok) {
      err("must be " + std::string(names.front() == 'a' || names.front() == 'i' || names.front() == 'o' ? "an " : "a ") + names);
      return errors;
    }
  }
  if (schema.contains("enum")) {
    bool found = false;
    std::string list;
    for (const json& e : schema["enum"]) {
      found = found || e == value;
      list += (list.empty() ? "" : ", ") + (e.is_string() ? e.get<std::string>() : e.dump());
    }
    if (!found) err("must be one of " + list);
  }
  if (value.is_number()) {
    const double x = value.get<double>();
    if (schema.contains("minimum") && x < schema["minimum"].get<double>()) err("must be at least " + schema["minimum"].dump());
    if (schema.contains("maximum") && x > schema["maximum"].get<double>()) err("must be at most " + schema["maximum"].dump());
    if (schema.contains("exclusiveMinimum") && x <= schema["exclusiveMinimum"].get<double>())
      err("must be greater than " + schema["exclusiveMinimum"].dump());
  }
  if (value.is_array()) {
    if (schema.contains("minItems") && value.size() < schema["minItems"].get<std::size_t>())
      err("must have at least " + schema["minItems"].dump() + " items");
    if (schema.contains("maxItems") && value.size() > schema["maxItems"].get<std::size_t>())
      err("must have at most " + schema["maxItems"].dump() + " items");
    if (schema.contains("items"))
      for (std::size_t i = 0; i < value.size(); ++i) {
        auto sub = validate(schema["items"], value[i], pointer + "/" + std::to_string(i));
        errors.insert(errors.end(), sub.begin(), sub.end());
      }
  }
  if (value.is_object()) {
    const json props = schema.value("properties", json::object());
    if (schema.contains("required"))
      for (const json& r : schema["required"])
        if (!value.contains(r.get<std::string>()))
          errors.push_back({pointer + "/" + escape_pointer(r.get<std::string>()), "is required"});
    for (auto it = value.begin(); it != value.end(); ++it) {
      const std::string p = pointer + "/" + escape_pointer(it.key());
      if (props.contains(it.key())) {
        auto sub = validate(props[it.key()], it.value(), p);
        errors.insert(errors.end(), sub.begin(), sub.end());
      } else if (schema.value("additionalProperties", true) == false) {
        std::string known;
        for (auto k = props.begin(); k != props.end(); ++k) known += (known.empty() ? "" : ", ") + k.key();
        errors.push_back({p, "unknown parameter" + (known.empty() ? std::string() : " (known: " + known + ")")});
      }
    }
  }
  return errors;
}

json apply_defaults(const json& schema, const json& params) {
  json out = params.is_object() ? params : json::object();
  for (auto it = schema["properties"].begin(); it != schema["properties"].end(); ++it)
    if (!out.contains(it.key()) && it.value().contains("default")) out[it.key()] = it.value()["default"];
    else if (it.value().value("type", "") == "object" && it.value().contains("properties")) {
      // Nested objects get their defaults too; an absent one only if it has any.
      json nested = apply_defaults(it.value(), out.value(it.key(), json::object()));
      if (out.contains(it.key()) || !nested.empty()) out[it.key()] = std::move(nested);
    }
  return out;
}

}  // namespace facet::jobs
