// LBS and DQS kernels over sparse influences, multithreaded over blocks of vertices.
#include "bbw/skinning.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>
#include <utility>

#include <thread>
#include <vector>

#include "bbw/error.hpp"
#include "pose/skinning_kernels.hpp"
#include "qp/parallel.hpp"

// x86-64 with GCC or Clang: AVX2 + FMA kernels for float, compiled for that target function
// by function (the build stays portable) and chosen at run time by CPU detection.
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define BBW_SKIN_AVX2 1
#else
#define BBW_SKIN_AVX2 0
#endif

#if defined(__SSE2__) || BBW_SKIN_AVX2
// GCC 12's AVX-512 intrinsics start from a self-initialised "undefined" register, which
// -Wmaybe-uninitialized flags where they are inlined (GCC bug 105593, fixed in GCC 13).
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ < 13
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <immintrin.h>
#pragma GCC diagnostic pop
#else
#include <immintrin.h>
#endif
#endif

// Every vector-typed function below is internal (anonymous namespace), so the ABI warning
// GCC and Clang give for 32-byte vectors returned without AVX does not apply. (GCC's note on
// passing them, which this pragma does not silence, is avoided by passing them by reference.)
#if defined(__GNUC__)
#pragma GCC diagnostic ignored "-Wpsabi"
#endif

namespace bbw {

namespace {

constexpr Eigen::Index kBlock = 8192;  // vertices per task: large enough to amortise, small
                                       // enough to balance two or more workers

// Contiguous blocks of kBlock vertices handed out in order, so each worker streams long runs
// of memory; the calling thread is one of the workers (one thread fewer to start per call).
// A block boundary shares at most one cache line of U between two workers.
template <class F>
void for_blocks(Eigen::Index n, int threads, F&& f) {
  const Eigen::Index blocks = (n + kBlock - 1) / kBlock;
  const int workers = static_cast<int>(
      std::min<Eigen::Index>(detail::resolve_threads(threads), std::max<Eigen::Index>(blocks, 1)));
  std::atomic<Eigen::Index> next{0};
  auto work = [&] {
    for (Eigen::Index b = next++; b < blocks; b = next++) {
      const Eigen::Index v0 = b * kBlock;
      f(v0, std::min(n, v0 + kBlock));
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < workers; ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
}

void check_sizes(Eigen::Index rows, Eigen::Index dim, Eigen::Index influence_rows, int num_handles,
                 const Pose& T, const char* what) {
  if (dim != 2 && dim != 3)
    throw InvalidInput(std::string(what) + ": positions must have 2 or 3 columns, got " +
                       std::to_string(dim));
  if (rows != influence_rows)
    throw InvalidInput(std::string(what) + ": " + std::to_string(rows) + " vertices but " +
                       std::to_string(influence_rows) + " rows of weights");
  if (static_cast<int>(T.size()) < num_handles)
    throw InvalidInput(std::string(what) + ": " + std::to_string(num_handles) + " handles but " +
                       std::to_string(T.size()) + " transforms");
}

// 4-lane vectors (GCC/Clang vector extensions): one column of an affine matrix, or half a
// dual quaternion, per register; the compiler maps them to SSE/AVX/NEON.
template <class S>
struct Lanes;
template <>
struct Lanes<float> {
  typedef float v4 __attribute__((vector_size(16)));
};
template <>
struct Lanes<double> {
  typedef double v4 __attribute__((vector_size(32)));
};
template <class S>
using v4 = typename Lanes<S>::v4;
template <class S>
inline v4<S> splat(S x) {
  return v4<S>{x, x, x, x};
}

// Per handle 4 columns (x, y, z, 0) of its 3x4 affine matrix, the last the translation
// (2D: the x-y block, zeros elsewhere).
template <class S>
std::vector<v4<S>> affine_table(const Pose& T, int m, int dim) {
  std::vector<v4<S>> M(static_cast<size_t>(m) * 4, splat<S>(S(0)));
  for (int j = 0; j < m; ++j) {
    const Eigen::Matrix4d A = T[j].matrix();
    for (int c = 0; c < 4; ++c) {
      if (c == 2 && dim == 2) continue;
      const int col = c == 3 ? 3 : c;
      for (int r = 0; r < dim; ++r) M[4 * j + c][r] = static_cast<S>(A(r, col));
    }
  }
  return M;
}

// Per handle the unit dual quaternion (q0 w x y z, qe w x y z) of a rigid transform.
template <class S>
std::vector<v4<S>> dual_quaternion_table(const Pose& T, int m, int dim) {
  std::vector<v4<S>> Q(static_cast<size_t>(m) * 2);
  for (int j = 0; j < m; ++j) {
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
    R.topLeftCorner(dim, dim) = T[j].linear().topLeftCorner(dim, dim);
    t.head(dim) = T[j].translation().head(dim);
    const double err = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    if (!(err <= 1e-6) || !(R.determinant() > 0.0))
      throw InvalidInput(
          "dqs: the transform of handle " + std::to_string(j) +
          " is not rigid (scale, shear or reflection; |R^T R - I| = " + std::to_string(err) +
          "); dual quaternion skinning needs rigid "
          "transforms, use linear blend skinning");
    Eigen::Quaterniond q0(R);
    q0.normalize();
    const Eigen::Quaterniond tq(0.0, t.x(), t.y(), t.z());
    const Eigen::Quaterniond qe = tq * q0;  // then halved
    Q[2 * j] = v4<S>{S(q0.w()), S(q0.x()), S(q0.y()), S(q0.z())};
    Q[2 * j + 1] = v4<S>{S(0.5 * qe.w()), S(0.5 * qe.x()), S(0.5 * qe.y()), S(0.5 * qe.z())};
  }
  return Q;
}

// One vertex of LBS: blend the n affine matrices (4 column vectors each), apply to x.
template <class S, int Dim, int K, class Idx>
inline void lbs_vertex(const v4<S>* M, const Idx* j, const S* w, int n, const S* x, S* y) {
  const int nn = K > 0 ? K : n;
  v4<S> a0 = splat<S>(S(0)), a1 = a0, a2 = a0, a3 = a0;
  for (int s = 0; s < nn; ++s) {
    const v4<S>* m = M + 4 * static_cast<size_t>(j[s]);
    const v4<S> ws = splat<S>(w[s]);
    a0 += ws * m[0];
    a1 += ws * m[1];
    if constexpr (Dim == 3) a2 += ws * m[2];
    a3 += ws * m[3];
  }
  v4<S> r = a0 * splat<S>(x[0]) + a1 * splat<S>(x[1]) + a3;
  if constexpr (Dim == 3) r += a2 * splat<S>(x[2]);
  y[0] = r[0];
  y[1] = r[1];
  if constexpr (Dim == 3) y[2] = r[2];
}

// A vector's lanes permuted (GCC >= 12 and Clang both have __builtin_shufflevector).
#define BBW_SHUF(a, b, ...) __builtin_shufflevector(a, b, __VA_ARGS__)

template <class S>
inline v4<S> load4(const S* p) {
  v4<S> r;
  std::memcpy(&r, p, sizeof(r));
  return r;
}
template <class S>
inline void store4(S* p, const v4<S>& r) {
  std::memcpy(p, &r, sizeof(r));
}

// Lane-wise square root: one instruction per register where SSE2 is there (plain std::sqrt
// per lane would keep the errno path and not vectorise).
inline v4<float> vsqrt(v4<float> a) {
#if defined(__SSE2__)
  return reinterpret_cast<v4<float>>(_mm_sqrt_ps(reinterpret_cast<__m128>(a)));
#else
  for (int l = 0; l < 4; ++l) a[l] = std::sqrt(a[l]);
  return a;
#endif
}
inline v4<double> vsqrt(const v4<double>& x) {
  v4<double> a = x;
#if defined(__AVX__)
  return reinterpret_cast<v4<double>>(_mm256_sqrt_pd(reinterpret_cast<__m256d>(a)));
#elif defined(__SSE2__)
  typedef double v2 __attribute__((vector_size(16)));
  const v2 lo = reinterpret_cast<v2>(_mm_sqrt_pd(reinterpret_cast<__m128d>(v2{a[0], a[1]})));
  const v2 hi = reinterpret_cast<v2>(_mm_sqrt_pd(reinterpret_cast<__m128d>(v2{a[2], a[3]})));
  return v4<double>{lo[0], lo[1], hi[0], hi[1]};
#else
  for (int l = 0; l < 4; ++l) a[l] = std::sqrt(a[l]);
  return a;
#endif
}

// In place: rows r0..r3 become columns (r0 = lanes 0 of the inputs, ...).
template <class S>
inline void transpose4(v4<S>& r0, v4<S>& r1, v4<S>& r2, v4<S>& r3) {
  const v4<S> t0 = BBW_SHUF(r0, r1, 0, 4, 1, 5), t1 = BBW_SHUF(r2, r3, 0, 4, 1, 5);
  const v4<S> t2 = BBW_SHUF(r0, r1, 2, 6, 3, 7), t3 = BBW_SHUF(r2, r3, 2, 6, 3, 7);
  r0 = BBW_SHUF(t0, t1, 0, 1, 4, 5);
  r1 = BBW_SHUF(t0, t1, 2, 3, 6, 7);
  r2 = BBW_SHUF(t2, t3, 0, 1, 4, 5);
  r3 = BBW_SHUF(t2, t3, 2, 3, 6, 7);
}

// w with its sign flipped in the lanes where d < 0 (d = -0 counts as >= 0, as in the
// reference: the sign only matters for exactly antipodal handles, never on a real rig).
template <class S>
inline v4<S> flip_where_negative(const v4<S>& w, const v4<S>& d) {
  typedef std::conditional_t<sizeof(S) == 4, std::int32_t, std::int64_t> I;
  typedef I iv __attribute__((vector_size(sizeof(v4<S>))));
  const iv neg = reinterpret_cast<iv>(d < splat<S>(S(0)));
  return reinterpret_cast<v4<S>>(reinterpret_cast<iv>(w) ^
                                 (neg & reinterpret_cast<iv>(splat<S>(S(-0.0)))));
}

// The blended dual quaternion of one vertex, signs aligned to its largest-weight handle
// (the first of equal largest weights). With K a multiple of 4 the 4 sign dot products of a
// group of slots are one transpose and three adds, and the signs one mask: no horizontal
// sums or branches per slot.
// The first slot of the largest of the n weights, without branches.
template <class S>
inline int first_largest(const S* w, int n) {
  int pivot = 0;
  S wp = w[0];
  for (int s = 1; s < n; ++s) {
    const bool g = w[s] > wp;
    pivot = g ? s : pivot;
    wp = g ? w[s] : wp;
  }
  return pivot;
}

template <class S, int K, class Idx>
inline void dqs_blend(const v4<S>* Q, const Idx* j, const S* w, int n, v4<S>& b0, v4<S>& be) {
  const int nn = K > 0 ? K : n;
  const int pivot = first_largest(w, nn);
  const v4<S> qp = Q[2 * static_cast<size_t>(j[pivot])];
  b0 = splat<S>(S(0));
  be = b0;
  if constexpr (K > 0 && K % 4 == 0) {
    for (int g = 0; g < K; g += 4) {
      const v4<S>* q0 = Q + 2 * static_cast<size_t>(j[g]);
      const v4<S>* q1 = Q + 2 * static_cast<size_t>(j[g + 1]);
      const v4<S>* q2 = Q + 2 * static_cast<size_t>(j[g + 2]);
      const v4<S>* q3 = Q + 2 * static_cast<size_t>(j[g + 3]);
      v4<S> p0 = q0[0] * qp, p1 = q1[0] * qp, p2 = q2[0] * qp, p3 = q3[0] * qp;
      transpose4<S>(p0, p1, p2, p3);
      const v4<S> ws = flip_where_negative<S>(load4<S>(w + g), (p0 + p2) + (p1 + p3));
      const v4<S> w0 = BBW_SHUF(ws, ws, 0, 0, 0, 0), w1 = BBW_SHUF(ws, ws, 1, 1, 1, 1);
      const v4<S> w2 = BBW_SHUF(ws, ws, 2, 2, 2, 2), w3 = BBW_SHUF(ws, ws, 3, 3, 3, 3);
      b0 += w0 * q0[0] + w1 * q1[0] + w2 * q2[0] + w3 * q3[0];
      be += w0 * q0[1] + w1 * q1[1] + w2 * q2[1] + w3 * q3[1];
    }
  } else {
    for (int s = 0; s < nn; ++s) {
      const v4<S>* q = Q + 2 * static_cast<size_t>(j[s]);
      const v4<S> d = q[0] * qp;
      const S dot = (d[0] + d[2]) + (d[1] + d[3]);
      const v4<S> ws = splat<S>(dot < S(0) ? -w[s] : w[s]);
      b0 += ws * q[0];
      be += ws * q[1];
    }
  }
}

// Kavan et al. 2008, Algorithm 1, on 4 vertices at once in structure-of-arrays form (one
// vertex per lane): r[i], e[i] the blended (b0, be) of vertex i (w x y z), x the 4
// vertices' positions (row-major, 4 * Dim values), y the output.
template <class S, int Dim>
inline void dqs_group(v4<S> (&r)[4], v4<S> (&e)[4], const S* x, S* y) {
  transpose4<S>(r[0], r[1], r[2], r[3]);
  transpose4<S>(e[0], e[1], e[2], e[3]);
  const v4<S> c = splat<S>(S(1)) / vsqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + r[3] * r[3]);
  const v4<S> w = r[0] * c, qx = r[1] * c, qy = r[2] * c, qz = r[3] * c;
  const v4<S> ew = e[0] * c, ex = e[1] * c, ey = e[2] * c, ez = e[3] * c;
  v4<S> px, py, pz;
  if constexpr (Dim == 3) {
    const v4<S> a = load4<S>(x), b = load4<S>(x + 4), d = load4<S>(x + 8);
    px = BBW_SHUF(BBW_SHUF(a, b, 0, 3, 6, 7), d, 0, 1, 2, 5);
    py = BBW_SHUF(BBW_SHUF(a, b, 1, 4, 7, 7), d, 0, 1, 2, 6);
    pz = BBW_SHUF(BBW_SHUF(a, b, 2, 5, 5, 5), d, 0, 1, 4, 7);
  } else {
    const v4<S> a = load4<S>(x), b = load4<S>(x + 4);
    px = BBW_SHUF(a, b, 0, 2, 4, 6);
    py = BBW_SHUF(a, b, 1, 3, 5, 7);
    pz = splat<S>(S(0));
  }
  const v4<S> two = splat<S>(S(2));
  // a = q x p + w p ; p' = p + 2 q x a + t, t = 2 (w e - ew q + q x e)
  const v4<S> ax = qy * pz - qz * py + w * px;
  const v4<S> ay = qz * px - qx * pz + w * py;
  const v4<S> az = qx * py - qy * px + w * pz;
  const v4<S> tx = two * (w * ex - ew * qx + qy * ez - qz * ey);
  const v4<S> ty = two * (w * ey - ew * qy + qz * ex - qx * ez);
  const v4<S> ox = px + two * (qy * az - qz * ay) + tx;
  const v4<S> oy = py + two * (qz * ax - qx * az) + ty;
  if constexpr (Dim == 3) {
    const v4<S> tz = two * (w * ez - ew * qz + qx * ey - qy * ex);
    const v4<S> oz = pz + two * (qx * ay - qy * ax) + tz;
    const v4<S> xy = BBW_SHUF(ox, oy, 0, 4, 1, 5), zx = BBW_SHUF(ox, oy, 3, 7, 3, 7);
    store4<S>(y, BBW_SHUF(xy, oz, 0, 1, 4, 2));
    store4<S>(y + 4, BBW_SHUF(BBW_SHUF(oy, oz, 1, 5, 2, 6), ox, 0, 1, 6, 2));
    store4<S>(y + 8, BBW_SHUF(oz, zx, 2, 4, 5, 3));
  } else {
    store4<S>(y, BBW_SHUF(ox, oy, 0, 4, 1, 5));
    store4<S>(y + 4, BBW_SHUF(ox, oy, 2, 6, 3, 7));
  }
}

// Runs LBS or DQS over vertices [v0, v1); row(v, j, w, n) gives a vertex's influences.
template <class S, int Dim, int K, class Row>
void skin_range(bool dual, const v4<S>* table, const S* V, S* U, Eigen::Index v0, Eigen::Index v1,
                Row&& row) {
  if (!dual) {
    for (Eigen::Index v = v0; v < v1; ++v) {
      int n;
      const auto j = row(v, n);
      lbs_vertex<S, Dim, K>(table, j.first, j.second, n, V + Dim * v, U + Dim * v);
    }
    return;
  }
  // Blend a chunk into a buffer, then transform it 4 vertices at a time: two short loops
  // keep fewer values live than one (no spills with 16 vector registers).
  constexpr int kChunk = 64;
  v4<S> r[4], e[4];
  v4<S> B[2 * kChunk];
  auto blend = [&](Eigen::Index v, v4<S>& b0, v4<S>& be) {
    int cnt;
    const auto j = row(v, cnt);
    dqs_blend<S, K>(table, j.first, j.second, cnt, b0, be);
  };
  Eigen::Index v = v0;
  for (; v + kChunk <= v1; v += kChunk) {
    for (int i = 0; i < kChunk; ++i) blend(v + i, B[2 * i], B[2 * i + 1]);
    for (int i = 0; i < kChunk; i += 4) {
      for (int q = 0; q < 4; ++q) r[q] = B[2 * (i + q)], e[q] = B[2 * (i + q) + 1];
      dqs_group<S, Dim>(r, e, V + Dim * (v + i), U + Dim * (v + i));
    }
  }
  for (; v + 4 <= v1; v += 4) {
    for (int i = 0; i < 4; ++i) blend(v + i, r[i], e[i]);
    dqs_group<S, Dim>(r, e, V + Dim * v, U + Dim * v);
  }
  if (v < v1) {  // the last 1 to 3 vertices, padded with copies of the last
    const int n = static_cast<int>(v1 - v);
    S x[4 * Dim], y[4 * Dim];
    for (int i = 0; i < 4; ++i) {
      const int src = std::min(i, n - 1);
      blend(v + src, r[i], e[i]);
      for (int c = 0; c < Dim; ++c) x[Dim * i + c] = V[Dim * (v + src) + c];
    }
    dqs_group<S, Dim>(r, e, x, y);
    std::copy(y, y + Dim * n, U + Dim * v);
  }
}

#if BBW_SKIN_AVX2
// ---------------------------------------------------------------------------------------
// AVX2 + FMA kernels (float). Tables padded to whole registers and aligned, so one load
// fetches two columns of an affine matrix or a whole dual quaternion.

#define BBW_AVX2 __attribute__((target("avx2,fma")))
#define BBW_AVX2_INLINE __attribute__((target("avx2,fma"), always_inline)) inline
#define BBW_AVX2_LAMBDA __attribute__((target("avx2,fma"), always_inline))

struct alignas(64) Affine16 {
  float c[16];  // columns 0..3 (x y z 0) as in affine_table
};
struct alignas(32) Dual8 {
  float q[8];  // q0 (w x y z), qe (w x y z) as in dual_quaternion_table
};

// LBS of one vertex: the blended matrix's columns in two registers, [c0 | c1] and [c2 | c3],
// applied as [c0 | c1] * [x.. | y..] + [c2 | c3] * [z.. | 1..] and the halves added. Lanes
// 0..Dim-1 of the result are the position, lane 3 is 0.
template <int Dim, int K, bool Wide = false>
BBW_AVX2_INLINE __m128 lbs_vertex_avx2(const Affine16* M, const std::uint16_t* j, const float* w,
                                       int kk, const float* x) {
  const __m256 ones_hi = _mm256_setr_ps(0, 0, 0, 0, 1, 1, 1, 1);
  // Byte offsets, so that both loads of a handle address base + offset (no extra add).
  const char* base = reinterpret_cast<const char*>(M);
  auto col = [base](size_t offset) BBW_AVX2_LAMBDA {
    return _mm256_load_ps(reinterpret_cast<const float*>(base + offset));
  };
  __m256 a01 = _mm256_setzero_ps(), a23 = a01;
  if constexpr (K > 0 && K % 4 == 0) {
    // 4 weights in one load, spread by lane permutations (the loads are the bottleneck).
    for (int g = 0; g < K; g += 4) {
      const __m256 w4 = _mm256_castps128_ps256(_mm_loadu_ps(w + g));
      for (int s = 0; s < 4; ++s) {
        const __m256 ws = _mm256_permutevar8x32_ps(w4, _mm256_set1_epi32(s));
        const size_t o = size_t(j[g + s]) << 6;
        a01 = _mm256_fmadd_ps(ws, col(o), a01);
        a23 = _mm256_fmadd_ps(ws, col(o + 32), a23);
      }
    }
  } else {
    for (int s = 0; s < kk; ++s) {
      const __m256 ws = _mm256_broadcast_ss(w + s);
      const size_t o = size_t(j[s]) << 6;
      a01 = _mm256_fmadd_ps(ws, col(o), a01);
      a23 = _mm256_fmadd_ps(ws, col(o + 32), a23);
    }
  }
  __m256 xy, z1 = ones_hi;
  if constexpr (Wide) {  // x[Dim] may be read: one load, two lane permutations
    const __m256 p = _mm256_castps128_ps256(_mm_loadu_ps(x));
    xy = _mm256_permutevar8x32_ps(p, _mm256_setr_epi32(0, 0, 0, 0, 1, 1, 1, 1));
    if constexpr (Dim == 3)
      z1 = _mm256_blend_ps(_mm256_permutevar8x32_ps(p, _mm256_set1_epi32(2)), ones_hi, 0xF0);
  } else {
    xy = _mm256_blend_ps(_mm256_broadcast_ss(x), _mm256_broadcast_ss(x + 1), 0xF0);
    if constexpr (Dim == 3) z1 = _mm256_blend_ps(_mm256_broadcast_ss(x + 2), ones_hi, 0xF0);
  }
  const __m256 r = _mm256_fmadd_ps(a23, z1, _mm256_mul_ps(a01, xy));
  return _mm_add_ps(_mm256_castps256_ps128(r), _mm256_extractf128_ps(r, 1));
}

// LBS over [v0, v1), one vertex per step. In 3D every vertex but the last stores 4 floats,
// the 4th being overwritten by the next vertex; the last stores exactly its 3 (the next
// block may belong to another thread, or be past the end).
template <int Dim, int K>
BBW_AVX2 void lbs_avx2(const Affine16* M, const float* V, const std::uint16_t* J, const float* W,
                       int k, float* U, Eigen::Index v0, Eigen::Index v1) {
  const int kk = K > 0 ? K : k;
  for (Eigen::Index v = v0; v + 1 < v1; ++v) {
    const __m128 y = lbs_vertex_avx2<Dim, K, true>(M, J + v * kk, W + v * kk, kk, V + Dim * v);
    if constexpr (Dim == 3)
      _mm_storeu_ps(U + Dim * v, y);
    else
      _mm_storel_epi64(reinterpret_cast<__m128i*>(U + Dim * v), _mm_castps_si128(y));
  }
  const Eigen::Index v = v1 - 1;
  const __m128 y = lbs_vertex_avx2<Dim, K>(M, J + v * kk, W + v * kk, kk, V + Dim * v);
  _mm_storel_epi64(reinterpret_cast<__m128i*>(U + Dim * v), _mm_castps_si128(y));
  if constexpr (Dim == 3) _mm_store_ss(U + Dim * v + 2, _mm_movehl_ps(y, y));
}

// The first slot of the largest weight (as dqs_blend picks it), without branches. With a NaN
// weight the slot is still in range.
template <int K>
BBW_AVX2_INLINE int pivot_slot_avx2(const float* w, int kk) {
  if constexpr (K == 4) {
    const __m128 w4 = _mm_loadu_ps(w);
    __m128 mx = _mm_max_ps(w4, _mm_shuffle_ps(w4, w4, _MM_SHUFFLE(2, 3, 0, 1)));
    mx = _mm_max_ps(mx, _mm_shuffle_ps(mx, mx, _MM_SHUFFLE(1, 0, 3, 2)));
    return __builtin_ctz(_mm_movemask_ps(_mm_cmpeq_ps(w4, mx)) | 0x10) & 3;
  } else if constexpr (K == 8) {
    const __m256 w8 = _mm256_loadu_ps(w);
    __m256 mx = _mm256_max_ps(w8, _mm256_permute_ps(w8, _MM_SHUFFLE(2, 3, 0, 1)));
    mx = _mm256_max_ps(mx, _mm256_permute_ps(mx, _MM_SHUFFLE(1, 0, 3, 2)));
    mx = _mm256_max_ps(mx, _mm256_permute2f128_ps(mx, mx, 0x01));
    return __builtin_ctz(_mm256_movemask_ps(_mm256_cmp_ps(w8, mx, _CMP_EQ_OQ)) | 0x100) & 7;
  } else {
    return first_largest(w, kk);
  }
}

// As dqs_blend_avx2, with the signs looked up: row = S + pivot handle * m, S[a * m + b] being
// handle b's dual quaternion with the sign it takes when handle a is the pivot
// (signed_table), so a slot costs one broadcast and one FMA.
BBW_AVX2_INLINE __m256 dqs_blend_signed_avx2(const Dual8* row, const std::uint16_t* j,
                                             const float* w, int kk) {
  __m256 b = _mm256_mul_ps(_mm256_broadcast_ss(w), _mm256_load_ps(row[j[0]].q));
  for (int s = 1; s < kk; ++s)
    b = _mm256_fmadd_ps(_mm256_broadcast_ss(w + s), _mm256_load_ps(row[j[s]].q), b);
  return b;
}

// dqs_blend_signed_avx2 for k = 4, the indices q (4 x 16 bits) turned into byte offsets by
// shifts and masks.
BBW_AVX2_INLINE __m256 dqs_blend_signed4_avx2(const Dual8* row, std::uint64_t q, const float* w) {
  static_assert(sizeof(Dual8) == 32);
  const char* base = reinterpret_cast<const char*>(row);
  auto at = [base](std::uint64_t offset) { return reinterpret_cast<const float*>(base + offset); };
  constexpr std::uint64_t kMask = 0xFFFFull << 5;
  __m256 b = _mm256_mul_ps(_mm256_broadcast_ss(w), _mm256_load_ps(at((q << 5) & kMask)));
  b = _mm256_fmadd_ps(_mm256_broadcast_ss(w + 1), _mm256_load_ps(at((q >> 11) & kMask)), b);
  b = _mm256_fmadd_ps(_mm256_broadcast_ss(w + 2), _mm256_load_ps(at((q >> 27) & kMask)), b);
  return _mm256_fmadd_ps(_mm256_broadcast_ss(w + 3), _mm256_load_ps(at((q >> 43) & kMask)), b);
}

// The blended dual quaternion [b0 | be] of one vertex, signs aligned as in dqs_blend: the
// pivot is the first of the largest weights; per group of 4 slots the 4 dot products with
// the pivot's q0 are one transpose and three adds, summed in the same order as dqs_blend.
template <int K>
BBW_AVX2_INLINE __m256 dqs_blend_avx2(const Dual8* Q, const std::uint16_t* j, const float* w,
                                      int kk) {
  const __m128 qp = _mm_load_ps(Q[j[pivot_slot_avx2<K>(w, kk)]].q);
  const __m128 sign = _mm_set1_ps(-0.0f), zero = _mm_setzero_ps();
  __m256 b = _mm256_setzero_ps();
  int g = 0;
  for (; g + 4 <= kk; g += 4) {
    const __m256 q0 = _mm256_load_ps(Q[j[g]].q), q1 = _mm256_load_ps(Q[j[g + 1]].q);
    const __m256 q2 = _mm256_load_ps(Q[j[g + 2]].q), q3 = _mm256_load_ps(Q[j[g + 3]].q);
    __m128 d0 = _mm_mul_ps(_mm256_castps256_ps128(q0), qp);
    __m128 d1 = _mm_mul_ps(_mm256_castps256_ps128(q1), qp);
    __m128 d2 = _mm_mul_ps(_mm256_castps256_ps128(q2), qp);
    __m128 d3 = _mm_mul_ps(_mm256_castps256_ps128(q3), qp);
    _MM_TRANSPOSE4_PS(d0, d1, d2, d3);
    const __m128 dot = _mm_add_ps(_mm_add_ps(d0, d2), _mm_add_ps(d1, d3));
    const __m128 ws4 = _mm_xor_ps(_mm_loadu_ps(w + g), _mm_and_ps(_mm_cmplt_ps(dot, zero), sign));
    const __m256 ws = _mm256_castps128_ps256(ws4);  // only lanes 0..3 are read below
    b = _mm256_fmadd_ps(_mm256_permutevar8x32_ps(ws, _mm256_set1_epi32(0)), q0, b);
    b = _mm256_fmadd_ps(_mm256_permutevar8x32_ps(ws, _mm256_set1_epi32(1)), q1, b);
    b = _mm256_fmadd_ps(_mm256_permutevar8x32_ps(ws, _mm256_set1_epi32(2)), q2, b);
    b = _mm256_fmadd_ps(_mm256_permutevar8x32_ps(ws, _mm256_set1_epi32(3)), q3, b);
  }
  for (; g < kk; ++g) {  // the last k mod 4 slots
    const __m256 q = _mm256_load_ps(Q[j[g]].q);
    const __m128 d = _mm_mul_ps(_mm256_castps256_ps128(q), qp);
    const __m128 h = _mm_add_ps(d, _mm_movehl_ps(d, d));  // (d0 + d2, d1 + d3, ..)
    const __m128 dot = _mm_add_ss(h, _mm_shuffle_ps(h, h, 1));
    const __m128 ws = _mm_xor_ps(_mm_load_ss(w + g), _mm_and_ps(_mm_cmplt_ss(dot, zero), sign));
    b = _mm256_fmadd_ps(_mm256_broadcastss_ps(ws), q, b);
  }
  return b;
}

// In place: 8 rows of 8 become 8 columns.
BBW_AVX2_INLINE void transpose8(__m256 (&r)[8]) {
  const __m256 t0 = _mm256_unpacklo_ps(r[0], r[1]), t1 = _mm256_unpackhi_ps(r[0], r[1]);
  const __m256 t2 = _mm256_unpacklo_ps(r[2], r[3]), t3 = _mm256_unpackhi_ps(r[2], r[3]);
  const __m256 t4 = _mm256_unpacklo_ps(r[4], r[5]), t5 = _mm256_unpackhi_ps(r[4], r[5]);
  const __m256 t6 = _mm256_unpacklo_ps(r[6], r[7]), t7 = _mm256_unpackhi_ps(r[6], r[7]);
  const __m256 u0 = _mm256_shuffle_ps(t0, t2, 0x44), u1 = _mm256_shuffle_ps(t0, t2, 0xEE);
  const __m256 u2 = _mm256_shuffle_ps(t1, t3, 0x44), u3 = _mm256_shuffle_ps(t1, t3, 0xEE);
  const __m256 u4 = _mm256_shuffle_ps(t4, t6, 0x44), u5 = _mm256_shuffle_ps(t4, t6, 0xEE);
  const __m256 u6 = _mm256_shuffle_ps(t5, t7, 0x44), u7 = _mm256_shuffle_ps(t5, t7, 0xEE);
  r[0] = _mm256_permute2f128_ps(u0, u4, 0x20);
  r[1] = _mm256_permute2f128_ps(u1, u5, 0x20);
  r[2] = _mm256_permute2f128_ps(u2, u6, 0x20);
  r[3] = _mm256_permute2f128_ps(u3, u7, 0x20);
  r[4] = _mm256_permute2f128_ps(u0, u4, 0x31);
  r[5] = _mm256_permute2f128_ps(u1, u5, 0x31);
  r[6] = _mm256_permute2f128_ps(u2, u6, 0x31);
  r[7] = _mm256_permute2f128_ps(u3, u7, 0x31);
}

// Kavan et al. 2008, Algorithm 1, on 8 vertices, one per lane: B holds the 8 blended
// [b0 | be] (rows of 8 floats), x the 8 positions (row-major), y the output. The same
// formula as dqs_group.
template <int Dim>
BBW_AVX2_INLINE void dqs_apply8_avx2(const float* B, const float* x, float* y) {
  __m256 r[8];
  for (int i = 0; i < 8; ++i) r[i] = _mm256_load_ps(B + 8 * i);
  transpose8(r);
  const __m256 n2 = _mm256_fmadd_ps(
      r[0], r[0],
      _mm256_fmadd_ps(r[1], r[1], _mm256_fmadd_ps(r[2], r[2], _mm256_mul_ps(r[3], r[3]))));
  // 1 / sqrt(n2): the 12-bit estimate and one Newton step (relative error about 2^-22),
  // measured faster than a square root and a division.
  const __m256 e0 = _mm256_rsqrt_ps(n2);
  const __m256 c = _mm256_mul_ps(_mm256_mul_ps(_mm256_set1_ps(0.5f), e0),
                                 _mm256_fnmadd_ps(_mm256_mul_ps(n2, e0), e0, _mm256_set1_ps(3.0f)));
  const __m256 w = _mm256_mul_ps(r[0], c), qx = _mm256_mul_ps(r[1], c);
  const __m256 qy = _mm256_mul_ps(r[2], c), qz = _mm256_mul_ps(r[3], c);
  const __m256 ew = _mm256_mul_ps(r[4], c), ex = _mm256_mul_ps(r[5], c);
  const __m256 ey = _mm256_mul_ps(r[6], c), ez = _mm256_mul_ps(r[7], c);
  __m256 px, py, pz;
  if constexpr (Dim == 3) {
    // Each 128-bit half holds 4 vertices (x0 y0 z0 x1 | y1 z1 x2 y2 | z2 x3 y3 z3): the
    // SSE shuffles of 3-vectors, on both halves at once.
    const __m256 m03 =
        _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(x)), _mm_loadu_ps(x + 12), 1);
    const __m256 m14 =
        _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(x + 4)), _mm_loadu_ps(x + 16), 1);
    const __m256 m25 =
        _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(x + 8)), _mm_loadu_ps(x + 20), 1);
    const __m256 xy = _mm256_shuffle_ps(m14, m25, _MM_SHUFFLE(2, 1, 3, 2));
    const __m256 yz = _mm256_shuffle_ps(m03, m14, _MM_SHUFFLE(1, 0, 2, 1));
    px = _mm256_shuffle_ps(m03, xy, _MM_SHUFFLE(2, 0, 3, 0));
    py = _mm256_shuffle_ps(yz, xy, _MM_SHUFFLE(3, 1, 2, 0));
    pz = _mm256_shuffle_ps(yz, m25, _MM_SHUFFLE(3, 0, 3, 1));
  } else {
    const __m256 l0 = _mm256_loadu_ps(x), l1 = _mm256_loadu_ps(x + 8);
    const __m256 m0 = _mm256_permute2f128_ps(l0, l1, 0x20),
                 m1 = _mm256_permute2f128_ps(l0, l1, 0x31);
    px = _mm256_shuffle_ps(m0, m1, _MM_SHUFFLE(2, 0, 2, 0));
    py = _mm256_shuffle_ps(m0, m1, _MM_SHUFFLE(3, 1, 3, 1));
    pz = _mm256_setzero_ps();
  }
  // a = q x p + w p ; p' = p + 2 (q x a + w e - ew q + q x e), component i from i+1, i+2.
  const __m256 q[3] = {qx, qy, qz}, e[3] = {ex, ey, ez}, p[3] = {px, py, pz};
  const __m256 two = _mm256_set1_ps(2.0f);
  __m256 a3[3], o[3];
  for (int i = 0; i < 3; ++i) {
    const int i1 = (i + 1) % 3, i2 = (i + 2) % 3;
    a3[i] = _mm256_fmadd_ps(w, p[i], _mm256_fmsub_ps(q[i1], p[i2], _mm256_mul_ps(q[i2], p[i1])));
  }
  for (int i = 0; i < Dim; ++i) {
    const int i1 = (i + 1) % 3, i2 = (i + 2) % 3;
    const __m256 cross_a = _mm256_fmsub_ps(q[i1], a3[i2], _mm256_mul_ps(q[i2], a3[i1]));
    const __m256 cross_e = _mm256_fmsub_ps(q[i1], e[i2], _mm256_mul_ps(q[i2], e[i1]));
    const __m256 we = _mm256_fmsub_ps(w, e[i], _mm256_mul_ps(ew, q[i]));
    o[i] = _mm256_fmadd_ps(two, _mm256_add_ps(_mm256_add_ps(cross_a, we), cross_e), p[i]);
  }
  const __m256 ox = o[0], oy = o[1];
  if constexpr (Dim == 3) {
    const __m256 oz = o[2];
    const __m256 a = _mm256_shuffle_ps(ox, oy, _MM_SHUFFLE(2, 0, 2, 0));  // x0 x2 y0 y2
    const __m256 b = _mm256_shuffle_ps(oy, oz, _MM_SHUFFLE(3, 1, 3, 1));  // y1 y3 z1 z3
    const __m256 d = _mm256_shuffle_ps(oz, ox, _MM_SHUFFLE(3, 1, 2, 0));  // z0 z2 x1 x3
    const __m256 o0 = _mm256_shuffle_ps(a, d, _MM_SHUFFLE(2, 0, 2, 0));   // x0 y0 z0 x1
    const __m256 o1 = _mm256_shuffle_ps(b, a, _MM_SHUFFLE(3, 1, 2, 0));   // y1 z1 x2 y2
    const __m256 o2 = _mm256_shuffle_ps(d, b, _MM_SHUFFLE(3, 1, 3, 1));   // z2 x3 y3 z3
    _mm256_storeu_ps(y, _mm256_permute2f128_ps(o0, o1, 0x20));
    _mm256_storeu_ps(y + 8, _mm256_permute2f128_ps(o2, o0, 0x30));
    _mm256_storeu_ps(y + 16, _mm256_permute2f128_ps(o1, o2, 0x31));
  } else {
    const __m256 a = _mm256_unpacklo_ps(ox, oy), b = _mm256_unpackhi_ps(ox, oy);
    _mm256_storeu_ps(y, _mm256_permute2f128_ps(a, b, 0x20));
    _mm256_storeu_ps(y + 8, _mm256_permute2f128_ps(a, b, 0x31));
  }
}

// DQS, 8 vertices per step: blend each into a row of B, then transform the 8 in SoA form.
// S: the signed table (signed_table), or null to compute the signs per vertex from Q.
template <int Dim, int K>
BBW_AVX2 void dqs_avx2(const Dual8* Q, const Dual8* S, int m, const float* V,
                       const std::uint16_t* J, const float* W, int k, float* U, Eigen::Index v0,
                       Eigen::Index v1) {
  const int kk = K > 0 ? K : k;
  alignas(32) float B[64];
  auto blend8 = [&](Eigen::Index first, int n) BBW_AVX2_LAMBDA {
    if (S && K == 4) {
      // As below, the 4 indices of a vertex in one 64-bit load (fewer loads, measured
      // faster).
      std::uint64_t q[8];
      const Dual8* rows[8];
      for (int i = 0; i < 8; ++i) {
        const Eigen::Index e = (first + (i < n ? i : n - 1)) * 4;
        std::memcpy(&q[i], J + e, sizeof(q[i]));
        rows[i] =
            S + static_cast<size_t>((q[i] >> (16 * pivot_slot_avx2<K>(W + e, 4))) & 0xFFFF) * m;
      }
      for (int i = 0; i < 8; ++i) {
        const Eigen::Index e = (first + (i < n ? i : n - 1)) * 4;
        _mm256_store_ps(B + 8 * i, dqs_blend_signed4_avx2(rows[i], q[i], W + e));
      }
    } else if (S) {
      // The 8 pivots first: their chains (weights, pivot, its handle) overlap, and the blends
      // below wait on none of them.
      const Dual8* rows[8];
      for (int i = 0; i < 8; ++i) {
        const Eigen::Index src = first + (i < n ? i : n - 1);
        rows[i] = S + static_cast<size_t>(J[src * kk + pivot_slot_avx2<K>(W + src * kk, kk)]) * m;
      }
      for (int i = 0; i < 8; ++i) {
        const Eigen::Index src = first + (i < n ? i : n - 1);
        _mm256_store_ps(B + 8 * i, dqs_blend_signed_avx2(rows[i], J + src * kk, W + src * kk, kk));
      }
    } else {
      for (int i = 0; i < 8; ++i) {
        const Eigen::Index src = first + (i < n ? i : n - 1);
        _mm256_store_ps(B + 8 * i, dqs_blend_avx2<K>(Q, J + src * kk, W + src * kk, kk));
      }
    }
  };
  Eigen::Index v = v0;
  for (; v + 8 <= v1; v += 8) {
    blend8(v, 8);
    dqs_apply8_avx2<Dim>(B, V + Dim * v, U + Dim * v);
  }
  if (v < v1) {  // the last 1 to 7 vertices, padded with copies of the last
    const int n = static_cast<int>(v1 - v);
    float x[8 * Dim], y[8 * Dim];
    blend8(v, n);
    for (int i = 0; i < 8; ++i)
      for (int c = 0; c < Dim; ++c) x[Dim * i + c] = V[Dim * (v + (i < n ? i : n - 1)) + c];
    dqs_apply8_avx2<Dim>(B, x, y);
    for (int e = 0; e < Dim * n; ++e) U[Dim * v + e] = y[e];
  }
}

// Largest index in J[0, n).
BBW_AVX2 std::uint16_t max_index_avx2(const std::uint16_t* J, Eigen::Index n) {
  __m256i mx = _mm256_setzero_si256();
  Eigen::Index e = 0;
  for (; e + 16 <= n; e += 16)
    mx = _mm256_max_epu16(mx, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(J + e)));
  alignas(32) std::uint16_t lanes[16];
  _mm256_store_si256(reinterpret_cast<__m256i*>(lanes), mx);
  std::uint16_t r = 0;
  for (int l = 0; l < 16; ++l) r = std::max(r, lanes[l]);
  for (; e < n; ++e) r = std::max(r, J[e]);
  return r;
}

std::vector<Affine16> affine_table_avx2(const std::vector<v4<float>>& M) {
  std::vector<Affine16> A(M.size() / 4);
  std::memcpy(A.data(), M.data(), M.size() * sizeof(v4<float>));
  return A;
}
std::vector<Dual8> dual_table_avx2(const std::vector<v4<float>>& Q) {
  std::vector<Dual8> D(Q.size() / 2);
  std::memcpy(D.data(), Q.data(), Q.size() * sizeof(v4<float>));
  return D;
}

// Whether DQS flips handle b's sign when handle a is the pivot (the dot product of their q0
// rounded as in dqs_blend).
bool flips_sign(const std::vector<v4<float>>& Q, int a, int b) {
  const v4<float> d = Q[2 * static_cast<size_t>(b)] * Q[2 * static_cast<size_t>(a)];
  return (d[0] + d[2]) + (d[1] + d[3]) < 0.0f;
}

// S[a * m + b] = -Q_b where flips_sign(a, b), else Q_b: handle b's dual quaternion with the
// sign DQS gives it when handle a is the pivot.
std::vector<Dual8> signed_table(const std::vector<v4<float>>& Q, int m) {
  std::vector<Dual8> S(static_cast<size_t>(m) * m);
  for (int a = 0; a < m; ++a)
    for (int b = 0; b < m; ++b) {
      const float sg = flips_sign(Q, a, b) ? -1.0f : 1.0f;
      Dual8& e = S[static_cast<size_t>(a) * m + b];
      for (int c = 0; c < 4; ++c) {
        e.q[c] = sg * Q[2 * static_cast<size_t>(b)][c];
        e.q[4 + c] = sg * Q[2 * static_cast<size_t>(b) + 1][c];
      }
    }
  return S;
}

// ---------------------------------------------------------------------------------------
// AVX-512 kernel for LBS (float; avx512f, with AVX2 + FMA). A handle's padded affine
// matrix is one zmm register, so a slot is one load and one FMA; masked loads and stores take
// the ragged ends without copies or reads past the arrays. (DQS at this level: the register
// kernel below for k = 4 and at most 32 handles, else dqs_avx2.)

#define BBW_AVX512 __attribute__((target("avx512f,avx2,fma")))
#define BBW_AVX512_INLINE __attribute__((target("avx512f,avx2,fma"), always_inline)) inline
#define BBW_AVX512_LAMBDA __attribute__((target("avx512f,avx2,fma"), always_inline))

// The blended table entry of one vertex (rows [R0 | R1 | R2 | 0], affine_rows_avx512): per
// slot one 512-bit load and one FMA with the weight broadcast from memory.
template <int K>
BBW_AVX512_INLINE __m512 lbs_blend_avx512(const Affine16* M, const std::uint16_t* j, const float* w,
                                          int kk) {
  const int nn = K > 0 ? K : kk;
  const char* base = reinterpret_cast<const char*>(M);
  auto at = [base](std::uint64_t offset) { return reinterpret_cast<const float*>(base + offset); };
  if constexpr (K > 0 && K % 4 == 0) {
    // 4 indices per load, as byte offsets (index * 64) by shifts and masks: the load ports
    // are a bottleneck, the integer ALUs are not.
    constexpr std::uint64_t kMask = 0xFFFFull << 6;
    __m512 a = _mm512_setzero_ps();
    for (int g = 0; g < K; g += 4) {
      std::uint64_t q;
      std::memcpy(&q, j + g, sizeof(q));
      const __m512 m0 = _mm512_load_ps(at((q << 6) & kMask));
      a = g == 0 ? _mm512_mul_ps(_mm512_set1_ps(w[0]), m0)
                 : _mm512_fmadd_ps(_mm512_set1_ps(w[g]), m0, a);
      a = _mm512_fmadd_ps(_mm512_set1_ps(w[g + 1]), _mm512_load_ps(at((q >> 10) & kMask)), a);
      a = _mm512_fmadd_ps(_mm512_set1_ps(w[g + 2]), _mm512_load_ps(at((q >> 26) & kMask)), a);
      a = _mm512_fmadd_ps(_mm512_set1_ps(w[g + 3]), _mm512_load_ps(at((q >> 42) & kMask)), a);
    }
    return a;
  }
  __m512 a = _mm512_mul_ps(_mm512_set1_ps(w[0]), _mm512_load_ps(M[j[0]].c));
  for (int s = 1; s < nn; ++s)
    a = _mm512_fmadd_ps(_mm512_set1_ps(w[s]), _mm512_load_ps(M[j[s]].c), a);
  return a;
}

// In place: a 4 by 4 transposition within each 128-bit lane of a, b, c, d.
BBW_AVX512_INLINE void transpose4_lanes(__m512& a, __m512& b, __m512& c, __m512& d) {
  const __m512d t0 = _mm512_castps_pd(_mm512_unpacklo_ps(a, b));
  const __m512d t1 = _mm512_castps_pd(_mm512_unpacklo_ps(c, d));
  const __m512d t2 = _mm512_castps_pd(_mm512_unpackhi_ps(a, b));
  const __m512d t3 = _mm512_castps_pd(_mm512_unpackhi_ps(c, d));
  a = _mm512_castpd_ps(_mm512_unpacklo_pd(t0, t1));
  b = _mm512_castpd_ps(_mm512_unpackhi_pd(t0, t1));
  c = _mm512_castpd_ps(_mm512_unpacklo_pd(t2, t3));
  d = _mm512_castpd_ps(_mm512_unpackhi_pd(t2, t3));
}

// Mask of the first c of 16 lanes (c clamped to 0..16).
inline __mmask16 first_lanes(int c) {
  return static_cast<__mmask16>((1u << std::clamp(c, 0, 16)) - 1u);
}

// LBS of the n <= 4 vertices from first, on the row table (affine_rows_avx512): each
// blended [R0 | R1 | R2 | 0] times its (x, y, z) broadcast to every 128-bit lane, the
// translations (lane 3) left as they are; an in-lane 4 by 4 transposition and three adds give
// the 4 dot products of each row for the 4 vertices, [x0..x3 | y0..y3 | z0..z3 | -], packed
// into one store. full: a whole group that may read and write 16 floats (the next group
// rewrites what it overwrites); else masked loads and stores of exactly Dim * n floats.
template <int Dim, int K>
BBW_AVX512_INLINE void lbs4_avx512(const Affine16* M, const float* V, const std::uint16_t* J,
                                   const float* W, int kk, float* U, Eigen::Index first, int n,
                                   bool full) {
  const __mmask16 scale = Dim == 3 ? 0x7777 : 0x3333;  // lanes that multiply a coordinate
  __m512 r[4];
  for (int i = 0; i < 4; ++i) {
    if (i >= n) {
      r[i] = _mm512_setzero_ps();
      continue;
    }
    const Eigen::Index v = first + i;
    const __m512 p = full ? _mm512_broadcast_f32x4(_mm_loadu_ps(V + Dim * v))
                          : _mm512_broadcast_f32x4(_mm512_castps512_ps128(_mm512_maskz_loadu_ps(
                                static_cast<__mmask16>((1u << Dim) - 1u), V + Dim * v)));
    const __m512 b = lbs_blend_avx512<K>(M, J + v * kk, W + v * kk, kk);
    r[i] = _mm512_mask_mul_ps(b, scale, b, p);
  }
  transpose4_lanes(r[0], r[1], r[2], r[3]);
  const __m512 y = _mm512_add_ps(_mm512_add_ps(r[0], r[1]), _mm512_add_ps(r[2], r[3]));
  const __m512i pack = Dim == 3
                           ? _mm512_setr_epi32(0, 4, 8, 1, 5, 9, 2, 6, 10, 3, 7, 11, 0, 0, 0, 0)
                           : _mm512_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7, 0, 0, 0, 0, 0, 0, 0, 0);
  if (full)
    _mm512_storeu_ps(U + Dim * first, _mm512_permutexvar_ps(pack, y));
  else
    _mm512_mask_storeu_ps(U + Dim * first, first_lanes(Dim * n), _mm512_permutexvar_ps(pack, y));
}

// Per handle [R0 | R1 | R2 | 0], R_r = (A_r0, A_r1, A_r2, t_r) the rows of its affine matrix
// (2D: A_r2 = 0, R2 = 0), from the column table of affine_table.
std::vector<Affine16> affine_rows_avx512(const std::vector<v4<float>>& M) {
  std::vector<Affine16> A(M.size() / 4);
  for (size_t j = 0; j < A.size(); ++j)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) A[j].c[4 * r + c] = M[4 * j + c][r];
  return A;
}

// LBS over [v0, v1), 4 vertices per step. Masked loads and stores are slow on this Zen 5 (the
// whole LBS took about 40% longer with a masked load and store per group), so only the last
// groups of a block use them.
template <int Dim, int K>
BBW_AVX512 void lbs_avx512(const Affine16* M, const float* V, const std::uint16_t* J,
                           const float* W, int k, float* U, Eigen::Index v0, Eigen::Index v1) {
  const int kk = K > 0 ? K : k;
  Eigen::Index v = v0;
  for (; v + 8 <= v1; v += 4) lbs4_avx512<Dim, K>(M, V, J, W, kk, U, v, 4, true);
  for (; v + 4 <= v1; v += 4) lbs4_avx512<Dim, K>(M, V, J, W, kk, U, v, 4, false);
  if (v < v1) lbs4_avx512<Dim, K>(M, V, J, W, kk, U, v, static_cast<int>(v1 - v), false);
}

// Register-table kernels (k = 4, at most 32 handles), 16 vertices per step, one vertex per
// lane: a table entry of every handle sits in two zmm and is fetched for 16 vertices by one
// permutation per entry and slot. The row kernel above is bound by its loads (a table row
// and a weight broadcast per influence); these by their permutations and FMAs: on Zen 5, LBS
// in cache 1.2 against 1.6 ns a vertex, DQS about half the time of dqs_avx2. A permutation
// reads only the low 5 bits of an index, so no index can reach outside the table: the
// largest one is returned for the caller to check after the fact instead of in a pass of its
// own. Short groups (the head up to the peel, the tail) take masked loads and stores, so
// every vertex goes through the same arithmetic whatever the alignment, blocks or threads.

constexpr int kRegisterHandles = 32;

// Entries of handles 0..31 (zero-padded): LBS e[r * 4 + c] = entry (r, c) of the affine
// matrix, c = 0..Dim-1 the linear part, c = Dim the translation; DQS e[0..7] = q0 (w x y z),
// qe (w x y z), and neg[a] bit b set where DQS flips handle b's sign for pivot a.
struct alignas(64) RegisterTable {
  float e[12][kRegisterHandles];
  std::uint32_t neg[kRegisterHandles];
};

RegisterTable lbs_register_table(const std::vector<Affine16>& rows, int dim) {
  RegisterTable R{};
  const int col[4] = {0, 1, dim == 3 ? 2 : 3, 3};
  for (int r = 0; r < dim; ++r)
    for (int c = 0; c <= dim; ++c)
      for (size_t j = 0; j < rows.size(); ++j) R.e[4 * r + c][j] = rows[j].c[4 * r + col[c]];
  return R;
}

// From the DQS table (dual_quaternion_table: q0, qe per handle), signs as signed_table's.
RegisterTable dqs_register_table(const std::vector<v4<float>>& Q, int m) {
  RegisterTable R{};
  for (int j = 0; j < m; ++j)
    for (int c = 0; c < 8; ++c) R.e[c][j] = Q[2 * static_cast<size_t>(j) + c / 4][c % 4];
  for (int a = 0; a < m; ++a)
    for (int b = 0; b < m; ++b)
      if (flips_sign(Q, a, b)) R.neg[a] |= 1u << b;
  return R;
}

BBW_AVX512_INLINE __m512 register_entry(const RegisterTable& R, int e, int half) {
  return _mm512_load_ps(R.e[e] + 16 * half);
}

// Register q (16 lanes of 32 bits) of a run of n 32-bit values at p: whole (Full) or
// masked to the values that exist, so that a short group reads and writes nothing past them.
template <bool Full>
BBW_AVX512_INLINE __m512 load_lanes(const void* p, int n, int q) {
  const float* f = static_cast<const float*>(p) + 16 * q;
  return Full ? _mm512_loadu_ps(f) : _mm512_maskz_loadu_ps(first_lanes(n - 16 * q), f);
}
template <bool Full>
BBW_AVX512_INLINE void store_lanes(float* p, int n, int q, __m512 x) {
  if (Full)
    _mm512_storeu_ps(p + 16 * q, x);
  else
    _mm512_mask_storeu_ps(p + 16 * q, first_lanes(n - 16 * q), x);
}

// A group's lanes hold its 16 vertices in the order sigma(4 L + e) = 4 e + L (lane L of
// 128 bits, element e): the order an in-lane 4 by 4 transposition (unpacks) leaves the
// weights in, cheaper than the cross-lane permutations the natural order needs. Indices and
// coordinates are permuted to match; every lane is computed alike, so the order is invisible
// outside the group.

// Weights and indices of the c <= 16 vertices from v (c = 16 when Full), slot-major: w[s],
// j[s] slot s of each; the lanes of missing vertices hold weight 0 and index 0.
template <bool Full>
BBW_AVX512_INLINE void load_slots16(const float* W, const std::uint16_t* J, Eigen::Index v, int c,
                                    __m512 (&w)[4], __m512i (&j)[4], __m512i& top) {
  const float* p = W + 4 * v;
  for (int q = 0; q < 4; ++q) w[q] = load_lanes<Full>(p, 4 * c, q);  // vertices 4q .. 4q+3
  transpose4_lanes(w[0], w[1], w[2], w[3]);
  // The 4 indices of a vertex are two 32-bit words, (slot 0 | slot 1 << 16) and slots 2, 3.
  const __m512i q0 = _mm512_castps_si512(load_lanes<Full>(J + 4 * v, 2 * c, 0));
  const __m512i q1 = _mm512_castps_si512(load_lanes<Full>(J + 4 * v, 2 * c, 1));
  const __m512i s01 = _mm512_permutex2var_epi32(
      q0, _mm512_setr_epi32(0, 8, 16, 24, 2, 10, 18, 26, 4, 12, 20, 28, 6, 14, 22, 30), q1);
  const __m512i s23 = _mm512_permutex2var_epi32(
      q0, _mm512_setr_epi32(1, 9, 17, 25, 3, 11, 19, 27, 5, 13, 21, 29, 7, 15, 23, 31), q1);
  const __m512i low16 = _mm512_set1_epi32(0xFFFF);
  j[0] = _mm512_and_si512(s01, low16);
  j[1] = _mm512_srli_epi32(s01, 16);
  j[2] = _mm512_and_si512(s23, low16);
  j[3] = _mm512_srli_epi32(s23, 16);
  top = _mm512_max_epu32(
      top, _mm512_max_epu32(_mm512_max_epu32(j[0], j[1]), _mm512_max_epu32(j[2], j[3])));
}

// Coordinates of the count <= 16 vertices from v, one register each (x[2] = 0 in 2D).
template <int Dim, bool Full>
BBW_AVX512_INLINE void load_points16(const float* V, Eigen::Index v, int count, __m512 (&x)[3]) {
  const float* p = V + Dim * v;
  if constexpr (Dim == 3) {
    const __m512 p0 = load_lanes<Full>(p, 3 * count, 0), p1 = load_lanes<Full>(p, 3 * count, 1),
                 p2 = load_lanes<Full>(p, 3 * count, 2);
    // Lanes from p0 | p1 first, then the rest from p2.
    const __m512i a[3] = {_mm512_setr_epi32(0, 12, 24, 0, 3, 15, 27, 0, 6, 18, 30, 0, 9, 21, 0, 0),
                          _mm512_setr_epi32(1, 13, 25, 0, 4, 16, 28, 0, 7, 19, 31, 0, 10, 22, 0, 0),
                          _mm512_setr_epi32(2, 14, 26, 0, 5, 17, 29, 0, 8, 20, 0, 0, 11, 23, 0, 0)};
    const __m512i b[3] = {
        _mm512_setr_epi32(0, 1, 2, 20, 4, 5, 6, 23, 8, 9, 10, 26, 12, 13, 17, 29),
        _mm512_setr_epi32(0, 1, 2, 21, 4, 5, 6, 24, 8, 9, 10, 27, 12, 13, 18, 30),
        _mm512_setr_epi32(0, 1, 2, 22, 4, 5, 6, 25, 8, 9, 16, 28, 12, 13, 19, 31)};
    for (int c = 0; c < 3; ++c)
      x[c] = _mm512_permutex2var_ps(_mm512_permutex2var_ps(p0, a[c], p1), b[c], p2);
  } else {
    const __m512 p0 = load_lanes<Full>(p, 2 * count, 0), p1 = load_lanes<Full>(p, 2 * count, 1);
    x[0] = _mm512_permutex2var_ps(
        p0, _mm512_setr_epi32(0, 8, 16, 24, 2, 10, 18, 26, 4, 12, 20, 28, 6, 14, 22, 30), p1);
    x[1] = _mm512_permutex2var_ps(
        p0, _mm512_setr_epi32(1, 9, 17, 25, 3, 11, 19, 27, 5, 13, 21, 29, 7, 15, 23, 31), p1);
    x[2] = _mm512_setzero_ps();
  }
}

// The inverse of load_points16.
template <int Dim, bool Full>
BBW_AVX512_INLINE void store_points16(float* U, Eigen::Index v, int c, const __m512 (&y)[3]) {
  float* p = U + Dim * v;
  if constexpr (Dim == 3) {
    // Output register q holds floats 16q .. 16q+15 of x0 y0 z0 x1 ...: x and y first (z lanes
    // left), then z.
    const __m512i a[3] = {
        _mm512_setr_epi32(0, 16, 0, 4, 20, 0, 8, 24, 0, 12, 28, 0, 1, 17, 0, 5),
        _mm512_setr_epi32(21, 0, 9, 25, 0, 13, 29, 0, 2, 18, 0, 6, 22, 0, 10, 26),
        _mm512_setr_epi32(0, 14, 30, 0, 3, 19, 0, 7, 23, 0, 11, 27, 0, 15, 31, 0)};
    const __m512i b[3] = {
        _mm512_setr_epi32(0, 1, 16, 3, 4, 20, 6, 7, 24, 9, 10, 28, 12, 13, 17, 15),
        _mm512_setr_epi32(0, 21, 2, 3, 25, 5, 6, 29, 8, 9, 18, 11, 12, 22, 14, 15),
        _mm512_setr_epi32(26, 1, 2, 30, 4, 5, 19, 7, 8, 23, 10, 11, 27, 13, 14, 31)};
    for (int q = 0; q < 3; ++q)
      store_lanes<Full>(
          p, 3 * c, q,
          _mm512_permutex2var_ps(_mm512_permutex2var_ps(y[0], a[q], y[1]), b[q], y[2]));
  } else {
    store_lanes<Full>(
        p, 2 * c, 0,
        _mm512_permutex2var_ps(
            y[0], _mm512_setr_epi32(0, 16, 4, 20, 8, 24, 12, 28, 1, 17, 5, 21, 9, 25, 13, 29),
            y[1]));
    store_lanes<Full>(
        p, 2 * c, 1,
        _mm512_permutex2var_ps(
            y[0], _mm512_setr_epi32(2, 18, 6, 22, 10, 26, 14, 30, 3, 19, 7, 23, 11, 27, 15, 31),
            y[1]));
  }
}

BBW_AVX512_INLINE std::uint32_t max_lane(const __m512i& top) {
  alignas(64) std::uint32_t lanes[16];  // (not _mm512_reduce_max_epu32: GCC 12 bug 105593)
  _mm512_store_si512(lanes, top);
  return *std::max_element(lanes, lanes + 16);
}

// Prefetches the cache lines of vertices v + 256 .. v + 256 + N - 1 in every array of the k = 4
// layout (V and U Dim floats a vertex, J 4 indices, W 4 weights), for the register kernels
// (N = 16) and the baseline (N = 8) alike: with both cores computing, the hardware
// prefetcher alone measured up to about 10% slower (1.2M vertices, 2 threads). A prefetch
// does not fault, so the lines past the ends need no test. (SSE: no target attribute.)
template <int Dim, int N>
inline void prefetch_ahead(const float* V, const std::uint16_t* J, const float* W, const float* U,
                           Eigen::Index v) {
  const Eigen::Index f = v + 256;
  auto fetch = [](const void* p, int bytes) {
    for (int b = 0; b < bytes; b += 64) _mm_prefetch(static_cast<const char*>(p) + b, _MM_HINT_T0);
  };
  fetch(W + 4 * f, 16 * N);
  fetch(J + 4 * f, 8 * N);
  fetch(V + Dim * f, 4 * Dim * N);
  fetch(U + Dim * f, 4 * Dim * N);
}

// How many vertices from v0 to leave to the row kernels so that the register kernel's 64-byte
// accesses start on cache lines in as many of its streams as possible (per 16 vertices: 4
// lines of W, 3 of V, 3 of U, 2 of J). Every block of 8,192 vertices gets the same peel, so
// the split between the kernels does not depend on the thread count.
template <int Dim>
Eigen::Index register_peel(const float* V, const std::uint16_t* J, const float* W, const float* U,
                           Eigen::Index v0) {
  auto on_line = [](const void* p) { return reinterpret_cast<std::uintptr_t>(p) % 64 == 0; };
  Eigen::Index best = 0;
  int best_lines = -1;
  for (Eigen::Index k = 0; k < 16; ++k) {
    const Eigen::Index v = v0 + k;
    const int lines = 4 * on_line(W + 4 * v) + Dim * on_line(V + Dim * v) +
                      Dim * on_line(U + Dim * v) + 2 * on_line(J + 4 * v);
    if (lines > best_lines) {
      best = k;
      best_lines = lines;
    }
  }
  return best;
}

// Runs group(Full, v, c) over [v0, v1): a short group first up to the peel (register_peel),
// then whole groups of 16, then the rest. Every vertex is computed alike in any group, so the
// result does not depend on the peel, the blocks or the threads.
template <int Dim, class Group>
BBW_AVX512_INLINE void register_groups(const float* V, const std::uint16_t* J, const float* W,
                                       const float* U, Eigen::Index v0, Eigen::Index v1,
                                       Group&& group) {
  const Eigen::Index head = std::min(v1 - v0, register_peel<Dim>(V, J, W, U, v0));
  Eigen::Index v = v0;
  if (head > 0) group(std::false_type{}, v, static_cast<int>(head));
  v += head;
  for (; v + 16 <= v1; v += 16) {
    prefetch_ahead<Dim, 16>(V, J, W, U, v);
    group(std::true_type{}, v, 16);
  }
  if (v < v1) group(std::false_type{}, v, static_cast<int>(v1 - v));
}

// LBS over [v0, v1): row r of a vertex is the sum over slots of w_s (A_r(h_s) x + t_r(h_s)).
// Returns the largest index met (for the caller to check).
template <int Dim>
BBW_AVX512 std::uint32_t lbs_registers_avx512(const RegisterTable& R, const float* V,
                                              const std::uint16_t* J, const float* W, float* U,
                                              Eigen::Index v0, Eigen::Index v1) {
  __m512 lo[Dim][Dim + 1], hi[Dim][Dim + 1];
  for (int r = 0; r < Dim; ++r)
    for (int c = 0; c <= Dim; ++c) {
      lo[r][c] = register_entry(R, 4 * r + c, 0);
      hi[r][c] = register_entry(R, 4 * r + c, 1);
    }
  __m512i top = _mm512_setzero_si512();
  register_groups<Dim>(V, J, W, U, v0, v1, [&](auto full, Eigen::Index v, int n) BBW_AVX512_LAMBDA {
    constexpr bool Full = decltype(full)::value;
    __m512 w[4], x[3], y[3];
    __m512i j[4];
    load_slots16<Full>(W, J, v, n, w, j, top);
    load_points16<Dim, Full>(V, v, n, x);
    for (int r = 0; r < Dim; ++r) {
      __m512 acc = _mm512_setzero_ps();
      for (int s = 0; s < 4; ++s) {
        __m512 t = _mm512_permutex2var_ps(lo[r][Dim], j[s], hi[r][Dim]);
        for (int c = Dim - 1; c >= 0; --c)
          t = _mm512_fmadd_ps(_mm512_permutex2var_ps(lo[r][c], j[s], hi[r][c]), x[c], t);
        acc = _mm512_fmadd_ps(w[s], t, acc);
      }
      y[r] = acc;
    }
    store_points16<Dim, Full>(U, v, n, y);
  });
  return max_lane(top);
}

// DQS over [v0, v1) (Kavan et al. 2008, as dqs_group, one vertex per lane): signs aligned to
// the first largest weight's handle by the neg bit table, the blend normalised by an exact
// square root. Returns the largest index met.
template <int Dim>
BBW_AVX512 std::uint32_t dqs_registers_avx512(const RegisterTable& R, const float* V,
                                              const std::uint16_t* J, const float* W, float* U,
                                              Eigen::Index v0, Eigen::Index v1) {
  __m512 lo[8], hi[8];
  for (int c = 0; c < 8; ++c) {
    lo[c] = register_entry(R, c, 0);
    hi[c] = register_entry(R, c, 1);
  }
  const __m512i neg_lo = _mm512_load_si512(R.neg), neg_hi = _mm512_load_si512(R.neg + 16);
  const __m512i one = _mm512_set1_epi32(1);
  const __m512 zero = _mm512_setzero_ps();
  __m512i top = _mm512_setzero_si512();
  register_groups<Dim>(V, J, W, U, v0, v1, [&](auto full, Eigen::Index v, int n) BBW_AVX512_LAMBDA {
    constexpr bool Full = decltype(full)::value;
    __m512 w[4], x[3], y[3];
    __m512i j[4];
    load_slots16<Full>(W, J, v, n, w, j, top);
    __m512 best = w[0];
    __m512i pivot = j[0];
    for (int s = 1; s < 4; ++s) {
      const __mmask16 g = _mm512_cmp_ps_mask(w[s], best, _CMP_GT_OQ);
      best = _mm512_mask_mov_ps(best, g, w[s]);
      pivot = _mm512_mask_mov_epi32(pivot, g, j[s]);
    }
    const __m512i row = _mm512_permutex2var_epi32(neg_lo, pivot, neg_hi);
    __m512 b[8];
    for (int c = 0; c < 8; ++c) b[c] = zero;
    for (int s = 0; s < 4; ++s) {
      const __mmask16 flip = _mm512_test_epi32_mask(_mm512_srlv_epi32(row, j[s]), one);
      const __m512 ws = _mm512_mask_sub_ps(w[s], flip, zero, w[s]);
      for (int c = 0; c < 8; ++c)
        b[c] = _mm512_fmadd_ps(ws, _mm512_permutex2var_ps(lo[c], j[s], hi[c]), b[c]);
    }
    const __m512 n2 = _mm512_fmadd_ps(
        b[0], b[0],
        _mm512_fmadd_ps(b[1], b[1], _mm512_fmadd_ps(b[2], b[2], _mm512_mul_ps(b[3], b[3]))));
    // (Lanes past n: 0 / 0, never stored.)
    const __m512 inv = _mm512_div_ps(_mm512_set1_ps(1.0f), _mm512_sqrt_ps(n2));
    const __m512 qw = _mm512_mul_ps(b[0], inv), ew = _mm512_mul_ps(b[4], inv);
    const __m512 q[3] = {_mm512_mul_ps(b[1], inv), _mm512_mul_ps(b[2], inv),
                         _mm512_mul_ps(b[3], inv)};
    const __m512 e[3] = {_mm512_mul_ps(b[5], inv), _mm512_mul_ps(b[6], inv),
                         _mm512_mul_ps(b[7], inv)};
    load_points16<Dim, Full>(V, v, n, x);
    // a = q x p + w p; p' = p + 2 (q x a + w e - ew q + q x e), component c from c+1, c+2.
    __m512 a[3];
    for (int c = 0; c < 3; ++c) {
      const int c1 = (c + 1) % 3, c2 = (c + 2) % 3;
      a[c] = _mm512_fmadd_ps(qw, x[c], _mm512_fmsub_ps(q[c1], x[c2], _mm512_mul_ps(q[c2], x[c1])));
    }
    for (int c = 0; c < Dim; ++c) {
      const int c1 = (c + 1) % 3, c2 = (c + 2) % 3;
      const __m512 cross_a = _mm512_fmsub_ps(q[c1], a[c2], _mm512_mul_ps(q[c2], a[c1]));
      const __m512 cross_e = _mm512_fmsub_ps(q[c1], e[c2], _mm512_mul_ps(q[c2], e[c1]));
      const __m512 we = _mm512_fmsub_ps(qw, e[c], _mm512_mul_ps(ew, q[c]));
      const __m512 t = _mm512_add_ps(_mm512_add_ps(cross_a, we), cross_e);  // as dqs_apply8_avx2
      y[c] = _mm512_fmadd_ps(_mm512_set1_ps(2.0f), t, x[c]);
    }
    store_points16<Dim, Full>(U, v, n, y);
  });
  return max_lane(top);
}

#endif  // BBW_SKIN_AVX2

// The fixed-k kernels over all vertices. table is the portable table; level 1 (AVX2) and 2
// (AVX-512), float only, take the x86 kernels with their copies of it; 0 the portable one.
template <class S, int Dim, int K>
void run_fixed(bool dual, int level, const S* V, const FixedInfluences<S>& I,
               const std::vector<v4<S>>& table, S* U, int threads) {
  const int k = I.k;
  const std::uint16_t* J = I.J.data();
  const S* W = I.W.data();
  std::atomic<bool> bad{false};
  auto check = [&](Eigen::Index v0, Eigen::Index v1) {
    // Indices are checked block by block, just before use (then in cache), not in a
    // separate pass over all of J.
    std::uint16_t jmax = 0;
    for (Eigen::Index e = v0 * k; e < v1 * k; ++e) jmax = std::max(jmax, J[e]);
    if (jmax >= I.num_handles) bad = true;
    return jmax < I.num_handles;
  };
#if BBW_SKIN_AVX2
  if constexpr (std::is_same_v<S, float>) {
    if (level > 0) {
      auto check_avx2 = [&](Eigen::Index v0, Eigen::Index v1) {
        const bool ok = max_index_avx2(J + v0 * k, (v1 - v0) * k) < I.num_handles;
        if (!ok) bad = true;
        return ok;
      };
      const int m = I.num_handles;
      // The register-table kernels (AVX-512, k = 4, at most 32 handles) need no other table.
      const bool registers = level == 2 && K == 4 && m <= kRegisterHandles;
      if (dual) {
        const RegisterTable R = registers ? dqs_register_table(table, m) : RegisterTable{};
        const std::vector<Dual8> Q = registers ? std::vector<Dual8>() : dual_table_avx2(table);
        // The signed table when it is small (m <= 90: at most 256 KiB, cache resident) and
        // cheap next to the vertices (m^2 entries).
        const std::vector<Dual8> signed_q = !registers && m <= 90 && Eigen::Index(m) * m <= I.rows()
                                                ? signed_table(table, m)
                                                : std::vector<Dual8>();
        const Dual8* sp = signed_q.empty() ? nullptr : signed_q.data();
        for_blocks(I.rows(), threads, [&](Eigen::Index v0, Eigen::Index v1) {
          if (registers) {
            if (dqs_registers_avx512<Dim>(R, V, J, W, U, v0, v1) >= std::uint32_t(m)) bad = true;
            return;
          }
          // An AVX-512 DQS with one blend per 128-bit lane measured slower than this one.
          if (check_avx2(v0, v1)) dqs_avx2<Dim, K>(Q.data(), sp, m, V, J, W, k, U, v0, v1);
        });
      } else {
        const std::vector<Affine16> M =
            level == 2 ? affine_rows_avx512(table) : affine_table_avx2(table);
        const RegisterTable R = registers ? lbs_register_table(M, Dim) : RegisterTable{};
        for_blocks(I.rows(), threads, [&](Eigen::Index v0, Eigen::Index v1) {
          if (registers) {
            if (lbs_registers_avx512<Dim>(R, V, J, W, U, v0, v1) >= std::uint32_t(m)) bad = true;
            return;
          }
          if (!check_avx2(v0, v1)) return;
          if (level == 2)
            lbs_avx512<Dim, K>(M.data(), V, J, W, k, U, v0, v1);
          else
            lbs_avx2<Dim, K>(M.data(), V, J, W, k, U, v0, v1);
        });
      }
    }
  }
#endif
  if (level == 0) {
    for_blocks(I.rows(), threads, [&](Eigen::Index v0, Eigen::Index v1) {
      if (!check(v0, v1)) return;
      skin_range<S, Dim, K>(dual, table.data(), V, U, v0, v1, [&](Eigen::Index v, int& n) {
        n = k;
        return std::pair<const std::uint16_t*, const S*>(J + v * k, W + v * k);
      });
    });
  }
  if (bad)
    throw InvalidInput("influences refer to a handle beyond the " + std::to_string(I.num_handles) +
                       " handles");
}

// 0 portable, 1 AVX2, 2 AVX-512: the kernel asked for (available, checked by the caller), or
// for automatic the best the CPU has.
int kernel_level(detail::SkinKernel kernel) {
  switch (kernel) {
    case detail::SkinKernel::portable:
      return 0;
    case detail::SkinKernel::avx2:
      return 1;
    case detail::SkinKernel::avx512:
      return 2;
    case detail::SkinKernel::automatic:
      break;
  }
  return detail::skin_avx512_available() ? 2 : detail::skin_avx2_available() ? 1 : 0;
}

template <class S>
void skin_fixed(detail::SkinKernel kernel, bool dual, const PointsT<S>& V,
                const FixedInfluences<S>& I, const Pose& T, PointsT<S>& U, int threads) {
  const char* what = dual ? "dqs" : "lbs";
  if (kernel == detail::SkinKernel::avx2 && !detail::skin_avx2_available())
    throw InvalidInput(std::string(what) + ": the AVX2 kernel is not available on this machine");
  if (kernel == detail::SkinKernel::avx512 && !detail::skin_avx512_available())
    throw InvalidInput(std::string(what) + ": the AVX-512 kernel is not available on this machine");
  check_sizes(V.rows(), V.cols(), I.rows(), I.num_handles, T, what);
  if (I.J.size() != I.W.size())
    throw InvalidInput(std::string(what) + ": influence indices and weights differ in size");
  const int dim = static_cast<int>(V.cols());
  U.resize(V.rows(), dim);
  if (V.rows() == 0) return;
  const std::vector<v4<S>> table = dual ? dual_quaternion_table<S>(T, I.num_handles, dim)
                                        : affine_table<S>(T, I.num_handles, dim);
  const int level = std::is_same_v<S, float> ? kernel_level(kernel) : 0;
  auto go = [&](auto dim_tag, auto k_tag) {
    run_fixed<S, decltype(dim_tag)::value, decltype(k_tag)::value>(dual, level, V.data(), I, table,
                                                                   U.data(), threads);
  };
  using D2 = std::integral_constant<int, 2>;
  using D3 = std::integral_constant<int, 3>;
  using K4 = std::integral_constant<int, 4>;
  using K8 = std::integral_constant<int, 8>;
  using Kn = std::integral_constant<int, 0>;
  if (dim == 3) {
    if (I.k == 4) return go(D3{}, K4{});
    if (I.k == 8) return go(D3{}, K8{});
    return go(D3{}, Kn{});
  }
  if (I.k == 4) return go(D2{}, K4{});
  if (I.k == 8) return go(D2{}, K8{});
  return go(D2{}, Kn{});
}

template <int Dim>
void run_sparse(bool dual, const PointsT<double>& V, const SparseInfluences& I,
                const std::vector<v4<double>>& table, PointsT<double>& U, int threads) {
  for_blocks(I.rows(), threads, [&](Eigen::Index v0, Eigen::Index v1) {
    skin_range<double, Dim, 0>(
        dual, table.data(), V.data(), U.data(), v0, v1, [&](Eigen::Index v, int& n) {
          const int e0 = I.offsets[v];
          n = I.offsets[v + 1] - e0;
          return std::pair<const int*, const double*>(I.J.data() + e0, I.W.data() + e0);
        });
  });
}

void skin_sparse(bool dual, const Eigen::MatrixXd& V, const SparseInfluences& I, const Pose& T,
                 Eigen::MatrixXd& U, int threads) {
  const char* what = dual ? "dqs" : "lbs";
  check_sizes(V.rows(), V.cols(), I.rows(), I.num_handles, T, what);
  if (I.offsets.size() != static_cast<size_t>(V.rows()) + 1 || I.offsets[0] != 0 ||
      static_cast<size_t>(I.offsets.back()) != I.J.size() || I.J.size() != I.W.size())
    throw InvalidInput(std::string(what) + ": malformed sparse influences");
  for (Eigen::Index v = 0; v < V.rows(); ++v) {
    if (I.offsets[v + 1] < I.offsets[v])
      throw InvalidInput(std::string(what) + ": malformed sparse influences at vertex " +
                         std::to_string(v));
    if (dual && I.offsets[v + 1] == I.offsets[v])
      throw InvalidInput("dqs: vertex " + std::to_string(v) + " has no weight");
  }
  for (int j : I.J)
    if (j < 0 || j >= I.num_handles)
      throw InvalidInput(std::string(what) + ": influence refers to handle " + std::to_string(j) +
                         " of " + std::to_string(I.num_handles));
  const int dim = static_cast<int>(V.cols());
  const PointsT<double> Vr = V;
  PointsT<double> Ur(V.rows(), dim);
  if (V.rows() > 0) {
    const std::vector<v4<double>> table = dual
                                              ? dual_quaternion_table<double>(T, I.num_handles, dim)
                                              : affine_table<double>(T, I.num_handles, dim);
    if (dim == 3)
      run_sparse<3>(dual, Vr, I, table, Ur, threads);
    else
      run_sparse<2>(dual, Vr, I, table, Ur, threads);
  }
  U = Ur;
}

}  // namespace

template <class Scalar>
void lbs(const PointsT<Scalar>& V, const FixedInfluences<Scalar>& I, const Pose& T,
         PointsT<Scalar>& U, int threads) {
  skin_fixed<Scalar>(detail::SkinKernel::automatic, false, V, I, T, U, threads);
}
template <class Scalar>
void dqs(const PointsT<Scalar>& V, const FixedInfluences<Scalar>& I, const Pose& T,
         PointsT<Scalar>& U, int threads) {
  skin_fixed<Scalar>(detail::SkinKernel::automatic, true, V, I, T, U, threads);
}
template void lbs<float>(const PointsT<float>&, const FixedInfluences<float>&, const Pose&,
                         PointsT<float>&, int);
template void lbs<double>(const PointsT<double>&, const FixedInfluences<double>&, const Pose&,
                          PointsT<double>&, int);
template void dqs<float>(const PointsT<float>&, const FixedInfluences<float>&, const Pose&,
                         PointsT<float>&, int);
template void dqs<double>(const PointsT<double>&, const FixedInfluences<double>&, const Pose&,
                          PointsT<double>&, int);

bool detail::skin_avx2_available() {
#if BBW_SKIN_AVX2
  static const bool ok = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return ok;
#else
  return false;
#endif
}

bool detail::skin_avx512_available() {
#if BBW_SKIN_AVX2
  static const bool ok = skin_avx2_available() && __builtin_cpu_supports("avx512f");
  return ok;
#else
  return false;
#endif
}

template <class Scalar>
void detail::skin_fixed_with(SkinKernel kernel, bool dual, const PointsT<Scalar>& V,
                             const FixedInfluences<Scalar>& I, const Pose& T, PointsT<Scalar>& U,
                             int threads) {
  skin_fixed<Scalar>(kernel, dual, V, I, T, U, threads);
}
template void detail::skin_fixed_with<float>(SkinKernel, bool, const PointsT<float>&,
                                             const FixedInfluences<float>&, const Pose&,
                                             PointsT<float>&, int);
template void detail::skin_fixed_with<double>(SkinKernel, bool, const PointsT<double>&,
                                              const FixedInfluences<double>&, const Pose&,
                                              PointsT<double>&, int);

void lbs(const Eigen::MatrixXd& V, const SparseInfluences& I, const Pose& T, Eigen::MatrixXd& U,
         int threads) {
  skin_sparse(false, V, I, T, U, threads);
}
void dqs(const Eigen::MatrixXd& V, const SparseInfluences& I, const Pose& T, Eigen::MatrixXd& U,
         int threads) {
  skin_sparse(true, V, I, T, U, threads);
}

Eigen::MatrixXd lbs(const Eigen::MatrixXd& V, const Eigen::MatrixXd& W, const Pose& T,
                    int threads) {
  Eigen::MatrixXd U;
  skin_sparse(false, V, sparse_influences(W), T, U, threads);
  return U;
}
Eigen::MatrixXd dqs(const Eigen::MatrixXd& V, const Eigen::MatrixXd& W, const Pose& T,
                    int threads) {
  Eigen::MatrixXd U;
  skin_sparse(true, V, sparse_influences(W), T, U, threads);
  return U;
}

// ---------------------------------------------------------------------------------------

Eigen::VectorXd vertex_depth(const Eigen::MatrixXd& W, const Eigen::VectorXd& handle_depth) {
  if (W.cols() != handle_depth.size())
    throw InvalidInput("depth: " + std::to_string(W.cols()) + " weight columns but " +
                       std::to_string(handle_depth.size()) + " handle depths");
  return W * handle_depth;
}

std::vector<int> depth_order(const Eigen::MatrixXi& F, const Eigen::VectorXd& vertex_depth) {
  const int nf = static_cast<int>(F.rows());
  std::vector<double> key(nf, 0.0);
  for (int f = 0; f < nf; ++f) {
    for (int c = 0; c < F.cols(); ++c) {
      const int v = F(f, c);
      if (v < 0 || v >= vertex_depth.size())
        throw InvalidInput("depth: face " + std::to_string(f) + " refers to vertex " +
                           std::to_string(v) + " of " + std::to_string(vertex_depth.size()));
      key[f] += vertex_depth(v);
    }
    key[f] /= std::max<Eigen::Index>(F.cols(), 1);
  }
  std::vector<int> order(nf);
  for (int f = 0; f < nf; ++f) order[f] = f;
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return key[a] < key[b]; });
  return order;
}

Eigen::MatrixXi depth_sorted_faces(const Eigen::MatrixXi& F, const Eigen::VectorXd& vertex_depth) {
  const std::vector<int> order = depth_order(F, vertex_depth);
  Eigen::MatrixXi G(F.rows(), F.cols());
  for (size_t i = 0; i < order.size(); ++i) G.row(static_cast<Eigen::Index>(i)) = F.row(order[i]);
  return G;
}

}  // namespace bbw

namespace bbw {

namespace {

template <class S, int Dim, int K>
void stream_kernel(const S* V, const std::uint16_t* J, const S* W, int k, S* U, Eigen::Index v0,
                   Eigen::Index v1) {
  const int kk = K > 0 ? K : k;
  for (Eigen::Index v = v0; v < v1; ++v) {
    S a = S(0);
    unsigned sj = 0;
    for (int s = 0; s < kk; ++s) {
      a += W[v * kk + s];
      sj += J[v * kk + s];
    }
    a += static_cast<S>(sj);
    for (int c = 0; c < Dim; ++c) U[v * Dim + c] = V[v * Dim + c] + a;
  }
}

#if BBW_SKIN_AVX2
// The baseline for float, k = 4, 3D, 8 vertices per step. The scalar loop is bound by its
// instructions (about twice the time of this one on one core, on a 1.2M-vertex mesh), not by
// memory, so it would flatter the kernels; this one moves the same bytes with few enough
// instructions to be bound by memory. The sums are the same, rounded in another order.
BBW_AVX2 void stream_avx2_3d_k4(const float* V, const std::uint16_t* J, const float* W, float* U,
                                Eigen::Index v0, Eigen::Index v1) {
  const __m256i order = _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7);
  const __m256i x0 = _mm256_setr_epi32(0, 0, 0, 1, 1, 1, 2, 2);
  const __m256i x1 = _mm256_setr_epi32(2, 3, 3, 3, 4, 4, 4, 5);
  const __m256i x2 = _mm256_setr_epi32(5, 5, 6, 6, 6, 7, 7, 7);
  Eigen::Index v = v0;
  for (; v + 8 <= v1; v += 8) {
    prefetch_ahead<3, 8>(V, J, W, U, v);
    // Per-vertex sums of 4 weights and of 4 indices: two horizontal adds per 128-bit half
    // give the 8 vertices as (0 2 4 6 | 1 3 5 7), then one permutation.
    const float* w = W + 4 * v;
    const __m256 ws =
        _mm256_hadd_ps(_mm256_hadd_ps(_mm256_loadu_ps(w), _mm256_loadu_ps(w + 8)),
                       _mm256_hadd_ps(_mm256_loadu_ps(w + 16), _mm256_loadu_ps(w + 24)));
    const std::uint16_t* j = J + 4 * v;
    auto idx8 = [j](int o) BBW_AVX2_LAMBDA {
      return _mm256_cvtepu16_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(j + o)));
    };
    const __m256i js = _mm256_hadd_epi32(_mm256_hadd_epi32(idx8(0), idx8(8)),
                                         _mm256_hadd_epi32(idx8(16), idx8(24)));
    const __m256 a = _mm256_permutevar8x32_ps(_mm256_add_ps(ws, _mm256_cvtepi32_ps(js)), order);
    float* u = U + 3 * v;
    const float* x = V + 3 * v;
    _mm256_storeu_ps(u, _mm256_add_ps(_mm256_loadu_ps(x), _mm256_permutevar8x32_ps(a, x0)));
    _mm256_storeu_ps(u + 8, _mm256_add_ps(_mm256_loadu_ps(x + 8), _mm256_permutevar8x32_ps(a, x1)));
    _mm256_storeu_ps(u + 16,
                     _mm256_add_ps(_mm256_loadu_ps(x + 16), _mm256_permutevar8x32_ps(a, x2)));
  }
  stream_kernel<float, 3, 4>(V, J, W, 4, U, v, v1);
}
#endif

template <class Scalar>
void stream_baseline_impl(detail::SkinKernel kernel, const PointsT<Scalar>& V,
                          const FixedInfluences<Scalar>& I, PointsT<Scalar>& U, int threads) {
  check_sizes(V.rows(), V.cols(), I.rows(), I.num_handles, Pose(I.num_handles), "baseline");
  if (kernel == detail::SkinKernel::avx2 && !detail::skin_avx2_available())
    throw InvalidInput("baseline: the AVX2 kernel is not available on this machine");
  if (kernel == detail::SkinKernel::avx512 && !detail::skin_avx512_available())
    throw InvalidInput("baseline: the AVX-512 kernel is not available on this machine");
  const int dim = static_cast<int>(V.cols());
  U.resize(V.rows(), dim);
  auto go = [&](auto kernel_fn) {
    for_blocks(V.rows(), threads, [&](Eigen::Index v0, Eigen::Index v1) {
      kernel_fn(V.data(), I.J.data(), I.W.data(), I.k, U.data(), v0, v1);
    });
  };
#if BBW_SKIN_AVX2
  if constexpr (std::is_same_v<Scalar, float>) {
    if (kernel != detail::SkinKernel::portable && detail::skin_avx2_available() && dim == 3 &&
        I.k == 4) {
      for_blocks(V.rows(), threads, [&](Eigen::Index v0, Eigen::Index v1) {
        stream_avx2_3d_k4(V.data(), I.J.data(), I.W.data(), U.data(), v0, v1);
      });
      return;
    }
  }
#endif
  if (dim == 3)
    I.k == 4 ? go(stream_kernel<Scalar, 3, 4>) : go(stream_kernel<Scalar, 3, 0>);
  else
    I.k == 4 ? go(stream_kernel<Scalar, 2, 4>) : go(stream_kernel<Scalar, 2, 0>);
}

}  // namespace

template <class Scalar>
void stream_baseline(const PointsT<Scalar>& V, const FixedInfluences<Scalar>& I, PointsT<Scalar>& U,
                     int threads) {
  stream_baseline_impl(detail::SkinKernel::automatic, V, I, U, threads);
}
template <class Scalar>
void detail::stream_baseline_with(SkinKernel kernel, const PointsT<Scalar>& V,
                                  const FixedInfluences<Scalar>& I, PointsT<Scalar>& U,
                                  int threads) {
  stream_baseline_impl(kernel, V, I, U, threads);
}
template void detail::stream_baseline_with<float>(SkinKernel, const PointsT<float>&,
                                                  const FixedInfluences<float>&, PointsT<float>&,
                                                  int);
template void detail::stream_baseline_with<double>(SkinKernel, const PointsT<double>&,
                                                   const FixedInfluences<double>&, PointsT<double>&,
                                                   int);
template void stream_baseline<float>(const PointsT<float>&, const FixedInfluences<float>&,
                                     PointsT<float>&, int);
template void stream_baseline<double>(const PointsT<double>&, const FixedInfluences<double>&,
                                      PointsT<double>&, int);

}  // namespace bbw
