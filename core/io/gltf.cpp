// glTF 2.0 and GLB. Reading: tinygltf parses the document; every triangle primitive of
// the default scene (all scenes' nodes when none is set) is taken with its node transform;
// accessors are read with bounds checks here, and KHR_draco_mesh_compression primitives are
// decoded with draco::Decoder (Debian's tinygltf is built without Draco).
// Writing: the JSON is composed with nlohmann-json. Draco primitives follow the layout the
// Khronos validator and three.js accept: one bufferView holding the Draco bitstream,
// accessors without bufferView whose counts and POSITION bounds come from decoding what
// was encoded, the extension in extensionsUsed and extensionsRequired.

#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/mesh/mesh.h>
#include <tiny_gltf.h>

#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>
#include <optional>

#include <Eigen/Geometry>

#include "core/analysis/measures.h"
#include "core/mesh/errors.h"
#include "core/io/formats.h"
#include "core/mesh/mesh_ops.h"

namespace facet::io {

using json = nlohmann::json;

namespace {

constexpr int kFloat = 5126, kUByte = 5121, kUShort = 5123, kUInt = 5125, kByte = 5120, kShort = 5122;
constexpr const char* kDraco = "KHR_draco_mesh_compression";

void pad4(std::string& s, char c) {
  while (s.size() % 4) s.push_back(c);
}

// A GLB container: the 12-byte header, the JSON chunk (padded with spaces) and, when `bin`
// is given, the BIN chunk (the caller pads it). With `bin_is_chunk`, `bin` is a whole BIN chunk
// (header included) to copy as it is.
std::string glb_container(std::string js, std::string_view bin, bool bin_is_chunk) {
  pad4(js, ' ');
  std::string out;
  auto put32 = [&](std::uint32_t x) { out.append(reinterpret_cast<const char*>(&x), 4); };
  const std::size_t bin_size = bin.empty() ? 0 : (bin_is_chunk ? bin.size() : 8 + bin.size());
  out.reserve(20 + js.size() + bin_size);
  out += "glTF";
  put32(2);
  put32(static_cast<std::uint32_t>(20 + js.size() + bin_size));
  put32(static_cast<std::uint32_t>(js.size()));
  out += "JSON";
  out += js;
  if (!bin.empty() && !bin_is_chunk) {
    put32(static_cast<std::uint32_t>(bin.size()));
    out += std::string("BIN\0", 4);
  }
  out += bin;
  return out;
}

int num_components(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR: return 1;
    case TINYGLTF_TYPE_VEC2: return 2;
    case TINYGLTF_TYPE_VEC3: return 3;
    case TINYGLTF_TYPE_VEC4: return 4;
    default: return 0;
  }
}
std::size_t component_size(int ct) {
  switch (ct) {
    case kByte: case kUByte: return 1;
    case kShort: case kUShort: return 2;
    case kUInt: case kFloat: return 4;
    default: return 0;
  }
}

struct Reader {
  const tinygltf::Model& model;
  const std::string& name;

  [[noreturn]] void fail(const std::string& what) const { throw InvalidInput(name + ": " + what); }

  const tinygltf::Accessor& accessor(int i, const char* what) const {
    if (i < 0 || static_cast<std::size_t>(i) >= model.accessors.size())
      fail(std::string(what) + " refers to accessor " + std::to_string(i) + ", which does not exist");
    return model.accessors[i];
  }

  // Reads `comps` values per element as doubles (normalized integers mapped to 0..1 / -1..1).
  std::vector<double> read(int index, int comps_expected, const char* what) const {
    const tinygltf::Accessor& a = accessor(index, what);
    const int comps = num_components(a.type);
    if (comps == 0 || (comps_expected > 0 && comps != comps_expected))
      fail(std::string(what) + ": accessor " + std::to_string(index) + " has the wrong type");
    const std::size_t csize = component_size(a.componentType);
    if (csize == 0) fail(std::string(what) + ": accessor " + std::to_string(index) + " has a bad component type");
    if (a.sparse.isSparse) fail(std::string(what) + ": sparse accessors are not supported");
    if (a.count > kMaxElements) fail(std::string(what) + ": accessor count too large");
    if (a.bufferView < 0) {  // all zeros, per the specification; nothing bounds the count
      if (a.count > (std::size_t(1) << 24)) fail(std::string(what) + ": accessor without data claims too many elements");
      return std::vector<double>(a.count * comps, 0.0);
    }
    if (static_cast<std::size_t>(a.bufferView) >= model.bufferViews.size())
      fail(std::string(what) + ": accessor " + std::to_string(index) + " refers to a missing bufferView");
    const tinygltf::BufferView& v = model.bufferViews[a.bufferView];
    if (v.buffer < 0 || static_cast<std::size_t>(v.buffer) >= model.buffers.size())
      fail(std::string(what) + ": bufferView refers to a missing buffer");
    const auto& buf = model.buffers[v.buffer].data;
    const std::size_t elem = csize * comps;
    const std::size_t stride = v.byteStride ? v.byteStride : elem;
    if (v.byteOffset > buf.size() || v.byteLength > buf.size() - v.byteOffset)
      fail(std::string(what) + ": bufferView exceeds its buffer");
    if (a.count > 0) {
      const std::uint64_t need = std::uint64_t(a.byteOffset) + std::uint64_t(stride) * (a.count - 1) + elem;
      if (stride < elem || need > v.byteLength)
        fail(std::string(what) + ": accessor " + std::to_string(index) + " reads past its bufferView");
    }
    std::vector<double> out(a.count * comps, 0.0);  // bounded by the buffer size, checked above
    const unsigned char* base = buf.data() + v.byteOffset + a.byteOffset;
    for (std::size_t i = 0; i < a.count; ++i)
      for (int k = 0; k < comps; ++k) {
        const unsigned char* p = base + i * stride + k * csize;
        double x = 0;
        switch (a.componentType) {
          case kFloat: { float f; std::memcpy(&f, p, 4); x = f; break; }
          case kUByte: x = *p; if (a.normalized) x /= 255.0; break;
          case kByte: { std::int8_t b; std::memcpy(&b, p, 1); x = b; if (a.normalized) x = std::max(x / 127.0, -1.0); break; }
          case kUShort: { std::uint16_t s; std::memcpy(&s, p, 2); x = s; if (a.normalized) x /= 65535.0; break; }
          case kShort: { std::int16_t s; std::memcpy(&s, p, 2); x = s; if (a.normalized) x = std::max(x / 32767.0, -1.0); break; }
          case kUInt: { std::uint32_t u; std::memcpy(&u, p, 4); x = u; break; }
        }
        if (!std::isfinite(x)) fail(std::string(what) + ": non-finite value in accessor " + std::to_string(index));
        out[i * comps + k] = x;
      }
    return out;
  }
};

struct Primitive {
  std::vector<Vec3f> positions, normals;
  std::vector<Vec2f> texcoords;
  std::vector<Vec4f> colors;
  std::vector<Index> triangles;
  std::vector<std::vector<Index>> lines;  // LINES, LINE_LOOP and LINE_STRIP as polylines
};

void decode_draco(const Reader& r, const tinygltf::Primitive& prim, const tinygltf::Value& ext, Primitive& out) {
  if (!ext.Has("bufferView") || !ext.Has("attributes")) r.fail("Draco extension without bufferView or attributes");
  const int view = ext.Get("bufferView").GetNumberAsInt();
  if (view < 0 || static_cast<std::size_t>(view) >= r.model.bufferViews.size()) r.fail("Draco bufferView does not exist");
  const auto& v = r.model.bufferViews[view];
  if (v.buffer < 0 || static_cast<std::size_t>(v.buffer) >= r.model.buffers.size()) r.fail("Draco buffer does not exist");
  const auto& buf = r.model.buffers[v.buffer].data;
  if (v.byteOffset > buf.size() || v.byteLength > buf.size() - v.byteOffset) r.fail("Draco bufferView exceeds its buffer");
  draco::DecoderBuffer db;
  db.Init(reinterpret_cast<const char*>(buf.data() + v.byteOffset), v.byteLength);
  draco::Decoder decoder;
  auto status = decoder.DecodeMeshFromBuffer(&db);
  if (!status.ok()) r.fail(std::string("cannot decode the Draco primitive: ") + status.status().error_msg());
  std::unique_ptr<draco::Mesh> dm = std::move(status).value();
  if (!dm) r.fail("the Draco primitive is empty");
  const std::size_t n = dm->num_points();
  const tinygltf::Value& attrs = ext.Get("attributes");
  auto get = [&](const char* key, int comps, auto&& store) {
    if (!attrs.Has(key)) return;
    const int uid = attrs.Get(key).GetNumberAsInt();
    const draco::PointAttribute* pa = dm->GetAttributeByUniqueId(static_cast<std::uint32_t>(uid));
    if (!pa) r.fail(std::string("Draco attribute ") + key + " (id " + std::to_string(uid) + ") is missing");
    if (pa->num_components() < 1) r.fail("Draco attribute without components");
    float value[4] = {0, 0, 0, 1};
    for (std::size_t i = 0; i < n; ++i) {
      const int c = std::min<int>(comps, pa->num_components());
      if (!pa->ConvertValue<float>(pa->mapped_index(draco::PointIndex(static_cast<std::uint32_t>(i))),
                                   static_cast<int8_t>(c), value))
        r.fail(std::string("cannot convert Draco attribute ") + key);
      store(i, value);
    }
  };
  out.positions.resize(n);
  if (!attrs.Has("POSITION")) r.fail("the Draco primitive has no POSITION");
  get("POSITION", 3, [&](std::size_t i, const float* x) { out.positions[i] = Vec3f(x[0], x[1], x[2]); });
  if (attrs.Has("NORMAL")) {
    out.normals.resize(n);
    get("NORMAL", 3, [&](std::size_t i, const float* x) { out.normals[i] = Vec3f(x[0], x[1], x[2]); });
  }
  if (attrs.Has("TEXCOORD_0")) {
    out.texcoords.resize(n);
    get("TEXCOORD_0", 2, [&](std::size_t i, const float* x) { out.texcoords[i] = Vec2f(x[0], x[1]); });
  }
  if (attrs.Has("COLOR_0")) {
    out.colors.resize(n);
    get("COLOR_0", 4, [&](std::size_t i, float* x) {
      out.colors[i] = Vec4f(x[0], x[1], x[2], x[3]);
      x[3] = 1;
    });
  }
  out.triangles.resize(3 * dm->num_faces());
  for (draco::FaceIndex f(0); f < dm->num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t p = dm->face(f)[k].value();
      if (p >= n) r.fail("Draco face index out of range");
      out.triangles[3 * f.value() + k] = p;
    }
  (void)prim;
}

void read_primitive(const Reader& r, const tinygltf::Primitive& prim, Primitive& out) {
  auto draco = prim.extensions.find(kDraco);
  if (draco != prim.extensions.end()) return decode_draco(r, prim, draco->second, out);
  auto attr = [&](const char* key) {
    auto it = prim.attributes.find(key);
    return it == prim.attributes.end() ? -1 : it->second;
  };
  const int pi = attr("POSITION");
  if (pi < 0) r.fail("a primitive has no POSITION");
  auto p = r.read(pi, 3, "POSITION");
  const std::size_t n = p.size() / 3;
  out.positions.resize(n);
  for (std::size_t i = 0; i < n; ++i) out.positions[i] = Vec3f(float(p[3 * i]), float(p[3 * i + 1]), float(p[3 * i + 2]));
  if (int ni = attr("NORMAL"); ni >= 0) {
    auto v = r.read(ni, 3, "NORMAL");
    if (v.size() != 3 * n) r.fail("NORMAL count differs from POSITION count");
    out.normals.resize(n);
    for (std::size_t i = 0; i < n; ++i) out.normals[i] = Vec3f(float(v[3 * i]), float(v[3 * i + 1]), float(v[3 * i + 2]));
  }
  if (int ti = attr("TEXCOORD_0"); ti >= 0) {
    auto v = r.read(ti, 2, "TEXCOORD_0");
    if (v.size() != 2 * n) r.fail("TEXCOORD_0 count differs from POSITION count");
    out.texcoords.resize(n);
    for (std::size_t i = 0; i < n; ++i) out.texcoords[i] = Vec2f(float(v[2 * i]), float(v[2 * i + 1]));
  }
  if (int ci = attr("COLOR_0"); ci >= 0) {
    const int comps = num_components(r.accessor(ci, "COLOR_0").type);
    if (comps != 3 && comps != 4) r.fail("COLOR_0 must be VEC3 or VEC4");
    auto v = r.read(ci, comps, "COLOR_0");
    if (v.size() != comps * n) r.fail("COLOR_0 count differs from POSITION count");
    out.colors.resize(n);
    for (std::size_t i = 0; i < n; ++i)
      out.colors[i] = Vec4f(float(v[comps * i]), float(v[comps * i + 1]), float(v[comps * i + 2]),
                            comps == 4 ? float(v[comps * i + 3]) : 1.0f);
  }
  std::vector<Index> idx;
  if (prim.indices >= 0) {
    auto v = r.read(prim.indices, 1, "indices");
    idx.resize(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (v[i] < 0 || v[i] >= static_cast<double>(n))
        r.fail("index " + std::to_string(static_cast<long long>(v[i])) + " out of range (" + std::to_string(n) + " vertices)");
      idx[i] = static_cast<Index>(v[i]);
    }
  } else {
    idx.resize(n);
    for (std::size_t i = 0; i < n; ++i) idx[i] = static_cast<Index>(i);
  }
  const int mode = prim.mode < 0 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
  if (mode == TINYGLTF_MODE_TRIANGLES) {
    idx.resize(idx.size() / 3 * 3);
    out.triangles = std::move(idx);
  } else if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
    for (std::size_t i = 2; i < idx.size(); ++i) {
      Index a = idx[i - 2], b = idx[i - 1], c = idx[i];
      if (i % 2 == 1) std::swap(a, b);
      out.triangles.insert(out.triangles.end(), {a, b, c});
    }
  } else if (mode == TINYGLTF_MODE_TRIANGLE_FAN) {
    for (std::size_t i = 2; i < idx.size(); ++i) out.triangles.insert(out.triangles.end(), {idx[0], idx[i - 1], idx[i]});
  } else if (mode == TINYGLTF_MODE_LINE) {
    for (std::size_t i = 1; i < idx.size(); i += 2) out.lines.push_back({idx[i - 1], idx[i]});
  } else if (mode == TINYGLTF_MODE_LINE_STRIP || mode == TINYGLTF_MODE_LINE_LOOP) {
    if (idx.size() >= 2) {
      if (mode == TINYGLTF_MODE_LINE_LOOP) idx.push_back(idx.front());
      out.lines.push_back(std::move(idx));
    }
  }
}

Eigen::Matrix4d node_matrix(const tinygltf::Node& node) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  if (node.matrix.size() == 16) {
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) m(r, c) = node.matrix[c * 4 + r];
    return m;
  }
  Eigen::Affine3d t = Eigen::Affine3d::Identity();
  if (node.translation.size() == 3) t.translate(Eigen::Vector3d(node.translation[0], node.translation[1], node.translation[2]));
  if (node.rotation.size() == 4) {
    Eigen::Quaterniond q(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]);
    if (q.norm() > 0) t.rotate(q.normalized());
  }
  if (node.scale.size() == 3) t.scale(Eigen::Vector3d(node.scale[0], node.scale[1], node.scale[2]));
  return t.matrix();
}

bool no_image(tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*, int, void*) {
  return true;  // textures are not decoded
}
bool deny_exists(const std::string&, void*) { return false; }
std::string keep_path(const std::string& p, void*) { return p; }
bool deny_read(std::vector<unsigned char>*, std::string* err, const std::string& path, void*) {
  if (err) *err += "external file '" + path + "' is not read";
  return false;
}
bool deny_write(std::string*, const std::string&, const std::vector<unsigned char>&, void*) { return false; }

// Debian's tinygltf 2.7 is built without Draco and rejects a primitive whose indices accessor
// has no bufferView, which every Draco primitive has. The faces of a Draco primitive come
// from its bitstream, so its `indices` are dropped from the document before tinygltf parses
// it. Returns the rewritten bytes, or nothing when no primitive uses Draco.
std::optional<std::string> without_draco_indices(std::string_view data, bool binary, const std::string& name) {
  if (data.find(kDraco) == std::string_view::npos) return std::nullopt;
  std::string_view js = data;
  std::string_view rest;
  if (binary) {
    if (data.size() < 20) return std::nullopt;  // tinygltf reports the short header
    std::uint32_t jlen;
    std::memcpy(&jlen, data.data() + 12, 4);
    if (jlen > data.size() - 20) return std::nullopt;
    js = data.substr(20, jlen);
    rest = data.substr(20 + jlen);
  }
  json doc = json::parse(js, nullptr, false);
  if (doc.is_discarded() || !doc.is_object() || !doc.contains("meshes") || !doc["meshes"].is_array()) return std::nullopt;
  bool changed = false;
  for (json& mesh : doc["meshes"]) {
    if (!mesh.is_object() || !mesh.contains("primitives") || !mesh["primitives"].is_array()) continue;
    for (json& prim : mesh["primitives"])
      if (prim.is_object() && prim.contains("extensions") && prim["extensions"].is_object() &&
          prim["extensions"].contains(kDraco) && prim.contains("indices")) {
        prim.erase("indices");
        changed = true;
      }
  }
  if (!changed) return std::nullopt;
  (void)name;
  if (!binary) return doc.dump();
  return glb_container(doc.dump(), rest, /*bin_is_chunk=*/true);
}

}  // namespace

Mesh read_gltf(std::string_view data, const std::string& name, bool binary, const std::string& base_dir) {
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(no_image, nullptr);
  if (base_dir.empty()) loader.SetFsCallbacks({deny_exists, keep_path, deny_read, deny_write, nullptr});
  tinygltf::Model model;
  std::string err, warn;
  if (data.size() > 0xffffffffu) throw InvalidInput(name + ": file too large for glTF");
  const std::optional<std::string> rewritten = without_draco_indices(data, binary, name);
  if (rewritten) data = *rewritten;
  const bool ok = binary ? loader.LoadBinaryFromMemory(&model, &err, &warn, reinterpret_cast<const unsigned char*>(data.data()),
                                                       static_cast<unsigned int>(data.size()), base_dir)
                         : loader.LoadASCIIFromString(&model, &err, &warn, data.data(), static_cast<unsigned int>(data.size()), base_dir);
  if (!ok) {
    std::string msg = err.empty() ? warn : err;
    while (!msg.empty() && (msg.back() == '\n' || msg.back() == ' ')) msg.pop_back();
    for (char& c : msg) if (c == '\n') c = ';';
    throw InvalidInput(name + ": invalid glTF: " + msg);
  }
  const Reader r{model, name};
  Mesh mesh;
  bool any_n = false, any_t = false, any_c = false;
  std::vector<Vec3f> normals;
  std::vector<Vec2f> texcoords;
  std::vector<Vec4f> colors;
  // Frames of an animation Facet wrote (fluid results): the last frame alone is the mesh.
  auto frame_of = [&](const tinygltf::Node& node) {
    if (!node.extras.IsObject() || !node.extras.Has("facet")) return -1;
    const tinygltf::Value& f = node.extras.Get("facet");
    return f.IsObject() && f.Has("frame") && f.Get("frame").IsInt() ? f.Get("frame").GetNumberAsInt() : -1;
  };
  int last_frame = -1;
  for (const auto& node : model.nodes) last_frame = std::max(last_frame, frame_of(node));
  std::vector<bool> on_stack(model.nodes.size(), false);
  std::function<void(int, const Eigen::Matrix4d&, int)> visit = [&](int ni, const Eigen::Matrix4d& parent, int depth) {
    if (ni < 0 || static_cast<std::size_t>(ni) >= model.nodes.size()) r.fail("a scene refers to a missing node");
    if (on_stack[ni] || depth > 64) r.fail("the node hierarchy has a cycle or is too deep");
    on_stack[ni] = true;
    const tinygltf::Node& node = model.nodes[ni];
    // Overlays Facet wrote beside a result (error ellipsoids) are not part of the surface.
    if (node.extras.IsObject() && node.extras.Has("facet") && node.extras.Get("facet").IsObject() &&
        (node.extras.Get("facet").Has("overlay") || node.extras.Get("facet").Has("image"))) {
      on_stack[ni] = false;
      return;
    }
    const int frame = frame_of(node);
    if (frame >= 0 && frame != last_frame) {
      on_stack[ni] = false;
      return;
    }
    const Eigen::Matrix4d world = frame >= 0 ? parent : Eigen::Matrix4d(parent * node_matrix(node));
    if (node.mesh >= 0) {
      if (static_cast<std::size_t>(node.mesh) >= model.meshes.size()) r.fail("a node refers to a missing mesh");
      const Eigen::Matrix3d lin = world.topLeftCorner<3, 3>();
      const Eigen::Matrix3d nrm = lin.inverse().transpose();
      const bool flip = lin.determinant() < 0;
      for (const auto& prim : model.meshes[node.mesh].primitives) {
        const int mode = prim.mode < 0 ? 4 : prim.mode;
        if (mode == TINYGLTF_MODE_POINTS) continue;  // points are skipped
        Primitive p;
        read_primitive(r, prim, p);
        const Index base = static_cast<Index>(mesh.positions.size());
        if (mesh.positions.size() + p.positions.size() > kMaxElements) r.fail("too many vertices");
        for (const Vec3f& x : p.positions) {
          const Vec3d y = (world * x.cast<double>().homogeneous()).head<3>();
          mesh.positions.push_back(y.cast<float>());
          if (!mesh.positions.back().allFinite()) r.fail("a transformed position is not finite");
        }
        // Attributes missing from one primitive but present in another get defaults.
        auto fill = [&](auto& dst, const auto& src, bool& any, auto def) {
          if (!src.empty() && !any) {
            dst.assign(base, def);
            any = true;
          }
          if (!any) return;
          if (src.empty()) dst.insert(dst.end(), p.positions.size(), def);
          else dst.insert(dst.end(), src.begin(), src.end());
        };
        std::vector<Vec3f> pn = p.normals;
        for (Vec3f& x : pn) {
          Vec3d y = nrm * x.cast<double>();
          x = y.norm() > 0 ? Vec3f(y.normalized().cast<float>()) : Vec3f(0, 0, 1);
        }
        fill(normals, pn, any_n, Vec3f(0, 0, 1));
        fill(texcoords, p.texcoords, any_t, Vec2f(0, 0));
        fill(colors, p.colors, any_c, Vec4f(1, 1, 1, 1));
        for (std::size_t t = 0; t + 2 < p.triangles.size(); t += 3) {
          Index a = base + p.triangles[t], b = base + p.triangles[t + 1], c = base + p.triangles[t + 2];
          if (flip) std::swap(b, c);
          mesh.add_face({a, b, c});
        }
        for (auto& line : p.lines) {
          for (Index& v : line) v += base;
          mesh.polylines.push_back(std::move(line));
        }
      }
    }
    for (int child : node.children) visit(child, world, depth + 1);
    on_stack[ni] = false;
  };
  std::vector<int> roots;
  if (model.defaultScene >= 0 && static_cast<std::size_t>(model.defaultScene) < model.scenes.size()) {
    roots = model.scenes[model.defaultScene].nodes;
  } else if (!model.scenes.empty()) {
    for (const auto& s : model.scenes) roots.insert(roots.end(), s.nodes.begin(), s.nodes.end());
  } else {
    // No scene: every node that is nobody's child.
    std::vector<bool> child(model.nodes.size(), false);
    for (const auto& n : model.nodes)
      for (int c : n.children)
        if (c >= 0 && static_cast<std::size_t>(c) < child.size()) child[c] = true;
    for (std::size_t i = 0; i < model.nodes.size(); ++i)
      if (!child[i]) roots.push_back(static_cast<int>(i));
  }
  for (int n : roots) visit(n, Eigen::Matrix4d::Identity(), 0);
  if (any_n) mesh.normals.values = std::move(normals);
  if (any_t) mesh.texcoords.values = std::move(texcoords);
  if (any_c) mesh.colors.values = std::move(colors);
  return mesh;
}

namespace {

std::string base64(std::string_view in) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const unsigned v = (unsigned char)in[i] << 16 | (unsigned char)in[i + 1] << 8 | (unsigned char)in[i + 2];
    out += {t[v >> 18], t[(v >> 12) & 63], t[(v >> 6) & 63], t[v & 63]};
  }
  if (i + 1 == in.size()) {
    const unsigned v = (unsigned char)in[i] << 16;
    out += {t[v >> 18], t[(v >> 12) & 63], '=', '='};
  } else if (i + 2 == in.size()) {
    const unsigned v = (unsigned char)in[i] << 16 | (unsigned char)in[i + 1] << 8;
    out += {t[v >> 18], t[(v >> 12) & 63], t[(v >> 6) & 63], '='};
  }
  return out;
}

struct Writer {
  json doc;
  std::string bin;

  int add_view(const void* data, std::size_t bytes, int target) {
    pad4(bin, '\0');
    json view = {{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", bytes}};
    if (target) view["target"] = target;
    bin.append(static_cast<const char*>(data), bytes);
    doc["bufferViews"].push_back(view);
    return static_cast<int>(doc["bufferViews"].size() - 1);
  }
  int add_accessor(json a) {
    doc["accessors"].push_back(std::move(a));
    return static_cast<int>(doc["accessors"].size() - 1);
  }
  template <class V>
  int add_float_accessor(const std::vector<V>& values, const char* type, bool bounds) {
    const int view = add_view(values.data(), values.size() * sizeof(V), 34962);
    json a = {{"bufferView", view}, {"componentType", kFloat}, {"count", values.size()}, {"type", type}};
    if (bounds) {
      Vec3f lo = Vec3f::Constant(INFINITY), hi = Vec3f::Constant(-INFINITY);
      for (const auto& v : values) {
        lo = lo.cwiseMin(v.template head<3>());
        hi = hi.cwiseMax(v.template head<3>());
      }
      a["min"] = {lo.x(), lo.y(), lo.z()};
      a["max"] = {hi.x(), hi.y(), hi.z()};
    }
    return add_accessor(std::move(a));
  }
};

template <class T, int N>
int add_draco_attribute(draco::Mesh& dm, draco::GeometryAttribute::Type type, const std::vector<Eigen::Matrix<float, N, 1>>& values) {
  draco::GeometryAttribute ga;
  ga.Init(type, nullptr, N, draco::DT_FLOAT32, false, sizeof(float) * N, 0);
  const int id = dm.AddAttribute(ga, true, static_cast<std::uint32_t>(values.size()));
  draco::PointAttribute* pa = dm.attribute(id);
  for (std::size_t i = 0; i < values.size(); ++i)
    pa->SetAttributeValue(draco::AttributeValueIndex(static_cast<std::uint32_t>(i)), values[i].data());
  return id;
}

void write_draco_primitive(Writer& w, const Mesh& m, const WriteOptions& o, json& prim) {
  draco::Mesh dm;
  dm.set_num_points(static_cast<std::uint32_t>(m.num_vertices()));
  struct Attr { const char* name; int id; };
  std::vector<Attr> attrs;
  attrs.push_back({"POSITION", add_draco_attribute<float, 3>(dm, draco::GeometryAttribute::POSITION, m.positions)});
  if (!m.normals.empty()) attrs.push_back({"NORMAL", add_draco_attribute<float, 3>(dm, draco::GeometryAttribute::NORMAL, m.normals.values)});
  if (!m.texcoords.empty()) attrs.push_back({"TEXCOORD_0", add_draco_attribute<float, 2>(dm, draco::GeometryAttribute::TEX_COORD, m.texcoords.values)});
  if (!m.colors.empty()) attrs.push_back({"COLOR_0", add_draco_attribute<float, 4>(dm, draco::GeometryAttribute::COLOR, m.colors.values)});
  dm.SetNumFaces(m.num_faces());
  for (std::size_t f = 0; f < m.num_faces(); ++f) {
    auto c = m.face(f);
    dm.SetFace(draco::FaceIndex(static_cast<std::uint32_t>(f)),
               {draco::PointIndex(c[0]), draco::PointIndex(c[1]), draco::PointIndex(c[2])});
  }
  draco::Encoder enc;
  enc.SetAttributeQuantization(draco::GeometryAttribute::POSITION, o.position_bits);
  enc.SetAttributeQuantization(draco::GeometryAttribute::NORMAL, o.normal_bits);
  enc.SetAttributeQuantization(draco::GeometryAttribute::TEX_COORD, o.texcoord_bits);
  enc.SetAttributeQuantization(draco::GeometryAttribute::COLOR, o.color_bits);
  enc.SetSpeedOptions(3, 3);  // draco_encoder's default compression level 7
  draco::EncoderBuffer buffer;
  const draco::Status st = enc.EncodeMeshToBuffer(dm, &buffer);
  if (!st.ok()) throw InvalidInput(std::string("Draco encoding failed: ") + st.error_msg());
  // Decode what was written: the accessor counts and POSITION bounds must describe the
  // decoded data, which the validator cannot check.
  draco::DecoderBuffer db;
  db.Init(buffer.data(), buffer.size());
  draco::Decoder dec;
  auto decoded = dec.DecodeMeshFromBuffer(&db);
  if (!decoded.ok()) throw std::runtime_error("Draco round trip failed: " + decoded.status().error_msg_string());
  const std::unique_ptr<draco::Mesh> back = std::move(decoded).value();
  const int view = w.add_view(buffer.data(), buffer.size(), 0);
  json ext_attrs = json::object();
  for (const Attr& a : attrs) {
    const draco::PointAttribute* pa = back->GetAttributeByUniqueId(dm.attribute(a.id)->unique_id());
    if (!pa) throw std::runtime_error("Draco round trip lost an attribute");
    ext_attrs[a.name] = pa->unique_id();
    const int comps = pa->num_components();
    json acc = {{"componentType", kFloat}, {"count", back->num_points()},
                {"type", comps == 2 ? "VEC2" : comps == 3 ? "VEC3" : "VEC4"}};
    if (std::string(a.name) == "POSITION") {
      Vec3f lo = Vec3f::Constant(INFINITY), hi = Vec3f::Constant(-INFINITY);
      for (draco::PointIndex i(0); i < back->num_points(); ++i) {
        Vec3f p;
        pa->ConvertValue<float>(pa->mapped_index(i), 3, p.data());
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
      }
      acc["min"] = {lo.x(), lo.y(), lo.z()};
      acc["max"] = {hi.x(), hi.y(), hi.z()};
    }
    prim["attributes"][a.name] = w.add_accessor(std::move(acc));
  }
  prim["indices"] = w.add_accessor({{"componentType", back->num_points() > 65535 ? kUInt : kUShort},
                                    {"count", 3 * back->num_faces()}, {"type", "SCALAR"}});
  prim["extensions"][kDraco] = {{"bufferView", view}, {"attributes", ext_attrs}};
}

void write_plain_primitive(Writer& w, const Mesh& m, json& prim) {
  prim["attributes"]["POSITION"] = w.add_float_accessor(m.positions, "VEC3", true);
  if (!m.normals.empty()) prim["attributes"]["NORMAL"] = w.add_float_accessor(m.normals.values, "VEC3", false);
  if (!m.texcoords.empty()) prim["attributes"]["TEXCOORD_0"] = w.add_float_accessor(m.texcoords.values, "VEC2", false);
  if (!m.colors.empty()) prim["attributes"]["COLOR_0"] = w.add_float_accessor(m.colors.values, "VEC4", false);
  const int view = w.add_view(m.corners.data(), m.corners.size() * sizeof(Index), 34963);
  prim["indices"] = w.add_accessor({{"bufferView", view}, {"componentType", kUInt}, {"count", m.corners.size()}, {"type", "SCALAR"}});
}

// One animation "frames" with a STEP scale channel per frame node: scale 1 while the frame
// is shown, 0 otherwise. Every channel ends at the last frame's end, so the clip's duration
// is the whole sequence and a frame is shown at every time of it.
void add_frame_animation(Writer& w, const std::vector<std::pair<int, const SceneNode*>>& frames) {
  double end = 0;
  for (const auto& [index, node] : frames) end = std::max(end, node->shown_until);
  json animation = {{"name", "frames"}, {"channels", json::array()}, {"samplers", json::array()}};
  for (const auto& [index, node] : frames) {
    std::vector<float> times;
    std::vector<Vec3f> scales;
    auto key = [&](double t, float s) {
      if (!times.empty() && float(t) <= times.back()) return;
      times.push_back(float(t));
      scales.push_back(Vec3f::Constant(s));
    };
    key(0, node->shown_from <= 0 ? 1.f : 0.f);
    key(node->shown_from, 1.f);
    if (node->shown_until < end) key(node->shown_until, 0.f);
    key(end, node->shown_until < end ? 0.f : 1.f);
    const int input_view = w.add_view(times.data(), times.size() * sizeof(float), 0);
    const int input = w.add_accessor({{"bufferView", input_view}, {"componentType", kFloat}, {"count", times.size()},
                                      {"type", "SCALAR"}, {"min", {times.front()}}, {"max", {times.back()}}});
    const int output_view = w.add_view(scales.data(), scales.size() * sizeof(Vec3f), 0);
    const int output = w.add_accessor({{"bufferView", output_view}, {"componentType", kFloat}, {"count", scales.size()}, {"type", "VEC3"}});
    animation["samplers"].push_back({{"input", input}, {"output", output}, {"interpolation", "STEP"}});
    animation["channels"].push_back({{"sampler", animation["samplers"].size() - 1}, {"target", {{"node", index}, {"path", "scale"}}}});
  }
  w.doc["animations"] = json::array({animation});
}

}  // namespace

std::optional<std::string> glb_image(std::string_view glb, const std::string& name) {
  // GLB: a 12-byte header, the JSON chunk, then the BIN chunk (glTF 2.0 §4.4).
  auto u32 = [&](std::size_t at) {
    std::uint32_t v = 0;
    std::memcpy(&v, glb.data() + at, 4);
    return v;
  };
  if (glb.size() < 20 || glb.substr(0, 4) != "glTF") return std::nullopt;
  const std::size_t json_len = u32(12);
  if (20 + json_len + 8 > glb.size()) return std::nullopt;
  const json doc = json::parse(glb.substr(20, json_len), nullptr, false);
  const std::size_t bin = 20 + json_len + 8;
  if (doc.is_discarded() || !doc.contains("images")) return std::nullopt;
  for (const json& image : doc["images"]) {
    if (image.value("name", "") != name || !image.contains("bufferView")) continue;
    const json& view = doc["bufferViews"].at(image["bufferView"].get<std::size_t>());
    const std::size_t offset = view.value("byteOffset", std::size_t(0)), length = view["byteLength"].get<std::size_t>();
    if (bin + offset + length > glb.size()) return std::nullopt;
    return std::string(glb.substr(bin + offset, length));
  }
  return std::nullopt;
}

std::string write_gltf(const std::vector<SceneNode>& nodes, const WriteOptions& options, bool binary) {
  Writer w;
  w.doc["asset"] = {{"version", "2.0"}, {"generator", "Facet"}};
  if (!options.extras_json.empty()) w.doc["asset"]["extras"] = json::parse(options.extras_json);
  w.doc["scene"] = 0;
  w.doc["scenes"] = json::array({{{"nodes", {0}}}});
  w.doc["nodes"] = json::array();
  w.doc["meshes"] = json::array();
  w.doc["scenes"][0]["nodes"] = json::array();
  w.doc["materials"] = json::array({{{"pbrMetallicRoughness", {{"baseColorFactor", {0.8, 0.8, 0.8, 1.0}}, {"metallicFactor", 0.0}, {"roughnessFactor", 0.7}}},
                                     {"doubleSided", true}},
                                    {{"name", "overlay"},
                                     {"pbrMetallicRoughness", {{"baseColorFactor", {0.9, 0.3, 0.2, 0.45}}, {"metallicFactor", 0.0}, {"roughnessFactor", 0.5}}},
                                     {"alphaMode", "BLEND"},
                                     {"doubleSided", true}}});
  w.doc["bufferViews"] = json::array();
  w.doc["accessors"] = json::array();
  bool used_draco = false;
  std::vector<std::pair<int, const SceneNode*>> frames;  // animated nodes: glTF node index, node
  for (const SceneNode& node : nodes) {
  const Mesh& mesh = *node.mesh;
  int material = node.overlay ? 1 : 0;
  if (node.png) {
    // The image, its texture and an unshaded-looking material of its own.
    const int view = w.add_view(node.png->data(), node.png->size(), 0);
    if (!w.doc.contains("images")) {
      w.doc["images"] = json::array();
      w.doc["textures"] = json::array();
      w.doc["samplers"] = json::array({{{"magFilter", 9729}, {"minFilter", 9729}, {"wrapS", 33071}, {"wrapT", 33071}}});
    }
    w.doc["images"].push_back({{"bufferView", view}, {"mimeType", "image/png"}, {"name", node.name}});
    w.doc["textures"].push_back({{"source", w.doc["images"].size() - 1}, {"sampler", 0}});
    w.doc["materials"].push_back({{"name", node.name},
                                  {"pbrMetallicRoughness", {{"baseColorTexture", {{"index", w.doc["textures"].size() - 1}}}, {"metallicFactor", 0.0}, {"roughnessFactor", 1.0}}},
                                  {"emissiveFactor", {1.0, 1.0, 1.0}},
                                  {"emissiveTexture", {{"index", w.doc["textures"].size() - 1}}},
                                  {"doubleSided", true}});
    material = int(w.doc["materials"].size() - 1);
  }
  json primitives = json::array();
  if (mesh.num_faces() > 0) {
    Mesh tri = triangulate(mesh);
    if (tri.normals.empty() && options.normals) tri.normals.values = vertex_normals(tri);
    for (Vec3f& n : tri.normals.values) n = n.norm() > 0 ? Vec3f(n.normalized()) : Vec3f(0, 0, 1);
    Mesh pv = to_per_vertex(tri);
    // Drop vertices no triangle uses (the validator warns about unused data otherwise).
    {
      std::vector<Index> remap(pv.num_vertices(), kInvalidIndex);
      Mesh used;
      used.face_offsets = pv.face_offsets;
      for (Index& v : pv.corners) {
        if (remap[v] == kInvalidIndex) {
          remap[v] = static_cast<Index>(used.positions.size());
          used.positions.push_back(pv.positions[v]);
          if (!pv.normals.empty()) used.normals.values.push_back(pv.normals.values[v]);
          if (!pv.texcoords.empty()) used.texcoords.values.push_back(pv.texcoords.values[v]);
          if (!pv.colors.empty()) used.colors.values.push_back(pv.colors.values[v]);
        }
        used.corners.push_back(remap[v]);
      }
      pv = std::move(used);
    }
    if (pv.num_faces() > 0) {
      json prim = {{"mode", 4}, {"material", material}};
      if (options.draco) {
        write_draco_primitive(w, pv, options, prim);
        used_draco = true;
      } else {
        write_plain_primitive(w, pv, prim);
      }
      primitives.push_back(prim);
    }
  }
  for (const auto& line : mesh.polylines) {
    if (line.size() < 2) continue;
    std::vector<Vec3f> pts;
    pts.reserve(line.size());
    for (Index v : line) pts.push_back(mesh.positions[v]);
    json prim = {{"mode", 3}, {"material", material}};
    prim["attributes"]["POSITION"] = w.add_float_accessor(pts, "VEC3", true);
    primitives.push_back(prim);
  }
  if (primitives.empty()) {
    if (&node == &nodes.front()) throw InvalidInput("nothing to write: the mesh has no faces or lines");
    continue;
  }
  w.doc["meshes"].push_back({{"primitives", primitives}, {"name", node.name}});
  w.doc["nodes"].push_back({{"mesh", w.doc["meshes"].size() - 1}, {"name", node.name}});
  if (node.overlay) w.doc["nodes"].back()["extras"] = {{"facet", {{"overlay", true}}}};
  if (node.png) w.doc["nodes"].back()["extras"] = {{"facet", {{"image", node.name}}}};
  if (node.frame >= 0) {
    w.doc["nodes"].back()["extras"] = {{"facet", {{"frame", node.frame}}}};
    if (node.shown_from > 0) w.doc["nodes"].back()["scale"] = {0.0, 0.0, 0.0};  // as at time 0
    frames.push_back({int(w.doc["nodes"].size() - 1), &node});
  }
  w.doc["scenes"][0]["nodes"].push_back(w.doc["nodes"].size() - 1);
  }
  if (!frames.empty()) add_frame_animation(w, frames);
  if (w.doc["materials"].size() > 1 && std::none_of(nodes.begin(), nodes.end(), [](const SceneNode& n) { return n.overlay; })) {
    // Unused materials draw a validator warning: drop the overlay's, renumbering the rest.
    w.doc["materials"].erase(1);
    for (json& m : w.doc["meshes"])
      for (json& p : m["primitives"])
        if (p.contains("material") && p["material"].get<int>() > 1) p["material"] = p["material"].get<int>() - 1;
  }
  if (used_draco) {
    w.doc["extensionsUsed"] = {kDraco};
    w.doc["extensionsRequired"] = {kDraco};
  }
  pad4(w.bin, '\0');
  if (w.doc["bufferViews"].empty()) w.doc.erase("bufferViews");
  if (binary) {
    w.doc["buffers"] = json::array({{{"byteLength", w.bin.size()}}});
  } else {
    w.doc["buffers"] = json::array({{{"byteLength", w.bin.size()}, {"uri", "data:application/octet-stream;base64," + base64(w.bin)}}});
    return w.doc.dump(1) + "\n";
  }
  return glb_container(w.doc.dump(), w.bin, /*bin_is_chunk=*/false);
}

}  // namespace facet::io
