// Skinning (LBS, DQS, top-k), poses (forward kinematics, pseudo-edge rotations, pose
// files) and glTF export.
#include "bbw/skinning.hpp"

#include "bbw/error.hpp"
#include "bbw/gltf.hpp"
#include "bbw/pose.hpp"
#include "common.hpp"

namespace bbw::py_bind {

Pose pose_from_array(const py::array_t<double, py::array::c_style | py::array::forcecast>& a) {
  if (a.ndim() != 3 || (a.shape(1) != 3 && a.shape(1) != 4) || a.shape(2) != 4)
    throw InvalidInput("pose: expected an array of shape (#W, 4, 4) or (#W, 3, 4), got ndim " +
                       std::to_string(a.ndim()));
  Pose pose(static_cast<size_t>(a.shape(0)));
  auto r = a.unchecked<3>();
  for (py::ssize_t k = 0; k < a.shape(0); ++k) {
    Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
    for (py::ssize_t i = 0; i < a.shape(1); ++i)
      for (int j = 0; j < 4; ++j) M(i, j) = r(k, i, j);
    pose[static_cast<size_t>(k)].matrix() = M;
  }
  return pose;
}

py::array_t<double> pose_to_array(const Pose& pose) {
  py::array_t<double> a({static_cast<py::ssize_t>(pose.size()), py::ssize_t(4), py::ssize_t(4)});
  auto w = a.mutable_unchecked<3>();
  for (size_t k = 0; k < pose.size(); ++k)
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) w(static_cast<py::ssize_t>(k), i, j) = pose[k].matrix()(i, j);
  return a;
}

namespace {

using Quats = Eigen::Matrix<double, Eigen::Dynamic, 4>;

std::vector<Eigen::Quaterniond> quats_from(const Eigen::MatrixXd& Q) {
  if (Q.size() > 0 && Q.cols() != 4)
    throw InvalidInput("rotations: expected (#BE, 4) quaternions (x, y, z, w), got " +
                       std::to_string(Q.rows()) + " x " + std::to_string(Q.cols()));
  std::vector<Eigen::Quaterniond> q;
  for (Eigen::Index i = 0; i < Q.rows(); ++i) q.emplace_back(Q(i, 3), Q(i, 0), Q(i, 1), Q(i, 2));
  return q;
}
Eigen::MatrixXd quats_to(const std::vector<Eigen::Quaterniond>& q) {
  Eigen::MatrixXd Q(static_cast<Eigen::Index>(q.size()), 4);
  for (size_t i = 0; i < q.size(); ++i) {
    const auto r = static_cast<Eigen::Index>(i);
    Q(r, 0) = q[i].x(), Q(r, 1) = q[i].y(), Q(r, 2) = q[i].z(), Q(r, 3) = q[i].w();
  }
  return Q;
}

// LBS or DQS as `bbw deform` does it: every non-zero weight (influences 0, exact) or the
// continuous top-k truncation with k = influences.
Eigen::MatrixXd skin(const Eigen::MatrixXd& V, const Eigen::MatrixXd& W, const Pose& pose,
                     int influences, int threads, bool dual) {
  if (influences < 0) throw InvalidInput("influences must be >= 0 (0: every non-zero weight)");
  if (W.rows() != V.rows())
    throw InvalidInput("weights have " + std::to_string(W.rows()) + " rows, V has " +
                       std::to_string(V.rows()));
  if (influences == 0) {
    const SparseInfluences I = sparse_influences(W);
    Eigen::MatrixXd U;
    dual ? dqs(V, I, pose, U, threads) : lbs(V, I, pose, U, threads);
    return U;
  }
  const TopK top = truncate_top_k(W, influences);
  const FixedInfluences<double> I = fixed_influences<double>(top, static_cast<int>(W.cols()));
  const PointsT<double> Vr = V;
  PointsT<double> Ur;
  dual ? dqs(Vr, I, pose, Ur, threads) : lbs(Vr, I, pose, Ur, threads);
  return Eigen::MatrixXd(Ur);
}

}  // namespace

void bind_skinning(py::module_& m) {
  using namespace pybind11::literals;

  m.def(
      "top_k",
      [](const Eigen::MatrixXd& W, int k) {
        TopK t = truncate_top_k(W, k);
        return py::make_tuple(std::move(t.J), std::move(t.W), t.max_deviation);
      },
      "W"_a, "k"_a,
      "Continuous top-k truncation: (J (#V, k) handle indices, -1 for empty slots; W (#V, k) "
      "weights summing to 1; max_deviation).");
  for (const bool dual : {false, true}) {
    m.def(
        dual ? "dqs" : "lbs",
        [dual](const Eigen::MatrixXd& V, const Eigen::MatrixXd& W,
               const py::array_t<double, py::array::c_style | py::array::forcecast>& pose,
               int influences, int threads) {
          const Pose P = pose_from_array(pose);
          py::gil_scoped_release nogil;
          return skin(V, W, P, influences, threads, dual);
        },
        "V"_a, "W"_a, "pose"_a, "influences"_a = 0, "threads"_a = 0,
        dual ? "Dual quaternion skinning (rigid transforms only) of rest positions V (#V, dim) "
               "with weights W (#V, #W) and a pose (#W, 4, 4): (#V, dim). influences 0: every "
               "non-zero weight; k: continuous top-k (as `bbw deform --dqs --influences k`)."
             : "Linear blend skinning of rest positions V (#V, dim) with weights W (#V, #W) and "
               "a pose (#W, 4, 4): (#V, dim). influences 0: every non-zero weight (exact); k: "
               "continuous top-k (as `bbw deform --influences k`).");
  }
  m.def("vertex_depth", &vertex_depth, "W"_a, "handle_depth"_a);
  m.def("depth_sorted_faces", &depth_sorted_faces, "F"_a, "vertex_depth"_a);

  m.def("bone_parents", &bone_parents, "handles"_a, "The parent bone of each bone (-1: root).");
  m.def(
      "forward_kinematics",
      [](const Handles& H, const Eigen::MatrixXd& dQ, const std::optional<Eigen::MatrixXd>& dT) {
        std::vector<Eigen::Vector3d> t;
        if (dT) {
          if (dT->size() > 0 && dT->cols() != 3)
            throw InvalidInput("dT: expected (#BE, 3) translations");
          for (Eigen::Index i = 0; i < dT->rows(); ++i) t.emplace_back(dT->row(i).transpose());
        }
        return pose_to_array(forward_kinematics(H, quats_from(dQ), t));
      },
      "handles"_a, "dQ"_a, "dT"_a = py::none(),
      "Forward kinematics (libigl's convention): dQ (#BE, 4) relative rotations (x, y, z, w) "
      "about each bone's rest parent joint, optional dT (#BE, 3): the pose (#W, 4, 4); point "
      "handles get the identity.");
  m.def(
      "read_bone_rotations",
      [](const std::string& path, const Handles& H) {
        return quats_to(read_bone_rotations(path, H));
      },
      "path"_a, "handles"_a,
      "libigl's relative-rotation .dmat: (#BE, 4) quaternions (x, y, z, w).");
  m.def(
      "read_pose",
      [](const std::string& path, const Handles& H) { return pose_to_array(read_pose(path, H)); },
      "path"_a, "handles"_a, "A pose file (JSON, docs/pose-files.md): (#W, 4, 4).");
  m.def(
      "pseudo_edge_rotations",
      [](const Handles& H,
         const py::array_t<double, py::array::c_style | py::array::forcecast>& pose,
         const std::vector<bool>& enabled) {
        return pose_to_array(pseudo_edge_rotations(H, pose_from_array(pose), enabled));
      },
      "handles"_a, "pose"_a, "enabled"_a = std::vector<bool>{},
      "Automatic rotations at point handles fitted to their pseudo-edge neighbours.");
  m.def(
      "motion_frame_pose",
      [](const Handles& H, const std::string& bvh, int frame) {
        return pose_to_array(motion_frame_pose(H, read_bvh(bvh), frame));
      },
      "handles"_a, "bvh"_a, "frame"_a, "The pose of one frame of a BVH motion, bones by name.");

  m.def(
      "write_gltf",
      [](const std::string& path, const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
         const Eigen::MatrixXd& W, const Handles& H, int influences, int weight_bits,
         const std::string& bin_name, const std::string& mesh_name) {
        GltfExportOptions o;
        o.influences = influences;
        if (weight_bits != 8 && weight_bits != 16)
          throw InvalidInput("weight_bits must be 8 or 16");
        o.weight_type = weight_bits == 8 ? GltfWeightType::u8 : GltfWeightType::u16;
        o.bin_name = bin_name;
        o.mesh_name = mesh_name;
        const GltfExportReport r = write_gltf_skin(path, V, F, W, H, o);
        py::dict d;
        d["vertices"] = r.vertices;
        d["triangles"] = r.triangles;
        d["joints"] = r.joints;
        d["influence_sets"] = r.influence_sets;
        d["max_deviation"] = r.max_deviation;
        d["max_quantisation"] = r.max_quantisation;
        d["files"] = r.files;
        return d;
      },
      "path"_a, "V"_a, "F"_a, "W"_a, "handles"_a, "influences"_a = GltfExportOptions{}.influences,
      "weight_bits"_a = 16, "bin_name"_a = GltfExportOptions{}.bin_name,
      "mesh_name"_a = GltfExportOptions{}.mesh_name,
      "Writes a skinned glTF (.glb or .gltf) atomically; returns what was written.");
  m.def(
      "read_gltf_skin",
      [](const std::string& path) {
        GltfSkin s = read_gltf_skin(path);
        py::dict d;
        d["V"] = Eigen::MatrixXd(s.V.cast<double>());
        d["F"] = std::move(s.F);
        d["J"] = std::move(s.J);
        d["Wq"] = std::move(s.Wq);
        d["W"] = std::move(s.W);
        d["weight_scale"] = s.weight_scale;
        d["joint_names"] = s.joint_names;
        return d;
      },
      "path"_a,
      "The first skinned primitive of a glTF: V, F, J, Wq, W, weight_scale, joint_names.");
}

}  // namespace bbw::py_bind
