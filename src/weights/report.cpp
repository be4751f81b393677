// The weights report (include/bbw/report.hpp): built once here for the CLI and Python.
#include "bbw/report.hpp"

#include <cmath>
#include <nlohmann/json.hpp>

namespace bbw {

std::string weights_report_json(const WeightsReportInput& in, const BbwOptions& opt,
                                const BbwResult& res, int indent) {
  using nlohmann::json;
  const Handles* H = in.handles;
  json j;
  j["dim"] = in.dim;
  j["vertices"] = in.vertices;
  j["elements"] = in.elements;
  j["handles"] = H ? static_cast<long>(H->num_weights()) : static_cast<long>(res.W.cols());
  if (H) {
    j["point_handles"] = H->P.size();
    j["bones"] = H->BE.rows();
  }
  j["constrained_vertices"] = in.constrained_vertices;
  j["normalize"] = to_string(opt.normalize);
  j["accuracy"] = opt.accuracy;
  j["tol"] = opt.tol;
  j["threads"] = res.threads;
  j["admm_iterations"] = res.admm_iterations;
  j["admm_rho_scale"] = res.admm_rho_scale;
  j["admm_tol"] = res.admm_tol;
  j["status"] = to_string(res.status);
  j["max_kkt"] = res.kkt;
  // Certified: max |W - W*| <= error_bound (null where none could be certified).
  auto finite_or_null = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  j["error_bound"] = finite_or_null(res.error_bound);
  j["raw_accuracy"] = res.raw_accuracy;  // what the per-handle QPs were solved to
  j["lambda_min_bound"] = res.lambda_min_bound;
  j["partition_error"] = res.partition_error;
  j["memory_estimate_bytes"] = res.memory_estimate;
  j["min_weight"] = res.W.size() ? res.W.minCoeff() : 0.0;
  j["max_weight"] = res.W.size() ? res.W.maxCoeff() : 0.0;
  j["timings"] = {{"assemble_s", res.timings.assemble},
                  {"analyse_s", res.timings.analyse},
                  {"solve_s", res.timings.solve},
                  {"warm_start_s", res.timings.warm_start},
                  {"active_set_s", res.timings.active_set},
                  {"certify_s", res.timings.certify},
                  {"total_s", res.timings.total}};
  const bool coupled = opt.normalize == Normalize::constraint;
  json per = json::array();
  for (size_t q = 0; q < res.handles.size(); ++q) {
    const HandleReport& h = res.handles[q];
    json e = {{"status", to_string(h.status)},
              {"iterations", h.iterations},
              {"local_iterations", h.local_iterations},
              {"certificate_steps", h.certificate_steps},
              {"kkt", h.kkt},
              {"error_bound", finite_or_null(h.output_error_bound)},
              {"raw_error_bound", finite_or_null(h.error_bound)},
              {"at_lower", h.at_lower},
              {"at_upper", h.at_upper},
              {"seconds", h.seconds}};
    if (!coupled) {
      const std::vector<std::string>* names =
          !in.names.empty() ? &in.names : (H ? &H->names : nullptr);
      const bool named = names && q < names->size() && !(*names)[q].empty();
      e["name"] = named ? (*names)[q] : "handle " + std::to_string(q);
    }
    per.push_back(e);
  }
  j[coupled ? "coupled" : "per_handle"] = per;
  return j.dump(indent);
}

}  // namespace bbw
