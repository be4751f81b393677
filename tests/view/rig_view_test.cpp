// The viewer opens a rigged glTF (write_character_gltf's character): its surface in the bind
// pose, its joints as bone handles and its stored influences as the weights, so a bone's
// rotation moves the silhouette there without computing.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "bbw/examples.hpp"
#include "bbw/gltf_rig.hpp"
#include "io/io_test_util.hpp"
#include "view/view_test_util.hpp"

namespace bbw {
namespace {

using namespace view_test;

int handle_named(const Handles& H, const std::string& name) {
  for (std::size_t k = 0; k < H.names.size(); ++k)
    if (H.names[k] == name) return static_cast<int>(k);
  return -1;
}

// Opens the character, computes the weights when asked, rotates the left upper arm up.
void open_rotate_and_check(bool compute, double spacing) {
  test::TempDir dir;
  write_character_gltf(dir.file("rigged.glb"), make_character(spacing));
  const GltfRig rig = read_gltf_rig(dir.file("rigged.glb"));
  const int arm = handle_named(rig.handles, "LeftArm -> LeftForeArm");
  const int hips = handle_named(rig.handles, "Spine -> Spine1");
  ASSERT_GE(arm, 0);
  ASSERT_GE(hips, 0);
  write(dir.file("s.txt"), std::string("open rigged.glb\n") + (compute ? "compute\n" : "") +
                               "screenshot rest.png\nrotate " + std::to_string(arm) +
                               " 0 -150\nscreenshot posed.png\n");
  const ViewRun r = view("--script s.txt --size 1000x700", dir.file(""));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find("error"), std::string::npos) << r.err;
  const Shot a = load(dir.file("rest.png")), b = load(dir.file("posed.png"));
  if (!compute) keep(dir.file("posed.png"), "rigged-gltf-posed.png");
  EXPECT_GT(a.count_shape(), 20000);
  ASSERT_EQ(a.meta["handles"].size(), rig.handles.names.size());
  // The rotation changed the picture, on the left arm's side of the body only.
  const long changed = differing(a, b);
  EXPECT_GT(changed, 1000);
  const double arm_x = a.hx(arm, 0), mid_x = a.hx(hips, 0);
  long arm_side = 0, other_side = 0;
  for (int y = 0; y < a.h; ++y)
    for (int x = a.vx(); x < a.w; ++x) {
      const unsigned char *p = a.at(x, y), *q = b.at(x, y);
      if (std::abs(p[0] - q[0]) + std::abs(p[1] - q[1]) + std::abs(p[2] - q[2]) <= 60) continue;
      ((x - mid_x) * (arm_x - mid_x) > 0 ? arm_side : other_side)++;
    }
  EXPECT_GT(arm_side, 20 * other_side) << arm_side << " vs " << other_side;
  // The surface went with the bone: where the left forearm was drawn nothing is left, the
  // right forearm is where it was.
  auto filled = [](const Shot& s, double x, double y) {
    int n = 0;
    for (int dy = -5; dy <= 5; ++dy)
      for (int dx = -3; dx <= 3; ++dx)
        n += s.shape(static_cast<int>(std::lround(x)) + dx, static_cast<int>(std::lround(y)) + dy);
    return n;
  };
  for (const char* side : {"Left", "Right"}) {
    const int fore = handle_named(rig.handles, std::string(side) + "ForeArm -> " + side + "Hand");
    ASSERT_GE(fore, 0) << side;
    const double x = (a.hx(fore, 0) + a.hx(fore, 1)) / 2, y = (a.hy(fore, 0) + a.hy(fore, 1)) / 2;
    EXPECT_GT(filled(a, x, y), 40) << side;
    if (side[0] == 'L')
      EXPECT_EQ(filled(b, x, y), 0) << side;
    else
      EXPECT_EQ(filled(b, x, y), filled(a, x, y)) << side;
  }
}

TEST(HeavyView, RiggedGltfOpensWithItsWeightsAndBonesPoseIt) {
  NEED_XVFB();
  open_rotate_and_check(false, 0.03);
}

// Compute binds it as `bbw rig` does (its joint groups, character_weights); the bone then
// moves the recomputed weights' surface.
TEST(HeavyView, RiggedGltfComputeRebindsIt) {
  NEED_XVFB();
  open_rotate_and_check(true, 0.02);
}

}  // namespace
}  // namespace bbw
