// `bbw mesh` and the automatic meshing of `bbw weights`: shapes to domains, and the user's
// own vertices embedded in them.
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "bbw/error.hpp"
#include "bbw/mesh.hpp"
#include "cli_common.hpp"
#include "commands.hpp"

namespace bbw::cli {

namespace {

std::string lower_ext(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

bool is_triangle_mesh_ext(const std::string& e) {
  return e == ".obj" || e == ".off" || e == ".ply" || e == ".stl";
}

}  // namespace

bool needs_meshing(const std::string& path, bool remesh_planar) {
  const std::string e = lower_ext(path);
  if (e == ".svg" || e == ".png") return true;
  if (!is_triangle_mesh_ext(e)) return false;
  if (remesh_planar) return true;
  return !is_planar(read_triangle_mesh(path).V);
}

bool is_surface_3d(const std::string& path) {
  return is_triangle_mesh_ext(lower_ext(path)) && !is_planar(read_triangle_mesh(path).V);
}

MeshedRig mesh_rig(const std::string& shape_path, const std::string& handles_path,
                   const MeshingOptions& opt) {
  MeshedRig rig;
  Handles H = read_handles(handles_path);
  validate_handles(H, handles_path);
  const std::string e = lower_ext(shape_path);
  const std::string where = handles_path + " in " + shape_path + ": ";
  try {
    if (is_triangle_mesh_ext(e) && !is_planar(read_triangle_mesh(shape_path).V)) {
      const TriMesh m = read_triangle_mesh(shape_path);
      rig.meshed = mesh_surface_3d(m.V, m.F, handles_for_dim(H, 3, 0.0), opt);
      rig.user_points = m.V;
      // The TetGen path keeps every surface vertex; the robust one follows the surface up
      // to about one tet, so vertices there snap over that distance.
      rig.snap_tol = rig.meshed.report.method == "tetgen" ? 1e-6 : 0.05;
    } else {
      Shape2D shape = read_shape_2d(shape_path);
      if (is_triangle_mesh_ext(e)) {
        const TriMesh m = read_triangle_mesh(shape_path);
        rig.plane_z = m.V.rows() ? m.V(0, 2) : 0.0;
        rig.user_points = m.V.leftCols(2);
      }
      rig.meshed = mesh_shape_2d(shape, handles_for_dim(H, 2, rig.plane_z), opt);
      rig.snap_tol = 1e-3;
    }
    const Domain& D = rig.meshed.domain;
    rig.bc = boundary_conditions(D.V, D.T, rig.meshed.handles);
  } catch (const InvalidInput& err) {
    throw InvalidInput(where + err.what());
  }
  return rig;
}

void write_domain(const std::string& path, const Domain& D, double plane_z) {
  const std::string e = lower_ext(path);
  if (D.dim() == 3) {
    if (e != ".mesh")
      throw Error(path + ": a 3D domain is written as Medit .mesh (tets and boundary faces)");
    write_medit(path, TetMesh{D.V, D.T, boundary_faces(D.T)});
    return;
  }
  if (e != ".obj") throw Error(path + ": a 2D domain is written as .obj");
  Eigen::MatrixXd V3 = Eigen::MatrixXd::Constant(D.V.rows(), 3, plane_z);
  V3.leftCols(2) = D.V;
  write_obj(path, V3, D.T);
}

std::string meshing_brief(const MeshingReport& r, int dim) {
  char buf[160];
  std::snprintf(buf, sizeof buf, ": %ld vertices, %ld %s in %.2f s", r.vertices, r.elements,
                dim == 3 ? "tets" : "triangles", r.seconds);
  std::string s = "meshed with " + r.method + " (" + r.reason + ")" + buf;
  for (const std::string& n : r.notes) s += "; " + n;
  return s;
}

nlohmann::json meshing_json(const MeshingReport& r) {
  return {{"method", r.method},   {"reason", r.reason},     {"notes", r.notes},
          {"seconds", r.seconds}, {"vertices", r.vertices}, {"elements", r.elements}};
}

int run_mesh(const MeshArgs& a) {
  refuse_overwrite_inputs({a.output, a.report}, {a.shape, a.handles});
  refuse_same_output(a.output, a.report);
  ProgressBar bar;
  MeshingOptions opt = a.meshing;
  opt.progress = bar.fn();
  const MeshedRig rig = mesh_rig(a.shape, a.handles, opt);
  bar.finish();
  const Domain& D = rig.meshed.domain;
  std::fprintf(stderr, "bbw mesh: %s\n", meshing_brief(rig.meshed.report, D.dim()).c_str());
  write_domain(a.output, D, rig.plane_z);
  if (!a.report.empty()) {
    nlohmann::json j = meshing_json(rig.meshed.report);
    j["dim"] = D.dim();
    j["constrained_vertices"] = rig.bc.b.size();
    write_file_atomic(a.report, j.dump(2) + "\n");
  }
  return kOk;
}

}  // namespace bbw::cli
