// Boundary conditions of the BBW QP: which domain vertices each handle fixes, and to what.
//
// Every handle element (point, bone, cage edge, cage triangle) claims the domain vertices
// within tolerance of it, each claim a small row of weight values summing to 1. A vertex
// with several distinct claims gets their average, so rows still sum to 1 (a joint shared
// by two bones: 1/2 each); identical claims (a cage corner seen by the point handle and by
// its cage edges) count once.
#include "bbw/boundary_conditions.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "bbw/error.hpp"

namespace bbw {
namespace {

// A position in 2D or 3D, kept on the stack (the queries run per vertex).
using Point = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, 3, 1>;

// A value within this of 1 (or 0) counts as 1 (or 0) in the final checks.
constexpr double kValueTol = 1e-12;
// Claims on one vertex closer than this (max difference of values) are the same claim;
// they differ only by rounding, e.g. one cage edge listed in both directions.
constexpr double kSameClaimTol = 1e-9;

// Uniform grid over the domain vertices: cell size about the mean vertex spacing, but never
// below the matching tolerance, so a point query visits at most 3^dim cells.
class VertexGrid {
 public:
  VertexGrid(const Eigen::MatrixXd& V, const std::vector<int>& vertices, double min_cell)
      : dim_(static_cast<int>(V.cols())) {
    const Eigen::RowVectorXd lo = V.colwise().minCoeff();
    const Eigen::RowVectorXd hi = V.colwise().maxCoeff();
    const double n = std::max<double>(1.0, static_cast<double>(vertices.size()));
    h_ = std::max((hi - lo).norm() / std::pow(n, 1.0 / dim_), min_cell);
    if (!(h_ > 0.0)) h_ = 1.0;  // every vertex at one position
    size_t cells = 1;
    for (int k = 0; k < dim_; ++k) {
      origin_[k] = lo(k);
      count_[k] = static_cast<int>(std::floor((hi(k) - lo(k)) / h_)) + 1;
      cells *= static_cast<size_t>(count_[k]);
    }
    // Counting sort of the vertices by cell.
    start_.assign(cells + 1, 0);
    std::vector<size_t> cell_of(vertices.size());
    for (size_t i = 0; i < vertices.size(); ++i) {
      std::array<int, 3> c{0, 0, 0};
      for (int k = 0; k < dim_; ++k) c[k] = coord(k, V(vertices[i], k));
      cell_of[i] = linear(c);
      ++start_[cell_of[i] + 1];
    }
    for (size_t c = 0; c < cells; ++c) start_[c + 1] += start_[c];
    vertex_.resize(vertices.size());
    std::vector<size_t> fill(start_.begin(), start_.end() - 1);
    for (size_t i = 0; i < vertices.size(); ++i) vertex_[fill[cell_of[i]]++] = vertices[i];
  }

  int dim() const { return dim_; }
  double cell_size() const { return h_; }
  int count(int axis) const { return count_[axis]; }
  double origin(int axis) const { return origin_[axis]; }

  // Cell coordinate along `axis` of position x, clamped to the grid.
  int coord(int axis, double x) const {
    const double c = std::floor((x - origin_[axis]) / h_);
    if (!(c >= 0.0)) return 0;
    return c >= count_[axis] ? count_[axis] - 1 : static_cast<int>(c);
  }

  // Calls fn(vertex) for every vertex in the cells lo..hi (inclusive cell coordinates).
  // When keep_cell is given, cells whose centre it rejects are skipped.
  template <class Fn, class Keep>
  void for_each(const std::array<int, 3>& lo, const std::array<int, 3>& hi, Fn fn,
                Keep keep_cell) const {
    std::array<int, 3> c{0, 0, 0};
    const int zlo = dim_ == 3 ? lo[2] : 0, zhi = dim_ == 3 ? hi[2] : 0;
    for (c[2] = zlo; c[2] <= zhi; ++c[2]) {
      for (c[1] = lo[1]; c[1] <= hi[1]; ++c[1]) {
        for (c[0] = lo[0]; c[0] <= hi[0]; ++c[0]) {
          if (!keep_cell(c)) continue;
          const size_t l = linear(c);
          for (size_t i = start_[l]; i < start_[l + 1]; ++i) fn(vertex_[i]);
        }
      }
    }
  }
  template <class Fn>
  void for_each(const std::array<int, 3>& lo, const std::array<int, 3>& hi, Fn fn) const {
    for_each(lo, hi, fn, [](const std::array<int, 3>&) { return true; });
  }

  // Cells covering the axis-aligned box [lo - pad, hi + pad].
  void cell_range(const Point& lo, const Point& hi, double pad, std::array<int, 3>& clo,
                  std::array<int, 3>& chi) const {
    clo = {0, 0, 0};
    chi = {0, 0, 0};
    for (int k = 0; k < dim_; ++k) {
      clo[k] = coord(k, lo(k) - pad);
      chi[k] = coord(k, hi(k) + pad);
    }
  }

  Point cell_centre(const std::array<int, 3>& c) const {
    Point x(dim_);
    for (int k = 0; k < dim_; ++k) x(k) = origin_[k] + (c[k] + 0.5) * h_;
    return x;
  }

 private:
  size_t linear(const std::array<int, 3>& c) const {
    size_t l = 0;
    for (int k = dim_ - 1; k >= 0; --k) l = l * static_cast<size_t>(count_[k]) + c[k];
    return l;
  }

  int dim_;
  double h_ = 1.0;
  std::array<double, 3> origin_{0, 0, 0};
  std::array<int, 3> count_{1, 1, 1};
  std::vector<size_t> start_;
  std::vector<int> vertex_;
};

// Parameter in [0,1] of the point of segment [a, b] closest to x (0 for a zero-length one).
double segment_parameter(const Point& x, const Point& a, const Point& b) {
  const Point d = b - a;
  const double dd = d.squaredNorm();
  if (dd == 0.0) return 0.0;
  return std::clamp((x - a).dot(d) / dd, 0.0, 1.0);
}

// Barycentric coordinates of the point of triangle (a, b, c) closest to x (Ericson,
// Real-Time Collision Detection 5.1.5); works in any dimension.
Eigen::Vector3d closest_on_triangle(const Point& x, const Point& a, const Point& b,
                                    const Point& c) {
  const Point ab = b - a, ac = c - a, ap = x - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return {1, 0, 0};
  const Point bp = x - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return {0, 1, 0};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return {1 - v, v, 0};
  }
  const Point cp = x - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return {0, 0, 1};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return {1 - w, 0, w};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {0, 1 - w, w};
  }
  const double denom = 1.0 / (va + vb + vc);
  const double v = vb * denom, w = vc * denom;
  return {1 - v - w, v, w};
}

// One handle element's values at one vertex: up to three (weight, value) pairs.
struct Claim {
  int vertex = -1;
  int size = 0;
  std::array<int, 3> weight{-1, -1, -1};
  std::array<double, 3> value{0, 0, 0};

  void add(int w, double v) {
    for (int k = 0; k < size; ++k) {
      if (weight[k] == w) {
        value[k] += v;
        return;
      }
    }
    weight[size] = w;
    value[size] = v;
    ++size;
  }
  double at(int w) const {
    for (int k = 0; k < size; ++k) {
      if (weight[k] == w) return value[k];
    }
    return 0.0;
  }
};

bool same_claim(const Claim& x, const Claim& y) {
  for (int k = 0; k < x.size; ++k) {
    if (std::abs(x.value[k] - y.at(x.weight[k])) > kSameClaimTol) return false;
  }
  for (int k = 0; k < y.size; ++k) {
    if (std::abs(y.value[k] - x.at(y.weight[k])) > kSameClaimTol) return false;
  }
  return true;
}

std::string format_point(const Point& p) {
  std::ostringstream s;
  s.precision(9);
  s << "(";
  for (Eigen::Index k = 0; k < p.size(); ++k) s << (k ? ", " : "") << p(k);
  s << ")";
  return s.str();
}

std::string format_number(double x) {
  std::ostringstream s;
  s.precision(3);
  s << x;
  return s.str();
}

class Matcher {
 public:
  Matcher(const Eigen::MatrixXd& V, const std::vector<int>& vertices, double tol)
      : V_(V),
        vertices_(vertices),
        tol_(tol),
        tol2_(tol * tol),
        grid_(V, vertices, tol),
        pad_(tol + 1e-9 * grid_.cell_size()) {}

  // Nearest domain vertex within tolerance of p, or -1.
  int nearest(const Point& p) const {
    std::array<int, 3> lo, hi;
    grid_.cell_range(p, p, pad_, lo, hi);
    int best = -1;
    double best_d2 = std::numeric_limits<double>::infinity();
    grid_.for_each(lo, hi, [&](int v) {
      const double d2 = (V_.row(v).transpose() - p).squaredNorm();
      if (d2 <= tol2_ && (d2 < best_d2 || (d2 == best_d2 && v < best))) {
        best = v;
        best_d2 = d2;
      }
    });
    return best;
  }

  // Calls fn(u) for every other domain vertex u at exactly the position of vertex v.
  template <class Fn>
  void at_position(int v, Fn fn) const {
    const Point p = V_.row(v).transpose();
    std::array<int, 3> lo, hi;
    grid_.cell_range(p, p, 0.0, lo, hi);
    grid_.for_each(lo, hi, [&](int u) {
      if (u != v && V_.row(u) == V_.row(v)) fn(u);
    });
  }

  // Brute force, for error messages only: the nearest domain vertex and its distance.
  std::pair<int, double> nearest_anywhere(const Point& p) const {
    int best = -1;
    double best_d2 = std::numeric_limits<double>::infinity();
    for (int v : vertices_) {
      const double d2 = (V_.row(v).transpose() - p).squaredNorm();
      if (d2 < best_d2) {
        best = v;
        best_d2 = d2;
      }
    }
    return {best, std::sqrt(best_d2)};
  }

  // Calls fn(vertex, t) for every domain vertex within tolerance of segment [a, b], t the
  // parameter of its closest point. Walks the grid's slabs along the segment's dominant
  // axis, so only cells near the segment are visited.
  template <class Fn>
  void along_segment(const Point& a, const Point& b, Fn fn) const {
    const Point d = b - a;
    int axis = 0;
    d.cwiseAbs().maxCoeff(&axis);
    if (d(axis) == 0.0) {
      const int v = nearest(a);
      if (v >= 0) fn(v, 0.0);
      return;
    }
    const double h = grid_.cell_size();
    const int c0 = grid_.coord(axis, std::min(a(axis), b(axis)) - pad_);
    const int c1 = grid_.coord(axis, std::max(a(axis), b(axis)) + pad_);
    for (int c = c0; c <= c1; ++c) {
      // Vertices in slab c have their axis coordinate in [slab_lo, slab_hi]; their closest
      // point on the segment is within tol of that.
      const double slab_lo = grid_.origin(axis) + c * h - pad_;
      const double slab_hi = grid_.origin(axis) + (c + 1) * h + pad_;
      double t0 = (slab_lo - a(axis)) / d(axis), t1 = (slab_hi - a(axis)) / d(axis);
      if (t0 > t1) std::swap(t0, t1);
      t0 = std::max(t0, 0.0);
      t1 = std::min(t1, 1.0);
      if (t0 > t1) continue;
      const Point x0 = a + t0 * d, x1 = a + t1 * d;
      std::array<int, 3> lo, hi;
      grid_.cell_range(x0.cwiseMin(x1), x0.cwiseMax(x1), pad_, lo, hi);
      lo[axis] = hi[axis] = c;
      grid_.for_each(lo, hi, [&](int v) {
        const Point x = V_.row(v).transpose();
        const double t = segment_parameter(x, a, b);
        if ((x - (a + t * d)).squaredNorm() <= tol2_) fn(v, t);
      });
    }
  }

  // Calls fn(vertex) for every domain vertex within tolerance of triangle (a, b, c).
  template <class Fn>
  void on_triangle(const Point& a, const Point& b, const Point& c, Fn fn) const {
    std::array<int, 3> lo, hi;
    grid_.cell_range(a.cwiseMin(b).cwiseMin(c), a.cwiseMax(b).cwiseMax(c), pad_, lo, hi);
    // A cell can hold a vertex within tol only if its centre is within tol plus half its
    // diagonal of the triangle.
    const double reach = pad_ + 0.5 * grid_.cell_size() * std::sqrt(double(grid_.dim()));
    auto keep = [&](const std::array<int, 3>& cell) {
      const Point x = grid_.cell_centre(cell);
      const Eigen::Vector3d w = closest_on_triangle(x, a, b, c);
      return (x - (w(0) * a + w(1) * b + w(2) * c)).squaredNorm() <= reach * reach;
    };
    grid_.for_each(
        lo, hi,
        [&](int v) {
          const Point x = V_.row(v).transpose();
          const Eigen::Vector3d w = closest_on_triangle(x, a, b, c);
          if ((x - (w(0) * a + w(1) * b + w(2) * c)).squaredNorm() <= tol2_) fn(v);
        },
        keep);
  }

  double tol() const { return tol_; }
  double tol2() const { return tol2_; }

 private:
  const Eigen::MatrixXd& V_;
  const std::vector<int>& vertices_;
  double tol_;
  double tol2_;
  VertexGrid grid_;
  // Cell ranges are padded slightly beyond tol so rounding in cell coordinates never
  // drops a vertex that is within tol.
  double pad_;
};

void check_index(int index, Eigen::Index count, const std::string& what) {
  if (index < 0 || index >= count) {
    throw InvalidInput(what + " refers to handle vertex " + std::to_string(index) +
                       ", outside 0.." + std::to_string(count - 1));
  }
}

// Every connected component of the domain (vertices joined by elements) must hold a
// constrained vertex, or Q is singular on it and its weights are undefined. Checked here,
// before any solve, naming the component by a vertex, its size and its bounding box.
//   used  #V flags of the vertices some element uses;  b  constrained vertices (sorted)
void check_components(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T,
                      const std::vector<char>& used, const std::vector<int>& b) {
  const int nv = static_cast<int>(V.rows());
  std::vector<int> parent(static_cast<size_t>(nv));
  for (int v = 0; v < nv; ++v) parent[static_cast<size_t>(v)] = v;
  auto find = [&](int a) {
    while (parent[static_cast<size_t>(a)] != a) {
      parent[static_cast<size_t>(a)] = parent[static_cast<size_t>(parent[static_cast<size_t>(a)])];
      a = parent[static_cast<size_t>(a)];
    }
    return a;
  };
  for (Eigen::Index t = 0; t < T.rows(); ++t) {
    for (Eigen::Index c = 1; c < T.cols(); ++c) {
      const int x = find(T(t, 0)), y = find(T(t, c));
      if (x != y) parent[static_cast<size_t>(std::max(x, y))] = std::min(x, y);
    }
  }
  std::vector<char> touched(static_cast<size_t>(nv), 0);
  for (int v : b) touched[static_cast<size_t>(find(v))] = 1;
  // Components numbered by their smallest vertex, in vertex order.
  int components = 0, first_bad = -1, bad_number = 0, bad_count = 0;
  for (int v = 0; v < nv; ++v) {
    if (!used[static_cast<size_t>(v)] || find(v) != v) continue;
    ++components;
    if (!touched[static_cast<size_t>(v)]) {
      ++bad_count;
      if (first_bad < 0) {
        first_bad = v;
        bad_number = components;
      }
    }
  }
  if (first_bad < 0) return;
  int size = 0;
  Eigen::RowVectorXd lo = V.row(first_bad), hi = V.row(first_bad);
  for (int v = 0; v < nv; ++v) {
    if (!used[static_cast<size_t>(v)] || find(v) != first_bad) continue;
    ++size;
    lo = lo.cwiseMin(V.row(v));
    hi = hi.cwiseMax(V.row(v));
  }
  throw InvalidInput("connected component " + std::to_string(bad_number) + " of " +
                     std::to_string(components) + " of the domain (" + std::to_string(size) +
                     " vertices from vertex " + std::to_string(first_bad) + ", bounding box " +
                     format_point(lo.transpose()) + " to " + format_point(hi.transpose()) +
                     ") touches no handle" +
                     (bad_count > 1 ? " (nor do " + std::to_string(bad_count - 1) + " more)" : "") +
                     ": its weights would be undefined; put a handle on it or remove it");
}

}  // namespace

BoundaryConditions boundary_conditions(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T,
                                       const Handles& H, double rel_tol) {
  const int dim = static_cast<int>(V.cols());
  const int num_points = static_cast<int>(H.P.size());
  const int num_weights = H.num_weights();
  if (dim != 2 && dim != 3) {
    throw InvalidInput("boundary_conditions: V must have 2 or 3 columns, has " +
                       std::to_string(dim));
  }
  if (H.dim() != dim) {
    throw InvalidInput("boundary_conditions: handles are " + std::to_string(H.dim()) +
                       "D but the domain is " + std::to_string(dim) + "D");
  }
  if (!(rel_tol >= 0.0) || !std::isfinite(rel_tol)) {
    throw InvalidInput("boundary_conditions: rel_tol must be finite and non-negative, is " +
                       format_number(rel_tol));
  }
  if (num_weights == 0) throw InvalidInput("boundary_conditions: there are no handles");
  if (T.rows() == 0 || T.cols() != dim + 1) {
    throw InvalidInput("boundary_conditions: T must be a non-empty #T by " +
                       std::to_string(dim + 1) + " element list");
  }
  if (!V.allFinite()) throw InvalidInput("boundary_conditions: V has NaN or infinite values");
  if (!H.C.allFinite()) {
    throw InvalidInput("boundary_conditions: handle positions have NaN or infinite values");
  }
  if ((H.BE.size() > 0 && H.BE.cols() != 2) || (H.CE.size() > 0 && H.CE.cols() != 2) ||
      (H.CF.size() > 0 && H.CF.cols() != 3)) {
    throw InvalidInput("boundary_conditions: BE and CE must have 2 columns, CF 3");
  }

  // Only vertices used by an element can carry a constraint.
  std::vector<char> used(static_cast<size_t>(V.rows()), 0);
  for (Eigen::Index i = 0; i < T.size(); ++i) {
    const int v = T.data()[i];
    if (v < 0 || v >= V.rows()) {
      throw InvalidInput("boundary_conditions: T references vertex " + std::to_string(v) +
                         ", outside 0.." + std::to_string(V.rows() - 1));
    }
    used[static_cast<size_t>(v)] = 1;
  }
  std::vector<int> vertices;
  for (size_t v = 0; v < used.size(); ++v) {
    if (used[v]) vertices.push_back(static_cast<int>(v));
  }

  const double diag = (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();
  const Matcher match(V, vertices, rel_tol * diag);
  const double tol = match.tol();
  const std::string tol_text = "tolerance " + format_number(tol);
  auto pos = [&](int c) -> Point { return H.C.row(c).transpose(); };

  // Weight index of each handle vertex that is a point handle (-1 otherwise).
  std::vector<int> point_weight(static_cast<size_t>(H.C.rows()), -1);
  for (int j = 0; j < num_points; ++j) {
    check_index(H.P(j), H.C.rows(), H.describe(j));
    point_weight[static_cast<size_t>(H.P(j))] = j;
  }
  auto cage_weight = [&](int c, const std::string& what) {
    check_index(c, H.C.rows(), what);
    const int j = point_weight[static_cast<size_t>(c)];
    if (j < 0) {
      throw InvalidInput(what + ": its corner " + std::to_string(c) + " is not a point handle");
    }
    return j;
  };

  std::vector<Claim> claims;
  auto claim = [&](int vertex) -> Claim& {
    claims.emplace_back();
    claims.back().vertex = vertex;
    return claims.back();
  };

  for (int j = 0; j < num_points; ++j) {
    const Point p = pos(H.P(j));
    const int v = match.nearest(p);
    if (v < 0) {
      const auto [nearest, dist] = match.nearest_anywhere(p);
      throw InvalidInput(H.describe(j) + " at " + format_point(p) +
                         " is not on the domain: the nearest vertex, " + std::to_string(nearest) +
                         ", is " + format_number(dist) + " away (" + tol_text + ")");
    }
    claim(v).add(j, 1.0);
    // Duplicate vertices at the same position (a seam) take the same value, so the weights
    // agree on both sides of it.
    match.at_position(v, [&](int u) { claim(u).add(j, 1.0); });
  }

  for (Eigen::Index i = 0; i < H.BE.rows(); ++i) {
    const int j = num_points + static_cast<int>(i);
    const std::string name = H.describe(j);
    check_index(H.BE(i, 0), H.C.rows(), name);
    check_index(H.BE(i, 1), H.C.rows(), name);
    const Point a = pos(H.BE(i, 0)), b = pos(H.BE(i, 1));
    const double length = (b - a).norm();
    if (!(length > tol)) {
      throw InvalidInput(name + " has zero length: its joints " + std::to_string(H.BE(i, 0)) +
                         " and " + std::to_string(H.BE(i, 1)) + " are both at " + format_point(a) +
                         " (length " + format_number(length) + ", " + tol_text + ")");
    }
    const size_t before = claims.size();
    match.along_segment(a, b, [&](int v, double) { claim(v).add(j, 1.0); });
    if (claims.size() == before) {
      throw InvalidInput(name + " from " + format_point(a) + " to " + format_point(b) +
                         ": no domain vertex lies on it (" + tol_text +
                         "); the domain must have vertices along every bone");
    }
  }

  // Snaps a cage-edge parameter to an endpoint when the vertex is within tolerance of it,
  // so cage corners get exactly the point handle's values.
  auto edge_values = [&](int v, double t, const Point& a, const Point& b) {
    const Point x = V.row(v).transpose();
    if ((x - a).squaredNorm() <= match.tol2()) return 0.0;
    if ((x - b).squaredNorm() <= match.tol2()) return 1.0;
    return t;
  };

  for (Eigen::Index e = 0; e < H.CE.rows(); ++e) {
    const std::string name = "cage edge " + std::to_string(e);
    const int ja = cage_weight(H.CE(e, 0), name), jb = cage_weight(H.CE(e, 1), name);
    const Point a = pos(H.CE(e, 0)), b = pos(H.CE(e, 1));
    const size_t before = claims.size();
    match.along_segment(a, b, [&](int v, double t) {
      const double s = edge_values(v, t, a, b);
      Claim& c = claim(v);
      c.add(ja, 1.0 - s);
      c.add(jb, s);
    });
    if (claims.size() == before) {
      throw InvalidInput(name + " (" + H.describe(ja) + " to " + H.describe(jb) +
                         "): no domain vertex lies on it (" + tol_text + ")");
    }
  }

  for (Eigen::Index f = 0; f < H.CF.rows(); ++f) {
    const std::string name = "cage triangle " + std::to_string(f);
    std::array<int, 3> corner, weight;
    std::array<Point, 3> x;
    for (int k = 0; k < 3; ++k) {
      corner[k] = H.CF(f, k);
      weight[k] = cage_weight(corner[k], name);
      x[k] = pos(corner[k]);
    }
    const double area2 = (x[1] - x[0]).squaredNorm() * (x[2] - x[0]).squaredNorm() -
                         std::pow((x[1] - x[0]).dot(x[2] - x[0]), 2);
    if (!(area2 > 0.0)) throw InvalidInput(name + " is degenerate (zero area)");
    match.on_triangle(x[0], x[1], x[2], [&](int v) {
      const Point p = V.row(v).transpose();
      Claim& c = claim(v);
      // On a corner or an edge, take the same values a point handle or cage edge would.
      for (int k = 0; k < 3; ++k) {
        if ((p - x[k]).squaredNorm() <= match.tol2()) {
          c.add(weight[k], 1.0);
          return;
        }
      }
      int best_edge = -1;
      double best_d2 = match.tol2(), best_t = 0.0;
      for (int k = 0; k < 3; ++k) {
        const Point& a = x[k];
        const Point& b = x[(k + 1) % 3];
        const double t = segment_parameter(p, a, b);
        const double d2 = (p - (a + t * (b - a))).squaredNorm();
        if (d2 <= best_d2) {
          best_edge = k;
          best_d2 = d2;
          best_t = t;
        }
      }
      if (best_edge >= 0) {
        c.add(weight[best_edge], 1.0 - best_t);
        c.add(weight[(best_edge + 1) % 3], best_t);
        return;
      }
      const Eigen::Vector3d w = closest_on_triangle(p, x[0], x[1], x[2]);
      for (int k = 0; k < 3; ++k) c.add(weight[k], w(k));
    });
  }

  // Group by vertex; average the distinct claims on each.
  std::stable_sort(claims.begin(), claims.end(),
                   [](const Claim& x, const Claim& y) { return x.vertex < y.vertex; });
  std::vector<int> b;
  std::vector<std::vector<std::pair<int, double>>> rows;
  for (size_t i = 0; i < claims.size();) {
    size_t end = i;
    while (end < claims.size() && claims[end].vertex == claims[i].vertex) ++end;
    std::vector<const Claim*> distinct;
    for (size_t k = i; k < end; ++k) {
      const bool seen = std::any_of(distinct.begin(), distinct.end(),
                                    [&](const Claim* d) { return same_claim(*d, claims[k]); });
      if (!seen) distinct.push_back(&claims[k]);
    }
    std::vector<std::pair<int, double>> row;
    for (const Claim* d : distinct) {
      for (int k = 0; k < d->size; ++k) {
        row.emplace_back(d->weight[k], d->value[k] / static_cast<double>(distinct.size()));
      }
    }
    b.push_back(claims[i].vertex);
    rows.push_back(std::move(row));
    i = end;
  }

  check_components(V, T, used, b);

  BoundaryConditions out;
  out.b = Eigen::Map<const Eigen::VectorXi>(b.data(), static_cast<Eigen::Index>(b.size()));
  out.bc = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(b.size()), num_weights);
  for (size_t r = 0; r < rows.size(); ++r) {
    for (const auto& [j, value] : rows[r]) out.bc(static_cast<Eigen::Index>(r), j) += value;
  }

  for (int j = 0; j < num_weights; ++j) {
    const auto col = out.bc.col(j);
    if (!(col.maxCoeff() >= 1.0 - kValueTol)) {
      throw InvalidInput(H.describe(j) +
                         " has no vertex where its weight is 1: every vertex it "
                         "claims is shared with another handle (coincident handles?)");
    }
    if (!(col.minCoeff() <= kValueTol)) {
      throw InvalidInput(H.describe(j) +
                         " has no vertex where its weight is 0: it claims "
                         "every constrained vertex (it needs at least one other handle)");
    }
  }
  return out;
}

}  // namespace bbw
