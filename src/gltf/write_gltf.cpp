// glTF 2.0 skinned-mesh writer: JSON by nlohmann-json, one binary buffer built here, GLB
// container or .gltf (embedded base64 or a side .bin). Layout documented in bbw/gltf.hpp.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <numeric>
#include <string>
#include <vector>

#include "bbw/error.hpp"
#include "bbw/gltf.hpp"
#include "bbw/io.hpp"
#include "bbw/mesh.hpp"
#include "bbw/skinning.hpp"
#include "gltf/gltf_detail.hpp"

namespace bbw {

namespace {

using nlohmann::json;

// glTF enums.
constexpr int kUnsignedByte = 5121, kUnsignedShort = 5123, kUnsignedInt = 5125, kFloat = 5126;
constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;

// The binary buffer and the JSON arrays that index into it.
class BufferBuilder {
 public:
  // Appends raw bytes as a new buffer view (4-byte aligned) and returns its index.
  int add_view(const void* data, size_t bytes, int target) {
    pad_to(4);
    json v = {{"buffer", 0}, {"byteOffset", bin_.size()}, {"byteLength", bytes}};
    if (target) v["target"] = target;
    const auto* p = static_cast<const unsigned char*>(data);
    bin_.insert(bin_.end(), p, p + bytes);
    views_.push_back(std::move(v));
    return static_cast<int>(views_.size()) - 1;
  }
  template <class T>
  int add_accessor(const std::vector<T>& data, int component, const char* type, int count,
                   int target, bool normalized = false, json min = nullptr, json max = nullptr) {
    json a = {{"bufferView", add_view(data.data(), data.size() * sizeof(T), target)},
              {"componentType", component},
              {"count", count},
              {"type", type}};
    if (normalized) a["normalized"] = true;
    if (!min.is_null()) a["min"] = std::move(min);
    if (!max.is_null()) a["max"] = std::move(max);
    accessors_.push_back(std::move(a));
    return static_cast<int>(accessors_.size()) - 1;
  }
  void pad_to(size_t n) {
    while (bin_.size() % n) bin_.push_back(0);
  }
  std::vector<unsigned char>& bin() { return bin_; }
  json& views() { return views_; }
  json& accessors() { return accessors_; }

 private:
  std::vector<unsigned char> bin_;
  json views_ = json::array();
  json accessors_ = json::array();
};

std::string ext_lower(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return e;
}

std::string node_name(const Handles& H, int j) {
  if (j < static_cast<int>(H.names.size()) && !H.names[j].empty()) return H.names[j];
  const int np = static_cast<int>(H.P.size());
  return j < np ? "point " + std::to_string(j) : "bone " + std::to_string(j - np);
}

Eigen::Vector3d pos3(const Eigen::MatrixXd& C, int r) {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (Eigen::Index c = 0; c < std::min<Eigen::Index>(3, C.cols()); ++c) p[c] = C(r, c);
  return p;
}

json vec(const Eigen::Vector3d& v) {
  return json::array({v.x(), v.y(), v.z()});
}

}  // namespace

// Per vertex, scale the truncated weights to `scale` and round by largest remainder so the
// integers sum to exactly `scale`. Returns the largest |w - q / scale|.
std::string gltf_detail::base64(const std::vector<unsigned char>& b) {
  static const char* abc = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string s;
  s.reserve((b.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < b.size(); i += 3) {
    const unsigned x = (b[i] << 16) | (b[i + 1] << 8) | b[i + 2];
    s += abc[x >> 18];
    s += abc[(x >> 12) & 63];
    s += abc[(x >> 6) & 63];
    s += abc[x & 63];
  }
  if (i + 1 == b.size()) {
    const unsigned x = b[i] << 16;
    s += abc[x >> 18];
    s += abc[(x >> 12) & 63];
    s += "==";
  } else if (i + 2 == b.size()) {
    const unsigned x = (b[i] << 16) | (b[i + 1] << 8);
    s += abc[x >> 18];
    s += abc[(x >> 12) & 63];
    s += abc[(x >> 6) & 63];
    s += '=';
  }
  return s;
}

static void put_u32(std::string& s, std::uint32_t x) {
  for (int i = 0; i < 4; ++i) s += static_cast<char>((x >> (8 * i)) & 0xff);
}

// GLB: 12-byte header, JSON chunk (space padded), BIN chunk (zero padded); little endian.
std::string gltf_detail::glb(std::string js, const std::vector<unsigned char>& bin) {
  while (js.size() % 4) js += ' ';
  const size_t bin_padded = (bin.size() + 3) / 4 * 4;
  const size_t total = 12 + 8 + js.size() + (bin.empty() ? 0 : 8 + bin_padded);
  if (total > std::numeric_limits<std::uint32_t>::max())
    throw ResourceLimit("glTF: the GLB would exceed 4 GiB");
  std::string s;
  s.reserve(total);
  put_u32(s, 0x46546C67u);  // "glTF"
  put_u32(s, 2);
  put_u32(s, static_cast<std::uint32_t>(total));
  put_u32(s, static_cast<std::uint32_t>(js.size()));
  put_u32(s, 0x4E4F534Au);  // "JSON"
  s += js;
  if (!bin.empty()) {
    put_u32(s, static_cast<std::uint32_t>(bin_padded));
    put_u32(s, 0x004E4942u);  // "BIN\0"
    s.append(reinterpret_cast<const char*>(bin.data()), bin.size());
    s.append(bin_padded - bin.size(), '\0');
  }
  return s;
}

double gltf_detail::quantise_row(const double* w, int k, int scale, std::vector<int>& q) {
  double sum = 0.0;
  for (int s = 0; s < k; ++s) sum += w[s];
  std::vector<double> rem(k);
  long total = 0;
  for (int s = 0; s < k; ++s) {
    const double t = w[s] / sum * scale;
    q[s] = static_cast<int>(std::floor(t));
    rem[s] = t - q[s];
    total += q[s];
  }
  std::vector<int> order(k);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return rem[a] > rem[b]; });
  // sum t = scale up to rounding, so the deficit is in [0, k): it goes to the largest
  // remainders.
  for (long d = scale - total, i = 0; d > 0; --d, ++i) ++q[order[i % k]];
  double err = 0.0;
  for (int s = 0; s < k; ++s) err = std::max(err, std::abs(w[s] / sum - double(q[s]) / scale));
  return err;
}

BoundarySurface boundary_surface(const Eigen::MatrixXi& T) {
  BoundarySurface s;
  const Eigen::MatrixXi F = boundary_faces(T);
  const int nv = F.size() ? F.maxCoeff() + 1 : 0;
  std::vector<int> map(nv, -1);
  for (Eigen::Index i = 0; i < F.size(); ++i) map[F.data()[i]] = 0;
  int u = 0;
  for (int v = 0; v < nv; ++v)
    if (map[v] == 0) map[v] = u++;
  s.vertices.resize(u);
  for (int v = 0; v < nv; ++v)
    if (map[v] >= 0) s.vertices[map[v]] = v;
  s.F.resize(F.rows(), 3);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int c = 0; c < 3; ++c) s.F(f, c) = map[F(f, c)];
  return s;
}

GltfExportReport write_gltf_skin(const std::string& path, const Eigen::MatrixXd& V,
                                 const Eigen::MatrixXi& F, const Eigen::MatrixXd& W,
                                 const Handles& H, const GltfExportOptions& opt) {
  namespace fs = std::filesystem;
  const std::string ext = ext_lower(path);
  if (ext != ".glb" && ext != ".gltf")
    throw InvalidInput(path + ": unknown glTF extension '" + ext + "' (use .glb or .gltf)");
  const bool binary = ext == ".glb";
  if (opt.influences != 4 && opt.influences != 8)
    throw InvalidInput(path + ": influences must be 4 or 8, got " + std::to_string(opt.influences));
  const int nv = static_cast<int>(V.rows()), nf = static_cast<int>(F.rows());
  const int m = H.num_weights(), np = static_cast<int>(H.P.size());
  const int nb = static_cast<int>(H.BE.rows());
  if (V.cols() != 2 && V.cols() != 3)
    throw InvalidInput(path + ": V must have 2 or 3 columns, has " + std::to_string(V.cols()));
  if (nv == 0 || nf == 0) throw InvalidInput(path + ": the mesh has no vertices or no triangles");
  if (F.cols() != 3)
    throw InvalidInput(path + ": F must have 3 columns, has " + std::to_string(F.cols()));
  if (F.minCoeff() < 0 || F.maxCoeff() >= nv)
    throw InvalidInput(path + ": a triangle index is out of range [0, " + std::to_string(nv) + ")");
  if (W.rows() != nv || W.cols() != m)
    throw InvalidInput(path + ": W is " + std::to_string(W.rows()) + " x " +
                       std::to_string(W.cols()) + " but the mesh has " + std::to_string(nv) +
                       " vertices and the rig " + std::to_string(m) + " weight functions");
  if (m < 1 || m > 65534)
    throw InvalidInput(path + ": the rig must have 1 to 65,534 weight functions, has " +
                       std::to_string(m));
  if (H.C.cols() != 2 && H.C.cols() != 3)
    throw InvalidInput(path + ": handle positions must have 2 or 3 columns");
  const int nc = static_cast<int>(H.C.rows());
  for (int j = 0; j < np; ++j)
    if (H.P[j] < 0 || H.P[j] >= nc)
      throw InvalidInput(path + ": point handle " + std::to_string(j) + " indexes no position");
  if (H.BE.size() && (H.BE.cols() != 2 || H.BE.minCoeff() < 0 || H.BE.maxCoeff() >= nc))
    throw InvalidInput(path + ": a bone indexes no joint position");
  if (!binary && !opt.bin_name.empty() &&
      (fs::path(opt.bin_name).filename().string() != opt.bin_name || opt.bin_name == "." ||
       opt.bin_name == ".."))
    throw InvalidInput(path + ": the side buffer name '" + opt.bin_name +
                       "' must be a plain file name");

  // Bone hierarchy: the parent of bone i is the first bone whose child joint is i's parent
  // joint; a walk longer than #BE up the parents means a loop.
  std::vector<int> parent(nb, -1);
  for (int i = 0; i < nb; ++i)
    for (int b = 0; b < nb; ++b)
      if (b != i && H.BE(b, 1) == H.BE(i, 0)) {
        parent[i] = b;
        break;
      }
  for (int i = 0; i < nb; ++i) {
    int b = i, steps = 0;
    while (parent[b] >= 0 && steps <= nb) b = parent[b], ++steps;
    if (steps > nb)
      throw InvalidInput(path + ": bone " + std::to_string(i) + " (" + node_name(H, np + i) +
                         ") is on a loop of bones");
  }

  // Animations: sizes, times, rotations.
  for (size_t a = 0; a < opt.animations.size(); ++a) {
    const GltfAnimation& an = opt.animations[a];
    const std::string where = path + ": animation '" + an.name + "'";
    if (nb == 0) throw InvalidInput(where + ": the rig has no bones to animate");
    if (an.times.empty() || an.times.size() != an.rotations.size())
      throw InvalidInput(where + ": needs as many key times as keys, at least one");
    for (size_t q = 0; q < an.times.size(); ++q) {
      const float t = static_cast<float>(an.times[q]);
      if (!std::isfinite(t) || t < 0.0f || (q > 0 && !(t > static_cast<float>(an.times[q - 1]))))
        throw InvalidInput(where + ": key " + std::to_string(q) +
                           " time must be finite, >= 0 and after the previous key");
      if (static_cast<int>(an.rotations[q].size()) != nb)
        throw InvalidInput(where + ": key " + std::to_string(q) + " has " +
                           std::to_string(an.rotations[q].size()) + " rotations for " +
                           std::to_string(nb) + " bones");
      for (int i = 0; i < nb; ++i) {
        const double n = an.rotations[q][i].norm();
        if (!std::isfinite(n) || n < 1e-12)
          throw InvalidInput(where + ": key " + std::to_string(q) + ", bone " + std::to_string(i) +
                             ": not a rotation (zero or non-finite)");
      }
    }
  }

  const int joints = m + 1;  // the root, then the weight functions
  const int k = opt.influences, sets = k / 4;
  TopK top;
  try {
    top = truncate_top_k(W, k);
  } catch (const InvalidInput& e) {
    throw InvalidInput(path + ": " + e.what());
  }

  GltfExportReport rep;
  rep.vertices = nv;
  rep.triangles = nf;
  rep.joints = joints;
  rep.influence_sets = sets;
  rep.max_deviation = top.max_deviation;

  BufferBuilder buf;

  // POSITION (float, exact min/max of the stored values) and NORMAL (area weighted).
  std::vector<float> pos(3 * size_t(nv), 0.0f), nrm(3 * size_t(nv));
  std::array<float, 3> lo, hi;
  lo.fill(std::numeric_limits<float>::infinity());
  hi.fill(-std::numeric_limits<float>::infinity());
  for (int v = 0; v < nv; ++v)
    for (int c = 0; c < V.cols(); ++c) {
      const float x = static_cast<float>(V(v, c));
      if (!std::isfinite(x))
        throw InvalidInput(path + ": vertex " + std::to_string(v) + " is not finite (as float)");
      pos[3 * size_t(v) + c] = x;
    }
  for (int v = 0; v < nv; ++v)
    for (int c = 0; c < 3; ++c) {
      lo[c] = std::min(lo[c], pos[3 * size_t(v) + c]);
      hi[c] = std::max(hi[c], pos[3 * size_t(v) + c]);
    }
  {
    std::vector<Eigen::Vector3d> acc(nv, Eigen::Vector3d::Zero());
    auto p = [&](int v) {
      return Eigen::Vector3d(pos[3 * size_t(v)], pos[3 * size_t(v) + 1], pos[3 * size_t(v) + 2]);
    };
    for (int f = 0; f < nf; ++f) {
      const Eigen::Vector3d n = (p(F(f, 1)) - p(F(f, 0))).cross(p(F(f, 2)) - p(F(f, 0)));
      for (int c = 0; c < 3; ++c) acc[F(f, c)] += n;
    }
    for (int v = 0; v < nv; ++v) {
      const double len = acc[v].norm();
      // A vertex on no (or only degenerate) triangles gets +z: glTF normals must be unit.
      const Eigen::Vector3d n =
          len > 0.0 ? Eigen::Vector3d(acc[v] / len) : Eigen::Vector3d::UnitZ();
      for (int c = 0; c < 3; ++c) nrm[3 * size_t(v) + c] = static_cast<float>(n[c]);
    }
  }
  json attributes;
  attributes["POSITION"] =
      buf.add_accessor(pos, kFloat, "VEC3", nv, kArrayBuffer, false,
                       json::array({lo[0], lo[1], lo[2]}), json::array({hi[0], hi[1], hi[2]}));
  attributes["NORMAL"] = buf.add_accessor(nrm, kFloat, "VEC3", nv, kArrayBuffer);

  // JOINTS_n / WEIGHTS_n.
  const int scale = opt.weight_type == GltfWeightType::u8 ? 255 : 65535;
  std::vector<int> jq(size_t(nv) * k), wq(size_t(nv) * k);
  {
    std::vector<int> q(k);
    std::vector<double> w(k);
    for (int v = 0; v < nv; ++v) {
      for (int s = 0; s < k; ++s) w[s] = top.J(v, s) >= 0 ? top.W(v, s) : 0.0;
      rep.max_quantisation =
          std::max(rep.max_quantisation, gltf_detail::quantise_row(w.data(), k, scale, q));
      for (int s = 0; s < k; ++s) {
        wq[size_t(v) * k + s] = q[s];
        jq[size_t(v) * k + s] = q[s] > 0 ? 1 + top.J(v, s) : 0;
      }
    }
  }
  for (int set = 0; set < sets; ++set) {
    const std::string js = "JOINTS_" + std::to_string(set), ws = "WEIGHTS_" + std::to_string(set);
    auto slice = [&](const std::vector<int>& src, auto type_tag) {
      using T = decltype(type_tag);
      std::vector<T> out(size_t(nv) * 4);
      for (int v = 0; v < nv; ++v)
        for (int s = 0; s < 4; ++s)
          out[size_t(v) * 4 + s] = static_cast<T>(src[size_t(v) * k + set * 4 + s]);
      return out;
    };
    if (joints <= 256)
      attributes[js] =
          buf.add_accessor(slice(jq, std::uint8_t{}), kUnsignedByte, "VEC4", nv, kArrayBuffer);
    else
      attributes[js] =
          buf.add_accessor(slice(jq, std::uint16_t{}), kUnsignedShort, "VEC4", nv, kArrayBuffer);
    if (scale == 255)
      attributes[ws] = buf.add_accessor(slice(wq, std::uint8_t{}), kUnsignedByte, "VEC4", nv,
                                        kArrayBuffer, true);
    else
      attributes[ws] = buf.add_accessor(slice(wq, std::uint16_t{}), kUnsignedShort, "VEC4", nv,
                                        kArrayBuffer, true);
  }

  // Indices: uint16 when every index fits below the primitive restart value 65535.
  int indices;
  if (nv <= 65535) {
    std::vector<std::uint16_t> idx(3 * size_t(nf));
    for (int f = 0; f < nf; ++f)
      for (int c = 0; c < 3; ++c) idx[3 * size_t(f) + c] = static_cast<std::uint16_t>(F(f, c));
    indices = buf.add_accessor(idx, kUnsignedShort, "SCALAR", 3 * nf, kElementArrayBuffer);
  } else {
    std::vector<std::uint32_t> idx(3 * size_t(nf));
    for (int f = 0; f < nf; ++f)
      for (int c = 0; c < 3; ++c) idx[3 * size_t(f) + c] = static_cast<std::uint32_t>(F(f, c));
    indices = buf.add_accessor(idx, kUnsignedInt, "SCALAR", 3 * nf, kElementArrayBuffer);
  }

  // Nodes: root, point handles, bones, mesh.
  json nodes = json::array();
  std::vector<Eigen::Vector3d> joint_pos(joints, Eigen::Vector3d::Zero());
  nodes.push_back({{"name", "root"}});
  std::vector<std::vector<int>> children(joints);
  for (int j = 0; j < np; ++j) {
    joint_pos[1 + j] = pos3(H.C, H.P[j]);
    json n = {{"name", node_name(H, j)}};
    if (!joint_pos[1 + j].isZero(0)) n["translation"] = vec(joint_pos[1 + j]);
    nodes.push_back(std::move(n));
    children[0].push_back(1 + j);
  }
  for (int i = 0; i < nb; ++i) {
    const int node = 1 + np + i;
    joint_pos[node] = pos3(H.C, H.BE(i, 0));
    const Eigen::Vector3d rel =
        parent[i] >= 0 ? Eigen::Vector3d(joint_pos[node] - pos3(H.C, H.BE(parent[i], 0)))
                       : joint_pos[node];
    json n = {{"name", node_name(H, np + i)}};
    if (!rel.isZero(0)) n["translation"] = vec(rel);
    nodes.push_back(std::move(n));
    children[parent[i] >= 0 ? 1 + np + parent[i] : 0].push_back(node);
  }
  for (int j = 0; j < joints; ++j)
    if (!children[j].empty()) nodes[j]["children"] = children[j];
  const int mesh_node = joints;
  nodes.push_back({{"name", opt.mesh_name}, {"mesh", 0}, {"skin", 0}});

  // Inverse bind matrices: the joints' rest globals are pure translations.
  std::vector<float> ibm(16 * size_t(joints), 0.0f);
  for (int j = 0; j < joints; ++j) {
    float* M = &ibm[16 * size_t(j)];
    M[0] = M[5] = M[10] = M[15] = 1.0f;
    for (int c = 0; c < 3; ++c) M[12 + c] = static_cast<float>(-joint_pos[j][c]);
  }
  const int ibm_acc = buf.add_accessor(ibm, kFloat, "MAT4", joints, 0);
  std::vector<int> joint_list(joints);
  std::iota(joint_list.begin(), joint_list.end(), 0);

  json gltf;
  gltf["asset"] = {{"version", "2.0"}, {"generator", "bbw export"}};
  gltf["scene"] = 0;
  gltf["scenes"] = json::array({{{"nodes", {0, mesh_node}}}});
  gltf["nodes"] = std::move(nodes);
  json prim = {{"attributes", attributes}, {"indices", indices}, {"mode", 4}};
  gltf["meshes"] = json::array({{{"name", opt.mesh_name}, {"primitives", json::array({prim})}}});
  gltf["skins"] = json::array({{{"name", "rig"},
                                {"inverseBindMatrices", ibm_acc},
                                {"skeleton", 0},
                                {"joints", joint_list}}});

  // Animations: one shared time accessor, one rotation sampler and channel per bone.
  if (!opt.animations.empty()) {
    json anims = json::array();
    for (const GltfAnimation& an : opt.animations) {
      const int nk = static_cast<int>(an.times.size());
      std::vector<float> t(nk);
      for (int q = 0; q < nk; ++q) t[q] = static_cast<float>(an.times[q]);
      const int input = buf.add_accessor(t, kFloat, "SCALAR", nk, 0, false,
                                         json::array({t.front()}), json::array({t.back()}));
      json samplers = json::array(), channels = json::array();
      for (int i = 0; i < nb; ++i) {
        std::vector<float> r(4 * size_t(nk));
        for (int q = 0; q < nk; ++q) {
          const Eigen::Quaterniond u = an.rotations[q][i].normalized();
          const float xyzw[4] = {float(u.x()), float(u.y()), float(u.z()), float(u.w())};
          std::memcpy(&r[4 * size_t(q)], xyzw, sizeof xyzw);
        }
        const int output = buf.add_accessor(r, kFloat, "VEC4", nk, 0);
        samplers.push_back({{"input", input}, {"output", output}, {"interpolation", "LINEAR"}});
        channels.push_back(
            {{"sampler", i}, {"target", {{"node", 1 + np + i}, {"path", "rotation"}}}});
      }
      anims.push_back({{"name", an.name}, {"samplers", samplers}, {"channels", channels}});
    }
    gltf["animations"] = std::move(anims);
  }

  buf.pad_to(4);
  gltf["accessors"] = std::move(buf.accessors());
  gltf["bufferViews"] = std::move(buf.views());
  json buffer = {{"byteLength", buf.bin().size()}};
  const fs::path out(path);
  const std::string bin_path =
      opt.bin_name.empty() || binary ? std::string() : (out.parent_path() / opt.bin_name).string();
  if (!binary)
    buffer["uri"] = bin_path.empty()
                        ? "data:application/octet-stream;base64," + gltf_detail::base64(buf.bin())
                        : opt.bin_name;
  gltf["buffers"] = json::array({buffer});

  if (binary) {
    write_file_atomic(path, gltf_detail::glb(gltf.dump(), buf.bin()));
    rep.files = {path};
    return rep;
  }
  if (!bin_path.empty()) {
    std::error_code ec;
    if (fs::exists(bin_path, ec) && fs::exists(path, ec) && fs::equivalent(bin_path, path, ec))
      throw InvalidInput(path + ": the side buffer would overwrite the output");
    write_file_atomic(bin_path, std::string(buf.bin().begin(), buf.bin().end()));
    try {
      write_file_atomic(path, gltf.dump(1) + "\n");
    } catch (...) {
      fs::remove(bin_path, ec);
      throw;
    }
    rep.files = {path, bin_path};
    return rep;
  }
  write_file_atomic(path, gltf.dump(1) + "\n");
  rep.files = {path};
  return rep;
}

}  // namespace bbw
