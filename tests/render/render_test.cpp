// Pixel facts of the software rasteriser, PNG output and contact sheets.
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <set>
#include <string>

#include "bbw/error.hpp"
#include "bbw/render.hpp"
#include "render/font.hpp"

// RenderPng decodes write_png's output with this file's own copy of stb_image: the library
// exposes no pixel reader, and a decoder apart from the writer is the point of the check.
#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wsign-compare"
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wunused-but-set-variable"
#include <stb/stb_image.h>
#pragma GCC diagnostic pop

namespace fs = std::filesystem;

namespace {

using Pixel = std::array<int, 3>;

Pixel pixel(const bbw::Image& image, int x, int y) {
  const std::size_t k = (static_cast<std::size_t>(y) * image.width + x) * 3;
  return {image.rgb[k], image.rgb[k + 1], image.rgb[k + 2]};
}

Pixel colour_of(double t) {
  std::uint8_t c[3];
  bbw::colormap(t, c);
  return {c[0], c[1], c[2]};
}

bool is_white(const Pixel& p) {
  return p[0] == 255 && p[1] == 255 && p[2] == 255;
}

int max_diff(const Pixel& a, const Pixel& b) {
  int d = 0;
  for (int k = 0; k < 3; ++k) d = std::max(d, std::abs(a[k] - b[k]));
  return d;
}

// Bounding box (inclusive) of the non-white pixels.
struct Box {
  int x0 = 1 << 30, y0 = 1 << 30, x1 = -1, y1 = -1;
};
Box ink_box(const bbw::Image& image) {
  Box b;
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x)
      if (!is_white(pixel(image, x, y))) {
        b.x0 = std::min(b.x0, x);
        b.y0 = std::min(b.y0, y);
        b.x1 = std::max(b.x1, x);
        b.y1 = std::max(b.y1, y);
      }
  return b;
}

// The unit square [0,1]^2 as two triangles.
void unit_square(Eigen::MatrixXd& V, Eigen::MatrixXi& F) {
  V.resize(4, 2);
  V << 0, 0, 1, 0, 1, 1, 0, 1;
  F.resize(2, 3);
  F << 0, 1, 2, 0, 2, 3;
}

// A fresh empty directory under the system temporary directory.
fs::path scratch_dir(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() / ("bbw_render_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

}  // namespace

TEST(RenderColormap, DarkBlueToYellowMonotoneLightness) {
  const Pixel lo = colour_of(0.0), hi = colour_of(1.0);
  EXPECT_GT(lo[2], lo[0]);  // blue-purple
  EXPECT_LT(lo[1], 40);
  EXPECT_GT(hi[0], 200);  // yellow
  EXPECT_GT(hi[1], 200);
  EXPECT_LT(hi[2], 80);
  double last = -1;
  for (int i = 0; i <= 100; ++i) {
    const Pixel c = colour_of(i / 100.0);
    const double luma = 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
    EXPECT_GT(luma, last) << "t = " << i / 100.0;
    last = luma;
  }
  EXPECT_EQ(colour_of(-3.0), lo);  // clamped
  EXPECT_EQ(colour_of(7.0), hi);
}

TEST(RenderScalar, WhiteBackgroundAndFilledTriangle) {
  Eigen::MatrixXd V(3, 2);
  V << 0, 0, 1, 0, 0, 1;
  Eigen::MatrixXi F(1, 3);
  F << 0, 1, 2;
  const Eigen::VectorXd s = Eigen::VectorXd::Constant(3, 0.55);  // between isolines
  const bbw::Image image = bbw::render_scalar(V, F, s, 200);
  ASSERT_EQ(image.width, 200);
  ASSERT_EQ(image.height, 200);
  ASSERT_EQ(image.rgb.size(), 200u * 200u * 3u);
  for (auto [x, y] : {std::pair{0, 0}, {199, 0}, {0, 199}, {199, 199}})
    EXPECT_TRUE(is_white(pixel(image, x, y))) << x << "," << y;
  // The triangle's bounding box fills the tile less a margin; y is up.
  const Box b = ink_box(image);
  EXPECT_GT(b.x0, 0);
  EXPECT_GT(b.y0, 0);
  EXPECT_LT(b.x1, 199);
  EXPECT_LT(b.y1, 199);
  EXPECT_GT(b.x1 - b.x0, 150);
  EXPECT_NEAR(b.x1 - b.x0, b.y1 - b.y0, 2);
  const int cx = b.x0 + (b.x1 - b.x0) / 3, cy = b.y1 - (b.y1 - b.y0) / 3;
  EXPECT_LE(max_diff(pixel(image, cx, cy), colour_of(0.55)), 1);
  // The empty corner of the triangle's box (top right, as y is up) stays white.
  EXPECT_TRUE(is_white(pixel(image, b.x1 - 5, b.y0 + 5)));
}

TEST(RenderScalar, EitherWindingFills) {
  Eigen::MatrixXd V(3, 2);
  V << 0, 0, 1, 0, 0, 1;
  Eigen::MatrixXi F(1, 3);
  F << 0, 2, 1;  // clockwise
  const bbw::Image image = bbw::render_scalar(V, F, Eigen::VectorXd::Constant(3, 0.25), 100);
  const Box b = ink_box(image);
  EXPECT_LE(
      max_diff(pixel(image, b.x0 + (b.x1 - b.x0) / 3, b.y1 - (b.y1 - b.y0) / 3), colour_of(0.25)),
      1);
}

TEST(RenderScalar, AspectRatioPreserved) {
  Eigen::MatrixXd V(4, 2);
  V << 0, 0, 2, 0, 2, 1, 0, 1;
  Eigen::MatrixXi F(2, 3);
  F << 0, 1, 2, 0, 2, 3;
  const bbw::Image image = bbw::render_scalar(V, F, Eigen::VectorXd::Constant(4, 0.35), 256);
  const Box b = ink_box(image);
  const double w = b.x1 - b.x0 + 1, h = b.y1 - b.y0 + 1;
  EXPECT_NEAR(w / h, 2.0, 0.05);
  // Centred vertically.
  EXPECT_NEAR(b.y0, 255 - b.y1, 1);
}

TEST(RenderScalar, IsolinesDarkenMultiplesOfATenth) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  unit_square(V, F);
  const Eigen::VectorXd s = V.col(0);  // s = x: vertical isolines
  const bbw::Image image = bbw::render_scalar(V, F, s, 256);
  const Box b = ink_box(image);
  const int y = (b.y0 + b.y1) / 2;
  auto column = [&](double x) {
    return static_cast<int>(std::lround(b.x0 - 0.5 + x * (b.x1 - b.x0 + 1)));
  };
  for (double level : {0.2, 0.5, 0.8}) {
    // The darkest pixel near the level is clearly darker than the colour map there.
    int darkest = 1000;
    for (int x = column(level) - 1; x <= column(level) + 1; ++x) {
      const Pixel p = pixel(image, x, y);
      darkest = std::min(darkest, p[0] + p[1] + p[2]);
    }
    const Pixel c = colour_of(level);
    EXPECT_LT(darkest, 0.75 * (c[0] + c[1] + c[2])) << "level " << level;
    // Halfway between levels the colour map shows through undarkened.
    const double mid = level + 0.05;
    EXPECT_LE(max_diff(pixel(image, column(mid), y), colour_of(mid)), 4) << "at " << mid;
  }
  // Lines about one pixel wide: few dark pixels along the row between two levels.
  int dark = 0;
  for (int x = column(0.45); x <= column(0.55); ++x) {
    const double t = (x + 0.5 - b.x0) / (b.x1 - b.x0 + 1);
    const Pixel p = pixel(image, x, y), c = colour_of(t);
    if (p[0] + p[1] + p[2] < 0.9 * (c[0] + c[1] + c[2])) ++dark;
  }
  EXPECT_GE(dark, 1);
  EXPECT_LE(dark, 3);
}

TEST(RenderScalar, ConstantValuesOnALevelDrawNoLine) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  unit_square(V, F);
  const bbw::Image image = bbw::render_scalar(V, F, Eigen::VectorXd::Constant(4, 0.5), 64);
  EXPECT_LE(max_diff(pixel(image, 32, 32), colour_of(0.5)), 1);
}

// Two parallel squares facing the viewer, the nearer (z = +0.5) valued 0.1 and the farther
// (z = -0.5) valued 0.9; the image centre sees both, and the nearer must win whatever the
// drawing order.
TEST(RenderScalar, ZBufferNearerFaceWins) {
  Eigen::MatrixXd V(8, 3);
  V << -1, -1, 0.5, 1, -1, 0.5, 1, 1, 0.5, -1, 1, 0.5,  //
      -1, -1, -0.5, 1, -1, -0.5, 1, 1, -0.5, -1, 1, -0.5;
  Eigen::VectorXd s(8);
  s << 0.15, 0.15, 0.15, 0.15, 0.85, 0.85, 0.85, 0.85;
  Eigen::MatrixXi near_first(4, 3), far_first(4, 3);
  near_first << 0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7;
  far_first << 4, 5, 6, 4, 6, 7, 0, 1, 2, 0, 2, 3;
  for (const Eigen::MatrixXi& F : {near_first, far_first}) {
    const bbw::Image image = bbw::render_scalar(V, F, s, 128);
    const Pixel p = pixel(image, 64, 64);
    // Shading scales the colour: compare chromaticity. 0.15 is blue-purple, 0.85 is
    // yellow-green.
    EXPECT_GT(p[2], p[1]) << p[0] << " " << p[1] << " " << p[2];
    EXPECT_GT(p[2], p[0]);
    EXPECT_TRUE(is_white(pixel(image, 0, 0)));
  }
}

TEST(RenderScalar, LambertShadingDependsOnFacing) {
  // A face whose normal points at the light (up and toward the viewer) is brighter than
  // one facing sideways.
  Eigen::MatrixXd V(6, 3);
  V << -1, 0, 0, 0, 0, 0, -1, 1, 0,  // in z = 0, facing the viewer
      1, 0, 0, 2, 0, -1.5, 1, 1, 0;  // turned away toward +x
  Eigen::MatrixXi F(2, 3);
  F << 0, 1, 2, 3, 4, 5;
  const Eigen::VectorXd s = Eigen::VectorXd::Constant(6, 0.95);
  const bbw::Image image = bbw::render_scalar(V, F, s, 128);
  // The faces are apart in x: split the image at a column without ink between them.
  std::vector<int> ink(128, 0);
  for (int y = 0; y < 128; ++y)
    for (int x = 0; x < 128; ++x) ink[x] += !is_white(pixel(image, x, y));
  int split = -1;
  for (int x = 32; x < 96 && split < 0; ++x)
    if (ink[x] == 0) split = x;
  ASSERT_GE(split, 0);
  // Mean brightness of interior pixels (no white neighbour, so no antialiased edge).
  double sum[2] = {0, 0};
  int count[2] = {0, 0};
  for (int y = 1; y < 127; ++y)
    for (int x = 1; x < 127; ++x) {
      bool interior = true;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) interior &= !is_white(pixel(image, x + dx, y + dy));
      if (!interior) continue;
      const Pixel p = pixel(image, x, y);
      sum[x > split] += p[0] + p[1] + p[2];
      ++count[x > split];
    }
  ASSERT_GT(count[0], 20);
  ASSERT_GT(count[1], 20);
  const double facing = sum[0] / count[0], turned = sum[1] / count[1];
  const Pixel full = colour_of(0.95);
  EXPECT_GT(facing, turned + 30);
  EXPECT_LE(facing, full[0] + full[1] + full[2]);
  EXPECT_GT(turned, 0.3 * (full[0] + full[1] + full[2]));  // ambient floor
}

TEST(RenderScalar, RejectsBadInput) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  unit_square(V, F);
  const Eigen::VectorXd s = Eigen::VectorXd::Zero(4);
  EXPECT_THROW(bbw::render_scalar(V, F, Eigen::VectorXd::Zero(3), 64), bbw::InvalidInput);
  EXPECT_THROW(bbw::render_scalar(V, F, s, 0), bbw::InvalidInput);
  Eigen::MatrixXi bad = F;
  bad(1, 2) = 4;
  EXPECT_THROW(bbw::render_scalar(V, bad, s, 64), bbw::InvalidInput);
  EXPECT_THROW(bbw::render_scalar(Eigen::MatrixXd::Zero(4, 4), F, s, 64), bbw::InvalidInput);
  Eigen::MatrixXd nan = V;
  nan(2, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(bbw::render_scalar(nan, F, s, 64), bbw::InvalidInput);
}

TEST(RenderScalar, NoTrianglesGivesBlankTile) {
  const bbw::Image image = bbw::render_scalar(Eigen::MatrixXd::Zero(3, 2), Eigen::MatrixXi(0, 3),
                                              Eigen::VectorXd::Zero(3), 16);
  EXPECT_EQ(ink_box(image).x1, -1);
}

TEST(RenderPng, RoundTrip) {
  bbw::Image image;
  image.width = 37;
  image.height = 23;
  image.rgb.resize(37 * 23 * 3);
  for (std::size_t k = 0; k < image.rgb.size(); ++k)
    image.rgb[k] = static_cast<std::uint8_t>((k * 37 + k / 7) % 256);
  const fs::path dir = scratch_dir("png");
  const std::string path = (dir / "out.png").string();
  bbw::write_png(path, image);
  int w = 0, h = 0, comp = 0;
  unsigned char* data = stbi_load(path.c_str(), &w, &h, &comp, 3);
  ASSERT_NE(data, nullptr) << stbi_failure_reason();
  EXPECT_EQ(w, 37);
  EXPECT_EQ(h, 23);
  EXPECT_EQ(comp, 3);
  EXPECT_TRUE(std::equal(image.rgb.begin(), image.rgb.end(), data));
  stbi_image_free(data);
  // Overwrites in place and leaves nothing else behind.
  bbw::write_png(path, image);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
  fs::remove_all(dir);
}

TEST(RenderPng, MissingDirectoryNamesThePath) {
  const fs::path dir = scratch_dir("missing");
  const std::string path = (dir / "no_such_dir" / "out.png").string();
  bbw::Image image;
  image.width = image.height = 2;
  image.rgb.assign(12, 0);
  try {
    bbw::write_png(path, image);
    FAIL() << "expected bbw::Error";
  } catch (const bbw::Error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  EXPECT_TRUE(fs::is_empty(dir));
  fs::remove_all(dir);
}

TEST(RenderPng, FailedRenameLeavesNoTemporary) {
  // The target is a directory: the temporary file is written, the rename fails.
  const fs::path dir = scratch_dir("rename");
  const fs::path target = dir / "out.png";
  fs::create_directories(target / "child");
  bbw::Image image;
  image.width = image.height = 2;
  image.rgb.assign(12, 0);
  try {
    bbw::write_png(target.string(), image);
    FAIL() << "expected bbw::Error";
  } catch (const bbw::Error& e) {
    EXPECT_NE(std::string(e.what()).find(target.string()), std::string::npos) << e.what();
  }
  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) names.insert(entry.path().filename());
  EXPECT_EQ(names, std::set<std::string>{"out.png"});
  fs::remove_all(dir);
}

TEST(RenderPng, RejectsMalformedImage) {
  bbw::Image image;
  EXPECT_THROW(bbw::write_png("/tmp/never_written.png", image), bbw::Error);
  image.width = image.height = 3;
  image.rgb.assign(5, 0);
  EXPECT_THROW(bbw::write_png("/tmp/never_written.png", image), bbw::Error);
  EXPECT_FALSE(fs::exists("/tmp/never_written.png"));
}

namespace {
bbw::Image solid(int w, int h, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
  bbw::Image image;
  image.width = w;
  image.height = h;
  for (int k = 0; k < w * h; ++k) image.rgb.insert(image.rgb.end(), {r, g, b});
  return image;
}

Box colour_box(const bbw::Image& image, const Pixel& c) {
  Box b;
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x)
      if (pixel(image, x, y) == c) {
        b.x0 = std::min(b.x0, x);
        b.y0 = std::min(b.y0, y);
        b.x1 = std::max(b.x1, x);
        b.y1 = std::max(b.y1, y);
      }
  return b;
}
}  // namespace

TEST(RenderContactSheet, LayoutAndLabels) {
  const std::vector<bbw::Image> tiles = {solid(40, 30, 255, 0, 0), solid(40, 30, 0, 255, 0),
                                         solid(40, 30, 255, 0, 255)};
  const bbw::Image sheet = bbw::contact_sheet(tiles, {"a", "bb", "ccc"}, 2);
  EXPECT_GE(sheet.width, 80);
  EXPECT_LE(sheet.width, 80 + 40);
  EXPECT_GE(sheet.height, 60);
  EXPECT_EQ(sheet.rgb.size(), static_cast<std::size_t>(sheet.width) * sheet.height * 3);
  const Box red = colour_box(sheet, {255, 0, 0});
  const Box green = colour_box(sheet, {0, 255, 0});
  const Box magenta = colour_box(sheet, {255, 0, 255});
  // Each tile copied whole, left to right then top to bottom.
  for (const Box& b : {red, green, magenta}) {
    EXPECT_EQ(b.x1 - b.x0 + 1, 40);
    EXPECT_EQ(b.y1 - b.y0 + 1, 30);
  }
  EXPECT_GT(green.x0, red.x1);
  EXPECT_EQ(green.y0, red.y0);
  EXPECT_EQ(magenta.x0, red.x0);
  EXPECT_GT(magenta.y0, red.y1);
  // A caption under the first tile: black pixels between it and the next row.
  int black = 0;
  for (int y = red.y1 + 1; y < magenta.y0; ++y)
    for (int x = red.x0; x <= red.x1; ++x) black += pixel(sheet, x, y) == Pixel{0, 0, 0};
  EXPECT_GT(black, 5);
  // No captions: nothing black under the tile.
  const bbw::Image bare = bbw::contact_sheet(tiles, {}, 3);
  const Box r2 = colour_box(bare, {255, 0, 0}), m2 = colour_box(bare, {255, 0, 255});
  EXPECT_EQ(m2.y0, r2.y0);  // one row of three
  EXPECT_GE(bare.width, 120);
  int black2 = 0;
  for (int y = r2.y1 + 1; y < r2.y1 + 12; ++y)
    for (int x = r2.x0; x <= r2.x1; ++x) black2 += pixel(bare, x, y) == Pixel{0, 0, 0};
  EXPECT_EQ(black2, 0);
}

TEST(RenderContactSheet, HasAColourBar) {
  const bbw::Image sheet = bbw::contact_sheet({solid(64, 64, 255, 255, 255)}, {"w"}, 1);
  // The legend's ends show the colour map's ends.
  EXPECT_NE(colour_box(sheet, colour_of(0.0)).x1, -1);
  EXPECT_NE(colour_box(sheet, colour_of(1.0)).x1, -1);
  EXPECT_GT(colour_box(sheet, colour_of(1.0)).x0, colour_box(sheet, colour_of(0.0)).x1);
}

TEST(RenderContactSheet, RejectsBadInput) {
  const std::vector<bbw::Image> tiles = {solid(4, 4, 0, 0, 0)};
  EXPECT_THROW(bbw::contact_sheet({}, {}, 1), bbw::InvalidInput);
  EXPECT_THROW(bbw::contact_sheet(tiles, {}, 0), bbw::InvalidInput);
  EXPECT_THROW(bbw::contact_sheet(tiles, {"a", "b"}, 1), bbw::InvalidInput);
  bbw::Image broken = solid(4, 4, 0, 0, 0);
  broken.rgb.pop_back();
  EXPECT_THROW(bbw::contact_sheet({broken}, {}, 1), bbw::InvalidInput);
}

TEST(RenderFont, GlyphsAreDistinctAndFitTheCell) {
  std::set<std::array<std::uint8_t, 8>> seen;  // rows and offset
  for (int c = 32; c <= 126; ++c) {
    const std::uint8_t* g = bbw::detail::glyph(static_cast<char>(c));
    std::array<std::uint8_t, 8> rows;
    rows[7] = static_cast<std::uint8_t>(bbw::detail::glyph_offset(static_cast<char>(c)));
    bool any = false;
    for (int r = 0; r < 7; ++r) {
      rows[r] = g[r];
      EXPECT_EQ(g[r] & ~0x1F, 0) << "glyph " << c;
      any |= g[r] != 0;
    }
    EXPECT_EQ(any, c != ' ') << "glyph " << c;
    EXPECT_TRUE(seen.insert(rows).second) << "glyph " << static_cast<char>(c) << " repeats";
  }
  EXPECT_EQ(bbw::detail::glyph('\n'), bbw::detail::glyph('?'));
  for (char c : std::string("gpqy")) EXPECT_EQ(bbw::detail::glyph_offset(c), bbw::detail::kDescent);
  for (char c : std::string("abjP9 ")) EXPECT_EQ(bbw::detail::glyph_offset(c), 0);
}
