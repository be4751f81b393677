// Rigged glTF in, rigged glTF out: any valid glTF 2.0 (.glb / .gltf) with a skin is read
// as the parts and skeleton of a character (include/bbw/character.hpp), and the same asset
// is written back with only its skin influences (JOINTS_n / WEIGHTS_n) replaced.
//
// Bind pose. glTF skins a vertex v by sum_j w_j G_j IBM_j v (G_j the joint's global
// transform, IBM_j its inverse bind matrix), so in the bind pose (G_j = IBM_j^-1) a vertex
// sits where POSITION stores it, whatever its node's transform. Weights are therefore
// computed in the space the inverse bind matrices define: positions as stored, joint j's
// head at IBM_j^-1 (0, 0, 0, 1). Several skins are read as one skeleton (joints are
// nodes; a node in two skins must have the same head in both).
//
// Joints to weight functions (docs/gltf-rig.md has the details and the reasons). A joint's
// weight moves vertices with that joint, and so do its children's heads, so:
//   - a joint with child joints: one weight function made of one bone segment from its
//     head to each child's head (several children: one group, CharacterOptions::groups);
//     the children are the nearest joint descendants that are not excluded, through
//     non-joint nodes and excluded joints;
//   - a leaf joint (no such children): one segment continuing its parent's direction from
//     its head, half as long as the segment from the parent (the last phalanx, the head);
//     a joint with neither children nor a parent: a point handle at its head;
//   - an excluded joint (GltfRigOptions::exclude_joints): weight 0.
// Which of these handles the character binds is character_weights' decision, the same for
// every front end (include/bbw/character.hpp): a handle with nothing inside the character
// (an end joint such as a head-top or finger-tip marker outside the skin, an IK target, a
// prop socket) or repeating another's ("unbound_handle", "repeated_handle") gets weight 0
// and is in its adaptations; refused with CharacterOptions::strict. The joints' segments
// are listed deeper joints first, so a repeated segment stays with the deeper joint.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

#include "bbw/character.hpp"
#include "bbw/gltf.hpp"
#include "bbw/handles.hpp"

namespace bbw {

struct GltfRigOptions {
  // Joints that must not deform (helpers, IK targets): node names, or glob patterns with
  // '*' and '?' (e.g. "IK_*", "*_end"). Each entry must match some joint (else
  // InvalidInput naming it), so a typo is not silently ignored.
  std::vector<std::string> exclude_joints;
};

struct GltfJoint {
  enum class Binding {
    segments,      // bone segments to its children
    continuation,  // a leaf: one segment continuing its parent's direction
    point,         // no parent, no children: a point handle
    excluded,      // by GltfRigOptions::exclude_joints: weight 0
  };
  std::string name;  // the node's name, or "node N"
  int node = -1;     // index into the asset's nodes
  int parent = -1;   // nearest ancestor joint (index into GltfRig::joints), -1 for a root
  Eigen::Matrix4d bind = Eigen::Matrix4d::Identity();  // IBM^-1: the joint's bind global
  Eigen::Vector3d head = Eigen::Vector3d::Zero();      // bind position (bind's translation)
  Binding binding = Binding::segments;
  // Its weight function (index into GltfRig::group_joint; character_weights may leave it 0),
  // -1 when excluded.
  int group = -1;
};
const char* to_string(GltfJoint::Binding b);

// One skinned vertex set: the vertices of one POSITION accessor, with the triangles of
// every primitive that draws them (primitives often share one vertex buffer).
struct GltfPart {
  std::string name;  // e.g. "mesh 'Body' primitive 0" (+ ", 1" when shared)
  int skin = -1;     // the skin of the first node drawing it
  int position_accessor = -1;
  std::vector<std::pair<int, int>> primitives;  // (mesh, primitive) indices
  Eigen::MatrixXd V;                            // #V by 3 bind-pose positions (as stored)
  Eigen::MatrixXi F;                            // #F by 3 triangles (strips/fans split)
  // The input's own influences, #V by 4s (s JOINTS_n/WEIGHTS_n sets, 0 columns if none):
  // J holds indices into GltfRig::joints (-1 for a zero weight), W the weights as floats.
  Eigen::MatrixXi J;
  Eigen::MatrixXd W;
};

struct GltfAsset;  // the parsed file (JSON and buffers), kept to write it back

struct GltfRig {
  std::string path;
  std::vector<GltfJoint> joints;  // every skin's joints, by node (first skin's order first)
  std::vector<GltfPart> parts;
  // The bound joints' handles: point handles (columns first, as Handles orders them), then
  // bone segments; names "Joint" or "Joint -> Child". groups: #H.num_weights() entries,
  // the group (weight function of the output) of each; group_joint: #G joint indices.
  Handles handles;
  Eigen::VectorXi groups;
  std::vector<int> group_joint;
  std::vector<std::string> notes;  // what the reading left as it was, in words (lines, points...)
  std::shared_ptr<const GltfAsset> asset;

  // The parts as character_weights takes them (same order as parts).
  std::vector<SurfacePart> surface_parts() const;
};

// Reads a .glb or .gltf (by extension; buffers from the GLB chunk, data URIs or files
// next to it). Throws ParseError naming the file (and the object, e.g. "accessor 7") for a
// malformed file, a missing buffer, an accessor out of its buffer, an index out of range;
// InvalidInput naming the file when it has no skinned mesh, a skin has no inverse bind
// matrices or a singular one, compressed geometry (KHR_draco_mesh_compression,
// EXT_meshopt_compression) is required, or an exclude pattern matches no joint.
GltfRig read_gltf_rig(const std::string& path, const GltfRigOptions& opt = {});

struct GltfRigWriteOptions {
  int influences = 4;  // 4 (JOINTS_0/WEIGHTS_0) or 8 (and JOINTS_1/WEIGHTS_1)
  GltfWeightType weight_type = GltfWeightType::u16;
};

struct GltfRigWriteReport {
  int parts = 0;
  long vertices = 0;
  int influence_sets = 0;
  double max_deviation = 0;        // of the top-k truncation from the full weights
  double max_quantisation = 0;     // max |truncated - stored| weight
  std::vector<std::string> notes;  // e.g. weight moved off joints outside a part's skin
  std::vector<std::string> files;  // the output, then its side .bin if any
};

// Writes rig's asset to path (".glb" or ".gltf") with each part's influences replaced by
// W[part] (#V_part by #G, columns in group_joint order, rows with a positive weight):
// truncated to the top k and quantised exactly as write_gltf_skin does (largest remainder:
// each vertex's integers sum to 255 or 65535; zero slots point at joint 0). Everything
// else is kept: nodes, meshes, materials, textures, images, animations, morph targets,
// names, extras, extensions, and every other accessor's bytes. The replaced JOINTS_n /
// WEIGHTS_n accessors keep their index (and name) and point at new data appended to
// buffer 0; sets beyond the influences are dropped from the primitives. Buffer 0 is the
// GLB's BIN chunk in a .glb; in a .gltf it is embedded (base64) when it was a data URI,
// else written to "<output stem>.bin" beside the output. Other buffers and images keep
// their URIs, rewritten to stay relative to the input's folder. A weight on a joint that
// is not in a part's skin is moved to the part's other joints (noted). Written atomically.
// Throws InvalidInput naming path on sizes that disagree or influences not 4 or 8.
GltfRigWriteReport write_gltf_rig(const std::string& path, const GltfRig& rig,
                                  const std::vector<Eigen::MatrixXd>& W,
                                  const GltfRigWriteOptions& opt = {});

// The global transform of every joint (#joints, GltfRig::joints order) when the nodes take
// their rest TRS from the file except the joints given a local rotation in `rotations`
// (joint index -> rotation replacing its node's rotation), and the skinning transform of
// each joint, G_j IBM_j: what a glTF viewer applies to the bind-pose vertices.
std::vector<Eigen::Affine3d> gltf_skinning_transforms(
    const GltfRig& rig, const std::vector<std::pair<int, Eigen::Quaterniond>>& rotations);

}  // namespace bbw
