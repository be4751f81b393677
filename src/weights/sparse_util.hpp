// Private: splitting a symmetric matrix into free / fixed blocks.
#pragma once

#include <Eigen/SparseCore>
#include <vector>

namespace bbw::detail {

struct Blocks {
  Eigen::SparseMatrix<double> Qff, Qfb, Qbf, Qbb;
};

// Q(f,f), Q(f,b), Q(b,f), Q(b,b) with rows/columns in the order of `free_ids`, `fixed_ids`.
Blocks split_blocks(const Eigen::SparseMatrix<double>& Q, const std::vector<int>& free_ids,
                    const std::vector<int>& fixed_ids);

}  // namespace bbw::detail
