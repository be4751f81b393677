// Continuous top-k truncation of skinning weights and the sparse influence layouts.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

#include "bbw/error.hpp"
#include "bbw/skinning.hpp"

namespace bbw {

TopK truncate_top_k(const Eigen::MatrixXd& W, int k) {
  if (k < 1) throw InvalidInput("truncate_top_k: k must be at least 1, got " + std::to_string(k));
  const Eigen::Index n = W.rows();
  const int m = static_cast<int>(W.cols());
  TopK out;
  out.J.setConstant(n, k, -1);
  out.W.setZero(n, k);
  std::vector<int> order(m);
  std::vector<double> w(m);
  for (Eigen::Index v = 0; v < n; ++v) {
    double sum = 0.0;
    for (int j = 0; j < m; ++j) {
      const double x = W(v, j);
      if (!std::isfinite(x))
        throw InvalidInput("weights: vertex " + std::to_string(v) + " has a non-finite weight");
      w[j] = std::max(x, 0.0);
      sum += w[j];
    }
    if (!(sum > 0.0))
      throw InvalidInput("weights: vertex " + std::to_string(v) + " has no positive weight");
    std::iota(order.begin(), order.end(), 0);
    // Largest first, ties by lower index: a deterministic order.
    const int kk = std::min(k + 1, m);
    std::partial_sort(order.begin(), order.begin() + kk, order.end(),
                      [&](int a, int b) { return w[a] > w[b] || (w[a] == w[b] && a < b); });
    const double t = m > k ? w[order[k]] : 0.0;
    const int kept = std::min(k, m);
    double s = 0.0;
    for (int q = 0; q < kept; ++q) s += w[order[q]] - t;
    int slot = 0;
    if (s > 0.0) {
      for (int q = 0; q < kept; ++q) {
        const double x = w[order[q]] - t;
        if (x > 0.0) {
          out.J(v, slot) = order[q];
          out.W(v, slot) = x / s;
          ++slot;
        }
      }
    } else {
      // The k+1 largest are all equal: no continuous choice exists; keep the first k.
      for (int q = 0; q < kept; ++q) {
        out.J(v, slot) = order[q];
        out.W(v, slot) = 1.0 / kept;
        ++slot;
      }
    }
    // Deviation from the normalised full row over all m columns.
    double dev = 0.0;
    for (int j = 0; j < m; ++j) {
      double tw = 0.0;
      for (int q = 0; q < slot; ++q)
        if (out.J(v, q) == j) tw = out.W(v, q);
      dev = std::max(dev, std::abs(w[j] / sum - tw));
    }
    out.max_deviation = std::max(out.max_deviation, dev);
  }
  return out;
}

template <class Scalar>
FixedInfluences<Scalar> fixed_influences(const TopK& top, int num_handles) {
  if (num_handles < 1 || num_handles > 65535)
    throw InvalidInput("influences: the number of handles must be in [1, 65535], got " +
                       std::to_string(num_handles));
  if (top.J.rows() != top.W.rows() || top.J.cols() != top.W.cols())
    throw InvalidInput("influences: J and W differ in size");
  FixedInfluences<Scalar> I;
  I.k = static_cast<int>(top.J.cols());
  I.num_handles = num_handles;
  const Eigen::Index n = top.J.rows();
  I.J.assign(static_cast<size_t>(n * I.k), 0);
  I.W.assign(static_cast<size_t>(n * I.k), Scalar(0));
  for (Eigen::Index v = 0; v < n; ++v)
    for (int s = 0; s < I.k; ++s) {
      const int j = top.J(v, s);
      if (j < 0) continue;
      if (j >= num_handles)
        throw InvalidInput("influences: vertex " + std::to_string(v) + " refers to handle " +
                           std::to_string(j) + " of " + std::to_string(num_handles));
      I.J[v * I.k + s] = static_cast<std::uint16_t>(j);
      I.W[v * I.k + s] = static_cast<Scalar>(top.W(v, s));
    }
  return I;
}
template FixedInfluences<float> fixed_influences<float>(const TopK&, int);
template FixedInfluences<double> fixed_influences<double>(const TopK&, int);

SparseInfluences sparse_influences(const Eigen::MatrixXd& W, double drop) {
  SparseInfluences I;
  I.num_handles = static_cast<int>(W.cols());
  I.offsets.reserve(W.rows() + 1);
  I.offsets.push_back(0);
  for (Eigen::Index v = 0; v < W.rows(); ++v) {
    for (Eigen::Index j = 0; j < W.cols(); ++j) {
      const double x = W(v, j);
      if (!std::isfinite(x))
        throw InvalidInput("weights: vertex " + std::to_string(v) + " has a non-finite weight");
      if (std::abs(x) > drop && x != 0.0) {
        I.J.push_back(static_cast<int>(j));
        I.W.push_back(x);
      }
    }
    I.offsets.push_back(static_cast<int>(I.J.size()));
  }
  return I;
}

}  // namespace bbw
