// The element size of a 3D domain over space, from the local feature size of the solid and
// its handles: a part's thickness, the gap to a neighbouring part, a bone's and a joint's
// depth under the skin. Each of those is a source (point s, wanted edge h_s, radius r_s);
// the field is f(x) = min over sources of h_s + g max(0, |x - s| - r_s) (g: the gradation,
// so sizes grow at most g per unit distance), capped by a bulk size and scaled to a budget
// of vertices.
// It is held as an octree of cubes refined while a cube is larger than the field at its
// centre: the mesher's interior points are the leaves' centres, its surface points one per
// leaf, its handle samples half a leaf apart.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "bbw/handles.hpp"
#include "bbw/meshing.hpp"
#include "meshing/solid.hpp"
#include "meshing/triangle_bvh.hpp"

namespace bbw::detail {

class SizeOctree {
 public:
  struct Node {
    Eigen::Vector3d lo;
    double size = 0.0;  // edge of the cube
    double f = 0.0;     // the field at its centre (a lower bound beyond a few sizes)
    int child = -1;     // first of 8 children (-1: a leaf)
    Eigen::Vector3d centre() const { return lo + Eigen::Vector3d::Constant(0.5 * size); }
  };
  const std::vector<Node>& nodes() const { return nodes_; }
  const std::vector<int>& leaves() const { return leaves_; }
  // The leaf holding p (a point outside the root is clamped to it).
  int leaf_at(const Eigen::Vector3d& p) const;
  double size_at(const Eigen::Vector3d& p) const {
    return nodes_[static_cast<size_t>(leaf_at(p))].size;
  }

 private:
  friend class SizeField;
  std::vector<Node> nodes_;
  std::vector<int> leaves_;
};

// A point (or a ball of radius r) wanting edges of h: the field there is h, and grows by
// the gradation with the distance beyond r.
struct SizeSource {
  enum Kind : char { thickness, gap, bone, joint };
  Eigen::Vector3d p;
  double h;
  Kind kind = thickness;
  double r = 0.0;
};

class SizeField {
 public:
  SizeField(std::vector<SizeSource> sources, double gradation);
  // The octree over the cube [lo, lo + root]^3, refined while a cube's size exceeds
  // scale * f(centre), down to min_size, and then while it exceeds scale * bulk where it
  // is inside the solid or meets its surface (bvh: the surface's faces).
  SizeOctree refine(const Eigen::Vector3d& lo, double root, double bulk, double scale,
                    double min_size, const Solid& solid, const TriangleBvh& bvh) const;
  double min_source() const { return min_h_; }
  const std::vector<SizeSource>& sources() const { return src_; }

 private:
  void refine_node(SizeOctree& t, int node, const std::vector<int>& list, double scale,
                   double min_size) const;
  std::vector<SizeSource> src_;
  double g_;
  double min_h_ = 0.0;
};

// The size chosen for one domain: the field, the budget it was scaled to, and the octree.
//   V, F  the surface to mesh; component  #F labels (face_components); solid  its solid;
//   H     the handles (bones and point handles inside the solid are sources)
// The budget: opt.max_volume (the bulk edge is a regular tet's of that volume), else
// opt.target_elements tets, else a default that follows the surface's vertex count (and
// more where the features need it: every part a few elements across).
class DomainSizing {
 public:
  // The surface's sources (thickness, gaps); keeps a reference to solid.
  DomainSizing(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
               const std::vector<int>& component, const Solid& solid);
  // The field of the surface alone at p (before build: what a clipped bone end uses).
  double surface_size(const Eigen::Vector3d& p) const;
  // Adds the handles' sources, chooses the budget and builds the octree.
  void build(const Handles& H, const MeshingOptions& opt);
  // The element edge wanted at p.
  double at(const Eigen::Vector3d& p) const { return tree_.size_at(p); }
  const SizeOctree& tree() const { return tree_; }
  const std::vector<SizeSource>& sources() const { return all_sources_; }
  long estimated_vertices() const { return estimate_; }
  double bulk() const { return bulk_ * scale_; }
  double finest() const { return finest_; }
  std::string describe() const { return describe_; }

 private:
  const Solid* solid_;
  long surface_vertices_;
  Eigen::Vector3d lo_, hi_;
  std::unique_ptr<TriangleBvh> bvh_;
  std::vector<SizeSource> sources_, all_sources_;  // the surface's; with the handles'
  long thin_sources_ = 0;
  SizeOctree tree_;
  long estimate_ = 0;
  double bulk_ = 0.0, scale_ = 1.0, finest_ = 0.0;
  std::string describe_;
};

// Tets per domain vertex of the graded meshes (what target_elements converts with).
constexpr double kTetsPerVertex = 4.8;

}  // namespace bbw::detail
