// Private: a triangular solve over CHOLMOD's supernodal factor for a few dozen right-hand
// sides held row by row, with the vector width of the machine (AVX-512 or AVX2, chosen at
// run time). cholmod_solve spends most of its time in per-supernode BLAS calls and copies
// on the small supernodes of mesh operators; this streams each supernode once per sweep
// with register-blocked updates.
#pragma once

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

}  // namespace bbw::detail
