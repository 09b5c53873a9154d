#pragma once
// Reading and writing mesh files. Readers treat bytes as untrusted: a malformed file raises
// InvalidInput naming the file, the line or byte offset and what is wrong; no header field
// sizes an allocation before it was checked against the bytes that are there.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/mesh/mesh.h"

namespace facet::io {

enum class Format { Unknown, Obj, Ply, Stl, Off, Gltf, Glb };

const char* format_name(Format f);
//! Format from a name such as "obj" or "glb" (case-insensitive); Unknown if none.
Format parse_format(std::string_view name);
//! Format from a file name's extension; Unknown if none matches.
Format format_from_path(std::string_view path);
//! Format from the first bytes of the data; Unknown if none fits.
Format sniff_format(std::string_view bytes);

struct ReadOptions {
  //! Formats that split vertices (STL, glTF) are welded at exactly equal positions.
  bool weld = true;
  //! Largest file read, in bytes.
  std::size_t max_bytes = std::size_t(1) << 34;
  //! glTF: the folder external buffers are read from; empty refuses external files (for
  //! untrusted uploads). read_mesh_file() sets it to the file's folder.
  std::string base_dir;
};

//! Reads a mesh from memory; `name` is used in error messages. With Format::Unknown the
//! format is sniffed from the bytes.
Mesh read_mesh(std::string_view bytes, Format format, const std::string& name,
               const ReadOptions& options = {});
//! Reads a mesh file; the format comes from the extension, else from the bytes.
Mesh read_mesh_file(const std::string& path, const ReadOptions& options = {});

struct WriteOptions {
  bool draco = true;        //!< glTF/GLB: KHR_draco_mesh_compression on triangle primitives
  int position_bits = 14;   //!< Draco quantization bits, 1..30
  int normal_bits = 10;
  int texcoord_bits = 12;
  int color_bits = 8;
  bool normals = true;      //!< glTF/GLB: add smooth NORMALs when the mesh has none
  std::string extras_json;  //!< glTF asset.extras, a JSON object text (the job report)
};

//! One node of a written scene. glTF keeps each as a node of its own; the other formats
//! hold the first only.
struct SceneNode {
  std::string name;
  const Mesh* mesh = nullptr;
  bool overlay = false;  //!< drawn with a translucent material (e.g. error ellipsoids)
  //! A frame of an animation (glTF only): the node is shown (scale 1) from `shown_from`
  //! until `shown_until` seconds of the scene's one animation and hidden (scale 0) at other
  //! times, by a STEP-interpolated scale channel, so the frames play in turn. The node's
  //! extras carry {"facet": {"frame": frame}}; a reader keeps the last frame alone.
  int frame = -1;
  double shown_from = 0, shown_until = 0;
  //! An image on the node (glTF only): PNG bytes as its base colour texture on TEXCOORD_0
  //! (e.g. a level-set slice on a quad). Its extras carry {"facet": {"image": name}}, and
  //! readers leave it out of the surface.
  const std::string* png = nullptr;
};

//! The PNG bytes of the image named `name` in a GLB that write_scene made (a node's `png`);
//! nothing when there is none.
std::optional<std::string> glb_image(std::string_view glb, const std::string& name);

//! Encodes a mesh in `format` and returns the bytes.
std::string write_mesh(const Mesh& mesh, Format format, const WriteOptions& options = {});
//! Encodes several meshes as nodes of one scene (glTF, GLB); other formats get the first.
std::string write_scene(const std::vector<SceneNode>& nodes, Format format, const WriteOptions& options = {});
//! Writes a mesh file, format from the extension, atomically: a temporary file renamed
//! into place, so no partial file is left behind on failure.
void write_mesh_file(const Mesh& mesh, const std::string& path, const WriteOptions& options = {});
//! Writes bytes to a file atomically (temporary file, then rename).
void write_file_atomic(const std::string& path, std::string_view bytes);
//! Reads a whole file; throws InvalidInput when it cannot be read or is too large.
std::string read_file(const std::string& path, std::size_t max_bytes = std::size_t(1) << 34);

}  // namespace facet::io
