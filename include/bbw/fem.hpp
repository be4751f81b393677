// FEM operators on a simplicial domain, one dimension-generic code path:
// triangles in 2D (V #V by 2), tetrahedra in 3D (V #V by 3). Each operator is assembled in
// O(#T) time; the matrices hold O(#V + #edges) non-zeros.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>

namespace bbw {

// Cotangent Laplacian (stiffness) L, #V by #V, libigl's convention: symmetric, negative
// semi-definite, L * 1 = 0.
//   2D: L_ij = 1/2 (cot a_ij + cot b_ij) for the angles opposite edge ij.
//   3D: L_ij = 1/6 sum over tets containing edge ij of l_kl cot(theta_kl), with l_kl the
//       length of the opposite edge and theta_kl the dihedral angle at it.
// Scaling V by s scales L by s^(dim-2). Orientation-independent. Throws InvalidInput
// naming the element when a simplex is exactly degenerate (its cotangents are undefined).
//   V  #V by dim, T  #T by dim+1
Eigen::SparseMatrix<double> cotmatrix(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T);

// Lumped (diagonal) mass matrix, #V by #V, positive on every referenced vertex:
//   2D: Voronoi areas (Meyer et al. 2003; obtuse triangles give half their area to the
//       obtuse corner and a quarter to the others) — libigl's MASSMATRIX_TYPE_VORONOI.
//   3D: barycentric, a quarter of each tet's volume to each corner — libigl's default.
// Scaling V by s scales M by s^dim.
Eigen::SparseMatrix<double> massmatrix(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T);

// The discrete bilaplacian Q = L M^-1 L (#V by #V, symmetric positive semi-definite,
// Q * 1 = 0), the Hessian of the Laplacian energy 1/2 w^T Q w (mixed FEM, natural
// boundary conditions). M must be diagonal.
Eigen::SparseMatrix<double> bilaplacian(const Eigen::SparseMatrix<double>& L,
                                        const Eigen::SparseMatrix<double>& M);

// Signed simplex measures (#T): area in 2D (positive for counter-clockwise), volume in 3D
// (positive for libigl/TetGen's orientation).
Eigen::VectorXd simplex_measures(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T);

}  // namespace bbw
