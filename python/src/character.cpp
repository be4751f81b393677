// The character path (include/bbw/character.hpp): parts + skeleton to weights at every
// surface vertex, with the adaptations it made.
#include "bbw/meshing.hpp"
#include "common.hpp"

#ifdef BBW_PY_CHARACTER
#include "bbw/character.hpp"
#endif

namespace bbw::py_bind {

BbwOptions solver_options(const py::dict& kw);
MeshingOptions meshing_options(const py::dict& kw);
py::dict meshing_report_dict(const MeshingReport& r);
py::dict default_solver_options();
py::dict default_meshing_options();

#ifdef BBW_PY_CHARACTER
namespace {

SurfacePart part_from(py::handle p, size_t i) {
  SurfacePart s;
  if (py::isinstance<py::dict>(p)) {
    py::dict d = py::reinterpret_borrow<py::dict>(p);
    s.name = d.contains("name") ? d["name"].cast<std::string>() : "part " + std::to_string(i);
    s.V = d["V"].cast<Eigen::MatrixXd>();
    s.F = d["F"].cast<Eigen::MatrixXi>();
  } else {
    py::sequence t = py::reinterpret_borrow<py::sequence>(p);
    if (t.size() == 3) {
      s.name = t[0].cast<std::string>();
      s.V = t[1].cast<Eigen::MatrixXd>();
      s.F = t[2].cast<Eigen::MatrixXi>();
    } else if (t.size() == 2) {
      s.name = "part " + std::to_string(i);
      s.V = t[0].cast<Eigen::MatrixXd>();
      s.F = t[1].cast<Eigen::MatrixXi>();
    } else {
      throw py::type_error("parts[" + std::to_string(i) +
                           "]: expected (name, V, F), (V, F) or a dict with V, F and a name");
    }
  }
  return s;
}

}  // namespace

// What bbw.character_weights and bbw.rig both return of a character solve: the weights
// per part (moved out of cw), the adaptations, the status and its certificate, the
// report (`names`: the weight functions' names, empty for none) and the stage timings.
void add_character_weights(py::dict& d, CharacterWeights& cw, const BbwOptions& solve,
                           std::vector<std::string> names) {
  py::list W;
  for (Eigen::MatrixXd& w : cw.W) W.append(py::cast(std::move(w)));
  d["W"] = W;
  py::list ad;
  for (const Adaptation& a : cw.adaptations) {
    py::dict e;
    e["kind"] = a.kind;
    e["message"] = a.message;
    ad.append(e);
  }
  d["adaptations"] = ad;
  d["status"] = std::string(to_string(cw.result.status));
  d["ok"] = cw.result.ok();
  d["usable"] = cw.result.usable();
  d["shortfall"] = cw.result.shortfall(solve.accuracy, solve.tol);
  d["kkt"] = cw.result.kkt;
  d["error_bound"] = finite_or_none(cw.result.error_bound);
  d["brief"] = cw.result.brief_report();
  WeightsReportInput in;
  in.dim = 3;
  in.vertices = cw.domain.domain.V.rows();
  in.elements = cw.domain.domain.T.rows();
  in.constrained_vertices = cw.bc.b.size();
  in.handles = &cw.domain.handles;
  in.names = std::move(names);
  BbwOptions so = solve;
  so.progress = nullptr;
  d["report"] = weights_report(in, so, cw.result);
  py::dict t;
  t["domain_s"] = cw.timings.domain;
  t["boundary_s"] = cw.timings.boundary;
  t["solve_s"] = cw.timings.solve;
  t["embed_s"] = cw.timings.embed;
  t["total_s"] = cw.timings.total;
  d["timings"] = t;
}
#endif

void bind_character(py::module_& m) {
  using namespace pybind11::literals;
#ifdef BBW_PY_CHARACTER
  m.attr("has_character") = true;
  // CharacterOptions::bridge_distance: the library's default, and the value meaning "2% of
  // the size" (the same, kBridgeDefault).
  m.attr("CHARACTER_BRIDGE_DISTANCE") = CharacterOptions{}.bridge_distance;
  m.attr("BRIDGE_DEFAULT") = CharacterOptions::kBridgeDefault;
  m.def(
      "_character_weights",
      [](const py::sequence& parts, const Handles& H, const py::object& groups, bool strict,
         double bridge_distance, const py::object& progress, const py::dict& meshing_kw,
         const py::dict& solver_kw) {
        std::vector<SurfacePart> ps;
        for (size_t i = 0; i < parts.size(); ++i) ps.push_back(part_from(parts[i], i));
        CharacterOptions o;
        o.meshing = meshing_options(meshing_kw);
        o.solve = solver_options(solver_kw);
        o.strict = strict;
        o.bridge_distance = bridge_distance;
        if (!groups.is_none()) o.groups = groups.cast<Eigen::VectorXi>();
        Progress pr(progress);
        o.meshing.progress = pr.fn();
        o.solve.progress = pr.fn();
        CharacterWeights cw;
        try {
          py::gil_scoped_release nogil;
          cw = character_weights(ps, H, o);
        } catch (const Cancelled&) {
          pr.rethrow();
          throw;
        }
        pr.rethrow();
        py::dict d;
        add_character_weights(d, cw, o.solve, {});
        py::dict dom;
        dom["V"] = std::move(cw.domain.domain.V);
        dom["T"] = std::move(cw.domain.domain.T);
        dom["handles"] = std::move(cw.domain.handles);
        dom["report"] = meshing_report_dict(cw.domain.report);
        d["domain"] = dom;
        return d;
      },
      "parts"_a, "handles"_a, "groups"_a, "strict"_a, "bridge_distance"_a, "progress"_a,
      "meshing"_a, "solver"_a);
#else
  m.attr("has_character") = false;
#endif
}

}  // namespace bbw::py_bind
