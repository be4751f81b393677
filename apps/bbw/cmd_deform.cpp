// `bbw deform`: pose a shape with its weights and handles (LBS or DQS), one pose or a BVH
// sequence; or a rigged glTF (`bbw rig`'s output) by its stored influences.
#include <cctype>
#include <cstdio>
#include <string>

#include "bbw/error.hpp"
#include "bbw/gltf_rig.hpp"
#include "bbw/io.hpp"
#include "bbw/mesh.hpp"
#include "bbw/pose.hpp"
#include "bbw/skinning.hpp"
#include "cli_common.hpp"
#include "commands.hpp"

namespace bbw::cli {

namespace {

std::string lower_ext(const std::string& path) {
  const size_t dot = path.find_last_of('.');
  const size_t slash = path.find_last_of('/');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string ext = path.substr(dot);
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

bool is_tet_path(const std::string& path) {
  const std::string ext = lower_ext(path);
  return ext == ".mesh" || ext == ".node" || ext == ".ele";
}

// "posed_%04d.obj" with frame f. The pattern must hold exactly one %d (optionally %0Nd);
// "%%" is a literal percent sign.
std::string frame_path(const std::string& pattern, int f, bool& ok) {
  std::string out;
  int conversions = 0;
  for (size_t i = 0; i < pattern.size(); ++i) {
    if (pattern[i] != '%') {
      out += pattern[i];
      continue;
    }
    if (i + 1 < pattern.size() && pattern[i + 1] == '%') {
      out += '%';
      ++i;
      continue;
    }
    size_t k = i + 1;
    bool zero = false;
    if (k < pattern.size() && pattern[k] == '0') zero = true, ++k;
    int width = 0;
    while (k < pattern.size() && std::isdigit(static_cast<unsigned char>(pattern[k])) &&
           width < 100)
      width = width * 10 + (pattern[k++] - '0');
    if (k >= pattern.size() || pattern[k] != 'd') {
      ok = false;
      return "";
    }
    std::string num = std::to_string(f);
    while (static_cast<int>(num.size()) < width) num.insert(0, 1, zero ? '0' : ' ');
    out += num;
    ++conversions;
    i = k;
  }
  ok = conversions == 1;
  return out;
}

}  // namespace

int run_deform(const DeformArgs& a) {
  for (const std::string* in : {&a.shape, &a.weights, &a.handles, &a.pose})
    if (!in->empty()) refuse_overwrite(a.output, *in);
  const std::string shape_ext = lower_ext(a.shape);
  const bool gltf = shape_ext == ".glb" || shape_ext == ".gltf";
  if (gltf != (a.weights.empty() && a.handles.empty()) || (!gltf && a.handles.empty())) {
    std::fprintf(stderr,
                 gltf ? "bbw deform: error: %s: a rigged glTF brings its own weights and "
                        "joints; give no W or HANDLES\n"
                      : "bbw deform: error: %s: needs W and HANDLES (only a rigged glTF "
                        "brings its own)\n",
                 a.shape.c_str());
    return kUsage;
  }
  // The shape: all vertices of a tet mesh with its boundary faces, a triangle mesh, or a
  // rigged glTF's skinned parts (one mesh, in the bind pose) with their stored influences.
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  Eigen::MatrixXd W_rig;
  Handles H_rig;
  if (gltf) {
    const GltfRig rig = read_gltf_rig(a.shape);
    const Eigen::Index nj = static_cast<Eigen::Index>(rig.joints.size());
    // The joints as handles: one weight function per joint (JOINTS_n indices), named.
    H_rig.C.resize(nj, 3);
    H_rig.P.resize(nj);
    for (Eigen::Index j = 0; j < nj; ++j) {
      H_rig.C.row(j) = rig.joints[static_cast<size_t>(j)].head.transpose();
      H_rig.P(j) = static_cast<int>(j);
      H_rig.names.push_back(rig.joints[static_cast<size_t>(j)].name);
    }
    Eigen::Index nv = 0, nf = 0;
    for (const GltfPart& p : rig.parts) nv += p.V.rows(), nf += p.F.rows();
    V.resize(nv, 3);
    F.resize(nf, 3);
    W_rig = Eigen::MatrixXd::Zero(nv, nj);
    nv = nf = 0;
    for (const GltfPart& p : rig.parts) {
      V.middleRows(nv, p.V.rows()) = p.V;
      F.middleRows(nf, p.F.rows()) = p.F.array() + static_cast<int>(nv);
      for (Eigen::Index v = 0; v < p.V.rows(); ++v)
        for (Eigen::Index k = 0; k < p.J.cols(); ++k)
          if (p.J(v, k) >= 0) W_rig(nv + v, p.J(v, k)) += p.W(v, k);
      nv += p.V.rows();
      nf += p.F.rows();
    }
  } else if (is_tet_path(a.shape)) {
    TetMesh t = read_tet_mesh(a.shape);
    V = std::move(t.V);
    F = boundary_faces(t.T);
  } else {
    TriMesh t = read_triangle_mesh(a.shape);
    V = std::move(t.V);
    F = std::move(t.F);
  }
  const bool planar = !gltf && !is_tet_path(a.shape) && V.rows() > 0 && is_planar(V);
  const double plane_z = planar ? V(0, 2) : 0.0;
  const int dim = planar ? 2 : 3;
  const Handles H = gltf ? H_rig : handles_for_dim(read_handles(a.handles), dim, plane_z);
  if (!gltf) validate_handles(H, a.handles);
  const Eigen::MatrixXd W = gltf ? W_rig : read_dmat(a.weights);
  if (!gltf && (W.rows() != V.rows() || W.cols() != H.num_weights()))
    throw InvalidInput(a.weights + ": weights are " + std::to_string(W.rows()) + " x " +
                       std::to_string(W.cols()) + ", expected " + std::to_string(V.rows()) + " x " +
                       std::to_string(H.num_weights()) + " (#vertices of " + a.shape +
                       " x #handles of " + a.handles + ")");
  if (a.influences < 0) throw InvalidInput("--influences must be positive");

  // Poses: one, or a sequence from a BVH.
  std::vector<Pose> poses;
  const std::string ext = lower_ext(a.pose);
  bool sequence = false;
  if (gltf && ext != ".json")
    throw InvalidInput(a.pose +
                       ": a rigged glTF takes a .json pose (one transform per joint, "
                       "by joint name: docs/pose-files.md)");
  if (ext == ".json") {
    poses.push_back(read_pose(a.pose, H));
  } else if (ext == ".dmat") {
    poses.push_back(forward_kinematics(H, read_bone_rotations(a.pose, H)));
  } else if (ext == ".bvh") {
    const Motion M = read_bvh(a.pose);
    for (int f = 0; f < M.num_frames(); ++f) {
      try {
        poses.push_back(motion_frame_pose(H, M, f));
      } catch (const InvalidInput& e) {
        throw InvalidInput(a.pose + ": " + e.what());
      }
    }
    sequence = true;
  } else {
    throw InvalidInput(a.pose + ": unknown pose format (expected .json, .dmat or .bvh)");
  }
  std::vector<std::string> outputs;
  if (sequence) {
    for (int f = 0; f < static_cast<int>(poses.size()); ++f) {
      bool ok = false;
      outputs.push_back(frame_path(a.output, f, ok));
      if (!ok) {
        std::fprintf(stderr,
                     "bbw deform: error: -o %s: a BVH pose writes a sequence; give a pattern "
                     "with one %%d, e.g. posed_%%04d.obj\n",
                     a.output.c_str());
        return kUsage;
      }
      for (const std::string* in : {&a.shape, &a.weights, &a.handles, &a.pose})
        refuse_overwrite(outputs.back(), *in);
    }
  } else {
    outputs.push_back(a.output);
  }

  // Influences: exact (all non-zero weights) or the continuous top-k truncation.
  const Eigen::MatrixXd Vd = V.leftCols(dim);
  SparseInfluences exact;
  FixedInfluences<double> fixed;
  PointsT<double> Vr;
  if (a.influences > 0) {
    const TopK top = truncate_top_k(W, a.influences);
    std::fprintf(stderr, "bbw deform: %d influences per vertex, max weight change %.3g\n",
                 a.influences, top.max_deviation);
    fixed = fixed_influences<double>(top, H.num_weights());
    Vr = Vd;
  } else {
    exact = sparse_influences(W);
  }
  // 2D rigs with depths draw their triangles back to front.
  if (dim == 2 && H.depth.size() == H.num_weights() && F.cols() == 3)
    F = depth_sorted_faces(F, vertex_depth(W, H.depth));

  for (size_t f = 0; f < poses.size(); ++f) {
    Eigen::MatrixXd U;
    if (a.influences > 0) {
      PointsT<double> Ur;
      if (a.dqs)
        dqs(Vr, fixed, poses[f], Ur, a.threads);
      else
        lbs(Vr, fixed, poses[f], Ur, a.threads);
      U = Ur;
    } else if (a.dqs) {
      dqs(Vd, exact, poses[f], U, a.threads);
    } else {
      lbs(Vd, exact, poses[f], U, a.threads);
    }
    Eigen::MatrixXd out = Eigen::MatrixXd::Constant(V.rows(), 3, plane_z);
    out.leftCols(dim) = U;
    write_obj(outputs[f], out, F);
  }
  if (sequence)
    std::printf("wrote %zu frames to %s\n", outputs.size(), a.output.c_str());
  else
    std::printf("wrote %s (%d vertices)\n", a.output.c_str(), static_cast<int>(V.rows()));
  return kOk;
}

}  // namespace bbw::cli
