#include "core/analysis/curvature.h"

#include <cmath>
#include <numbers>

#include "core/analysis/measures.h"

namespace facet {

Curvature curvature(const HalfedgeMesh& m, VertexArea area_kind) {
  const std::size_t V = m.num_vertices();
  Curvature c;
  c.area.assign(V, 0.0);
  std::vector<double> angle_sum(V, 0.0);
  std::vector<Vec3d> laplace(V, Vec3d::Zero());

  auto pos = [&](Index v) { return m.position(v).cast<double>(); };
  for (Index f = 0; f < m.num_faces(); ++f) {
    const Index h0 = m.face_halfedge(f);
    for (Index h = m.next(h0); m.next(h) != h0; h = m.next(h)) {
      const Index vi[3] = {m.from(h0), m.from(h), m.from(m.next(h))};
      const Vec3d p[3] = {pos(vi[0]), pos(vi[1]), pos(vi[2])};
      const double tri_area = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).norm();
      double angle[3], cot[3];
      for (int k = 0; k < 3; ++k) {
        const Vec3d a = p[(k + 1) % 3] - p[k], b = p[(k + 2) % 3] - p[k];
        const double s = a.cross(b).norm(), d = a.dot(b);
        angle[k] = std::atan2(s, d);
        cot[k] = s > 1e-300 ? d / s : 0.0;
        angle_sum[vi[k]] += angle[k];
      }
      // Cotangent Laplacian: the edge opposite corner k has weight cot[k].
      for (int k = 0; k < 3; ++k) {
        const int i = (k + 1) % 3, j = (k + 2) % 3;
        const Vec3d e = p[i] - p[j];
        laplace[vi[i]] += cot[k] * e;
        laplace[vi[j]] -= cot[k] * e;
      }
      if (area_kind == VertexArea::Barycentric) {
        for (int k = 0; k < 3; ++k) c.area[vi[k]] += tri_area / 3.0;
        continue;
      }
      const double half_pi = std::numbers::pi / 2;
      int obtuse = -1;
      for (int k = 0; k < 3; ++k)
        if (angle[k] > half_pi) obtuse = k;
      if (obtuse < 0) {
        for (int k = 0; k < 3; ++k) {
          const int i = (k + 1) % 3, j = (k + 2) % 3;
          // Voronoi part of corner k: |p_k p_i|² cot(angle j) + |p_k p_j|² cot(angle i), / 8.
          c.area[vi[k]] += ((p[i] - p[k]).squaredNorm() * cot[j] +
                            (p[j] - p[k]).squaredNorm() * cot[i]) / 8.0;
        }
      } else {
        for (int k = 0; k < 3; ++k) c.area[vi[k]] += tri_area * (k == obtuse ? 0.5 : 0.25);
      }
    }
  }
  const auto normals = vertex_normals(m);
  c.angle_defect.resize(V);
  c.gaussian.resize(V);
  c.mean.resize(V);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (Index v = 0; v < V; ++v) {
    const bool boundary = m.is_boundary_vertex(v);
    c.angle_defect[v] = (boundary ? std::numbers::pi : 2 * std::numbers::pi) - angle_sum[v];
    c.total_angle_defect += c.angle_defect[v];
    if (boundary || !(c.area[v] > 0)) {
      c.gaussian[v] = c.mean[v] = nan;
      continue;
    }
    c.gaussian[v] = c.angle_defect[v] / c.area[v];
    // laplace = Σ cot (x_i − x_j) = 2A · 2H n  (mean curvature normal, Meyer et al. eq. 8).
    const Vec3d k = laplace[v] / (2.0 * c.area[v]);
    const double sign = k.dot(normals[v].cast<double>()) >= 0 ? 1.0 : -1.0;
    c.mean[v] = sign * 0.5 * k.norm();
  }
  return c;
}

}  // namespace facet
