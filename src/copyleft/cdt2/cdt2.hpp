// The one entry point to CGAL's 2D constrained Delaunay triangulation and Delaunay
// refinement (Mesh_2). CGAL Mesh_2 is GPL-3.0-or-later: nothing outside this directory
// includes CGAL; the rest of bbw sees only this plain-Eigen interface.
#pragma once

#include <Eigen/Core>
#include <functional>

namespace bbw::cdt2 {

// A planar straight-line graph.
//   points           #P by 2 positions (exact duplicates are merged to the first)
//   region_segments  #R by 2 indices into points: closed loops; the domain is the set of
//                    points inside an odd number of them (even-odd)
//   line_segments    #L by 2 indices into points: constraints inside the domain (bones,
//                    cage edges, an embedded outline); they do not change the domain
struct Pslg {
  Eigen::MatrixXd points;
  Eigen::MatrixXi region_segments;
  Eigen::MatrixXi line_segments;
};

struct RefineOptions {
  double min_angle_deg = 25.0;  // smallest angle wanted (0: no shape criterion)
  double max_edge = 0.0;        // longest edge allowed (0: from target_faces)
  long target_faces = 5000;     // used when max_edge == 0
  // Refinement gives up past this many vertices (0: automatic, 20 times the count the size
  // bound asks for plus 20 per input point; it only trips when the angle bound cannot be met).
  long max_vertices = 0;
  // Called every few hundred insertions with the current vertex count; false cancels.
  std::function<bool(long vertices)> progress;
};

enum class Status { ok, cancelled, too_many_vertices, empty_domain };

// A triangulation of the domain. Each constrained segment is a union of edges of F
// (refinement splits segments at their midpoints, so they stay covered by vertices).
//   V            #V by 2 positions (input points exactly, then Steiner points)
//   F            #F by 3 counter-clockwise triangles (in the x-right, y-up sense)
//   input_index  #V: the input point each vertex is (-1 for a new vertex)
struct Triangulation {
  Status status = Status::ok;
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  Eigen::VectorXi input_index;
  double domain_area = 0.0;  // area of the domain (before refinement: exact up to rounding)
  double max_edge = 0.0;     // size bound actually used
  int passes = 0;            // refinement passes (a second one corrects a missed count)
};

// Triangulates the PSLG and refines the domain until every triangle has all angles
// >= min_angle_deg (CGAL's shape bound B = sin^2(min angle); termination is guaranteed up
// to 20.7 degrees, usually reached up to ~33) and edges <= max_edge. With target_faces the
// size bound is chosen from the domain's area, and re-chosen once when the count is off
// by more than 20%.
Triangulation triangulate_pslg(const Pslg& pslg, const RefineOptions& options);

}  // namespace bbw::cdt2
