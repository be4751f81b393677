// Transforms of handles: per-handle affine transforms, skeleton forward kinematics, BVH
// motion, and automatic rotations at point handles from pseudo-edges.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "bbw/handles.hpp"

namespace bbw {

// One transform per weight function (the columns of W, handle order: point handles then
// bones), acting on rest positions: x' = A x. 2D rigs use the x-y part (rotations about z).
using Pose = std::vector<Eigen::Affine3d>;

// Forward kinematics (libigl's convention, tutorial 403): dQ holds one rotation per bone,
// relative to its parent bone, applied about the bone's rest parent joint; the result has
// one transform per weight function (point handles keep the identity, or follow the bone
// they are attached to when `follow` says so in the handle file). Bones form forests
// through shared joints (a bone's parent is the bone whose child joint is its parent joint).
Pose forward_kinematics(const Handles& H, const std::vector<Eigen::Quaterniond>& dQ);

// A BVH motion file: joint names, hierarchy, rest offsets and per-frame channels.
struct Motion {
  std::vector<std::string> joints;  // in file order
  std::vector<int> parent;          // -1 for the root
  Eigen::MatrixXd offsets;          // #joints by 3 rest offsets from the parent
  double frame_time = 0.0;          // seconds per frame
  // Per frame and joint: the local rotation (from the channels, in their order) and, for
  // joints with position channels, the local translation.
  std::vector<std::vector<Eigen::Quaterniond>> rotations;
  std::vector<std::vector<Eigen::Vector3d>> translations;
};
Motion read_bvh(const std::string& path);

// The per-bone relative rotations of frame f of motion M, matched to the bones of H by
// name (a bone is named by H.names; a BVH joint drives the bone whose parent joint it is).
// Throws InvalidInput naming the bone when a bone matches no joint.
std::vector<Eigen::Quaterniond> motion_frame_rotations(const Handles& H, const Motion& M, int f);

}  // namespace bbw
