// Tet mesh readers (Medit, TetGen), write_medit, read_domain: round trips, variants and
// every error path.
#include <gtest/gtest.h>

#include <string>

#include "bbw/io.hpp"
#include "io/io_test_util.hpp"

namespace bbw {
namespace {

using test::TempDir;

TetMesh two_tets() {
  TetMesh m;
  m.V.resize(5, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 1.0 / 3.0, 1.0 / 7.0, -1e-17;
  m.T.resize(2, 4);
  m.T << 0, 1, 2, 3, 1, 2, 3, 4;
  m.F.resize(1, 3);
  m.F << 0, 2, 1;
  return m;
}

// ---------------------------------------------------------------------------- Medit

TEST(IoMedit, WriteReadRoundTripsExactly) {
  TempDir dir;
  const TetMesh m = two_tets();
  const std::string p = dir.file("two.mesh");
  write_medit(p, m);
  const TetMesh r = read_tet_mesh(p);
  EXPECT_EQ(r.V, m.V);
  EXPECT_EQ(r.T, m.T);
  EXPECT_EQ(r.F, m.F);

  TetMesh no_faces = m;
  no_faces.F.resize(0, 3);
  write_medit(p, no_faces);
  const TetMesh r2 = read_tet_mesh(p);
  EXPECT_EQ(r2.T, m.T);
  EXPECT_EQ(r2.F.rows(), 0);
}

TEST(IoMedit, SkipsOtherSectionsAndComments) {
  TempDir dir;
  const std::string p = dir.write("s.MESH",
                                  "MeshVersionFormatted 2\n"
                                  "# a comment\n"
                                  "Dimension\n3\n"
                                  "Corners\n2\n1\n2\n"
                                  "Vertices\n4\n"
                                  "0 0 0 1\n1 0 0 1\n0 1 0 0  # trailing comment\n0 0 1 0\n"
                                  "Edges\n2\n1 2 0\n2 3 0\n"
                                  "RequiredVertices 1 4\n"
                                  "Normals\n1\n0 0 1\n"
                                  "SomethingNew\n2\n5 6 7\n8 9 10\n"
                                  "Triangles\n1\n1 2 3 5\n"
                                  "Tetrahedra\n1\n1 2 3 4 7\n"
                                  "End\n"
                                  "anything after End is ignored\n");
  const TetMesh m = read_tet_mesh(p);
  ASSERT_EQ(m.V.rows(), 4);
  EXPECT_EQ(m.V.row(3), Eigen::RowVector3d(0, 0, 1));
  ASSERT_EQ(m.T.rows(), 1);
  EXPECT_EQ(m.T.row(0), Eigen::RowVector4i(0, 1, 2, 3));
  ASSERT_EQ(m.F.rows(), 1);
  EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(0, 1, 2));
}

TEST(IoMedit, ElementsBeforeVertices) {
  TempDir dir;
  const std::string p = dir.write(
      "e.mesh", "Tetrahedra\n1\n1 2 3 4 0\nVertices\n4\n0 0 0 0\n1 0 0 0\n0 1 0 0\n0 0 1 0\nEnd\n");
  EXPECT_EQ(read_tet_mesh(p).T.row(0), Eigen::RowVector4i(0, 1, 2, 3));
}

TEST(IoMedit, Errors) {
  TempDir dir;
  const std::string v4 = "Vertices\n4\n0 0 0 0\n1 0 0 0\n0 1 0 0\n0 0 1 0\n";  // lines 1-6
  using Case = test::TextErrorCase;
  const Case cases[] = {
      {"", 0, "no tetrahedra"},
      {v4, 0, "no tetrahedra"},
      {"MeshVersionFormatted 9\n", 1, "unsupported MeshVersionFormatted 9"},
      {"MeshVersionFormatted\n", 1, "unexpected end of file: expected version"},
      {"Dimension 2\n", 1, "Dimension 2: tet meshes must be 3D"},
      {"Dimension x\n", 1, "dimension: expected an integer, got 'x'"},
      {"Vertices\n-1\n", 2, "Vertices: invalid count -1"},
      {"Vertices\n1000000000000\n", 2, "invalid count"},
      {"Vertices\n100000000\n0 0 0 0\n", 2, "declares 100000000 rows but the file is too short"},
      {"Vertices\n2\n0 0 0 0\n1 nan 0 0\n", 4, "vertex 2: coordinate 'nan' is not finite"},
      {"Vertices\n2\n0 0 0 0\n1 0 0\n", 4, "unexpected end of file: expected vertex 2 reference"},
      {"Vertices\n2\n0 0 0 0\n1 0 0 0.5\n", 4, "expected an integer, got '0.5'"},
      {"Vertices\n2\n0 0 0 0\n1 0 0 0\n2 0 0 0\n", 5, "expected a section keyword, got '2'"},
      {"Vertices\n3\n0 0 0 0\n1 0 0 0\nTetrahedra\n", 5, "expected a number, got 'Tetrahedra'"},
      {v4 + "Tetrahedra\n1\n1 2 3 5 0\n", 9, "tetrahedron 1 references vertex 5 but there are 4"},
      {v4 + "Tetrahedra\n2\n1 2 3 4 0\n0 2 3 4 0\n", 10, "tetrahedron 2 references vertex 0"},
      {v4 + "Triangles\n1\n1 2 9 0\n", 9, "triangle 1 references vertex 9 but there are 4"},
      {v4 + "Tetrahedra\n2\n1 2 3 4 0\n", 9, "unexpected end of file: expected tetrahedron 2"},
      {v4 + "Tetrahedra\n1\n1 2 3 x 0\n", 9, "tetrahedron 1: expected an integer, got 'x'"},
      {"Tetrahedra\n1\n1 2 3 5 0\n" + v4, 1,
       "tetrahedron 1 of this section references vertex 5 but there are 4 vertices"},
      {v4 + v4, 7, "a second Vertices section"},
      {"Tetrahedra\n1\n1 2 3 0 0\n" + v4, 3,
       "tetrahedron 1 references vertex 0 (indices start at 1)"},
      {v4 + "Edges\n1\n1 x 0\n", 9, "Edges row 1: expected a number, got 'x'"},
      {v4 + "Edges\n2\n1 2 0\n", 9, "unexpected end of file"},
  };
  int i = 0;
  for (const Case& c : cases) {
    const std::string p = dir.write("e" + std::to_string(i++) + ".mesh", c.text);
    EXPECT_PARSE_ERROR(read_tet_mesh(p), p, c.line, c.reason);
  }
}

TEST(IoMedit, WriteRejectsBadMeshes) {
  TempDir dir;
  TetMesh m = two_tets();
  m.T(1, 3) = 5;
  EXPECT_INVALID_INPUT(write_medit(dir.file("bad.mesh"), m), "bad.mesh", "tetrahedron 1",
                       "vertex 5");
  m = two_tets();
  m.T.resize(1, 3);
  EXPECT_INVALID_INPUT(write_medit(dir.file("bad.mesh"), m), "4 columns");
  m = two_tets();
  m.V.conservativeResize(5, 2);
  EXPECT_INVALID_INPUT(write_medit(dir.file("bad.mesh"), m), "V must have 3 columns");
  m = two_tets();
  m.F.resize(1, 4);
  EXPECT_INVALID_INPUT(write_medit(dir.file("bad.mesh"), m), "F must have 3 columns");
  EXPECT_FALSE(std::filesystem::exists(dir.file("bad.mesh")));
}

TEST(IoTetMesh, UnknownExtensionAndMissingFile) {
  TempDir dir;
  const std::string p = dir.write("a.vtk", "");
  EXPECT_PARSE_ERROR(read_tet_mesh(p), p, 0, "unknown tet mesh extension '.vtk'");
  const std::string missing = dir.file("missing.mesh");
  EXPECT_PARSE_ERROR(read_tet_mesh(missing), missing, 0, "cannot open file");
}

// ---------------------------------------------------------------------------- TetGen

TEST(IoTetGen, ZeroBasedWithAttributesAndMarkers) {
  TempDir dir;
  const std::string node = dir.write("m.node",
                                     "# TetGen output\n"
                                     "5 3 1 1\n"
                                     "0 0 0 0 9.5 1\n"
                                     "1 1 0 0 9.5 1\n"
                                     "2 0 1 0 9.5 0  # inside\n"
                                     "3 0 0 1 9.5 0\n"
                                     "\n"
                                     "4 1 1 1 9.5 0\n");
  dir.write("m.ele", "2 4 1\n0 0 1 2 3 7\n1 1 2 3 4 7\n# done\n");
  for (const std::string& p : {node, dir.file("m.ele")}) {
    const TetMesh m = read_tet_mesh(p);
    ASSERT_EQ(m.V.rows(), 5);
    EXPECT_EQ(m.V.row(4), Eigen::RowVector3d(1, 1, 1));
    ASSERT_EQ(m.T.rows(), 2);
    EXPECT_EQ(m.T.row(1), Eigen::RowVector4i(1, 2, 3, 4));
    EXPECT_EQ(m.F.rows(), 0);
  }
}

TEST(IoTetGen, OneBasedAndQuadratic) {
  TempDir dir;
  dir.write("q.NODE", "4 3\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n");
  const std::string ele = dir.write("q.ELE", "1 10 0\n1 4 3 2 1 1 1 1 1 1 1\n");
  const TetMesh m = read_tet_mesh(ele);
  EXPECT_EQ(m.T.row(0), Eigen::RowVector4i(3, 2, 1, 0));
}

TEST(IoTetGen, Errors) {
  TempDir dir;
  const std::string node4 = "4 3 0 0\n0 0 0 0\n1 1 0 0\n2 0 1 0\n3 0 0 1\n";
  const std::string ele1 = "1 4 0\n0 0 1 2 3\n";
  struct Case {
    std::string node, ele;
    bool in_node;  // the error is in the .node file
    long line;
    std::string reason;
  };
  const Case cases[] = {
      {"", ele1, true, 0, "empty file"},
      {"4 2 0 0\n", ele1, true, 1, "dimension must be 3, got 2"},
      {"4 3 0 0 7\n", ele1, true, 1, "header: expected at most 4 values, got 5"},
      {"4 3 0 2\n", ele1, true, 1, "boundary marker flag must be 0 or 1"},
      {"4 3 x 0\n", ele1, true, 1, "header: expected an integer, got 'x'"},
      {"-4 3 0 0\n", ele1, true, 1, "negative value"},
      {"100000000 3 0 0\n0 0 0 0\n", ele1, true, 1,
       "declares 100000000 points but the file is too short"},
      {"4 3 0 0\n2 0 0 0\n", ele1, true, 2, "the first index must be 0 or 1, got 2"},
      {"4 3 0 0\n0 0 0 0\n2 1 0 0\n", ele1, true, 3, "point 2: expected index 1, got 2"},
      {"4 3 0 0\n0 0 0 0\n1 1 0\n", ele1, true, 3, "point 2: expected 4 values, got 3"},
      {"4 3 1 0\n0 0 0 0\n", ele1, true, 2, "point 1: expected 5 values, got 4"},
      {"4 3 0 0\n0 0 0 0\n1 1 inf 0\n", ele1, true, 3, "not finite"},
      {"4 3 0 0\n0 0 0 0\n1 1 0 0\n", ele1, true, 3,
       "unexpected end of file: expected 4 points, got 2"},
      {node4, "1 5 0\n", false, 1, "nodes per tetrahedron must be 4 or 10, got 5"},
      {node4, "0 4 0\n", false, 1, "no tetrahedra"},
      {node4, "1 4 0\n0 0 1 2 4\n", false, 2, "tetrahedron 1 references point 4 but"},
      {node4, "1 4 0\n0 0 1 2 -1\n", false, 2, "references point -1"},
      {node4, "1 4 0\n0 0 1 2\n", false, 2, "tetrahedron 1: expected 5 values, got 4"},
      {node4, "2 4 0\n0 0 1 2 3\n", false, 2,
       "unexpected end of file: expected 2 tetrahedra, got 1"},
      {node4, "2 4 0\n0 0 1 2 3\n5 0 1 2 3\n", false, 3, "tetrahedron 2: expected index 1, got 5"},
      {node4, "1 4 0\n0 0 1 2 y\n", false, 2, "expected an integer, got 'y'"},
      {node4, "1000000000000 4 0\n", false, 1, "header: value too large"},
      {node4, "100000000 4 0\n0 0 1 2 3\n", false, 1, "too short"},
  };
  int i = 0;
  for (const Case& c : cases) {
    const std::string stem = "t" + std::to_string(i++);
    const std::string node = dir.write(stem + ".node", c.node);
    const std::string ele = dir.write(stem + ".ele", c.ele);
    EXPECT_PARSE_ERROR(read_tet_mesh(node), c.in_node ? node : ele, c.line, c.reason);
  }
}

TEST(IoTetGen, MissingSibling) {
  TempDir dir;
  const std::string node =
      dir.write("lonely.node", "4 3 0 0\n0 0 0 0\n1 1 0 0\n2 0 1 0\n3 0 0 1\n");
  EXPECT_PARSE_ERROR(read_tet_mesh(node), dir.file("lonely.ele"), 0, "cannot open file");
  const std::string ele = dir.write("alone.ele", "1 4 0\n0 0 1 2 3\n");
  EXPECT_PARSE_ERROR(read_tet_mesh(ele), dir.file("alone.node"), 0, "cannot open file");
}

// ---------------------------------------------------------------------------- domains

TEST(IoDomain, TetMeshGivesA3dDomain) {
  TempDir dir;
  const TetMesh m = two_tets();
  const std::string p = dir.file("d.mesh");
  write_medit(p, m);
  const DomainFile d = read_domain(p);
  EXPECT_EQ(d.domain.dim(), 3);
  EXPECT_EQ(d.domain.V, m.V);
  EXPECT_EQ(d.domain.T, m.T);
  EXPECT_EQ(d.tets.F, m.F);
}

TEST(IoDomain, PlanarTriangleMeshGivesA2dDomain) {
  TempDir dir;
  const std::string p =
      dir.write("flat.off", "OFF\n4 2 0\n0 0 0.5\n1 0 0.5\n1 1 0.5\n0 1 0.5\n3 0 1 2\n3 0 2 3\n");
  const DomainFile d = read_domain(p);
  EXPECT_EQ(d.domain.dim(), 2);
  EXPECT_EQ(d.plane_z, 0.5);
  ASSERT_EQ(d.domain.V.rows(), 4);
  EXPECT_EQ(d.domain.V.row(2), Eigen::RowVector2d(1, 1));
  EXPECT_EQ(d.domain.T.rows(), 2);
  EXPECT_EQ(d.tris.V.rows(), 4);
}

TEST(IoDomain, NonPlanarSurfaceIsRejected) {
  TempDir dir;
  const std::string p = dir.write("tet.obj",
                                  "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
                                  "f 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n");
  EXPECT_INVALID_INPUT(read_domain(p), "tet.obj", "not planar", "bbw mesh");
}

TEST(IoDomain, UnknownExtensionAndMissingFile) {
  TempDir dir;
  const std::string p = dir.write("a.txt", "");
  EXPECT_PARSE_ERROR(read_domain(p), p, 0, "unknown mesh extension '.txt'");
  const std::string missing = dir.file("missing.node");
  EXPECT_PARSE_ERROR(read_domain(missing), missing, 0, "cannot open file");
}

}  // namespace
}  // namespace bbw
