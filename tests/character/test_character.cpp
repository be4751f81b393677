// The character path: assembled parts to weights at every vertex, each robustness class
// adapted (and reported, or refused with strict), with an assertion on the weights.
#include <gtest/gtest.h>

#include <algorithm>

#include "bbw/character.hpp"
#include "bbw/error.hpp"
#include "character/character_fixtures.hpp"

namespace {

using bbw::Adaptation;
using bbw::CharacterOptions;
using bbw::CharacterWeights;
using bbw::SurfacePart;
using namespace bbw::testchar;

CharacterOptions small_options() {
  CharacterOptions o;
  o.meshing.target_elements = 4000;
  return o;
}

// Every row in [0, 1] summing to 1, one row per vertex of each part.
void expect_valid(const CharacterWeights& cw, const std::vector<SurfacePart>& parts, int G) {
  ASSERT_EQ(cw.W.size(), parts.size());
  ASSERT_TRUE(cw.result.ok()) << cw.result.brief_report();
  for (size_t p = 0; p < parts.size(); ++p) {
    const Eigen::MatrixXd& W = cw.W[p];
    ASSERT_EQ(W.rows(), parts[p].V.rows()) << parts[p].name;
    ASSERT_EQ(W.cols(), G);
    EXPECT_GE(W.minCoeff(), 0.0) << parts[p].name;
    EXPECT_LE(W.maxCoeff(), 1.0) << parts[p].name;
    EXPECT_LT((W.rowwise().sum().array() - 1.0).abs().maxCoeff(), 1e-9) << parts[p].name;
  }
}

int count_kind(const CharacterWeights& cw, const std::string& kind) {
  return static_cast<int>(std::count_if(cw.adaptations.begin(), cw.adaptations.end(),
                                        [&](const Adaptation& a) { return a.kind == kind; }));
}

std::string all_messages(const CharacterWeights& cw) {
  std::string s;
  for (const Adaptation& a : cw.adaptations) s += a.kind + ": " + a.message + "\n";
  return s;
}

// Mean weight of column j over the vertices of W.
double mean_col(const Eigen::MatrixXd& W, int j) {
  return W.col(j).mean();
}

TEST(CharacterWeights, CleanBodyNeedsNoAdaptationAndFillsEveryField) {
  const std::vector<SurfacePart> parts = {body()};
  ASSERT_GT(signed_volume(parts[0]), 0.0);
  const CharacterWeights cw = bbw::character_weights(parts, two_bones(), small_options());
  expect_valid(cw, parts, 2);
  EXPECT_TRUE(cw.adaptations.empty()) << all_messages(cw);
  EXPECT_GT(cw.domain.domain.T.rows(), 1000);
  EXPECT_GT(cw.bc.b.size(), 0);
  EXPECT_GT(cw.timings.total, 0.0);
  EXPECT_GE(cw.timings.total, cw.timings.solve + cw.timings.embed);
  // The tip at +x moves with the head, the tip at -x with the torso.
  EXPECT_GT(cw.W[0](0, 1), 0.95);
  EXPECT_GT(cw.W[0](parts[0].V.rows() - 1, 0), 0.95);
}

TEST(CharacterWeights, GroupsSumTheirFunctionsBoundaryConditions) {
  const std::vector<SurfacePart> parts = {body()};
  bbw::Handles H = two_bones();
  // A third bone along the head, grouped with the head bone.
  H.C.conservativeResize(4, 3);
  H.C.row(3) << 0.3, 0.15, 0;
  H.BE.conservativeResize(3, 2);
  H.BE.row(2) << 1, 3;
  H.names.push_back("jaw");
  CharacterOptions o = small_options();
  o.groups.resize(3);
  o.groups << 0, 1, 1;
  const CharacterWeights cw = bbw::character_weights(parts, H, o);
  expect_valid(cw, parts, 2);
  // bc: the jaw's samples are at 1 for group 1 (a vertex shared with the torso at the
  // joint is split 1/3 : 2/3).
  EXPECT_EQ(cw.bc.bc.cols(), 2);
  EXPECT_LT((cw.bc.bc.rowwise().sum().array() - 1.0).abs().maxCoeff(), 1e-12);
  EXPECT_GT(cw.W[0](0, 1), 0.95);
  o.groups << 0, 1, 3;
  EXPECT_THROW(bbw::character_weights(parts, H, o), bbw::InvalidInput);
}

TEST(CharacterWeights, FlippedPartIsTurnedOutward) {
  const std::vector<SurfacePart> parts = {flipped(body())};
  const CharacterWeights cw = bbw::character_weights(parts, two_bones(), small_options());
  expect_valid(cw, parts, 2);
  EXPECT_EQ(count_kind(cw, "flipped_part"), 1) << all_messages(cw);
  EXPECT_GT(cw.W[0](0, 1), 0.95);
}

TEST(CharacterWeights, InconsistentlyOrientedFacesAreTurned) {
  SurfacePart b = body();
  for (int f = 0; f < b.F.rows(); f += 7)
    b.F.row(f) = Eigen::RowVector3i(b.F(f, 0), b.F(f, 2), b.F(f, 1));
  const std::vector<SurfacePart> parts = {b};
  const CharacterWeights cw = bbw::character_weights(parts, two_bones(), small_options());
  expect_valid(cw, parts, 2);
  EXPECT_EQ(count_kind(cw, "inconsistent_orientation"), 1) << all_messages(cw);
  EXPECT_GT(cw.W[0](0, 1), 0.95);
}

TEST(CharacterWeights, FlippedOverlappingSphereDoesNotCancelTheBody) {
  // A sphere with inward faces around the head bone, sticking out of the body: with a sum
  // of winding numbers the overlap would be outside and the head bone would leave it.
  const std::vector<SurfacePart> parts = {body(), flipped(sphere("helmet", {0.8, 0.2, 0}, 0.3))};
  const CharacterWeights cw = bbw::character_weights(parts, two_bones(), small_options());
  expect_valid(cw, parts, 2);
  EXPECT_EQ(count_kind(cw, "flipped_part"), 1) << all_messages(cw);
  EXPECT_EQ(count_kind(cw, "overlapping_parts"), 1) << all_messages(cw);
  EXPECT_EQ(count_kind(cw, "inherited_part"), 0) << all_messages(cw);
  // The helmet moves with the head.
  EXPECT_GT(mean_col(cw.W[1], 1), 0.9);
}

TEST(CharacterWeights, FloatingEyeMovesWithTheHeadBone) {
  // An eye near the head, apart from the body (gap about 0.13): no bone touches it.
  const std::vector<SurfacePart> parts = {body(), sphere("eye", {1.0, 0.45, 0.0}, 0.1)};
  const CharacterWeights cw = bbw::character_weights(parts, two_bones(), small_options());
  expect_valid(cw, parts, 2);
  ASSERT_EQ(count_kind(cw, "inherited_part"), 1) << all_messages(cw);
  EXPECT_NE(all_messages(cw).find("'eye'"), std::string::npos) << all_messages(cw);
  EXPECT_GT(cw.W[1].col(1).minCoeff(), 0.9);
  // Another at the torso's end moves with the torso.
  const std::vector<SurfacePart> parts2 = {body(), sphere("eye", {-1.0, 0.45, 0.0}, 0.1)};
  const CharacterWeights cw2 = bbw::character_weights(parts2, two_bones(), small_options());
  expect_valid(cw2, parts2, 2);
  EXPECT_GT(cw2.W[1].col(0).minCoeff(), 0.9);
}

TEST(CharacterWeights, NearFloatingPartIsBridgedAFarOneInherits) {
  // The body's surface at x = 1 is at y = 0.35 * sqrt(1 - (1/1.3)^2) = 0.224: "near" floats
  // about 0.02 above it (0.7% of the body's size, under the default 2%), "far" 0.28 away.
  const std::vector<SurfacePart> parts = {body(), sphere("near", {1.0, 0.344, 0.0}, 0.1),
                                          sphere("far", {-1.0, 0.6, 0.0}, 0.1)};
  // Bridging at 2% of the size is the library's default, the one every front end uses.
  const CharacterOptions bridging = small_options();
  EXPECT_EQ(bridging.bridge_distance, CharacterOptions::kBridgeDefault);
  const CharacterWeights cw = bbw::character_weights(parts, two_bones(), bridging);
  expect_valid(cw, parts, 2);
  ASSERT_EQ(count_kind(cw, "bridged_part"), 1) << all_messages(cw);
  ASSERT_EQ(count_kind(cw, "inherited_part"), 1) << all_messages(cw);
  for (const Adaptation& a : cw.adaptations) {
    if (a.kind == "bridged_part") {
      EXPECT_NE(a.message.find("'near'"), std::string::npos) << a.message;
      EXPECT_NE(a.message.find("gap of 0.0"), std::string::npos) << a.message;
    }
    if (a.kind == "inherited_part") {
      EXPECT_NE(a.message.find("'far'"), std::string::npos) << a.message;
    }
  }
  // The near sphere is part of the domain: tets around its centre, and it moves with the
  // head bone; the far one with the torso.
  const Eigen::MatrixXd& DV = cw.domain.domain.V;
  long around = 0;
  for (Eigen::Index v = 0; v < DV.rows(); ++v)
    around += (DV.row(v) - Eigen::RowVector3d(1.0, 0.344, 0.0)).norm() < 0.1;
  EXPECT_GT(around, 3);
  EXPECT_GT(cw.W[1].col(1).minCoeff(), 0.9);
  EXPECT_GT(cw.W[2].col(0).minCoeff(), 0.9);
  // Without bridging (0): both inherit; strict refuses the bridge.
  CharacterOptions no_bridge = small_options();
  no_bridge.bridge_distance = 0.0;
  const CharacterWeights cw0 = bbw::character_weights(parts, two_bones(), no_bridge);
  EXPECT_EQ(count_kind(cw0, "bridged_part"), 0);
  EXPECT_EQ(count_kind(cw0, "inherited_part"), 2);
  CharacterOptions strict = bridging;
  strict.strict = true;
  try {
    (void)bbw::character_weights({body(), parts[1]}, two_bones(), strict);
    ADD_FAILURE() << "strict accepted a bridged part";
  } catch (const bbw::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("bridged_part"), std::string::npos) << e.what();
  }
}

TEST(CharacterWeights, EndJointOutsideTheSkinIsClipped) {
  // libigl's elephant: the trunk's end joint just outside the skin (here 0.2 beyond the
  // tip at x = 1.3).
  const std::vector<SurfacePart> parts = {body()};
  const CharacterWeights cw = bbw::character_weights(parts, two_bones(1.5), small_options());
  expect_valid(cw, parts, 2);
  ASSERT_EQ(count_kind(cw, "joint_clipped"), 1) << all_messages(cw);
  EXPECT_NE(all_messages(cw).find("bone 1 ('head')"), std::string::npos) << all_messages(cw);
  // The clipped bone as constrained ends inside the skin, short of the tip.
  const bbw::Handles& Hc = cw.domain.handles;
  const double end_x = Hc.C(Hc.BE(1, 1), 0);
  EXPECT_LT(end_x, 1.3);
  EXPECT_GT(end_x, 1.1);
  EXPECT_GT(cw.W[0](0, 1), 0.95);
  CharacterOptions strict = small_options();
  strict.strict = true;
  EXPECT_THROW(bbw::character_weights(parts, two_bones(1.5), strict), bbw::InvalidInput);
}

TEST(CharacterWeights, PointHandleOutsideIsMovedJustInside) {
  // A leaf joint as a point handle 0.1 past the +x tip, and one inside at the -x end.
  const std::vector<SurfacePart> parts = {body()};
  bbw::Handles H;
  H.C.resize(2, 3);
  H.C << 1.4, 0, 0, -1.0, 0, 0;
  H.P.resize(2);
  H.P << 0, 1;
  const CharacterWeights cw = bbw::character_weights(parts, H, small_options());
  expect_valid(cw, parts, 2);
  ASSERT_EQ(count_kind(cw, "joint_clipped"), 1) << all_messages(cw);
  EXPECT_NE(all_messages(cw).find("point handle 0"), std::string::npos) << all_messages(cw);
  const double x = cw.domain.handles.C(0, 0);
  EXPECT_LT(x, 1.3);
  EXPECT_GT(x, 1.1);
  EXPECT_GT(cw.W[0](0, 0), 0.95);
}

TEST(CharacterWeights, BoneLeavingAndReEnteringIsConstrainedInside) {
  // A bent body (two ellipsoids meeting at an angle is not needed): two bodies apart with
  // one bone through both, crossing the gap.
  const std::vector<SurfacePart> parts = {ellipsoid("left", {-0.8, 0, 0}, {0.5, 0.3, 0.3}),
                                          ellipsoid("right", {0.8, 0, 0}, {0.5, 0.3, 0.3})};
  bbw::Handles H;
  H.C.resize(3, 3);
  H.C << -1.0, 0, 0, -0.6, 0, 0, 1.0, 0, 0;
  H.BE.resize(2, 2);
  H.BE << 0, 1, 1, 2;
  const CharacterWeights cw = bbw::character_weights(parts, H, small_options());
  expect_valid(cw, parts, 2);
  EXPECT_EQ(count_kind(cw, "bone_clipped"), 1) << all_messages(cw);
  // The right body holds only bone 1.
  EXPECT_GT(cw.W[1].col(1).minCoeff(), 0.99);
}

TEST(CharacterWeights, BonesWithNothingInsideGetWeightZeroAndAreReported) {
  // A root below the feet, an IK pole target behind the knee: bones with no point inside
  // the character. Not bound (weight 0 everywhere), named in the adaptations; strict
  // refuses, naming the first.
  const std::vector<SurfacePart> parts = {body()};
  bbw::Handles H = two_bones();
  H.C.conservativeResize(5, 3);
  H.C.row(3) << 0, 1, 0;
  H.C.row(4) << 0, 2, 0;
  H.BE.conservativeResize(3, 2);
  H.BE.row(2) << 3, 4;
  H.names.resize(2);
  H.names.push_back("antenna");
  const CharacterWeights cw = bbw::character_weights(parts, H, small_options());
  expect_valid(cw, parts, 3);
  ASSERT_EQ(count_kind(cw, "unbound_handle"), 1) << all_messages(cw);
  EXPECT_NE(all_messages(cw).find("bone 2 ('antenna')"), std::string::npos) << all_messages(cw);
  EXPECT_NE(all_messages(cw).find("weight 0"), std::string::npos) << all_messages(cw);
  EXPECT_EQ(cw.W[0].col(2).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(cw.result.W.col(2).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(cw.bc.bc.cols(), 3);
  // The bound bones' weights are those without the antenna (to the solver's accuracy).
  const CharacterWeights two = bbw::character_weights(parts, two_bones(), small_options());
  EXPECT_LT((cw.W[0].leftCols(2) - two.W[0]).cwiseAbs().maxCoeff(), 1e-6);
  CharacterOptions strict = small_options();
  strict.strict = true;
  try {
    (void)bbw::character_weights(parts, H, strict);
    FAIL() << "strict accepted a bone outside";
  } catch (const bbw::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("bone 2 ('antenna')"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("unbound_handle"), std::string::npos) << e.what();
  }
  // Every handle outside: nothing can be bound, an error naming one.
  bbw::Handles out;
  out.C = H.C.bottomRows(2);
  out.BE.resize(1, 2);
  out.BE << 0, 1;
  EXPECT_THROW(bbw::character_weights(parts, out, small_options()), bbw::InvalidInput);
}

TEST(CharacterWeights, RepeatedAndFarPointHandlesAreNotBound) {
  // A helper bone repeating the torso bone the other way round, a point handle on the head
  // bone, and a point far outside (an IK target): weight 0 each, reported.
  const std::vector<SurfacePart> parts = {body()};
  bbw::Handles H = two_bones();
  const Eigen::Index nc = H.C.rows();
  H.C.conservativeResize(nc + 2, 3);
  H.C.row(nc) = 0.5 * (H.C.row(H.BE(1, 0)) + H.C.row(H.BE(1, 1)));
  H.C.row(nc + 1) << 0.0, 1.5, 0.0;
  H.P.resize(2);
  H.P << static_cast<int>(nc), static_cast<int>(nc + 1);
  H.BE.conservativeResize(3, 2);
  H.BE.row(2) << H.BE(0, 1), H.BE(0, 0);
  H.names = {"on_head", "ik_target", "torso", "head", "helper"};
  // Weight functions: point 0 (on the head bone), point 1 (far), bones 2, 3, 4 (4 repeats 2).
  const CharacterWeights cw = bbw::character_weights(parts, H, small_options());
  expect_valid(cw, parts, 5);
  EXPECT_EQ(count_kind(cw, "repeated_handle"), 2) << all_messages(cw);
  EXPECT_EQ(count_kind(cw, "unbound_handle"), 1) << all_messages(cw);
  for (int j : {0, 1, 4}) EXPECT_EQ(cw.W[0].col(j).maxCoeff(), 0.0) << j;
  const CharacterWeights two = bbw::character_weights(parts, two_bones(), small_options());
  EXPECT_LT((cw.W[0].middleCols(2, 2) - two.W[0]).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(CharacterWeights, DuplicateVerticesAreMergedAndKeepTheirRows) {
  // The body with every face's corners its own vertices (a triangle soup, as OBJ exporters
  // write split normals), and a zero-area face.
  const SurfacePart b = body();
  SurfacePart soup;
  soup.name = "soup";
  soup.V.resize(3 * b.F.rows() + 1, 3);
  soup.F.resize(b.F.rows() + 1, 3);
  for (int f = 0; f < b.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      soup.V.row(3 * f + k) = b.V.row(b.F(f, k));
      soup.F(f, k) = 3 * f + k;
    }
  soup.V.row(3 * b.F.rows()) = b.V.row(0);
  soup.F.row(b.F.rows()) << 0, 3 * static_cast<int>(b.F.rows()), 1;  // repeated position
  const std::vector<SurfacePart> parts = {soup};
  const CharacterWeights cw = bbw::character_weights(parts, two_bones(), small_options());
  expect_valid(cw, parts, 2);
  EXPECT_EQ(count_kind(cw, "duplicate_vertices"), 1) << all_messages(cw);
  EXPECT_EQ(count_kind(cw, "degenerate_faces"), 1) << all_messages(cw);
  // Copies of one position have the same weights, close to the clean body's (both through
  // TetGen, but the welded soup lists its vertices in another order, so the coarse domains
  // differ).
  const CharacterWeights clean = bbw::character_weights({b}, two_bones(), small_options());
  Eigen::MatrixXd first = Eigen::MatrixXd::Constant(b.V.rows(), 2, -1.0);
  for (int f = 0; f < b.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const Eigen::RowVectorXd w = cw.W[0].row(3 * f + k);
      if (first(b.F(f, k), 0) < 0.0) first.row(b.F(f, k)) = w;
      ASSERT_EQ(w, first.row(b.F(f, k)));
      ASSERT_LT((w - clean.W[0].row(b.F(f, k))).cwiseAbs().maxCoeff(), 0.15)
          << cw.domain.report.method << ": " << cw.domain.report.reason;
    }
  CharacterOptions strict = small_options();
  strict.strict = true;
  try {
    (void)bbw::character_weights(parts, two_bones(), strict);
    FAIL() << "no error";
  } catch (const bbw::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("duplicate"), std::string::npos) << e.what();
  }
}

TEST(CharacterWeights, OpenPartIsBoundByWindingNumber) {
  // The body with a hole: two faces at the -x pole removed.
  SurfacePart b = body();
  SurfacePart holed = b;
  holed.F = b.F.bottomRows(b.F.rows() - 2);
  const std::vector<SurfacePart> parts = {holed};
  const CharacterWeights cw = bbw::character_weights(parts, two_bones(), small_options());
  expect_valid(cw, parts, 2);
  EXPECT_EQ(count_kind(cw, "open_part"), 1) << all_messages(cw);
  EXPECT_GT(cw.W[0](0, 1), 0.95);
}

TEST(CharacterWeights, BadInputsAreInvalidInput) {
  SurfacePart b = body();
  b.F(0, 0) = 100000;
  EXPECT_THROW(bbw::character_weights({b}, two_bones(), small_options()), bbw::InvalidInput);
  EXPECT_THROW(bbw::character_weights({}, two_bones(), small_options()), bbw::InvalidInput);
  bbw::Handles H2 = two_bones();
  H2.C = H2.C.leftCols(2).eval();
  EXPECT_THROW(bbw::character_weights({body()}, H2, small_options()), bbw::InvalidInput);
}

}  // namespace
