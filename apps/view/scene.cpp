// Scenes and exports (docs/viewer.md, "Scenes"): the viewer's document as one JSON file,
// and the posed mesh / the rig written through the library's writers.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "bbw/error.hpp"
#include "bbw/gltf.hpp"
#include "bbw/io.hpp"
#include "viewer.hpp"

namespace bbw::view {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kFormat = "bbw-view-scene";

template <class Matrix>
json rows(const Matrix& M) {
  json out = json::array();
  for (Eigen::Index i = 0; i < M.rows(); ++i) {
    json r = json::array();
    for (Eigen::Index k = 0; k < M.cols(); ++k) r.push_back(M(i, k));
    out.push_back(std::move(r));
  }
  return out;
}

// An array of rows, each of `cols` numbers (cols < 0: as many as the first row).
template <class Scalar>
Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> matrix(const json& j, const std::string& what,
                                                             int cols = -1) {
  if (!j.is_array()) throw std::runtime_error(what + ": expected an array of rows");
  if (cols < 0) cols = j.empty() ? 0 : static_cast<int>(j[0].size());
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> M(static_cast<Eigen::Index>(j.size()),
                                                          cols);
  for (std::size_t i = 0; i < j.size(); ++i) {
    if (!j[i].is_array() || static_cast<int>(j[i].size()) != cols)
      throw std::runtime_error(what + "[" + std::to_string(i) + "]: expected " +
                               std::to_string(cols) + " numbers");
    for (int k = 0; k < cols; ++k) M(static_cast<Eigen::Index>(i), k) = j[i][k].get<Scalar>();
  }
  return M;
}

json handles_json(const Handles& H) {
  json h;
  h["C"] = rows(H.C);
  h["P"] = std::vector<int>(H.P.data(), H.P.data() + H.P.size());
  h["BE"] = rows(H.BE);
  h["CE"] = rows(H.CE);
  h["CF"] = rows(H.CF);
  h["PE"] = rows(H.PE);
  h["names"] = H.names;
  h["depth"] = std::vector<double>(H.depth.data(), H.depth.data() + H.depth.size());
  return h;
}

Handles handles_of(const json& h, int dim) {
  Handles H;
  H.C = matrix<double>(h.at("C"), "handles.C", dim);
  const auto P = h.at("P").get<std::vector<int>>();
  H.P = Eigen::Map<const Eigen::VectorXi>(P.data(), static_cast<Eigen::Index>(P.size()));
  H.BE = matrix<int>(h.at("BE"), "handles.BE", 2);
  H.CE = matrix<int>(h.at("CE"), "handles.CE", 2);
  H.CF = matrix<int>(h.at("CF"), "handles.CF", 3);
  H.PE = matrix<int>(h.at("PE"), "handles.PE", 2);
  H.names = h.at("names").get<std::vector<std::string>>();
  const auto d = h.at("depth").get<std::vector<double>>();
  H.depth = Eigen::Map<const Eigen::VectorXd>(d.data(), static_cast<Eigen::Index>(d.size()));
  return H;
}

// A path stored relative to the scene's folder (absolute when it has none in common).
std::string relative_to(const std::string& path, const fs::path& folder) {
  if (path.rfind("example:", 0) == 0) return path;
  const fs::path rel =
      fs::absolute(path).lexically_relative(fs::absolute(folder.empty() ? fs::path(".") : folder));
  return rel.empty() ? fs::absolute(path).string() : rel.string();
}
std::string resolved(const std::string& path, const fs::path& folder) {
  if (path.rfind("example:", 0) == 0 || fs::path(path).is_absolute()) return path;
  return (folder / path).lexically_normal().string();
}

const char* colour_name(ColourMode c) {
  return c == ColourMode::weight ? "weight" : c == ColourMode::blend ? "blend" : "shape";
}

}  // namespace

bool is_scene_file(const std::string& path) {
  std::ifstream in(path);
  std::string head(4096, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));
  return head.find(std::string("\"") + kFormat + "\"") != std::string::npos;
}

bool Viewer::save_scene(const std::string& path, bool embed_shape) {
  return guarded([&] {
    if (kind_ == ShapeKind::none) throw Error(path + ": nothing to save: open a shape first");
    const fs::path folder = fs::path(path).parent_path();
    json j;
    j["format"] = kFormat;
    j["version"] = 1;
    if (embed_shape || shape_path_.empty()) {
      if (kind_ == ShapeKind::domain)
        j["shape"] = {{"V", rows(domain_.V)}, {"T", rows(domain_.T)}, {"plane_z", plane_z_}};
      else if (kind_ == ShapeKind::surface)
        j["shape"] = {{"V", rows(surface_.V)}, {"F", rows(surface_.F)}};
      else
        throw Error(path +
                    ": a picture or an SVG outline is kept as its file's path, not embedded");
    } else {
      j["shape"] = relative_to(shape_path_, folder);
    }
    j["dim"] = dim_;
    j["handles"] = handles_json(H_);
    // A picture's or outline's weights live on its meshed domain: the mesh goes with them.
    if ((kind_ == ShapeKind::picture || kind_ == ShapeKind::outline) && V_.rows() > 0)
      j["mesh"] = {{"V", rows(V_)}, {"F", rows(F_)}};
    if (W_.rows() > 0) j["weights"] = rows(W_);
    json pose;
    pose["points"] = json::array();
    for (const Eigen::Affine3d& A : point_T_) pose["points"].push_back(rows(A.matrix().topRows(3)));
    pose["bones"] = json::array();
    for (std::size_t i = 0; i < bone_dq_.size(); ++i) {
      const Eigen::Quaterniond& q = bone_dq_[i];
      const Eigen::Vector3d& t = bone_dt_[i];
      pose["bones"].push_back(
          {{"rotation", {q.x(), q.y(), q.z(), q.w()}}, {"translation", {t.x(), t.y(), t.z()}}});
    }
    if (motion_) {
      pose["motion"] = relative_to(motion_path_, folder);
      pose["frame"] = frame_;
    }
    j["pose"] = pose;
    j["view"] = {{"colour", colour_name(colour)},
                 {"skinning", skinning == Skinning::dqs ? "dqs" : "lbs"},
                 {"gpu", gpu},
                 {"wireframe", wireframe},
                 {"auto_rotations", pseudo_edges},
                 {"selected", selected_},
                 {"target", {target_.x(), target_.y(), target_.z()}},
                 {"scale", scale_},
                 {"distance", distance_},
                 {"radius", radius_},
                 {"yaw", yaw_},
                 {"pitch", pitch_}};
    // One top-level key a line, each value compact (the weights are most of the file).
    std::string text = "{\n";
    for (auto it = j.begin(); it != j.end(); ++it)
      text += (it == j.begin() ? " " : ",\n ") + json(it.key()).dump() + ": " + it.value().dump();
    write_file_atomic(path, text + "\n}\n");
    messages_.push_back("wrote " + path);
  });
}

bool Viewer::load_scene(const std::string& path) {
  // Errors in the scene's own keys name the scene (the library's errors name their files).
  auto in_scene = [&](auto&& f) {
    return guarded([&] {
      try {
        f();
      } catch (const Error&) {
        throw;
      } catch (const std::exception& e) {
        throw ParseError(path, 0, e.what());
      }
    });
  };
  json j;
  if (!in_scene([&] {
        std::ifstream in(path);
        if (!in) throw std::runtime_error("cannot open the scene");
        std::stringstream ss;
        ss << in.rdbuf();
        j = json::parse(ss.str());
        if (!j.is_object() || j.value("format", "") != kFormat)
          throw std::runtime_error(std::string("not a scene (no \"format\": \"") + kFormat + "\")");
      }))
    return false;
  const fs::path folder = fs::path(path).parent_path();
  // The shape first (open() clears the document), then what lives on it.
  const json shape = j.value("shape", json());
  if (shape.is_string()) {
    const std::string file = resolved(shape.get<std::string>(), folder);
    if (is_scene_file(file)) return fail(path + ": shape: " + file + " is a scene"), false;
    if (!open(file)) return false;
  } else {
    clear();
    if (!in_scene([&] {
          if (!shape.is_object()) throw std::runtime_error("shape: expected a path or {V, T|F}");
          const Eigen::MatrixXd V = matrix<double>(shape.at("V"), "shape.V");
          if (shape.contains("T")) {
            const Domain d{V, matrix<int>(shape.at("T"), "shape.T", V.cols() == 2 ? 3 : 4)};
            validate_domain(d, path);
            show_domain(d);
            plane_z_ = shape.value("plane_z", 0.0);
          } else {
            show_triangles(TriMesh{V, matrix<int>(shape.at("F"), "shape.F", 3)}, path);
          }
          handles_changed();
          fit_view();
        })) {
      const std::string e = error_;
      clear();
      error_ = e;
      return false;
    }
  }
  const json pose = j.value("pose", json::object());
  return in_scene([&] {
           if (j.value("dim", dim_) != dim_)
             throw std::runtime_error("dim: the scene is " + std::to_string(j.value("dim", 0)) +
                                      "D, its shape " + std::to_string(dim_) + "D");
           Handles H = handles_of(j.at("handles"), dim_);
           validate_handles(H, path);
           H_ = H;
           handles_changed();
           handles_path_ = path;  // the panel names the scene as their source
           if (j.contains("mesh")) {
             if (kind_ != ShapeKind::picture && kind_ != ShapeKind::outline)
               throw std::runtime_error("mesh: only a picture or an outline has a meshed domain");
             set_display(matrix<double>(j["mesh"].at("V"), "mesh.V", 3),
                         matrix<int>(j["mesh"].at("F"), "mesh.F", 3));
           }
           if (j.contains("weights")) {
             const Eigen::MatrixXd W = matrix<double>(j["weights"], "weights", H_.num_weights());
             if (W.rows() != V_.rows())
               throw std::runtime_error("weights: " + std::to_string(W.rows()) + " rows for " +
                                        std::to_string(V_.rows()) + " vertices");
             set_weights(W);
             weights_path_ = path;
           }
         }) &&
         (!pose.contains("motion") ||
          (load_motion(resolved(pose["motion"].get<std::string>(), folder)) &&
           set_motion_frame(pose.value("frame", 0)))) &&
         in_scene([&] {
           if (pose.contains("points")) {
             const json& points = pose.at("points");
             const json& bones = pose.at("bones");
             if (points.size() != point_T_.size() || bones.size() != bone_dq_.size())
               throw std::runtime_error("pose: " + std::to_string(points.size()) + " points and " +
                                        std::to_string(bones.size()) + " bones for " +
                                        std::to_string(point_T_.size()) + " and " +
                                        std::to_string(bone_dq_.size()));
             for (std::size_t k = 0; k < points.size(); ++k) {
               Eigen::Affine3d A = Eigen::Affine3d::Identity();
               A.matrix().topRows(3) =
                   matrix<double>(points[k], "pose.points[" + std::to_string(k) + "]", 4);
               point_T_[k] = A;
             }
             for (std::size_t i = 0; i < bones.size(); ++i) {
               const auto q = bones[i].at("rotation").get<std::vector<double>>();
               const auto t = bones[i].at("translation").get<std::vector<double>>();
               if (q.size() != 4 || t.size() != 3)
                 throw std::runtime_error("pose.bones[" + std::to_string(i) +
                                          "]: rotation [x, y, z, w], translation [x, y, z]");
               bone_dq_[i] = Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized();
               bone_dt_[i] = Eigen::Vector3d(t[0], t[1], t[2]);
             }
             pose_dirty_ = true;
           }
           if (j.contains("view")) {
             const json& v = j["view"];
             const std::string c = v.value("colour", "shape");
             colour = c == "weight"  ? ColourMode::weight
                      : c == "blend" ? ColourMode::blend
                                     : ColourMode::plain;
             skinning = v.value("skinning", "lbs") == "dqs" ? Skinning::dqs : Skinning::lbs;
             gpu = v.value("gpu", true);
             wireframe = v.value("wireframe", false);
             pseudo_edges = v.value("auto_rotations", false);
             select(v.value("selected", -1));
             if (v.contains("target")) {
               const auto t = v["target"].get<std::vector<double>>();
               if (t.size() == 3) target_ = Eigen::Vector3d(t[0], t[1], t[2]);
             }
             scale_ = v.value("scale", scale_);
             distance_ = v.value("distance", distance_);
             radius_ = v.value("radius", radius_);
             yaw_ = v.value("yaw", yaw_);
             pitch_ = v.value("pitch", pitch_);
           }
         });
}

bool Viewer::export_obj(const std::string& path) {
  return guarded([&] {
    if (V_.rows() == 0) throw Error(path + ": nothing to export: compute the weights first");
    Eigen::VectorXi used;
    Eigen::MatrixXi F;
    drawn_surface(used, F);
    Eigen::MatrixXd U(used.size(), 3);
    if (W_.rows() > 0) {
      // The pose as drawn: the CPU path on the same top-k influences.
      compute_pose();
      PointsT<float> P;
      if (skinning == Skinning::dqs)
        dqs(Vrest_f_, influences_, T_, P);
      else
        lbs(Vrest_f_, influences_, T_, P);
      for (Eigen::Index k = 0; k < used.size(); ++k)
        for (int c = 0; c < 3; ++c) U(k, c) = c < dim_ ? double(P(used(k), c)) : plane_z_;
    } else {
      for (Eigen::Index k = 0; k < used.size(); ++k) U.row(k) = V_.row(used(k));
      messages_.push_back("no weights: the rest shape is exported");
    }
    write_obj(path, U, F);
    messages_.push_back("wrote " + path + " (" + std::to_string(U.rows()) + " vertices, posed)");
  });
}

bool Viewer::export_gltf(const std::string& path) {
  return guarded([&] {
    if (W_.rows() == 0) throw Error(path + ": no weights yet: compute or load them");
    Eigen::VectorXi used;
    Eigen::MatrixXi F;
    drawn_surface(used, F);
    Eigen::MatrixXd V(used.size(), 3), W(used.size(), W_.cols());
    for (Eigen::Index k = 0; k < used.size(); ++k) {
      V.row(k) = V_.row(used(k));
      W.row(k) = W_.row(used(k));
    }
    Handles H = H_;
    if (dim_ == 2) {
      V.col(2).setConstant(plane_z_);
      H.C.conservativeResize(H.C.rows(), 3);
      H.C.col(2).setConstant(plane_z_);
    }
    GltfExportOptions opt;
    std::string animated;
    if (H.BE.rows() > 0) {
      // The motion (every frame), or the bones' current pose as a one-key animation.
      GltfAnimation a;
      if (motion_) {
        a.name = fs::path(motion_path_).stem().string();
        a.times = motion_->times;
        a.rotations = motion_->dq;
      } else if (std::any_of(bone_dq_.begin(), bone_dq_.end(), [](const Eigen::Quaterniond& q) {
                   return std::abs(std::abs(q.w()) - 1.0) > 1e-12;
                 })) {
        a.name = "pose";
        a.times = {0.0};
        a.rotations = {bone_dq_};
      }
      if (!a.times.empty()) {
        opt.animations.push_back(a);
        animated = ", animation '" + a.name + "' (" + std::to_string(a.times.size()) +
                   " keys of bone rotations; joint moves and point handles are not animated)";
      }
    }
    const GltfExportReport r = write_gltf_skin(path, V, F, W, H, opt);
    char buf[160];
    std::snprintf(buf, sizeof buf,
                  ": %d vertices, %d joints, %d influences (max weight change %.3g)", r.vertices,
                  r.joints, opt.influences, r.max_deviation);
    messages_.push_back("wrote " + path + buf + animated);
  });
}

}  // namespace bbw::view
