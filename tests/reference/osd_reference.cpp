// osd_reference: refines a mesh with OpenSubdiv (Far::TopologyRefiner, uniform refinement,
// PrimvarRefiner) and writes the result, so Facet's subdivision can be checked against the
// reference without OpenSubdiv installed. scripts/gen-reference runs it; the outputs live
// in tests/data/reference/.
//
//   osd_reference loop|catmull_clark LEVELS IN OUT [--triangulate]
//
// Options: VTX_BOUNDARY_EDGE_ONLY; creases and corners from the OBJ `t crease` / `t corner`
// tags when the input is an OBJ file.

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>


#include "core/io/mesh_io.h"
#include "core/mesh/mesh_ops.h"
#include "tests/reference/osd_refine.h"

using namespace OpenSubdiv;

namespace {

struct Tags {
  std::vector<int> crease_pairs;
  std::vector<float> crease_weights;
  std::vector<int> corners;
  std::vector<float> corner_weights;
};

// Parses OpenSubdiv's `t crease 2/1/0 V0 V1 SHARPNESS` and `t corner 1/1/0 V SHARPNESS`.
Tags read_tags(const std::string& path) {
  Tags tags;
  if (path.size() < 4 || path.substr(path.size() - 4) != ".obj") return tags;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string t, name, counts;
    ls >> t >> name >> counts;
    if (t != "t") continue;
    if (name == "crease") {
      int a, b;
      float s;
      ls >> a >> b >> s;
      tags.crease_pairs.push_back(a);
      tags.crease_pairs.push_back(b);
      tags.crease_weights.push_back(s);
    } else if (name == "corner") {
      int v;
      float s;
      ls >> v >> s;
      tags.corners.push_back(v);
      tags.corner_weights.push_back(s);
    }
  }
  return tags;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 5) {
    std::fprintf(stderr, "usage: osd_reference loop|catmull_clark LEVELS IN OUT [--triangulate]\n");
    return 2;
  }
  const std::string scheme = argv[1];
  const int levels = std::atoi(argv[2]);
  facet::Mesh mesh = facet::io::read_mesh_file(argv[3]);
  if (argc > 5 && std::strcmp(argv[5], "--triangulate") == 0) mesh = facet::triangulate(mesh);
  const Tags tags = read_tags(argv[3]);

  std::vector<int> sizes(mesh.num_faces()), indices(mesh.corners.begin(), mesh.corners.end());
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) sizes[f] = int(mesh.face_size(f));

  Far::TopologyDescriptor desc;
  desc.numVertices = int(mesh.num_vertices());
  desc.numFaces = int(mesh.num_faces());
  desc.numVertsPerFace = sizes.data();
  desc.vertIndicesPerFace = indices.data();
  desc.numCreases = int(tags.crease_weights.size());
  desc.creaseVertexIndexPairs = tags.crease_pairs.data();
  desc.creaseWeights = tags.crease_weights.data();
  desc.numCorners = int(tags.corners.size());
  desc.cornerVertexIndices = tags.corners.data();
  desc.cornerWeights = tags.corner_weights.data();

  const auto r = facet::reference::osd_refine<double>(desc, scheme == "loop" ? Sdc::SCHEME_LOOP : Sdc::SCHEME_CATMARK, levels, mesh);
  if (!r.refiner) {
    std::fprintf(stderr, "OpenSubdiv refused the topology\n");
    return 1;
  }
  const auto* src = r.finest();
  const Far::TopologyLevel& last = r.refiner->GetLevel(levels);
  facet::Mesh out;
  out.positions.resize(last.GetNumVertices());
  for (int v = 0; v < last.GetNumVertices(); ++v)
    for (int i = 0; i < 3; ++i) out.positions[v][i] = float(src[v].p[i]);
  for (int f = 0; f < last.GetNumFaces(); ++f) {
    Far::ConstIndexArray fv = last.GetFaceVertices(f);
    std::vector<facet::Index> face(fv.begin(), fv.end());
    out.add_face(face);
  }
  facet::io::WriteOptions wo;
  facet::io::write_mesh_file(out, argv[4], wo);
  std::printf("%s level %d: %d vertices, %d faces\n", argv[3], levels, last.GetNumVertices(),
              last.GetNumFaces());
  return 0;
}
