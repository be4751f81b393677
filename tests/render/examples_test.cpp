// The bundled examples: valid meshes, handles exactly on vertices, the shapes promised.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <numeric>
#include <queue>
#include <set>
#include <string>
#include <vector>

#include "bbw/error.hpp"
#include "bbw/examples.hpp"

namespace {

using Edge = std::pair<int, int>;

Edge sorted_edge(int a, int b) {
  return {std::min(a, b), std::max(a, b)};
}

// Undirected edges of the simplices, with how many simplices use each.
std::map<Edge, int> edge_counts(const Eigen::MatrixXi& T) {
  std::map<Edge, int> edges;
  for (Eigen::Index t = 0; t < T.rows(); ++t)
    for (int a = 0; a < T.cols(); ++a)
      for (int b = a + 1; b < T.cols(); ++b) ++edges[sorted_edge(T(t, a), T(t, b))];
  return edges;
}

int components(int n, const std::map<Edge, int>& edges) {
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];
    return v;
  };
  int count = n;
  for (const auto& [e, c] : edges) {
    const int a = find(e.first), b = find(e.second);
    if (a != b) {
      parent[a] = b;
      --count;
    }
  }
  return count;
}

// Vertices on grid points, by their grid index (coordinates / h); off-grid vertices (moved
// onto a curved outline) are left out.
std::map<std::array<long, 3>, int> grid_index(const bbw::Example& ex) {
  std::map<std::array<long, 3>, int> index;
  for (Eigen::Index v = 0; v < ex.V.rows(); ++v) {
    std::array<long, 3> key{0, 0, 0};
    bool on_grid = true;
    for (int d = 0; d < ex.V.cols(); ++d) {
      key[d] = std::lround(ex.V(v, d) / ex.h);
      on_grid &= ex.V(v, d) == static_cast<double>(key[d]) * ex.h;
    }
    if (on_grid) {
      EXPECT_TRUE(index.emplace(key, static_cast<int>(v)).second) << "duplicate " << v;
    }
  }
  return index;
}

// The vertex exactly at p, or -1.
int vertex_at(const bbw::Example& ex, const std::map<std::array<long, 3>, int>& index,
              const Eigen::RowVectorXd& p) {
  std::array<long, 3> key{0, 0, 0};
  for (int d = 0; d < p.size(); ++d) key[d] = std::lround(p(d) / ex.h);
  const auto it = index.find(key);
  if (it == index.end()) return -1;
  return (ex.V.row(it->second) - p).norm() <= 1e-12 * (1 + p.norm()) ? it->second : -1;
}

void expect_valid_handles(const bbw::Example& ex) {
  const bbw::Handles& H = ex.H;
  const int dim = static_cast<int>(ex.V.cols());
  EXPECT_EQ(H.dim(), dim);
  ASSERT_EQ(static_cast<int>(H.names.size()), H.num_weights());
  EXPECT_EQ(std::set<std::string>(H.names.begin(), H.names.end()).size(), H.names.size());
  for (const auto& name : H.names) EXPECT_FALSE(name.empty());
  EXPECT_EQ(H.CE.rows(), 0);
  EXPECT_EQ(H.CF.rows(), 0);
  EXPECT_TRUE(H.depth.size() == 0 || H.depth.size() == H.num_weights());
  const auto index = grid_index(ex);
  const auto edges = edge_counts(ex.T);
  for (Eigen::Index j = 0; j < H.P.size(); ++j) {
    ASSERT_GE(H.P(j), 0);
    ASSERT_LT(H.P(j), H.C.rows());
    const Eigen::RowVectorXd p = H.C.row(H.P(j));
    EXPECT_GE(vertex_at(ex, index, p), 0) << H.names[j] << " is not on a vertex";
  }
  for (Eigen::Index i = 0; i < H.BE.rows(); ++i) {
    const std::string& name = H.names[H.P.size() + i];
    const Eigen::RowVectorXd a = H.C.row(H.BE(i, 0)), b = H.C.row(H.BE(i, 1));
    // Bones run along grid lines or exact diagonals: every step of one grid cell (or its
    // diagonal) lands on a vertex, and consecutive vertices are joined by a mesh edge.
    const Eigen::RowVectorXd delta = b - a;
    const long steps = std::lround(delta.cwiseAbs().maxCoeff() / ex.h);
    ASSERT_GT(steps, 0) << name;
    for (int d = 0; d < dim; ++d) {
      const double unit = std::abs(delta(d)) / (steps * ex.h);
      EXPECT_TRUE(std::abs(unit) < 1e-12 || std::abs(unit - 1) < 1e-12) << name;
    }
    int previous = -1;
    for (long t = 0; t <= steps; ++t) {
      const Eigen::RowVectorXd p = a + delta * (static_cast<double>(t) / steps);
      const int v = vertex_at(ex, index, p);
      ASSERT_GE(v, 0) << name << ": no vertex at step " << t;
      if (previous >= 0) {
        EXPECT_TRUE(edges.count(sorted_edge(previous, v))) << name << ": no edge at step " << t;
      }
      previous = v;
    }
  }
}

double min_angle_degrees(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                         const Eigen::Vector2d& c) {
  auto angle = [](const Eigen::Vector2d& u, const Eigen::Vector2d& v) {
    return std::atan2(std::abs(u.x() * v.y() - u.y() * v.x()), u.dot(v)) * 180.0 / M_PI;
  };
  return std::min({angle(b - a, c - a), angle(c - b, a - b), angle(a - c, b - c)});
}

// Triangles: counter-clockwise, no slivers, those on grid points right isosceles of area
// h^2/2; a manifold disc (every boundary vertex on exactly two boundary edges, Euler
// characteristic 1, connected); every vertex off the grid on the boundary.
void expect_valid_triangle_mesh(const bbw::Example& ex, double min_angle) {
  ASSERT_EQ(ex.V.cols(), 2);
  ASSERT_EQ(ex.T.cols(), 3);
  ASSERT_GT(ex.T.rows(), 0);
  const auto index = grid_index(ex);
  std::vector<char> on_grid(ex.V.rows(), 0);
  for (const auto& [key, v] : index) on_grid[v] = 1;
  std::vector<char> used(ex.V.rows(), 0);
  for (Eigen::Index t = 0; t < ex.T.rows(); ++t) {
    for (int k = 0; k < 3; ++k) {
      ASSERT_GE(ex.T(t, k), 0);
      ASSERT_LT(ex.T(t, k), ex.V.rows());
      used[ex.T(t, k)] = 1;
    }
    const Eigen::Vector2d a = ex.V.row(ex.T(t, 0)), b = ex.V.row(ex.T(t, 1)),
                          c = ex.V.row(ex.T(t, 2));
    const double area = 0.5 * ((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x());
    EXPECT_GT(area, 0) << "triangle " << t;
    EXPECT_GE(min_angle_degrees(a, b, c), min_angle) << "triangle " << t;
    if (on_grid[ex.T(t, 0)] && on_grid[ex.T(t, 1)] && on_grid[ex.T(t, 2)]) {
      EXPECT_NEAR(area, 0.5 * ex.h * ex.h, 1e-9 * ex.h * ex.h) << "triangle " << t;
    }
  }
  EXPECT_TRUE(std::all_of(used.begin(), used.end(), [](char u) { return u; }));
  const auto edges = edge_counts(ex.T);
  std::set<Edge> directed;
  for (Eigen::Index t = 0; t < ex.T.rows(); ++t)
    for (int k = 0; k < 3; ++k)
      EXPECT_TRUE(directed.insert({ex.T(t, k), ex.T(t, (k + 1) % 3)}).second)
          << "edge used twice in one direction";
  std::vector<int> boundary_degree(ex.V.rows(), 0);
  for (const auto& [e, c] : edges) {
    EXPECT_LE(c, 2);
    if (c == 1) {
      ++boundary_degree[e.first];
      ++boundary_degree[e.second];
    }
  }
  for (Eigen::Index v = 0; v < ex.V.rows(); ++v) {
    EXPECT_TRUE(boundary_degree[v] == 0 || boundary_degree[v] == 2) << "pinched vertex " << v;
    EXPECT_TRUE(on_grid[v] || boundary_degree[v] > 0) << "interior vertex " << v << " off grid";
  }
  EXPECT_EQ(components(static_cast<int>(ex.V.rows()), edges), 1);
  EXPECT_EQ(ex.V.rows() - static_cast<Eigen::Index>(edges.size()) + ex.T.rows(), 1);
}

double tet_volume(const bbw::Example& ex, Eigen::Index t) {
  const Eigen::Vector3d a = ex.V.row(ex.T(t, 0)), b = ex.V.row(ex.T(t, 1)),
                        c = ex.V.row(ex.T(t, 2)), d = ex.V.row(ex.T(t, 3));
  return (b - a).dot((c - a).cross(d - a)) / 6.0;
}

std::vector<int> boundary_vertices(const bbw::Example& ex) {
  std::vector<int> out;
  std::set<int> seen;
  for (const auto& [e, c] : edge_counts(ex.T))
    if (c == 1)
      for (int v : {e.first, e.second})
        if (seen.insert(v).second) out.push_back(v);
  return out;
}

}  // namespace

TEST(Examples, NamesAndDefault) {
  const auto names = bbw::example_names();
  ASSERT_GE(names.size(), 3u);
  EXPECT_EQ(names[0], "gingerbread");
  EXPECT_EQ(bbw::make_example().name, "gingerbread");
  for (const auto& name : names) {
    const bbw::Example ex = bbw::make_example(name);
    EXPECT_EQ(ex.name, name);
    EXPECT_FALSE(ex.description.empty());
    EXPECT_GT(ex.h, 0);
    EXPECT_EQ(ex.T.cols(), ex.V.cols() + 1);
  }
}

TEST(Examples, UnknownNameListsKnownOnes) {
  try {
    (void)bbw::make_example("dragon");
    FAIL() << "expected InvalidInput";
  } catch (const bbw::InvalidInput& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("dragon"), std::string::npos) << what;
    for (const auto& name : bbw::example_names())
      EXPECT_NE(what.find(name), std::string::npos) << what;
  }
  EXPECT_THROW((void)bbw::make_example("bar", 0), bbw::InvalidInput);
  EXPECT_THROW((void)bbw::make_example("bar", 1000), bbw::InvalidInput);
}

TEST(Examples, GingerbreadMeshIsAValidDisc) {
  const bbw::Example ex = bbw::make_example("gingerbread");
  EXPECT_GE(ex.V.rows(), 3000);
  EXPECT_LE(ex.V.rows(), 6000);
  expect_valid_triangle_mesh(ex, 15.0);
  expect_valid_triangle_mesh(bbw::make_example("gingerbread", 2), 12.0);
}

// The outline is smooth: consecutive boundary edges turn by little, less as the mesh refines
// (a staircase or sawtooth from the grid would turn by 45 or 90 degrees at any resolution).
double max_boundary_turn_degrees(const bbw::Example& ex) {
  std::map<int, std::vector<int>> next;  // boundary edges, directed as in their triangle
  const auto edges = edge_counts(ex.T);
  for (Eigen::Index t = 0; t < ex.T.rows(); ++t)
    for (int k = 0; k < 3; ++k) {
      const int a = ex.T(t, k), b = ex.T(t, (k + 1) % 3);
      if (edges.at(sorted_edge(a, b)) == 1) next[a].push_back(b);
    }
  double worst = 0;
  for (const auto& [a, bs] : next) {
    EXPECT_EQ(bs.size(), 1u);
    const int b = bs[0];
    const int c = next.at(b).at(0);
    const Eigen::Vector2d u = ex.V.row(b) - ex.V.row(a), w = ex.V.row(c) - ex.V.row(b);
    worst = std::max(worst, std::atan2(std::abs(u.x() * w.y() - u.y() * w.x()), u.dot(w)));
  }
  return worst * 180.0 / M_PI;
}

TEST(Examples, GingerbreadOutlineIsSmooth) {
  EXPECT_LT(max_boundary_turn_degrees(bbw::make_example("gingerbread", 1)), 40.0);
  EXPECT_LT(max_boundary_turn_degrees(bbw::make_example("gingerbread", 2)), 25.0);
}

TEST(Examples, GingerbreadHandlesOnVerticesAndInside) {
  for (int refine : {1, 2}) {
    SCOPED_TRACE("refine " + std::to_string(refine));
    const bbw::Example ex = bbw::make_example("gingerbread", refine);
    EXPECT_EQ(ex.H.P.size(), 3);
    EXPECT_EQ(ex.H.BE.rows(), 7);
    expect_valid_handles(ex);
    // Every handle vertex at least 3 h from the outline.
    const std::vector<int> boundary = boundary_vertices(ex);
    for (Eigen::Index c = 0; c < ex.H.C.rows(); ++c) {
      double nearest = 1e300;
      for (int v : boundary) nearest = std::min(nearest, (ex.V.row(v) - ex.H.C.row(c)).norm());
      EXPECT_GE(nearest, 3 * ex.h * (1 - 1e-9)) << "handle vertex " << c;
    }
  }
}

TEST(Examples, GingerbreadRefinesByFour) {
  const auto n1 = bbw::make_example("gingerbread", 1).V.rows();
  const auto n2 = bbw::make_example("gingerbread", 2).V.rows();
  // Four times the cells; the boundary's share of vertices halves.
  EXPECT_GT(static_cast<double>(n2) / n1, 3.5);
  EXPECT_LT(static_cast<double>(n2) / n1, 4.0);
}

TEST(Examples, GingerbreadIsMirrorSymmetric) {
  const bbw::Example ex = bbw::make_example("gingerbread");
  std::map<std::pair<double, double>, int> at;
  for (Eigen::Index v = 0; v < ex.V.rows(); ++v) at[{ex.V(v, 0), ex.V(v, 1)}] = static_cast<int>(v);
  ASSERT_EQ(static_cast<Eigen::Index>(at.size()), ex.V.rows());
  std::vector<int> mirror(ex.V.rows());
  for (Eigen::Index v = 0; v < ex.V.rows(); ++v) {
    const auto it = at.find({-ex.V(v, 0), ex.V(v, 1)});
    ASSERT_NE(it, at.end()) << "vertex " << v << " has no mirror image";
    mirror[v] = it->second;
  }
  std::set<std::array<int, 3>> tris, mirrored;
  for (Eigen::Index t = 0; t < ex.T.rows(); ++t) {
    std::array<int, 3> a{ex.T(t, 0), ex.T(t, 1), ex.T(t, 2)};
    std::array<int, 3> b{mirror[a[0]], mirror[a[1]], mirror[a[2]]};
    std::sort(a.begin(), a.end());
    std::sort(b.begin(), b.end());
    tris.insert(a);
    mirrored.insert(b);
  }
  EXPECT_EQ(tris, mirrored);
  // Handles mirror too: left and right swap.
  for (Eigen::Index c = 0; c < ex.H.C.rows(); ++c) {
    bool found = false;
    for (Eigen::Index d = 0; d < ex.H.C.rows(); ++d)
      found |= ex.H.C(d, 0) == -ex.H.C(c, 0) && ex.H.C(d, 1) == ex.H.C(c, 1);
    EXPECT_TRUE(found) << "handle vertex " << c;
  }
}

// The legs are close in space but far apart along the shape: no vertex in the gap between
// them, and the shortest path from ankle to ankle through the mesh is several times their
// distance.
TEST(Examples, GingerbreadLegsCloseInSpaceApartInShape) {
  const bbw::Example ex = bbw::make_example("gingerbread");
  const auto index = grid_index(ex);
  const auto find_joint = [&](const std::string& bone) {
    const auto it = std::find(ex.H.names.begin(), ex.H.names.end(), bone);
    EXPECT_NE(it, ex.H.names.end());
    const auto i = static_cast<Eigen::Index>(it - ex.H.names.begin()) - ex.H.P.size();
    return vertex_at(ex, index, ex.H.C.row(ex.H.BE(i, 1)));
  };
  const int left = find_joint("left shin"), right = find_joint("right shin");
  ASSERT_GE(left, 0);
  ASSERT_GE(right, 0);
  const double euclid = (ex.V.row(left) - ex.V.row(right)).norm();
  EXPECT_LT(euclid, 0.25 * (ex.V.col(1).maxCoeff() - ex.V.col(1).minCoeff()));
  for (Eigen::Index v = 0; v < ex.V.rows(); ++v)
    if (ex.V(v, 1) < ex.V(left, 1) + 10 * ex.h) {
      EXPECT_GT(std::abs(ex.V(v, 0)), 1.5 * ex.h) << v;
    }
  // Dijkstra along mesh edges.
  std::vector<std::vector<int>> adj(ex.V.rows());
  for (const auto& [e, c] : edge_counts(ex.T)) {
    adj[e.first].push_back(e.second);
    adj[e.second].push_back(e.first);
  }
  std::vector<double> dist(ex.V.rows(), 1e300);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
  dist[left] = 0;
  queue.push({0, left});
  while (!queue.empty()) {
    const auto [d, v] = queue.top();
    queue.pop();
    if (d > dist[v]) continue;
    for (int w : adj[v]) {
      const double nd = d + (ex.V.row(v) - ex.V.row(w)).norm();
      if (nd < dist[w]) queue.push({dist[w] = nd, w});
    }
  }
  EXPECT_GT(dist[right], 2.5 * euclid);
}

TEST(Examples, BarMeshAndHandles) {
  const bbw::Example ex = bbw::make_example("bar");
  EXPECT_EQ(ex.V.rows(), 41 * 11);
  EXPECT_EQ(ex.T.rows(), 2 * 40 * 10);
  EXPECT_DOUBLE_EQ(ex.V.col(0).minCoeff(), -2.0);
  EXPECT_DOUBLE_EQ(ex.V.col(0).maxCoeff(), 2.0);
  EXPECT_DOUBLE_EQ(ex.V.col(1).minCoeff(), -0.5);
  EXPECT_DOUBLE_EQ(ex.V.col(1).maxCoeff(), 0.5);
  expect_valid_triangle_mesh(ex, 45.0 - 1e-9);
  EXPECT_EQ(static_cast<Eigen::Index>(grid_index(ex).size()), ex.V.rows());  // all on the grid
  EXPECT_EQ(ex.H.P.size(), 3);
  EXPECT_EQ(ex.H.BE.rows(), 0);
  expect_valid_handles(ex);
  const bbw::Example fine = bbw::make_example("bar", 2);
  EXPECT_EQ(fine.V.rows(), 81 * 21);
  expect_valid_handles(fine);
}

TEST(Examples, Bar3dTetsArePositiveAndConforming) {
  const bbw::Example ex = bbw::make_example("bar3d");
  ASSERT_EQ(ex.V.cols(), 3);
  ASSERT_EQ(ex.T.cols(), 4);
  EXPECT_EQ(ex.T.rows(), 40 * 10 * 4 * 6);
  EXPECT_EQ(static_cast<Eigen::Index>(grid_index(ex).size()), ex.V.rows());  // all on the grid
  double total = 0;
  for (Eigen::Index t = 0; t < ex.T.rows(); ++t) {
    const double vol = tet_volume(ex, t);
    EXPECT_NEAR(vol, std::pow(ex.h, 3) / 6.0, 1e-9 * std::pow(ex.h, 3)) << "tet " << t;
    total += vol;
  }
  EXPECT_NEAR(total, 4.0 * 1.0 * 0.4, 1e-9);
  // Faces: each used by at most two tets; the boundary is exactly the box's surface, two
  // triangles per grid square (a mismatch between neighbouring cubes would add more).
  std::map<std::array<int, 3>, int> faces;
  for (Eigen::Index t = 0; t < ex.T.rows(); ++t)
    for (int skip = 0; skip < 4; ++skip) {
      std::array<int, 3> f{};
      int n = 0;
      for (int k = 0; k < 4; ++k)
        if (k != skip) f[n++] = ex.T(t, k);
      std::sort(f.begin(), f.end());
      ++faces[f];
    }
  long boundary = 0;
  for (const auto& [f, c] : faces) {
    EXPECT_LE(c, 2);
    boundary += c == 1;
  }
  EXPECT_EQ(boundary, 2 * 2 * (40 * 10 + 40 * 4 + 10 * 4));
  const auto edges = edge_counts(ex.T);
  EXPECT_EQ(components(static_cast<int>(ex.V.rows()), edges), 1);
  EXPECT_EQ(
      ex.V.rows() - static_cast<long>(edges.size()) + static_cast<long>(faces.size()) - ex.T.rows(),
      1);
}

TEST(Examples, Bar3dIsTheBarExtruded) {
  const bbw::Example flat = bbw::make_example("bar");
  const bbw::Example ex = bbw::make_example("bar3d");
  const Eigen::Index n = flat.V.rows();
  const Eigen::Index layers = 5;
  ASSERT_EQ(ex.V.rows(), n * layers);
  for (Eigen::Index k = 0; k < layers; ++k) {
    EXPECT_EQ(ex.V.block(k * n, 0, n, 2), flat.V) << "layer " << k;
    EXPECT_TRUE((ex.V.block(k * n, 2, n, 1).array() == static_cast<double>(k - 2) * ex.h).all())
        << "layer " << k;
  }
  // The bottom layer's faces are the 2D bar's triangles (the union jack pattern).
  std::set<std::array<int, 3>> bottom, tris;
  for (Eigen::Index t = 0; t < ex.T.rows(); ++t) {
    std::array<int, 3> f{};
    int m = 0;
    for (int k = 0; k < 4; ++k)
      if (ex.T(t, k) < n) f[m++] = ex.T(t, k);
    if (m == 3) {
      std::sort(f.begin(), f.end());
      bottom.insert(f);
    }
  }
  for (Eigen::Index t = 0; t < flat.T.rows(); ++t) {
    std::array<int, 3> f{flat.T(t, 0), flat.T(t, 1), flat.T(t, 2)};
    std::sort(f.begin(), f.end());
    tris.insert(f);
  }
  EXPECT_EQ(bottom, tris);
  // Handles: vertical bones through the 2D point handles, bottom to top.
  EXPECT_EQ(ex.H.P.size(), 0);
  ASSERT_EQ(ex.H.BE.rows(), flat.H.P.size());
  EXPECT_EQ(ex.H.names, flat.H.names);
  for (Eigen::Index i = 0; i < ex.H.BE.rows(); ++i) {
    const Eigen::RowVector3d a = ex.H.C.row(ex.H.BE(i, 0)), b = ex.H.C.row(ex.H.BE(i, 1));
    EXPECT_EQ(a.head<2>(), flat.H.C.row(flat.H.P(i)));
    EXPECT_EQ(b.head<2>(), flat.H.C.row(flat.H.P(i)));
    EXPECT_DOUBLE_EQ(a.z(), ex.V.col(2).minCoeff());
    EXPECT_DOUBLE_EQ(b.z(), ex.V.col(2).maxCoeff());
  }
  expect_valid_handles(ex);
}
