// Point location in a simplicial domain: a uniform grid over the elements' bounding boxes,
// exact barycentric coordinates, and snapping to the nearest element for points a hair
// outside.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "bbw/error.hpp"
#include "bbw/meshing.hpp"

namespace bbw {

namespace {

using Vec = Eigen::VectorXd;

// Closest point to p on segment [a, b].
Vec closest_on_segment(const Vec& p, const Vec& a, const Vec& b) {
  const Vec d = b - a;
  const double dd = d.squaredNorm();
  const double t = dd > 0.0 ? std::clamp((p - a).dot(d) / dd, 0.0, 1.0) : 0.0;
  return a + t * d;
}

// Closest point to p on triangle (a, b, c) in any dimension (Ericson, Real-Time Collision
// Detection 5.1.5).
Vec closest_on_triangle(const Vec& p, const Vec& a, const Vec& b, const Vec& c) {
  const Vec ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vec bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
  const Vec cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  const double den = 1.0 / (va + vb + vc);
  return a + ab * (vb * den) + ac * (vc * den);
}

class ElementGrid {
 public:
  ElementGrid(const Domain& D) : D_(D), dim_(D.dim()) {
    lo_ = D.V.colwise().minCoeff().transpose();
    hi_ = D.V.colwise().maxCoeff().transpose();
    const Vec ext = (hi_ - lo_).cwiseMax(1e-300);
    double vol = 1.0;
    for (int c = 0; c < dim_; ++c) vol *= ext(c);
    // About one element per cell.
    cell_ = std::pow(vol / std::max<double>(1.0, static_cast<double>(D.T.rows())), 1.0 / dim_);
    cell_ = std::max(cell_, ext.maxCoeff() / 1024.0);
    n_.resize(dim_);
    for (int c = 0; c < dim_; ++c)
      n_[c] = std::max(1L, static_cast<long>(std::ceil(ext(c) / cell_)));
    long cells = 1;
    for (int c = 0; c < dim_; ++c) cells *= n_[c];
    start_.assign(static_cast<size_t>(cells + 1), 0);
    // Two passes (count, fill) into one flat array.
    for (int pass = 0; pass < 2; ++pass) {
      std::vector<long> fill;
      if (pass == 1) {
        for (size_t i = 1; i < start_.size(); ++i) start_[i] += start_[i - 1];
        items_.resize(static_cast<size_t>(start_.back()));
        fill.assign(start_.begin(), start_.end() - 1);
      }
      for (Eigen::Index e = 0; e < D.T.rows(); ++e) {
        Vec elo = Vec::Constant(dim_, INFINITY), ehi = -elo;
        for (int k = 0; k <= dim_; ++k) {
          elo = elo.cwiseMin(D.V.row(D.T(e, k)).transpose());
          ehi = ehi.cwiseMax(D.V.row(D.T(e, k)).transpose());
        }
        for_cells(elo, ehi, [&](long cell) {
          if (pass == 0)
            ++start_[static_cast<size_t>(cell + 1)];
          else
            items_[static_cast<size_t>(fill[static_cast<size_t>(cell)]++)] = static_cast<int>(e);
        });
      }
    }
  }

  // Calls fn(element) for each element registered in a cell meeting box [lo, hi].
  template <class Fn>
  void for_elements(const Vec& lo, const Vec& hi, Fn fn) const {
    for_cells(lo, hi, [&](long cell) {
      for (long i = start_[static_cast<size_t>(cell)]; i < start_[static_cast<size_t>(cell + 1)];
           ++i)
        fn(items_[static_cast<size_t>(i)]);
    });
  }
  double cell() const { return cell_; }

 private:
  template <class Fn>
  void for_cells(const Vec& lo, const Vec& hi, Fn fn) const {
    long a[3] = {0, 0, 0}, b[3] = {0, 0, 0};
    for (int c = 0; c < dim_; ++c) {
      a[c] = std::clamp(static_cast<long>(std::floor((lo(c) - lo_(c)) / cell_)), 0L, n_[c] - 1);
      b[c] = std::clamp(static_cast<long>(std::floor((hi(c) - lo_(c)) / cell_)), 0L, n_[c] - 1);
      if (hi(c) < lo_(c) || lo(c) > hi_(c)) return;
    }
    for (long z = a[2]; z <= b[2]; ++z)
      for (long y = a[1]; y <= b[1]; ++y)
        for (long x = a[0]; x <= b[0]; ++x) fn(x + n_[0] * (y + (dim_ == 3 ? n_[1] * z : 0)));
  }
  const Domain& D_;
  int dim_;
  Vec lo_, hi_;
  double cell_ = 1.0;
  std::vector<long> n_;
  std::vector<long> start_;
  std::vector<int> items_;
};

// Barycentric coordinates of p in element e (dim + 1 values summing to 1).
Vec barycentric(const Domain& D, int e, const Vec& p) {
  const int dim = D.dim();
  Eigen::MatrixXd A(dim, dim);
  const Vec v0 = D.V.row(D.T(e, 0)).transpose();
  for (int k = 1; k <= dim; ++k) A.col(k - 1) = D.V.row(D.T(e, k)).transpose() - v0;
  const Vec x = A.partialPivLu().solve(p - v0);
  Vec w(dim + 1);
  w(0) = 1.0 - x.sum();
  w.tail(dim) = x;
  return w;
}

// Closest point to p on element e.
Vec closest_on_element(const Domain& D, int e, const Vec& p) {
  auto v = [&](int k) -> Vec { return D.V.row(D.T(e, k)).transpose(); };
  if (D.dim() == 2) {
    if (barycentric(D, e, p).minCoeff() >= 0.0) return p;
    Vec best = closest_on_segment(p, v(0), v(1));
    for (const auto& [i, j] : {std::pair{1, 2}, std::pair{2, 0}}) {
      const Vec c = closest_on_segment(p, v(i), v(j));
      if ((c - p).squaredNorm() < (best - p).squaredNorm()) best = c;
    }
    return best;
  }
  if (barycentric(D, e, p).minCoeff() >= 0.0) return p;
  static constexpr int kFaces[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};
  Vec best = closest_on_triangle(p, v(1), v(2), v(3));
  for (int f = 1; f < 4; ++f) {
    const Vec c = closest_on_triangle(p, v(kFaces[f][0]), v(kFaces[f][1]), v(kFaces[f][2]));
    if ((c - p).squaredNorm() < (best - p).squaredNorm()) best = c;
  }
  return best;
}

}  // namespace

Embedding embed_points(const Domain& D, const Eigen::MatrixXd& P, double snap_tol) {
  const int dim = D.dim();
  if (dim != 2 && dim != 3)
    throw InvalidInput("embed_points: the domain must be 2D or 3D, has " + std::to_string(dim) +
                       " columns");
  if (D.T.rows() == 0 || D.T.cols() != dim + 1)
    throw InvalidInput("embed_points: the domain has no elements with " + std::to_string(dim + 1) +
                       " corners");
  if (P.rows() > 0 && P.cols() != dim)
    throw InvalidInput("embed_points: points have " + std::to_string(P.cols()) +
                       " columns, the domain " + std::to_string(dim));
  if (!(snap_tol >= 0.0)) throw InvalidInput("embed_points: snap_tol must be non-negative");
  const ElementGrid grid(D);
  const double diag = (D.V.colwise().maxCoeff() - D.V.colwise().minCoeff()).norm();
  const double snap = snap_tol * diag;
  // Inside tolerance on barycentric coordinates: rounding, not geometry.
  constexpr double kInside = -1e-12;
  Embedding E;
  E.element.resize(P.rows());
  E.bary.resize(P.rows(), dim + 1);
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    const Vec p = P.row(i).transpose();
    if (!p.allFinite())
      throw InvalidInput("embed_points: point " + std::to_string(i) + " is not finite");
    int found = -1;
    Vec best_w;
    double best_min = -INFINITY;
    grid.for_elements(p, p, [&](int e) {
      if (found >= 0) return;
      const Vec w = barycentric(D, e, p);
      const double m = w.minCoeff();
      if (m >= kInside) {
        found = e;
        best_w = w;
      } else if (m > best_min) {
        best_min = m;
      }
    });
    if (found < 0) {
      // Snap: the nearest element within the snap distance.
      double best_d2 = INFINITY;
      Vec best_c;
      const Vec r = Vec::Constant(dim, snap);
      grid.for_elements(p - r, p + r, [&](int e) {
        const Vec c = closest_on_element(D, e, p);
        const double d2 = (c - p).squaredNorm();
        if (d2 < best_d2) {
          best_d2 = d2;
          best_c = c;
          found = e;
        }
      });
      if (found < 0 || std::sqrt(best_d2) > snap) {
        std::ostringstream s;
        s << "embed_points: point " << i << " (" << P.row(i) << ") lies outside the domain";
        if (found >= 0) s << " by " << std::sqrt(best_d2);
        s << ", farther than the snap tolerance " << snap << " (" << snap_tol
          << " of the domain's diagonal)";
        throw InvalidInput(s.str());
      }
      best_w = barycentric(D, found, best_c).cwiseMax(0.0);
      best_w /= best_w.sum();
    }
    // Rounding can leave a coordinate at -1e-13: clamp so interpolated values stay in the
    // range of the corners' values.
    best_w = best_w.cwiseMax(0.0);
    best_w /= best_w.sum();
    E.element(i) = found;
    E.bary.row(i) = best_w.transpose();
  }
  return E;
}

Eigen::MatrixXd interpolate(const Domain& D, const Embedding& E, const Eigen::MatrixXd& W) {
  if (W.rows() != D.V.rows())
    throw InvalidInput("interpolate: W has " + std::to_string(W.rows()) + " rows, the domain " +
                       std::to_string(D.V.rows()) + " vertices");
  if (E.bary.rows() != E.element.size() || E.bary.cols() != D.T.cols())
    throw InvalidInput("interpolate: the embedding does not match the domain");
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(E.element.size(), W.cols());
  for (Eigen::Index i = 0; i < E.element.size(); ++i) {
    const int e = E.element(i);
    if (e < 0 || e >= D.T.rows())
      throw InvalidInput("interpolate: point " + std::to_string(i) + " has element " +
                         std::to_string(e) + " out of range");
    for (Eigen::Index k = 0; k < D.T.cols(); ++k) out.row(i) += E.bary(i, k) * W.row(D.T(e, k));
  }
  return out;
}

}  // namespace bbw
