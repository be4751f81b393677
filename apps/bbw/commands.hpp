// The subcommands of `bbw`, each a function of its parsed arguments returning an exit code.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "bbw/boundary_conditions.hpp"

#include "bbw/meshing.hpp"
#include "bbw/weights.hpp"

namespace bbw::cli {

struct WeightsArgs {
  std::string domain, handles, output, report;
  bool binary = false;
  BbwOptions options;
  // Automatic meshing (when DOMAIN is a shape, see needs_meshing).
  std::string domain_out;  // save the meshed domain (.mesh / .obj)
  bool remesh = false;     // mesh a planar triangle mesh's outline instead of using it
  MeshingOptions meshing;
  bool strict = false;  // 3D surfaces: every adaptation of the character path is an error
};
int run_weights(const WeightsArgs& a);

// Shared by `weights` and `demo` (defined in cmd_weights.cpp): the solve with a progress
// bar on a terminal, and the JSON report of a solve (sizes, statuses, KKT, timings).
BbwResult solve_with_progress(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T,
                              const BoundaryConditions& bc, BbwOptions opt);
// names: one per weight function where those are not the handles (a glTF joint's group).
nlohmann::json report_json(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T, const Handles& H,
                           const BoundaryConditions& bc, const BbwOptions& opt,
                           const BbwResult& res, std::vector<std::string> names = {});

// `bbw mesh SHAPE HANDLES -o domain.mesh|.obj`
struct MeshArgs {
  std::string shape, handles, output, report;
  MeshingOptions meshing;
};
int run_mesh(const MeshArgs& a);

struct DemoArgs {
  std::string out_dir = "out/demo";
  std::string example = "gingerbread";
  int threads = 0;
};
int run_demo(const DemoArgs& a);

struct BenchWeightsArgs {
  std::string domain, handles;
  int repeat = 1;
  BbwOptions options;
};
int run_bench_weights(const BenchWeightsArgs& a);

struct DeformArgs {
  std::string shape, weights, handles, pose, output;
  bool dqs = false;
  int influences = 0;  // 0: every non-zero weight (exact)
  int threads = 0;
};
int run_deform(const DeformArgs& a);

struct BenchPoseArgs {
  long vertices = 1200000;
  int handles = 20;
  int repeat = 10;
  int threads = 0;
  std::string data = "../shared/data";  // the hand is timed when DATA/rigs/hand.* exist
  std::string hand_weights;             // else its weights are computed
};
int run_bench_pose(const BenchPoseArgs& a);

struct ExportArgs {
  std::string shape, weights, handles, output;
  int influences = 4;
  int weight_bits = 16;
  bool side_bin = false;               // .gltf: the buffer in a side .bin, not embedded
  std::vector<std::string> animation;  // one .bvh, or relative-rotation pose .dmat files
  double frame_time = 1.0;             // seconds between poses
};
int run_export(const ExportArgs& a);

// `bbw rig IN.glb -o OUT.glb` and `bbw bench rig INPUT [SKELETON]` (cmd_rig.cpp).
struct RigArgs {
  std::string input, output, report;
  int influences = 4;
  std::vector<std::string> exclude_joints;
  bool strict = false;
  MeshingOptions meshing;
  BbwOptions options;
};
int run_rig(const RigArgs& a);
struct BenchRigArgs {
  std::string input, skeleton;
  int influences = 4;
  std::vector<std::string> exclude_joints;
  MeshingOptions meshing;
  BbwOptions options;
  bool quality = false;  // also solve on a domain of 4x the elements and compare (cmd_rig.cpp)
};
int run_bench_rig(const BenchRigArgs& a);
// `bbw demo --example character` (cmd_rig.cpp): the procedural character rigged and posed.
int run_demo_character(const DemoArgs& a);

}  // namespace bbw::cli
