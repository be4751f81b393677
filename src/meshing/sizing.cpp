#include "meshing/sizing.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <unordered_map>

#include "meshing/parallel_for.hpp"
#include "meshing/triangle_bvh.hpp"

namespace bbw::detail {

namespace {

using Vec3 = Eigen::Vector3d;

// Elements across a part's thickness, and across a gap between two parts.
constexpr double kAcross = 3.0;
constexpr double kGap = 1.0;
// The wanted edge on a bone and at a joint: these times the depth under the skin (the
// weights change fastest around joints, over about that depth).
constexpr double kBone = 0.3;
constexpr double kJoint = 0.2;
// Sizes grow by at most this per unit distance.
constexpr double kGradation = 0.5;
// The largest element edge, as a fraction of the bounding-box diagonal.
constexpr double kCap = 1.0 / 8.0;
// The default budget: domain vertices per surface vertex, within [lo, hi].
constexpr double kDefaultPerVertex = 1.0;
constexpr double kDefaultMaxPerVertex = 3.0;
constexpr long kDefaultMin = 3000, kDefaultMax = 12000;
// A source keeps a child cube's list when it can bring the field there below this many
// child sizes (exact values where a leaf can be refined: within 2.5 of its size).
constexpr double kKeep = 2.5;

std::string fmt(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", x);
  return buf;
}

// Rays and cells cost more than embed's points: a chunk of 64, a thread per 512.
template <class Fn>
void parallel_for(long n, Fn fn) {
  parallel_for_items(n, fn, 512, 64);
}

double box_distance(const Vec3& p, const Vec3& lo, double size) {
  const Vec3 hi = lo.array() + size;
  return (lo - p).cwiseMax(p - hi).cwiseMax(0.0).norm();
}

}  // namespace

int SizeOctree::leaf_at(const Vec3& p) const {
  int n = 0;
  while (nodes_[static_cast<size_t>(n)].child >= 0) {
    const Node& x = nodes_[static_cast<size_t>(n)];
    const Vec3 c = x.centre();
    n = x.child + (p(0) >= c(0) ? 1 : 0) + (p(1) >= c(1) ? 2 : 0) + (p(2) >= c(2) ? 4 : 0);
  }
  return n;
}

SizeField::SizeField(std::vector<SizeSource> sources, double gradation)
    : src_(std::move(sources)), g_(gradation) {
  min_h_ = INFINITY;
  for (const SizeSource& s : src_) min_h_ = std::min(min_h_, s.h);
}

SizeOctree SizeField::refine(const Vec3& lo, double root, double bulk, double scale,
                             double min_size, const Solid& solid, const TriangleBvh& bvh) const {
  SizeOctree t;
  t.nodes_.push_back({lo, root, INFINITY, -1});
  std::vector<int> all(src_.size());
  for (size_t i = 0; i < src_.size(); ++i) all[i] = static_cast<int>(i);
  // 1. By the features.
  refine_node(t, 0, all, scale, min_size);
  // 2. By the bulk size, only where the cube is inside the solid or meets its surface (not
  // in the padding around it), a level at a time so the inside tests run in batches.
  const double top = scale * bulk;
  auto split = [&](int node) {
    const int first = static_cast<int>(t.nodes_.size());
    const SizeOctree::Node n = t.nodes_[static_cast<size_t>(node)];
    t.nodes_[static_cast<size_t>(node)].child = first;
    const double half = 0.5 * n.size;
    for (int k = 0; k < 8; ++k)
      t.nodes_.push_back(
          {n.lo + half * Vec3(k & 1 ? 1 : 0, k & 2 ? 1 : 0, k & 4 ? 1 : 0), half, n.f, -1});
    return first;
  };
  std::vector<int> todo;
  for (size_t i = 0; i < t.nodes_.size(); ++i)
    if (t.nodes_[i].child < 0 && t.nodes_[i].size > top) todo.push_back(static_cast<int>(i));
  while (!todo.empty()) {
    Eigen::MatrixXd Q(static_cast<Eigen::Index>(todo.size()), 3);
    for (size_t i = 0; i < todo.size(); ++i)
      Q.row(static_cast<Eigen::Index>(i)) =
          t.nodes_[static_cast<size_t>(todo[i])].centre().transpose();
    const Eigen::VectorXd w = solid.evaluate(Q);
    std::vector<double> d(todo.size());
    parallel_for(static_cast<long>(todo.size()),
                 [&](long i) { d[static_cast<size_t>(i)] = bvh.distance(Q.row(i).transpose()); });
    std::vector<int> next;
    for (size_t i = 0; i < todo.size(); ++i) {
      const double size = t.nodes_[static_cast<size_t>(todo[i])].size;
      const double reach = 0.87 * size;  // half the cube's diagonal
      const bool inside = w(static_cast<Eigen::Index>(i)) > 0.5;
      if (!inside && d[i] > reach) continue;
      if (inside && d[i] > reach) {
        // Wholly inside: split down to the bulk size without more tests.
        std::vector<int> stack{todo[i]};
        while (!stack.empty()) {
          const int n = stack.back();
          stack.pop_back();
          if (t.nodes_[static_cast<size_t>(n)].size <= top) continue;
          const int first = split(n);
          for (int k = 0; k < 8; ++k) stack.push_back(first + k);
        }
        continue;
      }
      const int first = split(todo[i]);
      if (0.5 * size > top)
        for (int k = 0; k < 8; ++k) next.push_back(first + k);
    }
    todo.swap(next);
  }
  for (size_t i = 0; i < t.nodes_.size(); ++i)
    if (t.nodes_[i].child < 0) t.leaves_.push_back(static_cast<int>(i));
  return t;
}

void SizeField::refine_node(SizeOctree& t, int node, const std::vector<int>& list, double scale,
                            double min_size) const {
  const Vec3 lo = t.nodes_[static_cast<size_t>(node)].lo;
  const double size = t.nodes_[static_cast<size_t>(node)].size;
  const Vec3 c = lo.array() + 0.5 * size;
  double f = INFINITY;
  for (int i : list) {
    const SizeSource& s = src_[static_cast<size_t>(i)];
    f = std::min(f, s.h + g_ * std::max(0.0, (c - s.p).norm() - s.r));
  }
  t.nodes_[static_cast<size_t>(node)].f = f;
  if (size <= scale * f || 0.5 * size < min_size) return;
  const int first = static_cast<int>(t.nodes_.size());
  t.nodes_[static_cast<size_t>(node)].child = first;
  const double half = 0.5 * size;
  for (int k = 0; k < 8; ++k)
    t.nodes_.push_back(
        {lo + half * Vec3(k & 1 ? 1 : 0, k & 2 ? 1 : 0, k & 4 ? 1 : 0), half, INFINITY, -1});
  std::vector<int> sub;
  sub.reserve(list.size());
  const double keep = kKeep * half / scale;
  for (int k = 0; k < 8; ++k) {
    const Vec3 clo = t.nodes_[static_cast<size_t>(first + k)].lo;
    sub.clear();
    for (int i : list) {
      const SizeSource& s = src_[static_cast<size_t>(i)];
      if (s.h + g_ * std::max(0.0, box_distance(s.p, clo, half) - s.r) < keep) sub.push_back(i);
    }
    refine_node(t, first + k, sub, scale, min_size);
  }
}

DomainSizing::DomainSizing(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                           const std::vector<int>& component, const Solid& solid)
    : solid_(&solid), surface_vertices_(V.rows()) {
  lo_ = V.colwise().minCoeff().transpose();
  hi_ = V.colwise().maxCoeff().transpose();
  const Vec3 lo = lo_, hi = hi_;
  const double diag = (hi - lo).norm();
  const double cap = kCap * diag;
  const double floor_h = 1e-4 * diag;

  // 1. The faces bounding the solid: not those inside another component (overlaps).
  std::vector<char> internal(static_cast<size_t>(F.rows()), 0);
  {
    Eigen::MatrixXd Q(F.rows(), 3);
    for (Eigen::Index f = 0; f < F.rows(); ++f)
      Q.row(f) = (V.row(F(f, 0)) + V.row(F(f, 1)) + V.row(F(f, 2))) / 3.0;
    for (const auto& [c, f] : solid.inside_pairs(Q, &component))
      internal[static_cast<size_t>(f)] = 1;
  }
  std::vector<int> outer;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    if (!internal[static_cast<size_t>(f)]) outer.push_back(static_cast<int>(f));
  if (outer.empty())
    for (Eigen::Index f = 0; f < F.rows(); ++f) outer.push_back(static_cast<int>(f));
  bvh_ = std::make_unique<TriangleBvh>(V, F, outer);
  const TriangleBvh& bvh = *bvh_;

  // 2. Points on the bounding faces (centroids of sub-triangles no larger than a cell),
  // one per cell of a grid.
  struct SurfacePoint {
    Vec3 p, n;
  };
  std::vector<SurfacePoint> pts;
  for (double cell = diag / 256.0;; cell *= 1.3) {
    pts.clear();
    std::unordered_map<long long, char> taken;
    auto key = [&](const Vec3& p) {
      const Eigen::Vector3d g = ((p - lo) / cell).array().floor();
      return (static_cast<long long>(g(0)) * 1048576LL + static_cast<long long>(g(1))) * 1048576LL +
             static_cast<long long>(g(2));
    };
    for (int f : outer) {
      const Vec3 a = V.row(F(f, 0)).transpose(), b = V.row(F(f, 1)).transpose(),
                 c = V.row(F(f, 2)).transpose();
      const Vec3 n = (b - a).cross(c - a);
      if (!(n.norm() > 0.0)) continue;
      const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
      const int m = std::clamp(static_cast<int>(std::ceil(longest / cell)), 1, 16);
      for (int i = 0; i < m; ++i)
        for (int j = 0; i + j < m; ++j)
          for (int up = 0; up < (i + j + 1 < m ? 2 : 1); ++up) {
            // Sub-triangle (i, j) of the m-division, pointing up or down: its centroid.
            const double u = up ? (i + 2.0 / 3.0) / m : (i + 1.0 / 3.0) / m;
            const double v = up ? (j + 2.0 / 3.0) / m : (j + 1.0 / 3.0) / m;
            const Vec3 p = a + u * (b - a) + v * (c - a);
            if (taken.emplace(key(p), 1).second) pts.push_back({p, n.normalized()});
          }
    }
    if (pts.size() <= 60000) break;
  }

  // 3. Thickness and gap at each surface point: the median of five rays about the normal,
  // on each side; the side whose ray's midpoint is inside gives the thickness.
  const long np = static_cast<long>(pts.size());
  Eigen::MatrixXd along(np, 2);
  Eigen::MatrixXd mid(2 * np, 3);
  parallel_for(np, [&](long i) {
    const Vec3 n = pts[static_cast<size_t>(i)].n;
    const Vec3 u = n.unitOrthogonal(), w = n.cross(u);
    for (int side = 0; side < 2; ++side) {
      const Vec3 d = side == 0 ? n : Vec3(-n);
      double t[5];
      const Vec3 dirs[5] = {d, (d + 0.3 * u).normalized(), (d - 0.3 * u).normalized(),
                            (d + 0.3 * w).normalized(), (d - 0.3 * w).normalized()};
      for (int r = 0; r < 5; ++r)
        t[r] = bvh.ray(pts[static_cast<size_t>(i)].p, dirs[r], 1e-6 * diag, 2.0 * diag);
      std::sort(t, t + 5);
      along(i, side) = t[2];
      const double s = std::isfinite(t[2]) ? 0.5 * t[2] : 1e-6 * diag;
      mid.row(2 * i + side) = (pts[static_cast<size_t>(i)].p + s * d).transpose();
    }
  });
  const Eigen::VectorXd wmid = solid.evaluate(mid);
  std::vector<SizeSource> sources;
  for (long i = 0; i < np; ++i) {
    double thickness = INFINITY, gap = INFINITY;
    for (int side = 0; side < 2; ++side) {
      const double t = along(i, side);
      if (!std::isfinite(t)) continue;
      if (wmid(2 * i + side) > 0.5)
        thickness = std::min(thickness, t);
      else
        gap = std::min(gap, t);
    }
    double h = thickness / kAcross;
    SizeSource::Kind kind = SizeSource::thickness;
    if (std::isfinite(gap)) {
      const double hg = std::max(
          gap / kGap, std::isfinite(thickness) ? thickness / (2.0 * kAcross) : 1e-3 * diag);
      if (hg < h) h = hg, kind = SizeSource::gap;
    }
    h = std::max(h, floor_h);
    if (!(h < cap)) continue;
    thin_sources_ += h < 0.25 * cap;
    sources.push_back({pts[static_cast<size_t>(i)].p, h, kind});
  }

  sources_ = std::move(sources);
}

double DomainSizing::surface_size(const Vec3& p) const {
  double f = kCap * (hi_ - lo_).norm();
  for (const SizeSource& s : sources_) f = std::min(f, s.h + kGradation * (p - s.p).norm());
  return f;
}

void DomainSizing::build(const Handles& H, const MeshingOptions& opt) {
  const Vec3 lo = lo_, hi = hi_;
  const double diag = (hi - lo).norm();
  const double cap = kCap * diag;
  const double floor_h = 1e-4 * diag;
  const Solid& solid = *solid_;
  const TriangleBvh& bvh = *bvh_;
  std::vector<SizeSource> sources = sources_;
  // 4. Bones and joints: the depth under the skin.
  std::vector<std::pair<Vec3, bool>> hp;  // (point, is a joint)
  for (Eigen::Index j = 0; j < H.P.size(); ++j) hp.emplace_back(H.C.row(H.P(j)).transpose(), true);
  // A joint where bones meet is where their weights turn over; a chain's free end is not.
  std::vector<int> degree(static_cast<size_t>(H.C.rows()), 0);
  for (Eigen::Index b = 0; b < H.BE.rows(); ++b)
    for (int k = 0; k < 2; ++k) ++degree[static_cast<size_t>(H.BE(b, k))];
  for (Eigen::Index b = 0; b < H.BE.rows(); ++b) {
    const Vec3 a = H.C.row(H.BE(b, 0)).transpose(), c = H.C.row(H.BE(b, 1)).transpose();
    const int n = std::max(2, static_cast<int>(std::ceil((c - a).norm() / (diag / 400.0))));
    for (int k = 0; k <= n; ++k)
      hp.emplace_back(a + (c - a) * (static_cast<double>(k) / n),
                      (k == 0 && degree[static_cast<size_t>(H.BE(b, 0))] > 1) ||
                          (k == n && degree[static_cast<size_t>(H.BE(b, 1))] > 1));
  }
  long joint_sources = 0;
  if (!hp.empty()) {
    Eigen::MatrixXd Q(static_cast<Eigen::Index>(hp.size()), 3);
    for (size_t i = 0; i < hp.size(); ++i) Q.row(static_cast<Eigen::Index>(i)) = hp[i].first;
    const Eigen::VectorXd w = solid.evaluate(Q);
    std::vector<double> depth(hp.size(), INFINITY);
    // The depth: the median distance to the skin over 14 directions (about the part's
    // radius for a joint on its axis, and still that for one near the skin).
    parallel_for(static_cast<long>(hp.size()), [&](long i) {
      if (!(w(i) > 0.5)) return;
      const Vec3 o = hp[static_cast<size_t>(i)].first;
      double t[14];
      int k = 0;
      for (int a = 0; a < 3; ++a)
        for (int sg = -1; sg <= 1; sg += 2) {
          Vec3 d = Vec3::Zero();
          d(a) = sg;
          t[k++] = bvh.ray(o, d, 0.0, 2.0 * diag);
        }
      for (int c = 0; c < 8; ++c) {
        const Vec3 d = Vec3(c & 1 ? 1 : -1, c & 2 ? 1 : -1, c & 4 ? 1 : -1).normalized();
        t[k++] = bvh.ray(o, d, 0.0, 2.0 * diag);
      }
      std::sort(t, t + 14);
      depth[static_cast<size_t>(i)] = std::min(t[7], 2.0 * diag);
    });
    for (size_t i = 0; i < hp.size(); ++i) {
      if (!std::isfinite(depth[i])) continue;
      const double h = std::max((hp[i].second ? kJoint : kBone) * depth[i], floor_h);
      if (!(h < cap)) continue;
      joint_sources += hp[i].second;
      sources.push_back({hp[i].first, h, hp[i].second ? SizeSource::joint : SizeSource::bone,
                         hp[i].second ? depth[i] : 0.0});
    }
  }
  // 5. A reference octree (bulk at the cap) and its inside cubes: the quadrature that
  // estimates how many vertices a (bulk, scale) gives.
  const double extent = (hi - lo).maxCoeff() * 1.002 + 1e-12 * diag;
  const Vec3 centre = 0.5 * (lo + hi);
  const double min_size = 0.5 * floor_h;
  // Domain vertices per inside leaf: the surface points, and the points TetGen adds for
  // quality (measured on the arm and the procedural character).
  constexpr double kVerticesPerLeaf = 1.8;
  std::vector<std::pair<double, double>> cells;  // (volume, f) of the inside leaves
  auto estimate = [&](double bulk, double scale) {
    double sum = 0.0;
    for (const auto& [vol, f] : cells) {
      const double k = f < bulk ? std::ceil(std::log2(bulk / f) - 1e-9) : 0.0;
      const double s = scale * bulk * std::exp2(-k);
      sum += vol / (s * s * s);
    }
    return kVerticesPerLeaf * sum;
  };
  // A joint where bones meet holds its size over a ball of its depth (the weights turn
  // over there). Where the budget cannot afford that, every size is scaled up (step 6)
  // rather than the balls dropped: on the procedural character the balls at the default
  // budget give fewer vertices and closer weights than joints as points (docs/characters.md).
  all_sources_ = sources;
  const auto field_ptr = std::make_unique<SizeField>(std::move(sources), kGradation);
  {
    const SizeField& field = *field_ptr;
    finest_ = std::isfinite(field.min_source()) ? field.min_source() : cap;
    const SizeOctree ref =
        field.refine(centre.array() - 0.5 * extent, extent, cap, 1.0, min_size, solid, bvh);
    Eigen::MatrixXd Q(static_cast<Eigen::Index>(ref.leaves().size()), 3);
    for (size_t i = 0; i < ref.leaves().size(); ++i)
      Q.row(static_cast<Eigen::Index>(i)) =
          ref.nodes()[static_cast<size_t>(ref.leaves()[i])].centre().transpose();
    const Eigen::VectorXd w = solid.evaluate(Q);
    for (size_t i = 0; i < ref.leaves().size(); ++i) {
      if (!(w(static_cast<Eigen::Index>(i)) > 0.5)) continue;
      const SizeOctree::Node& n = ref.nodes()[static_cast<size_t>(ref.leaves()[i])];
      cells.emplace_back(n.size * n.size * n.size, n.f);
    }
  }
  const SizeField& field = *field_ptr;
  // 6. The budget.
  std::string budget;
  double points = 0.0;
  bulk_ = cap;
  scale_ = 1.0;
  if (opt.max_volume > 0.0) {
    bulk_ = std::min(cap, std::cbrt(6.0 * std::sqrt(2.0) * opt.max_volume));
    budget = "bulk edge " + fmt(bulk_) + " (a regular tet of the largest volume " +
             fmt(opt.max_volume) + ")";
  } else {
    const double need = estimate(cap, 1.0);
    if (opt.target_elements > 0) {
      points = opt.target_elements / kTetsPerVertex;
      budget = std::to_string(opt.target_elements) + " tets asked for";
    } else {
      // The surface's vertex count, raised where the features need more, up to three
      // times the surface's count (then the whole field is scaled up: a rougher answer).
      const double nv = static_cast<double>(surface_vertices_);
      const double lo_budget = std::max<double>(kDefaultMin, kDefaultPerVertex * nv);
      const double hi_budget =
          std::min<double>(kDefaultMax, std::max<double>(kDefaultMin, kDefaultMaxPerVertex * nv));
      points = std::min(lo_budget, hi_budget);
      budget = "the default for " + std::to_string(surface_vertices_) + " surface vertices";
      if (need > points) {
        points = std::min(need, std::max(points, hi_budget));
        budget += " (raised to " + std::to_string(static_cast<long>(points)) +
                  " vertices: the features need " + std::to_string(static_cast<long>(need)) + ")";
      }
    }
    if (need >= points) {
      // Coarser than the features want: the whole field scaled up.
      double a = 0.0, b = std::log(1e4);
      for (int it = 0; it < 50; ++it) {
        const double m = 0.5 * (a + b);
        (estimate(cap, std::exp(m)) > points ? a : b) = m;
      }
      scale_ = std::exp(b);
      if (scale_ > 1.0 + 1e-6)
        budget += "; coarser than the features want (every size x" + fmt(scale_) + ")";
    } else {
      double a = std::log(0.5 * finest_), b = std::log(cap);
      for (int it = 0; it < 50; ++it) {
        const double m = 0.5 * (a + b);
        (estimate(std::exp(m), 1.0) > points ? a : b) = m;
      }
      bulk_ = std::exp(b);
    }
  }
  // 7. The octree itself, its root a power of two times the bulk size.
  const double top = scale_ * bulk_;
  const double root = top * std::exp2(std::max(0.0, std::ceil(std::log2(extent / top))));
  tree_ = field.refine(centre.array() - 0.5 * root, root, bulk_, scale_, min_size, solid, bvh);
  estimate_ = static_cast<long>(estimate(bulk_, scale_));
  describe_ = "graded domain: element edges from " + fmt(scale_ * finest_) + " to " +
              fmt(scale_ * bulk_) + " (" + std::to_string(thin_sources_) +
              " surface points thinner than the bulk, " + std::to_string(joint_sources) +
              " joints), about " + std::to_string(estimate_) + " vertices for " + budget;
}

}  // namespace bbw::detail
