// mesh_shape_2d: checks the handles against the shape, builds the PSLG (outline loops,
// handle points, bones and cage edges) and hands it to the CGAL back-end (cdt2).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include "bbw/error.hpp"
#include "bbw/meshing.hpp"
#include "copyleft/cdt2/cdt2.hpp"
#include "meshing/segment_distance.hpp"

namespace bbw {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct P2 {
  double x = 0, y = 0;
};
struct Edge {
  P2 a, b;
};

std::string fmt_point(P2 p) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(%.6g, %.6g)", p.x, p.y);
  return buf;
}

enum class Where { inside, outside, on };

// Even-odd position of p among closed edges; "on" within tol of an edge.
Where locate(P2 p, const std::vector<Edge>& E, double tol) {
  bool in = false;
  for (const Edge& e : E) {
    if (detail::segment_distance(p, e.a, e.b) <= tol) return Where::on;
    if ((e.a.y > p.y) != (e.b.y > p.y)) {
      const double x = e.a.x + (p.y - e.a.y) / (e.b.y - e.a.y) * (e.b.x - e.a.x);
      if (x > p.x) in = !in;
    }
  }
  return in ? Where::inside : Where::outside;
}

double cross(P2 o, P2 a, P2 b) {
  return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
}

// Parameters t in (0,1) along p-q where it meets edge e (crossing, touching or the ends
// of a collinear overlap).
void meet_params(P2 p, P2 q, const Edge& e, std::vector<double>& ts) {
  const P2 d{q.x - p.x, q.y - p.y}, f{e.b.x - e.a.x, e.b.y - e.a.y};
  const double den = d.x * f.y - d.y * f.x;
  const double l2 = d.x * d.x + d.y * d.y;
  if (l2 == 0) return;
  if (den == 0) {
    if (cross(p, q, e.a) != 0) return;  // parallel, apart
    for (P2 c : {e.a, e.b}) {
      const double t = ((c.x - p.x) * d.x + (c.y - p.y) * d.y) / l2;
      if (t > 0 && t < 1) ts.push_back(t);
    }
    return;
  }
  const double t = ((e.a.x - p.x) * f.y - (e.a.y - p.y) * f.x) / den;
  const double u = ((e.a.x - p.x) * d.y - (e.a.y - p.y) * d.x) / den;
  if (t > 0 && t < 1 && u >= 0 && u <= 1) ts.push_back(t);
}

// Where segment p-q first leaves the region (a point outside it), or false if it stays in
// (touching the boundary is fine).
bool leaves(P2 p, P2 q, const std::vector<Edge>& E, double tol, P2* where) {
  std::vector<double> ts = {0.0, 1.0};
  for (const Edge& e : E) meet_params(p, q, e, ts);
  std::sort(ts.begin(), ts.end());
  for (size_t k = 0; k < ts.size(); ++k) {
    const double t = (k + 1 < ts.size()) ? 0.5 * (ts[k] + ts[k + 1]) : 1.0;
    const P2 m{p.x + t * (q.x - p.x), p.y + t * (q.y - p.y)};
    if (locate(m, E, tol) == Where::outside) {
      *where = m;
      return true;
    }
  }
  return false;
}

double loop_area(const std::vector<P2>& L) {
  double a = 0;
  for (size_t i = 0; i < L.size(); ++i) {
    const P2 p = L[i], q = L[(i + 1) % L.size()];
    a += p.x * q.y - p.y * q.x;
  }
  return 0.5 * a;
}

void add_edges(const std::vector<P2>& L, std::vector<Edge>& E) {
  for (size_t i = 0; i < L.size(); ++i) E.push_back({L[i], L[(i + 1) % L.size()]});
}

// Closed cages: connected sets of cage edges in which every vertex has two of them,
// returned as ordered C indices.
std::vector<std::vector<int>> closed_cages(const Handles& H) {
  std::map<int, std::vector<int>> adj;
  for (Eigen::Index e = 0; e < H.CE.rows(); ++e)
    if (H.CE(e, 0) != H.CE(e, 1))
      adj[H.CE(e, 0)].push_back(H.CE(e, 1)), adj[H.CE(e, 1)].push_back(H.CE(e, 0));
  std::map<int, char> seen;
  std::vector<std::vector<int>> out;
  for (const auto& [s, nb] : adj) {
    if (seen.count(s)) continue;
    // Collect the connected set, then test it is one cycle.
    std::vector<int> comp = {s}, stack = {s};
    seen[s] = 1;
    while (!stack.empty()) {
      const int v = stack.back();
      stack.pop_back();
      for (int w : adj[v])
        if (!seen.count(w)) seen[w] = 1, comp.push_back(w), stack.push_back(w);
    }
    bool cycle = comp.size() >= 3;
    for (int v : comp) cycle = cycle && adj[v].size() == 2;
    if (!cycle) continue;
    std::vector<int> loop = {s};
    int prev = s, cur = adj[s][0];
    while (cur != s) {
      loop.push_back(cur);
      const int next = adj[cur][0] != prev ? adj[cur][0] : adj[cur][1];
      prev = cur;
      cur = next;
    }
    if (loop.size() == comp.size()) out.push_back(std::move(loop));
  }
  return out;
}

}  // namespace

MeshedDomain mesh_shape_2d(const Shape2D& shape, const Handles& Hin, const MeshingOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::string src = shape.source.empty() ? std::string("shape") : shape.source;
  if (!(opt.min_angle >= 0.0 && opt.min_angle <= 34.0))
    throw InvalidInput("meshing: minimum angle " + std::to_string(opt.min_angle) +
                       " degrees is outside [0, 34] (Delaunay refinement cannot promise more)");
  if (!(opt.max_area >= 0.0) || opt.target_elements < 0)
    throw InvalidInput("meshing: the maximum area and the element count must not be negative");

  // Handles in 2D: a planar rig may carry z (any constant plane).
  Handles H = Hin;
  if (H.C.cols() == 3) H = handles_for_dim(Hin, 2, Hin.C.rows() ? Hin.C(0, 2) : 0.0);
  if (H.C.cols() != 2)
    throw InvalidInput(src + ": handles must have 2 or 3 coordinates for a 2D shape");
  validate_handles(H, src);
  if (H.num_weights() == 0) throw InvalidInput(src + ": no handles");
  for (Eigen::Index i = 0; i < H.C.rows(); ++i)
    if (!H.C.row(i).allFinite())
      throw InvalidInput(src + ": handle vertex " + std::to_string(i) + " is not finite");

  // Clean loops: drop repeated points, the closing duplicate and loops without area.
  std::vector<std::vector<P2>> loops;
  std::vector<int> loop_id;  // index into shape.loops, for messages
  for (size_t l = 0; l < shape.loops.size(); ++l) {
    const Eigen::MatrixXd& M = shape.loops[l];
    if (M.cols() != 2) throw InvalidInput(src + ": loop " + std::to_string(l) + " is not #n by 2");
    std::vector<P2> L;
    for (Eigen::Index i = 0; i < M.rows(); ++i) {
      if (!M.row(i).allFinite())
        throw InvalidInput(src + ": loop " + std::to_string(l) + " has a non-finite point");
      const P2 p{M(i, 0), M(i, 1)};
      if (L.empty() || p.x != L.back().x || p.y != L.back().y) L.push_back(p);
    }
    while (L.size() > 1 && L.front().x == L.back().x && L.front().y == L.back().y) L.pop_back();
    if (L.size() < 3 || loop_area(L) == 0.0) continue;
    loops.push_back(std::move(L));
    loop_id.push_back(static_cast<int>(l));
  }
  if (loops.empty()) throw InvalidInput(src + ": the shape has no loop with area");

  // Tolerance for "on the boundary": relative to the extent of shape and handles.
  double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
  auto grow = [&](P2 p) {
    x0 = std::min(x0, p.x), x1 = std::max(x1, p.x), y0 = std::min(y0, p.y), y1 = std::max(y1, p.y);
  };
  for (const auto& L : loops)
    for (P2 p : L) grow(p);
  for (Eigen::Index i = 0; i < H.C.rows(); ++i) grow({H.C(i, 0), H.C(i, 1)});
  const double tol = 1e-9 * std::hypot(x1 - x0, y1 - y0);

  // Which handle vertices the handles use.
  std::vector<char> used(static_cast<size_t>(H.C.rows()), 0);
  for (Eigen::Index j = 0; j < H.P.size(); ++j) used[H.P[j]] = 1;
  for (Eigen::Index i = 0; i < H.BE.rows(); ++i) used[H.BE(i, 0)] = used[H.BE(i, 1)] = 1;
  for (Eigen::Index i = 0; i < H.CE.rows(); ++i) used[H.CE(i, 0)] = used[H.CE(i, 1)] = 1;
  auto hc = [&](int i) { return P2{H.C(i, 0), H.C(i, 1)}; };

  // Snap handle vertices lying on the outline (within tol) into it: the loop gets the
  // handle's exact position as a vertex, so no sliver separates them.
  int snapped = 0;
  for (auto& L : loops) {
    std::vector<std::vector<std::pair<double, P2>>> ins(L.size());
    for (Eigen::Index i = 0; i < H.C.rows(); ++i) {
      if (!used[i]) continue;
      const P2 h = hc(static_cast<int>(i));
      for (size_t k = 0; k < L.size(); ++k) {
        const P2 a = L[k], b = L[(k + 1) % L.size()];
        if (detail::segment_distance(h, a, b) > tol) continue;
        if (std::hypot(h.x - a.x, h.y - a.y) <= tol) {
          if (a.x != h.x || a.y != h.y) L[k] = h, ++snapped;
        } else if (std::hypot(h.x - b.x, h.y - b.y) > tol) {
          const double t = ((h.x - a.x) * (b.x - a.x) + (h.y - a.y) * (b.y - a.y)) /
                           ((b.x - a.x) * (b.x - a.x) + (b.y - a.y) * (b.y - a.y));
          ins[k].push_back({t, h});
          if (cross(a, b, h) != 0) ++snapped;  // exactly on needs no snap, only a split
        }
        break;
      }
    }
    std::vector<P2> out;
    for (size_t k = 0; k < L.size(); ++k) {
      out.push_back(L[k]);
      std::sort(ins[k].begin(), ins[k].end(), [](auto& u, auto& v) { return u.first < v.first; });
      for (const auto& [t, p] : ins[k]) out.push_back(p);
    }
    L = std::move(out);
  }

  std::vector<Edge> shape_edges;
  for (const auto& L : loops) add_edges(L, shape_edges);

  // A closed cage around the whole shape becomes the domain's boundary.
  const auto cages = closed_cages(H);
  int enclosing = -1;
  double enclosing_area = 0;
  for (size_t c = 0; c < cages.size(); ++c) {
    std::vector<P2> poly;
    for (int i : cages[c]) poly.push_back(hc(i));
    std::vector<Edge> ce;
    add_edges(poly, ce);
    bool all_in = true;
    for (const auto& L : loops)
      for (P2 p : L) all_in = all_in && locate(p, ce, tol) == Where::inside;
    if (!all_in) continue;
    // ... and the cage stays clear of the outline.
    bool clear = true;
    for (P2 p : poly) clear = clear && locate(p, shape_edges, tol) == Where::outside;
    for (const Edge& e : ce) {
      std::vector<double> ts;
      for (const Edge& f : shape_edges) meet_params(e.a, e.b, f, ts);
      clear = clear && ts.empty();
    }
    if (!clear) continue;
    const double a = std::abs(loop_area(poly));
    if (a > enclosing_area) enclosing = static_cast<int>(c), enclosing_area = a;
  }
  std::vector<Edge> region = shape_edges;
  std::vector<char> in_domain_cage(static_cast<size_t>(H.CE.rows()), 0);
  if (enclosing >= 0) {
    region.clear();
    std::vector<P2> poly;
    for (int i : cages[enclosing]) poly.push_back(hc(i));
    add_edges(poly, region);
    std::map<std::pair<int, int>, char> on;
    const auto& cl = cages[enclosing];
    for (size_t k = 0; k < cl.size(); ++k) on[std::minmax(cl[k], cl[(k + 1) % cl.size()])] = 1;
    for (Eigen::Index e = 0; e < H.CE.rows(); ++e)
      in_domain_cage[e] = on.count(std::minmax(H.CE(e, 0), H.CE(e, 1))) ? 1 : 0;
  }
  const char* what = enclosing >= 0 ? "the cage" : "the shape";

  // Errors before any meshing: handles outside, bones or cage edges leaving.
  for (Eigen::Index j = 0; j < H.P.size(); ++j) {
    const P2 p = hc(H.P[j]);
    if (locate(p, region, tol) == Where::outside)
      throw InvalidInput(src + ": " + H.describe(static_cast<int>(j)) + " at " + fmt_point(p) +
                         " lies outside " + what);
  }
  for (Eigen::Index i = 0; i < H.BE.rows(); ++i) {
    P2 w;
    const P2 a = hc(H.BE(i, 0)), b = hc(H.BE(i, 1));
    if (leaves(a, b, region, tol, &w))
      throw InvalidInput(src + ": " + H.describe(static_cast<int>(H.P.size() + i)) + " from " +
                         fmt_point(a) + " to " + fmt_point(b) + " leaves " + what +
                         " (crosses its boundary; e.g. " + fmt_point(w) + " is outside)");
  }
  for (Eigen::Index e = 0; e < H.CE.rows(); ++e) {
    if (in_domain_cage[e]) continue;
    P2 w;
    const P2 a = hc(H.CE(e, 0)), b = hc(H.CE(e, 1));
    if (leaves(a, b, region, tol, &w))
      throw InvalidInput(src + ": cage edge " + std::to_string(e) + " from " + fmt_point(a) +
                         " to " + fmt_point(b) + " leaves " + what + " (" + fmt_point(w) +
                         " is outside)");
  }

  // The PSLG, exact duplicates merged.
  cdt2::Pslg g;
  std::map<std::pair<double, double>, int> index;
  std::vector<P2> pts;
  std::vector<int> point_loop;  // loop of each PSLG point (-1: a handle only)
  auto add = [&](P2 p, int loop) {
    auto [it, fresh] = index.try_emplace({p.x, p.y}, static_cast<int>(pts.size()));
    if (fresh) pts.push_back(p), point_loop.push_back(loop);
    return it->second;
  };
  std::vector<std::vector<int>> loop_pts(loops.size());
  for (size_t l = 0; l < loops.size(); ++l)
    for (P2 p : loops[l]) loop_pts[l].push_back(add(p, static_cast<int>(l)));
  std::vector<int> cidx(static_cast<size_t>(H.C.rows()), -1);
  for (Eigen::Index i = 0; i < H.C.rows(); ++i)
    if (used[i]) cidx[i] = add(hc(static_cast<int>(i)), -1);
  const long merged =
      static_cast<long>(std::accumulate(loops.begin(), loops.end(), size_t{0},
                                        [](size_t s, const auto& L) { return s + L.size(); })) +
      static_cast<long>(std::count(used.begin(), used.end(), 1)) - static_cast<long>(pts.size());
  std::vector<std::pair<int, int>> rseg, lseg;
  auto push = [](std::vector<std::pair<int, int>>& S, int a, int b) {
    if (a != b) S.push_back({a, b});
  };
  for (size_t l = 0; l < loops.size(); ++l)
    for (size_t k = 0; k < loop_pts[l].size(); ++k)
      push(enclosing >= 0 ? lseg : rseg, loop_pts[l][k], loop_pts[l][(k + 1) % loop_pts[l].size()]);
  for (Eigen::Index i = 0; i < H.BE.rows(); ++i) push(lseg, cidx[H.BE(i, 0)], cidx[H.BE(i, 1)]);
  for (Eigen::Index e = 0; e < H.CE.rows(); ++e)
    push(in_domain_cage[e] ? rseg : lseg, cidx[H.CE(e, 0)], cidx[H.CE(e, 1)]);
  g.points.resize(static_cast<Eigen::Index>(pts.size()), 2);
  for (size_t i = 0; i < pts.size(); ++i) g.points(i, 0) = pts[i].x, g.points(i, 1) = pts[i].y;
  auto to_mat = [](const std::vector<std::pair<int, int>>& S) {
    Eigen::MatrixXi M(static_cast<Eigen::Index>(S.size()), 2);
    for (size_t i = 0; i < S.size(); ++i) M(i, 0) = S[i].first, M(i, 1) = S[i].second;
    return M;
  };
  g.region_segments = to_mat(rseg);
  g.line_segments = to_mat(lseg);

  // Refinement.
  cdt2::RefineOptions ro;
  ro.min_angle_deg = opt.min_angle;
  const long target = opt.target_elements > 0 ? opt.target_elements : 5000;
  if (opt.max_area > 0) ro.max_edge = std::sqrt(4.0 * opt.max_area / std::sqrt(3.0));
  ro.target_faces = target;
  if (opt.progress) {
    ro.progress = [&opt, target](long nv) {
      return opt.progress(std::min(0.95, static_cast<double>(nv) / (0.5 * target)), "meshing 2D");
    };
  }
  std::vector<std::string> notes;
  cdt2::Triangulation tri = cdt2::triangulate_pslg(g, ro);
  if (tri.status == cdt2::Status::too_many_vertices && ro.min_angle_deg > 20.7) {
    notes.push_back("refinement to " + std::to_string(opt.min_angle).substr(0, 5) +
                    " degrees did not settle (small input angles); used 20.7 degrees, the "
                    "bound Delaunay refinement guarantees");
    ro.min_angle_deg = 20.7;
    tri = cdt2::triangulate_pslg(g, ro);
  }
  if (tri.status == cdt2::Status::cancelled) throw Cancelled("meshing " + src + " cancelled");
  if (tri.status == cdt2::Status::too_many_vertices)
    throw ResourceLimit("meshing " + src + ": refinement did not finish within its vertex limit");
  if (tri.status == cdt2::Status::empty_domain || tri.F.rows() == 0)
    throw InvalidInput(src + ": the domain has no area");

  // Every handle vertex must be a domain vertex (true by construction; checked).
  std::vector<int> vertex_of(pts.size(), -1);
  for (Eigen::Index v = 0; v < tri.V.rows(); ++v)
    if (tri.input_index[v] >= 0) vertex_of[tri.input_index[v]] = static_cast<int>(v);
  for (Eigen::Index i = 0; i < H.C.rows(); ++i)
    if (used[i] && vertex_of[cidx[i]] < 0)
      throw InvalidInput(src + ": handle vertex " + std::to_string(i) + " at " +
                         fmt_point(hc(static_cast<int>(i))) + " is not in the meshed domain");

  // Components (sharing vertices, as the solver sees them) that touch no handle.
  std::vector<int> parent(static_cast<size_t>(tri.V.rows()));
  std::iota(parent.begin(), parent.end(), 0);
  auto root = [&](int v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];
    return v;
  };
  for (Eigen::Index f = 0; f < tri.F.rows(); ++f)
    for (int k = 1; k < 3; ++k) parent[root(tri.F(f, k))] = root(tri.F(f, 0));
  std::map<int, int> comp_of_root;
  for (Eigen::Index v = 0; v < tri.V.rows(); ++v)
    comp_of_root.try_emplace(root(static_cast<int>(v)), static_cast<int>(comp_of_root.size()));
  const int ncomp = static_cast<int>(comp_of_root.size());
  std::vector<char> touched(static_cast<size_t>(ncomp), 0);
  for (Eigen::Index i = 0; i < H.C.rows(); ++i)
    if (used[i]) touched[comp_of_root[root(vertex_of[cidx[i]])]] = 1;
  for (int c = 0; c < ncomp; ++c) {
    if (touched[c]) continue;
    // Name it by its loops and extent.
    std::vector<int> ls;
    double bx0 = INFINITY, bx1 = -INFINITY, by0 = INFINITY, by1 = -INFINITY;
    for (Eigen::Index v = 0; v < tri.V.rows(); ++v) {
      if (comp_of_root[root(static_cast<int>(v))] != c) continue;
      bx0 = std::min(bx0, tri.V(v, 0)), bx1 = std::max(bx1, tri.V(v, 0));
      by0 = std::min(by0, tri.V(v, 1)), by1 = std::max(by1, tri.V(v, 1));
      const int q = tri.input_index[v];
      if (q >= 0 && point_loop[q] >= 0) ls.push_back(loop_id[point_loop[q]]);
    }
    std::sort(ls.begin(), ls.end());
    ls.erase(std::unique(ls.begin(), ls.end()), ls.end());
    std::string names;
    for (size_t k = 0; k < ls.size() && k < 4; ++k)
      names += (k ? ", " : "") + std::to_string(ls[k]);
    if (ls.size() > 4) names += ", ...";
    throw InvalidInput(src + ": component " + std::to_string(c) + " of " + std::to_string(ncomp) +
                       " of the shape (loop" + (ls.size() > 1 ? "s " : " ") + names +
                       ", spanning " + fmt_point({bx0, by0}) + " to " + fmt_point({bx1, by1}) +
                       ") touches no handle: its weights would be undefined");
  }

  // Report.
  int holes = 0;
  for (size_t l = 0; l < loops.size(); ++l) {
    int depth = 0;
    for (size_t m = 0; m < loops.size(); ++m) {
      if (m == l) continue;
      std::vector<Edge> E;
      add_edges(loops[m], E);
      depth += locate(loops[l][0], E, 0.0) == Where::inside;
    }
    holes += depth % 2;
  }
  double min_angle = 180;
  long below = 0;
  for (Eigen::Index f = 0; f < tri.F.rows(); ++f) {
    double tmin = 180;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector2d a = tri.V.row(tri.F(f, k)), b = tri.V.row(tri.F(f, (k + 1) % 3)),
                            c = tri.V.row(tri.F(f, (k + 2) % 3));
      const Eigen::Vector2d u = b - a, w = c - a;
      tmin =
          std::min(tmin, std::atan2(std::abs(u.x() * w.y() - u.y() * w.x()), u.dot(w)) * 180 / kPi);
    }
    min_angle = std::min(min_angle, tmin);
    below += tmin < ro.min_angle_deg - 1e-9;
  }
  MeshedDomain out;
  out.domain.V = std::move(tri.V);
  out.domain.T = std::move(tri.F);
  out.handles = std::move(H);
  MeshingReport& r = out.report;
  r.method = "cdt2";
  if (enclosing >= 0) {
    r.reason =
        "a closed cage encloses the shape: the domain is the cage's interior, with the "
        "shape's outline embedded as constraints";
  } else {
    r.reason = "2D shape: constrained Delaunay triangulation with Delaunay refinement (CGAL)";
  }
  char buf[256];
  std::snprintf(buf, sizeof buf, "%zu loop%s (%d hole%s), domain area %.6g", loops.size(),
                loops.size() == 1 ? "" : "s", holes, holes == 1 ? "" : "s", tri.domain_area);
  notes.push_back(buf);
  if (opt.max_area > 0)
    std::snprintf(buf, sizeof buf, "size: max area %.6g (edges <= %.6g)", opt.max_area,
                  tri.max_edge);
  else
    std::snprintf(buf, sizeof buf, "size: target %ld triangles (edges <= %.6g, %d pass%s)", target,
                  tri.max_edge, tri.passes, tri.passes == 1 ? "" : "es");
  notes.push_back(buf);
  std::snprintf(buf, sizeof buf,
                "smallest angle %.2f degrees (bound %.2f; %ld triangle%s below it, at small input "
                "angles)",
                min_angle, ro.min_angle_deg, below, below == 1 ? "" : "s");
  notes.push_back(buf);
  if (merged > 0) notes.push_back("merged " + std::to_string(merged) + " duplicate points");
  if (snapped > 0)
    notes.push_back("snapped " + std::to_string(snapped) + " handle vertices onto the outline");
  r.notes = std::move(notes);
  r.vertices = out.domain.V.rows();
  r.elements = out.domain.T.rows();
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace bbw
