// FEM operators on triangles (2D) and tetrahedra (3D) with one code path templated on the
// dimension. Every element writes its own slice of a preallocated triplet array, so the
// element loops are independent (parallel-friendly) and assembly is O(#T).
#include "bbw/fem.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "bbw/error.hpp"

namespace bbw {
namespace {

using Triplet = Eigen::Triplet<double>;

// d! : the measure of a simplex is |det E| / d!.
template <int Dim>
constexpr double factorial() {
  return Dim == 2 ? 2.0 : 6.0;
}

void check_shapes(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T, const char* what) {
  const auto dim = V.cols();
  if (dim != 2 && dim != 3) {
    throw InvalidInput(std::string(what) + ": V must have 2 or 3 columns, has " +
                       std::to_string(dim));
  }
  if (T.rows() > 0 && T.cols() != dim + 1) {
    throw InvalidInput(std::string(what) + ": T must have " + std::to_string(dim + 1) +
                       " columns for " + std::to_string(dim) + "D vertices, has " +
                       std::to_string(T.cols()));
  }
  if (T.size() > 0 && (T.minCoeff() < 0 || T.maxCoeff() >= V.rows())) {
    throw InvalidInput(std::string(what) + ": T references a vertex outside 0.." +
                       std::to_string(V.rows() - 1));
  }
}

std::string element_label(const Eigen::MatrixXi& T, Eigen::Index e) {
  std::string s = (T.cols() == 3 ? "triangle " : "tetrahedron ") + std::to_string(e) + " (";
  for (Eigen::Index k = 0; k < T.cols(); ++k) {
    s += (k ? ", " : "") + std::to_string(T(e, k));
  }
  return s + ")";
}

// Edge matrix E = [x_1 - x_0, ..., x_d - x_0] (columns) of element e.
template <int Dim>
Eigen::Matrix<double, Dim, Dim> edge_matrix(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T,
                                            Eigen::Index e) {
  Eigen::Matrix<double, Dim, Dim> E;
  for (int k = 0; k < Dim; ++k) {
    E.col(k) = (V.row(T(e, k + 1)) - V.row(T(e, 0))).transpose();
  }
  return E;
}

// L = -K with K the P1 stiffness matrix: per element K_ij = |s| grad(phi_i) . grad(phi_j).
// With A = adj(E) (rows k = 1..d are det(E) grad(phi_k)) this is A_i . A_j / (d! |det E|),
// which is libigl's 1/2 cot (2D) and l_kl cot(theta_kl) / 6 (3D) exactly, without angles
// and independent of the element's orientation.
template <int Dim>
Eigen::SparseMatrix<double> cotmatrix_dim(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T) {
  constexpr int kCorners = Dim + 1;
  constexpr int kPairs = kCorners * Dim / 2;
  const Eigen::Index m = T.rows();
  // Element e writes only its own kPairs slots: the loop is independent per element.
  std::vector<double> pair_value(static_cast<size_t>(m) * kPairs);
  for (Eigen::Index e = 0; e < m; ++e) {
    const Eigen::Matrix<double, Dim, Dim> E = edge_matrix<Dim>(V, T, e);
    const double det = E.determinant();
    // adj(E) = det(E) E^-1, computed directly so degenerate elements give finite input.
    Eigen::Matrix<double, kCorners, Dim> G;
    if constexpr (Dim == 2) {
      G.row(1) << E(1, 1), -E(0, 1);
      G.row(2) << -E(1, 0), E(0, 0);
    } else {
      G.row(1) = E.col(1).cross(E.col(2)).transpose();
      G.row(2) = E.col(2).cross(E.col(0)).transpose();
      G.row(3) = E.col(0).cross(E.col(1)).transpose();
    }
    G.row(0) = -G.bottomRows(Dim).colwise().sum();
    const double scale = 1.0 / (factorial<Dim>() * std::abs(det));
    size_t slot = static_cast<size_t>(e) * kPairs;
    for (int i = 0; i < kCorners; ++i) {
      for (int j = i + 1; j < kCorners; ++j) {
        const double c = -G.row(i).dot(G.row(j)) * scale;  // L_ij contribution
        if (!std::isfinite(c)) {
          throw InvalidInput("cotmatrix: degenerate " + element_label(T, e) +
                             " (zero measure); reject it with validate_domain");
        }
        pair_value[slot++] = c;
      }
    }
  }
  // Assemble S with each off-diagonal once (upper triangle) and half the diagonal, then
  // L = S + S^T: a quarter of the triplets, and L is bitwise symmetric.
  const Eigen::Index n = V.rows();
  Eigen::VectorXd diagonal = Eigen::VectorXd::Zero(n);
  std::vector<Triplet> triplets;
  triplets.reserve(pair_value.size() + static_cast<size_t>(n));
  for (Eigen::Index e = 0; e < m; ++e) {
    size_t slot = static_cast<size_t>(e) * kPairs;
    for (int i = 0; i < kCorners; ++i) {
      for (int j = i + 1; j < kCorners; ++j) {
        const double c = pair_value[slot++];
        const int vi = T(e, i), vj = T(e, j);
        triplets.emplace_back(std::min(vi, vj), std::max(vi, vj), c);
        diagonal(vi) -= c;
        diagonal(vj) -= c;
      }
    }
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    if (diagonal(i) != 0.0) triplets.emplace_back(i, i, 0.5 * diagonal(i));
  }
  Eigen::SparseMatrix<double> S(n, n);
  S.setFromTriplets(triplets.begin(), triplets.end());
  const Eigen::SparseMatrix<double> St = S.transpose();
  Eigen::SparseMatrix<double> L = S + St;
  return L;
}

// Per-corner masses of one element: 2D Voronoi (Meyer et al. 2003, libigl's
// MASSMATRIX_TYPE_VORONOI), 3D barycentric.
template <int Dim>
Eigen::Matrix<double, Dim + 1, 1> corner_masses(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T,
                                                Eigen::Index e) {
  const Eigen::Matrix<double, Dim, Dim> E = edge_matrix<Dim>(V, T, e);
  const double measure = std::abs(E.determinant()) / factorial<Dim>();
  Eigen::Matrix<double, Dim + 1, 1> mass;
  if constexpr (Dim == 3) {
    mass.setConstant(measure / 4.0);
  } else {
    // Corner i: dot_i = (x_j - x_i).(x_k - x_i), sq_i = |x_j - x_k|^2 (opposite edge).
    Eigen::Vector3d dot, sq;
    for (int i = 0; i < 3; ++i) {
      const Eigen::RowVector2d xi = V.row(T(e, i));
      const Eigen::RowVector2d a = V.row(T(e, (i + 1) % 3)) - xi;
      const Eigen::RowVector2d b = V.row(T(e, (i + 2) % 3)) - xi;
      dot(i) = a.dot(b);
      sq(i) = (a - b).squaredNorm();
    }
    Eigen::Index obtuse = -1;
    for (int i = 0; i < 3; ++i) {
      if (dot(i) < 0) obtuse = i;
    }
    if (obtuse >= 0) {
      // The circumcentre is outside: the obtuse corner gets half, the others a quarter.
      mass.setConstant(measure / 4.0);
      mass(obtuse) = measure / 2.0;
    } else if (measure == 0.0) {
      mass.setZero();  // coincident corners: no angle is obtuse and nothing to share
    } else {
      // Barycentric coordinates of the circumcentre are proportional to
      // |opposite edge|^2 (|e_ij|^2 + |e_ik|^2 - |e_jk|^2) = 2 sq_i dot_i; the partial
      // triangle (circumcentre, opposite edge) splits evenly between its two corners.
      Eigen::Vector3d partial = sq.cwiseProduct(dot);
      partial *= measure / partial.sum();
      for (int i = 0; i < 3; ++i) {
        mass(i) = 0.5 * (partial((i + 1) % 3) + partial((i + 2) % 3));
      }
    }
  }
  return mass;
}

template <int Dim>
Eigen::SparseMatrix<double> massmatrix_dim(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T) {
  constexpr int kCorners = Dim + 1;
  const Eigen::Index m = T.rows();
  std::vector<Triplet> triplets(static_cast<size_t>(m) * kCorners);
  for (Eigen::Index e = 0; e < m; ++e) {
    const Eigen::Matrix<double, kCorners, 1> mass = corner_masses<Dim>(V, T, e);
    if (!mass.allFinite()) {
      throw InvalidInput("massmatrix: non-finite mass on " + element_label(T, e));
    }
    for (int i = 0; i < kCorners; ++i) {
      triplets[static_cast<size_t>(e) * kCorners + i] = Triplet(T(e, i), T(e, i), mass(i));
    }
  }
  Eigen::SparseMatrix<double> M(V.rows(), V.rows());
  M.setFromTriplets(triplets.begin(), triplets.end());
  return M;
}

}  // namespace

Eigen::SparseMatrix<double> cotmatrix(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T) {
  check_shapes(V, T, "cotmatrix");
  return V.cols() == 2 ? cotmatrix_dim<2>(V, T) : cotmatrix_dim<3>(V, T);
}

Eigen::SparseMatrix<double> massmatrix(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T) {
  check_shapes(V, T, "massmatrix");
  return V.cols() == 2 ? massmatrix_dim<2>(V, T) : massmatrix_dim<3>(V, T);
}

Eigen::SparseMatrix<double> bilaplacian(const Eigen::SparseMatrix<double>& L,
                                        const Eigen::SparseMatrix<double>& M) {
  const Eigen::Index n = L.rows();
  if (L.cols() != n || M.rows() != n || M.cols() != n) {
    throw InvalidInput("bilaplacian: L is " + std::to_string(L.rows()) + " by " +
                       std::to_string(L.cols()) + ", M is " + std::to_string(M.rows()) + " by " +
                       std::to_string(M.cols()) + "; both must be square, same size");
  }
  Eigen::VectorXd inv_mass = Eigen::VectorXd::Zero(n);
  for (Eigen::Index k = 0; k < M.outerSize(); ++k) {
    for (Eigen::SparseMatrix<double>::InnerIterator it(M, k); it; ++it) {
      if (it.row() != it.col() && it.value() != 0.0) {
        throw InvalidInput("bilaplacian: M is not diagonal (entry " + std::to_string(it.row()) +
                           ", " + std::to_string(it.col()) + ")");
      }
      if (it.row() == it.col() && it.value() > 0.0 && std::isfinite(it.value())) {
        inv_mass(k) = 1.0 / it.value();
      }
    }
  }
  // A vertex without positive mass is harmless only when L does not touch it (an
  // unreferenced vertex): its M^-1 entry then multiplies nothing.
  for (Eigen::Index k = 0; k < L.outerSize(); ++k) {
    if (inv_mass(k) != 0.0) continue;
    for (Eigen::SparseMatrix<double>::InnerIterator it(L, k); it; ++it) {
      if (it.value() != 0.0) {
        throw InvalidInput("bilaplacian: vertex " + std::to_string(k) +
                           " has no positive mass but is used by L (degenerate elements?)");
      }
    }
  }
  const Eigen::SparseMatrix<double> MinvL = inv_mass.asDiagonal() * L;
  const Eigen::SparseMatrix<double> Q = Eigen::SparseMatrix<double>(L.transpose()) * MinvL;
  // L^T D L is symmetric in exact arithmetic; average away rounding asymmetry so solvers
  // that read one triangle see the same matrix as those that read both.
  const Eigen::SparseMatrix<double> Qt = Q.transpose();
  Eigen::SparseMatrix<double> Qs = 0.5 * (Q + Qt);
  return Qs;
}

Eigen::VectorXd simplex_measures(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T) {
  check_shapes(V, T, "simplex_measures");
  Eigen::VectorXd vol(T.rows());
  for (Eigen::Index e = 0; e < T.rows(); ++e) {
    vol(e) = V.cols() == 2 ? edge_matrix<2>(V, T, e).determinant() / factorial<2>()
                           : edge_matrix<3>(V, T, e).determinant() / factorial<3>();
  }
  return vol;
}

}  // namespace bbw
