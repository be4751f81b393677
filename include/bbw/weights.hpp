// Bounded biharmonic weights (Jacobson et al. 2011): per handle j
//   minimise 1/2 w_j^T Q w_j   subject to  w_j(b) = bc(:,j),  0 <= w_j <= 1,
// with Q = L M^-1 L, each handle with a certified bound on its weight error
// (docs/certificate.md).
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

namespace bbw {

// How partition of unity is obtained.
enum class Normalize {
  divide,      // solve each handle independently, then w_j <- w_j / sum_i w_i (the paper)
  none,        // the raw per-handle QP solutions
  constraint,  // one coupled QP with sum_j w_j = 1 imposed at every vertex
};
const char* to_string(Normalize n);
// Parses "divide" | "none" | "constraint"; throws Error otherwise.
Normalize parse_normalize(const std::string& s);

// Progress callback: fraction in [0,1] and a short stage name. Return false to cancel.
using ProgressFn = std::function<bool(double fraction, const char* stage)>;

struct BbwOptions {
  Normalize normalize = Normalize::divide;
  // Stopping (docs/certificate.md): a handle converges once the certified error bound of
  // its returned weights (HandleReport::output_error_bound, max_i |W_i - W*_i|, after
  // normalisation) is at most `accuracy` and, when tol > 0, its KKT relative residual
  // (kkt_residual) is at most `tol`. 0 turns a criterion off; at least one must be on.
  double accuracy = 1e-5;
  double tol = 0.0;
  int max_iter = 200;  // active-set iterations per handle
  int threads = 0;     // worker threads over handles; 0: all hardware threads
  // At most this many (Anderson-accelerated) ADMM iterations on all handles at once, with
  // one shared factorisation, to predict the active sets before the exact phase; a handle
  // stops once its max |x - z| <= admm_tol. 0 starts from the unconstrained solution.
  // (How the defaults were chosen: docs/performance-history.md.)
  int admm_iterations = 600;
  // 0: automatic (automatic_admm_tol: 1e-7 on tets, 1e-5 on triangles, at accuracy 1e-5).
  double admm_tol = 0.0;
  // How ADMM runs: handles in batches, one a worker while more than 8 are live, the other
  // workers starting the exact phase of the handles done (each batch solving with the
  // shared factor), or one batch of all handles.
  enum class AdmmLayout { thread_groups, one_loop } admm_layout = AdmmLayout::thread_groups;
  // ADMM penalty rho = scale * mean(diag Q_ff). 0: automatic (automatic_admm_rho_scale:
  // 3e-3 on triangles and on tet meshes up to 8,000 free vertices, 3e-3 * (8000 / n)^(2/3) on
  // larger tet meshes, following rho ~ sqrt(lambda_min lambda_max) of the free block, which
  // in units of its diagonal shrinks like h^2 as the mesh is refined).
  double admm_rho_scale = 0.0;
  // Exact phase: an iteration whose label changes lie, with this many rings (of Q's graph)
  // around them, in a small part of the free set solves on that region alone, holding the
  // other values (0: every iteration factorises the whole free set).
  int local_rings = 1;
  // A handle whose bound is above 1e-5 is certified through a few exact steps from its
  // weights, which bring the bound close to the true error (docs/certificate.md) at up to 5
  // factorisations each. Always when true; otherwise only for a handle whose bound is
  // above `accuracy` (one that did not converge).
  bool tight_bounds = false;
  // Bytes the solve may allocate (0: no limit): before factorising, bbw() estimates its
  // peak from the symbolic analysis and throws ResourceLimit with the estimate when it is
  // larger, instead of being killed by the system later.
  double max_memory = 0.0;
  // Wall-clock seconds (0: none); the solve stops with status time_limit when they pass.
  double time_limit = 0.0;
  ProgressFn progress;
  // True when the options are usable; otherwise false and *why says what is wrong.
  bool is_valid(std::string* why) const;
};

// The settings bbw() takes where BbwOptions::admm_rho_scale or admm_tol is 0, for a domain
// of simplices with `simplex_vertices` corners (3: triangles, 4: tets) and `free_vertices`
// unknowns (the rules are those documented at the options).
double automatic_admm_rho_scale(int simplex_vertices, double free_vertices);
// At an accuracy above 1e-5 the tolerance grows with the square root of accuracy / 1e-5.
double automatic_admm_tol(int simplex_vertices, double accuracy = 1e-5);

enum class SolveStatus {
  converged,          // error bound <= accuracy and KKT residual <= tol (those that are on)
  max_iterations,     // stopped at max_iter without meeting them
  numerical_failure,  // a factorisation failed (matrix not positive definite)
  cancelled,          // the progress callback returned false
  time_limit,         // BbwOptions::time_limit passed
};
const char* to_string(SolveStatus s);

struct HandleReport {
  SolveStatus status = SolveStatus::converged;
  int iterations = 0;         // active-set iterations (0: its prediction was certified as it is)
  int local_iterations = 0;   // of which solved on a region of the free set only
  int certificate_steps = 0;  // exact steps that only tightened error_bound (not returned)
  double kkt = 0.0;           // KKT relative residual of the raw solution
  // Certified upper bound on max_i |w_i - w*_i| of the raw solution w against the exact
  // QP solution w* (for `constraint`: over all weights of the coupled problem); infinite
  // when none could be certified (docs/certificate.md).
  double error_bound = INFINITY;
  // The same for the returned column of BbwResult::W: for `divide`, of the normalised
  // weights against the normalised exact ones; otherwise equal to error_bound.
  double output_error_bound = INFINITY;
  int at_lower = 0;      // free vertices with w = 0
  int at_upper = 0;      // free vertices with w = 1
  double seconds = 0.0;  // wall time spent on this handle
};

struct BbwTimings {
  double assemble = 0.0;    // L, M, Q
  double analyse = 0.0;     // symbolic analysis (ordering)
  double solve = 0.0;       // the QP: warm_start + active_set
  double warm_start = 0.0;  // shared factorisation, unconstrained / ADMM warm start
  double active_set = 0.0;  // exact per-handle phase (with ADMM: what is left after it)
  double certify = 0.0;     // the certificate's lambda_min and max (A^-1)_ii (in warm_start)
  double total = 0.0;
};

struct BbwResult {
  Eigen::MatrixXd W;                            // #V by #W weights (normalised as requested)
  std::vector<HandleReport> handles;            // #W per-handle outcomes (for `constraint`: one)
  SolveStatus status = SolveStatus::converged;  // worst over handles
  double kkt = 0.0;                             // max KKT residual over handles
  double error_bound = INFINITY;  // max over handles of output_error_bound: |W - W*| <= this
  // The accuracy the per-handle QPs were solved to: `accuracy`, or for divide the lower one
  // that brings the normalised weights' bound to `accuracy`.
  double raw_accuracy = 0.0;
  double lambda_min_bound = 0.0;  // certified lower bound on lambda_min(Q_ff) the bounds use
  double partition_error = 0.0;   // max |sum_j W(i,j) - 1|
  BbwTimings timings;
  int threads = 1;               // threads actually used
  int admm_iterations = 0;       // ADMM iterations actually run
  double admm_rho_scale = 0.0;   // the ADMM penalty scale used (0: no ADMM)
  double admm_tol = 0.0;         // the ADMM stopping tolerance used (0: no ADMM)
  double memory_estimate = 0.0;  // estimated peak bytes of the solve (see max_memory)
  bool ok() const { return status == SolveStatus::converged; }
  // Weights worth returning though not certified to the asked accuracy: stopped by max_iter
  // or time_limit with every bound at most kUsableError (1/255, an 8-bit weight's step).
  // ok() implies usable(). The layers write such weights, saying how far they are from
  // what was asked (shortfall), rather than nothing after a long wait.
  static constexpr double kUsableError = 1.0 / 255.0;
  bool usable() const;
  // In words about the weights, why they fall short of `accuracy` (and `tol`, when > 0), e.g.
  // "the weights are certified to within 3.0e-04 of the exact ones, 30x the asked 1.0e-05
  // (stopped at the iteration limit)". Empty when ok().
  std::string shortfall(double accuracy, double tol) const;
  // One line for a CLI, e.g. "converged: 20 weights on 5000 vertices, max error <= 8.1e-06
  // (certified), max KKT 3.1e-10, max 41 iterations, 1.2 s".
  std::string brief_report() const;
};

// Weights on a domain (2D triangles or 3D tets).
//   V   #V by dim, T  #T by dim+1
//   b   #b constrained vertices, bc  #b by #W their values (see boundary_conditions)
// Throws InvalidInput for inconsistent sizes, a connected component without a
// constrained vertex, or invalid options. Solver outcomes are in the result's status.
[[nodiscard]] BbwResult bbw(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T,
                            const Eigen::VectorXi& b, const Eigen::MatrixXd& bc,
                            const BbwOptions& options = {});

// Unconstrained biharmonic weights (Botsch & Kobbelt 2004): per handle argmin 1/2 w^T Q w
// with w(b) = bc(:,j) and no bounds; one factorisation, every handle a right-hand side.
// They go negative and are the baseline BBW's speed is measured against.
struct UnconstrainedResult {
  Eigen::MatrixXd W;              // #V by #W
  double seconds_assemble = 0.0;  // L, M, Q
  double seconds_solve = 0.0;     // ordering + factorisation + all solves
  int threads = 1;                // BLAS threads used
};
UnconstrainedResult biharmonic_unconstrained(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T,
                                             const Eigen::VectorXi& b, const Eigen::MatrixXd& bc,
                                             int threads = 0);

// KKT relative residual of one handle's solution w (#V) of the box QP with Hessian Q:
// with g = Q w, over free vertices the projected gradient (g where 0 < w < 1, min(g,0)
// where w = 0, max(g,0) where w = 1), its max magnitude divided by max |g| over the
// constrained vertices b. `fixed` marks constrained vertices (#V, true at b). Each g_i
// is only known to within its rounding error, 64 eps (|Q| |w|)_i, so that much is taken
// off each projected-gradient term: a weight that is constant on every component (g is
// rounding everywhere, the denominator too) certifies with residual 0 instead of
// rounding over rounding.
double kkt_residual(const Eigen::SparseMatrix<double>& Q, const Eigen::VectorXd& w,
                    const std::vector<char>& fixed);

// KKT relative residual of the coupled problem (Normalize::constraint): W #V by #W with
// rows summing to 1; the multiplier of the sum at each free vertex is fitted to the
// gradients of the weights strictly inside (0,1), then the projected gradients of the
// Lagrangian are measured as above.
double kkt_residual_coupled(const Eigen::SparseMatrix<double>& Q, const Eigen::MatrixXd& W,
                            const std::vector<char>& fixed);

}  // namespace bbw
