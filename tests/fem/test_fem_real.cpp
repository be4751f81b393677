// FEM operators and mesh checks on the shared real meshes (skipped when the data is absent).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "bbw/fem.hpp"
#include "bbw/io.hpp"
#include "bbw/mesh.hpp"

namespace {

using SpMat = Eigen::SparseMatrix<double>;

const std::filesystem::path kData = BBW_SHARED_DATA;

double max_abs(const SpMat& A) {
  double m = 0.0;
  for (int k = 0; k < A.outerSize(); ++k) {
    for (SpMat::InnerIterator it(A, k); it; ++it) m = std::max(m, std::abs(it.value()));
  }
  return m;
}

// Reads a domain from the shared data, or returns false (the caller skips).
bool load(const std::string& rel, bbw::Domain& out) {
  const auto path = kData / rel;
  if (!std::filesystem::exists(path)) return false;
  out = bbw::read_domain(path.string()).domain;
  return true;
}

// The structural properties every domain's operators must have.
void expect_operator_properties(const bbw::Domain& d, bool with_bilaplacian) {
  const SpMat L = bbw::cotmatrix(d.V, d.T);
  const SpMat M = bbw::massmatrix(d.V, d.T);
  const double ls = max_abs(L);
  EXPECT_LE(max_abs(SpMat(L - SpMat(L.transpose()))), 1e-14 * ls);
  EXPECT_LE((L * Eigen::VectorXd::Ones(L.cols())).cwiseAbs().maxCoeff(), 1e-12 * ls);
  std::mt19937 rng(1);
  std::normal_distribution<double> g;
  for (int trial = 0; trial < 5; ++trial) {
    Eigen::VectorXd v(L.cols());
    for (Eigen::Index i = 0; i < v.size(); ++i) v(i) = g(rng);
    EXPECT_LE(v.dot(L * v), 1e-12 * ls * v.squaredNorm());
  }
  // Linear functions: Dirichlet energy |g|^2 |Omega| exactly.
  const double measure = bbw::simplex_measures(d.V, d.T).cwiseAbs().sum();
  const Eigen::VectorXd u = d.V * Eigen::VectorXd::LinSpaced(d.V.cols(), 1.0, -0.5);
  const double gg = Eigen::VectorXd::LinSpaced(d.V.cols(), 1.0, -0.5).squaredNorm();
  EXPECT_NEAR(-u.dot(L * u), gg * measure, 1e-9 * gg * measure);
  const Eigen::VectorXd m = M.diagonal();
  EXPECT_EQ(M.nonZeros(), d.V.rows());
  EXPECT_GT(m.minCoeff(), 0.0);
  EXPECT_NEAR(m.sum(), measure, 1e-12 * measure);
  if (with_bilaplacian) {
    const SpMat Q = bbw::bilaplacian(L, M);
    const double qs = max_abs(Q);
    EXPECT_EQ(max_abs(SpMat(Q - SpMat(Q.transpose()))), 0.0);
    EXPECT_LE((Q * Eigen::VectorXd::Ones(Q.cols())).cwiseAbs().maxCoeff(), 1e-11 * qs);
  }
}

TEST(FemRealMeshes, PlanarDomains) {
  int tested = 0;
  for (const char* rel :
       {"planar/circle.obj", "planar/bump-domain.obj", "planar/grid.off", "planar/planexy.off"}) {
    SCOPED_TRACE(rel);
    bbw::Domain d;
    if (!load(rel, d)) continue;
    ++tested;
    ASSERT_EQ(d.dim(), 2);
    bbw::validate_domain(d, rel);
    expect_operator_properties(d, true);
    // These meshes are Delaunay: every off-diagonal cotangent weight is non-negative.
    const SpMat L = bbw::cotmatrix(d.V, d.T);
    for (int k = 0; k < L.outerSize(); ++k) {
      for (SpMat::InnerIterator it(L, k); it; ++it) {
        if (it.row() != it.col()) {
          EXPECT_GE(it.value(), 0.0) << it.row() << "," << it.col();
        }
      }
    }
  }
  if (tested == 0) GTEST_SKIP() << "shared data not found at " << kData;
}

TEST(FemRealMeshes, TetDomains) {
  int tested = 0;
  for (const char* rel : {"rigs/hand.mesh", "tet/armadillo-120k.mesh"}) {
    SCOPED_TRACE(rel);
    bbw::Domain d;
    if (!load(rel, d)) continue;
    ++tested;
    ASSERT_EQ(d.dim(), 3);
    bbw::validate_domain(d, rel);
    // TetGen's orientation is libigl's: every tet has positive volume.
    EXPECT_GT(bbw::simplex_measures(d.V, d.T).minCoeff(), 0.0);
    expect_operator_properties(d, std::string(rel) == "rigs/hand.mesh");
  }
  if (tested == 0) GTEST_SKIP() << "shared data not found at " << kData;
}

// The hand's boundary: the data README's 9,556 faces, closed and outward.
TEST(MeshRealBoundaryFaces, Hand) {
  const auto path = kData / "rigs/hand.mesh";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "shared data not found at " << kData;
  const bbw::TetMesh hand = bbw::read_tet_mesh(path.string());
  const Eigen::MatrixXi F = bbw::boundary_faces(hand.T);
  EXPECT_EQ(F.rows(), 9556);
  EXPECT_EQ(F.rows(), hand.F.rows());
  double volume = 0.0;  // divergence theorem: positive only if the faces point outward
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = hand.V.row(F(f, 0)), b = hand.V.row(F(f, 1)), c = hand.V.row(F(f, 2));
    volume += a.dot(b.cross(c)) / 6.0;
  }
  const double total = bbw::simplex_measures(hand.V, hand.T).sum();
  EXPECT_NEAR(volume, total, 1e-9 * total);
}

TEST(FemRealMeshes, ScaledHandScalesExactly) {
  bbw::Domain d;
  if (!load("rigs/hand.mesh", d)) GTEST_SKIP() << "shared data not found at " << kData;
  const SpMat L = bbw::cotmatrix(d.V, d.T);
  const SpMat M = bbw::massmatrix(d.V, d.T);
  // Scaling rounds the coordinates; the hand's slivers (smallest tet 4.5e-10, largest
  // 1.2e-4) amplify that, hence 1e-11 rather than machine precision.
  for (double s : {1e-6, 1e6}) {
    const Eigen::MatrixXd Vs = s * d.V;
    bbw::validate_domain({Vs, d.T}, "scaled hand");
    EXPECT_LE(max_abs(SpMat(bbw::cotmatrix(Vs, d.T) - s * L)), 1e-11 * s * max_abs(L));
    EXPECT_LE(max_abs(SpMat(bbw::massmatrix(Vs, d.T) - s * s * s * M)),
              1e-11 * s * s * s * max_abs(M));
  }
  // Powers of two scale every intermediate exactly: bit-identical results.
  for (double s : {std::ldexp(1.0, -20), std::ldexp(1.0, 20)}) {
    const Eigen::MatrixXd Vs = s * d.V;
    EXPECT_EQ(max_abs(SpMat(bbw::cotmatrix(Vs, d.T) - s * L)), 0.0);
    EXPECT_EQ(max_abs(SpMat(bbw::massmatrix(Vs, d.T) - s * s * s * M)), 0.0);
  }
}

}  // namespace
