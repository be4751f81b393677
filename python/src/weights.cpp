// weights(): the BBW solve with the CLI's settings, status, certificate and report.
#include "bbw/weights.hpp"

#include "common.hpp"

namespace bbw::py_bind {

namespace {

// A solve and what its report needs (the CLI's report.json: apps/bbw/cmd_weights.cpp).
struct WeightsResult {
  BbwResult r;
  BbwOptions options;  // as solved (progress dropped)
  long dim = 0, vertices = 0, elements = 0, constrained = 0;
  long point_handles = -1, bones = -1;  // -1: not known (no handles given)
  std::vector<std::string> names;
};

std::string weight_name(const std::vector<std::string>& names, size_t j) {
  if (j < names.size() && !names[j].empty()) return names[j];
  return "handle " + std::to_string(j);
}

py::dict report_dict(const WeightsResult& w) {
  const BbwResult& res = w.r;
  py::dict j;
  j["dim"] = w.dim;
  j["vertices"] = w.vertices;
  j["elements"] = w.elements;
  j["handles"] = res.W.cols();
  if (w.point_handles >= 0) {
    j["point_handles"] = w.point_handles;
    j["bones"] = w.bones;
  }
  j["constrained_vertices"] = w.constrained;
  j["normalize"] = to_string(w.options.normalize);
  j["tol"] = w.options.tol;
  j["threads"] = res.threads;
  j["admm_iterations"] = res.admm_iterations;
  j["admm_rho_scale"] = res.admm_rho_scale;
  j["admm_tol"] = res.admm_tol;
  j["status"] = to_string(res.status);
  j["max_kkt"] = res.kkt;
  j["partition_error"] = res.partition_error;
  j["memory_estimate_bytes"] = res.memory_estimate;
  j["min_weight"] = res.W.size() ? res.W.minCoeff() : 0.0;
  j["max_weight"] = res.W.size() ? res.W.maxCoeff() : 0.0;
  py::dict t;
  t["assemble_s"] = res.timings.assemble;
  t["analyse_s"] = res.timings.analyse;
  t["solve_s"] = res.timings.solve;
  t["warm_start_s"] = res.timings.warm_start;
  t["active_set_s"] = res.timings.active_set;
  t["total_s"] = res.timings.total;
  j["timings"] = t;
  py::list per;
  const bool coupled = w.options.normalize == Normalize::constraint;
  for (size_t q = 0; q < res.handles.size(); ++q) {
    const HandleReport& h = res.handles[q];
    py::dict e;
    e["status"] = to_string(h.status);
    e["iterations"] = h.iterations;
    e["local_iterations"] = h.local_iterations;
    e["kkt"] = h.kkt;
    e["at_lower"] = h.at_lower;
    e["at_upper"] = h.at_upper;
    e["seconds"] = h.seconds;
    if (!coupled) e["name"] = weight_name(w.names, q);
    per.append(e);
  }
  j[coupled ? "coupled" : "per_handle"] = per;
  return j;
}

BbwOptions::AdmmLayout parse_layout(const std::string& s) {
  if (s == "groups") return BbwOptions::AdmmLayout::thread_groups;
  if (s == "one") return BbwOptions::AdmmLayout::one_loop;
  throw InvalidInput("admm_layout: '" + s + "' is not one of groups, one");
}
const char* layout_name(BbwOptions::AdmmLayout l) {
  return l == BbwOptions::AdmmLayout::one_loop ? "one" : "groups";
}

}  // namespace

// The solver keywords, with the defaults of a default-constructed BbwOptions.
py::dict default_solver_options() {
  const BbwOptions d;
  py::dict o;
  o["normalize"] = std::string(to_string(d.normalize));
  o["tol"] = d.tol;
  o["max_iter"] = d.max_iter;
  o["threads"] = d.threads;
  o["admm_iterations"] = d.admm_iterations;
  o["admm_tol"] = d.admm_tol;
  o["admm_layout"] = std::string(layout_name(d.admm_layout));
  o["admm_rho_scale"] = d.admm_rho_scale;
  o["local_rings"] = d.local_rings;
  o["max_memory"] = d.max_memory;
  o["time_limit"] = d.time_limit;
  return o;
}

// BbwOptions from keywords (names as in default_solver_options); unknown names raise.
BbwOptions solver_options(const py::dict& kw) {
  BbwOptions o;
  for (auto item : kw) {
    const std::string k = item.first.cast<std::string>();
    py::handle v = item.second;
    if (k == "normalize")
      o.normalize = parse_normalize(v.cast<std::string>());
    else if (k == "tol")
      o.tol = v.cast<double>();
    else if (k == "max_iter")
      o.max_iter = v.cast<int>();
    else if (k == "threads")
      o.threads = v.cast<int>();
    else if (k == "admm_iterations")
      o.admm_iterations = v.cast<int>();
    else if (k == "admm_tol")
      o.admm_tol = v.cast<double>();
    else if (k == "admm_layout")
      o.admm_layout = parse_layout(v.cast<std::string>());
    else if (k == "admm_rho_scale")
      o.admm_rho_scale = v.cast<double>();
    else if (k == "local_rings")
      o.local_rings = v.cast<int>();
    else if (k == "max_memory")
      o.max_memory = v.cast<double>();
    else if (k == "time_limit")
      o.time_limit = v.cast<double>();
    else
      throw py::type_error(
          "unexpected solver keyword '" + k + "' (known: " +
          py::str(", ").attr("join")(default_solver_options()).cast<std::string>() + ")");
  }
  std::string why;
  if (!o.is_valid(&why)) throw InvalidInput("solver options: " + why);
  return o;
}

void bind_weights(py::module_& m) {
  using namespace pybind11::literals;

  py::class_<HandleReport>(m, "HandleReport", "One weight function's solve.")
      .def_property_readonly("status", [](const HandleReport& h) { return to_string(h.status); })
      .def_readonly("iterations", &HandleReport::iterations)
      .def_readonly("local_iterations", &HandleReport::local_iterations)
      .def_readonly("kkt", &HandleReport::kkt)
      .def_readonly("at_lower", &HandleReport::at_lower)
      .def_readonly("at_upper", &HandleReport::at_upper)
      .def_readonly("seconds", &HandleReport::seconds);

  py::class_<WeightsResult>(m, "WeightsResult", R"(The outcome of weights().
  W          (#V, #W) weights (a view of the result's storage, no copy)
  status     'converged' | 'max_iterations' | 'numerical_failure' | 'cancelled' | 'time_limit'
  ok         status == 'converged': the KKT certificate holds (kkt <= tol)
  kkt        max KKT relative residual over handles (the certificate)
  partition_error  max |sum_j W(i,j) - 1|
  handles    per-handle HandleReport (one for normalize='constraint')
  report()   the dict `bbw weights --report` writes
  brief()    the CLI's one-line summary)")
      .def_property_readonly(
          "W", [](const WeightsResult& w) -> const Eigen::MatrixXd& { return w.r.W; },
          py::return_value_policy::reference_internal)
      .def_property_readonly("status", [](const WeightsResult& w) { return to_string(w.r.status); })
      .def_property_readonly("ok", [](const WeightsResult& w) { return w.r.ok(); })
      .def_property_readonly("kkt", [](const WeightsResult& w) { return w.r.kkt; })
      .def_property_readonly("partition_error",
                             [](const WeightsResult& w) { return w.r.partition_error; })
      .def_property_readonly("handles", [](const WeightsResult& w) { return w.r.handles; })
      .def_property_readonly("threads", [](const WeightsResult& w) { return w.r.threads; })
      .def_property_readonly("memory_estimate",
                             [](const WeightsResult& w) { return w.r.memory_estimate; })
      .def("report", &report_dict)
      .def("brief", [](const WeightsResult& w) { return w.r.brief_report(); })
      .def("__repr__", [](const WeightsResult& w) {
        return "<bbw.WeightsResult " + std::to_string(w.r.W.rows()) + " x " +
               std::to_string(w.r.W.cols()) + ": " + w.r.brief_report() + ">";
      });

  m.def("default_solver_options", &default_solver_options,
        "The solver keywords of weights() and their defaults (a default-constructed "
        "bbw::BbwOptions).");

  m.def(
      "_weights",
      [](const Eigen::MatrixXd& V, const Eigen::MatrixXi& T, const Eigen::VectorXi& b,
         const Eigen::MatrixXd& bc, const py::object& handles, const py::object& progress,
         const py::dict& kw) {
        BbwOptions opt = solver_options(kw);
        WeightsResult out;
        out.dim = V.cols();
        out.vertices = V.rows();
        out.elements = T.rows();
        out.constrained = b.size();
        if (!handles.is_none()) {
          const Handles& H = handles.cast<const Handles&>();
          out.point_handles = H.P.size();
          out.bones = H.BE.rows();
          out.names = H.names;
        }
        Progress pr(progress);
        opt.progress = pr.fn();
        {
          py::gil_scoped_release nogil;
          out.r = bbw::bbw(V, T, b, bc, opt);
        }
        pr.rethrow();
        opt.progress = nullptr;
        out.options = opt;
        return out;
      },
      "V"_a, "T"_a, "b"_a, "bc"_a, "handles"_a, "progress"_a, "options"_a);
}

}  // namespace bbw::py_bind
