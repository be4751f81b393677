// glTF 2.0 export of a skinned mesh (and a small reader of what it writes): the rest mesh,
// its handles as a skeleton of joint nodes, inverse bind matrices, truncated and quantised
// per-vertex influences, and optional keyframed bone rotations.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "bbw/handles.hpp"

namespace bbw {

// How WEIGHTS_n are stored: normalized unsigned bytes (steps of 1/255) or unsigned shorts
// (steps of 1/65535). The integer weights of a vertex always sum to exactly 255 or 65535.
enum class GltfWeightType { u8, u16 };

// Keyframed bone rotations, in forward_kinematics' convention (include/bbw/pose.hpp): key q
// holds, per bone (rows of H.BE), its rotation relative to its parent bone, about its rest
// parent joint. Written as LINEAR rotation channels of the bone nodes (point handles and
// the root are not animated).
//   times      #keys seconds, >= 0 and strictly increasing
//   rotations  #keys by #BE unit quaternions (normalised on output; a zero one throws)
struct GltfAnimation {
  std::string name = "animation";
  std::vector<double> times;
  std::vector<std::vector<Eigen::Quaterniond>> rotations;
};

struct GltfExportOptions {
  int influences = 4;  // 4 (JOINTS_0/WEIGHTS_0) or 8 (also JOINTS_1/WEIGHTS_1)
  GltfWeightType weight_type = GltfWeightType::u16;
  // .gltf only: empty embeds the buffer as a base64 data URI; otherwise the buffer goes to
  // a side file of this name (a plain file name) in the output's folder.
  std::string bin_name;
  std::vector<GltfAnimation> animations;
  std::string mesh_name = "mesh";
};

// What was written.
struct GltfExportReport {
  int vertices = 0;
  int triangles = 0;
  int joints = 0;                  // skin joints: the root plus one per weight function
  int influence_sets = 0;          // 1 or 2 (JOINTS_n/WEIGHTS_n pairs)
  double max_deviation = 0;        // of the top-k truncation from the full weights
  double max_quantisation = 0;     // max |truncated - stored| weight over all slots
  std::vector<std::string> files;  // the output, then the side .bin if any
};

// The layout of the exported file:
//   nodes    0: "root" (identity) — the skeleton root and skin joint 0; it carries no
//            weight: every padding (zero) weight slot points at it, as glTF requires of
//            zero weights, so no vertex ever repeats a joint.
//            1 .. #P: point handles (cage vertices included), children of the root,
//            translated to their positions; skin joint 1 + j for weight function j.
//            #P+1 .. #P+#BE: bones, one node per bone at its parent joint; a bone whose
//            parent joint is another bone's child joint is that bone's child node (the
//            translation is relative to the parent's joint), other bones are children of
//            the root. Skin joint 1 + #P + i for bone i (weight #P + i).
//            last: the mesh node (a scene root, no transform, as glTF requires of skinned
//            meshes).
//   skin     inverse bind matrices: the inverse of each joint's rest global transform
//            (translation by minus its joint position).
//   mesh     one triangle primitive: POSITION (float, with min/max), NORMAL (float,
//            area-weighted, unit), JOINTS_0 and WEIGHTS_0 (and _1 for 8 influences),
//            indices (uint16 or uint32). JOINTS are uint8 when there are at most 256 skin
//            joints, uint16 otherwise.
// Influences: truncate_top_k(W, influences) (include/bbw/skinning.hpp), then per vertex the
// weights are scaled to 255 / 65535 and rounded by largest remainder (floors, then +1 to
// the largest fractional parts, ties to the earlier slot), so the integers sum exactly;
// slots whose integer weight is 0 get joint 0.
//
//   V   #V by 3 (or 2: z = 0) rest positions
//   F   #F by 3 triangles, indices into V
//   W   #V by #W weights (columns: point handles, then bones); rows need a positive weight
//   H   handles with 3D (or 2D: z = 0) positions C; #W = H.num_weights()
// The format follows the extension of path: ".glb" (binary container, one buffer) or
// ".gltf" (JSON). Every file is written atomically. Throws InvalidInput naming path (and
// the vertex, bone or key) on bad input: sizes that disagree, influences not 4 or 8, an
// index out of range, a bone loop, more than 65,535 weight functions, bad animation keys.
GltfExportReport write_gltf_skin(const std::string& path, const Eigen::MatrixXd& V,
                                 const Eigen::MatrixXi& F, const Eigen::MatrixXd& W,
                                 const Handles& H, const GltfExportOptions& opt = {});

// The boundary surface of a tet mesh restricted to the vertices it uses:
//   vertices  #U ascending indices into the tet mesh's V (the vertices on the boundary)
//   F         #F by 3 boundary triangles (bbw::boundary_faces), indices into `vertices`
// so V(vertices, :), F and W(vertices, :) are the surface to export.
struct BoundarySurface {
  Eigen::VectorXi vertices;
  Eigen::MatrixXi F;
};
BoundarySurface boundary_surface(const Eigen::MatrixXi& T);

// A skinned glTF as read back (by TinyGLTF, an implementation independent of the writer):
// the first skinned primitive of the first node with a skin.
//   V, N        #V by 3 POSITION and NORMAL, as stored (float)
//   F           #F by 3 triangles
//   J           #V by 4s skin joint indices (s = 1 or 2 influence sets)
//   Wq          #V by 4s stored integer weights, W = Wq / weight_scale (255 or 65535)
//   joint_names #joints node names, in skin order
//   inverse_bind, rest_global  #joints 4x4 matrices: the skin's inverse bind matrices and
//               each joint's global transform in the nodes' rest TRS
//   animations  per animation, per channel: the target joint (skin index), key times and
//               rotations (LINEAR rotation channels only)
struct GltfSkinChannel {
  int joint = -1;
  std::vector<float> times;
  std::vector<Eigen::Quaternionf> rotations;
};
struct GltfSkin {
  Eigen::MatrixXf V, N;
  Eigen::MatrixXi F, J, Wq;
  Eigen::MatrixXd W;
  int weight_scale = 0;
  std::vector<std::string> joint_names;
  std::vector<Eigen::Matrix4f> inverse_bind;
  std::vector<Eigen::Matrix4d> rest_global;
  std::vector<std::vector<GltfSkinChannel>> animations;
  // The weights as a dense #V by columns matrix, column c holding skin joint c + offset
  // (offset 1 skips the root: the columns of the exported W).
  Eigen::MatrixXd dense_weights(int columns, int offset = 1) const;
};
// Throws ParseError naming path when the file cannot be read or has no skinned mesh.
GltfSkin read_gltf_skin(const std::string& path);

}  // namespace bbw
