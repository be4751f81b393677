// Tet meshes: Medit ".mesh" (read and write) and TetGen ".node"/".ele"; read_domain.
#include <algorithm>
#include <cctype>
#include <filesystem>
#include <string>
#include <vector>

#include "bbw/error.hpp"
#include "bbw/io.hpp"
#include "io/io_util.hpp"
#include "io/mesh_readers.hpp"
#include "io/readers_text.hpp"

namespace bbw {

namespace {

using RowMajorD = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using RowMajorI = Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

Eigen::MatrixXd to_matrix(const std::vector<double>& values, Eigen::Index cols) {
  return Eigen::Map<const RowMajorD>(values.data(), static_cast<Eigen::Index>(values.size()) / cols,
                                     cols);
}

Eigen::MatrixXi to_matrix(const std::vector<int>& values, Eigen::Index cols) {
  return Eigen::Map<const RowMajorI>(values.data(), static_cast<Eigen::Index>(values.size()) / cols,
                                     cols);
}

bool equals_ignore_case(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) ==
                  std::tolower(static_cast<unsigned char>(y));
         });
}

bool is_number(std::string_view token) {
  double v;
  return io::parse_double(token, v) != io::NumberStatus::not_a_number;
}

// Medit sections we skip, with their values per row (-1: the dimension).
struct SkippedSection {
  const char* name;
  int values;
};
constexpr SkippedSection skipped_sections[] = {
    {"Edges", 3},
    {"Corners", 1},
    {"RequiredVertices", 1},
    {"Ridges", 1},
    {"RequiredEdges", 1},
    {"RequiredTriangles", 1},
    {"RequiredQuadrilaterals", 1},
    {"Quadrilaterals", 5},
    {"Hexahedra", 9},
    {"Prisms", 7},
    {"Pyramids", 6},
    {"Normals", -1},
    {"Tangents", -1},
    {"NormalAtVertices", 2},
    {"TangentAtVertices", 2},
    {"NormalAtTriangleVertices", 3},
    {"NormalAtQuadrilateralVertices", 3},
    {"TangentAtEdges", 3},
};

// An element section whose indices are checked once the vertex count is known (Medit
// does not require Vertices to come first).
struct ElementSection {
  const char* kind;
  int corners;
  long line;
  std::vector<int>* values;  // 1-based as read
};

TetMesh read_medit(const std::string& path, std::string_view text) {
  io::TokenCursor cur(text, '#');
  std::string_view tok;
  int dim = 3;
  bool have_vertices = false;
  std::vector<double> xyz;
  std::vector<int> tris, tets;
  std::vector<ElementSection> sections;

  auto next = [&](const std::string& what) {
    if (!cur.next(tok)) {
      throw ParseError(path, cur.line(), "unexpected end of file: expected " + what);
    }
    return tok;
  };
  // The token is read before its line is asked for (argument order is unspecified).
  auto next_integer = [&](const std::string& what) {
    const std::string_view t = next(what);
    return io::parse_integer(t, path, cur.line(), what);
  };
  auto next_coordinate = [&](const std::string& what) {
    const std::string_view t = next(what);
    return io::parse_coordinate(t, path, cur.line(), what);
  };
  auto read_count = [&](const std::string& section) {
    const long long n = next_integer(section + " count");
    if (n < 0 || n > io::max_count) {
      throw ParseError(path, cur.line(), section + ": invalid count " + std::to_string(n));
    }
    // A row takes at least two bytes; this bounds the allocation by the file's size.
    if (!io::fits(n, 2, cur.remaining_bytes() + 1)) {
      throw ParseError(
          path, cur.line(),
          section + " declares " + std::to_string(n) + " rows but the file is too short for them");
    }
    return n;
  };
  auto read_elements = [&](const char* section, const char* kind, int corners,
                           std::vector<int>& out) {
    const long line = cur.line();
    const long long n = read_count(section);
    out.reserve(static_cast<std::size_t>(n) * static_cast<std::size_t>(corners));
    const long long nv = static_cast<long long>(xyz.size() / 3);
    for (long long i = 0; i < n; ++i) {
      const std::string what = std::string(kind) + " " + std::to_string(i + 1);
      for (int k = 0; k < corners; ++k) {
        const long long index = next_integer(what);
        if (have_vertices && (index < 1 || index > nv)) {
          throw ParseError(path, cur.line(),
                           what + " references vertex " + std::to_string(index) +
                               " but there are " + std::to_string(nv) + " vertices");
        }
        if (index < 1 || index > io::max_count) {
          throw ParseError(
              path, cur.line(),
              what + " references vertex " + std::to_string(index) + " (indices start at 1)");
        }
        out.push_back(static_cast<int>(index));
      }
      next_integer(what + " reference");
    }
    if (!have_vertices) sections.push_back({kind, corners, line, &out});
  };

  while (cur.next(tok)) {
    const long ln = cur.line();
    if (is_number(tok)) {
      throw ParseError(path, ln,
                       "expected a section keyword, got " + io::quote(tok) +
                           " (does a section hold more rows than its count?)");
    }
    if (equals_ignore_case(tok, "End")) break;
    if (equals_ignore_case(tok, "MeshVersionFormatted")) {
      const long long v = next_integer("version");
      if (v < 1 || v > 4) {
        throw ParseError(path, cur.line(), "unsupported MeshVersionFormatted " + std::to_string(v));
      }
    } else if (equals_ignore_case(tok, "Dimension")) {
      const long long d = next_integer("dimension");
      if (d != 3) {
        throw ParseError(path, cur.line(),
                         "Dimension " + std::to_string(d) + ": tet meshes must be 3D");
      }
      dim = static_cast<int>(d);
    } else if (equals_ignore_case(tok, "Vertices")) {
      if (have_vertices) throw ParseError(path, ln, "a second Vertices section");
      const long long n = read_count("Vertices");
      xyz.reserve(static_cast<std::size_t>(n) * 3);
      for (long long i = 0; i < n; ++i) {
        const std::string what = "vertex " + std::to_string(i + 1);
        for (int k = 0; k < dim; ++k) {
          xyz.push_back(next_coordinate(what));
        }
        next_integer(what + " reference");
      }
      have_vertices = true;
    } else if (equals_ignore_case(tok, "Triangles")) {
      read_elements("Triangles", "triangle", 3, tris);
    } else if (equals_ignore_case(tok, "Tetrahedra")) {
      read_elements("Tetrahedra", "tetrahedron", 4, tets);
    } else {
      const SkippedSection* known = nullptr;
      for (const SkippedSection& s : skipped_sections) {
        if (equals_ignore_case(tok, s.name)) known = &s;
      }
      const std::string name(tok);
      if (known) {
        const long long per_row = known->values < 0 ? dim : known->values;
        const long long n = read_count(name);
        for (long long i = 0; i < n * per_row; ++i) {
          const std::string what = name + " row " + std::to_string(i / per_row + 1);
          if (!is_number(next(what))) {
            throw ParseError(path, cur.line(), what + ": expected a number, got " + io::quote(tok));
          }
        }
      } else {
        // An unknown section: its rows are numbers up to the next keyword.
        std::string_view peeked;
        while (cur.peek(peeked) && is_number(peeked)) cur.next(peeked);
      }
    }
  }

  const long long nv = static_cast<long long>(xyz.size() / 3);
  for (const ElementSection& s : sections) {
    const std::vector<int>& v = *s.values;
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (v[i] > nv) {
        throw ParseError(path, s.line,
                         std::string(s.kind) + " " + std::to_string(i / s.corners + 1) +
                             " of this section references vertex " + std::to_string(v[i]) +
                             " but there are " + std::to_string(nv) + " vertices");
      }
    }
  }
  if (tets.empty()) throw ParseError(path, 0, "no tetrahedra");
  for (int& i : tris) --i;
  for (int& i : tets) --i;
  TetMesh mesh;
  mesh.V = to_matrix(xyz, 3);
  mesh.T = to_matrix(tets, 4);
  mesh.F = tris.empty() ? Eigen::MatrixXi(0, 3) : to_matrix(tris, 3);
  return mesh;
}

// Next line with content of a TetGen file ('#' comments); false at the end.
bool next_row(io::LineCursor& lines, std::vector<std::string_view>& tok) {
  std::string_view line;
  while (lines.next(line)) {
    const std::size_t hash = line.find('#');
    io::split(hash == std::string_view::npos ? line : line.substr(0, hash), tok);
    if (!tok.empty()) return true;
  }
  return false;
}

// Reads a TetGen header of `expected` counts (missing trailing ones are 0).
std::vector<long long> read_tetgen_header(const std::string& path, io::LineCursor& lines,
                                          std::vector<std::string_view>& tok, int expected) {
  if (!next_row(lines, tok)) throw ParseError(path, lines.line_number(), "empty file");
  if (static_cast<int>(tok.size()) > expected) {
    throw ParseError(path, lines.line_number(),
                     "header: expected at most " + std::to_string(expected) + " values, got " +
                         std::to_string(tok.size()));
  }
  std::vector<long long> h(static_cast<std::size_t>(expected), 0);
  for (std::size_t i = 0; i < tok.size(); ++i) {
    h[i] = io::parse_integer(tok[i], path, lines.line_number(), "header");
    if (h[i] < 0) throw ParseError(path, lines.line_number(), "header: negative value");
    if (h[i] > io::max_count)
      throw ParseError(path, lines.line_number(), "header: value too large");
  }
  return h;
}

// Checks a row's leading index: the first fixes the base (0 or 1), the others follow on.
void check_row_index(const std::string& path, long line, std::string_view token,
                     const std::string& what, long long row, long long& base) {
  const long long index = io::parse_integer(token, path, line, what + " index");
  if (row == 0) {
    if (index != 0 && index != 1) {
      throw ParseError(path, line, "the first index must be 0 or 1, got " + std::to_string(index));
    }
    base = index;
  } else if (index != base + row) {
    throw ParseError(
        path, line,
        what + ": expected index " + std::to_string(base + row) + ", got " + std::to_string(index));
  }
}

TetMesh read_tetgen(const std::string& node_path, std::string_view node_text,
                    const std::string& ele_path, std::string_view ele_text) {
  std::vector<std::string_view> tok;
  TetMesh mesh;
  long long node_base = 0;
  long long nv = 0;
  {
    io::LineCursor lines(node_text);
    const std::vector<long long> h = read_tetgen_header(node_path, lines, tok, 4);
    const long header_line = lines.line_number();
    nv = h[0];
    if (h[1] != 3) {
      throw ParseError(node_path, header_line, "dimension must be 3, got " + std::to_string(h[1]));
    }
    if (h[3] > 1) throw ParseError(node_path, header_line, "boundary marker flag must be 0 or 1");
    if (nv > io::max_count || !io::fits(nv, 2, lines.remaining_bytes() + 1)) {
      throw ParseError(
          node_path, header_line,
          "header declares " + std::to_string(nv) + " points but the file is too short for them");
    }
    const std::size_t columns = static_cast<std::size_t>(4 + h[2] + h[3]);
    std::vector<double> xyz;
    xyz.reserve(static_cast<std::size_t>(nv) * 3);
    for (long long i = 0; i < nv; ++i) {
      if (!next_row(lines, tok)) {
        throw ParseError(node_path, lines.line_number(),
                         "unexpected end of file: expected " + std::to_string(nv) +
                             " points, got " + std::to_string(i));
      }
      const long ln = lines.line_number();
      const std::string what = "point " + std::to_string(i + 1);
      if (tok.size() != columns) {
        throw ParseError(node_path, ln,
                         what + ": expected " + std::to_string(columns) + " values, got " +
                             std::to_string(tok.size()));
      }
      check_row_index(node_path, ln, tok[0], what, i, node_base);
      for (std::size_t k = 1; k <= 3; ++k) {
        xyz.push_back(io::parse_coordinate(tok[k], node_path, ln, what));
      }
    }
    mesh.V = to_matrix(xyz, 3);
  }
  {
    io::LineCursor lines(ele_text);
    const std::vector<long long> h = read_tetgen_header(ele_path, lines, tok, 3);
    const long header_line = lines.line_number();
    const long long nt = h[0];
    if (h[1] != 4 && h[1] != 10) {
      throw ParseError(ele_path, header_line,
                       "nodes per tetrahedron must be 4 or 10, got " + std::to_string(h[1]));
    }
    if (nt > io::max_count || !io::fits(nt, 2, lines.remaining_bytes() + 1)) {
      throw ParseError(ele_path, header_line,
                       "header declares " + std::to_string(nt) +
                           " tetrahedra but the file is too short for them");
    }
    if (nt == 0) throw ParseError(ele_path, header_line, "no tetrahedra");
    const std::size_t columns = static_cast<std::size_t>(1 + h[1] + h[2]);
    std::vector<int> tets;
    tets.reserve(static_cast<std::size_t>(nt) * 4);
    long long ele_base = 0;
    for (long long i = 0; i < nt; ++i) {
      if (!next_row(lines, tok)) {
        throw ParseError(ele_path, lines.line_number(),
                         "unexpected end of file: expected " + std::to_string(nt) +
                             " tetrahedra, got " + std::to_string(i));
      }
      const long ln = lines.line_number();
      const std::string what = "tetrahedron " + std::to_string(i + 1);
      if (tok.size() != columns) {
        throw ParseError(ele_path, ln,
                         what + ": expected " + std::to_string(columns) + " values, got " +
                             std::to_string(tok.size()));
      }
      check_row_index(ele_path, ln, tok[0], what, i, ele_base);
      // Quadratic tets list the 4 corners first.
      for (std::size_t k = 1; k <= 4; ++k) {
        const long long index = io::parse_integer(tok[k], ele_path, ln, what);
        if (index < node_base || index - node_base >= nv) {
          throw ParseError(ele_path, ln,
                           what + " references point " + std::to_string(index) + " but " +
                               node_path + " has points " + std::to_string(node_base) + ".." +
                               std::to_string(node_base + nv - 1));
        }
        tets.push_back(static_cast<int>(index - node_base));
      }
    }
    mesh.T = to_matrix(tets, 4);
  }
  mesh.F = Eigen::MatrixXi(0, 3);
  return mesh;
}

// The sibling of a TetGen file with extension `ext` (".node" or ".ele"), keeping the case.
std::string tetgen_sibling(const std::string& path, const char* ext) {
  std::filesystem::path p(path);
  const std::string old_ext = p.extension().string();
  std::string new_ext = ext;
  const bool upper = std::all_of(old_ext.begin() + 1, old_ext.end(), [](char c) {
    return std::isupper(static_cast<unsigned char>(c));
  });
  if (upper) {
    for (char& c : new_ext) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  }
  p.replace_extension(new_ext);
  return p.string();
}

bool is_tet_extension(const std::string& ext) {
  return ext == ".mesh" || ext == ".node" || ext == ".ele";
}

}  // namespace

TetMesh read_tet_mesh(const std::string& path) {
  const std::string ext = io::lower_extension(path);
  if (ext == ".mesh") return read_medit(path, io::read_file(path));
  if (ext == ".node" || ext == ".ele") {
    const std::string node = ext == ".node" ? path : tetgen_sibling(path, ".node");
    const std::string ele = ext == ".ele" ? path : tetgen_sibling(path, ".ele");
    // The .node first, so a missing mesh is reported by the file the user named.
    const std::string node_text = io::read_file(node);
    return read_tetgen(node, node_text, ele, io::read_file(ele));
  }
  throw ParseError(
      path, 0, "unknown tet mesh extension " + io::quote(ext) + " (expected .mesh, .node or .ele)");
}

void write_medit(const std::string& path, const TetMesh& mesh) {
  const Eigen::Index nv = mesh.V.rows();
  if (mesh.V.cols() != 3 && nv > 0) {
    throw InvalidInput("write_medit '" + path + "': V must have 3 columns");
  }
  if (mesh.T.cols() != 4 && mesh.T.rows() > 0) {
    throw InvalidInput("write_medit '" + path + "': T must have 4 columns");
  }
  if (mesh.F.cols() != 3 && mesh.F.rows() > 0) {
    throw InvalidInput("write_medit '" + path + "': F must have 3 columns");
  }
  auto check = [&](const Eigen::MatrixXi& M, const char* what) {
    for (Eigen::Index i = 0; i < M.rows(); ++i) {
      for (Eigen::Index k = 0; k < M.cols(); ++k) {
        if (M(i, k) < 0 || M(i, k) >= nv) {
          throw InvalidInput("write_medit '" + path + "': " + what + " " + std::to_string(i) +
                             " references vertex " + std::to_string(M(i, k)) + " but there are " +
                             std::to_string(nv) + " vertices");
        }
      }
    }
  };
  check(mesh.T, "tetrahedron");
  check(mesh.F, "triangle");
  std::string out = "MeshVersionFormatted 1\nDimension 3\nVertices\n";
  io::append_int(out, nv);
  out += '\n';
  for (Eigen::Index i = 0; i < nv; ++i) {
    for (Eigen::Index k = 0; k < 3; ++k) {
      io::append_double(out, mesh.V(i, k));
      out += ' ';
    }
    out += "0\n";
  }
  auto elements = [&](const Eigen::MatrixXi& M, const char* keyword) {
    out += keyword;
    out += '\n';
    io::append_int(out, M.rows());
    out += '\n';
    for (Eigen::Index i = 0; i < M.rows(); ++i) {
      for (Eigen::Index k = 0; k < M.cols(); ++k) {
        io::append_int(out, M(i, k) + 1LL);
        out += ' ';
      }
      out += "0\n";
    }
  };
  if (mesh.F.rows() > 0) elements(mesh.F, "Triangles");
  elements(mesh.T, "Tetrahedra");
  out += "End\n";
  write_file_atomic(path, out);
}

TetMesh io::read_medit(const std::string& path, std::string_view text) {
  return bbw::read_medit(path, text);
}

TetMesh io::read_tetgen(const std::string& node_path, std::string_view node_text,
                        const std::string& ele_path, std::string_view ele_text) {
  return bbw::read_tetgen(node_path, node_text, ele_path, ele_text);
}

std::vector<std::string> domain_files(const std::string& path) {
  const std::string ext = io::lower_extension(path);
  if (ext == ".node") return {path, tetgen_sibling(path, ".ele")};
  if (ext == ".ele") return {path, tetgen_sibling(path, ".node")};
  return {path};
}

DomainFile read_domain(const std::string& path) {
  const std::string ext = io::lower_extension(path);
  DomainFile file;
  if (is_tet_extension(ext)) {
    file.tets = read_tet_mesh(path);
    file.domain.V = file.tets.V;
    file.domain.T = file.tets.T;
    return file;
  }
  if (ext != ".obj" && ext != ".off" && ext != ".ply" && ext != ".stl") {
    throw ParseError(path, 0,
                     "unknown mesh extension " + io::quote(ext) +
                         " (expected .mesh, .node, .ele, .obj, .off, .ply or .stl)");
  }
  return io::domain_from_triangles(path, read_triangle_mesh(path));
}

DomainFile io::domain_from_triangles(const std::string& path, TriMesh mesh) {
  DomainFile file;
  file.tris = std::move(mesh);
  if (!is_planar(file.tris.V)) {
    throw InvalidInput(path +
                       ": the surface is not planar (its z varies), so it is not a 2D domain; "
                       "tetrahedralise it first (bbw mesh)");
  }
  // is_planar allows round-off in z; the middle of the range is the plane.
  if (file.tris.V.rows() > 0) {
    file.plane_z = 0.5 * (file.tris.V.col(2).minCoeff() + file.tris.V.col(2).maxCoeff());
  }
  file.domain.V = file.tris.V.leftCols(2);
  file.domain.T = file.tris.F;
  return file;
}

}  // namespace bbw
