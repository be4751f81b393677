// `bbw deform` end to end: exact LBS and DQS against references written here, a BVH
// sequence, error cases; and the hand (libigl tutorial 403) against an independent forward
// kinematics + LBS.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "bbw/io.hpp"
#include "bbw/mesh.hpp"
#include "cli_run.hpp"

namespace fs = std::filesystem;

namespace {

using bbw::test::CliRun;
using bbw::test::run_bbw;

fs::path temp_dir() {
  const fs::path d =
      fs::temp_directory_path() / ("bbw-deform-" + std::to_string(::getpid()) + "-" +
                                   ::testing::UnitTest::GetInstance()->current_test_info()->name());
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string write(const fs::path& p, const std::string& text) {
  std::ofstream(p) << text;
  return p.string();
}

// Straightforward dense LBS with 4x4 matrices: U(v) = sum_j W(v,j) A_j [V(v); 1].
Eigen::MatrixXd reference_lbs(const Eigen::MatrixXd& V, const Eigen::MatrixXd& W,
                              const std::vector<Eigen::Matrix4d>& A) {
  Eigen::MatrixXd U = Eigen::MatrixXd::Zero(V.rows(), 3);
  for (int v = 0; v < V.rows(); ++v)
    for (int j = 0; j < W.cols(); ++j)
      U.row(v) += W(v, j) * (A[j] * V.row(v).transpose().homogeneous()).head<3>().transpose();
  return U;
}

// Kavan et al. 2008, Algorithm 1, written out on quaternion components (w, x, y, z).
Eigen::MatrixXd reference_dqs(const Eigen::MatrixXd& V, const Eigen::MatrixXd& W,
                              const std::vector<Eigen::Matrix4d>& A) {
  const int m = static_cast<int>(W.cols());
  std::vector<Eigen::Vector4d> q0(m), qe(m);
  for (int j = 0; j < m; ++j) {
    Eigen::Quaterniond q(Eigen::Matrix3d(A[j].topLeftCorner<3, 3>()));
    q.normalize();
    const Eigen::Vector3d t = A[j].topRightCorner<3, 1>();
    q0[j] << q.w(), q.x(), q.y(), q.z();
    // qe = 1/2 (0, t) q0
    qe[j] << -0.5 * t.dot(q.vec()), 0.5 * (q.w() * t + t.cross(q.vec()));
  }
  Eigen::MatrixXd U(V.rows(), 3);
  for (int v = 0; v < V.rows(); ++v) {
    int p;
    W.row(v).maxCoeff(&p);
    Eigen::Vector4d b0 = Eigen::Vector4d::Zero(), be = Eigen::Vector4d::Zero();
    for (int j = 0; j < m; ++j) {
      const double s = q0[j].dot(q0[p]) < 0 ? -1.0 : 1.0;
      b0 += s * W(v, j) * q0[j];
      be += s * W(v, j) * qe[j];
    }
    const double n = b0.norm();
    const Eigen::Vector4d c0 = b0 / n, ce = be / n;
    const Eigen::Vector3d v0 = c0.tail<3>(), ve = ce.tail<3>(), x = V.row(v).transpose();
    U.row(v) = (x + 2.0 * v0.cross(v0.cross(x) + c0(0) * x) +
                2.0 * (c0(0) * ve - ce(0) * v0 + v0.cross(ve)))
                   .transpose();
  }
  return U;
}

// A small closed surface (an octahedron, stretched) and a rig of two named points and a
// two-bone chain.
const char* kOcta =
    "v 0 0 -1\nv 1 0 0\nv 0 1 0\nv -1 0 0\nv 0 -1 0\nv 0 0 2\n"
    "f 1 3 2\nf 1 4 3\nf 1 5 4\nf 1 2 5\nf 6 2 3\nf 6 3 4\nf 6 4 5\nf 6 5 2\n";
const char* kRig = R"({
  "points": [{"name": "left", "position": [-1, 0, 0]}, {"name": "right", "position": [1, 0, 0]}],
  "skeletons": [{"joints": [{"name": "base", "position": [0, 0, -1]}, {"name": "mid", "position": [0, 0, 0.5]},
                            {"name": "top", "position": [0, 0, 2]}],
                 "bones": [{"joints": ["base", "mid"], "name": "lower"},
                           {"joints": ["mid", "top"], "name": "upper"}]}]
})";

Eigen::MatrixXd octa_weights() {
  Eigen::MatrixXd W(6, 4);
  W << 0.1, 0.1, 0.7, 0.1,     //
      0.0, 0.6, 0.3, 0.1,      //
      0.25, 0.25, 0.25, 0.25,  //
      0.6, 0.0, 0.2, 0.2,      //
      0.2, 0.2, 0.3, 0.3,      //
      0.0, 0.0, 0.1, 0.9;
  return W;
}

TEST(PoseDeformCli, ExactLbsAndDqsOnJsonPose) {
  const fs::path d = temp_dir();
  const std::string mesh = write(d / "octa.obj", kOcta), rig = write(d / "rig.json", kRig);
  const std::string wpath = (d / "W.dmat").string();
  const Eigen::MatrixXd W = octa_weights();
  bbw::write_dmat(wpath, W);
  const std::string pose = write(d / "pose.json", R"({"handles": [
    {"handle": "left", "translate": [0, 0.5, 0]},
    {"handle": "right", "rotate": {"axis": [0, 1, 0], "angle": 30}},
    {"handle": "lower", "rotate": {"axis": [1, 0, 0], "angle": 40}, "translate": [0.1, 0, 0]},
    {"handle": "upper", "rotate": [0.5, 0.5, 0.5, 0.5]}]})");
  // The same transforms, written independently: T(pivot + t) R T(-pivot).
  auto about = [](const Eigen::Vector3d& pivot, const Eigen::Matrix3d& R,
                  const Eigen::Vector3d& t) {
    Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
    M.topLeftCorner<3, 3>() = R;
    M.topRightCorner<3, 1>() = pivot + t - R * pivot;
    return M;
  };
  std::vector<Eigen::Matrix4d> A = {
      about({-1, 0, 0}, Eigen::Matrix3d::Identity(), {0, 0.5, 0}),
      about({1, 0, 0}, Eigen::AngleAxisd(M_PI / 6, Eigen::Vector3d::UnitY()).toRotationMatrix(),
            {0, 0, 0}),
      about({0, 0, -1},
            Eigen::AngleAxisd(M_PI * 40 / 180, Eigen::Vector3d::UnitX()).toRotationMatrix(),
            {0.1, 0, 0}),
      about({0, 0, 0.5}, Eigen::Quaterniond(0.5, 0.5, 0.5, 0.5).toRotationMatrix(), {0, 0, 0})};
  const Eigen::MatrixXd V = bbw::read_triangle_mesh(mesh).V;

  CliRun r = run_bbw("deform " + mesh + " " + wpath + " " + rig + " --pose " + pose + " -o " +
                         (d / "lbs.obj").string(),
                     d);
  ASSERT_EQ(r.code, 0) << r.err;
  const bbw::TriMesh lbs = bbw::read_triangle_mesh((d / "lbs.obj").string());
  EXPECT_EQ(lbs.F, bbw::read_triangle_mesh(mesh).F);
  EXPECT_LE((lbs.V - reference_lbs(V, W, A)).cwiseAbs().maxCoeff(), 1e-12);

  r = run_bbw("deform " + mesh + " " + wpath + " " + rig + " --pose " + pose + " --dqs -o " +
                  (d / "dqs.obj").string(),
              d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_LE((bbw::read_triangle_mesh((d / "dqs.obj").string()).V - reference_dqs(V, W, A))
                .cwiseAbs()
                .maxCoeff(),
            1e-12);

  // Two influences: the continuous truncation, then LBS of the truncated weights.
  r = run_bbw("deform " + mesh + " " + wpath + " " + rig + " --pose " + pose +
                  " --influences 2 -o " + (d / "k2.obj").string(),
              d);
  ASSERT_EQ(r.code, 0) << r.err;
  Eigen::MatrixXd Wk = Eigen::MatrixXd::Zero(6, 4);
  for (int v = 0; v < 6; ++v) {
    std::vector<double> s(W.row(v).data(), W.row(v).data() + 0);
    Eigen::VectorXd row = W.row(v).transpose();
    std::vector<double> sorted(row.data(), row.data() + 4);
    std::sort(sorted.rbegin(), sorted.rend());
    Eigen::VectorXd t = (row.array() - sorted[2]).max(0.0);
    if (t.sum() == 0.0) continue;  // row 2 (all equal) is checked below
    Wk.row(v) = t.transpose() / t.sum();
  }
  Wk.row(2) << 0.5, 0.5, 0, 0;  // all equal: the first two, equally
  EXPECT_LE((bbw::read_triangle_mesh((d / "k2.obj").string()).V - reference_lbs(V, Wk, A))
                .cwiseAbs()
                .maxCoeff(),
            1e-12);
}

TEST(PoseDeformCli, ErrorsNameTheFileAndWriteNothing) {
  const fs::path d = temp_dir();
  const std::string mesh = write(d / "octa.obj", kOcta), rig = write(d / "rig.json", kRig);
  const std::string out = (d / "out.obj").string();
  const std::string good = (d / "W.dmat").string(), bad = (d / "W5.dmat").string();
  bbw::write_dmat(good, octa_weights());
  bbw::write_dmat(bad, octa_weights().leftCols(3));
  const std::string pose = write(d / "pose.json", R"({"handles": [{"handle": "left"}]})");
  CliRun r =
      run_bbw("deform " + mesh + " " + bad + " " + rig + " --pose " + pose + " -o " + out, d);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find(bad), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("6 x 4"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
  bbw::write_dmat(bad, octa_weights().topRows(5));
  r = run_bbw("deform " + mesh + " " + bad + " " + rig + " --pose " + pose + " -o " + out, d);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_FALSE(fs::exists(out));

  const std::string unknown =
      write(d / "unknown.json", R"({"handles": [{"handle": "elbow", "translate": [0, 0, 1]}]})");
  r = run_bbw("deform " + mesh + " " + good + " " + rig + " --pose " + unknown + " -o " + out, d);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find(unknown), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("unknown handle 'elbow'"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));

  // DQS refuses a scaled pose; the output is not written.
  const std::string scaled =
      write(d / "scaled.json", R"({"handles": [{"handle": "upper", "scale": 2}]})");
  r = run_bbw("deform " + mesh + " " + good + " " + rig + " --pose " + scaled + " --dqs -o " + out,
              d);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("not rigid"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
  // An output naming an input is refused.
  r = run_bbw("deform " + mesh + " " + good + " " + rig + " --pose " + pose + " -o " + mesh, d);
  EXPECT_EQ(r.code, 2) << r.err;
}

TEST(PoseDeformCli, BvhWritesASequence) {
  const fs::path d = temp_dir();
  const std::string mesh = write(d / "octa.obj", kOcta), rig = write(d / "rig.json", kRig);
  const std::string wpath = (d / "W.dmat").string();
  bbw::write_dmat(wpath, octa_weights());
  const std::string bvh = write(d / "m.bvh", R"(HIERARCHY
ROOT lower
{
  OFFSET 0 0 -1
  CHANNELS 3 Zrotation Xrotation Yrotation
  JOINT upper
  {
    OFFSET 0 0 1.5
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 0 1.5
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.1
0 0 0 0 0 0
0 20 0 0 0 0
0 20 0 0 30 0
)");
  CliRun r = run_bbw("deform " + mesh + " " + wpath + " " + rig + " --pose " + bvh + " -o " +
                         (d / "f_%02d.obj").string(),
                     d);
  ASSERT_EQ(r.code, 0) << r.err;
  const Eigen::MatrixXd V = bbw::read_triangle_mesh(mesh).V;
  // The rest frame (weights sum to 1 to rounding).
  EXPECT_LE((bbw::read_triangle_mesh((d / "f_00.obj").string()).V - V).cwiseAbs().maxCoeff(),
            1e-14);
  const Eigen::MatrixXd V1 = bbw::read_triangle_mesh((d / "f_01.obj").string()).V;
  const Eigen::MatrixXd V2 = bbw::read_triangle_mesh((d / "f_02.obj").string()).V;
  EXPECT_GT((V1 - V).norm(), 0.1);
  EXPECT_GT((V2 - V1).norm(), 0.01);
  EXPECT_FALSE(fs::exists(d / "f_03.obj"));
  // A sequence needs a pattern.
  r = run_bbw("deform " + mesh + " " + wpath + " " + rig + " --pose " + bvh + " -o " +
                  (d / "one.obj").string(),
              d);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_FALSE(fs::exists(d / "one.obj"));
}

std::string data(const std::string& rel) {
  return std::string(BBW_SHARED_DATA) + "/" + rel;
}

// The hand of libigl's tutorial 403, weights from `bbw weights`, pose hand-pose.dmat.
TEST(HeavyPoseHand, DeformMatchesIndependentFkAndLbs) {
  if (!fs::exists(data("rigs/hand.mesh"))) GTEST_SKIP() << "no shared data at " << data("");
  const fs::path d = temp_dir();
  const std::string mesh = data("rigs/hand.mesh"), tgf = data("rigs/hand.tgf"),
                    pose = data("rigs/hand-pose.dmat");
  const std::string W_path = (d / "W.dmat").string();
  CliRun r = run_bbw("weights " + mesh + " " + tgf + " -o " + W_path + " --binary", d);
  ASSERT_EQ(r.code, 0) << r.err;
  const Eigen::MatrixXd W = bbw::read_dmat(W_path);
  const bbw::TetMesh tm = bbw::read_tet_mesh(mesh);
  const bbw::Handles H = bbw::read_tgf(tgf);
  ASSERT_EQ(H.P.size(), 0);
  const int m = static_cast<int>(H.BE.rows());
  ASSERT_EQ(W.cols(), m);

  // Independent forward kinematics (libigl tutorial 403): quaternions (x, y, z, w) per bone;
  // A_b = A_parent T(r_b) R(dQ_b) T(-r_b), r_b the bone's rest parent joint, roots
  // T(r) R T(-r); a bone's parent is the bone ending at its start joint.
  const Eigen::MatrixXd Q = bbw::read_dmat(pose);
  ASSERT_EQ(Q.size(), 4 * m);
  std::vector<Eigen::Matrix4d> A(m);
  std::vector<bool> done(m, false);
  int remaining = m;
  while (remaining > 0) {
    for (int b = 0; b < m; ++b) {
      if (done[b]) continue;
      int parent = -1;
      for (int p = 0; p < m; ++p)
        if (H.BE(p, 1) == H.BE(b, 0)) parent = p;
      if (parent >= 0 && !done[parent]) continue;
      const Eigen::Quaterniond q(Q(4 * b + 3), Q(4 * b), Q(4 * b + 1), Q(4 * b + 2));
      const Eigen::Vector3d rj = H.C.row(H.BE(b, 0)).transpose();
      Eigen::Matrix4d local = Eigen::Matrix4d::Identity();
      local.topLeftCorner<3, 3>() = q.toRotationMatrix();
      local.topRightCorner<3, 1>() = rj - q.toRotationMatrix() * rj;
      A[b] = parent < 0 ? local : Eigen::Matrix4d(A[parent] * local);
      done[b] = true;
      --remaining;
    }
  }
  const std::string out = (d / "posed.obj").string();
  r = run_bbw("deform " + mesh + " " + W_path + " " + tgf + " --pose " + pose + " -o " + out, d);
  ASSERT_EQ(r.code, 0) << r.err;
  const bbw::TriMesh posed = bbw::read_triangle_mesh(out);
  ASSERT_EQ(posed.V.rows(), tm.V.rows());  // every vertex of the tet mesh, in order
  EXPECT_EQ(posed.F, bbw::boundary_faces(tm.T));
  const Eigen::MatrixXd ref = reference_lbs(tm.V, W, A);
  EXPECT_LE((posed.V - ref).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_GT((posed.V - tm.V).cwiseAbs().maxCoeff(), 0.05);  // it moved

  r = run_bbw("deform " + mesh + " " + W_path + " " + tgf + " --pose " + pose + " --dqs -o " +
                  (d / "dqs.obj").string(),
              d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_LE((bbw::read_triangle_mesh((d / "dqs.obj").string()).V - reference_dqs(tm.V, W, A))
                .cwiseAbs()
                .maxCoeff(),
            1e-12);
}

}  // namespace
