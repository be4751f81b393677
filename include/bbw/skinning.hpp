// Pose time: sparse per-vertex influences, linear blend skinning (LBS) and dual quaternion
// skinning (DQS, Kavan et al. 2008), in 2D and 3D, float and double, multithreaded; and the
// 2D depth order of the paper (section 5).
//
// Transforms are a Pose (include/bbw/pose.hpp): one Eigen::Affine3d per weight function
// (column of W), acting on rest positions, x' = A x. 2D rigs use the x-y part of A (its
// top-left 2x2 block and the first two entries of its translation).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <new>
#include <vector>

namespace bbw {

using Pose = std::vector<Eigen::Affine3d>;

// Positions in row-major storage (x y [z] of a vertex contiguous): the layout that streams.
template <class Scalar>
using PointsT = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// ---------------------------------------------------------------------------------------
// Continuous top-k truncation of weights W (#V by m): per vertex, negative weights are
// clipped to 0, then the (k+1)-th largest weight t is subtracted from every weight, the
// results are clipped at 0 and renormalised to sum 1. A weight that leaves the top k
// therefore fades out continuously (it reaches 0 exactly when it becomes the (k+1)-th),
// and the truncated weights are a continuous function of W except where the k+1 largest
// weights of a vertex are all equal.
//
//   J  #V by k kept handle indices (columns of W), largest truncated weight first, ties in
//      weight broken by the lower index
//   W  #V by k their weights, each row sums to 1 (to rounding)
//   Slots beyond a vertex's non-zero truncated weights have J = -1 and weight 0; so do
//   vertices with fewer than k non-zero weights (m <= k keeps every weight: t = 0).
//   Ties: weights equal to t become 0, so ties at the boundary drop out together. When the
//   k+1 largest weights of a row are all equal (nothing is left after subtracting t), the
//   first k of them (lowest indices) are kept with equal weights 1/k.
//   max_deviation = max |W_full - W_truncated| over all entries (all m columns), W_full
//   being W clipped at 0 with its rows normalised.
// Throws InvalidInput naming the vertex when a row has no positive weight (or a non-finite
// one), and when k < 1.
struct TopK {
  Eigen::MatrixXi J;
  Eigen::MatrixXd W;
  double max_deviation = 0.0;
};
TopK truncate_top_k(const Eigen::MatrixXd& W, int k);

// ---------------------------------------------------------------------------------------
// Storage aligned to 64 bytes (a cache line, an AVX-512 register), for the arrays the
// skinning kernels stream, so their 64-byte loads do not straddle two cache lines (the
// effect is measured in docs/performance.md, pose time).
template <class T>
struct CacheAlignedAllocator {
  using value_type = T;
  static constexpr std::align_val_t kAlign{64};
  CacheAlignedAllocator() = default;
  template <class U>
  CacheAlignedAllocator(const CacheAlignedAllocator<U>&) noexcept {}
  T* allocate(std::size_t n) { return static_cast<T*>(::operator new(n * sizeof(T), kAlign)); }
  void deallocate(T* p, std::size_t) noexcept { ::operator delete(p, kAlign); }
  template <class U>
  bool operator==(const CacheAlignedAllocator<U>&) const noexcept {
    return true;
  }
};
template <class T>
using CacheAlignedVector = std::vector<T, CacheAlignedAllocator<T>>;

// Fixed-k influences, the streaming layout: per vertex v, k handle indices J[v*k + s]
// (uint16) and k weights W[v*k + s] (Scalar), contiguous, cache-line aligned. Empty slots
// hold index 0 and weight 0, so kernels never branch on them. At most 65,535 handles.
template <class Scalar>
struct FixedInfluences {
  int k = 0;
  int num_handles = 0;
  CacheAlignedVector<std::uint16_t> J;  // #V*k
  CacheAlignedVector<Scalar> W;         // #V*k
  Eigen::Index rows() const { return k > 0 ? static_cast<Eigen::Index>(W.size()) / k : 0; }
};

// From a truncation (weights cast to Scalar). num_handles = m, the columns of the full W.
template <class Scalar>
FixedInfluences<Scalar> fixed_influences(const TopK& top, int num_handles);

// Variable influences (CSR): the non-zero weights of each row of W, all of them: the exact
// path. Row v's entries are [offsets[v], offsets[v+1]), handle indices ascending.
struct SparseInfluences {
  int num_handles = 0;
  std::vector<int> offsets;  // #V+1
  std::vector<int> J;
  std::vector<double> W;
  Eigen::Index rows() const { return offsets.empty() ? 0 : Eigen::Index(offsets.size()) - 1; }
};
// Entries with |w| <= drop are left out (drop = 0 keeps every non-zero: exact). Throws
// InvalidInput on a non-finite weight.
SparseInfluences sparse_influences(const Eigen::MatrixXd& W, double drop = 0.0);

// ---------------------------------------------------------------------------------------
// Linear blend skinning: U(v) = sum_s w_vs A_{J_vs} V(v). V is #V by dim (dim 2 or 3),
// row-major; U is resized to match. T has one transform per handle (>= num_handles).
// threads: workers over blocks of vertices (0: all hardware threads); the result does not
// depend on the thread count. O(#V k) time, memory-bound: it streams V, the influences and
// U once (docs/performance.md compares it with a pure memory stream). Throws InvalidInput
// when sizes disagree.
template <class Scalar>
void lbs(const PointsT<Scalar>& V, const FixedInfluences<Scalar>& I, const Pose& T,
         PointsT<Scalar>& U, int threads = 0);
// The exact path, double: equals dense W * (per-handle transformed V) to rounding.
void lbs(const Eigen::MatrixXd& V, const SparseInfluences& I, const Pose& T, Eigen::MatrixXd& U,
         int threads = 0);

// Dual quaternion skinning (Kavan, Collins, Zara, O'Sullivan 2008, "Geometric skinning with
// approximate dual quaternion blending", Algorithm 1): each handle's rigid transform as a
// unit dual quaternion (q0, qe), qe = 1/2 (0, t) q0; per vertex b = sum_s w_s sign_s q_s with
// sign_s = +1 when q0_s . q0_pivot >= 0 and -1 otherwise, the pivot being the vertex's
// largest-weight handle (antipodality: q and -q are the same rotation); c = b / |b0|,
// x' = x + 2 c0v x (c0v x x + c0w x) + 2 (c0w cev - cew c0v + c0v x cev).
// Transforms must be rigid: each handle's linear part R must satisfy |R^T R - I| <= 1e-6
// (max entry) and det R > 0; any scale (uniform or not), shear or reflection throws
// InvalidInput naming the handle. Use LBS for scaled poses. In 2D, rotations about z.
template <class Scalar>
void dqs(const PointsT<Scalar>& V, const FixedInfluences<Scalar>& I, const Pose& T,
         PointsT<Scalar>& U, int threads = 0);
void dqs(const Eigen::MatrixXd& V, const SparseInfluences& I, const Pose& T, Eigen::MatrixXd& U,
         int threads = 0);

// The memory-streaming baseline for benchmarks: reads exactly the bytes lbs / dqs read per
// vertex (V's row, the k indices and k weights) and writes the bytes they write (U's row),
// with a trivial combination instead of the transforms, over the same blocks and threads.
// U(v, c) = V(v, c) + sum_s W_vs + (sum_s J_vs) (a value only the benchmark uses; to
// rounding, since the vector kernels sum in another order). Vectorised like lbs (and, for
// float k = 4 in 3D, prefetching as its fastest kernels do), so that it measures moving the
// bytes and not its own instructions.
template <class Scalar>
void stream_baseline(const PointsT<Scalar>& V, const FixedInfluences<Scalar>& I, PointsT<Scalar>& U,
                     int threads = 0);

// Convenience on column-major Eigen arrays (double): V #V by dim, W #V by m, dense W
// (converted to CSR: exact). Returns #V by dim.
Eigen::MatrixXd lbs(const Eigen::MatrixXd& V, const Eigen::MatrixXd& W, const Pose& T,
                    int threads = 0);
Eigen::MatrixXd dqs(const Eigen::MatrixXd& V, const Eigen::MatrixXd& W, const Pose& T,
                    int threads = 0);

// ---------------------------------------------------------------------------------------
// 2D depth order (paper, section 5): each handle's depth value (Handles::depth) blended by
// the weights, depth(v) = sum_j W(v,j) depth_j (#V), and the triangles of F (#F by 3)
// reordered by their mean vertex depth, ascending and stable: draw in the returned order,
// so larger depth is drawn later, i.e. on top. Ties keep F's order.
Eigen::VectorXd vertex_depth(const Eigen::MatrixXd& W, const Eigen::VectorXd& handle_depth);
// The permutation (draw order, indices into F's rows) and the permuted F.
std::vector<int> depth_order(const Eigen::MatrixXi& F, const Eigen::VectorXd& vertex_depth);
Eigen::MatrixXi depth_sorted_faces(const Eigen::MatrixXi& F, const Eigen::VectorXd& vertex_depth);

}  // namespace bbw
