// Domain meshing: from a shape and its handles to a conforming quality mesh, and the
// embedding of the user's own mesh in it.
//
// 2D: outlines (SVG, PNG, the boundary of a planar mesh) are meshed by a constrained
// Delaunay triangulation with Delaunay refinement; point handles become vertices, bones and
// cage edges constrained segments, so the boundary conditions are exact by construction.
// 3D: closed surfaces are meshed by TetGen with handle samples inserted; messy surfaces go
// through the robust path (tetrahedralise the points, keep the tets inside by the
// generalised winding number). Which path ran, and why, is in the report.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "bbw/handles.hpp"
#include "bbw/mesh.hpp"
#include "bbw/weights.hpp"

namespace bbw {

// A 2D shape: closed polygonal loops (each #n by 2, not repeating its first point), in the
// units of its source (SVG user units; PNG pixels with x right, y down, origin at the
// image's top-left corner). The shape is the set of points inside an odd number of loops
// (even-odd), so holes are loops nested inside outlines, whatever their orientation.
struct Shape2D {
  std::vector<Eigen::MatrixXd> loops;
  std::string source;  // file name, for messages
};

// SVG: every <path> (M/L/H/V/C/S/Q/T/A/Z, absolute and relative), <polygon>, <polyline>
// (closed), <rect>, <circle>, <ellipse>, with transforms applied; curves flattened so no
// point of the curve is farther than flatten_tol (user units) from the polyline. Fill and
// stroke are ignored (every shape is loops); <defs>, <clipPath>, ... are not drawn; the
// root's viewBox is not applied (coordinates stay in user units, y down). Throws
// ParseError (file, line) on malformed XML, path data, transforms or non-user units.
Shape2D read_svg_shape(const std::string& path, double flatten_tol = 0.1);
// PNG: the shape is the opaque pixels (alpha >= 128) of an image with an alpha channel
// (one with some pixel below 128), else the pixels whose colour differs from the top-left
// pixel's; contours traced on the pixel boundaries (marching squares on pixel centres:
// corners cut by half-pixel diagonals, pixels touching at a corner are one shape, loops
// never touch) and simplified (Douglas-Peucker) to simplify_tol pixels without making
// segments meet. Throws ParseError for an unreadable file, InvalidInput for no shape.
Shape2D read_png_shape(const std::string& path, double simplify_tol = 0.5);
// The boundary loops of a planar triangle mesh (V #V by 3 with constant z, or #V by 2):
// the edges used by one triangle, chained; z is dropped.
Shape2D mesh_outline(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const std::string& name);
// By extension: ".svg", ".png", or a planar triangle mesh (OBJ/OFF/PLY/STL).
Shape2D read_shape_2d(const std::string& path);

// 3D: a band of the domain joining a floating component of the surface to the rest (the
// character path's bridging of small gaps): the points within `reach` of both the faces
// `from` and the faces `to` (rows of the surface's F), and the points within `shell` of
// `from` (which gives an open sheet, e.g. a hair card, a volume), are inside the domain too.
struct SurfaceBridge {
  std::vector<int> from, to;
  double reach = 0.0;
  double shell = 0.0;
};

struct MeshingOptions {
  double min_angle = 25.0;    // 2D: smallest triangle angle in degrees (at most ~33)
  double radius_edge = 1.5;   // 3D: TetGen's quality bound q (circumradius / shortest edge)
  double max_area = 0.0;      // 2D: largest triangle area (0: from target_elements)
  double max_volume = 0.0;    // 3D: largest tet volume (0: from target_elements)
  int target_elements = 0;    // wanted element count when no max area/volume (0: default,
                              // 5,000 triangles in 2D, 50,000 tets in 3D)
  bool force_robust = false;  // 3D: always take the winding-number path
  // 3D: graded sizes: the element edge follows the local feature size (a part's
  // thickness, the gap to a neighbouring part, a bone's and a joint's depth under the
  // skin), every part a few elements across, growing into the bulk; max_volume then bounds
  // the bulk and target_elements the count, and without either the count follows the
  // surface's vertex count (docs/meshing.md). The character path always grades.
  bool graded = false;
  // 3D: a connected component of the domain that holds no handle is removed (a note each
  // in the report) instead of being an InvalidInput (the character path binds such parts
  // by their nearest bound point).
  bool drop_unbound_components = false;
  // 3D: handle samples (the points inserted along a bone, a point handle's point) that lie
  // outside the shape, or that the meshed domain leaves out (a domain coarser than a thin
  // part of the shape), are left out instead of refused, and counted in
  // MeshedDomain::missing_samples. A point handle left out moves to the nearest domain
  // vertex (MeshedDomain::handles, a note). The caller decides what a bone left with no
  // sample means (boundary_conditions refuses it).
  bool clip_handles = false;
  // 3D: bands joining floating components (see SurfaceBridge); non-empty takes the
  // winding-number path, whose inside test then keeps the bands too.
  std::vector<SurfaceBridge> bridges;
  ProgressFn progress;  // optional; returning false cancels (throws Cancelled)
};

struct MeshingReport {
  std::string method;              // "cdt2", "tetgen", "winding-number"
  std::string reason;              // why this method (e.g. why the robust path was taken)
  std::vector<std::string> notes;  // anything else the user should know
  double seconds = 0.0;
  long vertices = 0;
  long elements = 0;
};

// A meshed domain and its handles in the domain's dimension (#C by dim), matched to it:
// every point handle is a vertex and every bone and cage edge is covered by domain
// vertices with spacing no larger than the local edge length.
struct MeshedDomain {
  Domain domain;
  Handles handles;
  MeshingReport report;
  // 3D: per weight function (#H.num_weights()): how many of its samples are domain
  // vertices sampled by no other handle (its own: with 0, boundary_conditions refuses it),
  // and (with clip_handles; else always 0) how many are not domain vertices.
  Eigen::VectorXi handle_samples, missing_samples;
};

// Throws InvalidInput naming the handle when a point handle lies outside the shape or a
// bone / cage edge leaves it, and naming the component when a part of the shape touches no
// handle. A closed cage (CE forming a loop) that encloses the shape makes the cage interior
// the domain with the shape's outline embedded as constraints.
// 2D details: H may have 2 columns or 3 with one constant z (dropped). Size: max_area, else
// target_elements (default 5,000 triangles; the count lands within ~20%). min_angle in
// [0, 34]; if refinement does not settle at a bound above 20.7 degrees (tiny input
// angles) it is redone at 20.7 and the report says so. Handle vertices within 1e-9 of
// the extent from the outline are snapped into it; exact duplicate points are merged.
// Report: method "cdt2", notes with loops, holes, area, size bound, smallest angle.
MeshedDomain mesh_shape_2d(const Shape2D& shape, const Handles& H, const MeshingOptions& opt);
// surface: a triangle surface (V #V by 3, F #F by 3), closed or not.
MeshedDomain mesh_surface_3d(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Handles& H,
                             const MeshingOptions& opt);

// Generalised winding number (Jacobson et al. 2013) of the triangle soup (V, F) at each row
// of Q (#Q by 3): 1 inside a closed, outward-oriented surface, 0 outside, and a smooth
// in-between for open or messy surfaces.
Eigen::VectorXd winding_number(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                               const Eigen::MatrixXd& Q);

// Where each point of P (#P by dim) lies in the domain: element index and barycentric
// coordinates (#P by dim+1, summing to 1). Points outside by at most snap_tol (relative to
// the domain's bounding-box diagonal; infinity: any distance) snap to the nearest point of
// the domain; farther points throw InvalidInput naming the point. Both searches are
// spatial grids (elements, boundary facets), not scans.
struct Embedding {
  Eigen::VectorXi element;
  Eigen::MatrixXd bary;
  Eigen::VectorXd distance;  // #P: how far outside the domain each point was (0: inside)
};
Embedding embed_points(const Domain& domain, const Eigen::MatrixXd& P, double snap_tol = 1e-3);
// Interpolates per-vertex values W (#domain.V by k) at the embedded points: #P by k.
Eigen::MatrixXd interpolate(const Domain& domain, const Embedding& E, const Eigen::MatrixXd& W);

}  // namespace bbw
