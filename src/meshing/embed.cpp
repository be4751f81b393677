// Point location in a simplicial domain: a uniform grid over the elements' bounding boxes,
// exact barycentric coordinates, and snapping to the nearest element for points a hair
// outside.
#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <sstream>
#include <tuple>

#include "bbw/error.hpp"
#include "bbw/meshing.hpp"
#include "meshing/closest_point.hpp"
#include "meshing/parallel_for.hpp"

namespace bbw {

namespace {

using Vec = Eigen::VectorXd;

using detail::closest_on_segment;
using detail::closest_on_triangle;

class ElementGrid {
 public:
  ElementGrid(const Domain& D) : D_(D), dim_(D.dim()) {
    lo_ = D.V.colwise().minCoeff().transpose();
    hi_ = D.V.colwise().maxCoeff().transpose();
    const Vec ext = (hi_ - lo_).cwiseMax(1e-300);
    // Cells the size of a typical element (the mean longest box side), so a cell lists a
    // few elements even where the domain fills little of its box; at most 2^24 cells.
    double mean = 0.0;
    for (Eigen::Index e = 0; e < D.T.rows(); ++e) {
      Vec elo = D.V.row(D.T(e, 0)).transpose(), ehi = elo;
      for (int k = 1; k <= dim_; ++k) {
        elo = elo.cwiseMin(D.V.row(D.T(e, k)).transpose());
        ehi = ehi.cwiseMax(D.V.row(D.T(e, k)).transpose());
      }
      mean += (ehi - elo).maxCoeff();
    }
    cell_ = mean / std::max<double>(1.0, static_cast<double>(D.T.rows()));
    double vol = 1.0;
    for (int c = 0; c < dim_; ++c) vol *= ext(c);
    cell_ = std::max({cell_, std::pow(vol / 16777216.0, 1.0 / dim_), ext.maxCoeff() / 4096.0});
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
template <int Dim>
Eigen::Matrix<double, Dim + 1, 1> barycentric(const Domain& D, int e,
                                              const Eigen::Matrix<double, Dim, 1>& p) {
  Eigen::Matrix<double, Dim, Dim> A;
  const Eigen::Matrix<double, Dim, 1> v0 = D.V.row(D.T(e, 0)).transpose();
  for (int k = 1; k <= Dim; ++k) A.col(k - 1) = D.V.row(D.T(e, k)).transpose() - v0;
  const Eigen::Matrix<double, Dim, 1> x = A.inverse() * (p - v0);  // closed form
  Eigen::Matrix<double, Dim + 1, 1> w;
  w(0) = 1.0 - x.sum();
  w.template tail<Dim>() = x;
  return w;
}

// Boundary facets of the domain (triangles in 3D, edges in 2D) with the element owning
// each, in a uniform grid over their boxes: the nearest point of the domain to a point
// outside it lies on one of them.
template <int Dim>
class BoundaryGrid {
 public:
  using P = Eigen::Matrix<double, Dim, 1>;
  explicit BoundaryGrid(const Domain& D) : D_(D) {
    // Facets used by one element: sort the sorted corner tuples.
    struct Facet {
      std::array<int, Dim> v;
      int element, opposite;
    };
    std::vector<Facet> all;
    all.reserve(static_cast<size_t>(D.T.rows() * (Dim + 1)));
    for (Eigen::Index e = 0; e < D.T.rows(); ++e)
      for (int skip = 0; skip <= Dim; ++skip) {
        Facet f{};
        int n = 0;
        for (int k = 0; k <= Dim; ++k)
          if (k != skip) f.v[static_cast<size_t>(n++)] = D.T(e, k);
        std::sort(f.v.begin(), f.v.end());
        f.element = static_cast<int>(e);
        f.opposite = skip;
        all.push_back(f);
      }
    std::sort(all.begin(), all.end(), [](const Facet& a, const Facet& b) { return a.v < b.v; });
    for (size_t i = 0; i < all.size();) {
      size_t j = i + 1;
      while (j < all.size() && all[j].v == all[i].v) ++j;
      if (j == i + 1) {
        facets_.push_back(all[i].v);
        owner_.push_back(all[i].element);
      }
      i = j;
    }
    lo_ = P::Constant(INFINITY);
    hi_ = P::Constant(-INFINITY);
    double size = 0.0;
    for (const auto& f : facets_) {
      for (int v : f) {
        lo_ = lo_.cwiseMin(D.V.row(v).transpose());
        hi_ = hi_.cwiseMax(D.V.row(v).transpose());
      }
      size += (D.V.row(f[0]) - D.V.row(f[1])).norm();
    }
    if (facets_.empty()) return;
    // Cells about one facet across.
    cell_ = std::max(size / static_cast<double>(facets_.size()), (hi_ - lo_).maxCoeff() / 512.0);
    // A ball around each facet: facets it cannot beat are skipped without the exact test.
    for (const auto& f : facets_) {
      P c = P::Zero();
      for (int v : f) c += D.V.row(v).transpose();
      c /= Dim;
      double rad = 0.0;
      for (int v : f) rad = std::max(rad, (D.V.row(v).transpose() - c).norm());
      centre_.push_back(c);
      radius_.push_back(rad);
    }
    cell_ = std::max(cell_, 1e-300);
    long cells = 1;
    for (int c = 0; c < Dim; ++c) {
      n_[c] = std::max(1L, static_cast<long>(std::ceil((hi_(c) - lo_(c)) / cell_)) + 1);
      cells *= n_[c];
    }
    start_.assign(static_cast<size_t>(cells + 1), 0);
    for (int pass = 0; pass < 2; ++pass) {
      std::vector<long> fill;
      if (pass == 1) {
        for (size_t i = 1; i < start_.size(); ++i) start_[i] += start_[i - 1];
        items_.resize(static_cast<size_t>(start_.back()));
        fill.assign(start_.begin(), start_.end() - 1);
      }
      for (size_t f = 0; f < facets_.size(); ++f) {
        P flo = P::Constant(INFINITY), fhi = -flo;
        for (int v : facets_[f]) {
          flo = flo.cwiseMin(D.V.row(v).transpose());
          fhi = fhi.cwiseMax(D.V.row(v).transpose());
        }
        for_cells(flo, fhi, [&](long cell) {
          if (pass == 0)
            ++start_[static_cast<size_t>(cell + 1)];
          else
            items_[static_cast<size_t>(fill[static_cast<size_t>(cell)]++)] = static_cast<int>(f);
        });
      }
    }
  }

  // The nearest point of the boundary to p within max_dist: (owning element, point,
  // distance), element -1 when there is none that close. Search boxes double from one
  // cell: a facet within r of p meets the box [p - r, p + r], so the first box whose
  // half-width covers the best distance found has seen the nearest facet.
  std::tuple<int, P, double> nearest(const P& p, double max_dist) const {
    if (facets_.empty()) return {-1, p, INFINITY};
    int best = -1;
    double best_d2 = INFINITY;
    P best_c = p;
    const double outside = (lo_ - p).cwiseMax(p - hi_).cwiseMax(0.0).norm();
    for (double r = outside + 0.5 * cell_;; r *= 2.0) {
      const double rr = std::min(r, max_dist);
      for_cells(p.array() - rr, p.array() + rr, [&](long cell) {
        for (long i = start_[static_cast<size_t>(cell)]; i < start_[static_cast<size_t>(cell + 1)];
             ++i) {
          const int f = items_[static_cast<size_t>(i)];
          const double lower =
              (centre_[static_cast<size_t>(f)] - p).norm() - radius_[static_cast<size_t>(f)];
          if (lower > 0.0 && lower * lower >= best_d2) continue;
          const P c = closest(f, p);
          const double d2 = (c - p).squaredNorm();
          if (d2 < best_d2) {
            best_d2 = d2;
            best_c = c;
            best = f;
          }
        }
      });
      if (best >= 0 && std::sqrt(best_d2) <= rr) break;
      if (rr >= max_dist) break;
      if (r > 4.0 * ((hi_ - lo_).norm() + outside + cell_)) break;  // saw every facet
    }
    if (best < 0 || std::sqrt(best_d2) > max_dist) return {-1, p, INFINITY};
    return {owner_[static_cast<size_t>(best)], best_c, std::sqrt(best_d2)};
  }

 private:
  P closest(int f, const P& p) const {
    const auto& v = facets_[static_cast<size_t>(f)];
    auto at = [&](int k) -> P { return D_.V.row(v[static_cast<size_t>(k)]).transpose(); };
    if constexpr (Dim == 2)
      return closest_on_segment<P>(p, at(0), at(1));
    else
      return closest_on_triangle<P>(p, at(0), at(1), at(2));
  }
  template <class Fn>
  void for_cells(const P& lo, const P& hi, Fn fn) const {
    long a[3] = {0, 0, 0}, b[3] = {0, 0, 0};
    for (int c = 0; c < Dim; ++c) {
      if (hi(c) < lo_(c) - cell_ || lo(c) > hi_(c) + cell_) return;
      a[c] = std::clamp(static_cast<long>(std::floor((lo(c) - lo_(c)) / cell_)), 0L, n_[c] - 1);
      b[c] = std::clamp(static_cast<long>(std::floor((hi(c) - lo_(c)) / cell_)), 0L, n_[c] - 1);
    }
    for (long z = a[2]; z <= b[2]; ++z)
      for (long y = a[1]; y <= b[1]; ++y)
        for (long x = a[0]; x <= b[0]; ++x) fn(x + n_[0] * (y + (Dim == 3 ? n_[1] * z : 0)));
  }
  const Domain& D_;
  std::vector<std::array<int, Dim>> facets_;
  std::vector<int> owner_;
  std::vector<P, Eigen::aligned_allocator<P>> centre_;
  std::vector<double> radius_;
  P lo_, hi_;
  double cell_ = 1.0;
  long n_[3] = {1, 1, 1};
  std::vector<long> start_;
  std::vector<int> items_;
};

// Per point: a chunk of 256, a thread per 1,024.
template <class Fn>
void parallel_for(Eigen::Index n, Fn fn) {
  detail::parallel_for_items(n, fn, 1024, 256);
}

template <int Dim>
Embedding embed(const Domain& D, const Eigen::MatrixXd& Pts, double snap_tol) {
  using P = Eigen::Matrix<double, Dim, 1>;
  using B = Eigen::Matrix<double, Dim + 1, 1>;
  const ElementGrid grid(D);
  const double diag = (D.V.colwise().maxCoeff() - D.V.colwise().minCoeff()).norm();
  const double snap = std::isinf(snap_tol) ? INFINITY : snap_tol * diag;
  // Inside tolerance on barycentric coordinates: rounding, not geometry.
  constexpr double kInside = -1e-12;
  Embedding E;
  E.element = Eigen::VectorXi::Constant(Pts.rows(), -1);
  E.bary.resize(Pts.rows(), Dim + 1);
  E.distance = Eigen::VectorXd::Zero(Pts.rows());
  for (Eigen::Index i = 0; i < Pts.rows(); ++i)
    if (!Pts.row(i).allFinite())
      throw InvalidInput("embed_points: point " + std::to_string(i) + " is not finite");
  // Rounding can leave a coordinate at -1e-13: clamp so interpolated values stay in the
  // range of the corners' values.
  auto store = [&](Eigen::Index i, int e, B w) {
    w = w.cwiseMax(0.0);
    w /= w.sum();
    E.element(i) = e;
    E.bary.row(i) = w.transpose();
  };
  parallel_for(Pts.rows(), [&](Eigen::Index i) {
    const P p = Pts.row(i).transpose();
    const Vec pv = p;
    bool found = false;
    int best = -1;
    double best_min = -INFINITY;
    B best_w;
    grid.for_elements(pv, pv, [&](int e) {
      if (found) return;
      const B w = barycentric<Dim>(D, e, p);
      const double m = w.minCoeff();
      if (m >= kInside) {
        found = true;
        store(i, e, w);
      } else if (m > best_min) {
        best_min = m;
        best = e;
        best_w = w;
      }
    });
    // On a face shared by badly shaped elements rounding can exceed kInside in each: the
    // element that comes closest holds the point.
    if (!found && best >= 0 && best_min >= -1e-9) store(i, best, best_w);
  });
  std::vector<Eigen::Index> outside;
  for (Eigen::Index i = 0; i < Pts.rows(); ++i)
    if (E.element(i) < 0) outside.push_back(i);
  if (outside.empty()) return E;
  // Snap: the nearest point of the domain's boundary within the snap distance.
  const BoundaryGrid<Dim> boundary(D);
  Eigen::VectorXi far = Eigen::VectorXi::Zero(static_cast<Eigen::Index>(outside.size()));
  parallel_for(static_cast<Eigen::Index>(outside.size()), [&](Eigen::Index k) {
    const Eigen::Index i = outside[static_cast<size_t>(k)];
    const auto [e, c, d] = boundary.nearest(Pts.row(i).transpose(), snap);
    if (e < 0) {
      far(k) = 1;
      return;
    }
    store(i, e, barycentric<Dim>(D, e, c));
    E.distance(i) = d;
  });
  for (Eigen::Index k = 0; k < far.size(); ++k)
    if (far(k)) {
      const Eigen::Index i = outside[static_cast<size_t>(k)];
      std::ostringstream s;
      s << "embed_points: point " << i << " (" << Pts.row(i)
        << ") lies outside the domain, farther than the snap tolerance " << snap << " (" << snap_tol
        << " of the domain's diagonal)";
      throw InvalidInput(s.str());
    }
  return E;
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
  return dim == 2 ? embed<2>(D, P, snap_tol) : embed<3>(D, P, snap_tol);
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
