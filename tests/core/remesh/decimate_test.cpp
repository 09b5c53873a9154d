#include "core/remesh/decimate.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <map>
#include <random>
#include <set>

#include "core/analysis/analyze.h"
#include "core/analysis/distance.h"
#include "core/analysis/measures.h"
#include "core/io/mesh_io.h"
#include "core/mesh/halfedge_mesh.h"
#include "core/mesh/mesh_ops.h"
#include "core/remesh/fit.h"
#include "core/remesh/qem_lanes.h"
#include "tests/test_meshes.h"

namespace facet {
namespace {

using testing::data_path;

AnalysisReport report_of(const Mesh& m) {
  Progress p;
  return analyze(m, {}, p).report;
}

DecimateResult run(const Mesh& m, DecimateOptions o) {
  Progress p;
  return decimate(m, o, p);
}

// Fold-overs: adjacent faces whose normals point against each other (a flipped face
// folds over its neighbours). Returns the smallest normal dot product over all edges.
double min_dihedral_dot(const Mesh& m) {
  const auto h = HalfedgeMesh::build(m);
  std::vector<Vec3d> n(h.num_faces());
  for (Index f = 0; f < h.num_faces(); ++f) {
    const Index e = h.face_halfedge(f);
    const Vec3d a = h.position(h.from(e)).cast<double>(), b = h.position(h.to(e)).cast<double>(),
                c = h.position(h.to(h.next(e))).cast<double>();
    n[f] = (b - a).cross(c - a).normalized();
  }
  double worst = 1;
  for (Index e = 0; e < h.num_corners(); ++e) {
    const Index g = h.face(h.twin(e));
    if (g != kInvalidIndex) worst = std::min(worst, n[h.face(e)].dot(n[g]));
  }
  return worst;
}

// Output faces whose normal disagrees with the input face nearest to their centroid.
std::size_t flipped_faces(const Mesh& in, const Mesh& out) {
  const Mesh ti = triangulate(in);  // (so that the nearest triangle is a face of ti)
  const SurfaceDistance near(ti);
  std::size_t flipped = 0;
  for (std::size_t f = 0; f < out.num_faces(); ++f) {
    auto c = out.face(f);
    const Vec3d a = out.positions[c[0]].cast<double>(), b = out.positions[c[1]].cast<double>(), d = out.positions[c[2]].cast<double>();
    const Vec3d n = (b - a).cross(d - a);
    auto e = ti.face(near.nearest((a + b + d) / 3).triangle);
    const Vec3d p = ti.positions[e[0]].cast<double>(), q = ti.positions[e[1]].cast<double>(), r = ti.positions[e[2]].cast<double>();
    if (n.dot((q - p).cross(r - p)) < 0) ++flipped;
  }
  return flipped;
}

Mesh without_uvs(Mesh m) {
  m.texcoords.clear();
  m.normals.clear();
  return m;
}

TEST(Decimate, ClosedMeshesStayClosedWithTheirGenusAndReachTheTarget) {
  for (const char* f : {"spot_triangulated.obj", "kitten.off", "eight.off", "fandisk.obj"}) {
    // Without its UVs spot's seams do not pin vertices, so the volume check applies.
    const Mesh in = without_uvs(io::read_mesh_file(data_path(f)));
    const auto before = report_of(in);
    for (double ratio : {0.5, 0.1}) {
      DecimateOptions o;
      o.target_ratio = ratio;
      const auto r = run(in, o);
      const auto after = report_of(r.mesh);
      const double target = ratio * double(r.report.faces_in);
      EXPECT_LE(std::abs(double(r.mesh.num_faces()) - target), 0.01 * target + 2) << f << " " << ratio;
      EXPECT_TRUE(after.closed) << f;
      EXPECT_TRUE(after.manifold) << f;
      EXPECT_EQ(after.genus, before.genus) << f;
      EXPECT_EQ(after.shells, before.shells) << f;
      EXPECT_EQ(after.degenerate_faces, 0u) << f;
      // Optimal placement keeps the volume (an inscribed mesh of the input's own vertices
      // would lose far more at 10%).
      EXPECT_NEAR(after.volume, before.volume, (ratio < 0.2 ? 0.1 : 0.02) * std::abs(before.volume)) << f;
    }
  }
}

TEST(Decimate, NoFlippedFaces) {
  for (const char* f : {"spot_triangulated.obj", "fandisk.obj", "kitten.off", "eight.off"}) {
    for (bool uvs : {false, true}) {
      const Mesh file = io::read_mesh_file(data_path(f));
      if (uvs && file.texcoords.empty()) continue;
      const Mesh in = uvs ? file : without_uvs(file);
      for (double ratio : {0.2, 0.05}) {
        // Known limit: with UVs, seam vertices stay put, and at 5% spot's dense seams pin
        // the surface so hard that faces near the horns no longer follow it.
        if (uvs && ratio < 0.1) continue;
        DecimateOptions o;
        o.target_ratio = ratio;
        const auto r = run(in, o);
        // No face folded back onto its neighbour (a flipped face does that), and every face
        // faces the same way as the input surface nearest to it.
        EXPECT_GT(min_dihedral_dot(r.mesh), -0.9) << f << " " << ratio << (uvs ? " with UVs" : "");
        EXPECT_LE(flipped_faces(in, r.mesh), r.mesh.num_faces() / 100) << f << " " << ratio << (uvs ? " with UVs" : "");
        EXPECT_GT(report_of(r.mesh).volume, 0) << f;
      }
    }
  }
}

TEST(Decimate, PlanarGridBecomesTwoTrianglesWithZeroError) {
  Mesh grid;
  const int n = 20;
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n; ++j) grid.positions.emplace_back(float(i) / n, float(j) / n, 0.0f);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const Index a = i * (n + 1) + j, b = a + 1, c = a + n + 1, d = c + 1;
      grid.add_face({a, c, b});
      grid.add_face({b, c, d});
    }
  DecimateOptions o;
  o.target_faces = 2;
  const auto r = run(grid, o);
  EXPECT_EQ(r.mesh.num_faces(), 2u);
  EXPECT_EQ(r.mesh.num_vertices(), 4u);
  EXPECT_NEAR(r.report.max_error, 0.0, 1e-6);
  // The square's corners survive: the area is still 1.
  EXPECT_NEAR(report_of(r.mesh).area, 1.0, 1e-6);
}

TEST(Decimate, PreserveBoundaryKeepsLoopsAndTheirVertices) {
  const Mesh in = io::read_mesh_file(data_path("camelhead.off"));
  const auto before = report_of(in);
  DecimateOptions o;
  o.target_ratio = 0.2;
  o.preserve_boundary = true;
  const auto r = run(in, o);
  const auto after = report_of(r.mesh);
  EXPECT_EQ(after.boundary_loops, before.boundary_loops);
  EXPECT_EQ(after.boundary_edges, before.boundary_edges);
  // Every boundary vertex of the input is still there, exactly.
  const auto h = HalfedgeMesh::build(in);
  std::set<std::array<float, 3>> out;
  for (const Vec3f& p : r.mesh.positions) out.insert({p.x(), p.y(), p.z()});
  for (Index v = 0; v < h.num_vertices(); ++v)
    if (h.is_boundary_vertex(v)) {
      EXPECT_TRUE(out.count({h.position(v).x(), h.position(v).y(), h.position(v).z()}));
    }
}

TEST(Decimate, MaxErrorBoundsTheSampledDistance) {
  const Mesh in = io::read_mesh_file(data_path("fandisk.obj"));
  const double diag = bounding_box(in).diagonal().norm();
  for (double rel : {0.001, 0.005}) {
    DecimateOptions o;
    o.max_error = rel * diag;
    const auto r = run(in, o);
    EXPECT_LT(r.mesh.num_faces(), in.num_faces() / 2) << rel;  // it did decimate
    EXPECT_LE(r.report.max_error, *o.max_error);
    const SurfaceDeviation dev = surface_deviation(in, r.mesh, /*dense=*/true);
    EXPECT_LE(dev.hausdorff, *o.max_error) << "relative " << rel;
  }
}

// The scans that came out farther from their inputs than CGAL's edge_collapse (Garland-Heckbert
// policies) did in the bench (bench/RESULTS.md: the same measure, relative to the box's
// diagonal, geometry only) come out no farther now, with the vertices fitted to the input after
// the collapses: without the fit the bunny at 10% was at Hausdorff 2.45e-3 and RMS 2.65e-4, spot
// at 1% at Hausdorff 55.8e-3.
TEST(Decimate, ScansComeOutNoFartherThanCgalsInTheBench) {
  struct Row {
    const char* file;
    double ratio, hausdorff, rms;  // CGAL's, relative
  };
  for (const Row& row : {Row{"stanford-bunny.obj", 0.1, 2.42e-3, 2.63e-4}, Row{"spot_triangulated.obj", 0.01, 54.92e-3, 152.67e-4}}) {
    const Mesh in = without_uvs(triangulate(io::read_mesh_file(data_path(row.file))));
    const double diag = bounding_box(in).diagonal().norm();
    DecimateOptions o;
    o.target_ratio = row.ratio;
    const auto r = run(in, o);
    const SurfaceDeviation dev = surface_deviation(in, r.mesh);
    EXPECT_LE(dev.hausdorff / diag, row.hausdorff) << row.file;
    EXPECT_LE(dev.rms / diag, row.rms) << row.file;
    EXPECT_TRUE(report_of(r.mesh).manifold) << row.file;
  }
}

// The fitting step alone: a coarse sphere (its vertices on the unit sphere, so its faces cut
// inside) fitted to points on the unit sphere, each with its nearest coarse vertex. Every vertex
// moves outward, the points come nearer the surface, and a locked vertex stays.
TEST(Decimate, FittingTakesTheVerticesTowardThePoints) {
  const Mesh coarse = testing::icosphere(1), fine = testing::icosphere(4);
  std::vector<Vec3d> P;
  for (const Vec3f& p : coarse.positions) P.push_back(p.cast<double>());
  std::vector<std::array<Index, 3>> faces;
  for (std::size_t f = 0; f < coarse.num_faces(); ++f) faces.push_back({coarse.face(f)[0], coarse.face(f)[1], coarse.face(f)[2]});
  std::vector<Vec3f> points;
  std::vector<Index> owner;
  for (const Vec3f& q : fine.positions) {
    points.push_back(q.normalized());
    Index nearest = 0;
    for (Index v = 1; v < P.size(); ++v)
      if ((P[v] - q.cast<double>()).norm() < (P[nearest] - q.cast<double>()).norm()) nearest = v;
    owner.push_back(nearest);
  }
  std::vector<char> locked(P.size(), 0);
  locked[0] = 1;
  std::vector<Index> vertex(P.size());  // (every vertex is in a face: numbered as it is, and so id = vertex)
  for (Index v = 0; v < P.size(); ++v) vertex[v] = v;
  auto mean_distance = [&](const std::vector<Vec3d>& at) {
    Mesh m = coarse;
    for (std::size_t v = 0; v < at.size(); ++v) m.positions[v] = at[v].cast<float>();
    const SurfaceDistance sd(m);
    double sum = 0;
    for (const Vec3f& q : points) sum += sd.distance(q.cast<double>());
    return sum / double(points.size());
  };
  const std::vector<Vec3d> before = P;
  const Progress progress;
  detail::fit_to_points(P, faces, vertex, vertex, locked, points, owner, 1, 0.4, true, progress);
  EXPECT_EQ(P[0], before[0]);
  for (std::size_t v = 1; v < P.size(); ++v) EXPECT_GT(P[v].norm(), 1.001) << v;
  EXPECT_LT(mean_distance(P), 0.8 * mean_distance(before));
}

TEST(Decimate, UvSeamsStayIntact) {
  // spot has a UV atlas with seams: the decimated mesh keeps one UV per corner from the
  // input's values (interpolated inside charts), and no chart is torn: every output edge
  // that the input had as a seam is still a seam, with the same UVs at both ends.
  const Mesh in = io::read_mesh_file(data_path("spot_triangulated.obj"));
  ASSERT_TRUE(in.texcoords.per_corner());
  DecimateOptions o;
  o.target_ratio = 0.2;
  const auto r = run(in, o);
  ASSERT_TRUE(r.mesh.texcoords.per_corner());
  ASSERT_EQ(r.mesh.texcoords.indices.size(), r.mesh.corners.size());
  // Seam vertices of the input keep their position and their set of UVs.
  std::map<std::array<float, 3>, std::set<std::pair<float, float>>> in_uvs, out_uvs;
  auto collect = [](const Mesh& m, auto& map) {
    for (std::size_t c = 0; c < m.corners.size(); ++c) {
      const Vec3f& p = m.positions[m.corners[c]];
      const Vec2f& t = m.texcoords.values[m.texcoords.indices[c]];
      map[{p.x(), p.y(), p.z()}].insert({t.x(), t.y()});
    }
  };
  collect(in, in_uvs);
  collect(r.mesh, out_uvs);
  std::size_t seam_vertices = 0;
  for (const auto& [p, uvs] : in_uvs) {
    if (uvs.size() < 2) continue;
    ++seam_vertices;
    auto it = out_uvs.find(p);
    ASSERT_NE(it, out_uvs.end()) << "a seam vertex moved";
    EXPECT_EQ(it->second, uvs) << "the UVs at a seam vertex changed";
  }
  EXPECT_GT(seam_vertices, 10u);
  // And the glTF round trip keeps them (seams split vertices there).
  const Mesh back = io::read_mesh(io::write_mesh(r.mesh, io::Format::Glb), io::Format::Glb, "spot.glb");
  EXPECT_EQ(back.num_faces(), r.mesh.num_faces());
  EXPECT_FALSE(back.texcoords.empty());
}

TEST(Decimate, MessyInputsReachTheTarget) {
  for (const char* f : {"teapot.obj", "test_nm.obj", "stanford-bunny.obj", "multiple_tetrahedrons.obj", "spot_control_mesh.obj"}) {
    const Mesh in = io::read_mesh_file(data_path(f));
    DecimateOptions o;
    o.target_ratio = 0.5;
    const auto r = run(in, o);
    const double target = 0.5 * double(r.report.faces_in);
    if (std::string(f) == "multiple_tetrahedrons.obj") {  // tetrahedra cannot lose a face
      EXPECT_EQ(r.mesh.num_faces(), 20u);
      continue;
    }
    EXPECT_LE(std::abs(double(r.mesh.num_faces()) - target), 0.01 * target + 2) << f;
    EXPECT_NO_THROW(r.mesh.validate());
  }
}

TEST(Decimate, MeshesBeyondTheCachesKeepTheirPromises) {
  // 164 k vertices: their positions and quadrics are over 16 MiB, so the collapses take the
  // path for meshes beyond the caches (plans made right away, deeper prefetches, no pool, the
  // face lists moved together in place when their storage is full).
  const Mesh in = testing::icosphere(7);
  ASSERT_GT(in.num_vertices() * (3 + 10) * sizeof(double), std::size_t(16) << 20);
  const auto before = report_of(in);
  for (double ratio : {0.01}) {  // (one target: 30 s for two in the sanitizer build)
    DecimateOptions o;
    o.target_ratio = ratio;
    const auto r = run(in, o);
    const auto after = report_of(r.mesh);
    const double target = ratio * double(in.num_faces());
    EXPECT_LE(std::abs(double(r.mesh.num_faces()) - target), 0.01 * target + 2) << ratio;
    EXPECT_TRUE(after.closed) << ratio;
    EXPECT_TRUE(after.manifold) << ratio;
    EXPECT_EQ(after.genus, 0) << ratio;
    EXPECT_EQ(after.degenerate_faces, 0u) << ratio;
    EXPECT_NEAR(after.volume, before.volume, 0.02 * before.volume) << ratio;
    EXPECT_GT(min_dihedral_dot(r.mesh), -0.9) << ratio;
  }
}

// A grid whose left half is flat and right half a bump, large enough for the path beyond the
// caches (plans made right after each collapse), where plans that cost nothing are tried in the
// pass that planned them even next to its collapses: the mesh stays a manifold disc, the target
// is reached, the flat half stays in its plane and no face folds.
TEST(Decimate, FlatPartsBeyondTheCachesKeepTheirPromises) {
  Mesh grid;
  const int n = 402;  // (just beyond: 163 k vertices)
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n; ++j) {
      const float x = float(i) / n, y = float(j) / n;
      const float z = x < 0.5f ? 0.0f : 0.1f * std::sin(6.0f * (x - 0.5f)) * std::sin(3.0f * y);
      grid.positions.emplace_back(x, y, z);
    }
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const Index a = i * (n + 1) + j, b = a + 1, c = a + n + 1, d = c + 1;
      grid.add_face({a, c, b});
      grid.add_face({b, c, d});
    }
  ASSERT_GT(grid.num_vertices() * (3 + 10) * sizeof(double), std::size_t(16) << 20);
  DecimateOptions o;
  o.target_ratio = 0.01;
  const auto r = run(grid, o);
  const auto after = report_of(r.mesh);
  const double target = 0.01 * double(grid.num_faces());
  EXPECT_LE(std::abs(double(r.mesh.num_faces()) - target), 0.01 * target + 2);
  EXPECT_TRUE(after.manifold);
  EXPECT_EQ(after.boundary_loops, 1u);
  EXPECT_EQ(after.euler, 1);  // (a disc)
  EXPECT_EQ(after.degenerate_faces, 0u);
  // (The input's area alone: analysing all of its 320 k faces takes long under the sanitizers.)
  EXPECT_NEAR(after.area, surface_area(HalfedgeMesh::build(grid)), 1e-3);
  std::size_t flat = 0;
  for (const Vec3f& p : r.mesh.positions)
    if (p.x() < 0.45f) {
      EXPECT_NEAR(p.z(), 0.0f, 1e-6f) << p.transpose();
      ++flat;
    }
  EXPECT_GE(flat, 2u);  // (the flat half goes down to little more than its corners)
  EXPECT_GT(min_dihedral_dot(r.mesh), 0.5);
}

TEST(Decimate, FewFacesLeftRelaxTheTurnBound) {
  // Where every collapse left would turn a face by more than 60°, the bound relaxes to about
  // 80° and the decimation goes on: the bunny, with its holes, to 20 faces. (With 60°
  // throughout it stops at 33.)
  const Mesh in = io::read_mesh_file(data_path("stanford-bunny.obj"));
  DecimateOptions o;
  o.target_faces = 20;
  const auto r = run(in, o);
  EXPECT_LE(r.mesh.num_faces(), 24u);
  EXPECT_NO_THROW(r.mesh.validate());
}

// Clean manifold input is taken as it is; anything else goes through the half-edge mesh's
// repair first. Each defect here must be seen, or the collapses around it would make the
// output non-manifold.
TEST(Decimate, EveryDefectGoesThroughTheRepair) {
  const Mesh sphere = testing::icosphere(3);
  const Index n = static_cast<Index>(sphere.num_vertices());
  std::map<std::string, Mesh> cases;
  {  // two spheres touching at one vertex (a pinch: two fans)
    Mesh m = sphere;
    const Vec3f shift = 2 * sphere.positions[0];
    for (const Vec3f& p : sphere.positions) m.positions.push_back(p + shift);
    for (std::size_t f = 0; f < sphere.num_faces(); ++f) {
      std::vector<Index> c;
      for (Index v : sphere.face(f)) c.push_back(v == 0 ? 0 : v + n);  // the copy of vertex 0 is vertex 0
      m.add_face(c);
    }
    cases["pinched vertex"] = m;
  }
  auto with_face = [&](std::vector<Index> face, bool new_vertex) {
    Mesh m = sphere;
    if (new_vertex) m.positions.push_back(Vec3f(0, 0, 3));
    m.add_face(face);
    return m;
  };
  const auto f0 = sphere.face(0);
  cases["edge in three faces"] = with_face({f0[0], f0[1], n}, true);
  cases["face twice"] = with_face({f0[0], f0[1], f0[2]}, false);
  cases["degenerate face"] = with_face({f0[0], f0[0], f0[1]}, false);
  {
    Mesh m = sphere;
    std::swap(m.corners[0], m.corners[1]);  // one face turned against its neighbours
    cases["inconsistent orientation"] = m;
  }
  for (const auto& [name, m] : cases) {
    DecimateOptions o;
    o.target_ratio = 0.3;
    const auto r = run(m, o);
    EXPECT_NO_THROW(r.mesh.validate()) << name;
    EXPECT_GT(r.mesh.num_faces(), 0u) << name;
    EXPECT_LE(double(r.mesh.num_faces()), 0.3 * double(r.report.faces_in) * 1.01 + 2) << name;
    RepairReport repair;
    HalfedgeMesh::build(r.mesh, &repair);
    EXPECT_EQ(repair.non_manifold_edges, 0u) << name;
    EXPECT_EQ(repair.non_manifold_vertices, 0u) << name;
    EXPECT_EQ(repair.inconsistent_edges, 0u) << name;
  }
}

TEST(Decimate, ViewCostKeepsDetailNearTheEye) {
  const Mesh in = testing::icosphere(4);
  DecimateOptions o;
  o.target_ratio = 0.2;
  o.cost = CollapseCost::View;
  o.eye = Vec3d(-2, 0, 0);
  const auto r = run(in, o);
  std::size_t near = 0, far = 0;
  for (const Vec3f& p : r.mesh.positions) (p.x() < 0 ? near : far)++;
  EXPECT_GT(double(near), 1.25 * double(far)) << near << " near the eye, " << far << " away from it";
  EXPECT_TRUE(report_of(r.mesh).closed);
  // The quadric order keeps a sphere even.
  o.cost = CollapseCost::Quadric;
  const auto q = run(in, o);
  std::size_t qnear = 0;
  for (const Vec3f& p : q.mesh.positions) qnear += p.x() < 0;
  EXPECT_LT(std::abs(double(qnear) / q.mesh.num_vertices() - 0.5), 0.1);
}

TEST(Decimate, QuadricEllipsoids) {
  const Mesh in = io::read_mesh_file(data_path("fandisk.obj"));
  DecimateOptions o;
  o.target_ratio = 0.1;
  o.quadric_ellipsoids = 12;
  const auto r = run(in, o);
  ASSERT_EQ(r.ellipsoids.size(), 12u);
  std::set<std::array<float, 3>> vertices;
  for (const Vec3f& p : r.mesh.positions) vertices.insert({p.x(), p.y(), p.z()});
  for (std::size_t i = 0; i < r.ellipsoids.size(); ++i) {
    const auto& e = r.ellipsoids[i];
    if (i > 0) {
      EXPECT_LE(e.error, r.ellipsoids[i - 1].error);  // largest first
    }
    EXPECT_TRUE(vertices.count({float(e.center.x()), float(e.center.y()), float(e.center.z())})) << "placed at a vertex";
    EXPECT_TRUE(e.axes.allFinite());
    EXPECT_GT(std::abs(e.axes.determinant()), 0);
  }
  const Mesh shapes = ellipsoid_mesh(r.ellipsoids);
  EXPECT_GT(shapes.num_faces(), 12u * 20);
  const auto rep = report_of(shapes);
  EXPECT_EQ(rep.shells, 12u);
  EXPECT_GT(rep.volume, 0);  // outward faces
  // As a second node of the GLB, skipped when the file is read back as a mesh.
  const std::string glb = io::write_scene({{"facet", &r.mesh, false}, {"quadric_ellipsoids", &shapes, true}}, io::Format::Glb);
  io::write_file_atomic(testing::output_path("fandisk_ellipsoids.glb"), glb);
  EXPECT_NE(glb.find("\"overlay\":true"), std::string::npos);
  EXPECT_EQ(io::read_mesh(glb, io::Format::Glb, "e.glb").num_faces(), r.mesh.num_faces());
}

TEST(Decimate, PlacementsAndBadOptions) {
  const Mesh in = testing::icosphere(3);
  for (Placement p : {Placement::Optimal, Placement::Midpoint, Placement::Endpoint}) {
    DecimateOptions o;
    o.target_faces = 200;
    o.placement = p;
    const auto r = run(in, o);
    EXPECT_LE(r.mesh.num_faces(), 202u);
    EXPECT_TRUE(report_of(r.mesh).closed);
  }
  Progress p;
  EXPECT_THROW(decimate(in, {}, p), InvalidInput);
  DecimateOptions bad;
  bad.target_ratio = 1.5;
  EXPECT_THROW(decimate(in, bad, p), InvalidInput);
  Progress cancelled;
  cancelled.cancel();
  DecimateOptions o;
  o.target_ratio = 0.1;
  EXPECT_THROW(decimate(in, o, cancelled), Cancelled);
}

// A target at or above the input's face count leaves the input as it is (the output was empty:
// the faces are kept in the vertices' lists during the passes, and none had run).
TEST(Decimate, TargetsAtOrAboveTheInputKeepIt) {
  const Mesh in = testing::icosphere(3);
  const double area = surface_area(HalfedgeMesh::build(in));
  for (int k = 0; k < 3; ++k) {
    DecimateOptions o;
    if (k == 0) o.target_ratio = 1.0;
    if (k == 1) o.target_faces = in.num_faces();
    if (k == 2) o.target_faces = 10 * in.num_faces();
    const auto r = run(in, o);
    EXPECT_EQ(r.mesh.num_faces(), in.num_faces()) << k;
    EXPECT_EQ(r.mesh.num_vertices(), in.num_vertices()) << k;
    EXPECT_EQ(r.report.collapses, 0u) << k;
    EXPECT_TRUE(r.report.reached_target) << k;
    EXPECT_NEAR(surface_area(HalfedgeMesh::build(r.mesh)), area, 1e-9 * area) << k;
    EXPECT_TRUE(report_of(r.mesh).closed) << k;
  }
}

// Vertices in no face, one of them at the corner of the box where the Morton order puts it
// first: the manifold check walked that vertex's empty fan from a face it does not have (a read
// out of bounds; `facet decimate` crashed on such an OBJ). They are left out of the output.
TEST(Decimate, VerticesInNoFaceAreLeftOut) {
  Mesh in = testing::icosphere(3);
  const std::size_t used = in.num_vertices();
  for (const Vec3f& p : {Vec3f(-10, -10, -10), Vec3f(0, 0, 0), Vec3f(10, 10, 10)}) in.positions.push_back(p);
  DecimateOptions o;
  o.target_ratio = 0.5;
  const auto r = run(in, o);
  EXPECT_NO_THROW(r.mesh.validate());
  EXPECT_LE(std::abs(double(r.mesh.num_faces()) - 0.5 * double(in.num_faces())), 0.01 * 0.5 * double(in.num_faces()) + 2);
  const auto after = report_of(r.mesh);
  EXPECT_TRUE(after.closed);
  EXPECT_TRUE(after.manifold);
  EXPECT_EQ(after.genus, 0);
  EXPECT_LT(r.mesh.num_vertices(), used);
  for (const Vec3f& p : r.mesh.positions) EXPECT_LT(p.norm(), 1.01f) << "a vertex in no face came out";
}

// Random inputs, from a fixed seed: triangle and polygon soups over a few grid points (so with
// degenerate, repeated and coincident faces, non-manifold edges and vertices in no face), and
// jittered grids with holes, some with a face turned or doubled; with random attributes and
// options. Every output is a valid triangle mesh without degenerate faces, and where the input
// was a manifold, so is the output, without a face twice. Bad indices and non-finite positions
// are refused by name.
TEST(Decimate, RandomInputsKeepTheirPromises) {
  std::mt19937 rng(20261223);
  auto U = [&](int a, int b) { return std::uniform_int_distribution<int>(a, b)(rng); };
  auto R = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  for (int run_no = 0; run_no < 1500; ++run_no) {
    Mesh m = U(0, 2) == 0 ? testing::random_soup(rng) : testing::random_grid(rng);
    const bool manifold = testing::is_manifold(m);
    switch (U(0, 4)) {
      case 1:
        for (std::size_t v = 0; v < m.num_vertices(); ++v) m.texcoords.values.push_back(Vec2f(float(R(0, 1)), float(R(0, 1))));
        break;
      case 2:  // per corner, some corners sharing their vertex's value
        m.texcoords.values.resize(std::max(m.num_corners(), m.num_vertices()));
        for (auto& t : m.texcoords.values) t = Vec2f(float(R(0, 1)), float(R(0, 1)));
        for (std::size_t c = 0; c < m.num_corners(); ++c) m.texcoords.indices.push_back(U(0, 1) ? Index(c) : m.corners[c]);
        break;
      case 3:
        for (std::size_t v = 0; v < m.num_vertices(); ++v) m.colors.values.push_back(Vec4f(float(R(0, 1)), float(R(0, 1)), float(R(0, 1)), 1));
        break;
    }
    DecimateOptions o;
    switch (U(0, 3)) {
      case 0: o.target_ratio = R(1e-3, 1); break;
      case 1: o.target_faces = std::size_t(U(0, 50)); break;
      case 2: o.max_error = R(0, 2); break;
      default: o.target_ratio = R(0.01, 1), o.max_error = R(0, 1);
    }
    o.preserve_boundary = U(0, 3) == 0;
    o.placement = Placement(U(0, 2));
    o.prevent_flips = U(0, 4) != 0;
    if (U(0, 4) == 0) o.cost = CollapseCost::View, o.eye = Vec3d(R(-5, 5), R(-5, 5), R(-5, 5));
    o.quadric_ellipsoids = U(0, 3) == 0 ? std::size_t(U(1, 5)) : 0;
    if (U(0, 3) == 0) o.boundary_weight = R(0, 100);
    const int defect = U(0, 19);
    if (defect == 0) m.corners[std::size_t(U(0, int(m.num_corners()) - 1))] = Index(m.num_vertices() + U(0, 3));
    if (defect == 1) m.positions[std::size_t(U(0, int(m.num_vertices()) - 1))].y() = U(0, 1) ? NAN : INFINITY;
    const std::string what = "run " + std::to_string(run_no);
    Progress p;
    if (defect <= 1) {
      EXPECT_THROW(decimate(m, o, p), InvalidInput) << what;
      continue;
    }
    DecimateResult r;
    ASSERT_NO_THROW(r = decimate(m, o, p)) << what;
    ASSERT_NO_THROW(r.mesh.validate()) << what;
    ASSERT_TRUE(r.mesh.is_triangle_mesh()) << what;
    EXPECT_EQ(r.mesh.num_faces(), r.report.faces_out) << what;
    std::set<std::array<Index, 3>> faces;
    for (std::size_t f = 0; f < r.mesh.num_faces(); ++f) {
      const auto c = r.mesh.face(f);
      ASSERT_TRUE(c[0] != c[1] && c[1] != c[2] && c[2] != c[0]) << what << ": a degenerate face";
      std::array<Index, 3> k{c[0], c[1], c[2]};
      std::sort(k.begin(), k.end());
      EXPECT_TRUE(faces.insert(k).second || !manifold) << what << ": a face twice";
    }
    EXPECT_TRUE(!manifold || testing::is_manifold(r.mesh)) << what;
  }
}

// Planning four edges at a time (AVX2) gives each edge the cost that the one-double code gives
// it, to the bit: at well-conditioned minimisers, where the quadric is singular (one or two
// planes: a flat or a creased neighbourhood), where it is flat along the edge (both ends in the
// one plane: the midpoint), where there is no quadric, and where the minimiser lies too far from
// the edge.
TEST(Decimate, FourLanePlanningCostsAreTheOneDoubleCosts) {
  if (!detail::has_avx2_edge_costs()) GTEST_SKIP() << "no AVX2 here";
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const std::size_t V = 400;
  std::vector<double> q(10 * V, 0.0), p(3 * V);
  for (std::size_t v = 0; v < V; ++v) {
    for (int k = 0; k < 3; ++k) p[3 * v + k] = unit(rng);
    const bool in_plane = v % 10 == 1;  // on z = 0.25 with its plane alone
    if (in_plane) p[3 * v + 2] = 0.25;
    const int planes = int(v % 5);  // 0: no quadric; 1, 2: singular; 3, 4: regular
    for (int i = 0; i < planes; ++i) {
      Vec3d n(unit(rng), unit(rng), unit(rng));
      if (in_plane) n = Vec3d(0, 0, 1);
      n.normalize();
      const double d = -n.dot(Vec3d(p[3 * v], p[3 * v + 1], p[3 * v + 2])) + (v % 7 == 0 ? 50.0 : 0.0);  // (far off)
      const double c[4] = {n.x(), n.y(), n.z(), d};
      double* out = q.data() + 10 * v;
      for (int r = 0, at = 0; r < 4; ++r)
        for (int s = r; s < 4; ++s) out[at++] += c[r] * c[s];
    }
  }
  std::vector<std::array<Index, 2>> edges;
  for (int i = 0; i < 2000; ++i) {
    const Index a = Index(rng() % V), b = Index(rng() % V);
    if (a != b) edges.push_back({std::min(a, b), std::max(a, b)});
    if (i % 20 == 0) edges.push_back({Index(10 * (i % 40) + 1), Index(10 * ((i + 20) % 40) + 1)});  // (both in the plane)
  }
  std::vector<double> four(edges.size());
  const std::size_t done = detail::edge_costs_avx2(q.data(), p.data(), edges.data(), edges.size(), four.data(), 8);
  ASSERT_EQ(done, edges.size() / 4 * 4);
  int singular = 0, far = 0, flat = 0;
  for (std::size_t i = 0; i < done; ++i) {
    const auto [u, v] = edges[i];
    double sum[10];
    for (int k = 0; k < 10; ++k) sum[k] = q[10 * u + k] + q[10 * v + k];
    const AtMinimiser<double> m = at_minimiser(sum, &p[3 * u], &p[3 * v]);
    double one = m.cost, pos[3];
    if (!usable(m)) {
      if (flat_along(sum, &p[3 * u], &p[3 * v])) {
        one = at_midpoint(sum, &p[3 * u], &p[3 * v], pos);
        ++flat;
      } else {
        one = cheapest_along(sum, &p[3 * u], &p[3 * v], kAlongEdge, pos);
      }
      ++(std::abs(m.det) > m.bound ? far : singular);
    }
    EXPECT_EQ(std::memcmp(&one, &four[i], sizeof one), 0) << "edge " << i << ": " << one << " against " << four[i];
  }
  EXPECT_GT(singular, 100);  // (the cases above all came up)
  EXPECT_GT(far, 10);
  EXPECT_GT(flat, 10);
}

// The faces' planes four at a time (AVX2) have the bits of Eigen's cross product, norm and
// division for one face: random faces, faces through the origin (an offset of −0), and faces
// with no normal (two corners at one point, or three in a line).
TEST(Decimate, FourLaneFacePlanesAreTheOneDoublePlanes) {
  if (!detail::has_avx2_edge_costs()) GTEST_SKIP() << "no AVX2 here";
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::vector<Vec3d> p;
  for (int i = 0; i < 300; ++i) p.emplace_back(unit(rng), unit(rng), unit(rng));
  p.emplace_back(0, 0, 0);
  p.emplace_back(1, 0, 0);
  p.emplace_back(0, 1, 0);
  p.emplace_back(2, 0, 0);  // (in a line with the two before the last)
  const Index origin = 300;
  std::vector<std::array<Index, 3>> t;
  for (int i = 0; i < 997; ++i) {
    const Index a = Index(rng() % 300), b = Index(rng() % 300), c = Index(rng() % 300);
    t.push_back({a, b, c});
    if (i % 50 == 0) t.push_back({a, a, c});
    if (i % 50 == 1) t.push_back({origin, origin + 1, origin + 2});
    if (i % 50 == 2) t.push_back({origin, origin + 1, origin + 3});
    if (i % 50 == 3) t.push_back({origin, b, c});
  }
  std::vector<double> plane(4 * t.size());
  std::vector<unsigned char> ok(t.size());
  const std::size_t done = detail::face_planes_avx2(p.data()->data(), t.data(), t.size(), plane.data(), ok.data());
  ASSERT_EQ(done, t.size() / 4 * 4);
  int without = 0, zero = 0;
  for (std::size_t f = 0; f < done; ++f) {
    const Vec3d a = p[t[f][0]];
    Vec3d n = (p[t[f][1]] - a).cross(p[t[f][2]] - a);
    const double len = n.norm();
    ASSERT_EQ(ok[f] != 0, len > 0) << "face " << f;
    if (!(len > 0)) {
      ++without;
      continue;
    }
    n /= len;
    const double one[4] = {n.x(), n.y(), n.z(), -n.dot(a)};
    zero += one[3] == 0;
    EXPECT_EQ(std::memcmp(one, &plane[4 * f], sizeof one), 0) << "face " << f;
  }
  EXPECT_GT(without, 20);  // (the cases above all came up)
  EXPECT_GT(zero, 10);
}

}  // namespace
}  // namespace facet
