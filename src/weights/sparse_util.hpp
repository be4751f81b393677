// Private: splitting a symmetric matrix into free / fixed blocks.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <vector>

namespace bbw::detail {

struct Blocks {
  Eigen::SparseMatrix<double> Qff, Qfb, Qbf, Qbb;
};

// Q(f,f), Q(f,b), Q(b,f), Q(b,b) with rows/columns in the order of `free_ids`, `fixed_ids`.
Blocks split_blocks(const Eigen::SparseMatrix<double>& Q, const std::vector<int>& free_ids,
                    const std::vector<int>& fixed_ids);

// The problem bbw() and the baseline solve: Q = L M^-1 L and its free / fixed blocks.
struct Prepared {
  Eigen::SparseMatrix<double> Q;
  std::vector<int> free_ids, fixed_ids;  // free vertices in order; fixed ones as in b
  std::vector<char> fixed;               // #V: 1 where constrained
  Blocks blocks;
  double seconds_assemble = 0.0;
};

// Checks V, T, b and bc (throws InvalidInput naming what is wrong) and assembles them
// (implemented in bbw.cpp).
Prepared prepare(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T, const Eigen::VectorXi& b,
                 const Eigen::MatrixXd& bc);

}  // namespace bbw::detail
