#include "qp/supernodal_solve.hpp"

#include <immintrin.h>

#include <cstddef>
#include <stdexcept>
#include <string>

namespace bbw::detail {

namespace {

// Helpers are inlined into the per-instruction-set entry points below.
#define BBW_SOLVE_INLINE __attribute__((always_inline)) inline
#define BBW_SOLVE_INLINE_LAMBDA __attribute__((always_inline))

// Rows updated (forward) or columns accumulated (backward) together: the right-hand
// sides of a row are loaded once for four of them.
constexpr int kMaxBlock = 4;

// The kernel is compiled once per instruction set: the same body
// (supernodal_solve_body.inc) in a namespace whose every function carries that target
// (a pragma region: attributes cannot be template parameters) and whose vector
// operations are that set's.
#define BBW_PRAGMA(...) _Pragma(#__VA_ARGS__)
#if defined(__clang__)
#define BBW_TARGET_PUSH(t) \
  BBW_PRAGMA(clang attribute push(__attribute__((target(t))), apply_to = function))
#define BBW_TARGET_POP BBW_PRAGMA(clang attribute pop)
#else
#define BBW_TARGET_PUSH(t) BBW_PRAGMA(GCC push_options) BBW_PRAGMA(GCC target(t))
#define BBW_TARGET_POP BBW_PRAGMA(GCC pop_options)
#endif
#define BBW_VECTOR_OPS(VT, P, LANES, REGISTERS) \
  using V = VT;                                 \
  constexpr int kLanes = LANES;                 \
  constexpr int kRegisters = REGISTERS;         \
  BBW_SOLVE_INLINE V zero() {                   \
    return P##_setzero_pd();                    \
  }                                             \
  BBW_SOLVE_INLINE V set1(double a) {           \
    return P##_set1_pd(a);                      \
  }                                             \
  BBW_SOLVE_INLINE V load(const double* p) {    \
    return P##_load_pd(p);                      \
  }                                             \
  BBW_SOLVE_INLINE void store(double* p, V v) { \
    P##_store_pd(p, v);                         \
  }                                             \
  BBW_SOLVE_INLINE V fmadd(V a, V b, V c) {     \
    return P##_fmadd_pd(a, b, c);               \
  }                                             \
  BBW_SOLVE_INLINE V fnmadd(V a, V b, V c) {    \
    return P##_fnmadd_pd(a, b, c);              \
  }                                             \
  BBW_SOLVE_INLINE V mul(V a, V b) {            \
    return P##_mul_pd(a, b);                    \
  }                                             \
  BBW_SOLVE_INLINE V sub(V a, V b) {            \
    return P##_sub_pd(a, b);                    \
  }

BBW_TARGET_PUSH("avx2,fma")
namespace isa_avx2 {
BBW_VECTOR_OPS(__m256d, _mm256, 4, 16)
#include "qp/supernodal_solve_body.inc"
}  // namespace isa_avx2
BBW_TARGET_POP

BBW_TARGET_PUSH("avx512f,avx2,fma")
namespace isa_avx512 {
BBW_VECTOR_OPS(__m512d, _mm512, 8, 32)
#include "qp/supernodal_solve_body.inc"
}  // namespace isa_avx512
BBW_TARGET_POP

bool has_avx2() {
  static const bool ok = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return ok;
}

bool has_avx512() {
  static const bool ok = has_avx2() && __builtin_cpu_supports("avx512f");
  return ok;
}

}  // namespace

const char* to_string(SolveIsa isa) {
  switch (isa) {
    case SolveIsa::best:
      return "best";
    case SolveIsa::avx2:
      return "avx2";
    case SolveIsa::avx512:
      return "avx512";
  }
  return "?";
}

bool supernodal_solve_available(SolveIsa isa) {
  return isa == SolveIsa::avx512 ? has_avx512() : has_avx2();
}

void supernodal_solve(const SupernodalFactor& L, double* Y, int width, SolveIsa isa) {
  if (!supernodal_solve_available(isa))
    throw std::invalid_argument(std::string("supernodal_solve: this machine has no ") +
                                to_string(isa) + " kernel");
  const bool wide = isa == SolveIsa::avx512 || (isa == SolveIsa::best && has_avx512());
  const bool done = wide ? isa_avx512::solve(L, Y, width) : isa_avx2::solve(L, Y, width);
  if (!done) throw std::invalid_argument("supernodal_solve: unsupported row width");
}

}  // namespace bbw::detail
