// Triangle mesh readers (OBJ, OFF, PLY, STL) and the OBJ writer: round trips, the
// formats' variants, and every error path.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <string>

#include "bbw/io.hpp"
#include "io/io_test_util.hpp"

namespace bbw {
namespace {

using test::TempDir;

// ---------------------------------------------------------------------------- OBJ

TEST(IoObj, ReadsVerticesFacesAndIgnoresTheRest) {
  TempDir dir;
  const std::string p = dir.write("a.obj",
                                  "# a comment\n"
                                  "mtllib a.mtl\n"
                                  "o thing\n"
                                  "v 0 0 0\n"
                                  "v 1 0 0 1.0\n"          // w ignored
                                  "v 1 1 0 0.5 0.5 0.5\n"  // colours ignored
                                  "v 0 1 0\r\n"            // CRLF
                                  "vt 0 0\nvn 0 0 1\n"
                                  "g group\ns off\nusemtl m\n"
                                  "\n"
                                  "f 1/1/1 2/1/1 3//1\n"
                                  "f -4 -2 -1\n"  // relative: vertices 1, 3, 4
                                  "l 1 2\n");
  const TriMesh m = read_triangle_mesh(p);
  ASSERT_EQ(m.V.rows(), 4);
  ASSERT_EQ(m.F.rows(), 2);
  EXPECT_EQ(m.V.row(2), Eigen::RowVector3d(1, 1, 0));
  EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(0, 1, 2));
  EXPECT_EQ(m.F.row(1), Eigen::RowVector3i(0, 2, 3));
}

TEST(IoObj, FanTriangulatesPolygons) {
  TempDir dir;
  const std::string p =
      dir.write("p.obj", "v 0 0 0\nv 1 0 0\nv 2 1 0\nv 1 2 0\nv 0 1 0\nf 1 2 3 4\nf 1 2 3 4 5\n");
  const TriMesh m = read_triangle_mesh(p);
  ASSERT_EQ(m.F.rows(), 5);
  EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(0, 1, 2));
  EXPECT_EQ(m.F.row(1), Eigen::RowVector3i(0, 2, 3));
  EXPECT_EQ(m.F.row(4), Eigen::RowVector3i(0, 3, 4));
}

TEST(IoObj, AcceptsFacesBeforeTheirVertices) {
  TempDir dir;
  const std::string p = dir.write("f.obj", "f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n");
  EXPECT_EQ(read_triangle_mesh(p).F.rows(), 1);
}

TEST(IoObj, ExtensionIsCaseInsensitive) {
  TempDir dir;
  const std::string p = dir.write("UP.OBJ", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  EXPECT_EQ(read_triangle_mesh(p).V.rows(), 3);
}

TEST(IoObj, WriteObjRoundTripsExactly) {
  TempDir dir;
  Eigen::MatrixXd V(4, 3);
  V << 0.1, 1.0 / 3.0, -2e-300, 1e300, 0, 0, 0, 1, 0, 0.5, 0.5, 1;
  Eigen::MatrixXi F(2, 3);
  F << 0, 1, 2, 2, 1, 3;
  const std::string p = dir.file("out.obj");
  write_obj(p, V, F);
  const TriMesh m = read_triangle_mesh(p);
  EXPECT_EQ(m.V, V);
  EXPECT_EQ(m.F, F);
}

TEST(IoObj, WriteObjPadsPlanarVerticesWithZero) {
  TempDir dir;
  Eigen::MatrixXd V(3, 2);
  V << 0, 0, 1, 0, 0, 1;
  Eigen::MatrixXi F(1, 3);
  F << 0, 1, 2;
  const std::string p = dir.file("planar.obj");
  write_obj(p, V, F);
  const TriMesh m = read_triangle_mesh(p);
  EXPECT_EQ(m.V.col(2), Eigen::Vector3d::Zero());
  EXPECT_EQ(m.V.leftCols(2), V);
}

TEST(IoObj, WriteObjRejectsBadInput) {
  TempDir dir;
  Eigen::MatrixXd V(3, 3);
  V.setZero();
  Eigen::MatrixXi F(1, 3);
  F << 0, 1, 3;
  EXPECT_INVALID_INPUT(write_obj(dir.file("x.obj"), V, F), "x.obj", "vertex 3");
  EXPECT_INVALID_INPUT(write_obj(dir.file("x.obj"), Eigen::MatrixXd(3, 4), Eigen::MatrixXi()),
                       "got 4");
  EXPECT_INVALID_INPUT(write_obj(dir.file("x.obj"), V, Eigen::MatrixXi::Zero(1, 2)),
                       "at least 3 columns");
  EXPECT_FALSE(std::filesystem::exists(dir.file("x.obj")));
}

TEST(IoObj, Errors) {
  TempDir dir;
  const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  using Case = test::TextErrorCase;
  const Case cases[] = {
      {"v 1 2\n", 1, "vertex 1: expected 3 coordinates, got 2"},
      {tri + "v 1 nan 2\nf 1 2 3\n", 4, "vertex 4: coordinate 'nan' is not finite"},
      {tri + "v inf 0 0\n", 4, "not finite"},
      {tri + "v 1e400 0 0\n", 4, "not finite"},
      {tri + "v 1 abc 2\n", 4, "expected a number, got 'abc'"},
      {tri + "f 1 2\n", 4, "face 1: expected at least 3 vertices, got 2"},
      {tri + "f 1 2 3\nf 1 2 9\n", 5, "face 2 references vertex 9 but there are 3 vertices"},
      {tri + "f 0 1 2\n", 4, "vertex index 0 is invalid"},
      {tri + "f -4 1 2\n", 4, "face 1 references vertex -4 but only 3 vertices precede it"},
      {tri + "f -9223372036854775808 1 2\n", 4, "references vertex -9223372036854775808"},
      {tri + "f 1 x 3\n", 4, "face 1: expected an integer, got 'x'"},
      {tri + "f 1 /2 3\n", 4, "expected an integer"},
      {tri + "f 1 2 99999999999999999999\n", 4, "out of range"},
      {tri, 0, "no faces"},
      {"", 0, "no faces"},
  };
  int i = 0;
  for (const Case& c : cases) {
    const std::string p = dir.write("e" + std::to_string(i++) + ".obj", c.text);
    EXPECT_PARSE_ERROR(read_triangle_mesh(p), p, c.line, c.reason);
  }
}

TEST(IoObj, GarbageNeverCrashes) {
  TempDir dir;
  std::string garbage;
  std::mt19937 rng(7);
  for (int i = 0; i < 4096; ++i) garbage += static_cast<char>(rng() & 0xff);
  for (const char* ext : {".obj", ".off", ".ply", ".stl"}) {
    const std::string p = dir.write(std::string("garbage") + ext, garbage);
    EXPECT_THROW(read_triangle_mesh(p), ParseError) << ext;
    const std::string q = dir.write(std::string("garbage-v") + ext, "v " + garbage);
    EXPECT_THROW(read_triangle_mesh(q), ParseError) << ext;
  }
}

TEST(IoTriangleMesh, UnknownExtensionAndMissingFile) {
  TempDir dir;
  const std::string p = dir.write("a.xyz", "v 0 0 0\n");
  EXPECT_PARSE_ERROR(read_triangle_mesh(p), p, 0, "unknown triangle mesh extension '.xyz'");
  const std::string none = dir.write("noext", "v 0 0 0\n");
  EXPECT_PARSE_ERROR(read_triangle_mesh(none), none, 0, "unknown triangle mesh extension");
  const std::string missing = dir.file("missing.obj");
  EXPECT_PARSE_ERROR(read_triangle_mesh(missing), missing, 0, "cannot open file");
  const std::string sub = dir.file("sub.obj");
  std::filesystem::create_directory(sub);
  EXPECT_PARSE_ERROR(read_triangle_mesh(sub), sub, 0, "is a directory");
}

// ---------------------------------------------------------------------------- OFF

TEST(IoOff, ReadsCommentsPolygonsAndColours) {
  TempDir dir;
  const std::string p = dir.write("a.off",
                                  "# leading comment\n"
                                  "OFF\n"
                                  "\n"
                                  "5 2 0 # counts\n"
                                  "0 0 0\n"
                                  "1 0 0 # x\n"
                                  "1 1 0\r\n"
                                  "0 1 0\n"
                                  "2 2 0\n"
                                  "4 0 1 2 3 255 0 0\n"  // quad with a colour
                                  "3 1 4 2\n");
  const TriMesh m = read_triangle_mesh(p);
  ASSERT_EQ(m.V.rows(), 5);
  ASSERT_EQ(m.F.rows(), 3);
  EXPECT_EQ(m.F.row(1), Eigen::RowVector3i(0, 2, 3));
  EXPECT_EQ(m.F.row(2), Eigen::RowVector3i(1, 4, 2));
}

TEST(IoOff, HeaderVariants) {
  TempDir dir;
  const std::string body = "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  for (const std::string header :
       {"OFF 3 1 0\n", "COFF\n3 1 0\n", "NOFF\n3 1\n", "3 1 0\n", "STCNOFF\n3 1 0\n"}) {
    const std::string p = dir.write("h.off", header + body);
    const TriMesh m = read_triangle_mesh(p);
    EXPECT_EQ(m.V.rows(), 3) << header;
    EXPECT_EQ(m.F.rows(), 1) << header;
  }
}

TEST(IoOff, Errors) {
  TempDir dir;
  const std::string v3 = "0 0 0\n1 0 0\n0 1 0\n";
  using Case = test::TextErrorCase;
  const Case cases[] = {
      {"", 0, "empty file"},
      {"# only a comment\n", 0, "empty file"},
      {"PLY\n3 1 0\n", 1, "expected \"OFF\", got 'PLY'"},
      {"OFFX\n3 1 0\n", 1, "expected \"OFF\""},
      {"4OFF\n3 1 0\n", 1, "not supported"},
      {"nOFF\n3 3 1 0\n", 1, "not supported"},
      {"OFF BINARY\n", 1, "binary OFF is not supported"},
      {"OFF\n", 1, "missing vertex and face counts"},
      {"OFF\n3\n", 2, "expected vertex and face counts"},
      {"OFF\n3 x 0\n", 2, "face count: expected an integer, got 'x'"},
      {"OFF\n-3 1 0\n", 2, "invalid counts"},
      {"OFF\n1000000000000 1 0\n0 0 0\n", 2, "invalid counts"},
      {"OFF\n100000000 1 0\n0 0 0\n", 2, "too short"},
      {"OFF\n3 1 0\n0 0 0\n1 0\n0 1 0\n3 0 1 2\n", 4, "vertex 1: expected 3 coordinates, got 2"},
      {"OFF\n3 1 0\n0 0 0\n1 0 nan\n0 1 0\n3 0 1 2\n", 4, "not finite"},
      {"OFF\n3 1 0\n0 0 0\n1 0 -inf\n0 1 0\n3 0 1 2\n", 4, "not finite"},
      {"OFF\n3 1 0\n" + v3 + "2 0 1\n", 6, "face 0: expected at least 3 vertices, got 2"},
      {"OFF\n3 1 0\n" + v3 + "3 0 1\n", 6, "face 0: expected 3 vertex indices, got 2"},
      {"OFF\n3 2 0\n" + v3 + "3 0 1 2\n3 0 1 3\n", 7,
       "face 1 references vertex 3 but there are 3 vertices"},
      {"OFF\n3 1 0\n" + v3 + "3 0 -1 2\n", 6, "references vertex -1"},
      {"OFF\n3 1 0\n" + v3 + "3 0 1.5 2\n", 6, "expected an integer, got '1.5'"},
      {"OFF\n4 1 0\n" + v3, 5, "unexpected end of file: expected 4 vertices, got 3"},
      {"OFF\n3 2 0\n" + v3 + "3 0 1 2\n", 6, "unexpected end of file: expected 2 faces, got 1"},
      {"OFF\n3 0 0\n" + v3, 0, "no faces"},
  };
  int i = 0;
  for (const Case& c : cases) {
    const std::string p = dir.write("e" + std::to_string(i++) + ".off", c.text);
    EXPECT_PARSE_ERROR(read_triangle_mesh(p), p, c.line, c.reason);
  }
}

// ---------------------------------------------------------------------------- PLY

// Appends binary values in a chosen byte order.
class Bytes {
 public:
  explicit Bytes(bool big_endian) : big_(big_endian) {}
  template <class T>
  Bytes& put(T v) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, &v, sizeof v);
    const bool host_big = std::endian::native == std::endian::big;
    if (host_big != big_) std::reverse(b, b + sizeof v);
    data_.append(reinterpret_cast<const char*>(b), sizeof v);
    return *this;
  }
  const std::string& str() const { return data_; }

 private:
  bool big_;
  std::string data_;
};

const char* ascii_ply =
    "ply\n"
    "format ascii 1.0\n"
    "comment made by hand\n"
    "obj_info nothing\n"
    "element edge 1\n"
    "property int vertex1\n"
    "property int vertex2\n"
    "element vertex 4\n"
    "property float x\n"
    "property float nx\n"
    "property list uchar float texcoord\n"
    "property double y\n"
    "property double z\n"
    "property uchar red\n"
    "element face 2\n"
    "property uchar flags\n"
    "property list uchar int vertex_indices\n"
    "property list int float extra\n"
    "element material 1\n"
    "property float shininess\n"
    "end_header\n"
    "0 1\n"
    "0 9 2 0.5 0.5 0 0 255\n"
    "1 9 0 0 0 7\n"
    "1 9 1 0.1 1 0 7\n"
    "0 9 0 1 0 7\n"
    "\n"
    "0 4 0 1 2 3 0\n"
    "1 3 0 2 3 2 0.5 0.25\n"
    "0.5\n";

void expect_ply_mesh(const TriMesh& m) {
  ASSERT_EQ(m.V.rows(), 4);
  ASSERT_EQ(m.F.rows(), 3);
  EXPECT_EQ(m.V.row(0), Eigen::RowVector3d(0, 0, 0));
  EXPECT_EQ(m.V.row(2), Eigen::RowVector3d(1, 1, 0));
  EXPECT_EQ(m.V.row(3), Eigen::RowVector3d(0, 1, 0));
  EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(0, 1, 2));
  EXPECT_EQ(m.F.row(1), Eigen::RowVector3i(0, 2, 3));
  EXPECT_EQ(m.F.row(2), Eigen::RowVector3i(0, 2, 3));
}

TEST(IoPly, AsciiSkipsUnknownElementsAndProperties) {
  TempDir dir;
  expect_ply_mesh(read_triangle_mesh(dir.write("a.ply", ascii_ply)));
}

std::string binary_ply(bool big_endian, long long vertex_count_in_header = 4) {
  std::string header = std::string("ply\nformat ") +
                       (big_endian ? "binary_big_endian" : "binary_little_endian") +
                       " 1.0\n"
                       "element edge 1\nproperty int vertex1\nproperty int vertex2\n"
                       "element vertex " +
                       std::to_string(vertex_count_in_header) +
                       "\n"
                       "property float x\nproperty float nx\nproperty list uchar float texcoord\n"
                       "property double y\nproperty double z\nproperty uchar red\n"
                       "element face 2\nproperty uchar flags\n"
                       "property list uchar uint vertex_indices\n"
                       "property list int float extra\n"
                       "element material 1\nproperty float shininess\n"
                       "end_header\n";
  Bytes b(big_endian);
  b.put<std::int32_t>(0).put<std::int32_t>(1);
  const double xy[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  for (int i = 0; i < 4; ++i) {
    b.put<float>(static_cast<float>(xy[i][0])).put<float>(9.0f);
    b.put<std::uint8_t>(i == 0 ? 2 : 0);
    if (i == 0) b.put<float>(0.5f).put<float>(0.5f);
    b.put<double>(xy[i][1]).put<double>(0.0).put<std::uint8_t>(7);
  }
  b.put<std::uint8_t>(0).put<std::uint8_t>(4);
  for (std::uint32_t v : {0u, 1u, 2u, 3u}) b.put<std::uint32_t>(v);
  b.put<std::int32_t>(0);
  b.put<std::uint8_t>(1).put<std::uint8_t>(3);
  for (std::uint32_t v : {0u, 2u, 3u}) b.put<std::uint32_t>(v);
  b.put<std::int32_t>(2).put<float>(0.5f).put<float>(0.25f);
  b.put<float>(0.5f);
  return header + b.str();
}

TEST(IoPly, BinaryLittleEndian) {
  TempDir dir;
  expect_ply_mesh(read_triangle_mesh(dir.write("le.ply", binary_ply(false))));
}

TEST(IoPly, BinaryBigEndian) {
  TempDir dir;
  expect_ply_mesh(read_triangle_mesh(dir.write("be.ply", binary_ply(true))));
}

TEST(IoPly, IntCountsAndInt32Indices) {
  TempDir dir;
  Bytes b(false);
  for (float c : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f}) b.put<float>(c);
  b.put<std::int32_t>(3).put<std::int32_t>(0).put<std::int32_t>(1).put<std::int32_t>(2);
  const std::string p =
      dir.write("i.ply",
                "ply\r\nformat binary_little_endian 1.0\r\nelement vertex 3\r\n"
                "property float32 x\r\nproperty float32 y\r\nproperty float32 z\r\n"
                "element face 1\r\nproperty list int int32 vertex_index\r\n"
                "end_header\n" +
                    b.str());
  const TriMesh m = read_triangle_mesh(p);
  EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(0, 1, 2));
  EXPECT_EQ(m.V(1, 0), 1.0);
}

TEST(IoPly, EveryScalarType) {
  for (bool big : {false, true}) {
    TempDir dir;
    Bytes b(big);
    const int xyz[3][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    for (const auto& v : xyz) {
      b.put<std::int8_t>(static_cast<std::int8_t>(v[0]));
      b.put<std::int16_t>(static_cast<std::int16_t>(v[1]));
      b.put<std::uint16_t>(static_cast<std::uint16_t>(v[2]));
      b.put<std::uint32_t>(7).put<std::int32_t>(-7).put<std::uint8_t>(1).put<double>(0.5);
    }
    b.put<std::uint16_t>(3).put<std::int16_t>(0).put<std::int16_t>(1).put<std::int16_t>(2);
    b.put<std::uint8_t>(2).put<std::int8_t>(-1).put<std::int8_t>(1);
    const std::string p = dir.write(
        "t.ply", std::string("ply\nformat ") +
                     (big ? "binary_big_endian" : "binary_little_endian") +
                     " 1.0\nelement vertex 3\nproperty char x\nproperty int16 y\n"
                     "property uint16 z\nproperty uint a\nproperty int b\nproperty uint8 c\n"
                     "property float64 d\nelement face 1\n"
                     "property list ushort short vertex_indices\nproperty list uchar char tags\n"
                     "end_header\n" +
                     b.str());
    const TriMesh m = read_triangle_mesh(p);
    EXPECT_EQ(m.V.row(1), Eigen::RowVector3d(1, 0, 0));
    EXPECT_EQ(m.V.row(2), Eigen::RowVector3d(0, 1, 0));
    EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(0, 1, 2));
  }
  // A negative char index is out of range.
  TempDir dir;
  Bytes b(false);
  for (float c : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f}) b.put<float>(c);
  b.put<std::uint8_t>(3).put<std::int8_t>(0).put<std::int8_t>(-2).put<std::int8_t>(1);
  const std::string p = dir.write("c.ply",
                                  "ply\nformat binary_little_endian 1.0\nelement vertex 3\n"
                                  "property float x\nproperty float y\nproperty float z\n"
                                  "element face 1\nproperty list uchar char vertex_indices\n"
                                  "end_header\n" +
                                      b.str());
  EXPECT_PARSE_ERROR(read_triangle_mesh(p), p, 0, "face 0 references vertex -2");
}

TEST(IoPly, HeaderErrors) {
  TempDir dir;
  const std::string v = "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n";
  const std::string f = "element face 1\nproperty list uchar int vertex_indices\n";
  const std::string fmt = "ply\nformat ascii 1.0\n";
  const std::string data = "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  using Case = test::TextErrorCase;
  const Case cases[] = {
      {"", 1, "not a PLY file"},
      {"plx\n", 1, "not a PLY file"},
      {"ply\nformat ascii 1.0\n" + v + f, 8, "missing \"end_header\""},
      {"ply\nformat utf8 1.0\n" + v + f + "end_header\n", 2, "unknown PLY format 'utf8'"},
      {"ply\n" + v + f + "end_header\n" + data, 8, "missing \"format\" line"},
      {fmt + "property float x\n", 3, "property before any element"},
      {fmt + "element vertex\n", 3, "element: expected a name and a count"},
      {fmt + "element vertex -1\n", 3, "negative count"},
      {fmt + "element vertex x\n", 3, "expected an integer"},
      {fmt + "element vertex 3\nproperty quad x\n", 4, "unknown property type 'quad'"},
      {fmt + "element vertex 3\nproperty float\n", 4, "expected a type and a name"},
      {fmt + v + "element face 1\nproperty list uchar\n", 8, "property list"},
      {fmt + v + "element face 1\nproperty list float int vertex_indices\n", 8,
       "list count type 'float' is not an integer"},
      {fmt + v + "element face 1\nproperty list uchar float vertex_indices\n", 8,
       "are not integers"},
      {fmt + v + "element face 1\nproperty list uchar blob vertex_indices\n", 8,
       "unknown property type 'blob'"},
      {fmt + v + f + "bogus line\nend_header\n", 9, "unknown header keyword 'bogus'"},
      {fmt + f + "end_header\n3 0 1 2\n", 0, "no \"vertex\" element"},
      {fmt + "element vertex 3\nproperty float x\nproperty float y\n" + f + "end_header\n", 3,
       "lacks scalar x, y and z"},
      {fmt + v + "end_header\n0 0 0\n1 0 0\n0 1 0\n", 0, "no \"face\" element"},
      {fmt + v + "element face 1\nproperty list uchar int other\nend_header\n" + data, 7,
       "lacks a \"vertex_indices\" list"},
      {fmt + v + f + "element empty 2\nend_header\n" + data, 9, "has no properties"},
      {fmt + "element vertex 3000000000\nproperty float x\nproperty float y\nproperty float z\n" +
           f + "end_header\n",
       3, "too many vertices"},
  };
  int i = 0;
  for (const Case& c : cases) {
    const std::string p = dir.write("h" + std::to_string(i++) + ".ply", c.text);
    EXPECT_PARSE_ERROR(read_triangle_mesh(p), p, c.line, c.reason);
  }
}

TEST(IoPly, AsciiDataErrors) {
  TempDir dir;
  const std::string head =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  // Data starts on line 10.
  struct Case {
    std::string data;
    long line;
    std::string reason;
  };
  const Case cases[] = {
      {"0 0 0\n1 0\n", 11, "vertex 1: expected more values"},
      {"0 0 0\n1 0 0 5\n", 11, "vertex 1: expected 3 values, got 4"},
      {"0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n", 11, "vertex 1: coordinate 'nan' is not finite"},
      {"0 0 0\n1 x 0\n0 1 0\n3 0 1 2\n", 11, "expected a number, got 'x'"},
      {"0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", 13, "face 0 references vertex 3 but there are 3 vertices"},
      {"0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n", 13, "references vertex -1"},
      {"0 0 0\n1 0 0\n0 1 0\n2 0 1\n", 13, "face 0: expected at least 3 vertices, got 2"},
      {"0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n", 13, "declares 4 values but the line has 3"},
      {"0 0 0\n1 0 0\n0 1 0\n-1 0 1 2\n", 13, "declares -1 values"},
      {"0 0 0\n1 0 0\n0 1 0\n\n\n", 14,
       "unexpected end of file in element 'face': got 0 of 1 rows"},
      {"0 0 0\n1 0 0\n0 1 0\n", 7, "element 'face' declares 1 rows but the file is too short"},
      {"0 0 0\n", 10, "unexpected end of file in element 'vertex': got 1 of 3 rows"},
  };
  int i = 0;
  for (const Case& c : cases) {
    const std::string p = dir.write("a" + std::to_string(i++) + ".ply", head + c.data);
    EXPECT_PARSE_ERROR(read_triangle_mesh(p), p, c.line, c.reason);
  }
  // A count the file cannot hold is rejected before allocating.
  const std::string big = dir.write(
      "big.ply",
      "ply\nformat ascii 1.0\nelement vertex 100000000\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n");
  EXPECT_PARSE_ERROR(read_triangle_mesh(big), big, 3, "too short");
}

TEST(IoPly, BinaryDataErrors) {
  TempDir dir;
  const std::string good = binary_ply(false);
  // Truncated anywhere in the data: never a crash, always a ParseError without a line.
  const std::size_t header_size = good.find("end_header\n") + 11;
  for (std::size_t cut = header_size; cut < good.size(); cut += 3) {
    const std::string p = dir.write("cut.ply", good.substr(0, cut));
    EXPECT_PARSE_ERROR(read_triangle_mesh(p), p, 0, "truncated binary data");
  }
  // A header claiming 10^9 vertices in a small file.
  const std::string huge = dir.write("huge.ply", binary_ply(false, 1000000000));
  EXPECT_PARSE_ERROR(read_triangle_mesh(huge), huge, 0, "declares 1000000000 rows");

  const std::string head =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\n"
      "property list int int vertex_indices\nend_header\n";
  auto verts = [](float bad) {
    Bytes b(false);
    for (float c : {0.f, 0.f, 0.f, 1.f, bad, 0.f, 0.f, 1.f, 0.f}) b.put<float>(c);
    return b.str();
  };
  auto face = [](std::int32_t n, std::int32_t a, std::int32_t b, std::int32_t c) {
    Bytes x(false);
    x.put<std::int32_t>(n).put<std::int32_t>(a).put<std::int32_t>(b).put<std::int32_t>(c);
    return x.str();
  };
  const std::string nan_file = dir.write(
      "nan.ply", head + verts(std::numeric_limits<float>::quiet_NaN()) + face(3, 0, 1, 2));
  EXPECT_PARSE_ERROR(read_triangle_mesh(nan_file), nan_file, 0,
                     "vertex 1: coordinate y is not finite");
  const std::string inf_file =
      dir.write("inf.ply", head + verts(std::numeric_limits<float>::infinity()) + face(3, 0, 1, 2));
  EXPECT_PARSE_ERROR(read_triangle_mesh(inf_file), inf_file, 0, "not finite");
  const std::string range = dir.write("range.ply", head + verts(0) + face(3, 0, 1, 7));
  EXPECT_PARSE_ERROR(read_triangle_mesh(range), range, 0,
                     "face 0 references vertex 7 but there are 3 vertices");
  const std::string negative = dir.write("neg.ply", head + verts(0) + face(-1, 0, 1, 2));
  EXPECT_PARSE_ERROR(read_triangle_mesh(negative), negative, 0, "negative list count -1");
  const std::string two = dir.write("two.ply", head + verts(0) + face(2, 0, 1, 2));
  EXPECT_PARSE_ERROR(read_triangle_mesh(two), two, 0, "expected at least 3 vertices, got 2");
  const std::string long_list = dir.write("long.ply", head + verts(0) + face(1000000, 0, 1, 2));
  EXPECT_PARSE_ERROR(read_triangle_mesh(long_list), long_list, 0,
                     "truncated binary data in face 0");
}

// ---------------------------------------------------------------------------- STL

const char* ascii_stl =
    "solid square\n"
    "  facet normal 0 0 1\n"
    "    outer loop\n"
    "      vertex 0 0 0\n"
    "      vertex 1 0 0\n"
    "      vertex 1 1 0\n"
    "    endloop\n"
    "  endfacet\n"
    "  facet normal nan nan nan\n"  // exporters write these for degenerate facets
    "    outer loop\n"
    "      vertex -0 0 0\n"  // -0 is the same position as 0
    "      vertex 1 1 0\n"
    "      vertex 0 1 0\r\n"
    "    endloop\n"
    "  endfacet\n"
    "endsolid square\n";

void expect_square(const TriMesh& m) {
  ASSERT_EQ(m.V.rows(), 4);
  ASSERT_EQ(m.F.rows(), 2);
  EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(0, 1, 2));
  EXPECT_EQ(m.F.row(1), Eigen::RowVector3i(0, 2, 3));
  EXPECT_EQ(m.V.row(3), Eigen::RowVector3d(0, 1, 0));
}

TEST(IoStl, AsciiMergesIdenticalCorners) {
  TempDir dir;
  expect_square(read_triangle_mesh(dir.write("a.stl", ascii_stl)));
}

std::string binary_stl(const std::string& header80, int declared = 2, int actual = 2,
                       float bad = 0.0f) {
  std::string h = header80;
  h.resize(80, ' ');
  Bytes b(false);
  b.put<std::uint32_t>(static_cast<std::uint32_t>(declared));
  const float tris[2][9] = {{0, 0, 0, 1, 0, 0, 1, 1, bad}, {0, 0, 0, 1, 1, 0, 0, 1, 0}};
  for (int t = 0; t < actual; ++t) {
    for (int k = 0; k < 3; ++k) b.put<float>(0.0f);
    for (float c : tris[t % 2]) b.put<float>(c);
    b.put<std::uint16_t>(0);
  }
  return h + b.str();
}

TEST(IoStl, BinaryMergesIdenticalCorners) {
  TempDir dir;
  expect_square(read_triangle_mesh(dir.write("b.stl", binary_stl("binary"))));
  // A binary header may start with "solid" too.
  expect_square(read_triangle_mesh(dir.write("s.stl", binary_stl("solid exported by a CAD tool"))));
}

TEST(IoStl, AsciiErrors) {
  TempDir dir;
  const std::string open = "solid s\nfacet normal 0 0 1\nouter loop\n";
  using Case = test::TextErrorCase;
  const Case cases[] = {
      {open + "vertex 0 0\n", 4, "facet 1 vertex: expected 3 coordinates, got 2"},
      {open + "vertex 0 nan 0\n", 4, "not finite"},
      {open + "vertex 0 q 0\n", 4, "expected a number, got 'q'"},
      {open + "vertex 0 0 0\nvertex 1 0 0\nendloop\n", 6, "facet 1: expected 3 vertices, got 2"},
      {open + "vertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n", 6,
       "unexpected end of file inside a facet"},
      {open + "bogus\n", 4, "unexpected 'bogus'"},
      {"solid s\nvertex 0 0 0\n", 2, "\"vertex\" outside an \"outer loop\""},
      {"solid s\nfacet normal 0 0 1\nendfacet\n", 3, "\"endfacet\" without a complete"},
      {"solid s\nouter loop\n", 2, "expected \"outer loop\" right after \"facet\""},
      {"solid s\nendloop\n", 2, "\"endloop\" without \"outer loop\""},
      {"solid s\nfacet normal 0 0 1\nfacet normal 0 0 1\n", 3, "\"facet\" outside a solid"},
      {"solid s\nsolid t\n", 2, "\"solid\" inside a solid"},
      {"solid s\nendsolid s\nendsolid s\n", 3, "\"endsolid\" without \"solid\""},
      {open + "endsolid\n", 4, "\"endsolid\" inside a facet"},
      {"solid s\nendsolid s\n", 0, "no faces"},
  };
  int i = 0;
  for (const Case& c : cases) {
    const std::string p = dir.write("e" + std::to_string(i++) + ".stl", c.text);
    EXPECT_PARSE_ERROR(read_triangle_mesh(p), p, c.line, c.reason);
  }
}

TEST(IoStl, BinaryErrors) {
  TempDir dir;
  const std::string tiny = dir.write("tiny.stl", "\x01\x02\x03");
  EXPECT_PARSE_ERROR(read_triangle_mesh(tiny), tiny, 0, "fewer than the 84-byte header");
  const std::string cut = dir.write("cut.stl", binary_stl("x", 5, 2));
  EXPECT_PARSE_ERROR(read_triangle_mesh(cut), cut, 0,
                     "truncated binary STL: the header declares 5 triangles (334 bytes)");
  const std::string huge = dir.write("huge.stl", binary_stl("x", -1, 2));
  EXPECT_PARSE_ERROR(read_triangle_mesh(huge), huge, 0, "declares 4294967295 triangles");
  const std::string nan =
      dir.write("nan.stl", binary_stl("x", 2, 2, std::numeric_limits<float>::quiet_NaN()));
  EXPECT_PARSE_ERROR(read_triangle_mesh(nan), nan, 0,
                     "triangle 0 has a coordinate that is not finite");
  const std::string empty = dir.write("empty.stl", binary_stl("x", 0, 0));
  EXPECT_PARSE_ERROR(read_triangle_mesh(empty), empty, 0, "no faces");
}

}  // namespace
}  // namespace bbw
