// The certificate's pieces: the lambda_min lower bound (against a dense eigensolver), the
// energy bound (against the exact r^T A^-1 r) and the compensated gradient.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "bbw/fem.hpp"
#include "fem/test_meshes.hpp"
#include "qp/certify.hpp"

namespace {

// Q_ff of a biharmonic on a grid with the left column fixed: SPD and ill-conditioned.
Eigen::SparseMatrix<double> grid_qff(int n) {
  const auto m = bbw::testing::grid_2d(n, n);
  const Eigen::SparseMatrix<double> Q =
      bbw::bilaplacian(bbw::cotmatrix(m.V, m.T), bbw::massmatrix(m.V, m.T));
  std::vector<int> keep;
  for (int v = 0; v < Q.rows(); ++v)
    if (m.V(v, 0) > 1e-12) keep.push_back(v);
  Eigen::SparseMatrix<double> A(keep.size(), keep.size());
  std::vector<Eigen::Triplet<double>> t;
  std::vector<int> pos(Q.rows(), -1);
  for (size_t q = 0; q < keep.size(); ++q) pos[keep[q]] = static_cast<int>(q);
  for (int c = 0; c < Q.outerSize(); ++c)
    for (Eigen::SparseMatrix<double>::InnerIterator it(Q, c); it; ++it)
      if (pos[it.row()] >= 0 && pos[c] >= 0) t.emplace_back(pos[it.row()], pos[c], it.value());
  A.setFromTriplets(t.begin(), t.end());
  return A;
}

TEST(Certify, LambdaBoundIsBelowTheSmallestEigenvalueAndClose) {
  const Eigen::SparseMatrix<double> A = grid_qff(12);
  std::vector<int> perm(A.rows());
  for (int q = 0; q < A.rows(); ++q) perm[q] = q;
  std::vector<int> scratch(A.rows(), -1);
  const bbw::detail::LowerCsc Ap = bbw::detail::principal_submatrix(A, perm, scratch);
  const bbw::detail::Certifier cert(A, perm, Ap);
  const Eigen::MatrixXd Ad(A);
  const double lmin = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(Ad).eigenvalues()(0);
  EXPECT_GT(cert.lambda_lb(), 0.0);
  EXPECT_LE(cert.lambda_lb(), lmin);
  EXPECT_GE(cert.lambda_lb(), 0.4 * lmin);
  // The energy bound is above the exact value and close to it.
  std::mt19937 rng(3);
  std::normal_distribution<double> N;
  Eigen::VectorXd r(A.rows());
  for (int i = 0; i < r.size(); ++i) r[i] = N(rng);
  const double exact = std::sqrt(r.dot(Ad.llt().solve(r)));
  bbw::detail::SolveContext ctx;
  const double bound = cert.energy_bound(r, Eigen::VectorXd(), ctx);
  EXPECT_GE(bound, exact * (1.0 - 1e-10));  // the dense reference has its own rounding
  EXPECT_LE(bound, exact * (1.0 + 1e-6));
  // An uncertain r widens it by at most ||rerr|| / sqrt(lambda_lb).
  const Eigen::VectorXd err = Eigen::VectorXd::Constant(r.size(), 1e-9);
  const double wider = cert.energy_bound(r, err, ctx);
  EXPECT_GE(wider, bound);
  EXPECT_LE(wider, bound + 1.01 * err.norm() / std::sqrt(cert.lambda_lb()));
}

TEST(Certify, CompensatedGradientIsExactToItsBound) {
  const Eigen::SparseMatrix<double> A = grid_qff(6);
  Eigen::VectorXd x = Eigen::VectorXd::LinSpaced(A.rows(), 0.0, 1.0), r = A * x, g, err;
  bbw::detail::accurate_gradient(A, x, &r, nullptr, nullptr, g, err);
  // g = A x - fl(A x): the rounding of the plain product, recovered within the bound.
  for (int i = 0; i < g.size(); ++i) {
    EXPECT_LE(std::abs(g[i]), 64 * std::numeric_limits<double>::epsilon() *
                                  (A.col(i).cwiseAbs().sum() + std::abs(r[i])));
    EXPECT_LE(err[i], 1e-20 + 4 * std::numeric_limits<double>::epsilon() * std::abs(g[i]));
  }
}

}  // namespace
