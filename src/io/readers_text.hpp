// Private: the readers on bytes already in memory. `path` only names the file in messages
// (and, where the format depends on it, gives the extension); the public readers in
// bbw/io.hpp read the file and call these. The fuzz targets call them directly.
#pragma once

#include <Eigen/Core>
#include <string>
#include <string_view>

#include "bbw/handles.hpp"
#include "bbw/io.hpp"
#include "bbw/mesh.hpp"

namespace bbw::io {

// By the extension of `path`: .obj, .off, .ply or .stl (the caller checks it is one).
TriMesh read_triangle_mesh(const std::string& path, std::string_view data);
TetMesh read_medit(const std::string& path, std::string_view text);
TetMesh read_tetgen(const std::string& node_path, std::string_view node_text,
                    const std::string& ele_path, std::string_view ele_text);
// A 2D domain from a planar triangle mesh (read_domain's rule; InvalidInput naming path
// when its z varies).
DomainFile domain_from_triangles(const std::string& path, TriMesh mesh);
Handles read_tgf(const std::string& path, std::string_view text);
Handles read_handles_json(const std::string& path, std::string_view text);
Eigen::MatrixXd read_dmat(const std::string& path, std::string_view data);

}  // namespace bbw::io
