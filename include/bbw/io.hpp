// Readers and writers (formats: docs/formats.md). Every reader throws
// ParseError("FILE:LINE: reason") on malformed input (LINE omitted for binary files and
// missing files). Every writer writes to a temporary file next to the target and renames
// it into place, so a failed write never leaves a half-written file; it throws Error
// naming the path when the folder is missing or the write fails, and InvalidInput for
// arrays it cannot write. Readers and writers take time linear in the file's size.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "bbw/handles.hpp"
#include "bbw/mesh.hpp"

namespace bbw {

// Triangle meshes: OBJ, OFF, PLY (ASCII and binary little/big endian), STL (ASCII and
// binary), chosen by extension (case-insensitive). Polygons are fan-triangulated.
// STL's duplicated corners are merged exactly.
TriMesh read_triangle_mesh(const std::string& path);
// V #V by 2 or 3 (2: z = 0), F #F by 3 or more (polygons) 0-based indices into V.
void write_obj(const std::string& path, const Eigen::MatrixXd& V, const Eigen::MatrixXi& F);

// Tet meshes: Medit ".mesh" (ASCII; Vertices, Triangles, Tetrahedra; 1-based) or TetGen
// ".node"/".ele" (give either; the other is found beside it; 0- or 1-based as declared by
// the first index).
TetMesh read_tet_mesh(const std::string& path);
void write_medit(const std::string& path, const TetMesh& mesh);

// A domain mesh: a tet mesh (".mesh", ".node", ".ele") gives a 3D domain; a triangle mesh
// gives a 2D domain when it is planar (DomainFile::plane_z records its z) and an error
// otherwise.
struct DomainFile {
  Domain domain;
  double plane_z = 0.0;  // the z of a planar triangle mesh
  TetMesh tets;          // as read, when the file is a tet mesh
  TriMesh tris;          // as read, when the file is a triangle mesh
};
DomainFile read_domain(const std::string& path);

// The files read_domain opens for `path`: the path itself and, for TetGen ".node"/".ele",
// its sibling. Outputs must not name any of them.
std::vector<std::string> domain_files(const std::string& path);

// Handles from libigl's TGF ("index x y z [ignored...]", "#", edges "a b [bone pseudo
// cage]" 1-based, "#"), 3D positions. An edge without flags is a bone. Joints on no bone
// are point handles in file order; bones follow in file order.
Handles read_tgf(const std::string& path);

// Writes H as TGF, readable by read_tgf with the same weight order: the point handles'
// joints first, in the order of P, then the other joints in the order of C; bones, cage
// edges and pseudo-edges as flagged edges ("a b bone pseudo cage", 1-based). 2D handles
// (C with 2 columns) get z = plane_z. TGF cannot hold names, depth values or cage faces:
// names and depth are not written; a handle set with cage faces (CF), or a joint on a bone
// that is also a point handle, throws InvalidInput (use JSON).
void write_handles_tgf(const std::string& path, const Handles& H, double plane_z = 0.0);

// Handles from our JSON schema (see docs/handles-json.md).
Handles read_handles_json(const std::string& path);

// By extension: ".tgf" or ".json".
Handles read_handles(const std::string& path);

// Dense matrices as libigl's DMAT: ASCII ("cols rows" then values column-major) or
// binary ("0 0", "cols rows", little-endian doubles column-major). read_dmat detects
// which.
Eigen::MatrixXd read_dmat(const std::string& path);
void write_dmat(const std::string& path, const Eigen::MatrixXd& W, bool binary = false);

// CSV: one row per line, comma separated, full double precision.
void write_csv(const std::string& path, const Eigen::MatrixXd& W);

// Writes `contents` to `path` atomically (temporary file + rename). Throws Error.
void write_file_atomic(const std::string& path, const std::string& contents);

}  // namespace bbw
