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

#include "bbw/error.hpp"
#include "qp/parallel.hpp"

#if defined(__SSE2__)
#include <immintrin.h>
#endif

// Every vector-typed function below is internal (anonymous namespace), so the ABI note
// GCC gives for 32-byte vectors without AVX does not apply.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wpsabi"
#endif

namespace bbw {

namespace {

constexpr Eigen::Index kBlock = 8192;  // vertices per task: large enough to amortise, small
                                       // enough to balance two or more workers

template <class F>
void for_blocks(Eigen::Index n, int threads, F&& f) {
  const Eigen::Index blocks = (n + kBlock - 1) / kBlock;
  const int workers = static_cast<int>(
      std::min<Eigen::Index>(detail::resolve_threads(threads), std::max<Eigen::Index>(blocks, 1)));
  detail::parallel_for(static_cast<int>(blocks), workers, [&](int b, int) {
    const Eigen::Index v0 = b * kBlock;
    f(v0, std::min(n, v0 + kBlock));
  });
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
inline v4<double> vsqrt(v4<double> a) {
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
inline v4<S> flip_where_negative(v4<S> w, v4<S> d) {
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
template <class S, int K, class Idx>
inline void dqs_blend(const v4<S>* Q, const Idx* j, const S* w, int n, v4<S>& b0, v4<S>& be) {
  const int nn = K > 0 ? K : n;
  int pivot = 0;
  S wp = w[0];
  for (int s = 1; s < nn; ++s) {
    const bool g = w[s] > wp;
    pivot = g ? s : pivot;
    wp = g ? w[s] : wp;
  }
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

template <class S, int Dim, int K>
void run_fixed(bool dual, const S* V, const FixedInfluences<S>& I, const std::vector<v4<S>>& table,
               S* U, int threads) {
  const int k = I.k;
  const std::uint16_t* J = I.J.data();
  const S* W = I.W.data();
  std::atomic<bool> bad{false};
  for_blocks(I.rows(), threads, [&](Eigen::Index v0, Eigen::Index v1) {
    // Indices are checked block by block, just before use (then in cache), not in a
    // separate pass over all of J.
    std::uint16_t jmax = 0;
    for (Eigen::Index e = v0 * k; e < v1 * k; ++e) jmax = std::max(jmax, J[e]);
    if (jmax >= I.num_handles) {
      bad = true;
      return;
    }
    skin_range<S, Dim, K>(dual, table.data(), V, U, v0, v1, [&](Eigen::Index v, int& n) {
      n = k;
      return std::pair<const std::uint16_t*, const S*>(J + v * k, W + v * k);
    });
  });
  if (bad)
    throw InvalidInput("influences refer to a handle beyond the " + std::to_string(I.num_handles) +
                       " handles");
}

template <class S>
void skin_fixed(bool dual, const PointsT<S>& V, const FixedInfluences<S>& I, const Pose& T,
                PointsT<S>& U, int threads) {
  const char* what = dual ? "dqs" : "lbs";
  check_sizes(V.rows(), V.cols(), I.rows(), I.num_handles, T, what);
  if (I.J.size() != I.W.size())
    throw InvalidInput(std::string(what) + ": influence indices and weights differ in size");
  const int dim = static_cast<int>(V.cols());
  U.resize(V.rows(), dim);
  if (V.rows() == 0) return;
  const std::vector<v4<S>> table = dual ? dual_quaternion_table<S>(T, I.num_handles, dim)
                                        : affine_table<S>(T, I.num_handles, dim);
  auto go = [&](auto dim_tag, auto k_tag) {
    run_fixed<S, decltype(dim_tag)::value, decltype(k_tag)::value>(dual, V.data(), I, table,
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
  skin_fixed<Scalar>(false, V, I, T, U, threads);
}
template <class Scalar>
void dqs(const PointsT<Scalar>& V, const FixedInfluences<Scalar>& I, const Pose& T,
         PointsT<Scalar>& U, int threads) {
  skin_fixed<Scalar>(true, V, I, T, U, threads);
}
template void lbs<float>(const PointsT<float>&, const FixedInfluences<float>&, const Pose&,
                         PointsT<float>&, int);
template void lbs<double>(const PointsT<double>&, const FixedInfluences<double>&, const Pose&,
                          PointsT<double>&, int);
template void dqs<float>(const PointsT<float>&, const FixedInfluences<float>&, const Pose&,
                         PointsT<float>&, int);
template void dqs<double>(const PointsT<double>&, const FixedInfluences<double>&, const Pose&,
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

}  // namespace

template <class Scalar>
void stream_baseline(const PointsT<Scalar>& V, const FixedInfluences<Scalar>& I, PointsT<Scalar>& U,
                     int threads) {
  check_sizes(V.rows(), V.cols(), I.rows(), I.num_handles, Pose(I.num_handles), "baseline");
  const int dim = static_cast<int>(V.cols());
  U.resize(V.rows(), dim);
  auto go = [&](auto kernel) {
    for_blocks(V.rows(), threads, [&](Eigen::Index v0, Eigen::Index v1) {
      kernel(V.data(), I.J.data(), I.W.data(), I.k, U.data(), v0, v1);
    });
  };
  if (dim == 3)
    I.k == 4 ? go(stream_kernel<Scalar, 3, 4>) : go(stream_kernel<Scalar, 3, 0>);
  else
    I.k == 4 ? go(stream_kernel<Scalar, 2, 4>) : go(stream_kernel<Scalar, 2, 0>);
}
template void stream_baseline<float>(const PointsT<float>&, const FixedInfluences<float>&,
                                     PointsT<float>&, int);
template void stream_baseline<double>(const PointsT<double>&, const FixedInfluences<double>&,
                                      PointsT<double>&, int);

}  // namespace bbw
