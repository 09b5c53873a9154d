#pragma once
// The readers and writers of each format (internal to core/io).

#include <string>
#include <string_view>

#include "core/io/mesh_io.h"

namespace facet::io {

Mesh read_obj(std::string_view data, const std::string& name);
Mesh read_ply(std::string_view data, const std::string& name);
Mesh read_stl(std::string_view data, const std::string& name);
Mesh read_off(std::string_view data, const std::string& name);
//! `base_dir`: where external buffers are read from; empty refuses every external file.
Mesh read_gltf(std::string_view data, const std::string& name, bool binary, const std::string& base_dir);

std::string write_obj(const Mesh& mesh);
std::string write_ply(const Mesh& mesh);
std::string write_stl(const Mesh& mesh);
std::string write_off(const Mesh& mesh);
std::string write_gltf(const std::vector<SceneNode>& nodes, const WriteOptions& options, bool binary);

//! Face counts and sizes from a header are checked against this before allocating.
inline constexpr std::size_t kMaxElements = std::size_t(1) << 31;

}  // namespace facet::io
