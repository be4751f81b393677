// Handles: points, bones (skeleton trees), cages (closed or open), freely mixed.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace bbw {

// All handles of a rig, in libigl's layout. Every weight function is either a point
// handle or a bone; cage vertices are point handles whose weights are tied linearly
// along the cage's edges (2D, or open polylines in 3D) and faces (3D).
//
// Weight order (the columns of W): point handles first, in the order of P, then bones,
// in the order of BE — libigl's convention.
//
//   C      #C by dim positions of every handle vertex (points, joints, cage vertices)
//   P      #P indices into C of the point handles; weight j < #P belongs to C.row(P(j))
//   BE     #BE by 2 bones as (parent joint, child joint) indices into C; weight #P + i
//          belongs to bone i. Bones sharing joints form skeleton trees.
//   CE     #CE by 2 cage edges, indices into C (both ends must be point handles)
//   CF     #CF by 3 cage triangles (3D), indices into C (all corners point handles)
//   PE     #PE by 2 pseudo-edges, indices into C (both ends point handles): neighbours
//          used to fit automatic rotations at point handles
//   names  #W names, one per weight function (may be empty: then "handle j")
//   depth  #W depth values for 2D layering (may be empty: then all zero)
struct Handles {
  Eigen::MatrixXd C;
  Eigen::VectorXi P;
  Eigen::MatrixXi BE;
  Eigen::MatrixXi CE;
  Eigen::MatrixXi CF;
  Eigen::MatrixXi PE;
  std::vector<std::string> names;
  Eigen::VectorXd depth;

  int num_weights() const { return static_cast<int>(P.size() + BE.rows()); }
  int dim() const { return static_cast<int>(C.cols()); }
  // A readable label for weight j, e.g. "point handle 3 ('thumb')" or "bone 2".
  std::string describe(int j) const;
};

// Checks indices are in range, cage/pseudo edges join point handles, sizes of names and
// depth match; throws InvalidInput naming the offending handle. `source` names the file.
void validate_handles(const Handles& H, const std::string& source);

// Handles in the domain's dimension: for a planar (2D) domain lying in z = plane_z,
// drops the z column of C after checking every handle lies in that plane (relative
// tolerance tol of the handles' extent); 3D handles are returned unchanged.
Handles handles_for_dim(const Handles& H, int dim, double plane_z, double tol = 1e-9);

}  // namespace bbw
