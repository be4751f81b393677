#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "bbw/error.hpp"
#include "bbw/meshing.hpp"
#include "meshing/parallel_for.hpp"
#include "meshing/winding_number_tree.hpp"

namespace bbw {

namespace detail {

namespace {

constexpr int kLeafSize = 8;
// Largest cap evaluated when the far field is on.
constexpr int kFarCap = 16;

}  // namespace

double solid_angle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const double la = a.norm(), lb = b.norm(), lc = c.norm();
  const double det = a.dot(b.cross(c));
  const double den = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
  return 2.0 * std::atan2(det, den);
}

WindingNumberTree::WindingNumberTree(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                     double beta)
    : V_(V), F_(F), beta2_(beta * beta) {
  const int m = static_cast<int>(F.rows());
  order_.resize(static_cast<size_t>(m));
  centroid_.resize(static_cast<size_t>(m));
  for (int f = 0; f < m; ++f) {
    order_[static_cast<size_t>(f)] = f;
    centroid_[static_cast<size_t>(f)] =
        (V.row(F(f, 0)) + V.row(F(f, 1)) + V.row(F(f, 2))).transpose() / 3.0;
  }
  double extent = 0.0;
  if (V.rows() > 0) extent = (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();
  eps_ = 1e-12 * std::max(extent, 1e-300);
  nodes_.reserve(static_cast<size_t>(2 * (m / kLeafSize + 1)));
  std::vector<std::array<int, 3>> boundary;
  if (m > 0) build(0, m, boundary);
}

// Builds the subtree of triangles order_[begin, end) and returns its index; `boundary`
// receives the subtree's boundary edges (a, b, net multiplicity), sorted by (min, max).
int WindingNumberTree::build(int begin, int end, std::vector<std::array<int, 3>>& boundary) {
  const int id = static_cast<int>(nodes_.size());
  nodes_.emplace_back();
  {
    Node& n = nodes_.back();
    n.begin = begin;
    n.end = end;
    n.lo.setConstant(INFINITY);
    n.hi.setConstant(-INFINITY);
    for (int i = begin; i < end; ++i) {
      const int f = order_[static_cast<size_t>(i)];
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3d p = V_.row(F_(f, k)).transpose();
        n.lo = n.lo.cwiseMin(p);
        n.hi = n.hi.cwiseMax(p);
      }
    }
    n.centre = 0.5 * (n.lo + n.hi);
    double area = 0.0;
    for (int i = begin; i < end; ++i) {
      const int f = order_[static_cast<size_t>(i)];
      const Eigen::Vector3d a = V_.row(F_(f, 0)), b = V_.row(F_(f, 1)), c = V_.row(F_(f, 2));
      const Eigen::Vector3d an = 0.5 * (b - a).cross(c - a);
      n.normal += an;
      area += an.norm();
      n.middle += an.norm() * centroid_[static_cast<size_t>(f)];
    }
    n.middle = area > 0.0 ? Eigen::Vector3d(n.middle / area) : n.centre;
    for (int i = begin; i < end; ++i) {
      const int f = order_[static_cast<size_t>(i)];
      const Eigen::Vector3d a = V_.row(F_(f, 0)), b = V_.row(F_(f, 1)), c = V_.row(F_(f, 2));
      n.moment +=
          (centroid_[static_cast<size_t>(f)] - n.middle) * (0.5 * (b - a).cross(c - a)).transpose();
      for (int k = 0; k < 3; ++k)
        n.radius = std::max(n.radius, (V_.row(F_(f, k)).transpose() - n.middle).norm());
    }
  }
  // Undirected key (min, max) with +1 for a -> b = min -> max, -1 otherwise; opposite
  // half-edges cancel, what is left is the patch's boundary.
  auto merge = [](std::vector<std::array<int, 3>>& e) {
    std::sort(e.begin(), e.end(), [](const auto& x, const auto& y) {
      return x[0] != y[0] ? x[0] < y[0] : x[1] < y[1];
    });
    size_t w = 0;
    for (size_t i = 0; i < e.size();) {
      size_t j = i;
      int sum = 0;
      while (j < e.size() && e[j][0] == e[i][0] && e[j][1] == e[i][1]) sum += e[j++][2];
      if (sum != 0) e[w++] = {e[i][0], e[i][1], sum};
      i = j;
    }
    e.resize(w);
  };
  boundary.clear();
  if (end - begin <= kLeafSize) {
    for (int i = begin; i < end; ++i) {
      const int f = order_[static_cast<size_t>(i)];
      for (int k = 0; k < 3; ++k) {
        const int a = F_(f, k), b = F_(f, (k + 1) % 3);
        if (a == b) continue;
        boundary.push_back(a < b ? std::array<int, 3>{a, b, 1} : std::array<int, 3>{b, a, -1});
      }
    }
    merge(boundary);
  } else {
    // Split at the median centroid along the box's longest axis.
    Eigen::Vector3d clo = Eigen::Vector3d::Constant(INFINITY), chi = -clo;
    for (int i = begin; i < end; ++i) {
      clo = clo.cwiseMin(centroid_[static_cast<size_t>(order_[static_cast<size_t>(i)])]);
      chi = chi.cwiseMax(centroid_[static_cast<size_t>(order_[static_cast<size_t>(i)])]);
    }
    int axis = 0;
    (chi - clo).maxCoeff(&axis);
    const int mid = begin + (end - begin) / 2;
    std::nth_element(
        order_.begin() + begin, order_.begin() + mid, order_.begin() + end, [&](int x, int y) {
          return centroid_[static_cast<size_t>(x)](axis) < centroid_[static_cast<size_t>(y)](axis);
        });
    std::vector<std::array<int, 3>> right;
    const int l = build(begin, mid, boundary);
    const int r = build(mid, end, right);
    nodes_[static_cast<size_t>(id)].left = l;
    nodes_[static_cast<size_t>(id)].right = r;
    boundary.insert(boundary.end(), right.begin(), right.end());
    merge(boundary);
  }
  Node& n = nodes_[static_cast<size_t>(id)];
  long count = 0;
  for (const auto& e : boundary) count += std::abs(e[2]);
  n.use_cap = count < end - begin;
  if (n.use_cap) {
    n.edge_begin = static_cast<int>(edges_.size());
    for (const auto& e : boundary) edges_.push_back(e);
    n.edge_end = static_cast<int>(edges_.size());
  }
  return id;
}

double WindingNumberTree::value(const Eigen::Vector3d& q, bool far_field) const {
  if (nodes_.empty()) return 0.0;
  double total = 0.0;
  int stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& n = nodes_[static_cast<size_t>(stack[--top])];
    if (far_field) {
      const Eigen::Vector3d d = n.middle - q;
      const double d2 = d.squaredNorm();
      if (d2 > beta2_ * n.radius * n.radius) {
        // Kernel g(d) = d / |d|^3 and its Jacobian J = I / |d|^3 - 3 d d^T / |d|^5:
        // N . g + tr(J M).
        const double r3 = d2 * std::sqrt(d2);
        total +=
            n.normal.dot(d) / r3 + n.moment.trace() / r3 - 3.0 * d.dot(n.moment * d) / (r3 * d2);
        continue;
      }
    }
    const bool outside =
        (q.array() < n.lo.array() - eps_).any() || (q.array() > n.hi.array() + eps_).any();
    // With the far field on, big caps lose to descending into far (cheap) children.
    if (outside && n.use_cap && (!far_field || n.edge_end - n.edge_begin <= kFarCap)) {
      const Eigen::Vector3d c = n.centre - q;
      for (int i = n.edge_begin; i < n.edge_end; ++i) {
        const auto& e = edges_[static_cast<size_t>(i)];
        total += e[2] * solid_angle(V_.row(e[0]).transpose() - q, V_.row(e[1]).transpose() - q, c);
      }
    } else if (n.left < 0) {
      for (int i = n.begin; i < n.end; ++i) {
        const int f = order_[static_cast<size_t>(i)];
        total += solid_angle(V_.row(F_(f, 0)).transpose() - q, V_.row(F_(f, 1)).transpose() - q,
                             V_.row(F_(f, 2)).transpose() - q);
      }
    } else {
      stack[top++] = n.left;
      stack[top++] = n.right;
    }
  }
  return total / (4.0 * std::numbers::pi);
}

Eigen::VectorXd WindingNumberTree::evaluate(const Eigen::MatrixXd& Q) const {
  const long nq = static_cast<long>(Q.rows());
  Eigen::VectorXd w(nq);
  // A thread per 2,048 units of work, a query costing about #F / 64 of them.
  const long per_query = std::max<long>(1, static_cast<long>(F_.rows()) / 64);
  parallel_for_items(
      nq,
      [&](long i) {
        const Eigen::Vector3d q = Q.row(i).transpose();
        w(i) = value(q, beta2_ > 0.0);
        if (beta2_ > 0.0 && std::abs(std::abs(w(i)) - 0.5) < 0.15) w(i) = value(q, false);
      },
      std::max<long>(1, 2048 / per_query), 256);
  return w;
}

}  // namespace detail

Eigen::VectorXd winding_number(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                               const Eigen::MatrixXd& Q) {
  if (V.cols() != 3 || (F.rows() > 0 && F.cols() != 3) || (Q.rows() > 0 && Q.cols() != 3))
    throw InvalidInput("winding_number: V, F and Q must have 3 columns (V has " +
                       std::to_string(V.cols()) + ", F " + std::to_string(F.cols()) + ", Q " +
                       std::to_string(Q.cols()) + ")");
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      if (F(f, k) < 0 || F(f, k) >= V.rows())
        throw InvalidInput("winding_number: face " + std::to_string(f) + " has vertex index " +
                           std::to_string(F(f, k)) + " out of range [0, " +
                           std::to_string(V.rows()) + ")");
  const detail::WindingNumberTree tree(V, F);
  return tree.evaluate(Q);
}

}  // namespace bbw
