// The character path: assembled parts and a skeleton to weights at every part vertex.
// Stages: repair the parts' surfaces (weld, drop degenerate faces, orient components),
// find the parts no bone reaches, clip the bones to the solid, mesh the bound solid,
// solve, embed every vertex. Design and figures: docs/characters.md.
#include "bbw/character.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <numeric>
#include <set>
#include <unordered_map>

#include "bbw/boundary_conditions.hpp"
#include "bbw/error.hpp"
#include "meshing/closest_point.hpp"
#include "meshing/mesh3d_detail.hpp"
#include "meshing/near_faces.hpp"
#include "meshing/sizing.hpp"
#include "meshing/solid.hpp"

namespace bbw {

namespace {

using Vec3 = Eigen::Vector3d;
using Clock = std::chrono::steady_clock;

double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

std::string fmt(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", x);
  return buf;
}
std::string fmt_point(const Vec3& p) {
  return "(" + fmt(p(0)) + ", " + fmt(p(1)) + ", " + fmt(p(2)) + ")";
}

// Far-field factor of the winding numbers (as the mesher's; classification at 1/2 exact).
constexpr double kBeta = 2.0;

class Adaptations {
 public:
  Adaptations(bool strict, std::vector<Adaptation>& out) : strict_(strict), out_(out) {}
  void add(const std::string& kind, const std::string& message) {
    if (strict_)
      throw InvalidInput("character_weights: " + message +
                         " (strict: this adaptation is an error; without strict it is made and "
                         "reported as '" +
                         kind + "')");
    out_.push_back({kind, message});
  }

 private:
  bool strict_;
  std::vector<Adaptation>& out_;
};

struct VecHash {
  size_t operator()(const Vec3& p) const {
    size_t h = 0;
    for (int c = 0; c < 3; ++c) h = h * 1000003u ^ std::hash<double>()(p(c) + 0.0);
    return h;
  }
};

// One connected component of one part, after repair: faces into the welded vertices.
struct Component {
  int part = 0;
  int index_in_part = 0;   // 0-based
  std::vector<int> faces;  // rows of Surface::F
  long vertices = 0;
  std::string label(const std::vector<SurfacePart>& parts, int count_in_part) const {
    std::string s = "part '" + parts[static_cast<size_t>(part)].name + "'";
    if (count_in_part > 1)
      s += " component " + std::to_string(index_in_part + 1) + " of " +
           std::to_string(count_in_part);
    return s;
  }
};

// All parts as one surface: welded vertices (within a part), repaired faces.
struct Surface {
  Eigen::MatrixXd V;                 // welded vertices of every part
  Eigen::MatrixXi F;                 // repaired, consistently and outward oriented faces
  std::vector<int> vertex_of_input;  // concatenated input vertex -> row of V
  std::vector<Eigen::Index> offset;  // first concatenated input vertex of each part
  std::vector<Component> comps;
  std::vector<int> comps_in_part;  // number of components of each part
  std::vector<int> comp_of_face;   // row of F -> component
};

std::string part_name(const std::vector<SurfacePart>& parts, size_t p) {
  return "part '" + parts[p].name + "'";
}

// Orients the faces `fs` of one connected component consistently across its manifold
// edges (breadth first from the first face); returns how many faces were turned (the
// minority orientation is the one turned).
long orient_consistently(Eigen::MatrixXi& F, const std::vector<int>& fs) {
  // Undirected edge -> faces using it.
  std::unordered_map<long long, std::vector<int>> edge_faces;
  auto key = [](int a, int b) {
    return (static_cast<long long>(std::min(a, b)) << 32) | static_cast<unsigned>(std::max(a, b));
  };
  for (int f : fs)
    for (int k = 0; k < 3; ++k) edge_faces[key(F(f, k), F(f, (k + 1) % 3))].push_back(f);
  std::unordered_map<int, char> flip;  // face -> turned relative to the seed
  flip.reserve(fs.size());
  std::vector<int> queue;
  long turned = 0;
  for (int seed : fs) {
    if (flip.count(seed)) continue;
    flip[seed] = 0;
    queue.assign(1, seed);
    while (!queue.empty()) {
      const int f = queue.back();
      queue.pop_back();
      const bool ff = flip[f];
      for (int k = 0; k < 3; ++k) {
        int a = F(f, k), b = F(f, (k + 1) % 3);
        if (ff) std::swap(a, b);
        const std::vector<int>& nb = edge_faces[key(a, b)];
        if (nb.size() != 2) continue;  // boundary or non-manifold: no orientation to pass on
        const int g = nb[0] == f ? nb[1] : nb[0];
        if (flip.count(g)) continue;
        // g must use the edge b -> a.
        bool g_ab = false;
        for (int m = 0; m < 3; ++m)
          if (F(g, m) == a && F(g, (m + 1) % 3) == b) g_ab = true;
        flip[g] = g_ab ? 1 : 0;
        turned += g_ab;
        queue.push_back(g);
      }
    }
  }
  const bool turn_seed_side = 2 * turned > static_cast<long>(fs.size());
  long count = 0;
  for (int f : fs)
    if ((flip[f] != 0) != turn_seed_side) {
      F.row(f) = Eigen::RowVector3i(F(f, 0), F(f, 2), F(f, 1));
      ++count;
    }
  return count;
}

Surface repair(const std::vector<SurfacePart>& parts, double diag, Adaptations& ad) {
  Surface s;
  long nv = 0, nf = 0;
  for (const SurfacePart& p : parts) {
    nv += p.V.rows();
    nf += p.F.rows();
  }
  s.V.resize(nv, 3);
  s.vertex_of_input.resize(static_cast<size_t>(nv));
  std::vector<Eigen::RowVector3i> faces;
  faces.reserve(static_cast<size_t>(nf));
  std::vector<int> part_of_face;
  long at = 0, welded = 0;
  for (size_t p = 0; p < parts.size(); ++p) {
    const SurfacePart& part = parts[p];
    s.offset.push_back(at);
    std::unordered_map<Vec3, int, VecHash> index;
    index.reserve(static_cast<size_t>(part.V.rows()));
    long merged = 0;
    for (Eigen::Index v = 0; v < part.V.rows(); ++v) {
      const auto [it, fresh] = index.emplace(part.V.row(v).transpose(), static_cast<int>(welded));
      if (fresh)
        s.V.row(welded++) = part.V.row(v);
      else
        ++merged;
      s.vertex_of_input[static_cast<size_t>(at + v)] = it->second;
    }
    if (merged > 0)
      ad.add("duplicate_vertices", part_name(parts, p) + ": " + std::to_string(merged) +
                                       " duplicate vertices (same position as another) merged "
                                       "for the solid; each keeps its own weights row");
    long degenerate = 0, duplicate = 0;
    std::map<std::array<int, 3>, int> seen_faces;
    for (Eigen::Index f = 0; f < part.F.rows(); ++f) {
      Eigen::RowVector3i t;
      for (int k = 0; k < 3; ++k) t(k) = s.vertex_of_input[static_cast<size_t>(at + part.F(f, k))];
      const Vec3 a = s.V.row(t(0)), b = s.V.row(t(1)), c = s.V.row(t(2));
      if (t(0) == t(1) || t(1) == t(2) || t(2) == t(0) ||
          !((b - a).cross(c - a).norm() > 1e-14 * diag * diag)) {
        ++degenerate;
        continue;
      }
      std::array<int, 3> key{t(0), t(1), t(2)};
      std::sort(key.begin(), key.end());
      if (seen_faces[key]++ > 0) {
        ++duplicate;
        continue;
      }
      faces.push_back(t);
      part_of_face.push_back(static_cast<int>(p));
    }
    if (degenerate > 0)
      ad.add("degenerate_faces", part_name(parts, p) + ": " + std::to_string(degenerate) +
                                     " faces of zero area (or with a repeated corner) ignored");
    if (duplicate > 0)
      ad.add("duplicate_faces", part_name(parts, p) + ": " + std::to_string(duplicate) +
                                    " faces repeating another face's corners ignored");
    at += part.V.rows();
  }
  s.V.conservativeResize(welded, 3);
  s.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f) s.F.row(static_cast<Eigen::Index>(f)) = faces[f];

  // Components (welding is within a part, so a component lies in one part).
  int ncomp = 0;
  s.comp_of_face = detail::face_components(s.F, s.V.rows(), &ncomp);
  s.comps.resize(static_cast<size_t>(ncomp));
  s.comps_in_part.assign(parts.size(), 0);
  for (size_t f = 0; f < s.comp_of_face.size(); ++f) {
    Component& c = s.comps[static_cast<size_t>(s.comp_of_face[f])];
    if (c.faces.empty()) {
      c.part = part_of_face[f];
      c.index_in_part = s.comps_in_part[static_cast<size_t>(c.part)]++;
    }
    c.faces.push_back(static_cast<int>(f));
  }
  // Per component: consistent orientation, then outward (positive signed volume); edge
  // statistics for the report.
  for (Component& c : s.comps) {
    const std::string who = c.label(parts, s.comps_in_part[static_cast<size_t>(c.part)]);
    const long turned = orient_consistently(s.F, c.faces);
    if (turned > 0)
      ad.add("inconsistent_orientation",
             who + ": " + std::to_string(turned) + " of " + std::to_string(c.faces.size()) +
                 " faces faced the other way from their neighbours; turned to match");
    double vol = 0.0;
    std::map<std::pair<int, int>, int> edges;
    std::vector<char> used(static_cast<size_t>(s.V.rows()), 0);
    for (int f : c.faces) {
      const Vec3 a = s.V.row(s.F(f, 0)), b = s.V.row(s.F(f, 1)), d = s.V.row(s.F(f, 2));
      vol += a.dot(b.cross(d)) / 6.0;
      for (int k = 0; k < 3; ++k) {
        const int u = s.F(f, k), w = s.F(f, (k + 1) % 3);
        ++edges[{std::min(u, w), std::max(u, w)}];
        used[static_cast<size_t>(u)] = 1;
      }
    }
    c.vertices = std::count(used.begin(), used.end(), 1);
    long boundary = 0, nonmanifold = 0;
    for (const auto& [e, n] : edges) {
      boundary += n == 1;
      nonmanifold += n > 2;
    }
    if (vol < 0.0) {
      for (int f : c.faces) s.F.row(f) = Eigen::RowVector3i(s.F(f, 0), s.F(f, 2), s.F(f, 1));
      ad.add("flipped_part",
             who + ": its faces point inward (signed volume " + fmt(vol) + "); turned outward");
    }
    if (boundary > 0)
      ad.add("open_part", who + ": " + std::to_string(boundary) +
                              " boundary edges (holes or an open sheet); its inside is where "
                              "its winding number exceeds 1/2");
    if (nonmanifold > 0)
      ad.add("nonmanifold_edges", who + ": " + std::to_string(nonmanifold) +
                                      " edges used by more than two faces; meshed by winding "
                                      "number");
  }
  return s;
}

// Samples of segment [a, b] at spacing at most h, ends included.
Eigen::MatrixXd segment_samples(const Vec3& a, const Vec3& b, double h) {
  const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / h)));
  Eigen::MatrixXd Q(n + 1, 3);
  for (int k = 0; k <= n; ++k) Q.row(k) = (a + (b - a) * (static_cast<double>(k) / n)).transpose();
  return Q;
}

// The handles as constrained: bones clipped to their runs inside the solid (with a margin
// of about one domain element), each run its own segment; origin maps each weight function
// of the result to the input's.
struct Clipped {
  Handles H;
  std::vector<int> origin;
};

using detail::closest_on_triangle;

// A point handle outside the skin by more than this share of the character's size is an
// IK target, a prop socket or a control, not a joint just past a finger tip: not bound.
constexpr double kFarPoint = 0.05;

double point_segment_distance(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 d = b - a;
  const double l2 = d.squaredNorm();
  const double t = l2 > 0 ? std::clamp((p - a).dot(d) / l2, 0.0, 1.0) : 0.0;
  return (a + t * d - p).norm();
}

// Handles that repeat another's (the same segment either way round, a point on another
// handle): they would constrain the same domain vertices to 1 in two weight functions.
// The first bone keeps a repeated segment (a glTF rig lists deeper joints first); a point
// handle gives way to any segment through it and to an earlier point. repeat[j] is the
// weight function j repeats, or -1.
std::vector<int> repeated_handles(const Handles& H, double eps) {
  const int np = static_cast<int>(H.P.size());
  std::vector<int> repeat(static_cast<size_t>(H.num_weights()), -1);
  if (H.CE.rows() > 0 || H.CF.rows() > 0) return repeat;  // a cage's vertices are the cage
  auto c = [&](int i) -> Vec3 { return H.C.row(i).transpose(); };
  for (Eigen::Index b = 0; b < H.BE.rows(); ++b)
    for (Eigen::Index o = 0; o < b && repeat[static_cast<size_t>(np + b)] < 0; ++o) {
      if (repeat[static_cast<size_t>(np + o)] >= 0) continue;
      const Vec3 a0 = c(H.BE(b, 0)), a1 = c(H.BE(b, 1)), b0 = c(H.BE(o, 0)), b1 = c(H.BE(o, 1));
      if (((a0 - b0).norm() <= eps && (a1 - b1).norm() <= eps) ||
          ((a0 - b1).norm() <= eps && (a1 - b0).norm() <= eps))
        repeat[static_cast<size_t>(np + b)] = np + static_cast<int>(o);
    }
  for (int j = 0; j < np; ++j) {
    const Vec3 p = c(H.P(j));
    for (Eigen::Index b = 0; b < H.BE.rows() && repeat[static_cast<size_t>(j)] < 0; ++b)
      if (repeat[static_cast<size_t>(np + b)] < 0 &&
          point_segment_distance(p, c(H.BE(b, 0)), c(H.BE(b, 1))) <= eps)
        repeat[static_cast<size_t>(j)] = np + static_cast<int>(b);
    for (int o = 0; o < j && repeat[static_cast<size_t>(j)] < 0; ++o)
      if (repeat[static_cast<size_t>(o)] < 0 && (c(H.P(o)) - p).norm() <= eps)
        repeat[static_cast<size_t>(j)] = o;
  }
  return repeat;
}

// V, F: the bound solid's surface (outward faces), to move point handles outside it in.
// A handle that is not bound (nothing of it inside, far outside, or repeating another) is
// left out of the result (no entry in origin) and reported; weight 0 unless its group has
// other handles. margin(p): how far inside the skin near p a clipped end goes (half the
// local element size).
Clipped clip_handles(const Handles& H, const detail::Solid& solid, const Eigen::MatrixXd& V,
                     const Eigen::MatrixXi& F, const std::function<double(const Vec3&)>& margin_at,
                     double diag, const Eigen::VectorXi& groups, Adaptations& ad) {
  Clipped out;
  const int np = static_cast<int>(H.P.size());
  std::vector<Vec3> C;
  for (Eigen::Index i = 0; i < H.C.rows(); ++i) C.push_back(H.C.row(i).transpose());
  std::vector<std::array<int, 2>> BE;
  std::vector<std::string> names;
  std::vector<int> P;
  auto name_of = [&](int j) {
    return j < static_cast<int>(H.names.size()) ? H.names[static_cast<size_t>(j)] : "";
  };
  // What a handle left out means for its weight function.
  auto left_out = [&](int j) -> std::string {
    const int g = groups.size() > 0 ? groups(j) : j;
    const long others = groups.size() > 0 ? (groups.array() == g).count() - 1 : 0;
    return others > 0 ? "not bound (its weight function keeps the other " + std::to_string(others) +
                            " handle" + (others == 1 ? "" : "s") + " of its group)"
                      : "not bound, weight 0 (it moves no vertex)";
  };
  const std::vector<int> repeat = repeated_handles(H, 1e-6 * diag);
  auto report_repeat = [&](int j) {
    ad.add("repeated_handle", H.describe(j) + " repeats " +
                                  H.describe(repeat[static_cast<size_t>(j)]) +
                                  " (the same place): " + left_out(j));
  };
  const double h = diag / 1000.0;
  auto inside = [&](const Vec3& p) {
    Eigen::MatrixXd Q(1, 3);
    Q.row(0) = p.transpose();
    return solid.evaluate(Q)(0) > 0.5;
  };
  const bool cage = H.CE.rows() > 0 || H.CF.rows() > 0;
  // Point handles outside: near the skin (a leaf joint past a finger tip) moved to just
  // inside its nearest point; far from it (an IK target, a prop socket) not bound. Not for
  // cage vertices (the cage is the shape there).
  for (int j = 0; j < np; ++j) {
    if (repeat[static_cast<size_t>(j)] >= 0) {
      report_repeat(j);
      continue;
    }
    const int ci = H.P(j);
    const Vec3 p = C[static_cast<size_t>(ci)];
    auto keep = [&] {
      P.push_back(ci);
      out.origin.push_back(j);
      names.push_back(name_of(j));
    };
    if (cage || inside(p)) {
      keep();
      continue;
    }
    double best = INFINITY;
    Vec3 q = p, n = Vec3::Zero();
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
      const Vec3 a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
      const Vec3 x = closest_on_triangle(p, a, b, c);
      const double d = (x - p).squaredNorm();
      if (d < best) {
        best = d;
        q = x;
        n = (b - a).cross(c - a).normalized();
      }
    }
    const std::string who = H.describe(j);
    if (std::sqrt(best) > kFarPoint * diag) {
      ad.add("unbound_handle", who + " at " + fmt_point(p) + " lies outside the character, " +
                                   fmt(std::sqrt(best)) + " from its skin (more than " +
                                   fmt(100.0 * kFarPoint) + "% of its size): " + left_out(j));
      continue;
    }
    bool moved = false;
    const double margin = margin_at(q);
    for (const Vec3& cand : {Vec3(q - margin * n), Vec3(q + margin * (q - p).normalized()),
                             Vec3(q - 0.25 * margin * n)})
      if (cand.allFinite() && inside(cand)) {
        C[static_cast<size_t>(ci)] = cand;
        moved = true;
        break;
      }
    if (!moved)
      throw InvalidInput("character_weights: " + who + " at " + fmt_point(p) +
                         " lies outside the character and no point just inside the nearest "
                         "skin (" +
                         fmt_point(q) + ") is inside; move it into the mesh");
    ad.add("joint_clipped", who + " at " + fmt_point(p) + " lies outside the skin by " +
                                fmt(std::sqrt(best)) + ": moved to " +
                                fmt_point(C[static_cast<size_t>(ci)]) + ", just inside");
    P.push_back(ci);
    out.origin.push_back(j);
    names.push_back(name_of(j));
  }
  for (Eigen::Index b = 0; b < H.BE.rows(); ++b) {
    const int j = np + static_cast<int>(b);
    const std::string who = H.describe(j);
    const std::string name = name_of(j);
    if (repeat[static_cast<size_t>(j)] >= 0) {
      report_repeat(j);
      continue;
    }
    const Vec3 pa = H.C.row(H.BE(b, 0)).transpose(), pb = H.C.row(H.BE(b, 1)).transpose();
    const double len = (pb - pa).norm();
    const Eigen::MatrixXd Q = segment_samples(pa, pb, h);
    const Eigen::VectorXd w = solid.evaluate(Q);
    const int n = static_cast<int>(Q.rows()) - 1;
    std::vector<std::pair<double, double>> runs;  // parameter intervals inside
    auto crossing = [&](double t_in, double t_out) {
      for (int it = 0; it < 30; ++it) {
        const double m = 0.5 * (t_in + t_out);
        (inside(pa + m * (pb - pa)) ? t_in : t_out) = m;
      }
      return t_in;
    };
    for (int k = 0; k <= n;) {
      if (!(w(k) > 0.5)) {
        ++k;
        continue;
      }
      int e = k;
      while (e + 1 <= n && w(e + 1) > 0.5) ++e;
      const double t0 =
          k == 0 ? 0.0 : crossing(static_cast<double>(k) / n, static_cast<double>(k - 1) / n);
      const double t1 =
          e == n ? 1.0 : crossing(static_cast<double>(e) / n, static_cast<double>(e + 1) / n);
      runs.emplace_back(t0, t1);
      k = e + 1;
    }
    if (runs.size() == 1 && runs[0].first == 0.0 && runs[0].second == 1.0) {
      BE.push_back({H.BE(b, 0), H.BE(b, 1)});
      out.origin.push_back(j);
      names.push_back(name);
      continue;
    }
    // Pull the ends that leave the solid in by the margin (the domain's boundary follows
    // the surface up to about one element); drop runs shorter than that.
    double margin = INFINITY;
    for (const auto& [t0, t1] : runs) {
      if (t0 > 0.0) margin = std::min(margin, margin_at(pa + t0 * (pb - pa)));
      if (t1 < 1.0) margin = std::min(margin, margin_at(pa + t1 * (pb - pa)));
    }
    const double mt = len > 0.0 && std::isfinite(margin) ? margin / len : 1.0;
    std::vector<std::pair<double, double>> kept;
    for (auto [t0, t1] : runs) {
      if (t0 > 0.0) t0 += mt;
      if (t1 < 1.0) t1 -= mt;
      if (t1 > t0)
        kept.emplace_back(t0, t1);
      else if (t1 > t0 - 2.0 * mt)
        kept.emplace_back(0.5 * (t0 + t1), 0.5 * (t0 + t1));
    }
    if (kept.empty()) {
      ad.add("unbound_handle", who + " from " + fmt_point(pa) + " to " + fmt_point(pb) +
                                   " has no point inside the character (a root below the "
                                   "feet, an IK target, a control): " +
                                   left_out(j));
      continue;
    }
    for (const auto& [t0, t1] : kept) {
      auto point = [&](double t) {
        C.push_back(pa + t * (pb - pa));
        return static_cast<int>(C.size()) - 1;
      };
      int a = t0 == 0.0 ? H.BE(b, 0) : -1, c = t1 == 1.0 ? H.BE(b, 1) : -1;
      if (t1 - t0 < 0.25 * mt) {
        // A run shorter than the margin: a short segment at its middle (a point handle
        // would change the weight's kind).
        const double t = 0.5 * (t0 + t1);
        a = point(std::max(0.0, t - 0.125 * mt));
        c = point(std::min(1.0, t + 0.125 * mt));
      } else {
        if (a < 0) a = point(t0);
        if (c < 0) c = point(t1);
      }
      BE.push_back({a, c});
      out.origin.push_back(j);
      names.push_back(name);
    }
    // Report what was clipped.
    const double in_len = [&] {
      double s = 0.0;
      for (const auto& [t0, t1] : kept) s += (t1 - t0) * len;
      return s;
    }();
    const bool start_out = kept.front().first > 0.0, end_out = kept.back().second < 1.0;
    const bool middle_out = kept.size() > 1;
    std::string msg = who + " (" + fmt(len) + " long) leaves the skin:";
    if (start_out)
      msg += " its start joint " + std::to_string(H.BE(b, 0)) + " at " + fmt_point(pa) +
             " is outside, constrained from " + fmt_point(pa + kept.front().first * (pb - pa));
    if (end_out)
      msg += std::string(start_out ? ";" : "") + " its end joint " + std::to_string(H.BE(b, 1)) +
             " at " + fmt_point(pb) + " is outside, constrained up to " +
             fmt_point(pa + kept.back().second * (pb - pa));
    if (middle_out)
      msg += std::string(start_out || end_out ? ";" : "") + " it leaves and re-enters, " +
             std::to_string(kept.size()) + " pieces inside are constrained";
    msg += " (" + fmt(in_len) + " of its length constrained)";
    ad.add(middle_out ? "bone_clipped" : "joint_clipped", msg);
  }
  out.H.C.resize(static_cast<Eigen::Index>(C.size()), 3);
  for (size_t i = 0; i < C.size(); ++i)
    out.H.C.row(static_cast<Eigen::Index>(i)) = C[i].transpose();
  out.H.P = Eigen::Map<const Eigen::VectorXi>(P.data(), static_cast<Eigen::Index>(P.size()));
  out.H.BE.resize(static_cast<Eigen::Index>(BE.size()), 2);
  for (size_t i = 0; i < BE.size(); ++i)
    out.H.BE.row(static_cast<Eigen::Index>(i)) << BE[i][0], BE[i][1];
  out.H.CE = H.CE;
  out.H.CF = H.CF;
  // Pseudo-edges between point handles that are both still bound.
  std::vector<Eigen::Index> pe;
  for (Eigen::Index e = 0; e < H.PE.rows(); ++e)
    if ((out.H.P.array() == H.PE(e, 0)).any() && (out.H.P.array() == H.PE(e, 1)).any())
      pe.push_back(e);
  out.H.PE.resize(static_cast<Eigen::Index>(pe.size()), 2);
  for (size_t i = 0; i < pe.size(); ++i)
    out.H.PE.row(static_cast<Eigen::Index>(i)) = H.PE.row(pe[i]);
  bool any_name = false;
  for (const std::string& s : names) any_name |= !s.empty();
  if (any_name) out.H.names = names;
  return out;
}

// The clipped handles as the meshed domain holds them (mesh_surface_3d with clip_handles):
// the domain may be coarser than the skin (a palm-finger gap thinner than its elements), so
// a bone inside the skin can still leave the domain. Pieces with no domain vertex of their
// own are left out, what is missing is reported per input bone, and a bone left with no
// piece is the error.
Clipped held_by_domain(const Handles& H, const Clipped& clipped, const MeshedDomain& M,
                       Adaptations& ad) {
  const Handles& Hm = M.handles;  // point handles left out of the domain moved onto it
  const int np = static_cast<int>(Hm.P.size());
  Clipped out;
  out.H = Hm;
  for (int j = 0; j < np; ++j) out.origin.push_back(clipped.origin[static_cast<size_t>(j)]);
  std::vector<std::string> names;
  for (int j = 0; j < np; ++j)
    names.push_back(j < static_cast<int>(Hm.names.size()) ? Hm.names[static_cast<size_t>(j)] : "");
  const size_t nw = static_cast<size_t>(H.num_weights());
  std::vector<int> missing(nw, 0), pieces(nw, 0), kept(nw, 0);
  std::vector<std::array<int, 2>> BE;
  for (Eigen::Index b = 0; b < Hm.BE.rows(); ++b) {
    const int j = np + static_cast<int>(b);
    const size_t o = static_cast<size_t>(clipped.origin[static_cast<size_t>(j)]);
    missing[o] += M.missing_samples(j);
    ++pieces[o];
    if (M.handle_samples(j) == 0) continue;
    ++kept[o];
    BE.push_back({Hm.BE(b, 0), Hm.BE(b, 1)});
    out.origin.push_back(static_cast<int>(o));
    names.push_back(j < static_cast<int>(Hm.names.size()) ? Hm.names[static_cast<size_t>(j)] : "");
  }
  for (size_t o = static_cast<size_t>(np); o < nw; ++o) {
    const int j = static_cast<int>(o);
    const Eigen::Index b = j - np;
    if (pieces[o] > 0 && kept[o] == 0)
      throw InvalidInput("character_weights: " + H.describe(j) + " from " +
                         fmt_point(H.C.row(H.BE(b, 0)).transpose()) + " to " +
                         fmt_point(H.C.row(H.BE(b, 1)).transpose()) +
                         " has no point in the meshed domain (its inside is thinner than the "
                         "domain's elements there); ask for more elements");
    if (missing[o] == 0) continue;
    ad.add("bone_clipped",
           H.describe(j) + ": " + std::to_string(missing[o]) +
               " of the points constraining it lie outside the meshed domain (the domain is "
               "coarser than the skin there, e.g. a thin gap between palm and finger); it is "
               "constrained on the " +
               std::to_string(kept[o]) + " piece" + (kept[o] == 1 ? "" : "s") +
               " the domain holds" +
               (kept[o] < pieces[o]
                    ? " (" + std::to_string(pieces[o] - kept[o]) + " piece" +
                          (pieces[o] - kept[o] == 1 ? "" : "s") + " with none left out)"
                    : std::string()));
  }
  out.H.BE.resize(static_cast<Eigen::Index>(BE.size()), 2);
  for (size_t i = 0; i < BE.size(); ++i)
    out.H.BE.row(static_cast<Eigen::Index>(i)) << BE[i][0], BE[i][1];
  bool any_name = false;
  for (const std::string& n : names) any_name |= !n.empty();
  out.H.names = any_name ? names : std::vector<std::string>();
  return out;
}

}  // namespace

CharacterWeights character_weights(const std::vector<SurfacePart>& parts, const Handles& H,
                                   const CharacterOptions& opt) {
  const auto t_start = Clock::now();
  CharacterWeights out;
  Adaptations ad(opt.strict, out.adaptations);
  // Inputs.
  if (parts.empty()) throw InvalidInput("character_weights: no surface parts");
  for (size_t p = 0; p < parts.size(); ++p) {
    const SurfacePart& part = parts[p];
    const std::string who = "character_weights: " + part_name(parts, p);
    if (part.V.cols() != 3 || part.F.cols() != 3)
      throw InvalidInput(who + ": V and F need 3 columns, have " + std::to_string(part.V.cols()) +
                         " and " + std::to_string(part.F.cols()));
    if (!part.V.allFinite()) throw InvalidInput(who + ": has non-finite vertices");
    for (Eigen::Index f = 0; f < part.F.rows(); ++f)
      for (int k = 0; k < 3; ++k)
        if (part.F(f, k) < 0 || part.F(f, k) >= part.V.rows())
          throw InvalidInput(who + ": face " + std::to_string(f) + " has vertex index " +
                             std::to_string(part.F(f, k)) + " out of range [0, " +
                             std::to_string(part.V.rows()) + ")");
  }
  if (H.dim() != 3)
    throw InvalidInput("character_weights: handles must be 3D, are " + std::to_string(H.dim()) +
                       "D");
  validate_handles(H, "character_weights");
  if (H.num_weights() == 0) throw InvalidInput("character_weights: no handles");
  int G = H.num_weights();
  if (opt.groups.size() > 0) {
    if (opt.groups.size() != H.num_weights())
      throw InvalidInput("character_weights: groups has " + std::to_string(opt.groups.size()) +
                         " entries, the handles " + std::to_string(H.num_weights()) +
                         " weight functions");
    if (opt.groups.minCoeff() < 0)
      throw InvalidInput("character_weights: groups must be non-negative");
    G = opt.groups.maxCoeff() + 1;
    std::vector<char> used(static_cast<size_t>(G), 0);
    for (Eigen::Index j = 0; j < opt.groups.size(); ++j)
      used[static_cast<size_t>(opt.groups(j))] = 1;
    for (int g = 0; g < G; ++g)
      if (!used[static_cast<size_t>(g)])
        throw InvalidInput("character_weights: group " + std::to_string(g) +
                           " has no weight function (groups must be 0..G-1, each used)");
  }
  long total_vertices = 0;
  for (const SurfacePart& p : parts) total_vertices += p.V.rows();
  Eigen::MatrixXd all_V(total_vertices, 3);
  {
    Eigen::Index at = 0;
    for (const SurfacePart& p : parts) {
      all_V.middleRows(at, p.V.rows()) = p.V;
      at += p.V.rows();
    }
  }
  if (total_vertices == 0) throw InvalidInput("character_weights: the parts have no vertices");
  const double diag = (all_V.colwise().maxCoeff() - all_V.colwise().minCoeff()).norm();
  if (!(diag > 0.0)) throw InvalidInput("character_weights: the parts have zero extent");

  // 1. Surface repair and the solid.
  Surface s = repair(parts, diag, ad);
  if (s.F.rows() == 0) throw InvalidInput("character_weights: no face of non-zero area");
  const detail::Solid solid(s.V, s.F, s.comp_of_face, kBeta);

  // 2. Which components the handles reach, directly or through overlapping components.
  const int nc = static_cast<int>(s.comps.size());
  std::vector<char> bound(static_cast<size_t>(nc), 0);
  {
    std::vector<Vec3> pts;
    for (Eigen::Index j = 0; j < H.P.size(); ++j) pts.push_back(H.C.row(H.P(j)).transpose());
    for (Eigen::Index b = 0; b < H.BE.rows(); ++b) {
      const Eigen::MatrixXd Q = segment_samples(H.C.row(H.BE(b, 0)).transpose(),
                                                H.C.row(H.BE(b, 1)).transpose(), diag / 400);
      for (Eigen::Index i = 0; i < Q.rows(); ++i) pts.push_back(Q.row(i).transpose());
    }
    Eigen::MatrixXd Q(static_cast<Eigen::Index>(pts.size()), 3);
    for (size_t i = 0; i < pts.size(); ++i)
      Q.row(static_cast<Eigen::Index>(i)) = pts[i].transpose();
    for (const auto& [c, i] : solid.inside_pairs(Q)) bound[static_cast<size_t>(c)] = 1;
  }
  {
    // Overlaps: a component with a vertex inside another (or holding one of its vertices).
    std::vector<int> comp_of_vertex(static_cast<size_t>(s.V.rows()), -1);
    for (size_t f = 0; f < s.comp_of_face.size(); ++f)
      for (int k = 0; k < 3; ++k)
        comp_of_vertex[static_cast<size_t>(s.F(static_cast<Eigen::Index>(f), k))] =
            s.comp_of_face[f];
    std::vector<std::vector<int>> touches(static_cast<size_t>(nc));
    for (const auto& [c, v] : solid.inside_pairs(s.V, &comp_of_vertex)) {
      const int cv = comp_of_vertex[static_cast<size_t>(v)];
      if (cv < 0 || cv == c) continue;
      touches[static_cast<size_t>(c)].push_back(cv);
      touches[static_cast<size_t>(cv)].push_back(c);
    }
    std::vector<int> stack;
    for (int c = 0; c < nc; ++c)
      if (bound[static_cast<size_t>(c)]) stack.push_back(c);
    while (!stack.empty()) {
      const int c = stack.back();
      stack.pop_back();
      for (int d : touches[static_cast<size_t>(c)])
        if (!bound[static_cast<size_t>(d)]) {
          bound[static_cast<size_t>(d)] = 1;
          stack.push_back(d);
        }
    }
    // Report overlaps: one line per pair of parts, or of components within a part.
    std::set<std::pair<std::string, std::string>> pairs;
    for (int c = 0; c < nc; ++c)
      for (int d : touches[static_cast<size_t>(c)]) {
        const Component& a = s.comps[static_cast<size_t>(c)];
        const Component& b = s.comps[static_cast<size_t>(d)];
        if (a.part != b.part) {
          if (a.part < b.part)
            pairs.emplace(part_name(parts, static_cast<size_t>(a.part)),
                          part_name(parts, static_cast<size_t>(b.part)));
        } else if (c < d) {
          const int n = s.comps_in_part[static_cast<size_t>(a.part)];
          pairs.emplace(a.label(parts, n), b.label(parts, n));
        }
      }
    for (const auto& [a, b] : pairs)
      ad.add("overlapping_parts",
             a + " and " + b + " overlap: the domain is the union of their solids");
  }
  if (std::none_of(bound.begin(), bound.end(), [](char b) { return b != 0; })) {
    const std::string first =
        H.P.size() > 0
            ? H.describe(0) + " at " + fmt_point(H.C.row(H.P(0)).transpose()) +
                  " lies outside the shape"
            : H.describe(0) + " from " + fmt_point(H.C.row(H.BE(0, 0)).transpose()) + " to " +
                  fmt_point(H.C.row(H.BE(0, 1)).transpose()) + " has no point inside the shape";
    throw InvalidInput("character_weights: no handle lies inside any part of the character (" +
                       first + (H.num_weights() > 1 ? ", nor does any other handle)" : ")"));
  }

  // 2b. Floating components near the bound solid (an eye in its socket, a hat just above
  // the head): their gap to it, and those within the bridge distance are joined to it by a
  // band of the domain (the points near both); the rest inherit by nearest point.
  const double bridge = opt.bridge_distance >= 0.0 ? opt.bridge_distance : 0.02 * diag;
  std::vector<double> gap(static_cast<size_t>(nc), INFINITY);
  std::vector<char> bridged(static_cast<size_t>(nc), 0);
  if (bridge > 0.0) {
    std::vector<int> bound_faces;
    for (size_t f = 0; f < s.comp_of_face.size(); ++f)
      if (bound[static_cast<size_t>(s.comp_of_face[f])]) bound_faces.push_back(static_cast<int>(f));
    const detail::NearFaces near(s.V, s.F, bound_faces, bridge);
    for (int c = 0; c < nc; ++c) {
      if (bound[static_cast<size_t>(c)]) continue;
      double& g = gap[static_cast<size_t>(c)];
      for (int f : s.comps[static_cast<size_t>(c)].faces) {
        Vec3 centroid = Vec3::Zero();
        for (int k = 0; k < 3; ++k) {
          const Vec3 p = s.V.row(s.F(f, k)).transpose();
          g = std::min(g, near.distance(p));
          centroid += p / 3.0;
        }
        g = std::min(g, near.distance(centroid));
      }
      bridged[static_cast<size_t>(c)] = g <= bridge;
    }
  }
  auto meshed = [&](int c) {
    return bound[static_cast<size_t>(c)] != 0 || bridged[static_cast<size_t>(c)] != 0;
  };

  // 3. The bound solid's surface for the mesher (compacted), with the bridged components.
  Eigen::MatrixXd Vm;
  Eigen::MatrixXi Fm;
  std::vector<int> fm_of_face(s.comp_of_face.size(), -1);  // row of s.F -> row of Fm
  {
    std::vector<int> map(static_cast<size_t>(s.V.rows()), -1);
    std::vector<int> faces;
    int nv = 0;
    for (size_t f = 0; f < s.comp_of_face.size(); ++f)
      if (meshed(s.comp_of_face[f])) {
        fm_of_face[f] = static_cast<int>(faces.size());
        faces.push_back(static_cast<int>(f));
        for (int k = 0; k < 3; ++k)
          map[static_cast<size_t>(s.F(static_cast<Eigen::Index>(f), k))] = 0;
      }
    for (int& m : map)  // in the input's order (TetGen's output depends on it)
      if (m == 0)
        m = nv++;
      else
        m = -1;
    Vm.resize(nv, 3);
    for (Eigen::Index v = 0; v < s.V.rows(); ++v)
      if (map[static_cast<size_t>(v)] >= 0) Vm.row(map[static_cast<size_t>(v)]) = s.V.row(v);
    Fm.resize(static_cast<Eigen::Index>(faces.size()), 3);
    for (size_t i = 0; i < faces.size(); ++i)
      for (int k = 0; k < 3; ++k)
        Fm(static_cast<Eigen::Index>(i), k) = map[static_cast<size_t>(s.F(faces[i], k))];
  }
  MeshingOptions mo = opt.meshing;
  mo.drop_unbound_components = true;
  mo.clip_handles = true;
  mo.graded = true;

  // 4. The size field of the bound solid (graded by its thickness and gaps; the joints'
  // depth is added once the bones are clipped), then the bones clipped to the solid, ends
  // pulled in by half the local size.
  int nmc = 0;
  const std::vector<int> mcomp = detail::face_components(Fm, Vm.rows(), &nmc);
  const detail::Solid meshed_solid(Vm, Fm, mcomp, kBeta);
  detail::DomainSizing sizing(Vm, Fm, mcomp, meshed_solid);
  out.timings.domain = since(t_start);
  const auto t_boundary = Clock::now();
  const Clipped clipped = clip_handles(
      H, solid, Vm, Fm,
      [&](const Vec3& p) { return std::min(0.5 * sizing.surface_size(p), 0.02 * diag); }, diag,
      opt.groups, ad);
  out.timings.boundary = since(t_boundary);

  // 5. The domain: the field completed by the bound handles (the bones as clipped), the
  // bands, the mesh.
  const auto t_domain = Clock::now();
  sizing.build(clipped.H, mo);
  // The bands: within the gap and half an element of both the part and the bound solid,
  // and half an element around the part (an open hair card gets a volume).
  std::vector<double> shell(static_cast<size_t>(nc), 0.0);
  {
    std::vector<int> to;
    for (size_t f = 0; f < s.comp_of_face.size(); ++f)
      if (bound[static_cast<size_t>(s.comp_of_face[f])]) to.push_back(fm_of_face[f]);
    for (int c = 0; c < nc; ++c) {
      if (!bridged[static_cast<size_t>(c)]) continue;
      SurfaceBridge b;
      double size = INFINITY;
      for (int f : s.comps[static_cast<size_t>(c)].faces) {
        b.from.push_back(fm_of_face[static_cast<size_t>(f)]);
        for (int k = 0; k < 3; ++k)
          size = std::min(size, sizing.at(s.V.row(s.F(f, k)).transpose()));
      }
      shell[static_cast<size_t>(c)] = 0.5 * size;
      b.to = to;
      b.reach = gap[static_cast<size_t>(c)] + 0.5 * size;
      b.shell = 0.5 * size;
      mo.bridges.push_back(std::move(b));
    }
  }
  out.domain = detail::mesh_surface_3d(Vm, Fm, clipped.H, mo, sizing);
  for (const std::string& note : out.domain.report.notes) {
    if (note.rfind("dropped a component", 0) == 0)
      ad.add("dropped_component", "the domain had a piece no handle reaches: " + note.substr(10) +
                                      "; the vertices there take the weights of the nearest "
                                      "bound point");
    if (note.find("is not inside the meshed domain: moved") != std::string::npos)
      ad.add("joint_clipped", note);
  }
  {
    // The domain per part (for the report): tets by their centroid's part.
    const Domain& Dm = out.domain.domain;
    Eigen::MatrixXd centroids(Dm.T.rows(), 3);
    for (Eigen::Index t = 0; t < Dm.T.rows(); ++t)
      centroids.row(t) = (Dm.V.row(Dm.T(t, 0)) + Dm.V.row(Dm.T(t, 1)) + Dm.V.row(Dm.T(t, 2)) +
                          Dm.V.row(Dm.T(t, 3))) /
                         4.0;
    out.part_domain.assign(parts.size(), PartDomain());
    std::vector<std::vector<char>> used(parts.size());
    std::set<std::pair<size_t, Eigen::Index>> counted;
    for (const auto& [c, t] : solid.inside_pairs(centroids)) {
      const size_t p = static_cast<size_t>(s.comps[static_cast<size_t>(c)].part);
      if (!counted.emplace(p, t).second) continue;
      PartDomain& pd = out.part_domain[p];
      ++pd.tets;
      if (used[p].empty()) used[p].assign(static_cast<size_t>(Dm.V.rows()), 0);
      for (int i = 0; i < 4; ++i) {
        char& u = used[p][static_cast<size_t>(Dm.T(t, i))];
        pd.vertices += !u;
        u = 1;
        for (int j = i + 1; j < 4; ++j)
          pd.mean_edge += (Dm.V.row(Dm.T(t, i)) - Dm.V.row(Dm.T(t, j))).norm() / 6.0;
      }
    }
    for (PartDomain& pd : out.part_domain)
      if (pd.tets > 0) pd.mean_edge /= static_cast<double>(pd.tets);
  }
  // TetGen 1.5 on a self-intersecting surface either says so or crashes on its own error
  // path, which one depending on its heap: one adaptation, the same words either way (the
  // meshing report has TetGen's own reason).
  const std::string& why = out.domain.report.reason;
  if (why.find("self-intersection") != std::string::npos ||
      why.find("TetGen crashed") != std::string::npos)
    ad.add("self_intersection",
           "TetGen could not mesh the surface (it intersects itself, e.g. overlapping parts "
           "joined in one mesh); the domain is the solid by winding number");
  out.timings.domain += since(t_domain);

  // 6. Boundary conditions, summed per group, on what the domain holds of each handle.
  const auto t_bc = Clock::now();
  const Domain& D = out.domain.domain;
  const Clipped held = held_by_domain(H, clipped, out.domain, ad);
  out.domain.handles = held.H;
  const BoundaryConditions bc = boundary_conditions(D.V, D.T, held.H);
  out.bc.b = bc.b;
  out.bc.bc = Eigen::MatrixXd::Zero(bc.bc.rows(), G);
  std::vector<char> active(static_cast<size_t>(G), 0);  // groups with a bound handle
  for (Eigen::Index j = 0; j < bc.bc.cols(); ++j) {
    const int o = held.origin[static_cast<size_t>(j)];
    const int g = opt.groups.size() > 0 ? opt.groups(o) : o;
    out.bc.bc.col(g) += bc.bc.col(j);
    active[static_cast<size_t>(g)] = 1;
  }
  // The groups left without any bound handle are not solved: their weight is 0.
  std::vector<int> solved;
  for (int g = 0; g < G; ++g)
    if (active[static_cast<size_t>(g)]) solved.push_back(g);
  out.timings.boundary += since(t_bc);

  // 7. Solve (the bound groups), the others' columns zero.
  const auto t_solve = Clock::now();
  if (static_cast<int>(solved.size()) == G) {
    out.result = bbw(D.V, D.T, out.bc.b, out.bc.bc, opt.solve);
  } else {
    Eigen::MatrixXd bcs(out.bc.bc.rows(), static_cast<Eigen::Index>(solved.size()));
    for (size_t k = 0; k < solved.size(); ++k)
      bcs.col(static_cast<Eigen::Index>(k)) = out.bc.bc.col(solved[k]);
    BbwResult r = bbw(D.V, D.T, out.bc.b, bcs, opt.solve);
    out.result = r;
    out.result.W = Eigen::MatrixXd::Zero(r.W.rows(), G);
    HandleReport zero;  // exact: the weight is 0 everywhere
    zero.error_bound = zero.output_error_bound = 0.0;
    const bool per_handle = r.handles.size() == solved.size();  // not one coupled report
    if (per_handle) out.result.handles.assign(static_cast<size_t>(G), zero);
    for (size_t k = 0; k < solved.size(); ++k) {
      out.result.W.col(solved[k]) = r.W.col(static_cast<Eigen::Index>(k));
      if (per_handle) out.result.handles[static_cast<size_t>(solved[k])] = r.handles[k];
    }
  }
  out.timings.solve = since(t_solve);
  if (out.result.status == SolveStatus::cancelled)
    throw Cancelled("character_weights: cancelled during the solve");

  // 8. Every input vertex: located in the domain, or at its nearest point (parts no
  // handle reaches, and the hair between the surface and the domain's boundary).
  const auto t_embed = Clock::now();
  const Embedding E = embed_points(D, all_V, INFINITY);
  const Eigen::MatrixXd W = interpolate(D, E, out.result.W).cwiseMax(0.0).cwiseMin(1.0);
  // Report the parts bound by their nearest point.
  {
    std::vector<double> far(static_cast<size_t>(nc), 0.0);
    std::vector<int> comp_of_vertex(static_cast<size_t>(s.V.rows()), -1);
    for (size_t f = 0; f < s.comp_of_face.size(); ++f)
      for (int k = 0; k < 3; ++k)
        comp_of_vertex[static_cast<size_t>(s.F(static_cast<Eigen::Index>(f), k))] =
            s.comp_of_face[f];
    long stray = 0;
    for (Eigen::Index v = 0; v < total_vertices; ++v) {
      const int c = comp_of_vertex[static_cast<size_t>(s.vertex_of_input[static_cast<size_t>(v)])];
      if (c < 0)
        ++stray;
      else
        far[static_cast<size_t>(c)] = std::max(far[static_cast<size_t>(c)], E.distance(v));
    }
    auto pct = [&](double x) { return fmt(100.0 * x / diag) + "%"; };
    for (int c = 0; c < nc; ++c) {
      if (bound[static_cast<size_t>(c)]) continue;
      const Component& comp = s.comps[static_cast<size_t>(c)];
      const std::string who = comp.label(parts, s.comps_in_part[static_cast<size_t>(comp.part)]) +
                              " (" + std::to_string(comp.vertices) + " vertices)";
      const double g = gap[static_cast<size_t>(c)], d = far[static_cast<size_t>(c)];
      if (bridged[static_cast<size_t>(c)]) {
        ad.add("bridged_part",
               who + " touches no bone: joined to the bound solid across its gap of " + fmt(g) +
                   " (" + pct(g) + " of the character's size; gaps up to " + fmt(bridge) + ", " +
                   pct(bridge) + ", are bridged) by a band of the domain within " +
                   fmt(g + shell[static_cast<size_t>(c)]) + " of both, and a shell " +
                   fmt(shell[static_cast<size_t>(c)]) + " thick around it" +
                   (d > 0.0 ? "; its vertices outside the domain (at most " + fmt(d) +
                                  " away) take the weights of the nearest point of it"
                            : std::string()));
        continue;
      }
      ad.add("inherited_part",
             who +
                 " touches no bone and overlaps no part that does, and its gap to the bound "
                 "solid (" +
                 (std::isfinite(g) ? fmt(g) + ", " + pct(g) : "more than " + fmt(bridge)) +
                 " of the character's size) is wider than the bridge distance (" + fmt(bridge) +
                 "): each vertex takes the weights of the nearest point of the bound solid (at "
                 "most " +
                 fmt(d) + " away, " + pct(d) + ")");
    }
    if (stray > 0)
      ad.add("loose_vertices", std::to_string(stray) +
                                   " vertices used by no face of non-zero area take the weights "
                                   "of the nearest point of the solid");
  }
  Eigen::Index at = 0;
  for (const SurfacePart& p : parts) {
    Eigen::MatrixXd Wp = W.middleRows(at, p.V.rows());
    // Rows sum to 1 again after the clamp (it only removes rounding).
    for (Eigen::Index i = 0; i < Wp.rows(); ++i) {
      const double sum = Wp.row(i).sum();
      if (sum > 0.0) Wp.row(i) /= sum;
    }
    out.W.push_back(std::move(Wp));
    at += p.V.rows();
  }
  out.timings.embed = since(t_embed);
  out.timings.total = since(t_start);
  return out;
}

}  // namespace bbw
