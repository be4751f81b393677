// Transforms of handles: per-handle affine transforms (pose files), skeleton forward
// kinematics, BVH motion, and automatic rotations at point handles from pseudo-edges.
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

// The parent of each bone (#BE): the bone whose child joint is its parent joint (the first
// such bone), or -1 for a root; libigl's directed_edge_parents.
Eigen::VectorXi bone_parents(const Handles& H);

// Forward kinematics (libigl's convention, igl::forward_kinematics, tutorial 403): dQ holds
// one rotation per bone (#BE), relative to its parent bone, applied about the bone's rest
// parent joint r = C(BE(i,0)); dT (optional, #BE or empty) a translation of that joint in
// its parent's frame. Absolute rotation Q_i = Q_p dQ_i, and
//   root:  x' = dQ_i (x - r) + r + dT_i
//   child: x' = Q_i (x - r) + A_p (r + dT_i)      (A_p the parent's absolute transform)
// The result has one transform per weight function: point handles get the identity (pose
// them with a pose file or pseudo-edge rotations), bone i is entry #P + i. For a 2D rig
// (C with 2 columns) the rotations should be about z; dT's z is ignored.
// Throws InvalidInput when dQ / dT sizes differ from #BE or bones form a cycle.
Pose forward_kinematics(const Handles& H, const std::vector<Eigen::Quaterniond>& dQ);
Pose forward_kinematics(const Handles& H, const std::vector<Eigen::Quaterniond>& dQ,
                        const std::vector<Eigen::Vector3d>& dT);

// libigl's relative-rotation .dmat (e.g. hand-pose.dmat): 4 #BE values as one column (or a
// #BE by 4 matrix), quaternion (x, y, z, w) per bone in bone order. The quaternions are
// used as stored (not renormalised); ParseError when |q| differs from 1 by more than 1e-6
// or the count does not match #BE.
std::vector<Eigen::Quaterniond> read_bone_rotations(const std::string& path, const Handles& H);

// A pose file (JSON, docs/pose-files.md): per-handle translate / rotate / scale / matrix by
// handle index or name, pivots, optional forward kinematics for bones and automatic
// pseudo-edge rotations at point handles. Handles that the file does not name keep the
// identity (or follow their parent bone under "skeleton": "relative"). Throws ParseError
// naming the file (and line for JSON syntax) and the entry, e.g. an unknown handle name.
Pose read_pose(const std::string& path, const Handles& H);

// Automatic rotations at point handles (the paper, section 4.1): for point handle j (weight
// j < #P) with enabled[j] and pseudo-edge neighbours N(j), with rest centres c = C(P) and
// posed centres c' = T[k] c_k, the rotation R_j minimising
//   sum_{k in N(j)} |R (c_k - c_j) - (c'_k - c'_j)|^2      (Procrustes / Kabsch, det R = +1)
// replaces T[j] by x -> R_j (x - c_j) + c'_j (the fit uses the input T's translations only;
// all fits read the input pose, so the result does not depend on the handle order).
// Underdetermined cases: in 3D, when the rest vectors span a line (one neighbour, or all
// collinear) the rotation is the minimal one (smallest angle, axis a x b) taking the mean
// rest direction a onto the posed direction b (by 180 degrees about an axis perpendicular to
// a when they are opposite); in 2D one neighbour determines the rotation. A handle without
// pseudo-edges, or whose vectors are all zero, keeps its T[j]. enabled: #P flags (empty:
// all on). Bones are unchanged.
Pose pseudo_edge_rotations(const Handles& H, const Pose& T, const std::vector<bool>& enabled = {});

// A BVH motion file: joint names, hierarchy, rest offsets and per-frame channels.
struct Motion {
  std::vector<std::string> joints;  // in file order (End Sites are not joints)
  std::vector<int> parent;          // -1 for the root
  Eigen::MatrixXd offsets;          // #joints by 3 rest offsets from the parent
  double frame_time = 0.0;          // seconds per frame
  // Per frame and joint: the local rotation (from the channels, in their order: a channel
  // order Zrotation Xrotation Yrotation gives R = Rz Rx Ry, degrees) and the values of the
  // joint's position channels (zero for joints without them). A joint's local transform is
  // translate(offset + translation) * rotation.
  std::vector<std::vector<Eigen::Quaterniond>> rotations;
  std::vector<std::vector<Eigen::Vector3d>> translations;
  int num_frames() const { return static_cast<int>(rotations.size()); }
};
// Throws ParseError(path, line, reason) on malformed input.
Motion read_bvh(const std::string& path);

// The per-bone relative rotations of frame f of motion M, matched to the bones of H by
// name: bone i (weight #P + i, named H.names[#P + i]) is driven by the BVH joint of the same
// name (that joint's rotation turns the segment to its child). With G_J the joint's global
// rotation (product of local rotations from the root), dQ_i = G_K^-1 G_J where K drives the
// parent bone of i, and dQ_i = G_J for a root bone, so unmatched intermediate BVH joints are
// accounted for. Assumes the rig's rest pose is the BVH's zero-channel pose. Throws
// InvalidInput naming the bone when a bone matches no joint (or the rig has no names).
std::vector<Eigen::Quaterniond> motion_frame_rotations(const Handles& H, const Motion& M, int f);

// The full pose of frame f: forward_kinematics of motion_frame_rotations, with each root
// bone's joint displaced by its BVH joint's displacement from the zero-channel pose (root
// translation); point handles keep the identity.
Pose motion_frame_pose(const Handles& H, const Motion& M, int f);

}  // namespace bbw
