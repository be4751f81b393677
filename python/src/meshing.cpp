// Meshing (include/bbw/meshing.hpp): 2D shapes, 3D surfaces, winding numbers, embedding.
#include "bbw/meshing.hpp"

#include "common.hpp"

namespace bbw::py_bind {

py::dict default_meshing_options() {
  const MeshingOptions d;
  py::dict o;
  o["min_angle"] = d.min_angle;
  o["radius_edge"] = d.radius_edge;
  o["max_area"] = d.max_area;
  o["max_volume"] = d.max_volume;
  o["target_elements"] = d.target_elements;
  o["force_robust"] = d.force_robust;
  return o;
}

MeshingOptions meshing_options(const py::dict& kw) {
  MeshingOptions o;
  for (auto item : kw) {
    const std::string k = item.first.cast<std::string>();
    py::handle v = item.second;
    if (k == "min_angle")
      o.min_angle = v.cast<double>();
    else if (k == "radius_edge")
      o.radius_edge = v.cast<double>();
    else if (k == "max_area")
      o.max_area = v.cast<double>();
    else if (k == "max_volume")
      o.max_volume = v.cast<double>();
    else if (k == "target_elements")
      o.target_elements = v.cast<int>();
    else if (k == "force_robust")
      o.force_robust = v.cast<bool>();
    else
      throw py::type_error(
          "unexpected meshing keyword '" + k + "' (known: " +
          py::str(", ").attr("join")(default_meshing_options()).cast<std::string>() + ")");
  }
  return o;
}

py::dict meshing_report_dict(const MeshingReport& r) {
  py::dict d;
  d["method"] = r.method;
  d["reason"] = r.reason;
  d["notes"] = r.notes;
  d["seconds"] = r.seconds;
  d["vertices"] = r.vertices;
  d["elements"] = r.elements;
  return d;
}

py::dict meshed_domain_dict(MeshedDomain&& md) {
  py::dict d;
  d["V"] = std::move(md.domain.V);
  d["T"] = std::move(md.domain.T);
  d["handles"] = std::move(md.handles);
  d["report"] = meshing_report_dict(md.report);
  return d;
}

void bind_meshing(py::module_& m) {
  using namespace pybind11::literals;

  py::class_<Shape2D>(m, "Shape2D", "A 2D shape: closed loops (each (#n, 2)), even-odd inside.")
      .def(py::init([](const std::vector<Eigen::MatrixXd>& loops, const std::string& source) {
             return Shape2D{loops, source};
           }),
           "loops"_a, "source"_a = std::string("shape"))
      .def_readwrite("loops", &Shape2D::loops)
      .def_readwrite("source", &Shape2D::source);
  m.def("read_svg_shape", &read_svg_shape, "path"_a, "flatten_tol"_a = 0.1);
  m.def("read_png_shape", &read_png_shape, "path"_a, "simplify_tol"_a = 0.5);
  m.def("read_shape_2d", &read_shape_2d, "path"_a, "By extension: .svg, .png or a planar mesh.");
  m.def("mesh_outline", &mesh_outline, "V"_a, "F"_a, "name"_a = std::string("mesh"),
        "The boundary loops of a planar triangle mesh.");
  m.def("default_meshing_options", &default_meshing_options,
        "The meshing keywords and their defaults (a default-constructed bbw::MeshingOptions).");

  m.def(
      "_mesh_shape_2d",
      [](const Shape2D& shape, const Handles& H, const py::object& progress, const py::dict& kw) {
        MeshingOptions o = meshing_options(kw);
        Progress pr(progress);
        o.progress = pr.fn();
        MeshedDomain md;
        try {
          py::gil_scoped_release nogil;
          md = mesh_shape_2d(shape, H, o);
        } catch (const Cancelled&) {
          pr.rethrow();
          throw;
        }
        return meshed_domain_dict(std::move(md));
      },
      "shape"_a, "handles"_a, "progress"_a, "options"_a);
  m.def(
      "_mesh_surface_3d",
      [](const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Handles& H,
         const py::object& progress, const py::dict& kw) {
        MeshingOptions o = meshing_options(kw);
        Progress pr(progress);
        o.progress = pr.fn();
        MeshedDomain md;
        try {
          py::gil_scoped_release nogil;
          md = mesh_surface_3d(V, F, H, o);
        } catch (const Cancelled&) {
          pr.rethrow();
          throw;
        }
        return meshed_domain_dict(std::move(md));
      },
      "V"_a, "F"_a, "handles"_a, "progress"_a, "options"_a);

  m.def(
      "winding_number",
      [](const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Eigen::MatrixXd& Q) {
        py::gil_scoped_release nogil;
        return winding_number(V, F, Q);
      },
      "V"_a, "F"_a, "Q"_a, "Generalised winding number of the soup (V, F) at each row of Q.");
  m.def(
      "embed_points",
      [](const Eigen::MatrixXd& V, const Eigen::MatrixXi& T, const Eigen::MatrixXd& P,
         double snap_tol) {
        Embedding e = embed_points(Domain{V, T}, P, snap_tol);
        return py::make_tuple(std::move(e.element), std::move(e.bary));
      },
      "V"_a, "T"_a, "P"_a, "snap_tol"_a = 1e-3,
      "Element and barycentric coordinates of each point of P in the domain (V, T).");
  m.def(
      "interpolate",
      [](const Eigen::MatrixXd& V, const Eigen::MatrixXi& T, const Eigen::VectorXi& element,
         const Eigen::MatrixXd& bary, const Eigen::MatrixXd& W) {
        Embedding e;
        e.element = element;
        e.bary = bary;
        return interpolate(Domain{V, T}, e, W);
      },
      "V"_a, "T"_a, "element"_a, "bary"_a, "W"_a,
      "Per-vertex values W of the domain at embedded points.");
}

}  // namespace bbw::py_bind
