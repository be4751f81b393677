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

}  // namespace bbw
