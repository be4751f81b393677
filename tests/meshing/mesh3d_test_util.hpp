// Small closed surfaces for the 3D meshing tests.
#pragma once

#include <Eigen/Core>

namespace bbw::test3d {

// Axis-aligned box [lo, hi]^3 as 12 outward triangles (8 vertices).
inline void box_surface(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, Eigen::MatrixXd& V,
                        Eigen::MatrixXi& F) {
  V.resize(8, 3);
  for (int c = 0; c < 8; ++c)
    V.row(c) << (c & 1 ? hi(0) : lo(0)), (c & 2 ? hi(1) : lo(1)), (c & 4 ? hi(2) : lo(2));
  F.resize(12, 3);
  F << 0, 2, 3, 0, 3, 1, 4, 5, 7, 4, 7, 6, 0, 1, 5, 0, 5, 4, 2, 6, 7, 2, 7, 3, 0, 4, 6, 0, 6, 2, 1,
      3, 7, 1, 7, 5;
}

// Appends (V2, F2) to (V, F).
inline void append(Eigen::MatrixXd& V, Eigen::MatrixXi& F, const Eigen::MatrixXd& V2,
                   const Eigen::MatrixXi& F2) {
  const Eigen::Index n = V.rows(), m = F.rows();
  V.conservativeResize(n + V2.rows(), 3);
  V.bottomRows(V2.rows()) = V2;
  F.conservativeResize(m + F2.rows(), 3);
  F.bottomRows(F2.rows()) = F2.array() + static_cast<int>(n);
}

// Sum of tet volumes (positive for positively oriented tets).
inline double tet_volume(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T) {
  double vol = 0.0;
  for (Eigen::Index t = 0; t < T.rows(); ++t) {
    const Eigen::Vector3d a = V.row(T(t, 0)), b = V.row(T(t, 1)), c = V.row(T(t, 2)),
                          d = V.row(T(t, 3));
    vol += (b - a).dot((c - a).cross(d - a)) / 6.0;
  }
  return vol;
}

}  // namespace bbw::test3d
