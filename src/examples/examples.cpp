// Bundled examples: grid-meshed shapes with handles placed on grid vertices (see
// include/bbw/examples.hpp for the shapes and conventions).
#include "bbw/examples.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <numbers>

#include "bbw/error.hpp"
#include "bbw/pose.hpp"

namespace bbw {
namespace {

// Grid points are integer index pairs; positions are index * h, computed the same way
// for vertices and handles so handles coincide with vertices bit for bit.
struct GridPoint {
  int i, j, k = 0;
};

double min_angle(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  auto angle = [](const Eigen::Vector2d& u, const Eigen::Vector2d& v) {
    return std::atan2(std::abs(u.x() * v.y() - u.y() * v.x()), u.dot(v));
  };
  return std::min({angle(b - a, c - a), angle(c - b, a - b), angle(a - c, b - c)});
}

// Keeps the vertices the triangles use, in their order, re-indexing the triangles.
void compact(const std::vector<Eigen::Vector2d>& P, const std::vector<std::array<int, 3>>& tris,
             Eigen::MatrixXd& V, Eigen::MatrixXi& T) {
  std::vector<int> remap(P.size(), -1);
  for (const auto& t : tris)
    for (int v : t) remap[v] = 0;
  int count = 0;
  for (int& r : remap)
    if (r == 0) r = count++;
  V.resize(count, 2);
  for (std::size_t v = 0; v < P.size(); ++v)
    if (remap[v] >= 0) V.row(remap[v]) = P[v].transpose();
  T.resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (std::size_t t = 0; t < tris.size(); ++t)
    for (int k = 0; k < 3; ++k) T(static_cast<Eigen::Index>(t), k) = remap[tris[t][k]];
}

// The union jack pattern on grid vertices (i, j) in [i0, i1] x [j0, j1], numbered row-major
// (j - j0) * (i1 - i0 + 1) + (i - i0): cell (i, j) is split along "/" when i + j is even and
// along "\" otherwise; triangles counter-clockwise.
std::vector<std::array<int, 3>> union_jack_triangles(int i0, int i1, int j0, int j1) {
  const int ni = i1 - i0 + 1;
  auto id = [&](int i, int j) { return (j - j0) * ni + (i - i0); };
  std::vector<std::array<int, 3>> tris;
  for (int j = j0; j < j1; ++j)
    for (int i = i0; i < i1; ++i) {
      const int a = id(i, j), b = id(i + 1, j), c = id(i + 1, j + 1), d = id(i, j + 1);
      if (((i + j) & 1) == 0) {
        tris.push_back({a, b, c});
        tris.push_back({a, c, d});
      } else {
        tris.push_back({a, b, d});
        tris.push_back({b, c, d});
      }
    }
  return tris;
}

// The union jack mesh of the whole grid of vertices [i0, i1] x [j0, j1] with spacing h.
void grid_mesh(int i0, int i1, int j0, int j1, double h, Eigen::MatrixXd& V, Eigen::MatrixXi& T) {
  std::vector<Eigen::Vector2d> P;
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i) P.emplace_back(i * h, j * h);
  compact(P, union_jack_triangles(i0, i1, j0, j1), V, T);
}

// Meshes the region sdf < 0 (sdf in world units) on the union jack grid of spacing h over
// vertices [i0, i1] x [j0, j1], in the manner of isosurface stuffing (Labelle and Shewchuk
// 2007): where the outline crosses a grid edge within snap times its length of an end, that
// end is moved onto the crossing; the remaining crossings cut the triangles, whose inside
// parts are kept. The outline comes out smooth with every boundary vertex on it, no cut lands
// near a vertex (so no slivers), and vertices away from the outline stay exactly on the grid.
// Decisions are local to a vertex, edge or triangle, so a mirror symmetric sdf gives a mirror
// symmetric mesh.
void sdf_mesh(int i0, int i1, int j0, int j1, double h,
              const std::function<double(double, double)>& sdf, double snap, Eigen::MatrixXd& V,
              Eigen::MatrixXi& T) {
  const int ni = i1 - i0 + 1, nj = j1 - j0 + 1;
  auto id = [&](int i, int j) { return (j - j0) * ni + (i - i0); };
  auto f = [&](const Eigen::Vector2d& p) { return sdf(p.x(), p.y()); };
  std::vector<Eigen::Vector2d> P(static_cast<std::size_t>(ni) * nj);
  std::vector<int> side(P.size());  // -1 inside, 0 on the outline, +1 outside
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i) {
      P[id(i, j)] = Eigen::Vector2d(i * h, j * h);
      const double d = f(P[id(i, j)]);
      side[id(i, j)] = d < 0 ? -1 : d > 0 ? 1 : 0;
    }
  // The outline's crossing of the edge between vertices of opposite sides, by bisection.
  auto crossing = [&](int a, int b) {
    Eigen::Vector2d in = P[a], out = P[b];
    if (side[a] > 0) std::swap(in, out);
    for (int it = 0; it < 60; ++it) {
      const Eigen::Vector2d mid = 0.5 * (in + out);
      (f(mid) < 0 ? in : out) = mid;
    }
    return Eigen::Vector2d(0.5 * (in + out));
  };
  const std::vector<std::array<int, 3>> grid_tris = union_jack_triangles(i0, i1, j0, j1);
  // Snapping: each vertex violated by a crossing moves to the nearest such crossing; a tie
  // between different crossings (a vertex on a mirror axis) projects it onto the outline
  // along the gradient instead, which keeps it on the axis.
  std::vector<double> best(P.size(), std::numeric_limits<double>::infinity());
  std::vector<Eigen::Vector2d> target(P.size());
  std::vector<char> tie(P.size(), 0);
  auto propose = [&](int v, const Eigen::Vector2d& c, double limit) {
    const double dist = (c - P[v]).norm();
    if (dist >= limit) return;
    if (dist < best[v]) {
      best[v] = dist;
      target[v] = c;
      tie[v] = 0;
    } else if (dist == best[v] && c != target[v]) {
      tie[v] = 1;
    }
  };
  for (const auto& t : grid_tris)
    for (int k = 0; k < 3; ++k) {
      const int u = t[k], w = t[(k + 1) % 3];
      if (side[u] * side[w] >= 0) continue;
      const Eigen::Vector2d c = crossing(u, w);
      const double limit = snap * (P[w] - P[u]).norm();
      propose(u, c, limit);
      propose(w, c, limit);
    }
  const double eps = 1e-4 * h;  // central differences for the gradient
  for (std::size_t v = 0; v < P.size(); ++v) {
    if (!std::isfinite(best[v])) continue;
    Eigen::Vector2d p = target[v];
    if (tie[v]) {
      p = P[v];
      for (int it = 0; it < 8; ++it) {
        const Eigen::Vector2d g((sdf(p.x() + eps, p.y()) - sdf(p.x() - eps, p.y())) / (2 * eps),
                                (sdf(p.x(), p.y() + eps) - sdf(p.x(), p.y() - eps)) / (2 * eps));
        if (!(g.squaredNorm() > 0)) break;
        p -= f(p) * g / g.squaredNorm();
      }
    }
    P[v] = p;
  }
  for (std::size_t v = 0; v < P.size(); ++v)
    if (std::isfinite(best[v])) side[v] = 0;
  // Cuts on the edges still crossing, shared by both triangles of the edge.
  std::map<std::pair<int, int>, int> cut_index;
  auto cut = [&](int a, int b) {
    const auto key = std::minmax(a, b);
    if (const auto it = cut_index.find(key); it != cut_index.end()) return it->second;
    const int index = static_cast<int>(P.size());
    P.push_back(crossing(a, b));
    side.push_back(0);
    cut_index.emplace(key, index);
    return index;
  };
  std::vector<std::array<int, 3>> tris;
  auto add = [&](int a, int b, int c) {
    const int sa = side[a], sb = side[b], sc = side[c];
    if (sa <= 0 && sb <= 0 && sc <= 0) {  // inside, or on the outline everywhere
      if (sa < 0 || sb < 0 || sc < 0 || f((P[a] + P[b] + P[c]) / 3.0) < 0)
        tris.push_back({a, b, c});
      return;
    }
    if (sa >= 0 && sb >= 0 && sc >= 0) return;  // outside
    // The inside part: a triangle or a quadrilateral, counter-clockwise like the triangle.
    std::vector<int> poly;
    const int t[3] = {a, b, c};
    for (int k = 0; k < 3; ++k) {
      const int u = t[k], w = t[(k + 1) % 3];
      if (side[u] <= 0) poly.push_back(u);
      if (side[u] * side[w] < 0) poly.push_back(cut(u, w));
    }
    if (poly.size() == 3) {
      tris.push_back({poly[0], poly[1], poly[2]});
    } else {  // split along the diagonal giving the larger smallest angle
      const double first = std::min(min_angle(P[poly[0]], P[poly[1]], P[poly[2]]),
                                    min_angle(P[poly[0]], P[poly[2]], P[poly[3]]));
      const double second = std::min(min_angle(P[poly[1]], P[poly[2]], P[poly[3]]),
                                     min_angle(P[poly[1]], P[poly[3]], P[poly[0]]));
      if (first >= second) {
        tris.push_back({poly[0], poly[1], poly[2]});
        tris.push_back({poly[0], poly[2], poly[3]});
      } else {
        tris.push_back({poly[1], poly[2], poly[3]});
        tris.push_back({poly[1], poly[3], poly[0]});
      }
    }
  };
  for (const auto& t : grid_tris) add(t[0], t[1], t[2]);
  compact(P, tris, V, T);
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
    arms = std::min(arms, smooth_min(capsule(x, y, side * 6, 10, side * 30, 2, 6),
                                     disc(x, y, side * 30, 2, 7.5), 3));
    const double leg = capsule(x, y, side * 9, -13, side * 9, -43, 6.5);
    const double foot = capsule(x, y, side * 9, -43, side * 13, -45, 6.5);
    // Smooth even between the legs: rounds the top of the gap without narrowing it.
    legs = smooth_min(legs, smooth_min(leg, foot, 4), 3);
  }
  double d = smooth_min(body, head, 6);
  d = smooth_min(d, arms, 5);
  return smooth_min(d, legs, 4);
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

// A rotation by `degrees` about the z axis through the 2D point c.
Eigen::Affine3d turn_about(double degrees, const Eigen::Vector2d& c) {
  const Eigen::Vector3d c3(c.x(), c.y(), 0.0);
  return Eigen::Translation3d(c3) *
         Eigen::AngleAxisd(degrees * std::numbers::pi / 180.0, Eigen::Vector3d::UnitZ()) *
         Eigen::Translation3d(-c3);
}

Eigen::Quaterniond about_axis(double degrees, const Eigen::Vector3d& axis) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(degrees * std::numbers::pi / 180.0, axis));
}

// A pose from relative bone rotations (#BE) and point handle transforms (#P).
ExamplePose make_pose(const std::string& name, const Handles& H, std::vector<Eigen::Quaterniond> dQ,
                      const std::vector<Eigen::Affine3d>& points) {
  ExamplePose pose;
  pose.name = name;
  pose.T = H.BE.rows() > 0 ? forward_kinematics(H, dQ)
                           : Pose(H.num_weights(), Eigen::Affine3d::Identity());
  for (std::size_t j = 0; j < points.size(); ++j) pose.T[j] = points[j];
  pose.bone_rotations = std::move(dQ);
  return pose;
}

constexpr double kCoarse = 0.02;  // the gingerbread's grid spacing at refine 1
constexpr double kSnap = 0.3;     // an edge's crossing this close (in its length) snaps its end

Example gingerbread(int refine) {
  Example ex;
  ex.name = "gingerbread";
  ex.h = kCoarse / refine;
  // Bounding box of the outline in coarse units: x in [-37.5, 37.5], y in [-51.5, 46].
  sdf_mesh(
      -40 * refine, 40 * refine, -54 * refine, 48 * refine, ex.h,
      [](double x, double y) { return kCoarse * gingerbread_sdf(x / kCoarse, y / kCoarse); }, kSnap,
      ex.V, ex.T);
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
  // Poses: arms turn about their shoulders (coarse (+-6, 10)) and the head about the neck;
  // bones in order spine, left hip, right hip, left thigh, left shin, right thigh, right
  // shin (positive degrees turn counter-clockwise; the legs point down).
  const Eigen::Vector2d left_shoulder(-6 * kCoarse, 10 * kCoarse),
      right_shoulder(6 * kCoarse, 10 * kCoarse), neck = ex.H.C.row(4).transpose();
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  auto bones = [&](double lt, double ls, double rt, double rs) {
    return std::vector<Eigen::Quaterniond>{Eigen::Quaterniond::Identity(),
                                           Eigen::Quaterniond::Identity(),
                                           Eigen::Quaterniond::Identity(),
                                           about_axis(lt, z),
                                           about_axis(ls, z),
                                           about_axis(rt, z),
                                           about_axis(rs, z)};
  };
  ex.poses.push_back(make_pose(
      "wave", ex.H, bones(0, 0, 0, 0),
      {turn_about(-12, neck), turn_about(-70, left_shoulder), turn_about(10, right_shoulder)}));
  ex.poses.push_back(make_pose(
      "kick", ex.H, bones(-8, 0, 55, -35),
      {turn_about(8, neck), turn_about(25, left_shoulder), turn_about(30, right_shoulder)}));
  ex.poses.push_back(make_pose("squat", ex.H, bones(-30, 45, 30, -45),
                               {Eigen::Affine3d::Identity(), turn_about(-55, left_shoulder),
                                turn_about(55, right_shoulder)}));
  return ex;
}

// Bounds memory: bar3d at refine 16 has 9 million vertices.
constexpr int kMaxRefine = 16;

// The bar's grid: cells of h = 0.1 over [-2, 2] x [-0.5, 0.5] (and [-0.2, 0.2] in z).
constexpr int kBarI = 20, kBarJ = 5, kBarK = 2, kBarHandleI = 15;

Example bar(int refine) {
  Example ex;
  ex.name = "bar";
  ex.h = 0.1 / refine;
  grid_mesh(-kBarI * refine, kBarI * refine, -kBarJ * refine, kBarJ * refine, ex.h, ex.V, ex.T);
  ex.description = "2D bar [-2,2] x [-0.5,0.5] (" + std::to_string(ex.V.rows()) + " vertices, " +
                   std::to_string(ex.T.rows()) + " triangles, 3 point handles)";
  ex.H = no_handles(2);
  const int hi = kBarHandleI * refine;
  set_points(ex.H, {{-hi, 0}, {0, 0}, {hi, 0}}, ex.h, 2);
  ex.H.P = Eigen::Vector3i(0, 1, 2);
  ex.H.names = {"left", "middle", "right"};
  const Eigen::Vector2d left = ex.H.C.row(0).transpose(), right = ex.H.C.row(2).transpose();
  auto moved = [](const Eigen::Affine3d& A, double dx, double dy) {
    return Eigen::Translation3d(dx, dy, 0.0) * A;
  };
  ex.poses.push_back(make_pose(
      "bend", ex.H, {},
      {moved(turn_about(25, left), 0, 0.5), Eigen::Affine3d(Eigen::Translation3d(0, -0.3, 0)),
       moved(turn_about(-25, right), 0, 0.5)}));
  ex.poses.push_back(
      make_pose("stretch", ex.H, {},
                {Eigen::Affine3d(Eigen::Translation3d(-0.5, 0, 0)), Eigen::Affine3d::Identity(),
                 Eigen::Affine3d(Eigen::Translation3d(0.5, 0, 0))}));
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
  // Each bone is a root turning about its bottom joint.
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX(), y = Eigen::Vector3d::UnitY();
  const Eigen::Quaterniond still = Eigen::Quaterniond::Identity();
  ex.poses.push_back(make_pose("twist", ex.H, {about_axis(40, x), still, about_axis(-40, x)}, {}));
  ex.poses.push_back(make_pose("curl", ex.H, {about_axis(25, y), still, about_axis(-25, y)}, {}));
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
