// FEM operators on generated meshes: structural properties, exact values on regular
// simplices, independent angle-based formulas, and invariances.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "bbw/error.hpp"
#include "bbw/fem.hpp"
#include "fem/test_meshes.hpp"

namespace {

using bbw::testing::SimplexMesh;
using SpMat = Eigen::SparseMatrix<double>;

struct NamedMesh {
  std::string name;
  SimplexMesh mesh;
};

// The collection every structural property is checked on.
std::vector<NamedMesh> generated_meshes() {
  using namespace bbw::testing;
  std::vector<NamedMesh> out;
  out.push_back({"grid 2D 8x8", grid_2d(8, 8)});
  out.push_back({"grid 2D 13x5 stretched", grid_2d(13, 5, 3.0, 0.5)});
  out.push_back({"perturbed grid 2D", perturbed(grid_2d(10, 10), 0.02, 1)});
  out.push_back({"cube tets 3", cube_tets(3)});
  out.push_back({"perturbed cube tets 4", perturbed(cube_tets(4), 0.05, 2)});
  out.push_back({"slab tets", extrude(grid_2d(5, 4), 0.1)});
  return out;
}

double max_abs(const SpMat& A) {
  double m = 0.0;
  for (int k = 0; k < A.outerSize(); ++k) {
    for (SpMat::InnerIterator it(A, k); it; ++it) m = std::max(m, std::abs(it.value()));
  }
  return m;
}

double total_measure(const SimplexMesh& m) {
  return bbw::simplex_measures(m.V, m.T).cwiseAbs().sum();
}

Eigen::MatrixXd equilateral_triangle(double a) {
  Eigen::MatrixXd V(3, 2);
  V << 0, 0, a, 0, a / 2, a * std::sqrt(3.0) / 2;
  return V;
}

Eigen::MatrixXd regular_tet(double a) {
  // Alternate corners of a cube of side a / sqrt(2), positively oriented.
  const double c = a / std::sqrt(2.0);
  Eigen::MatrixXd V(4, 3);
  V << 0, 0, 0, c, c, 0, c, 0, c, 0, c, c;
  return V;
}

double cot_angle(const Eigen::VectorXd& u, const Eigen::VectorXd& v) {
  const double cosv = u.dot(v);
  const double sinv = std::sqrt(std::max(0.0, u.squaredNorm() * v.squaredNorm() - cosv * cosv));
  return cosv / sinv;
}

TEST(FemCotmatrix, SymmetricRowSumZeroNegativeSemidefinite) {
  std::mt19937 rng(7);
  std::normal_distribution<double> g;
  for (const auto& [name, m] : generated_meshes()) {
    SCOPED_TRACE(name);
    const SpMat L = bbw::cotmatrix(m.V, m.T);
    ASSERT_EQ(L.rows(), m.V.rows());
    ASSERT_EQ(L.cols(), m.V.rows());
    const double scale = max_abs(L);
    ASSERT_GT(scale, 0.0);
    EXPECT_LE(max_abs(SpMat(L - SpMat(L.transpose()))), 1e-14 * scale);
    const Eigen::VectorXd ones = Eigen::VectorXd::Ones(L.cols());
    EXPECT_LE((L * ones).cwiseAbs().maxCoeff(), 1e-13 * scale);
    for (int trial = 0; trial < 20; ++trial) {
      Eigen::VectorXd v(L.cols());
      for (Eigen::Index i = 0; i < v.size(); ++i) v(i) = g(rng);
      EXPECT_LE(v.dot(L * v), 1e-12 * scale * v.squaredNorm());
    }
    // Diagonal strictly negative on every vertex of a connected mesh.
    EXPECT_LT(Eigen::VectorXd(L.diagonal()).maxCoeff(), 0.0);
  }
}

TEST(FemCotmatrix, DelaunayGridOffDiagonalsNonNegative) {
  const SimplexMesh m = bbw::testing::grid_2d(9, 7, 2.0, 1.0);
  const SpMat L = bbw::cotmatrix(m.V, m.T);
  for (int k = 0; k < L.outerSize(); ++k) {
    for (SpMat::InnerIterator it(L, k); it; ++it) {
      if (it.row() != it.col()) {
        EXPECT_GE(it.value(), -1e-15) << it.row() << "," << it.col();
      }
    }
  }
}

// Dirichlet energy is exact for linear functions on any mesh: -u^T L u = |g|^2 |Omega|, and
// L u vanishes at interior vertices (linear precision).
TEST(FemCotmatrix, LinearFunctionsPatchTest) {
  for (const auto& [name, m] : generated_meshes()) {
    SCOPED_TRACE(name);
    const SpMat L = bbw::cotmatrix(m.V, m.T);
    Eigen::VectorXd g = Eigen::VectorXd::LinSpaced(m.V.cols(), 0.3, -1.1);
    const Eigen::VectorXd u = m.V * g;
    const double energy = -u.dot(L * u);
    EXPECT_NEAR(energy, g.squaredNorm() * total_measure(m), 1e-11 * energy);
  }
  const SimplexMesh grid = bbw::testing::grid_2d(6, 6);
  const SpMat L = bbw::cotmatrix(grid.V, grid.T);
  const Eigen::VectorXd Lx = L * grid.V.col(0);
  for (int i = 0; i < grid.V.rows(); ++i) {
    const bool interior = grid.V(i, 0) > 1e-9 && grid.V(i, 0) < 1 - 1e-9 && grid.V(i, 1) > 1e-9 &&
                          grid.V(i, 1) < 1 - 1e-9;
    if (interior) {
      EXPECT_NEAR(Lx(i), 0.0, 1e-14);
    }
  }
}

TEST(FemCotmatrix, EquilateralTriangleExact) {
  const Eigen::MatrixXi T = (Eigen::MatrixXi(1, 3) << 0, 1, 2).finished();
  for (double a : {1.0, 1e-3, 17.0}) {
    const Eigen::MatrixXd L = bbw::cotmatrix(equilateral_triangle(a), T);
    const double off = 0.5 / std::sqrt(3.0);  // 1/2 cot 60 degrees, scale-free in 2D
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) EXPECT_NEAR(L(i, j), i == j ? -2 * off : off, 1e-15);
    }
  }
}

TEST(FemCotmatrix, RegularTetrahedronExact) {
  const Eigen::MatrixXi T = (Eigen::MatrixXi(1, 4) << 0, 1, 2, 3).finished();
  for (double a : {1.0, 0.01, 5.0}) {
    const Eigen::MatrixXd L = bbw::cotmatrix(regular_tet(a), T);
    // Dihedral angle arccos(1/3): cot = (1/3) / sqrt(8/9) = 1 / (2 sqrt 2);
    // L_ij = 1/6 l cot = a / (12 sqrt 2), and the diagonal is -3 times that.
    const double off = a / (12.0 * std::sqrt(2.0));
    const double dihedral = std::acos(1.0 / 3.0);
    EXPECT_NEAR(off, a / 6.0 / std::tan(dihedral), 1e-15 * a);
    for (int i = 0; i < 4; ++i) {
      for (int j = 0; j < 4; ++j) EXPECT_NEAR(L(i, j), i == j ? -3 * off : off, 1e-14 * a);
    }
  }
}

// Our gradient formula against libigl's angle formulas on random elements.
TEST(FemCotmatrix, MatchesAngleFormulas) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 50; ++trial) {
    Eigen::MatrixXd V(3, 2);
    for (Eigen::Index i = 0; i < V.size(); ++i) V.data()[i] = u(rng);
    const Eigen::MatrixXi T = (Eigen::MatrixXi(1, 3) << 0, 1, 2).finished();
    const Eigen::MatrixXd L = bbw::cotmatrix(V, T);
    for (int i = 0; i < 3; ++i) {
      const int j = (i + 1) % 3, k = (i + 2) % 3;  // edge ij, opposite corner k
      const Eigen::VectorXd a = (V.row(i) - V.row(k)).transpose();
      const Eigen::VectorXd b = (V.row(j) - V.row(k)).transpose();
      const double expected = 0.5 * cot_angle(a, b);
      EXPECT_NEAR(L(i, j), expected, 1e-10 * (1 + std::abs(expected)));
    }
  }
  for (int trial = 0; trial < 50; ++trial) {
    Eigen::MatrixXd V(4, 3);
    for (Eigen::Index i = 0; i < V.size(); ++i) V.data()[i] = u(rng);
    const Eigen::MatrixXi T = (Eigen::MatrixXi(1, 4) << 0, 1, 2, 3).finished();
    const Eigen::MatrixXd L = bbw::cotmatrix(V, T);
    for (int i = 0; i < 4; ++i) {
      for (int j = i + 1; j < 4; ++j) {
        int k = -1, l = -1;
        for (int c = 0; c < 4; ++c) {
          if (c != i && c != j) (k < 0 ? k : l) = c;
        }
        // Dihedral angle at the opposite edge kl between faces (k,l,i) and (k,l,j).
        const Eigen::Vector3d e = (V.row(l) - V.row(k)).transpose();
        Eigen::Vector3d pi = (V.row(i) - V.row(k)).transpose();
        Eigen::Vector3d pj = (V.row(j) - V.row(k)).transpose();
        pi -= e * (pi.dot(e) / e.squaredNorm());
        pj -= e * (pj.dot(e) / e.squaredNorm());
        const double expected = e.norm() * cot_angle(pi, pj) / 6.0;
        EXPECT_NEAR(L(i, j), expected, 1e-9 * (1 + std::abs(expected)));
      }
    }
  }
}

TEST(FemCotmatrix, ScaleInvariance) {
  for (const auto& [name, m] : generated_meshes()) {
    SCOPED_TRACE(name);
    const int dim = static_cast<int>(m.V.cols());
    const SpMat L = bbw::cotmatrix(m.V, m.T);
    const SpMat M = bbw::massmatrix(m.V, m.T);
    for (double s : {1e-6, 1e-3, 0.7, 1e3, 1e6}) {
      const Eigen::MatrixXd Vs = s * m.V;
      const SpMat Ls = bbw::cotmatrix(Vs, m.T);
      const SpMat Ms = bbw::massmatrix(Vs, m.T);
      const double ls = std::pow(s, dim - 2), ms = std::pow(s, dim);
      EXPECT_LE(max_abs(SpMat(Ls - ls * L)), 1e-13 * ls * max_abs(L)) << "s = " << s;
      EXPECT_LE(max_abs(SpMat(Ms - ms * M)), 1e-13 * ms * max_abs(M)) << "s = " << s;
    }
    // Powers of two scale every intermediate exactly: bit-identical results.
    for (double s : {std::ldexp(1.0, -30), std::ldexp(1.0, 30)}) {
      const Eigen::MatrixXd Vs = s * m.V;
      EXPECT_EQ(max_abs(SpMat(bbw::cotmatrix(Vs, m.T) - std::pow(s, dim - 2) * L)), 0.0);
      EXPECT_EQ(max_abs(SpMat(bbw::massmatrix(Vs, m.T) - std::pow(s, dim) * M)), 0.0);
    }
  }
}

TEST(FemCotmatrix, RigidMotionInvariance) {
  unsigned seed = 11;
  for (const auto& [name, m] : generated_meshes()) {
    SCOPED_TRACE(name);
    const Eigen::MatrixXd R = bbw::testing::random_rotation(static_cast<int>(m.V.cols()), seed++);
    const Eigen::RowVectorXd t = Eigen::RowVectorXd::LinSpaced(m.V.cols(), 3.0, -40.0);
    const Eigen::MatrixXd Vm = (m.V * R.transpose()).rowwise() + t;
    const SpMat L = bbw::cotmatrix(m.V, m.T), Lm = bbw::cotmatrix(Vm, m.T);
    const SpMat M = bbw::massmatrix(m.V, m.T), Mm = bbw::massmatrix(Vm, m.T);
    EXPECT_LE(max_abs(SpMat(Lm - L)), 1e-9 * max_abs(L));
    EXPECT_LE(max_abs(SpMat(Mm - M)), 1e-9 * max_abs(M));
  }
}

// Reversing every element (all clockwise triangles, all negative tets) changes nothing.
TEST(FemCotmatrix, OrientationIndependent) {
  for (const auto& [name, m] : generated_meshes()) {
    SCOPED_TRACE(name);
    Eigen::MatrixXi flipped = m.T;
    flipped.col(0).swap(flipped.col(1));
    EXPECT_LT(bbw::simplex_measures(m.V, flipped).maxCoeff(), 0.0);
    // Equal up to the order in which corner contributions are summed.
    const SpMat L = bbw::cotmatrix(m.V, m.T), M = bbw::massmatrix(m.V, m.T);
    EXPECT_LE(max_abs(SpMat(bbw::cotmatrix(m.V, flipped) - L)), 1e-14 * max_abs(L));
    EXPECT_LE(max_abs(SpMat(bbw::massmatrix(m.V, flipped) - M)), 1e-14 * max_abs(M));
  }
}

TEST(FemCotmatrix, DegenerateElementThrowsInsteadOfNaN) {
  Eigen::MatrixXd V(3, 2);
  V << 0, 0, 1, 0, 2, 0;  // collinear
  const Eigen::MatrixXi T = (Eigen::MatrixXi(1, 3) << 0, 1, 2).finished();
  EXPECT_THROW((void)bbw::cotmatrix(V, T), bbw::InvalidInput);
  const SpMat M = bbw::massmatrix(V, T);  // zero area: zero (finite) masses
  EXPECT_TRUE(Eigen::MatrixXd(M).allFinite());
  Eigen::MatrixXd V3(4, 3);
  V3 << 0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0;  // flat tet
  const Eigen::MatrixXi T3 = (Eigen::MatrixXi(1, 4) << 0, 1, 2, 3).finished();
  EXPECT_THROW((void)bbw::cotmatrix(V3, T3), bbw::InvalidInput);
}

TEST(FemCotmatrix, BadShapesThrow) {
  const SimplexMesh m = bbw::testing::grid_2d(2, 2);
  Eigen::MatrixXi T = m.T;
  T(0, 0) = 99;
  EXPECT_THROW((void)bbw::cotmatrix(m.V, T), bbw::InvalidInput);
  EXPECT_THROW((void)bbw::massmatrix(m.V, T), bbw::InvalidInput);
  const Eigen::MatrixXi T4 = Eigen::MatrixXi::Zero(1, 4);
  EXPECT_THROW((void)bbw::cotmatrix(m.V, T4), bbw::InvalidInput);
  EXPECT_THROW((void)bbw::cotmatrix(Eigen::MatrixXd::Zero(3, 4), Eigen::MatrixXi::Zero(0, 5)),
               bbw::InvalidInput);
}

TEST(FemMassmatrix, DiagonalPositiveSumsToMeasure) {
  for (const auto& [name, m] : generated_meshes()) {
    SCOPED_TRACE(name);
    const SpMat M = bbw::massmatrix(m.V, m.T);
    for (int k = 0; k < M.outerSize(); ++k) {
      for (SpMat::InnerIterator it(M, k); it; ++it) {
        if (it.row() != it.col()) {
          EXPECT_EQ(it.value(), 0.0);
        }
      }
    }
    const Eigen::VectorXd d = M.diagonal();
    EXPECT_GT(d.minCoeff(), 0.0);
    EXPECT_NEAR(d.sum(), total_measure(m), 1e-13 * total_measure(m));
  }
}

TEST(FemMassmatrix, EquilateralTriangleAndRegularTet) {
  const double a = 2.0;
  const Eigen::MatrixXd M2 =
      bbw::massmatrix(equilateral_triangle(a), (Eigen::MatrixXi(1, 3) << 0, 1, 2).finished());
  const double area = std::sqrt(3.0) / 4 * a * a;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(M2(i, i), area / 3, 1e-15);
  const Eigen::MatrixXd M3 =
      bbw::massmatrix(regular_tet(a), (Eigen::MatrixXi(1, 4) << 0, 1, 2, 3).finished());
  const double volume = a * a * a / (6 * std::sqrt(2.0));
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(M3(i, i), volume / 4, 1e-15);
}

TEST(FemMassmatrix, ObtuseAndRightTriangles) {
  const Eigen::MatrixXi T = (Eigen::MatrixXi(1, 3) << 0, 1, 2).finished();
  Eigen::MatrixXd V(3, 2);
  V << 0, 0, 2, 0, 1, 0.2;  // obtuse at corner 2, area 0.2
  Eigen::MatrixXd M = bbw::massmatrix(V, T);
  EXPECT_NEAR(M(0, 0), 0.05, 1e-16);
  EXPECT_NEAR(M(1, 1), 0.05, 1e-16);
  EXPECT_NEAR(M(2, 2), 0.1, 1e-16);
  V << 0, 0, 1, 0, 0, 1;  // right angle at corner 0: circumcentre on the hypotenuse
  M = bbw::massmatrix(V, T);
  EXPECT_NEAR(M(0, 0), 0.25, 1e-16);
  EXPECT_NEAR(M(1, 1), 0.125, 1e-16);
  EXPECT_NEAR(M(2, 2), 0.125, 1e-16);
}

// Meyer et al.'s Voronoi area 1/8 (|e_ij|^2 cot k + |e_ik|^2 cot j) on acute triangles.
TEST(FemMassmatrix, MatchesMeyerFormulaOnAcuteTriangles) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  const Eigen::MatrixXi T = (Eigen::MatrixXi(1, 3) << 0, 1, 2).finished();
  int tested = 0;
  while (tested < 30) {
    Eigen::MatrixXd V(3, 2);
    for (Eigen::Index i = 0; i < V.size(); ++i) V.data()[i] = u(rng);
    bool acute = true;
    for (int i = 0; i < 3; ++i) {
      acute &= (V.row((i + 1) % 3) - V.row(i)).dot(V.row((i + 2) % 3) - V.row(i)) > 0.05;
    }
    if (!acute) continue;
    ++tested;
    const Eigen::MatrixXd M = bbw::massmatrix(V, T);
    for (int i = 0; i < 3; ++i) {
      const int j = (i + 1) % 3, k = (i + 2) % 3;
      auto cot_at = [&](int c, int p, int q) {
        return cot_angle((V.row(p) - V.row(c)).transpose(), (V.row(q) - V.row(c)).transpose());
      };
      const double expected = ((V.row(j) - V.row(i)).squaredNorm() * cot_at(k, i, j) +
                               (V.row(k) - V.row(i)).squaredNorm() * cot_at(j, i, k)) /
                              8.0;
      EXPECT_NEAR(M(i, i), expected, 1e-12);
    }
  }
}

// A thin slab extruded from a 2D grid: volume is area times thickness and the Dirichlet
// energy of a function linear in (x, y) is thickness times the 2D energy.
TEST(FemCotmatrix, ThinSlabMatches2D) {
  const SimplexMesh m2 = bbw::testing::perturbed(bbw::testing::grid_2d(6, 5), 0.02, 9);
  const double h = 1e-3;
  const SimplexMesh m3 = bbw::testing::extrude(m2, h);
  const Eigen::Vector2d g(0.7, -0.4);
  const Eigen::VectorXd u2 = m2.V * g;
  const Eigen::VectorXd u3 = m3.V.leftCols(2) * g;
  const double e2 = -u2.dot(bbw::cotmatrix(m2.V, m2.T) * u2);
  const double e3 = -u3.dot(bbw::cotmatrix(m3.V, m3.T) * u3);
  EXPECT_NEAR(e3, h * e2, 1e-10 * h * e2);
  const double m2sum = bbw::massmatrix(m2.V, m2.T).sum();
  EXPECT_NEAR(bbw::massmatrix(m3.V, m3.T).sum(), h * m2sum, 1e-12 * h * m2sum);
}

TEST(FemBilaplacian, SymmetricNullspacePositiveSemidefinite) {
  std::mt19937 rng(13);
  std::normal_distribution<double> g;
  for (const auto& [name, m] : generated_meshes()) {
    SCOPED_TRACE(name);
    const SpMat L = bbw::cotmatrix(m.V, m.T);
    const SpMat M = bbw::massmatrix(m.V, m.T);
    const SpMat Q = bbw::bilaplacian(L, M);
    const double scale = max_abs(Q);
    EXPECT_EQ(max_abs(SpMat(Q - SpMat(Q.transpose()))), 0.0);
    EXPECT_LE((Q * Eigen::VectorXd::Ones(Q.cols())).cwiseAbs().maxCoeff(), 1e-12 * scale);
    for (int trial = 0; trial < 10; ++trial) {
      Eigen::VectorXd v(Q.cols());
      for (Eigen::Index i = 0; i < v.size(); ++i) v(i) = g(rng);
      EXPECT_GE(v.dot(Q * v), -1e-12 * scale * v.squaredNorm());
    }
    // Against the dense product.
    const Eigen::MatrixXd Ld = L, Md = M;
    const Eigen::MatrixXd Qd = Ld * Md.diagonal().cwiseInverse().asDiagonal() * Ld;
    EXPECT_LE((Eigen::MatrixXd(Q) - Qd).cwiseAbs().maxCoeff(), 1e-12 * scale);
  }
}

TEST(FemBilaplacian, UnreferencedVertexIsHarmless) {
  SimplexMesh m = bbw::testing::grid_2d(3, 3);
  m.V.conservativeResize(m.V.rows() + 1, Eigen::NoChange);
  m.V.bottomRows(1) << 5.0, 5.0;
  const SpMat L = bbw::cotmatrix(m.V, m.T);
  const SpMat M = bbw::massmatrix(m.V, m.T);
  EXPECT_EQ(M.coeff(m.V.rows() - 1, m.V.rows() - 1), 0.0);
  const SpMat Q = bbw::bilaplacian(L, M);
  EXPECT_TRUE(Eigen::MatrixXd(Q).allFinite());
  EXPECT_EQ(Eigen::MatrixXd(Q).row(m.V.rows() - 1).cwiseAbs().maxCoeff(), 0.0);
}

TEST(FemBilaplacian, RejectsBadMass) {
  const SimplexMesh m = bbw::testing::grid_2d(3, 3);
  const SpMat L = bbw::cotmatrix(m.V, m.T);
  SpMat M = bbw::massmatrix(m.V, m.T);
  SpMat notdiag = M;
  notdiag.coeffRef(0, 1) = 0.1;
  EXPECT_THROW((void)bbw::bilaplacian(L, notdiag), bbw::InvalidInput);
  SpMat zero = M;
  zero.coeffRef(4, 4) = 0.0;
  EXPECT_THROW((void)bbw::bilaplacian(L, zero), bbw::InvalidInput);
  EXPECT_THROW((void)bbw::bilaplacian(L, SpMat(3, 3)), bbw::InvalidInput);
}

TEST(FemSimplexMeasures, SignedAreasAndVolumes) {
  const Eigen::MatrixXi T2 = (Eigen::MatrixXi(2, 3) << 0, 1, 2, 0, 2, 1).finished();
  Eigen::MatrixXd V2(3, 2);
  V2 << 0, 0, 2, 0, 0, 3;
  const Eigen::VectorXd a = bbw::simplex_measures(V2, T2);
  EXPECT_DOUBLE_EQ(a(0), 3.0);
  EXPECT_DOUBLE_EQ(a(1), -3.0);
  Eigen::MatrixXd V3(4, 3);
  V3 << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  const Eigen::MatrixXi T3 = (Eigen::MatrixXi(2, 4) << 0, 1, 2, 3, 1, 0, 2, 3).finished();
  const Eigen::VectorXd v = bbw::simplex_measures(V3, T3);
  // libigl's volume: -(a-d).((b-d)x(c-d))/6, positive for this corner order.
  const Eigen::Vector3d pa = V3.row(0), pb = V3.row(1), pc = V3.row(2), pd = V3.row(3);
  EXPECT_DOUBLE_EQ(v(0), -(pa - pd).dot((pb - pd).cross(pc - pd)) / 6.0);
  EXPECT_DOUBLE_EQ(v(0), 1.0 / 6.0);
  EXPECT_DOUBLE_EQ(v(1), -1.0 / 6.0);
  const SimplexMesh cube = bbw::testing::cube_tets(2, 3.0);
  const Eigen::VectorXd vols = bbw::simplex_measures(cube.V, cube.T);
  EXPECT_GT(vols.minCoeff(), 0.0);
  EXPECT_NEAR(vols.sum(), 27.0, 1e-12);
}

}  // namespace
