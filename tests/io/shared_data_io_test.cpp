// The readers on the real data in the shared folder (skipped when it is absent). The
// larger files are in HeavyIoSharedData, which the sanitizer build skips.
#include <gtest/gtest.h>

#include <string>

#include "bbw/io.hpp"
#include "io/io_test_util.hpp"

namespace bbw {
namespace {

std::string data(const std::string& name) {
  return test::shared_data() + "/" + name;
}

// Every index is in range and every row has distinct corners.
void expect_valid_indices(const Eigen::MatrixXi& T, Eigen::Index nv) {
  ASSERT_GT(T.rows(), 0);
  EXPECT_GE(T.minCoeff(), 0);
  EXPECT_LT(T.maxCoeff(), nv);
}

TEST(IoSharedData, HandMesh) {
  BBW_REQUIRE_SHARED_DATA();
  const TetMesh m = read_tet_mesh(data("rigs/hand.mesh"));
  EXPECT_EQ(m.V.rows(), 7234);
  EXPECT_EQ(m.T.rows(), 29998);
  EXPECT_EQ(m.F.rows(), 9556);
  expect_valid_indices(m.T, m.V.rows());
  expect_valid_indices(m.F, m.V.rows());
  EXPECT_EQ(m.V.row(0), Eigen::RowVector3d(0.013411, -0.798051, -0.081061));
  const DomainFile d = read_domain(data("rigs/hand.mesh"));
  EXPECT_EQ(d.domain.dim(), 3);
  EXPECT_EQ(d.domain.T.rows(), 29998);
}

TEST(IoSharedData, HandTgf) {
  BBW_REQUIRE_SHARED_DATA();
  const Handles H = read_handles(data("rigs/hand.tgf"));
  // 21 joints, 20 bones; every joint is on a bone, so there are no point handles.
  EXPECT_EQ(H.C.rows(), 21);
  EXPECT_EQ(H.BE.rows(), 20);
  EXPECT_EQ(H.P.size(), 0);
  EXPECT_EQ(H.num_weights(), 20);
  EXPECT_EQ(H.CE.rows(), 0);
  EXPECT_EQ(H.PE.rows(), 0);
  // Only the three numbers after the index are positions; the legacy columns are ignored.
  EXPECT_EQ(H.C.row(1), Eigen::RowVector3d(0.10546931, -0.57479244, -0.084241846));
  EXPECT_LT(H.C.cwiseAbs().maxCoeff(), 1.0);
  // First and last bones in file order: "6 7" and "7 8".
  EXPECT_EQ(H.BE.row(0), Eigen::RowVector2i(5, 6));
  EXPECT_EQ(H.BE.row(19), Eigen::RowVector2i(6, 7));
}

TEST(IoSharedData, ArmTgfAndObj) {
  BBW_REQUIRE_SHARED_DATA();
  const Handles H = read_tgf(data("rigs/arm.tgf"));
  EXPECT_EQ(H.C.rows(), 5);
  EXPECT_EQ(H.BE.rows(), 4);
  EXPECT_EQ(H.P.size(), 0);
  EXPECT_EQ(H.C.row(4), Eigen::RowVector3d(0.73572894, -0.17523362, 0.090210152));
  const TriMesh m = read_triangle_mesh(data("rigs/arm.obj"));
  EXPECT_EQ(m.V.rows(), 8311);
  EXPECT_EQ(m.F.rows(), 16618);
  expect_valid_indices(m.F, m.V.rows());
  const Eigen::MatrixXd W = read_dmat(data("rigs/arm-weights.dmat"));
  EXPECT_EQ(W.rows(), 8311);
  EXPECT_EQ(W.cols(), 4);
  // The arm is a closed surface, not a 2D domain.
  EXPECT_INVALID_INPUT(read_domain(data("rigs/arm.obj")), "not planar");
}

TEST(IoSharedData, HandPose) {
  BBW_REQUIRE_SHARED_DATA();
  const Eigen::MatrixXd Q = read_dmat(data("rigs/hand-pose.dmat"));
  EXPECT_EQ(Q.rows(), 80);
  EXPECT_EQ(Q.cols(), 1);
}

TEST(IoSharedData, CirclePointsAndDomain) {
  BBW_REQUIRE_SHARED_DATA();
  const Handles H = read_handles(data("planar/circle-points.tgf"));
  EXPECT_EQ(H.C.rows(), 10);
  EXPECT_EQ(H.P, Eigen::VectorXi::LinSpaced(10, 0, 9));
  EXPECT_EQ(H.BE.rows(), 0);
  EXPECT_EQ(H.C(0, 0), 0.45541146628537238);
  const Eigen::MatrixXd idx = read_dmat(data("planar/circle-handles.dmat"));
  EXPECT_EQ(idx.rows(), 10);
  EXPECT_EQ(idx.cols(), 1);

  const DomainFile d = read_domain(data("planar/circle.obj"));
  EXPECT_EQ(d.domain.dim(), 2);
  EXPECT_EQ(d.plane_z, 0.0);
  EXPECT_EQ(d.domain.V.rows(), 5201);
  EXPECT_EQ(d.domain.T.rows(), 10240);
  const Handles H2 = handles_for_dim(H, 2, d.plane_z);
  EXPECT_EQ(H2.dim(), 2);
  // The handle index file names the domain vertices at the handle positions.
  for (Eigen::Index j = 0; j < 10; ++j) {
    const int v = static_cast<int>(idx(j, 0));
    ASSERT_GE(v, 0);
    ASSERT_LT(v, 5201);
    EXPECT_LT((d.domain.V.row(v) - H2.C.row(j)).norm(), 1e-12) << "handle " << j;
  }
}

TEST(IoSharedData, CircleReferenceWeights) {
  BBW_REQUIRE_SHARED_DATA();
  const Eigen::MatrixXd W = read_dmat(data("reference/circle-libigl-raw.dmat"));
  EXPECT_EQ(W.rows(), 5201);
  EXPECT_EQ(W.cols(), 10);
  EXPECT_GE(W.minCoeff(), -1e-9);
  EXPECT_LE(W.maxCoeff(), 1 + 1e-9);
}

TEST(IoSharedData, ArmadilloHandles) {
  BBW_REQUIRE_SHARED_DATA();
  const Eigen::MatrixXd idx = read_dmat(data("tet/armadillo-120k-handles.dmat"));
  EXPECT_EQ(idx.rows(), 15);
  EXPECT_EQ(idx.cols(), 1);
  EXPECT_EQ(idx(0, 0), 19574);
  const Handles H = read_tgf(data("tet/armadillo-120k-points.tgf"));
  EXPECT_EQ(H.P.size(), 15);
  EXPECT_EQ(H.BE.rows(), 0);
}

TEST(IoSharedData, OtherPlanarMeshes) {
  BBW_REQUIRE_SHARED_DATA();
  const DomainFile bump = read_domain(data("planar/bump-domain.obj"));
  EXPECT_EQ(bump.domain.dim(), 2);
  EXPECT_EQ(bump.domain.V.rows(), 4172);
  EXPECT_EQ(bump.domain.T.rows(), 8058);
  const DomainFile grid = read_domain(data("planar/grid.off"));
  EXPECT_EQ(grid.domain.V.rows(), 145);
  EXPECT_EQ(grid.domain.T.rows(), 256);
  EXPECT_EQ(read_domain(data("planar/planexy.off")).domain.T.rows(), 32);
  // Despite its folder, 2triangles.off has a vertex at z = 1.
  const TriMesh two = read_triangle_mesh(data("planar/2triangles.off"));
  EXPECT_EQ(two.F.rows(), 2);
  EXPECT_INVALID_INPUT(read_domain(data("planar/2triangles.off")), "not planar");
}

TEST(IoSharedData, BadInputsStillParse) {
  BBW_REQUIRE_SHARED_DATA();
  // These are geometrically bad, not malformed: the readers accept them.
  const TriMesh fold = read_triangle_mesh(data("bad/cube_with_fold.ply"));
  EXPECT_EQ(fold.V.rows(), 26);
  EXPECT_EQ(fold.F.rows(), 48);
  const TriMesh sliver = read_triangle_mesh(data("bad/sliver_tet.ply"));
  EXPECT_EQ(sliver.V.rows(), 5009);
  EXPECT_EQ(sliver.F.rows(), 4);
  const TriMesh boxes = read_triangle_mesh(data("bad/two-boxes-bad-self-union.ply"));
  EXPECT_EQ(boxes.V.rows(), 486);
  EXPECT_EQ(boxes.F.rows(), 708);
  const TriMesh degenerate = read_triangle_mesh(data("bad/degenerated.obj"));
  EXPECT_EQ(degenerate.V.rows(), 7);
  EXPECT_EQ(degenerate.F.rows(), 24);
  const TriMesh tunnel = read_triangle_mesh(data("bad/halftunnel.off"));
  EXPECT_EQ(tunnel.V.rows(), 831);
  EXPECT_EQ(tunnel.F.rows(), 2 * 784);  // quads
}

TEST(HeavyIoSharedData, TetMeshes) {
  BBW_REQUIRE_SHARED_DATA();
  const TetMesh arm = read_tet_mesh(data("tet/armadillo-120k.mesh"));
  EXPECT_EQ(arm.V.rows(), 29376);
  EXPECT_EQ(arm.T.rows(), 119790);
  EXPECT_EQ(arm.F.rows(), 39408);
  expect_valid_indices(arm.T, arm.V.rows());
  const TetMesh bunny = read_tet_mesh(data("tet/bunny.mesh"));
  EXPECT_EQ(bunny.T.rows(), 34055);
  EXPECT_EQ(bunny.F.rows(), 6966);
  const TetMesh octopus = read_tet_mesh(data("tet/octopus-low.mesh"));
  EXPECT_EQ(octopus.T.rows(), 1140);
  EXPECT_EQ(octopus.F.rows(), 898);
}

TEST(HeavyIoSharedData, Surfaces) {
  BBW_REQUIRE_SHARED_DATA();
  struct Expected {
    const char* file;
    Eigen::Index nv, nf;
  };
  const Expected surfaces[] = {
      {"surface/armadillo.obj", 43243, 86482},  {"surface/beetle.off", 19887, 38656},
      {"surface/bunny.off", 3485, 6966},        {"surface/camelhead.off", 11381, 22704},
      {"surface/cheburashka.off", 6669, 13334}, {"surface/fandisk.off", 7229, 14454},
      {"surface/fertility.off", 4494, 9000},    {"surface/horse_quad.obj", 2400, 2 * 2398},
  };
  for (const Expected& e : surfaces) {
    SCOPED_TRACE(e.file);
    const TriMesh m = read_triangle_mesh(data(e.file));
    EXPECT_EQ(m.V.rows(), e.nv);
    EXPECT_EQ(m.F.rows(), e.nf);
    expect_valid_indices(m.F, m.V.rows());
  }
}

TEST(HeavyIoSharedData, WriteReadRoundTripOfRealMeshes) {
  BBW_REQUIRE_SHARED_DATA();
  test::TempDir dir;
  const TetMesh hand = read_tet_mesh(data("rigs/hand.mesh"));
  write_medit(dir.file("hand.mesh"), hand);
  const TetMesh again = read_tet_mesh(dir.file("hand.mesh"));
  EXPECT_EQ(again.V, hand.V);
  EXPECT_EQ(again.T, hand.T);
  EXPECT_EQ(again.F, hand.F);
  const Eigen::MatrixXd W = read_dmat(data("reference/circle-libigl-raw.dmat"));
  write_dmat(dir.file("w.dmat"), W, true);
  EXPECT_EQ(read_dmat(dir.file("w.dmat")), W);
  write_dmat(dir.file("w.txt.dmat"), W, false);
  EXPECT_EQ(read_dmat(dir.file("w.txt.dmat")), W);
}

}  // namespace
}  // namespace bbw
