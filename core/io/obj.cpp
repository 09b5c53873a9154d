// Wavefront OBJ: polygons are kept as they are; v/vt/vn indices (negative ones relative to
// the end) become per-corner attributes; `l` lines become polylines; `v x y z r g b` colours
// are read; `t crease 2/1/0 V0 V1 SHARPNESS` and `t corner 1/1/0 V SHARPNESS` (OpenSubdiv's
// tags, 0-based vertex indices) become sharpness tags; o, g, s, usemtl, mtllib, other tags
// and other statements are skipped.

#include <charconv>
#include <cmath>

#include "core/io/formats.h"
#include "core/io/text_reader.h"

namespace facet::io {

namespace {

// Resolves a 1-based (or negative, relative) OBJ index against `count` elements.
Index resolve(std::string_view tok, std::size_t count, const TextReader& in, const char* what) {
  const long long i = parse_int(tok, in, what);
  long long r = i > 0 ? i - 1 : static_cast<long long>(count) + i;
  if (i == 0 || r < 0 || r >= static_cast<long long>(count))
    in.fail(std::string(what) + " " + std::string(tok) + " out of range (" + std::to_string(count) +
            " defined so far)");
  return static_cast<Index>(r);
}

}  // namespace

Mesh read_obj(std::string_view data, const std::string& name) {
  TextReader in(data, name);
  Mesh mesh;
  std::vector<Vec4f> vertex_colors;
  bool any_color = false;
  std::vector<Vec2f> vt;
  std::vector<Vec3f> vn;
  std::vector<Index> tex_idx, nrm_idx;  // per corner, kInvalidIndex where a corner has none
  bool any_tex = false, any_nrm = false;
  std::string_view line, tok;
  std::vector<Index> face;
  while (in.next_line(line)) {
    std::string_view s = line;
    if (!next_token(s, tok) || tok[0] == '#') continue;
    if (tok == "v") {
      double c[7];
      int n = 0;
      while (n < 7 && next_token(s, tok)) c[n++] = parse_double(tok, in, "vertex coordinate");
      if (n < 3) in.fail("a vertex needs three coordinates");
      mesh.positions.emplace_back(float(c[0]), float(c[1]), float(c[2]));
      if (!mesh.positions.back().allFinite()) in.fail("vertex coordinate out of float range");
      if (n >= 6) {
        any_color = true;
        vertex_colors.resize(mesh.positions.size() - 1, Vec4f(1, 1, 1, 1));
        vertex_colors.emplace_back(float(c[3]), float(c[4]), float(c[5]), n == 7 ? float(c[6]) : 1.0f);
      }
    } else if (tok == "vt") {
      double c[2] = {0, 0};
      int n = 0;
      while (n < 2 && next_token(s, tok)) c[n++] = parse_double(tok, in, "texture coordinate");
      if (n < 1) in.fail("a texture coordinate needs a value");
      vt.emplace_back(float(c[0]), float(c[1]));
    } else if (tok == "vn") {
      double c[3];
      int n = 0;
      while (n < 3 && next_token(s, tok)) c[n++] = parse_double(tok, in, "normal coordinate");
      if (n < 3) in.fail("a normal needs three coordinates");
      vn.emplace_back(float(c[0]), float(c[1]), float(c[2]));
    } else if (tok == "f" || tok == "fo") {
      face.clear();
      while (next_token(s, tok)) {
        const std::size_t a = tok.find('/');
        const std::string_view vs = tok.substr(0, a);
        face.push_back(resolve(vs, mesh.positions.size(), in, "vertex index"));
        Index ti = kInvalidIndex, ni = kInvalidIndex;
        if (a != std::string_view::npos) {
          std::string_view rest = tok.substr(a + 1);
          const std::size_t b = rest.find('/');
          const std::string_view ts = rest.substr(0, b);
          if (!ts.empty()) ti = resolve(ts, vt.size(), in, "texture coordinate index");
          if (b != std::string_view::npos) {
            const std::string_view ns = rest.substr(b + 1);
            if (!ns.empty()) ni = resolve(ns, vn.size(), in, "normal index");
          }
        }
        any_tex |= ti != kInvalidIndex;
        any_nrm |= ni != kInvalidIndex;
        tex_idx.push_back(ti);
        nrm_idx.push_back(ni);
      }
      if (face.size() < 3) in.fail("a face needs at least three vertices");
      mesh.add_face(face);
    } else if (tok == "l") {
      auto& pl = mesh.polylines.emplace_back();
      while (next_token(s, tok)) {
        pl.push_back(resolve(tok.substr(0, tok.find('/')), mesh.positions.size(), in, "vertex index"));
      }
      if (pl.size() < 2) in.fail("a line needs at least two vertices");
    } else if (tok == "t") {
      std::string_view tag, counts;
      if (!next_token(s, tag) || !next_token(s, counts)) continue;
      const bool crease = tag == "crease", corner = tag == "corner";
      if (!crease && !corner) continue;  // interpolateboundary, hole, creasemethod, ...
      if (counts != (crease ? "2/1/0" : "1/1/0"))
        in.fail(std::string("t ") + std::string(tag) + " needs " + (crease ? "2/1/0 V0 V1" : "1/1/0 V") + " SHARPNESS");
      long long v[2] = {0, 0};
      for (int k = 0; k < (crease ? 2 : 1); ++k) {
        if (!next_token(s, tok)) in.fail("t " + std::string(tag) + ": missing vertex index");
        v[k] = parse_int(tok, in, "tag vertex index");
        if (v[k] < 0 || v[k] >= (1ll << 32) - 1) in.fail("tag vertex index " + std::string(tok) + " out of range");
      }
      if (!next_token(s, tok)) in.fail("t " + std::string(tag) + ": missing sharpness");
      const double sharpness = parse_double(tok, in, "sharpness");
      if (!(sharpness >= 0) || !std::isfinite(sharpness)) in.fail("sharpness must be a finite number ≥ 0");
      if (crease) mesh.edge_sharpness.push_back({Index(v[0]), Index(v[1]), float(sharpness)});
      else mesh.vertex_sharpness.push_back({Index(v[0]), float(sharpness)});
    }
    // Everything else (o, g, s, usemtl, mtllib, vp, p, ...) is accepted and skipped.
  }
  if (any_color) {
    vertex_colors.resize(mesh.positions.size(), Vec4f(1, 1, 1, 1));
    mesh.colors.values = std::move(vertex_colors);
  }
  auto corner_attribute = [&](auto& attr, auto& values, std::vector<Index>& idx) {
    // A corner without a value gets a default one appended at the end.
    bool missing = false;
    for (Index& i : idx)
      if (i == kInvalidIndex) {
        i = static_cast<Index>(values.size());
        missing = true;
      }
    if (missing) values.push_back(std::decay_t<decltype(values[0])>::Zero());
    attr.values = std::move(values);
    attr.indices = std::move(idx);
  };
  if (any_tex) corner_attribute(mesh.texcoords, vt, tex_idx);
  if (any_nrm) {
    for (auto& n : vn)
      if (n.norm() > 0) n.normalize();
    corner_attribute(mesh.normals, vn, nrm_idx);
  }
  return mesh;
}

namespace {
void append_float(std::string& out, float x) {
  char buf[32];
  auto [p, ec] = std::to_chars(buf, buf + sizeof buf, x);
  out.append(buf, p);
}
void append_uint(std::string& out, std::size_t x) {
  char buf[24];
  auto [p, ec] = std::to_chars(buf, buf + sizeof buf, x);
  out.append(buf, p);
}
}  // namespace

std::string write_obj(const Mesh& mesh) {
  std::string out;
  out.reserve(mesh.num_vertices() * 40 + mesh.num_corners() * 12);
  out += "# written by Facet\n";
  const bool colors = !mesh.colors.empty() && !mesh.colors.per_corner();
  for (std::size_t v = 0; v < mesh.num_vertices(); ++v) {
    out += "v";
    for (int k = 0; k < 3; ++k) { out += ' '; append_float(out, mesh.positions[v][k]); }
    if (colors)
      for (int k = 0; k < 3; ++k) { out += ' '; append_float(out, mesh.colors.values[v][k]); }
    out += '\n';
  }
  for (const Vec2f& t : mesh.texcoords.values) {
    out += "vt "; append_float(out, t.x()); out += ' '; append_float(out, t.y()); out += '\n';
  }
  for (const Vec3f& n : mesh.normals.values) {
    out += "vn";
    for (int k = 0; k < 3; ++k) { out += ' '; append_float(out, n[k]); }
    out += '\n';
  }
  const bool has_t = !mesh.texcoords.empty(), has_n = !mesh.normals.empty();
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    out += 'f';
    for (Index c = mesh.face_offsets[f]; c < mesh.face_offsets[f + 1]; ++c) {
      const Index v = mesh.corners[c];
      out += ' ';
      append_uint(out, v + 1);
      if (has_t || has_n) {
        out += '/';
        if (has_t) append_uint(out, (mesh.texcoords.per_corner() ? mesh.texcoords.indices[c] : v) + 1);
        if (has_n) { out += '/'; append_uint(out, (mesh.normals.per_corner() ? mesh.normals.indices[c] : v) + 1); }
      }
    }
    out += '\n';
  }
  for (const auto& line : mesh.polylines) {
    out += 'l';
    for (Index v : line) { out += ' '; append_uint(out, v + 1); }
    out += '\n';
  }
  for (const auto& e : mesh.edge_sharpness) {
    out += "t crease 2/1/0 "; append_uint(out, e.a); out += ' '; append_uint(out, e.b); out += ' ';
    append_float(out, e.sharpness); out += '\n';
  }
  for (const auto& c : mesh.vertex_sharpness) {
    out += "t corner 1/1/0 "; append_uint(out, c.v); out += ' '; append_float(out, c.sharpness); out += '\n';
  }
  return out;
}

}  // namespace facet::io
