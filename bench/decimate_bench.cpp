// Decimation against the peers, in one run, on the same triangle arrays: meshoptimizer's
// meshopt_simplify (libmeshoptimizer-dev), OpenMesh's Decimater with ModQuadric
// (libopenmesh-dev) and CGAL's edge_collapse with the Garland–Heckbert plane policies and
// bounded normal change (libcgal-dev). For each mesh and target (10% and 1% of the faces):
// time (the simplification only, not building the peer's mesh), and the symmetric Hausdorff
// and RMS distance to the input, sampled the same way for every output (surface_deviation,
// relative to the bounding-box diagonal). All single-threaded.
//
//   decimate_bench DATA_DIR     prints a markdown table
#include <meshoptimizer.h>

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>

#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Bounded_normal_change_placement.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Count_ratio_stop_predicate.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/GarlandHeckbert_policies.h>
#include <CGAL/Surface_mesh_simplification/edge_collapse.h>

#include <chrono>
#include <cstdio>
#include <functional>
#include <string>

#include "bench/peer_meshes.h"
#include "bench/timing.h"
#include "core/analysis/distance.h"
#include "core/io/mesh_io.h"
#include "core/mesh/mesh_ops.h"
#include "core/remesh/decimate.h"
#include "core/remesh/subdivide.h"

using namespace facet;
using facet::bench::best_seconds;
using facet::bench::to_openmesh;
using facet::bench::to_surface_mesh;

namespace {

struct Run {
  Mesh mesh;
  double seconds = 0;
};

Run run_facet(const Mesh& in, double ratio, int reps) {
  Progress progress;
  DecimateOptions o;
  o.target_ratio = ratio;
  Run r;
  r.seconds = best_seconds(reps, [&] { r.mesh = decimate(in, o, progress).mesh; });
  return r;
}

Run run_meshopt(const Mesh& in, double ratio, int reps) {
  std::vector<unsigned> out(in.corners.size());
  std::size_t n = 0;
  const std::size_t target_index = static_cast<std::size_t>(std::llround(ratio * double(in.num_faces()))) * 3;
  Run r;
  r.seconds = best_seconds(reps, [&] {
    n = meshopt_simplify(out.data(), in.corners.data(), in.corners.size(), in.positions[0].data(), in.num_vertices(),
                         sizeof(Vec3f), target_index, 1.0f, 0, nullptr);
  });
  r.mesh.positions = in.positions;
  for (std::size_t i = 0; i + 2 < n; i += 3) r.mesh.add_face({out[i], out[i + 1], out[i + 2]});
  return r;
}

using OM = OpenMesh::TriMesh_ArrayKernelT<>;

Run run_openmesh(const Mesh& in, double ratio, int reps) {
  const std::size_t target = static_cast<std::size_t>(std::llround(ratio * double(in.num_faces())));
  Run r;
  OM result;
  r.seconds = 1e30;
  for (int i = 0; i < reps; ++i) {
    OM om = to_openmesh<OM>(in);
    const auto t0 = std::chrono::steady_clock::now();
    {
      OpenMesh::Decimater::DecimaterT<OM> dec(om);
      OpenMesh::Decimater::ModQuadricT<OM>::Handle quadric;
      dec.add(quadric);
      dec.module(quadric).unset_max_err();
      dec.initialize();
      dec.decimate_to_faces(0, target);
      om.garbage_collection();
    }
    r.seconds = std::min(r.seconds, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    result = std::move(om);
  }
  for (const auto& v : result.vertices()) {
    const auto p = result.point(v);
    r.mesh.positions.emplace_back(p[0], p[1], p[2]);
  }
  for (const auto& f : result.faces()) {
    std::vector<Index> c;
    for (const auto& v : result.fv_range(f)) c.push_back(Index(v.idx()));
    r.mesh.add_face(c);
  }
  return r;
}

using K = CGAL::Simple_cartesian<double>;
using SM = CGAL::Surface_mesh<K::Point_3>;

Run run_cgal(const Mesh& in, double ratio, int reps) {
  namespace SMS = CGAL::Surface_mesh_simplification;
  using GH = SMS::GarlandHeckbert_plane_policies<SM, K>;
  Run r;
  SM result;
  r.seconds = 1e30;
  for (int i = 0; i < reps; ++i) {
    SM sm = to_surface_mesh<SM>(in);
    const auto t0 = std::chrono::steady_clock::now();
    {
      // (The stop predicate counts edges: their ratio is the faces' on a closed mesh.)
      SMS::Count_ratio_stop_predicate<SM> stop(ratio);
      GH gh(sm);
      SMS::Bounded_normal_change_placement<GH::Get_placement> placement(gh.get_placement());
      SMS::edge_collapse(sm, stop, CGAL::parameters::get_cost(gh.get_cost()).get_placement(placement));
      sm.collect_garbage();
    }
    r.seconds = std::min(r.seconds, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    result = std::move(sm);
  }
  for (const auto v : result.vertices()) {
    const auto& p = result.point(v);
    r.mesh.positions.emplace_back(float(p.x()), float(p.y()), float(p.z()));
  }
  for (const auto f : result.faces()) {
    std::vector<Index> c;
    for (const auto v : CGAL::vertices_around_face(result.halfedge(f), result)) c.push_back(Index(v.idx()));
    r.mesh.add_face(c);
  }
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string data = argc > 1 ? argv[1] : "tests/data";
  struct Input {
    std::string name;
    Mesh mesh;
    int reps;       // Facet and meshoptimizer: the best of these
    int peer_reps;  // OpenMesh and CGAL (15 s and more a run on the big mesh)
  };
  std::vector<Input> inputs;
  for (const char* name : {"stanford-bunny.obj", "fandisk.obj", "spot_triangulated.obj", "camelhead.off"}) {
    Mesh m = triangulate(io::read_mesh_file(data + "/" + name));
    m.texcoords.clear();  // geometry only, as every peer here sees it
    m.normals.clear();
    inputs.push_back({name, std::move(m), 20, 3});  // (a few ms a run: three were at the mercy of one slow moment)
  }
  {
    // A scan of over a million triangles: the bunny, Loop-subdivided twice.
    Progress progress;
    SubdivideOptions o;
    o.scheme = SubdivisionScheme::Loop;
    o.levels = 2;
    Mesh big = subdivide(inputs[0].mesh, o, progress);
    big.normals.clear();
    inputs.push_back({"stanford-bunny.obj, Loop ×2", std::move(big), 3, 1});
  }
  std::printf("| mesh | faces in | target | Facet s (M tri/s) | meshoptimizer s | OpenMesh s | CGAL s | Facet / meshoptimizer time | "
              "Hausdorff ×10⁻³: Facet / meshopt / OpenMesh / CGAL | RMS ×10⁻⁴: Facet / meshopt / OpenMesh / CGAL | faces out: Facet / meshopt / OpenMesh / CGAL |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const Input& in : inputs) {
    const double diag = surface_bounding_box(in.mesh).diagonal().norm();  // (as the decimate job reports it)
    for (double ratio : {0.1, 0.01}) {
      const Run runs[4] = {run_facet(in.mesh, ratio, in.reps), run_meshopt(in.mesh, ratio, in.reps), run_openmesh(in.mesh, ratio, in.peer_reps),
                           run_cgal(in.mesh, ratio, in.peer_reps)};
      SurfaceDeviation dev[4];
      for (int i = 0; i < 4; ++i) dev[i] = surface_deviation(in.mesh, runs[i].mesh);
      std::printf("| %s | %zu | %g%% | %.3f (%.2f) | %.3f | %.3f | %.3f | %.2f | %.2f / %.2f / %.2f / %.2f | %.2f / %.2f / %.2f / %.2f | %zu / %zu / %zu / %zu |\n",
                  in.name.c_str(), in.mesh.num_faces(), ratio * 100, runs[0].seconds, in.mesh.num_faces() / 1e6 / runs[0].seconds,
                  runs[1].seconds, runs[2].seconds, runs[3].seconds, runs[0].seconds / runs[1].seconds,
                  1e3 * dev[0].hausdorff / diag, 1e3 * dev[1].hausdorff / diag, 1e3 * dev[2].hausdorff / diag, 1e3 * dev[3].hausdorff / diag,
                  1e4 * dev[0].rms / diag, 1e4 * dev[1].rms / diag, 1e4 * dev[2].rms / diag, 1e4 * dev[3].rms / diag,
                  runs[0].mesh.num_faces(), runs[1].mesh.num_faces(), runs[2].mesh.num_faces(), runs[3].mesh.num_faces());
      std::fflush(stdout);
    }
  }
  return 0;
}
