// Convex QPs with box constraints sharing one Hessian: the numerical core of BBW.
//   for each column r of R:  minimise 1/2 x^T A x - r^T x  subject to 0 <= x <= 1
// A is sparse symmetric positive definite (#n by #n); columns are independent, solved in
// parallel, each with a certified bound on its error (and its KKT residual).
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <atomic>
#include <string>
#include <vector>

#include "bbw/weights.hpp"

namespace bbw {

struct BoxQpOptions {
  // A column converges when both criteria that are on hold: its KKT relative residual
  // (see kkt_scale) is at most tol, and its certified error bound (BoxQpResult, see
  // docs/certificate.md) is at most accuracy. 0 turns a criterion off; one must be on.
  double tol = 1e-8;
  double accuracy = 0.0;
  int max_iter = 200;  // active-set iterations per column
  // Certificate steps: where the returned column's bound is above tighten_above, up to this
  // many exact steps from it tighten the bound (docs/certificate.md); the column itself is
  // not changed. 0: none.
  int tighten_steps = 5;
  double tighten_above = 1e-5;
  int threads = 0;  // 0: hardware threads
  // ADMM iterations on all columns at once before the exact active-set phase (one
  // factorisation of A + rho I serves them all); 0 disables it.
  int admm_iterations = 0;  // at most this many
  double admm_tol = 1e-6;   // a column stops once max |x - z| is below this
  // Step the columns in batches (one a worker while more than 8 are live, at most 32 each,
  // formed again every 16 steps); false: one batch of all columns on one worker. Either
  // way the workers without a batch run the exact phase of the columns done with ADMM.
  // The answers are the same bit for bit up to 32 columns; past that one batch goes
  // through CHOLMOD's solve, equal only to rounding.
  bool admm_parallel_columns = true;
  // With two workers and a factor of A + rho I of at least this many entries, the two
  // carry one batch together where they would carry two (one solve, its tree split
  // between them, reads the factor once). Every ADMM solve then follows that split's
  // arithmetic, so the answers stay the same bit for bit on 1 or 2 threads and in any
  // batching, and differ from a run below the threshold by rounding only.
  double team_solve_min_entries = 4e6;
  double admm_rho = 0.0;  // 0: automatic, admm_rho_scale * mean(diag A)
  // bbw() passes automatic_admm_rho_scale() (3e-3, less on large tet meshes).
  double admm_rho_scale = 3e-3;
  // Exact phase: an iteration whose label changes, and the free values they leave off
  // their equations, lie with `local_rings` rings of A's graph around them in less than
  // `local_fraction` of the free set solves on that region alone, holding every other
  // value (a much smaller factorisation); 0 rings: every iteration solves on the whole
  // free set. A global step follows when a local one leaves no label to change, or leaves
  // more free values off their equations than labels change.
  int local_rings = 1;
  double local_fraction = 0.7;
  // Label changes whose violation is below small_change * tol * (KKT denominator) wait
  // while larger ones exist (0: every change is taken at once).
  double small_change = 0.1;
  // Bytes the solve may allocate (0: no limit). Before factorising, the solve estimates its
  // peak from the symbolic analysis and throws ResourceLimit, with the estimate, when it
  // is larger.
  double max_memory = 0.0;
  std::atomic<bool>* cancel = nullptr;       // set to stop early (status cancelled)
  std::atomic<int>* columns_done = nullptr;  // incremented as columns finish
  // True when the options are usable; otherwise false and *why says which is wrong and why.
  bool is_valid(std::string* why) const;
  // The ADMM penalty these options give for A: admm_rho, or when that is 0,
  // admm_rho_scale * mean(diag A).
  double admm_penalty(const Eigen::SparseMatrix<double>& A) const;
};

struct BoxQpResult {
  Eigen::MatrixXd X;                  // #n by #k solutions, exactly within [0,1]
  std::vector<HandleReport> columns;  // #k outcomes, each with its certified error bound
  // Certified lower bound on lambda_min(A) the error bounds use (0: none could be
  // certified, the bounds are infinite), and the seconds spent obtaining it.
  double lambda_min_bound = 0.0;
  double seconds_certify = 0.0;
  double factor_nnz = 0.0;       // non-zeros of the factor of A
  double memory_estimate = 0.0;  // estimated peak bytes of the solve
  double seconds_analyse = 0.0;  // ordering
  double seconds_warm = 0.0;  // factorisation and unconstrained solve / ADMM (to its last column)
  double seconds_active_set = 0.0;  // exact phase (with ADMM: the part after ADMM's end)
  int admm_iterations = 0;          // ADMM iterations run
  int threads = 1;
};

// Denominator of the relative KKT residual of column j at x: max |S x + s0(:,j)|, e.g. the
// gradient at the constrained vertices of the full problem (S = Q_bf, s0 = Q_bb bc).
// With S empty the residual is absolute.
struct KktScale {
  Eigen::SparseMatrix<double> S;  // #m by #n
  Eigen::MatrixXd s0;             // #m by #k
  // Optional (#m by #k): the right-hand sides are exactly R = -S^T c (R as passed is their
  // rounded value). The error bounds then evaluate the gradient as A x + S^T c, so they
  // hold for the problem with exact data (bbw: S = Q_bf, c = bc).
  Eigen::MatrixXd c;
};

// Every column's HandleReport::error_bound is a certified upper bound on
// max_i |X(i,j) - X*(i,j)|, X* the exact solution, whatever the stopping criterion.
// Throws InvalidInput when the options are not valid (BoxQpOptions::is_valid), Error when
// the sizes disagree or A (A + rho I) is not positive definite.
[[nodiscard]] BoxQpResult solve_box_qp(const Eigen::SparseMatrix<double>& A,
                                       const Eigen::MatrixXd& R, const KktScale& kkt_scale,
                                       const BoxQpOptions& options);

// The same from a start (#n by #k, e.g. an earlier solution, to be taken further): each
// column's exact phase starts with the labels it gives (at 0 where it is at most a
// hundredth of the accuracy, or of tol without one; at 1 where it is at least 1; free
// elsewhere), without ADMM or the unconstrained solve.
[[nodiscard]] BoxQpResult solve_box_qp(const Eigen::SparseMatrix<double>& A,
                                       const Eigen::MatrixXd& R, const KktScale& kkt_scale,
                                       const BoxQpOptions& options, const Eigen::MatrixXd& start);

// The unconstrained solutions A^-1 R with one factorisation (the baseline the speed of
// solve_box_qp is measured against). Throws Error when A is not positive definite.
Eigen::MatrixXd solve_unconstrained(const Eigen::SparseMatrix<double>& A, const Eigen::MatrixXd& R);

// Rounding bound of g = A x - r computed in double: 64 eps ((|A| |x|)_i + |r_i|) per row
// (r may be empty: 0).
Eigen::VectorXd gradient_rounding(const Eigen::SparseMatrix<double>& A, const Eigen::VectorXd& x,
                                  const Eigen::VectorXd& r);

// Throws ResourceLimit when `need` bytes exceed `limit` (> 0); `what` says what needs them.
void check_memory(double need, double limit, const std::string& what);
// "1.5 GiB", "320 MiB", ...
std::string format_bytes(double bytes);

// Projected-gradient residual of x for the box QP: max over i of |g_i| where
// 0 < x_i < 1, |min(g_i,0)| where x_i = 0, max(g_i,0) where x_i = 1, with g = A x - r,
// each term less the rounding error of g_i (64 eps ((|A| |x|)_i + |r_i|)).
double projected_gradient_norm(const Eigen::SparseMatrix<double>& A, const Eigen::VectorXd& x,
                               const Eigen::VectorXd& r);

}  // namespace bbw
