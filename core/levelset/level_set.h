#pragma once
// Level sets: a signed distance φ sampled on a regular grid (inside negative), stored in
// blocks of 8³ samples. In narrow-band mode only the blocks within `band` voxels of the zero
// set hold values (the rest keep just their sign), so memory and work follow the surface's
// area; in dense mode every block is active. The operations are the classic PDEs of Osher
// and Fedkiw's book, each with its stability bound:
//
//   φ_t + F|∇φ| = 0        dilate (F = 1), erode (F = −1), morph (F from the target's φ):
//                          Godunov upwind differences, Δt = 0.45 h / max|F| (CFL)
//   φ_t = κ|∇φ|            mean curvature flow, κ = ∇·(∇φ/|∇φ|): central differences,
//                          Δt = 0.9 h²/6 (the parabolic bound in 3-D); a sphere follows
//                          r(t)² = r₀² − 4t
//   φ_t + v·∇φ = 0         advection: semi-Lagrangian, a midpoint (RK2) backtrace and
//                          tricubic interpolation, Δt = h / max|v| over the band
//   φ_t + S(φ₀)(|∇φ|−1)=0  reinitialisation, Godunov upwind with Russo and Smereka's subcell
//                          fix next to the interface so the zero set does not move;
//                          Δt = 0.45 h
//
// In narrow-band mode the band follows the front: after each stretch of motion short enough
// to stay inside it, blocks near the zero set (and their neighbours) are activated, blocks
// far from it dropped, and φ reinitialised away from the zero set so it stays a distance
// (the samples within two voxels of it keep their values, so upkeep never moves the surface).

#include <algorithm>
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/implicit/marching_cubes.h"
#include "core/implicit/scene.h"
#include "core/mesh/mesh.h"
#include "core/mesh/progress.h"

namespace facet::levelset {

constexpr int kBlock = 8;  //!< samples per block side
constexpr int kBlockVoxels = kBlock * kBlock * kBlock;
constexpr int kBlockRows = kBlock * kBlock;  //!< rows of kBlock samples along x in a block
//! Sample (i, j, k)'s place in its block.
inline int local_index(int i, int j, int k) { return ((k & 7) * kBlock + (j & 7)) * kBlock + (i & 7); }

class LevelSet {
 public:
  //! An empty level set (everything outside) over `grid`; `band` is the half-width of the
  //! narrow band in voxels (≥ 2), or 0 for a dense grid.
  LevelSet(const implicit::Grid& grid, int band);

  const implicit::Grid& grid() const { return grid_; }
  double spacing() const { return grid_.spacing; }
  bool dense() const { return band_ == 0; }
  int band() const { return band_; }
  //! |φ| beyond the band (narrow band: band·h; dense: unbounded).
  float background() const { return background_; }

  //! φ at sample (i, j, k); indices outside the grid are clamped (zero-gradient walls).
  float at(int i, int j, int k) const {
    i = std::clamp(i, 0, grid_.samples[0] - 1);
    j = std::clamp(j, 0, grid_.samples[1] - 1);
    k = std::clamp(k, 0, grid_.samples[2] - 1);
    return block_value(block_index(i >> 3, j >> 3, k >> 3), std::size_t(local_index(i, j, k)));
  }
  //! φ at a point, trilinear between samples.
  double sample(const Vec3d& p) const;
  //! φ at a point, tricubic (Catmull–Rom) between samples.
  double sample_cubic(const Vec3d& p) const;

  std::size_t active_blocks() const { return blocks_.size(); }
  std::size_t total_blocks() const { return table_.size(); }
  std::size_t active_voxels() const { return blocks_.size() * kBlockVoxels; }
  std::size_t memory_bytes() const;

  //! Sets φ from `field` (a scene): samples the blocks that can hold its surface, then
  //! reinitialises so φ is a distance near the zero set.
  void set_from(const implicit::Node& field, Progress& progress);

  //! Sets φ to the signed distance to a triangle mesh: the exact distance to the nearest
  //! triangle at every sample of the band (so no extension step is needed: the band is all
  //! exact), inside where the generalised winding number is above ½ (a mesh with small
  //! holes, like the scanned bunny, still gets a closed inside, the zero set capping each
  //! hole where the winding number crosses ½). Inactive blocks take the sign at their centre.
  //! A dense grid holds exact distances out to 24 voxels and ±24 voxels beyond.
  void set_from_mesh(const Mesh& mesh, Progress& progress);

  //! Moves the surface along its normal by `distance` (> 0 outward, < 0 inward).
  struct StepReport {
    double dt = 0;
    int steps = 0;
  };
  StepReport offset(double distance, Progress& progress);
  //! Mean curvature flow for `steps` steps, or for `time` when steps is 0.
  StepReport mean_curvature_flow(int steps, double time, Progress& progress);
  //! Advection by `velocity(p)` (model units per unit time) for `time`; `max_speed` bounds |v|.
  StepReport advect(const std::function<Vec3d(const Vec3d&)>& velocity, double max_speed, double time, Progress& progress);
  //! Advection for one step of a simulation that owns the clock (the fluid's free surface):
  //! `dt` is split by `max_speed` into steps that move the front at most (band − 1) voxels
  //! (three at band 4; one when dense), and the band is rebuilt only once the front has
  //! moved that far since the last rebuild, not at the end of every call.
  //! `cubic`: resample tricubic (less smearing) rather than trilinear (a quarter the cost).
  //! `at_sample`, where given, is the same velocity at sample (i, j, k), cheaper there than
  //! the general `velocity` (the fluid's cell centres).
  void advect_step(const std::function<Vec3d(const Vec3d&)>& velocity, double max_speed, double dt, Progress& progress,
                   bool cubic = true, const std::function<Vec3d(int, int, int)>* at_sample = nullptr);
  //! Moves the surface toward the zero set of `target` (speed −φ_target, clamped to the band).
  StepReport morph(const implicit::Node& target, double time, Progress& progress);
  //! Reinitialisation: `iterations` pseudo-time steps of Δt = 0.45 h.
  StepReport reinitialize(int iterations, Progress& progress);
  //! CSG with a scene: φ = min(φ, f), max(φ, f) or max(φ, −f), then reinitialised.
  enum class Csg { Union, Intersection, Difference };
  void csg(Csg op, const implicit::Node& field, Progress& progress);

  //! Volume inside (a one-voxel smeared Heaviside), model units³.
  double volume() const;
  //! Mean |‖∇φ‖ − 1| over the samples within band − 1 voxels of the zero set.
  double gradient_error() const;

  //! φ on the plane where coordinate `axis` (0 x, 1 y, 2 z) is `position`, as an image of
  //! `scale` pixels per voxel: a diverging colour map (blue inside, white at the surface, red
  //! outside, saturated at the band's edge, or at the plane's largest |φ| when dense) with
  //! the zero contour drawn black. Image x runs along axis + 1, image y down axis + 2.
  struct Slice {
    int width = 0, height = 0;
    std::vector<std::uint8_t> rgba;  //!< sRGB, rows top to bottom
    //! The plane's corners in model units: top-left, top-right, bottom-right, bottom-left.
    std::array<Vec3d, 4> corners;
    double range = 0;                //!< |φ| at full colour
  };
  Slice slice(int axis, double position, int scale) const;

  //! The zero level set by marching cubes (normals from φ's gradient).
  Mesh extract(Progress& progress, implicit::ExtractStats* stats = nullptr) const;

 private:
  //! Whether block (bi, bj, bk) can hold `field`'s surface (always, when the field is no
  //! distance bound); `centre_value` is the field at the block's centre.
  bool may_hold_surface(const implicit::Node& field, int bi, int bj, int bk, double& centre_value) const;
  std::size_t block_index(int bi, int bj, int bk) const {
    return (std::size_t(bk) * nb_[1] + bj) * nb_[0] + bi;
  }
  //! φ at place `local` of block b: stored, or the block's side of the band when inactive.
  float block_value(std::size_t b, std::size_t local) const {
    const std::int32_t slot = table_[b];
    return slot < 0 ? sign_[b] * background_ : data_[std::size_t(slot) * kBlockVoxels + local];
  }
  //! φ at sample (i + dx, j + dy, k + dz), for the active sample (i, j, k) in `slot`: read
  //! in place when the neighbour is in the same block and the grid, else by at().
  template <int dx, int dy, int dz>
  float near(int i, int j, int k, std::size_t slot) const {
    const int l = int(slot & (kBlockVoxels - 1));
    const int lx = l & 7, ly = l >> 3 & 7, lz = l >> 6;
    if (lx + dx >= 0 && lx + dx < kBlock && ly + dy >= 0 && ly + dy < kBlock && lz + dz >= 0 && lz + dz < kBlock &&
        i + dx >= 0 && i + dx < grid_.samples[0] && j + dy >= 0 && j + dy < grid_.samples[1] && k + dz >= 0 &&
        k + dz < grid_.samples[2])
      return data_[std::size_t(std::ptrdiff_t(slot) + dx + kBlock * dy + kBlock * kBlock * dz)];
    return at(i + dx, j + dy, k + dz);
  }
  //! A sample's neighbourhood in a copy of its block padded by H samples on every side (see
  //! gather): at<dx, dy, dz>() is φ at (i + dx, j + dy, k + dz) as at() gives it, read with
  //! fixed strides and no test for the block's or the grid's edges.
  template <int H>
  struct Stencil {
    static constexpr int kWidth = kBlock + 2 * H, kVolume = kWidth * kWidth * kWidth;
    const float* centre;
    template <int dx, int dy, int dz>
    float at() const {
      static_assert(dx >= -H && dx <= H && dy >= -H && dy <= H && dz >= -H && dz <= H);
      return centre[dx + kWidth * (dy + kWidth * dz)];
    }
  };
  //! Block `s`'s samples and the H layers around it, (kBlock + 2H)³ values, x fastest, as
  //! at() gives them: from the neighbouring blocks, the band's edge value where those are
  //! inactive, clamped at the grid's walls.
  //! Only the rows that stencils at `mask`'s samples read are filled (all: an empty mask).
  template <int H> void gather(std::size_t s, float* out, const std::vector<std::uint8_t>& mask) const;
  //! The backward (a) and forward (b) differences of φ along each axis at a sample whose
  //! value is c: the upwind schemes' stencil, undivided by h.
  template <int H>
  static void one_sided(const Stencil<H>& st, double c, double a[3], double b[3]) {
    a[0] = c - st.template at<-1, 0, 0>(), a[1] = c - st.template at<0, -1, 0>(), a[2] = c - st.template at<0, 0, -1>();
    b[0] = st.template at<1, 0, 0>() - c, b[1] = st.template at<0, 1, 0>() - c, b[2] = st.template at<0, 0, 1>() - c;
  }
  //! Runs f(i, j, k, slot) for every active sample, blocks in parallel.
  template <class F> void for_each_active(F&& f) const;
  //! f(i, j, k, slot, stencil) for every live sample (all of them where live_ is empty),
  //! with its neighbourhood out to H samples, blocks in parallel.
  template <int H, class F> void for_each_live(F&& f) const;
  //! The samples of the block row starting at `first` that `mask` holds (bit x: sample
  //! first + x; all of them where the mask is empty), and whether it holds none of block s.
  //! Masks (live_, reinit_mask_) have one byte per block row.
  static unsigned row_bits(const std::vector<std::uint8_t>& mask, std::size_t first) {
    return mask.empty() ? 0xffu : mask[first / kBlock];
  }
  static bool idle(const std::vector<std::uint8_t>& mask, std::size_t s);
  //! One explicit step computed from the current values into the spare buffer (clamped to
  //! the band), then swapped; returns how far the zero set moved at most. `update(i, j, k,
  //! φ, slot)` gives a sample's new value.
  template <class F> double step(F&& update);
  //! The same for a scheme that reads the sample's neighbours out to one sample (offset,
  //! morph, curvature flow, reinitialisation): `update(i, j, k, φ, slot, stencil)`. Such a
  //! scheme moves values only near the front, so samples outside `mask` (live_, or a
  //! narrower one) are left as they are. `synced`: the spare buffer holds them already, as
  //! after a step over the same mask with nothing else changing φ since; they are not copied.
  template <class F> double stencil_step(F&& update, const std::vector<std::uint8_t>& mask, bool synced = false);
  //! A local motion (offset, morph, curvature flow): live_ marked for the band's motion
  //! budget, `steps` stencil steps of `update` over it, and the band rebuilt whenever the front
  //! may have moved that far and after the last step. `trim()` runs after each marking for
  //! steps that follow (an offset drops the samples that cannot move).
  template <class F, class Trim>
  void move_front(int steps, const char* stage, Progress& progress, F&& update, Trim&& trim);
  //! live_: the samples within a voxel more than `motion` (a motion budget, model units; 0:
  //! the band) per axis of one whose |φ| is below the band's edge value. Between two band
  //! rebuilds the front moves less than that, so under a local scheme the others keep the
  //! edge value. Marked at each rebuild and at the start of each local operation; empty when
  //! dense.
  void mark_live(double motion);
  //! One semi-Lagrangian step (RK2 backtrace, tricubic or trilinear); returns the front's motion.
  double advect_once(const std::function<Vec3d(const Vec3d&)>& velocity, double dt, bool cubic = true,
                     const std::function<Vec3d(int, int, int)>* at_sample = nullptr);
  //! How far the front may move between two band rebuilds. Local schemes (offset, morph,
  //! curvature flow): band − 1 voxels. The band's clamp at its edge disturbs φ there, and
  //! under an upwind scheme at the CFL step those errors travel along the characteristics,
  //! outward with the front, not toward it: on the CSG scene an erosion by 8 voxels at 128³
  //! agreed with the dense grid within 0.05 voxel this way, and within 1.25 voxels with
  //! rebuilds twice as often (each rebuild's reinitialisation disturbs too; a sphere's
  //! curvature flow also keeps a smaller gradient error so). Semi-Lagrangian advection keeps
  //! half that: with band − 1, the full-turn rotation test lost 2.6% of its volume, not < 2%.
  double motion_budget(bool local = false) const {
    return dense() ? 1e30 : (local ? 1.0 : 0.5) * (band_ - 1) * grid_.spacing;
  }
  //! The motion to mark live_ for at the band's upkeep after an operation's last step: none
  //! follows (the next operation marks its own), so live_ only has to hold what the
  //! upkeep's reinitialisation changes, the samples within a voxel of those below the band's
  //! edge value (and a voxel more).
  double settled() const { return 0.5 * grid_.spacing; }
  double reinit_update(std::size_t slot, double c, const Stencil<1>& st) const;
  //! Narrow band: activates blocks near the zero set and their neighbours, drops the rest,
  //! and reinitialises. Dense: reinitialises only.
  //! `motion` > 0: upkeep after a stretch of motion from a distance field (fewer iterations
  //! will do), before another of up to `motion` (model units), for which live_ is marked.
  void rebuild_band(Progress& progress, double motion = 0);
  //! Pseudo-time steps of the reinitialisation PDE. With `subcell`, the samples next to the
  //! zero set move to their Russo–Smereka distance estimate; without, those within two voxels
  //! keep their values
  //! (the band's upkeep between motion steps, which must not move the surface at all).
  //! `fresh`, per active block, marks those just activated, whose samples are never kept.
  void reinit_iterations(int iterations, Progress* progress, bool subcell, const std::vector<char>* fresh = nullptr);
  void clamp_to_band();

  implicit::Grid grid_;
  int band_;
  float background_;
  std::vector<float> edge_blocks_;  // a block of −background_, then one of +background_ (see gather)
  std::array<int, 3> nb_{};                    // blocks per axis
  std::vector<std::int32_t> table_;            // block → slot in blocks_, or −1
  std::vector<std::int8_t> sign_;              // inactive block: −1 inside, +1 outside
  std::vector<std::array<int, 3>> blocks_;     // active blocks' coordinates
  std::vector<float> data_, spare_;            // active blocks' samples, kBlockVoxels each
  // A reinitialisation's S(φ₀) or subcell-fix distance per sample (see reinit_iterations),
  // which samples have the latter, and which it updates (masks like live_).
  std::vector<float> reinit_value_;
  std::vector<std::uint8_t> reinit_pinned_, reinit_mask_;
  std::vector<std::uint8_t> live_, live_scratch_;    // see mark_live: bit x of byte (block, row y + 8z)
  double pending_motion_ = 0;  // front motion since the last band rebuild (advect_step)
};

//! Named velocity fields for the advect operation.
struct Velocity {
  std::function<Vec3d(const Vec3d&)> field;
  double max_speed = 0;
};
Velocity constant_velocity(const Vec3d& v);
//! Rigid rotation about `axis` through `center`, `degrees_per_time` degrees per unit time.
Velocity rotation_velocity(const Vec3d& center, const Vec3d& axis, double degrees_per_time, const BoundingBox& domain);
//! A vortex about `axis` through `center`: speed strength·r·exp(−r²/radius²) (a test field
//! that shears shapes, as in the level-set literature's swirl tests).
Velocity swirl_velocity(const Vec3d& center, const Vec3d& axis, double strength, double radius);

}  // namespace facet::levelset
