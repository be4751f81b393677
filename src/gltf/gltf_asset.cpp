// Loading a glTF asset for rigging: GLB container or JSON, buffers from the BIN chunk, data
// URIs or side files; accessors decoded (strides, normalised integers, sparse).
#include "gltf/gltf_asset.hpp"

#include <Eigen/Geometry>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "bbw/error.hpp"

namespace bbw::gltf_detail {

namespace {

using nlohmann::ordered_json;

std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ParseError(path, 0, "cannot open the file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::uint32_t u32(const std::string& s, size_t at) {
  std::uint32_t x;
  std::memcpy(&x, s.data() + at, 4);
  return x;
}

int b64_value(unsigned char c) {
  if (c >= 'A' && c <= 'Z') return c - 'A';
  if (c >= 'a' && c <= 'z') return c - 'a' + 26;
  if (c >= '0' && c <= '9') return c - '0' + 52;
  if (c == '+' || c == '-') return 62;
  if (c == '/' || c == '_') return 63;
  return -1;
}

std::vector<unsigned char> base64_decode(const std::string& path, const std::string& s,
                                         const std::string& what) {
  std::vector<unsigned char> out;
  out.reserve(s.size() / 4 * 3);
  unsigned acc = 0;
  int bits = 0;
  for (unsigned char c : s) {
    if (c == '=') break;
    if (c == '\n' || c == '\r' || c == ' ') continue;
    const int v = b64_value(c);
    if (v < 0) throw ParseError(path, 0, what + ": invalid base64 in its data URI");
    acc = (acc << 6) | unsigned(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<unsigned char>((acc >> bits) & 0xff));
    }
  }
  return out;
}

std::string percent_decode(const std::string& s) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size() && std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
        std::isxdigit(static_cast<unsigned char>(s[i + 2]))) {
      out += static_cast<char>(std::stoi(s.substr(i + 1, 2), nullptr, 16));
      i += 2;
    } else {
      out += s[i];
    }
  }
  return out;
}

int component_bytes(int ct) {
  switch (ct) {
    case 5120:
    case 5121:
      return 1;
    case 5122:
    case 5123:
      return 2;
    case 5125:
    case 5126:
      return 4;
    default:
      return 0;
  }
}

int type_components(const std::string& t) {
  if (t == "SCALAR") return 1;
  if (t == "VEC2") return 2;
  if (t == "VEC3") return 3;
  if (t == "VEC4") return 4;
  if (t == "MAT2") return 4;
  if (t == "MAT3") return 9;
  if (t == "MAT4") return 16;
  return 0;
}

double decode(const unsigned char* p, int ct, bool normalized) {
  switch (ct) {
    case 5120: {
      const double v = *reinterpret_cast<const signed char*>(p);
      return normalized ? std::max(v / 127.0, -1.0) : v;
    }
    case 5121:
      return normalized ? *p / 255.0 : *p;
    case 5122: {
      std::int16_t x;
      std::memcpy(&x, p, 2);
      return normalized ? std::max(x / 32767.0, -1.0) : x;
    }
    case 5123: {
      std::uint16_t x;
      std::memcpy(&x, p, 2);
      return normalized ? x / 65535.0 : x;
    }
    case 5125: {
      std::uint32_t x;
      std::memcpy(&x, p, 4);
      return x;
    }
    default: {
      float x;
      std::memcpy(&x, p, 4);
      return x;
    }
  }
}

// Reads `count` elements of `ncomp` components of type ct from a buffer view.
void read_view(const std::string& path, const GltfAsset& a, const std::string& what, int view,
               size_t offset, int count, int ncomp, int ct, bool normalized, double* out) {
  const auto& views = a.json.value("bufferViews", ordered_json::array());
  if (view < 0 || view >= static_cast<int>(views.size()))
    throw ParseError(path, 0, what + ": buffer view " + std::to_string(view) + " does not exist");
  const ordered_json& bv = views[view];
  const int buffer = bv.value("buffer", -1);
  if (buffer < 0 || buffer >= static_cast<int>(a.buffers.size()))
    throw ParseError(
        path, 0, "buffer view " + std::to_string(view) + ": no buffer " + std::to_string(buffer));
  const std::vector<unsigned char>& data = a.buffers[buffer];
  const size_t cb = component_bytes(ct), elem = cb * ncomp;
  const size_t stride =
      bv.value("byteStride", size_t(0)) ? bv.value("byteStride", size_t(0)) : elem;
  const size_t vo = bv.value("byteOffset", size_t(0)), vl = bv.value("byteLength", size_t(0));
  if (vo + vl > data.size())
    throw ParseError(
        path, 0,
        "buffer view " + std::to_string(view) + " runs past buffer " + std::to_string(buffer));
  if (count > 0 && offset + stride * (count - 1) + elem > vl)
    throw ParseError(path, 0, what + " runs past buffer view " + std::to_string(view));
  for (int i = 0; i < count; ++i)
    for (int c = 0; c < ncomp; ++c)
      out[size_t(i) * ncomp + c] =
          decode(data.data() + vo + offset + stride * i + cb * c, ct, normalized);
}

}  // namespace

GltfAsset load_asset(const std::string& path) {
  namespace fs = std::filesystem;
  GltfAsset a;
  std::string ext = fs::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext != ".glb" && ext != ".gltf")
    throw ParseError(path, 0, "unknown glTF extension '" + ext + "' (use .glb or .gltf)");
  a.glb = ext == ".glb";
  a.dir = fs::path(path).parent_path().string();
  const std::string bytes = read_all(path);
  std::string js;
  std::vector<unsigned char> bin;
  bool have_bin = false;
  if (a.glb) {
    if (bytes.size() < 20 || u32(bytes, 0) != 0x46546C67u)
      throw ParseError(path, 0, "not a GLB file (no 'glTF' magic)");
    if (u32(bytes, 4) != 2)
      throw ParseError(path, 0, "GLB version " + std::to_string(u32(bytes, 4)) + ", not 2");
    const size_t total = std::min<size_t>(u32(bytes, 8), bytes.size());
    size_t at = 12;
    int chunk = 0;
    while (at + 8 <= total) {
      const size_t len = u32(bytes, at), type = u32(bytes, at + 4);
      if (at + 8 + len > total)
        throw ParseError(path, 0, "GLB chunk " + std::to_string(chunk) + " runs past the file");
      if (chunk == 0 && type != 0x4E4F534Au)
        throw ParseError(path, 0, "GLB: the first chunk is not JSON");
      if (chunk == 0) js = bytes.substr(at + 8, len);
      if (chunk == 1 && type == 0x004E4942u) {
        bin.assign(bytes.begin() + at + 8, bytes.begin() + at + 8 + len);
        have_bin = true;
      }
      at += 8 + len;
      ++chunk;
    }
    if (chunk == 0) throw ParseError(path, 0, "GLB without a JSON chunk");
  } else {
    js = bytes;
  }
  try {
    a.json = ordered_json::parse(js);
  } catch (const nlohmann::json::parse_error& e) {
    throw ParseError(path, 0, std::string("JSON: ") + e.what());
  }
  if (!a.json.is_object()) throw ParseError(path, 0, "the glTF JSON is not an object");
  const auto& buffers = a.json.value("buffers", ordered_json::array());
  for (size_t i = 0; i < buffers.size(); ++i) {
    const std::string what = "buffer " + std::to_string(i);
    const ordered_json& b = buffers[i];
    const size_t len = b.value("byteLength", size_t(0));
    std::vector<unsigned char> data;
    if (!b.contains("uri")) {
      if (!(a.glb && i == 0 && have_bin))
        throw ParseError(path, 0, what + " has no URI and is not the GLB's BIN chunk");
      data = bin;
    } else {
      const std::string uri = b["uri"].get<std::string>();
      if (uri.rfind("data:", 0) == 0) {
        const size_t comma = uri.find(',');
        if (comma == std::string::npos || uri.substr(0, comma).find(";base64") == std::string::npos)
          throw ParseError(path, 0, what + ": only base64 data URIs are supported");
        data = base64_decode(path, uri.substr(comma + 1), what);
      } else {
        const fs::path file = fs::path(a.dir) / percent_decode(uri);
        const std::string s = read_all(file.string());
        data.assign(s.begin(), s.end());
      }
    }
    if (data.size() < len)
      throw ParseError(path, 0,
                       what + " holds " + std::to_string(data.size()) + " bytes, byteLength says " +
                           std::to_string(len));
    a.buffers.push_back(std::move(data));
  }
  return a;
}

Eigen::MatrixXd read_accessor(const std::string& path, const GltfAsset& a, int index) {
  const std::string what = "accessor " + std::to_string(index);
  const auto& accs = a.json.value("accessors", ordered_json::array());
  if (index < 0 || index >= static_cast<int>(accs.size()))
    throw ParseError(path, 0, what + " does not exist");
  const ordered_json& acc = accs[index];
  const int count = acc.value("count", 0), ct = acc.value("componentType", 0);
  const int ncomp = type_components(acc.value("type", std::string()));
  const bool normalized = acc.value("normalized", false);
  if (count < 0 || !ncomp || !component_bytes(ct))
    throw ParseError(path, 0, what + ": unsupported type or component type");
  // Row-major scratch, one element per row.
  std::vector<double> v(size_t(count) * ncomp, 0.0);
  if (acc.contains("bufferView"))
    read_view(path, a, what, acc["bufferView"].get<int>(), acc.value("byteOffset", size_t(0)),
              count, ncomp, ct, normalized, v.data());
  if (acc.contains("sparse")) {
    const ordered_json& sp = acc["sparse"];
    const int n = sp.value("count", 0);
    const ordered_json& si = sp["indices"];
    const ordered_json& sv = sp["values"];
    std::vector<double> idx(n), val(size_t(n) * ncomp);
    read_view(path, a, what + " (sparse indices)", si.value("bufferView", -1),
              si.value("byteOffset", size_t(0)), n, 1, si.value("componentType", 0), false,
              idx.data());
    read_view(path, a, what + " (sparse values)", sv.value("bufferView", -1),
              sv.value("byteOffset", size_t(0)), n, ncomp, ct, normalized, val.data());
    for (int i = 0; i < n; ++i) {
      const long r = static_cast<long>(idx[i]);
      if (r < 0 || r >= count)
        throw ParseError(path, 0, what + ": sparse index " + std::to_string(r) + " out of range");
      for (int c = 0; c < ncomp; ++c) v[size_t(r) * ncomp + c] = val[size_t(i) * ncomp + c];
    }
  }
  Eigen::MatrixXd M(count, ncomp);
  for (int i = 0; i < count; ++i)
    for (int c = 0; c < ncomp; ++c) M(i, c) = v[size_t(i) * ncomp + c];
  return M;
}

Eigen::Matrix4d node_local(const ordered_json& n) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  if (n.contains("matrix") && n["matrix"].size() == 16) {
    for (int i = 0; i < 16; ++i) M(i % 4, i / 4) = n["matrix"][i].get<double>();
    return M;
  }
  Eigen::Affine3d A = Eigen::Affine3d::Identity();
  if (n.contains("translation") && n["translation"].size() == 3)
    A.translate(Eigen::Vector3d(n["translation"][0].get<double>(),
                                n["translation"][1].get<double>(),
                                n["translation"][2].get<double>()));
  if (n.contains("rotation") && n["rotation"].size() == 4)
    A.rotate(Eigen::Quaterniond(n["rotation"][3].get<double>(), n["rotation"][0].get<double>(),
                                n["rotation"][1].get<double>(), n["rotation"][2].get<double>())
                 .normalized());
  if (n.contains("scale") && n["scale"].size() == 3)
    A.scale(Eigen::Vector3d(n["scale"][0].get<double>(), n["scale"][1].get<double>(),
                            n["scale"][2].get<double>()));
  return A.matrix();
}

}  // namespace bbw::gltf_detail
