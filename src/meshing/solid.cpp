#include "meshing/solid.hpp"

#include <cmath>
#include <numeric>

namespace bbw::detail {

namespace {
int root(std::vector<int>& parent, int x) {
  while (parent[static_cast<size_t>(x)] != x) {
    parent[static_cast<size_t>(x)] = parent[static_cast<size_t>(parent[static_cast<size_t>(x)])];
    x = parent[static_cast<size_t>(x)];
  }
  return x;
}
}  // namespace

std::vector<int> face_components(const Eigen::MatrixXi& F, long num_vertices, int* count) {
  std::vector<int> parent(static_cast<size_t>(num_vertices));
  std::iota(parent.begin(), parent.end(), 0);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 1; k < 3; ++k) {
      const int a = root(parent, F(f, 0)), b = root(parent, F(f, k));
      if (a != b) parent[static_cast<size_t>(std::max(a, b))] = std::min(a, b);
    }
  std::vector<int> label_of_root(static_cast<size_t>(num_vertices), -1);
  std::vector<int> label(static_cast<size_t>(F.rows()));
  int n = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    int& l = label_of_root[static_cast<size_t>(root(parent, F(f, 0)))];
    if (l < 0) l = n++;
    label[static_cast<size_t>(f)] = l;
  }
  if (count) *count = n;
  return label;
}

Solid::Solid(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const std::vector<int>& component,
             double beta) {
  int n = 0;
  for (int c : component) n = std::max(n, c + 1);
  std::vector<std::vector<int>> faces(static_cast<size_t>(n));
  for (size_t f = 0; f < component.size(); ++f)
    faces[static_cast<size_t>(component[f])].push_back(static_cast<int>(f));
  std::vector<int> local(static_cast<size_t>(V.rows()), -1);
  for (const std::vector<int>& fs : faces) {
    if (fs.empty()) continue;
    auto p = std::make_unique<Part>();
    std::vector<int> used;
    p->F.resize(static_cast<Eigen::Index>(fs.size()), 3);
    for (size_t i = 0; i < fs.size(); ++i)
      for (int k = 0; k < 3; ++k) {
        const int v = F(fs[i], k);
        if (local[static_cast<size_t>(v)] < 0) {
          local[static_cast<size_t>(v)] = static_cast<int>(used.size());
          used.push_back(v);
        }
        p->F(static_cast<Eigen::Index>(i), k) = local[static_cast<size_t>(v)];
      }
    p->V.resize(static_cast<Eigen::Index>(used.size()), 3);
    for (size_t i = 0; i < used.size(); ++i) {
      p->V.row(static_cast<Eigen::Index>(i)) = V.row(used[i]);
      local[static_cast<size_t>(used[i])] = -1;
    }
    const double pad = 1e-9 * (p->V.colwise().maxCoeff() - p->V.colwise().minCoeff()).norm();
    p->lo = p->V.colwise().minCoeff().transpose().array() - pad;
    p->hi = p->V.colwise().maxCoeff().transpose().array() + pad;
    p->tree = std::make_unique<WindingNumberTree>(p->V, p->F, beta);
    parts_.push_back(std::move(p));
  }
}

// Calls fn(component, row of Q, value) for each point of Q in each component's box.
template <class Fn>
void for_each_value(const std::vector<std::unique_ptr<Solid::Part>>& parts,
                    const Eigen::MatrixXd& Q, Fn fn, const std::vector<int>* owner = nullptr) {
  std::vector<Eigen::Index> in;
  for (size_t c = 0; c < parts.size(); ++c) {
    const Solid::Part& p = *parts[c];
    in.clear();
    for (Eigen::Index i = 0; i < Q.rows(); ++i)
      if ((!owner || (*owner)[static_cast<size_t>(i)] != static_cast<int>(c)) &&
          (Q.row(i).transpose().array() >= p.lo.array()).all() &&
          (Q.row(i).transpose().array() <= p.hi.array()).all())
        in.push_back(i);
    if (in.empty()) continue;
    Eigen::MatrixXd Qc(static_cast<Eigen::Index>(in.size()), 3);
    for (size_t i = 0; i < in.size(); ++i) Qc.row(static_cast<Eigen::Index>(i)) = Q.row(in[i]);
    const Eigen::VectorXd w = p.tree->evaluate(Qc);
    for (size_t i = 0; i < in.size(); ++i)
      fn(static_cast<Eigen::Index>(c), in[i], w(static_cast<Eigen::Index>(i)));
  }
}

Eigen::MatrixXd Solid::evaluate_each(const Eigen::MatrixXd& Q) const {
  Eigen::MatrixXd W = Eigen::MatrixXd::Zero(Q.rows(), size());
  for_each_value(parts_, Q, [&](Eigen::Index c, Eigen::Index i, double w) { W(i, c) = w; });
  return W;
}

Eigen::VectorXd Solid::evaluate(const Eigen::MatrixXd& Q) const {
  Eigen::VectorXd W = Eigen::VectorXd::Zero(Q.rows());
  for_each_value(parts_, Q, [&](Eigen::Index, Eigen::Index i, double w) {
    W(i) = std::max(W(i), std::abs(w));
  });
  return W;
}

std::vector<std::pair<int, Eigen::Index>> Solid::inside_pairs(const Eigen::MatrixXd& Q,
                                                              const std::vector<int>* owner) const {
  std::vector<std::pair<int, Eigen::Index>> out;
  for_each_value(
      parts_, Q,
      [&](Eigen::Index c, Eigen::Index i, double w) {
        if (std::abs(w) > 0.5) out.emplace_back(static_cast<int>(c), i);
      },
      owner);
  return out;
}

}  // namespace bbw::detail
