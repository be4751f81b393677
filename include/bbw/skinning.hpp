// Pose time: sparse per-vertex influences, linear blend skinning and dual quaternion
// skinning (Kavan et al. 2008), in 2D and 3D.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

namespace bbw {

// Continuous top-k truncation of weights W (#V by m): per vertex, subtract the (k+1)-th
// largest weight, clip at 0 and renormalise, so a weight that leaves the top k does so
// continuously. J (#V by k) are the kept handle indices, largest weight first, and Wk (#V
// by k) their weights (rows sum to 1); slots beyond a vertex's non-zero weights have
// J = -1 and weight 0. max_deviation = max |W_full - W_truncated| over all entries, W_full
// being W with its rows normalised.
struct TopK {
  Eigen::MatrixXi J;
  Eigen::MatrixXd W;
  double max_deviation = 0.0;
};
TopK truncate_top_k(const Eigen::MatrixXd& W, int k);

}  // namespace bbw
