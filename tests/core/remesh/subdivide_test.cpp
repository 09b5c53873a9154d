#include "core/remesh/subdivide.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>
#include <string>

#include "core/analysis/analyze.h"
#include "core/io/mesh_io.h"
#include "core/mesh/mesh_ops.h"
#include "tests/test_meshes.h"

namespace facet {
namespace {

using testing::data_path;

Mesh run(const Mesh& m, SubdivisionScheme scheme, int levels, SubdivideReport* report = nullptr) {
  Progress p;
  SubdivideOptions o;
  o.scheme = scheme;
  o.levels = levels;
  return subdivide(m, o, p, report);
}

AnalysisReport report_of(const Mesh& m) {
  Progress p;
  return analyze(m, {}, p).report;
}

// tests/data/reference/ holds OpenSubdiv's uniform refinement of these meshes
// (scripts/gen-reference: Far::TopologyRefiner + PrimvarRefiner, VTX_BOUNDARY_EDGE_ONLY).
struct Case {
  const char* mesh;
  const char* scheme;
  int levels;
  bool triangulate;
};
const Case kCases[] = {
    {"spot_control_mesh.obj", "catmull_clark", 3, false},  // closed; triangles, quads, pentagons
    {"catmark_torus.obj", "catmull_clark", 3, false},      // closed, genus 1
    {"catmark_cube.obj", "catmull_clark", 3, false},
    {"hole_capsule.off", "catmull_clark", 3, false},       // three holes
    {"halftunnel.off", "catmull_clark", 3, false},         // three holes
    {"TinyTorus.obj", "loop", 3, false},                   // closed triangles, genus 1
    {"icosahedron_ascii.stl", "loop", 3, false},
    {"hole_capsule.off", "loop", 3, true},                 // triangles with holes
    // OBJ `t crease` / `t corner` tags: semi-sharp (decaying, fractional) and infinite.
    {"creased_cube.obj", "catmull_clark", 4, false},
    {"creased_torus.obj", "loop", 4, false},
};

class OpenSubdivReference : public ::testing::TestWithParam<Case> {};

TEST_P(OpenSubdivReference, SameVerticesFacesAndPositions) {
  const Case c = GetParam();
  Mesh input = io::read_mesh_file(data_path(c.mesh));
  if (c.triangulate) input = triangulate(input);
  const auto scheme = std::string(c.scheme) == "loop" ? SubdivisionScheme::Loop : SubdivisionScheme::CatmullClark;
  const double diag = bounding_box(input).diagonal().norm();
  for (int level = 1; level <= c.levels; ++level) {
    SCOPED_TRACE(std::string(c.mesh) + " " + c.scheme + " level " + std::to_string(level));
    const std::string stem = std::string(c.mesh).substr(0, std::string(c.mesh).rfind('.'));
    const Mesh ref = io::read_mesh_file(
        data_path("reference/" + stem + "." + c.scheme + "." + std::to_string(level) + ".ply"));
    const Mesh out = run(input, scheme, level);
    ASSERT_EQ(out.num_vertices(), ref.num_vertices());
    ASSERT_EQ(out.num_faces(), ref.num_faces());
    ASSERT_EQ(out.corners, ref.corners) << "the faces differ from OpenSubdiv's";
    double worst = 0;
    for (std::size_t v = 0; v < out.num_vertices(); ++v)
      worst = std::max(worst, double((out.positions[v] - ref.positions[v]).norm()));
    EXPECT_LE(worst, 1e-6 * diag);
  }
}

INSTANTIATE_TEST_SUITE_P(Subdivide, OpenSubdivReference, ::testing::ValuesIn(kCases),
                         [](const auto& info) {
                           std::string n = std::string(info.param.mesh) + "_" + info.param.scheme;
                           for (char& ch : n)
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           return n;
                         });

TEST(Subdivide, TagsChangeTheSurfaceAndDecay) {
  Mesh tagged = io::read_mesh_file(data_path("creased_cube.obj"));
  ASSERT_EQ(tagged.edge_sharpness.size(), 6u);
  ASSERT_EQ(tagged.vertex_sharpness.size(), 2u);
  Mesh plain = tagged;
  plain.edge_sharpness.clear();
  plain.vertex_sharpness.clear();
  const Mesh a = run(tagged, SubdivisionScheme::CatmullClark, 1), b = run(plain, SubdivisionScheme::CatmullClark, 1);
  // Vertex 4's edge (4, 5) is infinitely sharp and 5's edges (4, 5), (5, 7) are sharp: a
  // crease vertex, which the untagged cube smooths differently.
  EXPECT_GT((a.positions[5] - b.positions[5]).norm(), 1e-3);
  // Vertex 6 (corner tag 1.7) stays where it is at level 1.
  EXPECT_EQ(a.positions[6], tagged.positions[6]);
  // An infinitely sharp edge stays a B-spline curve between its ends at every level.
  const Mesh deep = run(tagged, SubdivisionScheme::CatmullClark, 3);
  EXPECT_NE(deep.positions[4], tagged.positions[4]);
}

TEST(Subdivide, TopologyInvariantsAndFaceCounts) {
  for (const char* name : {"spot_control_mesh.obj", "catmark_torus.obj", "hole_capsule.off", "eight.off"}) {
    SCOPED_TRACE(name);
    const Mesh input = io::read_mesh_file(data_path(name));
    const AnalysisReport before = report_of(input);
    for (auto scheme : {SubdivisionScheme::CatmullClark, SubdivisionScheme::Loop}) {
      if (scheme == SubdivisionScheme::Loop && !input.is_triangle_mesh()) continue;
      SubdivideReport r;
      const Mesh out = run(input, scheme, 2, &r);
      const AnalysisReport after = report_of(out);
      EXPECT_EQ(after.genus, before.genus);
      EXPECT_EQ(after.shells, before.shells);
      EXPECT_EQ(after.boundary_loops, before.boundary_loops);
      EXPECT_EQ(after.closed, before.closed);
      EXPECT_TRUE(after.manifold);
      ASSERT_EQ(r.faces_per_level.size(), 3u);
      EXPECT_EQ(r.faces_per_level[0], input.num_faces());
      if (scheme == SubdivisionScheme::CatmullClark) {
        EXPECT_EQ(r.faces_per_level[1], input.num_corners());  // a quad per corner
        EXPECT_EQ(r.faces_per_level[2], 4 * input.num_corners());
        for (std::size_t f = 0; f < out.num_faces(); ++f) ASSERT_EQ(out.face_size(f), 4u);
      } else {
        EXPECT_EQ(r.faces_per_level[2], 16 * input.num_faces());
        EXPECT_TRUE(out.is_triangle_mesh());
      }
      EXPECT_EQ(out.num_faces(), r.faces_per_level.back());
      // The limit surface shrinks a convex-ish closed cage; the area stays comparable.
      EXPECT_GT(after.area, 0.5 * before.area);
      EXPECT_LT(after.area, 1.01 * before.area);
    }
  }
}

TEST(Subdivide, LoopOnTheIcosahedronApproachesTheSphere) {
  // Loop's limit of the icosahedron is a smooth, nearly round surface: every vertex of the
  // fourth level lies within a few percent of the mean radius.
  const Mesh out = run(testing::icosphere(0), SubdivisionScheme::Loop, 4);
  double mean = 0;
  for (const auto& p : out.positions) mean += p.norm();
  mean /= double(out.num_vertices());
  for (const auto& p : out.positions) ASSERT_NEAR(p.norm(), mean, 0.03 * mean);
}

TEST(Subdivide, TextureCoordinatesFollowLinearlyWithSeamsKept) {
  Mesh input = io::read_mesh_file(data_path("catmark_cube.obj"));
  ASSERT_TRUE(input.texcoords.per_corner());
  const Mesh out = run(input, SubdivisionScheme::CatmullClark, 2);
  ASSERT_TRUE(out.texcoords.per_corner());
  ASSERT_EQ(out.texcoords.indices.size(), out.num_corners());
  // Every output corner's UV lies inside the UV box of the input face it came from (a
  // level-2 quad descends from input face f / 16), so no seam was smeared across faces.
  for (std::size_t f = 0; f < out.num_faces(); ++f) {
    const std::size_t parent = f / 16;
    Vec2f lo = Vec2f::Constant(1e9), hi = Vec2f::Constant(-1e9);
    for (std::size_t c = input.face_offsets[parent]; c < input.face_offsets[parent + 1]; ++c) {
      lo = lo.cwiseMin(input.texcoords.values[input.texcoords.indices[c]]);
      hi = hi.cwiseMax(input.texcoords.values[input.texcoords.indices[c]]);
    }
    for (std::size_t c = out.face_offsets[f]; c < out.face_offsets[f + 1]; ++c) {
      const Vec2f uv = out.texcoords.values[out.texcoords.indices[c]];
      ASSERT_TRUE((uv.array() >= lo.array() - 1e-6f).all() && (uv.array() <= hi.array() + 1e-6f).all())
          << "face " << f;
    }
  }
  // Corners at input vertices keep the input value exactly.
  for (std::size_t c = 0; c < out.num_corners(); ++c) {
    if (out.corners[c] >= input.num_vertices()) continue;
    bool found = false;
    for (std::size_t k = 0; k < input.num_corners(); ++k)
      found |= input.corners[k] == out.corners[c] &&
               input.texcoords.values[input.texcoords.indices[k]] == out.texcoords.values[out.texcoords.indices[c]];
    ASSERT_TRUE(found) << "corner " << c;
  }
}

TEST(Subdivide, PerVertexColoursAreInterpolated) {
  Mesh m = testing::tetrahedron();
  m.colors.values = {{1, 0, 0, 1}, {0, 1, 0, 1}, {0, 0, 1, 1}, {1, 1, 1, 1}};
  const Mesh out = run(m, SubdivisionScheme::Loop, 1);
  ASSERT_EQ(out.colors.values.size(), out.num_vertices());
  EXPECT_EQ(out.colors.values[0], m.colors.values[0]);
  // Vertex 4 is the midpoint of the first edge (0, 1).
  EXPECT_TRUE(out.colors.values[4].isApprox(Vec4f(0.5f, 0.5f, 0, 1)));
}

TEST(Subdivide, RejectsWhatItCannotDo) {
  Progress p;
  const Mesh quads = io::read_mesh_file(data_path("catmark_cube.obj"));
  SubdivideOptions o;
  o.scheme = SubdivisionScheme::Loop;
  EXPECT_THROW(subdivide(quads, o, p), InvalidInput);
  o.scheme = SubdivisionScheme::CatmullClark;
  o.levels = 0;
  EXPECT_THROW(subdivide(quads, o, p), InvalidInput);
  o.levels = 1;
  EXPECT_THROW(subdivide(Mesh{}, o, p), InvalidInput);
}

TEST(Subdivide, DropsFacesWithRepeatedVertices) {
  const Mesh m = io::read_mesh_file(data_path("deg_faces.obj"));
  SubdivideReport r;
  const Mesh out = run(m, SubdivisionScheme::Loop, 1, &r);
  EXPECT_LT(r.faces_per_level[0], m.num_faces());
  EXPECT_EQ(out.num_faces(), 4 * r.faces_per_level[0]);
}

TEST(Subdivide, CancelsMidRunAndReportsProgress) {
  // Cancels from inside the run once the second level starts.
  struct CancelAtLevel2 : Progress {
    std::vector<double> seen;
    void on_update(std::string_view stage, double fraction) override {
      seen.push_back(fraction);
      if (stage == "subdivide level 2") cancel();
    }
  } p;
  SubdivideOptions o;
  o.levels = 4;
  EXPECT_THROW(subdivide(testing::icosphere(3), o, p), Cancelled);
  ASSERT_GE(p.seen.size(), 3u);
  EXPECT_TRUE(std::is_sorted(p.seen.begin(), p.seen.end()));
}

TEST(Subdivide, Cancels) {
  Progress p;
  p.cancel();
  SubdivideOptions o;
  EXPECT_THROW(subdivide(testing::tetrahedron(), o, p), Cancelled);
}

}  // namespace
}  // namespace facet

namespace facet {
namespace {

AdaptiveOptions front_camera(double z) {
  AdaptiveOptions o;
  o.camera.eye = Vec3d(0, 0, z);
  o.camera.target = Vec3d::Zero();
  o.camera.aspect = 1;
  o.width = o.height = 800;
  o.max_pixel_area = 30;
  o.levels = 3;
  return o;
}

std::size_t faces_beyond(const Mesh& m, double z_sign) {
  std::size_t n = 0;
  for (std::size_t f = 0; f < m.num_faces(); ++f) {
    double z = 0;
    for (Index v : m.face(f)) z += m.positions[v].z();
    n += z_sign * z / double(m.face_size(f)) > 0.5;
  }
  return n;
}

TEST(AdaptiveSubdivide, RefinesTheSideTheCameraSeesAndStaysWatertight) {
  const Mesh sphere = testing::icosphere(2);
  for (double z : {4.0, -4.0}) {
    SCOPED_TRACE(z);
    Progress p;
    AdaptiveReport r;
    const Mesh out = adaptive_subdivide(sphere, front_camera(z), p, &r);
    const AnalysisReport a = report_of(out);
    EXPECT_TRUE(a.manifold);
    EXPECT_TRUE(a.closed) << "a T-junction would leave boundary edges";
    EXPECT_EQ(a.genus, 0);
    EXPECT_EQ(a.shells, 1u);
    // The far side is untouched, the near side refined.
    const double towards = z > 0 ? 1 : -1;
    EXPECT_EQ(faces_beyond(out, -towards), faces_beyond(sphere, -towards));
    EXPECT_GT(faces_beyond(out, towards), 16 * faces_beyond(sphere, towards));
    EXPECT_GT(r.culled_backface, 0u);
    EXPECT_GT(r.refined, 0u);
    EXPECT_GT(r.bisected, 0u);
    EXPECT_EQ(r.faces_per_level.size(), 4u);
    EXPECT_EQ(r.faces_per_level.back(), out.num_faces());
  }
}

TEST(AdaptiveSubdivide, EachRuleCulls) {
  const Mesh sphere = testing::icosphere(2);
  Progress p;
  // Looking away: everything is outside the frustum.
  AdaptiveOptions away = front_camera(4);
  away.camera.target = Vec3d(0, 0, 8);
  AdaptiveReport r;
  Mesh out = adaptive_subdivide(sphere, away, p, &r);
  EXPECT_EQ(out.num_faces(), sphere.num_faces());
  EXPECT_EQ(r.culled_frustum, 3 * sphere.num_faces());
  // A huge pixel budget: nothing is big enough on screen; only back faces and small ones.
  AdaptiveOptions coarse = front_camera(4);
  coarse.max_pixel_area = 1e9;
  out = adaptive_subdivide(sphere, coarse, p, &r);
  EXPECT_EQ(out.num_faces(), sphere.num_faces());
  EXPECT_GT(r.culled_area, 0u);
  EXPECT_GT(r.culled_backface, 0u);
  EXPECT_EQ(r.culled_area + r.culled_backface, 3 * sphere.num_faces());
}

TEST(AdaptiveSubdivide, FullyRefinedRegionsAreLoopSubdivision) {
  // With the whole (open) mesh in view and facing the camera, every face is refined at
  // every level, which is exactly Loop subdivision.
  Mesh patch;
  patch.positions = {{-1, -1, 0}, {1, -1, 0}, {1, 1, 0.2f}, {-1, 1, 0}, {0, 0, 0.5f}};
  patch.add_face({0, 1, 4});
  patch.add_face({1, 2, 4});
  patch.add_face({2, 3, 4});
  patch.add_face({3, 0, 4});
  AdaptiveOptions o = front_camera(6);
  o.max_pixel_area = 0;
  o.levels = 2;
  Progress p;
  const Mesh adaptive = adaptive_subdivide(patch, o, p);
  const Mesh loop = run(patch, SubdivisionScheme::Loop, 2);
  ASSERT_EQ(adaptive.num_faces(), loop.num_faces());
  // Same point set (orders differ).
  for (const auto& q : adaptive.positions) {
    double best = 1e9;
    for (const auto& s : loop.positions) best = std::min(best, double((q - s).norm()));
    ASSERT_LT(best, 1e-6);
  }
}

// Random inputs, from a fixed seed (tests/test_meshes.h: soups with non-manifold edges and
// vertices, repeated and degenerate faces, vertices in no face; grids with holes and turned
// squares), with random tags and texture coordinates, through Loop, Catmull–Clark and the
// view-adaptive scheme: every output is a valid mesh with the faces its report counts. (An
// edge in three faces left the adaptive closure with a face split on two edges only, whose
// third corner was no vertex: `facet subdivide --scheme adaptive` crashed on such an OBJ.)
TEST(AdaptiveSubdivide, RandomInputsGiveValidMeshes) {
  std::mt19937 rng(20261223);
  auto U = [&](int a, int b) { return std::uniform_int_distribution<int>(a, b)(rng); };
  auto R = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  for (int run_no = 0; run_no < 600; ++run_no) {
    Mesh m = U(0, 1) ? testing::random_soup(rng) : testing::random_grid(rng);
    const bool manifold = testing::is_manifold(m);
    if (U(0, 3) == 0)
      for (std::size_t v = 0; v < m.num_vertices(); ++v) m.texcoords.values.push_back(Vec2f(float(R(0, 1)), float(R(0, 1))));
    if (U(0, 5) == 0 && m.corners[0] != m.corners[1]) m.edge_sharpness.push_back({m.corners[0], m.corners[1], float(R(0, 12))});
    if (U(0, 5) == 0) m.vertex_sharpness.push_back({m.corners[0], float(R(0, 12))});
    // The faces without a repeated vertex (the others are dropped), and whether one is a polygon.
    bool any_face = false, polygon = false;
    for (std::size_t f = 0; f < m.num_faces(); ++f) {
      const auto c = m.face(f);
      if (std::set<Index>(c.begin(), c.end()).size() < c.size()) continue;
      any_face = true;
      polygon = polygon || c.size() > 3;
    }
    const std::string what = "run " + std::to_string(run_no);
    Progress p;
    Mesh out;
    std::size_t counted = 0;
    const int scheme = U(0, 2);
    if (scheme < 2) {
      SubdivideOptions o;
      o.scheme = scheme ? SubdivisionScheme::Loop : SubdivisionScheme::CatmullClark;
      o.levels = U(1, 3);
      if (!any_face || (o.scheme == SubdivisionScheme::Loop && polygon)) {
        EXPECT_THROW(subdivide(m, o, p), InvalidInput) << what;
        continue;
      }
      SubdivideReport r;
      ASSERT_NO_THROW(out = subdivide(m, o, p, &r)) << what;
      counted = r.faces_per_level.back();
    } else {
      AdaptiveOptions o;
      o.levels = U(1, 3);
      o.camera.eye = Vec3d(R(-10, 10), R(-10, 10), R(-10, 10));
      o.max_pixel_area = R(1, 1000);
      const Mesh tri = triangulate(m);  // (the adaptive scheme triangulates first)
      bool any_triangle = false;
      for (std::size_t f = 0; f < tri.num_faces(); ++f) {
        const auto c = tri.face(f);
        any_triangle = any_triangle || (c[0] != c[1] && c[1] != c[2] && c[2] != c[0]);
      }
      if (!any_triangle) {
        EXPECT_THROW(adaptive_subdivide(m, o, p), InvalidInput) << what;
        continue;
      }
      AdaptiveReport r;
      ASSERT_NO_THROW(out = adaptive_subdivide(m, o, p, &r)) << what;
      counted = r.faces_per_level.back();
    }
    ASSERT_NO_THROW(out.validate()) << what;
    EXPECT_EQ(out.num_faces(), counted) << what;
    EXPECT_GE(out.num_faces(), 1u) << what;
    EXPECT_TRUE(!manifold || testing::is_manifold(out)) << what;
  }
}

TEST(AdaptiveSubdivide, RejectsABadCamera) {
  Progress p;
  AdaptiveOptions o = front_camera(4);
  o.camera.target = o.camera.eye;
  EXPECT_THROW(adaptive_subdivide(testing::tetrahedron(), o, p), InvalidInput);
  o = front_camera(4);
  o.camera.up = Vec3d(0, 0, 1);
  EXPECT_THROW(adaptive_subdivide(testing::tetrahedron(), o, p), InvalidInput);
  o = front_camera(4);
  o.camera.near = 0;
  EXPECT_THROW(adaptive_subdivide(testing::tetrahedron(), o, p), InvalidInput);
  o = front_camera(4);
  o.width = 0;
  EXPECT_THROW(adaptive_subdivide(testing::tetrahedron(), o, p), InvalidInput);
}

}  // namespace
}  // namespace facet
