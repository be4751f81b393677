// Generated meshes for the FEM, mesh and boundary-condition tests.
#pragma once

#include <Eigen/Core>
#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <utility>

namespace bbw::testing {

struct SimplexMesh {
  Eigen::MatrixXd V;  // #V by dim
  Eigen::MatrixXi T;  // #T by dim+1
};

// Regular nx by ny grid of squares on [0,w] x [0,h], each square split along the same
// diagonal into two counter-clockwise right triangles (a Delaunay mesh).
inline SimplexMesh grid_2d(int nx, int ny, double w = 1.0, double h = 1.0) {
  SimplexMesh m;
  m.V.resize((nx + 1) * (ny + 1), 2);
  for (int j = 0; j <= ny; ++j) {
    for (int i = 0; i <= nx; ++i) {
      m.V.row(j * (nx + 1) + i) << w * i / nx, h * j / ny;
    }
  }
  m.T.resize(2 * nx * ny, 3);
  int t = 0;
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const int a = j * (nx + 1) + i, b = a + 1, c = a + nx + 1, d = c + 1;
      m.T.row(t++) << a, b, d;
      m.T.row(t++) << a, d, c;
    }
  }
  return m;
}

// Signed volume with libigl's sign: det[b-a, c-a, d-a] / 6.
inline double tet_volume(const Eigen::MatrixXd& V, int a, int b, int c, int d) {
  Eigen::Matrix3d E;
  E.col(0) = (V.row(b) - V.row(a)).transpose();
  E.col(1) = (V.row(c) - V.row(a)).transpose();
  E.col(2) = (V.row(d) - V.row(a)).transpose();
  return E.determinant() / 6.0;
}

// Cube [0,s]^3 subdivided into n^3 cells, each split into 6 tets (Kuhn triangulation),
// all positively oriented.
inline SimplexMesh cube_tets(int n, double s = 1.0) {
  SimplexMesh m;
  const int n1 = n + 1;
  auto id = [n1](int i, int j, int k) { return (k * n1 + j) * n1 + i; };
  m.V.resize(n1 * n1 * n1, 3);
  for (int k = 0; k <= n; ++k) {
    for (int j = 0; j <= n; ++j) {
      for (int i = 0; i <= n; ++i) m.V.row(id(i, j, k)) << s * i / n, s * j / n, s * k / n;
    }
  }
  m.T.resize(6 * n * n * n, 4);
  int t = 0;
  std::array<int, 3> perm{0, 1, 2};
  for (int k = 0; k < n; ++k) {
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        std::array<int, 3> p = perm;
        do {
          // Walk from the cell's low corner to its high corner one axis at a time.
          std::array<int, 3> c{i, j, k};
          std::array<int, 4> tet;
          tet[0] = id(c[0], c[1], c[2]);
          for (int s2 = 0; s2 < 3; ++s2) {
            ++c[p[s2]];
            tet[s2 + 1] = id(c[0], c[1], c[2]);
          }
          if (tet_volume(m.V, tet[0], tet[1], tet[2], tet[3]) < 0) std::swap(tet[2], tet[3]);
          m.T.row(t++) << tet[0], tet[1], tet[2], tet[3];
        } while (std::next_permutation(p.begin(), p.end()));
      }
    }
  }
  return m;
}

// The 2D grid extruded to a slab of thickness h: each prism split into 3 positive tets.
inline SimplexMesh extrude(const SimplexMesh& m2, double h) {
  SimplexMesh m;
  const Eigen::Index n = m2.V.rows();
  m.V.resize(2 * n, 3);
  m.V.topRows(n) << m2.V, Eigen::VectorXd::Zero(n);
  m.V.bottomRows(n) << m2.V, Eigen::VectorXd::Constant(n, h);
  m.T.resize(3 * m2.T.rows(), 4);
  for (Eigen::Index f = 0; f < m2.T.rows(); ++f) {
    // Sort the triangle's corners so neighbouring prisms split their shared quads alike.
    std::array<int, 3> c{m2.T(f, 0), m2.T(f, 1), m2.T(f, 2)};
    std::sort(c.begin(), c.end());
    const int a = c[0], b = c[1], d = c[2];
    const int A = a + n, B = b + n, D = d + n;
    const std::array<std::array<int, 4>, 3> tets{{{a, b, d, D}, {a, b, D, B}, {a, B, D, A}}};
    for (int k = 0; k < 3; ++k) {
      std::array<int, 4> tet = tets[k];
      if (tet_volume(m.V, tet[0], tet[1], tet[2], tet[3]) < 0) std::swap(tet[2], tet[3]);
      m.T.row(3 * f + k) << tet[0], tet[1], tet[2], tet[3];
    }
  }
  return m;
}

// Moves every vertex by a uniform random offset of at most `amount` per coordinate
// (small enough for the grids above not to invert any element when amount < spacing/4).
inline SimplexMesh perturbed(SimplexMesh m, double amount, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-amount, amount);
  for (Eigen::Index i = 0; i < m.V.size(); ++i) m.V.data()[i] += u(rng);
  return m;
}

// A random rotation (QR of a Gaussian matrix with positive determinant).
inline Eigen::MatrixXd random_rotation(int dim, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g;
  Eigen::MatrixXd A(dim, dim);
  for (Eigen::Index i = 0; i < A.size(); ++i) A.data()[i] = g(rng);
  Eigen::MatrixXd R = A.householderQr().householderQ();
  if (R.determinant() < 0) R.col(0) *= -1;
  return R;
}

}  // namespace bbw::testing
