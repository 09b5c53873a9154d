// Level sets against OpenVDB (libopenvdb-dev), one thread each, on the bunny and on a CSG
// scene's mesh, at 128³ and 256³: signed distances from the mesh (meshToLevelSet), an offset
// by 2 voxels (LevelSetFilter::offset), 10 mean-curvature iterations (LevelSetFilter::
// meanCurvature) and morphing toward a sphere (LevelSetMorphing); then Facet's narrow band
// against its dense grid for the offset and the curvature flow.
//
//   levelset_bench DATA_DIR     prints markdown tables
#include <openvdb/openvdb.h>
#include <openvdb/tools/LevelSetFilter.h>
#include <openvdb/tools/LevelSetMeasure.h>
#include <openvdb/tools/LevelSetMorph.h>
#include <openvdb/tools/LevelSetSphere.h>
#include <openvdb/tools/MeshToVolume.h>
#include <omp.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cstdio>
#include <string>

#include "bench/timing.h"
#include "core/implicit/marching_cubes.h"
#include "core/io/mesh_io.h"
#include "core/levelset/level_set.h"
#include "core/mesh/mesh_ops.h"

using namespace facet;
using facet::bench::best_seconds;

namespace {

struct Model {
  std::string name;
  Mesh mesh;
};

implicit::Grid grid_for(const Mesh& m, int n) {
  BoundingBox box = bounding_box(m);
  const double pad = 0.1 * box.diagonal().maxCoeff();
  box.min -= Vec3d::Constant(pad);
  box.max += Vec3d::Constant(pad);
  return implicit::make_grid(box, n);
}

double seconds(const std::function<void()>& f) { return best_seconds(1, f); }

}  // namespace

int main(int argc, char** argv) {
  const std::string data = argc > 1 ? argv[1] : "tests/data";
  openvdb::initialize();
  tbb::global_control one_thread(tbb::global_control::max_allowed_parallelism, 1);
  omp_set_num_threads(1);
  std::vector<Model> models;
  implicit::NodePtr csg_scene;
  models.push_back({"bunny", io::read_mesh_file(data + "/bun_zipper.ply")});
  {
    // The README's CSG scene (blended spheres minus a cylinder), meshed finely.
    using namespace implicit;
    const auto blob = blend(BlendMode::Union, 6, {sphere(Vec3d(-0.6, 0, 0), 1), sphere(Vec3d(0.8, 0, 0), 0.8)});
    const auto drill = transform(cylinder(Vec3d::Zero(), Vec3d(0, 0, 1), 0.3, 0), affine_matrix(Vec3d::Zero(), Vec3d(90, 0, 0), Vec3d::Ones()));
    const auto csg = csg_difference({blob, drill});
    csg_scene = csg;
    BoundingBox b = *csg->bounds();
    b.min -= Vec3d::Constant(0.1);
    b.max += Vec3d::Constant(0.1);
    Progress p;
    models.push_back({"csg", marching_cubes(*csg, make_grid(b, 300), 0, 1e-4, p, nullptr, false)});
  }
  std::printf("| model | grid | operation | Facet s | OpenVDB s | ratio (Facet/OpenVDB) |\n|---|---|---|---|---|---|\n");
  std::string dense_rows;
  for (const Model& m : models) {
    std::vector<openvdb::Vec3s> points;
    std::vector<openvdb::Vec3I> tris;
    for (const Vec3f& p : m.mesh.positions) points.emplace_back(p.x(), p.y(), p.z());
    const Mesh tri = triangulate(m.mesh);
    for (std::size_t f = 0; f < tri.num_faces(); ++f) {
      const auto c = tri.face(f);
      tris.emplace_back(c[0], c[1], c[2]);
    }
    for (int n : {128, 256}) {
      const implicit::Grid g = grid_for(m.mesh, n);
      const double h = g.spacing;
      const BoundingBox box = bounding_box(m.mesh);
      const Vec3d centre = 0.5 * (box.min + box.max);
      const double radius = 0.35 * box.diagonal().maxCoeff();
      auto row = [&](const char* op, double ours, double peer) {
        std::printf("| %s | %d³ | %s | %.3f | %.3f | %.2f |\n", m.name.c_str(), n, op, ours, peer, ours / peer);
        std::fflush(stdout);
      };
      // OpenVDB: voxel size h, world positions.
      const auto xform = openvdb::math::Transform::createLinearTransform(h);
      openvdb::FloatGrid::Ptr vdb;
      const double peer_source = seconds([&] { vdb = openvdb::tools::meshToLevelSet<openvdb::FloatGrid>(*xform, points, tris, 3.0f); });
      Progress p;
      levelset::LevelSet ls(g, 3);
      const double our_source = seconds([&] { ls.set_from_mesh(m.mesh, p); });
      row("signed distance from the mesh", our_source, peer_source);
      // Each operation on a level set of its own, made as a job makes it (a copy would not
      // keep the spare room set_from leaves its buffers for the band to grow into).
      auto fresh = [&] {
        levelset::LevelSet made(g, 3);
        made.set_from_mesh(m.mesh, p);
        return made;
      };
      {
        auto copy = vdb->deepCopy();
        openvdb::tools::LevelSetFilter<openvdb::FloatGrid> filter(*copy);
        const double peer = seconds([&] { filter.offset(float(-2 * h)); });
        levelset::LevelSet mine = fresh();
        const double ours = seconds([&] { mine.offset(2 * h, p); });
        row("dilate by 2 voxels", ours, peer);
      }
      {
        auto copy = vdb->deepCopy();
        openvdb::tools::LevelSetFilter<openvdb::FloatGrid> filter(*copy);
        const double peer = seconds([&] { for (int i = 0; i < 10; ++i) filter.meanCurvature(); });
        levelset::LevelSet mine = fresh();
        const double ours = seconds([&] { mine.mean_curvature_flow(10, 0, p); });
        row("mean curvature, 10 iterations", ours, peer);
      }
      {
        // Toward a sphere, until the front has moved 2 voxels where the target is far. The
        // two speeds differ in scale: Facet's is −φ_target / (3 h) clamped to [−1, 1], so a
        // time of 2h; OpenVDB's is φ_source − φ_target in model units, which at the front is
        // −φ_target, at most its target's background (3 h) in size: a time of 2h / (3h).
        auto copy = vdb->deepCopy();
        auto target = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(float(radius), openvdb::Vec3f(float(centre.x()), float(centre.y()), float(centre.z())), float(h), 3.0f);
        openvdb::tools::LevelSetMorphing<openvdb::FloatGrid> morph(*copy, *target);
        std::size_t peer_steps = 0;
        const double peer_time = 2 * h / double(target->background());
        const double peer = seconds([&] { peer_steps = morph.advect(0, float(peer_time)); });
        levelset::LevelSet mine = fresh();
        const auto sphere = implicit::sphere(centre, radius);
        levelset::LevelSet::StepReport mine_steps;
        const double ours = seconds([&] { mine_steps = mine.morph(*sphere, 2 * h, p); });
        // How far each went: the enclosed volume before and after (the sphere is larger).
        const double vdb_before = openvdb::tools::levelSetVolume(*vdb), vdb_after = openvdb::tools::levelSetVolume(*copy);
        const double our_before = ls.volume(), our_after = mine.volume();
        char what[160];
        std::fprintf(stderr, "%s %d³ morph: volume Facet %.6g → %.6g, OpenVDB %.6g → %.6g\n", m.name.c_str(), n, our_before, our_after,
                     vdb_before, vdb_after);
        std::snprintf(what, sizeof what, "morph toward a sphere, front 2 voxels on (volume %+.1f%% / %+.1f%%)",
                      100 * (our_after / our_before - 1), 100 * (vdb_after / vdb_before - 1));
        row(what, ours, peer);
        // Per step, each with its own count (Facet's band upkeep in its steps, OpenVDB's
        // tracking in its).
        char label[128];
        std::snprintf(label, sizeof label, "morph, per step (Facet %d steps, OpenVDB %zu)", mine_steps.steps, peer_steps);
        row(label, ours / std::max(1, mine_steps.steps), peer / double(std::max<std::size_t>(1, peer_steps)));
      }
    }
  }
  // Narrow band against dense, Facet alone, from the CSG scene itself (a dense grid from the
  // mesh would spend minutes on distances the comparison does not need), on the padded box
  // of the rows above and on the cube around it (n³ samples, as the "256³" reads).
  for (int n : {128, 256})
    for (bool cube : {false, true}) {
      implicit::Grid g = grid_for(models[1].mesh, n);
      if (cube) {
        const double side = g.spacing * (*std::max_element(g.samples.begin(), g.samples.end()) - 1);
        Vec3d lo = g.origin;
        for (int d = 0; d < 3; ++d) lo[d] -= 0.5 * (side - g.spacing * (g.samples[d] - 1));
        g = implicit::make_grid(BoundingBox{lo, lo + Vec3d::Constant(side)}, n);
      }
      const double h = g.spacing;
      Progress p;
      auto made = [&](int band) {
        levelset::LevelSet ls(g, band);
        ls.set_from(*csg_scene, p);
        return ls;
      };
      levelset::LevelSet a = made(3), b = made(0);
      const double narrow_offset = seconds([&] { a.offset(2 * h, p); });
      const double dense_offset = seconds([&] { b.offset(2 * h, p); });
      levelset::LevelSet c = made(3), d = made(0);
      const double narrow_mcf = seconds([&] { c.mean_curvature_flow(10, 0, p); });
      const double dense_mcf = seconds([&] { d.mean_curvature_flow(10, 0, p); });
      char line[512];
      std::snprintf(line, sizeof line, "| csg | %d×%d×%d | %.3f / %.3f (%.1f×) | %.3f / %.3f (%.1f×) | %.0f / %.0f MB |\n", g.samples[0],
                    g.samples[1], g.samples[2], dense_offset, narrow_offset, dense_offset / narrow_offset, dense_mcf, narrow_mcf,
                    dense_mcf / narrow_mcf, d.memory_bytes() / 1e6, c.memory_bytes() / 1e6);
      dense_rows += line;
    }
  std::printf("\nNarrow band (3 voxels) against dense, Facet, one thread: dense s / narrow s.\n\n");
  std::printf("| model | grid | dilate by 2 voxels | mean curvature, 10 iterations | memory, dense / narrow |\n|---|---|---|---|---|\n%s", dense_rows.c_str());
}
