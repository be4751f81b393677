// The shared arm (libigl's tutorial rig) through the character path at the defaults, alone
// and with the parts of issue 25: floating spheres no bone touches (one far, inheriting;
// one near, bridged) and a flipped sphere overlapping the elbow. Release only (Heavy): real data,
// three solves of a few seconds.
#include <gtest/gtest.h>

#include <filesystem>

#include "bbw/character.hpp"
#include "bbw/io.hpp"
#include "character/character_fixtures.hpp"

namespace fs = std::filesystem;

namespace {

using bbw::CharacterWeights;
using bbw::SurfacePart;

struct Arm {
  SurfacePart part;
  bbw::Handles H;
};

bool load_arm(Arm& arm) {
  const std::string data = BBW_SHARED_DATA;
  if (!fs::exists(data + "/rigs/arm.obj")) return false;
  const bbw::TriMesh m = bbw::read_triangle_mesh(data + "/rigs/arm.obj");
  arm.part = {"arm", m.V, m.F};
  arm.H = bbw::read_handles(data + "/rigs/arm.tgf");
  return true;
}

void expect_valid(const CharacterWeights& cw) {
  ASSERT_TRUE(cw.result.ok()) << cw.result.brief_report();
  for (const Eigen::MatrixXd& W : cw.W) {
    EXPECT_GE(W.minCoeff(), 0.0);
    EXPECT_LE(W.maxCoeff(), 1.0);
    EXPECT_LT((W.rowwise().sum().array() - 1.0).abs().maxCoeff(), 1e-9);
  }
}

bool has(const CharacterWeights& cw, const std::string& kind) {
  for (const auto& a : cw.adaptations)
    if (a.kind == kind) return true;
  return false;
}

TEST(HeavyCharacterArm, AloneWithAFloatingSphereAndWithAFlippedOverlappingSphere) {
  Arm arm;
  if (!load_arm(arm)) GTEST_SKIP() << "no shared data at " << BBW_SHARED_DATA;
  const CharacterWeights alone = bbw::character_weights({arm.part}, arm.H);
  expect_valid(alone);
  EXPECT_TRUE(alone.adaptations.empty());
  // Embedding is a small part of the whole (issue 25: at most 5%; measured ~3%).
  EXPECT_LT(alone.timings.embed, 0.2 * alone.timings.total);

  // A sphere beyond the hand's tip (x = 0.91), 0.14 away, more than the bridge distance
  // (2% of the arm's 2.0 diagonal): it inherits, moving with the hand (bone 3). A button
  // 0.01 above the forearm (its skin tops at y = 0.162 at x = 0.334) is bridged to it and
  // moves with the forearm (bone 2). Both are reported.
  const SurfacePart ball = bbw::testchar::sphere("ball", {1.1, -0.2, 0.09}, 0.05);
  const SurfacePart button = bbw::testchar::sphere("button", {0.334, 0.202, 0.019}, 0.03);
  bbw::CharacterOptions bridging;
  bridging.bridge_distance = bbw::CharacterOptions::kBridgeDefault;
  const CharacterWeights floating =
      bbw::character_weights({arm.part, ball, button}, arm.H, bridging);
  expect_valid(floating);
  EXPECT_TRUE(has(floating, "inherited_part"));
  EXPECT_TRUE(has(floating, "bridged_part"));
  for (const bbw::Adaptation& a : floating.adaptations) {
    if (a.kind == "inherited_part") {
      EXPECT_NE(a.message.find("'ball'"), std::string::npos);
    }
    if (a.kind == "bridged_part") {
      EXPECT_NE(a.message.find("'button'"), std::string::npos);
    }
  }
  EXPECT_GT(floating.W[1].col(3).minCoeff(), 0.9);
  EXPECT_GT(floating.W[2].col(2).minCoeff(), 0.9);

  // A flipped sphere overlapping the elbow (joint 2) and sticking out of the arm: it must
  // not cancel the arm's inside, and it moves with the bones meeting at the elbow.
  const SurfacePart cap =
      bbw::testchar::flipped(bbw::testchar::sphere("cap", {0.08, 0.3, -0.04}, 0.12));
  const CharacterWeights overlap = bbw::character_weights({arm.part, cap}, arm.H);
  expect_valid(overlap);
  EXPECT_TRUE(has(overlap, "flipped_part"));
  EXPECT_TRUE(has(overlap, "overlapping_parts"));
  EXPECT_GT((overlap.W[1].col(1) + overlap.W[1].col(2)).minCoeff(), 0.9);
  // Far from the cap the arm's weights are those of the arm alone, up to the domains'
  // difference.
  double diff = 0.0;
  long n = 0;
  for (Eigen::Index i = 0; i < arm.part.V.rows(); ++i)
    if ((arm.part.V.row(i) - Eigen::RowVector3d(0.08, 0.3, -0.04)).norm() > 0.4) {
      diff += (overlap.W[0].row(i) - alone.W[0].row(i)).cwiseAbs().maxCoeff();
      ++n;
    }
  ASSERT_GT(n, 1000);
  EXPECT_LT(diff / static_cast<double>(n), 0.02);
}

}  // namespace
