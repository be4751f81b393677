// Plain mesh containers. Math APIs take the arrays (V, F, T) directly; these structs only
// bundle what a reader returns.
#pragma once

#include <Eigen/Core>
#include <string>

namespace bbw {

// Triangle surface (or planar triangle mesh).
//   V  #V by 3 vertex positions (planar meshes have all z equal)
//   F  #F by 3 vertex indices (0-based), counter-clockwise; quads and polygons are
//      triangulated by the readers (fan)
struct TriMesh {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
};

// Tetrahedral mesh.
//   V  #V by 3 vertex positions
//   T  #T by 4 vertex indices (0-based)
//   F  #F by 3 boundary/face triangles listed in the file (may be empty)
struct TetMesh {
  Eigen::MatrixXd V;
  Eigen::MatrixXi T;
  Eigen::MatrixXi F;
};

// A simplicial domain of dimension dim = V.cols() (2 or 3):
//   V  #V by dim positions
//   T  #T by dim+1 simplices (triangles in 2D, tetrahedra in 3D), 0-based
struct Domain {
  Eigen::MatrixXd V;
  Eigen::MatrixXi T;
  int dim() const { return static_cast<int>(V.cols()); }
};

// True when every vertex of V (#V by 3) has the same z: the mesh is planar (2D).
bool is_planar(const Eigen::MatrixXd& V);

// Checks coordinates are finite, indices are in range, every vertex is used by an element
// and no simplex is degenerate (zero area/volume relative to the domain's size; inverted
// simplices are accepted); throws InvalidInput naming `name` and the first bad vertex or
// element.
void validate_domain(const Domain& domain, const std::string& name);

}  // namespace bbw

namespace bbw {

// Boundary faces of a tet mesh T (#T by 4): the triangles used by exactly one tet (#F by
// 3), oriented outward for positively oriented tets (libigl / TetGen's convention; a mesh
// whose tets are all reversed gets inward faces).
Eigen::MatrixXi boundary_faces(const Eigen::MatrixXi& T);

}  // namespace bbw
