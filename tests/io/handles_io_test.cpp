// Handle readers: libigl's TGF and our JSON schema (docs/handles-json.md).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "bbw/io.hpp"
#include "io/io_test_util.hpp"

namespace bbw {
namespace {

using test::TempDir;

Eigen::MatrixXi rows2(std::initializer_list<std::pair<int, int>> r) {
  Eigen::MatrixXi M(static_cast<Eigen::Index>(r.size()), 2);
  int i = 0;
  for (auto [a, b] : r) {
    M(i, 0) = a;
    M(i++, 1) = b;
  }
  return M;
}

// ---------------------------------------------------------------------------- TGF

TEST(Tgf, PointsBonesCagesAndPseudoEdges) {
  TempDir dir;
  const std::string p = dir.write("rig.tgf",
                                  "1 0 0 0 2.7e+199 garbage 1 1\n"  // extra columns ignored
                                  "2 1 0 0\n"
                                  "3 2 0 0 nan\n"
                                  "4 5 5 0\n"
                                  "\n"
                                  "5 6 5 0\r\n"
                                  "6 5 6 0\n"
                                  "#\n"
                                  "1 2\n"            // a bone (no flags)
                                  "2 3 1 0 0 9 9\n"  // a bone, extra columns ignored
                                  "4 5 0 0 1\n"      // a cage edge
                                  "5 6 0 1 1\n"      // a cage edge and a pseudo-edge
                                  "4 6 0 1\n"        // a pseudo-edge
                                  "#\n"
                                  "anything after the second # is ignored\n");
  const Handles H = read_tgf(p);
  ASSERT_EQ(H.C.rows(), 6);
  EXPECT_EQ(H.C.cols(), 3);
  EXPECT_EQ(H.C.row(2), Eigen::RowVector3d(2, 0, 0));
  EXPECT_EQ(H.P, Eigen::Vector3i(3, 4, 5));
  EXPECT_EQ(H.BE, rows2({{0, 1}, {1, 2}}));
  EXPECT_EQ(H.CE, rows2({{3, 4}, {4, 5}}));
  EXPECT_EQ(H.PE, rows2({{4, 5}, {3, 5}}));
  EXPECT_EQ(H.CF.rows(), 0);
  EXPECT_EQ(H.num_weights(), 5);
  EXPECT_TRUE(H.names.empty());
  EXPECT_EQ(H.depth.size(), 0);
}

TEST(Tgf, PointsOnlyAndNoFinalSeparator) {
  TempDir dir;
  const std::string a = dir.write("a.tgf", "1 0 0 0\n2 1 1 0\n#\n#\n");
  const std::string b = dir.write("b.tgf", "1 0 0 0\n2 1 1 0\n#\n");
  const std::string c = dir.write("c.tgf", "1 0 0 0\n2 1 1 0\n");
  const std::string d = dir.write("d.tgf", "1 0 0 0\n2 1 1 0\n3 2 2 0\n#\n1 2\n");
  for (const std::string& p : {a, b, c}) {
    const Handles H = read_handles(p);
    EXPECT_EQ(H.P, Eigen::Vector2i(0, 1)) << p;
    EXPECT_EQ(H.BE.rows(), 0) << p;
  }
  const Handles H = read_tgf(d);
  EXPECT_EQ(H.P, Eigen::VectorXi::Constant(1, 2));
  EXPECT_EQ(H.BE, rows2({{0, 1}}));
}

TEST(Tgf, Errors) {
  TempDir dir;
  const std::string j3 = "1 0 0 0\n2 1 0 0\n3 2 0 0\n#\n";  // lines 1-4
  using Case = test::TextErrorCase;
  const Case cases[] = {
      {"", 0, "no joints"},
      {"#\n1 2\n", 1, "no joints"},
      {"1 0 0\n", 1, "joint 1: expected \"index x y z\", got 3 values"},
      {"1 0 0 0\n3 1 0 0\n", 2, "joint 2: expected index 2, got 3"},
      {"0 0 0 0\n", 1, "joint 1: expected index 1, got 0"},
      {"x 0 0 0\n", 1, "joint 1 index: expected an integer, got 'x'"},
      {"1 0 nan 0\n", 1, "joint 1: coordinate 'nan' is not finite"},
      {"1 0 1e999 0\n", 1, "not finite"},
      {"1 0 zero 0\n", 1, "expected a number, got 'zero'"},
      {j3 + "1 4\n", 5, "edge 1 references joint 4 but there are 3 joints"},
      {j3 + "1 2\n0 2\n", 6, "edge 2 references joint 0"},
      {j3 + "1\n", 5, "edge 1: expected two joint indices"},
      {j3 + "2 2\n", 5, "edge 1 joins joint 2 to itself"},
      {j3 + "1 b\n", 5, "edge 1: expected an integer, got 'b'"},
      {j3 + "1 2 2\n", 5, "edge 1: flags must be 0 or 1, got 2"},
      {j3 + "1 2 1 x\n", 5, "edge 1 flag: expected an integer, got 'x'"},
  };
  int i = 0;
  for (const Case& c : cases) {
    const std::string p = dir.write("e" + std::to_string(i++) + ".tgf", c.text);
    EXPECT_PARSE_ERROR(read_tgf(p), p, c.line, c.reason);
  }
  // Parsed, but invalid: a cage edge must join point handles, not bone joints.
  const std::string cage_on_bone = dir.write("cb.tgf", j3 + "1 2\n2 3 0 0 1\n");
  EXPECT_INVALID_INPUT(read_tgf(cage_on_bone), "cb.tgf", "cage edge 0", "is not a point handle");
  const std::string missing = dir.file("missing.tgf");
  EXPECT_PARSE_ERROR(read_tgf(missing), missing, 0, "cannot open file");
}

TEST(Tgf, ReadHandlesDispatchesByExtension) {
  TempDir dir;
  const std::string p = dir.write("UP.TGF", "1 0 0 0\n#\n#\n");
  EXPECT_EQ(read_handles(p).P.size(), 1);
  const std::string q = dir.write("h.yaml", "");
  EXPECT_PARSE_ERROR(read_handles(q), q, 0, "unknown handle file extension '.yaml'");
}

// ---------------------------------------------------------------------------- JSON

// The example of docs/handles-json.md, verbatim.
std::string doc_example() {
  return R"({
  "dim": 2,
  "points": [
    {"name": "nose", "position": [0.0, 1.5], "depth": 1.0},
    [2.0, 2.0]
  ],
  "cages": [
    {"name": "belly", "vertices": [[-1, -1], [1, -1], [0, -2]], "closed": true},
    {"vertices": [[-2, 0], {"position": [-2, 1], "name": "ear"}], "closed": false,
     "depth": 0.5}
  ],
  "skeletons": [
    {
      "name": "arm",
      "joints": [
        {"name": "shoulder", "position": [1, 0]},
        {"name": "elbow", "position": [2, 0]},
        [3, 0]
      ],
      "bones": [
        {"joints": ["shoulder", "elbow"], "name": "upper arm"},
        ["elbow", 2]
      ]
    }
  ],
  "pseudo_edges": [["nose", "ear"], [1, 3]]
}
)";
}

TEST(HandlesJson, DocumentedExample) {
  TempDir dir;
  const Handles H = read_handles(dir.write("rig.json", doc_example()));
  ASSERT_EQ(H.dim(), 2);
  ASSERT_EQ(H.num_weights(), 9);
  // C: 2 points, 5 cage vertices, 3 joints.
  ASSERT_EQ(H.C.rows(), 10);
  EXPECT_EQ(H.C.row(0), Eigen::RowVector2d(0, 1.5));
  EXPECT_EQ(H.C.row(4), Eigen::RowVector2d(0, -2));
  EXPECT_EQ(H.C.row(6), Eigen::RowVector2d(-2, 1));
  EXPECT_EQ(H.C.row(9), Eigen::RowVector2d(3, 0));
  EXPECT_EQ(H.P, Eigen::VectorXi::LinSpaced(7, 0, 6));
  EXPECT_EQ(H.BE, rows2({{7, 8}, {8, 9}}));
  EXPECT_EQ(H.CE, rows2({{2, 3}, {3, 4}, {4, 2}, {5, 6}}));
  EXPECT_EQ(H.PE, rows2({{0, 6}, {1, 3}}));
  EXPECT_EQ(H.CF.rows(), 0);
  const std::vector<std::string> names = {"nose", "",    "belly[0]",  "belly[1]", "belly[2]",
                                          "",     "ear", "upper arm", ""};
  EXPECT_EQ(H.names, names);
  Eigen::VectorXd depth(9);
  depth << 1, 0, 0, 0, 0, 0.5, 0.5, 0, 0;
  EXPECT_EQ(H.depth, depth);
  EXPECT_EQ(H.describe(0), "point handle 0 ('nose')");
  EXPECT_EQ(H.describe(7), "bone 0 ('upper arm')");
  EXPECT_EQ(H.describe(8), "bone 1");
}

TEST(HandlesJson, DocExampleMatchesTheDocs) {
  // Keeps docs/handles-json.md and the test's copy of its example in step.
  const auto doc =
      std::filesystem::path(__FILE__).parent_path() / ".." / ".." / "docs" / "handles-json.md";
  std::ifstream in(doc);
  if (!in) GTEST_SKIP() << "docs/handles-json.md not found";
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_NE(ss.str().find(doc_example()), std::string::npos);
}

TEST(HandlesJson, ThreeDimensionalCageAndInferredDim) {
  TempDir dir;
  const std::string p = dir.write("cage3.json", R"({
    // 3D: inferred from the first coordinates
    "cages": [{"vertices": [[0,0,0],[1,0,0],[0,1,0],[0,0,1]],
               "faces": [[0,2,1],[0,1,3],[1,2,3],[2,0,3]], "comment": "a tetrahedron"}],
    "skeletons": [{"joints": [[0.2,0.2,0.2],[0.3,0.3,0.3]], "bones": [[0,1]]}],
    "points": [{"position": [5, 5, 5]}]
  })");
  const Handles H = read_handles_json(p);
  EXPECT_EQ(H.dim(), 3);
  EXPECT_EQ(H.num_weights(), 6);
  EXPECT_EQ(H.P, Eigen::VectorXi::LinSpaced(5, 0, 4));
  EXPECT_EQ(H.C.row(0), Eigen::RowVector3d(5, 5, 5));
  ASSERT_EQ(H.CF.rows(), 4);
  EXPECT_EQ(H.CF.row(0), Eigen::RowVector3i(1, 3, 2));
  EXPECT_EQ(H.CE.rows(), 0);
  EXPECT_EQ(H.BE, rows2({{5, 6}}));
  EXPECT_TRUE(H.names.empty());
  EXPECT_EQ(H.depth.size(), 0);
}

TEST(HandlesJson, OpenPolylineIn3dAndForest) {
  TempDir dir;
  const std::string p = dir.write("f.json", R"({"dim": 3,
    "cages": [{"vertices": [[0,0,0],[1,0,0],[2,0,0]], "closed": false}],
    "skeletons": [{"joints": [[0,1,0],[1,1,0],[0,2,0],[1,2,0]], "bones": [[0,1],[2,3]]},
                  {"joints": [[9,9,9],[8,8,8]], "bones": [[1,0]]}]})");
  const Handles H = read_handles_json(p);
  EXPECT_EQ(H.CE, rows2({{0, 1}, {1, 2}}));
  EXPECT_EQ(H.BE, rows2({{3, 4}, {5, 6}, {8, 7}}));
}

TEST(HandlesJson, Errors) {
  TempDir dir;
  using Case = test::TextErrorCase;
  const std::string arm =
      R"("joints": [{"name": "a", "position": [0,0]}, {"name": "b", "position": [1,0]}, [2,0]])";
  const Case cases[] = {
      {"{\n  \"points\": [\n    [0, 0],,\n  ]\n}\n", 3, "invalid JSON at column"},
      {"", 1, "invalid JSON"},
      {"{\"points\": [[0,0]]", 1, "invalid JSON"},
      {"[1, 2]", 0, "(root): expected an object"},
      {"{}", 0, "(root): no handles"},
      {R"({"point": [[0,0]]})", 0, "(root): unknown key 'point'"},
      {R"({"dim": 4, "points": [[0,0]]})", 0, "dim: expected 2 or 3"},
      {R"({"dim": 2.5, "points": [[0,0]]})", 0, "dim: expected 2 or 3"},
      {R"({"points": {"a": 1}})", 0, "points: expected an array"},
      {R"({"points": [[0,0,0,0]]})", 0, "points[0]: expected 2 or 3 coordinates, got 4"},
      {R"({"dim": 2, "points": [[0,0], [1,2,3]]})", 0,
       "points[1]: expected 2 coordinates (the dimension set by dim), got 3"},
      {R"({"points": [[0,0], {"position": [1,2,3]}]})", 0,
       "points[1].position: expected 2 coordinates (the dimension set by points[0]), got 3"},
      {R"({"points": [[0,"x"]]})", 0, "points[0][1]: expected a finite number"},
      {R"({"points": ["a"]})", 0, "points[0]: expected a coordinate array or an object"},
      {R"({"points": [{"name": "a"}]})", 0, "points[0]: missing \"position\""},
      {R"({"points": [{"position": [0,0], "name": 3}]})", 0, "points[0].name: expected a string"},
      {R"({"points": [{"position": [0,0], "depth": "deep"}]})", 0,
       "points[0].depth: expected a finite number"},
      {R"({"points": [{"position": [0,0], "colour": 1}]})", 0, "points[0]: unknown key 'colour'"},
      {R"({"points": [{"position": [0,0,0], "depth": 1}]})", 0,
       "points[0].depth: depth is only for 2D handles"},
      {R"({"skeletons": [{)" + arm + R"(, "bones": [["a","b"],["b","c"],["a",2]]}]})", 0,
       "skeletons[0].bones[1]: joint 'c' not found"},
      {R"({"skeletons": [{)" + arm + R"(, "bones": [["a",5]]}]})", 0,
       "skeletons[0].bones[0]: joint 5 out of range (there are 3)"},
      {R"({"skeletons": [{)" + arm + R"(, "bones": [["a",1.5]]}]})", 0,
       "skeletons[0].bones[0]: expected a joint name or index"},
      {R"({"skeletons": [{)" + arm + R"(, "bones": [["a","a"]]}]})", 0,
       "skeletons[0].bones[0]: a bone joins joint 'a' to itself"},
      {R"({"skeletons": [{)" + arm + R"(, "bones": [["a","b"],[2,"b"]]}]})", 0,
       "skeletons[0].bones[1]: joint 'b' already has a parent bone (bones[0])"},
      {R"({"skeletons": [{)" + arm + R"(, "bones": [["a","b"],["b",2],[2,"a"]]}]})", 0,
       "skeletons[0].bones[2]: bone 2 -> 'a' closes a cycle"},
      {R"({"skeletons": [{)" + arm + R"(, "bones": [["a","b"]]}]})", 0,
       "skeletons[0].joints[2]: joint 2 is on no bone"},
      {R"({"skeletons": [{)" + arm + R"(, "bones": []}]})", 0,
       "skeletons[0].bones: a skeleton needs at least one bone"},
      {R"({"skeletons": [{)" + arm + R"(}]})", 0, "skeletons[0]: missing \"bones\""},
      {R"({"skeletons": [{"bones": [[0,1]]}]})", 0, "skeletons[0]: missing \"joints\""},
      {R"({"skeletons": [{)" + arm + R"(, "bones": [["a"]]}]})", 0,
       "skeletons[0].bones[0]: expected two joints [parent, child]"},
      {R"({"skeletons": [{)" + arm + R"(, "bones": [{"name": "x"}]}]})", 0,
       "skeletons[0].bones[0]: missing \"joints\""},
      {R"({"skeletons": [{)" + arm + R"(, "bones": [7]}]})", 0,
       "skeletons[0].bones[0]: expected [parent, child] or an object"},
      {R"({"skeletons": [{"joints": [{"name": "a", "position": [0,0]}, {"name": "a", "position": [1,0]}], "bones": [[0,1]]}]})",
       0, "skeletons[0].joints[1]: duplicate joint name 'a' (also joints[0])"},
      {R"({"skeletons": [{"joints": [{"position": [0,0], "depth": 1}], "bones": [[0,1]]}]})", 0,
       "skeletons[0].joints[0]: unknown key 'depth'"},
      {R"({"skeletons": [3]})", 0, "skeletons[0]: expected an object"},
      {R"({"cages": [{"vertices": [[0,0],[1,0]]}]})", 0,
       "cages[0].vertices: a closed cage needs at least 3 vertices, got 2"},
      {R"({"cages": [{"vertices": [[0,0]], "closed": false}]})", 0,
       "cages[0].vertices: an open cage needs at least 2 vertices, got 1"},
      {R"({"cages": [{"vertices": [[0,0],[1,0],[0,1]], "closed": 1}]})", 0,
       "cages[0].closed: expected true or false"},
      {R"({"cages": [{"vertices": [[0,0],[1,0],[0,1]], "faces": [[0,1,2]]}]})", 0,
       "cages[0].faces: faces are for 3D cages"},
      {R"({"cages": [{"vertices": [[0,0,0],[1,0,0],[0,1,0]], "faces": [[0,1,2]], "closed": true}]})",
       0, "cages[0]: \"closed\" is for polygon cages"},
      {R"({"cages": [{"vertices": [[0,0,0],[1,0,0],[0,1,0]], "faces": [[0,1,3]]}]})", 0,
       "cages[0].faces[0][2]: cage vertex 3 out of range (there are 3)"},
      {R"({"cages": [{"vertices": [[0,0,0],[1,0,0],[0,1,0]], "faces": [[0,1,1]]}]})", 0,
       "cages[0].faces[0]: repeated vertex"},
      {R"({"cages": [{"vertices": [[0,0,0],[1,0,0],[0,1,0]], "faces": [[0,1]]}]})", 0,
       "cages[0].faces[0]: expected 3 vertex indices"},
      {R"({"cages": [{"vertices": [[0,0,0],[1,0,0],[0,1,0]], "faces": []}]})", 0,
       "cages[0].faces: expected at least one face"},
      {R"({"cages": [{"vertices": [[0,0,0],[1,0,0]], "faces": [[0,1,0]]}]})", 0,
       "cages[0].vertices: a cage with faces needs at least 3 vertices"},
      {R"({"cages": [{"closed": true}]})", 0, "cages[0]: missing \"vertices\""},
      {R"({"cages": [{"vertices": [[0,0,0],[1,0,0],[0,1,0]], "depth": 2}]})", 0,
       "cages[0].depth: depth is only for 2D handles"},
      {R"({"points": [{"name": "a", "position": [0,0]}, [1,1]], "pseudo_edges": [["a","b"]]})", 0,
       "pseudo_edges[0][1]: point handle 'b' not found"},
      {R"({"points": [{"name": "a", "position": [0,0]}, [1,1]], "pseudo_edges": [["a",2]]})", 0,
       "pseudo_edges[0][1]: point handle 2 out of range (there are 2)"},
      {R"({"points": [{"name": "a", "position": [0,0]}, [1,1]], "pseudo_edges": [["a",0]]})", 0,
       "pseudo_edges[0]: a pseudo-edge joins a point handle to itself"},
      {R"({"points": [{"name": "a", "position": [0,0]}, [1,1]], "pseudo_edges": [["a"]]})", 0,
       "pseudo_edges[0]: expected two point handles"},
      {R"({"points": [{"name": "a", "position": [0,0]}, [1,1]], "pseudo_edges": [["a",true]]})", 0,
       "pseudo_edges[0][1]: expected a point handle name or index"},
      {R"({"points": [{"name": "a", "position": [0,0]}, {"name": "a", "position": [1,1]}, [2,2]],
           "pseudo_edges": [["a",2]]})",
       0, "pseudo_edges[0][0]: several point handles are named 'a'"},
  };
  int i = 0;
  for (const Case& c : cases) {
    const std::string p = dir.write("e" + std::to_string(i++) + ".json", c.text);
    EXPECT_PARSE_ERROR(read_handles_json(p), p, c.line, c.reason);
  }
  const std::string missing = dir.file("missing.json");
  EXPECT_PARSE_ERROR(read_handles_json(missing), missing, 0, "cannot open file");
}

TEST(HandlesJson, NumbersTooLargeForADouble) {
  TempDir dir;
  const std::string p = dir.write("big.json", R"({"points": [[1e999, 0]]})");
  EXPECT_PARSE_ERROR(read_handles_json(p), p, 0, "invalid JSON: number overflow parsing '1e999'");
}

}  // namespace
}  // namespace bbw
