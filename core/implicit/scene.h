#pragma once
// Implicit scenes: a tree of fields f(p), inside where f < 0, shared by the implicit,
// level-set and fluid jobs.
//
// Primitives are exact signed distances where one exists (sphere, box, torus, capped
// cylinder and cone, plane) and algebraic otherwise (a general quadric [p 1] Q [p 1]ᵀ, the
// gyroid). A transform M maps a child: f'(p) = σ · f(M⁻¹ p) with σ the smallest singular
// value of M's linear part, which keeps a distance exact under rigid motions and uniform
// scales and a valid lower bound otherwise; on a quadric the transform is folded into the
// matrix once, Q' = M⁻ᵀ Q M⁻¹, instead of being applied per point. CSG is min / max.
// Super-elliptic blending follows Ricci in density form: each child's density exp(−f) is
// combined as an L^p sum, (Σ e^{−p fᵢ})^{1/p} for a union (and the reciprocal form for an
// intersection), so the field is −(1/p) log Σ e^{−p fᵢ}: smooth, never above the plain
// union, never more than log(n)/p below it, and p → ∞ gives back min / max.
//
// A node whose |f| never exceeds the distance to its zero set (every exact distance, and
// CSG, blends and similarity transforms of them) reports is_distance_bound(); marching
// cubes uses that to skip space far from the surface.

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/mesh/types.h"

namespace facet {
struct Mesh;
}

namespace facet::implicit {

class Node {
 public:
  virtual ~Node() = default;
  virtual double value(const Vec3d& p) const = 0;
  //! The analytic gradient where the node has one; false otherwise.
  virtual bool gradient(const Vec3d& /*p*/, Vec3d& /*g*/) const { return false; }
  //! |value(p)| ≤ the distance from p to the zero set, everywhere (1-Lipschitz).
  virtual bool is_distance_bound() const { return false; }
  //! A box holding the whole inside (value < 0), when it is bounded.
  virtual std::optional<BoundingBox> bounds() const { return std::nullopt; }
  //! The node's kind, e.g. "sphere" or "transform(quadric)".
  virtual std::string kind() const = 0;
};
using NodePtr = std::shared_ptr<const Node>;

// Primitives. Directions need not be unit length; InvalidInput for degenerate parameters.
NodePtr sphere(const Vec3d& center, double radius);
NodePtr box(const Vec3d& min, const Vec3d& max);
NodePtr torus(const Vec3d& center, double major, double minor, const Vec3d& axis);
//! Capped cylinder of `height` centred on `center` along `axis`; height 0: infinite.
NodePtr cylinder(const Vec3d& center, const Vec3d& axis, double radius, double height);
//! Solid cone: a base disc of `radius` at `center`, the apex at center + height·axis.
NodePtr cone(const Vec3d& center, const Vec3d& axis, double radius, double height);
//! The half-space n·p ≤ offset (n normalised).
NodePtr plane(const Vec3d& normal, double offset);
//! [p 1] Q [p 1]ᵀ for a symmetric 4×4 Q (the symmetric part of the given matrix is used).
NodePtr quadric(const Eigen::Matrix4d& q);
//! sin x cos y + sin y cos z + sin z cos x at p·scale (a triply periodic surface).
NodePtr gyroid(double scale);

//! The signed distance to a triangle mesh: exact distance to its faces, negative where the
//! generalised winding number is above ½ (so a mesh with small holes still has an inside).
//! `box` is the mesh's bounding box; the mesh is read by `load` on the first evaluation, so a
//! scene can be parsed and checked without reading it.
NodePtr mesh_distance(std::function<std::shared_ptr<const Mesh>()> load, const BoundingBox& box);

//! An affine transform of `child` (InvalidInput when M is singular or not affine).
NodePtr transform(NodePtr child, const Eigen::Matrix4d& m);
//! The matrix of translate · Rz · Ry · Rx · scale (rotations in degrees about the axes).
Eigen::Matrix4d affine_matrix(const Vec3d& translate, const Vec3d& rotate_deg, const Vec3d& scale);

NodePtr csg_union(std::vector<NodePtr> children);
NodePtr csg_intersection(std::vector<NodePtr> children);
//! The first child minus all the others.
NodePtr csg_difference(std::vector<NodePtr> children);

enum class BlendMode { Union, Intersection, Difference };
//! Super-elliptic blend of exponent p > 0 (larger: sharper).
NodePtr blend(BlendMode mode, double p, std::vector<NodePtr> children);

//! The gradient: analytic where the node has one, else central differences of step h.
Vec3d gradient(const Node& node, const Vec3d& p, double h);
//! Mean curvature div(∇f/|∇f|)/2 from central differences of step h (positive on convex
//! parts of the surface, e.g. 1/r on a sphere of radius r).
double mean_curvature(const Node& node, const Vec3d& p, double h);

}  // namespace facet::implicit
