// Private: the per-format triangle mesh readers behind read_triangle_mesh. Each takes the
// file's name (for messages) and its bytes.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "bbw/mesh.hpp"

namespace bbw::io {

TriMesh read_obj(const std::string& path, std::string_view text);
TriMesh read_off(const std::string& path, std::string_view text);
TriMesh read_ply(const std::string& path, std::string_view data);
TriMesh read_stl(const std::string& path, std::string_view data);

// Packs flat xyz triples and index triples into a TriMesh; throws ParseError when there
// are no triangles (a domain needs some).
TriMesh make_tri_mesh(const std::string& path, const std::vector<double>& xyz,
                      const std::vector<int>& tris);

}  // namespace bbw::io
