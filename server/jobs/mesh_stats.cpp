#include <cstdio>

#include "core/analysis/topology.h"
#include "core/mesh/halfedge_mesh.h"
#include "core/mesh/mesh_ops.h"
#include "server/jobs/registry.h"

namespace facet::jobs {

json mesh_stats(const Mesh& mesh) {
  const BoundingBox box = bounding_box(mesh);
  std::size_t triangles = 0;
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) triangles += mesh.face_size(f) >= 3 ? mesh.face_size(f) - 2 : 0;
  json attributes = json::array();
  if (!mesh.normals.empty()) attributes.push_back("normal");
  if (!mesh.texcoords.empty()) attributes.push_back("texcoord");
  if (!mesh.colors.empty()) attributes.push_back("color");
  json s = {{"vertices", mesh.num_vertices()}, {"faces", mesh.num_faces()}, {"triangles", triangles},
            {"polylines", mesh.polylines.size()}, {"attributes", attributes}};
  if (!box.empty()) s["bbox"] = {{"min", {box.min.x(), box.min.y(), box.min.z()}}, {"max", {box.max.x(), box.max.y(), box.max.z()}}};
  return s;
}

BoundingBox stats_bbox(const json& stats) {
  if (!stats.contains("bbox")) return {};
  return {vec3_of(stats["bbox"]["min"]), vec3_of(stats["bbox"]["max"])};
}

std::string encode_result(const JobResult& result, io::Format format, const std::string& extras_json) {
  std::vector<io::SceneNode> nodes;
  if (!result.frames.empty() && (format == io::Format::Glb || format == io::Format::Gltf)) {
    for (std::size_t k = 0; k < result.frames.size(); ++k) {
      char name[32];
      std::snprintf(name, sizeof name, "frame %04zu", k);
      nodes.push_back({name, &result.frames[k], false, int(k), double(k) / result.fps, double(k + 1) / result.fps});
    }
  } else {
    nodes.push_back({"facet", &*result.mesh, false});
  }
  for (const auto& [name, mesh] : result.overlays) nodes.push_back({name, &mesh, true});
  for (const auto& image : result.images) {
    nodes.push_back({image.name, &image.quad, false});
    nodes.back().png = &image.png;
  }
  io::WriteOptions w = result.write;
  w.extras_json = extras_json;
  return io::write_scene(nodes, format, w);
}

json surface_report(const Mesh& mesh) {
  RepairReport rr;
  const HalfedgeMesh hm = HalfedgeMesh::build(mesh, &rr);
  const TopologyReport topo = topology(hm);
  return {{"triangles", mesh.num_faces()},
          {"vertices", mesh.num_vertices()},
          {"watertight", rr.manifold_input() && topo.closed},
          {"manifold", rr.manifold_input()},
          {"boundary_loops", topo.boundary_loops},
          {"shells", topo.shells},
          {"genus", topo.genus}};
}

}  // namespace facet::jobs
