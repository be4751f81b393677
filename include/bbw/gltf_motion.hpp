// A glTF animation played on a rig's skeleton: its keyframed joint rotations as the bones'
// forward-kinematics rotations (include/bbw/pose.hpp), key by key.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "bbw/handles.hpp"

namespace bbw {

// One animation on the bones of a rig.
//   times      #keys seconds, strictly increasing: every rotation key of the animation
//   rotations  #keys by #BE unit quaternions: per key, bone i's rotation relative to its
//              parent bone about its rest parent joint (forward_kinematics' dQ)
//   notes      what was left out, in words (channels on nodes that drive no bone, ...)
struct BoneMotion {
  std::string name;
  std::vector<double> times;
  std::vector<std::vector<Eigen::Quaterniond>> rotations;
  std::vector<std::string> notes;
};

// Animation `index` of a skinned .glb / .gltf on the bones of H. Bone i (weight #P + i,
// named H.names[#P + i]) follows the skin joint of the same name. At each key time t the
// joints' rotation channels (LINEAR: slerp between keys; held before the first key and after
// the last) replace their nodes' rotations, the other nodes keep their rest rotations; with
// S_J the rotation of joint J's skinning transform G_J IBM_J (its global rotation relative
// to the bind pose; polar factors where nodes scale), dQ_i = S_K^-1 S_J where K is the joint of
// i's parent bone (bone_parents), and dQ_i = S_J for a root bone. The rig's rest pose is
// taken as the file's bind pose (true of what write_gltf_skin writes for H). Translation and
// scale channels are not read (said in notes). Throws ParseError naming the file when it
// cannot be read, InvalidInput naming it (and the bone) when it has no animation `index`,
// the animation has no LINEAR rotation channel on a skin joint, or a bone's name matches no
// joint (or H has no names).
BoneMotion read_gltf_bone_motion(const std::string& path, const Handles& H, int index = 0);

}  // namespace bbw
