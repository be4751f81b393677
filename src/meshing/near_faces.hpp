// Distance from points to a set of triangles, up to a reach: a uniform grid of the
// triangles' boxes (cell = the reach), so a query visits 27 cells. For the bridging of
// floating parts (the gap to the body, and the band of the domain between them).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <unordered_map>
#include <vector>

#include "meshing/closest_point.hpp"

namespace bbw::detail {

class NearFaces {
 public:
  // V #V by 3, F #F by 3; faces: the rows of F to hold; reach > 0: distances beyond it are
  // reported as infinity. Copies what it needs.
  NearFaces(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const std::vector<int>& faces,
            double reach)
      : reach_(reach) {
    for (int f : faces) {
      Tri t{V.row(F(f, 0)).transpose(), V.row(F(f, 1)).transpose(), V.row(F(f, 2)).transpose()};
      const Eigen::Vector3d lo = t.a.cwiseMin(t.b).cwiseMin(t.c),
                            hi = t.a.cwiseMax(t.b).cwiseMax(t.c);
      const int id = static_cast<int>(tris_.size());
      tris_.push_back(t);
      const Eigen::Vector3i c0 = cell(lo), c1 = cell(hi);
      for (int i = c0(0); i <= c1(0); ++i)
        for (int j = c0(1); j <= c1(1); ++j)
          for (int k = c0(2); k <= c1(2); ++k) grid_[key(i, j, k)].push_back(id);
    }
  }
  bool empty() const { return tris_.empty(); }
  // Distance from p to the nearest held triangle, or infinity beyond the reach.
  double distance(const Eigen::Vector3d& p) const {
    double best = reach_ * reach_;
    bool found = false;
    const Eigen::Vector3i c = cell(p);
    for (int i = c(0) - 1; i <= c(0) + 1; ++i)
      for (int j = c(1) - 1; j <= c(1) + 1; ++j)
        for (int k = c(2) - 1; k <= c(2) + 1; ++k) {
          const auto it = grid_.find(key(i, j, k));
          if (it == grid_.end()) continue;
          for (int id : it->second) {
            const Tri& t = tris_[static_cast<size_t>(id)];
            const double d = (closest_on_triangle(p, t.a, t.b, t.c) - p).squaredNorm();
            if (d <= best) {
              best = d;
              found = true;
            }
          }
        }
    return found ? std::sqrt(best) : INFINITY;
  }
  // Whether some held triangle is within r (<= the reach) of p.
  bool within(const Eigen::Vector3d& p, double r) const { return distance(p) <= r; }

 private:
  struct Tri {
    Eigen::Vector3d a, b, c;
  };
  Eigen::Vector3i cell(const Eigen::Vector3d& p) const {
    return (p / reach_).array().floor().cast<int>();
  }
  static long long key(int i, int j, int k) {
    return (static_cast<long long>(i) * 2097152LL + j) * 2097152LL + k;
  }
  double reach_;
  std::vector<Tri> tris_;
  std::unordered_map<long long, std::vector<int>> grid_;
};

}  // namespace bbw::detail
