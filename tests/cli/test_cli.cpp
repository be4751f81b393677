// The bbw command line end to end: outputs, reports, exit codes, refusals.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "bbw/examples.hpp"
#include "bbw/gltf.hpp"
#include "bbw/io.hpp"
#include "bbw/skinning.hpp"
#include "cli_run.hpp"

namespace fs = std::filesystem;

namespace {

using bbw::test::CliRun;
using bbw::test::run_bbw;

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("bbw-cli-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
    // A planar bar mesh (OBJ, z = 0) and its three point handles (TGF).
    const bbw::Example ex = bbw::make_example("bar");
    Eigen::MatrixXd V3 = Eigen::MatrixXd::Zero(ex.V.rows(), 3);
    V3.leftCols(2) = ex.V;
    bbw::write_obj((dir_ / "bar.obj").string(), V3, ex.T);
    std::ofstream tgf(dir_ / "bar.tgf");
    for (Eigen::Index j = 0; j < ex.H.P.size(); ++j)
      tgf << j + 1 << " " << ex.H.C(ex.H.P[j], 0) << " " << ex.H.C(ex.H.P[j], 1) << " 0\n";
    tgf << "#\n#\n";
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string p(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

TEST_F(Cli, WeightsWritesDmatAndReport) {
  const CliRun r = run_bbw("weights " + p("bar.obj") + " " + p("bar.tgf") + " -o " + p("W.dmat") +
                               " --normalize none --report " + p("report.json"),
                           dir_);
  ASSERT_EQ(r.code, 0) << r.err;
  const Eigen::MatrixXd W = bbw::read_dmat(p("W.dmat"));
  EXPECT_EQ(W.rows(), 451);
  EXPECT_EQ(W.cols(), 3);
  EXPECT_GE(W.minCoeff(), 0.0);
  EXPECT_LE(W.maxCoeff(), 1.0);
  std::ifstream f(p("report.json"));
  const nlohmann::json j = nlohmann::json::parse(f);
  EXPECT_EQ(j["status"], "converged");
  EXPECT_EQ(j["per_handle"].size(), 3u);
  // The default stop: every handle's certified error bound within --accuracy 1e-5.
  EXPECT_LE(j["error_bound"].get<double>(), 1e-5);
  EXPECT_EQ(j["accuracy"].get<double>(), 1e-5);
  for (const auto& h : j["per_handle"]) EXPECT_LE(h["error_bound"].get<double>(), 1e-5);
  EXPECT_TRUE(j.contains("max_kkt"));
  EXPECT_EQ(j["vertices"], 451);
  EXPECT_TRUE(j["timings"].contains("total_s"));
}

TEST_F(Cli, CsvAndBinaryDmatAgree) {
  ASSERT_EQ(
      run_bbw("weights " + p("bar.obj") + " " + p("bar.tgf") + " -o " + p("W.dmat") + " --binary",
              dir_)
          .code,
      0);
  ASSERT_EQ(
      run_bbw("weights " + p("bar.obj") + " " + p("bar.tgf") + " -o " + p("W.csv"), dir_).code, 0);
  const Eigen::MatrixXd W = bbw::read_dmat(p("W.dmat"));
  std::ifstream f(p("W.csv"));
  std::string line;
  int rows = 0;
  while (std::getline(f, line)) {
    std::stringstream ss(line);
    std::string cell;
    int c = 0;
    while (std::getline(ss, cell, ',')) EXPECT_EQ(std::stod(cell), W(rows, c++));
    EXPECT_EQ(c, 3);
    ++rows;
  }
  EXPECT_EQ(rows, 451);
}

TEST_F(Cli, BadInputExitsTwoAndWritesNothing) {
  std::ofstream(p("broken.obj")) << "v 0 0 0\nv 1 0 0\nf 1 2 7\n";
  const CliRun r =
      run_bbw("weights " + p("broken.obj") + " " + p("bar.tgf") + " -o " + p("W.dmat"), dir_);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("broken.obj"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(p("W.dmat")));
}

TEST_F(Cli, HandleOffTheMeshIsAnError) {
  std::ofstream(p("off.tgf")) << "1 0 0 0\n2 5 5 0\n#\n#\n";
  const CliRun r =
      run_bbw("weights " + p("bar.obj") + " " + p("off.tgf") + " -o " + p("W.dmat"), dir_);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("handle"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(p("W.dmat")));
}

TEST_F(Cli, RefusesToOverwriteAnInput) {
  const CliRun r =
      run_bbw("weights " + p("bar.obj") + " " + p("bar.tgf") + " -o " + p("bar.tgf"), dir_);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("overwrite"), std::string::npos) << r.err;
}

TEST_F(Cli, NotConvergedExitsThreeWithoutWeights) {
  const CliRun r = run_bbw("weights " + p("bar.obj") + " " + p("bar.tgf") + " -o " + p("W.dmat") +
                               " --max-iter 1 --admm 0 --report " + p("r.json"),
                           dir_);
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_FALSE(fs::exists(p("W.dmat")));
  EXPECT_TRUE(fs::exists(p("r.json")));
}

// Stopped by the iteration cap with weights certified within an 8-bit step: they are
// written, and the warning says how far they are from what was asked.
TEST_F(Cli, ShortOfTheAccuracyButUsableIsWrittenWithAWarning) {
  const CliRun r = run_bbw("weights " + p("bar.obj") + " " + p("bar.tgf") + " -o " + p("W.dmat") +
                               " --accuracy 1e-14 --max-iter 3 --normalize none",
                           dir_);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::exists(p("W.dmat")));
  EXPECT_NE(r.err.find("warning: the weights are certified to within"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("the asked 1.00e-14 (stopped at the iteration limit)"), std::string::npos)
      << r.err;
}

TEST_F(Cli, UsageErrorExitsOne) {
  EXPECT_EQ(run_bbw("weights", dir_).code, 1);
  EXPECT_EQ(run_bbw("frobnicate", dir_).code, 1);
  EXPECT_EQ(run_bbw("weights a b -o c --normalize sideways", dir_).code, 1);
}

TEST_F(Cli, BenchPrintsJsonWithRatio) {
  ASSERT_EQ(run_bbw("bench weights " + p("bar.obj") + " " + p("bar.tgf"), dir_).code, 0);
  std::ifstream f(dir_ / "stdout.txt");
  std::string line, last;
  while (std::getline(f, line))
    if (!line.empty()) last = line;
  const nlohmann::json j = nlohmann::json::parse(last);
  EXPECT_GT(j["ratio"].get<double>(), 0.0);
  EXPECT_GT(j["unconstrained_s"].get<double>(), 0.0);
  EXPECT_EQ(j["status"], "converged");
}

// bbw restarts itself with glibc's malloc on transparent huge pages where the kernel has
// them, unless GLIBC_TUNABLES already says otherwise; `bench` reports which.
TEST_F(Cli, BenchReportsMallocHugePages) {
  auto bench_says = [&] {
    EXPECT_EQ(run_bbw("bench weights " + p("bar.obj") + " " + p("bar.tgf"), dir_).code, 0);
    std::ifstream f(dir_ / "stdout.txt");
    std::string line, last;
    while (std::getline(f, line))
      if (!line.empty()) last = line;
    return nlohmann::json::parse(last)["malloc_huge_pages"].get<bool>();
  };
  const char* old = std::getenv("GLIBC_TUNABLES");
  const std::string saved = old ? old : "";
  std::ifstream thp("/sys/kernel/mm/transparent_hugepage/enabled");
  std::string modes;
  const bool kernel_has_them =
      std::getline(thp, modes) && modes.find("[never]") == std::string::npos;
  unsetenv("GLIBC_TUNABLES");
  EXPECT_EQ(bench_says(), kernel_has_them);
  setenv("GLIBC_TUNABLES", "glibc.malloc.hugetlb=0", 1);
  EXPECT_FALSE(bench_says());
  if (old)
    setenv("GLIBC_TUNABLES", saved.c_str(), 1);
  else
    unsetenv("GLIBC_TUNABLES");
}

// Every command's help names its inputs and outputs with an example; `weights` shows the
// options a user decides before its meshing options and the solver's tuning knobs.
TEST_F(Cli, HelpShowsExamplesAndTheUsersOptionsFirst) {
  for (const std::string cmd :
       {"weights", "mesh", "demo", "deform", "export", "bench weights", "bench pose"}) {
    const CliRun r = run_bbw(cmd + " --help", dir_);
    ASSERT_EQ(r.code, 0) << cmd << ": " << r.err;
    std::ifstream f(dir_ / "stdout.txt");
    std::stringstream ss;
    ss << f.rdbuf();
    const std::string help = ss.str();
    EXPECT_NE(help.find("Example"), std::string::npos) << cmd << ":\n" << help;
    EXPECT_NE(help.find("bbw " + cmd + " "), std::string::npos) << cmd << ":\n" << help;
    if (cmd != "demo" && cmd != "bench pose") {
      EXPECT_NE(help.find("->"), std::string::npos) << cmd << ": no inputs -> outputs line";
    }
    if (cmd != "weights" && cmd != "bench weights") continue;
    const std::size_t advanced = help.find("\nAdvanced");
    ASSERT_NE(advanced, std::string::npos) << cmd << ":\n" << help;
    for (const char* knob : {"--admm ", "--admm-tol", "--admm-layout", "--admm-rho-scale",
                             "--local-rings", "--max-iter"})
      EXPECT_GT(help.find(knob), advanced) << cmd << ": " << knob << " before Advanced";
    for (const char* user : {"--normalize", "--tol", "--threads", "--max-memory", "--time-limit"})
      EXPECT_LT(help.find(user), advanced) << cmd << ": " << user << " not before Advanced";
    if (cmd == "weights") {
      EXPECT_LT(help.find("--output"), help.find("\nMeshing")) << help;
      EXPECT_LT(help.find("--time-limit"), help.find("--min-angle")) << help;
    }
  }
}

TEST_F(Cli, DemoWritesWeightsAndPicture) {
  const CliRun r = run_bbw("demo -o " + p("demo"), dir_);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::exists(p("demo/weights.png")));
  EXPECT_GT(fs::file_size(p("demo/weights.png")), 1000u);
  const Eigen::MatrixXd W = bbw::read_dmat(p("demo/weights.dmat"));
  for (Eigen::Index i = 0; i < W.rows(); ++i) ASSERT_NEAR(W.row(i).sum(), 1.0, 1e-12);
  // The deformation: a picture of the poses, each pose's mesh, and the bones' animation.
  EXPECT_GT(fs::file_size(p("demo/deform.png")), 1000u);
  const bbw::Example ex = bbw::make_example("gingerbread");
  ASSERT_FALSE(ex.poses.empty());
  for (const bbw::ExamplePose& pose : ex.poses) {
    const Eigen::MatrixXd U = bbw::read_triangle_mesh(p("demo/posed_" + pose.name + ".obj")).V;
    ASSERT_EQ(U.rows(), ex.V.rows()) << pose.name;
    // Posed by LBS with the written weights.
    const Eigen::MatrixXd expected = bbw::lbs(ex.V, W, pose.T);
    EXPECT_LT((U.leftCols(2) - expected).cwiseAbs().maxCoeff(), 1e-5) << pose.name;
    EXPECT_GT((U.leftCols(2) - ex.V).cwiseAbs().maxCoeff(), 0.05) << pose.name << " does not move";
  }
  const bbw::GltfSkin skin = bbw::read_gltf_skin(p("demo/animation.glb"));
  ASSERT_EQ(skin.animations.size(), 1u);
  EXPECT_EQ(skin.animations[0].size(), static_cast<std::size_t>(ex.H.BE.rows()));
  EXPECT_EQ(skin.animations[0][0].times.size(), ex.poses.size() + 2);  // rest, poses, rest
}

}  // namespace

TEST_F(Cli, MaxMemoryExitsFourWithTheEstimate) {
  const CliRun r = run_bbw(
      "weights " + p("bar.obj") + " " + p("bar.tgf") + " -o " + p("W.dmat") + " --max-memory 64K",
      dir_);
  EXPECT_EQ(r.code, 4) << r.err;
  EXPECT_NE(r.err.find("allowed (--max-memory)"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(p("W.dmat")));
  const CliRun bad = run_bbw(
      "weights " + p("bar.obj") + " " + p("bar.tgf") + " -o " + p("W.dmat") + " --max-memory lots",
      dir_);
  EXPECT_NE(bad.code, 0);
  EXPECT_NE(bad.err.find("not a memory size"), std::string::npos) << bad.err;
  const CliRun ok = run_bbw("weights " + p("bar.obj") + " " + p("bar.tgf") + " -o " + p("W.dmat") +
                                " --max-memory 4G --report " + p("r.json"),
                            dir_);
  ASSERT_EQ(ok.code, 0) << ok.err;
  std::ifstream rf(p("r.json"));
  const nlohmann::json rep = nlohmann::json::parse(rf);
  EXPECT_GT(rep["memory_estimate_bytes"].get<double>(), 0.0);
}

TEST_F(Cli, TimeLimitExitsThreeWithoutWeights) {
  const CliRun r = run_bbw(
      "weights " + p("bar.obj") + " " + p("bar.tgf") + " -o " + p("W.dmat") + " --time-limit 1e-9",
      dir_);
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("time limit"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(p("W.dmat")));
}

// Ctrl-C during a long solve: exit 130, nothing written. The solve is made long by a fine
// 3D example and a single thread; SIGINT arrives once it has started.
TEST_F(Cli, InterruptStopsCleanlyAndWritesNothing) {
  const std::string cmd =
      std::string(BBW_CLI) + " weights " + p("big.mesh") + " " + p("bar.tgf") + " -o " +
      p("W.dmat") + " --threads 1 --max-iter 100000 --admm 100000" + " --tol 1e-300 2> " +
      p("err.txt") + " & pid=$!; sleep 3; kill -INT $pid;" + " wait $pid; echo $? > " + p("rc.txt");
  const bbw::Example ex = bbw::make_example("bar3d", 2);
  bbw::write_medit(p("big.mesh"), bbw::TetMesh{ex.V, ex.T, {}});
  std::ofstream tgf(p("bar.tgf"));
  for (Eigen::Index j = 0; j < ex.H.C.rows(); ++j)
    tgf << j + 1 << " " << ex.H.C(j, 0) << " " << ex.H.C(j, 1) << " " << ex.H.C(j, 2) << "\n";
  tgf << "#\n";
  for (Eigen::Index e = 0; e < ex.H.BE.rows(); ++e)
    tgf << ex.H.BE(e, 0) + 1 << " " << ex.H.BE(e, 1) + 1 << "\n";
  tgf << "#\n";
  tgf.close();
  ASSERT_EQ(std::system(("bash -c '" + cmd + "'").c_str()), 0);
  std::ifstream rc(p("rc.txt"));
  int code = -1;
  rc >> code;
  std::ifstream ef(p("err.txt"));
  std::stringstream err;
  err << ef.rdbuf();
  EXPECT_EQ(code, 130) << err.str();
  EXPECT_NE(err.str().find("interrupted"), std::string::npos) << err.str();
  EXPECT_FALSE(fs::exists(p("W.dmat")));
}

TEST_F(Cli, TwoOutputsNamingOneFileAndUnknownFormatAreRefusedBeforeSolving) {
  const CliRun same = run_bbw("weights " + p("bar.obj") + " " + p("bar.tgf") + " -o " +
                                  p("W.dmat") + " --report " + p("W.dmat"),
                              dir_);
  EXPECT_EQ(same.code, 2) << same.err;
  EXPECT_NE(same.err.find("two outputs"), std::string::npos) << same.err;
  EXPECT_FALSE(fs::exists(p("W.dmat")));
  const CliRun fmt = run_bbw("weights " + p("bar.obj") + " " + p("bar.tgf") + " -o " + p("W.txt") +
                                 " --report " + p("r.json"),
                             dir_);
  EXPECT_EQ(fmt.code, 2) << fmt.err;
  EXPECT_NE(fmt.err.find("unknown weights format"), std::string::npos) << fmt.err;
  EXPECT_FALSE(fs::exists(p("r.json")));  // refused before the solve wrote its report
}
