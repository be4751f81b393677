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

// Right-hand sides per chunk, and the most chunks a solve takes.
constexpr int kSolveChunk = 8;
constexpr int kMaxSolveChunks = 4;

// True when this machine has a kernel for supernodal_solve (AVX2 with FMA, or AVX-512).
bool supernodal_solve_available();

// Solves L L^T Y = Y in place. Y is n rows of chunks * kSolveChunk doubles (row-major,
// rows 64-byte aligned), 1 <= chunks <= kMaxSolveChunks. Requires
// supernodal_solve_available().
void supernodal_solve(const SupernodalFactor& L, double* Y, int chunks);

}  // namespace bbw::detail
