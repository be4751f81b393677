// Forward kinematics, pseudo-edge rotations, BVH motion and pose files.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "bbw/error.hpp"
#include "bbw/io.hpp"
#include "bbw/pose.hpp"

namespace fs = std::filesystem;

namespace {

using bbw::Pose;

fs::path temp_dir() {
  const fs::path d =
      fs::temp_directory_path() / ("bbw-pose-" + std::to_string(::getpid()) + "-" +
                                   ::testing::UnitTest::GetInstance()->current_test_info()->name());
  fs::create_directories(d);
  return d;
}

std::string write(const fs::path& p, const std::string& text) {
  std::ofstream(p) << text;
  return p.string();
}

Eigen::Matrix4d translate(const Eigen::Vector3d& t) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  M.topRightCorner<3, 1>() = t;
  return M;
}
Eigen::Matrix4d rotate(const Eigen::Quaterniond& q) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  M.topLeftCorner<3, 3>() = q.normalized().toRotationMatrix();
  return M;
}

Eigen::Quaterniond random_rotation(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized();
}

// A tree of 6 bones over 7 joints, listed so that children come before their parents, and
// one free point handle.
bbw::Handles tree_rig() {
  bbw::Handles H;
  H.C.resize(8, 3);
  H.C << 0, 0, 0,    //
      0, 1, 0,       //
      0, 2, 0.1,     //
      0.5, 1.5, 0,   //
      1, 2, 0,       //
      -0.5, 1.2, 0,  //
      -1, 1.5, 0.2,  //
      3, 3, 3;       // the point handle
  H.P.resize(1);
  H.P << 7;
  H.BE.resize(6, 2);
  H.BE << 1, 2,  // parent: bone 5 (0 -> 1)
      3, 4,      // parent: bone 2
      1, 3,      // parent: bone 5
      5, 6,      // parent: bone 4
      1, 5,      // parent: bone 5
      0, 1;      // root
  return H;
}

TEST(PoseFk, MatchesMatrixChainReference) {
  const bbw::Handles H = tree_rig();
  EXPECT_EQ(bbw::bone_parents(H), (Eigen::VectorXi(6) << 5, 2, 5, 4, 5, -1).finished());
  std::mt19937 rng(5);
  std::vector<Eigen::Quaterniond> dQ;
  std::vector<Eigen::Vector3d> dT;
  for (int b = 0; b < 6; ++b) {
    dQ.push_back(random_rotation(rng));
    dT.push_back(b == 5 ? Eigen::Vector3d(0.3, -0.2, 0.5) : Eigen::Vector3d::Zero());
  }
  // Reference: A_b = A_parent * T(r_b) * dR_b * T(-r_b); root A = T(dT) T(r) dR T(-r).
  std::vector<Eigen::Matrix4d> A(6);
  const std::vector<int> order = {5, 0, 2, 4, 1, 3};  // parents first
  const Eigen::VectorXi P = (Eigen::VectorXi(6) << 5, 2, 5, 4, 5, -1).finished();
  for (int b : order) {
    const Eigen::Vector3d r = H.C.row(H.BE(b, 0)).transpose();
    const Eigen::Matrix4d local = translate(r) * rotate(dQ[b]) * translate(-r);
    A[b] = P(b) < 0 ? Eigen::Matrix4d(translate(dT[b]) * local) : Eigen::Matrix4d(A[P(b)] * local);
  }
  const Pose T = bbw::forward_kinematics(H, dQ, dT);
  ASSERT_EQ(T.size(), 7u);
  EXPECT_TRUE(T[0].matrix().isApprox(Eigen::Matrix4d::Identity(), 0.0));  // the point handle
  for (int b = 0; b < 6; ++b)
    EXPECT_LE((T[1 + b].matrix() - A[b]).cwiseAbs().maxCoeff(), 1e-14) << "bone " << b;
  // Joints stay connected: a child's parent joint moves with its parent bone.
  for (int b = 0; b < 5; ++b) {
    const Eigen::Vector3d r = H.C.row(H.BE(b, 0)).transpose();
    EXPECT_LE((T[1 + b] * r - T[1 + P(b)] * r).norm(), 1e-14);
  }
  EXPECT_THROW((void)bbw::forward_kinematics(H, std::vector<Eigen::Quaterniond>(5)),
               bbw::InvalidInput);
}

TEST(PosePseudoEdges, RecoverRigidMotion3D) {
  bbw::Handles H;
  H.C.resize(6, 3);
  H.C << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 1, 1, 2, 0.5, -1;
  H.P.resize(6);
  H.P << 0, 1, 2, 3, 4, 5;
  H.PE.resize(7, 2);
  H.PE << 0, 1, 0, 2, 0, 3, 1, 4, 2, 4, 3, 4, 4, 5;  // handle 5 has one neighbour
  std::mt19937 rng(9);
  const Eigen::Matrix3d R = random_rotation(rng).toRotationMatrix();
  const Eigen::Vector3d t(0.4, -1.0, 2.0);
  Pose T(6);
  for (int j = 0; j < 6; ++j) {
    const Eigen::Vector3d c = H.C.row(j).transpose();
    T[j] = Eigen::Translation3d(R * c + t - c);  // translations only, as a user drags points
  }
  const Pose out = bbw::pseudo_edge_rotations(H, T);
  for (int j = 0; j < 5; ++j) {
    EXPECT_LE((out[j].linear() - R).cwiseAbs().maxCoeff(), 1e-12) << "handle " << j;
    const Eigen::Vector3d c = H.C.row(j).transpose();
    EXPECT_LE((out[j] * c - (R * c + t)).norm(), 1e-12);
    // Everything near the handle moves rigidly.
    const Eigen::Vector3d x = c + Eigen::Vector3d(0.1, 0.2, -0.3);
    EXPECT_LE((out[j] * x - (R * x + t)).norm(), 1e-12);
  }
  // One neighbour: the minimal rotation taking the rest vector onto the posed one.
  const Eigen::Vector3d a = (H.C.row(4) - H.C.row(5)).transpose(), b = R * a;
  const Eigen::Matrix3d R5 = out[5].linear();
  EXPECT_LE((R5 * a - b).norm(), 1e-12);
  EXPECT_NEAR((R5 - Eigen::Matrix3d::Identity()).determinant() + 1.0, 1.0, 1.0);  // a rotation
  const Eigen::AngleAxisd aa(R5);
  EXPECT_LE(std::abs(aa.axis().dot(a.normalized())), 1e-12);  // axis perpendicular to a and b
  EXPECT_LE(std::abs(aa.axis().dot(b.normalized())), 1e-12);
  EXPECT_NEAR(aa.angle(), std::acos(a.normalized().dot(b.normalized())), 1e-12);
  // Off per handle: handle 2 keeps its translation.
  std::vector<bool> on(6, true);
  on[2] = false;
  const Pose partial = bbw::pseudo_edge_rotations(H, T, on);
  EXPECT_TRUE(partial[2].matrix().isApprox(T[2].matrix(), 0.0));
  EXPECT_LE((partial[0].linear() - R).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(PosePseudoEdges, RecoverRotation2DOneNeighbour) {
  bbw::Handles H;
  H.C.resize(3, 2);
  H.C << 0, 0, 1, 0.5, -1, 2;
  H.P.resize(3);
  H.P << 0, 1, 2;
  H.PE.resize(1, 2);
  H.PE << 0, 1;  // handle 2 has no pseudo-edge: keeps its transform
  const double th = 2.5;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(th, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d t(0.5, 0.25, 0.0);
  Pose T(3);
  for (int j = 0; j < 3; ++j) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    c.head(2) = H.C.row(j).transpose();
    T[j] = Eigen::Translation3d(R * c + t - c);
  }
  const Pose out = bbw::pseudo_edge_rotations(H, T);
  EXPECT_LE((out[0].linear() - R).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LE((out[1].linear() - R).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_TRUE(out[2].matrix().isApprox(T[2].matrix(), 0.0));
}

const char* kBvh = R"(HIERARCHY
ROOT hip
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT knee
  {
    OFFSET 0 -1 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT ankle
    {
      OFFSET 0 -1 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      End Site
      {
        OFFSET 0 0 0.5
      }
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.04
0 0 0 0 0 0 0 0 0 0 0 0
1 2 3 30 10 -20 45 0 0 0 90 15
)";

const char* kLegRig = R"({
  "skeletons": [{
    "joints": [{"name": "hip", "position": [0, 0, 0]}, {"name": "knee", "position": [0, -1, 0]},
               {"name": "ankle", "position": [0, -2, 0]}, {"name": "toe", "position": [0, -2, 0.5]}],
    "bones": [{"joints": ["ankle", "toe"], "name": "ankle"},
              {"joints": ["hip", "knee"], "name": "hip"},
              {"joints": ["knee", "ankle"], "name": "knee"}]
  }]
})";

Eigen::Quaterniond euler(const Eigen::Vector3d& deg, const char* order) {
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  for (int i = 0; i < 3; ++i) {
    const int axis = order[i] - 'X';
    q = q *
        Eigen::Quaterniond(Eigen::AngleAxisd(deg(i) * M_PI / 180.0, Eigen::Vector3d::Unit(axis)));
  }
  return q;
}

TEST(PoseBvh, ParsesAndDrivesNamedBones) {
  const fs::path d = temp_dir();
  const bbw::Motion M = bbw::read_bvh(write(d / "leg.bvh", kBvh));
  ASSERT_EQ(M.joints, (std::vector<std::string>{"hip", "knee", "ankle"}));
  EXPECT_EQ(M.parent, (std::vector<int>{-1, 0, 1}));
  EXPECT_EQ(M.offsets.row(2), Eigen::RowVector3d(0, -1, 0));
  EXPECT_EQ(M.frame_time, 0.04);
  ASSERT_EQ(M.num_frames(), 2);
  EXPECT_EQ(M.translations[1][0], Eigen::Vector3d(1, 2, 3));
  const Eigen::Quaterniond r0 = euler({30, 10, -20}, "ZXY");
  EXPECT_LE((M.rotations[1][0].toRotationMatrix() - r0.toRotationMatrix()).norm(), 1e-14);
  EXPECT_TRUE(M.rotations[0][1].isApprox(Eigen::Quaterniond::Identity(), 1e-15));

  // Independent: the BVH's global joint frames for frame 1 as 4x4 matrices.
  const Eigen::Matrix4d Gh = translate(Eigen::Vector3d(1, 2, 3)) * rotate(r0);
  const Eigen::Matrix4d Gk =
      Gh * translate(Eigen::Vector3d(0, -1, 0)) * rotate(euler({45, 0, 0}, "ZXY"));
  const Eigen::Matrix4d Ga =
      Gk * translate(Eigen::Vector3d(0, -1, 0)) * rotate(euler({0, 90, 15}, "ZXY"));
  const Eigen::Vector4d knee = Gk.col(3), ankle = Ga.col(3),
                        toe = Ga * Eigen::Vector4d(0, 0, 0.5, 1);

  const bbw::Handles H = bbw::read_handles_json(write(d / "leg.json", kLegRig));
  const Pose T = bbw::motion_frame_pose(H, M, 1);
  ASSERT_EQ(T.size(), 3u);
  // bone 1 = hip (hip -> knee), bone 2 = knee, bone 0 = ankle.
  EXPECT_LE((T[1] * Eigen::Vector3d(0, -1, 0) - knee.head<3>()).norm(), 1e-12);
  EXPECT_LE((T[2] * Eigen::Vector3d(0, -2, 0) - ankle.head<3>()).norm(), 1e-12);
  EXPECT_LE((T[0] * Eigen::Vector3d(0, -2, 0.5) - toe.head<3>()).norm(), 1e-12);
  EXPECT_LE((T[0].linear() - Ga.topLeftCorner<3, 3>()).norm(), 1e-12);
  EXPECT_LE((T[1].linear() - Gh.topLeftCorner<3, 3>()).norm(), 1e-12);
  // Frame 0 is the rest pose.
  for (const auto& A : bbw::motion_frame_pose(H, M, 0))
    EXPECT_LE((A.matrix() - Eigen::Matrix4d::Identity()).norm(), 1e-14);
  EXPECT_THROW((void)bbw::motion_frame_rotations(H, M, 2), bbw::InvalidInput);

  // A bone without a matching joint is named in the error.
  std::string rig = kLegRig;
  const std::string knee_name = "\"name\": \"knee\"}]";
  rig.replace(rig.find(knee_name), knee_name.size(), "\"name\": \"shin\"}]");
  const bbw::Handles H2 = bbw::read_handles_json(write(d / "leg2.json", rig));
  try {
    (void)bbw::motion_frame_rotations(H2, M, 1);
    FAIL();
  } catch (const bbw::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("shin"), std::string::npos) << e.what();
  }
}

TEST(PoseBvh, MalformedFilesNameTheLine) {
  const fs::path d = temp_dir();
  std::string bad = kBvh;
  bad.replace(bad.find("CHANNELS 3 Zrotation Xrotation Yrotation\n    JOINT"), 11,
              "CHANNELS 3 Wrotation");
  try {
    (void)bbw::read_bvh(write(d / "bad.bvh", bad));
    FAIL();
  } catch (const bbw::ParseError& e) {
    EXPECT_EQ(e.line(), 9) << e.what();
  }
  std::string short_file = kBvh;
  short_file.resize(short_file.size() - 10);
  EXPECT_THROW((void)bbw::read_bvh(write(d / "short.bvh", short_file)), bbw::ParseError);
  EXPECT_THROW((void)bbw::read_bvh((d / "missing.bvh").string()), bbw::ParseError);
}

TEST(PosePoseFile, TransformsPivotsNamesAndErrors) {
  const fs::path d = temp_dir();
  const std::string rig = write(d / "rig.json", R"({
    "points": [{"name": "nose", "position": [1, 2, 0]}, {"name": "tail", "position": [-1, 0, 0]},
               {"name": "ear", "position": [1, 3, 0]}],
    "skeletons": [{"joints": [{"name": "a", "position": [0, 0, 0]}, {"name": "b", "position": [0, 1, 0]},
                              {"name": "c", "position": [0, 2, 0]}],
                   "bones": [{"joints": ["a", "b"], "name": "upper"}, {"joints": ["b", "c"], "name": "lower"}]}],
    "pseudo_edges": [["nose", "ear"]]
  })");
  const bbw::Handles H = bbw::read_handles(rig);
  ASSERT_EQ(H.num_weights(), 5);
  const Pose T = bbw::read_pose(write(d / "pose.json", R"({
    "handles": [
      {"handle": "nose", "translate": [1, 0, 0], "rotate": {"axis": [0, 0, 1], "angle": 90}},
      {"handle": 1, "scale": 2, "pivot": [0, 0, 0]},
      {"handle": "lower", "matrix": [[1, 0, 0, 5], [0, 1, 0, 6], [0, 0, 1, 7]]},
      {"handle": "upper", "rotate": [0, 0, 0.7071067811865476, 0.7071067811865476]}
    ]
  })"),
                                H);
  // nose: rotation about its own position, then translated.
  EXPECT_LE((T[0] * Eigen::Vector3d(1, 2, 0) - Eigen::Vector3d(2, 2, 0)).norm(), 1e-14);
  EXPECT_LE((T[0] * Eigen::Vector3d(2, 2, 0) - Eigen::Vector3d(2, 3, 0)).norm(), 1e-14);
  EXPECT_LE((T[1] * Eigen::Vector3d(1, 1, 1) - Eigen::Vector3d(2, 2, 2)).norm(), 1e-14);
  EXPECT_TRUE(T[2].matrix().isApprox(Eigen::Matrix4d::Identity(), 0.0));  // not named
  EXPECT_LE((T[4] * Eigen::Vector3d(0, 0, 0) - Eigen::Vector3d(5, 6, 7)).norm(), 1e-14);
  // upper: about its parent joint a = origin.
  EXPECT_LE((T[3] * Eigen::Vector3d(0, 1, 0) - Eigen::Vector3d(-1, 0, 0)).norm(), 1e-12);

  // Relative skeleton: the lower bone follows the upper one.
  const Pose R = bbw::read_pose(write(d / "rel.json", R"({"skeleton": "relative",
    "handles": [{"handle": "upper", "rotate": {"axis": [0, 0, 1], "angle": 90}}]})"),
                                H);
  EXPECT_LE((R[4] * Eigen::Vector3d(0, 2, 0) - Eigen::Vector3d(-2, 0, 0)).norm(), 1e-12);

  // Automatic rotation of the nose from its pseudo-edge to the ear.
  const Pose A = bbw::read_pose(write(d / "auto.json", R"({"auto_rotate": ["nose"],
    "handles": [{"handle": "ear", "translate": [1, -1, 0]}]})"),
                                H);
  EXPECT_LE(
      (A[0].linear() - Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix())
          .cwiseAbs()
          .maxCoeff(),
      1e-12);

  auto expect_error = [&](const std::string& text, const std::string& needle) {
    const std::string p = write(d / "bad.json", text);
    try {
      (void)bbw::read_pose(p, H);
      ADD_FAILURE() << "no error for " << text;
    } catch (const bbw::ParseError& e) {
      EXPECT_EQ(e.file(), p);
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_error(R"({"handles": [{"handle": "nostril", "translate": [0, 0, 0]}]})",
               "unknown handle 'nostril'");
  expect_error(R"({"handles": [{"handle": 9}]})", "out of range");
  expect_error(R"({"handles": [{"handle": 0, "translate": [0, 0]}]})", "expected 3 numbers");
  expect_error(R"({"handles": [{"handle": 0, "rotate": [0, 0, 1, 1]}]})", "unit quaternion");
  expect_error(R"({"handles": [{"handle": 0, "spin": 1}]})", "unknown key");
  expect_error(R"({"handles": [{"handle": 0}, {"handle": "nose"}]})", "posed twice");
  expect_error("{\"handles\": [\n{\"handle\": 0,}]}", "invalid JSON");
}

TEST(PoseBoneRotations, ReadsLibiglLayout) {
  const fs::path d = temp_dir();
  const bbw::Handles H = tree_rig();
  std::string text = "1 24\n";
  for (int b = 0; b < 6; ++b) text += "0\n0\n0.6\n0.8\n";
  const auto dQ = bbw::read_bone_rotations(write(d / "pose.dmat", text), H);
  ASSERT_EQ(dQ.size(), 6u);
  EXPECT_EQ(dQ[3].w(), 0.8);
  EXPECT_EQ(dQ[3].z(), 0.6);
  EXPECT_THROW((void)bbw::read_bone_rotations(write(d / "short.dmat", "1 4\n0\n0\n0\n1\n"), H),
               bbw::ParseError);
  std::string ones = "4 6\n";
  for (int i = 0; i < 24; ++i) ones += "1\n";  // norm 2: not a rotation
  EXPECT_THROW((void)bbw::read_bone_rotations(write(d / "nonunit.dmat", ones), H), bbw::ParseError);
}

}  // namespace
