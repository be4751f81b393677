// write_handles_tgf: the viewer saves handles with it; read_tgf must give back the same weights.
#include <gtest/gtest.h>

#include <string>

#include "bbw/error.hpp"
#include "bbw/io.hpp"
#include "io/io_test_util.hpp"

namespace bbw {
namespace {

TEST(WriteHandlesTgf, RoundTripKeepsTheWeightOrder) {
  test::TempDir dir;
  Handles H;
  // Joints 0-2 a chain of two bones; 3, 4, 5 point handles listed out of C's order, with a
  // cage edge and a pseudo-edge among them.
  H.C.resize(6, 2);
  H.C << 0, 0, 1, 0, 2, 0.5, 5, 5, 6, 5, 5, 6.25;
  H.P.resize(3);
  H.P << 5, 3, 4;
  H.BE.resize(2, 2);
  H.BE << 0, 1, 1, 2;
  H.CE.resize(1, 2);
  H.CE << 3, 4;
  H.PE.resize(1, 2);
  H.PE << 5, 3;
  const std::string p = dir.file("saved.tgf");
  write_handles_tgf(p, H, 0.5);
  const Handles R = read_tgf(p);
  ASSERT_EQ(R.num_weights(), H.num_weights());
  for (int j = 0; j < 3; ++j) {  // point handle j at the same place
    EXPECT_EQ(R.C(R.P(j), 0), H.C(H.P(j), 0)) << j;
    EXPECT_EQ(R.C(R.P(j), 1), H.C(H.P(j), 1)) << j;
    EXPECT_EQ(R.C(R.P(j), 2), 0.5) << j;
  }
  for (int i = 0; i < 2; ++i)
    for (int k = 0; k < 2; ++k) EXPECT_EQ(R.C(R.BE(i, k), 0), H.C(H.BE(i, k), 0));
  ASSERT_EQ(R.CE.rows(), 1);
  EXPECT_EQ(R.C(R.CE(0, 0), 0), 5);
  EXPECT_EQ(R.C(R.CE(0, 1), 0), 6);
  ASSERT_EQ(R.PE.rows(), 1);
  EXPECT_EQ(R.C(R.PE(0, 0), 1), 6.25);
}

TEST(WriteHandlesTgf, RefusesWhatTgfCannotSay) {
  test::TempDir dir;
  Handles H;
  H.C.resize(3, 3);
  H.C << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  H.P.resize(3);
  H.P << 0, 1, 2;
  H.CF.resize(1, 3);
  H.CF << 0, 1, 2;
  EXPECT_THROW(write_handles_tgf(dir.file("cf.tgf"), H), InvalidInput);
  H.CF.resize(0, 3);
  H.P.resize(2);  // vertex 2 is nothing
  H.P << 0, 1;
  EXPECT_THROW(write_handles_tgf(dir.file("orphan.tgf"), H), InvalidInput);
}

}  // namespace
}  // namespace bbw
