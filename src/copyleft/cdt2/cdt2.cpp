// CGAL back-end of triangulate_pslg (GPL-3.0-or-later, see README's licence section).
#include "copyleft/cdt2/cdt2.hpp"

#include <CGAL/Constrained_Delaunay_triangulation_2.h>
#include <CGAL/Delaunay_mesh_face_base_2.h>
#include <CGAL/Delaunay_mesh_size_criteria_2.h>
#include <CGAL/Delaunay_mesh_vertex_base_2.h>
#include <CGAL/Delaunay_mesher_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <cmath>
#include <queue>
#include <unordered_map>
#include <vector>

namespace bbw::cdt2 {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
struct VInfo {
  int input = -1;  // default: a Steiner or intersection vertex
};
using Vb0 = CGAL::Delaunay_mesh_vertex_base_2<K>;
using Vb = CGAL::Triangulation_vertex_base_with_info_2<VInfo, K, Vb0>;
using Fb = CGAL::Delaunay_mesh_face_base_2<K>;
using Tds = CGAL::Triangulation_data_structure_2<Vb, Fb>;
// Exact_predicates_tag: crossing constraints are split at their (rounded) intersection.
using CDT = CGAL::Constrained_Delaunay_triangulation_2<K, Tds, CGAL::Exact_predicates_tag>;
using Criteria = CGAL::Delaunay_mesh_size_criteria_2<CDT>;
using Mesher = CGAL::Delaunay_mesher_2<CDT, Criteria>;
using Point = K::Point_2;
constexpr double kPi = 3.14159265358979323846;

// Even-odd test of q against the region segments (ray towards +x). q is a triangle's
// centroid, never on a constrained edge, so the half-open rule is enough.
bool inside_regions(const Pslg& g, double qx, double qy) {
  bool in = false;
  for (Eigen::Index s = 0; s < g.region_segments.rows(); ++s) {
    const double ax = g.points(g.region_segments(s, 0), 0),
                 ay = g.points(g.region_segments(s, 0), 1);
    const double bx = g.points(g.region_segments(s, 1), 0),
                 by = g.points(g.region_segments(s, 1), 1);
    if ((ay > qy) != (by > qy)) {
      const double x = ax + (qy - ay) / (by - ay) * (bx - ax);
      if (x > qx) in = !in;
    }
  }
  return in;
}

void build(const Pslg& g, CDT& cdt) {
  std::vector<CDT::Vertex_handle> vh(static_cast<size_t>(g.points.rows()));
  for (Eigen::Index i = 0; i < g.points.rows(); ++i) {
    vh[i] = cdt.insert(Point(g.points(i, 0), g.points(i, 1)));
    if (vh[i]->info().input < 0) vh[i]->info().input = static_cast<int>(i);
  }
  for (const Eigen::MatrixXi* S : {&g.region_segments, &g.line_segments})
    for (Eigen::Index s = 0; s < S->rows(); ++s) {
      const auto a = vh[(*S)(s, 0)], b = vh[(*S)(s, 1)];
      if (a != b) cdt.insert_constraint(a, b);
    }
  // Mark the domain: faces not separated by a constraint share their even-odd class, so
  // one centroid test per such component decides it.
  for (auto f = cdt.all_faces_begin(); f != cdt.all_faces_end(); ++f) f->set_in_domain(false);
  std::unordered_map<CDT::Face_handle, char> seen;
  for (auto f = cdt.finite_faces_begin(); f != cdt.finite_faces_end(); ++f) {
    const CDT::Face_handle start = f;
    if (seen.count(start)) continue;
    const Point c = CGAL::centroid(start->vertex(0)->point(), start->vertex(1)->point(),
                                   start->vertex(2)->point());
    const bool in = inside_regions(g, c.x(), c.y());
    std::queue<CDT::Face_handle> q;
    q.push(start);
    seen[start] = 1;
    while (!q.empty()) {
      const CDT::Face_handle h = q.front();
      q.pop();
      h->set_in_domain(in);
      for (int i = 0; i < 3; ++i) {
        const CDT::Face_handle n = h->neighbor(i);
        if (h->is_constrained(i) || cdt.is_infinite(n) || seen.count(n)) continue;
        seen[n] = 1;
        q.push(n);
      }
    }
  }
}

double domain_area(const CDT& cdt) {
  double a = 0.0;
  for (auto f = cdt.finite_faces_begin(); f != cdt.finite_faces_end(); ++f)
    if (f->is_in_domain())
      a += CGAL::area(f->vertex(0)->point(), f->vertex(1)->point(), f->vertex(2)->point());
  return a;
}

long count_domain_faces(const CDT& cdt) {
  long n = 0;
  for (auto f = cdt.finite_faces_begin(); f != cdt.finite_faces_end(); ++f) n += f->is_in_domain();
  return n;
}

Status refine(CDT& cdt, double min_angle_deg, double max_edge, const RefineOptions& o, double area,
              long npoints) {
  long cap = o.max_vertices;
  if (cap <= 0) {
    const double expected = area / (std::sqrt(3.0) / 4.0 * max_edge * max_edge);
    cap = static_cast<long>(std::min(1e9, 20.0 * expected + 20.0 * npoints + 10000.0));
  }
  const double s = std::sin(min_angle_deg * kPi / 180.0);
  Mesher mesher(cdt, Criteria(s * s, max_edge));
  mesher.init(true);  // keep our in_domain marks
  long steps = 0;
  while (!mesher.is_refinement_done()) {
    mesher.step_by_step_refine_mesh();
    if (++steps % 256 == 0) {
      const long nv = static_cast<long>(cdt.number_of_vertices());
      if (nv > cap) return Status::too_many_vertices;
      if (o.progress && !o.progress(nv)) return Status::cancelled;
    }
  }
  return Status::ok;
}

}  // namespace

Triangulation triangulate_pslg(const Pslg& g, const RefineOptions& o) {
  Triangulation out;
  CDT cdt;
  build(g, cdt);
  out.domain_area = domain_area(cdt);
  if (!(out.domain_area > 0.0)) {
    out.status = Status::empty_domain;
    return out;
  }
  double max_edge = o.max_edge;
  const bool by_count = !(max_edge > 0.0);
  if (by_count) {
    // An equilateral triangle of the mean area, a little larger: refinement leaves most
    // triangles well below the size bound. Corrected after a first pass if needed.
    const double mean = out.domain_area / static_cast<double>(std::max(1L, o.target_faces));
    max_edge = 1.6 * std::sqrt(4.0 * mean / std::sqrt(3.0));
  }
  CDT work = cdt;
  out.status = refine(work, o.min_angle_deg, max_edge, o, out.domain_area,
                      static_cast<long>(g.points.rows()));
  out.passes = 1;
  if (out.status == Status::ok && by_count) {
    const double ratio = static_cast<double>(count_domain_faces(work)) /
                         static_cast<double>(std::max(1L, o.target_faces));
    if (ratio > 1.2 || ratio < 0.8) {
      max_edge *= std::sqrt(ratio);
      work = cdt;
      out.status = refine(work, o.min_angle_deg, max_edge, o, out.domain_area,
                          static_cast<long>(g.points.rows()));
      out.passes = 2;
    }
  }
  out.max_edge = max_edge;
  if (out.status != Status::ok) return out;

  std::unordered_map<CDT::Vertex_handle, int> index;
  std::vector<CDT::Vertex_handle> order;
  std::vector<Eigen::Vector3i> faces;
  for (auto f = work.finite_faces_begin(); f != work.finite_faces_end(); ++f) {
    if (!f->is_in_domain()) continue;
    Eigen::Vector3i t;
    for (int k = 0; k < 3; ++k) {
      const CDT::Vertex_handle v = f->vertex(k);
      auto it = index.find(v);
      if (it == index.end()) {
        it = index.emplace(v, static_cast<int>(order.size())).first;
        order.push_back(v);
      }
      t[k] = it->second;
    }
    faces.push_back(t);
  }
  out.V.resize(static_cast<Eigen::Index>(order.size()), 2);
  out.input_index.resize(static_cast<Eigen::Index>(order.size()));
  for (size_t i = 0; i < order.size(); ++i) {
    out.V(i, 0) = order[i]->point().x();
    out.V(i, 1) = order[i]->point().y();
    out.input_index[i] = order[i]->info().input;
  }
  out.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t i = 0; i < faces.size(); ++i) out.F.row(i) = faces[i].transpose();
  return out;
}

}  // namespace bbw::cdt2
