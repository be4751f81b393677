// DMAT (ASCII and binary), CSV and the atomic writer.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <string>

#include "bbw/io.hpp"
#include "io/io_test_util.hpp"

namespace bbw {
namespace {

using test::TempDir;

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

Eigen::MatrixXd awkward_matrix() {
  Eigen::MatrixXd W(3, 2);
  W << 0.1, -1.0 / 3.0, 1e-310, 1e300, -0.0, 123456789.123456789;
  return W;
}

// Only the target is left in the directory: no temporary files.
void expect_only(const TempDir& dir, std::initializer_list<std::string> names) {
  std::set<std::string> expected(names.begin(), names.end());
  std::set<std::string> found;
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) {
    found.insert(e.path().filename().string());
  }
  EXPECT_EQ(found, expected);
}

TEST(Dmat, AsciiRoundTripIsExact) {
  TempDir dir;
  const Eigen::MatrixXd W = awkward_matrix();
  const std::string p = dir.file("w.dmat");
  write_dmat(p, W);
  EXPECT_EQ(slurp(p).substr(0, 4), "2 3\n");
  const Eigen::MatrixXd R = read_dmat(p);
  EXPECT_EQ(R, W);
  EXPECT_TRUE(std::signbit(R(2, 0)));  // -0 survives
  expect_only(dir, {"w.dmat"});
}

TEST(Dmat, BinaryRoundTripIsExact) {
  TempDir dir;
  const Eigen::MatrixXd W = awkward_matrix();
  const std::string p = dir.file("w.dmat");
  write_dmat(p, W, true);
  const std::string bytes = slurp(p);
  EXPECT_EQ(bytes.substr(0, 8), "0 0\n2 3\n");
  EXPECT_EQ(bytes.size(), 8u + 6u * 8u);
  double first;
  std::memcpy(&first, bytes.data() + 8, 8);  // little-endian hosts: column-major order
  if (std::endian::native == std::endian::little) {
    EXPECT_EQ(first, 0.1);
  }
  EXPECT_EQ(read_dmat(p), W);
}

TEST(Dmat, ColumnMajorAsLibiglWritesIt) {
  TempDir dir;
  // 2 columns, 3 rows: the first column is 1 2 3.
  const std::string p = dir.write("l.dmat", "2 3\n1\n2\n3\n4\n5\n6\n");
  Eigen::MatrixXd expected(3, 2);
  expected << 1, 4, 2, 5, 3, 6;
  EXPECT_EQ(read_dmat(p), expected);
  // Values may share lines; CRLF is fine.
  const std::string q = dir.write("m.dmat", "2 3\r\n1 2 3\r\n4 5 6\r\n");
  EXPECT_EQ(read_dmat(q), expected);
}

TEST(Dmat, NumberForms) {
  TempDir dir;
  // A leading '+', an exponent that underflows to zero, integers as doubles.
  const std::string p = dir.write("n.dmat", "+1 4\n+1.5\n1e-400\n-2\n4.9e-324\n");
  const Eigen::MatrixXd W = read_dmat(p);
  ASSERT_EQ(W.rows(), 4);
  EXPECT_EQ(W(0, 0), 1.5);
  EXPECT_EQ(W(1, 0), 0.0);
  EXPECT_EQ(W(2, 0), -2.0);
  EXPECT_GT(W(3, 0), 0.0);
  const std::string bad = dir.write("b.dmat", "1 2\n+-1\n2\n");
  EXPECT_PARSE_ERROR(read_dmat(bad), bad, 2, "expected a number, got '+-1'");
  const std::string bad_int = dir.write("c.dmat", "+-1 2\n");
  EXPECT_PARSE_ERROR(read_dmat(bad_int), bad_int, 1, "column count: expected an integer");
  const std::string plus = dir.write("d.dmat", "1 2\n+\n2\n");
  EXPECT_PARSE_ERROR(read_dmat(plus), plus, 2, "expected a number, got '+'");
}

TEST(Dmat, EmptyMatrices) {
  TempDir dir;
  for (const auto& [rows, cols] : {std::pair{0, 0}, std::pair{5, 0}, std::pair{0, 3}}) {
    const Eigen::MatrixXd W(rows, cols);
    for (bool binary : {false, true}) {
      const std::string p = dir.file("e.dmat");
      write_dmat(p, W, binary);
      const Eigen::MatrixXd R = read_dmat(p);
      EXPECT_EQ(R.rows(), rows);
      EXPECT_EQ(R.cols(), cols);
    }
  }
}

TEST(Dmat, AsciiErrors) {
  TempDir dir;
  using Case = test::TextErrorCase;
  const Case cases[] = {
      {"", 0, "empty file"},
      {"3\n", 1, "expected \"#cols #rows\", got 1 values"},
      {"1 2 3\n", 1, "expected \"#cols #rows\", got 3 values"},
      {"a 2\n", 1, "column count: expected an integer, got 'a'"},
      {"1 2.5\n", 1, "row count: expected an integer"},
      {"-1 2\n", 1, "invalid size 2 x -1"},
      {"1 99999999999\n", 1, "invalid size"},
      {"1000000 1000000\n1\n", 1, "too short"},
      {"1 3\n1\nfoo\n3\n", 3, "expected a number, got 'foo'"},
      {"1 3\n1\nnan\n3\n", 3, "value 'nan' is not finite"},
      {"1 3\n1\n2\n-inf\n", 4, "not finite"},
      {"1 3\n1\n2\n1e999\n", 4, "not finite"},
      {"2 2\n1\n2\n3\n\n", 4,
       "unexpected end of file: the header declares 2 x 2 = 4 values, got 3"},
      {"1 2\n1\n2\n3\n", 4, "more values than the header's 2 x 1 (found '3')"},
  };
  int i = 0;
  for (const Case& c : cases) {
    const std::string p = dir.write("e" + std::to_string(i++) + ".dmat", c.text);
    EXPECT_PARSE_ERROR(read_dmat(p), p, c.line, c.reason);
  }
  const std::string missing = dir.file("missing.dmat");
  EXPECT_PARSE_ERROR(read_dmat(missing), missing, 0, "cannot open file");
}

TEST(Dmat, BinaryErrors) {
  TempDir dir;
  const std::string p = dir.file("b.dmat");
  write_dmat(p, awkward_matrix(), true);
  const std::string good = slurp(p);
  const std::string cut = dir.write("cut.dmat", good.substr(0, good.size() - 5));
  EXPECT_PARSE_ERROR(read_dmat(cut), cut, 0,
                     "binary DMAT of 3 x 2 needs 48 bytes of data but the file has 43 (truncated)");
  const std::string extra = dir.write("extra.dmat", good + "xyz");
  EXPECT_PARSE_ERROR(read_dmat(extra), extra, 0, "needs 48 bytes of data but the file has 51");
  const std::string huge = dir.write("huge.dmat", "0 0\n100000 100000\n" + good.substr(8));
  EXPECT_PARSE_ERROR(read_dmat(huge), huge, 0, "needs 80000000000 bytes of data");
  const std::string giant =
      dir.write("giant.dmat", "0 0\n2147483647 2147483647\n" + good.substr(8));
  EXPECT_PARSE_ERROR(read_dmat(giant), giant, 0, "needs 4611686014132420609 x 8 bytes");
  const std::string no_dims = dir.write("nodims.dmat", "0 0\n");
  EXPECT_EQ(read_dmat(no_dims).size(), 0);  // "0 0" alone: an empty ASCII matrix
  const std::string bad_dims = dir.write("baddims.dmat", "0 0\n2 x\n");
  EXPECT_PARSE_ERROR(read_dmat(bad_dims), bad_dims, 2, "row count: expected an integer, got 'x'");
  const std::string one_dim = dir.write("onedim.dmat", "0 0\n2\n");
  EXPECT_PARSE_ERROR(read_dmat(one_dim), one_dim, 2, "expected \"#cols #rows\"");
  std::string nan_bytes = good;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::memcpy(nan_bytes.data() + 8 + 8 * 4, &nan, 8);
  const std::string nan_file = dir.write("nan.dmat", nan_bytes);
  EXPECT_PARSE_ERROR(read_dmat(nan_file), nan_file, 0, "value at row 1, column 1 is not finite");
}

TEST(IoCsv, FullPrecisionRows) {
  TempDir dir;
  Eigen::MatrixXd W(2, 3);
  W << 0.1, 1, -2.5, 1.0 / 3.0, 1e-300, 0;
  const std::string p = dir.file("w.csv");
  write_csv(p, W);
  EXPECT_EQ(slurp(p), "0.10000000000000001,1,-2.5\n0.33333333333333331,1e-300,0\n");
  write_csv(p, Eigen::MatrixXd(0, 3));
  EXPECT_EQ(slurp(p), "");
}

TEST(IoAtomicWrite, WritesAndReplaces) {
  TempDir dir;
  const std::string p = dir.file("out.txt");
  write_file_atomic(p, "first");
  EXPECT_EQ(slurp(p), "first");
  write_file_atomic(p, std::string("sec\0nd", 6));
  EXPECT_EQ(slurp(p), std::string("sec\0nd", 6));
  write_file_atomic(p, "");
  EXPECT_EQ(slurp(p), "");
  expect_only(dir, {"out.txt"});
}

TEST(IoAtomicWrite, FailuresNameThePathAndLeaveNoTemporary) {
  TempDir dir;
  const std::string missing_dir = dir.file("no/such/dir/out.txt");
  try {
    write_file_atomic(missing_dir, "x");
    ADD_FAILURE() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(missing_dir), std::string::npos) << e.what();
  }
  // The target is a directory: the rename fails after the temporary was written.
  const std::string sub = dir.file("sub");
  std::filesystem::create_directory(sub);
  std::filesystem::create_directory(sub + "/keep");  // a non-empty directory cannot be replaced
  try {
    write_dmat(sub, Eigen::MatrixXd::Ones(2, 2));
    ADD_FAILURE() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(sub), std::string::npos) << e.what();
  }
  expect_only(dir, {"sub"});
  EXPECT_THROW(write_file_atomic("", "x"), Error);
  EXPECT_THROW(write_file_atomic(dir.file("sub") + "/", "x"), Error);
}

}  // namespace
}  // namespace bbw
