#pragma once
// Uniform refinement with OpenSubdiv (Far::TopologyRefiner + PrimvarRefiner), as the
// reference data (osd_reference.cpp) and the subdivision benchmark use it: edge-only
// boundary interpolation, positions interpolated level by level.

#include <memory>
#include <vector>

#include <opensubdiv/far/primvarRefiner.h>
#include <opensubdiv/far/topologyDescriptor.h>

#include "core/mesh/mesh.h"

namespace facet::reference {

//! A position as PrimvarRefiner interpolates it, in float (the benchmark) or double (the
//! reference data).
template <class Real>
struct OsdPoint {
  Real p[3];
  void Clear() { p[0] = p[1] = p[2] = 0; }
  void AddWithWeight(const OsdPoint& s, float w) {
    for (int i = 0; i < 3; ++i) p[i] += Real(w) * s.p[i];
  }
};

template <class Real>
struct OsdRefinement {
  using Point = OsdPoint<Real>;
  std::unique_ptr<OpenSubdiv::Far::TopologyRefiner> refiner;  //!< null when OpenSubdiv refused the topology
  std::vector<Point> points;                                  //!< every level's vertices, level 0 first
  //! The vertices of the finest level.
  const Point* finest() const { return points.data() + points.size() - refiner->GetLevel(refiner->GetMaxLevel()).GetNumVertices(); }
};

//! Refines `desc` (whose vertices are `mesh`'s) `levels` times with `scheme`.
template <class Real>
OsdRefinement<Real> osd_refine(const OpenSubdiv::Far::TopologyDescriptor& desc, OpenSubdiv::Sdc::SchemeType scheme, int levels,
                               const Mesh& mesh) {
  using namespace OpenSubdiv;
  Sdc::Options options;
  options.SetVtxBoundaryInterpolation(Sdc::Options::VTX_BOUNDARY_EDGE_ONLY);
  using Factory = Far::TopologyRefinerFactory<Far::TopologyDescriptor>;
  OsdRefinement<Real> r;
  r.refiner.reset(Factory::Create(desc, Factory::Options(scheme, options)));
  if (!r.refiner) return r;
  r.refiner->RefineUniform(Far::TopologyRefiner::UniformOptions(levels));
  r.points.resize(r.refiner->GetNumVerticesTotal());
  for (std::size_t v = 0; v < mesh.num_vertices(); ++v)
    for (int i = 0; i < 3; ++i) r.points[v].p[i] = mesh.positions[v][i];
  Far::PrimvarRefiner primvar(*r.refiner);
  auto* src = r.points.data();
  for (int level = 1; level <= levels; ++level) {
    auto* dst = src + r.refiner->GetLevel(level - 1).GetNumVertices();
    primvar.Interpolate(level, src, dst);
    src = dst;
  }
  return r;
}

}  // namespace facet::reference
