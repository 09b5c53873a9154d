// Subdivision against the peers, in one run: Facet's Loop and Catmull–Clark against
// OpenSubdiv (Far::TopologyRefiner uniform refinement + PrimvarRefiner, the reference),
// OpenMesh's uniform subdividers and CGAL's Subdivision_method_3, levels 1–4, on the test
// meshes and ~100k-face tori. Every timing starts from the same arrays (positions and face
// lists) and ends with the refined positions and faces in the library's own structure; all
// single-threaded. Prints a Markdown table; each figure is the best of a few repetitions.

#include <OpenMesh/Core/Mesh/PolyMesh_ArrayKernelT.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Subdivider/Uniform/CatmullClarkT.hh>
#include <OpenMesh/Tools/Subdivider/Uniform/LoopT.hh>

#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/subdivision_method_3.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <numbers>
#include <string>

#include "bench/peer_meshes.h"
#include "bench/timing.h"
#include "core/io/mesh_io.h"
#include "core/mesh/progress.h"
#include "core/remesh/subdivide.h"
#include "tests/reference/osd_refine.h"
#include "tests/test_meshes.h"

using namespace facet;
using facet::bench::best_seconds;
using facet::bench::to_openmesh;
using facet::bench::to_surface_mesh;

namespace {

std::size_t run_osd(const Mesh& mesh, bool loop, int levels) {
  using namespace OpenSubdiv;
  std::vector<int> sizes(mesh.num_faces());
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) sizes[f] = int(mesh.face_size(f));
  Far::TopologyDescriptor desc;
  desc.numVertices = int(mesh.num_vertices());
  desc.numFaces = int(mesh.num_faces());
  desc.numVertsPerFace = sizes.data();
  desc.vertIndicesPerFace = reinterpret_cast<const int*>(mesh.corners.data());
  const auto r = reference::osd_refine<float>(desc, loop ? Sdc::SCHEME_LOOP : Sdc::SCHEME_CATMARK, levels, mesh);
  return r.refiner->GetLevel(levels).GetNumFaces();
}

std::size_t run_openmesh(const Mesh& mesh, bool loop, int levels) {
  if (loop) {
    auto om = to_openmesh<OpenMesh::TriMesh_ArrayKernelT<>>(mesh);
    OpenMesh::Subdivider::Uniform::LoopT<OpenMesh::TriMesh_ArrayKernelT<>> s;
    s.attach(om);
    s(levels);
    s.detach();
    return om.n_faces();
  }
  auto om = to_openmesh<OpenMesh::PolyMesh_ArrayKernelT<>>(mesh);
  OpenMesh::Subdivider::Uniform::CatmullClarkT<OpenMesh::PolyMesh_ArrayKernelT<>> s;
  s.attach(om);
  s(levels);
  s.detach();
  return om.n_faces();
}

std::size_t run_cgal(const Mesh& mesh, bool loop, int levels) {
  using K = CGAL::Simple_cartesian<double>;
  using SM = CGAL::Surface_mesh<K::Point_3>;
  SM sm = to_surface_mesh<SM>(mesh);
  namespace params = CGAL::parameters;
  if (loop)
    CGAL::Subdivision_method_3::Loop_subdivision(sm, params::number_of_iterations(levels));
  else
    CGAL::Subdivision_method_3::CatmullClark_subdivision(sm, params::number_of_iterations(levels));
  return sm.number_of_faces();
}

std::size_t run_facet(const Mesh& mesh, bool loop, int levels) {
  Progress p;
  SubdivideOptions o;
  o.scheme = loop ? SubdivisionScheme::Loop : SubdivisionScheme::CatmullClark;
  o.levels = levels;
  return subdivide(mesh, o, p).num_faces();
}

std::string ms(double s) {
  char b[64];
  std::snprintf(b, sizeof b, s < 0.01 ? "%.3f ms" : s < 1 ? "%.1f ms" : "%.0f ms", s * 1e3);
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string data = argc > 1 ? argv[1] : "tests/data";
  struct Case {
    std::string name;
    Mesh mesh;
    bool loop;
  };
  std::vector<Case> cases;
  cases.push_back({"spot_control_mesh.obj", io::read_mesh_file(data + "/spot_control_mesh.obj"), false});
  cases.push_back({"halftunnel.off", io::read_mesh_file(data + "/halftunnel.off"), false});
  cases.push_back({"spot_quadrangulated.obj", io::read_mesh_file(data + "/spot_quadrangulated.obj"), false});
  cases.push_back({"torus, 100k quads", testing::torus(1, 0.4, 400, 250, false), false});
  cases.push_back({"kitten.off", io::read_mesh_file(data + "/kitten.off"), true});
  cases.push_back({"fandisk.obj", io::read_mesh_file(data + "/fandisk.obj"), true});
  cases.push_back({"torus, 100k triangles", testing::torus(1, 0.4, 250, 200, true), true});

  std::printf("| subdivision | level | faces out | Facet | OpenSubdiv | OpenMesh | CGAL | Facet / OpenSubdiv |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  for (const Case& c : cases) {
    for (int levels = 1; levels <= 4; ++levels) {
      const double out_faces = double(c.mesh.num_faces()) * std::pow(4.0, levels);
      const int reps = out_faces > 4e6 ? 1 : out_faces > 2e5 ? 3 : 10;
      std::size_t faces = 0;
      const double t_facet = best_seconds(reps, [&] { faces = run_facet(c.mesh, c.loop, levels); });
      std::size_t osd_faces = 0;
      const double t_osd = best_seconds(reps, [&] { osd_faces = run_osd(c.mesh, c.loop, levels); });
      // The half-edge peers take minutes and gigabytes at the largest sizes: skipped there.
      const bool peers = out_faces <= 3e7;
      std::string om = "—", cg = "—";
      if (peers) {
        om = ms(best_seconds(reps, [&] { run_openmesh(c.mesh, c.loop, levels); }));
        cg = ms(best_seconds(reps, [&] { run_cgal(c.mesh, c.loop, levels); }));
      }
      std::printf("| %s %s | %d | %zu%s | %s | %s | %s | %s | %.2f |\n", c.loop ? "Loop" : "Catmull–Clark", c.name.c_str(),
                  levels, faces, faces == osd_faces ? "" : " (OpenSubdiv differs!)", ms(t_facet).c_str(), ms(t_osd).c_str(),
                  om.c_str(), cg.c_str(), t_facet / t_osd);
      std::fflush(stdout);
    }
  }
  return 0;
}
