// 2D shapes: the SVG reader (elements, path commands, transforms, curve flattening,
// errors with lines), the PNG reader (alpha and colour masks, contours on pixel
// boundaries, simplification, y down) and outlines of planar meshes.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include <algorithm>
#include <set>

#include "bbw/error.hpp"
#include "bbw/io.hpp"
#include "bbw/meshing.hpp"
#include "bbw/render.hpp"
#include "meshing/shape_fixtures.hpp"

// bbw::write_png writes RGB only; RGBA test images use a private copy of stb's writer.
#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wsign-compare"
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wshadow"
#include <stb/stb_image_write.h>
#pragma GCC diagnostic pop

namespace {

constexpr double kPi = 3.14159265358979323846;

using bbw::test2d::temp_dir;
using bbw::test2d::write_text;

std::string svg(const std::string& body) {
  return "<?xml version=\"1.0\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"200\" "
         "height=\"200\">\n" +
         body + "\n</svg>\n";
}

double area(const Eigen::MatrixXd& L) {
  double a = 0;
  for (Eigen::Index i = 0; i < L.rows(); ++i) {
    const Eigen::Index j = (i + 1) % L.rows();
    a += L(i, 0) * L(j, 1) - L(i, 1) * L(j, 0);
  }
  return 0.5 * a;
}

void expect_loop(const Eigen::MatrixXd& L, const std::vector<std::pair<double, double>>& pts) {
  ASSERT_EQ(L.rows(), static_cast<Eigen::Index>(pts.size()));
  for (size_t i = 0; i < pts.size(); ++i) {
    EXPECT_NEAR(L(i, 0), pts[i].first, 1e-12) << "point " << i;
    EXPECT_NEAR(L(i, 1), pts[i].second, 1e-12) << "point " << i;
  }
}

double seg_dist(Eigen::Vector2d p, Eigen::Vector2d a, Eigen::Vector2d b) {
  const Eigen::Vector2d d = b - a;
  const double t = d.squaredNorm() > 0 ? std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0, 1.0) : 0;
  return (p - a - t * d).norm();
}

// Largest distance from the dense samples of a curve to the polyline loop.
double hausdorff_to_loop(const std::vector<Eigen::Vector2d>& curve, const Eigen::MatrixXd& L) {
  double worst = 0;
  for (const auto& p : curve) {
    double best = INFINITY;
    for (Eigen::Index i = 0; i < L.rows(); ++i)
      best = std::min(best, seg_dist(p, L.row(i), L.row((i + 1) % L.rows())));
    worst = std::max(worst, best);
  }
  return worst;
}

TEST(Shape2dSvg, RectPolygonPolylineExact) {
  const auto s = bbw::read_svg_shape(write_text(
      "a.svg", svg("<rect x=\"10\" y=\"20\" width=\"30\" height=\"40\"/>\n"
                   "<polygon points=\"0,0 10,0 10,10\"/>\n<polyline points=\"50 50, 60 50 60 "
                   "60 50 50\"/>")));
  ASSERT_EQ(s.loops.size(), 3u);
  expect_loop(s.loops[0], {{10, 20}, {40, 20}, {40, 60}, {10, 60}});
  expect_loop(s.loops[1], {{0, 0}, {10, 0}, {10, 10}});
  expect_loop(s.loops[2], {{50, 50}, {60, 50}, {60, 60}});  // closing repeat dropped
}

TEST(Shape2dSvg, PathCommandsAbsoluteAndRelative) {
  // Two subpaths: the second starts relative to the first's start point after z, and
  // uses implicit lineto pairs after m.
  const auto s = bbw::read_svg_shape(
      write_text("p.svg", svg("<path d=\"M10 10 h20 v20 H10 z m5 5 l10 0 0 10 z "
                              "M100,100L110,100 110-10H100Z\"/>")));
  ASSERT_EQ(s.loops.size(), 3u);
  expect_loop(s.loops[0], {{10, 10}, {30, 10}, {30, 30}, {10, 30}});
  expect_loop(s.loops[1], {{15, 15}, {25, 15}, {25, 25}});
  // "110-10" is two numbers.
  expect_loop(s.loops[2], {{100, 100}, {110, 100}, {110, -10}, {100, -10}});
  // A subpath without area (a spike) is dropped.
  EXPECT_EQ(bbw::read_svg_shape(write_text("z.svg", svg("<path d=\"M0 0 H10 Z\"/><rect "
                                                        "width=\"1\" height=\"1\"/>")))
                .loops.size(),
            1u);
}

TEST(Shape2dSvg, CurvesAreFlattenedToTheTolerance) {
  const double tol = 0.05;
  const auto s = bbw::read_svg_shape(
      write_text("c.svg", svg("<path d=\"M0 0 C 0 100 100 100 100 0 Z\"/>\n"
                              "<path d=\"M0 200 Q 50 100 100 200 T 200 200 Z\"/>\n"
                              "<path d=\"M300 0 A 50 50 0 0 1 400 0 Z\"/>\n"
                              "<circle cx=\"0\" cy=\"500\" r=\"40\"/>")),
      tol);
  ASSERT_EQ(s.loops.size(), 4u);
  auto bez3 = [](Eigen::Vector2d a, Eigen::Vector2d b, Eigen::Vector2d c, Eigen::Vector2d d,
                 double t) {
    const double u = 1 - t;
    return Eigen::Vector2d(u * u * u * a + 3 * u * u * t * b + 3 * u * t * t * c + t * t * t * d);
  };
  auto bez2 = [](Eigen::Vector2d a, Eigen::Vector2d b, Eigen::Vector2d c, double t) {
    const double u = 1 - t;
    return Eigen::Vector2d(u * u * a + 2 * u * t * b + t * t * c);
  };
  std::vector<Eigen::Vector2d> cubic, quad, arc, circle;
  for (int i = 0; i <= 2000; ++i) {
    const double t = i / 2000.0;
    cubic.push_back(bez3({0, 0}, {0, 100}, {100, 100}, {100, 0}, t));
    quad.push_back(bez2({0, 200}, {50, 100}, {100, 200}, t));
    // T reflects the control point: (150, 300).
    quad.push_back(bez2({100, 200}, {150, 300}, {200, 200}, t));
    // sweep 1 from (300,0) to (400,0), centre (350,0): through (350,-50) in y-down terms.
    arc.push_back({350 - 50 * std::cos(kPi * t), -50 * std::sin(kPi * t)});
    circle.push_back({40 * std::cos(2 * kPi * t), 500 + 40 * std::sin(2 * kPi * t)});
  }
  EXPECT_LE(hausdorff_to_loop(cubic, s.loops[0]), tol);
  EXPECT_LE(hausdorff_to_loop(quad, s.loops[1]), tol);
  EXPECT_LE(hausdorff_to_loop(arc, s.loops[2]), tol + 1e-9);
  EXPECT_LE(hausdorff_to_loop(circle, s.loops[3]), tol + 1e-9);
  // Vertices lie on the curves (arcs: on the circle) and there are not wastefully many.
  for (Eigen::Index i = 0; i < s.loops[3].rows(); ++i)
    EXPECT_NEAR((s.loops[3].row(i) - Eigen::RowVector2d(0, 500)).norm(), 40, 1e-9);
  const double needed = kPi / std::acos(1 - tol / 40);  // chords of sagitta tol
  EXPECT_LE(s.loops[3].rows(), needed + 2);
  EXPECT_NEAR(s.loops[2].col(1).minCoeff(), -50, tol);
  EXPECT_NEAR(s.loops[2].col(1).maxCoeff(), 0, 1e-12);
}

TEST(Shape2dSvg, TransformsComposeThroughNestedGroups) {
  const auto s = bbw::read_svg_shape(write_text(
      "t.svg",
      svg("<g transform=\"translate(100,0)\">\n <g transform=\"scale(2)\">\n"
          "  <rect x=\"1\" y=\"1\" width=\"1\" height=\"1\"/>\n </g>\n"
          " <polygon transform=\"rotate(90)\" points=\"1,0 2,0 2,1\"/>\n</g>\n"
          "<polygon transform=\"matrix(1 0 0 1 5 6) translate(1)\" points=\"0,0 1,0 1,1\"/>\n"
          "<polygon transform=\"rotate(180 10 10)\" points=\"0,0 1,0 1,1\"/>\n"
          "<defs><rect width=\"5\" height=\"5\"/></defs>")));
  ASSERT_EQ(s.loops.size(), 4u);  // the rect in <defs> is not drawn
  expect_loop(s.loops[0], {{102, 2}, {104, 2}, {104, 4}, {102, 4}});
  expect_loop(s.loops[1], {{100, 1}, {100, 2}, {99, 2}});  // rotate(90): (x,y) -> (-y,x)
  expect_loop(s.loops[2], {{6, 6}, {7, 6}, {7, 7}});
  expect_loop(s.loops[3], {{20, 20}, {19, 20}, {19, 19}});
}

TEST(Shape2dSvg, HoleIsASecondLoop) {
  const auto s = bbw::read_svg_shape(
      write_text("h.svg", svg("<!-- a frame -->\n<path d=\"M0 0H100V100H0Z M25 25H75V75H25Z\"/>")));
  ASSERT_EQ(s.loops.size(), 2u);
  EXPECT_DOUBLE_EQ(std::abs(area(s.loops[0])), 10000);
  EXPECT_DOUBLE_EQ(std::abs(area(s.loops[1])), 2500);
}

TEST(Shape2dSvg, MalformedFilesNameFileAndLine) {
  struct Case {
    std::string text;
    long line;
    std::string what;
  };
  const std::vector<Case> cases = {
      {"<svg>\n<g>\n<rect width=\"1\" height=\"1\"/>\n</svg>\n", 4, "does not match"},
      {"<svg>\n\n\n<path d=\"M 10 10 L 20\"/>\n</svg>\n", 4, "expected a number"},
      {"<svg>\n<path d=\"10 10\"/>\n</svg>", 2, "moveto"},
      {"<svg>\n<rect width=\"1\" height=\"1\"\n", 2, "never finished"},
      {"<svg>\n<polygon points=\"0,0 1\"/>\n</svg>", 2, "odd number"},
      {"<svg>\n<g transform=\"shear(3)\">\n</g></svg>", 2, "unknown transform"},
      {"<svg>\n<rect width=\"1cm\" height=\"1\"/>\n</svg>", 2, "unit"},
      {"<svg>\n<rect width=1 height=\"1\"/>\n</svg>", 2, "not quoted"},
      {"<svg>\n<g>\n<!-- open\n", 3, "comment"},
      {"<svg>\n<g>\n</g>\n", 1, "never closed"},
      {"<html></html>", 0, "no <svg>"},
      {"<svg></svg>", 0, "no shape"},
  };
  for (size_t i = 0; i < cases.size(); ++i) {
    SCOPED_TRACE(i);
    const std::string path = write_text("bad" + std::to_string(i) + ".svg", cases[i].text);
    try {
      bbw::read_svg_shape(path);
      ADD_FAILURE() << "no error";
    } catch (const bbw::ParseError& e) {
      EXPECT_EQ(e.file(), path);
      EXPECT_EQ(e.line(), cases[i].line) << e.what();
      EXPECT_NE(e.reason().find(cases[i].what), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(bbw::read_svg_shape((temp_dir() / "missing.svg").string()), bbw::ParseError);
}

// --- PNG --------------------------------------------------------------------------------

// Writes an RGB image whose pixel (x, y) (y down) is black where inside(x, y), else white.
template <class Fn>
std::string write_mask_png(const std::string& name, int w, int h, Fn inside) {
  bbw::Image im;
  im.width = w;
  im.height = h;
  im.rgb.assign(static_cast<size_t>(w) * h * 3, 255);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (inside(x, y))
        for (int q = 0; q < 3; ++q) im.rgb[(static_cast<size_t>(y) * w + x) * 3 + q] = 0;
  const std::string p = (temp_dir() / name).string();
  bbw::write_png(p, im);
  return p;
}

TEST(Shape2dPng, RectangleFollowsPixelBoundariesYDown) {
  // Pixels x in [5,15), y in [10,20) of a 40 x 30 image; white background (top-left).
  const std::string p = write_mask_png(
      "r.png", 40, 30, [](int x, int y) { return x >= 5 && x < 15 && y >= 10 && y < 20; });
  const auto exact = bbw::read_png_shape(p, 0.0);
  ASSERT_EQ(exact.loops.size(), 1u);
  const auto& L = exact.loops[0];
  EXPECT_EQ(L.col(0).minCoeff(), 5.0);
  EXPECT_EQ(L.col(0).maxCoeff(), 15.0);
  EXPECT_EQ(L.col(1).minCoeff(), 10.0);  // y down: the top edge is y = 10
  EXPECT_EQ(L.col(1).maxCoeff(), 20.0);
  // The contour runs along the pixel boundaries with its four corners cut by half-pixel
  // diagonals: 100 pixels less 4 * 1/8.
  EXPECT_DOUBLE_EQ(std::abs(area(L)), 99.5);
  EXPECT_EQ(L.rows(), 8);  // tol 0 keeps only the corners of the octagon
  // Simplified to half a pixel: still within 0.5 of the exact outline.
  const auto simp = bbw::read_png_shape(p, 0.5);
  ASSERT_EQ(simp.loops.size(), 1u);
  EXPECT_LE(simp.loops[0].rows(), 8);
  std::vector<Eigen::Vector2d> dense;
  for (Eigen::Index i = 0; i < L.rows(); ++i)
    for (int k = 0; k < 100; ++k)
      dense.push_back(Eigen::Vector2d(L.row(i)) +
                      (Eigen::Vector2d(L.row((i + 1) % L.rows())) - Eigen::Vector2d(L.row(i))) *
                          (k / 100.0));
  EXPECT_LE(hausdorff_to_loop(dense, simp.loops[0]), 0.5 + 1e-12);
}

TEST(Shape2dPng, AlphaMaskWithHoleAndSeparateBlobs) {
  // RGBA: transparent background, an opaque ring and a separate opaque square; the RGB of
  // transparent pixels is the same as the opaque ones', so only alpha decides.
  const int w = 64, h = 48;
  std::vector<unsigned char> rgba(static_cast<size_t>(w) * h * 4, 0);
  int opaque = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double r = std::hypot(x + 0.5 - 24, y + 0.5 - 24);
      const bool in = (r < 20 && r > 8) || (x >= 50 && x < 60 && y >= 5 && y < 12);
      unsigned char* p = &rgba[(static_cast<size_t>(y) * w + x) * 4];
      p[0] = p[1] = p[2] = 90;
      p[3] = in ? 200 : 100;  // 100 < 128: transparent
      opaque += in;
    }
  const std::string p = (temp_dir() / "ring.png").string();
  ASSERT_TRUE(stbi_write_png(p.c_str(), w, h, 4, rgba.data(), w * 4));
  const auto s = bbw::read_png_shape(p, 0.0);
  ASSERT_EQ(s.loops.size(), 3u);  // ring outside, ring inside, square
  // Even-odd area (outer - inner + square) is the pixel count less the cut corners.
  std::vector<double> a;
  for (const auto& L : s.loops) a.push_back(std::abs(area(L)));
  std::sort(a.begin(), a.end());
  // Biggest: the ring's outside; then its hole (radius 8); smallest: the 10 x 7 square.
  const double even_odd = a[2] - a[1] + a[0];
  EXPECT_NEAR(even_odd, opaque, 0.06 * opaque);
  // The square is near the top (small y), to the right.
  bool found = false;
  for (const auto& L : s.loops)
    if (L.col(0).minCoeff() == 50 && L.col(0).maxCoeff() == 60 && L.col(1).minCoeff() == 5 &&
        L.col(1).maxCoeff() == 12)
      found = true;
  EXPECT_TRUE(found);
}

TEST(Shape2dPng, DiagonalPixelsAreOneShapeAndLoopsNeverTouch) {
  // A checkerboard patch: opaque pixels touching only at corners form one shape whose
  // contour does not pass through the shared corners.
  const std::string p = write_mask_png("d.png", 12, 12, [](int x, int y) {
    return x >= 2 && x < 8 && y >= 2 && y < 8 && (x + y) % 2 == 0;
  });
  const auto s = bbw::read_png_shape(p, 0.0);
  ASSERT_GE(s.loops.size(), 1u);
  // One outer loop; the transparent pixels inside it are holes (loops of their own).
  int outer = 0;
  for (const auto& L : s.loops) outer += (L.col(0).minCoeff() == 2.0 && L.col(0).maxCoeff() == 8.0);
  EXPECT_EQ(outer, 1);
  // No two loop vertices coincide (the shape is a manifold polygon set).
  std::set<std::pair<double, double>> seen;
  for (const auto& L : s.loops)
    for (Eigen::Index i = 0; i < L.rows(); ++i)
      EXPECT_TRUE(seen.insert({L(i, 0), L(i, 1)}).second) << L.row(i);
}

TEST(Shape2dPng, ErrorsForEmptyImagesAndNonPng) {
  const std::string blank = write_mask_png("blank.png", 8, 8, [](int, int) { return false; });
  EXPECT_THROW(bbw::read_png_shape(blank), bbw::InvalidInput);
  EXPECT_THROW(bbw::read_png_shape(write_text("x.png", "not a png")), bbw::ParseError);
}

// --- planar meshes and dispatch ---------------------------------------------------------

TEST(Shape2dOutline, GridWithHoleHasTwoLoops) {
  // A 4 x 4 grid of squares (two triangles each) without the middle 2 x 2.
  Eigen::MatrixXd V(25, 3);
  for (int j = 0; j < 5; ++j)
    for (int i = 0; i < 5; ++i) V.row(j * 5 + i) << i, j, 7.0;
  std::vector<Eigen::Vector3i> F;
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 4; ++i) {
      if (i >= 1 && i < 3 && j >= 1 && j < 3) continue;
      const int a = j * 5 + i;
      F.push_back({a, a + 1, a + 6});
      F.push_back({a, a + 6, a + 5});
    }
  Eigen::MatrixXi Fm(static_cast<Eigen::Index>(F.size()), 3);
  for (size_t f = 0; f < F.size(); ++f) Fm.row(f) = F[f].transpose();
  const auto s = bbw::mesh_outline(V, Fm, "grid");
  ASSERT_EQ(s.loops.size(), 2u);
  std::vector<double> a = {std::abs(area(s.loops[0])), std::abs(area(s.loops[1]))};
  std::sort(a.begin(), a.end());
  EXPECT_DOUBLE_EQ(a[0], 4.0);
  EXPECT_DOUBLE_EQ(a[1], 16.0);
  EXPECT_EQ(s.loops[0].rows() + s.loops[1].rows(), 16 + 8);
  // Not planar: refused.
  Eigen::MatrixXd W = V;
  W(0, 2) = 1;
  EXPECT_THROW(bbw::mesh_outline(W, Fm, "bent"), bbw::InvalidInput);
  // Through read_shape_2d, from an OBJ file.
  const std::string obj = (temp_dir() / "grid.obj").string();
  bbw::write_obj(obj, V, Fm);
  EXPECT_EQ(bbw::read_shape_2d(obj).loops.size(), 2u);
}

TEST(Shape2dOutline, ReadShapeDispatchesByExtension) {
  const std::string s = write_text("A.SVG", svg("<rect width=\"4\" height=\"2\"/>"));
  const auto a = bbw::read_shape_2d(s);
  ASSERT_EQ(a.loops.size(), 1u);
  EXPECT_DOUBLE_EQ(std::abs(area(a.loops[0])), 8.0);
  const std::string p =
      write_mask_png("b.png", 6, 6, [](int x, int y) { return x == 2 && y == 3; });
  const auto b = bbw::read_shape_2d(p);
  ASSERT_EQ(b.loops.size(), 1u);
  // One pixel: a diamond of area 1/2, which Douglas-Peucker at the default half pixel
  // reduces to three of its corners (a loop's minimum).
  EXPECT_DOUBLE_EQ(std::abs(area(b.loops[0])), 0.25);
  EXPECT_DOUBLE_EQ(std::abs(area(bbw::read_png_shape(p, 0.0).loops[0])), 0.5);
  EXPECT_EQ(b.source, p);
}

}  // namespace
