// STL, ascii and binary. Triangles are read as separate corners; read_mesh() welds equal
// positions afterwards (exactly, as the format repeats each vertex per facet).

#include <cmath>

#include "core/io/formats.h"
#include "core/io/text_reader.h"
#include "core/mesh/mesh_ops.h"

namespace facet::io {

namespace {

bool looks_binary(std::string_view data) {
  if (data.size() < 84) return false;
  std::uint32_t n;
  std::memcpy(&n, data.data() + 80, 4);
  if (84 + 50ull * n == data.size()) return true;
  // Not an exact fit: ascii if it starts with "solid" (after spaces), else binary.
  std::size_t i = 0;
  while (i < data.size() && std::isspace(static_cast<unsigned char>(data[i]))) ++i;
  return data.substr(i, 5) != "solid";
}

Mesh read_binary(std::string_view data, const std::string& name) {
  ByteReader in(data, name);
  in.skip(80, "header");
  const std::uint32_t n = in.read<std::uint32_t>("triangle count");
  if (50ull * n > in.remaining())
    in.fail("header claims " + std::to_string(n) + " triangles, which need " + std::to_string(50ull * n) +
            " bytes; " + std::to_string(in.remaining()) + " are left");
  Mesh mesh;
  mesh.positions.reserve(3ull * n);
  mesh.corners.reserve(3ull * n);
  mesh.face_offsets.reserve(n + 1ull);
  for (std::uint32_t t = 0; t < n; ++t) {
    in.skip(12, "facet normal");
    for (int k = 0; k < 3; ++k) {
      Vec3f p;
      for (int j = 0; j < 3; ++j) p[j] = in.read<float>("vertex");
      if (!p.allFinite()) in.fail("triangle " + std::to_string(t) + " has a non-finite coordinate");
      mesh.corners.push_back(static_cast<Index>(mesh.positions.size()));
      mesh.positions.push_back(p);
    }
    mesh.face_offsets.push_back(static_cast<Index>(mesh.corners.size()));
    in.skip(2, "attribute byte count");
  }
  return mesh;
}

Mesh read_ascii(std::string_view data, const std::string& name) {
  TextReader in(data, name);
  Mesh mesh;
  std::string_view line, tok;
  int in_loop = -1;  // corners seen in the current loop, -1 outside
  bool solid = false;
  while (in.next_line(line)) {
    std::string_view s = line;
    if (!next_token(s, tok)) continue;
    if (tok == "solid") { solid = true; continue; }
    if (!solid) in.fail("expected 'solid' at the start of an ascii STL file");
    if (tok == "outer") {
      if (in_loop >= 0) in.fail("'outer loop' inside a loop");
      in_loop = 0;
    } else if (tok == "vertex") {
      if (in_loop < 0) in.fail("'vertex' outside a loop");
      Vec3f p;
      for (int j = 0; j < 3; ++j) {
        if (!next_token(s, tok)) in.fail("a vertex needs three coordinates");
        p[j] = static_cast<float>(parse_double(tok, in, "vertex coordinate"));
      }
      if (!p.allFinite()) in.fail("vertex coordinate out of float range");
      mesh.positions.push_back(p);
      ++in_loop;
    } else if (tok == "endloop") {
      if (in_loop < 3) in.fail("a facet needs at least three vertices");
      std::vector<Index> face(static_cast<std::size_t>(in_loop));
      for (int k = 0; k < in_loop; ++k) face[k] = static_cast<Index>(mesh.positions.size() - in_loop + k);
      mesh.add_face(face);
      in_loop = -1;
    } else if (tok == "facet" || tok == "endfacet" || tok == "endsolid") {
      continue;
    } else {
      in.fail("unexpected '" + std::string(tok.substr(0, 40)) + "' in an ascii STL file");
    }
  }
  if (in_loop >= 0) in.fail("the file ends inside a facet");
  return mesh;
}

}  // namespace

Mesh read_stl(std::string_view data, const std::string& name) {
  return looks_binary(data) ? read_binary(data, name) : read_ascii(data, name);
}

std::string write_stl(const Mesh& in) {
  const Mesh mesh = triangulate(in);
  std::string out(80, '\0');
  const std::string title = "binary STL written by Facet";
  out.replace(0, title.size(), title);
  auto put = [&](const auto& x) { out.append(reinterpret_cast<const char*>(&x), sizeof x); };
  put(static_cast<std::uint32_t>(mesh.num_faces()));
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    auto c = mesh.face(f);
    const Vec3f &a = mesh.positions[c[0]], &b = mesh.positions[c[1]], &d = mesh.positions[c[2]];
    Vec3f n = (b - a).cross(d - a);
    if (n.norm() > 0) n.normalize();
    for (int k = 0; k < 3; ++k) put(n[k]);
    for (const Vec3f* p : {&a, &b, &d})
      for (int k = 0; k < 3; ++k) put((*p)[k]);
    put(std::uint16_t{0});
  }
  return out;
}

}  // namespace facet::io
