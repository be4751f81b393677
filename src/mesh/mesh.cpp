// Mesh checks (planarity, domain validation) and tet-mesh boundary extraction.
#include "bbw/mesh.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "bbw/error.hpp"
#include "bbw/fem.hpp"

namespace bbw {
namespace {

double bbox_diagonal(const Eigen::MatrixXd& V) {
  if (V.rows() == 0) return 0.0;
  return (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();
}

std::string element_description(const Eigen::MatrixXi& T, Eigen::Index e) {
  std::ostringstream s;
  s << (T.cols() == 3 ? "triangle " : "tetrahedron ") << e << " (vertices";
  for (Eigen::Index k = 0; k < T.cols(); ++k) s << (k ? ", " : " ") << T(e, k);
  s << ")";
  return s.str();
}

}  // namespace

bool is_planar(const Eigen::MatrixXd& V) {
  if (V.cols() == 2) return true;
  if (V.cols() != 3) return false;
  if (V.rows() == 0) return true;
  const double z_range = V.col(2).maxCoeff() - V.col(2).minCoeff();
  // Exact equality first, so planarity never depends on the extent (e.g. one vertex).
  if (z_range == 0.0) return true;
  return z_range <= 1e-12 * bbox_diagonal(V);
}

void validate_domain(const Domain& domain, const std::string& name) {
  const Eigen::MatrixXd& V = domain.V;
  const Eigen::MatrixXi& T = domain.T;
  const int dim = domain.dim();
  if (dim != 2 && dim != 3) {
    throw InvalidInput(name + ": vertices must be 2D or 3D, have " + std::to_string(dim) +
                       " coordinates");
  }
  if (T.cols() != dim + 1) {
    throw InvalidInput(name + ": a " + std::to_string(dim) + "D domain needs " +
                       std::to_string(dim + 1) + " vertices per element, has " +
                       std::to_string(T.cols()));
  }
  if (V.rows() == 0 || T.rows() == 0) {
    throw InvalidInput(name + ": the domain has no " +
                       std::string(V.rows() == 0 ? "vertices" : "elements"));
  }
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    if (!V.row(i).allFinite()) {
      throw InvalidInput(name + ": vertex " + std::to_string(i) +
                         " has a NaN or infinite coordinate");
    }
  }
  for (Eigen::Index e = 0; e < T.rows(); ++e) {
    for (Eigen::Index k = 0; k < T.cols(); ++k) {
      if (T(e, k) < 0 || T(e, k) >= V.rows()) {
        throw InvalidInput(name + ": " + element_description(T, e) + " references vertex " +
                           std::to_string(T(e, k)) + ", outside 0.." +
                           std::to_string(V.rows() - 1));
      }
    }
  }
  // A vertex no element uses has no equation in L or M: its weights would be undefined.
  std::vector<char> used(static_cast<size_t>(V.rows()), 0);
  for (Eigen::Index i = 0; i < T.size(); ++i) used[static_cast<size_t>(T.data()[i])] = 1;
  const auto unused = std::count(used.begin(), used.end(), 0);
  if (unused > 0) {
    const auto first = std::find(used.begin(), used.end(), 0) - used.begin();
    std::ostringstream s;
    s << name << ": vertex " << first << " at (";
    for (Eigen::Index k = 0; k < V.cols(); ++k) s << (k ? ", " : "") << V(first, k);
    s << ") is used by no element (" << unused << " unreferenced vertices in all): its weights "
      << "would be undefined; remove unreferenced vertices";
    throw InvalidInput(s.str());
  }
  // Degeneracy relative to the domain's size, so the check is scale-invariant; the sign is
  // ignored because the operators are orientation-independent.
  const double tol = 1e-14 * std::pow(bbox_diagonal(V), dim);
  const Eigen::VectorXd measures = simplex_measures(V, T);
  for (Eigen::Index e = 0; e < T.rows(); ++e) {
    if (!(std::abs(measures(e)) > tol)) {
      std::ostringstream s;
      s << name << ": " << element_description(T, e)
        << " is degenerate: " << (dim == 2 ? "area " : "volume ") << measures(e) << " (tolerance "
        << tol << ")";
      throw InvalidInput(s.str());
    }
  }
}

Eigen::MatrixXi boundary_faces(const Eigen::MatrixXi& T) {
  if (T.rows() > 0 && T.cols() != 4) {
    throw InvalidInput("boundary_faces: T must have 4 columns, has " + std::to_string(T.cols()));
  }
  // Face opposite corner k of a positively oriented tet (a, b, c, d), wound so its normal
  // points away from that corner.
  static constexpr int kFaces[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};
  struct Face {
    std::array<int, 3> key;  // sorted corners: equal for both tets sharing the face
    Eigen::Index index;      // 4 * tet + local face, the order faces are reported in
  };
  const Eigen::Index m = T.rows();
  std::vector<Face> faces(static_cast<size_t>(4 * m));
  for (Eigen::Index t = 0; t < m; ++t) {
    for (int f = 0; f < 4; ++f) {
      std::array<int, 3> key{T(t, kFaces[f][0]), T(t, kFaces[f][1]), T(t, kFaces[f][2])};
      std::sort(key.begin(), key.end());
      faces[static_cast<size_t>(4 * t + f)] = {key, 4 * t + f};
    }
  }
  std::sort(faces.begin(), faces.end(), [](const Face& x, const Face& y) {
    return x.key != y.key ? x.key < y.key : x.index < y.index;
  });
  std::vector<Eigen::Index> single;
  for (size_t i = 0; i < faces.size();) {
    size_t j = i + 1;
    while (j < faces.size() && faces[j].key == faces[i].key) ++j;
    if (j - i == 1) single.push_back(faces[i].index);
    i = j;
  }
  std::sort(single.begin(), single.end());
  Eigen::MatrixXi F(static_cast<Eigen::Index>(single.size()), 3);
  for (size_t i = 0; i < single.size(); ++i) {
    const Eigen::Index t = single[i] / 4;
    const int f = static_cast<int>(single[i] % 4);
    for (int k = 0; k < 3; ++k) F(static_cast<Eigen::Index>(i), k) = T(t, kFaces[f][k]);
  }
  return F;
}

}  // namespace bbw
