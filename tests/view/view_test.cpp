// The viewer (bbw-view) run headless under Xvfb with Mesa's software OpenGL: scripts drive
// its real input paths and the screenshots' content is checked (the shape drawn, handles
// where the viewer says they are, the posed silhouette where the handle went), not pixels
// against stored images. Suite HeavyView: Release only (the sanitizer build skips Heavy*:
// Mesa's llvmpipe under ASan takes minutes per frame).
#include <gtest/gtest.h>
#include <stb_image.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "bbw/io.hpp"
#include "bbw/render.hpp"
#include "io/io_test_util.hpp"
#include "view/view_test_util.hpp"

namespace bbw {
namespace {

namespace fs = std::filesystem;
using namespace view_test;

// A scripted run: open, compute (the window drawing meanwhile), drag the right handle up
// 100 pixels: the shape follows there, its far end stays, the handle is drawn where the
// viewer says it is.
TEST(HeavyView, ScriptedDragMovesTheShapeWhereTheHandleWent) {
  NEED_XVFB();
  test::TempDir dir;
  write(dir.file("s.txt"),
        "open example:bar\n"
        "screenshot rest.png\n"
        "compute\n"
        "colour shape\n"
        "drag 2 0 -100\n"
        "screenshot moved.png\n");
  const ViewRun r = view("--script s.txt --size 1000x600", dir.file(""));
  ASSERT_EQ(r.code, 0) << r.err;
  const Shot a = load(dir.file("rest.png")), b = load(dir.file("moved.png"));
  ASSERT_EQ(a.w, 1000);
  ASSERT_EQ(a.h, 600);
  EXPECT_GT(a.count_shape(), 20000);
  const int rx = static_cast<int>(std::lround(a.hx(2))),
            lx = static_cast<int>(std::lround(a.hx(0)));
  // The handles moved as dragged, and are drawn there.
  EXPECT_NEAR(b.hx(2), a.hx(2), 1.0);
  EXPECT_NEAR(b.hy(2), a.hy(2) - 100, 1.0);
  EXPECT_NEAR(b.hy(0), a.hy(0), 0.5);
  for (const Shot* s : {&a, &b})
    for (int j = 0; j < 3; ++j)
      EXPECT_TRUE(is_point_colour(s->at(int(std::lround(s->hx(j))), int(std::lround(s->hy(j))))))
          << "handle " << j;
  // The silhouette: near the right handle 100 pixels up, at the left end unchanged. Columns
  // a few pixels beside the handle (its dot is not the shape).
  const double before_r = a.column_centre(rx + 12), after_r = b.column_centre(rx + 12);
  EXPECT_NEAR(after_r, before_r - 100, 8.0);
  EXPECT_NEAR(b.column_centre(lx - 12), a.column_centre(lx - 12), 2.0);
}

// The selected handle's weight as a colour map with isolines every 0.1.
TEST(HeavyView, WeightColourMapWithIsolines) {
  NEED_XVFB();
  test::TempDir dir;
  write(dir.file("s.txt"),
        "open example:bar\ncompute\nselect 2\ncolour weight\nscreenshot w.png\n");
  const ViewRun r = view("--script s.txt --size 1000x600", dir.file(""));
  ASSERT_EQ(r.code, 0) << r.err;
  const Shot s = load(dir.file("w.png"));
  keep(dir.file("w.png"), "bar-weights.png");
  const int y = static_cast<int>(std::lround(s.hy(0))) - 30;  // a row inside, off the handles
  std::uint8_t c0[3], c1[3];
  colormap(0.0, c0);
  colormap(1.0, c1);
  auto near = [](const unsigned char* p, const std::uint8_t* c) {
    return std::abs(p[0] - c[0]) + std::abs(p[1] - c[1]) + std::abs(p[2] - c[2]) < 40;
  };
  // Weight 0 at the left handle's end, 1 at the right handle.
  EXPECT_TRUE(near(s.at(int(s.hx(0)), y), c0));
  EXPECT_TRUE(near(s.at(int(s.hx(2)) + 3, y), c1));
  // Between the middle and the right handle the weight climbs 0 -> 1: nine isolines, each
  // a run of dark pixels.
  int runs = 0;
  bool dark = false;
  for (int x = int(s.hx(1)) + 3; x < int(s.hx(2)) - 3; ++x) {
    const unsigned char* p = s.at(x, y);
    const bool d = p[0] + p[1] + p[2] < 120 && !near(p, c0);
    runs += d && !dark;
    dark = d;
  }
  EXPECT_GE(runs, 7);
  EXPECT_LE(runs, 11);
}

// The vertex shader's skinning and the library's CPU path draw the same pose (LBS and DQS).
TEST(HeavyView, GpuAndCpuSkinningAgree) {
  NEED_XVFB();
  test::TempDir dir;
  write(dir.file("s.txt"),
        "open example:bar\ncompute\ndrag 2 0 -80\nrotate 0 40 0\n"
        "gpu on\nscreenshot g.png\ngpu off\nscreenshot c.png\n"
        "skinning dqs\ngpu on\nscreenshot gd.png\ngpu off\nscreenshot cd.png\n");
  const ViewRun r = view("--script s.txt --size 900x600", dir.file(""));
  ASSERT_EQ(r.code, 0) << r.err;
  for (auto [g, c] : {std::pair{"g.png", "c.png"}, std::pair{"gd.png", "cd.png"}}) {
    const Shot a = load(dir.file(g)), b = load(dir.file(c));
    long differ = 0, shape = 0;
    for (int y = 0; y < a.h; ++y)
      for (int x = a.vx(); x < a.w; ++x) {
        shape += a.shape(x, y);
        const unsigned char *p = a.at(x, y), *q = b.at(x, y);
        differ += std::abs(p[0] - q[0]) + std::abs(p[1] - q[1]) + std::abs(p[2] - q[2]) > 60;
      }
    EXPECT_GT(shape, 10000) << g;
    EXPECT_LT(differ, shape / 200) << g << " vs " << c;
  }
  // LBS and DQS differ under the rotation (the test would pass for a viewer ignoring it).
  const Shot l = load(dir.file("g.png")), d = load(dir.file("gd.png"));
  long differ = 0;
  for (std::size_t i = 0; i < l.rgb.size(); ++i) differ += std::abs(l.rgb[i] - d.rgb[i]) > 60;
  EXPECT_GT(differ, 200);
}

// The puppet the project makes: a picture with point, bone and cage handles; meshed from
// its alpha, weights computed, the left hand dragged.
TEST(HeavyView, PicturePuppetWithPointBoneAndCageHandles) {
  NEED_XVFB();
  test::TempDir dir;
  const ViewRun p = view("--make-puppet puppet", dir.file(""));
  ASSERT_EQ(p.code, 0) << p.err;
  const Handles H = read_tgf(dir.file("puppet.tgf"));
  ASSERT_EQ(H.P.size(), 5);
  ASSERT_EQ(H.BE.rows(), 7);
  ASSERT_EQ(H.CE.rows(), 3);
  write(dir.file("s.txt"),
        "open puppet.png puppet.tgf\nscreenshot before.png\ncompute\n"
        "drag 0 -60 -80\nscreenshot after.png\n"
        "drag 6 40 0\ndrag 1 30 -60\nwireframe on\nscreenshot posed.png\n"
        "wireframe off\nreset-pose\nselect 5\ncolour weight\nscreenshot weights.png\n");
  const ViewRun r = view("--script s.txt --size 1000x700", dir.file(""));
  ASSERT_EQ(r.code, 0) << r.err;
  const Shot a = load(dir.file("before.png")), b = load(dir.file("after.png"));
  EXPECT_GT(a.count_shape(), 40000);
  keep(dir.file("before.png"), "puppet-before.png");
  keep(dir.file("posed.png"), "puppet-after.png");
  keep(dir.file("weights.png"), "puppet-weights.png");
  // Handles drawn where they are: points (the hands, the cage's corners), bones at their
  // middles, a cage edge at its middle.
  for (int j = 0; j < 5; ++j)
    EXPECT_TRUE(is_point_colour(a.at(int(std::lround(a.hx(j))), int(std::lround(a.hy(j))))))
        << "point " << j;
  for (int j = 5; j < 12; ++j) {
    const int x = int(std::lround(0.5 * (a.hx(j, 0) + a.hx(j, 1))));
    const int y = int(std::lround(0.5 * (a.hy(j, 0) + a.hy(j, 1))));
    EXPECT_TRUE(is_bone_colour(a.at(x, y))) << "bone " << j;
  }
  const int cx = int(std::lround(0.5 * (a.hx(2) + a.hx(3)))),
            cy = int(std::lround(0.5 * (a.hy(2) + a.hy(3))));
  EXPECT_TRUE(is_cage_colour(a.at(cx, cy)));
  // The hand went 60 left, 80 up: the ring around its new place was background and is now
  // the figure's (textured) hand.
  EXPECT_NEAR(b.hx(0), a.hx(0) - 60, 1.0);
  EXPECT_NEAR(b.hy(0), a.hy(0) - 80, 1.0);
  int was = 0, now = 0, total = 0;
  for (int k = 0; k < 32; ++k) {
    const double t = 2 * M_PI * k / 32;
    const int x = int(b.hx(0) + 15 * std::cos(t)), y = int(b.hy(0) + 15 * std::sin(t));
    was += a.shape(x, y);
    now += b.shape(x, y);
    ++total;
  }
  EXPECT_LE(was, total / 4);
  EXPECT_GE(now, total * 3 / 4);
}

// Handles made with the mouse: points, a bone chain, an open cage on a mesh used as it is
// (they snap to its vertices), computed, saved and read back.
TEST(HeavyView, HandlesWithTheMouseComputeAndSave) {
  NEED_XVFB();
  test::TempDir dir;
  write(dir.file("s.txt"),
        "open example:bar\n"
        "select 0\nkey delete\nselect 0\nkey delete\nselect 0\nkey delete\n"
        "tool point\nclick-at -1.5 0 0\n"
        "tool bone\ndrag-world -0.5 0 0 0 0 0\nclick-at 0.8 0 0\n"
        "tool cage\nclick-at 1.8 0.3 0\nclick-at 1.8 -0.3 0\nkey enter\n"
        "tool select\ncompute\nsave-handles made.tgf\nscreenshot made.png\n");
  const ViewRun r = view("--script s.txt --size 1000x600", dir.file(""));
  ASSERT_EQ(r.code, 0) << r.err;
  const Handles H = read_tgf(dir.file("made.tgf"));
  ASSERT_EQ(H.P.size(), 3);   // the point and the cage's two corners
  ASSERT_EQ(H.BE.rows(), 2);  // a chain: the second bone starts where the first ended
  EXPECT_EQ(H.BE(0, 1), H.BE(1, 0));
  ASSERT_EQ(H.CE.rows(), 1);
  EXPECT_NEAR(H.C(H.P(0), 0), -1.5, 1e-12);  // snapped to the grid vertex
  EXPECT_NEAR(H.C(H.BE(1, 1), 0), 0.8, 1e-12);
  const Shot s = load(dir.file("made.png"));
  EXPECT_EQ(s.meta["weights"], true);
  EXPECT_EQ(s.meta["handles"].size(), 5u);
}

// 3D: a click adds a point handle midway between where the view ray enters and leaves.
TEST(HeavyView, PointHandleInsideTheVolume) {
  NEED_XVFB();
  test::TempDir dir;
  write(dir.file("s.txt"),
        "open example:bar3d\n"
        "select 0\nkey delete\nselect 0\nkey delete\nselect 0\nkey delete\n"
        "tool point\nclick-at 0.5 0.1 0.2\nsave-handles p.tgf\n");
  const ViewRun r = view("--script s.txt --size 800x600", dir.file(""));
  ASSERT_EQ(r.code, 0) << r.err;
  const Handles H = read_tgf(dir.file("p.tgf"));
  ASSERT_EQ(H.P.size(), 1);
  // The view looks along -z through the front face (z = 0.2) to the back (z = -0.2): the
  // middle layer, z = 0 (snapped to the vertex there).
  EXPECT_NEAR(H.C(0, 2), 0.0, 1e-12);
  EXPECT_NEAR(H.C(0, 0), 0.5, 0.051);
  EXPECT_NEAR(H.C(0, 1), 0.1, 0.051);
}

// Errors appear in the library's words: a point handle outside the picture.
TEST(HeavyView, MeshingErrorInTheLibrarysWords) {
  NEED_XVFB();
  test::TempDir dir;
  ASSERT_EQ(view("--make-puppet puppet", dir.file("")).code, 0);
  write(dir.file("s.txt"), "open puppet.png puppet.tgf\ntool point\nclick-at 4 4 0\ncompute\n");
  const ViewRun r = view("--script s.txt --size 800x600", dir.file(""));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("point handle 5"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("outside"), std::string::npos) << r.err;
}

// The hand rig: weights computed in the viewer and saved, then posed with hand-pose.dmat
// from the command line: the fingers curl, so the figure's top comes down.
TEST(HeavyView, HandPosedWithPoseFile) {
  NEED_XVFB();
  const fs::path rigs = fs::path(BBW_SHARED_DATA) / "rigs";
  if (!fs::exists(rigs / "hand.mesh")) GTEST_SKIP() << "shared data absent: " << rigs;
  test::TempDir dir;
  const std::string mesh = (rigs / "hand.mesh").string(), tgf = (rigs / "hand.tgf").string();
  write(dir.file("s.txt"), "open " + mesh + " " + tgf + "\ncompute\nsave-weights W.dmat\n");
  const ViewRun c = view("--script s.txt", dir.file(""));
  ASSERT_EQ(c.code, 0) << c.err;
  const std::string base = mesh + " " + tgf + " W.dmat --size 900x700 --screenshot ";
  ASSERT_EQ(view(base + "rest.png", dir.file("")).code, 0);
  const ViewRun p =
      view(base + "posed.png --pose " + (rigs / "hand-pose.dmat").string(), dir.file(""));
  ASSERT_EQ(p.code, 0) << p.err;
  const Shot a = load(dir.file("rest.png")), b = load(dir.file("posed.png"));
  keep(dir.file("posed.png"), "hand-posed.png");
  auto top = [](const Shot& s) {
    for (int y = 0; y < s.h; ++y)
      for (int x = s.vx(); x < s.w; ++x)
        if (s.shape(x, y)) return y;
    return s.h;
  };
  auto bottom = [](const Shot& s) {
    for (int y = s.h - 1; y >= 0; --y)
      for (int x = s.vx(); x < s.w; ++x)
        if (s.shape(x, y)) return y;
    return -1;
  };
  const int height = bottom(a) - top(a);
  ASSERT_GT(height, 300);
  EXPECT_GT(top(b) - top(a), height / 8) << "rest top " << top(a) << ", posed top " << top(b);
  EXPECT_NEAR(bottom(b), bottom(a), 6);  // the wrist stays
}

}  // namespace
}  // namespace bbw

namespace bbw {
namespace {

// `bbw view` runs the viewer beside bbw (its help needs no display).
TEST(ViewCli, BbwViewRunsTheViewer) {
  test::TempDir dir;
  const std::string out = dir.file("help.txt");
  const int status = std::system((std::string(BBW_CLI) + " view --help > " + out).c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  std::ifstream f(out);
  std::stringstream ss;
  ss << f.rdbuf();
  EXPECT_NE(ss.str().find("--screenshot"), std::string::npos) << ss.str();
  EXPECT_NE(ss.str().find("--script"), std::string::npos) << ss.str();
}

}  // namespace
}  // namespace bbw
