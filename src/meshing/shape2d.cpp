// mesh_outline and read_shape_2d: 2D shapes from planar meshes and by file extension.
#include <algorithm>
#include <cctype>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "bbw/error.hpp"
#include "bbw/io.hpp"
#include "bbw/meshing.hpp"

namespace bbw {

Shape2D mesh_outline(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const std::string& name) {
  if (V.cols() != 2 && V.cols() != 3)
    throw InvalidInput(name + ": vertices must have 2 or 3 columns, got " +
                       std::to_string(V.cols()));
  if (F.cols() != 3 || F.rows() == 0)
    throw InvalidInput(name + ": needs triangles (#F by 3) to find an outline");
  if (V.cols() == 3 && !is_planar(V))
    throw InvalidInput(name + ": not a planar mesh (z varies): a 2D outline needs constant z");
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      if (F(f, k) < 0 || F(f, k) >= V.rows())
        throw InvalidInput(name + ": face " + std::to_string(f) + " has vertex index " +
                           std::to_string(F(f, k)) + " out of range");
  // Boundary edges: used by exactly one face (orientation-free, so inconsistently
  // oriented meshes work too).
  std::map<std::pair<int, int>, int> count;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      int a = F(f, k), b = F(f, (k + 1) % 3);
      if (a == b) continue;
      if (a > b) std::swap(a, b);
      ++count[{a, b}];
    }
  std::map<int, std::vector<int>> adj;
  for (const auto& [e, c] : count)
    if (c == 1) adj[e.first].push_back(e.second), adj[e.second].push_back(e.first);
  if (adj.empty()) throw InvalidInput(name + ": the mesh has no boundary edge (closed surface?)");
  std::map<std::pair<int, int>, char> used;
  auto take = [&](int a, int b) { return used.emplace(std::minmax(a, b), 1).second; };
  Shape2D s;
  s.source = name;
  for (const auto& [start, nb0] : adj) {
    for (int first : nb0) {
      if (!take(start, first)) continue;
      std::vector<int> loop = {start};
      int cur = first;
      // Walk unused boundary edges; a vertex where loops touch has four of them.
      while (cur != start) {
        loop.push_back(cur);
        int next = -1;
        for (int c : adj[cur])
          if (take(cur, c)) {
            next = c;
            break;
          }
        if (next < 0) break;  // open chain (non-manifold mesh): close it as it is
        cur = next;
      }
      if (loop.size() < 3) continue;
      Eigen::MatrixXd L(static_cast<Eigen::Index>(loop.size()), 2);
      for (size_t i = 0; i < loop.size(); ++i) L.row(i) = V.row(loop[i]).leftCols(2);
      s.loops.push_back(std::move(L));
    }
  }
  if (s.loops.empty()) throw InvalidInput(name + ": no boundary loop with three vertices");
  return s;
}

Shape2D read_shape_2d(const std::string& path) {
  std::string ext;
  const size_t dot = path.find_last_of('.');
  if (dot != std::string::npos && path.find_first_of("/\\", dot) == std::string::npos)
    ext = path.substr(dot + 1);
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == "svg") return read_svg_shape(path);
  if (ext == "png") return read_png_shape(path);
  const TriMesh m = read_triangle_mesh(path);
  return mesh_outline(m.V, m.F, path);
}

}  // namespace bbw
