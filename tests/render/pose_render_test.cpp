// Pictures of posed shapes: shared views, per-vertex colours, handles drawn where the pose
// puts them; and the bundled examples' poses.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <numbers>
#include <set>
#include <string>
#include <vector>

#include "bbw/error.hpp"
#include "bbw/examples.hpp"
#include "bbw/pose.hpp"
#include "bbw/render.hpp"

namespace {

using Pixel = std::array<int, 3>;

Pixel pixel(const bbw::Image& image, int x, int y) {
  const std::size_t k = (static_cast<std::size_t>(y) * image.width + x) * 3;
  return {image.rgb[k], image.rgb[k + 1], image.rgb[k + 2]};
}

bool is_white(const Pixel& p) {
  return p[0] == 255 && p[1] == 255 && p[2] == 255;
}

int max_diff(const Pixel& a, const Pixel& b) {
  int d = 0;
  for (int k = 0; k < 3; ++k) d = std::max(d, std::abs(a[k] - b[k]));
  return d;
}

// Where view-space point (x, y) lands in the view's image (the pixel's column and row).
std::array<int, 2> to_pixel(const bbw::View& view, double x, double y) {
  const double scale =
      std::min(view.width / (view.hi.x() - view.lo.x()), view.height / (view.hi.y() - view.lo.y()));
  const double cx = 0.5 * (view.lo.x() + view.hi.x()), cy = 0.5 * (view.lo.y() + view.hi.y());
  return {static_cast<int>(std::floor(0.5 * view.width + (x - cx) * scale)),
          static_cast<int>(std::floor(0.5 * view.height - (y - cy) * scale))};
}

void unit_square(Eigen::MatrixXd& V, Eigen::MatrixXi& F) {
  V.resize(4, 2);
  V << 0, 0, 1, 0, 1, 1, 0, 1;
  F.resize(2, 3);
  F << 0, 1, 2, 0, 2, 3;
}

}  // namespace

TEST(RenderView, FitsEveryShapeWithAMargin) {
  Eigen::MatrixXd A(2, 2), B(2, 2);
  A << 0, 0, 1, 1;
  B << 2, -1, 3, 0;  // a second shape to the right and below
  const bbw::View view = bbw::fit_view({A, B}, 200, 100);
  EXPECT_EQ(view.width, 200);
  EXPECT_EQ(view.height, 100);
  for (const auto& [x, y] : std::vector<std::array<double, 2>>{{0, 0}, {1, 1}, {2, -1}, {3, 0}}) {
    const auto p = to_pixel(view, x, y);
    EXPECT_GE(p[0], 5) << x << " " << y;  // 6% of 100 pixels, rounded down
    EXPECT_LE(p[0], 194) << x << " " << y;
    EXPECT_GE(p[1], 5) << x << " " << y;
    EXPECT_LE(p[1], 94) << x << " " << y;
  }
  // The box [0, 3] x [-1, 1] is limited by its height: 2 units over 100 - 2 * 6 pixels.
  const double scale = view.height / (view.hi.y() - view.lo.y());
  EXPECT_NEAR(scale, 88.0 / 2.0, 1e-9);
  EXPECT_NEAR(view.width / (view.hi.x() - view.lo.x()), scale, 1e-9);
}

TEST(RenderView, RejectsBadInput) {
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(3, 2), B = Eigen::MatrixXd::Zero(3, 3);
  EXPECT_THROW(bbw::fit_view({}, 10, 10), bbw::InvalidInput);
  EXPECT_THROW(bbw::fit_view({A, B}, 10, 10), bbw::InvalidInput);
  EXPECT_THROW(bbw::fit_view({A}, 0, 10), bbw::InvalidInput);
  EXPECT_THROW(bbw::fit_view({A}, 10, 5000), bbw::InvalidInput);
  A(1, 1) = std::nan("");
  EXPECT_THROW(bbw::fit_view({A}, 10, 10), bbw::InvalidInput);
}

TEST(RenderColors, FillsWithTheVertexColoursAndOutlines2d) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  unit_square(V, F);
  const Eigen::MatrixXd C = Eigen::RowVector3d(1.0, 0.0, 0.5).replicate(4, 1);
  const bbw::View view = bbw::fit_view({V}, 64, 64);
  const bbw::Image image = bbw::render_colors(V, F, C, view);
  ASSERT_EQ(image.width, 64);
  ASSERT_EQ(image.height, 64);
  EXPECT_LE(max_diff(pixel(image, 32, 32), {255, 0, 128}), 1);  // inside: the colour
  EXPECT_TRUE(is_white(pixel(image, 1, 1)));                    // the margin: background
  // The outline: dark pixels along the square's left edge, none along the diagonal
  // (an interior edge).
  const auto left = to_pixel(view, 0.0, 0.5);
  int dark = 0;
  for (int x = left[0] - 1; x <= left[0] + 1; ++x) dark += pixel(image, x, left[1])[0] < 150;
  EXPECT_GE(dark, 1);
  const auto diag = to_pixel(view, 0.5, 0.5);
  EXPECT_GT(pixel(image, diag[0], diag[1])[0], 240);
}

TEST(RenderColors, InterpolatesAcrossATriangle) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  unit_square(V, F);
  Eigen::MatrixXd C(4, 3);
  C << 0, 0, 0, 1, 1, 1, 1, 1, 1, 0, 0, 0;  // dark on the left (x = 0), white on the right
  const bbw::View view = bbw::fit_view({V}, 100, 100);
  const bbw::Image image = bbw::render_colors(V, F, C, view);
  const auto q1 = to_pixel(view, 0.25, 0.5), q3 = to_pixel(view, 0.75, 0.5);
  EXPECT_NEAR(pixel(image, q1[0], q1[1])[0], 0.25 * 255, 6);
  EXPECT_NEAR(pixel(image, q3[0], q3[1])[0], 0.75 * 255, 6);
}

TEST(RenderColors, ZBufferedIn3d) {
  // Two parallel squares facing the viewer; the nearer (larger z in view space) is red.
  Eigen::MatrixXd V(8, 3);
  V << -1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0,  //
      -1, -1, 1, 1, -1, 1, 1, 1, 1, -1, 1, 1;
  Eigen::MatrixXi F(4, 3);
  F << 4, 5, 6, 4, 6, 7, 0, 1, 2, 0, 2, 3;  // the near square first, the far one drawn later
  Eigen::MatrixXd C(8, 3);
  C.topRows(4) = Eigen::RowVector3d(0, 0, 1).replicate(4, 1);
  C.bottomRows(4) = Eigen::RowVector3d(1, 0, 0).replicate(4, 1);
  const bbw::View view = bbw::fit_view({V}, 80, 80);
  const bbw::Image image = bbw::render_colors(V, F, C, view);
  const Pixel centre = pixel(image, 40, 40);
  EXPECT_GT(centre[0], 50);  // shaded red, not blue
  EXPECT_EQ(centre[2], 0);
}

TEST(RenderColors, RejectsBadInput) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  unit_square(V, F);
  const bbw::View view = bbw::fit_view({V}, 16, 16);
  const Eigen::MatrixXd C = Eigen::MatrixXd::Zero(4, 3);
  EXPECT_THROW(bbw::render_colors(V, F, Eigen::MatrixXd::Zero(3, 3), view), bbw::InvalidInput);
  EXPECT_THROW(bbw::render_colors(V, F, Eigen::MatrixXd::Zero(4, 4), view), bbw::InvalidInput);
  Eigen::MatrixXi bad = F;
  bad(1, 2) = 9;
  try {
    bbw::render_colors(V, bad, C, view);
    FAIL() << "no throw";
  } catch (const bbw::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("render_colors: triangle 1"), std::string::npos)
        << e.what();
  }
  bbw::View empty = view;
  empty.hi = empty.lo;
  EXPECT_THROW(bbw::render_colors(V, F, C, empty), bbw::InvalidInput);
}

TEST(RenderHandles, PaletteIsDistinctAndBlendsConvexly) {
  const Eigen::MatrixXd palette = bbw::handle_colors(24);
  ASSERT_EQ(palette.rows(), 24);
  ASSERT_EQ(palette.cols(), 3);
  EXPECT_GE(palette.minCoeff(), 0.0);
  EXPECT_LE(palette.maxCoeff(), 1.0);
  for (int i = 0; i < 24; ++i)
    for (int j = 0; j < i; ++j)
      EXPECT_GT((palette.row(i) - palette.row(j)).cwiseAbs().maxCoeff(), 0.03) << i << " " << j;
  Eigen::MatrixXd W(2, 2);
  W << 1, 0, 0.25, 0.75;
  const Eigen::MatrixXd P = palette.topRows(2);
  const Eigen::MatrixXd C = bbw::blend_colors(W, P);
  EXPECT_TRUE(C.row(0).isApprox(P.row(0)));
  EXPECT_TRUE(C.row(1).isApprox(0.25 * P.row(0) + 0.75 * P.row(1)));
  EXPECT_THROW(bbw::blend_colors(W, palette), bbw::InvalidInput);
}

TEST(RenderHandles, DrawnWhereThePosePutsThem) {
  // A point handle at (0, 0) and a bone (1, 0) -> (1, 1); the pose moves the point to
  // (0, 1) and turns the bone 90 degrees about its parent joint, to (1, 0) -> (0, 0).
  bbw::Handles H;
  H.C.resize(3, 2);
  H.C << 0, 0, 1, 0, 1, 1;
  H.P.resize(1);
  H.P << 0;
  H.BE.resize(1, 2);
  H.BE << 1, 2;
  const Eigen::MatrixXd palette = bbw::handle_colors(2);
  Eigen::MatrixXd box(2, 2);
  box << -0.5, -0.5, 1.5, 1.5;
  const bbw::View view = bbw::fit_view({box}, 120, 120);
  bbw::Image image;
  image.width = image.height = 120;
  image.rgb.assign(120 * 120 * 3, 255);
  bbw::Pose T(2, Eigen::Affine3d::Identity());
  T[0] = Eigen::Translation3d(0, 1, 0);
  T[1] = Eigen::Translation3d(1, 0, 0) *
         Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitZ()) *
         Eigen::Translation3d(-1, 0, 0);
  bbw::draw_handles(image, H, T, palette, view);
  auto colour = [&](int j) {
    return Pixel{static_cast<int>(std::lround(255 * palette(j, 0))),
                 static_cast<int>(std::lround(255 * palette(j, 1))),
                 static_cast<int>(std::lround(255 * palette(j, 2)))};
  };
  const auto point = to_pixel(view, 0, 1), rest_point = to_pixel(view, 0, 0);
  EXPECT_LE(max_diff(pixel(image, point[0], point[1]), colour(0)), 2);
  const auto mid_bone = to_pixel(view, 0.5, 0.0);  // the posed bone's midpoint
  EXPECT_LE(max_diff(pixel(image, mid_bone[0], mid_bone[1]), colour(1)), 2);
  const auto rest_bone = to_pixel(view, 1.0, 0.5);  // where the bone was: untouched
  EXPECT_TRUE(is_white(pixel(image, rest_bone[0], rest_bone[1])));
  EXPECT_FALSE(is_white(pixel(image, rest_point[0], rest_point[1])));  // the bone's end
  // Rest pose (empty T): the point is at the origin, the bone vertical at x = 1.
  bbw::Image rest = image;
  rest.rgb.assign(rest.rgb.size(), 255);
  bbw::draw_handles(rest, H, {}, palette, view);
  EXPECT_TRUE(is_white(pixel(rest, point[0], point[1])));
  EXPECT_LE(max_diff(pixel(rest, rest_bone[0], rest_bone[1]), colour(1)), 2);
  // Too few transforms or colours, or an image of another size.
  EXPECT_THROW(bbw::draw_handles(image, H, bbw::Pose(1), palette, view), bbw::InvalidInput);
  EXPECT_THROW(bbw::draw_handles(image, H, T, palette.topRows(1), view), bbw::InvalidInput);
  bbw::View other = view;
  other.width = 60;
  EXPECT_THROW(bbw::draw_handles(image, H, T, palette, other), bbw::InvalidInput);
}

TEST(RenderContactSheet, ColourBarIsOptional) {
  bbw::Image tile;
  tile.width = tile.height = 32;
  tile.rgb.assign(32 * 32 * 3, 255);
  const bbw::Image with = bbw::contact_sheet({tile}, {"a"}, 1);
  const bbw::Image without = bbw::contact_sheet({tile}, {"a"}, 1, false);
  EXPECT_EQ(with.width, without.width);
  EXPECT_LT(without.height, with.height);
  std::uint8_t end[3];
  bbw::colormap(1.0, end);
  int found = 0;
  for (int y = 0; y < without.height; ++y)
    for (int x = 0; x < without.width; ++x)
      found += pixel(without, x, y) == Pixel{end[0], end[1], end[2]};
  EXPECT_EQ(found, 0);
}

TEST(Examples, PosesAreNamedAndTheirBonesFollowForwardKinematics) {
  const std::set<std::string> expected_names[] = {
      {"wave", "kick", "squat"}, {"bend", "stretch"}, {"twist", "curl"}};
  int e = 0;
  for (const std::string& name : bbw::example_names()) {
    const bbw::Example ex = bbw::make_example(name);
    std::set<std::string> names;
    for (const bbw::ExamplePose& pose : ex.poses) {
      names.insert(pose.name);
      ASSERT_EQ(static_cast<int>(pose.T.size()), ex.H.num_weights()) << name << " " << pose.name;
      ASSERT_EQ(static_cast<Eigen::Index>(pose.bone_rotations.size()), ex.H.BE.rows());
      bool moves = false;
      for (const auto& A : pose.T) moves = moves || !A.isApprox(Eigen::Affine3d::Identity());
      EXPECT_TRUE(moves) << name << " " << pose.name << ": the pose does not move";
      if (ex.H.BE.rows() == 0) continue;
      const bbw::Pose fk = bbw::forward_kinematics(ex.H, pose.bone_rotations);
      const int np = static_cast<int>(ex.H.P.size());
      for (Eigen::Index i = 0; i < ex.H.BE.rows(); ++i)
        EXPECT_TRUE(pose.T[np + i].isApprox(fk[np + i], 1e-12)) << name << " bone " << i;
    }
    if (e < 3) {
      EXPECT_EQ(names, expected_names[e]) << name;
    }
    ++e;
  }
}
