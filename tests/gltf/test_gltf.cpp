// glTF export: layout, quantisation, hierarchy, animation, round trips through TinyGLTF,
// the Khronos validator, the CLI; and (Heavy) the hand and the arm.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <random>
#include <set>

#include "bbw/boundary_conditions.hpp"
#include "bbw/error.hpp"
#include "bbw/gltf.hpp"
#include "bbw/io.hpp"
#include "bbw/mesh.hpp"
#include "bbw/pose.hpp"
#include "bbw/skinning.hpp"
#include "bbw/weights.hpp"
#include "gltf_test_util.hpp"

namespace {

using gltf_test::TempDir;
using gltf_test::validator_clean;

// A tube along x (rings of `around` vertices, open ends): a small closed-ish surface.
bbw::TriMesh tube(int rings = 9, int around = 8) {
  bbw::TriMesh M;
  M.V.resize(rings * around, 3);
  for (int r = 0; r < rings; ++r)
    for (int a = 0; a < around; ++a) {
      const double t = 2.0 * M_PI * a / around;
      M.V.row(r * around + a) << 3.0 * r / (rings - 1), 0.4 * std::cos(t), 0.4 * std::sin(t);
    }
  M.F.resize(2 * (rings - 1) * around, 3);
  int f = 0;
  for (int r = 0; r + 1 < rings; ++r)
    for (int a = 0; a < around; ++a) {
      const int i = r * around + a, j = r * around + (a + 1) % around;
      M.F.row(f++) << i, j + around, j;
      M.F.row(f++) << i, i + around, j + around;
    }
  return M;
}

// 7 point handles and a branching skeleton of 3 bones (bones 1 and 2 are children of bone
// 0, through joint 1): 10 weight functions.
bbw::Handles rig() {
  bbw::Handles H;
  H.C.resize(11, 3);
  H.C << 0.2, 0.1, 0,  // joint 0 (off the origin: bone translations are relative)
      1, 0, 0,         // joint 1 (branch)
      2, 0.1, 0,       // joint 2
      2, 0.3, 0.3,     // joint 3
      0.5, 0.4, 0, 1.5, -0.4, 0, 2.5, 0, 0.4, 3, 0, 0, 0.2, 0, -0.4, 1.1, 0.4, 0.1, 2.9, 0.3, 0;
  H.P.resize(7);
  H.P << 4, 5, 6, 7, 8, 9, 10;
  H.BE.resize(3, 2);
  H.BE << 0, 1, 1, 2, 1, 3;
  H.names = {"p0", "p1", "p2", "p3", "p4", "p5", "p6", "upper", "lower", "side"};
  return H;
}

// Random non-negative weights with zeros, ties and one-hot rows.
Eigen::MatrixXd random_weights(int n, int m, unsigned seed) {
  std::mt19937 g(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Eigen::MatrixXd W(n, m);
  for (int v = 0; v < n; ++v) {
    for (int j = 0; j < m; ++j) W(v, j) = u(g) < 0.3 ? 0.0 : u(g);
    if (v % 11 == 0) W.row(v).setConstant(0.25);  // all equal: the tie rule
    if (v % 13 == 1) {
      W.row(v).setZero();
      W(v, v % m) = 1.0;
    }
    if (W.row(v).sum() == 0.0) W(v, 0) = 1.0;
    W.row(v) /= W.row(v).sum();
  }
  return W;
}

Eigen::MatrixXd dense_top_k(const Eigen::MatrixXd& W, int k) {
  const bbw::TopK t = bbw::truncate_top_k(W, k);
  Eigen::MatrixXd D = Eigen::MatrixXd::Zero(W.rows(), W.cols());
  for (Eigen::Index v = 0; v < W.rows(); ++v)
    for (Eigen::Index s = 0; s < t.J.cols(); ++s)
      if (t.J(v, s) >= 0) D(v, t.J(v, s)) += t.W(v, s);
  return D;
}

// Everything a re-import must reproduce: positions exactly (float), triangles, unit
// normals, exact integer sums, distinct joints, zero weights on joint 0, and the truncated
// weights to quantisation precision.
void expect_round_trip(const bbw::GltfSkin& s, const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                       const Eigen::MatrixXd& W, int k, int scale) {
  ASSERT_EQ(s.V.rows(), V.rows());
  ASSERT_EQ(s.F.rows(), F.rows());
  ASSERT_EQ(s.J.cols(), k);
  ASSERT_EQ(s.weight_scale, scale);
  for (Eigen::Index v = 0; v < V.rows(); ++v)
    for (int c = 0; c < 3; ++c) ASSERT_EQ(s.V(v, c), static_cast<float>(V(v, c))) << "vertex " << v;
  EXPECT_EQ(s.F, F);
  ASSERT_EQ(s.N.rows(), V.rows());
  for (Eigen::Index v = 0; v < V.rows(); ++v) ASSERT_NEAR(s.N.row(v).norm(), 1.0f, 1e-6f) << v;
  const int m = static_cast<int>(W.cols());
  for (Eigen::Index v = 0; v < V.rows(); ++v) {
    ASSERT_EQ(s.Wq.row(v).sum(), scale) << "vertex " << v;
    std::set<int> used;
    for (int q = 0; q < k; ++q) {
      const int j = s.J(v, q);
      ASSERT_GE(j, 0);
      ASSERT_LE(j, m);
      if (s.Wq(v, q) == 0) {
        ASSERT_EQ(j, 0) << "vertex " << v << " slot " << q << ": a zero weight names a joint";
      } else {
        ASSERT_NE(j, 0) << "vertex " << v << ": the root carries weight";
        ASSERT_TRUE(used.insert(j).second) << "vertex " << v << " repeats joint " << j;
      }
    }
  }
  const Eigen::MatrixXd want = dense_top_k(W, k), got = s.dense_weights(m);
  EXPECT_LE((want - got).cwiseAbs().maxCoeff(), 1.0 / scale + 1e-12);
}

bbw::GltfSkin export_and_read(const std::string& path, const bbw::TriMesh& M,
                              const Eigen::MatrixXd& W, const bbw::Handles& H,
                              const bbw::GltfExportOptions& opt) {
  bbw::write_gltf_skin(path, M.V, M.F, W, H, opt);
  return bbw::read_gltf_skin(path);
}

TEST(GltfExport, RoundTripReproducesTruncatedQuantisedWeights) {
  const bbw::TriMesh M = tube();
  const bbw::Handles H = rig();
  const Eigen::MatrixXd W = random_weights(static_cast<int>(M.V.rows()), H.num_weights(), 7);
  TempDir dir;
  for (int k : {4, 8})
    for (auto type : {bbw::GltfWeightType::u8, bbw::GltfWeightType::u16}) {
      SCOPED_TRACE("influences " + std::to_string(k));
      bbw::GltfExportOptions opt;
      opt.influences = k;
      opt.weight_type = type;
      const int scale = type == bbw::GltfWeightType::u8 ? 255 : 65535;
      const auto rep = bbw::write_gltf_skin(dir / "rig.glb", M.V, M.F, W, H, opt);
      EXPECT_EQ(rep.joints, 11);
      EXPECT_EQ(rep.influence_sets, k / 4);
      EXPECT_LT(rep.max_quantisation, 1.0 / scale);
      EXPECT_EQ(rep.max_deviation, bbw::truncate_top_k(W, k).max_deviation);
      expect_round_trip(bbw::read_gltf_skin(dir / "rig.glb"), M.V, M.F, W, k, scale);
    }
}

TEST(GltfExport, LargestRemainderRoundsExactly) {
  // Thirds: 85 each at 255. 1/2, 3/8, 1/8 (exact in binary) at 255: 127.5, 95.625, 31.875,
  // floors 127 + 95 + 31 = 253; the 2 left go to the largest remainders (0.875, 0.625).
  bbw::TriMesh M;
  M.V.resize(3, 3);
  M.V << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  M.F.resize(1, 3);
  M.F << 0, 1, 2;
  bbw::Handles H;
  H.C.resize(3, 3);
  H.C << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  H.P.resize(3);
  H.P << 0, 1, 2;
  Eigen::MatrixXd W(3, 3);
  W << 1.0 / 3, 1.0 / 3, 1.0 / 3, 0.5, 0.375, 0.125, 0.0, 1.0, 0.0;
  TempDir dir;
  bbw::GltfExportOptions opt;
  opt.weight_type = bbw::GltfWeightType::u8;
  const bbw::GltfSkin s = export_and_read(dir / "t.glb", M, W, H, opt);
  EXPECT_EQ(s.Wq.row(0), Eigen::RowVector4i(85, 85, 85, 0));
  EXPECT_EQ(s.J.row(0), Eigen::RowVector4i(1, 2, 3, 0));
  EXPECT_EQ(s.Wq.row(1), Eigen::RowVector4i(127, 96, 32, 0));
  EXPECT_EQ(s.J.row(1), Eigen::RowVector4i(1, 2, 3, 0));
  EXPECT_EQ(s.Wq.row(2), Eigen::RowVector4i(255, 0, 0, 0));
  EXPECT_EQ(s.J.row(2), Eigen::RowVector4i(2, 0, 0, 0));
  expect_round_trip(s, M.V, M.F, W, 4, 255);
}

TEST(GltfExport, BonesAreAHierarchyAtTheirParentJoints) {
  const bbw::TriMesh M = tube();
  const bbw::Handles H = rig();
  const Eigen::MatrixXd W = random_weights(static_cast<int>(M.V.rows()), H.num_weights(), 3);
  TempDir dir;
  bbw::write_gltf_skin(dir / "rig.gltf", M.V, M.F, W, H);
  std::ifstream in(dir / "rig.gltf");
  const nlohmann::json g = nlohmann::json::parse(in);
  const auto& nodes = g["nodes"];
  const int np = 7;
  ASSERT_EQ(nodes.size(), 1u + 10u + 1u);
  EXPECT_EQ(nodes[0]["name"], "root");
  // Root children: every point handle and the root bone (bone 0).
  std::vector<int> root_children = nodes[0]["children"];
  EXPECT_EQ(root_children, (std::vector<int>{1, 2, 3, 4, 5, 6, 7, 1 + np}));
  std::vector<int> upper_children = nodes[1 + np]["children"];
  EXPECT_EQ(upper_children, (std::vector<int>{2 + np, 3 + np}));
  EXPECT_EQ(nodes[2 + np]["name"], "lower");
  // Bone 0 sits at joint 0 (below the root), bones 1 and 2 at joint 1, relative to bone 0.
  auto xyz = [](const Eigen::Vector3d& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); };
  const Eigen::Vector3d j0 = H.C.row(0), j1 = H.C.row(1);
  EXPECT_EQ(nodes[1 + np]["translation"], xyz(j0));
  EXPECT_EQ(nodes[2 + np]["translation"], xyz(j1 - j0));
  EXPECT_EQ(nodes[3 + np]["translation"], xyz(j1 - j0));
  EXPECT_EQ(nodes[11]["mesh"], 0);
  EXPECT_EQ(nodes[11]["skin"], 0);
  EXPECT_EQ(g["scenes"][0]["nodes"], nlohmann::json::array({0, 11}));
  EXPECT_EQ(g["skins"][0]["skeleton"], 0);
  EXPECT_TRUE(g["buffers"][0]["uri"].get<std::string>().starts_with("data:"));

  // Rest globals at the joints, and their inverse bind matrices invert them.
  const bbw::GltfSkin s = bbw::read_gltf_skin(dir / "rig.gltf");
  ASSERT_EQ(s.rest_global.size(), 11u);
  for (int j = 0; j < 11; ++j) {
    Eigen::Vector3d at = Eigen::Vector3d::Zero();
    if (j >= 1 && j <= np) at = H.C.row(H.P[j - 1]).transpose();
    if (j > np) at = H.C.row(H.BE(j - 1 - np, 0)).transpose();
    EXPECT_LE((s.rest_global[j].topRightCorner<3, 1>() - at).norm(), 1e-12) << "joint " << j;
    const Eigen::Matrix4d I = s.rest_global[j] * s.inverse_bind[j].cast<double>();
    EXPECT_LE((I - Eigen::Matrix4d::Identity()).cwiseAbs().maxCoeff(), 1e-6) << "joint " << j;
  }
  EXPECT_EQ(s.joint_names[1], "p0");
  EXPECT_EQ(s.joint_names[10], "side");
}

// The skinning matrices the glTF describes at a key (joint globals from the decoded
// animation times the inverse bind matrices) are forward_kinematics' transforms.
TEST(GltfExport, AnimationKeysAreForwardKinematics) {
  const bbw::TriMesh M = tube();
  const bbw::Handles H = rig();
  const Eigen::MatrixXd W = random_weights(static_cast<int>(M.V.rows()), H.num_weights(), 5);
  std::mt19937 gen(11);
  std::normal_distribution<double> nd;
  bbw::GltfAnimation an;
  an.name = "wiggle";
  for (int q = 0; q < 3; ++q) {
    an.times.push_back(0.5 * q);
    std::vector<Eigen::Quaterniond> dQ;
    for (int i = 0; i < 3; ++i)
      dQ.emplace_back(Eigen::Quaterniond(nd(gen), nd(gen), nd(gen), nd(gen)).normalized());
    an.rotations.push_back(dQ);
  }
  bbw::GltfExportOptions opt;
  opt.animations = {an};
  opt.bin_name = "rig-buffer.bin";
  TempDir dir;
  const auto rep = bbw::write_gltf_skin(dir / "rig.gltf", M.V, M.F, W, H, opt);
  ASSERT_EQ(rep.files.size(), 2u);
  EXPECT_TRUE(gltf_test::fs::exists(dir / "rig-buffer.bin"));
  const bbw::GltfSkin s = bbw::read_gltf_skin(dir / "rig.gltf");
  ASSERT_EQ(s.animations.size(), 1u);
  ASSERT_EQ(s.animations[0].size(), 3u);
  std::ifstream in(dir / "rig.gltf");
  const nlohmann::json g = nlohmann::json::parse(in);
  EXPECT_EQ(g["buffers"][0]["uri"], "rig-buffer.bin");
  const int np = 7;
  for (int q = 0; q < 3; ++q) {
    // Node globals with the key's rotations: parents before children in node order.
    std::vector<Eigen::Matrix4d> G(11, Eigen::Matrix4d::Identity());
    std::vector<int> parent(11, -1);
    for (int n = 0; n < 11; ++n)
      if (g["nodes"][n].contains("children"))
        for (int c : g["nodes"][n]["children"]) parent[c] = n;
    for (int n = 1; n < 11; ++n) {
      Eigen::Affine3d L = Eigen::Affine3d::Identity();
      if (g["nodes"][n].contains("translation")) {
        const auto& t = g["nodes"][n]["translation"];
        L.translate(Eigen::Vector3d(t[0], t[1], t[2]));
      }
      for (const auto& ch : s.animations[0])
        if (ch.joint == n) {
          EXPECT_FLOAT_EQ(ch.times[q], static_cast<float>(an.times[q]));
          const Eigen::Quaterniond r = ch.rotations[q].cast<double>();
          const Eigen::Quaterniond want = an.rotations[q][n - 1 - np];
          EXPECT_LE(std::abs(std::abs(r.dot(want)) - 1.0), 1e-6);
          L.rotate(r);
        }
      G[n] = G[parent[n]] * L.matrix();
    }
    const bbw::Pose T = bbw::forward_kinematics(H, an.rotations[q]);
    for (int j = 0; j < 10; ++j) {
      const Eigen::Matrix4d S = G[j + 1] * s.inverse_bind[j + 1].cast<double>();
      EXPECT_LE((S - T[j].matrix()).cwiseAbs().maxCoeff(), 1e-5) << "key " << q << " weight " << j;
    }
  }
}

TEST(GltfExport, ThreeFormatsCarryTheSameData) {
  const bbw::TriMesh M = tube();
  const bbw::Handles H = rig();
  const Eigen::MatrixXd W = random_weights(static_cast<int>(M.V.rows()), H.num_weights(), 9);
  TempDir dir;
  bbw::GltfExportOptions opt;
  const bbw::GltfSkin a = export_and_read(dir / "a.glb", M, W, H, opt);
  const bbw::GltfSkin b = export_and_read(dir / "b.gltf", M, W, H, opt);
  opt.bin_name = "c.bin";
  const bbw::GltfSkin c = export_and_read(dir / "c.gltf", M, W, H, opt);
  for (const bbw::GltfSkin* x : {&b, &c}) {
    EXPECT_EQ(x->V, a.V);
    EXPECT_EQ(x->F, a.F);
    EXPECT_EQ(x->J, a.J);
    EXPECT_EQ(x->Wq, a.Wq);
  }
}

TEST(GltfExport, ValidatorAcceptsEveryVariant) {
  REQUIRE_GLTF_VALIDATOR();
  const bbw::TriMesh M = tube();
  const bbw::Handles H = rig();
  const Eigen::MatrixXd W = random_weights(static_cast<int>(M.V.rows()), H.num_weights(), 1);
  bbw::GltfAnimation an;
  an.times = {0.0, 1.0};
  an.rotations = {std::vector<Eigen::Quaterniond>(3, Eigen::Quaterniond::Identity()),
                  std::vector<Eigen::Quaterniond>(
                      3, Eigen::Quaterniond(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ())))};
  TempDir dir;
  struct Variant {
    const char* file;
    int k;
    bbw::GltfWeightType type;
    const char* bin;
    bool anim;
  };
  for (const Variant& v : {Variant{"a.glb", 4, bbw::GltfWeightType::u16, "", false},
                           Variant{"b.glb", 8, bbw::GltfWeightType::u8, "", true},
                           Variant{"c.gltf", 4, bbw::GltfWeightType::u8, "", true},
                           Variant{"d.gltf", 8, bbw::GltfWeightType::u16, "d.bin", true}}) {
    bbw::GltfExportOptions opt;
    opt.influences = v.k;
    opt.weight_type = v.type;
    opt.bin_name = v.bin;
    if (v.anim) opt.animations = {an};
    bbw::write_gltf_skin(dir / v.file, M.V, M.F, W, H, opt);
    EXPECT_TRUE(validator_clean(dir / v.file));
  }
  // Fewer weight functions than slots: padding only, still no repeated joints.
  bbw::Handles two;
  two.C = H.C.topRows(2);
  two.P.resize(2);
  two.P << 0, 1;
  Eigen::MatrixXd W2(M.V.rows(), 2);
  W2.col(0) = M.V.col(0) / 3.0;
  W2.col(1) = 1.0 - W2.col(0).array();
  bbw::GltfExportOptions opt;
  opt.influences = 8;
  bbw::write_gltf_skin(dir / "two.glb", M.V, M.F, W2, two, opt);
  EXPECT_TRUE(validator_clean(dir / "two.glb"));
  expect_round_trip(bbw::read_gltf_skin(dir / "two.glb"), M.V, M.F, W2, 8, 65535);
}

TEST(GltfExport, BadInputThrowsNamingTheFileAndWritesNothing) {
  const bbw::TriMesh M = tube();
  const bbw::Handles H = rig();
  const Eigen::MatrixXd W = random_weights(static_cast<int>(M.V.rows()), H.num_weights(), 2);
  TempDir dir;
  const std::string out = dir / "bad.glb";
  auto expect_throw = [&](const Eigen::MatrixXd& WW, const bbw::GltfExportOptions& opt,
                          const std::string& needle) {
    try {
      bbw::write_gltf_skin(out, M.V, M.F, WW, H, opt);
      ADD_FAILURE() << "no throw for " << needle;
    } catch (const bbw::InvalidInput& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(out), std::string::npos) << what;
      EXPECT_NE(what.find(needle), std::string::npos) << what;
    }
    EXPECT_FALSE(gltf_test::fs::exists(out));
  };
  bbw::GltfExportOptions opt;
  opt.influences = 5;
  expect_throw(W, opt, "influences must be 4 or 8");
  expect_throw(W.topRows(10), {}, "W is 10 x 10");
  expect_throw(W.leftCols(9), {}, "10 weight functions");
  bbw::GltfExportOptions anim;
  anim.animations.resize(1);
  anim.animations[0].times = {0.0, 0.0};
  anim.animations[0].rotations.assign(
      2, std::vector<Eigen::Quaterniond>(3, Eigen::Quaterniond::Identity()));
  expect_throw(W, anim, "after the previous key");
  bbw::Handles loop = H;
  loop.BE(0, 0) = 2;  // bone 0 from joint 2 (bone 1's child) to joint 1 (bone 1's parent)
  try {
    bbw::write_gltf_skin(out, M.V, M.F, W, loop, {});
    ADD_FAILURE() << "no throw for a bone loop";
  } catch (const bbw::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("loop"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(gltf_test::fs::exists(out));
}

// A unit cube of 12 tets around a centre vertex (index 8, inside): its boundary surface
// uses the 8 corners only.
bbw::TetMesh cube_with_centre() {
  bbw::TetMesh T;
  T.V.resize(9, 3);
  for (int i = 0; i < 8; ++i) T.V.row(i) << (i & 1), (i >> 1) & 1, (i >> 2) & 1;
  T.V.row(8) << 0.5, 0.5, 0.5;
  const int quads[6][4] = {{0, 1, 3, 2}, {4, 6, 7, 5}, {0, 4, 5, 1},
                           {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 5, 7, 3}};
  T.T.resize(12, 4);
  int t = 0;
  for (const auto& q : quads)
    for (int h = 0; h < 2; ++h) {
      Eigen::RowVector4i tet(q[0], q[1 + h], q[2 + h], 8);
      const Eigen::Vector3d a = T.V.row(tet[1]) - T.V.row(tet[0]),
                            b = T.V.row(tet[2]) - T.V.row(tet[0]),
                            c = T.V.row(tet[3]) - T.V.row(tet[0]);
      if (a.cross(b).dot(c) < 0) std::swap(tet[1], tet[2]);
      T.T.row(t++) = tet;
    }
  return T;
}

TEST(GltfExport, BoundarySurfaceKeepsOnlyItsVertices) {
  const bbw::TetMesh T = cube_with_centre();
  const bbw::BoundarySurface S = bbw::boundary_surface(T.T);
  EXPECT_EQ(S.vertices, (Eigen::VectorXi(8) << 0, 1, 2, 3, 4, 5, 6, 7).finished());
  ASSERT_EQ(S.F.rows(), 12);
  const Eigen::MatrixXi B = bbw::boundary_faces(T.T);
  for (Eigen::Index f = 0; f < B.rows(); ++f)
    for (int c = 0; c < 3; ++c) EXPECT_EQ(S.vertices[S.F(f, c)], B(f, c));
}

// --- The command line -------------------------------------------------------------------

void write_tgf(const std::string& path, const bbw::Handles& H) {
  // Points then bone joints, as TGF lists joints; bones as edges.
  std::ofstream o(path);
  for (Eigen::Index i = 0; i < H.C.rows(); ++i)
    o << i + 1 << " " << H.C(i, 0) << " " << H.C(i, 1) << " " << H.C(i, 2) << "\n";
  o << "#\n";
  for (Eigen::Index b = 0; b < H.BE.rows(); ++b)
    o << H.BE(b, 0) + 1 << " " << H.BE(b, 1) + 1 << "\n";
  o << "#\n";
}

struct CliCase {
  TempDir dir;
  bbw::TriMesh M = tube();
  bbw::Handles H;
  Eigen::MatrixXd W;
  std::string obj, tgf, dmat;
  CliCase() {
    // The TGF reader orders weights as points then bones, so read the rig back from it.
    write_tgf(dir / "rig.tgf", rig());
    tgf = dir / "rig.tgf";
    H = bbw::read_tgf(tgf);
    W = random_weights(static_cast<int>(M.V.rows()), H.num_weights(), 4);
    obj = dir / "tube.obj";
    dmat = dir / "w.dmat";
    bbw::write_obj(obj, M.V, M.F);
    bbw::write_dmat(dmat, W, true);
  }
  gltf_test::Run run(const std::string& args) const {
    return gltf_test::run(std::string(BBW_CLI) + " export " + args);
  }
};

TEST(GltfCli, ExportsAndReimports) {
  const CliCase c;
  const std::string out = c.dir / "rig.glb";
  const auto r = c.run(c.obj + " " + c.dmat + " " + c.tgf + " -o " + out + " --influences 8");
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("wrote " + out), std::string::npos) << r.out;
  const bbw::TriMesh back = bbw::read_triangle_mesh(c.obj);  // what the CLI read (OBJ precision)
  expect_round_trip(bbw::read_gltf_skin(out), back.V, back.F, c.W, 8, 65535);
}

TEST(GltfCli, BadInputExitsTwoNamingTheFileAndWritesNothing) {
  const CliCase c;
  const std::string out = c.dir / "rig.glb";
  bbw::write_dmat(c.dir / "short.dmat", c.W.topRows(5));
  auto r = c.run(c.obj + " " + (c.dir / "short.dmat") + " " + c.tgf + " -o " + out);
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find(c.dir / "short.dmat"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("5 rows"), std::string::npos) << r.out;
  EXPECT_FALSE(gltf_test::fs::exists(out));
  bbw::write_dmat(c.dir / "narrow.dmat", c.W.leftCols(3));
  r = c.run(c.obj + " " + (c.dir / "narrow.dmat") + " " + c.tgf + " -o " + out);
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find(c.dir / "narrow.dmat"), std::string::npos) << r.out;
  EXPECT_FALSE(gltf_test::fs::exists(out));
  r = c.run(c.obj + " " + c.dmat + " " + c.tgf + " -o " + out + " --influences 6");
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find(out), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("4 or 8"), std::string::npos) << r.out;
  EXPECT_FALSE(gltf_test::fs::exists(out));
  r = c.run(c.obj + " " + c.dmat + " " + c.tgf + " -o " + (c.dir / "rig.fbx"));
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_FALSE(gltf_test::fs::exists(c.dir / "rig.fbx"));
  // An output naming an input is refused.
  r = c.run(c.obj + " " + c.dmat + " " + c.tgf + " -o " + c.obj);
  EXPECT_NE(r.rc, 0);
  // A relative-rotation pose with the wrong count, or not unit, names the file.
  const int bones = static_cast<int>(c.H.BE.rows());
  ASSERT_GT(bones, 0);
  bbw::write_dmat(c.dir / "pose-short.dmat", Eigen::MatrixXd::Zero(4 * bones - 4, 1));
  Eigen::MatrixXd scaled = Eigen::MatrixXd::Zero(bones, 4);
  scaled.col(3).setConstant(2.0);
  bbw::write_dmat(c.dir / "pose-scaled.dmat", scaled);
  for (const char* name : {"pose-short.dmat", "pose-scaled.dmat"}) {
    r = c.run(c.obj + " " + c.dmat + " " + c.tgf + " -o " + out + " --animation " + (c.dir / name));
    EXPECT_EQ(r.rc, 2) << r.out;
    EXPECT_NE(r.out.find(c.dir / name), std::string::npos) << r.out;
    EXPECT_FALSE(gltf_test::fs::exists(out));
  }
}

TEST(GltfCli, TetMeshExportsItsBoundaryWithTheMatchingWeights) {
  TempDir dir;
  const bbw::TetMesh T = cube_with_centre();
  bbw::write_medit(dir / "cube.mesh", T);
  bbw::Handles H;
  H.C.resize(2, 3);
  H.C << 0, 0, 0, 1, 1, 1;
  H.P.resize(2);
  H.P << 0, 1;
  write_tgf(dir / "pts.tgf", H);
  Eigen::MatrixXd W(9, 2);
  W.col(0) = T.V.rowwise().sum() / 3.0;
  W.col(1) = 1.0 - W.col(0).array();
  bbw::write_dmat(dir / "w.dmat", W);
  const std::string out = dir / "cube.gltf";
  const auto r = gltf_test::run(std::string(BBW_CLI) + " export " + (dir / "cube.mesh") + " " +
                                (dir / "w.dmat") + " " + (dir / "pts.tgf") + " -o " + out +
                                " --weight-bits 8");
  ASSERT_EQ(r.rc, 0) << r.out;
  const bbw::BoundarySurface S = bbw::boundary_surface(T.T);
  expect_round_trip(bbw::read_gltf_skin(out), T.V(S.vertices, Eigen::all), S.F,
                    W(S.vertices, Eigen::all), 4, 255);
}

TEST(GltfCli, BvhAnimationBecomesRotationChannels) {
  TempDir dir;
  const bbw::TriMesh M = tube();
  {
    std::ofstream j(dir / "leg.json");
    j << R"({"skeletons": [{"joints": [{"name": "a", "position": [0, 0, 0]},
                                        {"name": "b", "position": [1.5, 0, 0]},
                                        {"name": "c", "position": [3, 0, 0]}],
                             "bones": [{"joints": ["a", "b"], "name": "hip"},
                                       {"joints": ["b", "c"], "name": "knee"}]}]})";
    std::ofstream b(dir / "walk.bvh");
    b << "HIERARCHY\nROOT hip\n{\n  OFFSET 0 0 0\n"
         "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
         "  JOINT knee\n  {\n    OFFSET 1.5 0 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n"
         "    End Site\n    {\n      OFFSET 1.5 0 0\n    }\n  }\n}\n"
         "MOTION\nFrames: 3\nFrame Time: 0.04\n"
         "0 0 0 0 0 0 0 0 0\n0 0 0 10 0 0 20 0 5\n0 0 0 30 -5 0 45 10 0\n";
  }
  const bbw::Handles H = bbw::read_handles(dir / "leg.json");
  Eigen::MatrixXd W(M.V.rows(), 2);
  W.col(0) = 1.0 - M.V.col(0).array() / 3.0;
  W.col(1) = M.V.col(0) / 3.0;
  bbw::write_obj(dir / "tube.obj", M.V, M.F);
  bbw::write_dmat(dir / "w.dmat", W);
  const std::string out = dir / "leg.glb";
  const auto r = gltf_test::run(std::string(BBW_CLI) + " export " + (dir / "tube.obj") + " " +
                                (dir / "w.dmat") + " " + (dir / "leg.json") + " -o " + out +
                                " --animation " + (dir / "walk.bvh"));
  ASSERT_EQ(r.rc, 0) << r.out;
  const bbw::GltfSkin s = bbw::read_gltf_skin(out);
  const bbw::Motion Mo = bbw::read_bvh(dir / "walk.bvh");
  ASSERT_EQ(s.animations.size(), 1u);
  ASSERT_EQ(s.animations[0].size(), 2u);
  for (const auto& ch : s.animations[0]) {
    ASSERT_EQ(ch.times.size(), 3u);
    for (int f = 0; f < 3; ++f) {
      EXPECT_EQ(ch.times[f], static_cast<float>(f * 0.04));
      const Eigen::Quaterniond want = bbw::motion_frame_rotations(H, Mo, f)[ch.joint - 1];
      EXPECT_LE(std::abs(std::abs(ch.rotations[f].cast<double>().dot(want)) - 1.0), 1e-6);
    }
  }
  if (gltf_test::validator_missing().empty()) {
    EXPECT_TRUE(validator_clean(out));
  }
}

// --- Real rigs (Release only) ------------------------------------------------------------

std::string data(const std::string& f) {
  return std::string(BBW_SHARED_DATA) + "/" + f;
}
bool have(const std::string& f) {
  return gltf_test::fs::exists(data(f));
}

TEST(HeavyGltf, HandPassesTheValidatorAndRoundTrips) {
  if (!have("rigs/hand.mesh")) GTEST_SKIP() << "shared data not found at " << data("");
  REQUIRE_GLTF_VALIDATOR();
  const bbw::TetMesh T = bbw::read_tet_mesh(data("rigs/hand.mesh"));
  const bbw::Handles H = bbw::read_handles(data("rigs/hand.tgf"));
  const bbw::BoundaryConditions bc = bbw::boundary_conditions(T.V, T.T, H);
  const bbw::BbwResult res = bbw::bbw(T.V, T.T, bc.b, bc.bc, bbw::BbwOptions{});
  ASSERT_TRUE(res.ok()) << res.brief_report();
  TempDir dir;
  bbw::write_dmat(dir / "hand.dmat", res.W, true);
  const bbw::BoundarySurface S = bbw::boundary_surface(T.T);
  const Eigen::MatrixXd Vs = T.V(S.vertices, Eigen::all), Ws = res.W(S.vertices, Eigen::all);
  const std::string cli = std::string(BBW_CLI) + " export " + data("rigs/hand.mesh") + " " +
                          (dir / "hand.dmat") + " " + data("rigs/hand.tgf") + " -o ";

  auto r = gltf_test::run(cli + (dir / "hand.glb"));
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_TRUE(validator_clean(dir / "hand.glb"));
  bbw::GltfSkin s = bbw::read_gltf_skin(dir / "hand.glb");
  EXPECT_EQ(s.F.rows(), 9556);
  expect_round_trip(s, Vs, S.F, Ws, 4, 65535);

  r = gltf_test::run(cli + (dir / "hand.gltf") + " --influences 8 --weight-bits 8 --bin" +
                     " --animation " + data("rigs/hand-pose.dmat"));
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_TRUE(validator_clean(dir / "hand.gltf"));
  s = bbw::read_gltf_skin(dir / "hand.gltf");
  expect_round_trip(s, Vs, S.F, Ws, 8, 255);
  // The pose's rotations are key 1 (key 0 is the rest pose).
  const Eigen::MatrixXd P = bbw::read_dmat(data("rigs/hand-pose.dmat"));
  ASSERT_EQ(s.animations.size(), 1u);
  ASSERT_EQ(s.animations[0].size(), 20u);
  for (const auto& ch : s.animations[0]) {
    const int b = ch.joint - 1;  // hand.tgf has no point handles
    ASSERT_EQ(ch.rotations.size(), 2u);
    EXPECT_EQ(ch.rotations[0].coeffs(), Eigen::Vector4f(0, 0, 0, 1));
    const Eigen::Vector4d want = P.col(0).segment<4>(4 * b);  // x y z w
    EXPECT_LE((ch.rotations[1].coeffs().cast<double>() - want.normalized()).norm(), 1e-6)
        << "bone " << b;
  }
}

TEST(HeavyGltf, ArmPassesTheValidatorAndRoundTrips) {
  if (!have("rigs/arm.obj")) GTEST_SKIP() << "shared data not found at " << data("");
  REQUIRE_GLTF_VALIDATOR();
  const bbw::TriMesh M = bbw::read_triangle_mesh(data("rigs/arm.obj"));
  const Eigen::MatrixXd W = bbw::read_dmat(data("rigs/arm-weights.dmat"));
  ASSERT_EQ(W.rows(), 8311);
  ASSERT_EQ(W.cols(), 4);
  TempDir dir;
  const std::string cli = std::string(BBW_CLI) + " export " + data("rigs/arm.obj") + " " +
                          data("rigs/arm-weights.dmat") + " " + data("rigs/arm.tgf") + " -o ";
  auto r = gltf_test::run(cli + (dir / "arm.glb"));
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_TRUE(validator_clean(dir / "arm.glb"));
  expect_round_trip(bbw::read_gltf_skin(dir / "arm.glb"), M.V, M.F, W, 4, 65535);
  r = gltf_test::run(cli + (dir / "arm.gltf") + " --influences 8 --weight-bits 8");
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_TRUE(validator_clean(dir / "arm.gltf"));
  expect_round_trip(bbw::read_gltf_skin(dir / "arm.gltf"), M.V, M.F, W, 8, 255);
}

}  // namespace
