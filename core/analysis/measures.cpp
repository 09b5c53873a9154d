#include "core/analysis/measures.h"

#include <cmath>

namespace facet {

namespace {
Vec3d pos(const HalfedgeMesh& m, Index v) { return m.position(v).cast<double>(); }

Vec3d newell(const HalfedgeMesh& m, Index f) {
  Vec3d n = Vec3d::Zero();
  const Index h0 = m.face_halfedge(f);
  Index h = h0;
  do {
    n += pos(m, m.from(h)).cross(pos(m, m.from(m.next(h))));
    h = m.next(h);
  } while (h != h0);
  return n;
}

double angle_between(const Vec3d& a, const Vec3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}
}  // namespace

double surface_area(const HalfedgeMesh& m) {
  double area = 0;
  for (Index f = 0; f < m.num_faces(); ++f) area += 0.5 * newell(m, f).norm();
  return area;
}

double signed_volume(const HalfedgeMesh& m) {
  double six_v = 0;
  for (Index f = 0; f < m.num_faces(); ++f) {
    const Index h0 = m.face_halfedge(f);
    const Vec3d p0 = pos(m, m.from(h0));
    for (Index h = m.next(h0); m.next(h) != h0; h = m.next(h))
      six_v += p0.dot(pos(m, m.from(h)).cross(pos(m, m.from(m.next(h)))));
  }
  return six_v / 6.0;
}

std::vector<Vec3f> face_normals(const HalfedgeMesh& m) {
  std::vector<Vec3f> n(m.num_faces());
  for (Index f = 0; f < m.num_faces(); ++f) {
    Vec3d v = newell(m, f);
    const double len = v.norm();
    n[f] = len > 0 ? Vec3f((v / len).cast<float>()) : Vec3f::Zero();
  }
  return n;
}

std::vector<Vec3f> vertex_normals(const HalfedgeMesh& m) {
  const auto fn = face_normals(m);
  std::vector<Vec3d> acc(m.num_vertices(), Vec3d::Zero());
  for (Index h = 0; h < m.num_corners(); ++h) {
    const Vec3d p = pos(m, m.from(h));
    const double a = angle_between(pos(m, m.to(h)) - p, pos(m, m.from(m.prev(h))) - p);
    acc[m.from(h)] += a * fn[m.face(h)].cast<double>();
  }
  std::vector<Vec3f> n(m.num_vertices());
  for (std::size_t v = 0; v < n.size(); ++v) {
    const double len = acc[v].norm();
    n[v] = len > 0 ? Vec3f((acc[v] / len).cast<float>()) : Vec3f(0, 0, 1);
  }
  return n;
}

std::vector<Vec3f> vertex_normals(const Mesh& mesh) {
  std::vector<Vec3d> acc(mesh.num_vertices(), Vec3d::Zero());
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    auto face = mesh.face(f);
    Vec3d nf = Vec3d::Zero();
    const std::size_t n = face.size();
    for (std::size_t i = 0; i < n; ++i)
      nf += mesh.positions[face[i]].cast<double>().cross(mesh.positions[face[(i + 1) % n]].cast<double>());
    const double len = nf.norm();
    if (!(len > 0)) continue;
    nf /= len;
    for (std::size_t i = 0; i < n; ++i) {
      const Vec3d p = mesh.positions[face[i]].cast<double>();
      const Vec3d a = mesh.positions[face[(i + 1) % n]].cast<double>() - p;
      const Vec3d b = mesh.positions[face[(i + n - 1) % n]].cast<double>() - p;
      acc[face[i]] += angle_between(a, b) * nf;
    }
  }
  std::vector<Vec3f> out(mesh.num_vertices());
  for (std::size_t v = 0; v < out.size(); ++v) {
    const double len = acc[v].norm();
    out[v] = len > 0 ? Vec3f((acc[v] / len).cast<float>()) : Vec3f(0, 0, 1);
  }
  return out;
}

}  // namespace facet
