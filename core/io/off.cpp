// OFF (Geomview object file format): OFF, COFF, NOFF, STOFF and combinations, ascii with
// '#' comments, and the binary variant: big-endian Geomview (per-face colour counts) and
// the little-endian variant without per-face colour counts that pmp-library writes.

#include <cmath>
#include <functional>

#include "core/io/formats.h"
#include "core/io/text_reader.h"

namespace facet::io {

namespace {

struct Header {
  bool st = false, color = false, normal = false, four = false, binary = false;
};

Header parse_keyword(std::string_view tok, const TextReader& in) {
  Header h;
  std::size_t k = 0;
  if (tok.substr(k, 2) == "ST") { h.st = true; k += 2; }
  if (tok.substr(k, 1) == "C") { h.color = true; ++k; }
  if (tok.substr(k, 1) == "N") { h.normal = true; ++k; }
  if (tok.substr(k, 1) == "4") { h.four = true; ++k; }
  if (tok.substr(k, 1) == "n") in.fail("nOFF (arbitrary dimension) is not supported");
  if (tok.substr(k) != "OFF") in.fail("not an OFF file (header '" + std::string(tok.substr(0, 20)) + "')");
  if (h.four) in.fail("4OFF (homogeneous coordinates) is not supported");
  return h;
}

// Next non-empty line with its comment removed.
bool data_line(TextReader& in, std::string_view& s) {
  std::string_view line;
  while (in.next_line(line)) {
    const auto hash = line.find('#');
    if (hash != std::string_view::npos) line = line.substr(0, hash);
    std::string_view probe = line, tok;
    if (next_token(probe, tok)) {
      s = line;
      return true;
    }
  }
  return false;
}

Mesh read_binary(std::string_view data, std::size_t offset, const Header& h, const std::string& name) {
  const std::size_t floats_per_vertex = 3 + (h.normal ? 3 : 0) + (h.color ? 4 : 0) + (h.st ? 2 : 0);
  for (bool big : {false, true}) {
    ByteReader in(data, name, offset);
    const std::int32_t nv = in.read<std::int32_t>("vertex count", big);
    const std::int32_t nf = in.read<std::int32_t>("face count", big);
    in.read<std::int32_t>("edge count", big);
    if (nv < 0 || nf < 0 || std::uint64_t(nv) * floats_per_vertex * 4 > in.remaining() ||
        std::uint64_t(nf) * 16 > in.remaining() - std::uint64_t(nv) * floats_per_vertex * 4) {
      if (big)
        in.fail("binary OFF header counts (" + std::to_string(nv) + " vertices, " + std::to_string(nf) +
                " faces) do not fit the file in either byte order");
      continue;
    }
    Mesh mesh;
    mesh.positions.resize(nv);
    if (h.color) mesh.colors.values.resize(nv);
    for (std::int32_t v = 0; v < nv; ++v) {
      float f[12];
      for (std::size_t k = 0; k < floats_per_vertex; ++k) f[k] = in.read<float>("vertex", big);
      mesh.positions[v] = Vec3f(f[0], f[1], f[2]);
      if (!mesh.positions[v].allFinite()) in.fail("vertex " + std::to_string(v) + " has a non-finite coordinate");
      if (h.color) {
        const std::size_t c = 3 + (h.normal ? 3 : 0);
        mesh.colors.values[v] = Vec4f(f[c], f[c + 1], f[c + 2], f[c + 3]);
      }
    }
    const std::size_t face_start = in.offset();
    // First try faces without colour counts (pmp); the read must end exactly at the end of the
    // file. Otherwise read Geomview's layout with a colour count after each face.
    for (bool colour_counts : {false, true}) {
      ByteReader f(data, name, face_start);
      Mesh m = mesh;
      std::vector<Index> face;
      bool ok = true;
      for (std::int32_t i = 0; ok && i < nf; ++i) {
        if (f.remaining() < 4) { ok = false; break; }
        const std::int32_t n = f.read<std::int32_t>("face size", big);
        if (n < 3 || std::uint64_t(n) * 4 > f.remaining()) { ok = false; break; }
        face.resize(n);
        for (std::int32_t k = 0; k < n; ++k) {
          const std::int32_t x = f.read<std::int32_t>("vertex index", big);
          if (x < 0 || x >= nv) { ok = false; break; }
          face[k] = static_cast<Index>(x);
        }
        if (!ok) break;
        m.add_face(face);
        if (colour_counts) {
          if (f.remaining() < 4) { ok = false; break; }
          const std::int32_t nc = f.read<std::int32_t>("colour count", big);
          if (nc < 0 || nc > 4 || std::uint64_t(nc) * 4 > f.remaining()) { ok = false; break; }
          f.skip(4 * std::size_t(nc), "face colour");
        }
      }
      if (ok && (f.remaining() == 0 || colour_counts)) return m;
      if (colour_counts)
        f.fail("binary OFF faces are malformed (a face size, index or colour count is out of range)");
    }
  }
  throw InvalidInput(name + ": binary OFF could not be read");
}

}  // namespace

Mesh read_off(std::string_view data, const std::string& name) {
  TextReader in(data, name);
  std::string_view s, tok;
  if (!data_line(in, s)) in.fail("the file is empty");
  next_token(s, tok);
  Header h = parse_keyword(tok, in);
  std::string_view rest = s;
  if (next_token(rest, tok) && tok == "BINARY") {
    h.binary = true;
    return read_binary(data, in.offset(), h, name);
  }
  // Counts: on the keyword line or the next data line.
  std::string_view counts = s;
  {
    std::string_view probe = counts;
    if (!next_token(probe, tok)) {
      if (!data_line(in, counts)) in.fail("the header has no vertex and face counts");
    }
  }
  long long nv = 0, nf = 0;
  if (!next_token(counts, tok)) in.fail("missing vertex count");
  nv = parse_int(tok, in, "vertex count");
  if (!next_token(counts, tok)) in.fail("missing face count");
  nf = parse_int(tok, in, "face count");
  if (nv < 0 || nf < 0) in.fail("negative element count");
  // Each vertex and face needs several bytes: reject counts the file cannot hold.
  if (static_cast<std::uint64_t>(nv) * 6 > in.rest().size() + 6 ||
      static_cast<std::uint64_t>(nf) * 4 > in.rest().size() + 4)
    in.fail("header claims " + std::to_string(nv) + " vertices and " + std::to_string(nf) +
            " faces, more than the " + std::to_string(in.rest().size()) + " bytes left can hold");
  Mesh mesh;
  mesh.positions.resize(static_cast<std::size_t>(nv));
  std::vector<Vec4f> colors;
  bool int_colors = false;
  for (long long v = 0; v < nv; ++v) {
    if (!data_line(in, s)) in.fail("the file ends after " + std::to_string(v) + " of " + std::to_string(nv) + " vertices");
    double c[16];
    int n = 0;
    while (n < 16 && next_token(s, tok)) {
      c[n] = parse_double(tok, in, "vertex value");
      ++n;
    }
    if (n < 3) in.fail("a vertex needs three coordinates");
    mesh.positions[v] = Vec3f(float(c[0]), float(c[1]), float(c[2]));
    if (!mesh.positions[v].allFinite()) in.fail("vertex coordinate out of float range");
    if (h.color) {
      const int k = 3 + (h.normal ? 3 : 0);
      if (n < k + 3) in.fail("a COFF vertex needs a colour");
      Vec4f col(float(c[k]), float(c[k + 1]), float(c[k + 2]), n >= k + 4 ? float(c[k + 3]) : -1.0f);
      for (int j = 0; j < 4; ++j) int_colors |= col[j] > 1.0f;
      colors.push_back(col);
    }
  }
  if (h.color) {
    for (auto& col : colors) {
      const bool no_alpha = col[3] < 0;
      if (int_colors) col /= 255.0f;
      if (no_alpha) col[3] = 1.0f;
    }
    mesh.colors.values = std::move(colors);
  }
  std::vector<Index> face;
  for (long long f = 0; f < nf; ++f) {
    if (!data_line(in, s)) in.fail("the file ends after " + std::to_string(f) + " of " + std::to_string(nf) + " faces");
    if (!next_token(s, tok)) in.fail("empty face line");
    const long long n = parse_int(tok, in, "face size");
    if (n < 3) in.fail("a face needs at least three vertices");
    if (n > static_cast<long long>(s.size())) in.fail("face size " + std::to_string(n) + " exceeds the line");
    face.resize(static_cast<std::size_t>(n));
    for (long long k = 0; k < n; ++k) {
      if (!next_token(s, tok)) in.fail("the face has fewer indices than its size says");
      const long long x = parse_int(tok, in, "vertex index");
      if (x < 0 || x >= nv) in.fail("vertex index " + std::to_string(x) + " out of range (" + std::to_string(nv) + " vertices)");
      face[k] = static_cast<Index>(x);
    }
    mesh.add_face(face);
  }
  return mesh;
}

std::string write_off(const Mesh& mesh) {
  const bool colors = !mesh.colors.empty() && !mesh.colors.per_corner();
  std::string out = colors ? "COFF\n" : "OFF\n";
  out += std::to_string(mesh.num_vertices()) + " " + std::to_string(mesh.num_faces()) + " 0\n";
  char buf[128];
  for (std::size_t v = 0; v < mesh.num_vertices(); ++v) {
    const Vec3f& p = mesh.positions[v];
    int n = std::snprintf(buf, sizeof buf, "%.9g %.9g %.9g", p.x(), p.y(), p.z());
    out.append(buf, n);
    if (colors) {
      const Vec4f& c = mesh.colors.values[v];
      for (int k = 0; k < 4; ++k) {
        n = std::snprintf(buf, sizeof buf, " %d", int(std::lround(std::clamp(c[k], 0.0f, 1.0f) * 255)));
        out.append(buf, n);
      }
    }
    out += '\n';
  }
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    out += std::to_string(mesh.face_size(f));
    for (Index v : mesh.face(f)) {
      out += ' ';
      out += std::to_string(v);
    }
    out += '\n';
  }
  return out;
}

}  // namespace facet::io
