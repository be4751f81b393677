// Bundled examples the project builds itself: a domain mesh and its handles, ready for
// boundary_conditions() and bbw(). No files needed.
//
// Every example is meshed on a regular grid of spacing h whose vertices are exact integer
// multiples of h, so handles (placed on grid points) sit exactly on vertices:
//   2D: the "union jack" triangulation: grid cell (i, j) (lower-left corner (i h, j h)) is
//       split along its "/" diagonal when i + j is even and along "\" otherwise, giving right
//       isosceles triangles, counter-clockwise, mirror symmetric about every grid line.
//       Every axis-parallel grid line is covered by edges, and so is every 45-degree
//       diagonal through a vertex with i + j even.
//   3D: the mirrored Kuhn (Freudenthal) subdivision: each grid cube is split into 6 tets
//       around a main diagonal, reflected in each axis by the parity of the cube's index, so
//       neighbouring cubes' faces match and every z = const layer is the 2D union jack
//       pattern. Tets have positive volume (det[b-a, c-a, d-a] > 0, libigl's orientation).
// Curved outlines (the gingerbread) are cut from the grid in the manner of isosurface
// stuffing: grid vertices next to the outline move onto it and triangles crossing it are
// cut, so the outline is smooth and every boundary vertex lies on it (smallest angle about
// 15 degrees), while vertices more than about h/2 inside stay exactly on the grid.
//
// Examples (names for make_example):
//   "gingerbread"  (the default) a 2D gingerbread figure about 1.9 tall (y up) and 1.5 wide,
//       centred on x = 0: head, body, two arms, two legs. The legs are parallel and close
//       in space (a gap of 5 h) but far apart along the shape: the shape-aware test.
//       The outline is the smooth union of discs and capsules. h = 0.02: 3,655 vertices,
//       6,770 triangles (refine multiplies the resolution: about refine^2 times as many).
//       Handles, in weight order (points then bones, "left" is -x, the viewer's left):
//         points: "head", "left hand", "right hand"
//         bones:  "spine" (pelvis -> neck, vertical),
//                 "left hip", "right hip" (pelvis -> hip, exact 45-degree diagonals),
//                 "left thigh", "left shin", "right thigh", "right shin" (hip -> knee ->
//                 ankle, vertical)
//         one skeleton tree rooted at the pelvis; every joint is a grid vertex at least 3 h
//         inside the outline, and every bone is covered by mesh edges.
//   "bar"  a 2D rectangle [-2, 2] x [-0.5, 0.5], h = 0.1 (41 x 11 = 451 vertices, 800
//       triangles); point handles "left" (-1.5, 0), "middle" (0, 0), "right" (1.5, 0).
//   "bar3d"  the bar extruded to z in [-0.2, 0.2] (5 layers of 451 vertices, 9,600 tets);
//       vertex v of layer k (k = 0 at the bottom) has index k * 451 + v and the x, y of 2D
//       bar vertex v. Handles: vertical bones "left", "middle", "right" through the 2D
//       handles, spanning the full thickness (bottom -> top). With weights constant along z,
//       the 3D problem reduces to the 2D one: use it to check that both paths agree.
//
// Each example also carries a few poses that show it deforming (what `bbw demo` draws):
//   gingerbread: "wave" (left hand turned 70 degrees up about its shoulder, head tilted),
//       "kick" (right leg kicked out 55 degrees, knee bent, arms out),
//       "squat" (knees out, feet under, both hands up).
//   bar: "bend" (the ends up and turned, the middle down), "stretch" (the ends pulled out).
//   bar3d: "twist" (the end bones turned 40 degrees about the bar's axis, opposite ways),
//       "curl" (the end bones tilted 25 degrees about y, the ends lift out of the plane).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "bbw/handles.hpp"
#include "bbw/pose.hpp"

namespace bbw {

// A named pose of an example's handles.
//   bone_rotations  #BE rotations, each relative to its parent bone about its rest parent
//                   joint (forward_kinematics' convention); empty when the rig has no bones
//   T               one transform per weight function (handle order): bone entries are
//                   forward_kinematics(H, bone_rotations), point handles carry their own
struct ExamplePose {
  std::string name;
  std::vector<Eigen::Quaterniond> bone_rotations;
  Pose T;
};

struct Example {
  std::string name;
  std::string description;         // one line
  double h = 0.0;                  // grid spacing
  Eigen::MatrixXd V;               // #V by dim vertex positions (dim 2 or 3)
  Eigen::MatrixXi T;               // #T by dim+1 triangles (2D) or tetrahedra (3D), 0-based
  Handles H;                       // in dim dimensions, every handle named
  std::vector<ExamplePose> poses;  // a few poses showing the shape deform (see above)
};

// The known example names; the first is the default.
std::vector<std::string> example_names();

// Builds an example. refine in [1, 16] divides the grid spacing (handles stay on vertices).
// Throws InvalidInput for an unknown name (the message lists the known ones) or a refine
// out of range.
Example make_example(const std::string& name = "gingerbread", int refine = 1);

// ---------------------------------------------------------------------------------------
// The procedural test character: a deliberately messy humanoid as artists assemble them,
// for `bbw rig`, its tests, `bbw bench rig` and `bbw demo --example character`. y up,
// facing +z, about 1.8 tall (2 with the hat's end joint), in a T pose.
//   Skeleton (56 joints): "root" at the origin (a helper on the floor, with no weight in the
//     input), Hips, Spine, Spine1, Spine2, Neck, Head, HeadTop_End (above the hat, outside
//     the skin); per side ("Left" at +x, "Right" at -x): Shoulder, Arm, ForeArm, Hand, five
//     fingers (Thumb, Index, Middle, Ring, Pinky) of joints 1, 2 and 3_End (the tip joint
//     3 cm beyond the finger tip, outside the skin), UpLeg, Leg, Foot, ToeBase, Toe_End
//     (beyond the toes).
//   Parts, in order: "Body" (the smooth union of capsules around the bones, by surface
//     nets: closed, about 27k vertices at the default spacing), "Teeth" (a box inside the
//     mouth, 24 vertices: corners repeated per face), "Eye_L", "Eye_R" (UV spheres half
//     sunk into the head: seam and pole vertices repeated, zero-area pole triangles),
//     "Hat" (a closed surface of revolution floating 1 cm above the head, textured),
//     "Hair" (six open quads behind the head, stored without indices), "Belt" (a torus
//     overlapping the waist with every face flipped inward, and a morph target).
struct CharacterPart {
  std::string name, material;
  Eigen::MatrixXd V;    // #V by 3 positions
  Eigen::MatrixXd UV;   // #V by 2 texture coordinates
  Eigen::MatrixXi F;    // #F by 3 triangles
  bool indexed = true;  // false: written without an index accessor (F is 0 1 2, 3 4 5, ...)
};
struct Character {
  std::vector<std::string> joint_names;
  std::vector<int> joint_parent;  // -1 for the root
  Eigen::MatrixXd joint_heads;    // #joints by 3 rest (bind) positions
  std::vector<CharacterPart> parts;
};
// spacing: the body's grid spacing in [0.003, 0.05] (InvalidInput otherwise); vertices
// scale about as spacing^-2.
Character make_character(double spacing = 0.0095);

struct CharacterGltfReport {
  int joints = 0, parts = 0;
  long vertices = 0, triangles = 0;
};
// Writes the character as a skinned glTF (".glb" or ".gltf", atomically): meshes "Body"
// (primitives body and teeth), "Eyes" (two primitives sharing one vertex set), "Hat",
// "Hair" (no indices), "Belt" (morph target "loosen"); POSITION, NORMAL, TEXCOORD_0 and
// rigid JOINTS_0/WEIGHTS_0 (each vertex wholly on the joint owning its nearest bone; end
// joints and the root own none); five materials, a 16x16 PNG texture on the hat stored
// in the buffer, names and extras, one skin of every joint, and an animation "wave"
// (rotations of LeftArm, Head, Spine1). mesh_node is the mesh nodes' transform: identity
// (the default) keeps them plain scene roots; otherwise the vertices are stored in its
// inverse's space and the inverse bind matrices include it, so the bind pose is the same
// (and the validator warns that a skinned mesh's node transform is ignored).
CharacterGltfReport write_character_gltf(
    const std::string& path, const Character& ch,
    const Eigen::Affine3d& mesh_node = Eigen::Affine3d::Identity());

}  // namespace bbw
