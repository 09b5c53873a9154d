#pragma once
// Small meshes built in code for the tests, with known analytic measures.

#include <cmath>
#include <map>
#include <numbers>
#include <random>
#include <string>
#include <utility>

#include "core/mesh/halfedge_mesh.h"
#include "core/mesh/mesh.h"

namespace facet::testing {

inline std::string data_path(const std::string& name) { return std::string(FACET_TEST_DATA_DIR) + "/" + name; }
inline std::string output_path(const std::string& name) { return std::string(FACET_TEST_OUTPUT_DIR) + "/" + name; }

inline Mesh tetrahedron() {
  Mesh m;
  m.positions = {{1, 1, 1}, {1, -1, -1}, {-1, 1, -1}, {-1, -1, 1}};
  m.add_face({0, 1, 2});
  m.add_face({0, 2, 3});
  m.add_face({0, 3, 1});
  m.add_face({1, 3, 2});
  return m;
}

//! Icosphere of radius r: an icosahedron subdivided `level` times, vertices on the sphere.
inline Mesh icosphere(int level, double r = 1.0) {
  const double t = (1 + std::sqrt(5.0)) / 2;
  std::vector<Vec3d> p = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                          {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<std::array<Index, 3>> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                         {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                         {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                         {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& q : p) q.normalize();
  for (int l = 0; l < level; ++l) {
    std::map<std::pair<Index, Index>, Index> mid;
    auto midpoint = [&](Index a, Index b) {
      auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      p.push_back((p[a] + p[b]).normalized());
      return mid[key] = static_cast<Index>(p.size() - 1);
    };
    std::vector<std::array<Index, 3>> g;
    for (auto& tri : f) {
      Index a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]), c = midpoint(tri[2], tri[0]);
      g.push_back({tri[0], a, c});
      g.push_back({tri[1], b, a});
      g.push_back({tri[2], c, b});
      g.push_back({a, b, c});
    }
    f = std::move(g);
  }
  Mesh m;
  for (auto& q : p) m.positions.push_back((q * r).cast<float>());
  for (auto& tri : f) m.add_face({tri[0], tri[1], tri[2]});
  return m;
}

//! Latitude–longitude sphere: uneven triangles (thin near the poles).
inline Mesh uv_sphere(int rings, int segments, double r = 1.0) {
  Mesh m;
  m.positions.push_back(Vec3f(0, 0, float(r)));
  for (int i = 1; i < rings; ++i) {
    const double th = std::numbers::pi * i / rings;
    for (int j = 0; j < segments; ++j) {
      const double ph = 2 * std::numbers::pi * j / segments;
      m.positions.push_back((r * Vec3d(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th))).cast<float>());
    }
  }
  m.positions.push_back(Vec3f(0, 0, float(-r)));
  const Index south = static_cast<Index>(m.positions.size() - 1);
  auto at = [&](int i, int j) { return static_cast<Index>(1 + (i - 1) * segments + (j % segments)); };
  for (int j = 0; j < segments; ++j) m.add_face({0, at(1, j), at(1, j + 1)});
  for (int i = 1; i + 1 < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      m.add_face({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
      m.add_face({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
    }
  for (int j = 0; j < segments; ++j) m.add_face({south, at(rings - 1, j + 1), at(rings - 1, j)});
  return m;
}

//! Torus with radii R > r, n × m quads split into triangles when `triangles`.
inline Mesh torus(double R, double r, int n, int m_, bool triangles = true) {
  Mesh m;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m_; ++j) {
      const double u = 2 * std::numbers::pi * i / n, v = 2 * std::numbers::pi * j / m_;
      m.positions.push_back(Vec3d((R + r * std::cos(v)) * std::cos(u), (R + r * std::cos(v)) * std::sin(u), r * std::sin(v)).cast<float>());
    }
  auto at = [&](int i, int j) { return static_cast<Index>((i % n) * m_ + (j % m_)); };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m_; ++j) {
      const Index a = at(i, j), b = at(i + 1, j), c = at(i + 1, j + 1), d = at(i, j + 1);
      if (triangles) {
        m.add_face({a, b, c});
        m.add_face({a, c, d});
      } else {
        m.add_face({a, b, c, d});
      }
    }
  return m;
}

//! A random soup, for the tests that a job takes any input: up to 40 points on a small integer
//! grid (so faces repeat, coincide and degenerate) and up to 120 faces of 3 (sometimes 4 to 6)
//! random vertices: non-manifold edges and vertices, vertices in no face.
inline Mesh random_soup(std::mt19937& rng) {
  auto U = [&](int a, int b) { return std::uniform_int_distribution<int>(a, b)(rng); };
  Mesh m;
  const int V = U(3, 40), F = U(1, 120), grid = U(1, 4);
  const float scale = std::uniform_real_distribution<float>(0.1f, 10)(rng);
  for (int v = 0; v < V; ++v) m.positions.push_back(Vec3f(float(U(0, grid)), float(U(0, grid)), float(U(0, grid))) * scale);
  for (int f = 0; f < F; ++f) {
    std::vector<Index> c(U(0, 9) == 0 ? U(4, 6) : 3);
    for (Index& v : c) v = Index(U(0, V - 1));
    m.add_face(c);
  }
  return m;
}

//! A random grid of jittered points (some lifted off the plane), its squares triangles or
//! quads, with holes (which may pinch a vertex between two of them), some squares turned against
//! their neighbours, and now and then a face added twice or across a hole.
inline Mesh random_grid(std::mt19937& rng) {
  auto U = [&](int a, int b) { return std::uniform_int_distribution<int>(a, b)(rng); };
  auto R = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  Mesh m;
  const int W = U(0, 9) == 0 ? U(20, 40) : U(1, 12), H = U(1, 12);
  const double jitter = U(0, 3) == 0 ? 0.0 : R(0, 0.6);
  for (int y = 0; y <= H; ++y)
    for (int x = 0; x <= W; ++x)
      m.positions.push_back(Vec3f(float(x + R(-jitter, jitter)), float(y + R(-jitter, jitter)), U(0, 5) == 0 ? float(R(-1, 1)) : 0.f));
  auto id = [&](int x, int y) { return Index(y * (W + 1) + x); };
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const int k = U(0, 39);
      if (k < 3) continue;  // a hole
      if (k == 3) {         // a square turned against its neighbours
        m.add_face({id(x, y), id(x + 1, y + 1), id(x + 1, y)});
        m.add_face({id(x, y), id(x, y + 1), id(x + 1, y + 1)});
      } else if (k < 10) {
        m.add_face({id(x, y), id(x + 1, y), id(x + 1, y + 1), id(x, y + 1)});
      } else {
        m.add_face({id(x, y), id(x + 1, y), id(x + 1, y + 1)});
        m.add_face({id(x, y), id(x + 1, y + 1), id(x, y + 1)});
      }
    }
  if (U(0, 5) == 0 || m.num_faces() == 0) m.add_face({id(0, 0), id(1, 0), id(1, 1)});
  return m;
}

//! Whether m is a manifold as it is: no edge in three faces or turned, no pinched vertex.
inline bool is_manifold(const Mesh& m) {
  RepairReport repair;
  HalfedgeMesh::build(m, &repair);
  return repair.manifold_input();
}

}  // namespace facet::testing
