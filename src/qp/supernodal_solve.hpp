// Private: a triangular solve over CHOLMOD's supernodal factor for a few dozen right-hand
// sides held row by row, with the vector width of the machine (AVX-512 or AVX2, chosen at
// run time). cholmod_solve spends most of its time in per-supernode BLAS calls and copies
// on the small supernodes of mesh operators; this streams each supernode once per sweep
// with register-blocked updates.
#pragma once

#include <vector>

namespace bbw::detail {

// The supernodal arrays of an LL^T factor (CHOLMOD's L->super, pi, px, s, x), 0-based:
// supernode s holds columns super[s] .. super[s+1]-1; its row indices are
// rows[pi[s] .. pi[s+1]) (the first ones are its own columns) and its values the
// column-major block x[px[s] ..] with pi[s+1] - pi[s] rows.
struct SupernodalFactor {
  int n = 0;
  int nsuper = 0;
  const int* super = nullptr;
  const int* pi = nullptr;
  const int* px = nullptr;
  const int* rows = nullptr;
  const double* x = nullptr;
};

// Row widths (right-hand sides, zero-padded) a solve takes: multiples of kSolveStep up to
// kMaxSolveWidth. Narrower vectors for a partial step did not pay (a 4-wide row costs
// about as much as an 8-wide one, 12 more than 16: the kernel is bound by its loads and
// chains, not its lanes).
constexpr int kSolveStep = 8;
constexpr int kMaxSolveWidth = 32;

// The row width for k right-hand sides: k rounded up to a multiple of kSolveStep.
constexpr int solve_width(int k) {
  return (k + kSolveStep - 1) / kSolveStep * kSolveStep;
}

// The instruction set of the kernel: the best this machine has, or one named (tests and
// benchmarks run each variant the machine can).
enum class SolveIsa { best, avx2, avx512 };
const char* to_string(SolveIsa isa);

// True when this machine can run that kernel (best: AVX2 with FMA, or AVX-512).
bool supernodal_solve_available(SolveIsa isa = SolveIsa::best);

// Solves L L^T Y = Y in place. Y is n rows of `width` doubles (row-major, Y 64-byte
// aligned), width a multiple of kSolveStep in [kSolveStep, kMaxSolveWidth]. Requires
// supernodal_solve_available(isa).
void supernodal_solve(const SupernodalFactor& L, double* Y, int width,
                      SolveIsa isa = SolveIsa::best);

// The same solve split for two threads sharing one stream of the factor (a solve is bound
// by reading the factor, and one of 16 right-hand sides costs far less than two of 8).
// The supernodal tree is cut into two sets of whole subtrees (bins) of about equal work and
// the rest (top, their ancestors). The bins' forward sweeps are independent except for
// their updates of top rows, which each sends to buffer rows of its own past n; the top
// adds both buffers (in a fixed order) before its own sweeps, its columns shared out; then
// the bins' backward sweeps are independent again. Each column's arithmetic is fixed by
// the plan, so one thread running every part gives the same bits as two.
struct SolvePlan {
  std::vector<int> bin[2];        // supernodes of each bin, ascending
  std::vector<int> top;           // the other supernodes, ascending
  std::vector<int> forward_rows;  // L.rows, with each bin's rows in the top sent to its buffer
  std::vector<int> top_rows;      // the top's rows (factor columns), by buffer slot
  double work[2] = {0.0, 0.0};    // factor entries in each bin
  double top_work = 0.0;          // and in the top
  // Rows of Y a planned solve needs: n, then each bin's buffer.
  int rows(int n) const { return n + 2 * static_cast<int>(top_rows.size()); }
};

// The cut that minimises 3/4 of the top's work + the larger bin's (the two threads share
// the top's columns; largest-first packing of subtrees, the heaviest one split further
// while that pays).
SolvePlan make_solve_plan(const SupernodalFactor& L);

// The parts of a planned solve of Y (plan.rows(L.n) rows of `width`, the buffer rows
// anything): forward(b) for both bins, in any order or at once; then top(m, members) for
// every member m (each carries a share of the columns: a whole row is carried in one
// pass, a share in passes of one vector); then backward(b) for both bins, in any order or
// at once.
void planned_forward(const SupernodalFactor& L, const SolvePlan& plan, int b, double* Y, int width,
                     SolveIsa isa = SolveIsa::best);
void planned_top(const SupernodalFactor& L, const SolvePlan& plan, double* Y, int width, int member,
                 int members, SolveIsa isa = SolveIsa::best);
void planned_backward(const SupernodalFactor& L, const SolvePlan& plan, int b, double* Y, int width,
                      SolveIsa isa = SolveIsa::best);

}  // namespace bbw::detail
