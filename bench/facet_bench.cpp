// Timed harness: Facet against peers on the same files, in one run, as ratios.
//   - parse throughput (MB/s): OBJ against tinyobjloader; PLY and STL (no peer reader in Debian's C++ set)
//   - half-edge build rate and bytes per triangle
//   - analysis time per million triangles
//   - decimation time on a 1.3 M triangle sphere (against the peers: decimate_bench.cpp), and
//     the time of the decimate job's report (surface distances both ways)
//   - Draco GLB size: written by scripts/bench, which also runs the draco_encoder CLI
// Prints a Markdown table on stdout. Each figure is the best of several repetitions.
#include <tiny_obj_loader.h>

#include <chrono>
#include <cstdio>
#include <functional>
#include <map>
#include <sstream>
#include <string>

#include "bench/timing.h"
#include "core/analysis/analyze.h"
#include "core/analysis/distance.h"
#include "core/mesh/mesh_ops.h"
#include "core/remesh/decimate.h"
#include "core/io/mesh_io.h"
#include "core/mesh/halfedge_mesh.h"
#include "tests/test_meshes.h"

using namespace facet;
using facet::bench::best_seconds;

namespace {

std::size_t tinyobj_parse(const std::string& text) {
  std::istringstream in(text);
  tinyobj::attrib_t attrib;
  std::vector<tinyobj::shape_t> shapes;
  std::vector<tinyobj::material_t> materials;
  std::string warn, err;
  tinyobj::LoadObj(&attrib, &shapes, &materials, &warn, &err, &in, nullptr, /*triangulate=*/false);
  return attrib.vertices.size();
}

}  // namespace

int main(int argc, char** argv) {
  const std::string data = argc > 1 ? argv[1] : FACET_TEST_DATA_DIR;
  const int reps = 5;
  std::printf("| measure | Facet | peer | ratio (Facet / peer) |\n|---|---|---|---|\n");

  // Parse throughput.
  const std::string obj = io::read_file(data + "/stanford-bunny.obj");
  const double mb = obj.size() / 1e6;
  const double t_ours = best_seconds(reps, [&] { io::read_mesh(obj, io::Format::Obj, "bunny.obj"); });
  const double t_tiny = best_seconds(reps, [&] { tinyobj_parse(obj); });
  std::printf("| OBJ parse, stanford-bunny.obj (%.1f MB) | %.0f MB/s | tinyobjloader %.0f MB/s | %.2f |\n", mb, mb / t_ours,
              mb / t_tiny, t_tiny / t_ours);
  const Mesh bunny = io::read_mesh(obj, io::Format::Obj, "bunny.obj");
  for (auto [name, fmt] : {std::pair{"PLY binary", io::Format::Ply}, std::pair{"STL binary", io::Format::Stl}}) {
    const std::string bytes = io::write_mesh(bunny, fmt);
    const double t = best_seconds(reps, [&] { io::read_mesh(bytes, fmt, "bunny"); });
    std::printf("| %s parse, bunny (%.1f MB) | %.0f MB/s | — | — |\n", name, bytes.size() / 1e6, bytes.size() / 1e6 / t);
  }
  const std::string ply_ascii = io::read_file(data + "/bun_zipper.ply");
  const double t_ply = best_seconds(reps, [&] { io::read_mesh(ply_ascii, io::Format::Ply, "bun_zipper.ply"); });
  std::printf("| PLY ascii parse, bun_zipper.ply (%.1f MB) | %.0f MB/s | — | — |\n", ply_ascii.size() / 1e6, ply_ascii.size() / 1e6 / t_ply);

  // Half-edge build and analysis on a 1.3 M triangle sphere.
  const Mesh sphere = testing::icosphere(8);
  const double mtri = sphere.num_faces() / 1e6;
  std::size_t bytes = 0;
  const double t_build = best_seconds(reps, [&] { bytes = HalfedgeMesh::build(sphere).memory_bytes(); });
  std::printf("| half-edge build, icosphere %.2f M triangles | %.1f M triangles/s | — | — |\n", mtri, mtri / t_build);
  std::printf("| half-edge memory, closed triangle mesh | %.1f bytes/triangle | pmp / CGAL ≈ 60 (published) | %.2f |\n",
              double(bytes) / sphere.num_faces(), double(bytes) / sphere.num_faces() / 60.0);
  Progress progress;
  const double t_analyze = best_seconds(3, [&] { analyze(sphere, {}, progress); });
  std::printf("| analyze (topology + both curvatures' inputs), per M triangles | %.3f s | — | — |\n", t_analyze / mtri);

  {
    // (Decimation against the peers is bench/decimate_bench.cpp.)
    DecimateOptions o;
    o.target_ratio = 0.1;
    Mesh out;
    const double t = best_seconds(1, [&] { out = decimate(sphere, o, progress).mesh; });
    std::printf("| decimate icosphere %.2f M triangles to 10%% | %.2f s (%.2f M input triangles/s) | — | — |\n", mtri, t, mtri / t);
    // What the decimate job adds for its report: distances between the vertices of each and
    // the other's surface, both ways.
    const double t_report = best_seconds(3, [&] { surface_deviation(sphere, out, /*dense=*/false); });
    std::printf("| decimation report (vertex-sampled Hausdorff and RMS, both ways), icosphere %.2f M triangles and its 10%% | %.2f s | — | — |\n",
                mtri, t_report);
  }
  return 0;
}
