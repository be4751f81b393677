// Bad files end to end. (1) The regression corpus (tests/corpus/<target>/, every input that
// ever broke a reader) and the fuzz seeds (fuzz/corpus/<target>/) replay through the fuzz
// harness in-process. (2) A corpus generated here, at run time, of truncated, corrupted
// (random byte flips, fixed seed) and mis-typed (one format's content under another's
// extension) versions of every format goes through `bbw weights`. (3) Every file of
// ../shared/data/bad/ goes through `bbw weights`. Each run must exit 0 with a complete,
// valid result or exit 2 with a message naming the file, never die of a signal, hang or
// leave a partial output.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "bbw/error.hpp"
#include "bbw/io.hpp"
#include "robustness/robust_util.hpp"

// The harness throws instead of aborting, so a regression fails the test.
namespace bbw::robust {
struct Finding : std::runtime_error {
  using std::runtime_error::runtime_error;
};
}  // namespace bbw::robust
#define BBW_FUZZ_FINDING(message) throw ::bbw::robust::Finding(message)
// The pose (BVH, pose files) and shape (SVG, PNG) readers are part of this build.
#define BBW_FUZZ_POSE
#define BBW_FUZZ_SHAPES
#include "../../fuzz/fuzz_common.hpp"

namespace bbw::robust {
namespace {

namespace fs = std::filesystem;

const fs::path kRepo = fs::path(__FILE__).parent_path().parent_path().parent_path();

std::vector<std::pair<std::string, fs::path>> corpus_files(const fs::path& root) {
  std::vector<std::pair<std::string, fs::path>> files;
  if (!fs::exists(root)) return files;
  for (const auto& target : fs::directory_iterator(root)) {
    if (!target.is_directory()) continue;
    for (const auto& f : fs::directory_iterator(target.path()))
      if (f.is_regular_file()) files.emplace_back(target.path().filename().string(), f.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

TEST(RobustCorpus, RegressionCorpusReplays) {
  // Empty so far: no fuzz finding yet (see tests/corpus/README.md).
  ASSERT_TRUE(fs::exists(kRepo / "tests" / "corpus" / "README.md"));
  const auto files = corpus_files(kRepo / "tests" / "corpus");
  for (const auto& [target, path] : files) {
    SCOPED_TRACE(path.string());
    try {
      (void)fuzz::run_target(target, read_text(path));
    } catch (const Finding& f) {
      ADD_FAILURE() << target << " on " << path << ": " << f.what();
    }
  }
}

TEST(RobustCorpus, FuzzSeedsAreValidFiles) {
  const auto files = corpus_files(kRepo / "fuzz" / "corpus");
  ASSERT_GE(files.size(), 10u);
  for (const auto& [target, path] : files) {
    SCOPED_TRACE(path.string());
    EXPECT_TRUE(fuzz::run_target(target, read_text(path))) << target << " rejects its seed";
  }
}

// ---------------------------------------------------------------------------------------
// The generated corpus.

std::string binary_stl(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  std::string s(80, ' ');
  const std::uint32_t n = static_cast<std::uint32_t>(F.rows());
  s.append(reinterpret_cast<const char*>(&n), 4);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    float t[12] = {0, 0, 1};
    for (int k = 0; k < 3; ++k)
      for (int d = 0; d < 3; ++d)
        t[3 + 3 * k + d] = d < V.cols() ? static_cast<float>(V(F(f, k), d)) : 0.0f;
    s.append(reinterpret_cast<const char*>(t), sizeof t);
    s.append(2, '\0');
  }
  return s;
}

std::string ascii_stl(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  std::string s = "solid grid\n";
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    s += "facet normal 0 0 1\nouter loop\n";
    for (int k = 0; k < 3; ++k)
      s += "vertex " + num(V(F(f, k), 0)) + " " + num(V(F(f, k), 1)) + " 0\n";
    s += "endloop\nendfacet\n";
  }
  return s + "endsolid grid\n";
}

std::string ply(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, bool binary) {
  std::string s = std::string("ply\nformat ") + (binary ? "binary_little_endian" : "ascii") +
                  " 1.0\nelement vertex " + std::to_string(V.rows()) +
                  "\nproperty float x\nproperty float y\nproperty float z\nelement face " +
                  std::to_string(F.rows()) +
                  "\nproperty list uchar int vertex_indices\nend_header\n";
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    const float p[3] = {static_cast<float>(V(i, 0)), static_cast<float>(V(i, 1)), 0.0f};
    if (binary)
      s.append(reinterpret_cast<const char*>(p), sizeof p);
    else
      s += num(p[0]) + " " + num(p[1]) + " 0\n";
  }
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const int t[3] = {F(f, 0), F(f, 1), F(f, 2)};
    if (binary) {
      s.push_back(3);
      s.append(reinterpret_cast<const char*>(t), sizeof t);
    } else {
      s += "3 " + std::to_string(t[0]) + " " + std::to_string(t[1]) + " " + std::to_string(t[2]) +
           "\n";
    }
  }
  return s;
}

std::string off(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  std::string s = "OFF\n" + std::to_string(V.rows()) + " " + std::to_string(F.rows()) + " 0\n";
  for (Eigen::Index i = 0; i < V.rows(); ++i) s += num(V(i, 0)) + " " + num(V(i, 1)) + " 0\n";
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    s += "3 " + std::to_string(F(f, 0)) + " " + std::to_string(F(f, 1)) + " " +
         std::to_string(F(f, 2)) + "\n";
  return s;
}

std::string tetgen_node(const Eigen::MatrixXd& V) {
  std::string s = std::to_string(V.rows()) + " 3 0 0\n";
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    s += std::to_string(i) + " " + num(V(i, 0)) + " " + num(V(i, 1)) + " " + num(V(i, 2)) + "\n";
  return s;
}

std::string tetgen_ele(const Eigen::MatrixXi& T) {
  std::string s = std::to_string(T.rows()) + " 4 0\n";
  for (Eigen::Index t = 0; t < T.rows(); ++t)
    s += std::to_string(t) + " " + std::to_string(T(t, 0)) + " " + std::to_string(T(t, 1)) + " " +
         std::to_string(T(t, 2)) + " " + std::to_string(T(t, 3)) + "\n";
  return s;
}

// One file of a valid rig and the role it plays on the command line.
enum class Role { domain2d, domain3d, node, ele, handles2d };
struct Subject {
  std::string name;  // file name, whose extension selects the reader
  std::string contents;
  Role role;
};

struct Rigs {
  Grid g = grid(3);
  Cube c = cube(2);
  std::string handles2d, handles3d, node, ele;
  std::vector<Subject> subjects;
  Rigs() {
    Eigen::MatrixXd C2(3, 2), C3(3, 3);
    C2 << 0, 0, 1, 1, 1, 0;
    C3 << 0, 0, 0, 1, 1, 1, 1, 0, 0;
    handles2d = tgf_text(C2);
    handles3d = tgf_text(C3);
    node = tetgen_node(c.V);
    ele = tetgen_ele(c.T);
    subjects = {
        {"a.obj", obj_text(g.V, g.F), Role::domain2d},
        {"a.off", off(g.V, g.F), Role::domain2d},
        {"a.ply", ply(g.V, g.F, false), Role::domain2d},
        {"b.ply", ply(g.V, g.F, true), Role::domain2d},
        {"a.stl", ascii_stl(g.V, g.F), Role::domain2d},
        {"b.stl", binary_stl(g.V, g.F), Role::domain2d},
        {"a.mesh", medit_text(c.V, c.T), Role::domain3d},
        {"a.node", node, Role::node},
        {"a.ele", ele, Role::ele},
        {"a.tgf", handles2d, Role::handles2d},
        {"a.json", R"({"points": [[0, 0], {"name": "top", "position": [1, 1]}, [1, 0]]})",
         Role::handles2d},
    };
  }
};

struct Case {
  std::string kind;  // "truncated", "corrupted", "mis-typed as"
  const Subject* subject;
  std::string contents;
};

std::vector<Case> generate(const Rigs& rigs) {
  std::vector<Case> cases;
  std::mt19937 rng(5);
  for (const Subject& s : rigs.subjects) {
    const std::size_t n = s.contents.size();
    for (std::size_t cut : {std::size_t(0), n / 4, n / 2, 3 * n / 4, n - 1})
      cases.push_back({"truncated at " + std::to_string(cut), &s, s.contents.substr(0, cut)});
    for (int trial = 0; trial < 4; ++trial) {
      std::string m = s.contents;
      const int flips = 1 + static_cast<int>(rng() % 8);
      for (int k = 0; k < flips; ++k) m[rng() % n] ^= static_cast<char>(1 + rng() % 255);
      cases.push_back({"corrupted (trial " + std::to_string(trial) + ")", &s, m});
    }
    for (const Subject& other : rigs.subjects)
      if (other.name != s.name && fs::path(other.name).extension() != fs::path(s.name).extension())
        cases.push_back({"holding the contents of " + other.name, &s, other.contents});
  }
  return cases;
}

// The command line and the checks for one case, run in its own folder.
struct Outcome {
  std::string failure;  // empty: as required
  int code = 0;
};

Outcome run_case(const Rigs& rigs, const Case& c, const fs::path& dir) {
  fs::create_directories(dir);
  auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream f(dir / name, std::ios::binary);
    f.write(text.data(), static_cast<std::streamsize>(text.size()));
    return (dir / name).string();
  };
  const std::string subject = write(c.subject->name, c.contents);
  std::string domain, handles, other;
  switch (c.subject->role) {
    case Role::domain2d:
      domain = subject;
      handles = write("h.tgf", rigs.handles2d);
      break;
    case Role::domain3d:
      domain = subject;
      handles = write("h.tgf", rigs.handles3d);
      break;
    case Role::node:
      domain = subject;
      other = write("a.ele", rigs.ele);
      handles = write("h.tgf", rigs.handles3d);
      break;
    case Role::ele:
      other = domain = write("a.node", rigs.node);
      handles = write("h.tgf", rigs.handles3d);
      break;
    case Role::handles2d:
      domain = write("d.obj", obj_text(rigs.g.V, rigs.g.F));
      handles = subject;
      break;
  }
  const std::string out = (dir / "W.dmat").string();
  const std::set<std::string> before = entries(dir);
  const CliRun r =
      run_cli("weights " + q(domain) + " " + q(handles) + " -o " + q(out), dir / "run", 60);
  Outcome o;
  o.code = r.code;
  auto fail = [&](const std::string& why) { o.failure = why + "; " + r.describe(); };
  if (r.signalled || r.timed_out) {
    fail("killed");
  } else if (r.code == 2) {
    if (r.err.find(subject) == std::string::npos &&
        (other.empty() || r.err.find(other) == std::string::npos))
      fail("the message does not name " + subject);
    std::set<std::string> after = entries(dir);
    after.erase("run");
    if (after != before) fail("the failed run left files behind");
  } else if (r.code == 0) {
    // A correct result: the file read as the library reads it, whole weights for it.
    try {
      const Eigen::MatrixXd W = read_dmat(out);
      const Eigen::Index rows = read_domain(domain).domain.V.rows();
      const Eigen::Index cols = read_handles(handles).num_weights();
      if (W.rows() != rows || W.cols() != cols || W.minCoeff() < 0 || W.maxCoeff() > 1)
        fail("a wrong result");
      for (Eigen::Index i = 0; i < W.rows() && o.failure.empty(); ++i)
        if (std::abs(W.row(i).sum() - 1) > 1e-9) fail("rows do not sum to 1");
    } catch (const std::exception& e) {
      fail(std::string("exit 0 but the result cannot be checked: ") + e.what());
    }
  } else {
    fail("an undocumented exit code");
  }
  return o;
}

TEST(RobustCorpus, GeneratedCorpusThroughTheCli) {
  const Rigs rigs;
  const std::vector<Case> cases = generate(rigs);
  ASSERT_GT(cases.size(), 150u);
  TempDir dir;
  std::vector<Outcome> outcomes(cases.size());
  std::atomic<std::size_t> next{0};
  std::vector<std::thread> workers;
  for (int w = 0; w < 4; ++w) {
    workers.emplace_back([&] {
      for (std::size_t i; (i = next++) < cases.size();)
        outcomes[i] = run_case(rigs, cases[i], dir.path() / ("case-" + std::to_string(i)));
    });
  }
  for (std::thread& t : workers) t.join();
  int ok = 0, refused = 0;
  for (std::size_t i = 0; i < cases.size(); ++i) {
    EXPECT_TRUE(outcomes[i].failure.empty())
        << cases[i].subject->name << " " << cases[i].kind << ": " << outcomes[i].failure;
    (outcomes[i].code == 0 ? ok : refused)++;
  }
  // Every mis-typed file and most damaged ones are refused; some damage is harmless (a cut
  // after the last element, a flipped digit in a coordinate).
  EXPECT_GT(refused, static_cast<int>(cases.size()) / 2);
  std::printf("generated corpus: %zu cases, %d accepted, %d refused\n", cases.size(), ok, refused);
}

// Every file of ../shared/data/bad/ through `bbw weights`, with handles at vertices the
// library reads from the file (or arbitrary handles when it cannot read it).
TEST(RobustCorpus, SharedBadDataThroughTheCli) {
  BBW_REQUIRE_SHARED_DATA();
  const fs::path bad = fs::path(test::shared_data()) / "bad";
  ASSERT_TRUE(fs::exists(bad));
  TempDir dir;
  int files = 0;
  for (const auto& e : fs::directory_iterator(bad)) {
    const std::string path = e.path().string();
    SCOPED_TRACE(path);
    ++files;
    // Handles on two distinct vertices of the first element, in the file's own frame.
    std::string handles = "1 0 0 0\n2 1 0 0\n#\n#\n";
    try {
      const TriMesh m = read_triangle_mesh(path);
      const Eigen::Index a = m.F(0, 0), b = m.F(0, 1);
      handles = "1 " + num(m.V(a, 0)) + " " + num(m.V(a, 1)) + " " + num(m.V(a, 2)) + "\n2 " +
                num(m.V(b, 0)) + " " + num(m.V(b, 1)) + " " + num(m.V(b, 2)) + "\n#\n#\n";
    } catch (const Error&) {
    }
    const std::string h = dir.write("h.tgf", handles);
    const std::string out = dir.file("W.dmat");
    const CliRun r =
        run_cli("weights " + q(path) + " " + q(h) + " -o " + q(out), dir.path() / "run");
    EXPECT_FALSE(r.signalled) << r.describe();
    if (r.code == 0) {
      EXPECT_EQ(read_dmat(out).rows(), read_domain(path).domain.V.rows());
      fs::remove(out);
    } else {
      EXPECT_EQ(r.code, 2) << r.describe();
      EXPECT_NE(r.err.find(path), std::string::npos) << r.err;
      EXPECT_FALSE(fs::exists(out));
    }
  }
  EXPECT_GE(files, 5);
}

}  // namespace
}  // namespace bbw::robust
