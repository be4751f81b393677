// Exact generalised winding number of a triangle soup (Jacobson et al. 2013), evaluated
// hierarchically: a bounding-volume tree over the triangles; for a query outside a node's
// box the node's patch S is replaced by the fan C from the box centre to the patch's
// boundary edges (S and the reversed C close up inside the box, whose winding number is 0
// outside it), so w_S(q) = sum over boundary edges (a, b) of solid_angle(a, b, centre) / 4pi,
// exact rather than a far-field approximation. Closed patches cost nothing from outside.
// With beta > 0, nodes farther than beta times their radius use the second-order far field
// of Barill et al. 2018 (the Taylor expansion of the solid-angle kernel about the node's
// area-weighted centroid) instead: 10-30x faster with errors of about 1e-2 at beta = 2 (see
// the tests); fine for classifying points at 1/2, not for exact values.
#pragma once

#include <Eigen/Core>
#include <array>
#include <vector>

namespace bbw::detail {

class WindingNumberTree {
 public:
  // V #V by 3, F #F by 3 (indices checked by the caller).
  WindingNumberTree(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, double beta = 0.0);
  // Winding number at one point.
  double operator()(const Eigen::Vector3d& q) const { return value(q, beta2_ > 0.0); }
  // At every row of Q (#Q by 3), on all hardware threads. With the far field on, values
  // within 0.15 of 1/2 are recomputed exactly, so `> 0.5` classifies exactly.
  Eigen::VectorXd evaluate(const Eigen::MatrixXd& Q) const;

 private:
  double value(const Eigen::Vector3d& q, bool far_field) const;
  struct Node {
    Eigen::Vector3d lo, hi, centre;
    Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // sum of area-weighted normals
    Eigen::Vector3d middle = Eigen::Vector3d::Zero();  // area-weighted centroid
    Eigen::Matrix3d moment = Eigen::Matrix3d::Zero();  // sum of area (centroid - middle) n^T
    double radius = 0.0;                               // of the ball around middle
    int left = -1, right = -1;                         // children (-1: leaf)
    int begin = 0, end = 0;                            // triangle range in order_
    int edge_begin = 0, edge_end = 0;  // boundary edges in edges_ (with multiplicity)
    bool use_cap = false;              // fewer boundary edges than triangles: the cap is cheaper
  };
  int build(int begin, int end, std::vector<std::array<int, 3>>& boundary);
  const Eigen::MatrixXd& V_;
  const Eigen::MatrixXi& F_;
  std::vector<int> order_;
  std::vector<Eigen::Vector3d> centroid_;
  std::vector<Node> nodes_;
  std::vector<std::array<int, 3>> edges_;  // (a, b, net multiplicity)
  double eps_ = 0.0;
  double beta2_ = 0.0;
};

// Solid angle of triangle (a, b, c) seen from the origin (van Oosterom and Strackee 1983),
// signed: positive when the normal (b - a) x (c - a) points away from the origin, so a
// closed outward-oriented surface has total 4pi at points inside it.
double solid_angle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c);

}  // namespace bbw::detail
