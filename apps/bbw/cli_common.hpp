// Shared pieces of the bbw command line: exit codes, progress bar, loading inputs.
#pragma once

#include <Eigen/Core>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string>

#include "bbw/boundary_conditions.hpp"
#include "bbw/handles.hpp"
#include "bbw/io.hpp"
#include "bbw/meshing.hpp"
#include "bbw/weights.hpp"

namespace bbw::cli {

// Exit codes (documented in the README).
enum ExitCode : int {
  kOk = 0,
  kUsage = 1,          // bad command line
  kBadInput = 2,       // a file or its contents are invalid
  kNotConverged = 3,   // the solver stopped without certifying its answer
  kResources = 4,      // out of memory (or over --max-memory) or another system failure
  kInterrupted = 130,  // Ctrl-C (SIGINT) or SIGTERM: stopped cleanly, nothing written
};

// A progress bar on stderr when it is a terminal; nothing otherwise.
class ProgressBar {
 public:
  ProgressBar();
  ~ProgressBar();
  // Suitable as a ProgressFn.
  bool update(double fraction, const char* stage);
  ProgressFn fn();
  void finish();

 private:
  bool tty_;
  int last_permille_ = -1;
  std::string last_stage_;
  bool drawn_ = false;
};

// Automatic domain meshing for `weights` and `mesh` (apps/bbw/cmd_mesh.cpp).
// A DOMAIN needs meshing when it is an SVG or PNG outline or a non-planar triangle surface
// (OBJ, OFF, PLY, STL); a tet mesh is used as it is, and so is a planar triangle mesh unless
// `remesh_planar` (then its outline is meshed).
bool needs_meshing(const std::string& path, bool remesh_planar);
// True when path is a non-planar triangle surface (OBJ, OFF, PLY, STL): the character path.
bool is_surface_3d(const std::string& path);
struct MeshedRig {
  MeshedDomain meshed;          // the domain, its handles (in its dimension) and the report
  BoundaryConditions bc;        // on meshed.domain
  Eigen::MatrixXd user_points;  // the user's own vertices (#P by dim) to write weights for;
                                // empty for SVG / PNG (then the domain's vertices)
  double snap_tol = 1e-6;       // how far outside the domain a user vertex may lie
  double plane_z = 0.0;         // 2D: the z of the user's plane
};
MeshedRig mesh_rig(const std::string& shape_path, const std::string& handles_path,
                   const MeshingOptions& opt);
// Writes a domain: ".mesh" (Medit: tets with their boundary faces, or triangles) or ".obj"
// (2D domains only, z = plane_z).
void write_domain(const std::string& path, const Domain& D, double plane_z);
// One line for stderr: "meshed with tetgen (why): V vertices, T tets in S s".
std::string meshing_brief(const MeshingReport& r, int dim);
nlohmann::json meshing_json(const MeshingReport& r);

// Writes W by the extension of path: ".dmat" (ASCII, or binary when `binary`) or ".csv".
void write_weights(const std::string& path, const Eigen::MatrixXd& W, bool binary);
// Throws Error unless path ends in ".dmat" or ".csv" (checked before any work).
void check_weights_format(const std::string& path);
// Throws Error when two outputs name the same file (empty names are not outputs).
void refuse_same_output(const std::string& a, const std::string& b);

// Throws Error when `out` names the same file as `in`.
void refuse_overwrite(const std::string& out, const std::string& in);
// refuse_overwrite for each output against each input, in that order (empty names are
// not outputs).
void refuse_overwrite_inputs(std::initializer_list<std::string> outputs,
                             std::initializer_list<std::string> inputs);

// Names of the weight functions (from the handles, or "handle j").
std::string weight_name(const Handles& H, int j);

}  // namespace bbw::cli
