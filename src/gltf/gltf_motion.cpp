// A glTF animation as bone rotations (include/bbw/gltf_motion.hpp): the channels, skin and
// inverse bind matrices from read_gltf_skin, the node hierarchy from TinyGLTF's model.
#include "bbw/gltf_motion.hpp"

#include <tiny_gltf.h>

#include <algorithm>
#include <functional>
#include <map>
#include <set>

#include "bbw/error.hpp"
#include "bbw/gltf.hpp"
#include "bbw/pose.hpp"

namespace bbw {

namespace {

// The rotation of a linear map (its polar factor: nodes and bind matrices may scale).
Eigen::Quaterniond rotation_of(const Eigen::Matrix3d& L) {
  Eigen::Matrix3d R, S;
  Eigen::Affine3d(Eigen::Affine3d::LinearMatrixType(L)).computeRotationScaling(&R, &S);
  return Eigen::Quaterniond(R).normalized();
}

// A node's rest rotation (its TRS rotation, or its matrix's polar factor).
Eigen::Quaterniond rest_rotation(const tinygltf::Node& n) {
  if (n.matrix.size() == 16) {
    Eigen::Matrix3d L;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) L(r, c) = n.matrix[static_cast<std::size_t>(c * 4 + r)];
    return rotation_of(L);
  }
  if (n.rotation.size() == 4)
    return Eigen::Quaterniond(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2])
        .normalized();
  return Eigen::Quaterniond::Identity();
}

// A channel's rotation at time t: slerp between the keys around t, held outside them.
Eigen::Quaterniond sample(const GltfSkinChannel& c, double t) {
  const auto& T = c.times;
  if (t <= T.front()) return c.rotations.front().cast<double>().normalized();
  if (t >= T.back()) return c.rotations.back().cast<double>().normalized();
  const std::size_t k = static_cast<std::size_t>(
      std::upper_bound(T.begin(), T.end(), static_cast<float>(t)) - T.begin());
  const double t0 = T[k - 1], t1 = T[k];
  const double u = t1 > t0 ? (t - t0) / (t1 - t0) : 0.0;
  return c.rotations[k - 1].cast<double>().normalized().slerp(
      u, c.rotations[k].cast<double>().normalized());
}

}  // namespace

BoneMotion read_gltf_bone_motion(const std::string& path, const Handles& H, int index) {
  const GltfSkin skin = read_gltf_skin(path);
  if (index < 0 || index >= static_cast<int>(skin.animations.size()))
    throw InvalidInput(path + ": no animation " + std::to_string(index) + " (it has " +
                       std::to_string(skin.animations.size()) + ")");
  // The node hierarchy, and the nodes of read_gltf_skin's skin (the first node's with a
  // skinned mesh).
  tinygltf::TinyGLTF loader;
  tinygltf::Model m;
  std::string err, warn;
  const bool glb = path.size() >= 4 && (path.compare(path.size() - 4, 4, ".glb") == 0 ||
                                        path.compare(path.size() - 4, 4, ".GLB") == 0);
  if (!(glb ? loader.LoadBinaryFromFile(&m, &err, &warn, path)
            : loader.LoadASCIIFromFile(&m, &err, &warn, path)))
    throw ParseError(path, 0, "TinyGLTF: " + (err.empty() ? warn : err));
  const int nn = static_cast<int>(m.nodes.size());
  std::vector<int> parent(static_cast<std::size_t>(nn), -1);
  for (int i = 0; i < nn; ++i)
    for (int c : m.nodes[static_cast<std::size_t>(i)].children)
      if (c >= 0 && c < nn) parent[static_cast<std::size_t>(c)] = i;
  const tinygltf::Skin* sk = nullptr;
  for (const tinygltf::Node& n : m.nodes)
    if (!sk && n.skin >= 0 && n.mesh >= 0 && n.skin < static_cast<int>(m.skins.size()))
      sk = &m.skins[static_cast<std::size_t>(n.skin)];
  if (!sk || sk->joints.size() != skin.joint_names.size())
    throw ParseError(path, 0, "the skin's joints do not match its nodes");
  const std::vector<int>& joint_node = sk->joints;

  // The channels (skin index -> channel).
  BoneMotion out;
  std::map<int, const GltfSkinChannel*> channel_of_node;
  std::set<double> times;
  int left_out = 0;
  for (const GltfSkinChannel& c : skin.animations[static_cast<std::size_t>(index)]) {
    if (c.joint < 0 || c.joint >= static_cast<int>(joint_node.size()) || c.times.empty()) {
      ++left_out;
      continue;
    }
    channel_of_node[joint_node[static_cast<std::size_t>(c.joint)]] = &c;
    times.insert(c.times.begin(), c.times.end());
  }
  if (channel_of_node.empty())
    throw InvalidInput(path + ": animation " + std::to_string(index) +
                       " has no LINEAR rotation channel on a skin joint");
  if (left_out > 0)
    out.notes.push_back(std::to_string(left_out) +
                        " rotation channel(s) on nodes that are no skin joint left out");

  // Bone i -> its skin joint, by name.
  const int np = static_cast<int>(H.P.size());
  const Eigen::Index nb = H.BE.rows();
  if (nb > 0 && static_cast<int>(H.names.size()) != H.num_weights())
    throw InvalidInput(path + ": the rig's bones have no names to match the file's joints");
  std::vector<int> joint_of_bone(static_cast<std::size_t>(nb), -1);
  for (Eigen::Index i = 0; i < nb; ++i) {
    const std::string& n = H.names[static_cast<std::size_t>(np + i)];
    const auto it = std::find(skin.joint_names.begin(), skin.joint_names.end(), n);
    if (it == skin.joint_names.end())
      throw InvalidInput(path + ": " + H.describe(static_cast<int>(np + i)) +
                         ": no joint of that name in the file");
    joint_of_bone[static_cast<std::size_t>(i)] = static_cast<int>(it - skin.joint_names.begin());
  }
  // Each bone's joint: the rotation of its bind (the inverse bind matrix's).
  std::vector<Eigen::Quaterniond> bind_inverse(joint_node.size());
  for (std::size_t k = 0; k < joint_node.size(); ++k)
    bind_inverse[k] = rotation_of(skin.inverse_bind[k].topLeftCorner<3, 3>().cast<double>());
  const Eigen::VectorXi parents = bone_parents(H);

  for (const double t : times) {
    // Global rotations at t: the animated local rotations, the others at rest.
    std::vector<Eigen::Quaterniond> global(static_cast<std::size_t>(nn));
    std::vector<char> done(static_cast<std::size_t>(nn), 0);
    std::function<Eigen::Quaterniond(int, int)> get = [&](int n, int depth) {
      if (depth > nn) throw ParseError(path, 0, "the node hierarchy has a loop");
      if (!done[static_cast<std::size_t>(n)]) {
        const auto c = channel_of_node.find(n);
        const Eigen::Quaterniond local = c != channel_of_node.end()
                                             ? sample(*c->second, t)
                                             : rest_rotation(m.nodes[static_cast<std::size_t>(n)]);
        const int p = parent[static_cast<std::size_t>(n)];
        global[static_cast<std::size_t>(n)] =
            p < 0 ? local : (get(p, depth + 1) * local).normalized();
        done[static_cast<std::size_t>(n)] = 1;
      }
      return global[static_cast<std::size_t>(n)];
    };
    // S_J: joint J's skinning rotation, global rotation times its bind's inverse.
    auto S = [&](int bone) {
      const int k = joint_of_bone[static_cast<std::size_t>(bone)];
      return (get(joint_node[static_cast<std::size_t>(k)], 0) *
              bind_inverse[static_cast<std::size_t>(k)])
          .normalized();
    };
    std::vector<Eigen::Quaterniond> dQ(static_cast<std::size_t>(nb));
    for (Eigen::Index i = 0; i < nb; ++i) {
      const int p = parents(i);
      dQ[static_cast<std::size_t>(i)] =
          p < 0 ? S(static_cast<int>(i)) : (S(p).conjugate() * S(static_cast<int>(i))).normalized();
    }
    out.times.push_back(t);
    out.rotations.push_back(std::move(dQ));
  }
  return out;
}

}  // namespace bbw
