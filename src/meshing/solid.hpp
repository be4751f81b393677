// The solid a triangle soup bounds, independent of how its faces are oriented: the union
// of the solids of its connected components, each the set where that component's
// generalised winding number has magnitude above 1/2. A flipped part (winding number -1
// inside) is as solid as an outward one, and an overlapping part, flipped or not, cannot
// cancel another part's interior (a sum of winding numbers would: -1 + 1 = 0).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <utility>
#include <vector>

#include "meshing/winding_number_tree.hpp"

namespace bbw::detail {

// Connected components of the faces of F (#F by 3; faces sharing a vertex index are
// connected): one label per face in [0, #components), numbered by first face.
std::vector<int> face_components(const Eigen::MatrixXi& F, long num_vertices, int* count);

class Solid {
 public:
  // V #V by 3, F #F by 3 (indices checked by the caller), component #F labels as from
  // face_components. Keeps references to nothing: it copies what it needs.
  Solid(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const std::vector<int>& component,
        double beta);
  // max over components of |w_c(q)| at every row of Q (#Q by 3): > 1/2 inside the solid.
  // A component is only evaluated at points in its bounding box (outside it, hence outside
  // its convex hull, |w_c| < 1/2 and the component cannot make the point inside).
  Eigen::VectorXd evaluate(const Eigen::MatrixXd& Q) const;
  // The same with each component's own value: #Q by #components (0 outside its box).
  Eigen::MatrixXd evaluate_each(const Eigen::MatrixXd& Q) const;
  // Every (component, row of Q) with |w_c(q)| > 1/2: which components hold which points.
  // With owner (#Q labels, or -1), a point is not tested against its own component.
  std::vector<std::pair<int, Eigen::Index>> inside_pairs(
      const Eigen::MatrixXd& Q, const std::vector<int>* owner = nullptr) const;
  int size() const { return static_cast<int>(parts_.size()); }

  struct Part {
    Eigen::MatrixXd V;
    Eigen::MatrixXi F;
    Eigen::Vector3d lo, hi;
    std::unique_ptr<WindingNumberTree> tree;  // references V, F above (stable: heap Part)
  };

 private:
  std::vector<std::unique_ptr<Part>> parts_;
};

}  // namespace bbw::detail
