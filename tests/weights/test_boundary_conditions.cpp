// Boundary conditions from handles: points, bones, cage edges and triangles, every error
// path, scale independence, the spatial grid against brute force, and the shared hand rig.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <array>
#include <filesystem>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "bbw/boundary_conditions.hpp"
#include "bbw/error.hpp"
#include "bbw/handles.hpp"
#include "bbw/io.hpp"
#include "fem/test_meshes.hpp"

namespace {

using bbw::testing::SimplexMesh;

// Handles with the given positions; P, BE, CE, CF filled by the caller.
bbw::Handles handles_at(const Eigen::MatrixXd& C) {
  bbw::Handles H;
  H.C = C;
  H.P.resize(0);
  H.BE.resize(0, 2);
  H.CE.resize(0, 2);
  H.CF.resize(0, 3);
  H.PE.resize(0, 2);
  return H;
}

Eigen::VectorXi iota(int n) {
  return Eigen::VectorXi::LinSpaced(n, 0, n - 1);
}

// Index of the vertex of V at position p (exactly), or -1.
int vertex_at(const Eigen::MatrixXd& V, const Eigen::RowVectorXd& p) {
  for (int i = 0; i < V.rows(); ++i) {
    if ((V.row(i) - p).norm() < 1e-12 * (1 + p.norm())) return i;
  }
  return -1;
}

// Row of bc for vertex v (fails the test when v is not constrained).
Eigen::RowVectorXd row_of(const bbw::BoundaryConditions& bc, int v) {
  for (int r = 0; r < bc.b.size(); ++r) {
    if (bc.b(r) == v) return bc.bc.row(r);
  }
  ADD_FAILURE() << "vertex " << v << " is not constrained";
  return Eigen::RowVectorXd::Zero(bc.bc.cols());
}

void expect_well_formed(const bbw::BoundaryConditions& bc, int num_weights) {
  ASSERT_EQ(bc.bc.rows(), bc.b.size());
  ASSERT_EQ(bc.bc.cols(), num_weights);
  for (int r = 1; r < bc.b.size(); ++r) EXPECT_LT(bc.b(r - 1), bc.b(r)) << "b sorted unique";
  for (int r = 0; r < bc.b.size(); ++r) {
    EXPECT_NEAR(bc.bc.row(r).sum(), 1.0, 1e-12) << "row " << r;
    EXPECT_GE(bc.bc.row(r).minCoeff(), -1e-12);
  }
}

// The InvalidInput message of boundary_conditions, or "" when it succeeds.
std::string bc_error(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T, const bbw::Handles& H,
                     double rel_tol = 1e-6) {
  try {
    (void)bbw::boundary_conditions(V, T, H, rel_tol);
  } catch (const bbw::InvalidInput& e) {
    return e.what();
  }
  return "";
}

#define EXPECT_CONTAINS(haystack, needle) \
  EXPECT_NE(std::string(haystack).find(needle), std::string::npos) << (haystack)

TEST(BoundaryConditionsPoints, ExactVerticesGiveIdentityRows) {
  const SimplexMesh m = bbw::testing::grid_2d(10, 10);
  Eigen::MatrixXd C(3, 2);
  C << 0.3, 0.4, 0.0, 1.0, 0.9, 0.1;
  bbw::Handles H = handles_at(C);
  H.P = iota(3);
  const auto bc = bbw::boundary_conditions(m.V, m.T, H);
  expect_well_formed(bc, 3);
  ASSERT_EQ(bc.b.size(), 3);
  for (int j = 0; j < 3; ++j) {
    const int v = vertex_at(m.V, C.row(j));
    ASSERT_GE(v, 0);
    Eigen::RowVectorXd expected = Eigen::RowVectorXd::Zero(3);
    expected(j) = 1.0;
    EXPECT_EQ(row_of(bc, v), expected);
  }
}

TEST(BoundaryConditionsPoints, WithinToleranceSnapsOutsideFailsNamingHandle) {
  const SimplexMesh m = bbw::testing::grid_2d(10, 10);
  const double diag = std::sqrt(2.0);
  Eigen::MatrixXd C(2, 2);
  C << 0.3 + 0.5e-6 * diag, 0.4, 0.7, 0.7;
  bbw::Handles H = handles_at(C);
  H.P = iota(2);
  H.names = {"thumb", "index"};
  const auto bc = bbw::boundary_conditions(m.V, m.T, H);
  EXPECT_EQ(bc.b(0), vertex_at(m.V, Eigen::RowVector2d(0.3, 0.4)));

  H.C(0, 0) = 0.3 + 0.01;  // 0.01 away, tolerance 1.4e-6
  const std::string msg = bc_error(m.V, m.T, H);
  EXPECT_CONTAINS(msg, H.describe(0));
  EXPECT_CONTAINS(msg, "0.01");       // the distance to the nearest vertex
  EXPECT_CONTAINS(msg, "tolerance");  // and the tolerance
  // A larger tolerance accepts it.
  EXPECT_EQ(bc_error(m.V, m.T, H, 0.02), "");
  // Far outside the domain.
  H.C.row(0) << 5.0, 5.0;
  EXPECT_CONTAINS(bc_error(m.V, m.T, H), H.describe(0));
}

TEST(BoundaryConditionsPoints, CoincidentHandlesFail) {
  const SimplexMesh m = bbw::testing::grid_2d(6, 6);
  Eigen::MatrixXd C(3, 2);
  C << 0.5, 0.5, 0.5, 0.5, 0.0, 0.0;
  bbw::Handles H = handles_at(C);
  H.P = iota(3);
  const std::string msg = bc_error(m.V, m.T, H);
  EXPECT_CONTAINS(msg, H.describe(0));
  EXPECT_CONTAINS(msg, "coincident");
  // Two handle vertices (different C rows) that resolve to the same domain vertex.
  H.C.row(1) << 0.5 + 1e-9, 0.5;
  EXPECT_CONTAINS(bc_error(m.V, m.T, H), "coincident");
}

TEST(BoundaryConditionsPoints, SingleHandleHasNoZero) {
  const SimplexMesh m = bbw::testing::grid_2d(4, 4);
  bbw::Handles H = handles_at((Eigen::MatrixXd(1, 2) << 0.5, 0.5).finished());
  H.P = iota(1);
  EXPECT_CONTAINS(bc_error(m.V, m.T, H), H.describe(0));
}

TEST(BoundaryConditionsPoints, ScaledMeshesStillMatchExactVertices) {
  for (double s : {1e-6, 1e6}) {
    SimplexMesh m = bbw::testing::perturbed(bbw::testing::grid_2d(12, 9), 0.01, 3);
    m.V *= s;
    m.V.rowwise() += Eigen::RowVector2d(3.0 * s, -7.0 * s);
    bbw::Handles H = handles_at(m.V(Eigen::seq(5, 40, 7), Eigen::all));
    H.P = iota(static_cast<int>(H.C.rows()));
    const auto bc = bbw::boundary_conditions(m.V, m.T, H);
    expect_well_formed(bc, static_cast<int>(H.C.rows()));
    EXPECT_EQ(bc.b, Eigen::VectorXi(Eigen::VectorXi::LinSpaced(6, 5, 40)));
    // A bone between two vertices along a grid row, at this scale too.
    SimplexMesh g = bbw::testing::grid_2d(8, 8);
    g.V *= s;
    bbw::Handles B = handles_at((Eigen::MatrixXd(3, 2) << 0, 0.5 * s, s, 0.5 * s, 0, 0).finished());
    B.P = (Eigen::VectorXi(1) << 2).finished();
    B.BE = (Eigen::MatrixXi(1, 2) << 0, 1).finished();
    const auto bb = bbw::boundary_conditions(g.V, g.T, B);
    EXPECT_EQ(bb.b.size(), 9 + 1) << "s = " << s;
  }
}

TEST(BoundaryConditionsBones, SharedJointSplitsEvenly) {
  const SimplexMesh m = bbw::testing::grid_2d(8, 8);
  Eigen::MatrixXd C(4, 2);
  C << 0.25, 0.5, 0.5, 0.5, 0.5, 0.75, 1.0, 0.0;
  bbw::Handles H = handles_at(C);
  H.P = (Eigen::VectorXi(1) << 3).finished();               // weight 0: a point handle
  H.BE = (Eigen::MatrixXi(2, 2) << 0, 1, 1, 2).finished();  // weights 1, 2
  const auto bc = bbw::boundary_conditions(m.V, m.T, H);
  expect_well_formed(bc, 3);
  ASSERT_EQ(bc.b.size(), 1 + 5);  // 3 vertices per bone, the joint shared
  auto at = [&](double x, double y) {
    return row_of(bc, vertex_at(m.V, Eigen::RowVector2d(x, y)));
  };
  EXPECT_EQ(at(0.25, 0.5), Eigen::RowVector3d(0, 1, 0));
  EXPECT_EQ(at(0.375, 0.5), Eigen::RowVector3d(0, 1, 0));
  EXPECT_EQ(at(0.5, 0.5), Eigen::RowVector3d(0, 0.5, 0.5));
  EXPECT_EQ(at(0.5, 0.625), Eigen::RowVector3d(0, 0, 1));
  EXPECT_EQ(at(0.5, 0.75), Eigen::RowVector3d(0, 0, 1));
  EXPECT_EQ(at(1.0, 0.0), Eigen::RowVector3d(1, 0, 0));
}

TEST(BoundaryConditionsBones, DiagonalBoneAndBone3D) {
  // The grid's diagonals are mesh edges: a diagonal bone hits every vertex on it.
  const SimplexMesh m = bbw::testing::grid_2d(8, 8);
  bbw::Handles H =
      handles_at((Eigen::MatrixXd(3, 2) << 0.125, 0.125, 0.875, 0.875, 1, 0).finished());
  H.P = (Eigen::VectorXi(1) << 2).finished();
  H.BE = (Eigen::MatrixXi(1, 2) << 0, 1).finished();
  auto bc = bbw::boundary_conditions(m.V, m.T, H);
  expect_well_formed(bc, 2);
  EXPECT_EQ(bc.b.size(), 7 + 1);
  EXPECT_EQ(bc.bc.col(1).sum(), 7.0);

  const SimplexMesh cube = bbw::testing::cube_tets(4);
  bbw::Handles H3 =
      handles_at((Eigen::MatrixXd(3, 3) << 0.25, 0.5, 0, 0.25, 0.5, 1, 1, 1, 1).finished());
  H3.P = (Eigen::VectorXi(1) << 2).finished();
  H3.BE = (Eigen::MatrixXi(1, 2) << 0, 1).finished();
  bc = bbw::boundary_conditions(cube.V, cube.T, H3);
  expect_well_formed(bc, 2);
  EXPECT_EQ(bc.b.size(), 5 + 1);
}

TEST(BoundaryConditionsBones, ErrorsNameTheBone) {
  const SimplexMesh m = bbw::testing::grid_2d(8, 8);
  Eigen::MatrixXd C(4, 2);
  C << 0.25, 0.5, 0.25, 0.5, 0.0, 0.0, 1.0, 1.0;
  bbw::Handles H = handles_at(C);
  H.BE = (Eigen::MatrixXi(2, 2) << 2, 3, 0, 1).finished();
  std::string msg = bc_error(m.V, m.T, H);
  EXPECT_CONTAINS(msg, H.describe(1));
  EXPECT_CONTAINS(msg, "zero length");
  // A bone outside the domain.
  H.C.row(0) << 2.0, 2.0;
  H.C.row(1) << 3.0, 2.0;
  msg = bc_error(m.V, m.T, H);
  EXPECT_CONTAINS(msg, H.describe(1));
  EXPECT_CONTAINS(msg, "no domain vertex");
  // Out-of-range joint index.
  H.BE(1, 1) = 9;
  EXPECT_CONTAINS(bc_error(m.V, m.T, H), H.describe(1));
}

TEST(BoundaryConditionsCage, EdgeIsLinear) {
  const SimplexMesh m = bbw::testing::grid_2d(8, 8);
  Eigen::MatrixXd C(3, 2);
  C << 0.25, 0.25, 0.75, 0.25, 0.5, 1.0;
  bbw::Handles H = handles_at(C);
  H.P = iota(3);
  H.CE = (Eigen::MatrixXi(1, 2) << 0, 1).finished();
  auto bc = bbw::boundary_conditions(m.V, m.T, H);
  expect_well_formed(bc, 3);
  ASSERT_EQ(bc.b.size(), 5 + 1);
  for (int k = 0; k <= 4; ++k) {
    const double t = k / 4.0;
    const Eigen::RowVectorXd r =
        row_of(bc, vertex_at(m.V, Eigen::RowVector2d(0.25 + 0.5 * t, 0.25)));
    EXPECT_NEAR(r(0), 1 - t, 1e-15);
    EXPECT_NEAR(r(1), t, 1e-15);
    EXPECT_EQ(r(2), 0.0);
  }
  // Listing the edge twice, once reversed, changes nothing (identical claims count once).
  H.CE = (Eigen::MatrixXi(2, 2) << 0, 1, 1, 0).finished();
  const auto bc2 = bbw::boundary_conditions(m.V, m.T, H);
  EXPECT_EQ(bc2.b, bc.b);
  EXPECT_LE((bc2.bc - bc.bc).cwiseAbs().maxCoeff(), 1e-12);
  // A cage edge must join point handles.
  H.P = (Eigen::VectorXi(2) << 0, 2).finished();
  H.CE = (Eigen::MatrixXi(1, 2) << 0, 1).finished();
  EXPECT_CONTAINS(bc_error(m.V, m.T, H), "cage edge 0");
}

TEST(BoundaryConditionsCage, TriangleIsBarycentric3D) {
  const SimplexMesh m = bbw::testing::cube_tets(4);
  Eigen::MatrixXd C(4, 3);
  C << 0, 0, 0.5, 1, 0, 0.5, 0, 1, 0.5, 1, 1, 1;
  bbw::Handles H = handles_at(C);
  H.P = iota(4);
  H.CF = (Eigen::MatrixXi(1, 3) << 0, 1, 2).finished();
  auto check = [&](const bbw::BoundaryConditions& bc) {
    expect_well_formed(bc, 4);
    ASSERT_EQ(bc.b.size(), 15 + 1);  // grid points (i/4, j/4, 1/2) with i + j <= 4
    for (int i = 0; i <= 4; ++i) {
      for (int j = 0; i + j <= 4; ++j) {
        const double x = i / 4.0, y = j / 4.0;
        const Eigen::RowVectorXd r = row_of(bc, vertex_at(m.V, Eigen::RowVector3d(x, y, 0.5)));
        EXPECT_NEAR(r(0), 1 - x - y, 1e-14);
        EXPECT_NEAR(r(1), x, 1e-14);
        EXPECT_NEAR(r(2), y, 1e-14);
        EXPECT_EQ(r(3), 0.0);
      }
    }
  };
  check(bbw::boundary_conditions(m.V, m.T, H));
  // With the triangle's edges also listed as cage edges: the same values.
  H.CE = (Eigen::MatrixXi(3, 2) << 0, 1, 1, 2, 2, 0).finished();
  check(bbw::boundary_conditions(m.V, m.T, H));
  // Degenerate cage triangle.
  H.CE.resize(0, 2);
  H.C.row(2) << 0.5, 0, 0.5;
  EXPECT_CONTAINS(bc_error(m.V, m.T, H), "cage triangle 0");
}

TEST(BoundaryConditionsInput, RejectsMismatchedOrEmptyInput) {
  const SimplexMesh m = bbw::testing::grid_2d(4, 4);
  bbw::Handles H = handles_at((Eigen::MatrixXd(2, 3) << 0, 0, 0, 1, 1, 0).finished());
  H.P = iota(2);
  EXPECT_NE(bc_error(m.V, m.T, H), "");  // 3D handles, 2D domain
  bbw::Handles empty = handles_at(Eigen::MatrixXd(0, 2));
  EXPECT_NE(bc_error(m.V, m.T, empty), "");
  bbw::Handles ok = handles_at((Eigen::MatrixXd(2, 2) << 0, 0, 1, 1).finished());
  ok.P = iota(2);
  EXPECT_EQ(bc_error(m.V, m.T, ok), "");
  EXPECT_NE(bc_error(m.V, m.T, ok, -1.0), "");
  EXPECT_NE(bc_error(m.V, Eigen::MatrixXi(0, 3), ok), "");
  ok.P(1) = 5;
  EXPECT_CONTAINS(bc_error(m.V, m.T, ok), ok.describe(1));
}

// The grid queries against brute force on a perturbed mesh with generous tolerances, so
// bones and points claim many vertices in many cells.
TEST(BoundaryConditionsGrid, MatchesBruteForce) {
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> u(0.05, 0.95);
  for (int dim : {2, 3}) {
    const SimplexMesh m = dim == 2
                              ? bbw::testing::perturbed(bbw::testing::grid_2d(30, 30), 0.005, 5)
                              : bbw::testing::perturbed(bbw::testing::cube_tets(8), 0.02, 6);
    const double rel_tol = dim == 2 ? 0.01 : 0.05;
    const double tol = rel_tol * (m.V.colwise().maxCoeff() - m.V.colwise().minCoeff()).norm();
    int compared = 0;
    for (int trial = 0; trial < 8; ++trial) {
      Eigen::MatrixXd C(4, dim);
      for (Eigen::Index i = 0; i < C.size(); ++i) C.data()[i] = u(rng);
      C.row(0) = m.V.row(trial * 7 + 3);  // the point handle sits on a vertex
      bbw::Handles H = handles_at(C);
      H.P = (Eigen::VectorXi(1) << 0).finished();
      H.BE = (Eigen::MatrixXi(2, 2) << 1, 2, 2, 3).finished();
      std::set<int> expected;
      std::array<int, 2> on_bone{0, 0};
      bool point_on_bone = false;
      for (int v = 0; v < m.V.rows(); ++v) {
        if ((m.V.row(v) - C.row(0)).norm() < 1e-15) expected.insert(v);
        for (int e = 0; e < 2; ++e) {
          const Eigen::RowVectorXd a = C.row(H.BE(e, 0)), d = C.row(H.BE(e, 1)) - a;
          const double t = std::clamp((m.V.row(v) - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
          if ((m.V.row(v) - (a + t * d)).norm() <= tol) {
            expected.insert(v);
            ++on_bone[e];
            point_on_bone |= v == trial * 7 + 3;
          }
        }
      }
      // The point handle's vertex on a bone would leave the point's weight without a 1.
      if (point_on_bone) continue;
      if (on_bone[0] == 0 || on_bone[1] == 0) {
        EXPECT_CONTAINS(bc_error(m.V, m.T, H, rel_tol), "no domain vertex lies on it");
        continue;
      }
      ++compared;
      const auto bc = bbw::boundary_conditions(m.V, m.T, H, rel_tol);
      expect_well_formed(bc, 3);
      const std::set<int> got(bc.b.data(), bc.b.data() + bc.b.size());
      EXPECT_EQ(got, expected) << dim << "D trial " << trial;
    }
    EXPECT_GE(compared, 4) << dim << "D";
  }
}

// Distance from x to triangle (a, b, c), computed independently of the library: the plane
// distance when the projection is inside, else the nearest edge.
double triangle_distance(const Eigen::Vector3d& x, const Eigen::Vector3d& a,
                         const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
  const Eigen::Vector3d p = x - n * n.dot(x - a);
  const double area = (b - a).cross(c - a).dot(n);
  const double wa = (b - p).cross(c - p).dot(n) / area, wb = (c - p).cross(a - p).dot(n) / area;
  if (wa >= 0 && wb >= 0 && wa + wb <= 1) return std::abs(n.dot(x - a));
  auto seg = [&](const Eigen::Vector3d& s, const Eigen::Vector3d& e) {
    const double t = std::clamp((x - s).dot(e - s) / (e - s).squaredNorm(), 0.0, 1.0);
    return (x - (s + t * (e - s))).norm();
  };
  return std::min({seg(a, b), seg(b, c), seg(c, a)});
}

TEST(BoundaryConditionsGrid, CageTriangleMatchesBruteForce) {
  const SimplexMesh m = bbw::testing::perturbed(bbw::testing::cube_tets(10), 0.02, 8);
  const double rel_tol = 0.02;
  const double tol = rel_tol * (m.V.colwise().maxCoeff() - m.V.colwise().minCoeff()).norm();
  std::mt19937 rng(4);
  std::uniform_int_distribution<int> pick(0, static_cast<int>(m.V.rows()) - 1);
  for (int trial = 0; trial < 6; ++trial) {
    Eigen::MatrixXd C(3, 3);
    for (int k = 0; k < 3; ++k) C.row(k) = m.V.row(pick(rng));
    bbw::Handles H = handles_at(C);
    H.P = iota(3);
    H.CF = (Eigen::MatrixXi(1, 3) << 0, 1, 2).finished();
    const auto bc = bbw::boundary_conditions(m.V, m.T, H, rel_tol);
    expect_well_formed(bc, 3);
    std::set<int> expected;
    for (int v = 0; v < m.V.rows(); ++v) {
      if (triangle_distance(m.V.row(v), C.row(0), C.row(1), C.row(2)) <= tol) expected.insert(v);
    }
    EXPECT_EQ(std::set<int>(bc.b.data(), bc.b.data() + bc.b.size()), expected) << trial;
    // The values reproduce each claimed vertex's position (linear precision) up to tol.
    for (int r = 0; r < bc.b.size(); ++r) {
      const Eigen::RowVector3d x = bc.bc.row(r) * C;
      EXPECT_LE((x - m.V.row(bc.b(r))).norm(), tol * (1 + 1e-9)) << trial;
    }
  }
}

// The shared hand: a tet mesh with its 20 bones embedded.
TEST(BoundaryConditionsHand, BonesHitTheEmbeddedVertices) {
  const std::filesystem::path data = BBW_SHARED_DATA;
  if (!std::filesystem::exists(data / "rigs/hand.mesh")) {
    GTEST_SKIP() << "shared data not found at " << data;
  }
  const bbw::TetMesh hand = bbw::read_tet_mesh((data / "rigs/hand.mesh").string());
  const bbw::Handles H = bbw::read_tgf((data / "rigs/hand.tgf").string());
  ASSERT_EQ(H.BE.rows(), 20);
  ASSERT_EQ(H.P.size(), 0);
  const auto bc = bbw::boundary_conditions(hand.V, hand.T, H);
  expect_well_formed(bc, 20);
  // The data README: 221 of the hand's vertices lie on the bones. Each bone carries 12
  // (its two joints and 10 between), 240 claims; the 21 joints are all vertices and a
  // joint of k bones is claimed k times: 240 - (2 * 20 - 21) = 221.
  EXPECT_EQ(bc.b.size(), 221);
  std::vector<int> degree(static_cast<size_t>(H.C.rows()), 0);
  for (int i = 0; i < H.BE.rows(); ++i) {
    ++degree[static_cast<size_t>(H.BE(i, 0))];
    ++degree[static_cast<size_t>(H.BE(i, 1))];
  }
  for (int j = 0; j < 20; ++j) {
    EXPECT_EQ((bc.bc.col(j).array() > 0).count(), 12) << H.describe(j);
    EXPECT_EQ(bc.bc.col(j).maxCoeff(), 1.0) << H.describe(j);
  }
  // A joint shared by k bones gets 1/k for each (14 joints of 2 bones, the palm's of 6).
  int shared = 0;
  for (int c = 0; c < H.C.rows(); ++c) {
    const int v = vertex_at(hand.V, H.C.row(c));
    ASSERT_GE(v, 0) << "joint " << c << " is a mesh vertex";
    const Eigen::RowVectorXd r = row_of(bc, v);
    EXPECT_NEAR(r.maxCoeff(), 1.0 / degree[static_cast<size_t>(c)], 1e-15) << "joint " << c;
    EXPECT_EQ((r.array() > 0).count(), degree[static_cast<size_t>(c)]) << "joint " << c;
    shared += degree[static_cast<size_t>(c)] > 1;
  }
  EXPECT_EQ(shared, 15);
  // The bones are embedded to rounding: tolerances from 1e-12 to 1e-3 agree.
  EXPECT_EQ(bbw::boundary_conditions(hand.V, hand.T, H, 1e-12).b, bc.b);
  EXPECT_EQ(bbw::boundary_conditions(hand.V, hand.T, H, 1e-3).b, bc.b);
}

// Point handles given both as positions (TGF) and as vertex indices (DMAT): they agree.
TEST(BoundaryConditionsRealPoints, PositionsMatchListedVertices) {
  const std::filesystem::path data = BBW_SHARED_DATA;
  int tested = 0;
  for (const auto& [mesh, tgf, dmat] :
       {std::array<const char*, 3>{"planar/circle.obj", "planar/circle-points.tgf",
                                   "planar/circle-handles.dmat"},
        std::array<const char*, 3>{"tet/armadillo-120k.mesh", "tet/armadillo-120k-points.tgf",
                                   "tet/armadillo-120k-handles.dmat"}}) {
    if (!std::filesystem::exists(data / mesh)) continue;
    SCOPED_TRACE(mesh);
    ++tested;
    const bbw::DomainFile d = bbw::read_domain((data / mesh).string());
    const bbw::Handles H =
        bbw::handles_for_dim(bbw::read_tgf((data / tgf).string()), d.domain.dim(), d.plane_z);
    const Eigen::MatrixXd listed = bbw::read_dmat((data / dmat).string());
    ASSERT_EQ(listed.size(), H.num_weights());
    const auto bc = bbw::boundary_conditions(d.domain.V, d.domain.T, H);
    expect_well_formed(bc, H.num_weights());
    ASSERT_EQ(bc.b.size(), H.num_weights());
    for (int j = 0; j < H.num_weights(); ++j) {
      const int v = static_cast<int>(listed(j));
      EXPECT_EQ(row_of(bc, v)(j), 1.0) << H.describe(j) << " at vertex " << v;
    }
  }
  if (tested == 0) GTEST_SKIP() << "shared data not found at " << data;
}

}  // namespace
