// `bbw export`: a glTF 2.0 skinned mesh (.glb or .gltf) from a shape, its weights and its
// handles, optionally with an animation (a BVH motion or a list of relative-rotation poses).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>

#include "bbw/error.hpp"
#include "bbw/gltf.hpp"
#include "bbw/io.hpp"
#include "bbw/pose.hpp"
#include "cli_common.hpp"
#include "commands.hpp"

namespace bbw::cli {

namespace {

std::string lower_ext(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return e;
}

bool is_tet_mesh(const std::string& path) {
  const std::string e = lower_ext(path);
  return e == ".mesh" || e == ".node" || e == ".ele";
}

GltfAnimation load_animation(const ExportArgs& a, const Handles& H) {
  const int bones = static_cast<int>(H.BE.rows());
  GltfAnimation an;
  if (a.animation.size() == 1 && lower_ext(a.animation[0]) == ".bvh") {
    const Motion M = read_bvh(a.animation[0]);
    if (!(M.frame_time > 0.0)) throw InvalidInput(a.animation[0] + ": frame time must be positive");
    an.name = std::filesystem::path(a.animation[0]).stem().string();
    for (size_t f = 0; f < M.rotations.size(); ++f) {
      an.times.push_back(static_cast<double>(f) * M.frame_time);
      try {
        an.rotations.push_back(motion_frame_rotations(H, M, static_cast<int>(f)));
      } catch (const InvalidInput& e) {
        throw InvalidInput(a.animation[0] + " on " + a.handles + ": " + e.what());
      }
    }
    if (an.times.empty()) throw InvalidInput(a.animation[0] + ": the motion has no frames");
    return an;
  }
  // Poses: the rest pose at t = 0, then pose p at t = p * frame_time.
  if (!(a.frame_time > 0.0)) throw InvalidInput("--frame-time must be positive");
  an.name = "poses";
  an.times.push_back(0.0);
  an.rotations.emplace_back(bones, Eigen::Quaterniond::Identity());
  for (size_t p = 0; p < a.animation.size(); ++p) {
    if (lower_ext(a.animation[p]) == ".bvh")
      throw InvalidInput(a.animation[p] + ": a BVH must be the only --animation file");
    an.times.push_back(static_cast<double>(p + 1) * a.frame_time);
    an.rotations.push_back(read_bone_rotations(a.animation[p], H));
  }
  return an;
}

}  // namespace

int run_export(const ExportArgs& a) {
  const std::string ext = lower_ext(a.output);
  if (ext != ".glb" && ext != ".gltf")
    throw Error(a.output + ": unknown output format '" + ext + "' (use .glb or .gltf)");
  if (a.influences != 4 && a.influences != 8)
    throw Error(a.output + ": --influences must be 4 or 8, got " + std::to_string(a.influences));
  if (a.weight_bits != 8 && a.weight_bits != 16)
    throw Error(a.output + ": --weight-bits must be 8 or 16, got " + std::to_string(a.weight_bits));
  if (a.side_bin && ext != ".gltf") throw Error(a.output + ": --bin needs a .gltf output");
  refuse_overwrite(a.output, a.shape);
  refuse_overwrite(a.output, a.weights);
  refuse_overwrite(a.output, a.handles);
  for (const std::string& p : a.animation) refuse_overwrite(a.output, p);

  // The surface to export: a triangle mesh as it is, a tet mesh's boundary.
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  Eigen::VectorXi keep;  // rows of W to export (tet meshes)
  long shape_vertices = 0;
  if (is_tet_mesh(a.shape)) {
    const TetMesh T = read_tet_mesh(a.shape);
    shape_vertices = T.V.rows();
    const BoundarySurface S = boundary_surface(T.T);
    keep = S.vertices;
    V = T.V(S.vertices, Eigen::all);
    F = S.F;
  } else {
    const TriMesh M = read_triangle_mesh(a.shape);
    shape_vertices = M.V.rows();
    V = M.V;
    F = M.F;
  }
  Handles H = read_handles(a.handles);
  validate_handles(H, a.handles);
  if (H.C.cols() == 2) {  // a 2D rig lies in the plane of the (planar) shape
    H.C.conservativeResize(Eigen::NoChange, 3);
    H.C.col(2).setConstant(V.rows() ? V(0, 2) : 0.0);
  }
  const Eigen::MatrixXd W = read_dmat(a.weights);
  if (W.rows() != shape_vertices)
    throw InvalidInput(a.weights + ": " + std::to_string(W.rows()) + " rows, but " + a.shape +
                       " has " + std::to_string(shape_vertices) + " vertices");
  if (W.cols() != H.num_weights())
    throw InvalidInput(a.weights + ": " + std::to_string(W.cols()) + " columns, but " + a.handles +
                       " has " + std::to_string(H.num_weights()) +
                       " weight functions (point handles, then bones)");

  GltfExportOptions opt;
  opt.influences = a.influences;
  opt.weight_type = a.weight_bits == 8 ? GltfWeightType::u8 : GltfWeightType::u16;
  opt.mesh_name = std::filesystem::path(a.shape).stem().string();
  if (a.side_bin) opt.bin_name = std::filesystem::path(a.output).stem().string() + ".bin";
  if (!a.animation.empty()) opt.animations.push_back(load_animation(a, H));

  const GltfExportReport r = write_gltf_skin(
      a.output, V, F, keep.size() ? Eigen::MatrixXd(W(keep, Eigen::all)) : W, H, opt);
  std::printf(
      "wrote %s: %d vertices, %d triangles, %d joints, %d influences (%d-bit weights); "
      "truncation max deviation %.3g, quantisation max error %.3g",
      a.output.c_str(), r.vertices, r.triangles, r.joints, a.influences, a.weight_bits,
      r.max_deviation, r.max_quantisation);
  if (!opt.animations.empty())
    std::printf("; animation '%s', %zu keys", opt.animations[0].name.c_str(),
                opt.animations[0].times.size());
  if (r.files.size() > 1) std::printf("; buffer %s", r.files[1].c_str());
  std::printf("\n");
  return kOk;
}

}  // namespace bbw::cli
