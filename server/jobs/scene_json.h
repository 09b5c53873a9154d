#pragma once
// The scene tree of ../shared/SPEC.md §4 in JSON, shared by the implicit, level-set and fluid
// jobs: nodes {"op": ...} with points and vectors as [x, y, z].

#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "core/implicit/marching_cubes.h"
#include "core/implicit/scene.h"
#include "core/mesh/mesh.h"
#include "server/jobs/schema.h"

namespace facet::jobs {

//! Where a scene's `mesh` nodes find their meshes: stored meshes by id (the server), mesh
//! files by path (the CLI).
class SceneMeshes {
 public:
  virtual ~SceneMeshes() = default;
  struct Found {
    BoundingBox box;  //!< of the mesh's vertices
    //! Reads the mesh; called when the scene is first evaluated, from any thread.
    std::function<std::shared_ptr<const Mesh>()> load;
  };
  //! The mesh `ref` names; InvalidInput, saying why, when there is none.
  virtual Found find(const std::string& ref) const = 0;
};

//! Builds the scene; ParamErrors with the pointer (under `pointer`) of the first bad node:
//! unknown ops or fields, missing fields, wrong shapes, non-finite numbers, degenerate values,
//! and `mesh` nodes that `meshes` cannot find (all of them when it is null).
implicit::NodePtr parse_scene(const json& node, const std::string& pointer, const SceneMeshes* meshes);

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
