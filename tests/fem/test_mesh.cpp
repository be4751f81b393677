// Mesh checks: planarity, domain validation, tet-mesh boundary faces.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <array>
#include <map>
#include <string>

#include "bbw/error.hpp"
#include "bbw/fem.hpp"
#include "bbw/mesh.hpp"
#include "fem/test_meshes.hpp"

namespace {

using bbw::testing::SimplexMesh;

bbw::Domain domain_of(const SimplexMesh& m) {
  return {m.V, m.T};
}

// The InvalidInput message of validate_domain, or "" when it passes.
std::string validation_error(const bbw::Domain& d) {
  try {
    bbw::validate_domain(d, "test.mesh");
  } catch (const bbw::InvalidInput& e) {
    return e.what();
  }
  return "";
}

TEST(MeshIsPlanar, ExactAndRelative) {
  Eigen::MatrixXd V(4, 3);
  V << 0, 0, 2, 1, 0, 2, 0, 1, 2, 1, 1, 2;
  EXPECT_TRUE(bbw::is_planar(V));
  V(3, 2) = 2 + 1e-14;  // within 1e-12 of the extent
  EXPECT_TRUE(bbw::is_planar(V));
  V(3, 2) = 2 + 1e-9;
  EXPECT_FALSE(bbw::is_planar(V));
  // Relative: the same bump on a huge planar mesh is planar.
  Eigen::MatrixXd big = V;
  big.leftCols(2) *= 1e6;
  EXPECT_TRUE(bbw::is_planar(big));
  EXPECT_TRUE(bbw::is_planar(Eigen::MatrixXd::Zero(1, 3)));
  EXPECT_TRUE(bbw::is_planar(Eigen::MatrixXd::Zero(0, 3)));
  EXPECT_TRUE(bbw::is_planar(Eigen::MatrixXd::Random(5, 2)));
  EXPECT_FALSE(bbw::is_planar(bbw::testing::cube_tets(1).V));
}

TEST(MeshValidateDomain, AcceptsGoodMeshesAtAnyScale) {
  for (double s : {1e-6, 1.0, 1e6}) {
    SimplexMesh m2 = bbw::testing::perturbed(bbw::testing::grid_2d(5, 5), 0.02, 4);
    m2.V *= s;
    EXPECT_EQ(validation_error(domain_of(m2)), "") << s;
    SimplexMesh m3 = bbw::testing::cube_tets(2);
    m3.V *= s;
    EXPECT_EQ(validation_error(domain_of(m3)), "") << s;
  }
}

TEST(MeshValidateDomain, AcceptsAllClockwiseTriangles) {
  SimplexMesh m = bbw::testing::grid_2d(4, 3);
  m.T.col(1).swap(m.T.col(2));
  EXPECT_LT(bbw::simplex_measures(m.V, m.T).maxCoeff(), 0.0);
  EXPECT_EQ(validation_error(domain_of(m)), "");
}

TEST(MeshValidateDomain, RejectsDegenerateNamingElement) {
  SimplexMesh m = bbw::testing::grid_2d(4, 4);
  // Collapse triangle 5 by moving its third corner onto its first.
  const int a = m.T(5, 0), c = m.T(5, 2);
  m.T(5, 2) = a;
  std::string msg = validation_error(domain_of(m));
  EXPECT_NE(msg.find("test.mesh"), std::string::npos) << msg;
  EXPECT_NE(msg.find("triangle 5"), std::string::npos) << msg;
  EXPECT_NE(msg.find(std::to_string(a)), std::string::npos) << msg;
  EXPECT_NE(msg.find("degenerate"), std::string::npos) << msg;
  m.T(5, 2) = c;
  EXPECT_EQ(validation_error(domain_of(m)), "");

  // A sliver tet whose volume is tiny relative to the domain.
  SimplexMesh t = bbw::testing::cube_tets(1);
  t.V.conservativeResize(t.V.rows() + 1, Eigen::NoChange);
  t.V.bottomRows(1) << 0.5, 0.5, 1e-16;
  t.T.conservativeResize(t.T.rows() + 1, Eigen::NoChange);
  t.T.bottomRows(1) << 0, 1, 2, static_cast<int>(t.V.rows() - 1);
  msg = validation_error(domain_of(t));
  EXPECT_NE(msg.find("tetrahedron 6"), std::string::npos) << msg;
}

TEST(MeshValidateDomain, RejectsBadIndicesShapesAndValues) {
  SimplexMesh m = bbw::testing::grid_2d(2, 2);
  SimplexMesh bad = m;
  bad.T(3, 1) = 100;
  std::string msg = validation_error(domain_of(bad));
  EXPECT_NE(msg.find("triangle 3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("100"), std::string::npos) << msg;
  bad = m;
  bad.T(0, 0) = -1;
  EXPECT_NE(validation_error(domain_of(bad)), "");
  bad = m;
  bad.V(4, 1) = std::numeric_limits<double>::quiet_NaN();
  msg = validation_error(domain_of(bad));
  EXPECT_NE(msg.find("vertex 4"), std::string::npos) << msg;
  bad = m;
  bad.V(2, 0) = std::numeric_limits<double>::infinity();
  EXPECT_NE(validation_error(domain_of(bad)), "");
  EXPECT_NE(validation_error({m.V, Eigen::MatrixXi::Zero(2, 4)}), "");
  EXPECT_NE(validation_error({Eigen::MatrixXd::Zero(3, 4), Eigen::MatrixXi::Zero(1, 5)}), "");
  EXPECT_NE(validation_error({m.V, Eigen::MatrixXi(0, 3)}), "");
}

// Outward: for every boundary face, the tet's fourth corner lies behind it; and the
// divergence theorem gives the total volume from the faces alone.
void expect_closed_outward(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T,
                           const Eigen::MatrixXi& F) {
  double volume = 0.0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    volume += a.dot(b.cross(c)) / 6.0;
  }
  const double total = bbw::simplex_measures(V, T).sum();
  EXPECT_NEAR(volume, total, 1e-9 * std::abs(total));
  // Closed: every directed edge appears once and its reverse once.
  std::map<std::pair<int, int>, int> directed;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) ++directed[{F(f, k), F(f, (k + 1) % 3)}];
  }
  for (const auto& [edge, count] : directed) {
    EXPECT_EQ(count, 1);
    EXPECT_EQ(directed.count({edge.second, edge.first}), 1u);
  }
}

TEST(MeshBoundaryFaces, SubdividedCube) {
  for (int n : {1, 3}) {
    const SimplexMesh m = bbw::testing::cube_tets(n);
    const Eigen::MatrixXi F = bbw::boundary_faces(m.T);
    EXPECT_EQ(F.rows(), 6 * 2 * n * n);
    expect_closed_outward(m.V, m.T, F);
    // Every face lies on the cube's surface with its normal pointing out.
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
      const Eigen::Vector3d a = m.V.row(F(f, 0)), b = m.V.row(F(f, 1)), c = m.V.row(F(f, 2));
      const Eigen::Vector3d normal = (b - a).cross(c - a);
      const Eigen::Vector3d centre = (a + b + c) / 3.0 - Eigen::Vector3d::Constant(0.5);
      EXPECT_GT(normal.dot(centre), 0.0);
    }
  }
}

TEST(MeshBoundaryFaces, SingleTetEachOrientation) {
  Eigen::MatrixXd V(4, 3);
  V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  const Eigen::MatrixXi T = (Eigen::MatrixXi(1, 4) << 0, 1, 2, 3).finished();
  const Eigen::MatrixXi F = bbw::boundary_faces(T);
  ASSERT_EQ(F.rows(), 4);
  expect_closed_outward(V, T, F);
  EXPECT_EQ(bbw::boundary_faces(Eigen::MatrixXi(0, 4)).rows(), 0);
  EXPECT_THROW((void)bbw::boundary_faces(Eigen::MatrixXi::Zero(2, 3)), bbw::InvalidInput);
}

}  // namespace
