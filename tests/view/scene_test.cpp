// The viewer's scenes, exports, poses and motions, run headless under Xvfb (suite
// HeavyView: Release only, as tests/view/view_test.cpp). Checked on the pictures' content
// and on the files the library reads back.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <nlohmann/json.hpp>

#include "bbw/gltf.hpp"
#include "bbw/io.hpp"
#include "io/io_test_util.hpp"
#include "view/view_test_util.hpp"

namespace bbw {
namespace {

using namespace view_test;

// The bar with a point handle at its left end and a chain of two bones along its axis
// (weights: tip, a, b), all on grid vertices.
const char* kBarRig = R"({"dim": 2,
  "points": [{"name": "tip", "position": [-1.8, 0]}],
  "skeletons": [{"joints": [{"name": "j0", "position": [-1.5, 0]},
                            {"name": "j1", "position": [0, 0]},
                            {"name": "j2", "position": [1.5, 0]}],
                 "bones": [{"joints": ["j0", "j1"], "name": "a"},
                           {"joints": ["j1", "j2"], "name": "b"}]}]})";

// Shape pixels on a ring of radius r around (x, y), of 32 samples.
int ring(const Shot& s, double x, double y, double r = 15) {
  int n = 0;
  for (int k = 0; k < 32; ++k) {
    const double t = 2 * M_PI * k / 32;
    n += s.shape(int(x + r * std::cos(t)), int(y + r * std::sin(t)));
  }
  return n;
}

// Rows of shape pixels in column x.
int column_extent(const Shot& s, int x) {
  int n = 0;
  for (int y = 0; y < s.h; ++y) n += s.shape(x, y);
  return n;
}

// Computed, dragged, scaled, rotated, a handle renamed and given a depth: the scene saved,
// then opened from the command line, draws the same picture with the handles in the same
// places; the puppet's scene (a picture, its meshed domain embedded) reloads the same from
// a script, its shape found relative to the scene's folder.
TEST(HeavyView, SceneSavesAndReloadsTheSamePicture) {
  NEED_XVFB();
  test::TempDir dir;
  fs::create_directories(dir.path() / "sub");
  write(dir.file("s.txt"),
        "open example:bar\nscreenshot rest.png\ncompute\ncolour shape\n"
        "drag 2 0 -100\nscale 0 40 0\nrotate 1 30 0\n"
        "rename 1 centre handle\ndepth 1 0.5\n"
        "screenshot a.png\nsave-scene sub/bar.json\nsave-scene sub/embedded.json embed\n");
  const ViewRun r = view("--script s.txt --size 1000x600", dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  const ViewRun o = view("sub/bar.json --size 1000x600 --screenshot b.png", dir.path());
  ASSERT_EQ(o.code, 0) << o.err;
  const Shot rest = load(dir.file("rest.png")), a = load(dir.file("a.png")),
             b = load(dir.file("b.png"));
  // The scale made the left end thicker; the drag moved the right end (the poses are real).
  const int lx = int(std::lround(rest.hx(0))) - 12;
  EXPECT_GT(column_extent(a, lx), column_extent(rest, lx) + 30);
  EXPECT_GT(differing(rest, a), 5000);
  EXPECT_LT(differing(a, b), a.count_shape() / 500) << "the reloaded scene draws otherwise";
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(b.hx(j), a.hx(j), 0.01) << "handle " << j;
    EXPECT_NEAR(b.hy(j), a.hy(j), 0.01) << "handle " << j;
  }
  EXPECT_EQ(b.meta["weights"], true);
  // The shape embedded (its mesh in the scene, no path) reloads the same.
  write(dir.file("e.txt"), "scene sub/embedded.json\nscreenshot c.png\n");
  const ViewRun e = view("--script e.txt --size 1000x600", dir.path());
  ASSERT_EQ(e.code, 0) << e.err;
  EXPECT_LT(differing(a, load(dir.file("c.png"))), a.count_shape() / 500);
  std::ifstream f(dir.file("sub/bar.json"));
  const nlohmann::json scene = nlohmann::json::parse(f);
  EXPECT_EQ(scene["handles"]["names"][1], "centre handle");
  EXPECT_EQ(scene["handles"]["depth"][1], 0.5);

  // The puppet: a PNG shape, meshed by the computation; the scene keeps the mesh.
  ASSERT_EQ(view("--make-puppet puppet", dir.path()).code, 0);
  write(dir.file("p.txt"),
        "open puppet.png puppet.tgf\ncompute\ndrag 0 -60 -80\nscreenshot pa.png\n"
        "save-scene sub/puppet.json\nreset-pose\nscene sub/puppet.json\nscreenshot pb.png\n");
  const ViewRun p = view("--script p.txt --size 900x700", dir.path());
  ASSERT_EQ(p.code, 0) << p.err;
  const Shot pa = load(dir.file("pa.png")), pb = load(dir.file("pb.png"));
  EXPECT_GT(pa.count_shape(), 40000);
  EXPECT_LT(differing(pa, pb), pa.count_shape() / 500);
  std::ifstream g(dir.file("sub/puppet.json"));
  const nlohmann::json ps = nlohmann::json::parse(g);
  EXPECT_EQ(ps["shape"], "../puppet.png");
  EXPECT_TRUE(ps.contains("mesh"));
}

// Handles saved as JSON keep names; when the file numbers them otherwise (a point added
// after a cage goes before it) the viewer takes the file's numbering, so the weights saved
// next open with the file and draw the same.
TEST(HeavyView, HandlesSavedAsJsonOpenWithTheirWeights) {
  NEED_XVFB();
  test::TempDir dir;
  write(dir.file("s.txt"),
        "open example:bar\ntool cage\nclick-at 1.8 0.3 0\nclick-at 1.8 -0.3 0\nkey enter\n"
        "tool point\nclick-at -1.0 0 0\ntool select\ncompute\nrename 5 late\nselect 5\n"
        "colour weight\nscreenshot before.png\nsave-handles h.json\nsave-weights W.dmat\n");
  const ViewRun r = view("--script s.txt --size 1000x600", dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  const Handles H = read_handles_json(dir.file("h.json"));
  ASSERT_EQ(H.num_weights(), 6);
  EXPECT_EQ(H.names[3], "late");  // the explicit points first, then the cage's two vertices
  EXPECT_EQ(H.CE.rows(), 1);
  write(dir.file("t.txt"),
        "open example:bar h.json W.dmat\nselect 3\ncolour weight\n"
        "screenshot after.png\n");
  const ViewRun o = view("--script t.txt --size 1000x600", dir.path());
  ASSERT_EQ(o.code, 0) << o.err;
  const Shot a = load(dir.file("before.png")), b = load(dir.file("after.png"));
  EXPECT_GT(a.count_shape(), 20000);
  EXPECT_LT(differing(a, b), a.count_shape() / 500);
}

// A scene that does not fit its shape is refused, naming the scene and the key.
TEST(HeavyView, BadSceneIsRefusedInItsWords) {
  NEED_XVFB();
  test::TempDir dir;
  write(dir.file("bad.json"),
        R"({"format": "bbw-view-scene", "shape": "example:bar", "dim": 2,
            "handles": {"C": [[0, 0]], "P": [0], "BE": [], "CE": [], "CF": [], "PE": [],
                        "names": [], "depth": []},
            "weights": [[1], [1]]})");
  const ViewRun r = view("bad.json --screenshot x.png", dir.path());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("bad.json: weights: 2 rows for 451 vertices"), std::string::npos) << r.err;
}

// The posed mesh exported as OBJ reads back (read_triangle_mesh) with the handle's vertex
// where the drag took it; the glTF rig reads back (read_gltf_skin) with the rest mesh and
// the weights.
TEST(HeavyView, ExportsThePosedMeshAndTheRig) {
  NEED_XVFB();
  test::TempDir dir;
  write(dir.file("s.txt"),
        "open example:bar\ncompute\nsave-weights W.dmat\nexport-obj rest.obj\n"
        "export-gltf rig.glb\nscreenshot a.png\ndrag 2 0 -100\nexport-obj posed.obj\n");
  const ViewRun r = view("--script s.txt --size 1000x600", dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  const Shot a = load(dir.file("a.png"));
  const double ppu = (a.hx(2) - a.hx(0)) / 3.0;  // pixels per unit: the handles are 3 apart
  const TriMesh rest = read_triangle_mesh(dir.file("rest.obj")),
                posed = read_triangle_mesh(dir.file("posed.obj"));
  ASSERT_EQ(rest.V.rows(), 451);
  ASSERT_EQ(posed.V.rows(), rest.V.rows());
  EXPECT_EQ(posed.F, rest.F);
  int moved = 0, still = 0;
  for (Eigen::Index v = 0; v < rest.V.rows(); ++v) {
    const Eigen::RowVector3d d = posed.V.row(v) - rest.V.row(v);
    if ((rest.V.row(v) - Eigen::RowVector3d(1.5, 0, 0)).norm() < 1e-9) {
      EXPECT_NEAR(d.x(), 0.0, 1e-5);
      EXPECT_NEAR(d.y(), 100.0 / ppu, 0.02);  // screen up is +y
      ++moved;
    }
    if ((rest.V.row(v) - Eigen::RowVector3d(-1.5, 0, 0)).norm() < 1e-9) {
      EXPECT_LT(d.norm(), 1e-5);
      ++still;
    }
  }
  EXPECT_EQ(moved, 1);
  EXPECT_EQ(still, 1);
  const GltfSkin skin = read_gltf_skin(dir.file("rig.glb"));
  ASSERT_EQ(skin.V.rows(), rest.V.rows());
  EXPECT_LT((skin.V.cast<double>() - rest.V).cwiseAbs().maxCoeff(), 1e-5);
  const Eigen::MatrixXd W = read_dmat(dir.file("W.dmat"));
  EXPECT_LT((skin.dense_weights(3) - W).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_EQ(skin.joint_names.size(), 4u);  // the root and the three handles
}

// A JSON pose is kept when the user drags: the drag composes onto it (the bone stays turned,
// the dragged point moves on from its posed place).
TEST(HeavyView, DragComposesOntoAJsonPose) {
  NEED_XVFB();
  test::TempDir dir;
  write(dir.file("rig.json"), kBarRig);
  write(dir.file("pose.json"),
        R"({"handles": [{"handle": "tip", "translate": [0, 0.3]},
                        {"handle": "b", "rotate": 30}]})");
  write(dir.file("s.txt"),
        "open example:bar rig.json\nscreenshot rest.png\ncompute\npose pose.json\n"
        "screenshot a.png\ndrag 0 0 -40\nscreenshot b.png\n");
  const ViewRun r = view("--script s.txt --size 1000x600", dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  const Shot rest = load(dir.file("rest.png")), a = load(dir.file("a.png")),
             b = load(dir.file("b.png"));
  const double ppu = (rest.hx(2, 1) - rest.hx(1, 0)) / 3.0;
  // The pose: bone b turned 30 degrees about j1, the tip 0.3 up.
  EXPECT_NEAR(a.hx(2, 1) - a.hx(2, 0), 1.5 * std::cos(M_PI / 6) * ppu, 1.0);
  EXPECT_NEAR(a.hy(2, 0) - a.hy(2, 1), 1.5 * std::sin(M_PI / 6) * ppu, 1.0);
  EXPECT_NEAR(a.hy(0), rest.hy(0) - 0.3 * ppu, 1.0);
  // After the drag: the bone as it was, the tip 40 pixels further up.
  EXPECT_NEAR(b.hx(2, 1), a.hx(2, 1), 0.01);
  EXPECT_NEAR(b.hy(2, 1), a.hy(2, 1), 0.01);
  EXPECT_NEAR(b.hy(0), a.hy(0) - 40, 1.0);
}

// A BVH motion on the skeleton: frame 2 turns bone b by 60 degrees, so its picture differs
// from frame 0's where b is and not at the left end; the glTF export carries the motion, and
// played back from the glTF its frame 2 draws the same.
TEST(HeavyView, MotionFrameMovesTheBones) {
  NEED_XVFB();
  test::TempDir dir;
  write(dir.file("rig.json"), kBarRig);
  write(dir.file("turn.bvh"),
        "HIERARCHY\nROOT a\n{\n  OFFSET -1.5 0 0\n"
        "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
        "  JOINT b\n  {\n    OFFSET 1.5 0 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n"
        "    End Site\n    {\n      OFFSET 1.5 0 0\n    }\n  }\n}\n"
        "MOTION\nFrames: 3\nFrame Time: 0.1\n"
        "0 0 0 0 0 0 0 0 0\n0 0 0 0 0 0 30 0 0\n0 0 0 0 0 0 60 0 0\n");
  write(dir.file("s.txt"),
        "open example:bar rig.json\ncompute\ncolour shape\npose turn.bvh\nscreenshot f0.png\n"
        "frame 2\nscreenshot f2.png\nexport-gltf turn.glb\n"
        "reset-pose\npose turn.glb\nframe 2\nscreenshot g2.png\n");
  const ViewRun r = view("--script s.txt --size 1000x600", dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  const Shot f0 = load(dir.file("f0.png")), f2 = load(dir.file("f2.png"));
  const double ppu = (f0.hx(2, 1) - f0.hx(1, 0)) / 3.0;
  EXPECT_NEAR(f0.hy(2, 1), f0.hy(2, 0), 0.5);  // frame 0: the rest pose
  EXPECT_NEAR(f2.hy(2, 0) - f2.hy(2, 1), 1.5 * std::sin(M_PI / 3) * ppu, 1.0);
  // Where the bone's end went the bar now is; the left end is unchanged.
  EXPECT_LE(ring(f0, f2.hx(2, 1), f2.hy(2, 1)), 4);
  EXPECT_GE(ring(f2, f2.hx(2, 1), f2.hy(2, 1)), 24);
  EXPECT_GT(differing(f0, f2), 10000);
  const int lx = int(std::lround(f0.hx(1, 0))) - 20;
  EXPECT_NEAR(f2.column_centre(lx), f0.column_centre(lx), 1.0);
  const GltfSkin skin = read_gltf_skin(dir.file("turn.glb"));
  ASSERT_EQ(skin.animations.size(), 1u);
  bool b_turns = false;
  for (const GltfSkinChannel& c : skin.animations[0]) {
    ASSERT_EQ(c.times.size(), 3u);
    if (c.joint == 3)  // the root, the tip, a, b
      b_turns = Eigen::AngleAxisf(c.rotations[2]).angle() > 1.04f &&
                Eigen::AngleAxisf(c.rotations[2]).angle() < 1.06f;
  }
  EXPECT_TRUE(b_turns);
  // The exported animation played back (read_gltf_bone_motion) draws frame 2 again.
  const Shot g2 = load(dir.file("g2.png"));
  EXPECT_LT(differing(f2, g2), f2.count_shape() / 500);
}

// 2D depth values layer the shape: the bar's right end dragged over its middle is drawn on
// top of it, or under it once the middle handle's depth is the larger.
TEST(HeavyView, DepthValuesLayerAFold) {
  NEED_XVFB();
  test::TempDir dir;
  write(dir.file("s.txt"),
        "open example:bar\ncompute\ncolour blend\nscreenshot rest.png\n"
        "depth 2 1\ndrag 2 -213 0\nscreenshot over.png\n"
        "depth 2 0\ndepth 1 1\nscreenshot under.png\nexport-obj under.obj\n");
  const ViewRun r = view("--script s.txt --size 1000x600", dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  const Shot rest = load(dir.file("rest.png")), over = load(dir.file("over.png")),
             under = load(dir.file("under.png"));
  // The colours of the middle and of the right end, beside their handles at rest.
  // (A little right of the middle handle and above it, off its dot: inside the overlap.)
  const int mx = int(std::lround(rest.hx(1))) + 8, my = int(std::lround(rest.hy(1))) - 30;
  const int rx = int(std::lround(rest.hx(2))) + 8;
  auto close = [](const unsigned char* p, const unsigned char* q) {
    return std::abs(p[0] - q[0]) + std::abs(p[1] - q[1]) + std::abs(p[2] - q[2]) < 40;
  };
  ASSERT_FALSE(close(rest.at(mx, my), rest.at(rx, my)));
  EXPECT_NEAR(over.hx(2), rest.hx(1), 1.0);  // the right end lies on the middle
  EXPECT_TRUE(close(over.at(mx, my), rest.at(rx, my))) << "the right end on top";
  EXPECT_TRUE(close(under.at(mx, my), rest.at(mx, my))) << "the middle on top";
  // The export keeps the draw order (triangles back to front).
  EXPECT_EQ(read_triangle_mesh(dir.file("under.obj")).F.rows(), 800);
}

}  // namespace
}  // namespace bbw
