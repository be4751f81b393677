#include "qp/supernodal_solve.hpp"

#include <immintrin.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <numeric>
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

namespace {

void check_isa(SolveIsa isa) {
  if (!supernodal_solve_available(isa))
    throw std::invalid_argument(std::string("supernodal_solve: this machine has no ") +
                                to_string(isa) + " kernel");
}

bool wide_isa(SolveIsa isa) {
  return isa == SolveIsa::avx512 || (isa == SolveIsa::best && has_avx512());
}

void run_sweep(const SupernodalFactor& L, bool forward, const int* rows,
               const std::vector<int>& list, double* Y, int width, SolveIsa isa, int cb, int ce) {
  check_isa(isa);
  const int count = static_cast<int>(list.size());
  const bool done = wide_isa(isa)
                        ? isa_avx512::sweep(L, forward, rows, list.data(), count, Y, width, cb, ce)
                        : isa_avx2::sweep(L, forward, rows, list.data(), count, Y, width, cb, ce);
  if (!done) throw std::invalid_argument("supernodal_solve: unsupported row width");
}

}  // namespace

SolvePlan make_solve_plan(const SupernodalFactor& L) {
  const int ns = L.nsuper;
  std::vector<int> owner(L.n), parent(ns, -1);
  std::vector<double> work(ns), sub(ns, 0.0);
  for (int s = 0; s < ns; ++s)
    for (int c = L.super[s]; c < L.super[s + 1]; ++c) owner[c] = s;
  std::vector<std::vector<int>> children(ns);
  std::vector<int> roots;
  for (int s = 0; s < ns; ++s) {
    const int nscol = L.super[s + 1] - L.super[s], nsrow = L.pi[s + 1] - L.pi[s];
    work[s] = double(nscol) * nsrow;
    if (nsrow > nscol) parent[s] = owner[L.rows[L.pi[s] + nscol]];
  }
  // Parents come after their children (CHOLMOD's supernodes are in elimination order);
  // were they not, every supernode goes to the top, which is still a correct plan.
  for (int s = 0; s < ns; ++s)
    if (parent[s] >= 0 && parent[s] <= s) {
      SolvePlan plan;
      plan.top.resize(ns);
      std::iota(plan.top.begin(), plan.top.end(), 0);
      plan.top_work = std::accumulate(work.begin(), work.end(), 0.0);
      for (int c = 0; c < L.n; ++c) plan.top_rows.push_back(c);
      plan.forward_rows.assign(L.rows, L.rows + L.pi[ns]);
      return plan;
    }
  for (int s = 0; s < ns; ++s) {
    sub[s] += work[s];
    if (parent[s] >= 0) {
      sub[parent[s]] += sub[s];
      children[parent[s]].push_back(s);
    } else {
      roots.push_back(s);
    }
  }
  const double total = std::accumulate(work.begin(), work.end(), 0.0);
  // Open subtrees go to the bins, largest first to the lighter one; the heaviest is split
  // (its root to the top) while the larger bin plus three quarters of the top shrinks:
  // the two threads share the top's columns, and half the columns cost about three
  // quarters of all of them (8 right-hand sides against 16 in bbw_bench: 68-77% on the
  // bunny's, the fertility's and the armadillo's factors). A bounded number of splits:
  // mesh factors' trees are balanced near the root.
  std::vector<int> open = roots, best_open;
  std::vector<char> in_top(ns, 0), best_top;
  std::vector<int> best_bins;
  double top_work = 0.0, best_time = INFINITY;
  auto pack = [&](std::vector<int>& order, std::vector<int>& bins, double load[2]) {
    order = open;
    std::sort(order.begin(), order.end(), [&](int a, int b) { return sub[a] > sub[b]; });
    bins.resize(order.size());
    load[0] = load[1] = 0.0;
    for (size_t q = 0; q < order.size(); ++q) {
      const int b = load[1] < load[0];
      bins[q] = b;
      load[b] += sub[order[q]];
    }
  };
  for (int split = 0; split < 512; ++split) {
    std::vector<int> order, bins;
    double load[2];
    pack(order, bins, load);
    const double time = 0.75 * top_work + std::max(load[0], load[1]);
    if (time < best_time) {
      best_time = time;
      best_open = order;
      best_bins = bins;
      best_top = in_top;
    }
    if (order.empty() || children[order[0]].empty() || top_work > 0.5 * total) break;
    const int heavy = order[0];
    in_top[heavy] = 1;
    top_work += work[heavy];
    open.erase(std::find(open.begin(), open.end(), heavy));
    open.insert(open.end(), children[heavy].begin(), children[heavy].end());
  }
  // Every supernode's part: 2 for the top, else its open ancestor's bin (parents first).
  std::vector<int> part(ns, -1);
  for (size_t q = 0; q < best_open.size(); ++q) part[best_open[q]] = best_bins[q];
  SolvePlan plan;
  for (int s = ns - 1; s >= 0; --s) {
    if (best_top[s]) {
      part[s] = 2;
    } else if (part[s] < 0) {
      part[s] = parent[s] >= 0 ? part[parent[s]] : 0;
    }
  }
  for (int s = 0; s < ns; ++s) {
    if (part[s] == 2) {
      plan.top.push_back(s);
      plan.top_work += work[s];
    } else {
      plan.bin[part[s]].push_back(s);
      plan.work[part[s]] += work[s];
    }
  }
  std::vector<int> slot(L.n, -1);
  for (int s : plan.top)
    for (int c = L.super[s]; c < L.super[s + 1]; ++c) {
      slot[c] = static_cast<int>(plan.top_rows.size());
      plan.top_rows.push_back(c);
    }
  const int ntop = static_cast<int>(plan.top_rows.size());
  plan.forward_rows.assign(L.rows, L.rows + L.pi[ns]);
  for (int b = 0; b < 2; ++b)
    for (int s : plan.bin[b])
      for (int q = L.pi[s] + (L.super[s + 1] - L.super[s]); q < L.pi[s + 1]; ++q)
        if (const int r = L.rows[q]; slot[r] >= 0) plan.forward_rows[q] = L.n + b * ntop + slot[r];
  return plan;
}

void planned_forward(const SupernodalFactor& L, const SolvePlan& plan, int b, double* Y, int width,
                     SolveIsa isa) {
  const std::size_t ntop = plan.top_rows.size();
  std::memset(Y + (std::size_t(L.n) + b * ntop) * width, 0, sizeof(double) * ntop * width);
  run_sweep(L, true, plan.forward_rows.data(), plan.bin[b], Y, width, isa, 0, width);
}

void planned_top(const SupernodalFactor& L, const SolvePlan& plan, double* Y, int width, int member,
                 int members, SolveIsa isa) {
  // The top's columns shared out by whole vectors of the instruction set.
  const int lanes = wide_isa(isa) ? 8 : 4, vectors = width / lanes;
  const int cb = vectors * member / members * lanes, ce = vectors * (member + 1) / members * lanes;
  if (cb == ce) return;
  const std::size_t ntop = plan.top_rows.size();
  const double* B0 = Y + std::size_t(L.n) * width;
  const double* B1 = B0 + ntop * width;
  for (std::size_t k = 0; k < ntop; ++k) {
    double* y = Y + std::size_t(plan.top_rows[k]) * width;
    for (int c = cb; c < ce; ++c) y[c] += B0[k * width + c] + B1[k * width + c];
  }
  run_sweep(L, true, L.rows, plan.top, Y, width, isa, cb, ce);
  run_sweep(L, false, L.rows, plan.top, Y, width, isa, cb, ce);
}

void planned_backward(const SupernodalFactor& L, const SolvePlan& plan, int b, double* Y, int width,
                      SolveIsa isa) {
  run_sweep(L, false, L.rows, plan.bin[b], Y, width, isa, 0, width);
}

}  // namespace bbw::detail
