#include "weights/sparse_util.hpp"

namespace bbw::detail {

Blocks split_blocks(const Eigen::SparseMatrix<double>& Q, const std::vector<int>& free_ids,
                    const std::vector<int>& fixed_ids) {
  const int n = static_cast<int>(Q.rows());
  // where[v] = (is fixed, index in its block)
  std::vector<int> index(n, -1);
  std::vector<char> is_fixed(n, 0);
  for (size_t q = 0; q < free_ids.size(); ++q) index[free_ids[q]] = static_cast<int>(q);
  for (size_t q = 0; q < fixed_ids.size(); ++q) {
    index[fixed_ids[q]] = static_cast<int>(q);
    is_fixed[fixed_ids[q]] = 1;
  }
  using Trip = Eigen::Triplet<double>;
  std::vector<Trip> ff, fb, bf, bb;
  for (int c = 0; c < n; ++c)
    for (Eigen::SparseMatrix<double>::InnerIterator it(Q, c); it; ++it) {
      const int r = static_cast<int>(it.row());
      const Trip t(index[r], index[c], it.value());
      if (!is_fixed[r] && !is_fixed[c])
        ff.push_back(t);
      else if (!is_fixed[r])
        fb.push_back(t);
      else if (!is_fixed[c])
        bf.push_back(t);
      else
        bb.push_back(t);
    }
  const int nf = static_cast<int>(free_ids.size()), nb = static_cast<int>(fixed_ids.size());
  Blocks B;
  B.Qff.resize(nf, nf);
  B.Qfb.resize(nf, nb);
  B.Qbf.resize(nb, nf);
  B.Qbb.resize(nb, nb);
  B.Qff.setFromTriplets(ff.begin(), ff.end());
  B.Qfb.setFromTriplets(fb.begin(), fb.end());
  B.Qbf.setFromTriplets(bf.begin(), bf.end());
  B.Qbb.setFromTriplets(bb.begin(), bb.end());
  return B;
}

}  // namespace bbw::detail
