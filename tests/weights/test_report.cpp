// The weights report (include/bbw/report.hpp), the one the CLI writes and Python returns.
#include "bbw/report.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "bbw/boundary_conditions.hpp"
#include "bbw/examples.hpp"

namespace {

struct Solved {
  bbw::Example ex;
  bbw::BoundaryConditions bc;
  bbw::BbwOptions opt;
  bbw::BbwResult res;
};

Solved solve_bar(bbw::Normalize n) {
  Solved s{bbw::make_example("bar"), {}, {}, {}};
  s.bc = bbw::boundary_conditions(s.ex.V, s.ex.T, s.ex.H);
  s.opt.normalize = n;
  s.opt.threads = 1;
  s.res = bbw::bbw(s.ex.V, s.ex.T, s.bc.b, s.bc.bc, s.opt);
  return s;
}

bbw::WeightsReportInput input_of(const Solved& s, const bbw::Handles* H) {
  bbw::WeightsReportInput in;
  in.dim = s.ex.V.cols();
  in.vertices = s.ex.V.rows();
  in.elements = s.ex.T.rows();
  in.constrained_vertices = s.bc.b.size();
  in.handles = H;
  return in;
}

TEST(WeightsReport, HoldsTheSolveAndItsCertificatePerHandle) {
  const Solved s = solve_bar(bbw::Normalize::divide);
  ASSERT_TRUE(s.res.ok());
  const nlohmann::json j =
      nlohmann::json::parse(bbw::weights_report_json(input_of(s, &s.ex.H), s.opt, s.res));
  EXPECT_EQ(j["dim"], 2);
  EXPECT_EQ(j["vertices"], 451);
  EXPECT_EQ(j["handles"], 3);
  EXPECT_EQ(j["point_handles"], 3);
  EXPECT_EQ(j["bones"], 0);
  EXPECT_EQ(j["status"], "converged");
  EXPECT_EQ(j["normalize"], "divide");
  EXPECT_EQ(j["error_bound"].get<double>(), s.res.error_bound);
  ASSERT_EQ(j["per_handle"].size(), 3u);
  for (size_t q = 0; q < 3; ++q) {
    const auto& h = j["per_handle"][q];
    EXPECT_EQ(h["name"], s.ex.H.names[q]);
    EXPECT_EQ(h["error_bound"].get<double>(), s.res.handles[q].output_error_bound);
    EXPECT_EQ(h["raw_error_bound"].get<double>(), s.res.handles[q].error_bound);
    EXPECT_EQ(h["certificate_steps"], s.res.handles[q].certificate_steps);
  }
  EXPECT_TRUE(j["timings"].contains("total_s"));
  EXPECT_FALSE(j.contains("coupled"));
}

TEST(WeightsReport, NamesWithoutHandlesOverridesAndCoupledAndUncertified) {
  Solved s = solve_bar(bbw::Normalize::divide);
  bbw::WeightsReportInput in = input_of(s, nullptr);
  nlohmann::json j = nlohmann::json::parse(bbw::weights_report_json(in, s.opt, s.res, -1));
  EXPECT_EQ(j["handles"], 3);  // the columns of W
  EXPECT_FALSE(j.contains("point_handles"));
  EXPECT_EQ(j["per_handle"][1]["name"], "handle 1");
  in.handles = &s.ex.H;
  in.names = {"a", "b", "c"};  // e.g. the joints of grouped handles
  j = nlohmann::json::parse(bbw::weights_report_json(in, s.opt, s.res));
  EXPECT_EQ(j["per_handle"][2]["name"], "c");
  // A bound that could not be certified is null, not a number.
  s.res.error_bound = INFINITY;
  s.res.handles[0].output_error_bound = INFINITY;
  j = nlohmann::json::parse(bbw::weights_report_json(in, s.opt, s.res));
  EXPECT_TRUE(j["error_bound"].is_null());
  EXPECT_TRUE(j["per_handle"][0]["error_bound"].is_null());
  EXPECT_FALSE(j["per_handle"][0]["raw_error_bound"].is_null());

  const Solved c = solve_bar(bbw::Normalize::constraint);
  j = nlohmann::json::parse(bbw::weights_report_json(input_of(c, &c.ex.H), c.opt, c.res));
  ASSERT_TRUE(j.contains("coupled"));
  EXPECT_EQ(j["coupled"].size(), 1u);
  EXPECT_FALSE(j["coupled"][0].contains("name"));
  EXPECT_FALSE(j.contains("per_handle"));
}

}  // namespace
