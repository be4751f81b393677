#include "viewer.hpp"

#include <GLFW/glfw3.h>
#include <imgui.h>
#include <imgui_impl_glfw.h>
#include <imgui_impl_opengl3.h>
#include <stb_image.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "bbw/boundary_conditions.hpp"
#include "bbw/character.hpp"
#include "bbw/error.hpp"
#include "bbw/examples.hpp"
#include "bbw/gltf_motion.hpp"
#include "bbw/handles_json_writer.hpp"
#include "bbw/io.hpp"
#include "bbw/render.hpp"
#include "bbw/weights.hpp"

namespace bbw::view {

namespace {

std::string lower_ext(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

bool is_tri_ext(const std::string& e) {
  return e == ".obj" || e == ".off" || e == ".ply" || e == ".stl";
}
bool is_tet_ext(const std::string& e) {
  return e == ".mesh" || e == ".node" || e == ".ele";
}

// A distinct colour per handle (golden-ratio hues, HSV with s = 0.65, v = 0.95).
Eigen::Vector3f handle_colour(int j) {
  const double h = std::fmod(0.13 + 0.618033988749895 * j, 1.0) * 6.0;
  const double s = 0.65, v = 0.95;
  auto channel = [&](double n) {
    const double k = std::fmod(n + h, 6.0);
    return static_cast<float>(v - v * s * std::clamp(std::min(k, 4.0 - k), 0.0, 1.0));
  };
  return Eigen::Vector3f(channel(5), channel(3), channel(1));
}

Eigen::Vector3d row3(const Eigen::MatrixXd& C, Eigen::Index i) {
  Eigen::Vector3d x = Eigen::Vector3d::Zero();
  for (Eigen::Index k = 0; k < std::min<Eigen::Index>(3, C.cols()); ++k) x(k) = C(i, k);
  return x;
}

// Removes rows of C that no handle uses and renumbers every index.
void compact(Handles& H) {
  const Eigen::Index n = H.C.rows();
  std::vector<char> used(static_cast<std::size_t>(n), 0);
  for (Eigen::Index j = 0; j < H.P.size(); ++j) used[static_cast<std::size_t>(H.P(j))] = 1;
  for (Eigen::Index i = 0; i < H.BE.size(); ++i) used[static_cast<std::size_t>(H.BE(i))] = 1;
  std::vector<int> map(static_cast<std::size_t>(n), -1);
  int m = 0;
  for (Eigen::Index i = 0; i < n; ++i)
    if (used[static_cast<std::size_t>(i)]) map[static_cast<std::size_t>(i)] = m++;
  Eigen::MatrixXd C(m, H.C.cols());
  for (Eigen::Index i = 0; i < n; ++i)
    if (map[static_cast<std::size_t>(i)] >= 0) C.row(map[static_cast<std::size_t>(i)]) = H.C.row(i);
  H.C = C;
  for (Eigen::Index j = 0; j < H.P.size(); ++j) H.P(j) = map[static_cast<std::size_t>(H.P(j))];
  for (Eigen::Index i = 0; i < H.BE.size(); ++i) H.BE(i) = map[static_cast<std::size_t>(H.BE(i))];
  auto remap_edges = [&](Eigen::MatrixXi& E) {
    std::vector<Eigen::Index> keep;
    for (Eigen::Index r = 0; r < E.rows(); ++r) {
      bool ok = true;
      for (Eigen::Index c = 0; c < E.cols(); ++c)
        ok = ok && map[static_cast<std::size_t>(E(r, c))] >= 0;
      if (ok) keep.push_back(r);
    }
    Eigen::MatrixXi out(static_cast<Eigen::Index>(keep.size()), E.cols());
    for (std::size_t k = 0; k < keep.size(); ++k)
      for (Eigen::Index c = 0; c < E.cols(); ++c)
        out(static_cast<Eigen::Index>(k), c) = map[static_cast<std::size_t>(E(keep[k], c))];
    E = out;
  };
  remap_edges(H.CE);
  remap_edges(H.PE);
  remap_edges(H.CF);
}

void append_row(Eigen::MatrixXi& E, int a, int b) {
  if (E.cols() != 2) E.resize(0, 2);
  E.conservativeResize(E.rows() + 1, 2);
  E(E.rows() - 1, 0) = a;
  E(E.rows() - 1, 1) = b;
}

Eigen::Matrix4f perspective(double fovy, double aspect, double znear, double zfar) {
  const double f = 1.0 / std::tan(fovy / 2);
  Eigen::Matrix4d P = Eigen::Matrix4d::Zero();
  P(0, 0) = f / aspect;
  P(1, 1) = f;
  P(2, 2) = (zfar + znear) / (znear - zfar);
  P(2, 3) = 2 * zfar * znear / (znear - zfar);
  P(3, 2) = -1;
  return P.cast<float>();
}

// Per-group weights (#V by G) as per-handle weights (#V by #groups): a group's weight goes
// to its first handle, so rotating that bone moves what the joint moves.
Eigen::MatrixXd group_to_handles(const Eigen::MatrixXd& Wg, const Eigen::VectorXi& groups) {
  Eigen::MatrixXd W = Eigen::MatrixXd::Zero(Wg.rows(), groups.size());
  std::vector<char> seen(static_cast<std::size_t>(Wg.cols()), 0);
  for (Eigen::Index h = 0; h < groups.size(); ++h) {
    const int g = groups(h);
    if (g < 0 || g >= Wg.cols() || seen[static_cast<std::size_t>(g)]) continue;
    seen[static_cast<std::size_t>(g)] = 1;
    W.col(h) = Wg.col(g);
  }
  return W;
}

std::string weights_brief(const BbwResult& r) {
  return "bbw weights: " + r.brief_report();
}

}  // namespace

Viewer::Viewer(GLFWwindow* window) : window_(window), scene_(std::make_unique<GlScene>()) {}

Viewer::~Viewer() {
  cancel_compute();
  if (worker_.joinable()) worker_.join();
}

void Viewer::fail(const std::string& message) {
  error_ = message;
  std::fprintf(stderr, "bbw view: error: %s\n", message.c_str());
}

void Viewer::clear() {
  cancel_compute();
  if (worker_.joinable()) worker_.join();
  kind_ = ShapeKind::none;
  shape_path_.clear();
  handles_path_.clear();
  weights_path_.clear();
  V_.resize(0, 3);
  F_.resize(0, 3);
  domain_ = Domain{};
  surface_ = TriMesh{};
  rig_parts_.clear();
  rig_groups_.resize(0);
  shape2d_ = Shape2D{};
  picture_.clear();
  picture_w_ = picture_h_ = 0;
  scene_->clear_texture();
  H_ = Handles{};
  H_.C.resize(0, 2);
  W_.resize(0, 0);
  motion_.reset();
  motion_path_.clear();
  selected_ = dragging_ = chain_joint_ = -1;
  cage_vertices_.clear();
  error_.clear();
  messages_.clear();
  y_down_ = false;
  plane_z_ = 0.0;
  set_display(Eigen::MatrixXd(0, 3), Eigen::MatrixXi(0, 3));
  handles_changed();
}

void Viewer::set_display(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  V_ = V;
  F_ = F;
  Eigen::MatrixXd uv;
  if (kind_ == ShapeKind::picture && picture_w_ > 0) {
    uv.resize(V.rows(), 2);
    uv.col(0) = V.col(0) / picture_w_;
    uv.col(1) = V.col(1) / picture_h_;
  }
  scene_->set_mesh(V_, F_, uv);
  Vrest_f_ = V_.leftCols(dim_).cast<float>();
  W_.resize(0, 0);
  pose_dirty_ = true;
}

void Viewer::show_domain(const Domain& d) {
  kind_ = ShapeKind::domain;
  dim_ = d.V.cols() == 2 ? 2 : 3;
  domain_ = d;
  Eigen::MatrixXd V3 = Eigen::MatrixXd::Zero(d.V.rows(), 3);
  V3.leftCols(d.V.cols()) = d.V;
  set_display(V3, dim_ == 2 ? d.T : boundary_faces(d.T));
}

void Viewer::show_triangles(const TriMesh& m, const std::string& source) {
  if (m.V.rows() > 0 && is_planar(m.V)) {
    const Domain d{m.V.leftCols(2), m.F};
    validate_domain(d, source);
    show_domain(d);
    plane_z_ = m.V(0, 2);
  } else {
    kind_ = ShapeKind::surface;
    dim_ = 3;
    surface_ = m;
    set_display(m.V, m.F);
  }
}

void Viewer::show_rig(const GltfRig& rig) {
  kind_ = ShapeKind::surface;
  dim_ = 3;
  rig_parts_ = rig.surface_parts();
  rig_groups_ = rig.groups;
  Eigen::Index nv = 0, nf = 0;
  for (const GltfPart& p : rig.parts) nv += p.V.rows(), nf += p.F.rows();
  surface_.V.resize(nv, 3);
  surface_.F.resize(nf, 3);
  const Eigen::Index G = static_cast<Eigen::Index>(rig.group_joint.size());
  Eigen::MatrixXd Wg = Eigen::MatrixXd::Zero(nv, G);
  long off_joints = 0, unweighted = 0, stored = 0;
  nv = nf = 0;
  for (const GltfPart& p : rig.parts) {
    surface_.V.middleRows(nv, p.V.rows()) = p.V;
    surface_.F.middleRows(nf, p.F.rows()) = p.F.array() + static_cast<int>(nv);
    stored += p.J.cols() > 0;
    for (Eigen::Index v = 0; v < p.V.rows(); ++v) {
      bool off = false;
      for (Eigen::Index k = 0; k < p.J.cols(); ++k) {
        const int j = p.J(v, k);
        if (j < 0 || p.W(v, k) <= 0) continue;
        // A joint that is not bound (its handle outside the skin, excluded): its weight
        // goes to its nearest bound ancestor, which moves it in the glTF's pose too.
        int a = j;
        while (a >= 0 && rig.joints[static_cast<std::size_t>(a)].group < 0)
          a = rig.joints[static_cast<std::size_t>(a)].parent;
        off = off || a != j;
        if (a >= 0) Wg(nv + v, rig.joints[static_cast<std::size_t>(a)].group) += p.W(v, k);
      }
      const double sum = Wg.row(nv + v).sum();
      if (sum > 0)
        Wg.row(nv + v) /= sum;
      else
        ++unweighted;
      off_joints += off;
    }
    nv += p.V.rows();
    nf += p.F.rows();
  }
  set_display(surface_.V, surface_.F);
  H_ = rig.handles;
  for (const std::string& n : rig.notes) messages_.push_back(n);
  if (stored == 0) {
    messages_.push_back("the file stores no influences: compute the weights");
    return;
  }
  if (off_joints > 0)
    messages_.push_back(std::to_string(off_joints) +
                        " vertices have weight on joints that are not bound: moved to their "
                        "nearest bound ancestor");
  if (unweighted > 0) {
    messages_.push_back(std::to_string(unweighted) +
                        " vertices have no weight on a bound joint: compute the weights");
    return;
  }
  set_weights(group_to_handles(Wg, rig_groups_));
  weights_path_ = rig.path;
  messages_.push_back(
      "weights: the file's stored influences (Compute recomputes them as "
      "bbw rig does)");
}

bool Viewer::open(const std::string& shape, const std::string& handles,
                  const std::string& weights) {
  if (lower_ext(shape) == ".json" && handles.empty() && weights.empty() && is_scene_file(shape))
    return load_scene(shape);
  clear();
  try {
    const std::string e = lower_ext(shape);
    if (shape.rfind("example:", 0) == 0) {
      const Example ex = make_example(shape.substr(8));
      show_domain(Domain{ex.V, ex.T});
      H_ = ex.H;
    } else if (e == ".png") {
      shape2d_ = read_png_shape(shape);
      int w = 0, h = 0, n = 0;
      stbi_uc* px = stbi_load(shape.c_str(), &w, &h, &n, 4);
      if (!px) throw ParseError(shape, 0, std::string("cannot read PNG: ") + stbi_failure_reason());
      picture_.assign(px, px + static_cast<std::size_t>(w) * h * 4);
      stbi_image_free(px);
      picture_w_ = w;
      picture_h_ = h;
      scene_->set_texture(picture_, w, h);
      kind_ = ShapeKind::picture;
      dim_ = 2;
      y_down_ = true;
    } else if (e == ".svg") {
      shape2d_ = read_svg_shape(shape);
      kind_ = ShapeKind::outline;
      dim_ = 2;
      y_down_ = true;
    } else if (is_tet_ext(e)) {
      DomainFile d = read_domain(shape);
      validate_domain(d.domain, shape);
      show_domain(d.domain);
    } else if (is_tri_ext(e)) {
      show_triangles(read_triangle_mesh(shape), shape);
    } else if (e == ".glb" || e == ".gltf") {
      show_rig(read_gltf_rig(shape));
    } else {
      throw Error(shape + ": unknown shape format '" + e +
                  "' (expected .obj .off .ply .stl .mesh .node .ele .svg .png .glb .gltf)");
    }
    shape_path_ = shape;
  } catch (const std::exception& ex) {
    clear();
    fail(ex.what());
    return false;
  }
  handles_changed();
  fit_view();
  if (!handles.empty() && !load_handles(handles)) return false;
  if (!weights.empty() && !load_weights(weights)) return false;
  return true;
}

bool Viewer::open_any(const std::string& path) {
  const std::string e = lower_ext(path);
  if (e == ".json" && is_scene_file(path)) return load_scene(path);
  if (e == ".tgf" || e == ".json") {
    // A JSON file is a handle file unless handles are open and it reads as a pose.
    if (e == ".json" && H_.num_weights() > 0) {
      try {
        (void)read_handles(path);
      } catch (const Error&) {
        return load_pose(path);
      }
    }
    return load_handles(path);
  }
  if (e == ".dmat") {
    // Weights when the row count matches the shape, else bone rotations.
    try {
      const Eigen::MatrixXd M = read_dmat(path);
      if (M.rows() == V_.rows() && V_.rows() > 0) return load_weights(path);
    } catch (const Error& ex) {
      fail(ex.what());
      return false;
    }
    return load_pose(path);
  }
  // A glTF is a motion for the bones open, else a rigged shape.
  if (e == ".bvh" || ((e == ".glb" || e == ".gltf") && H_.BE.rows() > 0)) return load_motion(path);
  return open(path);
}

bool Viewer::load_handles(const std::string& path) {
  const bool ok = guarded([&] {
    if (kind_ == ShapeKind::none) throw Error(path + ": open a shape before its handles");
    Handles H = read_handles(path);
    validate_handles(H, path);
    double z = plane_z_;
    if (dim_ == 2 && H.C.cols() == 3 && H.C.rows() > 0 && kind_ != ShapeKind::domain) z = H.C(0, 2);
    H_ = handles_for_dim(H, dim_, z);
    handles_path_ = path;
  });
  if (ok) handles_changed();
  return ok;
}

bool Viewer::load_weights(const std::string& path) {
  return guarded([&] {
    if (kind_ == ShapeKind::picture || kind_ == ShapeKind::outline)
      if (V_.rows() == 0)
        throw Error(path + ": a picture's weights live on its meshed domain; compute them");
    Eigen::MatrixXd W = read_dmat(path);
    if (W.rows() != V_.rows() || W.cols() != H_.num_weights())
      throw InvalidInput(path + ": weights are " + std::to_string(W.rows()) + " x " +
                         std::to_string(W.cols()) + ", expected " + std::to_string(V_.rows()) +
                         " x " + std::to_string(H_.num_weights()) +
                         " (#vertices of the shape x #handles)");
    set_weights(W);
    weights_path_ = path;
  });
}

bool Viewer::load_pose(const std::string& path) {
  const std::string e = lower_ext(path);
  if (e == ".bvh" || e == ".glb" || e == ".gltf") return load_motion(path);
  return guarded([&] {
    if (e == ".dmat") {
      bone_dq_ = read_bone_rotations(path, H_);
      std::fill(bone_dt_.begin(), bone_dt_.end(), Eigen::Vector3d::Zero());
    } else if (e == ".json") {
      set_pose(read_pose(path, H_));
    } else {
      throw Error(path + ": unknown pose format (expected .json, .dmat, .bvh, .glb or .gltf)");
    }
    pose_dirty_ = true;
  });
}

bool Viewer::save_handles(const std::string& path) {
  return guarded([&] {
    const std::string e = lower_ext(path);
    if (e == ".tgf") {
      write_handles_tgf(path, H_, plane_z_);
      messages_.push_back("wrote " + path);
      return;
    }
    if (e != ".json") throw Error(path + ": handles are saved as .tgf or .json");
    const std::vector<int> order = write_handles_json(path, H_);
    bool same = true;
    for (std::size_t k = 0; k < order.size(); ++k) same = same && order[k] == int(k);
    messages_.push_back("wrote " + path);
    if (same) return;
    // The file numbers the handles in its own order: take it, so what is saved next (the
    // weights) matches the file.
    adopt_order(read_handles_json(path), order);
    messages_.push_back("the handles are renumbered in the file's order");
  });
}

void Viewer::adopt_order(const Handles& R, const std::vector<int>& order) {
  const int np = static_cast<int>(H_.P.size());
  std::vector<Eigen::Affine3d> point_T(static_cast<std::size_t>(np));
  std::vector<Eigen::Quaterniond> dq(bone_dq_.size());
  std::vector<Eigen::Vector3d> dt(bone_dt_.size());
  std::vector<int> new_of_old(order.size());
  for (std::size_t k = 0; k < order.size(); ++k) {
    const int j = order[k];
    new_of_old[static_cast<std::size_t>(j)] = static_cast<int>(k);
    if (static_cast<int>(k) < np) {
      point_T[k] = point_T_[static_cast<std::size_t>(j)];
    } else {
      dq[k - np] = bone_dq_[static_cast<std::size_t>(j - np)];
      dt[k - np] = bone_dt_[static_cast<std::size_t>(j - np)];
    }
  }
  Eigen::MatrixXd W;
  if (W_.rows() > 0) {
    W.resize(W_.rows(), W_.cols());
    for (std::size_t k = 0; k < order.size(); ++k) W.col(Eigen::Index(k)) = W_.col(order[k]);
  }
  std::optional<MotionFrames> motion = motion_;
  if (motion)
    for (std::size_t f = 0; f < motion->dq.size(); ++f)
      for (std::size_t k = std::size_t(np); k < order.size(); ++k) {
        motion->dq[f][k - np] = motion_->dq[f][static_cast<std::size_t>(order[k] - np)];
        motion->dt[f][k - np] = motion_->dt[f][static_cast<std::size_t>(order[k] - np)];
      }
  const int selected = selected_ >= 0 ? new_of_old[static_cast<std::size_t>(selected_)] : -1;
  const std::string motion_path = motion_path_;
  const int frame = frame_;
  H_ = R;
  handles_changed();  // drops the weights and the motion: restored below
  if (W.rows() > 0) set_weights(W);
  point_T_ = point_T;
  bone_dq_ = dq;
  bone_dt_ = dt;
  motion_ = motion;
  motion_path_ = motion_path;
  frame_ = frame;
  select(selected);
  pose_dirty_ = true;
}

bool Viewer::save_weights(const std::string& path) {
  return guarded([&] {
    if (W_.rows() == 0) throw Error(path + ": no weights yet: compute or load them");
    if (lower_ext(path) != ".dmat") throw Error(path + ": weights are saved as .dmat");
    write_dmat(path, W_);
    messages_.push_back("wrote " + path);
  });
}

void Viewer::handles_changed() {
  const int m = H_.num_weights();
  if (W_.cols() != m || W_.rows() != V_.rows()) {
    if (W_.size() > 0) messages_.push_back("handles changed: compute the weights again");
    W_.resize(0, 0);
    scene_->clear_influences();
    if (V_.rows() > 0) update_draw_order();
  }
  point_T_.assign(static_cast<std::size_t>(H_.P.size()), Eigen::Affine3d::Identity());
  bone_dq_.assign(static_cast<std::size_t>(H_.BE.rows()), Eigen::Quaterniond::Identity());
  bone_dt_.assign(static_cast<std::size_t>(H_.BE.rows()), Eigen::Vector3d::Zero());
  // A motion plays on the skeleton it was loaded for.
  motion_.reset();
  motion_path_.clear();
  playing = false;
  if (selected_ >= m) selected_ = m - 1;
  pose_dirty_ = true;
  update_colours();
}

void Viewer::reset_pose() {
  std::fill(point_T_.begin(), point_T_.end(), Eigen::Affine3d::Identity());
  std::fill(bone_dq_.begin(), bone_dq_.end(), Eigen::Quaterniond::Identity());
  std::fill(bone_dt_.begin(), bone_dt_.end(), Eigen::Vector3d::Zero());
  playing = false;
  frame_ = 0;
  pose_dirty_ = true;
}

void Viewer::set_pose(const Pose& T) {
  const int np = static_cast<int>(H_.P.size());
  if (static_cast<int>(T.size()) != H_.num_weights())
    return fail("a pose of " + std::to_string(T.size()) + " transforms for " +
                std::to_string(H_.num_weights()) + " handles");
  for (int j = 0; j < np; ++j)
    point_T_[static_cast<std::size_t>(j)] = T[static_cast<std::size_t>(j)];
  // Bones: the forward-kinematics state that reproduces T (exactly for rigid transforms):
  // dQ_i = Q_p^-1 Q_i, and the parent joint r's move dT_i = A_p^-1 (T_i r) - r (roots: A_p
  // the identity).
  const Eigen::VectorXi parents = bone_parents(H_);
  std::vector<int> scaled;
  auto rotation = [](const Eigen::Affine3d& A) {
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(A.linear(), Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d R = svd.matrixU() * svd.matrixV().transpose();
    if (R.determinant() < 0) {
      Eigen::Matrix3d U = svd.matrixU();
      U.col(2) *= -1;
      R = U * svd.matrixV().transpose();
    }
    return Eigen::Quaterniond(R).normalized();
  };
  for (Eigen::Index i = 0; i < H_.BE.rows(); ++i) {
    const Eigen::Affine3d& Ti = T[static_cast<std::size_t>(np + i)];
    const Eigen::Matrix3d L = Ti.linear();
    if ((L.transpose() * L - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6)
      scaled.push_back(static_cast<int>(np + i));
    const int p = parents(i);
    const Eigen::Affine3d Ap =
        p < 0 ? Eigen::Affine3d::Identity() : T[static_cast<std::size_t>(np + p)];
    const Eigen::Vector3d r = row3(H_.C, H_.BE(i, 0));
    bone_dq_[static_cast<std::size_t>(i)] =
        (p < 0 ? rotation(Ti) : rotation(Ap).conjugate() * rotation(Ti)).normalized();
    bone_dt_[static_cast<std::size_t>(i)] = Ap.inverse() * (Ti * r) - r;
  }
  for (int j : scaled)
    messages_.push_back(H_.describe(j) +
                        ": the pose scales or shears it; the viewer keeps its rotation");
  pose_dirty_ = true;
}

void Viewer::set_weights(const Eigen::MatrixXd& W) {
  W_ = W;
  const TopK top = truncate_top_k(W_, kGpuInfluences);
  top_k_deviation_ = top.max_deviation;
  influences_ = fixed_influences<float>(top, static_cast<int>(W_.cols()));
  scene_->set_influences(influences_);
  update_draw_order();
  update_colours();
  pose_dirty_ = true;
}

void Viewer::update_colours() {
  if (V_.rows() == 0) return;
  if (W_.rows() != V_.rows()) {
    scene_->set_scalar(Eigen::VectorXf::Zero(V_.rows()));
    return;
  }
  if (selected_ >= 0 && selected_ < W_.cols())
    scene_->set_scalar(W_.col(selected_).cast<float>());
  else
    scene_->set_scalar(Eigen::VectorXf::Zero(V_.rows()));
  Eigen::MatrixXf palette(W_.cols(), 3);
  for (int j = 0; j < W_.cols(); ++j) palette.row(j) = handle_colour(j).transpose();
  scene_->set_colours(W_.cast<float>() * palette);
}

void Viewer::ensure_names() {
  const int np = static_cast<int>(H_.P.size());
  if (static_cast<int>(H_.names.size()) == H_.num_weights()) return;
  H_.names.resize(static_cast<std::size_t>(H_.num_weights()));
  for (int j = 0; j < H_.num_weights(); ++j)
    if (H_.names[static_cast<std::size_t>(j)].empty())
      H_.names[static_cast<std::size_t>(j)] =
          j < np ? "point " + std::to_string(j) : "bone " + std::to_string(j - np);
}

bool Viewer::rename(int j, const std::string& name) {
  if (j < 0 || j >= H_.num_weights()) return fail("no handle " + std::to_string(j)), false;
  ensure_names();
  H_.names[static_cast<std::size_t>(j)] = name;
  name_of_ = -1;  // the panel's name field shows it
  return true;
}

bool Viewer::set_depth(int j, double depth) {
  if (j < 0 || j >= H_.num_weights()) return fail("no handle " + std::to_string(j)), false;
  if (dim_ != 2) return fail("depth values are for 2D shapes"), false;
  if (H_.depth.size() != H_.num_weights()) H_.depth = Eigen::VectorXd::Zero(H_.num_weights());
  H_.depth(j) = depth;
  if (V_.rows() > 0) update_draw_order();
  return true;
}

bool Viewer::load_motion(const std::string& path) {
  return guarded([&] {
           MotionFrames mf;
           const int np = static_cast<int>(H_.P.size());
           const Eigen::Index nb = H_.BE.rows();
           const std::string e = lower_ext(path);
           if (e == ".glb" || e == ".gltf") {
             const BoneMotion bm = read_gltf_bone_motion(path, H_);
             mf.times = bm.times;
             mf.dq = bm.rotations;
             mf.dt.assign(bm.times.size(),
                          std::vector<Eigen::Vector3d>(static_cast<std::size_t>(nb),
                                                       Eigen::Vector3d::Zero()));
             for (const std::string& n : bm.notes) messages_.push_back(path + ": " + n);
           } else {
             const Motion M = read_bvh(path);
             // Each root's joint move: the frame pose's displacement of it.
             const Eigen::VectorXi parents = bone_parents(H_);
             for (int f = 0; f < M.num_frames(); ++f) {
               mf.times.push_back(f * M.frame_time);
               mf.dq.push_back(motion_frame_rotations(H_, M, f));
               const Pose T = motion_frame_pose(H_, M, f);
               std::vector<Eigen::Vector3d> dt(static_cast<std::size_t>(nb),
                                               Eigen::Vector3d::Zero());
               for (Eigen::Index i = 0; i < nb; ++i)
                 if (parents(i) < 0) {
                   const Eigen::Vector3d r = row3(H_.C, H_.BE(i, 0));
                   dt[static_cast<std::size_t>(i)] = T[static_cast<std::size_t>(np + i)] * r - r;
                 }
               mf.dt.push_back(std::move(dt));
             }
           }
           if (mf.num_frames() == 0) throw ParseError(path, 0, "the motion has no frames");
           motion_ = std::move(mf);
           motion_path_ = path;
         }) &&
         set_motion_frame(0);
}

void Viewer::toggle_play() {
  playing = !playing;
  if (motion_) play_time_ = motion_->times[static_cast<std::size_t>(frame_)];
}

bool Viewer::set_motion_frame(int f) {
  if (!motion_) return fail("no motion loaded (a .bvh, .glb or .gltf)"), false;
  if (f < 0 || f >= motion_->num_frames())
    return fail(motion_path_ + ": no frame " + std::to_string(f) + " (it has " +
                std::to_string(motion_->num_frames()) + ")"),
           false;
  bone_dq_ = motion_->dq[static_cast<std::size_t>(f)];
  bone_dt_ = motion_->dt[static_cast<std::size_t>(f)];
  frame_ = f;
  pose_dirty_ = true;
  return true;
}

Eigen::MatrixXi Viewer::drawn_faces() const {
  const bool layered = dim_ == 2 && W_.rows() == V_.rows() && W_.rows() > 0 &&
                       H_.depth.size() == W_.cols() && (H_.depth.array() != 0.0).any();
  return layered ? depth_sorted_faces(F_, vertex_depth(W_, H_.depth)) : F_;
}

void Viewer::drawn_surface(Eigen::VectorXi& used, Eigen::MatrixXi& F) const {
  const Eigen::MatrixXi D = drawn_faces();
  std::vector<int> map(static_cast<std::size_t>(V_.rows()), -1);
  for (Eigen::Index k = 0; k < F_.size(); ++k) map[static_cast<std::size_t>(F_(k))] = 0;
  int n = 0;
  for (int& m : map)
    if (m == 0) m = n++;
  used.resize(n);
  for (Eigen::Index v = 0; v < V_.rows(); ++v)
    if (map[static_cast<std::size_t>(v)] >= 0) used(map[static_cast<std::size_t>(v)]) = int(v);
  F.resize(D.rows(), 3);
  for (Eigen::Index k = 0; k < D.size(); ++k) F(k) = map[static_cast<std::size_t>(D(k))];
}

void Viewer::select(int j) {
  selected_ = (j >= 0 && j < H_.num_weights()) ? j : -1;
  update_colours();
}

// ------------------------------------------------------------------------------ compute

void Viewer::start_compute() {
  if (computing()) return;
  error_.clear();
  if (kind_ == ShapeKind::none) return fail("open a shape first");
  if (H_.num_weights() == 0) return fail("add or load handles first");
  cancel_ = false;
  progress_ = 0.0;
  done_ = false;
  stage_ = "starting";
  messages_.clear();
  // The worker owns copies: the UI may keep editing while it runs (its result is then
  // dropped, see poll_compute).
  const ShapeKind kind = kind_;
  const Domain domain = domain_;
  const TriMesh surface = surface_;
  const Shape2D shape = shape2d_;
  const Handles H = H_;
  const std::string source = shape_path_;
  const std::vector<SurfacePart> rig_parts = rig_parts_;
  // The joints' groups, while the handles are still the file's.
  const Eigen::VectorXi groups =
      rig_groups_.size() == H_.num_weights() ? rig_groups_ : Eigen::VectorXi();
  worker_ = std::thread([this, kind, domain, surface, shape, H, source, rig_parts, groups]() {
    ComputeResult r;
    const ProgressFn progress = [this](double f, const char* stage) {
      progress_ = f;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        stage_ = stage;
      }
      return !cancel_.load();
    };
    try {
      BbwOptions opt;
      opt.progress = progress;
      MeshingOptions mo;
      mo.progress = progress;
      auto brief = [](const MeshingReport& m, int dim) {
        char buf[160];
        std::snprintf(buf, sizeof buf, ": %ld vertices, %ld %s in %.2f s", m.vertices, m.elements,
                      dim == 3 ? "tets" : "triangles", m.seconds);
        std::string s = "meshed with " + m.method + " (" + m.reason + ")" + buf;
        for (const std::string& n : m.notes) s += "; " + n;
        return s;
      };
      BbwResult res;
      if (kind == ShapeKind::domain) {
        const BoundaryConditions bc = boundary_conditions(domain.V, domain.T, H);
        res = bbw(domain.V, domain.T, bc.b, bc.bc, opt);
        r.W = res.W;
      } else if (kind == ShapeKind::surface && !rig_parts.empty()) {
        // A rigged glTF: its parts and joint groups, as `bbw rig` binds them.
        CharacterOptions co;
        co.meshing = mo;
        co.solve = opt;
        co.groups = groups;
        CharacterWeights cw = character_weights(rig_parts, H, co);
        r.messages.push_back(brief(cw.domain.report, 3));
        for (const Adaptation& x : cw.adaptations)
          r.messages.push_back("adapted (" + x.kind + "): " + x.message);
        res = std::move(cw.result);
        Eigen::Index nv = 0;
        for (const Eigen::MatrixXd& Wp : cw.W) nv += Wp.rows();
        Eigen::MatrixXd Wg(nv, cw.W.empty() ? 0 : cw.W[0].cols());
        nv = 0;
        for (const Eigen::MatrixXd& Wp : cw.W) Wg.middleRows(nv, Wp.rows()) = Wp, nv += Wp.rows();
        r.W = groups.size() > 0 ? group_to_handles(Wg, groups) : Wg;
      } else if (kind == ShapeKind::surface) {
        // The character path, as `bbw weights SURFACE HANDLES`: adapted where it must be,
        // each adaptation reported.
        std::vector<SurfacePart> parts(1);
        parts[0].name = std::filesystem::path(source).filename().string();
        parts[0].V = surface.V;
        parts[0].F = surface.F;
        CharacterOptions co;
        co.meshing = mo;
        co.solve = opt;
        CharacterWeights cw = character_weights(parts, H, co);
        r.messages.push_back(brief(cw.domain.report, 3));
        for (const Adaptation& x : cw.adaptations)
          r.messages.push_back("adapted (" + x.kind + "): " + x.message);
        res = std::move(cw.result);
        r.W = std::move(cw.W[0]);
      } else {
        const MeshedDomain md = mesh_shape_2d(shape, H, mo);
        r.messages.push_back(brief(md.report, 2));
        const BoundaryConditions bc = boundary_conditions(md.domain.V, md.domain.T, md.handles);
        res = bbw(md.domain.V, md.domain.T, bc.b, bc.bc, opt);
        r.new_mesh = true;
        r.V = Eigen::MatrixXd::Zero(md.domain.V.rows(), 3);
        r.V.leftCols(2) = md.domain.V;
        r.F = md.domain.T;
        r.W = res.W;
      }
      r.messages.push_back(weights_brief(res));
      if (res.status == SolveStatus::cancelled) {
        r.error = "cancelled";
      } else if (!res.usable()) {
        r.error = res.shortfall(opt.accuracy, opt.tol);
      } else {
        if (!res.ok()) r.messages.push_back(res.shortfall(opt.accuracy, opt.tol));
        r.ok = true;
      }
    } catch (const std::exception& ex) {
      r.error = ex.what();
    }
    std::lock_guard<std::mutex> lock(mutex_);
    result_ = std::move(r);
    done_ = true;
  });
}

void Viewer::cancel_compute() {
  cancel_ = true;
}

void Viewer::poll_compute() {
  if (!worker_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!done_) return;
  }
  worker_.join();
  ComputeResult r = std::move(result_);
  messages_ = r.messages;
  if (!r.ok) {
    fail(r.error);
    return;
  }
  if (r.new_mesh) set_display(r.V, r.F);
  if (r.W.rows() != V_.rows() || r.W.cols() != H_.num_weights()) {
    fail("the handles changed while the weights were computed: compute again");
    return;
  }
  set_weights(r.W);
  weights_path_.clear();
  if (colour == ColourMode::plain && kind_ != ShapeKind::picture) colour = ColourMode::blend;
}

// --------------------------------------------------------------------------------- pose

Eigen::Vector3d Viewer::rest_centre(int j) const {
  const int np = static_cast<int>(H_.P.size());
  if (j < np) return row3(H_.C, H_.P(j));
  return row3(H_.C, H_.BE(j - np, 1));
}

Eigen::Vector3d Viewer::posed(int j, const Eigen::Vector3d& rest) const {
  if (j < 0 || j >= static_cast<int>(T_.size())) return rest;
  return T_[static_cast<std::size_t>(j)] * rest;
}

void Viewer::compute_pose() {
  const int m = H_.num_weights();
  const int np = static_cast<int>(H_.P.size());
  T_.assign(static_cast<std::size_t>(m), Eigen::Affine3d::Identity());
  if (H_.BE.rows() > 0) {
    try {
      const Pose fk = forward_kinematics(H_, bone_dq_, bone_dt_);
      for (int j = np; j < m; ++j)
        T_[static_cast<std::size_t>(j)] = fk[static_cast<std::size_t>(j)];
    } catch (const std::exception& ex) {
      fail(ex.what());
    }
  }
  for (int j = 0; j < np; ++j)
    T_[static_cast<std::size_t>(j)] = point_T_[static_cast<std::size_t>(j)];
  if (pseudo_edges && H_.PE.rows() > 0) T_ = pseudo_edge_rotations(H_, T_);
  if (T_.empty()) T_.assign(1, Eigen::Affine3d::Identity());
}

void Viewer::update_pose() {
  compute_pose();
  const auto t0 = std::chrono::steady_clock::now();
  if (W_.rows() > 0 && !gpu) {
    try {
      if (skinning == Skinning::dqs)
        dqs(Vrest_f_, influences_, T_, Vposed_f_);
      else
        lbs(Vrest_f_, influences_, T_, Vposed_f_);
    } catch (const Error& ex) {
      fail(std::string(ex.what()) + " (DQS takes rigid transforms; switched to LBS)");
      skinning = Skinning::lbs;
      lbs(Vrest_f_, influences_, T_, Vposed_f_);
    }
    if (dim_ == 3) {
      scene_->set_positions(Vposed_f_.data(), Vposed_f_.rows());
    } else {
      PointsT<float> P3 = PointsT<float>::Zero(Vposed_f_.rows(), 3);
      P3.leftCols(2) = Vposed_f_;
      scene_->set_positions(P3.data(), P3.rows());
    }
  } else if (W_.rows() > 0 && skinning == Skinning::dqs) {
    // The GPU blends the dual quaternions of the transforms' rotations: refuse scaled poses
    // as the CPU path does, in its words.
    for (std::size_t j = 0; j < T_.size(); ++j) {
      const Eigen::Matrix3d A = T_[j].linear();
      if ((A.transpose() * A - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6) {
        fail("handle " + std::to_string(j) +
             ": DQS takes rigid transforms (this pose scales or shears); switched to LBS");
        skinning = Skinning::lbs;
        break;
      }
    }
  }
  scene_->set_pose(T_);
  skin_ms_ =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  pose_dirty_ = false;
}

void Viewer::set_mesh_for_benchmark(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                    const Eigen::MatrixXd& W, const Handles& H) {
  clear();
  kind_ = ShapeKind::domain;
  dim_ = 3;
  set_display(V, F);
  H_ = H;
  handles_changed();
  set_weights(W);
  fit_view();
  pitch_ = 0.6;
}

// ------------------------------------------------------------------------------ handles

Eigen::Vector3d Viewer::snap(const Eigen::Vector3d& world) const {
  // A domain used as it is has no vertex at an arbitrary point: handles go to the nearest
  // vertex (shapes that are meshed embed the handles where they are).
  if (kind_ != ShapeKind::domain || domain_.V.rows() == 0) return world;
  Eigen::Index best = 0;
  (domain_.V.rowwise() - world.head(dim_).transpose()).rowwise().squaredNorm().minCoeff(&best);
  return row3(domain_.V, best);
}

void Viewer::add_point(const Eigen::Vector3d& world) {
  if (kind_ == ShapeKind::none) return fail("open a shape first");
  const bool named = static_cast<int>(H_.names.size()) == H_.num_weights() && H_.num_weights() > 0;
  const bool depths = H_.depth.size() == H_.num_weights() && H_.num_weights() > 0;
  const int np = static_cast<int>(H_.P.size());
  if (H_.C.cols() != dim_) H_.C.resize(0, dim_);
  H_.C.conservativeResize(H_.C.rows() + 1, dim_);
  H_.C.row(H_.C.rows() - 1) = snap(world).head(dim_).transpose();
  H_.P.conservativeResize(np + 1);
  H_.P(np) = static_cast<int>(H_.C.rows() - 1);
  if (named) H_.names.insert(H_.names.begin() + np, "point " + std::to_string(np));
  if (depths) {
    Eigen::VectorXd d(H_.depth.size() + 1);
    d << H_.depth.head(np), 0.0, H_.depth.tail(H_.depth.size() - np);
    H_.depth = d;
  }
  handles_changed();
  select(np);
}

void Viewer::delete_selected() {
  const int j = selected_;
  if (j < 0 || j >= H_.num_weights()) return;
  const int np = static_cast<int>(H_.P.size());
  if (j < np) {
    const int c = H_.P(j);
    Eigen::VectorXi P(np - 1);
    for (int k = 0, o = 0; k < np; ++k)
      if (k != j) P(o++) = H_.P(k);
    H_.P = P;
    // Cage and pseudo-edges through the point go with it.
    auto drop = [c](Eigen::MatrixXi& E) {
      Eigen::MatrixXi out(0, E.cols());
      for (Eigen::Index r = 0; r < E.rows(); ++r)
        if ((E.row(r).array() != c).all()) {
          out.conservativeResize(out.rows() + 1, E.cols());
          out.row(out.rows() - 1) = E.row(r);
        }
      E = out;
    };
    drop(H_.CE);
    drop(H_.PE);
    drop(H_.CF);
  } else {
    const int i = j - np;
    Eigen::MatrixXi BE(H_.BE.rows() - 1, 2);
    for (Eigen::Index k = 0, o = 0; k < H_.BE.rows(); ++k)
      if (k != i) BE.row(o++) = H_.BE.row(k);
    H_.BE = BE;
  }
  if (static_cast<int>(H_.names.size()) > j) H_.names.erase(H_.names.begin() + j);
  if (H_.depth.size() > j) {
    Eigen::VectorXd d(H_.depth.size() - 1);
    d << H_.depth.head(j), H_.depth.tail(H_.depth.size() - j - 1);
    H_.depth = d;
  }
  compact(H_);
  selected_ = -1;
  chain_joint_ = -1;
  cage_vertices_.clear();
  handles_changed();
}

// ------------------------------------------------------------------------------- camera

void Viewer::scene_viewport(int& x, int& y, int& w, int& h) const {
  int ww = 0, wh = 0;
  glfwGetWindowSize(window_, &ww, &wh);
  x = show_panel ? std::min(kPanelWidth, ww - 1) : 0;
  y = 0;
  w = std::max(1, ww - x);
  h = std::max(1, wh);
}

void Viewer::fit_view() {
  Eigen::MatrixXd pts = V_;
  if (kind_ == ShapeKind::picture) {
    pts.resize(2, 3);
    pts << 0, 0, 0, picture_w_, picture_h_, 0;
  } else if (kind_ == ShapeKind::outline) {
    Eigen::Index n = 0;
    for (const auto& L : shape2d_.loops) n += L.rows();
    pts = Eigen::MatrixXd::Zero(n, 3);
    n = 0;
    for (const auto& L : shape2d_.loops) {
      pts.block(n, 0, L.rows(), 2) = L;
      n += L.rows();
    }
  }
  if (pts.rows() == 0) return;
  const Eigen::Vector3d lo = pts.colwise().minCoeff().transpose(),
                        hi = pts.colwise().maxCoeff().transpose();
  target_ = 0.5 * (lo + hi);
  radius_ = std::max(1e-9, 0.5 * (hi - lo).norm());
  int x, y, w, h;
  scene_viewport(x, y, w, h);
  const double ex = std::max(1e-9, hi.x() - lo.x()), ey = std::max(1e-9, hi.y() - lo.y());
  scale_ = 0.85 * std::min(w / ex, h / ey);
  distance_ = radius_ / std::sin(22.5 * M_PI / 180.0) * 1.05;
  yaw_ = 0.0;
  pitch_ = 0.0;
}

Eigen::Matrix4f Viewer::view_projection() const {
  int x, y, w, h;
  scene_viewport(x, y, w, h);
  if (dim_ == 2) {
    Eigen::Matrix4f M = Eigen::Matrix4f::Identity();
    const float sx = static_cast<float>(2.0 * scale_ / w);
    const float sy = static_cast<float>(2.0 * scale_ / h) * (y_down_ ? -1.0f : 1.0f);
    M(0, 0) = sx;
    M(1, 1) = sy;
    M(2, 2) = 1.0f;  // z passes (it is 0); keeps the matrix invertible for picking
    M(0, 3) = -sx * static_cast<float>(target_.x());
    M(1, 3) = -sy * static_cast<float>(target_.y());
    return M;
  }
  const Eigen::Vector3d dir(std::cos(pitch_) * std::sin(yaw_), std::sin(pitch_),
                            std::cos(pitch_) * std::cos(yaw_));
  const Eigen::Vector3d eye = target_ + distance_ * dir;
  const Eigen::Vector3d f = (target_ - eye).normalized();
  const Eigen::Vector3d s = f.cross(Eigen::Vector3d::UnitY()).normalized();
  const Eigen::Vector3d u = s.cross(f);
  Eigen::Matrix4d V = Eigen::Matrix4d::Identity();
  V.block<1, 3>(0, 0) = s.transpose();
  V.block<1, 3>(1, 0) = u.transpose();
  V.block<1, 3>(2, 0) = -f.transpose();
  V(0, 3) = -s.dot(eye);
  V(1, 3) = -u.dot(eye);
  V(2, 3) = f.dot(eye);
  const double znear = std::max(distance_ - 4 * radius_, distance_ * 0.01);
  return perspective(45.0 * M_PI / 180.0, double(w) / h, znear, distance_ + 4 * radius_) *
         V.cast<float>();
}

Eigen::Vector2d Viewer::project(const Eigen::Vector3d& p) const {
  int x, y, w, h;
  scene_viewport(x, y, w, h);
  const Eigen::Vector4f c = view_projection() * Eigen::Vector4f(float(p.x()), float(p.y()),
                                                                float(dim_ == 2 ? 0.0 : p.z()), 1);
  const double nx = c.x() / c.w(), ny = c.y() / c.w();
  return Eigen::Vector2d(x + (nx + 1) * 0.5 * w, y + (1 - ny) * 0.5 * h);
}

void Viewer::ray(double px, double py, Eigen::Vector3d& origin, Eigen::Vector3d& dir) const {
  int x, y, w, h;
  scene_viewport(x, y, w, h);
  const double nx = 2 * (px - x) / w - 1, ny = 1 - 2 * (py - y) / h;
  const Eigen::Matrix4d inv = view_projection().cast<double>().inverse();
  Eigen::Vector4d a = inv * Eigen::Vector4d(nx, ny, -1, 1), b = inv * Eigen::Vector4d(nx, ny, 1, 1);
  if (dim_ == 2) {  // the 2D matrix drops z: rebuild the point directly
    a = inv * Eigen::Vector4d(nx, ny, 0, 1);
    origin = Eigen::Vector3d(a.x() / a.w(), a.y() / a.w(), 1.0);
    dir = Eigen::Vector3d(0, 0, -1);
    return;
  }
  origin = a.head<3>() / a.w();
  dir = (b.head<3>() / b.w() - origin).normalized();
}

Eigen::Vector3d Viewer::on_view_plane(double x, double y, const Eigen::Vector3d& through) const {
  Eigen::Vector3d o, d;
  ray(x, y, o, d);
  if (dim_ == 2) return Eigen::Vector3d(o.x(), o.y(), 0.0);
  // The plane through `through` perpendicular to the view direction.
  const Eigen::Vector3d n =
      (target_ -
       (target_ + distance_ * Eigen::Vector3d(std::cos(pitch_) * std::sin(yaw_), std::sin(pitch_),
                                              std::cos(pitch_) * std::cos(yaw_))))
          .normalized();
  const double t = (through - o).dot(n) / d.dot(n);
  return o + t * d;
}

bool Viewer::pick_world(double x, double y, Eigen::Vector3d& world) const {
  Eigen::Vector3d o, d;
  ray(x, y, o, d);
  if (dim_ == 2) {
    world = Eigen::Vector3d(o.x(), o.y(), 0.0);
    return true;
  }
  // Every crossing of the ray with the rest surface (Moller-Trumbore); the point is midway
  // between the first two: where the ray enters and where it leaves.
  std::vector<double> hits;
  for (Eigen::Index f = 0; f < F_.rows(); ++f) {
    const Eigen::Vector3d a = V_.row(F_(f, 0)), b = V_.row(F_(f, 1)), c = V_.row(F_(f, 2));
    const Eigen::Vector3d e1 = b - a, e2 = c - a, p = d.cross(e2);
    const double det = e1.dot(p);
    if (std::abs(det) < 1e-14) continue;
    const Eigen::Vector3d s = o - a;
    const double u = s.dot(p) / det;
    if (u < 0 || u > 1) continue;
    const Eigen::Vector3d q = s.cross(e1);
    const double v = d.dot(q) / det;
    if (v < 0 || u + v > 1) continue;
    const double t = e2.dot(q) / det;
    if (t > 0) hits.push_back(t);
  }
  if (hits.empty()) return false;
  std::sort(hits.begin(), hits.end());
  const double t = hits.size() >= 2 ? 0.5 * (hits[0] + hits[1]) : hits[0];
  world = o + t * d;
  return true;
}

std::vector<Eigen::Vector2d> Viewer::handle_screen(int j) const {
  const int np = static_cast<int>(H_.P.size());
  if (j < np) return {project(posed(j, row3(H_.C, H_.P(j))))};
  const int i = j - np;
  return {project(posed(j, row3(H_.C, H_.BE(i, 0)))), project(posed(j, row3(H_.C, H_.BE(i, 1))))};
}

int Viewer::pick_handle(double x, double y) const {
  const Eigen::Vector2d m(x, y);
  int best = -1;
  double best_d = 10.0;  // pixels
  for (int j = 0; j < H_.num_weights(); ++j) {
    const auto s = handle_screen(j);
    double d;
    if (s.size() == 1) {
      d = (s[0] - m).norm() - 2.0;  // points win over bones under them
    } else {
      const Eigen::Vector2d e = s[1] - s[0];
      const double t = std::clamp((m - s[0]).dot(e) / std::max(1e-12, e.squaredNorm()), 0.0, 1.0);
      d = (s[0] + t * e - m).norm();
    }
    if (d < best_d) best_d = d, best = j;
  }
  return best;
}

int Viewer::pick_joint(double x, double y) const {
  const int np = static_cast<int>(H_.P.size());
  for (Eigen::Index i = 0; i < H_.BE.rows(); ++i)
    for (int k = 1; k >= 0; --k)
      if ((project(posed(np + static_cast<int>(i), row3(H_.C, H_.BE(i, k)))) -
           Eigen::Vector2d(x, y))
              .norm() < 8.0)
        return H_.BE(i, k);
  return -1;
}

// -------------------------------------------------------------------------------- input

void Viewer::mouse_button(int button, bool press, int mods, double x, double y) {
  const Eigen::Vector2d m(x, y);
  if (!press) {
    if (button == GLFW_MOUSE_BUTTON_LEFT && tool == Tool::add_bone && dragging_ == -2) {
      // The bone from the chain's joint to where the button went up: the end of a drag, or
      // a click that continues the chain.
      Eigen::Vector3d b;
      const int a = chain_joint_;
      const bool far = a >= 0 && a < H_.C.rows() && (m - project(row3(H_.C, a))).norm() > 5.0;
      if (a >= 0 && far && pick_world(x, y, b)) {
        int end = pick_joint(x, y);
        if (end < 0 || end == a) {
          H_.C.conservativeResize(H_.C.rows() + 1, dim_);
          H_.C.row(H_.C.rows() - 1) = snap(b).head(dim_).transpose();
          end = static_cast<int>(H_.C.rows() - 1);
        }
        const bool named =
            static_cast<int>(H_.names.size()) == H_.num_weights() && H_.num_weights() > 0;
        const bool depths = H_.depth.size() == H_.num_weights() && H_.num_weights() > 0;
        append_row(H_.BE, a, end);
        if (named) H_.names.push_back("bone " + std::to_string(H_.BE.rows() - 1));
        if (depths) {
          H_.depth.conservativeResize(H_.depth.size() + 1);
          H_.depth(H_.depth.size() - 1) = 0.0;
        }
        chain_joint_ = end;
        handles_changed();
        select(H_.num_weights() - 1);
      } else if (new_chain_) {  // a click that made no bone leaves no joint behind
        compact(H_);
        chain_joint_ = -1;
      }
      new_chain_ = false;
    }
    dragging_ = -1;
    orbiting_ = panning_ = false;
    return;
  }
  press_mouse_ = m;
  last_mouse_ = m;
  if (button == GLFW_MOUSE_BUTTON_RIGHT || button == GLFW_MOUSE_BUTTON_MIDDLE) {
    panning_ = true;
    return;
  }
  if (button != GLFW_MOUSE_BUTTON_LEFT) return;
  Eigen::Vector3d world;
  switch (tool) {
    case Tool::select: {
      const int j = pick_handle(x, y);
      if (j >= 0) {
        select(j);
        dragging_ = j;
        drag_mode_ = (mods & kModShift)              ? DragMode::rotate
                     : (mods & (kModCtrl | kModAlt)) ? DragMode::scale
                                                     : DragMode::move;
      } else if (dim_ == 3) {
        orbiting_ = true;
      } else {
        panning_ = true;
      }
      break;
    }
    case Tool::add_point:
      if (pick_world(x, y, world))
        add_point(world);
      else
        fail("no surface under the cursor: a 3D point handle goes inside the shape");
      break;
    case Tool::add_bone: {
      // Press on a joint: the chain continues from it; on empty space with no chain: a new
      // chain starts there. The bone is made on release.
      dragging_ = -2;
      new_chain_ = false;
      const int joint = pick_joint(x, y);
      if (joint >= 0) {
        chain_joint_ = joint;
      } else if (chain_joint_ < 0 && pick_world(x, y, world)) {
        if (H_.C.cols() != dim_) H_.C.resize(0, dim_);
        H_.C.conservativeResize(H_.C.rows() + 1, dim_);
        H_.C.row(H_.C.rows() - 1) = snap(world).head(dim_).transpose();
        chain_joint_ = static_cast<int>(H_.C.rows() - 1);
        new_chain_ = true;
      }
      break;
    }
    case Tool::add_cage: {
      const int np = static_cast<int>(H_.P.size());
      if (cage_vertices_.size() >= 3) {
        const int first = cage_vertices_.front();
        for (int j = 0; j < np; ++j)
          if (H_.P(j) == first && (handle_screen(j)[0] - m).norm() < 8.0) {
            append_row(H_.CE, cage_vertices_.back(), first);  // closed
            cage_vertices_.clear();
            handles_changed();
            return;
          }
      }
      if (!pick_world(x, y, world)) return fail("no surface under the cursor");
      add_point(world);
      const int c = H_.P(static_cast<Eigen::Index>(H_.P.size()) - 1);
      if (!cage_vertices_.empty()) {
        append_row(H_.CE, cage_vertices_.back(), c);
        handles_changed();
      }
      cage_vertices_.push_back(c);
      break;
    }
  }
}

void Viewer::mouse_move(double x, double y) {
  const Eigen::Vector2d m(x, y), d = m - last_mouse_;
  if (dragging_ >= 0 && dragging_ < H_.num_weights()) {
    const int j = dragging_;
    const int np = static_cast<int>(H_.P.size());
    playing = false;  // a drag takes over from the motion
    int vx, vy, vw, vh;
    scene_viewport(vx, vy, vw, vh);
    Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
    if (dim_ == 3) {
      Eigen::Vector3d o, dir;
      ray(vx + 0.5 * vw, vy + 0.5 * vh, o, dir);
      axis = -dir;
    }
    if (j < np) {
      // Each move composes a world-space change onto the handle's transform: a
      // translation, or a rotation / scaling about its posed centre c.
      Eigen::Affine3d& A = point_T_[static_cast<std::size_t>(j)];
      const Eigen::Vector3d c = A * rest_centre(j);
      if (drag_mode_ == DragMode::rotate) {
        const double angle = d.x() * 0.01 * (y_down_ ? 1.0 : -1.0);
        A = Eigen::Translation3d(c) * Eigen::AngleAxisd(angle, axis) * Eigen::Translation3d(-c) * A;
      } else if (drag_mode_ == DragMode::scale) {
        // Right or up grows, left or down shrinks (1% a pixel); 2D in the plane only.
        const double f = std::exp(0.01 * (d.x() - d.y()));
        const Eigen::Vector3d s(f, f, dim_ == 2 ? 1.0 : f);
        A = Eigen::Translation3d(c) * Eigen::Scaling(s) * Eigen::Translation3d(-c) * A;
      } else {
        A = Eigen::Translation3d(on_view_plane(x, y, c) -
                                 on_view_plane(last_mouse_.x(), last_mouse_.y(), c)) *
            A;
      }
    } else {
      const int i = j - np;
      const Eigen::VectorXi parents = bone_parents(H_);
      const Eigen::Vector3d p = posed(j, row3(H_.C, H_.BE(i, 0)));
      if (drag_mode_ == DragMode::rotate && parents(i) < 0) {
        bone_dt_[static_cast<std::size_t>(i)] +=
            on_view_plane(x, y, p) - on_view_plane(last_mouse_.x(), last_mouse_.y(), p);
      } else {
        const Eigen::Vector3d a = on_view_plane(last_mouse_.x(), last_mouse_.y(), p) - p,
                              b = on_view_plane(x, y, p) - p;
        if (a.norm() > 1e-12 && b.norm() > 1e-12) {
          const Eigen::Quaterniond Rw = Eigen::Quaterniond::FromTwoVectors(a, b);
          const Eigen::Quaterniond Qp =
              parents(i) < 0 ? Eigen::Quaterniond::Identity()
                             : Eigen::Quaterniond(Eigen::Matrix3d(
                                   T_[static_cast<std::size_t>(np + parents(i))].linear()));
          Eigen::Quaterniond& dq = bone_dq_[static_cast<std::size_t>(i)];
          dq = (Qp.conjugate() * Rw * Qp * dq).normalized();
        }
      }
    }
    pose_dirty_ = true;
    compute_pose();  // later moves in the same frame see this one
  } else if (orbiting_) {
    yaw_ -= d.x() * 0.01;
    pitch_ = std::clamp(pitch_ + d.y() * 0.01, -1.5, 1.5);
  } else if (panning_) {
    if (dim_ == 2) {
      target_.x() -= d.x() / scale_;
      target_.y() += (y_down_ ? -1.0 : 1.0) * d.y() / scale_;
    } else {
      const Eigen::Vector3d a = on_view_plane(last_mouse_.x(), last_mouse_.y(), target_),
                            b = on_view_plane(x, y, target_);
      target_ -= b - a;
    }
  }
  last_mouse_ = m;
}

void Viewer::scroll(double dy) {
  if (dim_ == 2)
    scale_ *= std::pow(1.1, dy);
  else
    distance_ *= std::pow(0.9, dy);
}

void Viewer::key(int k, bool press) {
  if (!press) return;
  switch (k) {
    case GLFW_KEY_DELETE:
    case GLFW_KEY_BACKSPACE:
      delete_selected();
      break;
    case GLFW_KEY_ESCAPE:
    case GLFW_KEY_ENTER:
      cage_vertices_.clear();
      chain_joint_ = -1;
      if (k == GLFW_KEY_ESCAPE) tool = Tool::select;
      break;
    case GLFW_KEY_W:
      wireframe = !wireframe;
      break;
    case GLFW_KEY_R:
      reset_pose();
      break;
    case GLFW_KEY_C:
      start_compute();
      break;
    case GLFW_KEY_F:
      fit_view();
      break;
    case GLFW_KEY_TAB:
      if (H_.num_weights() > 0) select((selected_ + 1) % H_.num_weights());
      break;
    case GLFW_KEY_1:
      colour = ColourMode::plain;
      break;
    case GLFW_KEY_2:
      colour = ColourMode::weight;
      break;
    case GLFW_KEY_3:
      colour = ColourMode::blend;
      break;
    case GLFW_KEY_SPACE:
      if (motion_) toggle_play();
      break;
    case GLFW_KEY_LEFT:
    case GLFW_KEY_RIGHT:
      if (motion_) {
        const int n = motion_->num_frames();
        set_motion_frame((frame_ + (k == GLFW_KEY_RIGHT ? 1 : n - 1)) % n);
      }
      break;
    default:
      break;
  }
}

// -------------------------------------------------------------------------------- frame

void Viewer::draw_handles() {
  ImDrawList* dl = ImGui::GetBackgroundDrawList();
  const int np = static_cast<int>(H_.P.size());
  const ImU32 sel = IM_COL32(255, 220, 0, 255), dark = IM_COL32(20, 20, 20, 255);
  auto pt = [](const Eigen::Vector2d& p) { return ImVec2(float(p.x()), float(p.y())); };
  auto centre_of = [&](int c) {  // posed position of C row c, through the handle owning it
    for (int j = 0; j < np; ++j)
      if (H_.P(j) == c) return project(posed(j, row3(H_.C, c)));
    for (Eigen::Index i = 0; i < H_.BE.rows(); ++i)
      if (H_.BE(i, 0) == c || H_.BE(i, 1) == c) return project(posed(np + int(i), row3(H_.C, c)));
    return project(row3(H_.C, c));
  };
  for (Eigen::Index e = 0; e < H_.PE.rows(); ++e)
    dl->AddLine(pt(centre_of(H_.PE(e, 0))), pt(centre_of(H_.PE(e, 1))),
                IM_COL32(150, 150, 150, 200), 1.5f);
  for (Eigen::Index e = 0; e < H_.CE.rows(); ++e)
    dl->AddLine(pt(centre_of(H_.CE(e, 0))), pt(centre_of(H_.CE(e, 1))), IM_COL32(60, 200, 90, 255),
                3.0f);
  for (Eigen::Index i = 0; i < H_.BE.rows(); ++i) {
    const auto s = handle_screen(np + static_cast<int>(i));
    const bool is_sel = selected_ == np + i;
    dl->AddLine(pt(s[0]), pt(s[1]), dark, 7.0f);
    dl->AddLine(pt(s[0]), pt(s[1]), is_sel ? sel : IM_COL32(60, 140, 255, 255), 4.0f);
    dl->AddCircleFilled(pt(s[0]), 4.5f, IM_COL32(230, 230, 240, 255));
    dl->AddCircleFilled(pt(s[1]), 3.5f, IM_COL32(230, 230, 240, 255));
  }
  for (int j = 0; j < np; ++j) {
    const auto s = handle_screen(j);
    dl->AddCircleFilled(pt(s[0]), 7.0f, dark);
    dl->AddCircleFilled(pt(s[0]), 5.5f, selected_ == j ? sel : IM_COL32(235, 60, 50, 255));
  }
  if (kind_ == ShapeKind::outline && V_.rows() == 0)
    for (const auto& L : shape2d_.loops)
      for (Eigen::Index k = 0; k < L.rows(); ++k) {
        const Eigen::Vector3d a(L(k, 0), L(k, 1), 0),
            b(L((k + 1) % L.rows(), 0), L((k + 1) % L.rows(), 1), 0);
        dl->AddLine(pt(project(a)), pt(project(b)), IM_COL32(220, 200, 160, 255), 2.0f);
      }
}

void Viewer::draw_ui() {
  if (!show_panel) return;
  int ww = 0, wh = 0;
  glfwGetWindowSize(window_, &ww, &wh);
  ImGui::SetNextWindowPos(ImVec2(0, 0));
  ImGui::SetNextWindowSize(ImVec2(float(kPanelWidth), float(wh)));
  ImGui::Begin("bbw view", nullptr,
               ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize | ImGuiWindowFlags_NoCollapse);
  auto name = [](const std::string& p) {
    return p.empty() ? std::string("-") : std::filesystem::path(p).filename().string();
  };
  if (ImGui::CollapsingHeader("File", ImGuiTreeNodeFlags_DefaultOpen)) {
    ImGui::Text("shape   %s", name(shape_path_).c_str());
    ImGui::Text("handles %s (%d)", name(handles_path_).c_str(), H_.num_weights());
    ImGui::Text(
        "weights %s",
        W_.rows() ? (weights_path_.empty() ? "computed" : name(weights_path_).c_str()) : "-");
    ImGui::SetNextItemWidth(-60);
    ImGui::InputText("##path", path_buffer_, sizeof path_buffer_);
    ImGui::SameLine();
    if (ImGui::Button("Open")) open_any(path_buffer_);
    if (ImGui::Button("Save handles")) save_handles(path_buffer_);
    ImGui::SameLine();
    if (ImGui::Button("Save weights (.dmat)")) save_weights(path_buffer_);
    if (ImGui::Button("Save scene (.json)")) save_scene(path_buffer_);
    ImGui::SameLine();
    if (ImGui::Button("Export OBJ")) export_obj(path_buffer_);
    ImGui::SameLine();
    if (ImGui::Button("Export glTF")) export_gltf(path_buffer_);
    ImGui::TextDisabled("or drop files (shapes, handles, scenes) on the window");
  }
  if (ImGui::CollapsingHeader("Handles", ImGuiTreeNodeFlags_DefaultOpen)) {
    int t = static_cast<int>(tool);
    ImGui::RadioButton("select/move", &t, 0);
    ImGui::SameLine();
    ImGui::RadioButton("point", &t, 1);
    ImGui::SameLine();
    ImGui::RadioButton("bone", &t, 2);
    ImGui::SameLine();
    ImGui::RadioButton("cage", &t, 3);
    if (t != static_cast<int>(tool)) {
      tool = static_cast<Tool>(t);
      chain_joint_ = -1;
      cage_vertices_.clear();
      if (tool != Tool::select) reset_pose();
    }
    ImGui::BeginChild("handles", ImVec2(0, 110), true);
    for (int j = 0; j < H_.num_weights(); ++j) {
      const std::string label = H_.describe(j);
      if (ImGui::Selectable(label.c_str(), selected_ == j)) select(j);
    }
    ImGui::EndChild();
    if (selected_ >= 0 && selected_ < H_.num_weights()) {
      // Rename (Enter applies) and, in 2D, the depth value of the selected handle.
      if (name_of_ != selected_) {
        const std::string n = static_cast<int>(H_.names.size()) > selected_
                                  ? H_.names[static_cast<std::size_t>(selected_)]
                                  : "";
        std::snprintf(name_buffer_, sizeof name_buffer_, "%s", n.c_str());
        name_of_ = selected_;
      }
      ImGui::SetNextItemWidth(-60);
      if (ImGui::InputText("name", name_buffer_, sizeof name_buffer_,
                           ImGuiInputTextFlags_EnterReturnsTrue))
        rename(selected_, name_buffer_);
      if (dim_ == 2) {
        double d = H_.depth.size() > selected_ ? H_.depth(selected_) : 0.0;
        ImGui::SetNextItemWidth(-60);
        if (ImGui::InputDouble("depth", &d, 0.1, 1.0, "%.3g")) set_depth(selected_, d);
      }
    }
    if (ImGui::Button("Delete selected")) delete_selected();
    ImGui::SameLine();
    if (ImGui::Checkbox("auto rotations", &pseudo_edges)) pose_dirty_ = true;
    if (pseudo_edges && H_.PE.rows() == 0 && H_.P.size() > 1 &&
        ImGui::Button("Connect point handles (pseudo-edges)")) {
      for (Eigen::Index a = 0; a < H_.P.size(); ++a)
        for (Eigen::Index b = a + 1; b < H_.P.size(); ++b) append_row(H_.PE, H_.P(a), H_.P(b));
      pose_dirty_ = true;
    }
  }
  if (ImGui::CollapsingHeader("Weights", ImGuiTreeNodeFlags_DefaultOpen)) {
    if (computing()) {
      std::string stage;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        stage = stage_;
      }
      ImGui::ProgressBar(static_cast<float>(progress_.load()), ImVec2(-70, 0), stage.c_str());
      ImGui::SameLine();
      if (ImGui::Button("Cancel")) cancel_compute();
    } else if (ImGui::Button("Compute weights")) {
      start_compute();
    }
    for (const std::string& m : messages_) ImGui::TextWrapped("%s", m.c_str());
    if (W_.rows() > 0)
      ImGui::TextWrapped("%d influences per vertex, max weight change %.3g", kGpuInfluences,
                         top_k_deviation_);
  }
  if (ImGui::CollapsingHeader("View", ImGuiTreeNodeFlags_DefaultOpen)) {
    int c = static_cast<int>(colour);
    ImGui::RadioButton("shape", &c, 0);
    ImGui::SameLine();
    ImGui::RadioButton("weight", &c, 1);
    ImGui::SameLine();
    ImGui::RadioButton("blend", &c, 2);
    colour = static_cast<ColourMode>(c);
    ImGui::Checkbox("wireframe", &wireframe);
    ImGui::SameLine();
    if (ImGui::Button("Fit view")) fit_view();
  }
  if (ImGui::CollapsingHeader("Deform", ImGuiTreeNodeFlags_DefaultOpen)) {
    int s = static_cast<int>(skinning);
    ImGui::RadioButton("LBS", &s, 0);
    ImGui::SameLine();
    ImGui::RadioButton("DQS", &s, 1);
    if (s != static_cast<int>(skinning)) skinning = static_cast<Skinning>(s), pose_dirty_ = true;
    ImGui::SameLine();
    if (ImGui::Checkbox("GPU skinning", &gpu)) pose_dirty_ = true;
    if (ImGui::Button("Reset pose")) reset_pose();
    if (motion_) {
      ImGui::Text("motion %s", name(motion_path_).c_str());
      if (ImGui::Button(playing ? "Pause" : "Play")) toggle_play();
      ImGui::SameLine();
      int f = frame_;
      ImGui::SetNextItemWidth(-1);
      if (ImGui::SliderInt("##frame", &f, 0, motion_->num_frames() - 1)) set_motion_frame(f);
    }
    ImGui::TextWrapped("frame %.2f ms, skinning (%s) %.2f ms", frame_ms_,
                       gpu ? "GPU: pose upload" : "CPU + upload", skin_ms_);
    ImGui::Text("%ld vertices", static_cast<long>(V_.rows()));
  }
  if (!error_.empty()) {
    ImGui::PushStyleColor(ImGuiCol_Text, IM_COL32(255, 110, 100, 255));
    ImGui::TextWrapped("%s", error_.c_str());
    ImGui::PopStyleColor();
    if (ImGui::SmallButton("dismiss")) error_.clear();
  }
  if (ImGui::CollapsingHeader("Help")) {
    ImGui::TextWrapped(
        "Drag a point handle: move. Shift-drag: rotate it; Ctrl- or Alt-drag: scale it. Drag a "
        "bone: rotate it about its "
        "parent joint; Shift-drag a root bone: move the skeleton. Drag empty space: orbit (3D) "
        "or pan (2D); right-drag: pan; wheel: zoom. Tools: point (click), bone (drag from a "
        "joint or empty space; clicks continue the chain), cage (clicks; click the first "
        "vertex to close, Enter to leave open). Keys: Del delete, Tab next handle, C compute, "
        "R reset pose, W wireframe, F fit, 1/2/3 shape/weight/blend colours, Space play/pause "
        "a motion, Left/Right its previous/next frame.");
  }
  ImGui::End();
}

void Viewer::frame() {
  static double last = glfwGetTime();
  const double now = glfwGetTime();
  frame_ms_ = 0.9 * frame_ms_ + 0.1 * (now - last) * 1000.0;
  if (playing && motion_) {
    // The motion's own clock (a slow frame skips frames rather than slowing it), looping.
    const std::vector<double>& t = motion_->times;
    play_time_ += now - last;
    if (play_time_ > t.back()) play_time_ = t.front();
    const int f =
        static_cast<int>(std::upper_bound(t.begin(), t.end(), play_time_) - t.begin()) - 1;
    if (f != frame_) set_motion_frame(std::max(0, f));
  }
  last = now;
  poll_compute();
  if (pose_dirty_) update_pose();
  int fw = 0, fh = 0, ww = 0, wh = 0;
  glfwGetFramebufferSize(window_, &fw, &fh);
  glfwGetWindowSize(window_, &ww, &wh);
  width_ = fw;
  height_ = fh;
  glViewport(0, 0, fw, fh);
  glClearColor(0.17f, 0.18f, 0.21f, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  int x, y, w, h;
  scene_viewport(x, y, w, h);
  const double rx = ww > 0 ? double(fw) / ww : 1.0, ry = wh > 0 ? double(fh) / wh : 1.0;
  glViewport(int(x * rx), 0, int(w * rx), int(h * ry));
  if (dim_ == 3)
    glEnable(GL_DEPTH_TEST);
  else
    glDisable(GL_DEPTH_TEST);
  const Eigen::Matrix4f mvp = view_projection();
  if (kind_ == ShapeKind::picture && V_.rows() == 0) {
    scene_->draw_picture_quad(mvp, 0.0f, 0.0f, float(picture_w_), float(picture_h_));
  } else {
    GlScene::DrawParams p;
    p.mvp = mvp;
    p.colour = W_.rows() > 0 ? colour : ColourMode::plain;
    if (p.colour == ColourMode::weight && selected_ < 0) p.colour = ColourMode::plain;
    p.skinning = skinning;
    p.gpu = gpu;
    p.posed = W_.rows() > 0;
    p.shaded = dim_ == 3;
    p.wireframe = wireframe;
    p.textured = kind_ == ShapeKind::picture;
    scene_->draw(p);
  }
  glDisable(GL_DEPTH_TEST);
  glViewport(0, 0, fw, fh);
  ImGui_ImplOpenGL3_NewFrame();
  ImGui_ImplGlfw_NewFrame();
  ImGui::NewFrame();
  draw_handles();
  draw_ui();
  ImGui::Render();
  ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
}

bool Viewer::screenshot(const std::string& path) {
  return guarded([&] {
    frame();
    Image img;
    img.width = width_;
    img.height = height_;
    img.rgb = read_pixels(0, 0, width_, height_);
    write_png(path, img);
    // Where things are, for tests: the scene's viewport and each handle's pixels.
    int x, y, w, h;
    scene_viewport(x, y, w, h);
    nlohmann::json j;
    j["viewport"] = {x, y, w, h};
    j["image"] = {width_, height_};
    nlohmann::json hs = nlohmann::json::array();
    for (int k = 0; k < H_.num_weights(); ++k) {
      nlohmann::json pts = nlohmann::json::array();
      for (const auto& p : handle_screen(k)) pts.push_back({p.x(), p.y()});
      hs.push_back({{"kind", k < H_.P.size() ? "point" : "bone"}, {"screen", pts}});
    }
    j["handles"] = hs;
    j["weights"] = W_.rows() > 0;
    j["error"] = error_;
    write_file_atomic(path + ".json", j.dump(1) + "\n");
  });
}

}  // namespace bbw::view
