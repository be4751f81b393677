// Rigged glTF in, rigged glTF out (contract in include/bbw/gltf_rig.hpp, the joint mapping
// explained in docs/gltf-rig.md).
#include "bbw/gltf_rig.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <numbers>
#include <set>

#include "bbw/error.hpp"
#include "bbw/io.hpp"
#include "bbw/skinning.hpp"
#include "gltf/gltf_asset.hpp"
#include "gltf/gltf_detail.hpp"

namespace bbw {

namespace {

using gltf_detail::read_accessor;
using nlohmann::ordered_json;

const ordered_json& arr(const ordered_json& j, const char* key) {
  static const ordered_json empty = ordered_json::array();
  const auto it = j.find(key);
  return it != j.end() && it->is_array() ? *it : empty;
}

bool glob_match(const char* p, const char* s) {
  if (*p == '\0') return *s == '\0';
  if (*p == '*') return glob_match(p + 1, s) || (*s && glob_match(p, s + 1));
  if (*s && (*p == '?' || *p == *s)) return glob_match(p + 1, s + 1);
  return false;
}

std::string fmt(const Eigen::Vector3d& p) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(%.4g, %.4g, %.4g)", p.x(), p.y(), p.z());
  return buf;
}

// The primitive's triangles (mode 4, 5, 6; default 4), indices into the vertex set.
Eigen::MatrixXi primitive_triangles(const std::string& path, const GltfAsset& a,
                                    const ordered_json& prim, int nv, const std::string& what) {
  const int mode = prim.value("mode", 4);
  std::vector<long> idx;
  if (prim.contains("indices")) {
    const Eigen::MatrixXd I = read_accessor(path, a, prim["indices"].get<int>());
    idx.resize(I.rows());
    for (Eigen::Index i = 0; i < I.rows(); ++i) idx[i] = static_cast<long>(I(i, 0));
  } else {
    idx.resize(nv);
    for (int i = 0; i < nv; ++i) idx[i] = i;
  }
  for (size_t i = 0; i < idx.size(); ++i)
    if (idx[i] < 0 || idx[i] >= nv)
      throw ParseError(path, 0,
                       what + ": index " + std::to_string(i) + " is " + std::to_string(idx[i]) +
                           ", out of range for " + std::to_string(nv) + " vertices");
  std::vector<std::array<int, 3>> tris;
  const long n = static_cast<long>(idx.size());
  if (mode == 4) {
    for (long i = 0; i + 2 < n; i += 3)
      tris.push_back({int(idx[i]), int(idx[i + 1]), int(idx[i + 2])});
  } else if (mode == 5) {
    for (long i = 0; i + 2 < n; ++i)
      tris.push_back(i % 2 ? std::array<int, 3>{int(idx[i + 1]), int(idx[i]), int(idx[i + 2])}
                           : std::array<int, 3>{int(idx[i]), int(idx[i + 1]), int(idx[i + 2])});
  } else if (mode == 6) {
    for (long i = 1; i + 1 < n; ++i) tris.push_back({int(idx[0]), int(idx[i]), int(idx[i + 1])});
  }
  Eigen::MatrixXi F(static_cast<Eigen::Index>(tris.size()), 3);
  for (size_t f = 0; f < tris.size(); ++f)
    for (int c = 0; c < 3; ++c) F(static_cast<Eigen::Index>(f), c) = tris[f][c];
  return F;
}

std::string uri_encode(const std::string& s) {
  std::string out;
  for (unsigned char c : s) {
    if (c == ' ' || c == '%' || c == '#' || c == '?' || c < 0x20) {
      char buf[4];
      std::snprintf(buf, sizeof buf, "%%%02X", c);
      out += buf;
    } else {
      out += static_cast<char>(c);
    }
  }
  return out;
}

std::string uri_decode(const std::string& s) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size()) {
      out += static_cast<char>(std::stoi(s.substr(i + 1, 2), nullptr, 16));
      i += 2;
    } else {
      out += s[i];
    }
  }
  return out;
}

// A relative file URI of the input, as seen from the output's folder.
std::string rebase_uri(const std::string& uri, const std::string& in_dir,
                       const std::string& out_dir) {
  namespace fs = std::filesystem;
  if (uri.rfind("data:", 0) == 0 || uri.find("://") != std::string::npos || uri.empty() ||
      uri[0] == '/')
    return uri;
  std::error_code ec;
  const fs::path in = fs::absolute(in_dir.empty() ? "." : in_dir, ec).lexically_normal();
  const fs::path out = fs::absolute(out_dir.empty() ? "." : out_dir, ec).lexically_normal();
  if (in == out) return uri;
  const fs::path rel = (in / uri_decode(uri)).lexically_normal().lexically_relative(out);
  return rel.empty() ? uri : uri_encode(rel.generic_string());
}

}  // namespace

const char* to_string(GltfJoint::Binding b) {
  switch (b) {
    case GltfJoint::Binding::segments:
      return "segments";
    case GltfJoint::Binding::continuation:
      return "continuation";
    case GltfJoint::Binding::point:
      return "point";
    case GltfJoint::Binding::excluded:
      return "excluded";
  }
  return "?";
}

std::vector<SurfacePart> GltfRig::surface_parts() const {
  std::vector<SurfacePart> out;
  for (const GltfPart& p : parts) out.push_back({p.name, p.V, p.F});
  return out;
}

GltfRig read_gltf_rig(const std::string& path, const GltfRigOptions& opt) {
  auto asset = std::make_shared<GltfAsset>(gltf_detail::load_asset(path));
  GltfAsset& a = *asset;
  const ordered_json& J = a.json;
  GltfRig rig;
  rig.path = path;
  auto bad = [&](const std::string& why) { throw InvalidInput(path + ": " + why); };

  for (const char* ext : {"KHR_draco_mesh_compression", "EXT_meshopt_compression"})
    for (const auto& e : arr(J, "extensionsRequired"))
      if (e == ext) bad(std::string("compressed geometry (") + ext + ") is not supported");

  const ordered_json& nodes = arr(J, "nodes");
  const int nn = static_cast<int>(nodes.size());
  std::vector<int> node_parent(nn, -1);
  for (int i = 0; i < nn; ++i)
    for (const auto& c : arr(nodes[i], "children")) {
      const int ci = c.get<int>();
      if (ci < 0 || ci >= nn)
        throw ParseError(
            path, 0,
            "node " + std::to_string(i) + ": child " + std::to_string(ci) + " does not exist");
      node_parent[ci] = i;
    }
  auto node_name = [&](int n) {
    const std::string s = nodes[n].value("name", std::string());
    return s.empty() ? "node " + std::to_string(n) : s;
  };

  // Joints: every skin's, by node, with their bind globals.
  const ordered_json& skins = arr(J, "skins");
  std::vector<int> joint_of_node(nn, -1);
  for (size_t s = 0; s < skins.size(); ++s) {
    const std::string sw = "skin " + std::to_string(s);
    const ordered_json& joints = arr(skins[s], "joints");
    if (!skins[s].contains("inverseBindMatrices"))
      bad(sw + " has no inverse bind matrices: its bind pose is undefined");
    const Eigen::MatrixXd B = read_accessor(path, a, skins[s]["inverseBindMatrices"].get<int>());
    if (B.cols() != 16 || B.rows() != static_cast<Eigen::Index>(joints.size()))
      throw ParseError(path, 0, sw + ": the inverse bind matrices do not match its joints");
    std::vector<int> list;
    for (size_t k = 0; k < joints.size(); ++k) {
      const int n = joints[k].get<int>();
      if (n < 0 || n >= nn)
        throw ParseError(path, 0, sw + ": joint " + std::to_string(k) + " is not a node");
      Eigen::Matrix4d M;
      for (int i = 0; i < 16; ++i) M(i % 4, i / 4) = B(static_cast<Eigen::Index>(k), i);
      if (!(std::abs(M.topLeftCorner<3, 3>().determinant()) > 1e-12))
        bad(sw + ": the inverse bind matrix of joint '" + node_name(n) + "' is singular");
      const Eigen::Matrix4d bind = M.inverse();
      if (joint_of_node[n] < 0) {
        GltfJoint jt;
        jt.name = node_name(n);
        jt.node = n;
        jt.bind = bind;
        jt.head = bind.block<3, 1>(0, 3);
        joint_of_node[n] = static_cast<int>(rig.joints.size());
        rig.joints.push_back(jt);
      } else {
        const GltfJoint& jt = rig.joints[joint_of_node[n]];
        const Eigen::Vector3d h = bind.block<3, 1>(0, 3);
        if ((h - jt.head).norm() > 1e-4 * (1.0 + jt.head.norm()))
          bad(sw + ": joint '" + jt.name + "' has its bind head at " + fmt(h) +
              " but another skin puts it at " + fmt(jt.head) +
              " (skins with different bind poses are not supported)");
      }
      list.push_back(joint_of_node[n]);
    }
    a.skin_joints.push_back(std::move(list));
  }
  for (GltfJoint& jt : rig.joints) {
    int p = node_parent[jt.node], steps = 0;
    while (p >= 0 && joint_of_node[p] < 0 && steps++ <= nn) p = node_parent[p];
    if (steps > nn) throw ParseError(path, 0, "the node hierarchy has a loop");
    jt.parent = p >= 0 ? joint_of_node[p] : -1;
  }

  // Parts: one per POSITION accessor drawn by a skinned node.
  const ordered_json& meshes = arr(J, "meshes");
  std::map<int, int> part_of_accessor;
  for (int n = 0; n < nn; ++n) {
    if (!nodes[n].contains("mesh") || !nodes[n].contains("skin")) continue;
    const int m = nodes[n]["mesh"].get<int>(), s = nodes[n]["skin"].get<int>();
    if (m < 0 || m >= static_cast<int>(meshes.size()) || s < 0 ||
        s >= static_cast<int>(skins.size()))
      throw ParseError(path, 0, "node " + std::to_string(n) + ": bad mesh or skin index");
    const std::string mname = meshes[m].value("name", std::string());
    const ordered_json& prims = arr(meshes[m], "primitives");
    for (size_t p = 0; p < prims.size(); ++p) {
      const ordered_json& prim = prims[p];
      const std::string what = "mesh " + (mname.empty() ? std::to_string(m) : "'" + mname + "'") +
                               " primitive " + std::to_string(p);
      if (prim.contains("extensions") && prim["extensions"].contains("KHR_draco_mesh_compression"))
        bad(what + ": compressed geometry (KHR_draco_mesh_compression) is not supported");
      const auto& attrs = prim.value("attributes", ordered_json::object());
      if (!attrs.contains("POSITION")) {
        rig.notes.push_back(what + " has no POSITION: left as it is");
        continue;
      }
      const int mode = prim.value("mode", 4);
      if (mode < 4 || mode > 6) {
        rig.notes.push_back(what + " draws points or lines (mode " + std::to_string(mode) +
                            "): its influences are left as they are");
        continue;
      }
      const int pos = attrs["POSITION"].get<int>();
      auto it = part_of_accessor.find(pos);
      if (it == part_of_accessor.end()) {
        GltfPart part;
        part.name = what;
        part.skin = s;
        part.position_accessor = pos;
        part.V = read_accessor(path, a, pos);
        if (part.V.cols() != 3) throw ParseError(path, 0, what + ": POSITION is not VEC3");
        if (!part.V.allFinite()) throw ParseError(path, 0, what + ": POSITION is not finite");
        int sets = 0;
        while (attrs.contains("JOINTS_" + std::to_string(sets)) &&
               attrs.contains("WEIGHTS_" + std::to_string(sets)))
          ++sets;
        part.J = Eigen::MatrixXi::Constant(part.V.rows(), 4 * sets, -1);
        part.W = Eigen::MatrixXd::Zero(part.V.rows(), 4 * sets);
        for (int set = 0; set < sets; ++set) {
          const Eigen::MatrixXd Jr = read_accessor(path, a, attrs["JOINTS_" + std::to_string(set)]);
          const Eigen::MatrixXd Wr =
              read_accessor(path, a, attrs["WEIGHTS_" + std::to_string(set)]);
          if (Jr.rows() != part.V.rows() || Wr.rows() != part.V.rows() || Jr.cols() != 4 ||
              Wr.cols() != 4)
            throw ParseError(path, 0,
                             what + ": JOINTS_" + std::to_string(set) + "/WEIGHTS_" +
                                 std::to_string(set) + " do not match POSITION");
          const std::vector<int>& list = a.skin_joints[s];
          for (Eigen::Index v = 0; v < Jr.rows(); ++v)
            for (int c = 0; c < 4; ++c) {
              const long j = static_cast<long>(Jr(v, c));
              if (Wr(v, c) == 0.0) continue;
              if (j < 0 || j >= static_cast<long>(list.size()))
                throw ParseError(path, 0,
                                 what + ": vertex " + std::to_string(v) + " names joint " +
                                     std::to_string(j) + " of skin " + std::to_string(s) +
                                     ", which has " + std::to_string(list.size()));
              part.J(v, 4 * set + c) = list[j];
              part.W(v, 4 * set + c) = Wr(v, c);
            }
        }
        part_of_accessor[pos] = static_cast<int>(rig.parts.size());
        rig.parts.push_back(std::move(part));
        it = part_of_accessor.find(pos);
      } else if (rig.parts[it->second].skin != s) {
        rig.notes.push_back(what + " shares its vertices with " + rig.parts[it->second].name +
                            " but uses skin " + std::to_string(s) + ": weighted for skin " +
                            std::to_string(rig.parts[it->second].skin));
      }
      GltfPart& part = rig.parts[it->second];
      const bool seen = std::find(part.primitives.begin(), part.primitives.end(),
                                  std::make_pair(m, static_cast<int>(p))) != part.primitives.end();
      if (seen) continue;  // the same mesh drawn by another node
      if (!part.primitives.empty()) part.name += ", " + what;
      part.primitives.emplace_back(m, static_cast<int>(p));
      const Eigen::MatrixXi F =
          primitive_triangles(path, a, prim, static_cast<int>(part.V.rows()), what);
      Eigen::MatrixXi G(part.F.rows() + F.rows(), 3);
      G << part.F, F;
      part.F = std::move(G);
    }
  }
  if (rig.parts.empty()) bad("no skinned triangle mesh (no node has both a mesh and a skin)");

  // Exclusions: every pattern must match some joint.
  for (const std::string& pat : opt.exclude_joints) {
    bool any = false;
    for (GltfJoint& jt : rig.joints)
      if (glob_match(pat.c_str(), jt.name.c_str())) {
        jt.binding = GltfJoint::Binding::excluded;
        any = true;
      }
    if (!any) bad("--exclude-joints '" + pat + "' matches no joint");
  }
  auto excluded = [&](int j) { return rig.joints[j].binding == GltfJoint::Binding::excluded; };

  // The scale of the character, for coincidence tolerances.
  Eigen::AlignedBox3d box;
  for (const GltfPart& p : rig.parts)
    for (Eigen::Index v = 0; v < p.V.rows(); ++v) box.extend(p.V.row(v).transpose());
  for (const GltfJoint& jt : rig.joints) box.extend(jt.head);
  const double eps = 1e-6 * std::max(box.diagonal().norm(), 1e-300);

  // Children: the nearest non-excluded joint descendants (through non-joint nodes and
  // excluded joints); the bound parent: the nearest non-excluded joint ancestor.
  std::vector<std::vector<int>> node_children(nn);
  for (int i = 0; i < nn; ++i)
    for (const auto& c : arr(nodes[i], "children")) node_children[i].push_back(c.get<int>());
  const int nj = static_cast<int>(rig.joints.size());
  std::vector<std::vector<int>> children(nj);
  for (int j = 0; j < nj; ++j) {
    std::vector<int> stack(node_children[rig.joints[j].node].rbegin(),
                           node_children[rig.joints[j].node].rend());
    int guard = 0;
    while (!stack.empty() && guard++ <= nn) {
      const int n = stack.back();
      stack.pop_back();
      const int cj = joint_of_node[n];
      if (cj >= 0 && !excluded(cj)) {
        children[j].push_back(cj);
        continue;
      }
      for (auto r = node_children[n].rbegin(); r != node_children[n].rend(); ++r)
        stack.push_back(*r);
    }
  }
  auto bound_parent = [&](int j) {
    int p = rig.joints[j].parent, steps = 0;
    while (p >= 0 && excluded(p) && steps++ <= nj) p = rig.joints[p].parent;
    return p;
  };

  // Handles per joint. Which of them the character binds (a handle wholly outside the
  // skin, one repeating another's) is decided by character_weights, the same for every
  // front end: here each joint only becomes its segments or point.
  struct Seg {
    Eigen::Vector3d a, b;
    int joint;
    std::string name;
  };
  std::vector<Seg> segs;
  std::vector<std::pair<int, Eigen::Vector3d>> points;
  // Deeper joints first: when two joints' segments coincide (our own export puts its root
  // at the origin, where a bone's joint may be), the character path keeps the first bone,
  // so the more specific joint keeps it.
  std::vector<int> depth(nj, 0), order(nj);
  for (int j = 0; j < nj; ++j)
    for (int p = rig.joints[j].parent; p >= 0 && depth[j] <= nj; p = rig.joints[p].parent)
      ++depth[j];
  for (int j = 0; j < nj; ++j) order[j] = j;
  std::stable_sort(order.begin(), order.end(), [&](int x, int y) { return depth[x] > depth[y]; });
  for (int j : order) {
    GltfJoint& jt = rig.joints[j];
    if (excluded(j)) continue;
    std::vector<Seg> mine;
    for (int c : children[j]) {
      const Eigen::Vector3d b = rig.joints[c].head;
      if ((b - jt.head).norm() <= eps) continue;
      mine.push_back({jt.head, b, j, jt.name + " -> " + rig.joints[c].name});
    }
    jt.binding = GltfJoint::Binding::segments;
    if (mine.empty()) {
      // A leaf: continue the direction from the nearest ancestor whose head differs.
      int p = bound_parent(j), steps = 0;
      while (p >= 0 && (jt.head - rig.joints[p].head).norm() <= eps && steps++ <= nj)
        p = bound_parent(p);
      if (p >= 0) {
        mine.push_back({jt.head, jt.head + 0.5 * (jt.head - rig.joints[p].head), j, jt.name});
        jt.binding = GltfJoint::Binding::continuation;
      } else {
        jt.binding = GltfJoint::Binding::point;
        points.emplace_back(j, jt.head);
      }
    }
    for (const Seg& s : mine) segs.push_back(s);
  }

  // Groups in joint order; Handles: points first, then bones.
  for (int j = 0; j < nj; ++j) {
    GltfJoint& jt = rig.joints[j];
    if (jt.binding == GltfJoint::Binding::excluded) continue;
    jt.group = static_cast<int>(rig.group_joint.size());
    rig.group_joint.push_back(j);
  }
  std::vector<Eigen::Vector3d> C;
  auto add_point = [&](const Eigen::Vector3d& p) {
    for (size_t i = 0; i < C.size(); ++i)
      if ((C[i] - p).norm() <= eps) return static_cast<int>(i);
    C.push_back(p);
    return static_cast<int>(C.size()) - 1;
  };
  Handles& H = rig.handles;
  std::vector<int> groups;
  H.P.resize(static_cast<Eigen::Index>(points.size()));
  for (size_t i = 0; i < points.size(); ++i) {
    H.P[static_cast<Eigen::Index>(i)] = add_point(points[i].second);
    H.names.push_back(rig.joints[points[i].first].name);
    groups.push_back(rig.joints[points[i].first].group);
  }
  H.BE.resize(static_cast<Eigen::Index>(segs.size()), 2);
  for (size_t i = 0; i < segs.size(); ++i) {
    const Eigen::Index r = static_cast<Eigen::Index>(i);
    H.BE(r, 0) = add_point(segs[i].a);
    H.BE(r, 1) = add_point(segs[i].b);
    H.names.push_back(segs[i].name);
    groups.push_back(rig.joints[segs[i].joint].group);
  }
  H.C.resize(static_cast<Eigen::Index>(C.size()), 3);
  for (size_t i = 0; i < C.size(); ++i) H.C.row(static_cast<Eigen::Index>(i)) = C[i].transpose();
  rig.groups = Eigen::Map<Eigen::VectorXi>(groups.data(), static_cast<Eigen::Index>(groups.size()));
  if (rig.group_joint.empty()) bad("every joint is excluded");
  rig.asset = std::move(asset);
  return rig;
}

GltfRigWriteReport write_gltf_rig(const std::string& path, const GltfRig& rig,
                                  const std::vector<Eigen::MatrixXd>& W,
                                  const GltfRigWriteOptions& opt) {
  namespace fs = std::filesystem;
  std::string ext = fs::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext != ".glb" && ext != ".gltf")
    throw InvalidInput(path + ": unknown glTF extension '" + ext + "' (use .glb or .gltf)");
  if (opt.influences != 4 && opt.influences != 8)
    throw InvalidInput(path + ": influences must be 4 or 8, got " + std::to_string(opt.influences));
  if (!rig.asset)
    throw InvalidInput(path + ": the rig holds no asset (read it with read_gltf_rig)");
  if (W.size() != rig.parts.size())
    throw InvalidInput(path + ": " + std::to_string(W.size()) + " weight matrices for " +
                       std::to_string(rig.parts.size()) + " parts");
  const GltfAsset& in = *rig.asset;
  const int G = static_cast<int>(rig.group_joint.size());
  const bool binary = ext == ".glb";
  const int k = opt.influences, sets = k / 4;
  const int scale = opt.weight_type == GltfWeightType::u8 ? 255 : 65535;

  ordered_json J = in.json;
  if (!J.contains("buffers") || J["buffers"].empty())
    J["buffers"] = ordered_json::array({ordered_json::object({{"byteLength", 0}})});
  std::vector<unsigned char> bin0 =
      in.buffers.empty() ? std::vector<unsigned char>() : in.buffers[0];
  bin0.resize(J["buffers"][0].value("byteLength", size_t(0)));
  if (!J.contains("bufferViews")) J["bufferViews"] = ordered_json::array();
  if (!J.contains("accessors")) J["accessors"] = ordered_json::array();
  auto add_view = [&](const void* data, size_t bytes) {
    while (bin0.size() % 4) bin0.push_back(0);
    const size_t at = bin0.size();
    const auto* p = static_cast<const unsigned char*>(data);
    bin0.insert(bin0.end(), p, p + bytes);
    J["bufferViews"].push_back(
        {{"buffer", 0}, {"byteOffset", at}, {"byteLength", bytes}, {"target", 34962}});
    return static_cast<int>(J["bufferViews"].size()) - 1;
  };
  std::set<int> claimed;  // accessors already rewritten

  GltfRigWriteReport rep;
  rep.parts = static_cast<int>(rig.parts.size());
  rep.influence_sets = sets;
  for (size_t pi = 0; pi < rig.parts.size(); ++pi) {
    const GltfPart& part = rig.parts[pi];
    const Eigen::Index nv = part.V.rows();
    if (W[pi].rows() != nv || W[pi].cols() != G)
      throw InvalidInput(path + ": " + part.name + ": weights are " + std::to_string(W[pi].rows()) +
                         " x " + std::to_string(W[pi].cols()) + ", expected " + std::to_string(nv) +
                         " x " + std::to_string(G));
    const std::vector<int>& list = in.skin_joints[part.skin];
    std::vector<int> skin_index(rig.joints.size(), -1);
    for (size_t i = 0; i < list.size(); ++i)
      if (skin_index[list[i]] < 0) skin_index[list[i]] = static_cast<int>(i);
    // Weight on joints outside the part's skin goes to its other joints.
    Eigen::MatrixXd Wp = W[pi].cwiseMax(0.0);
    long moved = 0;
    for (int g = 0; g < G; ++g)
      if (skin_index[rig.group_joint[g]] < 0 && Wp.col(g).any()) {
        moved += (Wp.col(g).array() > 0).count();
        Wp.col(g).setZero();
      }
    if (moved) {
      for (Eigen::Index v = 0; v < nv; ++v)
        if (!(Wp.row(v).sum() > 0)) {
          int best = -1;
          double bd = INFINITY;
          for (int g = 0; g < G; ++g) {
            if (skin_index[rig.group_joint[g]] < 0) continue;
            const double d =
                (rig.joints[rig.group_joint[g]].head - part.V.row(v).transpose()).norm();
            if (d < bd) bd = d, best = g;
          }
          if (best < 0)
            throw InvalidInput(path + ": " + part.name + ": its skin has no bound joint");
          Wp(v, best) = 1.0;
        }
      rep.notes.push_back(part.name + ": " + std::to_string(moved) +
                          " weights on joints outside its skin moved to its skin's joints");
    }
    TopK top;
    try {
      top = truncate_top_k(Wp, k);
    } catch (const InvalidInput& e) {
      throw InvalidInput(path + ": " + part.name + ": " + e.what());
    }
    rep.max_deviation = std::max(rep.max_deviation, top.max_deviation);
    rep.vertices += nv;
    std::vector<int> jq(size_t(nv) * k), wq(size_t(nv) * k), q(k);
    std::vector<double> w(k);
    for (Eigen::Index v = 0; v < nv; ++v) {
      for (int s = 0; s < k; ++s) w[s] = top.J(v, s) >= 0 ? top.W(v, s) : 0.0;
      rep.max_quantisation =
          std::max(rep.max_quantisation, gltf_detail::quantise_row(w.data(), k, scale, q));
      for (int s = 0; s < k; ++s) {
        wq[size_t(v) * k + s] = q[s];
        jq[size_t(v) * k + s] = q[s] > 0 ? skin_index[rig.group_joint[top.J(v, s)]] : 0;
      }
    }
    const bool wide_joints = list.size() > 256;
    const ordered_json& prim0 =
        J["meshes"][part.primitives[0].first]["primitives"][part.primitives[0].second];
    for (int set = 0; set < sets; ++set) {
      std::vector<unsigned char> jb, wb;
      const size_t jsz = wide_joints ? 2 : 1, wsz = scale == 255 ? 1 : 2;
      jb.resize(size_t(nv) * 4 * jsz);
      wb.resize(size_t(nv) * 4 * wsz);
      for (Eigen::Index v = 0; v < nv; ++v)
        for (int s = 0; s < 4; ++s) {
          const size_t src = size_t(v) * k + set * 4 + s, dst = size_t(v) * 4 + s;
          const std::uint16_t jv = static_cast<std::uint16_t>(jq[src]);
          const std::uint16_t wv = static_cast<std::uint16_t>(wq[src]);
          std::memcpy(&jb[dst * jsz], &jv, jsz);  // little endian: the low byte first
          std::memcpy(&wb[dst * wsz], &wv, wsz);
        }
      const int jview = add_view(jb.data(), jb.size()), wview = add_view(wb.data(), wb.size());
      for (int which = 0; which < 2; ++which) {
        const std::string sem = (which == 0 ? "JOINTS_" : "WEIGHTS_") + std::to_string(set);
        ordered_json acc = {{"bufferView", which == 0 ? jview : wview},
                            {"componentType", which == 0 ? (wide_joints ? 5123 : 5121)
                                                         : (scale == 255 ? 5121 : 5123)},
                            {"count", nv},
                            {"type", "VEC4"}};
        if (which == 1) acc["normalized"] = true;
        int index = -1;
        const auto& attrs = prim0["attributes"];
        if (attrs.contains(sem) && !claimed.count(attrs[sem].get<int>())) {
          index = attrs[sem].get<int>();
          const ordered_json& old = J["accessors"][index];
          for (const char* keep : {"name", "extras"})
            if (old.contains(keep)) acc[keep] = old[keep];
          J["accessors"][index] = std::move(acc);
        } else {
          J["accessors"].push_back(std::move(acc));
          index = static_cast<int>(J["accessors"].size()) - 1;
        }
        claimed.insert(index);
        for (const auto& [m, p] : part.primitives)
          J["meshes"][m]["primitives"][p]["attributes"][sem] = index;
      }
    }
    for (const auto& [m, p] : part.primitives) {
      auto& attrs = J["meshes"][m]["primitives"][p]["attributes"];
      for (int set = sets; set < 64; ++set) {
        attrs.erase("JOINTS_" + std::to_string(set));
        attrs.erase("WEIGHTS_" + std::to_string(set));
      }
    }
  }

  // Buffers and images: buffer 0 carries the new data; other URIs stay pointing at the
  // input's files.
  const std::string out_dir = fs::path(path).parent_path().string();
  while (bin0.size() % 4) bin0.push_back(0);
  ordered_json& b0 = J["buffers"][0];
  b0["byteLength"] = bin0.size();
  const bool b0_data = b0.contains("uri") && b0["uri"].get<std::string>().rfind("data:", 0) == 0;
  std::string side;
  if (binary) {
    b0.erase("uri");
  } else if (b0_data) {
    b0["uri"] = "data:application/octet-stream;base64," + gltf_detail::base64(bin0);
  } else {
    side = fs::path(path).stem().string() + ".bin";
    b0["uri"] = uri_encode(side);
  }
  for (size_t i = 1; i < J["buffers"].size(); ++i)
    if (J["buffers"][i].contains("uri"))
      J["buffers"][i]["uri"] =
          rebase_uri(J["buffers"][i]["uri"].get<std::string>(), in.dir, out_dir);
  if (J.contains("images"))
    for (auto& im : J["images"])
      if (im.contains("uri")) im["uri"] = rebase_uri(im["uri"].get<std::string>(), in.dir, out_dir);

  if (binary) {
    write_file_atomic(path, gltf_detail::glb(J.dump(), bin0));
    rep.files = {path};
    return rep;
  }
  if (!side.empty()) {
    const std::string side_path = (fs::path(out_dir) / side).string();
    std::error_code ec;
    for (size_t i = 1; i < J["buffers"].size(); ++i)
      if (J["buffers"][i].contains("uri") &&
          fs::equivalent(fs::path(out_dir) / uri_decode(J["buffers"][i]["uri"].get<std::string>()),
                         side_path, ec))
        throw InvalidInput(path + ": its side buffer " + side_path +
                           " would overwrite a buffer the asset uses");
    write_file_atomic(side_path, std::string(bin0.begin(), bin0.end()));
    write_file_atomic(path, J.dump(2) + "\n");
    rep.files = {path, side_path};
    return rep;
  }
  write_file_atomic(path, J.dump(2) + "\n");
  rep.files = {path};
  return rep;
}

std::vector<Eigen::Affine3d> gltf_skinning_transforms(
    const GltfRig& rig, const std::vector<std::pair<int, Eigen::Quaterniond>>& rotations) {
  if (!rig.asset) throw InvalidInput("gltf_skinning_transforms: the rig holds no asset");
  const ordered_json& nodes = arr(rig.asset->json, "nodes");
  const int nn = static_cast<int>(nodes.size());
  std::vector<Eigen::Matrix4d> local(nn);
  std::vector<int> parent(nn, -1);
  for (int i = 0; i < nn; ++i) {
    local[i] = gltf_detail::node_local(nodes[i]);
    for (const auto& c : arr(nodes[i], "children")) parent[c.get<int>()] = i;
  }
  for (const auto& [j, q] : rotations) {
    if (j < 0 || j >= static_cast<int>(rig.joints.size()))
      throw InvalidInput("gltf_skinning_transforms: no joint " + std::to_string(j));
    const int n = rig.joints[j].node;
    ordered_json node = nodes[n];
    node.erase("matrix");
    if (nodes[n].contains("matrix")) {  // decompose into T R S to replace R
      const Eigen::Affine3d A(local[n]);
      Eigen::Matrix3d R, S;
      A.computeRotationScaling(&R, &S);
      node["translation"] = {A.translation().x(), A.translation().y(), A.translation().z()};
      node["scale"] = {S(0, 0), S(1, 1), S(2, 2)};
    }
    node["rotation"] = {q.x(), q.y(), q.z(), q.w()};
    local[n] = gltf_detail::node_local(node);
  }
  std::vector<Eigen::Matrix4d> global(nn);
  std::vector<char> done(nn, 0);
  std::function<const Eigen::Matrix4d&(int, int)> get = [&](int n,
                                                            int depth) -> const Eigen::Matrix4d& {
    if (depth > nn) throw InvalidInput("gltf_skinning_transforms: the node hierarchy has a loop");
    if (!done[n]) {
      global[n] = parent[n] < 0 ? local[n] : Eigen::Matrix4d(get(parent[n], depth + 1) * local[n]);
      done[n] = 1;
    }
    return global[n];
  };
  std::vector<Eigen::Affine3d> out;
  for (const GltfJoint& jt : rig.joints)
    out.emplace_back(Eigen::Matrix4d(get(jt.node, 0) * jt.bind.inverse()));
  return out;
}

}  // namespace bbw
