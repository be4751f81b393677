// Bundled examples: grid-meshed shapes with handles placed on grid vertices (see
// include/bbw/examples.hpp for the shapes and conventions).
#include "bbw/examples.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <map>
#include <numbers>

#include "bbw/error.hpp"

namespace bbw {
namespace {

// Grid points are integer index pairs; positions are index * h, computed the same way
// for vertices and handles so handles coincide with vertices bit for bit.
struct GridPoint {
  int i, j, k = 0;
};

// Union jack triangulation of the grid cells with corners in [i0, i1] x [j0, j1], keeping a
// cell (both its triangles) when keep(ci, cj) holds at its centre (in index units): whole
// cells give straight boundaries along grid lines where single triangles would leave a
// sawtooth. Unreferenced vertices are dropped; the rest keep row-major order (j outer, i
// inner).
using GridTriangle = std::array<std::array<int, 2>, 3>;  // corners as (i, j)

void union_jack(int i0, int i1, int j0, int j1, double h,
                const std::function<bool(const GridTriangle&)>& keep, Eigen::MatrixXd& V,
                Eigen::MatrixXi& T) {
  const int ni = i1 - i0 + 1;
  auto id = [&](int i, int j) { return (j - j0) * ni + (i - i0); };
  std::vector<std::array<int, 3>> tris;
  auto add = [&](const GridTriangle& c) {
    if (keep(c)) tris.push_back({id(c[0][0], c[0][1]), id(c[1][0], c[1][1]), id(c[2][0], c[2][1])});
  };
  for (int j = j0; j < j1; ++j)
    for (int i = i0; i < i1; ++i) {
      if (((i + j) & 1) == 0) {  // "/" diagonal; counter-clockwise triangles
        add({{{i, j}, {i + 1, j}, {i + 1, j + 1}}});
        add({{{i, j}, {i + 1, j + 1}, {i, j + 1}}});
      } else {  // "\" diagonal
        add({{{i, j}, {i + 1, j}, {i, j + 1}}});
        add({{{i + 1, j}, {i + 1, j + 1}, {i, j + 1}}});
      }
    }
  const int nj = j1 - j0 + 1;
  std::vector<int> remap(static_cast<std::size_t>(ni) * nj, -1);
  for (const auto& t : tris)
    for (int v : t) remap[v] = 0;
  int count = 0;
  for (int& r : remap)
    if (r == 0) r = count++;
  V.resize(count, 2);
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i)
      if (const int r = remap[id(i, j)]; r >= 0) V.row(r) << i * h, j * h;
  T.resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (std::size_t t = 0; t < tris.size(); ++t)
    for (int k = 0; k < 3; ++k) T(static_cast<Eigen::Index>(t), k) = remap[tris[t][k]];
}

double min_angle(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  auto angle = [](const Eigen::Vector2d& u, const Eigen::Vector2d& v) {
    return std::atan2(std::abs(u.x() * v.y() - u.y() * v.x()), u.dot(v));
  };
  return std::min({angle(b - a, c - a), angle(c - b, a - b), angle(a - c, b - c)});
}

// Moves boundary vertices onto the zero set of sdf (world units), at most max_move each, so
// the outline is smooth rather than a staircase. Moves that would leave a triangle inverted
// or with an angle under min_angle are halved, then dropped. All moves are decided at once
// from the unmoved mesh, so the result does not depend on vertex order (and a mirror
// symmetric sdf gives a mirror symmetric mesh).
void snap_boundary(Eigen::MatrixXd& V, const Eigen::MatrixXi& T,
                   const std::function<double(double, double)>& sdf, double max_move,
                   double min_angle_rad) {
  std::map<std::pair<int, int>, int> edges;
  for (Eigen::Index t = 0; t < T.rows(); ++t)
    for (int k = 0; k < 3; ++k) {
      const int a = T(t, k), b = T(t, (k + 1) % 3);
      ++edges[{std::min(a, b), std::max(a, b)}];
    }
  std::vector<char> boundary(V.rows(), 0);
  for (const auto& [e, count] : edges)
    if (count == 1) boundary[e.first] = boundary[e.second] = 1;

  Eigen::MatrixXd D = Eigen::MatrixXd::Zero(V.rows(), 2);
  const double eps = 1e-4 * max_move;  // central differences for the gradient
  for (Eigen::Index v = 0; v < V.rows(); ++v) {
    if (!boundary[v]) continue;
    Eigen::Vector2d p = V.row(v).transpose();
    for (int it = 0; it < 4; ++it) {  // Newton steps along the gradient
      const Eigen::Vector2d g((sdf(p.x() + eps, p.y()) - sdf(p.x() - eps, p.y())) / (2 * eps),
                              (sdf(p.x(), p.y() + eps) - sdf(p.x(), p.y() - eps)) / (2 * eps));
      if (!(g.squaredNorm() > 0)) break;
      p -= sdf(p.x(), p.y()) * g / g.squaredNorm();
    }
    Eigen::Vector2d delta = p - V.row(v).transpose();
    if (delta.norm() > max_move) delta *= max_move / delta.norm();
    D.row(v) = delta.transpose();
  }
  for (int round = 0;; ++round) {
    std::vector<char> bad(V.rows(), 0);
    bool any = false;
    for (Eigen::Index t = 0; t < T.rows(); ++t) {
      const int a = T(t, 0), b = T(t, 1), c = T(t, 2);
      if (D.row(a).isZero() && D.row(b).isZero() && D.row(c).isZero()) continue;
      const Eigen::Vector2d pa = (V.row(a) + D.row(a)).transpose(),
                            pb = (V.row(b) + D.row(b)).transpose(),
                            pc = (V.row(c) + D.row(c)).transpose();
      const double area2 = (pb - pa).x() * (pc - pa).y() - (pb - pa).y() * (pc - pa).x();
      if (area2 > 0 && min_angle(pa, pb, pc) >= min_angle_rad) continue;
      bad[a] = bad[b] = bad[c] = 1;
      any = true;
    }
    if (!any) break;
    for (Eigen::Index v = 0; v < V.rows(); ++v)
      if (bad[v]) D.row(v) *= round < 6 ? 0.5 : 0.0;
  }
  V += D;
}

// Mirrored Kuhn subdivision of the box of grid cubes with corners in [i0, i1] x [j0, j1] x
// [k0, k1]: every vertex kept, index (k - k0) * ni * nj + (j - j0) * ni + (i - i0).
void kuhn_box(int i0, int i1, int j0, int j1, int k0, int k1, double h, Eigen::MatrixXd& V,
              Eigen::MatrixXi& T) {
  const int ni = i1 - i0 + 1, nj = j1 - j0 + 1, nk = k1 - k0 + 1;
  auto id = [&](int i, int j, int k) { return ((k - k0) * nj + (j - j0)) * ni + (i - i0); };
  V.resize(static_cast<Eigen::Index>(ni) * nj * nk, 3);
  for (int k = k0; k <= k1; ++k)
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) V.row(id(i, j, k)) << i * h, j * h, k * h;
  // Kuhn's 6 tets of the unit cube: paths 0 -> e_a -> e_a + e_b -> (1,1,1), one per
  // permutation (a, b, c) of the axes.
  constexpr int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  T.resize(static_cast<Eigen::Index>(ni - 1) * (nj - 1) * (nk - 1) * 6, 4);
  Eigen::Index t = 0;
  for (int k = k0; k < k1; ++k)
    for (int j = j0; j < j1; ++j)
      for (int i = i0; i < i1; ++i) {
        // Reflect odd cubes in each axis so shared faces are split the same way.
        const int flip[3] = {i & 1, j & 1, k & 1};
        for (const auto& p : perms) {
          std::array<std::array<int, 3>, 4> corner{};  // local 0/1 offsets
          for (int s = 1; s < 4; ++s) {
            corner[s] = corner[s - 1];
            corner[s][p[s - 1]] = 1;
          }
          for (auto& c : corner)
            for (int a = 0; a < 3; ++a)
              if (flip[a]) c[a] = 1 - c[a];
          // Orient positively: det[b - a, c - a, d - a] > 0 (exact in integers).
          auto d = [&](int s, int a) { return corner[s][a] - corner[0][a]; };
          const int det = d(1, 0) * (d(2, 1) * d(3, 2) - d(2, 2) * d(3, 1)) -
                          d(1, 1) * (d(2, 0) * d(3, 2) - d(2, 2) * d(3, 0)) +
                          d(1, 2) * (d(2, 0) * d(3, 1) - d(2, 1) * d(3, 0));
          if (det < 0) std::swap(corner[2], corner[3]);
          for (int s = 0; s < 4; ++s)
            T(t, s) = id(i + corner[s][0], j + corner[s][1], k + corner[s][2]);
          ++t;
        }
      }
}

// Signed distances (in grid units) for the outline.
double disc(double x, double y, double cx, double cy, double r) {
  return std::hypot(x - cx, y - cy) - r;
}

double capsule(double x, double y, double ax, double ay, double bx, double by, double r) {
  const double dx = bx - ax, dy = by - ay;
  const double t = std::clamp(((x - ax) * dx + (y - ay) * dy) / (dx * dx + dy * dy), 0.0, 1.0);
  return std::hypot(x - ax - t * dx, y - ay - t * dy) - r;
}

// Polynomial smooth minimum: rounds the joint of two shapes with a fillet of size k.
double smooth_min(double a, double b, double k) {
  const double m = std::max(k - std::abs(a - b), 0.0) / k;
  return std::min(a, b) - m * m * k * 0.25;
}

// The gingerbread outline in coarse grid units (h = 0.02). Evaluated at |x| with both
// sides' shapes, so the outline is mirror symmetric bit for bit.
double gingerbread_sdf(double x, double y) {
  x = std::abs(x);
  const double head = disc(x, y, 0, 33, 13);
  const double body = capsule(x, y, 0, 6, 0, -6, 15);
  double arms = 1e300, legs = 1e300;
  for (double side : {-1.0, 1.0}) {
    arms = std::min(
        {arms, capsule(x, y, side * 6, 10, side * 30, 2, 6), disc(x, y, side * 30, 2, 7.5)});
    legs = std::min({legs, capsule(x, y, side * 9, -13, side * 9, -43, 6.5),
                     capsule(x, y, side * 9, -43, side * 13, -45, 6.5)});
  }
  double d = smooth_min(body, head, 4);
  d = smooth_min(d, arms, 3);
  return smooth_min(d, legs, 3);
}

Handles no_handles(int dim) {
  Handles H;
  H.C.resize(0, dim);
  H.P.resize(0);
  H.BE.resize(0, 2);
  H.CE.resize(0, 2);
  H.CF.resize(0, 3);
  H.PE.resize(0, 2);
  return H;
}

void set_points(Handles& H, const std::vector<GridPoint>& points, double h, int dim) {
  H.C.resize(static_cast<Eigen::Index>(points.size()), dim);
  for (std::size_t r = 0; r < points.size(); ++r) {
    const auto row = static_cast<Eigen::Index>(r);
    H.C(row, 0) = points[r].i * h;
    H.C(row, 1) = points[r].j * h;
    if (dim == 3) H.C(row, 2) = points[r].k * h;
  }
}

constexpr double kCoarse = 0.02;  // the gingerbread's grid spacing at refine 1
constexpr double kMinAngle = 25.0 * std::numbers::pi / 180.0;  // after snapping the outline

Example gingerbread(int refine) {
  Example ex;
  ex.name = "gingerbread";
  ex.h = kCoarse / refine;
  const double r = refine;
  // Bounding box of the outline in coarse units: x in [-37.5, 37.5], y in [-51.5, 46].
  auto inside = [&](int i, int j) { return gingerbread_sdf(i / r, j / r) < 0; };
  union_jack(
      -40 * refine, 40 * refine, -54 * refine, 48 * refine, ex.h,
      [&](const GridTriangle& c) {
        return inside(c[0][0], c[0][1]) && inside(c[1][0], c[1][1]) && inside(c[2][0], c[2][1]);
      },
      ex.V, ex.T);
  snap_boundary(
      ex.V, ex.T,
      [](double x, double y) { return kCoarse * gingerbread_sdf(x / kCoarse, y / kCoarse); },
      1.0 * ex.h, kMinAngle);
  ex.description = "2D gingerbread figure: head, body, arms, legs close in space (" +
                   std::to_string(ex.V.rows()) + " vertices, " + std::to_string(ex.T.rows()) +
                   " triangles, 3 point handles, 7 bones)";
  // Joints in coarse grid units; scaled by refine they stay grid vertices, and the 45
  // degree hip bones join vertices with i + j even, so the diagonals are mesh edges.
  const std::vector<GridPoint> coarse = {
      {0, 33},                          // 0 head
      {-30, 2},  {30, 2},               // 1, 2 hands
      {0, -4},                          // 3 pelvis
      {0, 18},                          // 4 neck
      {-9, -13}, {-9, -28}, {-9, -43},  // 5, 6, 7 left hip, knee, ankle
      {9, -13},  {9, -28},  {9, -43},   // 8, 9, 10 right hip, knee, ankle
  };
  std::vector<GridPoint> fine;
  for (const auto& p : coarse) fine.push_back({p.i * refine, p.j * refine});
  ex.H = no_handles(2);
  set_points(ex.H, fine, ex.h, 2);
  ex.H.P = Eigen::Vector3i(0, 1, 2);
  ex.H.BE.resize(7, 2);
  ex.H.BE << 3, 4, 3, 5, 3, 8, 5, 6, 6, 7, 8, 9, 9, 10;
  ex.H.names = {"head",      "left hand",  "right hand", "spine",       "left hip",
                "right hip", "left thigh", "left shin",  "right thigh", "right shin"};
  return ex;
}

// The bar's grid: cells of h = 0.1 over [-2, 2] x [-0.5, 0.5] (and [-0.2, 0.2] in z).
// Bounds memory: bar3d at refine 16 has 9 million vertices.
constexpr int kMaxRefine = 16;

constexpr int kBarI = 20, kBarJ = 5, kBarK = 2, kBarHandleI = 15;

Example bar(int refine) {
  Example ex;
  ex.name = "bar";
  ex.h = 0.1 / refine;
  union_jack(
      -kBarI * refine, kBarI * refine, -kBarJ * refine, kBarJ * refine, ex.h,
      [](const GridTriangle&) { return true; }, ex.V, ex.T);
  ex.description = "2D bar [-2,2] x [-0.5,0.5] (" + std::to_string(ex.V.rows()) + " vertices, " +
                   std::to_string(ex.T.rows()) + " triangles, 3 point handles)";
  ex.H = no_handles(2);
  const int hi = kBarHandleI * refine;
  set_points(ex.H, {{-hi, 0}, {0, 0}, {hi, 0}}, ex.h, 2);
  ex.H.P = Eigen::Vector3i(0, 1, 2);
  ex.H.names = {"left", "middle", "right"};
  return ex;
}

Example bar3d(int refine) {
  Example ex;
  ex.name = "bar3d";
  ex.h = 0.1 / refine;
  const int ki = kBarI * refine, kj = kBarJ * refine, kk = kBarK * refine;
  kuhn_box(-ki, ki, -kj, kj, -kk, kk, ex.h, ex.V, ex.T);
  ex.description = "3D bar [-2,2] x [-0.5,0.5] x [-0.2,0.2] (" + std::to_string(ex.V.rows()) +
                   " vertices, " + std::to_string(ex.T.rows()) + " tets, 3 vertical bones)";
  ex.H = no_handles(3);
  const int hi = kBarHandleI * refine;
  set_points(ex.H,
             {{-hi, 0, -kk}, {-hi, 0, kk}, {0, 0, -kk}, {0, 0, kk}, {hi, 0, -kk}, {hi, 0, kk}},
             ex.h, 3);
  ex.H.BE.resize(3, 2);
  ex.H.BE << 0, 1, 2, 3, 4, 5;
  ex.H.names = {"left", "middle", "right"};
  return ex;
}

}  // namespace

std::vector<std::string> example_names() {
  return {"gingerbread", "bar", "bar3d"};
}

Example make_example(const std::string& name, int refine) {
  if (refine < 1 || refine > kMaxRefine)
    throw InvalidInput("example '" + name + "': refine must be in [1, " +
                       std::to_string(kMaxRefine) + "], got " + std::to_string(refine));
  if (name == "gingerbread") return gingerbread(refine);
  if (name == "bar") return bar(refine);
  if (name == "bar3d") return bar3d(refine);
  std::string known;
  for (const auto& n : example_names()) known += (known.empty() ? "" : ", ") + n;
  throw InvalidInput("unknown example '" + name + "' (known: " + known + ")");
}

}  // namespace bbw
