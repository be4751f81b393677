// A glTF asset as read for rigging: its JSON (key order kept, so what we do not touch is
// written back as it was) and its buffers' bytes. Internal to src/gltf.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "bbw/gltf_rig.hpp"

namespace bbw {

struct GltfAsset {
  nlohmann::ordered_json json;
  std::vector<std::vector<unsigned char>> buffers;  // one per json["buffers"] entry
  bool glb = false;                                 // read from a .glb
  std::string dir;                                  // the input's folder (for relative URIs)
  std::vector<std::vector<int>> skin_joints;        // per skin: its joints as GltfRig indices
};

namespace gltf_detail {

// Loads a .glb or .gltf (by extension) with its buffers; throws ParseError naming path.
GltfAsset load_asset(const std::string& path);
// An accessor's elements as doubles (#count by #components), normalised integers mapped
// to [0, 1] / [-1, 1], sparse substitution applied. Throws ParseError naming path.
Eigen::MatrixXd read_accessor(const std::string& path, const GltfAsset& a, int index);
// The local transform of node n (matrix, or T * R * S).
Eigen::Matrix4d node_local(const nlohmann::ordered_json& node);

}  // namespace gltf_detail
}  // namespace bbw
