#pragma once
// The scene tree of ../shared/SPEC.md §4 in JSON, shared by the implicit, level-set and fluid
// jobs: nodes {"op": ...} with points and vectors as [x, y, z].

#include <string>

#include "core/implicit/marching_cubes.h"
#include "core/implicit/scene.h"
#include "server/jobs/schema.h"

namespace facet::jobs {

//! Builds the scene; ParamErrors with the pointer (under `pointer`) of the first bad node:
//! unknown ops or fields, missing fields, wrong shapes, non-finite numbers, degenerate values.
implicit::NodePtr parse_scene(const json& node, const std::string& pointer);

//! The scene's box padded by 5% of its largest side on every side; ParamErrors at
//! `pointer` when the scene is unbounded.
BoundingBox scene_bounds(const implicit::Node& scene, const std::string& pointer);

//! A sampling grid as job reports show it: samples, spacing, cells, origin.
json grid_json(const implicit::Grid& grid);

//! The schema of a `bounds` parameter: {min: [x,y,z], max: [x,y,z]}.
json bounds_param(const std::string& description);
//! The params' `bounds` ({min, max}, max above min on every axis); ParamErrors at
//! /params/bounds otherwise.
BoundingBox bounds_of(const json& params);

}  // namespace facet::jobs
