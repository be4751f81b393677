// Triangle meshes: format dispatch, OBJ and OFF readers, the OBJ writer.
#include <string>
#include <vector>

#include "bbw/error.hpp"
#include "bbw/io.hpp"
#include "io/io_util.hpp"
#include "io/mesh_readers.hpp"
#include "io/readers_text.hpp"

namespace bbw {

namespace io {

TriMesh make_tri_mesh(const std::string& path, const std::vector<double>& xyz,
                      const std::vector<int>& tris) {
  if (tris.empty()) throw ParseError(path, 0, "the mesh has no faces");
  using RowMajorD = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
  using RowMajorI = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;
  TriMesh mesh;
  mesh.V = Eigen::Map<const RowMajorD>(xyz.data(), static_cast<Eigen::Index>(xyz.size() / 3), 3);
  mesh.F = Eigen::Map<const RowMajorI>(tris.data(), static_cast<Eigen::Index>(tris.size() / 3), 3);
  return mesh;
}

namespace {

void fan_triangulate(const std::vector<int>& polygon, std::vector<int>& tris) {
  for (std::size_t k = 1; k + 1 < polygon.size(); ++k) {
    tris.push_back(polygon[0]);
    tris.push_back(polygon[k]);
    tris.push_back(polygon[k + 1]);
  }
}

std::string ordinal(const char* what, long long n) {
  return what + (" " + std::to_string(n));
}

}  // namespace

TriMesh read_obj(const std::string& path, std::string_view text) {
  // A first pass counts the vertices so that forward references are checked on the face's
  // own line.
  long long total_vertices = 0;
  {
    LineCursor lines(text);
    std::string_view line;
    while (lines.next(line)) {
      line = trim(line);
      if (line.size() >= 2 && line[0] == 'v' && is_space(line[1])) ++total_vertices;
    }
  }
  if (total_vertices > max_count) throw ParseError(path, 0, "too many vertices");

  std::vector<double> xyz;
  std::vector<int> tris;
  std::vector<int> polygon;
  std::vector<std::string_view> tok;
  xyz.reserve(static_cast<std::size_t>(total_vertices) * 3);
  long long vertices = 0;
  long long faces = 0;
  LineCursor lines(text);
  std::string_view line;
  while (lines.next(line)) {
    const long ln = lines.line_number();
    split(line, tok);
    if (tok.empty() || tok[0].front() == '#') continue;
    if (tok[0] == "v") {
      ++vertices;
      const std::string what = ordinal("vertex", vertices);
      if (tok.size() < 4) {
        throw ParseError(path, ln,
                         what + ": expected 3 coordinates, got " + std::to_string(tok.size() - 1));
      }
      // Extra values (w, or vertex colours) are ignored.
      for (int k = 1; k <= 3; ++k) xyz.push_back(parse_coordinate(tok[k], path, ln, what));
    } else if (tok[0] == "f") {
      ++faces;
      const std::string what = ordinal("face", faces);
      if (tok.size() < 4) {
        throw ParseError(
            path, ln,
            what + ": expected at least 3 vertices, got " + std::to_string(tok.size() - 1));
      }
      polygon.clear();
      for (std::size_t k = 1; k < tok.size(); ++k) {
        // "v", "v/vt", "v//vn", "v/vt/vn": only the position index matters.
        const std::string_view ref = tok[k].substr(0, tok[k].find('/'));
        const long long index = parse_integer(ref, path, ln, what);
        long long zero_based = 0;
        if (index > 0) {
          if (index > total_vertices) {
            throw ParseError(path, ln,
                             what + " references vertex " + std::to_string(index) +
                                 " but there are " + std::to_string(total_vertices) + " vertices");
          }
          zero_based = index - 1;
        } else if (index < 0) {
          // Relative to the vertices read so far.
          if (index < -vertices) {
            throw ParseError(path, ln,
                             what + " references vertex " + std::to_string(index) + " but only " +
                                 std::to_string(vertices) + " vertices precede it");
          }
          zero_based = vertices + index;
        } else {
          throw ParseError(path, ln, what + ": vertex index 0 is invalid (OBJ indices start at 1)");
        }
        polygon.push_back(static_cast<int>(zero_based));
      }
      fan_triangulate(polygon, tris);
    }
    // vt, vn, g, o, s, usemtl, mtllib, l, p, ...: not needed for a domain.
  }
  return make_tri_mesh(path, xyz, tris);
}

namespace {

// OFF text without its comments.
std::string_view strip_comment(std::string_view line) {
  const std::size_t hash = line.find('#');
  return hash == std::string_view::npos ? line : line.substr(0, hash);
}

// Next line with content; false at the end.
bool next_content_line(LineCursor& lines, std::vector<std::string_view>& tok) {
  std::string_view line;
  while (lines.next(line)) {
    split(strip_comment(line), tok);
    if (!tok.empty()) return true;
  }
  return false;
}

}  // namespace

TriMesh read_off(const std::string& path, std::string_view text) {
  LineCursor lines(text);
  std::vector<std::string_view> tok;
  if (!next_content_line(lines, tok)) throw ParseError(path, 0, "empty file (expected \"OFF\")");

  // Header: [ST][C][N]OFF, optionally followed by the counts on the same line; some
  // writers omit it altogether and start with the counts.
  std::size_t first_count = 0;
  long long probe = 0;
  if (parse_int(tok[0], probe) != NumberStatus::ok) {
    const std::string_view magic = tok[0];
    const bool ends_off = magic.size() >= 3 && magic.substr(magic.size() - 3) == "OFF";
    const std::string_view prefix = magic.substr(0, ends_off ? magic.size() - 3 : 0);
    if (ends_off && prefix.find_first_of("4n") != std::string_view::npos) {
      throw ParseError(path, lines.line_number(),
                       "OFF variant " + quote(magic) + " (4D or n-D vertices) is not supported");
    }
    if (!ends_off || prefix.find_first_not_of("STCN") != std::string_view::npos) {
      throw ParseError(path, lines.line_number(), "expected \"OFF\", got " + quote(magic));
    }
    if (tok.size() > 1 && tok[1] == "BINARY") {
      throw ParseError(path, lines.line_number(), "binary OFF is not supported");
    }
    if (tok.size() > 1) {
      first_count = 1;
    } else if (!next_content_line(lines, tok)) {
      throw ParseError(path, lines.line_number(), "missing vertex and face counts");
    }
  }
  if (tok.size() < first_count + 2) {
    throw ParseError(path, lines.line_number(), "expected vertex and face counts");
  }
  const long header_line = lines.line_number();
  const long long nv = parse_integer(tok[first_count], path, header_line, "vertex count");
  const long long nf = parse_integer(tok[first_count + 1], path, header_line, "face count");
  if (nv < 0 || nf < 0 || nv > max_count || nf > max_count) {
    throw ParseError(
        path, header_line,
        "invalid counts: " + std::to_string(nv) + " vertices, " + std::to_string(nf) + " faces");
  }
  // Every vertex and face takes a line of at least two bytes.
  if (!fits(nv + nf, 2, lines.remaining_bytes() + 1)) {
    throw ParseError(path, header_line,
                     "header declares " + std::to_string(nv) + " vertices and " +
                         std::to_string(nf) + " faces but the file is too short for them");
  }

  std::vector<double> xyz;
  xyz.reserve(static_cast<std::size_t>(nv) * 3);
  for (long long i = 0; i < nv; ++i) {
    if (!next_content_line(lines, tok)) {
      throw ParseError(path, lines.line_number(),
                       "unexpected end of file: expected " + std::to_string(nv) +
                           " vertices, got " + std::to_string(i));
    }
    const long ln = lines.line_number();
    const std::string what = ordinal("vertex", i);
    if (tok.size() < 3) {
      throw ParseError(path, ln,
                       what + ": expected 3 coordinates, got " + std::to_string(tok.size()));
    }
    for (int k = 0; k < 3; ++k) xyz.push_back(parse_coordinate(tok[k], path, ln, what));
  }

  std::vector<int> tris;
  tris.reserve(static_cast<std::size_t>(nf) * 3);
  std::vector<int> polygon;
  for (long long f = 0; f < nf; ++f) {
    if (!next_content_line(lines, tok)) {
      throw ParseError(path, lines.line_number(),
                       "unexpected end of file: expected " + std::to_string(nf) + " faces, got " +
                           std::to_string(f));
    }
    const long ln = lines.line_number();
    const std::string what = ordinal("face", f);
    const long long n = parse_integer(tok[0], path, ln, what + " vertex count");
    if (n < 3) {
      throw ParseError(path, ln, what + ": expected at least 3 vertices, got " + std::to_string(n));
    }
    if (static_cast<long long>(tok.size()) - 1 < n) {
      throw ParseError(path, ln,
                       what + ": expected " + std::to_string(n) + " vertex indices, got " +
                           std::to_string(tok.size() - 1));
    }
    polygon.clear();
    for (long long k = 1; k <= n; ++k) {
      const long long index = parse_integer(tok[static_cast<std::size_t>(k)], path, ln, what);
      if (index < 0 || index >= nv) {
        throw ParseError(path, ln,
                         what + " references vertex " + std::to_string(index) + " but there are " +
                             std::to_string(nv) + " vertices");
      }
      polygon.push_back(static_cast<int>(index));
    }
    // Trailing values (face colours) are ignored.
    fan_triangulate(polygon, tris);
  }
  return make_tri_mesh(path, xyz, tris);
}

}  // namespace io

TriMesh read_triangle_mesh(const std::string& path) {
  const std::string ext = io::lower_extension(path);
  if (ext != ".obj" && ext != ".off" && ext != ".ply" && ext != ".stl") {
    throw ParseError(path, 0,
                     "unknown triangle mesh extension " + io::quote(ext) +
                         " (expected .obj, .off, .ply or .stl)");
  }
  return io::read_triangle_mesh(path, io::read_file(path));
}

TriMesh io::read_triangle_mesh(const std::string& path, std::string_view data) {
  const std::string ext = io::lower_extension(path);
  if (ext == ".obj") return io::read_obj(path, data);
  if (ext == ".off") return io::read_off(path, data);
  if (ext == ".ply") return io::read_ply(path, data);
  return io::read_stl(path, data);
}

void write_obj(const std::string& path, const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  if (V.cols() != 2 && V.cols() != 3) {
    throw InvalidInput("write_obj '" + path + "': V must have 2 or 3 columns, got " +
                       std::to_string(V.cols()));
  }
  if (F.size() > 0 && F.cols() < 3) {
    throw InvalidInput("write_obj '" + path + "': F must have at least 3 columns, got " +
                       std::to_string(F.cols()));
  }
  for (Eigen::Index i = 0; i < F.rows(); ++i) {
    for (Eigen::Index k = 0; k < F.cols(); ++k) {
      if (F(i, k) < 0 || F(i, k) >= V.rows()) {
        throw InvalidInput("write_obj '" + path + "': face " + std::to_string(i) +
                           " references vertex " + std::to_string(F(i, k)) + " but there are " +
                           std::to_string(V.rows()) + " vertices");
      }
    }
  }
  std::string out;
  out.reserve(static_cast<std::size_t>(V.rows() * 60 + F.rows() * 24));
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    out += "v";
    for (Eigen::Index k = 0; k < 3; ++k) {
      out += ' ';
      io::append_double(out, k < V.cols() ? V(i, k) : 0.0);
    }
    out += '\n';
  }
  for (Eigen::Index i = 0; i < F.rows(); ++i) {
    out += "f";
    for (Eigen::Index k = 0; k < F.cols(); ++k) {
      out += ' ';
      io::append_int(out, F(i, k) + 1LL);
    }
    out += '\n';
  }
  write_file_atomic(path, out);
}

}  // namespace bbw
