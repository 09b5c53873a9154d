#include "core/mesh/mesh.h"

#include <cmath>

#include "core/mesh/errors.h"

namespace facet {

Index Mesh::add_face(std::span<const Index> vertices) {
  corners.insert(corners.end(), vertices.begin(), vertices.end());
  face_offsets.push_back(static_cast<Index>(corners.size()));
  return static_cast<Index>(face_offsets.size() - 2);
}

namespace {
template <class T>
void validate_attribute(const Attribute<T>& a, const Mesh& m, const std::string& what,
                        const char* name) {
  if (a.empty()) {
    if (!a.indices.empty())
      throw InvalidInput(what + ": " + name + " has indices but no values");
    return;
  }
  if (a.per_corner()) {
    if (a.indices.size() != m.corners.size())
      throw InvalidInput(what + ": " + name + " has " + std::to_string(a.indices.size()) +
                         " corner indices for " + std::to_string(m.corners.size()) + " corners");
    for (Index i : a.indices)
      if (i >= a.values.size())
        throw InvalidInput(what + ": " + name + " index " + std::to_string(i) + " out of range");
  } else if (a.values.size() != m.positions.size()) {
    throw InvalidInput(what + ": " + name + " has " + std::to_string(a.values.size()) +
                       " values for " + std::to_string(m.positions.size()) + " vertices");
  }
  for (const T& v : a.values)
    if (!v.allFinite()) throw InvalidInput(what + ": " + name + " has a non-finite value");
}
}  // namespace

void Mesh::validate(const std::string& what) const {
  if (face_offsets.empty() || face_offsets.front() != 0 || face_offsets.back() != corners.size())
    throw InvalidInput(what + ": face offsets do not match the corner array");
  for (std::size_t f = 0; f + 1 < face_offsets.size(); ++f)
    if (face_offsets[f + 1] < face_offsets[f])
      throw InvalidInput(what + ": face offsets are not increasing at face " + std::to_string(f));
  for (std::size_t i = 0; i < positions.size(); ++i)
    if (!positions[i].allFinite())
      throw InvalidInput(what + ": vertex " + std::to_string(i) + " has a non-finite coordinate");
  for (Index v : corners)
    if (v >= positions.size())
      throw InvalidInput(what + ": face vertex index " + std::to_string(v) + " out of range (" +
                         std::to_string(positions.size()) + " vertices)");
  for (const auto& line : polylines)
    for (Index v : line)
      if (v >= positions.size()) throw InvalidInput(what + ": polyline index out of range");
  for (const auto& e : edge_sharpness)
    if (e.a >= positions.size() || e.b >= positions.size() || e.a == e.b || !(e.sharpness >= 0) || !std::isfinite(e.sharpness))
      throw InvalidInput(what + ": crease tag on edge (" + std::to_string(e.a) + ", " + std::to_string(e.b) +
                         ") needs two distinct vertices in range and a finite sharpness ≥ 0");
  for (const auto& c : vertex_sharpness)
    if (c.v >= positions.size() || !(c.sharpness >= 0) || !std::isfinite(c.sharpness))
      throw InvalidInput(what + ": corner tag on vertex " + std::to_string(c.v) +
                         " needs a vertex in range and a finite sharpness ≥ 0");
  validate_attribute(normals, *this, what, "normals");
  validate_attribute(texcoords, *this, what, "texcoords");
  validate_attribute(colors, *this, what, "colors");
}

}  // namespace facet
