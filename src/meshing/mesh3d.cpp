// 3D domain meshing: a closed surface through TetGen with the handles' samples inserted,
// and the robust winding-number path for everything else (Jacobson et al. 2013).
#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <numeric>
#include <sstream>
#include <unordered_map>

#include "bbw/error.hpp"
#include "bbw/meshing.hpp"
#include "copyleft/tetgen/tetgen.hpp"
#include "meshing/mesh3d_detail.hpp"
#include "meshing/near_faces.hpp"
#include "meshing/parallel_for.hpp"
#include "meshing/sizing.hpp"
#include "meshing/solid.hpp"
#include "meshing/triangle_bvh.hpp"

namespace bbw {

namespace {

using Vec3 = Eigen::Vector3d;

// Far-field factor of the winding numbers (classification at 1/2 stays exact).
constexpr double kBeta = 2.0;

std::string fmt(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", x);
  return buf;
}
std::string fmt_point(const Vec3& p) {
  return "(" + fmt(p(0)) + ", " + fmt(p(1)) + ", " + fmt(p(2)) + ")";
}

void progress(const MeshingOptions& opt, double f, const char* stage) {
  if (opt.progress && !opt.progress(f, stage)) throw Cancelled("mesh_surface_3d: cancelled");
}

// Edge statistics of a triangle surface: what decides between TetGen and the robust path.
struct SurfaceCheck {
  long boundary_edges = 0;     // used by one face
  long nonmanifold_edges = 0;  // used by more than two faces
  long misoriented_edges = 0;  // two faces using it in the same direction
  long degenerate_faces = 0;   // repeated corner or zero area
  double signed_volume = 0.0;
  double median_edge = 0.0;
  bool clean() const {
    return boundary_edges == 0 && nonmanifold_edges == 0 && misoriented_edges == 0 &&
           degenerate_faces == 0;
  }
  std::string describe() const {
    std::ostringstream s;
    bool first = true;
    auto item = [&](long n, const char* what) {
      if (n == 0) return;
      s << (first ? "" : ", ") << n << " " << what;
      first = false;
    };
    item(boundary_edges, "boundary edges");
    item(nonmanifold_edges, "non-manifold edges");
    item(misoriented_edges, "inconsistently oriented edges");
    item(degenerate_faces, "degenerate faces");
    return s.str();
  }
};

SurfaceCheck check_surface(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  SurfaceCheck c;
  struct Half {
    int a, b;  // sorted
    int dir;   // +1: a -> b
  };
  std::vector<Half> h;
  h.reserve(static_cast<size_t>(3 * F.rows()));
  std::vector<double> lengths;
  lengths.reserve(h.capacity());
  const double diag = (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Vec3 p0 = V.row(F(f, 0)), p1 = V.row(F(f, 1)), p2 = V.row(F(f, 2));
    const double area2 = (p1 - p0).cross(p2 - p0).norm();
    if (F(f, 0) == F(f, 1) || F(f, 1) == F(f, 2) || F(f, 2) == F(f, 0) ||
        !(area2 > 1e-14 * diag * diag)) {
      ++c.degenerate_faces;
      continue;
    }
    c.signed_volume += p0.dot(p1.cross(p2)) / 6.0;
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      h.push_back(a < b ? Half{a, b, 1} : Half{b, a, -1});
      lengths.push_back((V.row(a) - V.row(b)).norm());
    }
  }
  std::sort(h.begin(), h.end(),
            [](const Half& x, const Half& y) { return x.a != y.a ? x.a < y.a : x.b < y.b; });
  for (size_t i = 0; i < h.size();) {
    size_t j = i;
    int sum = 0;
    while (j < h.size() && h[j].a == h[i].a && h[j].b == h[i].b) sum += h[j++].dir;
    const size_t n = j - i;
    if (n == 1)
      ++c.boundary_edges;
    else if (n > 2)
      ++c.nonmanifold_edges;
    else if (sum != 0)
      ++c.misoriented_edges;
    i = j;
  }
  if (!lengths.empty()) {
    auto mid = lengths.begin() + static_cast<long>(lengths.size() / 2);
    std::nth_element(lengths.begin(), mid, lengths.end());
    c.median_edge = *mid;
  }
  return c;
}

// A point the domain must contain as a vertex, and who asked for it.
struct Sample {
  Vec3 p;
  int weight;  // the handle's weight index (or -1 for a cage-only vertex)
  std::string who;
};

struct Vec3Hash {
  size_t operator()(const Vec3& p) const {
    size_t h = 0;
    for (int c = 0; c < 3; ++c) h = h * 1000003u ^ std::hash<double>()(p(c) + 0.0);
    return h;
  }
};
struct Vec3Eq {
  bool operator()(const Vec3& a, const Vec3& b) const { return a == b; }
};

// Samples of every handle: point handles and cage vertices as they are; bones and cage
// edges at spacing at most spacing(x), ends included, in at least two pieces (so a bone
// between two others has a sample of its own, where only its weight is 1).
std::vector<Sample> handle_samples(const Handles& H,
                                   const std::function<double(const Vec3&)>& spacing) {
  std::vector<Sample> s;
  std::vector<int> weight_of_vertex(static_cast<size_t>(H.C.rows()), -1);
  for (Eigen::Index j = 0; j < H.P.size(); ++j) {
    weight_of_vertex[static_cast<size_t>(H.P(j))] = static_cast<int>(j);
    s.push_back(
        {H.C.row(H.P(j)).transpose(), static_cast<int>(j), H.describe(static_cast<int>(j))});
  }
  auto segment = [&](int a, int b, int weight, const std::string& who) {
    const Vec3 pa = H.C.row(a).transpose(), pb = H.C.row(b).transpose();
    const double len = (pb - pa).norm();
    // Walk from a by the local spacing, then stretch the walk to end at b.
    std::vector<double> ts{0.0};
    double t = 0.0, end = 1.0;
    while (len > 0.0 && ts.size() < 100000) {
      const double step = std::max(spacing(pa + t * (pb - pa)), 1e-9 * len) / len;
      if (t + step >= 1.0) {
        end = t + step;
        break;
      }
      t += step;
      ts.push_back(t);
    }
    if (ts.size() < 2) ts = {0.0, 0.5}, end = 1.0;
    for (double& x : ts) x /= end;
    for (double x : ts) s.push_back({x == 0.0 ? pa : Vec3(pa + x * (pb - pa)), weight, who});
    s.push_back({pb, weight, who});
  };
  for (Eigen::Index b = 0; b < H.BE.rows(); ++b) {
    const int j = static_cast<int>(H.P.size() + b);
    segment(H.BE(b, 0), H.BE(b, 1), j, H.describe(j));
  }
  for (Eigen::Index e = 0; e < H.CE.rows(); ++e)
    segment(H.CE(e, 0), H.CE(e, 1), weight_of_vertex[static_cast<size_t>(H.CE(e, 0))],
            "cage edge " + std::to_string(e));
  return s;
}

// Removes unreferenced vertices, orients every tet positively (det[b-a, c-a, d-a] > 0) and
// drops tets of zero volume.
Domain compact(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T, const std::vector<int>& keep) {
  std::vector<int> map(static_cast<size_t>(V.rows()), -1);
  int nv = 0;
  std::vector<int> kept;
  for (int t : keep) {
    const Vec3 a = V.row(T(t, 0)), b = V.row(T(t, 1)), c = V.row(T(t, 2)), d = V.row(T(t, 3));
    if ((b - a).dot((c - a).cross(d - a)) == 0.0) continue;
    kept.push_back(t);
    for (int k = 0; k < 4; ++k)
      if (map[static_cast<size_t>(T(t, k))] < 0) map[static_cast<size_t>(T(t, k))] = nv++;
  }
  Domain D;
  D.V.resize(nv, 3);
  for (Eigen::Index v = 0; v < V.rows(); ++v)
    if (map[static_cast<size_t>(v)] >= 0) D.V.row(map[static_cast<size_t>(v)]) = V.row(v);
  D.T.resize(static_cast<Eigen::Index>(kept.size()), 4);
  for (size_t i = 0; i < kept.size(); ++i) {
    const int t = kept[i];
    for (int k = 0; k < 4; ++k)
      D.T(static_cast<Eigen::Index>(i), k) = map[static_cast<size_t>(T(t, k))];
    const Vec3 a = D.V.row(D.T(static_cast<Eigen::Index>(i), 0)),
               b = D.V.row(D.T(static_cast<Eigen::Index>(i), 1)),
               c = D.V.row(D.T(static_cast<Eigen::Index>(i), 2)),
               d = D.V.row(D.T(static_cast<Eigen::Index>(i), 3));
    if ((b - a).dot((c - a).cross(d - a)) < 0.0)
      std::swap(D.T(static_cast<Eigen::Index>(i), 2), D.T(static_cast<Eigen::Index>(i), 3));
  }
  return D;
}

int find_root(std::vector<int>& parent, int x) {
  while (parent[static_cast<size_t>(x)] != x) {
    parent[static_cast<size_t>(x)] = parent[static_cast<size_t>(parent[static_cast<size_t>(x)])];
    x = parent[static_cast<size_t>(x)];
  }
  return x;
}

// Every sample must be a domain vertex, and every connected component of the domain must
// hold one; throws InvalidInput naming the handle or the component.
// With drop_unbound, components holding no sample are removed from D instead (one note
// each in *notes).
// With missing (one flag per sample), a sample that is not a domain vertex is flagged
// instead of refused; flagged samples on entry (left out of the mesh) are skipped.
void check_domain(Domain& D, const std::vector<Sample>& samples, const std::string& method,
                  bool drop_unbound, std::vector<std::string>* notes,
                  std::vector<char>* missing = nullptr) {
  std::unordered_map<Vec3, int, Vec3Hash, Vec3Eq> at;
  at.reserve(static_cast<size_t>(D.V.rows()));
  for (Eigen::Index v = 0; v < D.V.rows(); ++v)
    at.emplace(D.V.row(v).transpose(), static_cast<int>(v));
  std::vector<int> parent(static_cast<size_t>(D.V.rows()));
  std::iota(parent.begin(), parent.end(), 0);
  for (Eigen::Index t = 0; t < D.T.rows(); ++t)
    for (int k = 1; k < 4; ++k) {
      const int a = find_root(parent, D.T(t, 0)), b = find_root(parent, D.T(t, k));
      if (a != b) parent[static_cast<size_t>(std::max(a, b))] = std::min(a, b);
    }
  std::vector<char> touched(static_cast<size_t>(D.V.rows()), 0);
  for (size_t i = 0; i < samples.size(); ++i) {
    const Sample& s = samples[i];
    if (missing && (*missing)[i]) continue;
    const auto it = at.find(s.p);
    if (it == at.end() && missing) {
      (*missing)[i] = 1;
      continue;
    }
    if (it == at.end())
      throw InvalidInput("mesh_surface_3d: " + s.who + " at " + fmt_point(s.p) +
                         " is not inside the meshed domain (" + method +
                         "): it lies outside the shape or too close to its surface");
    touched[static_cast<size_t>(find_root(parent, it->second))] = 1;
  }
  // Components in order of their smallest vertex.
  std::map<int, std::pair<long, Eigen::Vector3d>> untouched;  // root -> (#tets, sum of centroids)
  for (Eigen::Index t = 0; t < D.T.rows(); ++t) {
    const int r = find_root(parent, D.T(t, 0));
    if (touched[static_cast<size_t>(r)]) continue;
    auto& e = untouched.try_emplace(r, 0L, Vec3::Zero()).first->second;
    ++e.first;
    for (int k = 0; k < 4; ++k) e.second += D.V.row(D.T(t, k)).transpose() / 4.0;
  }
  if (!untouched.empty() && drop_unbound) {
    std::vector<int> keep;
    for (Eigen::Index t = 0; t < D.T.rows(); ++t)
      if (touched[static_cast<size_t>(find_root(parent, D.T(t, 0)))])
        keep.push_back(static_cast<int>(t));
    for (const auto& [r, info] : untouched)
      notes->push_back("dropped a component of the domain that touches no handle (" +
                       std::to_string(info.first) + " tets around " +
                       fmt_point(info.second / static_cast<double>(info.first)) + ")");
    const Domain full = D;
    D = compact(full.V, full.T, keep);
    return;
  }
  if (!untouched.empty()) {
    std::vector<int> roots;
    for (Eigen::Index v = 0; v < D.V.rows(); ++v)
      if (find_root(parent, static_cast<int>(v)) == v) roots.push_back(static_cast<int>(v));
    const auto& [root, info] = *untouched.begin();
    const long index = std::find(roots.begin(), roots.end(), root) - roots.begin();
    throw InvalidInput("mesh_surface_3d: component " + std::to_string(index + 1) + " of " +
                       std::to_string(roots.size()) + " of the shape (" +
                       std::to_string(info.first) + " tets around " +
                       fmt_point(info.second / static_cast<double>(info.first)) +
                       ") touches no handle, so its weights would be undefined" +
                       (untouched.size() > 1
                            ? " (" + std::to_string(untouched.size() - 1) + " more such components)"
                            : std::string()) +
                       "; add a handle inside it or remove it from the surface");
  }
}

// The bands of MeshingOptions::bridges as an inside test.
class Bands {
 public:
  Bands(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
        const std::vector<SurfaceBridge>& bridges) {
    for (const SurfaceBridge& b : bridges) {
      if (b.from.empty() || b.to.empty() || !(b.reach > 0.0)) continue;
      Band band;
      band.reach = b.reach;
      band.shell = std::max(b.shell, 0.0);
      band.lo = Vec3::Constant(INFINITY);
      band.hi = Vec3::Constant(-INFINITY);
      for (int f : b.from)
        for (int k = 0; k < 3; ++k) {
          band.lo = band.lo.cwiseMin(V.row(F(f, k)).transpose());
          band.hi = band.hi.cwiseMax(V.row(F(f, k)).transpose());
        }
      const double pad = std::max(b.reach, band.shell);
      band.lo.array() -= pad;
      band.hi.array() += pad;
      std::vector<int> to;  // only the faces that can be within reach of the box
      for (int f : b.to) {
        Vec3 lo = V.row(F(f, 0)).transpose(), hi = lo;
        for (int k = 1; k < 3; ++k) {
          lo = lo.cwiseMin(V.row(F(f, k)).transpose());
          hi = hi.cwiseMax(V.row(F(f, k)).transpose());
        }
        if ((hi.array() >= band.lo.array() - b.reach).all() &&
            (lo.array() <= band.hi.array() + b.reach).all())
          to.push_back(f);
      }
      if (to.empty()) continue;
      band.from = std::make_unique<detail::NearFaces>(V, F, b.from, pad);
      band.to = std::make_unique<detail::NearFaces>(V, F, to, b.reach);
      bands_.push_back(std::move(band));
    }
  }
  bool empty() const { return bands_.empty(); }
  bool inside(const Vec3& p) const {
    for (const Band& b : bands_) {
      if (!(p.array() >= b.lo.array()).all() || !(p.array() <= b.hi.array()).all()) continue;
      const double d = b.from->distance(p);
      if (d <= b.shell || (d <= b.reach && b.to->within(p, b.reach))) return true;
    }
    return false;
  }

 private:
  struct Band {
    double reach = 0.0, shell = 0.0;
    Vec3 lo, hi;
    std::unique_ptr<detail::NearFaces> from, to;
  };
  std::vector<Band> bands_;
};

// Graded: one point of the surface per leaf of the size field: a vertex where the leaf
// holds one, else a point of a face larger than the leaves around it.
Eigen::MatrixXd graded_surface(const detail::DomainSizing& sizing, const Eigen::MatrixXd& V,
                               const Eigen::MatrixXi& F) {
  std::unordered_map<int, char> taken;
  std::vector<Vec3> pts;
  for (Eigen::Index v = 0; v < V.rows(); ++v)
    if (taken.emplace(sizing.tree().leaf_at(V.row(v).transpose()), 1).second)
      pts.push_back(V.row(v).transpose());
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Vec3 a = V.row(F(f, 0)).transpose(), b = V.row(F(f, 1)).transpose(),
               c = V.row(F(f, 2)).transpose();
    const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
    const double size = std::min({sizing.at(a), sizing.at(b), sizing.at(c)});
    if (!(longest > size)) continue;
    const int m = std::min(32, static_cast<int>(std::ceil(2.0 * longest / size)));
    for (int i = 0; i <= m; ++i)
      for (int j = 0; i + j <= m; ++j) {
        const Vec3 p =
            a + (static_cast<double>(i) / m) * (b - a) + (static_cast<double>(j) / m) * (c - a);
        if (taken.emplace(sizing.tree().leaf_at(p), 1).second) pts.push_back(p);
      }
  }
  Eigen::MatrixXd P(static_cast<Eigen::Index>(pts.size()), 3);
  for (size_t i = 0; i < pts.size(); ++i) P.row(static_cast<Eigen::Index>(i)) = pts[i].transpose();
  return P;
}

// Graded: the interior points, the centres of the size field's leaves inside the shape (or
// in a band), at least `clearance` times their size from the surface, in leaves holding
// none of the points already placed.
Eigen::MatrixXd graded_interior(const detail::DomainSizing& sizing, const Eigen::MatrixXd& placed,
                                const detail::Solid& shape, const Bands& bands,
                                const detail::TriangleBvh& surface, double clearance) {
  const detail::SizeOctree& t = sizing.tree();
  std::vector<char> occupied(t.nodes().size(), 0);
  for (Eigen::Index i = 0; i < placed.rows(); ++i)
    occupied[static_cast<size_t>(t.leaf_at(placed.row(i).transpose()))] = 1;
  std::vector<int> cand;
  for (int l : t.leaves())
    if (!occupied[static_cast<size_t>(l)]) cand.push_back(l);
  Eigen::MatrixXd Q(static_cast<Eigen::Index>(cand.size()), 3);
  for (size_t i = 0; i < cand.size(); ++i)
    Q.row(static_cast<Eigen::Index>(i)) =
        t.nodes()[static_cast<size_t>(cand[i])].centre().transpose();
  const Eigen::VectorXd w = shape.evaluate(Q);
  std::vector<int> in;
  for (size_t i = 0; i < cand.size(); ++i) {
    const Vec3 c = Q.row(static_cast<Eigen::Index>(i)).transpose();
    if (w(static_cast<Eigen::Index>(i)) > 0.5 || (!bands.empty() && bands.inside(c)))
      in.push_back(static_cast<int>(i));
  }
  std::vector<char> keep(in.size(), 0);
  detail::parallel_for_items(
      in.size(),
      [&](size_t k) {
        const Vec3 c = Q.row(in[k]).transpose();
        const double size = t.nodes()[static_cast<size_t>(cand[static_cast<size_t>(in[k])])].size;
        keep[k] = surface.distance(c) >= clearance * size;
      },
      4096, 64);
  Eigen::MatrixXd P(std::count(keep.begin(), keep.end(), 1), 3);
  Eigen::Index at = 0;
  for (size_t k = 0; k < in.size(); ++k)
    if (keep[k]) P.row(at++) = Q.row(in[k]);
  return P;
}

std::string switch_number(double x) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.10g", x);
  return buf;
}

}  // namespace

namespace {

MeshedDomain mesh_impl(const Eigen::MatrixXd& V_in, const Eigen::MatrixXi& F_in, const Handles& H,
                       const MeshingOptions& opt, const detail::DomainSizing* given) {
  const auto t0 = std::chrono::steady_clock::now();
  if (V_in.cols() != 3 || V_in.rows() < 4 || F_in.cols() != 3 || F_in.rows() < 4)
    throw InvalidInput(
        "mesh_surface_3d: need a triangle surface (V #V by 3, F #F by 3) with at "
        "least 4 vertices and faces, got V " +
        std::to_string(V_in.rows()) + " by " + std::to_string(V_in.cols()) + ", F " +
        std::to_string(F_in.rows()) + " by " + std::to_string(F_in.cols()));
  if (!V_in.allFinite()) throw InvalidInput("mesh_surface_3d: the surface has non-finite vertices");
  for (Eigen::Index f = 0; f < F_in.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      if (F_in(f, k) < 0 || F_in(f, k) >= V_in.rows())
        throw InvalidInput("mesh_surface_3d: face " + std::to_string(f) + " has vertex index " +
                           std::to_string(F_in(f, k)) + " out of range");
  if (H.dim() != 3)
    throw InvalidInput("mesh_surface_3d: handles must be 3D, are " + std::to_string(H.dim()) + "D");
  validate_handles(H, "mesh_surface_3d");
  if (H.num_weights() == 0) throw InvalidInput("mesh_surface_3d: no handles");
  if (!(opt.radius_edge >= 1.0) || !(opt.max_volume >= 0.0) || opt.target_elements < 0)
    throw InvalidInput(
        "mesh_surface_3d: need radius_edge >= 1, max_volume >= 0, target_elements >= 0");
  progress(opt, 0.0, "meshing");

  MeshedDomain out;
  MeshingReport& rep = out.report;
  SurfaceCheck sc = check_surface(V_in, F_in);
  Eigen::MatrixXi F = F_in;
  if (sc.signed_volume < 0.0) {
    F.col(1).swap(F.col(2));
    sc.signed_volume = -sc.signed_volume;
    rep.notes.push_back("the surface is oriented inward; its faces were flipped");
  }
  const Vec3 lo = V_in.colwise().minCoeff().transpose(), hi = V_in.colwise().maxCoeff().transpose();
  const double diag = (hi - lo).norm();
  if (!(diag > 0.0)) throw InvalidInput("mesh_surface_3d: the surface has zero extent");

  // The shape the handles must lie in: the surface, or a closed cage that encloses it.
  // Inside/outside by the union of the components' solids: no face orientation matters.
  int ncomp = 0;
  const std::vector<int> comp = detail::face_components(F, V_in.rows(), &ncomp);
  const detail::Solid surface_wn(V_in, F, comp, kBeta);
  Eigen::MatrixXi CF = H.CF;
  bool cage_domain = false;
  Eigen::MatrixXd Vcage;
  if (CF.rows() >= 4) {
    Vcage = H.C;
    const SurfaceCheck cc = check_surface(Vcage, CF);
    if (cc.signed_volume < 0.0) CF.col(1).swap(CF.col(2));
    if (cc.boundary_edges == 0 && cc.nonmanifold_edges == 0) {
      const detail::WindingNumberTree cage_wn(Vcage, CF, kBeta);
      cage_domain = cage_wn.evaluate(V_in).minCoeff() > 0.5;
    }
  }
  std::unique_ptr<detail::Solid> cage_tree;
  if (cage_domain) {
    cage_tree = std::make_unique<detail::Solid>(
        Vcage, CF, std::vector<int>(static_cast<size_t>(CF.rows()), 0), kBeta);
    rep.notes.push_back("the closed cage encloses the surface: the domain is the cage's interior");
  }
  const detail::Solid& shape_wn = cage_domain ? *cage_tree : surface_wn;
  const Eigen::MatrixXd& shape_V = cage_domain ? Vcage : V_in;

  // Volume of the shape: exact for a clean closed surface, else by the winding number on a
  // grid over the bounding box.
  double volume = sc.signed_volume;
  if (!sc.clean() || cage_domain) {
    const Vec3 slo = shape_V.colwise().minCoeff().transpose(),
               shi = shape_V.colwise().maxCoeff().transpose();
    constexpr int n = 24;
    Eigen::MatrixXd G(n * n * n, 3);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        for (int k = 0; k < n; ++k)
          G.row((i * n + j) * n + k) =
              slo + (shi - slo).cwiseProduct(Vec3((i + 0.5) / n, (j + 0.5) / n, (k + 0.5) / n));
    const Eigen::VectorXd w = shape_wn.evaluate(G);
    volume = (shi - slo).prod() * static_cast<double>((w.array() > 0.5).count()) / (n * n * n);
  }
  // Graded sizes: the field over space (the character path passes the one it clipped the
  // bones with). Not for a cage's interior.
  std::unique_ptr<detail::DomainSizing> own_sizing;
  const detail::DomainSizing* sizing = cage_domain ? nullptr : given;
  if (!sizing && opt.graded && !cage_domain) {
    own_sizing = std::make_unique<detail::DomainSizing>(V_in, F, comp, shape_wn);
    own_sizing->build(H, opt);
    sizing = own_sizing.get();
  }
  if (sizing) rep.notes.push_back(sizing->describe());
  // Without a size, a domain of about kDefaultTets tets: enough for smooth weights, and a
  // solve of seconds to a minute (an unbounded quality mesh of a fine surface is huge).
  constexpr int kDefaultTets = 50000;
  const int target = sizing ? static_cast<int>(static_cast<double>(sizing->estimated_vertices()) *
                                               detail::kTetsPerVertex)
                            : (opt.target_elements > 0 ? opt.target_elements : kDefaultTets);
  double max_volume = sizing ? 0.0 : opt.max_volume;
  if (!sizing && max_volume == 0.0 && volume > 0.0) max_volume = 1.5 * volume / target;
  // Sample spacing: the edge of a regular tet of the largest volume, and no longer than the
  // surface's typical edge (the mesh is finest there).
  double h = sc.median_edge > 0.0 ? sc.median_edge : diag / 50.0;
  if (max_volume > 0.0) h = std::min(h, std::cbrt(6.0 * std::sqrt(2.0) * max_volume));
  // A surface much finer than the wanted domain would set the element count by itself: then
  // the robust path meshes a subsample of its vertices (one per cell of size h) and the
  // spacing follows the volume bound alone.
  // Graded: the surface is subsampled (one point per cube of the size field) when it has
  // more than half the vertices the domain is to have.
  const bool too_fine =
      sizing ? 2.0 * static_cast<double>(V_in.rows()) >
                   static_cast<double>(sizing->estimated_vertices())
             : max_volume > 0.0 && 2.0 * static_cast<double>(V_in.rows()) > volume / max_volume;
  if (too_fine && !sizing) h = std::cbrt(6.0 * std::sqrt(2.0) * max_volume);
  const std::function<double(const Vec3&)> spacing = [&](const Vec3& p) {
    return 0.5 * (sizing ? sizing->at(p) : h);
  };

  // Handles inside the shape: point handles, and bones / cage edges sampled densely.
  progress(opt, 0.1, "meshing");
  // Half the local edge, so the domain's edges along a bone (which TetGen may refine
  // further near a thin part) stay no longer than the edges around it.
  const std::vector<Sample> samples = handle_samples(H, spacing);
  {
    const double check = std::min(sizing ? diag / 200.0 : h, diag / 200.0) / 2.0;
    const std::vector<Sample> fine = handle_samples(H, [check](const Vec3&) { return check; });
    Eigen::MatrixXd Q(static_cast<Eigen::Index>(fine.size()), 3);
    for (size_t i = 0; i < fine.size(); ++i)
      Q.row(static_cast<Eigen::Index>(i)) = fine[i].p.transpose();
    const Eigen::VectorXd w = opt.clip_handles ? Eigen::VectorXd() : shape_wn.evaluate(Q);
    for (size_t i = 0; i < fine.size() && !opt.clip_handles; ++i) {
      if (w(static_cast<Eigen::Index>(i)) > 0.5) continue;
      const bool is_point = fine[i].weight >= 0 && fine[i].weight < H.P.size();
      throw InvalidInput("mesh_surface_3d: " + fine[i].who +
                         (is_point ? " at " + fmt_point(fine[i].p) + " lies outside the shape"
                                   : " leaves the shape at " + fmt_point(fine[i].p)) +
                         " (winding number " + fmt(w(static_cast<Eigen::Index>(i))) + " <= 0.5)");
    }
  }
  // With clip_handles, samples outside the shape are left out of the mesh (missing).
  std::vector<char> missing(samples.size(), 0);
  if (opt.clip_handles) {
    Eigen::MatrixXd Q(static_cast<Eigen::Index>(samples.size()), 3);
    for (size_t i = 0; i < samples.size(); ++i)
      Q.row(static_cast<Eigen::Index>(i)) = samples[i].p.transpose();
    const Eigen::VectorXd w = shape_wn.evaluate(Q);
    for (size_t i = 0; i < samples.size(); ++i)
      missing[i] = !(w(static_cast<Eigen::Index>(i)) > 0.5);
  }
  // Deduplicate samples (shared joints, a sample on a surface vertex).
  std::unordered_map<Vec3, int, Vec3Hash, Vec3Eq> index;
  Eigen::MatrixXd points(V_in.rows() + static_cast<Eigen::Index>(samples.size()) + 8, 3);
  points.topRows(V_in.rows()) = V_in;
  int np = static_cast<int>(V_in.rows());
  for (int v = 0; v < np; ++v) index.emplace(V_in.row(v).transpose(), v);
  std::vector<int> sample_point(samples.size(), -1);
  for (size_t i = 0; i < samples.size(); ++i) {
    if (missing[i]) continue;
    const auto [it, fresh] = index.emplace(samples[i].p, np);
    if (fresh) points.row(np++) = samples[i].p.transpose();
    sample_point[i] = it->second;
  }
  std::vector<int> cage_point(static_cast<size_t>(H.C.rows()), -1);
  for (Eigen::Index c = 0; c < H.C.rows(); ++c) {
    const auto it = index.find(H.C.row(c).transpose());
    if (it != index.end()) cage_point[static_cast<size_t>(c)] = it->second;
  }
  Eigen::MatrixXi cage_faces(CF.rows(), 3);
  for (Eigen::Index f = 0; f < CF.rows(); ++f)
    for (int k = 0; k < 3; ++k) cage_faces(f, k) = cage_point[static_cast<size_t>(CF(f, k))];

  std::string quality = "pq" + switch_number(opt.radius_edge);
  if (max_volume > 0.0) quality += "a" + switch_number(max_volume);
  progress(opt, 0.2, "meshing");
  // Graded: the surface's faces, for the interior points' clearance.
  std::unique_ptr<detail::TriangleBvh> surface_bvh;
  if (sizing) surface_bvh = std::make_unique<detail::TriangleBvh>(V_in, F);
  const Bands bands(V_in, F, opt.bridges);
  bool done = false;
  if (!sc.clean()) {
    rep.reason = "the surface is not a closed manifold (" + sc.describe() + ")";
  } else if (too_fine) {
    rep.reason = "the surface has " + std::to_string(V_in.rows()) + " vertices, more than " +
                 (sizing ? "half the " + std::to_string(sizing->estimated_vertices()) +
                               " the graded domain is to have: one surface point is meshed "
                               "per cube of the size field"
                         : "a domain of about " +
                               std::to_string(static_cast<long>(volume / max_volume * 1.5)) +
                               " tets resolves: its vertices are subsampled at spacing " + fmt(h));
  } else if (opt.force_robust) {
    rep.reason = "the robust path was asked for";
  } else if (!opt.bridges.empty()) {
    rep.reason = "floating parts are joined by bands of the domain (winding-number path)";
  } else {
    // Faces: only those of real (non-degenerate) triangles: the surface is clean here.
    Eigen::MatrixXi facets(F.rows() + cage_faces.rows(), 3);
    facets << F, cage_faces;
    Eigen::MatrixXd plc = points.topRows(np);
    if (sizing) {
      // Graded: the size field's interior points, half a cube clear of the surface.
      const Eigen::MatrixXd inner =
          graded_interior(*sizing, plc, shape_wn, Bands(V_in, F, {}), *surface_bvh, 0.5);
      plc.conservativeResize(np + inner.rows(), 3);
      plc.bottomRows(inner.rows()) = inner;
    }
    // Y keeps the surface unsplit, so a fine surface does not force a fine quality mesh
    // next to it (without Y the arm's 8k-vertex surface gives 350k tets for a 50k target).
    // TetGen 1.5 with Y may however add no interior points at all on a coarse surface (a
    // box gives 6 tets): then, or when Y fails, mesh again letting it split the surface.
    tetgen::TetgenResult r = tetgen::tetrahedralize(plc, facets, quality + "YQ");
    if (!r.ok() || r.T.rows() < target / 10) {
      const std::string why = r.ok() ? "keeping the surface unsplit (Y) gave only " +
                                           std::to_string(r.T.rows()) + " tets"
                                     : "keeping the surface unsplit (Y) failed: " + r.message;
      tetgen::TetgenResult split = tetgen::tetrahedralize(plc, facets, quality + "Q");
      if (split.ok() || !r.ok()) {
        r = std::move(split);
        if (r.ok()) rep.notes.push_back("TetGen split the surface: " + why);
      }
    }
    if (r.code == 1) throw ResourceLimit("mesh_surface_3d: TetGen ran out of memory");
    if (r.ok()) {
      std::vector<int> all(static_cast<size_t>(r.T.rows()));
      std::iota(all.begin(), all.end(), 0);
      out.domain = compact(r.V, r.T, all);
      // Every handle sample inside must be a domain vertex; TetGen may merge one with a
      // surface point near it: then the robust path, which keeps them all.
      std::unordered_map<Vec3, int, Vec3Hash, Vec3Eq> at;
      for (Eigen::Index v = 0; v < out.domain.V.rows(); ++v)
        at.emplace(out.domain.V.row(v).transpose(), static_cast<int>(v));
      long lost = 0;
      for (size_t i = 0; i < samples.size(); ++i) lost += !missing[i] && !at.count(samples[i].p);
      if (lost == 0) {
        rep.method = "tetgen";
        rep.reason = "the surface is closed and manifold (" + std::to_string(F.rows()) + " faces)";
        done = true;
      } else {
        rep.reason = "TetGen left " + std::to_string(lost) +
                     " handle samples out of its mesh (too close to the surface)";
      }
    } else {
      rep.reason = r.message + " (TetGen code " + std::to_string(r.code) + ")";
    }
  }
  if (!done) {
    // Robust path: mesh the points inside a padded box, keep the tets whose centroid has
    // winding number above 1/2.
    rep.method = "winding-number";
    const Vec3 slo = shape_V.colwise().minCoeff().transpose().cwiseMin(lo);
    const Vec3 shi = shape_V.colwise().maxCoeff().transpose().cwiseMax(hi);
    const double pad = 0.05 * (shi - slo).norm() + 2.0 * (sizing ? sizing->bulk() : h);
    const Vec3 blo = slo.array() - pad, bhi = shi.array() + pad;
    for (int c = 0; c < 8; ++c)
      points.row(np + c) << (c & 1 ? bhi(0) : blo(0)), (c & 2 ? bhi(1) : blo(1)),
          (c & 4 ? bhi(2) : blo(2));
    Eigen::MatrixXi box(12, 3);
    box << 0, 2, 3, 0, 3, 1, 4, 5, 7, 4, 7, 6, 0, 1, 5, 0, 5, 4, 2, 6, 7, 2, 7, 3, 0, 4, 6, 0, 6, 2,
        1, 3, 7, 1, 7, 5;
    box.array() += np;
    Eigen::MatrixXd cloud = points.topRows(np + 8);
    Eigen::MatrixXi cloud_box = box;
    const int ns = np - static_cast<int>(V_in.rows());
    if (sizing) {
      // One surface point per cube of the size field, then the handle samples and the box.
      const Eigen::MatrixXd surf = graded_surface(*sizing, V_in, F);
      cloud.resize(surf.rows() + ns + 8, 3);
      cloud.topRows(surf.rows()) = surf;
      cloud.bottomRows(ns + 8) = points.middleRows(V_in.rows(), ns + 8);
      cloud_box.array() += static_cast<int>(cloud.rows()) - (np + 8);
      rep.notes.push_back(std::to_string(surf.rows()) + " points of the surface were meshed (" +
                          std::to_string(V_in.rows()) + " vertices)");
    } else if (too_fine) {
      // One surface vertex per grid cell, then the handle samples and the box.
      std::unordered_map<long, int> cell;
      std::vector<int> pick;
      for (int v = 0; v < V_in.rows(); ++v) {
        const Eigen::Vector3d g = ((V_in.row(v).transpose() - blo) / h).array().floor();
        const long key = (static_cast<long>(g(0)) * 1000003L + static_cast<long>(g(1))) * 1000003L +
                         static_cast<long>(g(2));
        if (cell.emplace(key, v).second) pick.push_back(v);
      }
      cloud.resize(static_cast<Eigen::Index>(pick.size()) + ns + 8, 3);
      for (size_t i = 0; i < pick.size(); ++i)
        cloud.row(static_cast<Eigen::Index>(i)) = V_in.row(pick[i]);
      cloud.bottomRows(ns + 8) = points.middleRows(V_in.rows(), ns + 8);
      cloud_box.array() += static_cast<int>(cloud.rows()) - (np + 8);
      rep.notes.push_back(std::to_string(pick.size()) + " of the surface's " +
                          std::to_string(V_in.rows()) + " vertices were meshed");
    }
    std::string robust_switches = "pq" + switch_number(opt.radius_edge) + "Q";
    if (sizing) {
      // The size field's interior points, a quarter of a cube clear of the surface.
      const Eigen::MatrixXd inner =
          graded_interior(*sizing, cloud, shape_wn, bands, *surface_bvh, 0.25);
      Eigen::MatrixXd filled(cloud.rows() + inner.rows(), 3);
      filled << cloud, inner;
      cloud.swap(filled);
    } else if (max_volume > 0.0) {
      // Size the inside by a grid of points in the shape (about 6 tets per grid cube)
      // rather than by a volume bound over the whole box, most of which is thrown away.
      const double s = std::cbrt(4.0 * max_volume);
      std::unordered_map<long, int> occupied;
      auto key = [&](const Vec3& p) {
        const Eigen::Vector3d g = ((p - blo) / s).array().floor();
        return (static_cast<long>(g(0)) * 1000003L + static_cast<long>(g(1))) * 1000003L +
               static_cast<long>(g(2));
      };
      for (Eigen::Index i = 0; i < cloud.rows(); ++i)
        occupied.emplace(key(cloud.row(i).transpose()), 1);
      const Vec3 slo2 = shape_V.colwise().minCoeff().transpose(),
                 shi2 = shape_V.colwise().maxCoeff().transpose();
      const Eigen::Vector3i n = ((shi2 - slo2) / s).array().ceil().cast<int>().cwiseMax(1);
      std::vector<Vec3> grid;
      for (int i = 0; i < n(0); ++i)
        for (int j = 0; j < n(1); ++j)
          for (int k = 0; k < n(2); ++k) {
            const Vec3 p = slo2 + s * Vec3(i + 0.5, j + 0.5, k + 0.5);
            if (!occupied.count(key(p))) grid.push_back(p);
          }
      Eigen::MatrixXd G(static_cast<Eigen::Index>(grid.size()), 3);
      for (size_t i = 0; i < grid.size(); ++i)
        G.row(static_cast<Eigen::Index>(i)) = grid[i].transpose();
      const Eigen::VectorXd gw = shape_wn.evaluate(G);
      std::vector<char> in(static_cast<size_t>(G.rows()));
      long nin = 0;
      for (Eigen::Index i = 0; i < G.rows(); ++i) {
        in[static_cast<size_t>(i)] =
            gw(i) > 0.5 || (!bands.empty() && bands.inside(G.row(i).transpose()));
        nin += in[static_cast<size_t>(i)];
      }
      Eigen::MatrixXd filled(cloud.rows() + nin, 3);
      filled.topRows(cloud.rows()) = cloud;
      Eigen::Index at = cloud.rows();
      for (Eigen::Index i = 0; i < G.rows(); ++i)
        if (in[static_cast<size_t>(i)]) filled.row(at++) = G.row(i);
      cloud.swap(filled);
    }
    const auto tg = std::chrono::steady_clock::now();
    const tetgen::TetgenResult r = tetgen::tetrahedralize(cloud, cloud_box, robust_switches);
    const auto tw = std::chrono::steady_clock::now();
    if (r.code == 1) throw ResourceLimit("mesh_surface_3d: TetGen ran out of memory");
    if (!r.ok())
      throw InvalidInput("mesh_surface_3d: the robust path failed too: " + r.message +
                         " meshing the points in a box");
    progress(opt, 0.6, "meshing");
    Eigen::MatrixXd centroids(r.T.rows(), 3);
    for (Eigen::Index t = 0; t < r.T.rows(); ++t)
      centroids.row(t) =
          (r.V.row(r.T(t, 0)) + r.V.row(r.T(t, 1)) + r.V.row(r.T(t, 2)) + r.V.row(r.T(t, 3))) / 4.0;
    const Eigen::VectorXd w = shape_wn.evaluate(centroids);
    std::vector<char> kept(static_cast<size_t>(r.T.rows()), 0);
    long banded = 0;
    for (Eigen::Index t = 0; t < r.T.rows(); ++t)
      if (w(t) > 0.5) {
        kept[static_cast<size_t>(t)] = 1;
      } else if (!bands.empty() && bands.inside(centroids.row(t).transpose())) {
        kept[static_cast<size_t>(t)] = 1;
        ++banded;
      }
    // Every handle sample inside the shape is a domain vertex: one whose tets all have
    // their centroid outside (a bone in a part thinner than the tets around it) keeps the
    // tet around it that is most inside.
    long rescued = 0;
    {
      std::unordered_map<Vec3, int, Vec3Hash, Vec3Eq> sample_at;
      for (size_t i = 0; i < samples.size(); ++i)
        if (!missing[i]) sample_at.emplace(samples[i].p, -1);
      for (Eigen::Index v = 0; v < r.V.rows(); ++v) {
        const auto it = sample_at.find(r.V.row(v).transpose());
        if (it != sample_at.end() && it->second < 0) it->second = static_cast<int>(v);
      }
      std::unordered_map<int, std::pair<double, int>> best;  // vertex -> (w, tet); w -inf: held
      for (const auto& [p, v] : sample_at)
        if (v >= 0) best.emplace(v, std::make_pair(-INFINITY, -1));
      for (Eigen::Index t = 0; t < r.T.rows(); ++t)
        for (int k = 0; k < 4; ++k) {
          const auto it = best.find(r.T(t, k));
          if (it == best.end() || it->second.second == -2) continue;
          if (kept[static_cast<size_t>(t)]) {
            it->second.second = -2;  // held by a kept tet
            continue;
          }
          bool corner = false;  // a tet reaching the padding box is never kept
          for (int m = 0; m < 4; ++m)
            corner |= ((r.V.row(r.T(t, m)).transpose().array() == blo.array()) ||
                       (r.V.row(r.T(t, m)).transpose().array() == bhi.array()))
                          .any();
          if (!corner && w(t) > it->second.first) it->second = {w(t), static_cast<int>(t)};
        }
      for (const auto& [v, b] : best)
        if (b.second >= 0 && !kept[static_cast<size_t>(b.second)]) {
          kept[static_cast<size_t>(b.second)] = 1;
          ++rescued;
        }
    }
    std::vector<int> keep;
    for (Eigen::Index t = 0; t < r.T.rows(); ++t)
      if (kept[static_cast<size_t>(t)]) keep.push_back(static_cast<int>(t));
    if (banded > 0)
      rep.notes.push_back(std::to_string(banded) +
                          " tets outside the surface kept in the bands joining floating parts");
    if (rescued > 0)
      rep.notes.push_back(std::to_string(rescued) +
                          " tets kept to hold handle samples in parts thinner than the tets "
                          "around them");
    rep.notes.push_back(
        "TetGen " + fmt(std::chrono::duration<double>(tw - tg).count()) + " s for " +
        std::to_string(r.T.rows()) + " tets in the box (" + std::to_string(cloud.rows()) +
        " points, " + std::to_string(r.V.rows() - cloud.rows()) +
        " added for quality), winding numbers " +
        fmt(std::chrono::duration<double>(std::chrono::steady_clock::now() - tw).count()) + " s");
    if (keep.empty()) throw InvalidInput("mesh_surface_3d: no tetrahedron lies inside the shape");
    out.domain = compact(r.V, r.T, keep);
    rep.notes.push_back(
        "the domain's boundary follows the surface up to one tet (its surface "
        "vertices are domain vertices where a kept tet uses them)");
  }
  progress(opt, 0.9, "meshing");
  check_domain(out.domain, samples, rep.method, opt.drop_unbound_components, &rep.notes,
               opt.clip_handles ? &missing : nullptr);
  out.handles = H;
  out.handle_samples = Eigen::VectorXi::Zero(H.num_weights());
  out.missing_samples = Eigen::VectorXi::Zero(H.num_weights());
  {
    // A sample is a handle's own when no other weight function samples the same point.
    std::unordered_map<Vec3, int, Vec3Hash, Vec3Eq> claimed_by;  // -2: several
    for (const Sample& sm : samples) {
      const auto [it, fresh] = claimed_by.emplace(sm.p, sm.weight);
      if (!fresh && it->second != sm.weight) it->second = -2;
    }
    for (size_t i = 0; i < samples.size(); ++i) {
      const int j = samples[i].weight;
      if (j < 0 || j >= H.num_weights()) continue;
      out.missing_samples(j) += missing[i];
      out.handle_samples(j) += !missing[i] && claimed_by[samples[i].p] == j;
    }
  }
  // A point handle left out: at the nearest domain vertex instead.
  for (size_t i = 0; i < samples.size(); ++i) {
    const int j = samples[i].weight;
    if (!missing[i] || j < 0 || j >= H.P.size() || H.CE.rows() > 0 || H.CF.rows() > 0) continue;
    Eigen::Index v = 0;
    (out.domain.V.rowwise() - samples[i].p.transpose()).rowwise().squaredNorm().minCoeff(&v);
    out.handles.C.row(H.P(j)) = out.domain.V.row(v);
    rep.notes.push_back(samples[i].who + " at " + fmt_point(samples[i].p) +
                        " is not inside the meshed domain: moved to its nearest vertex " +
                        fmt_point(out.domain.V.row(v).transpose()));
  }
  rep.vertices = out.domain.V.rows();
  rep.elements = out.domain.T.rows();
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  progress(opt, 1.0, "meshing");
  return out;
}

}  // namespace

MeshedDomain mesh_surface_3d(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Handles& H,
                             const MeshingOptions& opt) {
  return mesh_impl(V, F, H, opt, nullptr);
}

namespace detail {
MeshedDomain mesh_surface_3d(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Handles& H,
                             const MeshingOptions& opt, const DomainSizing& sizing) {
  return mesh_impl(V, F, H, opt, &sizing);
}
}  // namespace detail

}  // namespace bbw
