#include "qp/supernodal_solve.hpp"

#include <immintrin.h>

#include <cstddef>

namespace bbw::detail {

namespace {

// Helpers are inlined into the per-instruction-set entry points below.
#define BBW_SOLVE_INLINE __attribute__((always_inline)) inline

// Rows updated (forward) or columns accumulated (backward) together: the right-hand
// sides of a row are loaded once for four of them.
constexpr int kBlock = 4;

// The kernel is compiled once per instruction set: the same body
// (supernodal_solve_body.inc) in a namespace whose every function carries that target
// and whose vector operations are that set's.
#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx2,fma"))), apply_to = function)
#else
#pragma GCC push_options
#pragma GCC target("avx2,fma")
#endif
namespace isa_avx2 {

using V = __m256d;
constexpr int kLanes = 4;
BBW_SOLVE_INLINE V zero() {
  return _mm256_setzero_pd();
}
BBW_SOLVE_INLINE V set1(double a) {
  return _mm256_set1_pd(a);
}
BBW_SOLVE_INLINE V load(const double* p) {
  return _mm256_load_pd(p);
}
BBW_SOLVE_INLINE void store(double* p, V v) {
  _mm256_store_pd(p, v);
}
BBW_SOLVE_INLINE V fmadd(V a, V b, V c) {
  return _mm256_fmadd_pd(a, b, c);
}
BBW_SOLVE_INLINE V fnmadd(V a, V b, V c) {
  return _mm256_fnmadd_pd(a, b, c);
}
BBW_SOLVE_INLINE V mul(V a, V b) {
  return _mm256_mul_pd(a, b);
}
BBW_SOLVE_INLINE V sub(V a, V b) {
  return _mm256_sub_pd(a, b);
}

#include "qp/supernodal_solve_body.inc"

void solve(const SupernodalFactor& L, double* Y, int chunks) {
  switch (chunks) {
    case 1:
      solve_body<1>(L, Y);
      break;
    case 2:
      solve_body<2>(L, Y);
      break;
    case 3:
      solve_body<3>(L, Y);
      break;
    default:
      solve_body<4>(L, Y);
      break;
  }
}

}  // namespace isa_avx2
#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC pop_options
#endif

#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx512f,avx2,fma"))), apply_to = function)
#else
#pragma GCC push_options
#pragma GCC target("avx512f,avx2,fma")
#endif
namespace isa_avx512 {

using V = __m512d;
constexpr int kLanes = 8;
BBW_SOLVE_INLINE V zero() {
  return _mm512_setzero_pd();
}
BBW_SOLVE_INLINE V set1(double a) {
  return _mm512_set1_pd(a);
}
BBW_SOLVE_INLINE V load(const double* p) {
  return _mm512_load_pd(p);
}
BBW_SOLVE_INLINE void store(double* p, V v) {
  _mm512_store_pd(p, v);
}
BBW_SOLVE_INLINE V fmadd(V a, V b, V c) {
  return _mm512_fmadd_pd(a, b, c);
}
BBW_SOLVE_INLINE V fnmadd(V a, V b, V c) {
  return _mm512_fnmadd_pd(a, b, c);
}
BBW_SOLVE_INLINE V mul(V a, V b) {
  return _mm512_mul_pd(a, b);
}
BBW_SOLVE_INLINE V sub(V a, V b) {
  return _mm512_sub_pd(a, b);
}

#include "qp/supernodal_solve_body.inc"

void solve(const SupernodalFactor& L, double* Y, int chunks) {
  switch (chunks) {
    case 1:
      solve_body<1>(L, Y);
      break;
    case 2:
      solve_body<2>(L, Y);
      break;
    case 3:
      solve_body<3>(L, Y);
      break;
    default:
      solve_body<4>(L, Y);
      break;
  }
}

}  // namespace isa_avx512
#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC pop_options
#endif

bool has_avx512() {
  static const bool ok = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx2") &&
                         __builtin_cpu_supports("fma");
  return ok;
}

}  // namespace

bool supernodal_solve_available() {
  static const bool ok = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return ok;
}

void supernodal_solve(const SupernodalFactor& L, double* Y, int chunks) {
  if (has_avx512())
    isa_avx512::solve(L, Y, chunks);
  else
    isa_avx2::solve(L, Y, chunks);
}

}  // namespace bbw::detail
