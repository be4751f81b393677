// PLY triangle meshes: ASCII, binary little and big endian. Only vertex x y z and the
// face index list are kept; every other element and property is skipped by its declared
// type, so unknown data never desynchronises the reader.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "bbw/error.hpp"
#include "io/io_util.hpp"
#include "io/mesh_readers.hpp"

namespace bbw::io {

namespace {

enum class PlyType { i8, u8, i16, u16, i32, u32, f32, f64 };

std::optional<PlyType> parse_type(std::string_view name) {
  if (name == "char" || name == "int8") return PlyType::i8;
  if (name == "uchar" || name == "uint8") return PlyType::u8;
  if (name == "short" || name == "int16") return PlyType::i16;
  if (name == "ushort" || name == "uint16") return PlyType::u16;
  if (name == "int" || name == "int32") return PlyType::i32;
  if (name == "uint" || name == "uint32") return PlyType::u32;
  if (name == "float" || name == "float32") return PlyType::f32;
  if (name == "double" || name == "float64") return PlyType::f64;
  return std::nullopt;
}

std::size_t size_of(PlyType t) {
  switch (t) {
    case PlyType::i8:
    case PlyType::u8:
      return 1;
    case PlyType::i16:
    case PlyType::u16:
      return 2;
    case PlyType::i32:
    case PlyType::u32:
    case PlyType::f32:
      return 4;
    case PlyType::f64:
      return 8;
  }
  return 8;
}

bool is_integer(PlyType t) {
  return t != PlyType::f32 && t != PlyType::f64;
}

struct PlyProperty {
  std::string name;
  bool is_list = false;
  PlyType count_type = PlyType::u8;  // lists only
  PlyType type = PlyType::f32;       // the scalar's, or the list items'
};

struct PlyElement {
  std::string name;
  long long count = 0;
  long line = 0;
  std::vector<PlyProperty> props;
  // Roles of the properties we keep (-1: absent).
  int x = -1, y = -1, z = -1, indices = -1;
};

enum class PlyFormat { ascii, binary_le, binary_be };

// Sequential reads of binary PLY values with bounds checks.
class BinaryReader {
 public:
  BinaryReader(std::string_view data, bool swap) : data_(data), swap_(swap) {}
  std::size_t remaining() const { return data_.size() - pos_; }
  bool can_read(std::size_t n) const { return n <= remaining(); }
  void skip(std::size_t n) { pos_ += n; }

  // Callers check can_read(size_of(t)) first.
  double read_double(PlyType t) { return read<double>(t); }
  // Integer types only (the header check guarantees it).
  long long read_int(PlyType t) { return read<long long>(t); }

 private:
  template <class T>
  static T load(const unsigned char* b) {
    T v;
    std::memcpy(&v, b, sizeof v);
    return v;
  }
  // The next value of type t, converted to T.
  template <class T>
  T read(PlyType t) {
    unsigned char b[8];
    const std::size_t n = size_of(t);
    std::memcpy(b, data_.data() + pos_, n);
    pos_ += n;
    if (swap_) reverse_bytes(b, n);
    if constexpr (std::is_integral_v<T>)
      if (!is_integer(t)) return 0;  // not reached: counts and indices are integer types
    switch (t) {
      case PlyType::i8:
        return static_cast<T>(static_cast<std::int8_t>(b[0]));
      case PlyType::u8:
        return static_cast<T>(b[0]);
      case PlyType::i16:
        return static_cast<T>(load<std::int16_t>(b));
      case PlyType::u16:
        return static_cast<T>(load<std::uint16_t>(b));
      case PlyType::i32:
        return static_cast<T>(load<std::int32_t>(b));
      case PlyType::u32:
        return static_cast<T>(load<std::uint32_t>(b));
      case PlyType::f32:
        return static_cast<T>(load<float>(b));
      case PlyType::f64:
        return static_cast<T>(load<double>(b));
    }
    return 0;
  }

  std::string_view data_;
  bool swap_;
  std::size_t pos_ = 0;
};

struct PlyHeader {
  PlyFormat format = PlyFormat::ascii;
  std::vector<PlyElement> elements;
  int vertex = -1;  // index of the "vertex" element
  int face = -1;    // index of the "face" element
};

PlyHeader parse_header(const std::string& path, LineCursor& lines) {
  std::string_view line;
  if (!lines.next(line) || trim(line) != "ply") {
    throw ParseError(path, 1, "not a PLY file (the first line must be \"ply\")");
  }
  PlyHeader h;
  bool have_format = false;
  std::vector<std::string_view> tok;
  while (true) {
    if (!lines.next(line)) throw ParseError(path, lines.line_number(), "missing \"end_header\"");
    const long ln = lines.line_number();
    split(line, tok);
    if (tok.empty()) continue;
    const std::string_view key = tok[0];
    if (key == "end_header") break;
    if (key == "comment" || key == "obj_info") continue;
    if (key == "format") {
      if (tok.size() < 2) throw ParseError(path, ln, "format: missing the format name");
      if (tok[1] == "ascii") {
        h.format = PlyFormat::ascii;
      } else if (tok[1] == "binary_little_endian") {
        h.format = PlyFormat::binary_le;
      } else if (tok[1] == "binary_big_endian") {
        h.format = PlyFormat::binary_be;
      } else {
        throw ParseError(path, ln, "unknown PLY format " + quote(tok[1]));
      }
      have_format = true;
    } else if (key == "element") {
      if (tok.size() != 3) throw ParseError(path, ln, "element: expected a name and a count");
      PlyElement e;
      e.name = std::string(tok[1]);
      e.count = parse_integer(tok[2], path, ln, "element " + quote(tok[1]) + " count");
      e.line = ln;
      if (e.count < 0) throw ParseError(path, ln, "element " + quote(tok[1]) + ": negative count");
      h.elements.push_back(std::move(e));
    } else if (key == "property") {
      if (h.elements.empty()) throw ParseError(path, ln, "property before any element");
      PlyProperty p;
      if (tok.size() >= 2 && tok[1] == "list") {
        if (tok.size() != 5) {
          throw ParseError(path, ln, "property list: expected a count type, an item type, a name");
        }
        const auto count_type = parse_type(tok[2]);
        const auto item_type = parse_type(tok[3]);
        if (!count_type || !item_type) {
          throw ParseError(path, ln,
                           "unknown property type " + quote(count_type ? tok[3] : tok[2]));
        }
        if (!is_integer(*count_type)) {
          throw ParseError(path, ln, "list count type " + quote(tok[2]) + " is not an integer");
        }
        p.is_list = true;
        p.count_type = *count_type;
        p.type = *item_type;
        p.name = std::string(tok[4]);
      } else {
        if (tok.size() != 3) throw ParseError(path, ln, "property: expected a type and a name");
        const auto type = parse_type(tok[1]);
        if (!type) throw ParseError(path, ln, "unknown property type " + quote(tok[1]));
        p.type = *type;
        p.name = std::string(tok[2]);
      }
      PlyElement& e = h.elements.back();
      const int index = static_cast<int>(e.props.size());
      if (e.name == "vertex" && !p.is_list) {
        if (p.name == "x") e.x = index;
        if (p.name == "y") e.y = index;
        if (p.name == "z") e.z = index;
      }
      if (e.name == "face" && p.is_list &&
          (p.name == "vertex_indices" || p.name == "vertex_index")) {
        if (!is_integer(p.type)) {
          throw ParseError(path, ln, "face indices of type " + quote(tok[3]) + " are not integers");
        }
        e.indices = index;
      }
      e.props.push_back(std::move(p));
    } else {
      throw ParseError(path, ln, "unknown header keyword " + quote(key));
    }
  }
  if (!have_format) throw ParseError(path, lines.line_number(), "missing \"format\" line");
  for (std::size_t i = 0; i < h.elements.size(); ++i) {
    const PlyElement& e = h.elements[i];
    if (e.count > 0 && e.props.empty()) {
      throw ParseError(path, e.line, "element " + quote(e.name) + " has no properties");
    }
    if (e.name == "vertex" && h.vertex < 0) h.vertex = static_cast<int>(i);
    if (e.name == "face" && h.face < 0) h.face = static_cast<int>(i);
  }
  if (h.vertex < 0) throw ParseError(path, 0, "no \"vertex\" element");
  const PlyElement& v = h.elements[static_cast<std::size_t>(h.vertex)];
  if (v.x < 0 || v.y < 0 || v.z < 0) {
    throw ParseError(path, v.line, "the vertex element lacks scalar x, y and z properties");
  }
  if (v.count > max_count) throw ParseError(path, v.line, "too many vertices");
  if (h.face < 0) throw ParseError(path, 0, "no \"face\" element");
  const PlyElement& f = h.elements[static_cast<std::size_t>(h.face)];
  if (f.indices < 0) {
    throw ParseError(path, f.line, "the face element lacks a \"vertex_indices\" list");
  }
  if (f.count > max_count) throw ParseError(path, f.line, "too many faces");
  return h;
}

// Collects one face's polygon and fan-triangulates it; `nv` is the declared vertex count.
struct FaceSink {
  const std::string& path;
  long long nv;
  std::vector<int>& tris;
  std::vector<int> polygon;

  void check_count(long long n, long line, long long face) const {
    if (n < 3) {
      throw ParseError(path, line,
                       "face " + std::to_string(face) + ": expected at least 3 vertices, got " +
                           std::to_string(n));
    }
  }
  void add(long long index, long line, long long face) {
    if (index < 0 || index >= nv) {
      throw ParseError(path, line,
                       "face " + std::to_string(face) + " references vertex " +
                           std::to_string(index) + " but there are " + std::to_string(nv) +
                           " vertices");
    }
    polygon.push_back(static_cast<int>(index));
  }
  void finish() {
    for (std::size_t k = 1; k + 1 < polygon.size(); ++k) {
      tris.push_back(polygon[0]);
      tris.push_back(polygon[k]);
      tris.push_back(polygon[k + 1]);
    }
    polygon.clear();
  }
};

void read_ascii(const std::string& path, const PlyHeader& h, LineCursor& lines,
                std::vector<double>& xyz, std::vector<int>& tris) {
  const long long nv = h.elements[static_cast<std::size_t>(h.vertex)].count;
  FaceSink faces{path, nv, tris, {}};
  std::vector<std::string_view> tok;
  std::string_view line;
  for (std::size_t ei = 0; ei < h.elements.size(); ++ei) {
    const PlyElement& e = h.elements[ei];
    const bool is_vertex = static_cast<int>(ei) == h.vertex;
    const bool is_face = static_cast<int>(ei) == h.face;
    // Every row is a line of at least two bytes.
    if (!fits(e.count, 2, lines.remaining_bytes() + 1)) {
      throw ParseError(path, e.line,
                       "element " + quote(e.name) + " declares " + std::to_string(e.count) +
                           " rows but the file is too short for them");
    }
    if (is_vertex) xyz.reserve(static_cast<std::size_t>(e.count) * 3);
    if (is_face) tris.reserve(static_cast<std::size_t>(e.count) * 3);
    for (long long row = 0; row < e.count; ++row) {
      do {
        if (!lines.next(line)) {
          throw ParseError(path, lines.line_number(),
                           "unexpected end of file in element " + quote(e.name) + ": got " +
                               std::to_string(row) + " of " + std::to_string(e.count) + " rows");
        }
        split(line, tok);
      } while (tok.empty());
      const long ln = lines.line_number();
      const std::string what = e.name + " " + std::to_string(row);
      std::size_t t = 0;
      auto take = [&]() -> std::string_view {
        if (t >= tok.size()) {
          throw ParseError(path, ln, what + ": expected more values (the header declares more)");
        }
        return tok[t++];
      };
      double coords[3] = {0, 0, 0};
      for (std::size_t pi = 0; pi < e.props.size(); ++pi) {
        const PlyProperty& p = e.props[pi];
        const int role = static_cast<int>(pi);
        if (!p.is_list) {
          const std::string_view value = take();
          if (is_vertex && (role == e.x || role == e.y || role == e.z)) {
            coords[role == e.x ? 0 : role == e.y ? 1 : 2] = parse_coordinate(value, path, ln, what);
          }
          continue;
        }
        const long long n = parse_integer(take(), path, ln, what + " list count");
        if (n < 0 || n > static_cast<long long>(tok.size() - t)) {
          throw ParseError(path, ln,
                           what + ": list " + quote(p.name) + " declares " + std::to_string(n) +
                               " values but the line has " + std::to_string(tok.size() - t));
        }
        const bool keep = is_face && role == e.indices;
        if (keep) faces.check_count(n, ln, row);
        for (long long k = 0; k < n; ++k) {
          const std::string_view value = take();
          if (keep) faces.add(parse_integer(value, path, ln, what), ln, row);
        }
        if (keep) faces.finish();
      }
      if (t != tok.size()) {
        throw ParseError(path, ln,
                         what + ": expected " + std::to_string(t) + " values, got " +
                             std::to_string(tok.size()));
      }
      if (is_vertex) xyz.insert(xyz.end(), coords, coords + 3);
    }
  }
}

void read_binary(const std::string& path, const PlyHeader& h, std::string_view data,
                 std::vector<double>& xyz, std::vector<int>& tris) {
  const bool file_little = h.format == PlyFormat::binary_le;
  BinaryReader in(data, file_little != host_is_little_endian());
  const long long nv = h.elements[static_cast<std::size_t>(h.vertex)].count;
  FaceSink faces{path, nv, tris, {}};
  for (std::size_t ei = 0; ei < h.elements.size(); ++ei) {
    const PlyElement& e = h.elements[ei];
    const bool is_vertex = static_cast<int>(ei) == h.vertex;
    const bool is_face = static_cast<int>(ei) == h.face;
    long long min_row = 0;
    for (const PlyProperty& p : e.props) {
      min_row += static_cast<long long>(size_of(p.is_list ? p.count_type : p.type));
    }
    if (!fits(e.count, min_row, in.remaining())) {
      throw ParseError(path, 0,
                       "truncated binary data: element " + quote(e.name) + " declares " +
                           std::to_string(e.count) + " rows of at least " +
                           std::to_string(min_row) + " bytes but " +
                           std::to_string(in.remaining()) + " bytes remain");
    }
    if (is_vertex) xyz.reserve(static_cast<std::size_t>(e.count) * 3);
    if (is_face) tris.reserve(static_cast<std::size_t>(e.count) * 3);
    for (long long row = 0; row < e.count; ++row) {
      const std::string what = e.name + " " + std::to_string(row);
      auto need = [&](std::size_t n) {
        if (!in.can_read(n)) {
          throw ParseError(path, 0,
                           "truncated binary data in " + what + " (of " + std::to_string(e.count) +
                               " " + e.name + " rows)");
        }
      };
      double coords[3] = {0, 0, 0};
      for (std::size_t pi = 0; pi < e.props.size(); ++pi) {
        const PlyProperty& p = e.props[pi];
        const int role = static_cast<int>(pi);
        if (!p.is_list) {
          need(size_of(p.type));
          if (is_vertex && (role == e.x || role == e.y || role == e.z)) {
            const double v = in.read_double(p.type);
            if (!std::isfinite(v)) {
              throw ParseError(path, 0, what + ": coordinate " + p.name + " is not finite");
            }
            coords[role == e.x ? 0 : role == e.y ? 1 : 2] = v;
          } else {
            in.skip(size_of(p.type));
          }
          continue;
        }
        need(size_of(p.count_type));
        const long long n = in.read_int(p.count_type);
        const std::size_t item = size_of(p.type);
        if (n < 0) throw ParseError(path, 0, what + ": negative list count " + std::to_string(n));
        need(static_cast<std::size_t>(n) * item);
        if (is_face && role == e.indices) {
          faces.check_count(n, 0, row);
          for (long long k = 0; k < n; ++k) faces.add(in.read_int(p.type), 0, row);
          faces.finish();
        } else {
          in.skip(static_cast<std::size_t>(n) * item);
        }
      }
      if (is_vertex) xyz.insert(xyz.end(), coords, coords + 3);
    }
  }
}

}  // namespace

TriMesh read_ply(const std::string& path, std::string_view data) {
  LineCursor lines(data);
  const PlyHeader h = parse_header(path, lines);
  std::vector<double> xyz;
  std::vector<int> tris;
  if (h.format == PlyFormat::ascii) {
    read_ascii(path, h, lines, xyz, tris);
  } else {
    read_binary(path, h, data.substr(lines.position()), xyz, tris);
  }
  return make_tri_mesh(path, xyz, tris);
}

}  // namespace bbw::io
