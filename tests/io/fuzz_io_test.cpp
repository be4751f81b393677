// Every reader on mutated and truncated versions of valid files: each either parses or
// throws ParseError (or InvalidInput for handles that parse but are invalid), never
// anything else, and never crashes (run under ASan/UBSan too).
#include <gtest/gtest.h>

#include <cstdint>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "bbw/io.hpp"
#include "io/io_test_util.hpp"

namespace bbw {
namespace {

using test::TempDir;

std::string binary_stl_sample() {
  std::string s(80, 'x');
  const std::uint32_t n = 2;
  s.append(reinterpret_cast<const char*>(&n), 4);
  const float tris[2][12] = {{0, 0, 1, 0, 0, 0, 1, 0, 0, 1, 1, 0},
                             {0, 0, 1, 0, 0, 0, 1, 1, 0, 0, 1, 0}};
  for (const auto& t : tris) {
    s.append(reinterpret_cast<const char*>(t), sizeof t);
    s.append(2, '\0');
  }
  return s;
}

std::string binary_ply_sample() {
  std::string s =
      "ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\n"
      "property float y\nproperty float z\nproperty list uchar float uv\nelement face 2\n"
      "property list uchar int vertex_indices\nend_header\n";
  const float v[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  for (const auto& p : v) {
    s.append(reinterpret_cast<const char*>(p), sizeof p);
    s.push_back(1);
    const float uv = 0.5f;
    s.append(reinterpret_cast<const char*>(&uv), 4);
  }
  const int f[2][3] = {{0, 1, 2}, {0, 2, 3}};
  for (const auto& t : f) {
    s.push_back(3);
    s.append(reinterpret_cast<const char*>(t), sizeof t);
  }
  return s;
}

std::string binary_dmat_sample() {
  std::string s = "0 0\n2 3\n";
  for (int i = 0; i < 6; ++i) {
    const double d = 0.25 * i;
    s.append(reinterpret_cast<const char*>(&d), 8);
  }
  return s;
}

struct Sample {
  const char* name;
  std::string contents;
  std::function<void(const std::string&)> read;
};

std::vector<Sample> samples() {
  auto tri = [](const std::string& p) { (void)read_triangle_mesh(p); };
  auto tet = [](const std::string& p) { (void)read_tet_mesh(p); };
  auto handles = [](const std::string& p) { (void)read_handles(p); };
  auto dmat = [](const std::string& p) { (void)read_dmat(p); };
  return {
      {"a.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1 4/1\nf -1 -2 -3\n", tri},
      {"a.off", "OFF\n# c\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n4 0 1 2 3\n", tri},
      {"a.ply",
       "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
       "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
       "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
       tri},
      {"b.ply", binary_ply_sample(), tri},
      {"a.stl",
       "solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 1 1 0\n"
       "endloop\nendfacet\nendsolid s\n",
       tri},
      {"b.stl", binary_stl_sample(), tri},
      {"a.mesh",
       "MeshVersionFormatted 1\nDimension 3\nVertices\n4\n0 0 0 0\n1 0 0 0\n0 1 0 0\n0 0 1 0\n"
       "Edges\n1\n1 2 0\nTriangles\n1\n1 2 3 0\nTetrahedra\n1\n1 2 3 4 0\nEnd\n",
       tet},
      {"a.tgf", "1 0 0 0 9 9\n2 1 0 0\n3 2 0 0\n4 5 5 5\n#\n1 2\n2 3 1 0 0\n#\n", handles},
      {"a.json",
       R"({"points": [{"name": "p", "position": [0, 0]}, [1, 1]],
           "cages": [{"vertices": [[0,2],[1,2],[1,3]], "closed": true, "name": "c"}],
           "skeletons": [{"joints": [{"name": "a", "position": [5, 5]}, [6, 6]],
                          "bones": [{"joints": ["a", 1], "name": "b", "depth": 1}]}],
           "pseudo_edges": [["p", "c[1]"], [0, 1]]})",
       handles},
      {"a.dmat", "2 3\n0.5\n1\n2\n3\n4\n5\n", dmat},
      {"b.dmat", binary_dmat_sample(), dmat},
  };
}

// Reads `path`; fails the test on anything but success, ParseError or InvalidInput.
void expect_graceful(const Sample& s, const std::string& path, const std::string& what) {
  try {
    s.read(path);
  } catch (const ParseError& e) {
    EXPECT_EQ(e.file(), path) << e.what();
  } catch (const InvalidInput&) {
  } catch (const std::exception& e) {
    ADD_FAILURE() << s.name << " " << what << ": unexpected exception: " << e.what();
  }
}

TEST(IoFuzz, ValidSamplesParse) {
  TempDir dir;
  for (const Sample& s : samples()) {
    SCOPED_TRACE(s.name);
    EXPECT_NO_THROW(s.read(dir.write(s.name, s.contents)));
  }
}

TEST(IoFuzz, TruncationsAreGraceful) {
  TempDir dir;
  for (const Sample& s : samples()) {
    for (std::size_t n = 0; n < s.contents.size(); ++n) {
      const std::string p = dir.write(s.name, s.contents.substr(0, n));
      expect_graceful(s, p, "cut at " + std::to_string(n));
    }
  }
}

TEST(IoFuzz, MutationsAreGraceful) {
  TempDir dir;
  std::mt19937 rng(20110801);
  // Replacements that tend to reach deep paths: digits, signs, separators, huge numbers.
  const std::string alphabet = "0123456789-+.eE #\n\t/[]{},\":nafx\xff";
  const char* const tokens[] = {" 4294967295 ", " -1 ", " 1e308 ", " nan ", " 99999999999 ",
                                "\n#\n",        " 0 ",  "//",      "\"a\"", " 2147483648 "};
  for (const Sample& s : samples()) {
    for (int trial = 0; trial < 400; ++trial) {
      std::string m = s.contents;
      const int edits = 1 + static_cast<int>(rng() % 3);
      for (int e = 0; e < edits && !m.empty(); ++e) {
        const std::size_t at = rng() % m.size();
        switch (rng() % 4) {
          case 0:
            m[at] = alphabet[rng() % alphabet.size()];
            break;
          case 1:
            m[at] = static_cast<char>(rng() & 0xff);
            break;
          case 2:
            m.erase(at, 1 + rng() % 4);
            break;
          default:
            m.insert(at, tokens[rng() % (sizeof tokens / sizeof tokens[0])]);
            break;
        }
      }
      const std::string p = dir.write(s.name, m);
      expect_graceful(s, p, "trial " + std::to_string(trial));
    }
  }
}

}  // namespace
}  // namespace bbw
