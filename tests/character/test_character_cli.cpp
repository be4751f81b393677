// `bbw weights SURFACE SKELETON` goes through the character path: adaptations on the
// terminal and in the report; --strict refuses them.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "bbw/examples.hpp"
#include "bbw/gltf_rig.hpp"
#include "bbw/io.hpp"
#include "character/character_fixtures.hpp"
#include "cli_run.hpp"

namespace fs = std::filesystem;

namespace {

// The same command with --strict exits 2, saying `why`, and writes no W.dmat; removes dir.
void expect_strict_refuses(const std::string& args, const fs::path& dir, const std::string& why) {
  fs::remove(dir / "W.dmat");
  const bbw::test::CliRun s = bbw::test::run_bbw(args + " --strict", dir);
  EXPECT_EQ(s.code, 2) << s.err;
  EXPECT_NE(s.err.find(why), std::string::npos) << s.err;
  EXPECT_FALSE(fs::exists(dir / "W.dmat"));
  fs::remove_all(dir);
}

TEST(CharacterCli, EndJointOutsideIsClippedReportedAndRefusedWithStrict) {
  const fs::path dir = fs::temp_directory_path() / ("bbw-char-cli-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const bbw::SurfacePart b = bbw::testchar::body();
  bbw::write_obj((dir / "body.obj").string(), b.V, b.F);
  // The head bone ends 0.2 beyond the tip at x = 1.3.
  std::ofstream(dir / "body.tgf") << "1 -1 0 0\n2 0.3 0 0\n3 1.5 0 0\n#\n1 2\n2 3\n#\n";
  const std::string args = "weights " + (dir / "body.obj").string() + " " +
                           (dir / "body.tgf").string() + " -o " + (dir / "W.dmat").string() +
                           " --elements 3000";
  const bbw::test::CliRun r =
      bbw::test::run_bbw(args + " --report " + (dir / "r.json").string(), dir);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("adapted (joint_clipped): bone 1"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("stages: domain"), std::string::npos) << r.err;
  const Eigen::MatrixXd W = bbw::read_dmat((dir / "W.dmat").string());
  EXPECT_EQ(W.rows(), b.V.rows());
  EXPECT_GT(W(0, 1), 0.95);
  std::ifstream f(dir / "r.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  ASSERT_EQ(j["adaptations"].size(), 1u);
  EXPECT_EQ(j["adaptations"][0]["kind"], "joint_clipped");
  EXPECT_GT(j["stages"]["total_s"].get<double>(), 0.0);
  expect_strict_refuses(args, dir, "strict");
}

TEST(CharacterCli, BoneWithNothingInsideGetsWeightZeroAndIsReported) {
  // A root bone below the body (as rigs have one on the floor), then the torso and head.
  const fs::path dir = fs::temp_directory_path() / ("bbw-char-root-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const bbw::SurfacePart b = bbw::testchar::body();
  bbw::write_obj((dir / "body.obj").string(), b.V, b.F);
  std::ofstream(dir / "rig.tgf")
      << "1 -1 -1 0\n2 1 -1 0\n3 -1 0 0\n4 0.3 0 0\n5 1.1 0 0\n#\n1 2\n3 4\n4 5\n#\n";
  const std::string args = "weights " + (dir / "body.obj").string() + " " +
                           (dir / "rig.tgf").string() + " -o " + (dir / "W.dmat").string() +
                           " --elements 3000";
  const bbw::test::CliRun r = bbw::test::run_bbw(args, dir);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("adapted (unbound_handle): bone 0"), std::string::npos) << r.err;
  const Eigen::MatrixXd W = bbw::read_dmat((dir / "W.dmat").string());
  ASSERT_EQ(W.cols(), 3);
  EXPECT_EQ(W.col(0).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_LT((W.rowwise().sum().array() - 1.0).abs().maxCoeff(), 1e-9);
  expect_strict_refuses(args, dir, "unbound_handle");
}

}  // namespace

namespace {

// `bbw rig` on the procedural character, re-imported by read_gltf_rig and posed the way a
// glTF viewer skins (v' = sum_k w_k G_j IBM_j v over the stored JOINTS/WEIGHTS), equals
// what `bbw deform OUT.glb --pose P.json` writes for the same joint transforms. Release
// only: a coarse character and domain keep it to seconds.
TEST(HeavyCharacterCli, PosedReimportOfRigOutputEqualsDeform) {
  const fs::path dir = fs::temp_directory_path() / ("bbw-char-pose-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  bbw::write_character_gltf((dir / "c.glb").string(), bbw::make_character(0.02));
  const bbw::test::CliRun r =
      bbw::test::run_bbw("rig " + (dir / "c.glb").string() + " -o " + (dir / "out.glb").string() +
                             " --exclude-joints root --elements 12000",
                         dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const bbw::GltfRig rig = bbw::read_gltf_rig((dir / "out.glb").string());
  auto joint = [&](const std::string& n) {
    for (size_t j = 0; j < rig.joints.size(); ++j)
      if (rig.joints[j].name == n) return static_cast<int>(j);
    ADD_FAILURE() << "no joint " << n;
    return 0;
  };
  using Q = Eigen::Quaterniond;
  using A = Eigen::AngleAxisd;
  const std::vector<std::pair<int, Q>> rot = {
      {joint("LeftArm"), Q(A(0.8, Eigen::Vector3d::UnitZ()))},
      {joint("RightForeArm"), Q(A(1.2, Eigen::Vector3d::UnitY()))},
      {joint("Head"), Q(A(0.5, Eigen::Vector3d::UnitY()))},
      {joint("Spine1"), Q(A(0.25, Eigen::Vector3d::UnitX()))},
      {joint("LeftLeg"), Q(A(0.7, Eigen::Vector3d::UnitX()))},
      {joint("LeftHandIndex1"), Q(A(-0.8, Eigen::Vector3d::UnitZ()))}};
  const std::vector<Eigen::Affine3d> T = bbw::gltf_skinning_transforms(rig, rot);
  nlohmann::json handles = nlohmann::json::array();
  for (size_t j = 0; j < T.size(); ++j) {
    nlohmann::json m = nlohmann::json::array();
    for (int i = 0; i < 3; ++i) m.push_back({T[j](i, 0), T[j](i, 1), T[j](i, 2), T[j](i, 3)});
    handles.push_back({{"handle", static_cast<int>(j)}, {"matrix", m}});
  }
  std::ofstream(dir / "pose.json") << nlohmann::json{{"handles", handles}}.dump();
  const bbw::test::CliRun d =
      bbw::test::run_bbw("deform " + (dir / "out.glb").string() + " --pose " +
                             (dir / "pose.json").string() + " -o " + (dir / "posed.obj").string(),
                         dir);
  ASSERT_EQ(d.code, 0) << d.err;
  const bbw::TriMesh posed = bbw::read_triangle_mesh((dir / "posed.obj").string());
  // The expected positions, skinned here as glTF does.
  Eigen::Index at = 0;
  double max_diff = 0.0, max_move = 0.0;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
  for (const bbw::GltfPart& p : rig.parts) {
    ASSERT_LE(at + p.V.rows(), posed.V.rows());
    for (Eigen::Index v = 0; v < p.V.rows(); ++v, ++at) {
      const Eigen::Vector3d x = p.V.row(v).transpose();
      lo = lo.cwiseMin(x);
      hi = hi.cwiseMax(x);
      Eigen::Vector3d y = Eigen::Vector3d::Zero();
      for (Eigen::Index k = 0; k < p.J.cols(); ++k)
        if (p.J(v, k) >= 0) y += p.W(v, k) * (T[static_cast<size_t>(p.J(v, k))] * x);
      max_diff = std::max(max_diff, (y - posed.V.row(at).transpose()).norm());
      max_move = std::max(max_move, (y - x).norm());
    }
  }
  EXPECT_EQ(at, posed.V.rows());
  const double size = (hi - lo).norm();
  EXPECT_GT(max_move, 0.1 * size);  // a real pose
  EXPECT_LT(max_diff, 1e-5 * size) << "max |difference| " << max_diff;
  // A glTF brings its own weights: W or HANDLES with it is a usage error.
  EXPECT_EQ(
      bbw::test::run_bbw("deform " + (dir / "out.glb").string() + " W.dmat h.tgf --pose " +
                             (dir / "pose.json").string() + " -o " + (dir / "p2.obj").string(),
                         dir)
          .code,
      1);
  fs::remove_all(dir);
}

}  // namespace
