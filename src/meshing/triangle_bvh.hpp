// Rays and nearest points against a triangle soup: a bounding-volume tree of the triangles'
// boxes (median splits). For the domain's size field: a part's thickness and the gap to
// its neighbours are ray lengths, a joint's depth is its distance to the skin.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace bbw::detail {

class TriangleBvh {
 public:
  // V #V by 3, F #F by 3 (indices checked by the caller); faces: the rows of F to hold
  // (empty: all). Copies what it needs.
  TriangleBvh(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
              const std::vector<int>& faces = {});
  bool empty() const { return tris_.empty(); }
  // Smallest t in (tmin, tmax] where o + t d meets a held triangle (d need not be unit; t
  // is in units of d), or infinity.
  double ray(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double tmin, double tmax) const;
  // Distance from p to the nearest held triangle (infinity when none is held).
  double distance(const Eigen::Vector3d& p) const;

 private:
  struct Tri {
    Eigen::Vector3d a, b, c;
  };
  struct Node {
    Eigen::Vector3d lo, hi;
    int left = -1, right = -1;  // children (-1: leaf)
    int begin = 0, end = 0;     // range in tris_ (leaves)
  };
  int build(int begin, int end);
  // Depth first from the root: `skip(node)` prunes a node, `leaf(tri)` visits a held
  // triangle, and an inner node's children go on the stack so that the left one is taken
  // first where `left_first(left, right)`. Median splits keep the depth under 64 for any
  // int count, so the stack never fills.
  template <class Skip, class Leaf, class Order>
  void descend(Skip&& skip, Leaf&& leaf, Order&& left_first) const {
    int stack[128];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
      const Node& n = nodes_[static_cast<size_t>(stack[--top])];
      if (skip(n)) continue;
      if (n.left < 0) {
        for (int i = n.begin; i < n.end; ++i) leaf(tris_[static_cast<size_t>(i)]);
        continue;
      }
      const bool l =
          left_first(nodes_[static_cast<size_t>(n.left)], nodes_[static_cast<size_t>(n.right)]);
      stack[top++] = l ? n.right : n.left;
      stack[top++] = l ? n.left : n.right;
    }
  }
  std::vector<Tri> tris_;
  std::vector<Node> nodes_;
};

}  // namespace bbw::detail
