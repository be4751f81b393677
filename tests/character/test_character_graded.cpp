// Graded domains on the character path: a made-up model whose fingers and a blade are
// thinner than a uniform default domain's elements binds at the default with every bone
// embedded (a chain of domain vertices at weight 1), the tips moving with their bones, and
// the size field puts several elements across the thin parts.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "bbw/character.hpp"
#include "bbw/gltf_rig.hpp"
#include "bbw/render.hpp"
#include "character/character_fixtures.hpp"

namespace {

using bbw::CharacterOptions;
using bbw::CharacterWeights;
using bbw::Handles;
using bbw::SurfacePart;
using bbw::testchar::ellipsoid;

// A hand: a flat palm (0.16 thick), four fingers 0.024 thick and 0.8 long (kit-bashed:
// each its own part overlapping the palm), and a blade 0.012 thick on the palm's back.
// Bones: the palm, two per finger, one along the blade.
struct Hand {
  std::vector<SurfacePart> parts;
  Handles H;
  std::vector<Eigen::Vector3d> tips;  // finger tips (pole vertices), one per finger
};

Hand make_hand() {
  Hand h;
  h.parts.push_back(ellipsoid("palm", {0, 0, 0}, {0.5, 0.3, 0.08}, 16, 32));
  std::vector<Eigen::Vector3d> C = {{-0.45, 0, 0}, {0.3, 0, 0}};
  std::vector<std::array<int, 2>> BE = {{0, 1}};
  h.H.names = {"palm"};
  for (int f = 0; f < 4; ++f) {
    const double y = -0.18 + 0.12 * f;
    h.parts.push_back(
        ellipsoid("finger" + std::to_string(f), {0.85, y, 0}, {0.4, 0.012, 0.012}, 24, 12));
    h.tips.emplace_back(1.25, y, 0);
    const int a = static_cast<int>(C.size());
    C.insert(C.end(), {{0.4, y, 0}, {0.8, y, 0}, {1.2, y, 0}});
    BE.push_back({a, a + 1});
    BE.push_back({a + 1, a + 2});
    h.H.names.push_back("finger" + std::to_string(f) + "a");
    h.H.names.push_back("finger" + std::to_string(f) + "b");
  }
  // The blade: standing on the palm's back (z), 0.012 thick in y.
  h.parts.push_back(ellipsoid("blade", {0, 0, 0.25}, {0.3, 0.006, 0.22}, 24, 16));
  const int a = static_cast<int>(C.size());
  C.insert(C.end(), {{-0.2, 0, 0.1}, {0.2, 0, 0.4}});
  BE.push_back({a, a + 1});
  h.H.names.push_back("blade");
  h.H.C.resize(static_cast<Eigen::Index>(C.size()), 3);
  for (size_t i = 0; i < C.size(); ++i) h.H.C.row(static_cast<Eigen::Index>(i)) = C[i].transpose();
  h.H.BE.resize(static_cast<Eigen::Index>(BE.size()), 2);
  for (size_t i = 0; i < BE.size(); ++i)
    h.H.BE.row(static_cast<Eigen::Index>(i)) << BE[i][0], BE[i][1];
  return h;
}

TEST(CharacterGraded, PartsThinnerThanUniformElementsBindWithEveryBoneEmbedded) {
  const Hand hand = make_hand();
  CharacterOptions co;  // the default size
  CharacterWeights cw;
  ASSERT_NO_THROW(cw = bbw::character_weights(hand.parts, hand.H, co));
  ASSERT_TRUE(cw.result.ok()) << cw.result.brief_report();
  const bbw::Domain& D = cw.domain.domain;
  // The previous default, a uniform domain of 2,500 tets per weight function (at least
  // 10,000), had elements about this long: the fingers and the blade are thinner.
  double volume = 0.0;
  for (Eigen::Index t = 0; t < D.T.rows(); ++t) {
    const Eigen::Vector3d a = D.V.row(D.T(t, 0)), b = D.V.row(D.T(t, 1)), c = D.V.row(D.T(t, 2)),
                          d = D.V.row(D.T(t, 3));
    volume += std::abs((b - a).dot((c - a).cross(d - a))) / 6.0;
  }
  const double uniform_edge = std::cbrt(6.0 * std::sqrt(2.0) * 1.5 * volume /
                                        std::max(10000.0, 2500.0 * hand.H.num_weights()));
  EXPECT_GT(uniform_edge, 0.024) << "the test needs fingers thinner than uniform elements";
  // No bone lost any part of itself to the domain.
  for (const bbw::Adaptation& a : cw.adaptations)
    EXPECT_EQ(a.message.find("outside the meshed domain"), std::string::npos) << a.message;
  // Every bone is a chain of domain vertices at weight 1 along its whole length.
  for (Eigen::Index b = 0; b < hand.H.BE.rows(); ++b) {
    const Eigen::Vector3d p = hand.H.C.row(hand.H.BE(b, 0)), q = hand.H.C.row(hand.H.BE(b, 1));
    std::vector<double> ts;
    for (Eigen::Index i = 0; i < cw.bc.b.size(); ++i) {
      if (cw.bc.bc(i, b) < 1.0 - 1e-9) continue;
      const Eigen::Vector3d x = D.V.row(cw.bc.b(i));
      ts.push_back((x - p).dot(q - p) / (q - p).squaredNorm());
    }
    ASSERT_GE(ts.size(), 3u) << hand.H.names[static_cast<size_t>(b)];
    std::sort(ts.begin(), ts.end());
    double gap = ts.front();
    for (size_t i = 1; i < ts.size(); ++i) gap = std::max(gap, ts[i] - ts[i - 1]);
    gap = std::max(gap, 1.0 - ts.back());
    EXPECT_LT(gap * (q - p).norm(), 0.1) << hand.H.names[static_cast<size_t>(b)];
  }
  // The tips move with the finger's outer bone.
  for (int f = 0; f < 4; ++f) {
    const Eigen::MatrixXd& W = cw.W[static_cast<size_t>(1 + f)];
    const SurfacePart& part = hand.parts[static_cast<size_t>(1 + f)];
    Eigen::Index tip = 0;
    (part.V.rowwise() - hand.tips[static_cast<size_t>(f)].transpose())
        .rowwise()
        .squaredNorm()
        .minCoeff(&tip);
    EXPECT_GT(W(tip, 2 + 2 * f), 0.8) << part.name;
  }
  // Several elements across the fingers: the domain's edges there are under half the
  // finger's thickness.
  double sum = 0.0;
  long count = 0;
  for (Eigen::Index t = 0; t < D.T.rows(); ++t) {
    const Eigen::Vector3d c =
        (D.V.row(D.T(t, 0)) + D.V.row(D.T(t, 1)) + D.V.row(D.T(t, 2)) + D.V.row(D.T(t, 3))) / 4.0;
    if (!(c(0) > 0.7 && c(0) < 1.1 && std::abs(c(2)) < 0.012)) continue;
    for (int i = 0; i < 4; ++i)
      for (int j = i + 1; j < 4; ++j) {
        sum += (D.V.row(D.T(t, i)) - D.V.row(D.T(t, j))).norm();
        ++count;
      }
  }
  ASSERT_GT(count, 0);
  EXPECT_LT(sum / static_cast<double>(count), 0.012);
}

}  // namespace

// The picture of a finger's weights in docs/characters.md: the left pinky's base joint
// weight on the left hand of the procedural character, from two rigged glTFs (`bbw demo
// --example character` before and after the graded domains). Run only for the figure:
//   BBW_FINGER_BEFORE=old/character_rigged.glb BBW_FINGER_AFTER=new/character_rigged.glb
//   BBW_FINGER_FIGURE=docs/finger-weights.png bbw_tests --gtest_filter=CharacterGraded.Finger*
TEST(CharacterGraded, FingerWeightsFigure) {
  const char* before = std::getenv("BBW_FINGER_BEFORE");
  const char* after = std::getenv("BBW_FINGER_AFTER");
  const char* figure = std::getenv("BBW_FINGER_FIGURE");
  if (!before || !after || !figure) GTEST_SKIP() << "only for the figure (see the comment)";
  std::vector<bbw::Image> tiles;
  std::vector<std::string> labels;
  for (const char* path : {before, after}) {
    const bbw::GltfRig rig = bbw::read_gltf_rig(path);
    int joint = -1;
    for (size_t j = 0; j < rig.joints.size(); ++j)
      if (rig.joints[j].name == "LeftHandPinky1") joint = static_cast<int>(j);
    ASSERT_GE(joint, 0);
    const bbw::GltfPart* body = nullptr;
    for (const bbw::GltfPart& p : rig.parts)
      if (p.name.find("'Body'") != std::string::npos && (!body || p.V.rows() > body->V.rows()))
        body = &p;
    ASSERT_NE(body, nullptr);
    Eigen::VectorXd w = Eigen::VectorXd::Zero(body->V.rows());
    for (Eigen::Index v = 0; v < body->V.rows(); ++v)
      for (Eigen::Index k = 0; k < body->J.cols(); ++k)
        if (body->J(v, k) == joint) w(v) += body->W(v, k);
    // The left hand: faces with every corner past the wrist.
    std::vector<Eigen::RowVector3i> faces;
    for (Eigen::Index f = 0; f < body->F.rows(); ++f) {
      bool hand = true;
      for (int k = 0; k < 3; ++k) hand &= body->V(body->F(f, k), 0) > 0.74;
      if (hand) faces.push_back(body->F.row(f));
    }
    ASSERT_FALSE(faces.empty());
    // Only the hand's vertices, so the tile frames the hand.
    std::vector<int> map(static_cast<size_t>(body->V.rows()), -1);
    std::vector<int> used;
    Eigen::MatrixXi F(static_cast<Eigen::Index>(faces.size()), 3);
    for (size_t f = 0; f < faces.size(); ++f)
      for (int k = 0; k < 3; ++k) {
        int& m = map[static_cast<size_t>(faces[f](k))];
        if (m < 0) {
          m = static_cast<int>(used.size());
          used.push_back(faces[f](k));
        }
        F(static_cast<Eigen::Index>(f), k) = m;
      }
    Eigen::MatrixXd V(static_cast<Eigen::Index>(used.size()), 3);
    Eigen::VectorXd s(static_cast<Eigen::Index>(used.size()));
    for (size_t i = 0; i < used.size(); ++i) {
      V.row(static_cast<Eigen::Index>(i)) = body->V.row(used[i]);
      s(static_cast<Eigen::Index>(i)) = w(used[i]);
    }
    tiles.push_back(bbw::render_scalar(V, F, s, 420));
    labels.push_back(path == before ? "before" : "after");
  }
  bbw::write_png(figure, bbw::contact_sheet(tiles, labels, 2, true));
  EXPECT_TRUE(std::filesystem::exists(figure));
}
