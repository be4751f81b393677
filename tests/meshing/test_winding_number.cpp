// Generalised winding numbers: exact values on closed and open surfaces, the hierarchical
// evaluation against the direct solid-angle sum, the far field's classification.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <random>

#include "bbw/error.hpp"
#include "bbw/meshing.hpp"
#include "meshing/mesh3d_test_util.hpp"
#include "meshing/winding_number_tree.hpp"

namespace {

using bbw::detail::solid_angle;

// Direct sum, the definition.
double direct(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Eigen::Vector3d& q) {
  double s = 0.0;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    s += solid_angle(V.row(F(f, 0)).transpose() - q, V.row(F(f, 1)).transpose() - q,
                     V.row(F(f, 2)).transpose() - q);
  return s / (4.0 * std::numbers::pi);
}

// A UV sphere of radius 1 (closed) or its upper half (open, rim at z = 0), outward.
void sphere(int rings, int segments, bool upper_half, Eigen::MatrixXd& V, Eigen::MatrixXi& F) {
  const int r_end = upper_half ? rings / 2 : rings;
  std::vector<Eigen::Vector3d> P{{0, 0, 1}};
  for (int i = 1; i <= r_end; ++i) {
    if (!upper_half && i == rings) break;
    const double th = std::numbers::pi * i / rings;
    for (int j = 0; j < segments; ++j) {
      const double ph = 2 * std::numbers::pi * j / segments;
      P.emplace_back(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph),
                     i * 2 == rings ? 0.0 : std::cos(th));
    }
  }
  if (!upper_half) P.emplace_back(0, 0, -1);
  std::vector<Eigen::Vector3i> T;
  auto ring = [&](int i, int j) { return 1 + (i - 1) * segments + (j % segments); };
  const int last = upper_half ? r_end : rings - 1;
  for (int j = 0; j < segments; ++j) T.emplace_back(0, ring(1, j), ring(1, j + 1));
  for (int i = 1; i < last; ++i)
    for (int j = 0; j < segments; ++j) {
      T.emplace_back(ring(i, j), ring(i + 1, j), ring(i + 1, j + 1));
      T.emplace_back(ring(i, j), ring(i + 1, j + 1), ring(i, j + 1));
    }
  if (!upper_half) {
    const int s = static_cast<int>(P.size()) - 1;
    for (int j = 0; j < segments; ++j) T.emplace_back(s, ring(last, j + 1), ring(last, j));
  }
  V.resize(static_cast<Eigen::Index>(P.size()), 3);
  for (size_t i = 0; i < P.size(); ++i) V.row(static_cast<Eigen::Index>(i)) = P[i].transpose();
  F.resize(static_cast<Eigen::Index>(T.size()), 3);
  for (size_t i = 0; i < T.size(); ++i) F.row(static_cast<Eigen::Index>(i)) = T[i].transpose();
}

TEST(WindingNumber, OneInsideZeroOutsideAClosedCube) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  bbw::test3d::box_surface({0, 0, 0}, {1, 1, 1}, V, F);
  Eigen::MatrixXd Q(6, 3);
  Q << 0.5, 0.5, 0.5, 0.01, 0.99, 0.3, 0.999, 0.001, 0.5, 1.5, 0.5, 0.5, -0.01, 0.5, 0.5, 3, -2, 7;
  const Eigen::VectorXd w = bbw::winding_number(V, F, Q);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(w(i), 1.0, 1e-12) << i;
  for (int i = 3; i < 6; ++i) EXPECT_NEAR(w(i), 0.0, 1e-12) << i;
  // Reversed orientation: -1 inside.
  F.col(1).swap(F.col(2));
  EXPECT_NEAR(bbw::winding_number(V, F, Q.topRows(1))(0), -1.0, 1e-12);
  // Two coincident copies: 2.
  Eigen::MatrixXd V2 = V;
  Eigen::MatrixXi F2 = F;
  F.col(1).swap(F.col(2));
  F2.col(1).swap(F2.col(2));
  bbw::test3d::append(V, F, V2, F2);
  EXPECT_NEAR(bbw::winding_number(V, F, Q.topRows(1))(0), 2.0, 1e-12);
}

TEST(WindingNumber, HalfAtTheCentreOfAnOpenHemispheresRim) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  sphere(16, 24, true, V, F);
  // Every ray from the centre with z > 0 crosses the hemisphere once, none with z < 0.
  Eigen::MatrixXd Q(3, 3);
  Q << 0, 0, 0, 3, 0, 0, 0.2, -1.7, 0;
  const Eigen::VectorXd w = bbw::winding_number(V, F, Q);
  EXPECT_NEAR(w(0), 0.5, 1e-12);
  // In the rim's plane outside the rim: the hemisphere and its (planar) cap close up, and
  // the cap subtends nothing there.
  EXPECT_NEAR(w(1), 0.0, 1e-12);
  EXPECT_NEAR(w(2), 0.0, 1e-12);
}

TEST(WindingNumber, TreeMatchesTheDirectSumOnOpenAndClosedSurfaces) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.6, 1.6);
  for (const bool open : {false, true}) {
    Eigen::MatrixXd V;
    Eigen::MatrixXi F;
    sphere(40, 60, open, V, F);
    // Bumps, so no symmetry helps.
    for (Eigen::Index i = 0; i < V.rows(); ++i)
      V.row(i) *= 1.0 + 0.1 * std::sin(5 * V(i, 0) + 3 * V(i, 1));
    Eigen::MatrixXd Q(400, 3);
    for (Eigen::Index i = 0; i < Q.rows(); ++i) Q.row(i) << u(rng), u(rng), u(rng);
    const Eigen::VectorXd w = bbw::winding_number(V, F, Q);
    const bbw::detail::WindingNumberTree fast(V, F, 2.0);
    const Eigen::VectorXd wf = fast.evaluate(Q);
    double max_err = 0.0;
    for (Eigen::Index i = 0; i < Q.rows(); ++i) {
      const double d = direct(V, F, Q.row(i).transpose());
      EXPECT_NEAR(w(i), d, 1e-10) << "open " << open << " query " << i;
      EXPECT_EQ(wf(i) > 0.5, d > 0.5) << "open " << open << " query " << i;
      max_err = std::max(max_err, std::abs(wf(i) - d));
      if (!open) {
        EXPECT_NEAR(std::round(d), d, 1e-9);  // closed: an integer off the surface
      }
    }
    EXPECT_LT(max_err, 0.1) << "far field error, open " << open;
  }
}

TEST(WindingNumber, RejectsBadInput) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  bbw::test3d::box_surface({0, 0, 0}, {1, 1, 1}, V, F);
  F(3, 1) = 8;
  EXPECT_THROW(bbw::winding_number(V, F, Eigen::MatrixXd::Zero(1, 3)), bbw::InvalidInput);
  EXPECT_THROW(bbw::winding_number(V.leftCols(2), F, Eigen::MatrixXd::Zero(1, 3)),
               bbw::InvalidInput);
}

}  // namespace
