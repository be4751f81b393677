// `bbw mesh` and the automatic meshing of `bbw weights`, end to end.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "bbw/io.hpp"
#include "bbw/meshing.hpp"
#include "cli_run.hpp"

namespace fs = std::filesystem;

namespace {

using bbw::test::CliRun;
using bbw::test::run_bbw;

nlohmann::json read_json(const fs::path& p) {
  std::ifstream f(p);
  return nlohmann::json::parse(f);
}

class CliMesh : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("bbw-cli-mesh-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
    // A closed box surface 2 x 1 x 1 (OBJ) and handles: two points and a bone (TGF).
    Eigen::MatrixXd V(8, 3);
    for (int c = 0; c < 8; ++c) V.row(c) << 2.0 * (c & 1), (c >> 1) & 1, (c >> 2) & 1;
    Eigen::MatrixXi F(12, 3);
    F << 0, 2, 3, 0, 3, 1, 4, 5, 7, 4, 7, 6, 0, 1, 5, 0, 5, 4, 2, 6, 7, 2, 7, 3, 0, 4, 6, 0, 6, 2,
        1, 3, 7, 1, 7, 5;
    bbw::write_obj(p("box.obj"), V, F);
    std::ofstream tgf(dir_ / "box.tgf");
    tgf << "1 0.2 0.5 0.5\n2 1.8 0.5 0.5\n3 0.6 0.4 0.4\n4 1.4 0.6 0.6\n#\n3 4\n#\n";
    std::ofstream bad(dir_ / "outside.tgf");
    bad << "1 0.2 0.5 0.5\n2 2.5 0.5 0.5\n#\n#\n";
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string p(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

TEST_F(CliMesh, WeightsMeshesASurfaceAndWritesOneRowPerShapeVertex) {
  const CliRun r = run_bbw("weights " + p("box.obj") + " " + p("box.tgf") + " -o " + p("W.dmat") +
                               " --elements 2000 --domain-out " + p("domain.mesh") + " --report " +
                               p("report.json"),
                           dir_);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("meshed with tetgen"), std::string::npos) << r.err;
  const Eigen::MatrixXd W = bbw::read_dmat(p("W.dmat"));
  ASSERT_EQ(W.rows(), 8);  // the box's own vertices
  ASSERT_EQ(W.cols(), 3);
  EXPECT_GE(W.minCoeff(), 0.0);
  EXPECT_LE(W.maxCoeff(), 1.0);
  for (Eigen::Index i = 0; i < W.rows(); ++i) EXPECT_NEAR(W.row(i).sum(), 1.0, 1e-12);
  // Corner 0 (0,0,0) is nearer the first point handle than corner 1 (2,0,0) is, and the
  // other way round for the second.
  EXPECT_GT(W(0, 0), W(1, 0));
  EXPECT_GT(W(1, 1), W(0, 1));
  const nlohmann::json j = read_json(dir_ / "report.json");
  EXPECT_EQ(j["meshing"]["method"], "tetgen");
  EXPECT_GT(j["meshing"]["seconds"].get<double>(), 0.0);
  EXPECT_EQ(j["output_rows"], 8);
  // The saved domain is the one solved on.
  const bbw::TetMesh D = bbw::read_tet_mesh(p("domain.mesh"));
  EXPECT_EQ(D.T.rows(), j["elements"].get<long>());
}

TEST_F(CliMesh, MeshThenWeightsOnTheDomainIsCertified) {
  CliRun r = run_bbw("mesh " + p("box.obj") + " " + p("box.tgf") + " -o " + p("d.mesh") +
                         " --max-volume 0.002 --report " + p("mesh.json"),
                     dir_);
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json m = read_json(dir_ / "mesh.json");
  EXPECT_EQ(m["method"], "tetgen");
  // Max volume 0.002 on a volume of 2: at least 1000 tets.
  EXPECT_GE(m["elements"].get<long>(), 1000);
  r = run_bbw("weights " + p("d.mesh") + " " + p("box.tgf") + " --normalize none -o " +
                  p("W.dmat") + " --report " + p("w.json"),
              dir_);
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json w = read_json(dir_ / "w.json");
  EXPECT_EQ(w["status"], "converged");
  // Certified at the default --accuracy 1e-5: the bound on max |W - W*|.
  EXPECT_LE(w["error_bound"].get<double>(), 1e-5);
  EXPECT_EQ(w["vertices"], m["vertices"]);
}

TEST_F(CliMesh, HandleOutsideExitsTwoNamingItAndWritesNothing) {
  // Without --strict the character path moves the point inside (tests/character).
  const CliRun r = run_bbw(
      "weights " + p("box.obj") + " " + p("outside.tgf") + " -o " + p("W.dmat") + " --strict",
      dir_);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("point handle 1"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "W.dmat"));
  const CliRun m = run_bbw("mesh " + p("box.obj") + " " + p("box.tgf") + " -o " + p("d.obj"), dir_);
  EXPECT_EQ(m.code, 2) << m.err;  // a 3D domain is written as .mesh
  EXPECT_FALSE(fs::exists(dir_ / "d.obj"));
}

// The arm of the libigl tutorial: one command from the surface and its skeleton.
TEST_F(CliMesh, MeshRefusesOneFileForTwoOutputs) {
  const CliRun r = run_bbw("mesh " + p("box.obj") + " " + p("box.tgf") + " -o " + p("d.mesh") +
                               " --report " + p("d.mesh"),
                           dir_);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_FALSE(fs::exists(p("d.mesh")));
}

TEST(HeavyMesh3dCli, ArmWeightsInOneCommand) {
  const std::string data = BBW_SHARED_DATA;
  if (!fs::exists(data + "/rigs/arm.obj")) GTEST_SKIP() << "no shared data at " << data;
  const fs::path dir = fs::temp_directory_path() / ("bbw-cli-arm-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const CliRun r = run_bbw("weights " + data + "/rigs/arm.obj " + data + "/rigs/arm.tgf -o " +
                               (dir / "W.dmat").string() + " --report " + (dir / "r.json").string(),
                           dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const Eigen::MatrixXd W = bbw::read_dmat((dir / "W.dmat").string());
  EXPECT_EQ(W.rows(), 8311);
  EXPECT_EQ(W.cols(), 4);
  EXPECT_GE(W.minCoeff(), 0.0);
  EXPECT_LE(W.maxCoeff(), 1.0);
  for (Eigen::Index i = 0; i < W.rows(); ++i) ASSERT_NEAR(W.row(i).sum(), 1.0, 1e-12) << i;
  const nlohmann::json j = read_json(dir / "r.json");
  // The character path: the arm is clean (nothing adapted); at its default size the
  // surface is finer than the domain, so the winding-number path subsamples it.
  EXPECT_EQ(j["meshing"]["method"], "winding-number");
  EXPECT_TRUE(j["adaptations"].empty()) << j["adaptations"].dump();
  fs::remove_all(dir);
}

}  // namespace
