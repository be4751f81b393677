// Private: the certified weight-error bound of a box QP (docs/certificate.md).
//   For a feasible x, r its projected gradient on the free variables and A = Q_ff SPD:
//     ||x - x*||_A^2 <= r^T A^-1 r,   |x_i - x*_i| <= sqrt((A^-1)_ii) ||x - x*||_A,
//   with (A^-1)_ii <= 1 / lambda_min(A). lambda_min is bounded from below by a Cholesky
//   factorisation of A - sigma I that succeeds, less its backward error; r^T A^-1 r by a
//   solve with a factor of A and a residual correction. Every quantity is rounded up.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <cmath>
#include <memory>
#include <vector>

#include "qp/cholmod_factor.hpp"

namespace bbw::detail {

// g = A x - r (r taken as exact data) or, with S (#m by #n) and c (#m) given,
// g = A x + S^T c (r = -S^T c evaluated exactly), computed with compensated dot products
// (Ogita, Rump, Oishi 2005); err_i bounds |g_i - exact g_i|. x, r, c as stored are exact.
void accurate_gradient(const Eigen::SparseMatrix<double>& A, const Eigen::VectorXd& x,
                       const Eigen::VectorXd* r, const Eigen::SparseMatrix<double>* S,
                       const double* c, Eigen::VectorXd& g, Eigen::VectorXd& err);

// Projected gradient of the box [0, 1] at x: g where 0 < x < 1, min(g, 0) where x = 0,
// max(g, 0) where x = 1 (1-Lipschitz in g: err bounds it as it bounds g).
Eigen::VectorXd projected_gradient(const Eigen::VectorXd& x, const Eigen::VectorXd& g);

class Certifier {
 public:
  // A symmetric positive definite (#n by #n), perm a fill-reducing ordering of it and
  // Aperm the lower triangle of A(perm, perm). Factorises A, estimates lambda_min by
  // inverse iteration and certifies a lower bound with a factorisation of A - sigma I
  // (sigma lowered until one succeeds, at most a few tries). When none does, lambda_lb()
  // is 0 and every bound is infinite.
  Certifier(const Eigen::SparseMatrix<double>& A, const std::vector<int>& perm,
            const LowerCsc& Aperm);
  double lambda_lb() const { return lambda_lb_; }
  // The bound on max_i (A^-1)_ii the max-norm bound uses: the selected inversion's largest
  // entry with its margins, at most 1 / lambda_lb (docs/certificate.md).
  double max_inverse_diagonal() const { return zmax_; }
  double lambda_estimate() const { return lambda_est_; }
  int factorizations() const { return factorizations_; }
  double seconds() const { return seconds_; }
  double factor_bytes() const { return factor_ ? factor_->factor_bytes() : 0.0; }
  // An upper bound on sqrt(r^T A^-1 r) over every r with |r - rt| <= rerr (rerr may be
  // empty: 0). Thread-safe with one context per thread.
  double energy_bound(const Eigen::VectorXd& rt, const Eigen::VectorXd& rerr,
                      SolveContext& context) const;
  // The max-norm bound from an energy bound: |x_i - x*_i| <= energy sqrt(max_i (A^-1)_ii).
  double max_bound(double energy) const;

 private:
  const Eigen::SparseMatrix<double>& A_;
  const std::vector<int>& perm_;
  std::unique_ptr<CholmodFactor> factor_;  // of A(perm, perm)
  double lambda_lb_ = 0.0, lambda_est_ = 0.0, seconds_ = 0.0, zmax_ = INFINITY;
  int factorizations_ = 0;
};

}  // namespace bbw::detail
