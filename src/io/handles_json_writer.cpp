// write_handles_json (include/bbw/handles_json_writer.hpp).
#include "bbw/handles_json_writer.hpp"

#include <algorithm>
#include <map>
#include <nlohmann/json.hpp>
#include <numeric>
#include <set>

#include "bbw/error.hpp"
#include "bbw/io.hpp"

namespace bbw {

namespace {

using nlohmann::json;

// Disjoint sets over C rows.
struct Sets {
  std::vector<int> up;
  explicit Sets(Eigen::Index n) : up(static_cast<std::size_t>(n)) {
    std::iota(up.begin(), up.end(), 0);
  }
  int find(int a) {
    while (up[static_cast<std::size_t>(a)] != a)
      a = up[static_cast<std::size_t>(a)] =
          up[static_cast<std::size_t>(up[static_cast<std::size_t>(a)])];
    return a;
  }
  void join(int a, int b) { up[static_cast<std::size_t>(find(a))] = find(b); }
};

}  // namespace

std::vector<int> write_handles_json(const std::string& path, const Handles& H) {
  validate_handles(H, path);
  const int dim = H.dim();
  const int np = static_cast<int>(H.P.size());
  const bool named = static_cast<int>(H.names.size()) == H.num_weights();
  const bool depths = dim == 2 && H.depth.size() == H.num_weights();
  auto position = [&](int c) {
    json p = json::array();
    for (int k = 0; k < dim; ++k) p.push_back(H.C(c, k));
    return p;
  };
  // A handle's entry: its position, and its name and depth when it has them.
  auto entry = [&](int weight, int c) {
    json e = {{"position", position(c)}};
    if (named && !H.names[static_cast<std::size_t>(weight)].empty())
      e["name"] = H.names[static_cast<std::size_t>(weight)];
    if (depths) e["depth"] = H.depth(weight);
    return e;
  };
  std::map<int, int> point_of_c;  // C row -> point handle (weight)
  for (int j = 0; j < np; ++j) point_of_c[H.P(j)] = j;

  // Cages: components of point handles joined by cage edges or faces.
  Sets cage(H.C.rows());
  std::vector<char> on_cage(static_cast<std::size_t>(H.C.rows()), 0);
  std::vector<char> has_edge(static_cast<std::size_t>(H.C.rows()), 0),
      has_face(static_cast<std::size_t>(H.C.rows()), 0);
  std::vector<std::vector<int>> adjacent(static_cast<std::size_t>(H.C.rows()));
  for (Eigen::Index e = 0; e < H.CE.rows(); ++e) {
    const int a = H.CE(e, 0), b = H.CE(e, 1);
    cage.join(a, b);
    on_cage[static_cast<std::size_t>(a)] = on_cage[static_cast<std::size_t>(b)] = 1;
    has_edge[static_cast<std::size_t>(a)] = has_edge[static_cast<std::size_t>(b)] = 1;
    adjacent[static_cast<std::size_t>(a)].push_back(b);
    adjacent[static_cast<std::size_t>(b)].push_back(a);
  }
  for (Eigen::Index f = 0; f < H.CF.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = H.CF(f, k);
      cage.join(a, H.CF(f, (k + 1) % 3));
      on_cage[static_cast<std::size_t>(a)] = has_face[static_cast<std::size_t>(a)] = 1;
    }

  std::vector<int> order;  // file weight -> H weight
  json points = json::array();
  for (int j = 0; j < np; ++j)
    if (!on_cage[static_cast<std::size_t>(H.P(j))]) {
      points.push_back(entry(j, H.P(j)));
      order.push_back(j);
    }
  json cages = json::array();
  std::set<int> done;
  for (int j = 0; j < np; ++j) {
    const int c0 = H.P(j);
    if (!on_cage[static_cast<std::size_t>(c0)] || done.count(cage.find(c0))) continue;
    const int root = cage.find(c0);
    done.insert(root);
    std::vector<int> members;  // C rows, in P order
    for (int k = 0; k < np; ++k)
      if (on_cage[static_cast<std::size_t>(H.P(k))] && cage.find(H.P(k)) == root)
        members.push_back(H.P(k));
    const bool faces = std::any_of(members.begin(), members.end(), [&](int c) {
      return has_face[static_cast<std::size_t>(c)] != 0;
    });
    const bool edges = std::any_of(members.begin(), members.end(), [&](int c) {
      return has_edge[static_cast<std::size_t>(c)] != 0;
    });
    if (faces && edges)
      throw InvalidInput(path + ": " + H.describe(point_of_c[c0]) +
                         ": a cage with both edges and faces cannot be written as JSON");
    json c = json::object();
    std::vector<int> walk;
    if (faces) {
      walk = members;
      std::map<int, int> local;
      for (std::size_t k = 0; k < walk.size(); ++k) local[walk[k]] = static_cast<int>(k);
      json fs = json::array();
      for (Eigen::Index f = 0; f < H.CF.rows(); ++f)
        if (cage.find(H.CF(f, 0)) == root)
          fs.push_back({local[H.CF(f, 0)], local[H.CF(f, 1)], local[H.CF(f, 2)]});
      c["faces"] = fs;
    } else {
      // A polyline or polygon: from an end if it has one, else from its first vertex in P.
      int start = members.front();
      for (int m : members) {
        const std::size_t d = adjacent[static_cast<std::size_t>(m)].size();
        if (d > 2)
          throw InvalidInput(path + ": " + H.describe(point_of_c[m]) +
                             ": the cage branches there (" + std::to_string(d) +
                             " edges); JSON cages are polygons or polylines");
        if (d == 1 && adjacent[static_cast<std::size_t>(start)].size() != 1) start = m;
      }
      int prev = -1, at = start;
      while (at >= 0 && std::find(walk.begin(), walk.end(), at) == walk.end()) {
        walk.push_back(at);
        // The way on: of the unvisited neighbours, the first in P (so a cage read from JSON
        // is written in its own order).
        int next = -1;
        for (int n : adjacent[static_cast<std::size_t>(at)])
          if (n != prev && std::find(walk.begin(), walk.end(), n) == walk.end() &&
              (next < 0 || point_of_c[n] < point_of_c[next]))
            next = n;
        prev = at;
        at = next;
      }
      const bool closed = adjacent[static_cast<std::size_t>(start)].size() == 2;
      c["closed"] = closed;
      if (walk.size() != members.size() || (closed && walk.size() < 3))
        throw InvalidInput(path + ": " + H.describe(point_of_c[start]) +
                           ": the cage's edges are not one polygon or polyline");
    }
    json vs = json::array();
    for (int m : walk) {
      vs.push_back(entry(point_of_c[m], m));
      order.push_back(point_of_c[m]);
    }
    c["vertices"] = vs;
    cages.push_back(c);
  }
  // Pseudo-edges by the point handles' file indices.
  std::map<int, int> file_index_of_c;
  for (std::size_t k = 0; k < order.size(); ++k)
    file_index_of_c[H.P(order[k])] = static_cast<int>(k);
  json pseudo = json::array();
  for (Eigen::Index e = 0; e < H.PE.rows(); ++e)
    pseudo.push_back({file_index_of_c[H.PE(e, 0)], file_index_of_c[H.PE(e, 1)]});

  // Skeletons: components of bones sharing joints.
  Sets bones(H.C.rows());
  for (Eigen::Index i = 0; i < H.BE.rows(); ++i) bones.join(H.BE(i, 0), H.BE(i, 1));
  json skeletons = json::array();
  std::set<int> seen;
  for (Eigen::Index i = 0; i < H.BE.rows(); ++i) {
    const int root = bones.find(H.BE(i, 0));
    if (seen.count(root)) continue;
    seen.insert(root);
    std::map<int, int> local;
    json joints = json::array(), bs = json::array();
    for (Eigen::Index k = i; k < H.BE.rows(); ++k) {
      if (bones.find(H.BE(k, 0)) != root) continue;
      for (int end = 0; end < 2; ++end) {
        const int c = H.BE(k, end);
        if (!local.count(c)) {
          local[c] = static_cast<int>(joints.size());
          joints.push_back(position(c));
        }
      }
      const int weight = np + static_cast<int>(k);
      json b = {{"joints", {local[H.BE(k, 0)], local[H.BE(k, 1)]}}};
      if (named && !H.names[static_cast<std::size_t>(weight)].empty())
        b["name"] = H.names[static_cast<std::size_t>(weight)];
      if (depths) b["depth"] = H.depth(weight);
      bs.push_back(b);
      order.push_back(weight);
    }
    skeletons.push_back({{"joints", joints}, {"bones", bs}});
  }

  json root = {{"dim", dim}};
  if (!points.empty()) root["points"] = points;
  if (!cages.empty()) root["cages"] = cages;
  if (!skeletons.empty()) root["skeletons"] = skeletons;
  if (!pseudo.empty()) root["pseudo_edges"] = pseudo;
  write_file_atomic(path, root.dump(1) + "\n");
  return order;
}

}  // namespace bbw
