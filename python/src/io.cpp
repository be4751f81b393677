// Formats (include/bbw/io.hpp, rig.hpp), handles, boundary conditions, bundled examples.
#include "bbw/io.hpp"
#include "bbw/boundary_conditions.hpp"
#include "bbw/examples.hpp"
#include "bbw/mesh.hpp"
#include "bbw/rig.hpp"
#include "common.hpp"

namespace bbw::py_bind {

namespace {

Eigen::MatrixXi index_matrix(const std::optional<Eigen::MatrixXi>& M, int cols) {
  return M ? *M : Eigen::MatrixXi(0, cols);
}

}  // namespace

void bind_io(py::module_& m) {
  using namespace pybind11::literals;

  py::class_<Handles>(m, "Handles",
                      R"(All handles of a rig in libigl's layout (include/bbw/handles.hpp).
Weight order (the columns of W): point handles first, in the order of P, then bones in the
order of BE.
  C      (#C, dim) float: every handle vertex (points, joints, cage vertices)
  P      (#P,) int: indices into C of the point handles
  BE     (#BE, 2) int: bones as (parent joint, child joint) indices into C
  CE     (#CE, 2) int: cage edges;  CF (#CF, 3) int: cage triangles (3D)
  PE     (#PE, 2) int: pseudo-edges between point handles (automatic rotations)
  names  #W names (may be empty);  depth  #W 2D depth values (may be empty)
The arrays are views of the object's own storage (no copy).)")
      .def(
          py::init(
              [](const Eigen::MatrixXd& C, const std::optional<Eigen::VectorXi>& P,
                 const std::optional<Eigen::MatrixXi>& BE, const std::optional<Eigen::MatrixXi>& CE,
                 const std::optional<Eigen::MatrixXi>& CF, const std::optional<Eigen::MatrixXi>& PE,
                 const std::vector<std::string>& names,
                 const std::optional<Eigen::VectorXd>& depth) {
                Handles H;
                H.C = C;
                H.P = P ? *P : Eigen::VectorXi(0);
                H.BE = index_matrix(BE, 2);
                H.CE = index_matrix(CE, 2);
                H.CF = index_matrix(CF, 3);
                H.PE = index_matrix(PE, 2);
                H.names = names;
                H.depth = depth ? *depth : Eigen::VectorXd(0);
                return H;
              }),
          "C"_a, "P"_a = py::none(), "BE"_a = py::none(), "CE"_a = py::none(), "CF"_a = py::none(),
          "PE"_a = py::none(), "names"_a = std::vector<std::string>{}, "depth"_a = py::none())
      .def_readwrite("C", &Handles::C)
      .def_readwrite("P", &Handles::P)
      .def_readwrite("BE", &Handles::BE)
      .def_readwrite("CE", &Handles::CE)
      .def_readwrite("CF", &Handles::CF)
      .def_readwrite("PE", &Handles::PE)
      .def_readwrite("names", &Handles::names)
      .def_readwrite("depth", &Handles::depth)
      .def_property_readonly("num_weights", &Handles::num_weights)
      .def_property_readonly("dim", &Handles::dim)
      .def("describe", &Handles::describe, "j"_a,
           "A readable label for weight j, e.g. \"point handle 3 ('thumb')\".")
      .def("validate", &validate_handles, "source"_a = std::string("handles"),
           "Raises InvalidInput naming the offending handle.")
      .def("__repr__", [](const Handles& H) {
        return "<bbw.Handles: " + std::to_string(H.P.size()) + " points, " +
               std::to_string(H.BE.rows()) + " bones, " + std::to_string(H.CE.rows()) +
               " cage edges, dim " + std::to_string(H.dim()) + ">";
      });

  m.def(
      "read_triangle_mesh",
      [](const std::string& path) {
        TriMesh t = read_triangle_mesh(path);
        return py::make_tuple(std::move(t.V), std::move(t.F));
      },
      "path"_a, "OBJ, OFF, PLY, STL by extension: (V (#V, 3), F (#F, 3)).");
  m.def("write_obj", &write_obj, "path"_a, "V"_a, "F"_a, "Writes an OBJ atomically.");
  m.def(
      "read_tet_mesh",
      [](const std::string& path) {
        TetMesh t = read_tet_mesh(path);
        return py::make_tuple(std::move(t.V), std::move(t.T), std::move(t.F));
      },
      "path"_a, "Medit .mesh or TetGen .node/.ele: (V (#V, 3), T (#T, 4), F (#F, 3)).");
  m.def(
      "write_medit",
      [](const std::string& path, const Eigen::MatrixXd& V, const Eigen::MatrixXi& T,
         const std::optional<Eigen::MatrixXi>& F) {
        TetMesh t{V, T, F ? *F : Eigen::MatrixXi(0, 3)};
        write_medit(path, t);
      },
      "path"_a, "V"_a, "T"_a, "F"_a = py::none(), "Writes a Medit .mesh atomically.");
  m.def(
      "read_domain",
      [](const std::string& path) {
        DomainFile d = read_domain(path);
        return py::make_tuple(std::move(d.domain.V), std::move(d.domain.T), d.plane_z);
      },
      "path"_a,
      "A domain: a tet mesh (3D) or a planar triangle mesh (2D): (V (#V, dim), T (#T, dim+1), "
      "plane_z).");
  m.def("read_tgf", &read_tgf, "path"_a, "libigl's TGF handles.");
  m.def("read_handles_json", &read_handles_json, "path"_a, "Handles from bbw's JSON schema.");
  m.def("read_handles", &read_handles, "path"_a, "Handles by extension: .tgf or .json.");
  m.def("handles_for_dim", &handles_for_dim, "handles"_a, "dim"_a, "plane_z"_a = 0.0,
        "tol"_a = 1e-9, "Handles in a 2D domain's plane (z dropped) or unchanged in 3D.");
  m.def("read_dmat", &read_dmat, "path"_a, "A libigl DMAT (ASCII or binary).");
  m.def("write_dmat", &write_dmat, "path"_a, "W"_a, "binary"_a = false,
        "Writes a DMAT atomically.");
  m.def("write_csv", &write_csv, "path"_a, "W"_a, "Writes CSV atomically, full precision.");
  m.def(
      "validate_domain",
      [](const Eigen::MatrixXd& V, const Eigen::MatrixXi& T, const std::string& name) {
        validate_domain(Domain{V, T}, name);
      },
      "V"_a, "T"_a, "name"_a = std::string("domain"),
      "Raises InvalidInput naming the first bad vertex or element.");
  m.def("boundary_faces", &boundary_faces, "T"_a, "Boundary triangles of a tet mesh.");

  m.def(
      "boundary_conditions",
      [](const Eigen::MatrixXd& V, const Eigen::MatrixXi& T, const Handles& H, double rel_tol) {
        BoundaryConditions bc = boundary_conditions(V, T, H, rel_tol);
        return py::make_tuple(std::move(bc.b), std::move(bc.bc));
      },
      "V"_a, "T"_a, "handles"_a, "rel_tol"_a = 1e-6,
      "Fixed values of the QP: (b (#b,), bc (#b, #W)). Raises InvalidInput naming the handle "
      "or the unconstrained component.");

  m.def(
      "read_rig",
      [](const std::string& domain, const std::string& handles) {
        Rig r = read_rig(domain, handles);
        py::dict d;
        d["V"] = std::move(r.file.domain.V);
        d["T"] = std::move(r.file.domain.T);
        d["plane_z"] = r.file.plane_z;
        d["handles"] = std::move(r.handles);
        d["b"] = std::move(r.bc.b);
        d["bc"] = std::move(r.bc.bc);
        return d;
      },
      "domain"_a, "handles"_a,
      "A domain file and a handle file read, checked and matched as `bbw weights` does: a "
      "dict with V, T, plane_z, handles (in the domain's dimension), b, bc.");

  m.def("example_names", &example_names, "The bundled examples' names (the first is the default).");
  m.def(
      "make_example",
      [](const std::string& name, int refine) {
        Example ex = make_example(name, refine);
        py::dict d;
        d["name"] = ex.name;
        d["description"] = ex.description;
        d["h"] = ex.h;
        d["V"] = std::move(ex.V);
        d["T"] = std::move(ex.T);
        d["handles"] = std::move(ex.H);
        return d;
      },
      "name"_a = std::string("gingerbread"), "refine"_a = 1,
      "A bundled example (include/bbw/examples.hpp): dict with name, description, h, V, T, "
      "handles.");
}

}  // namespace bbw::py_bind
