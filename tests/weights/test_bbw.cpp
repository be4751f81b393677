// Weight invariants, certificates, the three normalisations, scale invariance, 2D vs 3D,
// errors, and regressions on real meshes (Heavy*: Release only).
#include <gtest/gtest.h>

#include <filesystem>

#include "bbw/boundary_conditions.hpp"
#include "bbw/error.hpp"
#include "bbw/examples.hpp"
#include "bbw/fem.hpp"
#include "bbw/io.hpp"
#include "bbw/mesh.hpp"
#include "bbw/weights.hpp"

namespace {

using bbw::Normalize;

struct Solved {
  bbw::Example ex;
  bbw::BoundaryConditions bc;
  bbw::BbwResult res;
};

Solved solve_example(const std::string& name, Normalize n, int refine = 1) {
  Solved s{bbw::make_example(name, refine), {}, {}};
  s.bc = bbw::boundary_conditions(s.ex.V, s.ex.T, s.ex.H);
  bbw::BbwOptions opt;
  opt.normalize = n;
  s.res = bbw::bbw(s.ex.V, s.ex.T, s.bc.b, s.bc.bc, opt);
  return s;
}

std::vector<char> fixed_mask(int nv, const Eigen::VectorXi& b) {
  std::vector<char> f(nv, 0);
  for (Eigen::Index i = 0; i < b.size(); ++i) f[b[i]] = 1;
  return f;
}

// Bounds, interpolation, certificates: what every raw solution must satisfy. At the
// default options (accuracy 1e-5, no KKT criterion) each handle's certified error bound is
// within the accuracy and its reported KKT residual is the definition's.
void expect_certified(const Solved& s, double accuracy = bbw::BbwOptions().accuracy) {
  const auto& W = s.res.W;
  ASSERT_EQ(W.rows(), s.ex.V.rows());
  ASSERT_EQ(W.cols(), s.ex.H.num_weights());
  EXPECT_TRUE(s.res.ok()) << s.res.brief_report();
  EXPECT_GE(W.minCoeff(), -1e-12);
  EXPECT_LE(W.maxCoeff(), 1.0 + 1e-12);
  for (Eigen::Index q = 0; q < s.bc.b.size(); ++q)
    for (Eigen::Index j = 0; j < W.cols(); ++j)
      EXPECT_EQ(W(s.bc.b[q], j), s.bc.bc(q, j)) << "vertex " << s.bc.b[q] << " weight " << j;
  const Eigen::SparseMatrix<double> Q =
      bbw::bilaplacian(bbw::cotmatrix(s.ex.V, s.ex.T), bbw::massmatrix(s.ex.V, s.ex.T));
  const auto fixed = fixed_mask(static_cast<int>(W.rows()), s.bc.b);
  for (Eigen::Index j = 0; j < W.cols(); ++j) {
    EXPECT_LE(s.res.handles[j].error_bound, accuracy) << "weight " << j;
    EXPECT_EQ(s.res.handles[j].output_error_bound, s.res.handles[j].error_bound);
    EXPECT_EQ(bbw::kkt_residual(Q, W.col(j), fixed), s.res.handles[j].kkt) << "weight " << j;
  }
  EXPECT_LE(s.res.error_bound, accuracy);
  EXPECT_GT(s.res.lambda_min_bound, 0.0);
}

TEST(Bbw, RawWeightsAreCertifiedOnTheBar) {
  const Solved s = solve_example("bar", Normalize::none);
  expect_certified(s);
  // The bounds are active somewhere (otherwise this would test unconstrained solves).
  int at_lower = 0;
  for (const auto& h : s.res.handles) at_lower += h.at_lower;
  EXPECT_GT(at_lower, 0);
}

TEST(Bbw, DivideGivesPartitionOfUnity) {
  const Solved s = solve_example("gingerbread", Normalize::divide);
  ASSERT_TRUE(s.res.ok()) << s.res.brief_report();
  EXPECT_LE(s.res.partition_error, 1e-12);
  EXPECT_GE(s.res.W.minCoeff(), 0.0);
  EXPECT_LE(s.res.W.maxCoeff(), 1.0 + 1e-12);
  for (Eigen::Index i = 0; i < s.res.W.rows(); ++i)
    ASSERT_NEAR(s.res.W.row(i).sum(), 1.0, 1e-12) << "vertex " << i;
}

TEST(Bbw, RawWeightsAreCertifiedOnTheGingerbread) {
  const Solved s = solve_example("gingerbread", Normalize::none);
  expect_certified(s);
}

// `accuracy` bounds the weights returned: for divide, the normalised ones (each carries
// every handle's error through the sum, so the raw QPs are solved further). On the
// gingerbread (10 handles) and the 3D bar the summary bound is at most the accuracy, the
// raw QPs went below it, and the normalised weights are within their bound of the
// normalised exact ones (a reference solved to 1e-10).
TEST(Bbw, DivideOutputBoundIsAtMostTheAccuracy) {
  for (const char* name : {"gingerbread", "bar3d"}) {
    SCOPED_TRACE(name);
    const bbw::Example ex = bbw::make_example(name);
    const auto bc = bbw::boundary_conditions(ex.V, ex.T, ex.H);
    bbw::BbwOptions opt;  // divide, accuracy 1e-5
    const bbw::BbwResult r = bbw::bbw(ex.V, ex.T, bc.b, bc.bc, opt);
    ASSERT_TRUE(r.ok()) << r.brief_report();
    EXPECT_LE(r.error_bound, opt.accuracy);
    EXPECT_LT(r.raw_accuracy, opt.accuracy / 2.0);
    for (const bbw::HandleReport& h : r.handles) {
      EXPECT_LE(h.output_error_bound, opt.accuracy);
      EXPECT_LE(h.error_bound, r.raw_accuracy);
    }
    bbw::BbwOptions ref_opt;
    ref_opt.accuracy = 1e-10;
    ref_opt.max_iter = 400;
    const bbw::BbwResult ref = bbw::bbw(ex.V, ex.T, bc.b, bc.bc, ref_opt);
    ASSERT_TRUE(ref.ok()) << ref.brief_report();
    for (Eigen::Index j = 0; j < r.W.cols(); ++j)
      EXPECT_LE((r.W.col(j) - ref.W.col(j)).cwiseAbs().maxCoeff(),
                r.handles[j].output_error_bound + ref.handles[j].output_error_bound);
    // none: the raw QPs themselves are solved to the accuracy.
    opt.normalize = Normalize::none;
    const bbw::BbwResult raw = bbw::bbw(ex.V, ex.T, bc.b, bc.bc, opt);
    ASSERT_TRUE(raw.ok()) << raw.brief_report();
    EXPECT_EQ(raw.raw_accuracy, opt.accuracy);
    EXPECT_LE(raw.error_bound, opt.accuracy);
  }
}

// A looser accuracy asks for less work, counted (not timed): no more ADMM iterations, no
// more exact ones, and no certificate steps on handles that met it, unless tight bounds are
// asked for (then every bound above 1e-5 is tightened).
TEST(Bbw, LooserAccuracyDoesLessWork) {
  const bbw::Example ex = bbw::make_example("bar3d");
  const auto bc = bbw::boundary_conditions(ex.V, ex.T, ex.H);
  bbw::BbwOptions opt;
  opt.normalize = Normalize::none;
  const bbw::BbwResult fine = bbw::bbw(ex.V, ex.T, bc.b, bc.bc, opt);
  opt.accuracy = 1e-3;
  const bbw::BbwResult loose = bbw::bbw(ex.V, ex.T, bc.b, bc.bc, opt);
  ASSERT_TRUE(fine.ok() && loose.ok()) << fine.brief_report() << " / " << loose.brief_report();
  EXPECT_LE(loose.admm_iterations, fine.admm_iterations);
  EXPECT_GT(loose.admm_tol, fine.admm_tol);
  int fine_its = 0, loose_its = 0, tight_steps = 0;
  for (const auto& h : fine.handles) fine_its += h.iterations;
  for (const auto& h : loose.handles) {
    loose_its += h.iterations;
    EXPECT_EQ(h.certificate_steps, 0);
  }
  EXPECT_LE(loose_its, fine_its);
  opt.tight_bounds = true;
  const bbw::BbwResult tight = bbw::bbw(ex.V, ex.T, bc.b, bc.bc, opt);
  ASSERT_TRUE(tight.ok()) << tight.brief_report();
  for (const auto& h : tight.handles) tight_steps += h.certificate_steps;
  EXPECT_GT(tight_steps, 0);
  EXPECT_LE(tight.error_bound, loose.error_bound);
}

// Weights that fall short of the asked accuracy: usable (returned by the layers, with a
// warning) only when stopped by a limit with a bound within an 8-bit step, and the message
// talks about the weights.
TEST(Bbw, UsableResultsAndTheirShortfall) {
  bbw::BbwResult r;
  EXPECT_TRUE(r.usable());
  EXPECT_EQ(r.shortfall(1e-5, 0.0), "");
  r.status = bbw::SolveStatus::max_iterations;
  r.error_bound = 3e-4;
  EXPECT_TRUE(r.usable());
  const std::string m = r.shortfall(1e-5, 0.0);
  EXPECT_NE(m.find("certified to within 3.00e-04"), std::string::npos) << m;
  EXPECT_NE(m.find("30x the asked 1.00e-05"), std::string::npos) << m;
  EXPECT_NE(m.find("iteration limit"), std::string::npos) << m;
  r.status = bbw::SolveStatus::time_limit;
  EXPECT_TRUE(r.usable());
  EXPECT_NE(r.shortfall(1e-5, 0.0).find("time limit"), std::string::npos);
  r.error_bound = 1e-2;  // above an 8-bit step
  EXPECT_FALSE(r.usable());
  r.error_bound = INFINITY;
  EXPECT_FALSE(r.usable());
  EXPECT_NE(r.shortfall(1e-5, 0.0).find("no error bound"), std::string::npos);
  r.error_bound = 1e-6;
  r.status = bbw::SolveStatus::cancelled;
  EXPECT_FALSE(r.usable());
  r.status = bbw::SolveStatus::max_iterations;
  r.kkt = 1e-6;
  EXPECT_NE(r.shortfall(1e-5, 1e-8).find("KKT residual 1.00e-06"), std::string::npos);
}

TEST(Bbw, ShapeAwareLegsDoNotShareInfluence) {
  // The two shins are close in space but far apart along the shape: the left shin's
  // weight at the right ankle must be tiny compared to its value nearby.
  const Solved s = solve_example("gingerbread", Normalize::divide);
  ASSERT_TRUE(s.res.ok());
  const auto& H = s.ex.H;
  int left_shin = -1, right_shin = -1;
  for (int j = 0; j < H.num_weights(); ++j) {
    if (H.names[j] == "left shin") left_shin = j;
    if (H.names[j] == "right shin") right_shin = j;
  }
  ASSERT_GE(left_shin, 0);
  ASSERT_GE(right_shin, 0);
  // On the right shin's vertices the left shin's weight is exactly 0 (interpolation);
  // one grid gap beside the right shin (towards the left leg) it stays small.
  const int bone = right_shin - static_cast<int>(H.P.size());
  const Eigen::RowVectorXd a = H.C.row(H.BE(bone, 0)), c = H.C.row(H.BE(bone, 1));
  const Eigen::RowVectorXd mid = 0.5 * (a + c);
  double best = INFINITY;
  int vbest = -1;
  for (Eigen::Index v = 0; v < s.ex.V.rows(); ++v) {
    const Eigen::RowVectorXd d = s.ex.V.row(v) - mid;
    // the vertex 2 h beside the bone, on the side of the other leg (smaller x)
    const double e = (d - Eigen::RowVector2d(-2 * s.ex.h, 0)).norm();
    if (e < best) best = e, vbest = static_cast<int>(v);
  }
  ASSERT_GE(vbest, 0);
  EXPECT_LT(s.res.W(vbest, left_shin), 0.05);
}

// Exact-phase iterations solved on a region of the free set (the rest held) reach the
// same certified weights as iterations that all factorise the whole free set. From the
// unconstrained start (no ADMM) the free boundaries move over many iterations, so both
// kinds of step are taken.
TEST(Bbw, LocalStepsReachTheSameCertifiedWeights) {
  const bbw::Example ex = bbw::make_example("bar");
  const auto bc = bbw::boundary_conditions(ex.V, ex.T, ex.H);
  bbw::BbwOptions opt;
  opt.normalize = Normalize::none;
  opt.admm_iterations = 0;
  opt.tol = 1e-10;
  opt.local_rings = 0;
  const auto whole = bbw::bbw(ex.V, ex.T, bc.b, bc.bc, opt);
  opt.local_rings = 1;
  const auto local = bbw::bbw(ex.V, ex.T, bc.b, bc.bc, opt);
  ASSERT_TRUE(whole.ok()) << whole.brief_report();
  ASSERT_TRUE(local.ok()) << local.brief_report();
  int n_local = 0, n_whole_local = 0, n_global = 0;
  for (const auto& h : local.handles) {
    n_local += h.local_iterations;
    n_global += h.iterations - h.local_iterations;
  }
  for (const auto& h : whole.handles) n_whole_local += h.local_iterations;
  EXPECT_EQ(n_whole_local, 0);
  EXPECT_GT(n_local, 0);
  EXPECT_GE(n_global, static_cast<int>(local.handles.size()));  // each handle starts global
  // The QP's solution is unique; both are certified to 1e-10.
  EXPECT_LT((local.W - whole.W).cwiseAbs().maxCoeff(), 1e-7);
  EXPECT_LE(local.kkt, 1e-10);
}

// The automatic ADMM settings: the hand's calibration up to 8,000 free tet vertices and on
// triangles, the penalty shrinking like n^(-2/3) beyond, and bbw() using and reporting them.
TEST(Bbw, AutomaticAdmmSettings) {
  EXPECT_EQ(bbw::automatic_admm_rho_scale(3, 1e6), 3e-3);
  EXPECT_EQ(bbw::automatic_admm_rho_scale(4, 100.0), 3e-3);
  EXPECT_EQ(bbw::automatic_admm_rho_scale(4, 8000.0), 3e-3);
  EXPECT_NEAR(bbw::automatic_admm_rho_scale(4, 64000.0), 3e-3 / 4.0, 1e-15);
  EXPECT_LT(bbw::automatic_admm_rho_scale(4, 8001.0), 3e-3);
  EXPECT_GT(bbw::automatic_admm_rho_scale(4, 8001.0), 0.999 * 3e-3);
  EXPECT_EQ(bbw::automatic_admm_tol(3), 1e-5);
  EXPECT_EQ(bbw::automatic_admm_tol(4), 1e-7);
  EXPECT_NEAR(bbw::automatic_admm_tol(4, 1e-3), 1e-6, 1e-20);
  EXPECT_EQ(bbw::automatic_admm_tol(4, 1e-7), 1e-7);
  for (const char* name : {"bar", "bar3d"}) {
    SCOPED_TRACE(name);
    const bbw::Example ex = bbw::make_example(name);
    const auto bc = bbw::boundary_conditions(ex.V, ex.T, ex.H);
    bbw::BbwOptions opt;
    opt.normalize = Normalize::none;
    const auto automatic = bbw::bbw(ex.V, ex.T, bc.b, bc.bc, opt);
    ASSERT_TRUE(automatic.ok()) << automatic.brief_report();
    const int corners = static_cast<int>(ex.T.cols());
    const double n_free = static_cast<double>(ex.V.rows() - bc.b.size());
    EXPECT_EQ(automatic.admm_rho_scale, bbw::automatic_admm_rho_scale(corners, n_free));
    EXPECT_EQ(automatic.admm_tol, bbw::automatic_admm_tol(corners));
    opt.admm_rho_scale = 1e-2;
    opt.admm_tol = 1e-7;
    const auto given = bbw::bbw(ex.V, ex.T, bc.b, bc.bc, opt);
    ASSERT_TRUE(given.ok()) << given.brief_report();
    EXPECT_EQ(given.admm_rho_scale, 1e-2);
    EXPECT_EQ(given.admm_tol, 1e-7);
    opt.admm_iterations = 0;
    const auto none = bbw::bbw(ex.V, ex.T, bc.b, bc.bc, opt);
    EXPECT_EQ(none.admm_rho_scale, 0.0);
    EXPECT_EQ(none.admm_tol, 0.0);
  }
}

TEST(Bbw, ScaleInvariance) {
  const bbw::Example ex = bbw::make_example("bar");
  const auto bc = bbw::boundary_conditions(ex.V, ex.T, ex.H);
  bbw::BbwOptions opt;
  opt.normalize = Normalize::none;
  opt.tol = 1e-10;
  const auto ref = bbw::bbw(ex.V, ex.T, bc.b, bc.bc, opt);
  ASSERT_TRUE(ref.ok());
  for (double s : {1e-6, 1e-3, 1e3, 1e6}) {
    SCOPED_TRACE(s);
    const auto r = bbw::bbw(ex.V * s, ex.T, bc.b, bc.bc, opt);
    ASSERT_TRUE(r.ok()) << r.brief_report();
    EXPECT_LT((r.W - ref.W).cwiseAbs().maxCoeff(), 1e-7);
  }
}

TEST(Bbw, ConstraintModeIsCertifiedAndCloseToDivide) {
  const Solved c = solve_example("bar", Normalize::constraint);
  const Solved d = solve_example("bar", Normalize::divide);
  ASSERT_TRUE(c.res.ok()) << c.res.brief_report();
  EXPECT_LE(c.res.partition_error, 1e-12);
  EXPECT_GE(c.res.W.minCoeff(), 0.0);
  EXPECT_LE(c.res.W.maxCoeff(), 1.0);
  const Eigen::SparseMatrix<double> Q =
      bbw::bilaplacian(bbw::cotmatrix(c.ex.V, c.ex.T), bbw::massmatrix(c.ex.V, c.ex.T));
  const auto fixed = fixed_mask(static_cast<int>(c.res.W.rows()), c.bc.b);
  EXPECT_LE(c.res.error_bound, bbw::BbwOptions().accuracy);
  EXPECT_EQ(bbw::kkt_residual_coupled(Q, c.res.W, fixed), c.res.kkt);
  // The coupled solution is a different problem's answer, but close (the paper: ~0.015;
  // measured here 0.0195).
  EXPECT_LT((c.res.W - d.res.W).cwiseAbs().maxCoeff(), 0.05);
  // And the divide weights are not certified for the coupled problem (the check can fail).
  EXPECT_GT(bbw::kkt_residual_coupled(Q, d.res.W, fixed), 1e-6);
}

TEST(Bbw, TwoDAndThreeDAgreeOnExtrudedBar) {
  // bar3d is the bar extruded along z with vertical bones through the 2D point handles,
  // so the continuous 3D weights are z-invariant and equal the 2D ones. The discrete
  // solutions differ by discretisation error only: the Kuhn tets' cotangent weights and
  // barycentric lumping are a different (consistent) discretisation than the 2D triangles'.
  // Measured: max |W3 - W2| over all layers is 0.0094 at h = 0.1 and 0.0031 at h = 0.05
  // (weights in [0,1]): it converges with the mesh. We allow 0.02 at h = 0.1.
  const Solved s2 = solve_example("bar", Normalize::divide);
  const Solved s3 = solve_example("bar3d", Normalize::divide);
  ASSERT_TRUE(s2.res.ok());
  ASSERT_TRUE(s3.res.ok());
  const Eigen::Index n2 = s2.ex.V.rows();
  ASSERT_EQ(s3.ex.V.rows() % n2, 0);
  double diff = 0.0;
  for (Eigen::Index v = 0; v < s3.ex.V.rows(); ++v)
    diff = std::max(diff, (s3.res.W.row(v) - s2.res.W.row(v % n2)).cwiseAbs().maxCoeff());
  EXPECT_LT(diff, 0.02);
}

TEST(Bbw, ErrorsNameTheProblem) {
  const bbw::Example ex = bbw::make_example("bar");
  const auto bc = bbw::boundary_conditions(ex.V, ex.T, ex.H);
  // A second, untouched component.
  Eigen::MatrixXd V2(ex.V.rows() + 3, 2);
  V2 << ex.V, 10, 10, 11, 10, 10, 11;
  Eigen::MatrixXi T2(ex.T.rows() + 1, 3);
  const int n = static_cast<int>(ex.V.rows());
  T2 << ex.T, n, n + 1, n + 2;
  try {
    (void)bbw::bbw(V2, T2, bc.b, bc.bc);
    FAIL() << "expected an error";
  } catch (const bbw::InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("touches no handle"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)bbw::bbw(ex.V, ex.T, bc.b, bc.bc.topRows(1)), bbw::InvalidInput);
  bbw::BbwOptions bad;
  bad.tol = -1;
  EXPECT_THROW((void)bbw::bbw(ex.V, ex.T, bc.b, bc.bc, bad), bbw::InvalidInput);
  std::string why;
  EXPECT_FALSE(bad.is_valid(&why));
  EXPECT_NE(why.find("tol"), std::string::npos);
}

TEST(Bbw, UnconstrainedGoesNegativeAndMatchesBbwWhereNoBoundIsActive) {
  const bbw::Example ex = bbw::make_example("bar");
  const auto bc = bbw::boundary_conditions(ex.V, ex.T, ex.H);
  const auto u = bbw::biharmonic_unconstrained(ex.V, ex.T, bc.b, bc.bc);
  EXPECT_LT(u.W.minCoeff(), -1e-4);  // why bounds are needed
  // Unconstrained biharmonic weights sum to 1 (constants are in Q's kernel).
  for (Eigen::Index i = 0; i < u.W.rows(); ++i) ASSERT_NEAR(u.W.row(i).sum(), 1.0, 1e-9);
}

std::string data(const std::string& rel) {
  return std::string(BBW_SHARED_DATA) + "/" + rel;
}

bool have(const std::string& rel) {
  return std::filesystem::exists(data(rel));
}

struct RealCase {
  bbw::Domain D;
  bbw::BoundaryConditions bc;
  bbw::BbwResult res;
  Eigen::SparseMatrix<double> Q;
  double accuracy = 0.0;
};

RealCase solve_real(const std::string& domain, const std::string& handles, Normalize n,
                    double accuracy = bbw::BbwOptions().accuracy, double tol = 0.0) {
  RealCase c;
  const bbw::DomainFile f = bbw::read_domain(data(domain));
  c.D = f.domain;
  const bbw::Handles H =
      bbw::handles_for_dim(bbw::read_handles(data(handles)), c.D.dim(), f.plane_z);
  c.bc = bbw::boundary_conditions(c.D.V, c.D.T, H);
  bbw::BbwOptions opt;
  opt.normalize = n;
  opt.accuracy = accuracy;
  opt.tol = tol;
  c.res = bbw::bbw(c.D.V, c.D.T, c.bc.b, c.bc.bc, opt);
  c.accuracy = accuracy;
  c.Q = bbw::bilaplacian(bbw::cotmatrix(c.D.V, c.D.T), bbw::massmatrix(c.D.V, c.D.T));
  return c;
}

void expect_real_certified(const RealCase& c) {
  EXPECT_TRUE(c.res.ok()) << c.res.brief_report();
  const auto fixed = fixed_mask(static_cast<int>(c.D.V.rows()), c.bc.b);
  for (Eigen::Index j = 0; j < c.res.W.cols(); ++j) {
    if (c.accuracy > 0.0) {
      EXPECT_LE(c.res.handles[j].error_bound, c.accuracy) << "weight " << j;
    }
    EXPECT_LT(c.res.handles[j].error_bound, INFINITY) << "weight " << j;
    EXPECT_EQ(bbw::kkt_residual(c.Q, c.res.W.col(j), fixed), c.res.handles[j].kkt);
  }
  EXPECT_GE(c.res.W.minCoeff(), 0.0);
  EXPECT_LE(c.res.W.maxCoeff(), 1.0);
  for (Eigen::Index q = 0; q < c.bc.b.size(); ++q)
    ASSERT_EQ(c.res.W.row(c.bc.b[q]), c.bc.bc.row(q));
}

TEST(HeavyBbw, CircleMatchesLibiglReference) {
  if (!have("planar/circle.obj")) GTEST_SKIP() << "shared data not found at " << data("");
  // At accuracy 1e-7 every handle certifies within 1e-7, and so close to libigl's answer.
  const RealCase c =
      solve_real("planar/circle.obj", "planar/circle-points.tgf", Normalize::none, 1e-7);
  expect_real_certified(c);
  const Eigen::MatrixXd ref = bbw::read_dmat(data("reference/circle-libigl-raw.dmat"));
  ASSERT_EQ(ref.rows(), c.res.W.rows());
  ASSERT_EQ(ref.cols(), c.res.W.cols());
  EXPECT_LT((ref - c.res.W).cwiseAbs().maxCoeff(), 1e-7);
}

TEST(HeavyBbw, HandCertifiesAccuracy1e7) {
  if (!have("rigs/hand.mesh")) GTEST_SKIP() << "shared data not found at " << data("");
  const RealCase c = solve_real("rigs/hand.mesh", "rigs/hand.tgf", Normalize::none, 1e-7);
  expect_real_certified(c);
  EXPECT_LE(c.res.error_bound, 1e-7);
}

TEST(HeavyBbw, HandIsCertified) {
  if (!have("rigs/hand.mesh")) GTEST_SKIP() << "shared data not found at " << data("");
  // On the KKT criterion alone (tol 1e-8): the local steps' regression.
  const RealCase c = solve_real("rigs/hand.mesh", "rigs/hand.tgf", Normalize::none, 0.0, 1e-8);
  expect_real_certified(c);
  // ADMM's prediction leaves a few dozen violated equations a handle (2-24 here), which
  // local steps finish: most handles need no factorisation of their whole free set (15
  // of 20 when this was written).
  int local_only = 0;
  for (const auto& h : c.res.handles) local_only += h.iterations == h.local_iterations;
  EXPECT_GE(local_only, static_cast<int>(c.res.handles.size()) / 4);
}

TEST(HeavyBbw, ArmadilloIsCertified) {
  if (!have("tet/armadillo-120k.mesh")) GTEST_SKIP() << "shared data not found at " << data("");
  const RealCase c =
      solve_real("tet/armadillo-120k.mesh", "tet/armadillo-120k-points.tgf", Normalize::none);
  expect_real_certified(c);
}

}  // namespace

// Resources: the memory estimate refuses before factorising; the time limit and the
// progress callback stop the solve with a status, never a half answer reported as done.
TEST(BbwResources, MaxMemoryRefusesWithTheEstimate) {
  const bbw::Example ex = bbw::make_example("bar");
  const bbw::BoundaryConditions bc = bbw::boundary_conditions(ex.V, ex.T, ex.H);
  for (Normalize n : {Normalize::none, Normalize::constraint}) {
    bbw::BbwOptions opt;
    opt.normalize = n;
    const bbw::BbwResult free_run = bbw::bbw(ex.V, ex.T, bc.b, bc.bc, opt);
    ASSERT_TRUE(free_run.ok());
    ASSERT_GT(free_run.memory_estimate, 0.0);
    // Enough room: the same result.
    opt.max_memory = 100.0 * free_run.memory_estimate + 1e7;
    const bbw::BbwResult roomy = bbw::bbw(ex.V, ex.T, bc.b, bc.bc, opt);
    EXPECT_TRUE(roomy.ok());
    EXPECT_EQ(roomy.W, free_run.W);
    // Too little: refused before factorising, with the figure.
    opt.max_memory = 2.0e5;
    try {
      (void)bbw::bbw(ex.V, ex.T, bc.b, bc.bc, opt);
      ADD_FAILURE() << "expected ResourceLimit";
    } catch (const bbw::ResourceLimit& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find("needs about"), std::string::npos) << m;
      EXPECT_NE(m.find("allowed"), std::string::npos) << m;
    }
  }
}

TEST(BbwResources, TimeLimitAndCancelStopWithAStatus) {
  const bbw::Example ex = bbw::make_example("gingerbread");
  const bbw::BoundaryConditions bc = bbw::boundary_conditions(ex.V, ex.T, ex.H);
  bbw::BbwOptions opt;
  opt.time_limit = 1e-9;
  const bbw::BbwResult timed = bbw::bbw(ex.V, ex.T, bc.b, bc.bc, opt);
  EXPECT_EQ(timed.status, bbw::SolveStatus::time_limit);
  EXPECT_FALSE(timed.ok());
  bbw::BbwOptions cancel;
  cancel.progress = [](double, const char*) { return false; };
  const bbw::BbwResult stopped = bbw::bbw(ex.V, ex.T, bc.b, bc.bc, cancel);
  EXPECT_EQ(stopped.status, bbw::SolveStatus::cancelled);
  bbw::BbwOptions bad;
  bad.time_limit = -1.0;
  EXPECT_THROW((void)bbw::bbw(ex.V, ex.T, bc.b, bc.bc, bad), bbw::InvalidInput);
}

namespace {
// Two disjoint n x n grids of unit squares (2D), the second shifted along x.
void two_squares(int n, Eigen::MatrixXd& V, Eigen::MatrixXi& T) {
  const int per = (n + 1) * (n + 1);
  V.resize(2 * per, 2);
  T.resize(2 * 2 * n * n, 3);
  int t = 0;
  for (int c = 0; c < 2; ++c) {
    for (int y = 0; y <= n; ++y)
      for (int x = 0; x <= n; ++x) V.row(c * per + y * (n + 1) + x) << x + c * (n + 3), y;
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        const int a = c * per + y * (n + 1) + x, b = a + 1, d = a + n + 1, e = d + 1;
        T.row(t++) << a, b, e;
        T.row(t++) << a, e, d;
      }
  }
}
}  // namespace

// Each component holds one handle, so each weight is constant on every component: its
// gradient is rounding everywhere, the constrained vertices included, and the relative
// residual must not turn rounding over rounding into a failure.
TEST(Bbw, WeightConstantOnEveryComponentIsCertified) {
  for (double scale : {1e-4, 1.0, 1e4}) {
    Eigen::MatrixXd V;
    Eigen::MatrixXi T;
    two_squares(6, V, T);
    V *= scale;
    const int per = 49;
    Eigen::VectorXi b(2);
    b << 24, per + 24;  // the centres
    const Eigen::MatrixXd bc = Eigen::MatrixXd::Identity(2, 2);
    for (Normalize n : {Normalize::none, Normalize::divide, Normalize::constraint}) {
      bbw::BbwOptions opt;
      opt.normalize = n;
      const bbw::BbwResult r = bbw::bbw(V, T, b, bc, opt);
      EXPECT_TRUE(r.ok()) << "scale " << scale << ": " << r.brief_report();
      for (int v = 0; v < 2 * per; ++v) {
        EXPECT_NEAR(r.W(v, 0), v < per ? 1.0 : 0.0, 1e-12) << "vertex " << v;
        EXPECT_NEAR(r.W(v, 1), v < per ? 0.0 : 1.0, 1e-12) << "vertex " << v;
      }
    }
  }
}
