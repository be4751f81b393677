// 3D domain meshing: TetGen on closed surfaces with the handles embedded, the robust
// winding-number path on messy ones, and the errors that come before any solve.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <filesystem>

#include "bbw/boundary_conditions.hpp"
#include "bbw/error.hpp"
#include "bbw/io.hpp"
#include "bbw/meshing.hpp"
#include "bbw/weights.hpp"
#include "meshing/mesh3d_test_util.hpp"

namespace {

using bbw::test3d::box_surface;
using bbw::test3d::tet_volume;

// Handles: point handles at `points`, then a bone chain through `joints`.
bbw::Handles make_handles(const std::vector<Eigen::Vector3d>& points,
                          const std::vector<Eigen::Vector3d>& joints) {
  bbw::Handles H;
  const int n = static_cast<int>(points.size() + joints.size());
  H.C.resize(n, 3);
  for (size_t i = 0; i < points.size(); ++i) H.C.row(static_cast<int>(i)) = points[i].transpose();
  for (size_t i = 0; i < joints.size(); ++i)
    H.C.row(static_cast<int>(points.size() + i)) = joints[i].transpose();
  H.P.resize(static_cast<int>(points.size()));
  for (int i = 0; i < H.P.size(); ++i) H.P(i) = i;
  const int nb = std::max(0, static_cast<int>(joints.size()) - 1);
  H.BE.resize(nb, 2);
  for (int b = 0; b < nb; ++b)
    H.BE.row(b) << static_cast<int>(points.size()) + b, static_cast<int>(points.size()) + b + 1;
  return H;
}

// Largest gap between consecutive domain vertices on segment [a, b] (ends included),
// relative to the mean length of the domain edges at the two vertices.
double max_relative_gap(const bbw::Domain& D, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                        double tol) {
  std::vector<std::pair<double, int>> on;
  const Eigen::Vector3d d = b - a;
  for (Eigen::Index v = 0; v < D.V.rows(); ++v) {
    const Eigen::Vector3d x = D.V.row(v).transpose();
    const double t = std::clamp((x - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
    if ((a + t * d - x).norm() <= tol) on.emplace_back(t, static_cast<int>(v));
  }
  std::sort(on.begin(), on.end());
  if (on.empty() || on.front().first > 0.0 || on.back().first < 1.0) return INFINITY;
  std::vector<double> sum(static_cast<size_t>(D.V.rows()), 0.0);
  std::vector<int> count(static_cast<size_t>(D.V.rows()), 0);
  for (Eigen::Index t = 0; t < D.T.rows(); ++t)
    for (int i = 0; i < 4; ++i)
      for (int j = i + 1; j < 4; ++j) {
        const double l = (D.V.row(D.T(t, i)) - D.V.row(D.T(t, j))).norm();
        for (const int v : {D.T(t, i), D.T(t, j)}) {
          sum[static_cast<size_t>(v)] += l;
          ++count[static_cast<size_t>(v)];
        }
      }
  double worst = 0.0;
  for (size_t k = 1; k < on.size(); ++k) {
    const int u = on[k - 1].second, v = on[k].second;
    const double local = (sum[static_cast<size_t>(u)] + sum[static_cast<size_t>(v)]) /
                         (count[static_cast<size_t>(u)] + count[static_cast<size_t>(v)]);
    worst = std::max(worst, (on[k].first - on[k - 1].first) * d.norm() / local);
  }
  return worst;
}

bool has_vertex(const bbw::Domain& D, const Eigen::Vector3d& p) {
  for (Eigen::Index v = 0; v < D.V.rows(); ++v)
    if (D.V.row(v).transpose() == p) return true;
  return false;
}

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const bbw::InvalidInput& e) {
    return e.what();
  }
  return "(no InvalidInput)";
}

TEST(Mesh3dTetgen, BoxWithPointsAndABoneChain) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  box_surface({0, 0, 0}, {2, 1, 1}, V, F);
  const bbw::Handles H = make_handles({{0.2, 0.5, 0.5}, {1.8, 0.5, 0.5}},
                                      {{0.4, 0.3, 0.3}, {1.0, 0.5, 0.6}, {1.6, 0.7, 0.4}});
  bbw::MeshingOptions opt;
  opt.target_elements = 3000;
  const bbw::MeshedDomain m = bbw::mesh_surface_3d(V, F, H, opt);
  EXPECT_EQ(m.report.method, "tetgen");
  EXPECT_EQ(m.report.elements, m.domain.T.rows());
  EXPECT_GT(m.domain.T.rows(), 1000);
  EXPECT_LT(m.domain.T.rows(), 9000);
  // The surface is kept (refined, never moved), so the volume is exact; every tet is positive.
  EXPECT_NEAR(tet_volume(m.domain.V, m.domain.T), 2.0, 1e-12);
  for (Eigen::Index t = 0; t < m.domain.T.rows(); ++t)
    ASSERT_GT(tet_volume(m.domain.V, m.domain.T.row(t)), 0.0) << t;
  for (Eigen::Index c = 0; c < H.C.rows(); ++c)
    EXPECT_TRUE(has_vertex(m.domain, H.C.row(c).transpose())) << c;
  for (Eigen::Index b = 0; b < H.BE.rows(); ++b)
    EXPECT_LE(max_relative_gap(m.domain, H.C.row(H.BE(b, 0)), H.C.row(H.BE(b, 1)), 1e-9), 1.0) << b;
  // Boundary conditions hold and the weights are certified.
  const bbw::BoundaryConditions bc = bbw::boundary_conditions(m.domain.V, m.domain.T, m.handles);
  bbw::BbwOptions bo;
  bo.normalize = bbw::Normalize::none;
  const bbw::BbwResult r = bbw::bbw(m.domain.V, m.domain.T, bc.b, bc.bc, bo);
  EXPECT_TRUE(r.ok()) << r.brief_report();
}

TEST(Mesh3dTetgen, InwardSurfaceIsFlippedAndSaysSo) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  box_surface({0, 0, 0}, {1, 1, 1}, V, F);
  F.col(1).swap(F.col(2));
  const bbw::MeshedDomain m = bbw::mesh_surface_3d(V, F, make_handles({{0.5, 0.5, 0.5}}, {}), {});
  EXPECT_EQ(m.report.method, "tetgen");
  ASSERT_FALSE(m.report.notes.empty());
  EXPECT_NE(m.report.notes[0].find("flipped"), std::string::npos);
  EXPECT_NEAR(tet_volume(m.domain.V, m.domain.T), 1.0, 1e-12);
}

TEST(Mesh3dErrors, HandleOutsideBoneLeavingAndLooseComponent) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  box_surface({0, 0, 0}, {1, 1, 1}, V, F);
  const std::string out = message_of([&] {
    bbw::mesh_surface_3d(V, F, make_handles({{0.5, 0.5, 0.5}, {1.5, 0.5, 0.5}}, {}), {});
  });
  EXPECT_NE(out.find("point handle 1"), std::string::npos) << out;
  EXPECT_NE(out.find("outside"), std::string::npos) << out;
  const std::string bone = message_of([&] {
    bbw::mesh_surface_3d(V, F,
                         make_handles({}, {{0.5, 0.5, 0.5}, {0.9, 0.5, 0.5}, {1.4, 0.5, 0.5}}), {});
  });
  EXPECT_NE(bone.find("bone 1"), std::string::npos) << bone;
  EXPECT_NE(bone.find("leaves"), std::string::npos) << bone;
  // Two disjoint boxes, a handle in the first only.
  Eigen::MatrixXd V2;
  Eigen::MatrixXi F2;
  box_surface({3, 0, 0}, {4, 1, 1}, V2, F2);
  bbw::test3d::append(V, F, V2, F2);
  const std::string loose = message_of([&] {
    bbw::mesh_surface_3d(V, F, make_handles({{0.5, 0.5, 0.5}}, {}), {});
  });
  // The component's centre (of its tets' centroids) is near the loose box's (3.5, 0.5, 0.5).
  EXPECT_NE(loose.find("tets around (3.5"), std::string::npos) << loose;
  EXPECT_NE(loose.find("touches no handle"), std::string::npos) << loose;
  // With a handle in each, both are meshed.
  const bbw::MeshedDomain m =
      bbw::mesh_surface_3d(V, F, make_handles({{0.5, 0.5, 0.5}, {3.5, 0.5, 0.5}}, {}), {});
  EXPECT_NEAR(tet_volume(m.domain.V, m.domain.T), 2.0, 1e-12);
}

TEST(Mesh3dErrors, ClipHandlesLeavesOutsideSamplesOutAndCountsThem) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  box_surface({0, 0, 0}, {1, 1, 1}, V, F);
  // Bone 1 leaves the box at x = 1; bone 0 is wholly inside.
  const bbw::Handles H = make_handles({}, {{0.5, 0.5, 0.5}, {0.9, 0.5, 0.5}, {1.4, 0.5, 0.5}});
  for (const bool robust : {false, true}) {
    bbw::MeshingOptions opt;
    opt.clip_handles = true;
    opt.force_robust = robust;
    opt.target_elements = 2000;
    const bbw::MeshedDomain m = bbw::mesh_surface_3d(V, F, H, opt);
    ASSERT_EQ(m.missing_samples.size(), 2);
    EXPECT_EQ(m.missing_samples(0), 0) << robust;
    EXPECT_GT(m.missing_samples(1), 0) << robust;
    EXPECT_GT(m.handle_samples(1), 0) << robust;
    // The outside piece constrains nothing; the inside one is covered.
    const bbw::BoundaryConditions bc = bbw::boundary_conditions(m.domain.V, m.domain.T, m.handles);
    for (Eigen::Index i = 0; i < bc.b.size(); ++i) EXPECT_LE(m.domain.V(bc.b(i), 0), 1.0 + 1e-12);
  }
}

TEST(Mesh3dRobust, OpenBoxTakesTheWindingNumberPathAndSaysWhy) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  box_surface({0, 0, 0}, {1, 1, 1}, V, F);
  // Remove the top (z = 1) face's two triangles: 4 boundary edges.
  Eigen::MatrixXi open(10, 3);
  open << F.topRows(2), F.bottomRows(8);
  bbw::MeshingOptions opt;
  opt.target_elements = 2000;
  const bbw::MeshedDomain m = bbw::mesh_surface_3d(
      V, open, make_handles({{0.3, 0.7, 0.5}}, {{0.2, 0.2, 0.2}, {0.8, 0.8, 0.4}}), opt);
  EXPECT_EQ(m.report.method, "winding-number");
  EXPECT_NE(m.report.reason.find("4 boundary edges"), std::string::npos) << m.report.reason;
  // Never the convex hull of a padded box: the kept volume is about the box's (the open
  // top's winding number is 1/2 at its centre, falling off above it).
  const double vol = tet_volume(m.domain.V, m.domain.T);
  EXPECT_GT(vol, 0.75);
  EXPECT_LT(vol, 1.25);
  const bbw::BoundaryConditions bc = bbw::boundary_conditions(m.domain.V, m.domain.T, m.handles);
  EXPECT_GT(bc.b.size(), 3);
}

TEST(Mesh3dRobust, SelfIntersectingUnionFallsBackFromTetgen) {
  Eigen::MatrixXd V, V2;
  Eigen::MatrixXi F, F2;
  box_surface({0, 0, 0}, {1, 1, 1}, V, F);
  box_surface({0.5, 0.25, 0.25}, {1.5, 0.75, 0.75}, V2, F2);
  bbw::test3d::append(V, F, V2, F2);
  bbw::MeshingOptions opt;
  opt.target_elements = 3000;
  const bbw::MeshedDomain m =
      bbw::mesh_surface_3d(V, F, make_handles({{0.2, 0.5, 0.5}, {1.3, 0.5, 0.5}}, {}), opt);
  EXPECT_EQ(m.report.method, "winding-number");
  EXPECT_NE(m.report.reason.find("TetGen"), std::string::npos) << m.report.reason;
  // The union's volume is 1 + 0.25 - 0.125 = 1.125, up to the tet-sized boundary layer.
  const double vol = tet_volume(m.domain.V, m.domain.T);
  EXPECT_GT(vol, 0.9);
  EXPECT_LT(vol, 1.35);
  // One component (the overlap joins the boxes), both handles are vertices.
  const bbw::BoundaryConditions bc = bbw::boundary_conditions(m.domain.V, m.domain.T, m.handles);
  bbw::BbwOptions bo;
  const bbw::BbwResult r = bbw::bbw(m.domain.V, m.domain.T, bc.b, bc.bc, bo);
  EXPECT_TRUE(r.ok()) << r.brief_report();
}

TEST(Mesh3dRobust, ForcedRobustOnAClosedBox) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  box_surface({0, 0, 0}, {1, 1, 1}, V, F);
  bbw::MeshingOptions opt;
  opt.force_robust = true;
  opt.target_elements = 2000;
  const bbw::MeshedDomain m = bbw::mesh_surface_3d(V, F, make_handles({{0.5, 0.5, 0.5}}, {}), opt);
  EXPECT_EQ(m.report.method, "winding-number");
  // The box's corners are domain vertices and the tets inside tile it: every centroid is
  // inside, and the volume is within a boundary layer of 1.
  const double vol = tet_volume(m.domain.V, m.domain.T);
  EXPECT_GT(vol, 0.8);
  EXPECT_LT(vol, 1.2);
}

// Three point handles inside a surface: grid points with winding number above 0.9, the
// first, then the farthest from the chosen ones.
bbw::Handles interior_handles(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  const Eigen::Vector3d lo = V.colwise().minCoeff(), hi = V.colwise().maxCoeff();
  constexpr int n = 24;
  Eigen::MatrixXd G(n * n * n, 3);
  for (int i = 0; i < n * n * n; ++i)
    G.row(i) = (lo + (hi - lo).cwiseProduct(Eigen::Vector3d(
                         (i % n + 0.5) / n, (i / n % n + 0.5) / n, (i / (n * n) + 0.5) / n)))
                   .transpose();
  const Eigen::VectorXd w = bbw::winding_number(V, F, G);
  std::vector<Eigen::Vector3d> in;
  // Clearly inside (|w| > 0.9; inward surfaces give -1), or for open surfaces (the beetle)
  // the points most inside, above the mesher's 1/2.
  const double wmax = w.cwiseAbs().maxCoeff();
  const double cut = wmax > 0.9 ? 0.9 : 0.5 + 0.5 * (wmax - 0.5);
  for (int i = 0; i < G.rows(); ++i)
    if (std::abs(w(i)) > cut) in.push_back(G.row(i).transpose());
  std::vector<Eigen::Vector3d> pick;
  if (in.empty()) return make_handles({}, {});
  pick.push_back(in[in.size() / 2]);
  while (pick.size() < 3 && pick.size() < in.size()) {
    double best = -1;
    Eigen::Vector3d far;
    for (const auto& p : in) {
      double d = INFINITY;
      for (const auto& q : pick) d = std::min(d, (p - q).norm());
      if (d > best) best = d, far = p;
    }
    pick.push_back(far);
  }
  return make_handles(pick, {});
}

void expect_weights(const bbw::MeshedDomain& m, const std::string& name) {
  const bbw::BoundaryConditions bc = bbw::boundary_conditions(m.domain.V, m.domain.T, m.handles);
  const bbw::BbwResult r = bbw::bbw(m.domain.V, m.domain.T, bc.b, bc.bc, {});
  EXPECT_TRUE(r.ok()) << name << ": " << r.brief_report();
  EXPECT_GE(r.W.minCoeff(), 0.0) << name;
  EXPECT_LE(r.W.maxCoeff(), 1.0 + 1e-12) << name;
  EXPECT_LE(r.partition_error, 1e-12) << name;
}

TEST(HeavyMesh3dSurfaces, EverySharedSurfaceYieldsWeights) {
  const std::string dir = std::string(BBW_SHARED_DATA) + "/surface";
  if (!std::filesystem::exists(dir)) GTEST_SKIP() << "no shared data at " << dir;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    const std::string name = entry.path().string();
    const bbw::TriMesh s = bbw::read_triangle_mesh(name);
    const bbw::Handles H = interior_handles(s.V, s.F);
    ASSERT_EQ(H.P.size(), 3) << name;
    bbw::MeshingOptions opt;
    opt.target_elements = 15000;
    const bbw::MeshedDomain m = bbw::mesh_surface_3d(s.V, s.F, H, opt);
    SCOPED_TRACE(name + ": " + m.report.method + " (" + m.report.reason + ")");
    EXPECT_GT(m.domain.T.rows(), 1000);
    expect_weights(m, name);
  }
}

TEST(HeavyMesh3dBad, EveryBadFileYieldsWeightsOrAClearError) {
  const std::string dir = std::string(BBW_SHARED_DATA) + "/bad";
  if (!std::filesystem::exists(dir)) GTEST_SKIP() << "no shared data at " << dir;
  int meshed = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    const std::string name = entry.path().string();
    bbw::TriMesh s;
    try {
      s = bbw::read_triangle_mesh(name);
    } catch (const bbw::Error& e) {
      EXPECT_FALSE(std::string(e.what()).empty());
      continue;
    }
    const bbw::Handles H = interior_handles(s.V, s.F);
    if (H.P.size() == 0) {
      // Nothing clearly inside (e.g. an open sheet): a handle at the mean vertex gives weights
      // through the robust path, or an error naming it.
      bbw::MeshingOptions small;
      small.target_elements = 5000;
      const bbw::Handles mean = make_handles({s.V.colwise().mean()}, {});
      try {
        const bbw::MeshedDomain m = bbw::mesh_surface_3d(s.V, s.F, mean, small);
        expect_weights(m, name);
      } catch (const bbw::InvalidInput& e) {
        EXPECT_NE(std::string(e.what()).find("point handle 0"), std::string::npos)
            << name << ": " << e.what();
      }
      continue;
    }
    bbw::MeshingOptions opt;
    opt.target_elements = 5000;
    try {
      const bbw::MeshedDomain m = bbw::mesh_surface_3d(s.V, s.F, H, opt);
      SCOPED_TRACE(name + ": " + m.report.method + " (" + m.report.reason + ")");
      expect_weights(m, name);
      ++meshed;
    } catch (const bbw::InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find("mesh_surface_3d: "), std::string::npos) << e.what();
    }
  }
  EXPECT_GE(meshed, 2);
}

// The arm: every bone is covered by domain vertices along its whole length.
TEST(HeavyMesh3dArm, BonesAreCoveredAlongTheirWholeLength) {
  const std::string data = BBW_SHARED_DATA;
  if (!std::filesystem::exists(data + "/rigs/arm.obj")) GTEST_SKIP() << "no shared data";
  const bbw::TriMesh s = bbw::read_triangle_mesh(data + "/rigs/arm.obj");
  const bbw::Handles H = bbw::read_handles(data + "/rigs/arm.tgf");
  const bbw::MeshedDomain m = bbw::mesh_surface_3d(s.V, s.F, H, {});
  EXPECT_EQ(m.report.method, "tetgen");
  const double diag = (s.V.colwise().maxCoeff() - s.V.colwise().minCoeff()).norm();
  ASSERT_EQ(H.BE.rows(), 4);
  for (Eigen::Index b = 0; b < H.BE.rows(); ++b)
    EXPECT_LE(max_relative_gap(m.domain, H.C.row(H.BE(b, 0)), H.C.row(H.BE(b, 1)), 1e-6 * diag),
              1.0)
        << "bone " << b;
}

}  // namespace
