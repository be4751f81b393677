#include "qp/certify.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "qp/parallel.hpp"

namespace bbw::detail {

namespace {

constexpr double kUnit = std::numeric_limits<double>::epsilon() / 2.0;  // unit roundoff u

double gamma(double m) {
  return m * kUnit / (1.0 - m * kUnit);
}

// Compensated dot product (Dot2): the sum of products a_t b_t accumulated as an unevaluated
// pair; |result - exact| <= u |exact| + gamma_N^2 sum |a_t b_t| (Ogita, Rump, Oishi 2005,
// Prop. 5.5), bounded here by eps |result| + 2 gamma_2N^2 sum |a_t b_t| (eps = 2u).
struct Dot2 {
  double p = 0.0, s = 0.0, abs_sum = 0.0;
  int terms = 0;
  void add(double a, double b) {
    const double h = a * b;
    const double q = std::fma(a, b, -h);
    const double t = p + h;
    const double z = t - p;
    s += (p - (t - z)) + (h - z) + q;
    p = t;
    abs_sum += std::abs(h);
    ++terms;
  }
  double value() const { return p + s; }
  double error() const {
    const double g = gamma(2.0 * terms + 2.0);
    // abs_sum itself is rounded by at most gamma_terms, relative.
    return 2.0 * kUnit * std::abs(value()) + 2.0 * g * g * abs_sum * (1.0 + gamma(terms + 1.0)) +
           std::numeric_limits<double>::denorm_min() * (terms + 1);
  }
};

// Rounded-up 2-norm of a vector: the sum of squares has relative error at most
// gamma_{n+1}, the square root adds one rounding.
double norm_up(const Eigen::VectorXd& v) {
  double s = 0.0;
  for (Eigen::Index i = 0; i < v.size(); ++i) s += v[i] * v[i];
  return std::sqrt(s * (1.0 + gamma(v.size() + 2.0))) * (1.0 + 2.0 * kUnit);
}

}  // namespace

void accurate_gradient(const Eigen::SparseMatrix<double>& A, const Eigen::VectorXd& x,
                       const Eigen::VectorXd* r, const Eigen::SparseMatrix<double>* S,
                       const double* c, Eigen::VectorXd& g, Eigen::VectorXd& err) {
  const Eigen::Index n = A.rows();
  g.resize(n);
  err.resize(n);
  const bool exact_rhs = S && c && S->rows() > 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    Dot2 d;
    // A symmetric: column i holds row i.
    for (Eigen::SparseMatrix<double>::InnerIterator it(A, i); it; ++it)
      d.add(it.value(), x[it.row()]);
    if (exact_rhs) {
      for (Eigen::SparseMatrix<double>::InnerIterator it(*S, i); it; ++it)
        d.add(it.value(), c[it.row()]);
    } else if (r && r->size() == n) {
      d.add(-1.0, (*r)[i]);
    }
    g[i] = d.value();
    err[i] = d.error();
  }
}

Eigen::VectorXd projected_gradient(const Eigen::VectorXd& x, const Eigen::VectorXd& g) {
  Eigen::VectorXd r(x.size());
  for (Eigen::Index i = 0; i < x.size(); ++i)
    r[i] = x[i] <= 0.0 ? std::min(g[i], 0.0) : x[i] >= 1.0 ? std::max(g[i], 0.0) : g[i];
  return r;
}

Certifier::Certifier(const Eigen::SparseMatrix<double>& A, const std::vector<int>& perm,
                     const LowerCsc& Aperm)
    : A_(A), perm_(perm), factor_(std::make_unique<CholmodFactor>()) {
  const auto t0 = Clock::now();
  const int n = static_cast<int>(A.rows());
  if (n == 0) {
    lambda_lb_ = lambda_est_ = INFINITY;
    return;
  }
  ++factorizations_;
  if (!factor_->factorize(Aperm)) {
    factor_.reset();
    seconds_ = seconds_since(t0);
    return;
  }
  // Inverse iteration from a smooth start (the lowest mode is smooth): the Rayleigh quotient
  // of A^-1 rises to 1 / lambda_min, so 1 / theta falls to lambda_min from above.
  Eigen::MatrixXd y = Eigen::MatrixXd::Ones(n, 1);
  for (int q = 0; q < n; ++q) y(q, 0) += 1e-3 * std::sin(0.7 * q);  // not orthogonal to it
  y /= y.norm();
  double theta = 0.0;
  for (int it = 0; it < 60; ++it) {
    Eigen::VectorXd x = y.col(0);
    factor_->solve(y);
    const double next = x.dot(y.col(0));
    y /= y.norm();
    const bool settled = std::abs(next - theta) <= 1e-4 * next;
    theta = next;
    if (settled && it >= 3) break;
  }
  lambda_est_ = theta > 0.0 ? 1.0 / theta : 0.0;
  // A - sigma I factorised in floating point: L L^T = A - sigma I + D + E with D the
  // rounding of the shifted diagonal (|D_ii| <= u |a_ii - sigma|) and E the backward error
  // (CholmodFactor::backward_error_bound). L L^T is positive semidefinite, so
  // lambda_min(A) >= sigma - ||D||_2 - ||E||_2.
  const double dmax = A.diagonal().cwiseAbs().maxCoeff();
  double sigma = 0.9 * lambda_est_;
  CholmodFactor shifted;
  for (int attempt = 0; attempt < 6 && sigma > 0.0; ++attempt, sigma *= 0.5) {
    ++factorizations_;
    if (!shifted.factorize(Aperm, -sigma)) continue;
    const double margin = shifted.backward_error_bound() + kUnit * (dmax + sigma);
    lambda_lb_ = std::max(0.0, (sigma - margin) * (1.0 - 2.0 * kUnit));
    break;
  }
  zmax_ = lambda_lb_ > 0.0 ? 1.0 / lambda_lb_ * (1.0 + 4.0 * kUnit) : INFINITY;
  if (lambda_lb_ > 0.0) {
    // max_i (A^-1)_ii from the selected inversion of the factor of A: L L^T = A + E0 with
    // A + E0 <= (1 + ||E0|| / lambda) A, so A^-1 <= (1 + delta0) (L L^T)^-1. The inversion's
    // own rounding is not proven here: it is taken as at most 64 sqrt(n) eps kappa ||A^-1||
    // (kappa <= ||A||_inf / lambda_lb), and checked at the largest entry, where a solve
    // bounds (A^-1)_ii rigorously.
    int at = 0;
    const double z = factor_->max_inverse_diagonal(&at);
    double anorm = 0.0;
    for (int c = 0; c < n; ++c) anorm = std::max(anorm, A.col(c).cwiseAbs().sum());
    const double kappa = anorm / lambda_lb_;
    const double delta0 = factor_->backward_error_bound() / lambda_lb_;
    const double margin = 64.0 * std::sqrt(double(n)) * 2.0 * kUnit * kappa / lambda_lb_;
    const double zsel = (1.0 + delta0) * (z + margin) * (1.0 + 8.0 * kUnit);
    SolveContext ctx;
    Eigen::VectorXd e = Eigen::VectorXd::Zero(n);
    e[perm[at]] = 1.0;
    const double check = energy_bound(e, Eigen::VectorXd(), ctx);
    if (std::isfinite(zsel) && check * check <= zsel) zmax_ = std::min(zmax_, zsel);
  }
  seconds_ = seconds_since(t0);
}

double Certifier::energy_bound(const Eigen::VectorXd& rt, const Eigen::VectorXd& rerr,
                               SolveContext& context) const {
  if (!(lambda_lb_ > 0.0) || !factor_) return INFINITY;
  if (!std::isfinite(lambda_lb_)) return 0.0;  // no free variables
  const int n = static_cast<int>(rt.size());
  const double err_part =
      rerr.size() == n ? norm_up(rerr) / std::sqrt(lambda_lb_) * (1.0 + 4.0 * kUnit) : 0.0;
  if (rt.isZero(0.0)) return err_part;
  // y ~ A^-1 rt by the factor; then exactly, with s = rt - A y,
  //   rt^T A^-1 rt = rt^T y + s^T y + s^T A^-1 s  <=  rt^T y + s^T y + ||s||^2 / lambda_lb,
  // whatever y's own error: each term is evaluated with a bound on its rounding.
  Eigen::MatrixXd B(n, 1);
  for (int q = 0; q < n; ++q) B(q, 0) = rt[perm_[q]];
  factor_->solve(B, context);
  Eigen::VectorXd y(n);
  for (int q = 0; q < n; ++q) y[perm_[q]] = B(q, 0);
  Eigen::VectorXd t, terr;
  accurate_gradient(A_, y, nullptr, nullptr, nullptr, t, terr);  // t = A y
  Eigen::VectorXd s(n), serr(n);
  Dot2 a, b;
  double b_err = 0.0;
  for (int i = 0; i < n; ++i) {
    s[i] = rt[i] - t[i];
    serr[i] = terr[i] + kUnit * std::abs(s[i]);
    a.add(rt[i], y[i]);
    b.add(s[i], y[i]);
    b_err += serr[i] * std::abs(y[i]);
  }
  b_err *= 1.0 + gamma(n + 2.0);
  const double s_norm = (norm_up(s) + norm_up(serr)) * (1.0 + 2.0 * kUnit);
  const double c = s_norm * s_norm / lambda_lb_ * (1.0 + 4.0 * kUnit);
  double sq = (a.value() + a.error()) + (b.value() + b.error() + b_err) + c;
  sq *= 1.0 + 4.0 * kUnit;
  return std::sqrt(std::max(sq, 0.0)) * (1.0 + 2.0 * kUnit) + err_part;
}

double Certifier::max_bound(double energy) const {
  if (!(lambda_lb_ > 0.0)) return INFINITY;
  if (!std::isfinite(lambda_lb_)) return 0.0;
  return energy * std::sqrt(zmax_) * (1.0 + 4.0 * kUnit);
}

}  // namespace bbw::detail
