// weights(): the BBW solve with the CLI's settings, status, certificate and report.
#include "bbw/weights.hpp"

#include <cmath>
#include <optional>

#include "bbw/report.hpp"
#include "common.hpp"

namespace bbw::py_bind {

py::object weights_report(const WeightsReportInput& in, const BbwOptions& opt,
                          const BbwResult& res) {
  return py::module_::import("json").attr("loads")(weights_report_json(in, opt, res, -1));
}

py::object finite_or_none(double v) {
  return std::isfinite(v) ? py::object(py::float_(v)) : py::object(py::none());
}

namespace {

// A solve and what its report needs (the library's weights_report_json, as the CLI).
struct WeightsResult {
  BbwResult r;
  BbwOptions options;  // as solved (progress dropped)
  long dim = 0, vertices = 0, elements = 0, constrained = 0;
  std::optional<Handles> handles;  // names the weights in the report, when given
};

// The report `bbw weights --report` writes, parsed by Python's json (identical keys and
// values: one function builds both).
py::object report_dict(const WeightsResult& w) {
  WeightsReportInput in;
  in.dim = w.dim;
  in.vertices = w.vertices;
  in.elements = w.elements;
  in.constrained_vertices = w.constrained;
  in.handles = w.handles ? &*w.handles : nullptr;
  return weights_report(in, w.options, w.r);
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
  o["accuracy"] = d.accuracy;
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
    else if (k == "accuracy")
      o.accuracy = v.cast<double>();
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
      .def_readonly("certificate_steps", &HandleReport::certificate_steps)
      .def_readonly("kkt", &HandleReport::kkt)
      .def_property_readonly(
          "error_bound", [](const HandleReport& h) { return finite_or_none(h.output_error_bound); },
          "Certified max |w - w*| of the returned column of W (None: none certified).")
      .def_property_readonly(
          "raw_error_bound", [](const HandleReport& h) { return finite_or_none(h.error_bound); },
          "The same for the raw QP solution, before normalisation.")
      .def_readonly("at_lower", &HandleReport::at_lower)
      .def_readonly("at_upper", &HandleReport::at_upper)
      .def_readonly("seconds", &HandleReport::seconds);

  py::class_<WeightsResult>(m, "WeightsResult", R"(The outcome of weights().
  W          (#V, #W) weights (a view of the result's storage, no copy)
  status     'converged' | 'max_iterations' | 'numerical_failure' | 'cancelled' | 'time_limit'
  ok         status == 'converged': every handle's certified error bound <= accuracy (and
             kkt <= tol when tol > 0; docs/certificate.md)
  kkt        max KKT relative residual over handles
  error_bound  certified max |W - W*| over all weights (None where none could be certified)
  lambda_min_bound  the certified lower bound on lambda_min(Q_ff) the bounds use
  partition_error  max |sum_j W(i,j) - 1|
  handles    per-handle HandleReport (one for normalize='constraint')
  report()   the dict `bbw weights --report` writes
  usable     ok, or stopped by a limit with every bound within 1/255 (worth using)
  brief()    the CLI's one-line summary)")
      .def_property_readonly(
          "W", [](const WeightsResult& w) -> const Eigen::MatrixXd& { return w.r.W; },
          py::return_value_policy::reference_internal)
      .def_property_readonly("status", [](const WeightsResult& w) { return to_string(w.r.status); })
      .def_property_readonly("ok", [](const WeightsResult& w) { return w.r.ok(); })
      .def_property_readonly("usable", [](const WeightsResult& w) { return w.r.usable(); })
      .def_property_readonly("kkt", [](const WeightsResult& w) { return w.r.kkt; })
      .def_property_readonly("error_bound",
                             [](const WeightsResult& w) { return finite_or_none(w.r.error_bound); })
      .def_property_readonly("lambda_min_bound",
                             [](const WeightsResult& w) { return w.r.lambda_min_bound; })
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
        if (!handles.is_none()) out.handles = handles.cast<Handles>();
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
