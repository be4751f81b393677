// The certified weight-error bound (docs/certificate.md): on meshes small enough to solve
// to KKT 1e-13, solves stopped early (by accuracy, by the iteration cap) never report a
// bound below their true error. Where the error is above 1e-6 the ratio bound / error is
// printed and recorded as a test property, and for the solves stopped by an accuracy
// (`--normalize none`) it is at most 10 (docs/certificate.md lists the measured ranges).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "bbw/boundary_conditions.hpp"
#include "bbw/examples.hpp"
#include "bbw/weights.hpp"
#include "fem/test_meshes.hpp"

namespace {

using bbw::Normalize;

struct Case {
  std::string name;
  Eigen::MatrixXd V;
  Eigen::MatrixXi T;
  bbw::Handles H;
};

Case example_case(const std::string& name) {
  const bbw::Example ex = bbw::make_example(name);
  return {name, ex.V, ex.T, ex.H};
}

// A 2D grid with an open square cage (line constraints inside the shape) and a point.
Case cage_case() {
  const auto m = bbw::testing::grid_2d(24, 24);
  Case c{"cage2d", m.V, m.T, {}};
  c.H.C.resize(5, 2);
  c.H.C << 0.25, 0.25, 0.75, 0.25, 0.75, 0.75, 0.25, 0.75, 0.5, 0.5;
  c.H.P.resize(5);
  c.H.P << 0, 1, 2, 3, 4;
  c.H.CE.resize(3, 2);  // open: three sides of the square
  c.H.CE << 0, 1, 1, 2, 2, 3;
  return c;
}

// A cube of tets with three point handles.
Case cube_points_case() {
  const auto m = bbw::testing::cube_tets(8);
  Case c{"cube3d", m.V, m.T, {}};
  c.H.C.resize(3, 3);
  c.H.C << 0.25, 0.25, 0.25, 0.75, 0.5, 0.5, 0.25, 0.75, 0.75;
  c.H.P.resize(3);
  c.H.P << 0, 1, 2;
  return c;
}

// A cube of tets with a closed cage triangle (in z = 1/2) inside it and a point below it.
Case cube_cage_case() {
  const auto m = bbw::testing::cube_tets(6);
  Case c{"cage3d", m.V, m.T, {}};
  c.H.C.resize(4, 3);
  c.H.C << 1.0 / 6, 1.0 / 6, 0.5, 5.0 / 6, 1.0 / 6, 0.5, 0.5, 5.0 / 6, 0.5, 0.5, 0.5, 1.0 / 6;
  c.H.P.resize(4);
  c.H.P << 0, 1, 2, 3;
  c.H.CF.resize(1, 3);
  c.H.CF << 0, 1, 2;
  return c;
}

struct Stats {
  int checked = 0, above = 0;     // handles compared, with a true error above 1e-6
  std::vector<double> ratios[2];  // bound / error where the error > 1e-6: none, divide
  double worst_ratio = 0.0;
};

std::string summary(std::vector<double> r) {
  if (r.empty()) return "-";
  std::sort(r.begin(), r.end());
  char buf[96];
  std::snprintf(buf, sizeof buf, "min %.2f median %.2f max %.2f (n %zu)", r.front(),
                r[r.size() / 2], r.back(), r.size());
  return buf;
}

// Solves `c` at the reference settings and at several early stops; checks every handle's
// bound against its true error (the reference's own bound added), for `none` and `divide`.
Stats check_case(const Case& c) {
  Stats st;
  const auto bc = bbw::boundary_conditions(c.V, c.T, c.H);
  bbw::BbwOptions ref_opt;
  ref_opt.normalize = Normalize::none;
  ref_opt.tol = 1e-13;
  ref_opt.accuracy = 0.0;
  ref_opt.admm_iterations = 0;
  ref_opt.max_iter = 400;
  const bbw::BbwResult ref = bbw::bbw(c.V, c.T, bc.b, bc.bc, ref_opt);
  EXPECT_TRUE(ref.ok()) << c.name << ": " << ref.brief_report();
  EXPECT_LT(ref.error_bound, 1e-8) << c.name << ": the reference itself is certified";
  EXPECT_GT(ref.lambda_min_bound, 0.0);
  const int k = static_cast<int>(ref.W.cols());
  std::vector<double> ref_bound(k);
  for (int j = 0; j < k; ++j) ref_bound[j] = ref.handles[j].error_bound;
  Eigen::MatrixXd ref_div = ref.W;
  for (Eigen::Index v = 0; v < ref_div.rows(); ++v) ref_div.row(v) /= ref_div.row(v).sum();

  struct Stop {
    const char* what;
    double accuracy;
    int admm, max_iter;
  };
  const std::vector<Stop> stops = {
      {"accuracy 1e-3", 1e-3, 600, 200},           {"accuracy 1e-4", 1e-4, 600, 200},
      {"accuracy 1e-5", 1e-5, 600, 200},           {"accuracy 1e-6", 1e-6, 600, 200},
      {"accuracy 1e-4, no ADMM", 1e-4, 0, 200},    {"1 iteration, no ADMM", 1e-14, 0, 1},
      {"2 iterations, no ADMM", 1e-14, 0, 2},      {"20 ADMM steps, 1 iteration", 1e-14, 20, 1},
      {"60 ADMM steps, 1 iteration", 1e-14, 60, 1}};
  for (const Stop& s : stops)
    for (Normalize n : {Normalize::none, Normalize::divide}) {
      bbw::BbwOptions opt;
      opt.normalize = n;
      opt.accuracy = s.accuracy;
      opt.tol = 0.0;
      opt.admm_iterations = s.admm;
      opt.max_iter = s.max_iter;
      // The certificate steps' tightness is what is measured: the prediction as at 1e-5
      // whatever the accuracy (a looser accuracy would loosen ADMM's tolerance too).
      opt.tight_bounds = true;
      opt.admm_tol = bbw::automatic_admm_tol(static_cast<int>(c.T.cols()));
      const bbw::BbwResult r = bbw::bbw(c.V, c.T, bc.b, bc.bc, opt);
      const Eigen::MatrixXd& R = n == Normalize::none ? ref.W : ref_div;
      double max_bound = 0.0;
      for (int j = 0; j < k; ++j) {
        const double err = (r.W.col(j) - R.col(j)).cwiseAbs().maxCoeff();
        const double bound = r.handles[j].output_error_bound;
        // For divide the reference's normalised error is bounded as the solver bounds its own.
        double ref_err = ref_bound[j];
        if (n == Normalize::divide) {
          double E = 0.0;
          for (double b : ref_bound) E += b;
          ref_err = 4.0 * E;  // (e_j + q E) / (s - E) with s >= 1/2 here, q <= 1
        }
        max_bound = std::max(max_bound, bound);
        ++st.checked;
        EXPECT_LE(err, bound + ref_err)
            << c.name << ", " << s.what << ", " << to_string(n) << ", handle " << j;
        // The accuracy applies to the raw per-handle bound (divide's is derived from it).
        if (s.accuracy >= 1e-6 && r.handles[j].status == bbw::SolveStatus::converged) {
          EXPECT_LE(r.handles[j].error_bound, s.accuracy)
              << c.name << ", " << s.what << ", handle " << j;
        }
        if (err > 1e-6) {
          ++st.above;
          const double ratio = bound / err;
          st.ratios[n == Normalize::divide].push_back(ratio);
          if (n == Normalize::none) st.worst_ratio = std::max(st.worst_ratio, ratio);
          if (n == Normalize::none && s.max_iter >= 200) {
            EXPECT_LE(ratio, 10.0) << c.name << ", " << s.what << ", handle " << j;
          }
          std::printf("%-8s %-28s %-7s handle %2d: error %.3e bound %.3e ratio %.2f\n",
                      c.name.c_str(), s.what, to_string(n), j, err, bound, ratio);
        }
      }
      EXPECT_EQ(r.error_bound, max_bound);
      if (s.accuracy >= 1e-6 && s.max_iter >= 200) {
        EXPECT_TRUE(r.ok()) << c.name << ", " << s.what << ": " << r.brief_report();
      }
    }
  std::printf("%s: %d handle solves, %d with error > 1e-6; bound / error: none %s; divide %s\n",
              c.name.c_str(), st.checked, st.above, summary(st.ratios[0]).c_str(),
              summary(st.ratios[1]).c_str());
  ::testing::Test::RecordProperty(c.name + "_worst_ratio", std::to_string(st.worst_ratio));
  return st;
}

TEST(Certificate, BoundHoldsOnTheBarPoints2D) {
  check_case(example_case("bar"));
}
TEST(Certificate, BoundHoldsOnACage2D) {
  check_case(cage_case());
}
TEST(HeavyCertificate, BoundHoldsOnTheBarBones3D) {
  check_case(example_case("bar3d"));
}
TEST(Certificate, BoundHoldsOnACubePoints3D) {
  check_case(cube_points_case());
}
TEST(Certificate, BoundHoldsOnACage3D) {
  check_case(cube_cage_case());
}
TEST(HeavyCertificate, BoundHoldsOnTheGingerbread) {
  check_case(example_case("gingerbread"));
}

// The coupled problem's bound, against a tightly solved coupled reference.
TEST(Certificate, CoupledBoundHolds) {
  const Case c = example_case("bar");
  const auto bc = bbw::boundary_conditions(c.V, c.T, c.H);
  bbw::BbwOptions opt;
  opt.normalize = Normalize::constraint;
  opt.tol = 1e-13;
  opt.accuracy = 0.0;
  const bbw::BbwResult ref = bbw::bbw(c.V, c.T, bc.b, bc.bc, opt);
  ASSERT_TRUE(ref.ok()) << ref.brief_report();
  EXPECT_LT(ref.error_bound, 1e-8);
  for (double acc : {1e-3, 1e-5}) {
    opt.tol = 0.0;
    opt.accuracy = acc;
    const bbw::BbwResult r = bbw::bbw(c.V, c.T, bc.b, bc.bc, opt);
    EXPECT_TRUE(r.ok()) << r.brief_report();
    EXPECT_LE(r.error_bound, acc);
    const double err = (r.W - ref.W).cwiseAbs().maxCoeff();
    EXPECT_LE(err, r.error_bound + ref.error_bound) << "accuracy " << acc;
    std::printf("coupled, accuracy %g: error %.3e bound %.3e\n", acc, err, r.error_bound);
  }
}

}  // namespace
