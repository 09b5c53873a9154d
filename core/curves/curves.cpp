#include "core/curves/curves.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "core/mesh/errors.h"

namespace facet::curves {

double bernstein(int n, int i, double t) {
  if (i < 0 || i > n) return 0;
  double binomial = 1;
  for (int k = 1; k <= i; ++k) binomial = binomial * (n - i + k) / k;
  return binomial * std::pow(t, i) * std::pow(1 - t, n - i);
}

Vec3d bezier_bernstein(std::span<const Vec3d> points, double t) {
  const int n = int(points.size()) - 1;
  Vec3d p = Vec3d::Zero();
  for (int i = 0; i <= n; ++i) p += bernstein(n, i, t) * points[i];
  return p;
}

Vec3d bezier_de_casteljau(std::span<const Vec3d> points, double t) {
  std::vector<Vec3d> b(points.begin(), points.end());
  for (std::size_t r = 1; r < b.size(); ++r)
    for (std::size_t i = 0; i + r < b.size(); ++i) b[i] = (1 - t) * b[i] + t * b[i + 1];
  return b.empty() ? Vec3d::Zero() : b[0];
}

Vec3d bezier_cubic(const std::array<Vec3d, 4>& p, double t) {
  const double s = 1 - t;
  return s * s * s * p[0] + 3 * s * s * t * p[1] + 3 * s * t * t * p[2] + t * t * t * p[3];
}

Vec3d bezier_quartic(const std::array<Vec3d, 5>& p, double t) {
  const double s = 1 - t, s2 = s * s, t2 = t * t;
  return s2 * s2 * p[0] + 4 * s2 * s * t * p[1] + 6 * s2 * t2 * p[2] + 4 * s * t2 * t * p[3] + t2 * t2 * p[4];
}

namespace {

// Splits one Bézier polygon at t = 1/2 into its two halves (sharing the middle point).
void split_half(std::span<const Vec3d> p, std::vector<Vec3d>& left, std::vector<Vec3d>& right) {
  std::vector<Vec3d> b(p.begin(), p.end());
  const std::size_t n = b.size();
  left.resize(n);
  right.resize(n);
  for (std::size_t r = 0; r < n; ++r) {
    left[r] = b[0];
    right[n - 1 - r] = b[n - 1 - r];
    for (std::size_t i = 0; i + 1 < n - r; ++i) b[i] = 0.5 * (b[i] + b[i + 1]);
  }
}

}  // namespace

std::vector<Vec3d> bezier_subdivide(std::span<const Vec3d> points, int levels) {
  std::vector<std::vector<Vec3d>> pieces{std::vector<Vec3d>(points.begin(), points.end())};
  for (int l = 0; l < levels; ++l) {
    std::vector<std::vector<Vec3d>> next;
    next.reserve(2 * pieces.size());
    for (const auto& piece : pieces) {
      std::vector<Vec3d> a, b;
      split_half(piece, a, b);
      next.push_back(std::move(a));
      next.push_back(std::move(b));
    }
    pieces = std::move(next);
  }
  std::vector<Vec3d> out;
  for (const auto& piece : pieces) out.insert(out.end(), piece.begin() + (out.empty() ? 0 : 1), piece.end());
  return out;
}

std::array<double, 4> hermite_basis(double t) {
  const double t2 = t * t, t3 = t2 * t;
  return {2 * t3 - 3 * t2 + 1, t3 - 2 * t2 + t, -2 * t3 + 3 * t2, t3 - t2};
}

Vec3d hermite(const Vec3d& p0, const Vec3d& m0, const Vec3d& p1, const Vec3d& m1, double t) {
  const auto h = hermite_basis(t);
  return h[0] * p0 + h[1] * m0 + h[2] * p1 + h[3] * m1;
}

double bspline_basis(double x) {
  const double a = std::abs(x);
  if (a >= 2) return 0;
  if (a >= 1) {
    const double u = 2 - a;
    return u * u * u / 6;
  }
  return (4 - 6 * a * a + 3 * a * a * a) / 6;
}

Vec3d bspline_evaluate(std::span<const Vec3d> points, double t) {
  // Only the basis functions whose support (i − 2, i + 2) holds t.
  const long lo = std::max(0L, long(std::floor(t)) - 1);
  const long hi = std::min(long(points.size()) - 1, long(std::floor(t)) + 2);
  Vec3d p = Vec3d::Zero();
  for (long i = lo; i <= hi; ++i) p += bspline_basis(t - double(i)) * points[i];
  return p;
}

std::vector<Vec3d> bspline_refine(std::span<const Vec3d> p) {
  std::vector<Vec3d> out;
  if (p.size() < 3) return {p.begin(), p.end()};
  out.reserve(2 * p.size() - 3);
  for (std::size_t i = 0; i + 1 < p.size(); ++i) {
    if (i > 0) out.push_back((p[i - 1] + 6 * p[i] + p[i + 1]) / 8);  // vertex point V_i
    out.push_back(0.5 * (p[i] + p[i + 1]));                           // edge point E_i
  }
  return out;
}

double bspline_refined_parameter(std::size_t j, int levels) {
  const double h = std::ldexp(1.0, -levels);
  return (1 - h) + double(j) * h;
}

Mesh sweep_tube(std::span<const Vec3d> input, double radius, int segments) {
  std::vector<Vec3d> line;
  for (const auto& p : input)
    if (line.empty() || (p - line.back()).norm() > 1e-12 * (1 + p.norm())) line.push_back(p);
  if (line.size() < 2) throw InvalidInput("the curve has no length to sweep a tube along");
  const std::size_t n = line.size();
  std::vector<Vec3d> tangent(n);
  for (std::size_t i = 0; i < n; ++i)
    tangent[i] = (line[std::min(i + 1, n - 1)] - line[i == 0 ? 0 : i - 1]).normalized();
  // A first normal perpendicular to the first tangent, then parallel transport.
  Vec3d normal = tangent[0].unitOrthogonal();
  Mesh m;
  for (std::size_t i = 0; i < n; ++i) {
    if (i > 0) {
      const Vec3d projected = normal - normal.dot(tangent[i]) * tangent[i];
      if (projected.norm() > 1e-9) normal = projected.normalized();
      else normal = tangent[i].unitOrthogonal();
    }
    const Vec3d binormal = tangent[i].cross(normal);
    for (int j = 0; j < segments; ++j) {
      const double a = 2 * std::numbers::pi * j / segments;
      m.positions.push_back((line[i] + radius * (std::cos(a) * normal + std::sin(a) * binormal)).cast<float>());
    }
  }
  const Index S = Index(segments);
  auto ring = [&](std::size_t i, int j) { return Index(i) * S + Index((j + segments) % segments); };
  for (std::size_t i = 0; i + 1 < n; ++i)
    for (int j = 0; j < segments; ++j) m.add_face({ring(i, j), ring(i, j + 1), ring(i + 1, j + 1), ring(i + 1, j)});
  const Index start = Index(m.positions.size()), end = start + 1;
  m.positions.push_back(line.front().cast<float>());
  m.positions.push_back(line.back().cast<float>());
  for (int j = 0; j < segments; ++j) {
    m.add_face({start, ring(0, j + 1), ring(0, j)});
    m.add_face({end, ring(n - 1, j), ring(n - 1, j + 1)});
  }
  return m;
}

namespace {

void check(bool ok, const std::string& message) {
  if (!ok) throw InvalidInput(message);
}

double polyline_length(const std::vector<Vec3d>& p) {
  double l = 0;
  for (std::size_t i = 1; i < p.size(); ++i) l += (p[i] - p[i - 1]).norm();
  return l;
}

// Hermite segment k as its Bézier control polygon.
std::array<Vec3d, 4> hermite_as_bezier(const CurveOptions& o, std::size_t k) {
  const Vec3d &p0 = o.points[k], &p1 = o.points[k + 1], &m0 = o.tangents[k], &m1 = o.tangents[k + 1];
  return {p0, p0 + m0 / 3, p1 - m1 / 3, p1};
}

}  // namespace

Mesh make_curve(const CurveOptions& o, CurveReport* report) {
  const std::size_t n = o.points.size();
  for (std::size_t i = 0; i < n; ++i) check(o.points[i].allFinite(), "points/" + std::to_string(i) + " is not finite");
  for (std::size_t i = 0; i < o.tangents.size(); ++i)
    check(o.tangents[i].allFinite(), "tangents/" + std::to_string(i) + " is not finite");
  switch (o.kind) {
    case Kind::Bezier:
      check(n >= 2 && n <= 256, "a Bezier curve needs 2 to 256 points, got " + std::to_string(n));
      break;
    case Kind::Hermite:
      check(n >= 2, "a Hermite curve needs at least 2 points, got " + std::to_string(n));
      check(o.tangents.size() == n, "a Hermite curve needs one tangent per point: " + std::to_string(n) +
                                        " points, " + std::to_string(o.tangents.size()) + " tangents");
      break;
    case Kind::BSpline:
      check(n >= 4, "a cubic B-spline needs at least 4 points, got " + std::to_string(n));
      break;
  }
  check(o.samples >= 2 && o.samples <= 10'000'000, "samples must be between 2 and 10000000");
  check(o.levels >= 0 && o.levels <= 16, "levels must be between 0 and 16");
  if (o.method == Method::Subdivide)
    check(std::ldexp(double(n), o.levels) <= 1e7, "levels: the refined polygon would exceed 10 million points");
  check(std::isfinite(o.tube_radius) && o.tube_radius >= 0, "tube_radius must be a non-negative number");
  check(o.tube_segments >= 3 && o.tube_segments <= 256, "tube_segments must be between 3 and 256");

  CurveReport r;
  std::vector<Vec3d> line;
  // The basis-sum check over the evaluation samples (and de Casteljau against Bernstein).
  auto check_basis = [&](double t) {
    double sum = 0;
    if (o.kind == Kind::Bezier) {
      for (std::size_t i = 0; i < n; ++i) sum += bernstein(int(n) - 1, int(i), t);
    } else if (o.kind == Kind::Hermite) {
      const auto h = hermite_basis(t);
      sum = h[0] + h[2];
    } else {
      for (long i = std::max(0L, long(std::floor(t)) - 1); i <= std::min(long(n) - 1, long(std::floor(t)) + 2); ++i)
        sum += bspline_basis(t - double(i));
    }
    r.basis_sum_max_error = std::max(r.basis_sum_max_error, std::abs(sum - 1));
  };

  const std::size_t samples = std::size_t(o.samples);
  if (o.method == Method::Evaluate) {
    line.reserve(samples);
    for (std::size_t s = 0; s < samples; ++s) {
      const double u = double(s) / double(samples - 1);
      if (o.kind == Kind::Bezier) {
        const Vec3d p = bezier_bernstein(o.points, u);
        r.casteljau_max_difference = std::max(r.casteljau_max_difference, (bezier_de_casteljau(o.points, u) - p).norm());
        line.push_back(p);
        check_basis(u);
      } else if (o.kind == Kind::Hermite) {
        const double g = u * double(n - 1);
        const std::size_t k = std::min(std::size_t(g), n - 2);
        const double t = g - double(k);
        line.push_back(hermite(o.points[k], o.tangents[k], o.points[k + 1], o.tangents[k + 1], t));
        check_basis(t);
      } else {
        const double t = 1 + u * double(n - 3);
        line.push_back(bspline_evaluate(o.points, t));
        check_basis(t);
      }
    }
  } else {
    // The basis-sum check still runs over `samples` parameters of the curve.
    for (std::size_t s = 0; s < samples; ++s) {
      const double u = double(s) / double(samples - 1);
      check_basis(o.kind == Kind::BSpline ? 1 + u * double(n - 3) : u);
    }
    if (o.kind == Kind::Bezier) {
      line = bezier_subdivide(o.points, o.levels);
      // Polygon point j of 2^levels pieces of degree d sits near t = j / (d 2^levels).
      const double d = double(n - 1), pieces = std::ldexp(1.0, o.levels);
      for (std::size_t j = 0; j < line.size(); ++j)
        r.limit_max_distance = std::max(r.limit_max_distance, (line[j] - bezier_de_casteljau(o.points, double(j) / (d * pieces))).norm());
    } else if (o.kind == Kind::Hermite) {
      for (std::size_t k = 0; k + 1 < n; ++k) {
        const auto b = hermite_as_bezier(o, k);
        const auto piece = bezier_subdivide(b, o.levels);
        line.insert(line.end(), piece.begin() + (line.empty() ? 0 : 1), piece.end());
        const double pieces = std::ldexp(1.0, o.levels);
        for (std::size_t j = 0; j < piece.size(); ++j)
          r.limit_max_distance = std::max(r.limit_max_distance, (piece[j] - bezier_cubic(b, double(j) / (3 * pieces))).norm());
      }
    } else {
      line = o.points;
      for (int l = 0; l < o.levels; ++l) line = bspline_refine(line);
      for (std::size_t j = 0; j < line.size(); ++j) {
        const double t = bspline_refined_parameter(j, o.levels);
        if (t < 1 || t > double(n) - 2) continue;
        r.limit_max_distance = std::max(r.limit_max_distance, (line[j] - bspline_evaluate(o.points, t)).norm());
      }
    }
  }
  r.points_out = line.size();
  r.length = polyline_length(line);
  if (report) *report = r;

  if (o.tube_radius > 0) return sweep_tube(line, o.tube_radius, o.tube_segments);
  Mesh m;
  m.positions.reserve(line.size());
  for (const auto& p : line) m.positions.push_back(p.cast<float>());
  auto& strip = m.polylines.emplace_back(line.size());
  for (std::size_t i = 0; i < line.size(); ++i) strip[i] = Index(i);
  return m;
}

}  // namespace facet::curves
