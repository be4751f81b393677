// write_handles_json: what read_handles_json reads back is the handles written (positions,
// names, depths, cages, skeletons, pseudo-edges), in the order the writer returns.
#include <gtest/gtest.h>

#include "bbw/error.hpp"
#include "bbw/handles_json_writer.hpp"
#include "bbw/io.hpp"
#include "io/io_test_util.hpp"

namespace bbw {
namespace {

// Handle j's rest position(s): a point's centre, a bone's two joints.
std::vector<Eigen::RowVectorXd> where(const Handles& H, int j) {
  const int np = static_cast<int>(H.P.size());
  if (j < np) return {H.C.row(H.P(j))};
  return {H.C.row(H.BE(j - np, 0)), H.C.row(H.BE(j - np, 1))};
}

// 2D: a point, a closed triangular cage, a second point (after the cage, so the file's order
// differs), an open cage of two vertices, two skeletons with interleaved bones, a
// pseudo-edge between the points; names and depths on all.
Handles mixed() {
  Handles H;
  H.C.resize(12, 2);
  H.C << 0, 0,             // 0 point
      1, 0, 2, 0, 1.5, 1,  // 1-3 closed cage
      5, 5,                // 4 point
      3, 3, 4, 3,          // 5-6 open cage
      0, 5, 0, 6, 0, 7,    // 7-9 skeleton A (chain)
      9, 9, 9, 10;         // 10-11 skeleton B
  H.P.resize(7);
  H.P << 0, 1, 2, 3, 4, 5, 6;
  H.CE.resize(4, 2);
  H.CE << 1, 2, 2, 3, 3, 1, 5, 6;
  H.BE.resize(3, 2);
  H.BE << 7, 8, 10, 11, 8, 9;
  H.PE.resize(1, 2);
  H.PE << 0, 4;
  for (int j = 0; j < H.num_weights(); ++j) H.names.push_back("h" + std::to_string(j));
  H.depth = Eigen::VectorXd::LinSpaced(H.num_weights(), 0.0, 1.0);
  return H;
}

TEST(HandlesJsonWriter, ReadsBackTheHandlesInTheReturnedOrder) {
  test::TempDir dir;
  const Handles H = mixed();
  const std::vector<int> order = write_handles_json(dir.file("h.json"), H);
  const Handles R = read_handles_json(dir.file("h.json"));
  ASSERT_EQ(R.num_weights(), H.num_weights());
  ASSERT_EQ(order.size(), static_cast<std::size_t>(H.num_weights()));
  std::vector<int> sorted = order;
  std::sort(sorted.begin(), sorted.end());
  for (int j = 0; j < H.num_weights(); ++j) EXPECT_EQ(sorted[static_cast<std::size_t>(j)], j);
  // The second point moves before the cages, bone 2 (skeleton A) before bone 1.
  EXPECT_EQ(order, (std::vector<int>{0, 4, 1, 2, 3, 5, 6, 7, 9, 8}));
  for (int k = 0; k < R.num_weights(); ++k) {
    const int j = order[static_cast<std::size_t>(k)];
    const auto a = where(R, k), b = where(H, j);
    ASSERT_EQ(a.size(), b.size()) << k;
    for (std::size_t e = 0; e < a.size(); ++e) EXPECT_EQ(a[e], b[e]) << "weight " << k;
    EXPECT_EQ(R.names[static_cast<std::size_t>(k)], H.names[static_cast<std::size_t>(j)]);
    EXPECT_EQ(R.depth(k), H.depth(j));
  }
  EXPECT_EQ(R.CE.rows(), 4);  // the triangle closed, the polyline open
  ASSERT_EQ(R.PE.rows(), 1);
  EXPECT_EQ(R.C.row(R.PE(0, 0)), H.C.row(0));
  EXPECT_EQ(R.C.row(R.PE(0, 1)), H.C.row(4));
  // Written in the file's order, the handles come back the same.
  Handles S = R;
  EXPECT_EQ(write_handles_json(dir.file("again.json"), S),
            (std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7, 8, 9}));
}

TEST(HandlesJsonWriter, RefusesABranchingCage) {
  test::TempDir dir;
  Handles H;
  H.C.resize(4, 2);
  H.C << 0, 0, 1, 0, 0, 1, -1, 0;
  H.P.resize(4);
  H.P << 0, 1, 2, 3;
  H.CE.resize(3, 2);
  H.CE << 0, 1, 0, 2, 0, 3;
  try {
    write_handles_json(dir.file("b.json"), H);
    ADD_FAILURE() << "no throw";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("branches"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("b.json"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(dir.file("b.json")));
}

}  // namespace
}  // namespace bbw
