// The coupled QP with partition of unity imposed. Primal-dual active set over all
// (vertex, handle) pairs, started from the independently solved, normalised weights.
// Each iteration solves the equality-constrained QP exactly on the current free sets:
//   A_j x_j = r_j + mu  on F_j (x_j = 0 elsewhere),   sum_j x_j = 1,
// through the Schur complement in the multiplier mu, S = sum_j E_j A_{F_j}^-1 E_j^T,
// by conjugate gradients preconditioned with D^-1/2 A D^-1/2 (exactly S^-1 when no bound
// is active, D = number of free handles per vertex).
#include "weights/coupled.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <thread>
#include <unordered_set>

#include "bbw/error.hpp"
#include "bbw/qp.hpp"
#include "qp/certify.hpp"
#include "qp/cholmod_factor.hpp"
#include "qp/parallel.hpp"

namespace bbw {

double kkt_residual_coupled(const Eigen::SparseMatrix<double>& Q, const Eigen::MatrixXd& W,
                            const std::vector<char>& fixed) {
  const Eigen::MatrixXd G = Q * W;
  // Rounding bound of each row of G (as in kkt_residual): taken off every term, twice since
  // a term is a difference of two gradients.
  Eigen::VectorXd e = Eigen::VectorXd::Zero(W.rows());
  for (Eigen::Index j = 0; j < W.cols(); ++j)
    e = e.cwiseMax(gradient_rounding(Q, W.col(j), Eigen::VectorXd()));
  double num = 0.0, den = 0.0;
  for (Eigen::Index i = 0; i < W.rows(); ++i) {
    if (fixed[i]) {
      den = std::max(den, G.row(i).cwiseAbs().maxCoeff());
      continue;
    }
    // Multiplier of the sum: least-squares fit over the handles with w > 0.
    double mu = 0.0;
    int cnt = 0;
    for (Eigen::Index j = 0; j < W.cols(); ++j)
      if (W(i, j) > 0.0) {
        mu += G(i, j);
        ++cnt;
      }
    mu = cnt ? mu / cnt : G.row(i).minCoeff();
    for (Eigen::Index j = 0; j < W.cols(); ++j) {
      const double d = G(i, j) - mu;  // = multiplier of w_ij >= 0
      num = std::max(num, (W(i, j) > 0.0 ? std::abs(d) : std::max(-d, 0.0)) - 2.0 * e[i]);
    }
  }
  return den > 0.0 ? num / den : num;
}

namespace detail {

namespace {
std::uint64_t hash_all(const std::vector<std::vector<char>>& labels) {
  std::uint64_t h = 1469598103934665603ull;
  for (const auto& l : labels) h = hash_labels(l, h);
  return h;
}

// Certified bound on max |W - W*| over all weights of the coupled problem at the feasible
// X (#n by #m, rows summing to 1; docs/certificate.md): with any multiplier nu of the sums
// (here fitted as for the KKT residual) and r_j the projected gradient of g_j - nu,
//   sum_j ||e_j||_A^2 <= sum_j r_j^T A^-1 r_j,   |e_ij| <= ||e_j||_A / sqrt(lambda_min).
double coupled_error_bound(const Certifier& cert, const Eigen::SparseMatrix<double>& A,
                           const Blocks& blocks, const Eigen::MatrixXd& bc,
                           const Eigen::MatrixXd& X, SolveContext& context) {
  const Eigen::Index n = X.rows(), m = X.cols();
  Eigen::MatrixXd G(n, m), Err(n, m);
  for (Eigen::Index j = 0; j < m; ++j) {
    const Eigen::VectorXd x = X.col(j);
    Eigen::VectorXd g, e;
    accurate_gradient(A, x, nullptr, &blocks.Qbf, bc.col(j).data(), g, e);
    G.col(j) = g;
    Err.col(j) = e;
  }
  const double eps = std::numeric_limits<double>::epsilon();
  for (Eigen::Index i = 0; i < n; ++i) {
    double nu = 0.0;
    int cnt = 0;
    for (Eigen::Index j = 0; j < m; ++j)
      if (X(i, j) > 0.0) {
        nu += G(i, j);
        ++cnt;
      }
    nu = cnt ? nu / cnt : G.row(i).minCoeff();
    for (Eigen::Index j = 0; j < m; ++j) {
      G(i, j) -= nu;
      Err(i, j) += eps * std::abs(G(i, j));
    }
  }
  double sum = 0.0;
  for (Eigen::Index j = 0; j < m; ++j) {
    const Eigen::VectorXd x = X.col(j), g = G.col(j), e = Err.col(j);
    const double energy = cert.energy_bound(projected_gradient(x, g), e, context);
    sum += energy * energy;
  }
  return cert.max_bound(std::sqrt(sum * (1.0 + 2.0 * (m + 2) * eps)) * (1.0 + 2.0 * eps));
}

}  // namespace

CoupledResult solve_coupled(const Eigen::SparseMatrix<double>& Q, const Blocks& blocks,
                            const std::vector<int>& free_ids, const std::vector<int>& fixed_ids,
                            const Eigen::MatrixXd& bc, const BbwOptions& opt, double max_memory,
                            std::atomic<bool>& cancel) {
  const auto t0 = Clock::now();
  const Eigen::SparseMatrix<double>& A = blocks.Qff;
  const int n = static_cast<int>(A.rows()), m = static_cast<int>(bc.cols());
  const int nv = static_cast<int>(Q.rows());
  CoupledResult res;
  res.report.status = SolveStatus::max_iterations;
  std::vector<char> fixed(nv, 0);
  for (int v : fixed_ids) fixed[v] = 1;
  auto assemble = [&](const Eigen::MatrixXd& X) {
    Eigen::MatrixXd W(nv, m);
    for (size_t q = 0; q < fixed_ids.size(); ++q) W.row(fixed_ids[q]) = bc.row(q);
    for (size_t q = 0; q < free_ids.size(); ++q) W.row(free_ids[q]) = X.row(q);
    return W;
  };
  const Eigen::MatrixXd R = -(blocks.Qfb * bc);

  // One reduced factor, its scratch and work vectors per handle are held at once, with a
  // few n x m arrays; checked before anything is factorised.
  double lnz = 0.0;
  const std::vector<int> perm = fill_reducing_ordering(A, &lnz);
  res.memory_estimate = m * (factor_bytes_for(lnz) + n * (sizeof(int) + 4.0 * sizeof(double))) +
                        8.0 * double(n) * m * sizeof(double);
  check_memory(res.memory_estimate, max_memory,
               "the coupled solve (" + std::to_string(n) + " free vertices, " + std::to_string(m) +
                   " handles, " + std::to_string(m) + " factors with up to " +
                   std::to_string(static_cast<long long>(lnz)) + " non-zeros each)");

  // Start: the independent solutions, normalised (the paper's weights, close to these).
  // Without ADMM: from its prediction the coupled solve took longer on the hand (101 s
  // against 89 s, README); the exact phase takes the caller's local steps.
  BoxQpOptions qo;
  qo.tol = opt.tol;
  qo.accuracy = opt.accuracy;
  qo.max_iter = opt.max_iter;
  qo.threads = opt.threads;
  qo.admm_iterations = 0;
  qo.local_rings = opt.local_rings;
  qo.cancel = &cancel;
  qo.max_memory = max_memory;
  const BoxQpResult start = solve_box_qp(A, R, KktScale{blocks.Qbf, blocks.Qbb * bc, bc}, qo);
  // The coupled problem's certificate (its own factor of A; the start's is gone).
  std::vector<int> cert_scratch(n, -1);
  const LowerCsc Aperm = principal_submatrix(A, perm, cert_scratch);
  const Certifier cert(A, perm, Aperm);
  SolveContext cert_context;
  res.lambda_min_bound = cert.lambda_lb();
  double best_bound = INFINITY;
  res.threads = start.threads;
  res.seconds_analyse = start.seconds_analyse;
  res.memory_estimate = std::max(res.memory_estimate, start.memory_estimate);
  Eigen::MatrixXd X = start.X;
  for (int i = 0; i < n; ++i) {
    const double s = X.row(i).sum();
    if (s > 0.0) X.row(i) /= s;
  }
  std::vector<std::vector<char>> active(m, std::vector<char>(n, 0));
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < n; ++i) active[j][i] = X(i, j) <= 0.0;

  std::vector<int> pos(n);
  for (int q = 0; q < n; ++q) pos[perm[q]] = q;
  const int threads = res.threads;
  const int old_blas = threads > 1 ? set_blas_threads(1) : 0;
  std::vector<std::unique_ptr<CholmodFactor>> factor(m);
  std::vector<std::vector<int>> F(m);  // free rows of each handle, in pivot order
  std::vector<std::vector<int>> scratch(m, std::vector<int>(n, -1));
  Eigen::VectorXd mu = Eigen::VectorXd::Zero(n);
  std::unordered_set<std::uint64_t> seen;
  int change_limit = n * m;
  double best_kkt = INFINITY;
  Eigen::MatrixXd best = X;

  const Eigen::VectorXd diag = A.diagonal();
  Eigen::VectorXd D(n);  // free handles per vertex
  bool sets_changed = true;
  double cg_scale = 1e-2;  // inner tolerance relative to the outer residual
  int cg_cap = 1000;
  for (int it = 1; it <= opt.max_iter && !cancel; ++it) {
    res.report.iterations = it;
    // Refactorise only when the active sets moved (not when only the inner solve is
    // tightened).
    if (sets_changed) {
      // Every vertex keeps at least one free handle (the largest), or sum = 1 is infeasible.
      for (int i = 0; i < n; ++i) {
        bool any = false;
        for (int j = 0; j < m && !any; ++j) any = !active[j][i];
        if (!any) {
          int jbest = 0;
          for (int j = 1; j < m; ++j)
            if (X(i, j) > X(i, jbest)) jbest = j;
          active[jbest][i] = 0;
        }
      }
      D.setZero();
      for (int j = 0; j < m; ++j)
        for (int i = 0; i < n; ++i) D[i] += !active[j][i];
      std::atomic<bool> failed{false};
      parallel_for(m, threads, [&](int j, int) {
        F[j].clear();
        for (int i = 0; i < n; ++i)
          if (!active[j][i]) F[j].push_back(i);
        std::sort(F[j].begin(), F[j].end(), [&](int a, int b) { return pos[a] < pos[b]; });
        if (!factor[j]) factor[j] = std::make_unique<CholmodFactor>();
        if (!factor[j]->factorize(principal_submatrix(A, F[j], scratch[j]))) failed = true;
      });
      if (failed) {
        res.report.status = SolveStatus::numerical_failure;
        break;
      }
    }
    // Y = sum_j E_j A_Fj^-1 E_j^T Z, column by column of Z (handles in parallel).
    auto apply = [&](const Eigen::VectorXd& z, Eigen::MatrixXd& per_handle) {
      per_handle.setZero(n, m);
      parallel_for(m, threads, [&](int j, int) {
        Eigen::MatrixXd rhs(F[j].size(), 1);
        for (size_t q = 0; q < F[j].size(); ++q) rhs(q, 0) = z[F[j][q]];
        factor[j]->solve(rhs);
        for (size_t q = 0; q < F[j].size(); ++q) per_handle(F[j][q], j) = rhs(q, 0);
      });
    };
    Eigen::MatrixXd Y(n, m);
    {
      Y.setZero();
      parallel_for(m, threads, [&](int j, int) {
        Eigen::MatrixXd rhs(F[j].size(), 1);
        for (size_t q = 0; q < F[j].size(); ++q) rhs(q, 0) = R(F[j][q], j);
        factor[j]->solve(rhs);
        for (size_t q = 0; q < F[j].size(); ++q) Y(F[j][q], j) = rhs(q, 0);
      });
    }
    const Eigen::VectorXd c = Eigen::VectorXd::Ones(n) - Y.rowwise().sum();
    // PCG on S mu = c, warm-started from the previous multiplier.
    const Eigen::VectorXd Dis = D.cwiseInverse().cwiseSqrt();
    auto precond = [&](const Eigen::VectorXd& q) -> Eigen::VectorXd {
      return Dis.cwiseProduct(A * Dis.cwiseProduct(q));
    };
    Eigen::MatrixXd tmp;
    auto S = [&](const Eigen::VectorXd& z) -> Eigen::VectorXd {
      apply(z, tmp);
      return tmp.rowwise().sum();
    };
    Eigen::VectorXd rvec = c - S(mu);
    Eigen::VectorXd zvec = precond(rvec), p = zvec;
    double rz = rvec.dot(zvec);
    const double cnorm = std::max(c.norm(), 1e-300);
    // Inexact early steps: the tolerance follows the outer residual (only the last steps
    // need a tight solve; the certificate is computed independently below).
    const double cg_tol = std::clamp(cg_scale * best_kkt, 1e-14, 1e-4);
    for (int cg = 0; cg < cg_cap && rvec.norm() > cg_tol * cnorm && !cancel; ++cg) {
      const Eigen::VectorXd Sp = S(p);
      const double alpha = rz / p.dot(Sp);
      mu += alpha * p;
      rvec -= alpha * Sp;
      zvec = precond(rvec);
      const double rz_new = rvec.dot(zvec);
      p = zvec + (rz_new / rz) * p;
      rz = rz_new;
    }
    Eigen::MatrixXd Xmu;
    apply(mu, Xmu);
    X = Y + Xmu;
    // Certificate on the feasible point: clipped at 0, rows renormalised.
    Eigen::MatrixXd Xc = X.cwiseMax(0.0);
    for (int i = 0; i < n; ++i) Xc.row(i) /= Xc.row(i).sum();
    Xc = Xc.cwiseMin(1.0);
    const double kkt = kkt_residual_coupled(Q, assemble(Xc), fixed);
    const bool kkt_ok = opt.tol <= 0.0 || kkt <= opt.tol;
    double bound = INFINITY;
    if (opt.accuracy > 0.0 && kkt_ok)
      bound = coupled_error_bound(cert, A, blocks, bc, Xc, cert_context);
    if (opt.accuracy > 0.0 ? (bound < best_bound || (bound == best_bound && kkt < best_kkt))
                           : kkt < best_kkt) {
      best_kkt = kkt;
      best_bound = bound;
      best = Xc;
    }
    if (kkt_ok && (opt.accuracy <= 0.0 || bound <= opt.accuracy)) {
      best_kkt = kkt;
      best_bound = bound;
      best = Xc;
      res.report.status = SolveStatus::converged;
      break;
    }
    // Active-set update: the multiplier of x_ij >= 0 is g_ij - mu_i.
    const Eigen::MatrixXd G = A * X - R;
    struct Change {
      int i, j;
      double violation;
    };
    std::vector<Change> changes;
    for (int j = 0; j < m; ++j)
      for (int i = 0; i < n; ++i) {
        if (!active[j][i] && X(i, j) < 0.0) changes.push_back({i, j, -X(i, j) * diag[i]});
        if (active[j][i] && G(i, j) - mu[i] < 0.0) changes.push_back({i, j, mu[i] - G(i, j)});
      }
    if (changes.empty()) {
      // The active sets are settled and only the inner solve's accuracy is missing.
      if (cg_tol <= 1e-14) break;
      cg_scale *= 1e-2;
      cg_cap = 10000;
      sets_changed = false;
      continue;
    }
    if (static_cast<int>(changes.size()) > change_limit) {
      std::nth_element(changes.begin(), changes.begin() + change_limit, changes.end(),
                       [](const Change& a, const Change& b) { return a.violation > b.violation; });
      changes.resize(change_limit);
    }
    for (const Change& ch : changes) active[ch.j][ch.i] = !active[ch.j][ch.i];
    sets_changed = true;
    if (!seen.insert(hash_all(active)).second)
      change_limit = std::max(1, std::min(change_limit, static_cast<int>(changes.size())) / 2);
  }
  if (old_blas > 0) set_blas_threads(old_blas);
  if (cancel) res.report.status = SolveStatus::cancelled;
  res.X = best;
  res.report.kkt = best_kkt;
  res.report.error_bound = std::isfinite(best_bound)
                               ? best_bound
                               : coupled_error_bound(cert, A, blocks, bc, best, cert_context);
  res.report.output_error_bound = res.report.error_bound;
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < n; ++i) {
      res.report.at_lower += best(i, j) == 0.0;
      res.report.at_upper += best(i, j) == 1.0;
    }
  res.report.seconds = seconds_since(t0);
  return res;
}

}  // namespace detail
}  // namespace bbw
