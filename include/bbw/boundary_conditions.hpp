// Boundary conditions of the BBW QP from handles.
#pragma once

#include <Eigen/Core>

#include "bbw/handles.hpp"

namespace bbw {

// Fixed values: weights at the constrained domain vertices.
//   b   #b constrained vertex indices into V (sorted, unique)
//   bc  #b by #W values: point handle j: 1 at its vertex for j, 0 for the others; bone j:
//       1 at every vertex on its segment; cage edge (a,b) at parameter t: 1-t for a, t
//       for b (barycentric on cage triangles); 0 for every other weight. A vertex claimed
//       by k handles (a joint shared by two bones) gets 1/k for each, so rows sum to 1.
struct BoundaryConditions {
  Eigen::VectorXi b;
  Eigen::MatrixXd bc;
};

// Matches handles to the domain's vertices with tolerance rel_tol times the domain's
// bounding-box diagonal (a spatial grid, not a brute-force search).
// A point handle fixes its nearest domain vertex and every duplicate of it (vertices at
// exactly the same position). Vertices no element uses are never matched.
// Throws InvalidInput naming the handle when a point handle has no domain vertex within
// tolerance, a bone or cage edge has no domain vertex on it, or a weight function ends up
// without a vertex at 1 (e.g. coincident handles) or without one at 0; and naming the
// component (number, size, first vertex, bounding box) when a connected component of the
// domain holds no constrained vertex (its weights would be undefined).
//   V  #V by dim domain vertices, T  #T by dim+1 simplices, H handles in dim dimensions
BoundaryConditions boundary_conditions(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T,
                                       const Handles& H, double rel_tol = 1e-6);

}  // namespace bbw
