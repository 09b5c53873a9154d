// Marching cubes against the peers on the same sampled fields: Facet's extraction and
// OpenVDB's volumeToMesh (TBB: one thread and all), here; VTK's vtkFlyingEdges3D and
// vtkMarchingCubes and scikit-image's marching_cubes in bench/implicit_peers.py, which reads
// the fields this program writes. Also scene meshing with empty-space skipping against dense
// sampling plus extraction, both Facet.
//
//   implicit_bench OUT_DIR   writes OUT_DIR/<field>_<n>.raw (float32, x fastest) and
//                            OUT_DIR/facet.json with the timings
//   implicit_bench --extract RAW NX NY NZ REPS
//                            prints the best of REPS extractions of RAW, in seconds, and its
//                            triangle count: implicit_peers.py calls it beside each peer's
//                            timing, so that both are measured within seconds of each other
#include <openvdb/openvdb.h>
#include <openvdb/tools/Dense.h>
#include <openvdb/tools/VolumeToMesh.h>
#include <tbb/global_control.h>

#include <chrono>
#include <malloc.h>
#include <cstdio>
#include <fstream>
#include <functional>
#include <numbers>
#include <thread>

#include <nlohmann/json.hpp>

#include "bench/timing.h"
#include "core/implicit/marching_cubes.h"
#include "core/implicit/scene.h"

using namespace facet;
using facet::bench::best_seconds;
using namespace facet::implicit;
using json = nlohmann::json;

namespace {

struct Field {
  std::string name;
  NodePtr node;
  BoundingBox box;
  bool extraction = true;  // false: only the scene-meshing row at 256³
};

std::vector<Field> fields() {
  const double pi = std::numbers::pi;
  std::vector<Field> f;
  f.push_back({"sphere", sphere(Vec3d::Zero(), 1), {Vec3d::Constant(-1.2), Vec3d::Constant(1.2)}});
  f.push_back({"torus", torus(Vec3d::Zero(), 1, 0.35, Vec3d(0, 0, 1)), {Vec3d(-1.45, -1.45, -0.45), Vec3d(1.45, 1.45, 0.45)}});
  // The same torus in a cube, as a user who gives one box for every scene meshes it: 256³.
  f.push_back({"torus in a cube", torus(Vec3d::Zero(), 1, 0.35, Vec3d(0, 0, 1)), {Vec3d::Constant(-1.45), Vec3d::Constant(1.45)}, false});
  const auto blob = blend(BlendMode::Union, 6, {sphere(Vec3d(-0.6, 0, 0), 1), sphere(Vec3d(0.8, 0, 0), 0.8)});
  const auto drill = transform(cylinder(Vec3d::Zero(), Vec3d(0, 0, 1), 0.3, 0), affine_matrix(Vec3d::Zero(), Vec3d(90, 0, 0), Vec3d::Ones()));
  const auto csg = csg_difference({blob, drill});
  BoundingBox b = *csg->bounds();
  b.min -= Vec3d::Constant(0.1);
  b.max += Vec3d::Constant(0.1);
  f.push_back({"csg", csg, b});
  f.push_back({"gyroid", gyroid(1), {Vec3d::Constant(-2 * pi), Vec3d::Constant(2 * pi)}});
  return f;
}

Grid cube_grid(const BoundingBox& box, int n) {
  Grid g;
  g.spacing = (box.max - box.min).maxCoeff() / (n - 1);
  for (int a = 0; a < 3; ++a) g.samples[a] = std::max(2, int(std::round((box.max[a] - box.min[a]) / g.spacing)) + 1);
  g.origin = box.min;
  return g;
}

std::vector<float> sample(const Node& node, const Grid& g) {
  std::vector<float> v(g.num_samples());
#pragma omp parallel for schedule(static)
  for (int k = 0; k < g.samples[2]; ++k)
    for (int j = 0; j < g.samples[1]; ++j)
      for (int i = 0; i < g.samples[0]; ++i)
        v[(std::size_t(k) * g.samples[1] + j) * g.samples[0] + i] = float(node.value(g.point(i, j, k)));
  return v;
}

// Scene meshing: sampling with empty-space skipping and extraction, against dense sampling
// plus extraction (both on all cores for the sampling); best of 3 each, interleaved.
json scene_row(const Field& f, const Grid& g) {
  Progress p;
  ExtractStats st;
  double skip = 1e30, dense = 1e30;
  for (int rep = 0; rep < 3; ++rep) {
    skip = std::min(skip, best_seconds(1, [&] { marching_cubes(*f.node, g, 0.0, 1e-4, p, &st, false); }));
    dense = std::min(dense, best_seconds(1, [&] {
                       const auto v = sample(*f.node, g);
                       marching_cubes(v.data(), g, 0.0, p);
                     }));
  }
  return {{"field", f.name}, {"samples", g.samples}, {"scene_skip_s", skip}, {"scene_dense_s", dense},
          {"scene_evaluated", double(st.samples_evaluated) / double(st.samples)}};
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 7 && std::string(argv[1]) == "--extract") {
    // Repeated extractions in one process, as the peers are timed in Python's: freed memory
    // stays in the heap, so the output's pages are not touched afresh each time (a first
    // touch costs several µs a page on this machine). The scene rows below keep glibc's
    // defaults, as the CLI and the server run: there a dense 256³ grid (67 MB, above glibc's
    // 32 MB ceiling for reusing freed blocks) is mapped afresh by every job.
    mallopt(M_MMAP_THRESHOLD, 1 << 30);
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
    Grid g;
    for (int a = 0; a < 3; ++a) g.samples[a] = std::atoi(argv[3 + a]);
    std::vector<float> v(g.num_samples());
    std::ifstream(argv[2], std::ios::binary).read(reinterpret_cast<char*>(v.data()), std::streamsize(v.size() * sizeof(float)));
    Progress p;
    std::size_t tris = 0;
    const double t = best_seconds(std::atoi(argv[6]), [&] { tris = marching_cubes(v.data(), g, 0.0, p).num_faces(); });
    std::printf("%.9f %zu\n", t, tris);
    return 0;
  }
  const std::string dir = argc > 1 ? argv[1] : ".";
  openvdb::initialize();
  json out = json::array();
  for (const Field& f : fields()) {
    for (int n : {64, 128, 256}) {
      const Grid g = cube_grid(f.box, n);
      if (!f.extraction) {
        if (n == 256) out.push_back(scene_row(f, g));
        continue;
      }
      const std::vector<float> v = sample(*f.node, g);
      const std::string raw = dir + "/" + f.name + "_" + std::to_string(n) + ".raw";
      std::ofstream(raw, std::ios::binary).write(reinterpret_cast<const char*>(v.data()), std::streamsize(v.size() * sizeof(float)));
      const int reps = n >= 256 ? 5 : 10;
      Progress p;
      std::size_t tris = 0;
      const double t_facet = best_seconds(reps, [&] { tris = marching_cubes(v.data(), g, 0.0, p).num_faces(); });

      // OpenVDB: a dense copy into a FloatGrid (not timed), then volumeToMesh.
      openvdb::FloatGrid::Ptr grid = openvdb::FloatGrid::create(float(g.spacing) * 3);  // background: outside
      {
        const openvdb::CoordBBox bbox(openvdb::Coord(0, 0, 0), openvdb::Coord(g.samples[0] - 1, g.samples[1] - 1, g.samples[2] - 1));
        // LayoutXYZ is z fastest; ours is x fastest, so copy through a transposed array.
        std::vector<float> zfast(v.size());
        for (int k = 0; k < g.samples[2]; ++k)
          for (int j = 0; j < g.samples[1]; ++j)
            for (int i = 0; i < g.samples[0]; ++i)
              zfast[(std::size_t(i) * g.samples[1] + j) * g.samples[2] + k] = v[(std::size_t(k) * g.samples[1] + j) * g.samples[0] + i];
        openvdb::tools::Dense<const float, openvdb::tools::LayoutXYZ> dz(bbox, zfast.data());
        openvdb::tools::copyFromDense(dz, *grid, 0.0f);
        grid->setTransform(openvdb::math::Transform::createLinearTransform(g.spacing));
      }
      auto vdb = [&] {
        std::vector<openvdb::Vec3s> points;
        std::vector<openvdb::Vec3I> triangles;
        std::vector<openvdb::Vec4I> quads;
        openvdb::tools::volumeToMesh(*grid, points, triangles, quads, 0.0);
        return triangles.size() + 2 * quads.size();
      };
      std::size_t vdb_tris = 0;
      double t_vdb1, t_vdbn;
      {
        tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
        t_vdb1 = best_seconds(reps, [&] { vdb_tris = vdb(); });
      }
      t_vdbn = best_seconds(reps, [&] { vdb(); });

      json row = {{"field", f.name}, {"n", n}, {"samples", g.samples}, {"origin", {g.origin.x(), g.origin.y(), g.origin.z()}},
                  {"spacing", g.spacing}, {"raw", raw}, {"facet_s", t_facet}, {"facet_triangles", tris},
                  {"openvdb_1_s", t_vdb1}, {"openvdb_n_s", t_vdbn}, {"openvdb_triangles", vdb_tris}};
      out.push_back(row);
      if (n == 256) out.push_back(scene_row(f, g));
      std::fprintf(stderr, "%s %d: facet %.4f s, openvdb %.4f / %.4f s\n", f.name.c_str(), n, t_facet, t_vdb1, t_vdbn);
    }
  }
  std::ofstream(dir + "/facet.json") << out.dump(1);
  std::printf("threads %u\n", std::thread::hardware_concurrency());
  return 0;
}
