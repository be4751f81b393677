// Handles from our JSON schema (docs/handles-json.md): point handles, skeletons, closed
// and open cages and pseudo-edges, mixed freely. Errors name the JSON path of the item.
#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bbw/error.hpp"
#include "bbw/io.hpp"
#include "io/io_util.hpp"
#include "io/json_util.hpp"
#include "io/readers_text.hpp"

namespace bbw {

namespace {

using nlohmann::json;

struct Point {
  double x[3] = {0, 0, 0};
  std::string name;
  double depth = 0.0;
  std::string at;  // JSON path, for messages
};

struct Bone {
  int parent = 0;  // joint indices into the joint list (all skeletons)
  int child = 0;
  std::string name;
  double depth = 0.0;
};

class JsonHandlesReader {
 public:
  explicit JsonHandlesReader(const std::string& file) : file_(file) {}

  Handles read(const json& root) {
    if (!root.is_object()) fail("(root)", "expected an object");
    check_keys(root, "(root)",
               {"dim", "points", "skeletons", "cages", "pseudo_edges", "comment", "$schema"});
    if (root.contains("dim")) {
      const json& d = root["dim"];
      if (!d.is_number_integer() || (d.get<long long>() != 2 && d.get<long long>() != 3)) {
        fail("dim", "expected 2 or 3");
      }
      dim_ = d.get<int>();
      dim_source_ = "dim";
    }
    if (root.contains("points")) {
      const json& pts = array_at(root, "points", "points");
      for (std::size_t i = 0; i < pts.size(); ++i) read_point(pts[i], index_path("points", i));
    }
    if (root.contains("cages")) {
      const json& cages = array_at(root, "cages", "cages");
      for (std::size_t i = 0; i < cages.size(); ++i) read_cage(cages[i], index_path("cages", i));
    }
    if (root.contains("skeletons")) {
      const json& sk = array_at(root, "skeletons", "skeletons");
      for (std::size_t i = 0; i < sk.size(); ++i) read_skeleton(sk[i], index_path("skeletons", i));
    }
    if (root.contains("pseudo_edges")) {
      const json& pe = array_at(root, "pseudo_edges", "pseudo_edges");
      for (std::size_t i = 0; i < pe.size(); ++i) {
        read_pseudo_edge(pe[i], index_path("pseudo_edges", i));
      }
    }
    if (points_.empty() && bones_.empty()) fail("(root)", "no handles");
    if (dim_ == 3 && !first_depth_.empty()) {
      fail(first_depth_, "depth is only for 2D handles (this file is 3D)");
    }
    return build();
  }

 private:
  [[noreturn]] void fail(const std::string& at, const std::string& reason) const {
    throw ParseError(file_, 0, at + ": " + reason);
  }

  static std::string index_path(const std::string& at, std::size_t i) {
    return at + "[" + std::to_string(i) + "]";
  }

  void check_keys(const json& obj, const std::string& at,
                  std::initializer_list<const char*> allowed) const {
    for (auto it = obj.begin(); it != obj.end(); ++it) {
      const bool ok =
          it.key() == "comment" ||
          std::any_of(allowed.begin(), allowed.end(), [&](const char* k) { return it.key() == k; });
      if (!ok) {
        std::string list;
        for (const char* k : allowed) {
          if (std::string(k) == "comment" || std::string(k) == "$schema") continue;
          list += (list.empty() ? "" : ", ") + std::string(k);
        }
        fail(at, "unknown key '" + it.key() + "' (expected " + list + ")");
      }
    }
  }

  const json& array_at(const json& obj, const char* key, const std::string& at) const {
    const json& a = obj[key];
    if (!a.is_array()) fail(at, "expected an array");
    return a;
  }

  std::string optional_name(const json& obj, const std::string& at) const {
    if (!obj.contains("name")) return {};
    const json& n = obj["name"];
    if (!n.is_string()) fail(at + ".name", "expected a string");
    return n.get<std::string>();
  }

  std::optional<double> optional_depth(const json& obj, const std::string& at) {
    if (!obj.contains("depth")) return std::nullopt;
    const json& d = obj["depth"];
    if (!d.is_number() || !std::isfinite(d.get<double>())) {
      fail(at + ".depth", "expected a finite number");
    }
    if (first_depth_.empty()) first_depth_ = at + ".depth";
    any_depth_ = true;
    return d.get<double>();
  }

  // A coordinate array; the first one fixes the dimension when "dim" is absent.
  void read_position(const json& j, const std::string& at, double out[3]) {
    if (!j.is_array()) fail(at, "expected an array of coordinates");
    const int n = static_cast<int>(j.size());
    if (dim_ == 0) {
      if (n != 2 && n != 3) fail(at, "expected 2 or 3 coordinates, got " + std::to_string(n));
      dim_ = n;
      dim_source_ = at;
    }
    if (n != dim_) {
      fail(at, "expected " + std::to_string(dim_) + " coordinates (the dimension set by " +
                   dim_source_ + "), got " + std::to_string(n));
    }
    for (int k = 0; k < n; ++k) {
      const json& c = j[static_cast<std::size_t>(k)];
      if (!c.is_number() || !std::isfinite(c.get<double>())) {
        fail(index_path(at, static_cast<std::size_t>(k)), "expected a finite number");
      }
      out[k] = c.get<double>();
    }
  }

  // A point: a bare coordinate array or {"position", "name", "depth"}.
  Point read_point_like(const json& j, const std::string& at, bool allow_depth) {
    Point p;
    p.at = at;
    if (j.is_array()) {
      read_position(j, at, p.x);
      return p;
    }
    if (!j.is_object()) fail(at, "expected a coordinate array or an object with \"position\"");
    if (allow_depth) {
      check_keys(j, at, {"position", "name", "depth"});
    } else {
      check_keys(j, at, {"position", "name"});
    }
    if (!j.contains("position")) fail(at, "missing \"position\"");
    read_position(j["position"], at + ".position", p.x);
    p.name = optional_name(j, at);
    if (allow_depth) {
      if (auto d = optional_depth(j, at)) p.depth = *d;
    }
    return p;
  }

  void read_point(const json& j, const std::string& at) {
    points_.push_back(read_point_like(j, at, true));
    add_point_name(points_.back().name, static_cast<int>(points_.size()) - 1);
  }

  void add_point_name(const std::string& name, int index) {
    if (name.empty()) return;
    auto [it, inserted] = point_names_.try_emplace(name, index);
    if (!inserted) it->second = -1;  // ambiguous: an error only when referenced
  }

  void read_cage(const json& j, const std::string& at) {
    if (!j.is_object()) fail(at, "expected an object");
    check_keys(j, at, {"name", "vertices", "closed", "faces", "depth"});
    const std::string name = optional_name(j, at);
    const std::optional<double> depth = optional_depth(j, at);
    if (!j.contains("vertices")) fail(at, "missing \"vertices\"");
    const json& verts = array_at(j, "vertices", at + ".vertices");
    const int first = static_cast<int>(points_.size());
    const int n = static_cast<int>(verts.size());
    for (int k = 0; k < n; ++k) {
      const std::string vat = index_path(at + ".vertices", static_cast<std::size_t>(k));
      Point p = read_point_like(verts[static_cast<std::size_t>(k)], vat, true);
      if (p.name.empty() && !name.empty()) p.name = name + "[" + std::to_string(k) + "]";
      const json& v = verts[static_cast<std::size_t>(k)];
      if (depth && !(v.is_object() && v.contains("depth"))) p.depth = *depth;
      points_.push_back(std::move(p));
      add_point_name(points_.back().name, first + k);
    }

    if (j.contains("faces")) {
      if (j.contains("closed")) {
        fail(at, "\"closed\" is for polygon cages; a cage with \"faces\" is a triangle mesh");
      }
      if (dim_ != 3) fail(at + ".faces", "faces are for 3D cages (2D cages are polygons)");
      if (n < 3) fail(at + ".vertices", "a cage with faces needs at least 3 vertices");
      const json& faces = array_at(j, "faces", at + ".faces");
      if (faces.empty()) fail(at + ".faces", "expected at least one face");
      for (std::size_t f = 0; f < faces.size(); ++f) {
        const std::string fat = index_path(at + ".faces", f);
        const json& face = faces[f];
        if (!face.is_array() || face.size() != 3) fail(fat, "expected 3 vertex indices");
        int c[3];
        for (std::size_t k = 0; k < 3; ++k) {
          c[k] = first + local_index(face[k], n, index_path(fat, k), "cage vertex");
        }
        if (c[0] == c[1] || c[1] == c[2] || c[0] == c[2]) fail(fat, "repeated vertex");
        cage_faces_.insert(cage_faces_.end(), c, c + 3);
      }
      return;
    }

    bool closed = true;
    if (j.contains("closed")) {
      if (!j["closed"].is_boolean()) fail(at + ".closed", "expected true or false");
      closed = j["closed"].get<bool>();
    }
    if (closed && n < 3) {
      fail(at + ".vertices", "a closed cage needs at least 3 vertices, got " + std::to_string(n));
    }
    if (!closed && n < 2) {
      fail(at + ".vertices", "an open cage needs at least 2 vertices, got " + std::to_string(n));
    }
    for (int k = 0; k + 1 < n; ++k)
      cage_edges_.insert(cage_edges_.end(), {first + k, first + k + 1});
    if (closed) cage_edges_.insert(cage_edges_.end(), {first + n - 1, first});
  }

  // A 0-based index in [0, n).
  int local_index(const json& j, int n, const std::string& at, const char* what) const {
    if (!j.is_number_integer()) fail(at, std::string("expected a ") + what + " index");
    const long long i = j.get<long long>();
    if (i < 0 || i >= n) {
      fail(at, std::string(what) + " " + std::to_string(i) + " out of range (there are " +
                   std::to_string(n) + ")");
    }
    return static_cast<int>(i);
  }

  void read_skeleton(const json& j, const std::string& at) {
    if (!j.is_object()) fail(at, "expected an object");
    check_keys(j, at, {"name", "joints", "bones"});
    optional_name(j, at);  // a label for the reader of the file; checked, not stored
    if (!j.contains("joints")) fail(at, "missing \"joints\"");
    if (!j.contains("bones")) fail(at, "missing \"bones\"");
    const json& joints = array_at(j, "joints", at + ".joints");
    const json& bones = array_at(j, "bones", at + ".bones");
    if (bones.empty()) fail(at + ".bones", "a skeleton needs at least one bone");

    const int first = static_cast<int>(joints_.size());
    const int n = static_cast<int>(joints.size());
    std::map<std::string, int> names;
    for (int k = 0; k < n; ++k) {
      const std::string jat = index_path(at + ".joints", static_cast<std::size_t>(k));
      Point p = read_point_like(joints[static_cast<std::size_t>(k)], jat, false);
      if (!p.name.empty()) {
        auto [it, inserted] = names.try_emplace(p.name, k);
        if (!inserted) {
          fail(jat, "duplicate joint name '" + p.name + "' (also joints[" +
                        std::to_string(it->second) + "])");
        }
      }
      joints_.push_back(std::move(p));
    }

    // Union-find over this skeleton's joints: a bone joining two joints already connected
    // would close a cycle.
    std::vector<int> root(static_cast<std::size_t>(n));
    std::iota(root.begin(), root.end(), 0);
    auto find = [&](int a) {
      while (root[static_cast<std::size_t>(a)] != a) {
        a = root[static_cast<std::size_t>(a)] =
            root[static_cast<std::size_t>(root[static_cast<std::size_t>(a)])];
      }
      return a;
    };
    std::vector<int> parent_bone(static_cast<std::size_t>(n), -1);
    std::vector<char> used(static_cast<std::size_t>(n), 0);
    for (std::size_t b = 0; b < bones.size(); ++b) {
      const std::string bat = index_path(at + ".bones", b);
      const json& bone = bones[b];
      Bone out;
      const json* ends = &bone;
      if (bone.is_object()) {
        check_keys(bone, bat, {"joints", "name", "depth"});
        if (!bone.contains("joints")) fail(bat, "missing \"joints\"");
        ends = &bone["joints"];
        out.name = optional_name(bone, bat);
        if (auto d = optional_depth(bone, bat)) out.depth = *d;
      } else if (!bone.is_array()) {
        fail(bat, "expected [parent, child] or an object with \"joints\"");
      }
      if (!ends->is_array() || ends->size() != 2) {
        fail(bat, "expected two joints [parent, child]");
      }
      const int parent = joint_ref((*ends)[0], names, n, bat);
      const int child = joint_ref((*ends)[1], names, n, bat);
      if (parent == child)
        fail(bat, "a bone joins joint " + joint_label(first, parent) + " to itself");
      if (parent_bone[static_cast<std::size_t>(child)] >= 0) {
        fail(bat, "joint " + joint_label(first, child) + " already has a parent bone (bones[" +
                      std::to_string(parent_bone[static_cast<std::size_t>(child)]) +
                      "]); a skeleton is a tree");
      }
      if (find(parent) == find(child)) {
        fail(bat, "bone " + joint_label(first, parent) + " -> " + joint_label(first, child) +
                      " closes a cycle; a skeleton is a tree");
      }
      root[static_cast<std::size_t>(find(child))] = find(parent);
      parent_bone[static_cast<std::size_t>(child)] = static_cast<int>(b);
      used[static_cast<std::size_t>(parent)] = used[static_cast<std::size_t>(child)] = 1;
      out.parent = first + parent;
      out.child = first + child;
      bones_.push_back(std::move(out));
    }
    for (int k = 0; k < n; ++k) {
      if (!used[static_cast<std::size_t>(k)]) {
        fail(index_path(at + ".joints", static_cast<std::size_t>(k)),
             "joint " + joint_label(first, k) + " is on no bone (free points go in \"points\")");
      }
    }
  }

  std::string joint_label(int first, int k) const {
    const std::string& name = joints_[static_cast<std::size_t>(first + k)].name;
    return name.empty() ? std::to_string(k) : "'" + name + "'";
  }

  int joint_ref(const json& ref, const std::map<std::string, int>& names, int n,
                const std::string& at) const {
    if (ref.is_string()) {
      auto it = names.find(ref.get<std::string>());
      if (it == names.end()) fail(at, "joint '" + ref.get<std::string>() + "' not found");
      return it->second;
    }
    if (ref.is_number_integer()) return local_index(ref, n, at, "joint");
    fail(at, "expected a joint name or index");
  }

  void read_pseudo_edge(const json& j, const std::string& at) {
    if (!j.is_array() || j.size() != 2) fail(at, "expected two point handles [a, b]");
    int ends[2];
    for (std::size_t k = 0; k < 2; ++k) {
      const json& ref = j[k];
      const std::string rat = index_path(at, k);
      if (ref.is_string()) {
        const std::string name = ref.get<std::string>();
        auto it = point_names_.find(name);
        if (it == point_names_.end()) fail(rat, "point handle '" + name + "' not found");
        if (it->second < 0) fail(rat, "several point handles are named '" + name + "'");
        ends[k] = it->second;
      } else if (ref.is_number_integer()) {
        ends[k] = local_index(ref, static_cast<int>(points_.size()), rat, "point handle");
      } else {
        fail(rat, "expected a point handle name or index");
      }
    }
    if (ends[0] == ends[1]) fail(at, "a pseudo-edge joins a point handle to itself");
    pseudo_edges_.insert(pseudo_edges_.end(), ends, ends + 2);
  }

  static Eigen::MatrixXi to_matrix(const std::vector<int>& v, int cols) {
    Eigen::MatrixXi M(static_cast<Eigen::Index>(v.size()) / cols, cols);
    for (Eigen::Index i = 0; i < M.rows(); ++i) {
      for (Eigen::Index k = 0; k < cols; ++k) M(i, k) = v[static_cast<std::size_t>(i * cols + k)];
    }
    return M;
  }

  Handles build() const {
    const int np = static_cast<int>(points_.size());
    const int nj = static_cast<int>(joints_.size());
    const int nb = static_cast<int>(bones_.size());
    Handles H;
    H.C = Eigen::MatrixXd(np + nj, dim_);
    for (int i = 0; i < np + nj; ++i) {
      const Point& p =
          i < np ? points_[static_cast<std::size_t>(i)] : joints_[static_cast<std::size_t>(i - np)];
      for (int k = 0; k < dim_; ++k) H.C(i, k) = p.x[k];
    }
    H.P = Eigen::VectorXi::LinSpaced(np, 0, np - 1);
    H.BE = Eigen::MatrixXi(nb, 2);
    for (int b = 0; b < nb; ++b) {
      H.BE(b, 0) = np + bones_[static_cast<std::size_t>(b)].parent;
      H.BE(b, 1) = np + bones_[static_cast<std::size_t>(b)].child;
    }
    H.CE = to_matrix(cage_edges_, 2);
    H.CF = to_matrix(cage_faces_, 3);
    H.PE = to_matrix(pseudo_edges_, 2);

    bool any_name = false;
    for (const Point& p : points_) any_name = any_name || !p.name.empty();
    for (const Bone& b : bones_) any_name = any_name || !b.name.empty();
    if (any_name) {
      for (const Point& p : points_) H.names.push_back(p.name);
      for (const Bone& b : bones_) H.names.push_back(b.name);
    }
    if (any_depth_) {
      H.depth = Eigen::VectorXd(np + nb);
      for (int i = 0; i < np; ++i) H.depth(i) = points_[static_cast<std::size_t>(i)].depth;
      for (int b = 0; b < nb; ++b) H.depth(np + b) = bones_[static_cast<std::size_t>(b)].depth;
    }
    return H;
  }

  const std::string& file_;
  int dim_ = 0;
  std::string dim_source_;
  std::string first_depth_;
  bool any_depth_ = false;
  std::vector<Point> points_;  // explicit points, then cage vertices
  std::vector<Point> joints_;  // every skeleton's joints
  std::vector<Bone> bones_;
  std::vector<int> cage_edges_, cage_faces_, pseudo_edges_;
  std::map<std::string, int> point_names_;  // -1: ambiguous
};

}  // namespace

Handles read_handles_json(const std::string& path) {
  return io::read_handles_json(path, io::read_file(path));
}

Handles io::read_handles_json(const std::string& path, std::string_view text) {
  const json root = io::parse_json(path, text);
  Handles H;
  try {
    H = JsonHandlesReader(path).read(root);
  } catch (const json::exception& e) {
    // Type checks above should make this unreachable; keep the promise of ParseError.
    throw ParseError(path, 0, std::string("invalid handles: ") + e.what());
  }
  validate_handles(H, path);
  return H;
}

}  // namespace bbw
