// Private: the coupled BBW QP (Normalize::constraint).
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <atomic>
#include <vector>

#include "bbw/weights.hpp"
#include "weights/sparse_util.hpp"

namespace bbw::detail {

struct CoupledResult {
  Eigen::MatrixXd X;    // #free by #W
  HandleReport report;  // error_bound: the coupled problem's, over all weights
  double lambda_min_bound = 0.0;
  int threads = 1;
  double seconds_analyse = 0.0;
  double memory_estimate = 0.0;  // estimated peak bytes
};

// minimise sum_j 1/2 w_j^T Q w_j  s.t.  w(b,:) = bc,  sum_j w_j = 1,  w >= 0 (so w <= 1).
CoupledResult solve_coupled(const Eigen::SparseMatrix<double>& Q, const Blocks& blocks,
                            const std::vector<int>& free_ids, const std::vector<int>& fixed_ids,
                            const Eigen::MatrixXd& bc, const BbwOptions& opt, double max_memory,
                            std::atomic<bool>& cancel);

}  // namespace bbw::detail
