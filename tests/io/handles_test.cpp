// Handles::describe, validate_handles and handles_for_dim.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "bbw/handles.hpp"
#include "io/io_test_util.hpp"

namespace bbw {
namespace {

// Two points (0, 1), a bone (2 -> 3), and a cage edge and a pseudo-edge between the points.
Handles small_rig() {
  Handles H;
  H.C.resize(4, 3);
  H.C << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 2, 0;
  H.P.resize(2);
  H.P << 0, 1;
  H.BE.resize(1, 2);
  H.BE << 2, 3;
  H.CE.resize(1, 2);
  H.CE << 0, 1;
  H.PE.resize(1, 2);
  H.PE << 1, 0;
  return H;
}

TEST(Handles, Describe) {
  Handles H = small_rig();
  EXPECT_EQ(H.describe(0), "point handle 0");
  EXPECT_EQ(H.describe(2), "bone 0");
  EXPECT_EQ(H.describe(3), "handle 3");
  EXPECT_EQ(H.describe(-1), "handle -1");
  H.names = {"thumb", "", "forearm"};
  EXPECT_EQ(H.describe(0), "point handle 0 ('thumb')");
  EXPECT_EQ(H.describe(1), "point handle 1");
  EXPECT_EQ(H.describe(2), "bone 0 ('forearm')");
}

TEST(Handles, ValidAcceptsAGoodRig) {
  Handles H = small_rig();
  EXPECT_NO_THROW(validate_handles(H, "rig.json"));
  H.names = {"a", "b", "c"};
  H.depth = Eigen::Vector3d(0, 1, 2);
  EXPECT_NO_THROW(validate_handles(H, "rig.json"));
}

TEST(Handles, ValidateErrors) {
  struct Case {
    std::function<void(Handles&)> damage;
    std::vector<std::string> parts;
  };
  const std::vector<Case> cases = {
      {[](Handles& H) { H = Handles(); }, {"rig.tgf: ", "no handles"}},
      {[](Handles& H) { H.C.conservativeResize(4, 4); }, {"2 or 3 columns, got 4"}},
      {[](Handles& H) { H.C(2, 1) = std::nan(""); }, {"bone 0 (parent joint)", "not finite"}},
      {[](Handles& H) {
         H.C.conservativeResize(5, 3);
         H.C.row(4).setConstant(std::nan(""));
       },
       {"handle vertex 4 has a position that is not finite"}},
      {[](Handles& H) { H.P(1) = 7; }, {"point handle 1", "references handle vertex 7"}},
      {[](Handles& H) { H.P(1) = 0; },
       {"point handle 1 uses the same handle vertex as point handle 0"}},
      {[](Handles& H) { H.BE(0, 1) = -1; }, {"bone 0", "handle vertex -1"}},
      {[](Handles& H) { H.BE(0, 1) = 2; }, {"bone 0 joins handle vertex 2 to itself"}},
      {[](Handles& H) { H.BE.conservativeResize(1, 3); }, {"bones must have 2 columns"}},
      {[](Handles& H) { H.CE(0, 1) = 2; },
       {"cage edge 0", "handle vertex 2 (bone 0 (parent joint))", "is not a point handle"}},
      {[](Handles& H) { H.CE(0, 1) = 0; }, {"cage edge 0 uses handle vertex 0 twice"}},
      {[](Handles& H) { H.CE(0, 1) = 9; }, {"cage edge 0 references handle vertex 9"}},
      {[](Handles& H) {
         H.CF.resize(1, 3);
         H.CF << 0, 1, 3;
       },
       {"cage face 0", "is not a point handle"}},
      {[](Handles& H) {
         H.CF.resize(1, 2);
         H.CF << 0, 1;
       },
       {"cage faces must have 3 columns"}},
      {[](Handles& H) { H.PE(0, 0) = 3; }, {"pseudo-edge 0", "bone 0 (child joint)"}},
      {[](Handles& H) { H.names = {"a"}; }, {"1 names for 3 handles"}},
      {[](Handles& H) { H.depth = Eigen::Vector2d(0, 0); }, {"2 depth values for 3 handles"}},
      {[](Handles& H) { H.depth = Eigen::Vector3d(0, INFINITY, 0); },
       {"point handle 1 has a depth that is not finite"}},
  };
  for (const Case& c : cases) {
    Handles H = small_rig();
    c.damage(H);
    SCOPED_TRACE(c.parts.front());
    try {
      validate_handles(H, "rig.tgf");
      ADD_FAILURE() << "expected InvalidInput";
    } catch (const InvalidInput& e) {
      const std::string what = e.what();
      EXPECT_EQ(what.rfind("rig.tgf: ", 0), 0u) << what;
      for (const std::string& p : c.parts) {
        EXPECT_NE(what.find(p), std::string::npos) << "\"" << what << "\" lacks \"" << p << "\"";
      }
    }
  }
}

TEST(Handles, ForDimDropsZOfPlanarHandles) {
  Handles H = small_rig();
  H.C.col(2).setConstant(0.25);
  const Handles H2 = handles_for_dim(H, 2, 0.25);
  EXPECT_EQ(H2.dim(), 2);
  EXPECT_EQ(H2.C, H.C.leftCols(2));
  EXPECT_EQ(H2.P, H.P);
  EXPECT_EQ(H2.BE, H.BE);
  EXPECT_EQ(H2.CE, H.CE);
  EXPECT_EQ(H2.PE, H.PE);
  // Within the relative tolerance of the handles' extent (diagonal sqrt(5)).
  H.C(3, 2) = 0.25 + 1e-10;
  EXPECT_EQ(handles_for_dim(H, 2, 0.25).dim(), 2);
}

TEST(Handles, ForDimRejectsHandlesOffThePlane) {
  Handles H = small_rig();
  H.names = {"thumb", "index", "arm"};
  H.C(1, 2) = 1e-3;
  EXPECT_INVALID_INPUT(handles_for_dim(H, 2, 0.0), "point handle 1 ('index')", "z = 0.001",
                       "z = 0");
  H = small_rig();
  H.C(3, 2) = 0.5;
  EXPECT_INVALID_INPUT(handles_for_dim(H, 2, 0.0), "bone 0 (child joint)");
  // The tolerance scales with the extent: tiny rigs are judged relative to their size.
  H = small_rig();
  H.C *= 1e-9;
  H.C(0, 2) = 1e-17;
  EXPECT_INVALID_INPUT(handles_for_dim(H, 2, 0.0), "point handle 0");
  // A single point: extent zero, only an exact match passes.
  Handles one;
  one.C = Eigen::RowVector3d(1, 2, 3);
  one.P = Eigen::VectorXi::Zero(1);
  EXPECT_EQ(handles_for_dim(one, 2, 3.0).C, Eigen::RowVector2d(1, 2));
  EXPECT_INVALID_INPUT(handles_for_dim(one, 2, 3.5), "point handle 0", "off the planar domain");
}

TEST(Handles, ForDimKeepsMatchingDimensionsAndRejectsOthers) {
  const Handles H = small_rig();
  EXPECT_EQ(handles_for_dim(H, 3, 0.0).C, H.C);
  Handles flat = H;
  flat.C = H.C.leftCols(2);
  EXPECT_EQ(handles_for_dim(flat, 2, 5.0).C, flat.C);
  EXPECT_INVALID_INPUT(handles_for_dim(flat, 3, 0.0), "2D", "3D");
  EXPECT_INVALID_INPUT(handles_for_dim(H, 4, 0.0), "must be 2 or 3");
}

}  // namespace
}  // namespace bbw
