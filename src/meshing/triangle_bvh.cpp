#include "meshing/triangle_bvh.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>

#include "meshing/closest_point.hpp"

namespace bbw::detail {

namespace {

using Vec3 = Eigen::Vector3d;
constexpr int kLeafSize = 4;

// Squared distance from p to the box [lo, hi] (0 inside).
double box_distance2(const Vec3& p, const Vec3& lo, const Vec3& hi) {
  return (lo - p).cwiseMax(p - hi).cwiseMax(0.0).squaredNorm();
}

// Entry parameter of the ray o + t d into the box within [t0, t1], or infinity.
double box_entry(const Vec3& o, const Vec3& inv, const Vec3& lo, const Vec3& hi, double t0,
                 double t1) {
  for (int k = 0; k < 3; ++k) {
    double a = (lo(k) - o(k)) * inv(k), b = (hi(k) - o(k)) * inv(k);
    if (a > b) std::swap(a, b);
    // NaN (0 * inf: the ray lies in a slab's plane) must not shrink the interval.
    if (a > t0) t0 = a;
    if (b < t1) t1 = b;
    if (t0 > t1) return INFINITY;
  }
  return t0;
}

}  // namespace

TriangleBvh::TriangleBvh(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                         const std::vector<int>& faces) {
  auto add = [&](Eigen::Index f) {
    tris_.push_back(
        {V.row(F(f, 0)).transpose(), V.row(F(f, 1)).transpose(), V.row(F(f, 2)).transpose()});
  };
  if (faces.empty())
    for (Eigen::Index f = 0; f < F.rows(); ++f) add(f);
  else
    for (int f : faces) add(f);
  nodes_.reserve(2 * tris_.size() / kLeafSize + 2);
  if (!tris_.empty()) build(0, static_cast<int>(tris_.size()));
}

int TriangleBvh::build(int begin, int end) {
  const int id = static_cast<int>(nodes_.size());
  nodes_.emplace_back();
  Vec3 lo = Vec3::Constant(INFINITY), hi = Vec3::Constant(-INFINITY);
  for (int i = begin; i < end; ++i) {
    const Tri& t = tris_[static_cast<size_t>(i)];
    lo = lo.cwiseMin(t.a).cwiseMin(t.b).cwiseMin(t.c);
    hi = hi.cwiseMax(t.a).cwiseMax(t.b).cwiseMax(t.c);
  }
  nodes_[static_cast<size_t>(id)].lo = lo;
  nodes_[static_cast<size_t>(id)].hi = hi;
  nodes_[static_cast<size_t>(id)].begin = begin;
  nodes_[static_cast<size_t>(id)].end = end;
  if (end - begin <= kLeafSize) return id;
  int axis = 0;
  (hi - lo).maxCoeff(&axis);
  const int mid = (begin + end) / 2;
  std::nth_element(tris_.begin() + begin, tris_.begin() + mid, tris_.begin() + end,
                   [axis](const Tri& x, const Tri& y) {
                     return x.a(axis) + x.b(axis) + x.c(axis) < y.a(axis) + y.b(axis) + y.c(axis);
                   });
  const int l = build(begin, mid);
  const int r = build(mid, end);
  nodes_[static_cast<size_t>(id)].left = l;
  nodes_[static_cast<size_t>(id)].right = r;
  return id;
}

double TriangleBvh::ray(const Vec3& o, const Vec3& d, double tmin, double tmax) const {
  if (tris_.empty()) return INFINITY;
  const Vec3 inv = d.cwiseInverse();
  double best = tmax;
  bool hit = false;
  descend([&](const Node& n) { return !(box_entry(o, inv, n.lo, n.hi, tmin, best) <= best); },
          [&](const Tri& t) {
            // Moller-Trumbore.
            const Vec3 e1 = t.b - t.a, e2 = t.c - t.a;
            const Vec3 p = d.cross(e2);
            const double det = e1.dot(p);
            if (det == 0.0) return;
            const double inv_det = 1.0 / det;
            const Vec3 s = o - t.a;
            const double u = s.dot(p) * inv_det;
            if (u < 0.0 || u > 1.0) return;
            const Vec3 q = s.cross(e1);
            const double v = d.dot(q) * inv_det;
            if (v < 0.0 || u + v > 1.0) return;
            const double tt = e2.dot(q) * inv_det;
            if (tt > tmin && tt <= best) {
              best = tt;
              hit = true;
            }
          },
          [](const Node&, const Node&) { return true; });
  return hit ? best : INFINITY;
}

double TriangleBvh::distance(const Vec3& p) const {
  if (tris_.empty()) return INFINITY;
  double best = INFINITY;
  // The nearer child first.
  descend([&](const Node& n) { return box_distance2(p, n.lo, n.hi) >= best; },
          [&](const Tri& t) {
            best = std::min(best, (closest_on_triangle(p, t.a, t.b, t.c) - p).squaredNorm());
          },
          [&](const Node& l, const Node& r) {
            return box_distance2(p, l.lo, l.hi) <= box_distance2(p, r.lo, r.hi);
          });
  return std::sqrt(best);
}

}  // namespace bbw::detail
