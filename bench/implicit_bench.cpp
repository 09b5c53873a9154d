// Marching cubes against the peers on the same sampled fields: Facet's extraction and
// OpenVDB's volumeToMesh (TBB: one thread and all), here; VTK's vtkFlyingEdges3D and
// vtkMarchingCubes and scikit-image's marching_cubes in bench/implicit_peers.py, which reads
// the fields this program writes. Also scene meshing with empty-space skipping against dense
// sampling plus extraction, both Facet.
//
//   implicit_bench OUT_DIR   writes OUT_DIR/<field>_<n>.raw (float32, x fastest) and
//                            OUT_DIR/facet.json with the timings
#include <openvdb/openvdb.h>
#include <openvdb/tools/Dense.h>
#include <openvdb/tools/VolumeToMesh.h>
#include <tbb/global_control.h>

#include <chrono>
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
};

std::vector<Field> fields() {
  const double pi = std::numbers::pi;
  std::vector<Field> f;
  f.push_back({"sphere", sphere(Vec3d::Zero(), 1), {Vec3d::Constant(-1.2), Vec3d::Constant(1.2)}});
  f.push_back({"torus", torus(Vec3d::Zero(), 1, 0.35, Vec3d(0, 0, 1)), {Vec3d(-1.45, -1.45, -0.45), Vec3d(1.45, 1.45, 0.45)}});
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

}  // namespace

int main(int argc, char** argv) {
  const std::string dir = argc > 1 ? argv[1] : ".";
  openvdb::initialize();
  json out = json::array();
  for (const Field& f : fields()) {
    for (int n : {64, 128, 256}) {
      const Grid g = cube_grid(f.box, n);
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
      // Scene meshing: sampling with empty-space skipping and extraction, against dense
      // sampling plus extraction (both on all cores for the sampling).
      if (n == 256) {
        ExtractStats st;
        row["scene_skip_s"] = best_seconds(1, [&] { marching_cubes(*f.node, g, 0.0, 1e-4, p, &st, false); });
        row["scene_dense_s"] = best_seconds(1, [&] {
          const auto dense = sample(*f.node, g);
          marching_cubes(dense.data(), g, 0.0, p);
        });
        row["scene_evaluated"] = double(st.samples_evaluated) / double(st.samples);
      }
      out.push_back(row);
      std::fprintf(stderr, "%s %d: facet %.4f s, openvdb %.4f / %.4f s\n", f.name.c_str(), n, t_facet, t_vdb1, t_vdbn);
    }
  }
  std::ofstream(dir + "/facet.json") << out.dump(1);
  std::printf("threads %u\n", std::thread::hardware_concurrency());
  return 0;
}
