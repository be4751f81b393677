// 2D domain meshing: SVG and PNG shapes (made here) with point handles, bone chains and
// cages give domains on which the raw BBW weights are KKT-certified; mesh quality, the
// domain (holes empty, nothing outside), handles as vertices, bones and embedded outlines
// covered by edges; errors for handles outside, bones leaving, untouched components.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>

#include "bbw/boundary_conditions.hpp"
#include "bbw/error.hpp"
#include "bbw/meshing.hpp"
#include "bbw/render.hpp"
#include "bbw/weights.hpp"
#include "meshing/shape_fixtures.hpp"

namespace {

namespace fs = std::filesystem;
constexpr double kPi = 3.14159265358979323846;

using bbw::test2d::temp_dir;
using bbw::test2d::write_text;

// Handles from explicit lists; C gets a z = 0 column, as a 2D rig read from a file has.
bbw::Handles make_handles(const std::vector<Eigen::Vector2d>& pts, const std::vector<int>& P,
                          const std::vector<std::pair<int, int>>& BE,
                          const std::vector<std::pair<int, int>>& CE) {
  bbw::Handles H;
  H.C = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(pts.size()), 3);
  for (size_t i = 0; i < pts.size(); ++i) H.C.row(i).head<2>() = pts[i].transpose();
  H.P = Eigen::Map<const Eigen::VectorXi>(P.data(), static_cast<Eigen::Index>(P.size()));
  H.BE.resize(static_cast<Eigen::Index>(BE.size()), 2);
  for (size_t i = 0; i < BE.size(); ++i) H.BE.row(i) << BE[i].first, BE[i].second;
  H.CE.resize(static_cast<Eigen::Index>(CE.size()), 2);
  for (size_t i = 0; i < CE.size(); ++i) H.CE.row(i) << CE[i].first, CE[i].second;
  return H;
}

double seg_dist(Eigen::Vector2d p, Eigen::Vector2d a, Eigen::Vector2d b) {
  const Eigen::Vector2d d = b - a;
  const double t = std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
  return (p - a - t * d).norm();
}

// Even-odd point-in-shape test (independent of the library's).
bool inside(const bbw::Shape2D& s, Eigen::Vector2d q) {
  bool in = false;
  for (const auto& L : s.loops)
    for (Eigen::Index i = 0; i < L.rows(); ++i) {
      const Eigen::Vector2d a = L.row(i), b = L.row((i + 1) % L.rows());
      if ((a.y() > q.y()) != (b.y() > q.y()) &&
          a.x() + (q.y() - a.y()) / (b.y() - a.y()) * (b.x() - a.x()) > q.x())
        in = !in;
    }
  return in;
}
double dist_to_outline(const bbw::Shape2D& s, Eigen::Vector2d q) {
  double d = INFINITY;
  for (const auto& L : s.loops)
    for (Eigen::Index i = 0; i < L.rows(); ++i)
      d = std::min(d, seg_dist(q, L.row(i), L.row((i + 1) % L.rows())));
  return d;
}

double min_angle(const Eigen::MatrixXd& V, const Eigen::Vector3i& t) {
  double m = 180;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector2d a = V.row(t[k]), b = V.row(t[(k + 1) % 3]), c = V.row(t[(k + 2) % 3]);
    const Eigen::Vector2d u = b - a, w = c - a;
    m = std::min(m, std::atan2(std::abs(u.x() * w.y() - u.y() * w.x()), u.dot(w)) * 180 / kPi);
  }
  return m;
}

double signed_area(const Eigen::MatrixXd& V, const Eigen::Vector3i& t) {
  const Eigen::Vector2d a = V.row(t[0]), b = V.row(t[1]), c = V.row(t[2]);
  return 0.5 * ((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x());
}

// Total length of mesh edges lying on segment a-b (within tol): equals |b - a| exactly when
// the segment is a union of mesh edges.
double covered_length(const bbw::Domain& d, Eigen::Vector2d a, Eigen::Vector2d b, double tol) {
  std::map<std::pair<int, int>, double> edges;
  for (Eigen::Index f = 0; f < d.T.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int u = d.T(f, k), v = d.T(f, (k + 1) % 3);
      const Eigen::Vector2d pu = d.V.row(u), pv = d.V.row(v);
      if (seg_dist(pu, a, b) <= tol && seg_dist(pv, a, b) <= tol)
        edges[std::minmax(u, v)] = (pu - pv).norm();
    }
  double s = 0;
  for (const auto& [e, l] : edges) s += l;
  return s;
}

int vertex_at(const Eigen::MatrixXd& V, Eigen::Vector2d p) {
  for (Eigen::Index v = 0; v < V.rows(); ++v)
    if (V(v, 0) == p.x() && V(v, 1) == p.y()) return static_cast<int>(v);
  return -1;
}

// The checks every meshed domain must pass, then the certified raw weights.
bbw::BbwResult check_and_solve(const bbw::Shape2D& shape, const bbw::MeshedDomain& md,
                               double min_angle_bound, bool cage_domain) {
  const auto& V = md.domain.V;
  const auto& T = md.domain.T;
  const auto& H = md.handles;
  EXPECT_EQ(md.report.method, "cdt2");
  EXPECT_EQ(md.report.vertices, V.rows());
  EXPECT_EQ(md.report.elements, T.rows());
  EXPECT_GT(md.report.seconds, 0.0);
  EXPECT_EQ(V.cols(), 2);
  EXPECT_EQ(H.C.cols(), 2);
  const double diag = (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();
  // Quality: counter-clockwise, no triangle under the angle bound (the inputs here have no
  // angle below 60 degrees except where noted by the caller).
  int below = 0;
  for (Eigen::Index f = 0; f < T.rows(); ++f) {
    const Eigen::Vector3i t = T.row(f);
    EXPECT_GT(signed_area(V, t), 0.0) << "triangle " << f;
    below += min_angle(V, t) < min_angle_bound - 1e-6;
  }
  EXPECT_EQ(below, 0);
  if (!cage_domain) {
    // No vertex outside the shape, every triangle's centroid inside it (holes empty).
    for (Eigen::Index v = 0; v < V.rows(); ++v) {
      const Eigen::Vector2d p = V.row(v);
      EXPECT_TRUE(inside(shape, p) || dist_to_outline(shape, p) <= 1e-9 * diag) << "vertex " << v;
    }
    for (Eigen::Index f = 0; f < T.rows(); ++f) {
      const Eigen::Vector2d c =
          (V.row(T(f, 0)) + V.row(T(f, 1)) + V.row(T(f, 2))).transpose() / 3.0;
      EXPECT_TRUE(inside(shape, c)) << "triangle " << f << " centroid " << c.transpose();
    }
  }
  // Handle vertices are domain vertices, exactly; bones are unions of edges.
  for (Eigen::Index i = 0; i < H.C.rows(); ++i)
    EXPECT_GE(vertex_at(V, H.C.row(i)), 0) << "handle vertex " << i;
  for (Eigen::Index i = 0; i < H.BE.rows(); ++i) {
    const Eigen::Vector2d a = H.C.row(H.BE(i, 0)), b = H.C.row(H.BE(i, 1));
    EXPECT_NEAR(covered_length(md.domain, a, b, 1e-9 * diag), (b - a).norm(), 1e-9 * diag)
        << "bone " << i;
  }
  for (Eigen::Index i = 0; i < H.CE.rows(); ++i) {
    const Eigen::Vector2d a = H.C.row(H.CE(i, 0)), b = H.C.row(H.CE(i, 1));
    EXPECT_NEAR(covered_length(md.domain, a, b, 1e-9 * diag), (b - a).norm(), 1e-9 * diag)
        << "cage edge " << i;
  }

  // Certified raw weights.
  const bbw::BoundaryConditions bc = bbw::boundary_conditions(V, T, H);
  bbw::BbwOptions opt;
  opt.normalize = bbw::Normalize::none;
  const bbw::BbwResult res = bbw::bbw(V, T, bc.b, bc.bc, opt);
  EXPECT_TRUE(res.ok()) << res.brief_report();
  EXPECT_EQ(static_cast<int>(res.handles.size()), H.num_weights());
  for (size_t j = 0; j < res.handles.size(); ++j) {
    EXPECT_EQ(res.handles[j].status, bbw::SolveStatus::converged)
        << H.describe(static_cast<int>(j));
    // Certified at the default stopping rule: the bound on max |w - w*|.
    EXPECT_LE(res.handles[j].error_bound, opt.accuracy) << H.describe(static_cast<int>(j));
  }
  EXPECT_GE(res.W.minCoeff(), -1e-12);
  EXPECT_LE(res.W.maxCoeff(), 1.0 + 1e-12);
  // Every domain vertex on a bone (but a joint it shares with another bone) is at 1, and
  // there are more of them than the two joints (refinement split the bone).
  const int np = static_cast<int>(H.P.size());
  for (Eigen::Index i = 0; i < H.BE.rows(); ++i) {
    const Eigen::Vector2d a = H.C.row(H.BE(i, 0)), b = H.C.row(H.BE(i, 1));
    int on = 0;
    for (Eigen::Index v = 0; v < V.rows(); ++v) {
      const Eigen::Vector2d p = V.row(v);
      if (seg_dist(p, a, b) > 1e-9 * diag) continue;
      bool shared = false;
      for (Eigen::Index k = 0; k < H.BE.rows(); ++k)
        if (k != i)
          for (int e = 0; e < 2; ++e)
            shared = shared || (p - Eigen::Vector2d(H.C.row(H.BE(k, e)))).norm() <= 1e-9 * diag;
      if (shared) continue;
      ++on;
      EXPECT_EQ(res.W(v, np + i), 1.0) << "bone " << i << " vertex " << v;
    }
    EXPECT_GE(on, 3) << "bone " << i;
  }
  return res;
}

// Pictures: the mesh, then a few weights (y flipped: shapes are y down, pictures y up).
void write_picture(const bbw::MeshedDomain& md, const bbw::BbwResult& res,
                   const std::vector<int>& columns, const std::string& path) {
  Eigen::MatrixXd V = md.domain.V;
  V.col(1) *= -1;
  std::vector<bbw::Image> tiles = {bbw::render_wireframe(V, md.domain.T, 320)};
  std::vector<std::string> labels = {"mesh: " + std::to_string(md.domain.T.rows()) + " triangles"};
  for (int j : columns) {
    tiles.push_back(bbw::render_scalar(V, md.domain.T, res.W.col(j), 320));
    labels.push_back(md.handles.describe(j));
  }
  bbw::write_png(path, bbw::contact_sheet(tiles, labels, 4));
  EXPECT_GT(fs::file_size(path), 1000u);
}

const char* kFrameWithHole =
    "<?xml version=\"1.0\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"200\" "
    "height=\"100\">\n  <path d=\"M0 0 H200 V100 H0 Z\"/>\n"
    "  <circle cx=\"150\" cy=\"50\" r=\"20\"/>\n</svg>\n";

TEST(Mesh2d, SvgWithHoleGivesCertifiedWeights) {
  const bbw::Shape2D shape = bbw::read_svg_shape(write_text("frame.svg", kFrameWithHole), 0.1);
  ASSERT_EQ(shape.loops.size(), 2u);
  // Points (one a hair from the left edge: snapped into it, one exactly on the bottom
  // edge), a bone chain, a closed cage inside the shape and an open cage.
  const bbw::Handles H = make_handles({{1e-12, 20},
                                       {40, 100},
                                       {50, 50},
                                       {80, 50},
                                       {110, 50},
                                       {175, 75},
                                       {195, 75},
                                       {195, 95},
                                       {175, 95},
                                       {60, 10},
                                       {100, 10},
                                       {140, 10}},
                                      {0, 1, 5, 6, 7, 8, 9, 10, 11}, {{2, 3}, {3, 4}},
                                      {{5, 6}, {6, 7}, {7, 8}, {8, 5}, {9, 10}, {10, 11}});
  bbw::MeshingOptions opt;
  opt.min_angle = 25;
  opt.target_elements = 1500;
  const bbw::MeshedDomain md = bbw::mesh_shape_2d(shape, H, opt);
  EXPECT_NEAR(md.domain.T.rows(), 1500, 0.25 * 1500);
  std::string notes;
  for (const auto& n : md.report.notes) notes += n + "\n";
  EXPECT_NE(notes.find("2 loops (1 hole)"), std::string::npos) << notes;
  EXPECT_NE(notes.find("snapped 1 handle"), std::string::npos) << notes;
  const bbw::BbwResult res = check_and_solve(shape, md, 25, false);
  // Cage corners are point handles: 1 on their own weight.
  const int v = vertex_at(md.domain.V, Eigen::Vector2d(175, 75));
  ASSERT_GE(v, 0);
  EXPECT_EQ(res.W(v, 2), 1.0);  // cage corner 5 is point handle 2
  const std::string pic = (temp_dir() / "mesh2d-svg.png").string();
  write_picture(md, res, {0, 2, 8, 9, 10}, pic);
  if (const char* fig = std::getenv("BBW_MESH2D_FIGURE"))
    write_picture(md, res, {0, 2, 8, 9, 10}, fig);
}

// An RGBA image: transparent background, an opaque body (ellipse) with an arm.
std::string write_blob_png(const std::string& path, int* opaque) {
  const int w = 120, h = 80;
  bbw::Image im;  // RGB: the background is the top-left pixel's colour
  im.width = w;
  im.height = h;
  im.rgb.assign(static_cast<size_t>(w) * h * 3, 250);
  *opaque = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double ex = (x + 0.5 - 55) / 40, ey = (y + 0.5 - 40) / 25;
      const bool in = ex * ex + ey * ey < 1 || (x >= 90 && x < 112 && y >= 34 && y < 46);
      if (!in) continue;
      ++*opaque;
      unsigned char* p = &im.rgb[(static_cast<size_t>(y) * w + x) * 3];
      p[0] = 200, p[1] = 60, p[2] = 20;
    }
  bbw::write_png(path, im);
  return path;
}

TEST(Mesh2d, PngInsideEnclosingCageGivesCertifiedWeights) {
  int opaque = 0;
  const std::string png = write_blob_png((temp_dir() / "blob.png").string(), &opaque);
  const bbw::Shape2D shape = bbw::read_png_shape(png, 0.5);
  ASSERT_EQ(shape.loops.size(), 1u);
  // Points, a bone chain into the arm, and a closed cage around the whole image: the
  // domain is the cage's interior, with the outline embedded.
  const bbw::Handles H =
      make_handles({{30, 40},
                    {55, 25},
                    {60, 40},
                    {80, 40},
                    {105, 40},
                    {-10, -10},
                    {130, -10},
                    {130, 90},
                    {-10, 90}},
                   {0, 1, 5, 6, 7, 8}, {{2, 3}, {3, 4}}, {{5, 6}, {6, 7}, {7, 8}, {8, 5}});
  bbw::MeshingOptions opt;
  opt.min_angle = 25;
  opt.target_elements = 1200;
  const bbw::MeshedDomain md = bbw::mesh_shape_2d(shape, H, opt);
  EXPECT_NE(md.report.reason.find("cage"), std::string::npos) << md.report.reason;
  double area = 0;
  for (Eigen::Index f = 0; f < md.domain.T.rows(); ++f)
    area += signed_area(md.domain.V, md.domain.T.row(f));
  EXPECT_NEAR(area, 140.0 * 100.0, 1e-6);  // the cage's interior
  // The outline is embedded: each of its segments is a union of mesh edges.
  const auto& L = shape.loops[0];
  for (Eigen::Index i = 0; i < L.rows(); ++i) {
    const Eigen::Vector2d a = L.row(i), b = L.row((i + 1) % L.rows());
    EXPECT_NEAR(covered_length(md.domain, a, b, 1e-9), (b - a).norm(), 1e-9)
        << "outline segment " << i;
  }
  // Small angles between outline segments of the simplified contour may force smaller
  // triangles; here the contour has none under 60 degrees except at the arm's corners
  // (90), so the bound holds everywhere.
  const bbw::BbwResult res = check_and_solve(shape, md, 25, true);
  write_picture(md, res, {0, 2, 6, 7}, (temp_dir() / "mesh2d-png.png").string());
}

TEST(Mesh2d, PngShapeWithoutCageKeepsOnlyOpaquePixels) {
  int opaque = 0;
  const std::string png = write_blob_png((temp_dir() / "blob.png").string(), &opaque);
  const bbw::Shape2D shape = bbw::read_png_shape(png, 0.5);
  const bbw::Handles H =
      make_handles({{30, 40}, {60, 40}, {80, 40}, {105, 40}}, {0}, {{1, 2}, {2, 3}}, {});
  bbw::MeshingOptions opt;
  opt.target_elements = 800;
  const bbw::MeshedDomain md = bbw::mesh_shape_2d(shape, H, opt);
  double area = 0;
  for (Eigen::Index f = 0; f < md.domain.T.rows(); ++f)
    area += signed_area(md.domain.V, md.domain.T.row(f));
  EXPECT_NEAR(area, opaque, 0.03 * opaque);  // the pixel count, up to the simplification
  check_and_solve(shape, md, opt.min_angle, false);
}

TEST(Mesh2d, SizeAndAngleOptionsAreHonoured) {
  const bbw::Shape2D shape = bbw::read_svg_shape(write_text("frame.svg", kFrameWithHole), 0.1);
  const bbw::Handles H = make_handles({{20, 20}, {20, 80}}, {0, 1}, {}, {});
  for (int n : {400, 4000}) {
    bbw::MeshingOptions opt;
    opt.target_elements = n;
    const auto md = bbw::mesh_shape_2d(shape, H, opt);
    EXPECT_NEAR(md.domain.T.rows(), n, 0.25 * n) << n;
  }
  bbw::MeshingOptions opt;
  opt.max_area = 10.0;
  opt.min_angle = 32;
  const auto md = bbw::mesh_shape_2d(shape, H, opt);
  double worst = 0, smallest = 180;
  for (Eigen::Index f = 0; f < md.domain.T.rows(); ++f) {
    worst = std::max(worst, signed_area(md.domain.V, md.domain.T.row(f)));
    smallest = std::min(smallest, min_angle(md.domain.V, md.domain.T.row(f)));
  }
  EXPECT_LE(worst, 10.0);
  EXPECT_GE(md.domain.T.rows(), (200.0 * 100 - kPi * 400) / 10.0);
  EXPECT_GE(smallest, 32.0 - 1e-6);
  opt.min_angle = 40;
  EXPECT_THROW(bbw::mesh_shape_2d(shape, H, opt), bbw::InvalidInput);
  // Cancellation through the progress callback.
  bbw::MeshingOptions cancel;
  cancel.target_elements = 20000;
  cancel.progress = [](double, const char*) { return false; };
  EXPECT_THROW(bbw::mesh_shape_2d(shape, H, cancel), bbw::Cancelled);
}

void expect_invalid(const bbw::Shape2D& shape, const bbw::Handles& H,
                    const std::vector<std::string>& words) {
  try {
    bbw::mesh_shape_2d(shape, H, bbw::MeshingOptions{});
    ADD_FAILURE() << "no error";
  } catch (const bbw::InvalidInput& e) {
    for (const auto& w : words)
      EXPECT_NE(std::string(e.what()).find(w), std::string::npos) << e.what() << "\nmissing: " << w;
  }
}

TEST(Mesh2d, HandleOutsideTheShapeIsNamed) {
  const std::string path = write_text("frame.svg", kFrameWithHole);
  const bbw::Shape2D shape = bbw::read_svg_shape(path);
  // Point handle 1 sits in the hole; point handle 0 is fine.
  bbw::Handles H = make_handles({{20, 20}, {150, 50}}, {0, 1}, {}, {});
  H.names = {"ok", "in the hole"};
  expect_invalid(shape, H, {path, "point handle 1 ('in the hole')", "(150, 50)", "outside"});
  expect_invalid(shape, make_handles({{20, 20}, {-5, 50}}, {0, 1}, {}, {}),
                 {"point handle 1", "outside"});
}

TEST(Mesh2d, BoneCrossingTheBoundaryIsNamed) {
  const bbw::Shape2D shape = bbw::read_svg_shape(write_text("frame.svg", kFrameWithHole));
  // Both ends inside the shape, but the bone runs through the hole.
  expect_invalid(shape, make_handles({{20, 20}, {110, 50}, {190, 50}}, {0}, {{1, 2}}, {}),
                 {"bone 0", "leaves the shape"});
  // A bone sticking out of the outline.
  expect_invalid(shape, make_handles({{20, 20}, {100, 90}, {100, 110}}, {0}, {{1, 2}}, {}),
                 {"bone 0", "leaves"});
  // A cage edge crossing the hole.
  expect_invalid(shape, make_handles({{110, 20}, {190, 80}}, {0, 1}, {}, {{0, 1}}),
                 {"cage edge 0", "leaves"});
  // A bone along the boundary is fine (touching is not leaving).
  const auto md = bbw::mesh_shape_2d(
      shape, make_handles({{20, 20}, {0, 10}, {0, 90}}, {0}, {{1, 2}}, {}), bbw::MeshingOptions{});
  EXPECT_GT(md.domain.T.rows(), 0);
}

TEST(Mesh2d, UntouchedComponentIsNamed) {
  const std::string path =
      write_text("two.svg",
                 "<svg><rect x=\"0\" y=\"0\" width=\"50\" height=\"50\"/>\n<rect x=\"100\" y=\"0\" "
                 "width=\"50\" height=\"50\"/></svg>");
  const bbw::Shape2D shape = bbw::read_svg_shape(path);
  expect_invalid(shape, make_handles({{10, 10}, {20, 20}, {40, 40}}, {0}, {{1, 2}}, {}),
                 {path, "component", "loop 1", "touches no handle"});
  // With a handle in each part, it meshes into two components.
  const auto md = bbw::mesh_shape_2d(shape, make_handles({{10, 10}, {120, 20}}, {0, 1}, {}, {}),
                                     bbw::MeshingOptions{});
  EXPECT_GT(md.domain.T.rows(), 0);
}

}  // namespace
