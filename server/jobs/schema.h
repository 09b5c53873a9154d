#pragma once
// Parameter schemas: a small builder for the JSON Schemas of job parameters (each default
// taken from the C++ options struct, so the two cannot drift), and a validator for the
// subset of JSON Schema those schemas use. Errors carry a JSON pointer to the bad field.

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/mesh/errors.h"

namespace facet::jobs {

using json = nlohmann::json;

json enum_param(const std::vector<std::string>& values, const std::string& def, const std::string& description);
json bool_param(bool def, const std::string& description);
json int_param(long long def, long long min, long long max, const std::string& description);
json number_param(double def, double min, double max, const std::string& description);
//! Parameters without a default: absent unless given.
json optional_int_param(long long min, long long max, const std::string& description);
json optional_number_param(double min, double max, const std::string& description, bool exclusive_min = false);
//! The whole of `text` as a finite number, or nothing (for flags and query parameters).
std::optional<double> parse_number(const std::string& text);

//! A point or vector [x, y, z].
json vec3_param(const std::array<double, 3>& def, const std::string& description);
//! An array of points [[x, y, z], ...] without a default.
json points_param(std::size_t min_items, const std::string& description);
//! A nested object of parameters (each with its default) and nothing else.
json object_param(const std::string& description, json properties);
//! The schema of a job type's params: an object with these properties and nothing else.
json params_schema(const std::string& title, const std::string& description, json properties);

struct ParamError {
  std::string pointer;  //!< RFC 6901 pointer into the job document, e.g. "/params/levels"
  std::string message;
};

//! A job document that does not fit its schema.
struct ParamErrors : InvalidInput {
  explicit ParamErrors(std::vector<ParamError> e);
  std::vector<ParamError> errors;
};

//! Validates `value` against `schema`; pointers are prefixed with `pointer`.
std::vector<ParamError> validate(const json& schema, const json& value, const std::string& pointer = "");
//! `params` with every missing property of `schema` filled with its default.
json apply_defaults(const json& schema, const json& params);

}  // namespace facet::jobs
