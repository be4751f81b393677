// Embedding points in a domain: exact barycentric coordinates, linear precision of the
// interpolation, snapping a hair outside, errors farther out.
#include <gtest/gtest.h>

#include <random>

#include "bbw/error.hpp"
#include "bbw/meshing.hpp"

namespace {

// A unit cube split into 6 tets around its main diagonal (Kuhn), positively oriented.
bbw::Domain kuhn_cube() {
  bbw::Domain D;
  D.V.resize(8, 3);
  for (int c = 0; c < 8; ++c) D.V.row(c) << (c & 1), (c >> 1) & 1, (c >> 2) & 1;
  D.T.resize(6, 4);
  D.T << 0, 1, 3, 7, 0, 1, 7, 5, 0, 4, 5, 7, 0, 2, 7, 3, 0, 6, 7, 2, 0, 4, 7, 6;
  return D;
}

TEST(EmbedPoints, BarycentricCoordinatesReproduceThePointsIn3D) {
  const bbw::Domain D = kuhn_cube();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Eigen::MatrixXd P(200, 3);
  for (Eigen::Index i = 0; i < P.rows(); ++i) P.row(i) << u(rng), u(rng), u(rng);
  P.row(0) << 0, 0, 0;  // a vertex
  P.row(1) << 1, 1, 1;
  P.row(2) << 0.5, 0.5, 0.5;  // on the shared diagonal
  const bbw::Embedding E = bbw::embed_points(D, P);
  // A linear function is interpolated exactly; here the coordinates themselves.
  const Eigen::MatrixXd X = bbw::interpolate(D, E, D.V);
  EXPECT_LT((X - P).cwiseAbs().maxCoeff(), 1e-14);
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    EXPECT_GE(E.bary.row(i).minCoeff(), 0.0);
    EXPECT_NEAR(E.bary.row(i).sum(), 1.0, 1e-14);
  }
}

TEST(EmbedPoints, SnapsPointsAHairOutsideAndRejectsFartherOnes) {
  const bbw::Domain D = kuhn_cube();
  Eigen::MatrixXd P(2, 3);
  P << 0.5, 0.3, 1.0 + 1e-5, 1.0 + 1e-5, 1.0 + 1e-5, 1.0 + 1e-5;
  const bbw::Embedding E = bbw::embed_points(D, P, 1e-3);
  const Eigen::MatrixXd X = bbw::interpolate(D, E, D.V);
  // Snapped onto the nearest point of the domain.
  EXPECT_LT((X.row(0) - Eigen::RowVector3d(0.5, 0.3, 1.0)).norm(), 1e-14);
  EXPECT_LT((X.row(1) - Eigen::RowVector3d(1, 1, 1)).norm(), 1e-14);
  EXPECT_GE(E.bary.minCoeff(), 0.0);
  Eigen::MatrixXd far(3, 3);
  far << 0.5, 0.5, 0.5, 0.1, 0.1, 0.1, 0.5, 0.5, 1.1;
  try {
    bbw::embed_points(D, far, 1e-3);
    FAIL() << "no error";
  } catch (const bbw::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("point 2"), std::string::npos) << e.what();
  }
}

TEST(EmbedPoints, TwoDimensionalDomainsAndValueInterpolation) {
  bbw::Domain D;
  D.V.resize(4, 2);
  D.V << 0, 0, 2, 0, 2, 1, 0, 1;
  D.T.resize(2, 3);
  D.T << 0, 1, 2, 0, 2, 3;
  Eigen::MatrixXd P(3, 2);
  P << 1.5, 0.25, 0.5, 0.75, 2.0 + 1e-6, 0.5;
  const bbw::Embedding E = bbw::embed_points(D, P, 1e-3);
  EXPECT_EQ(E.element(0), 0);
  EXPECT_EQ(E.element(1), 1);
  // f(x, y) = 3 x - 2 y + 1 is linear: interpolated exactly (the snapped point at x = 2).
  Eigen::MatrixXd f(4, 1);
  for (int v = 0; v < 4; ++v) f(v) = 3 * D.V(v, 0) - 2 * D.V(v, 1) + 1;
  const Eigen::MatrixXd g = bbw::interpolate(D, E, f);
  EXPECT_NEAR(g(0), 3 * 1.5 - 0.5 + 1, 1e-14);
  EXPECT_NEAR(g(1), 1.5 - 1.5 + 1, 1e-14);
  EXPECT_NEAR(g(2), 6 - 1 + 1, 1e-14);
  EXPECT_THROW(bbw::interpolate(D, E, Eigen::MatrixXd::Zero(3, 1)), bbw::InvalidInput);
  EXPECT_THROW(bbw::embed_points(D, Eigen::MatrixXd::Zero(1, 3)), bbw::InvalidInput);
}

}  // namespace
