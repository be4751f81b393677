// Geometry that breaks naive code, through the library and `bbw weights`: each case either
// fails with a clear error (exit 2, naming the file and the element, handle or component,
// nothing written) or has a documented result that is checked here (docs/robustness.md).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "bbw/boundary_conditions.hpp"
#include "bbw/error.hpp"
#include "bbw/io.hpp"
#include "bbw/mesh.hpp"
#include "bbw/skinning.hpp"
#include "bbw/weights.hpp"
#include "robustness/robust_util.hpp"

namespace bbw::robust {
namespace {

namespace fs = std::filesystem;

Handles points(const Eigen::MatrixXd& C) {
  Handles H;
  H.C = C;
  H.P = Eigen::VectorXi::LinSpaced(C.rows(), 0, static_cast<int>(C.rows()) - 1);
  return H;
}

BbwResult solve(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T, const Handles& H,
                Normalize normalize = Normalize::none) {
  const BoundaryConditions bc = boundary_conditions(V, T, H);
  BbwOptions opt;
  opt.normalize = normalize;
  opt.threads = 2;
  BbwResult r = bbw(V, T, bc.b, bc.bc, opt);
  EXPECT_TRUE(r.ok()) << r.brief_report();
  return r;
}

// Three point handles on the unit square (times s): two corners and a side's corner.
Eigen::MatrixXd square_points(double s = 1.0) {
  Eigen::MatrixXd C(3, 2);
  C << 0, 0, s, s, s, 0;
  return C;
}

// `bbw weights` on files written into a scratch folder.
class RobustGeometry : public ::testing::Test {
 protected:
  std::string write(const std::string& name, const std::string& text) {
    return dir_.write(name, text);
  }
  // Runs `bbw weights DOMAIN HANDLES -o W.dmat extra`.
  CliRun weights(const std::string& domain, const std::string& handles,
                 const std::string& extra = "") {
    return run_cli("weights " + q(domain) + " " + q(handles) + " -o " + q(out()) + " " + extra,
                   dir_.path() / "run");
  }
  // Checks a run failed with exit 2, its message naming every part, and wrote nothing.
  void expect_refused(const CliRun& r, std::initializer_list<std::string> parts) {
    EXPECT_EQ(r.code, 2) << r.describe();
    EXPECT_FALSE(r.signalled) << r.describe();
    for (const std::string& p : parts)
      EXPECT_NE(r.err.find(p), std::string::npos) << "stderr lacks \"" << p << "\": " << r.err;
    EXPECT_FALSE(fs::exists(out()));
    for (const std::string& name : entries(dir_.path()))
      EXPECT_EQ(name.find(".tmp"), std::string::npos) << "left behind: " << name;
  }
  std::string out() const { return dir_.file("W.dmat"); }
  TempDir dir_;
};

TEST_F(RobustGeometry, ZeroAreaTriangleIsNamed) {
  const Grid g = grid(5);
  Eigen::MatrixXi F(g.F.rows() + 1, 3);
  F << g.F, 0, 1, 2;  // vertices 0, 1, 2 lie on the bottom edge
  EXPECT_INVALID_INPUT(validate_domain({g.V, F}, "d.obj"), "d.obj",
                       "triangle 32 (vertices 0, 1, 2) is degenerate: area 0");
  const std::string d = write("flat.obj", obj_text(g.V, F));
  const std::string h = write("h.tgf", tgf_text(square_points()));
  expect_refused(weights(d, h), {d, "triangle 32 (vertices 0, 1, 2) is degenerate"});
}

TEST_F(RobustGeometry, ZeroVolumeTetIsNamed) {
  const Cube c = cube(3);
  Eigen::MatrixXi T(c.T.rows() + 1, 4);
  T << c.T, 0, 1, 2, 3;  // all four on the face z = 0
  EXPECT_INVALID_INPUT(validate_domain({c.V, T}, "d.mesh"), "d.mesh",
                       "tetrahedron 48 (vertices 0, 1, 2, 3) is degenerate: volume 0");
  const std::string d = write("flat.mesh", medit_text(c.V, T));
  Eigen::MatrixXd C(2, 3);
  C << 0, 0, 0, 1, 1, 1;
  const std::string h = write("h.tgf", tgf_text(C));
  expect_refused(weights(d, h), {d, "tetrahedron 48 (vertices 0, 1, 2, 3) is degenerate"});
}

// Orientation is ignored (|det| in the operators): a mesh with half its tets inverted gives
// the same weights as the consistently oriented one.
TEST_F(RobustGeometry, InvertedTetsGiveTheSameWeights) {
  const Cube c = cube(4);
  Eigen::MatrixXi T = c.T;
  for (Eigen::Index t = 0; t < T.rows(); t += 2) std::swap(T(t, 2), T(t, 3));
  Eigen::MatrixXd C(3, 3);
  C << 0, 0, 0, 1, 1, 1, 1, 0, 0;
  const BbwResult a = solve(c.V, c.T, points(C)), b = solve(c.V, T, points(C));
  EXPECT_LT((a.W - b.W).cwiseAbs().maxCoeff(), 1e-12);

  const std::string d = write("inverted.mesh", medit_text(c.V, T));
  const CliRun r = weights(d, write("h.tgf", tgf_text(C)), "--normalize none");
  ASSERT_EQ(r.code, 0) << r.describe();
  EXPECT_LT((read_dmat(out()) - a.W).cwiseAbs().maxCoeff(), 1e-12);
}

TEST_F(RobustGeometry, UnreferencedVertexIsNamed) {
  const Grid g = grid(5);
  Eigen::MatrixXd V(g.V.rows() + 1, 2);
  V << g.V, 5, 5;
  EXPECT_INVALID_INPUT(validate_domain({V, g.F}, "d.obj"), "d.obj",
                       "vertex 25 at (5, 5) is used by no element (1 unreferenced");
  const std::string d = write("unref.obj", obj_text(V, g.F));
  expect_refused(weights(d, write("h.tgf", tgf_text(square_points()))),
                 {d, "vertex 25 at (5, 5) is used by no element"});
}

// A duplicate of a vertex (same position, used by other elements) is a distinct vertex; when
// a point handle sits there, both copies are fixed to its value.
TEST_F(RobustGeometry, DuplicateVerticesAtAHandleShareItsValue) {
  const Grid g = grid(5);
  Eigen::MatrixXd V(g.V.rows() + 1, 2);
  V << g.V, 0, 0;  // vertex 25 duplicates vertex 0 ...
  Eigen::MatrixXi F = g.F;
  F(0, 0) = 25;  // ... and replaces it in triangle 0 only
  const BoundaryConditions bc = boundary_conditions(V, F, points(square_points()));
  ASSERT_EQ(bc.b.size(), 4);
  EXPECT_EQ(bc.b(0), 0);
  EXPECT_EQ(bc.b(3), 25);
  EXPECT_EQ(bc.bc.row(0), bc.bc.row(3));
  const BbwResult r = solve(V, F, points(square_points()));
  EXPECT_EQ(r.W.row(0), r.W.row(25));

  const CliRun run =
      weights(write("dup.obj", obj_text(V, F)), write("h.tgf", tgf_text(square_points())));
  ASSERT_EQ(run.code, 0) << run.describe();
  const Eigen::MatrixXd W = read_dmat(out());
  ASSERT_EQ(W.rows(), 26);
  EXPECT_EQ(W.row(0), W.row(25));
}

// A seam of duplicated vertices that is not merged cuts the domain: weights do not cross it
// (each side is its own component, solved with the handles it holds).
TEST_F(RobustGeometry, UnmergedSeamCutsTheDomain) {
  const Grid g = grid(5);
  // Duplicate the column x = 0.5 (i = 2) for the triangles right of it.
  Eigen::MatrixXd V(g.V.rows() + 5, 2);
  V.topRows(g.V.rows()) = g.V;
  Eigen::MatrixXi F = g.F;
  for (int j = 0; j < 5; ++j) V.row(25 + j) = g.V.row(2 + 5 * j);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const double cx = (g.V(F(f, 0), 0) + g.V(F(f, 1), 0) + g.V(F(f, 2), 0)) / 3;
    if (cx < 0.5) continue;
    for (int k = 0; k < 3; ++k)
      if (F(f, k) % 5 == 2) F(f, k) = 25 + F(f, k) / 5;
  }
  Eigen::MatrixXd C(3, 2);
  C << 0, 0, 1, 1, 0.5, 0;  // left, right, and on the seam (fixes both copies)
  const BbwResult r = solve(V, F, points(C));
  // Handle 0's weight on the right side is 0 away from the seam copy of handle 2's vertex.
  EXPECT_NEAR(r.W(4, 0), 0.0, 1e-12);  // (1, 0), right side
  EXPECT_GT(r.W(5, 0), 0.1);           // (0, 0.25), left side
  // Across the seam, the two copies of (0.5, 0.5) differ.
  EXPECT_GT(std::abs(r.W(12, 0) - r.W(27, 0)), 0.05);
}

TEST_F(RobustGeometry, ComponentWithoutHandleIsNamedBeforeSolving) {
  const Grid g = grid(5);
  Eigen::MatrixXd V(50, 2);
  V << g.V, g.V.rowwise() + Eigen::RowVector2d(3, 0);
  Eigen::MatrixXi F(2 * g.F.rows(), 3);
  F << g.F, g.F.array() + 25;
  EXPECT_INVALID_INPUT(boundary_conditions(V, F, points(square_points())),
                       "connected component 2 of 2 of the domain (25 vertices from vertex 25, "
                       "bounding box (3, 0) to (4, 1)) touches no handle");
  const std::string d = write("two.obj", obj_text(V, F)),
                    h = write("h.tgf", tgf_text(square_points()));
  expect_refused(weights(d, h), {d, h, "connected component 2 of 2", "touches no handle"});
}

TEST_F(RobustGeometry, NonFiniteCoordinatesAreNamed) {
  const Grid g = grid(3);
  const std::string good = obj_text(g.V, g.F);
  for (const char* bad : {"nan", "inf", "-inf", "1e999"}) {
    SCOPED_TRACE(bad);
    std::string text = good;
    text.replace(text.find("v 0 0 0"), 7, std::string("v ") + bad + " 0 0");
    const std::string d = write("nonfinite.obj", text);
    EXPECT_PARSE_ERROR(read_domain(d), d, 1, "is not finite");
    expect_refused(weights(d, write("h.tgf", tgf_text(square_points()))),
                   {d + ":1: vertex 1: coordinate", "is not finite"});
  }
  // Handles too.
  const std::string h = write("nan.tgf", "1 0 0 0\n2 nan 1 0\n#\n#\n");
  EXPECT_PARSE_ERROR(read_handles(h), h, 2, "is not finite");
  // Arrays built in code.
  Eigen::MatrixXd V = g.V;
  V(4, 1) = NAN;
  EXPECT_INVALID_INPUT(validate_domain({V, g.F}, "code"), "vertex 4 has a NaN");
  EXPECT_INVALID_INPUT(boundary_conditions(V, g.F, points(square_points())), "NaN");
  Eigen::MatrixXd C = square_points();
  C(1, 0) = INFINITY;
  EXPECT_INVALID_INPUT(boundary_conditions(g.V, g.F, points(C)), "NaN or infinite");
}

// Weights depend on the shape only: the same mesh and handles scaled by 1e-12 and 1e12 give
// the same weights, in 2D and 3D, through the library and the command line.
TEST_F(RobustGeometry, WeightsAreScaleInvariant) {
  const Eigen::MatrixXd W1 = solve(grid(9).V, grid(9).F, points(square_points())).W;
  for (double s : {1e-12, 1e12}) {
    SCOPED_TRACE(s);
    const Grid g = grid(9, s);
    EXPECT_LT((solve(g.V, g.F, points(square_points(s))).W - W1).cwiseAbs().maxCoeff(), 1e-9);
    const CliRun r = weights(write("scaled.obj", obj_text(g.V, g.F)),
                             write("scaled.tgf", tgf_text(square_points(s))), "--normalize none");
    ASSERT_EQ(r.code, 0) << r.describe();
    EXPECT_LT((read_dmat(out()) - W1).cwiseAbs().maxCoeff(), 1e-9);
  }
  Eigen::MatrixXd C(3, 3);
  C << 0, 0, 0, 1, 1, 1, 1, 0, 0;
  const Cube c1 = cube(4);
  const Eigen::MatrixXd W3 = solve(c1.V, c1.T, points(C)).W;
  for (double s : {1e-12, 1e12}) {
    const Cube c = cube(4, s);
    EXPECT_LT((solve(c.V, c.T, points(C * s)).W - W3).cwiseAbs().maxCoeff(), 1e-9) << s;
  }
}

TEST_F(RobustGeometry, HandleOutsideTheDomainIsNamed) {
  const Grid g = grid(5);
  Eigen::MatrixXd C(2, 2);
  C << 0, 0, 5, 5;
  EXPECT_INVALID_INPUT(boundary_conditions(g.V, g.F, points(C)),
                       "point handle 1 at (5, 5) is not on the domain: the nearest vertex, 24");
  Handles bone;
  bone.C.resize(3, 2);
  bone.C << 0, 0, 2, 2, 3, 2;
  bone.P.resize(1);
  bone.P << 0;
  bone.BE.resize(1, 2);
  bone.BE << 1, 2;
  EXPECT_INVALID_INPUT(boundary_conditions(g.V, g.F, bone),
                       "bone 0 from (2, 2) to (3, 2): no domain vertex lies on it");
  const std::string h = write("out.tgf", tgf_text(C));
  expect_refused(weights(write("sq.obj", obj_text(g.V, g.F)), h),
                 {h, "point handle 1 at (5, 5) is not on the domain"});
}

TEST_F(RobustGeometry, CoincidentHandlesAreNamed) {
  const Grid g = grid(5);
  Eigen::MatrixXd C(3, 2);
  C << 0, 0, 0, 0, 1, 1;
  EXPECT_INVALID_INPUT(boundary_conditions(g.V, g.F, points(C)),
                       "point handle 0 has no vertex where its weight is 1", "coincident");
  const std::string h = write("same.tgf", tgf_text(C));
  expect_refused(weights(write("sq.obj", obj_text(g.V, g.F)), h), {h, "coincident handles"});
}

TEST_F(RobustGeometry, ZeroLengthBoneIsNamed) {
  const Grid g = grid(5);
  Eigen::MatrixXd C(3, 2);
  C << 0, 0, 0.5, 0.5, 0.5, 0.5;
  Eigen::MatrixXi BE(1, 2);
  BE << 1, 2;
  const std::string h = write("zero.tgf", tgf_text(C, BE));
  EXPECT_INVALID_INPUT(boundary_conditions(g.V, g.F, handles_for_dim(read_handles(h), 2, 0.0)),
                       "bone 0 has zero length: its joints 1 and 2 are both at (0.5, 0.5)");
  expect_refused(weights(write("sq.obj", obj_text(g.V, g.F)), h), {h, "bone 0 has zero length"});
}

// A bone that leaves the domain fixes the vertices on its inside part; the outside part
// constrains nothing (documented: the bone is clipped by the mesh).
TEST_F(RobustGeometry, BoneCrossingTheBoundaryFixesItsInsidePart) {
  const Grid g = grid(5);  // spacing 0.25
  Eigen::MatrixXd C(3, 2);
  C << 0, 0, 0.5, 0.5, 3, 0.5;
  Eigen::MatrixXi BE(1, 2);
  BE << 1, 2;
  const std::string h = write("cross.tgf", tgf_text(C, BE));
  const Handles H = handles_for_dim(read_handles(h), 2, 0.0);
  const BoundaryConditions bc = boundary_conditions(g.V, g.F, H);
  ASSERT_EQ(bc.b.size(), 4);  // the point, and (0.5, 0.5), (0.75, 0.5), (1, 0.5)
  EXPECT_EQ(bc.b(1), 12);
  EXPECT_EQ(bc.b(2), 13);
  EXPECT_EQ(bc.b(3), 14);
  const CliRun r = weights(write("sq.obj", obj_text(g.V, g.F)), h, "--normalize none");
  ASSERT_EQ(r.code, 0) << r.describe();
  const Eigen::MatrixXd W = read_dmat(out());
  for (int v : {12, 13, 14}) EXPECT_EQ(W(v, 1), 1.0) << v;
  EXPECT_GE(W.minCoeff(), 0.0);
  EXPECT_LE(W.maxCoeff(), 1.0);
}

// More handles than vertices cannot all get a vertex of their own: the first handle left
// without one is named. As many point handles as vertices fix every vertex: W = identity.
TEST_F(RobustGeometry, MoreHandlesThanVertices) {
  Eigen::MatrixXd V(4, 2);
  V << 0, 0, 1, 0, 1, 1, 0, 1;
  Eigen::MatrixXi F(2, 3);
  F << 0, 1, 2, 0, 2, 3;
  Eigen::MatrixXd C(5, 2);
  C << V, 0, 0;
  EXPECT_INVALID_INPUT(boundary_conditions(V, F, points(C)),
                       "point handle 0 has no vertex where its weight is 1");
  C.row(4) << 0.5, 0.5;
  EXPECT_INVALID_INPUT(boundary_conditions(V, F, points(C)), "point handle 4 at (0.5, 0.5)");
  const std::string h = write("five.tgf", tgf_text(C));
  expect_refused(weights(write("quad.obj", obj_text(V, F)), h), {h, "point handle 4"});

  const CliRun r = weights(dir_.file("quad.obj"), write("four.tgf", tgf_text(V)));
  ASSERT_EQ(r.code, 0) << r.describe();
  EXPECT_EQ(read_dmat(out()), Eigen::MatrixXd::Identity(4, 4));
}

TEST_F(RobustGeometry, DimensionMismatchIsNamed) {
  const Grid g = grid(5);
  const Cube c = cube(3);
  Eigen::MatrixXd C3(2, 3);
  C3 << 0, 0, 0, 1, 1, 1;
  // Library: arrays of different dimensions.
  EXPECT_INVALID_INPUT(boundary_conditions(g.V, g.F, points(C3)),
                       "handles are 3D but the domain is 2D");
  EXPECT_INVALID_INPUT(boundary_conditions(c.V, c.T, points(square_points())),
                       "handles are 2D but the domain is 3D");
  EXPECT_INVALID_INPUT(validate_domain({c.V, g.F}, "mixed"), "a 3D domain needs 4 vertices");
  // 3D handles off a planar domain.
  const std::string sq = write("sq.obj", obj_text(g.V, g.F));
  const std::string h3 = write("h3.tgf", tgf_text(C3));
  expect_refused(weights(sq, h3), {h3, sq, "point handle 1 lies at z = 1, off the planar domain"});
  // 2D handles (JSON) on a tet mesh.
  const std::string tets = write("cube.mesh", medit_text(c.V, c.T));
  const std::string h2 = write("h2.json", R"({"points": [[0, 0], [1, 1]]})");
  expect_refused(weights(tets, h2), {h2, "handles are 2D but the domain is 3D"});
  // A 3D surface where a 2D domain or a tet mesh is expected: `bbw weights` tetrahedralises
  // it, and a handle outside the solid is named.
  Eigen::MatrixXd V3(4, 3);
  V3 << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  Eigen::MatrixXi F3(4, 3);
  F3 << 0, 2, 1, 0, 1, 3, 1, 2, 3, 0, 3, 2;
  const std::string surf = write("tetra.obj", obj_text(V3, F3));
  expect_refused(weights(surf, h3),
                 {surf, h3, "point handle 0 at (0, 0, 0) lies outside the shape"});
  // A flat tet mesh (a 2D domain written as tets).
  Eigen::MatrixXd Vf(4, 3);
  Vf << 0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0;
  Eigen::MatrixXi Tf(1, 4);
  Tf << 0, 1, 2, 3;
  const std::string flat = write("flat.mesh", medit_text(Vf, Tf));
  expect_refused(weights(flat, h3), {flat, "tetrahedron 0", "degenerate"});
}

// Weights whose size does not match the mesh or the pose are refused by skinning.
TEST_F(RobustGeometry, WeightsSizeMismatchIsNamed) {
  const Grid g = grid(3);
  const Pose T(3, Eigen::Affine3d::Identity());
  const Eigen::MatrixXd W = Eigen::MatrixXd::Constant(9, 3, 1.0 / 3);
  EXPECT_LT((lbs(g.V, W, T) - g.V).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_THROW((void)lbs(g.V, W.topRows(8), T), InvalidInput);
}

}  // namespace
}  // namespace bbw::robust
