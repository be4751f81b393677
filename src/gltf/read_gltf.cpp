// Reads back a skinned glTF with TinyGLTF (Debian's shared libtinygltf): an implementation
// independent of our writer, so a round trip checks the file, not just our own encoding.
#include <tiny_gltf.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include "bbw/error.hpp"
#include "bbw/gltf.hpp"

namespace bbw {

namespace {

int components(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR:
      return 1;
    case TINYGLTF_TYPE_VEC2:
      return 2;
    case TINYGLTF_TYPE_VEC3:
      return 3;
    case TINYGLTF_TYPE_VEC4:
      return 4;
    case TINYGLTF_TYPE_MAT4:
      return 16;
    default:
      return 0;
  }
}

int component_bytes(int ct) {
  switch (ct) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      return 2;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
      return 4;
    default:
      return 0;
  }
}

// An accessor's raw components, as stored (integers unnormalised), count by ncomp.
struct Raw {
  int count = 0, ncomp = 0, component_type = 0;
  std::vector<double> values;
  double at(int i, int c) const { return values[size_t(i) * ncomp + c]; }
};

Raw read_accessor(const std::string& path, const tinygltf::Model& m, int index) {
  auto fail = [&](const std::string& why) {
    throw ParseError(path, 0, "accessor " + std::to_string(index) + ": " + why);
  };
  if (index < 0 || index >= static_cast<int>(m.accessors.size())) fail("does not exist");
  const tinygltf::Accessor& a = m.accessors[index];
  if (a.sparse.isSparse) fail("sparse accessors are not supported");
  if (a.bufferView < 0 || a.bufferView >= static_cast<int>(m.bufferViews.size()))
    fail("has no buffer view");
  const tinygltf::BufferView& bv = m.bufferViews[a.bufferView];
  if (bv.buffer < 0 || bv.buffer >= static_cast<int>(m.buffers.size())) fail("has no buffer");
  const std::vector<unsigned char>& data = m.buffers[bv.buffer].data;
  Raw r;
  r.count = static_cast<int>(a.count);
  r.ncomp = components(a.type);
  r.component_type = a.componentType;
  const int cb = component_bytes(a.componentType);
  if (!r.ncomp || !cb) fail("unsupported type");
  const size_t elem = size_t(cb) * r.ncomp;
  const size_t stride = bv.byteStride ? bv.byteStride : elem;
  const size_t start = bv.byteOffset + a.byteOffset;
  if (r.count > 0 && (start + stride * (r.count - 1) + elem > bv.byteOffset + bv.byteLength ||
                      bv.byteOffset + bv.byteLength > data.size()))
    fail("runs past its buffer");
  r.values.resize(size_t(r.count) * r.ncomp);
  for (int i = 0; i < r.count; ++i)
    for (int c = 0; c < r.ncomp; ++c) {
      const unsigned char* p = data.data() + start + stride * i + size_t(cb) * c;
      double v = 0.0;
      switch (a.componentType) {
        case TINYGLTF_COMPONENT_TYPE_BYTE:
          v = *reinterpret_cast<const signed char*>(p);
          break;
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
          v = *p;
          break;
        case TINYGLTF_COMPONENT_TYPE_SHORT: {
          std::int16_t x;
          std::memcpy(&x, p, 2);
          v = x;
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
          std::uint16_t x;
          std::memcpy(&x, p, 2);
          v = x;
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
          std::uint32_t x;
          std::memcpy(&x, p, 4);
          v = x;
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_FLOAT: {
          float x;
          std::memcpy(&x, p, 4);
          v = x;
          break;
        }
      }
      r.values[size_t(i) * r.ncomp + c] = v;
    }
  return r;
}

Eigen::Matrix4d local_transform(const tinygltf::Node& n) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  if (n.matrix.size() == 16) {
    for (int i = 0; i < 16; ++i) M(i % 4, i / 4) = n.matrix[i];
    return M;
  }
  Eigen::Affine3d A = Eigen::Affine3d::Identity();
  if (n.translation.size() == 3)
    A.translate(Eigen::Vector3d(n.translation[0], n.translation[1], n.translation[2]));
  if (n.rotation.size() == 4)
    A.rotate(Eigen::Quaterniond(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]));
  if (n.scale.size() == 3) A.scale(Eigen::Vector3d(n.scale[0], n.scale[1], n.scale[2]));
  return A.matrix();
}

}  // namespace

Eigen::MatrixXd GltfSkin::dense_weights(int columns, int offset) const {
  Eigen::MatrixXd D = Eigen::MatrixXd::Zero(W.rows(), columns);
  for (Eigen::Index v = 0; v < W.rows(); ++v)
    for (Eigen::Index s = 0; s < W.cols(); ++s) {
      const int c = J(v, s) - offset;
      if (W(v, s) != 0.0 && c >= 0 && c < columns) D(v, c) += W(v, s);
    }
  return D;
}

GltfSkin read_gltf_skin(const std::string& path) {
  tinygltf::TinyGLTF loader;
  tinygltf::Model m;
  std::string err, warn;
  std::string lower = path;
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  const bool glb = lower.size() >= 4 && lower.compare(lower.size() - 4, 4, ".glb") == 0;
  const bool ok = glb ? loader.LoadBinaryFromFile(&m, &err, &warn, path)
                      : loader.LoadASCIIFromFile(&m, &err, &warn, path);
  if (!ok) throw ParseError(path, 0, "TinyGLTF: " + (err.empty() ? warn : err));

  int node_index = -1;
  for (size_t i = 0; i < m.nodes.size() && node_index < 0; ++i)
    if (m.nodes[i].skin >= 0 && m.nodes[i].mesh >= 0) node_index = static_cast<int>(i);
  if (node_index < 0) throw ParseError(path, 0, "no node with a skinned mesh");
  const tinygltf::Node& node = m.nodes[node_index];
  if (node.skin >= static_cast<int>(m.skins.size()) ||
      node.mesh >= static_cast<int>(m.meshes.size()))
    throw ParseError(path, 0, "node " + std::to_string(node_index) + ": bad mesh or skin index");
  const tinygltf::Mesh& mesh = m.meshes[node.mesh];
  const tinygltf::Skin& skin = m.skins[node.skin];
  if (mesh.primitives.empty()) throw ParseError(path, 0, "mesh without primitives");
  const tinygltf::Primitive& prim = mesh.primitives[0];
  if (prim.mode != TINYGLTF_MODE_TRIANGLES) throw ParseError(path, 0, "not a triangle mesh");
  auto attribute = [&](const std::string& name) {
    const auto it = prim.attributes.find(name);
    return it == prim.attributes.end() ? -1 : it->second;
  };

  GltfSkin s;
  const Raw P = read_accessor(path, m, attribute("POSITION"));
  if (P.ncomp != 3) throw ParseError(path, 0, "POSITION is not VEC3");
  s.V.resize(P.count, 3);
  for (int i = 0; i < P.count; ++i)
    for (int c = 0; c < 3; ++c) s.V(i, c) = static_cast<float>(P.at(i, c));
  if (attribute("NORMAL") >= 0) {
    const Raw N = read_accessor(path, m, attribute("NORMAL"));
    s.N.resize(N.count, 3);
    for (int i = 0; i < N.count; ++i)
      for (int c = 0; c < 3; ++c) s.N(i, c) = static_cast<float>(N.at(i, c));
  }
  const Raw I = read_accessor(path, m, prim.indices);
  s.F.resize(I.count / 3, 3);
  for (int f = 0; f < I.count / 3; ++f)
    for (int c = 0; c < 3; ++c) s.F(f, c) = static_cast<int>(I.at(3 * f + c, 0));

  int sets = 0;
  while (attribute("JOINTS_" + std::to_string(sets)) >= 0) ++sets;
  if (sets == 0) throw ParseError(path, 0, "the mesh has no JOINTS_0");
  s.J.resize(P.count, 4 * sets);
  s.Wq.resize(P.count, 4 * sets);
  s.W.resize(P.count, 4 * sets);
  for (int set = 0; set < sets; ++set) {
    const Raw Jr = read_accessor(path, m, attribute("JOINTS_" + std::to_string(set)));
    const Raw Wr = read_accessor(path, m, attribute("WEIGHTS_" + std::to_string(set)));
    if (Jr.count != P.count || Wr.count != P.count || Jr.ncomp != 4 || Wr.ncomp != 4)
      throw ParseError(path, 0, "JOINTS/WEIGHTS sizes differ from POSITION");
    const int scale = Wr.component_type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE    ? 255
                      : Wr.component_type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT ? 65535
                                                                                    : 1;
    if (set > 0 && scale != s.weight_scale)
      throw ParseError(path, 0, "WEIGHTS sets have different component types");
    s.weight_scale = scale;
    for (int v = 0; v < P.count; ++v)
      for (int c = 0; c < 4; ++c) {
        s.J(v, 4 * set + c) = static_cast<int>(Jr.at(v, c));
        s.Wq(v, 4 * set + c) = scale == 1 ? 0 : static_cast<int>(Wr.at(v, c));
        s.W(v, 4 * set + c) = Wr.at(v, c) / scale;
      }
  }

  // Joints: names, inverse bind matrices, rest globals from the node hierarchy.
  std::vector<int> parent(m.nodes.size(), -1);
  for (size_t i = 0; i < m.nodes.size(); ++i)
    for (int c : m.nodes[i].children)
      if (c >= 0 && c < static_cast<int>(m.nodes.size())) parent[c] = static_cast<int>(i);
  std::function<Eigen::Matrix4d(int, int)> global = [&](int n, int depth) -> Eigen::Matrix4d {
    if (depth > static_cast<int>(m.nodes.size())) throw ParseError(path, 0, "node loop");
    const Eigen::Matrix4d L = local_transform(m.nodes[n]);
    return parent[n] < 0 ? L : Eigen::Matrix4d(global(parent[n], depth + 1) * L);
  };
  const Raw B = read_accessor(path, m, skin.inverseBindMatrices);
  if (B.ncomp != 16 || B.count != static_cast<int>(skin.joints.size()))
    throw ParseError(path, 0, "inverse bind matrices do not match the joints");
  std::vector<int> joint_of_node(m.nodes.size(), -1);
  for (size_t j = 0; j < skin.joints.size(); ++j) {
    const int n = skin.joints[j];
    if (n < 0 || n >= static_cast<int>(m.nodes.size()))
      throw ParseError(path, 0, "skin joint " + std::to_string(j) + " is not a node");
    joint_of_node[n] = static_cast<int>(j);
    s.joint_names.push_back(m.nodes[n].name);
    Eigen::Matrix4f M;
    for (int i = 0; i < 16; ++i) M(i % 4, i / 4) = static_cast<float>(B.at(static_cast<int>(j), i));
    s.inverse_bind.push_back(M);
    s.rest_global.push_back(global(n, 0));
  }

  for (const tinygltf::Animation& an : m.animations) {
    std::vector<GltfSkinChannel> channels;
    for (const tinygltf::AnimationChannel& ch : an.channels) {
      if (ch.target_path != "rotation" || ch.target_node < 0 ||
          ch.target_node >= static_cast<int>(m.nodes.size()) || ch.sampler < 0 ||
          ch.sampler >= static_cast<int>(an.samplers.size()))
        continue;
      const tinygltf::AnimationSampler& sm = an.samplers[ch.sampler];
      if (sm.interpolation != "LINEAR") continue;
      GltfSkinChannel c;
      c.joint = joint_of_node[ch.target_node];
      const Raw T = read_accessor(path, m, sm.input);
      const Raw R = read_accessor(path, m, sm.output);
      if (R.ncomp != 4 || R.count != T.count)
        throw ParseError(path, 0, "animation '" + an.name + "': rotation keys do not match times");
      for (int q = 0; q < T.count; ++q) {
        c.times.push_back(static_cast<float>(T.at(q, 0)));
        c.rotations.emplace_back(static_cast<float>(R.at(q, 3)), static_cast<float>(R.at(q, 0)),
                                 static_cast<float>(R.at(q, 1)), static_cast<float>(R.at(q, 2)));
      }
      channels.push_back(std::move(c));
    }
    s.animations.push_back(std::move(channels));
  }
  return s;
}

}  // namespace bbw
