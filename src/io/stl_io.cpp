// STL triangle soups (ASCII and binary). STL stores every corner separately; corners at
// exactly the same position are merged so that the result is a connected mesh.
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <unordered_map>
#include <vector>

#include "bbw/error.hpp"
#include "io/io_util.hpp"
#include "io/mesh_readers.hpp"

namespace bbw::io {

namespace {

using Point = std::array<double, 3>;

struct PointHash {
  std::size_t operator()(const Point& p) const {
    std::size_t h = 1469598103934665603ull;
    for (double c : p) {
      std::uint64_t bits;
      std::memcpy(&bits, &c, sizeof bits);
      h ^= bits + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2);
    }
    return h;
  }
};

// Gives each distinct position one vertex index.
class VertexMerger {
 public:
  int add(Point p) {
    for (double& c : p) {
      if (c == 0.0) c = 0.0;  // -0 and +0 are the same position
    }
    auto [it, inserted] = index_.try_emplace(p, static_cast<int>(xyz_.size() / 3));
    if (inserted) xyz_.insert(xyz_.end(), p.begin(), p.end());
    return it->second;
  }
  const std::vector<double>& xyz() const { return xyz_; }

 private:
  std::unordered_map<Point, int, PointHash> index_;
  std::vector<double> xyz_;
};

bool starts_with_word(std::string_view text, std::string_view word) {
  text = trim(text);
  return text.substr(0, word.size()) == word &&
         (text.size() == word.size() || is_space(text[word.size()]));
}

// An ASCII STL's second line starts with "facet" or "endsolid"; a binary header that
// happens to start with "solid" does not.
bool looks_ascii(std::string_view data) {
  LineCursor lines(data);
  std::string_view line;
  if (!lines.next(line)) return false;
  while (lines.next(line)) {
    line = trim(line);
    if (line.empty()) continue;
    return starts_with_word(line, "facet") || starts_with_word(line, "endsolid");
  }
  return false;
}

TriMesh read_stl_ascii(const std::string& path, std::string_view text) {
  enum class State { outside, solid, facet, loop, loop_done };
  State state = State::outside;
  VertexMerger merger;
  std::vector<int> tris;
  std::vector<int> polygon;
  std::vector<std::string_view> tok;
  long long facets = 0;
  LineCursor lines(text);
  std::string_view line;
  auto fail = [&](const std::string& reason) -> void {
    throw ParseError(path, lines.line_number(), reason);
  };
  while (lines.next(line)) {
    split(line, tok);
    if (tok.empty()) continue;
    const std::string_view key = tok[0];
    if (key == "solid") {
      if (state != State::outside) fail("\"solid\" inside a solid");
      state = State::solid;
    } else if (key == "endsolid") {
      if (state == State::outside) fail("\"endsolid\" without \"solid\"");
      if (state != State::solid) fail("\"endsolid\" inside a facet");
      state = State::outside;
    } else if (key == "facet") {
      if (state != State::solid) fail("\"facet\" outside a solid or inside another facet");
      // The normal is recomputed from the corners downstream; its values are not needed.
      ++facets;
      state = State::facet;
    } else if (key == "outer") {
      if (state != State::facet || tok.size() < 2 || tok[1] != "loop") {
        fail("expected \"outer loop\" right after \"facet\"");
      }
      polygon.clear();
      state = State::loop;
    } else if (key == "vertex") {
      if (state != State::loop) fail("\"vertex\" outside an \"outer loop\"");
      const std::string what = "facet " + std::to_string(facets) + " vertex";
      if (tok.size() != 4) {
        fail(what + ": expected 3 coordinates, got " + std::to_string(tok.size() - 1));
      }
      Point p;
      for (int k = 0; k < 3; ++k) {
        p[static_cast<std::size_t>(k)] =
            parse_coordinate(tok[static_cast<std::size_t>(k) + 1], path, lines.line_number(), what);
      }
      polygon.push_back(merger.add(p));
    } else if (key == "endloop") {
      if (state != State::loop) fail("\"endloop\" without \"outer loop\"");
      if (polygon.size() < 3) {
        fail("facet " + std::to_string(facets) + ": expected 3 vertices, got " +
             std::to_string(polygon.size()));
      }
      for (std::size_t k = 1; k + 1 < polygon.size(); ++k) {
        tris.insert(tris.end(), {polygon[0], polygon[k], polygon[k + 1]});
      }
      state = State::loop_done;
    } else if (key == "endfacet") {
      if (state != State::loop_done) fail("\"endfacet\" without a complete \"outer loop\"");
      state = State::solid;
    } else {
      fail("unexpected " + quote(key));
    }
  }
  if (state != State::outside && state != State::solid) {
    throw ParseError(path, lines.line_number(), "unexpected end of file inside a facet");
  }
  return make_tri_mesh(path, merger.xyz(), tris);
}

TriMesh read_stl_binary(const std::string& path, std::string_view data) {
  if (data.size() < 84) {
    throw ParseError(path, 0,
                     "truncated binary STL: " + std::to_string(data.size()) +
                         " bytes, fewer than the 84-byte header");
  }
  const bool swap = !host_is_little_endian();
  auto u32 = [&](std::size_t at) {
    unsigned char b[4];
    std::memcpy(b, data.data() + at, 4);
    if (swap) reverse_bytes(b, 4);
    std::uint32_t v;
    std::memcpy(&v, b, 4);
    return v;
  };
  auto f32 = [&](std::size_t at) {
    unsigned char b[4];
    std::memcpy(b, data.data() + at, 4);
    if (swap) reverse_bytes(b, 4);
    float v;
    std::memcpy(&v, b, 4);
    return static_cast<double>(v);
  };
  const std::uint64_t n = u32(80);
  const std::uint64_t needed = 84 + 50 * n;
  if (data.size() < needed) {
    throw ParseError(path, 0,
                     "truncated binary STL: the header declares " + std::to_string(n) +
                         " triangles (" + std::to_string(needed) + " bytes) but the file has " +
                         std::to_string(data.size()) + " bytes");
  }
  VertexMerger merger;
  std::vector<int> tris;
  tris.reserve(static_cast<std::size_t>(n) * 3);
  for (std::uint64_t t = 0; t < n; ++t) {
    const std::size_t base = static_cast<std::size_t>(84 + 50 * t + 12);  // past the normal
    for (std::size_t c = 0; c < 3; ++c) {
      Point p;
      for (std::size_t k = 0; k < 3; ++k) {
        p[k] = f32(base + 12 * c + 4 * k);
        if (!std::isfinite(p[k])) {
          throw ParseError(
              path, 0, "triangle " + std::to_string(t) + " has a coordinate that is not finite");
        }
      }
      tris.push_back(merger.add(p));
    }
  }
  return make_tri_mesh(path, merger.xyz(), tris);
}

}  // namespace

TriMesh read_stl(const std::string& path, std::string_view data) {
  const bool solid = starts_with_word(data.substr(0, 256), "solid");
  if (solid) {
    // Binary files may also start with "solid"; an exact binary size plus a non-ASCII
    // layout decides.
    bool binary_size = false;
    if (data.size() >= 84) {
      std::uint32_t n;
      std::memcpy(&n, data.data() + 80, 4);
      if (!host_is_little_endian()) reverse_bytes(reinterpret_cast<unsigned char*>(&n), 4);
      binary_size = data.size() == 84 + 50 * static_cast<std::uint64_t>(n);
    }
    if (!binary_size || looks_ascii(data)) return read_stl_ascii(path, data);
  }
  return read_stl_binary(path, data);
}

}  // namespace bbw::io
