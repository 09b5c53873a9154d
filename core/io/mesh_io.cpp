#include "core/io/mesh_io.h"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <unistd.h>

#include "core/io/formats.h"
#include "core/mesh/errors.h"
#include "core/mesh/mesh_ops.h"

namespace facet::io {

const char* format_name(Format f) {
  switch (f) {
    case Format::Obj: return "obj";
    case Format::Ply: return "ply";
    case Format::Stl: return "stl";
    case Format::Off: return "off";
    case Format::Gltf: return "gltf";
    case Format::Glb: return "glb";
    default: return "unknown";
  }
}

Format parse_format(std::string_view name) {
  std::string s(name);
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  if (s == "obj") return Format::Obj;
  if (s == "ply") return Format::Ply;
  if (s == "stl") return Format::Stl;
  if (s == "off") return Format::Off;
  if (s == "gltf") return Format::Gltf;
  if (s == "glb") return Format::Glb;
  return Format::Unknown;
}

Format format_from_path(std::string_view path) {
  const auto slash = path.find_last_of('/');
  const auto dot = path.find_last_of('.');
  if (dot == std::string_view::npos || (slash != std::string_view::npos && dot < slash))
    return Format::Unknown;
  return parse_format(path.substr(dot + 1));
}

Format sniff_format(std::string_view b) {
  auto starts = [&](std::string_view p) { return b.substr(0, p.size()) == p; };
  if (starts("glTF")) return Format::Glb;
  if (starts("ply\n") || starts("ply\r\n")) return Format::Ply;
  std::size_t i = 0;
  while (i < b.size() && std::isspace(static_cast<unsigned char>(b[i]))) ++i;
  const std::string_view t = b.substr(i);
  if (!t.empty() && t[0] == '{') return Format::Gltf;
  // OFF and its variants: [ST][C][N][4][n]OFF
  {
    std::size_t k = 0;
    while (k < t.size() && k < 6 && std::string_view("STCN4n").find(t[k]) != std::string_view::npos) ++k;
    if (t.substr(k, 3) == "OFF") return Format::Off;
  }
  // Binary STL: an 80-byte header and a triangle count that fits the size exactly.
  if (b.size() >= 84) {
    std::uint32_t n;
    std::memcpy(&n, b.data() + 80, 4);
    if (84 + 50ull * n == b.size()) return Format::Stl;
  }
  if (t.substr(0, 5) == "solid" && t.find("facet") != std::string_view::npos) return Format::Stl;
  // OBJ: a line starting with an OBJ keyword in the first kilobytes.
  const std::string_view head = b.substr(0, 65536);
  for (std::string_view key : {"v ", "f ", "vt ", "vn ", "o ", "g ", "mtllib "}) {
    if (head.substr(0, key.size()) == key) return Format::Obj;
    for (std::size_t at = head.find(key); at != std::string_view::npos; at = head.find(key, at + 1))
      if (at > 0 && head[at - 1] == '\n') return Format::Obj;
  }
  return Format::Unknown;
}

Mesh read_mesh(std::string_view bytes, Format format, const std::string& name,
               const ReadOptions& options) {
  if (bytes.empty()) throw InvalidInput(name + ": the file is empty");
  if (bytes.size() > options.max_bytes)
    throw InvalidInput(name + ": the file is larger than the limit of " + std::to_string(options.max_bytes) + " bytes");
  if (format == Format::Unknown) format = sniff_format(bytes);
  Mesh mesh;
  switch (format) {
    case Format::Obj: mesh = read_obj(bytes, name); break;
    case Format::Ply: mesh = read_ply(bytes, name); break;
    case Format::Stl: mesh = read_stl(bytes, name); break;
    case Format::Off: mesh = read_off(bytes, name); break;
    case Format::Gltf: mesh = read_gltf(bytes, name, false, options.base_dir); break;
    case Format::Glb: mesh = read_gltf(bytes, name, true, options.base_dir); break;
    default: throw InvalidInput(name + ": not a mesh file this program reads (OBJ, PLY, STL, OFF, glTF, GLB)");
  }
  if (options.weld && (format == Format::Stl || format == Format::Gltf || format == Format::Glb))
    weld_exact(mesh);
  mesh.validate(name);
  if (mesh.positions.empty()) throw InvalidInput(name + ": the file holds no vertices");
  return mesh;
}

std::string read_file(const std::string& path, std::size_t max_bytes) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InvalidInput(path + ": cannot open the file");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0 || !in) {  // a pipe or another stream that cannot seek: read it through
    std::ifstream pipe(path, std::ios::binary);
    std::string data;
    char buf[1 << 16];
    while (pipe.read(buf, sizeof buf) || pipe.gcount() > 0) {
      data.append(buf, static_cast<std::size_t>(pipe.gcount()));
      if (data.size() > max_bytes)
        throw InvalidInput(path + ": the file is larger than the limit of " + std::to_string(max_bytes) + " bytes");
    }
    return data;
  }
  if (static_cast<std::size_t>(size) > max_bytes)
    throw InvalidInput(path + ": the file is larger than the limit of " + std::to_string(max_bytes) + " bytes");
  in.seekg(0);
  std::string data(static_cast<std::size_t>(size), '\0');
  if (size > 0 && !in.read(data.data(), size)) throw InvalidInput(path + ": cannot read the file");
  return data;
}

Mesh read_mesh_file(const std::string& path, const ReadOptions& options) {
  const std::string data = read_file(path, options.max_bytes);
  Format f = format_from_path(path);
  const Format sniffed = sniff_format(data);
  // Trust the content where the extension and the bytes disagree about binary glTF.
  if (f == Format::Unknown || (sniffed == Format::Glb && f == Format::Gltf)) f = sniffed;
  ReadOptions o = options;
  if (o.base_dir.empty()) {
    const auto slash = path.find_last_of('/');
    o.base_dir = slash == std::string::npos ? "." : path.substr(0, slash + 1);
  }
  return read_mesh(data, f, path, o);
}

std::string write_mesh(const Mesh& mesh, Format format, const WriteOptions& options) {
  return write_scene({{"facet", &mesh, false}}, format, options);
}

std::string write_scene(const std::vector<SceneNode>& nodes, Format format, const WriteOptions& options) {
  if (nodes.empty() || !nodes.front().mesh) throw InvalidInput("nothing to write");
  for (const SceneNode& n : nodes) n.mesh->validate("output mesh " + n.name);
  const Mesh& mesh = *nodes.front().mesh;
  for (int bits : {options.position_bits, options.normal_bits, options.texcoord_bits, options.color_bits})
    if (bits < 1 || bits > 30) throw InvalidInput("quantization bits must be in 1..30");
  switch (format) {
    case Format::Obj: return write_obj(mesh);
    case Format::Ply: return write_ply(mesh);
    case Format::Stl: return write_stl(mesh);
    case Format::Off: return write_off(mesh);
    case Format::Gltf: return write_gltf(nodes, options, false);
    case Format::Glb: return write_gltf(nodes, options, true);
    default: throw InvalidInput("unknown output format (use .glb, .gltf, .obj, .ply, .off or .stl)");
  }
}

void write_file_atomic(const std::string& path, std::string_view bytes) {
  static std::mt19937_64 rng{std::random_device{}()};
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(rng() % 1000000);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InvalidInput(path + ": cannot create the file");
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) {
      out.close();
      std::remove(tmp.c_str());
      throw InvalidInput(path + ": cannot write the file");
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw InvalidInput(path + ": cannot move the file into place");
  }
}

void write_mesh_file(const Mesh& mesh, const std::string& path, const WriteOptions& options) {
  const Format f = format_from_path(path);
  if (f == Format::Unknown)
    throw InvalidInput(path + ": unknown output format (use .glb, .gltf, .obj, .ply, .off or .stl)");
  write_file_atomic(path, write_mesh(mesh, f, options));
}

}  // namespace facet::io
