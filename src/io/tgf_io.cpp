// libigl's TGF handles, and read_handles' dispatch by extension.
#include <string>
#include <vector>

#include "bbw/error.hpp"
#include "bbw/io.hpp"
#include "io/io_util.hpp"
#include "io/readers_text.hpp"

namespace bbw {

namespace {

Eigen::MatrixXi edges_to_matrix(const std::vector<int>& e) {
  Eigen::MatrixXi M(static_cast<Eigen::Index>(e.size() / 2), 2);
  for (Eigen::Index i = 0; i < M.rows(); ++i) {
    M(i, 0) = e[static_cast<std::size_t>(2 * i)];
    M(i, 1) = e[static_cast<std::size_t>(2 * i + 1)];
  }
  return M;
}

bool is_separator(std::string_view line) {
  line = io::trim(line);
  return !line.empty() && line.front() == '#';
}

}  // namespace

Handles read_tgf(const std::string& path) {
  return io::read_tgf(path, io::read_file(path));
}

Handles io::read_tgf(const std::string& path, std::string_view text) {
  io::LineCursor lines(text);
  std::string_view line;
  std::vector<std::string_view> tok;
  std::vector<double> xyz;
  std::vector<int> bones, pseudo, cage;

  // Vertices up to the first "#". Only the first three numbers after the index count:
  // legacy files carry extra columns, some of them garbage.
  bool have_separator = false;
  while (lines.next(line)) {
    if (is_separator(line)) {
      have_separator = true;
      break;
    }
    io::split(line, tok);
    if (tok.empty()) continue;
    const long ln = lines.line_number();
    const long long joint = static_cast<long long>(xyz.size() / 3) + 1;
    const std::string what = "joint " + std::to_string(joint);
    if (tok.size() < 4) {
      throw ParseError(
          path, ln,
          what + ": expected \"index x y z\", got " + std::to_string(tok.size()) + " values");
    }
    const long long index = io::parse_integer(tok[0], path, ln, what + " index");
    if (index != joint) {
      throw ParseError(path, ln,
                       what + ": expected index " + std::to_string(joint) + ", got " +
                           std::to_string(index) + " (joints are numbered 1, 2, ... in order)");
    }
    if (joint > io::max_count) throw ParseError(path, ln, "too many joints");
    for (std::size_t k = 1; k <= 3; ++k) {
      xyz.push_back(io::parse_coordinate(tok[k], path, ln, what));
    }
  }
  const long long n = static_cast<long long>(xyz.size() / 3);
  if (n == 0) throw ParseError(path, lines.line_number(), "no joints");

  // Edges "a b [bone pseudo cage ...]" up to an optional second "#".
  long long edges = 0;
  while (have_separator && lines.next(line)) {
    if (is_separator(line)) break;
    io::split(line, tok);
    if (tok.empty()) continue;
    const long ln = lines.line_number();
    ++edges;
    const std::string what = "edge " + std::to_string(edges);
    if (tok.size() < 2) throw ParseError(path, ln, what + ": expected two joint indices");
    int ends[2];
    for (int k = 0; k < 2; ++k) {
      const long long j = io::parse_integer(tok[static_cast<std::size_t>(k)], path, ln, what);
      if (j < 1 || j > n) {
        throw ParseError(path, ln,
                         what + " references joint " + std::to_string(j) + " but there are " +
                             std::to_string(n) + " joints (indices start at 1)");
      }
      ends[k] = static_cast<int>(j - 1);
    }
    if (ends[0] == ends[1]) {
      throw ParseError(path, ln,
                       what + " joins joint " + std::to_string(ends[0] + 1) + " to itself");
    }
    // Flag columns: bone, pseudo-edge, cage edge; none means a bone. Further columns are
    // ignored.
    bool flags[3] = {true, false, false};
    if (tok.size() > 2) {
      for (std::size_t k = 0; k < 3; ++k) {
        if (k + 2 >= tok.size()) {
          flags[k] = false;
          continue;
        }
        const long long f = io::parse_integer(tok[k + 2], path, ln, what + " flag");
        if (f != 0 && f != 1) {
          throw ParseError(path, ln, what + ": flags must be 0 or 1, got " + std::to_string(f));
        }
        flags[k] = f == 1;
      }
    }
    if (flags[0]) bones.insert(bones.end(), ends, ends + 2);
    if (flags[1]) pseudo.insert(pseudo.end(), ends, ends + 2);
    if (flags[2]) cage.insert(cage.end(), ends, ends + 2);
  }

  Handles H;
  H.C = Eigen::MatrixXd(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index k = 0; k < 3; ++k) H.C(i, k) = xyz[static_cast<std::size_t>(3 * i + k)];
  }
  std::vector<char> on_bone(static_cast<std::size_t>(n), 0);
  for (int j : bones) on_bone[static_cast<std::size_t>(j)] = 1;
  std::vector<int> points;
  for (int i = 0; i < n; ++i) {
    if (!on_bone[static_cast<std::size_t>(i)]) points.push_back(i);
  }
  H.P = Eigen::Map<const Eigen::VectorXi>(points.data(), static_cast<Eigen::Index>(points.size()));
  H.BE = edges_to_matrix(bones);
  H.CE = edges_to_matrix(cage);
  H.PE = edges_to_matrix(pseudo);
  H.CF = Eigen::MatrixXi(0, 3);
  validate_handles(H, path);
  return H;
}

void write_handles_tgf(const std::string& path, const Handles& H, double plane_z) {
  validate_handles(H, path);
  if (H.CF.rows() > 0)
    throw InvalidInput(path + ": TGF cannot hold cage faces (" + std::to_string(H.CF.rows()) +
                       " given); write the handles as JSON");
  const Eigen::Index n = H.C.rows();
  std::vector<int> order;  // file position -> index into C
  std::vector<int> position(static_cast<std::size_t>(n), -1);
  for (Eigen::Index j = 0; j < H.P.size(); ++j) {
    position[static_cast<std::size_t>(H.P(j))] = static_cast<int>(order.size());
    order.push_back(H.P(j));
  }
  for (Eigen::Index i = 0; i < H.BE.rows(); ++i)
    for (int k = 0; k < 2; ++k)
      if (position[static_cast<std::size_t>(H.BE(i, k))] >= 0 &&
          position[static_cast<std::size_t>(H.BE(i, k))] < H.P.size())
        throw InvalidInput(path + ": joint " + std::to_string(H.BE(i, k)) + " of bone " +
                           std::to_string(i) +
                           " is also a point handle, which TGF cannot say; write JSON");
  std::vector<char> on_bone(static_cast<std::size_t>(n), 0);
  for (Eigen::Index i = 0; i < H.BE.rows(); ++i)
    on_bone[static_cast<std::size_t>(H.BE(i, 0))] = on_bone[static_cast<std::size_t>(H.BE(i, 1))] =
        1;
  for (Eigen::Index c = 0; c < n; ++c)
    if (position[static_cast<std::size_t>(c)] < 0) {
      if (!on_bone[static_cast<std::size_t>(c)])
        throw InvalidInput(path + ": vertex " + std::to_string(c) +
                           " of C is neither a point handle nor a bone joint; TGF would read "
                           "it as a point handle");
      position[static_cast<std::size_t>(c)] = static_cast<int>(order.size());
      order.push_back(static_cast<int>(c));
    }
  std::string out;
  for (std::size_t f = 0; f < order.size(); ++f) {
    io::append_int(out, static_cast<long long>(f + 1));
    for (Eigen::Index k = 0; k < 3; ++k) {
      out += ' ';
      io::append_double(out, k < H.C.cols() ? H.C(order[f], k) : plane_z);
    }
    out += '\n';
  }
  out += "#\n";
  auto edges = [&](const Eigen::MatrixXi& E, const char* flags) {
    for (Eigen::Index i = 0; i < E.rows(); ++i) {
      io::append_int(out, position[static_cast<std::size_t>(E(i, 0))] + 1);
      out += ' ';
      io::append_int(out, position[static_cast<std::size_t>(E(i, 1))] + 1);
      out += flags;
    }
  };
  edges(H.BE, " 1 0 0\n");
  edges(H.PE, " 0 1 0\n");
  edges(H.CE, " 0 0 1\n");
  out += "#\n";
  write_file_atomic(path, out);
}

Handles read_handles(const std::string& path) {
  const std::string ext = io::lower_extension(path);
  if (ext == ".tgf") return read_tgf(path);
  if (ext == ".json") return read_handles_json(path);
  throw ParseError(path, 0,
                   "unknown handle file extension " + io::quote(ext) + " (expected .tgf or .json)");
}

}  // namespace bbw
