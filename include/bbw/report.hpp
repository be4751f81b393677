// The report of one weights solve: the JSON object `bbw weights --report` writes and the
// Python module's WeightsResult.report() returns (one function, so the two cannot drift).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "bbw/handles.hpp"
#include "bbw/weights.hpp"

namespace bbw {

// What the report says about the problem solved (the solve itself is the BbwResult).
struct WeightsReportInput {
  long dim = 0;                   // 2 or 3
  long vertices = 0;              // #V of the domain
  long elements = 0;              // #T of the domain
  long constrained_vertices = 0;  // #b
  // Optional: names the weights ("handle j" where unnamed) and counts point handles and
  // bones; null leaves those keys out and counts the weights as res.W.cols().
  const Handles* handles = nullptr;
  // Optional: one name per weight function (column of res.W), replacing the handles'
  // names where the columns are not the handles (grouped handles: a glTF joint's weight
  // function made of several bone segments).
  std::vector<std::string> names;
};

// The report as JSON text (indent < 0: one line; else pretty-printed with that indent):
// an object with keys dim, vertices, elements, handles, point_handles and bones (with
// handles only), constrained_vertices, normalize, accuracy, tol, threads,
// admm_iterations, admm_rho_scale, admm_tol, status, max_kkt, error_bound (the certified
// max |W - W*|; null where none could be certified), lambda_min_bound, partition_error,
// memory_estimate_bytes, min_weight, max_weight, timings {assemble_s, analyse_s,
// solve_s, warm_start_s, active_set_s, certify_s, total_s}, and per weight function
// "per_handle" (or one "coupled" entry for Normalize::constraint): status, iterations,
// local_iterations, certificate_steps, kkt, error_bound (of the returned column; null if none),
// raw_error_bound (of the raw QP solution), at_lower, at_upper, seconds, name (not for
// coupled). Non-finite numbers are written as null. docs/certificate.md defines the bounds.
std::string weights_report_json(const WeightsReportInput& in, const BbwOptions& opt,
                                const BbwResult& res, int indent = 2);

}  // namespace bbw
