// PLY (Turk 1994): ascii, binary_little_endian and binary_big_endian; float or double
// positions; normals, colours and texture coordinates; uchar/int face lists; triangle
// strips (tristrips, -1 restarts). Other elements and properties are skipped.

#include <algorithm>
#include <charconv>
#include <cmath>
#include <optional>

#include "core/io/formats.h"
#include "core/io/text_reader.h"

namespace facet::io {

namespace {

enum class Type { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

std::optional<Type> parse_type(std::string_view s) {
  if (s == "char" || s == "int8") return Type::Int8;
  if (s == "uchar" || s == "uint8") return Type::UInt8;
  if (s == "short" || s == "int16") return Type::Int16;
  if (s == "ushort" || s == "uint16") return Type::UInt16;
  if (s == "int" || s == "int32") return Type::Int32;
  if (s == "uint" || s == "uint32") return Type::UInt32;
  if (s == "float" || s == "float32") return Type::Float32;
  if (s == "double" || s == "float64") return Type::Float64;
  return std::nullopt;
}

std::size_t type_size(Type t) {
  switch (t) {
    case Type::Int8: case Type::UInt8: return 1;
    case Type::Int16: case Type::UInt16: return 2;
    case Type::Int32: case Type::UInt32: case Type::Float32: return 4;
    case Type::Float64: return 8;
  }
  return 1;
}
bool is_integer(Type t) { return t != Type::Float32 && t != Type::Float64; }

struct Property {
  std::string name;
  Type type = Type::Float32;
  bool list = false;
  Type count_type = Type::UInt8;
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Property> props;
};

// Reads values from the body, ascii or binary.
class Body {
 public:
  Body(std::string_view data, std::size_t offset, const std::string& name, int encoding,
       std::size_t header_lines)
      : bytes_(data, name, offset), data_(data), pos_(offset), encoding_(encoding),
        line_(header_lines + 1), name_(name) {}

  double value(Type t, const char* what) {
    if (encoding_ == 0) return ascii(t, what);
    const bool big = encoding_ == 2;
    switch (t) {
      case Type::Int8: return bytes_.read<std::int8_t>(what, big);
      case Type::UInt8: return bytes_.read<std::uint8_t>(what, big);
      case Type::Int16: return bytes_.read<std::int16_t>(what, big);
      case Type::UInt16: return bytes_.read<std::uint16_t>(what, big);
      case Type::Int32: return bytes_.read<std::int32_t>(what, big);
      case Type::UInt32: return bytes_.read<std::uint32_t>(what, big);
      case Type::Float32: return bytes_.read<float>(what, big);
      case Type::Float64: return bytes_.read<double>(what, big);
    }
    return 0;
  }
  [[noreturn]] void fail(const std::string& what) const {
    if (encoding_ == 0) throw InvalidInput(name_ + ":" + std::to_string(line_) + ": " + what);
    bytes_.fail(what);
  }
  std::size_t remaining() const { return encoding_ == 0 ? data_.size() - pos_ : bytes_.remaining(); }

 private:
  double ascii(Type t, const char* what) {
    while (pos_ < data_.size() && std::isspace(static_cast<unsigned char>(data_[pos_]))) {
      if (data_[pos_] == '\n') ++line_;
      ++pos_;
    }
    if (pos_ >= data_.size()) fail(std::string("unexpected end of file reading ") + what);
    std::size_t end = pos_;
    while (end < data_.size() && !std::isspace(static_cast<unsigned char>(data_[end]))) ++end;
    std::string_view tok = data_.substr(pos_, end - pos_);
    pos_ = end;
    double v = 0;
    const char* b = tok.data();
    if (*b == '+') ++b;
    auto [p, ec] = std::from_chars(b, tok.data() + tok.size(), v);
    if (ec != std::errc() || p != tok.data() + tok.size())
      fail(std::string("expected a number for ") + what + ", got '" + std::string(tok.substr(0, 40)) + "'");
    if (!std::isfinite(v)) fail(std::string(what) + " is not finite");
    if (is_integer(t) && v != std::floor(v)) fail(std::string("expected an integer for ") + what);
    return v;
  }

  ByteReader bytes_;
  std::string_view data_;
  std::size_t pos_;
  int encoding_;  // 0 ascii, 1 little, 2 big
  std::size_t line_;
  std::string name_;
};

}  // namespace

Mesh read_ply(std::string_view data, const std::string& name) {
  TextReader in(data, name);
  std::string_view line, tok;
  if (!in.next_line(line) || line != "ply") in.fail("not a PLY file (no 'ply' magic line)");
  int encoding = -1;
  std::vector<Element> elements;
  bool ended = false;
  while (in.next_line(line)) {
    std::string_view s = line;
    if (!next_token(s, tok)) continue;
    if (tok == "comment" || tok == "obj_info") continue;
    if (tok == "format") {
      if (!next_token(s, tok)) in.fail("format line without a format");
      if (tok == "ascii") encoding = 0;
      else if (tok == "binary_little_endian") encoding = 1;
      else if (tok == "binary_big_endian") encoding = 2;
      else in.fail("unknown PLY format '" + std::string(tok) + "'");
    } else if (tok == "element") {
      Element e;
      if (!next_token(s, tok)) in.fail("element without a name");
      e.name = tok;
      if (!next_token(s, tok)) in.fail("element '" + e.name + "' without a count");
      const long long n = parse_int(tok, in, "element count");
      if (n < 0) in.fail("negative element count");
      e.count = static_cast<std::uint64_t>(n);
      elements.push_back(std::move(e));
    } else if (tok == "property") {
      if (elements.empty()) in.fail("property before any element");
      Property p;
      if (!next_token(s, tok)) in.fail("property without a type");
      if (tok == "list") {
        p.list = true;
        if (!next_token(s, tok)) in.fail("list property without a count type");
        auto ct = parse_type(tok);
        if (!ct || !is_integer(*ct)) in.fail("bad list count type '" + std::string(tok) + "'");
        p.count_type = *ct;
        if (!next_token(s, tok)) in.fail("list property without an item type");
      }
      auto t = parse_type(tok);
      if (!t) in.fail("unknown property type '" + std::string(tok) + "'");
      p.type = *t;
      if (!next_token(s, tok)) in.fail("property without a name");
      p.name = tok;
      elements.back().props.push_back(std::move(p));
    } else if (tok == "end_header") {
      ended = true;
      break;
    } else {
      in.fail("unexpected header line '" + std::string(line.substr(0, 60)) + "'");
    }
  }
  if (!ended) in.fail("the header has no end_header line");
  if (encoding < 0) in.fail("the header has no format line");

  Body body(data, in.offset(), name, encoding, in.line_number());
  // Each element needs at least one byte per property in either encoding: a count that
  // cannot fit in what is left of the file is rejected before anything is allocated.
  {
    std::uint64_t min_bytes = 0;
    for (const Element& e : elements) {
      std::uint64_t per = 0;
      for (const Property& p : e.props) per += encoding == 0 ? 2 : (p.list ? type_size(p.count_type) : type_size(p.type));
      if (e.count > kMaxElements || (per > 0 && e.count > body.remaining() / per + 1) ||
          (per == 0 && e.count > kMaxElements))
        body.fail("header claims " + std::to_string(e.count) + " " + e.name + " elements, more than the " +
                  std::to_string(body.remaining()) + " bytes of data can hold");
      min_bytes += per * e.count;
    }
    if (min_bytes > body.remaining())
      body.fail("the data is shorter than the header's element counts need (" + std::to_string(min_bytes) +
                " bytes needed, " + std::to_string(body.remaining()) + " present)");
  }

  Mesh mesh;
  std::uint64_t num_vertices = 0;
  for (const Element& e : elements)
    if (e.name == "vertex") num_vertices = e.count;

  for (const Element& e : elements) {
    if (e.props.empty()) continue;  // nothing to read
    if (e.name == "vertex") {
      int px = -1, py = -1, pz = -1, nx = -1, ny = -1, nz = -1, cr = -1, cg = -1, cb = -1, ca = -1, tu = -1, tv = -1;
      for (int i = 0; i < static_cast<int>(e.props.size()); ++i) {
        const std::string& n = e.props[i].name;
        if (e.props[i].list) continue;
        if (n == "x") px = i; else if (n == "y") py = i; else if (n == "z") pz = i;
        else if (n == "nx") nx = i; else if (n == "ny") ny = i; else if (n == "nz") nz = i;
        else if (n == "red" || n == "r" || n == "diffuse_red") cr = i;
        else if (n == "green" || n == "g" || n == "diffuse_green") cg = i;
        else if (n == "blue" || n == "b" || n == "diffuse_blue") cb = i;
        else if (n == "alpha" || n == "a") ca = i;
        else if (n == "s" || n == "u" || n == "texture_u" || n == "texture_s") tu = i;
        else if (n == "t" || n == "v" || n == "texture_v" || n == "texture_t") tv = i;
      }
      if (px < 0 || py < 0 || pz < 0) throw InvalidInput(name + ": the vertex element has no x, y and z properties");
      const bool has_n = nx >= 0 && ny >= 0 && nz >= 0, has_c = cr >= 0 && cg >= 0 && cb >= 0, has_t = tu >= 0 && tv >= 0;
      mesh.positions.resize(e.count);
      if (has_n) mesh.normals.values.resize(e.count);
      if (has_c) mesh.colors.values.resize(e.count);
      if (has_t) mesh.texcoords.values.resize(e.count);
      std::vector<double> v(e.props.size());
      for (std::uint64_t i = 0; i < e.count; ++i) {
        for (std::size_t k = 0; k < e.props.size(); ++k) {
          const Property& p = e.props[k];
          if (p.list) {
            const double n = body.value(p.count_type, "list count");
            if (n < 0) body.fail("negative list count");
            for (double j = 0; j < n; ++j) body.value(p.type, "list item");
            continue;
          }
          v[k] = body.value(p.type, p.name.c_str());
        }
        mesh.positions[i] = Vec3f(float(v[px]), float(v[py]), float(v[pz]));
        if (!mesh.positions[i].allFinite()) body.fail("vertex " + std::to_string(i) + " has a non-finite coordinate");
        if (has_n) mesh.normals.values[i] = Vec3f(float(v[nx]), float(v[ny]), float(v[nz]));
        if (has_t) mesh.texcoords.values[i] = Vec2f(float(v[tu]), float(v[tv]));
        if (has_c) {
          auto c = [&](int k) {
            return is_integer(e.props[k].type) ? float(v[k] / 255.0) : float(v[k]);
          };
          mesh.colors.values[i] = Vec4f(c(cr), c(cg), c(cb), ca >= 0 ? c(ca) : 1.0f);
        }
      }
    } else {
      const bool is_face = e.name == "face", is_strip = e.name == "tristrips";
      int list = -1;
      for (int i = 0; i < static_cast<int>(e.props.size()); ++i)
        if (e.props[i].list && (e.props[i].name == "vertex_indices" || e.props[i].name == "vertex_index")) list = i;
      if (list < 0 && (is_face || is_strip))
        for (int i = 0; i < static_cast<int>(e.props.size()); ++i)
          if (e.props[i].list) { list = i; break; }
      int texlist = -1;
      if (is_face)
        for (int i = 0; i < static_cast<int>(e.props.size()); ++i)
          if (e.props[i].list && e.props[i].name == "texcoord" && i != list && mesh.texcoords.empty()) texlist = i;
      std::vector<Index> idx;
      std::vector<float> uv;
      for (std::uint64_t i = 0; i < e.count; ++i) {
        for (int k = 0; k < static_cast<int>(e.props.size()); ++k) {
          const Property& p = e.props[k];
          if (!p.list) {
            body.value(p.type, p.name.c_str());
            continue;
          }
          const double n = body.value(p.count_type, "list count");
          if (n < 0) body.fail("negative list count");
          if (k == texlist) {  // per-corner texture coordinates (MeshLab)
            if (n > static_cast<double>(body.remaining())) body.fail("texcoord list exceeds the data left");
            uv.clear();
            for (std::uint64_t j = 0; j < static_cast<std::uint64_t>(n); ++j) uv.push_back(float(body.value(p.type, "texcoord")));
            const std::size_t corners = list < k && mesh.num_faces() > 0 ? mesh.face_size(mesh.num_faces() - 1) : 0;
            if (corners > 0 && uv.size() == 2 * corners) {
              for (std::size_t j = 0; j < corners; ++j) {
                mesh.texcoords.indices.push_back(static_cast<Index>(mesh.texcoords.values.size()));
                mesh.texcoords.values.emplace_back(uv[2 * j], uv[2 * j + 1]);
              }
            } else {
              texlist = -2;  // malformed: ignore texcoords from here on
            }
            continue;
          }
          const bool take = (is_face || is_strip) && k == list;
          if (take) {
            // Every item takes at least one byte: check before reserving.
            if (n > static_cast<double>(body.remaining())) body.fail("list count " + std::to_string(std::uint64_t(n)) + " exceeds the data left");
            idx.clear();
          }
          for (std::uint64_t j = 0; j < static_cast<std::uint64_t>(n); ++j) {
            const double x = body.value(p.type, "vertex index");
            if (!take) continue;
            if (is_strip && x == -1) { idx.push_back(kInvalidIndex); continue; }
            if (x < 0 || x >= static_cast<double>(num_vertices))
              body.fail(e.name + " " + std::to_string(i) + ": vertex index " + std::to_string(static_cast<long long>(x)) +
                        " out of range (" + std::to_string(num_vertices) + " vertices)");
            idx.push_back(static_cast<Index>(x));
          }
          if (!take) continue;
          if (is_face) {
            if (idx.size() < 3) body.fail("face " + std::to_string(i) + " has fewer than three vertices");
            mesh.add_face(idx);
          } else {  // triangle strip with -1 restarts, alternating orientation
            std::size_t run = 0;
            for (std::size_t j = 0; j < idx.size(); ++j) {
              if (idx[j] == kInvalidIndex) { run = 0; continue; }
              if (++run >= 3) {
                Index a = idx[j - 2], b = idx[j - 1], c = idx[j];
                if (run % 2 == 0) std::swap(a, b);
                if (a != b && b != c && a != c) mesh.add_face({a, b, c});
              }
            }
          }
        }
      }
    }
  }
  if (mesh.texcoords.per_corner() && mesh.texcoords.indices.size() != mesh.corners.size()) mesh.texcoords.clear();
  for (auto& n : mesh.normals.values)
    if (n.norm() > 0) n.normalize();
  return mesh;
}

// Binary little-endian PLY. Vertices stay as they are (topology is kept): per-vertex
// attributes become vertex properties, per-corner texture coordinates a face `texcoord`
// list (MeshLab's convention), and per-corner normals and colours are left out.
std::string write_ply(const Mesh& mesh) {
  const bool n = !mesh.normals.empty() && !mesh.normals.per_corner();
  const bool t = !mesh.texcoords.empty() && !mesh.texcoords.per_corner();
  const bool ft = mesh.texcoords.per_corner();
  const bool c = !mesh.colors.empty() && !mesh.colors.per_corner();
  std::string out = "ply\nformat binary_little_endian 1.0\ncomment written by Facet\n";
  out += "element vertex " + std::to_string(mesh.num_vertices()) + "\n";
  out += "property float x\nproperty float y\nproperty float z\n";
  if (n) out += "property float nx\nproperty float ny\nproperty float nz\n";
  if (t) out += "property float s\nproperty float t\n";
  if (c) out += "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar alpha\n";
  out += "element face " + std::to_string(mesh.num_faces()) + "\n";
  out += "property list uchar int vertex_indices\n";
  if (ft) out += "property list uchar float texcoord\n";
  out += "end_header\n";
  auto put = [&](const auto& x) { out.append(reinterpret_cast<const char*>(&x), sizeof x); };
  for (std::size_t v = 0; v < mesh.num_vertices(); ++v) {
    for (int k = 0; k < 3; ++k) put(mesh.positions[v][k]);
    if (n) for (int k = 0; k < 3; ++k) put(mesh.normals.values[v][k]);
    if (t) for (int k = 0; k < 2; ++k) put(mesh.texcoords.values[v][k]);
    if (c)
      for (int k = 0; k < 4; ++k) {
        const float x = std::clamp(mesh.colors.values[v][k], 0.0f, 1.0f);
        put(static_cast<std::uint8_t>(std::lround(x * 255.0f)));
      }
  }
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    if (mesh.face_size(f) > 127) throw InvalidInput("PLY output: a face has more than 127 corners");
    put(static_cast<std::uint8_t>(mesh.face_size(f)));
    for (Index v : mesh.face(f)) put(static_cast<std::int32_t>(v));
    if (ft) {
      put(static_cast<std::uint8_t>(2 * mesh.face_size(f)));
      for (Index k = mesh.face_offsets[f]; k < mesh.face_offsets[f + 1]; ++k) {
        const Vec2f& uv = mesh.texcoords.values[mesh.texcoords.indices[k]];
        put(uv.x());
        put(uv.y());
      }
    }
  }
  return out;
}

}  // namespace facet::io
