// Private: a thin RAII layer over CHOLMOD (supernodal Cholesky) so no backend type
// reaches a public header. One instance per thread (a cholmod_common is not shared).
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <barrier>
#include <memory>
#include <vector>

namespace bbw::detail {

// Lower triangle of a symmetric matrix in compressed columns, 0-based.
struct LowerCsc {
  int n = 0;
  std::vector<int> p, i;
  std::vector<double> x;
};

// Lower triangle of the symmetric A (full storage).
LowerCsc lower_of(const Eigen::SparseMatrix<double>& A);

// Lower triangle of A(S,S) where S lists rows/columns of A in the order they get in the
// submatrix (no duplicates); `scratch` is a #A int buffer filled with -1 (restored).
LowerCsc principal_submatrix(const Eigen::SparseMatrix<double>& A, const std::vector<int>& S,
                             std::vector<int>& scratch);

// Lower triangle of P(F,F) for the lower triangle P of a symmetric matrix, with F
// positions of P in increasing order: rows stay sorted, so no sort is needed (the free
// blocks of the exact phase, in the global pivot order). `scratch` as above (#P ints).
LowerCsc ordered_principal_submatrix(const LowerCsc& P, const std::vector<int>& F,
                                     std::vector<int>& scratch);

// A fill-reducing ordering of the symmetric A (CHOLMOD's choice among AMD / METIS /
// nested dissection): perm[k] is the k-th pivot. *factor_nnz, when given, receives the
// non-zeros of the Cholesky factor in that ordering (from the symbolic analysis).
std::vector<int> fill_reducing_ordering(const Eigen::SparseMatrix<double>& A,
                                        double* factor_nnz = nullptr);

// CHOLMOD's OpenMP regions run serially while one of these is alive on a thread (every
// factorisation opens one).
//
// CHOLMOD 3 runs loops of its supernodal factorisation in OpenMP regions of a fixed 4
// threads (CHOLMOD_OMP_NUM_THREADS, compiled in), whatever the core count and even inside
// our own workers: on 2 cores that is up to 8 threads spinning and sleeping on futexes (a
// quarter of the run in the kernel). Serial regions made the factorisations of the exact
// phase about twice as fast, and the unconstrained baseline 1.5x (docs/performance-history.md).
// The limit is OpenMP's max-active-levels, which libgomp (GCC >= 11) keeps per thread; it
// is put back when the scope closes, so a caller's own OpenMP is untouched. Looked up at
// run time: libgomp is CHOLMOD's dependency, not ours, and a CHOLMOD without it needs
// nothing.
//
// A serial region still costs libgomp a team of one and a futex wake at its end, and
// CHOLMOD opens regions per supernode: on the circle that was about 40% of the exact
// phase's time, and 28% of the armadillo's baseline (docs/performance-history.md). So while a scope
// is open, this file's GOMP_parallel (libgomp's entry for `#pragma omp parallel`, which the
// program exports in libgomp's place) runs the region's body on the calling thread as an
// orphaned region of one thread, without a team. The max-active-levels setting stays for
// an OpenMP runtime that CHOLMOD reaches by another entry.
class SerialOpenMpScope {
 public:
  SerialOpenMpScope();
  ~SerialOpenMpScope();
  SerialOpenMpScope(const SerialOpenMpScope&) = delete;
  SerialOpenMpScope& operator=(const SerialOpenMpScope&) = delete;

 private:
  int old_levels_ = 0;
};

// Bytes a numeric factor with nnz non-zeros takes (values, row indices, and a margin for
// CHOLMOD's supernodal padding (relaxed amalgamation stores zeros) and workspace:
// measured peaks on the hand and the armadillo are within this).
inline double factor_bytes_for(double nnz) {
  return 2.0 * nnz * (sizeof(double) + sizeof(int));
}

// A CHOLMOD workspace of one thread's own, so that several threads can solve with one
// factor at the same time (CholmodFactor::solve(B, context) only reads the factor).
class SolveContext {
 public:
  // Which solve: automatic, our kernel (1..32 right-hand sides on a supernodal LL' factor,
  // the machine's best instruction set) or else CHOLMOD's; cholmod, always CHOLMOD's (the
  // reference our kernel is tested against); avx2 / avx512, our kernel in that instruction
  // set (throws std::invalid_argument where the machine or the factor cannot run it).
  enum class Kernel { automatic, cholmod, avx2, avx512 };
  explicit SolveContext(Kernel kernel = Kernel::automatic);
  ~SolveContext();
  SolveContext(const SolveContext&) = delete;
  SolveContext& operator=(const SolveContext&) = delete;

 private:
  friend class CholmodFactor;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The rows a planned solve (CholmodFactor::team_solve) works in, shared by the threads of
// one team (one per team, reserved before the team starts).
struct TeamSolveState {
  std::vector<double> rows;
  double* Y = nullptr;  // 64-byte aligned, in rows
  TeamSolveState() = default;
  TeamSolveState(const TeamSolveState&) = delete;  // Y would point into the original
  TeamSolveState& operator=(const TeamSolveState&) = delete;
  TeamSolveState(TeamSolveState&&) = default;  // a moved vector keeps its storage
  TeamSolveState& operator=(TeamSolveState&&) = default;
};

class CholmodFactor {
 public:
  CholmodFactor();
  ~CholmodFactor();
  CholmodFactor(const CholmodFactor&) = delete;
  CholmodFactor& operator=(const CholmodFactor&) = delete;

  // Factorises A + shift*I, taking its rows in the given order (natural ordering of the
  // already-ordered matrix, no further fill-reducing ordering). Returns false when the
  // matrix is not positive definite.
  [[nodiscard]] bool factorize(const LowerCsc& A, double shift = 0.0);
  // Solves (A + shift I) X = B in place. B is n by k, column-major.
  void solve(Eigen::Ref<Eigen::MatrixXd> B);
  // The same with the workspace of the calling thread: safe to call from several threads
  // at once, each with its own context.
  void solve(Eigen::Ref<Eigen::MatrixXd> B, SolveContext& context) const;
  // A solve shared by a team of threads: SolvePlan (supernodal_solve.hpp) splits the
  // factor's tree into two parts solved at once and a top whose columns are shared out, so
  // the threads read the factor about once between them. plan_team_solve() (after
  // factorize, one thread) builds the plan; it returns false, and team_solve must not be
  // called, unless the factor is supernodal LL' and our kernel runs here.
  // reserve_team_solve sizes a state for up to kMaxSolveWidth right-hand sides. Then every
  // member m of `members` (1 or 2) calls team_solve with the same B (n by k, k <=
  // kMaxSolveWidth) and state; with two, `barrier` is the team's, and team_solve returns
  // once B holds the answer. A column's answer has the same bits whatever the team's size,
  // k and the other columns.
  [[nodiscard]] bool plan_team_solve();
  void reserve_team_solve(TeamSolveState& state) const;
  void team_solve(Eigen::Ref<Eigen::MatrixXd> B, TeamSolveState& state, int member, int members,
                  std::barrier<>* barrier) const;
  // Factor entries in the plan's two parts and its top (for tests and benchmarks).
  void team_plan_work(double work[3]) const;
  // After a successful factorize: a bound on ||E||_2 where L L^T = A + shift I + E is what
  // the floating-point factorisation computed, gamma_{c+1} || |L| |L|^T ||_inf (Cholesky's
  // backward error, Higham, Accuracy and Stability of Numerical Algorithms, Thm 10.3, for any
  // order of the inner products; c the most stored entries in a row of L), rounded up.
  // Throws std::logic_error unless the factor is supernodal LL'.
  double backward_error_bound() const;
  // After a successful factorize: max_i ((L L^T)^-1)_ii, the largest diagonal entry of the
  // inverse of the factorised matrix, by a supernodal selected inversion (Takahashi's
  // recurrences on the factor's blocks: about the factorisation's flops, a copy of the
  // factor's values). Computed in floating point (its rounding is not bounded here).
  // *argmax, when given, receives its row (of the matrix as passed to factorize).
  // Throws std::logic_error unless the factor is supernodal LL'.
  double max_inverse_diagonal(int* argmax = nullptr) const;
  // Non-zeros of the factor.
  double factor_nnz() const;
  // Memory the factor takes, in bytes (estimate from its non-zeros).
  double factor_bytes() const { return factor_nnz() * (sizeof(double) + sizeof(int)); }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Sets the number of BLAS threads if the BLAS is OpenBLAS (found at run time); returns
// the previous count, or 0 when the BLAS cannot be told.
int set_blas_threads(int n);

}  // namespace bbw::detail
