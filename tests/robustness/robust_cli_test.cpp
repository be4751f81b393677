// Nothing lost, nothing half-written: every command's outputs appear whole or not at all,
// never replace an input, and the exit codes are the documented ones (README, "Exit
// codes"; docs/robustness.md).
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "bbw/io.hpp"
#include "robustness/robust_util.hpp"

namespace bbw::robust {
namespace {

namespace fs = std::filesystem;

class RobustCli : public ::testing::Test {
 protected:
  void SetUp() override {
    const Grid g = grid(6);
    domain_ = dir_.write("sq.obj", obj_text(g.V, g.F));
    Eigen::MatrixXd C(3, 2);
    C << 0, 0, 1, 1, 1, 0;
    handles_ = dir_.write("h.tgf", tgf_text(C));
  }
  CliRun bbw(const std::string& args) { return run_cli(args, dir_.path() / "run"); }
  std::string weights_args(const std::string& out) const {
    return "weights " + q(domain_) + " " + q(handles_) + " -o " + q(out);
  }
  // A run that cannot converge: one active-set iteration from the unconstrained start, with
  // interior handles whose supports need several (inputs written on first use).
  std::string unconverged_args(const std::string& out) {
    if (fine_.empty()) {
      const Grid g = grid(25);
      fine_ = dir_.write("fine.obj", obj_text(g.V, g.F));
      Eigen::MatrixXd C(4, 2);
      C << 0.25, 0.25, 0.75, 0.25, 0.5, 0.75, 0.5, 0.5;
      fine_handles_ = dir_.write("fine.tgf", tgf_text(C));
    }
    return "weights " + q(fine_) + " " + q(fine_handles_) + " -o " + q(out) +
           " --max-iter 1 --admm 0";
  }
  // The inputs are byte for byte what SetUp wrote.
  void expect_inputs_intact() {
    const Grid g = grid(6);
    EXPECT_EQ(read_text(domain_), obj_text(g.V, g.F));
    Eigen::MatrixXd C(3, 2);
    C << 0, 0, 1, 1, 1, 0;
    EXPECT_EQ(read_text(handles_), tgf_text(C));
  }
  // No temporary file of an atomic write is left in the folder.
  void expect_no_temporaries() {
    for (const std::string& name : entries(dir_.path()))
      EXPECT_EQ(name.find(".tmp."), std::string::npos) << "left behind: " << name;
  }
  TempDir dir_;
  std::string domain_, handles_, fine_, fine_handles_;
};

TEST_F(RobustCli, SuccessWritesExactlyTheOutputs) {
  const CliRun r = bbw(weights_args(dir_.file("W.dmat")) + " --report " + q(dir_.file("r.json")));
  ASSERT_EQ(r.code, 0) << r.describe();
  EXPECT_EQ(entries(dir_.path()),
            (std::set<std::string>{"sq.obj", "h.tgf", "W.dmat", "r.json", "run"}));
  EXPECT_EQ(read_dmat(dir_.file("W.dmat")).rows(), 36);
}

// An output that names an input, however spelled (relative, "..", a symbolic or hard link),
// is refused before anything is read or written.
TEST_F(RobustCli, OutputEqualToAnInputIsRefused) {
  fs::create_symlink(domain_, dir_.file("link.obj"));
  fs::create_hard_link(handles_, dir_.file("hard.tgf"));
  const std::string sub = (dir_.path() / "run" / ".." / "sq.obj").string();
  fs::create_directories(dir_.path() / "run");
  for (const std::string& out :
       {domain_, handles_, sub, dir_.file("link.obj"), dir_.file("hard.tgf")}) {
    SCOPED_TRACE(out);
    for (const std::string& flag : {std::string(" -o "), std::string(" -o x.dmat --report ")}) {
      const CliRun r = bbw("weights " + q(domain_) + " " + q(handles_) + flag + q(out));
      EXPECT_EQ(r.code, 2) << r.describe();
      EXPECT_NE(r.err.find("refusing to overwrite an input"), std::string::npos) << r.err;
      EXPECT_NE(r.err.find(out), std::string::npos) << r.err;
      expect_inputs_intact();
    }
  }
  expect_no_temporaries();
}

// The TetGen reader opens the sibling file too (.node <-> .ele): it is an input as well.
TEST_F(RobustCli, TetGenSiblingIsAnInput) {
  const std::string node = dir_.write("c.node", "4 3 0 0\n0 0 0 0\n1 1 0 0\n2 0 1 0\n3 0 0 1\n");
  const std::string ele = dir_.write("c.ele", "1 4 0\n0 0 1 2 3\n");
  const std::string h = dir_.write("c.tgf", "1 0 0 0\n2 1 0 0\n#\n#\n");
  for (const std::string& flag : {std::string(" -o "), std::string(" -o x.dmat --report ")}) {
    const CliRun r = bbw("weights " + q(node) + " " + q(h) + flag + q(ele));
    EXPECT_EQ(r.code, 2) << r.describe();
    EXPECT_NE(r.err.find("refusing to overwrite an input"), std::string::npos) << r.err;
    EXPECT_EQ(read_text(ele), "1 4 0\n0 0 1 2 3\n");
  }
}

// A failed run leaves an existing output untouched, and a new one never appears.
TEST_F(RobustCli, FailureKeepsAnExistingOutputAndCreatesNone) {
  const std::string w = dir_.write("W.dmat", "old weights\n");
  const std::string bad = dir_.write("bad.obj", "v 0 0 0\nv 1 0 0\nf 1 2 3\n");
  CliRun r = bbw("weights " + q(bad) + " " + q(handles_) + " -o " + q(w));
  EXPECT_EQ(r.code, 2) << r.describe();
  EXPECT_NE(r.err.find(bad + ":3"), std::string::npos) << r.err;
  EXPECT_EQ(read_text(w), "old weights\n");
  // Not converged (exit 3): the weights are not written, the report is.
  r = bbw(unconverged_args(w) + " --report " + q(dir_.file("r.json")));
  EXPECT_EQ(r.code, 3) << r.describe();
  EXPECT_EQ(read_text(w), "old weights\n");
  EXPECT_TRUE(fs::exists(dir_.file("r.json")));
  // A bad input creates nothing.
  r = bbw("weights " + q(bad) + " " + q(handles_) + " -o " + q(dir_.file("new.dmat")) +
          " --report " + q(dir_.file("new.json")));
  EXPECT_EQ(r.code, 2) << r.describe();
  EXPECT_FALSE(fs::exists(dir_.file("new.dmat")));
  EXPECT_FALSE(fs::exists(dir_.file("new.json")));
  expect_no_temporaries();
}

// An output that cannot be written (missing folder, unknown format) is an error naming it,
// and leaves nothing behind.
TEST_F(RobustCli, UnwritableOutputIsNamed) {
  const std::string missing = dir_.file("no/such/folder/W.dmat");
  CliRun r = bbw(weights_args(missing));
  EXPECT_EQ(r.code, 2) << r.describe();
  EXPECT_NE(r.err.find(missing), std::string::npos) << r.err;
  r = bbw(weights_args(dir_.file("W.txt")));
  EXPECT_EQ(r.code, 2) << r.describe();
  EXPECT_NE(r.err.find("unknown weights format"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_.file("W.txt")));
  if (::geteuid() != 0) {  // root writes anywhere
    fs::create_directories(dir_.path() / "ro");
    fs::permissions(dir_.path() / "ro", fs::perms::owner_read | fs::perms::owner_exec);
    r = bbw(weights_args(dir_.file("ro/W.dmat")));
    EXPECT_EQ(r.code, 2) << r.describe();
    EXPECT_NE(r.err.find("ro/W.dmat"), std::string::npos) << r.err;
    fs::permissions(dir_.path() / "ro", fs::perms::owner_all);
  }
  expect_no_temporaries();
}

// Exit codes: 0 success, 1 usage, 2 bad input, 3 not certified (see the README).
TEST_F(RobustCli, ExitCodesAreTheDocumentedOnes) {
  EXPECT_EQ(bbw(weights_args(dir_.file("W.dmat"))).code, 0);
  EXPECT_EQ(bbw("").code, 1);
  EXPECT_EQ(bbw("weights").code, 1);
  EXPECT_EQ(bbw("weights " + q(domain_) + " " + q(handles_)).code, 1);  // no -o
  EXPECT_EQ(bbw(weights_args(dir_.file("W.dmat")) + " --tol").code, 1);
  EXPECT_EQ(bbw(weights_args(dir_.file("W.dmat")) + " --threads many").code, 1);
  EXPECT_EQ(bbw(weights_args(dir_.file("W.dmat")) + " --frobnicate").code, 1);
  EXPECT_EQ(bbw("frobnicate").code, 1);
  const CliRun missing = bbw("weights " + q(dir_.file("none.obj")) + " " + q(handles_) + " -o " +
                             q(dir_.file("W2.dmat")));
  EXPECT_EQ(missing.code, 2);
  EXPECT_NE(missing.err.find(dir_.file("none.obj") + ": cannot open file"), std::string::npos)
      << missing.err;
  const CliRun folder = bbw("weights " + q(dir_.path().string()) + "/run " + q(handles_) + " -o " +
                            q(dir_.file("W2.dmat")));
  EXPECT_EQ(folder.code, 2) << folder.describe();
  EXPECT_EQ(bbw(unconverged_args(dir_.file("W2.dmat"))).code, 3);
  EXPECT_FALSE(fs::exists(dir_.file("W2.dmat")));
  // Invalid option values that parse are bad input, not a crash.
  const CliRun tol = bbw(weights_args(dir_.file("W2.dmat")) + " --tol -1");
  EXPECT_EQ(tol.code, 2) << tol.describe();
  EXPECT_NE(tol.err.find("tol"), std::string::npos) << tol.err;
  EXPECT_FALSE(fs::exists(dir_.file("W2.dmat")));
}

// `bench weights` writes nothing and fails like `weights` on bad input.
TEST_F(RobustCli, BenchFailsLikeWeights) {
  const std::string bad = dir_.write("bad.obj", "v 0 0 0\nv 1 0 0\nf 1 2 3\n");
  const CliRun r = bbw("bench weights " + q(bad) + " " + q(handles_));
  EXPECT_EQ(r.code, 2) << r.describe();
  EXPECT_NE(r.err.find(bad), std::string::npos) << r.err;
  EXPECT_EQ(entries(dir_.path()), (std::set<std::string>{"sq.obj", "h.tgf", "bad.obj", "run"}));
}

// `demo -o` onto a regular file is a system failure (exit 4) naming it, not a crash.
TEST_F(RobustCli, DemoIntoAFileIsNamed) {
  const std::string file = dir_.write("taken", "not a folder\n");
  const CliRun r = bbw("demo --example bar -o " + q(file));
  EXPECT_EQ(r.code, 2) << r.describe();
  EXPECT_NE(r.err.find("not a folder"), std::string::npos) << r.err;
  EXPECT_FALSE(r.signalled) << r.describe();
  EXPECT_NE(r.err.find(file), std::string::npos) << r.err;
  EXPECT_EQ(read_text(file), "not a folder\n");
}

}  // namespace
}  // namespace bbw::robust
