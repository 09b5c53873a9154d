#include "core/implicit/scene.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <mutex>
#include <numbers>

#include "core/analysis/distance.h"
#include "core/mesh/errors.h"
#include "core/mesh/mesh.h"

namespace facet::implicit {

namespace {

void require(bool ok, const std::string& message) {
  if (!ok) throw InvalidInput(message);
}

Vec3d unit(const Vec3d& v, const char* what) {
  require(v.allFinite() && v.norm() > 1e-12, std::string(what) + " must be a non-zero vector");
  return v.normalized();
}

BoundingBox cube_around(const Vec3d& c, double r) {
  BoundingBox b;
  b.add(c - Vec3d::Constant(r));
  b.add(c + Vec3d::Constant(r));
  return b;
}

class Sphere final : public Node {
 public:
  Sphere(const Vec3d& c, double r) : c_(c), r_(r) {}
  double value(const Vec3d& p) const override { return (p - c_).norm() - r_; }
  bool gradient(const Vec3d& p, Vec3d& g) const override {
    const Vec3d d = p - c_;
    const double n = d.norm();
    if (n == 0) return false;
    g = d / n;
    return true;
  }
  bool is_distance_bound() const override { return true; }
  std::optional<BoundingBox> bounds() const override { return cube_around(c_, r_); }
  std::string kind() const override { return "sphere"; }

 private:
  Vec3d c_;
  double r_;
};

class Box final : public Node {
 public:
  Box(const Vec3d& lo, const Vec3d& hi) : c_(0.5 * (lo + hi)), h_(0.5 * (hi - lo)) {}
  double value(const Vec3d& p) const override {
    const Vec3d q = (p - c_).cwiseAbs() - h_;
    return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
  }
  bool is_distance_bound() const override { return true; }
  std::optional<BoundingBox> bounds() const override {
    BoundingBox b;
    b.add(c_ - h_);
    b.add(c_ + h_);
    return b;
  }
  std::string kind() const override { return "box"; }

 private:
  Vec3d c_, h_;
};

// A solid of revolution about an axis, from the signed distance of its cross-section in the
// (radial, axial) plane.
class Revolved : public Node {
 public:
  Revolved(const Vec3d& c, const Vec3d& axis) : c_(c), a_(axis) {}
  bool is_distance_bound() const override { return true; }

 protected:
  Eigen::Vector2d section(const Vec3d& p) const {
    const Vec3d u = p - c_;
    const double h = u.dot(a_);
    return {(u - h * a_).norm(), h};
  }
  Vec3d c_, a_;
};

class Torus final : public Revolved {
 public:
  Torus(const Vec3d& c, double major, double minor, const Vec3d& axis) : Revolved(c, axis), R_(major), r_(minor) {}
  double value(const Vec3d& p) const override {
    const Eigen::Vector2d q = section(p);
    return Eigen::Vector2d(q.x() - R_, q.y()).norm() - r_;
  }
  std::optional<BoundingBox> bounds() const override { return cube_around(c_, R_ + r_); }
  std::string kind() const override { return "torus"; }

 private:
  double R_, r_;
};

class Cylinder final : public Revolved {
 public:
  Cylinder(const Vec3d& c, const Vec3d& axis, double r, double height) : Revolved(c, axis), r_(r), h_(0.5 * height) {}
  double value(const Vec3d& p) const override {
    const Eigen::Vector2d q = section(p);
    if (h_ <= 0) return q.x() - r_;  // infinite
    const Eigen::Vector2d d(q.x() - r_, std::abs(q.y()) - h_);
    return std::min(d.maxCoeff(), 0.0) + d.cwiseMax(0.0).norm();
  }
  std::optional<BoundingBox> bounds() const override {
    if (h_ <= 0) return std::nullopt;
    return cube_around(c_, std::hypot(r_, h_));
  }
  std::string kind() const override { return "cylinder"; }

 private:
  double r_, h_;
};

// Signed distance to a convex polygon (counter-clockwise vertices) in the plane.
double convex_polygon_distance(const std::vector<Eigen::Vector2d>& v, const Eigen::Vector2d& q) {
  double d = 1e300;
  bool inside = true;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const Eigen::Vector2d a = v[i], b = v[(i + 1) % v.size()], e = b - a, w = q - a;
    const double t = std::clamp(w.dot(e) / e.squaredNorm(), 0.0, 1.0);
    d = std::min(d, (w - t * e).norm());
    if (e.x() * w.y() - e.y() * w.x() < 0) inside = false;
  }
  return inside ? -d : d;
}

class Cone final : public Revolved {
 public:
  Cone(const Vec3d& c, const Vec3d& axis, double r, double h) : Revolved(c, axis), r_(r), h_(h) {
    section_ = {{-r, 0}, {r, 0}, {0, h}};
  }
  double value(const Vec3d& p) const override { return convex_polygon_distance(section_, section(p)); }
  std::optional<BoundingBox> bounds() const override { return cube_around(c_ + 0.5 * h_ * a_, std::hypot(r_, 0.5 * h_) + 0.5 * h_); }
  std::string kind() const override { return "cone"; }

 private:
  double r_, h_;
  std::vector<Eigen::Vector2d> section_;
};

class Plane final : public Node {
 public:
  Plane(const Vec3d& n, double offset) : n_(n), d_(offset) {}
  double value(const Vec3d& p) const override { return n_.dot(p) - d_; }
  bool gradient(const Vec3d&, Vec3d& g) const override {
    g = n_;
    return true;
  }
  bool is_distance_bound() const override { return true; }
  std::string kind() const override { return "plane"; }

 private:
  Vec3d n_;
  double d_;
};

class Quadric final : public Node {
 public:
  explicit Quadric(const Eigen::Matrix4d& q) : q_(0.5 * (q + q.transpose())) {}
  double value(const Vec3d& p) const override {
    const Eigen::Vector4d x = p.homogeneous();
    return x.dot(q_ * x);
  }
  bool gradient(const Vec3d& p, Vec3d& g) const override {
    g = 2.0 * (q_ * p.homogeneous()).head<3>();
    return true;
  }
  // Bounded when it is an ellipsoid: (p − c)ᵀ A (p − c) < −k with A positive definite.
  std::optional<BoundingBox> bounds() const override {
    const Eigen::Matrix3d a = q_.topLeftCorner<3, 3>();
    Eigen::LLT<Eigen::Matrix3d> llt(a);
    if (llt.info() != Eigen::Success) return std::nullopt;
    const Vec3d c = -llt.solve(q_.topRightCorner<3, 1>());
    const double k = value(c);
    if (!(k < 0)) return std::nullopt;
    const Eigen::Matrix3d inv = llt.solve(Eigen::Matrix3d::Identity());
    BoundingBox b;
    const Vec3d ext(std::sqrt(-k * inv(0, 0)), std::sqrt(-k * inv(1, 1)), std::sqrt(-k * inv(2, 2)));
    b.add(c - ext);
    b.add(c + ext);
    return b;
  }
  std::string kind() const override { return "quadric"; }
  const Eigen::Matrix4d& matrix() const { return q_; }

 private:
  Eigen::Matrix4d q_;
};

class Gyroid final : public Node {
 public:
  explicit Gyroid(double s) : s_(s) {}
  double value(const Vec3d& p) const override {
    const Vec3d q = s_ * p;
    return std::sin(q.x()) * std::cos(q.y()) + std::sin(q.y()) * std::cos(q.z()) + std::sin(q.z()) * std::cos(q.x());
  }
  bool gradient(const Vec3d& p, Vec3d& g) const override {
    const Vec3d q = s_ * p;
    const double sx = std::sin(q.x()), cx = std::cos(q.x()), sy = std::sin(q.y()), cy = std::cos(q.y()),
                 sz = std::sin(q.z()), cz = std::cos(q.z());
    g = s_ * Vec3d(cx * cy - sz * sx, -sx * sy + cy * cz, -sy * sz + cz * cx);
    return true;
  }
  std::string kind() const override { return "gyroid"; }

 private:
  double s_;
};

// The signed distance to a mesh: the hierarchy is built from the triangles on first use.
class MeshDistance final : public Node {
 public:
  MeshDistance(std::function<std::shared_ptr<const Mesh>()> load, const BoundingBox& box) : load_(std::move(load)), box_(box) {}
  double value(const Vec3d& p) const override {
    const WindingNumber& h = hierarchy();
    const double d = h.distance(p);
    return h(p) > 0.5 ? -d : d;
  }
  bool is_distance_bound() const override { return true; }
  std::optional<BoundingBox> bounds() const override { return box_; }
  std::string kind() const override { return "mesh"; }

 private:
  const WindingNumber& hierarchy() const {
    std::call_once(once_, [this] {
      hierarchy_ = std::make_unique<WindingNumber>(triangle_soup(*load_()));
    });
    return *hierarchy_;
  }
  std::function<std::shared_ptr<const Mesh>()> load_;
  BoundingBox box_;
  mutable std::once_flag once_;
  mutable std::unique_ptr<WindingNumber> hierarchy_;
};

class Transform final : public Node {
 public:
  Transform(NodePtr child, const Eigen::Matrix4d& m) : child_(std::move(child)), m_(m), inv_(m.inverse()) {
    const Eigen::Matrix3d lin = m.topLeftCorner<3, 3>();
    // The smallest singular value: the root of the smallest eigenvalue of LᵀL.
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(lin.transpose() * lin, Eigen::EigenvaluesOnly);
    sigma_ = std::sqrt(std::max(0.0, es.eigenvalues()(0)));
  }
  double value(const Vec3d& p) const override { return sigma_ * child_->value((inv_ * p.homogeneous()).head<3>()); }
  bool gradient(const Vec3d& p, Vec3d& g) const override {
    Vec3d gc;
    if (!child_->gradient((inv_ * p.homogeneous()).head<3>(), gc)) return false;
    g = sigma_ * inv_.topLeftCorner<3, 3>().transpose() * gc;
    return true;
  }
  bool is_distance_bound() const override { return child_->is_distance_bound(); }
  std::optional<BoundingBox> bounds() const override {
    const auto b = child_->bounds();
    if (!b) return std::nullopt;
    BoundingBox out;
    for (int i = 0; i < 8; ++i) {
      const Vec3d corner((i & 1) ? b->max.x() : b->min.x(), (i & 2) ? b->max.y() : b->min.y(), (i & 4) ? b->max.z() : b->min.z());
      out.add((m_ * corner.homogeneous()).head<3>());
    }
    return out;
  }
  std::string kind() const override { return "transform(" + child_->kind() + ")"; }
  const NodePtr& child() const { return child_; }
  const Eigen::Matrix4d& matrix() const { return m_; }

 private:
  NodePtr child_;
  Eigen::Matrix4d m_, inv_;
  double sigma_ = 1;
};

enum class Op { Union, Intersection, Difference };

// The value of child i for an operator: differences negate all children but the first.
inline double signed_child(Op op, std::size_t i, double v) { return op == Op::Difference && i > 0 ? -v : v; }

class Csg final : public Node {
 public:
  Csg(Op op, std::vector<NodePtr> c) : op_(op), c_(std::move(c)) {}
  double value(const Vec3d& p) const override { return pick(p).second; }
  bool gradient(const Vec3d& p, Vec3d& g) const override {
    const std::size_t i = pick(p).first;
    if (!c_[i]->gradient(p, g)) return false;
    if (op_ == Op::Difference && i > 0) g = -g;
    return true;
  }
  bool is_distance_bound() const override {
    return std::all_of(c_.begin(), c_.end(), [](const NodePtr& n) { return n->is_distance_bound(); });
  }
  std::optional<BoundingBox> bounds() const override { return combined_bounds(op_, c_, 0.0); }
  std::string kind() const override { return op_ == Op::Union ? "union" : op_ == Op::Intersection ? "intersection" : "difference"; }

  // Union: of all boxes (unbounded if any is); intersection: of the bounded ones; difference:
  // the first child's. `pad` widens a union (a blend's reach).
  static std::optional<BoundingBox> combined_bounds(Op op, const std::vector<NodePtr>& c, double pad) {
    if (op == Op::Difference) return c.front()->bounds();
    std::optional<BoundingBox> out;
    for (const auto& n : c) {
      const auto b = n->bounds();
      if (op == Op::Union) {
        if (!b) return std::nullopt;
        if (!out) out = BoundingBox{};
        out->add(b->min);
        out->add(b->max);
      } else if (b) {
        if (!out) out = b;
        out->min = out->min.cwiseMax(b->min);
        out->max = out->max.cwiseMin(b->max);
      }
    }
    if (out && op == Op::Union) {
      out->min -= Vec3d::Constant(pad);
      out->max += Vec3d::Constant(pad);
    }
    if (out && out->empty()) {  // an empty intersection: a degenerate box at its corner
      out->max = out->min;
    }
    return out;
  }

 private:
  std::pair<std::size_t, double> pick(const Vec3d& p) const {
    std::size_t best = 0;
    double v = signed_child(op_, 0, c_[0]->value(p));
    for (std::size_t i = 1; i < c_.size(); ++i) {
      const double w = signed_child(op_, i, c_[i]->value(p));
      if (op_ == Op::Union ? w < v : w > v) {
        v = w;
        best = i;
      }
    }
    return {best, v};
  }
  Op op_;
  std::vector<NodePtr> c_;
};

class Blend final : public Node {
 public:
  Blend(Op op, double p, std::vector<NodePtr> c) : op_(op), p_(p), c_(std::move(c)) {}
  // Union: −(1/p) log Σ e^{−p fᵢ}; intersection and difference: (1/p) log Σ e^{p gᵢ}.
  double value(const Vec3d& x) const override {
    double values[kMaxStack];
    std::vector<double> heap;
    double* v = c_.size() <= kMaxStack ? values : (heap.resize(c_.size()), heap.data());
    return combine(x, v);
  }
  bool gradient(const Vec3d& x, Vec3d& g) const override {
    std::vector<double> v(c_.size());
    const double f = combine(x, v.data());
    g.setZero();
    const double s = op_ == Op::Union ? -p_ : p_;
    for (std::size_t i = 0; i < c_.size(); ++i) {
      Vec3d gi;
      if (!c_[i]->gradient(x, gi)) return false;
      if (op_ == Op::Difference && i > 0) gi = -gi;
      g += std::exp(s * (v[i] - f)) * gi;  // softmax weights
    }
    return true;
  }
  bool is_distance_bound() const override {
    return std::all_of(c_.begin(), c_.end(), [](const NodePtr& n) { return n->is_distance_bound(); });
  }
  std::optional<BoundingBox> bounds() const override {
    return Csg::combined_bounds(op_, c_, std::log(double(c_.size())) / p_);
  }
  std::string kind() const override { return "blend"; }

 private:
  static constexpr std::size_t kMaxStack = 16;
  double combine(const Vec3d& x, double* v) const {
    const double s = op_ == Op::Union ? -p_ : p_;
    double m = -1e300;
    for (std::size_t i = 0; i < c_.size(); ++i) {
      v[i] = signed_child(op_, i, c_[i]->value(x));
      m = std::max(m, s * v[i]);
    }
    double sum = 0;
    for (std::size_t i = 0; i < c_.size(); ++i) sum += std::exp(s * v[i] - m);
    return (m + std::log(sum)) / s;
  }
  Op op_;
  double p_;
  std::vector<NodePtr> c_;
};

void check_children(const std::vector<NodePtr>& c, const char* what, std::size_t min) {
  require(c.size() >= min, std::string(what) + " needs at least " + std::to_string(min) + " children");
  for (const auto& n : c) require(n != nullptr, std::string(what) + ": a child is missing");
}

}  // namespace

NodePtr sphere(const Vec3d& center, double radius) {
  require(center.allFinite() && std::isfinite(radius) && radius > 0, "sphere: needs a finite center and a radius > 0");
  return std::make_shared<Sphere>(center, radius);
}

NodePtr box(const Vec3d& min, const Vec3d& max) {
  require(min.allFinite() && max.allFinite() && (max.array() > min.array()).all(), "box: needs min < max on every axis");
  return std::make_shared<Box>(min, max);
}

NodePtr torus(const Vec3d& center, double major, double minor, const Vec3d& axis) {
  require(center.allFinite() && std::isfinite(major) && std::isfinite(minor) && minor > 0 && major > 0,
          "torus: needs a finite center and radii major > 0, minor > 0");
  return std::make_shared<Torus>(center, major, minor, unit(axis, "torus: axis"));
}

NodePtr cylinder(const Vec3d& center, const Vec3d& axis, double radius, double height) {
  require(center.allFinite() && std::isfinite(radius) && radius > 0 && std::isfinite(height) && height >= 0,
          "cylinder: needs a finite center, radius > 0 and height ≥ 0 (0: infinite)");
  return std::make_shared<Cylinder>(center, unit(axis, "cylinder: axis"), radius, height);
}

NodePtr cone(const Vec3d& center, const Vec3d& axis, double radius, double height) {
  require(center.allFinite() && std::isfinite(radius) && radius > 0 && std::isfinite(height) && height > 0,
          "cone: needs a finite center, radius > 0 and height > 0");
  return std::make_shared<Cone>(center, unit(axis, "cone: axis"), radius, height);
}

NodePtr plane(const Vec3d& normal, double offset) {
  require(normal.allFinite() && std::isfinite(offset) && normal.norm() > 1e-12, "plane: needs a non-zero normal and a finite offset");
  return std::make_shared<Plane>(normal.normalized(), offset / normal.norm());
}

NodePtr quadric(const Eigen::Matrix4d& q) {
  require(q.allFinite(), "quadric: the matrix must be finite");
  require((q + q.transpose()).norm() > 0, "quadric: the matrix must not be (anti)symmetric zero");
  return std::make_shared<Quadric>(q);
}

NodePtr mesh_distance(std::function<std::shared_ptr<const Mesh>()> load, const BoundingBox& box) {
  require(static_cast<bool>(load) && !box.empty(), "mesh: the mesh is empty");
  return std::make_shared<MeshDistance>(std::move(load), box);
}

NodePtr gyroid(double scale) {
  require(std::isfinite(scale) && scale > 0, "gyroid: scale must be > 0");
  return std::make_shared<Gyroid>(scale);
}

NodePtr transform(NodePtr child, const Eigen::Matrix4d& m) {
  require(child != nullptr, "transform: the child is missing");
  require(m.allFinite(), "transform: the matrix must be finite");
  require(m.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1)), "transform: the matrix must be affine (last row 0 0 0 1)");
  const double det = m.topLeftCorner<3, 3>().determinant();
  require(std::abs(det) > 1e-12, "transform: the matrix is singular");
  // Folded once: a quadric becomes Q' = M⁻ᵀ Q M⁻¹, and transforms of transforms one matrix.
  if (const auto* q = dynamic_cast<const Quadric*>(child.get())) {
    const Eigen::Matrix4d inv = m.inverse();
    return std::make_shared<Quadric>(inv.transpose() * q->matrix() * inv);
  }
  if (const auto* t = dynamic_cast<const Transform*>(child.get())) return transform(t->child(), m * t->matrix());
  return std::make_shared<Transform>(std::move(child), m);
}

Eigen::Matrix4d affine_matrix(const Vec3d& translate, const Vec3d& rotate_deg, const Vec3d& scale) {
  const Vec3d r = rotate_deg * std::numbers::pi / 180.0;
  Eigen::Affine3d a = Eigen::Affine3d::Identity();
  a.translate(translate);
  a.rotate(Eigen::AngleAxisd(r.z(), Vec3d::UnitZ()) * Eigen::AngleAxisd(r.y(), Vec3d::UnitY()) *
           Eigen::AngleAxisd(r.x(), Vec3d::UnitX()));
  a.scale(scale);
  return a.matrix();
}

NodePtr csg_union(std::vector<NodePtr> children) {
  check_children(children, "union", 1);
  if (children.size() == 1) return children[0];
  return std::make_shared<Csg>(Op::Union, std::move(children));
}
NodePtr csg_intersection(std::vector<NodePtr> children) {
  check_children(children, "intersection", 1);
  if (children.size() == 1) return children[0];
  return std::make_shared<Csg>(Op::Intersection, std::move(children));
}
NodePtr csg_difference(std::vector<NodePtr> children) {
  check_children(children, "difference", 1);
  if (children.size() == 1) return children[0];
  return std::make_shared<Csg>(Op::Difference, std::move(children));
}

NodePtr blend(BlendMode mode, double p, std::vector<NodePtr> children) {
  check_children(children, "blend", 1);
  require(std::isfinite(p) && p > 0, "blend: p must be > 0");
  const Op op = mode == BlendMode::Union ? Op::Union : mode == BlendMode::Intersection ? Op::Intersection : Op::Difference;
  return std::make_shared<Blend>(op, p, std::move(children));
}

Vec3d gradient(const Node& node, const Vec3d& p, double h) {
  Vec3d g;
  if (node.gradient(p, g)) return g;
  for (int i = 0; i < 3; ++i) {
    Vec3d a = p, b = p;
    a[i] += h;
    b[i] -= h;
    g[i] = (node.value(a) - node.value(b)) / (2 * h);
  }
  return g;
}

double mean_curvature(const Node& node, const Vec3d& p, double h) {
  double div = 0;
  for (int i = 0; i < 3; ++i) {
    Vec3d a = p, b = p;
    a[i] += h;
    b[i] -= h;
    const Vec3d ga = gradient(node, a, h), gb = gradient(node, b, h);
    const double na = ga.norm(), nb = gb.norm();
    if (na == 0 || nb == 0) return 0;
    div += (ga[i] / na - gb[i] / nb) / (2 * h);
  }
  return 0.5 * div;
}

}  // namespace facet::implicit
