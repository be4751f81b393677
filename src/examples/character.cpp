// The procedural, deliberately messy test character (include/bbw/examples.hpp) and its
// glTF writer: a surface-nets body around a capsule skeleton plus the assembled parts
// artists ship (eyes, teeth, a floating hat, hair cards, a flipped belt).
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <numbers>
#include <unordered_map>

#include "bbw/error.hpp"
#include "bbw/examples.hpp"
#include "bbw/io.hpp"
#include "gltf/gltf_detail.hpp"

namespace bbw {

namespace {

constexpr double kPi = std::numbers::pi;

struct Capsule {
  Eigen::Vector3d a, b;
  double ra, rb;
};

double capsule_sdf(const Capsule& c, const Eigen::Vector3d& p) {
  const Eigen::Vector3d d = c.b - c.a;
  const double l2 = d.squaredNorm();
  const double t = l2 > 0 ? std::clamp((p - c.a).dot(d) / l2, 0.0, 1.0) : 0.0;
  return (c.a + t * d - p).norm() - (c.ra + t * (c.rb - c.ra));
}

double smin(double a, double b, double k) {
  const double h = std::max(k - std::abs(a - b), 0.0) / k;
  return std::min(a, b) - h * h * k * 0.25;
}

// Surface nets on a grid of spacing h over the capsules' smooth union: one vertex per
// cell the surface crosses (the mean of its edge crossings), one quad per crossed edge.
void surface_nets(const std::vector<Capsule>& caps, double h, double k, Eigen::MatrixXd& V,
                  Eigen::MatrixXi& F) {
  Eigen::AlignedBox3d box;
  for (const Capsule& c : caps) {
    const double r = std::max(c.ra, c.rb);
    box.extend(c.a - Eigen::Vector3d::Constant(r));
    box.extend(c.a + Eigen::Vector3d::Constant(r));
    box.extend(c.b - Eigen::Vector3d::Constant(r));
    box.extend(c.b + Eigen::Vector3d::Constant(r));
  }
  const Eigen::Vector3d o = box.min() - Eigen::Vector3d::Constant(3 * h);
  const Eigen::Vector3i n = ((box.max() - o) / h).array().ceil().cast<int>() + 3;
  auto id = [&](int i, int j, int l) { return (size_t(l) * n.y() + j) * n.x() + i; };
  std::vector<double> s(size_t(n.x()) * n.y() * n.z(), 1e9);
  for (const Capsule& c : caps) {
    const double r = std::max(c.ra, c.rb) + k + 2 * h;
    Eigen::AlignedBox3d cb;
    cb.extend(c.a);
    cb.extend(c.b);
    const Eigen::Vector3i lo = ((cb.min().array() - r - o.array()) / h).floor().cast<int>().max(0);
    const Eigen::Vector3i hi =
        ((cb.max().array() + r - o.array()) / h).ceil().cast<int>().min(n.array() - 1);
    for (int l = lo.z(); l <= hi.z(); ++l)
      for (int j = lo.y(); j <= hi.y(); ++j)
        for (int i = lo.x(); i <= hi.x(); ++i) {
          const Eigen::Vector3d p = o + h * Eigen::Vector3d(i, j, l);
          double& v = s[id(i, j, l)];
          v = smin(v, capsule_sdf(c, p), k);
        }
  }
  // Cell vertices.
  std::unordered_map<size_t, int> cell_vertex;
  std::vector<Eigen::Vector3d> pts;
  static const int corner[8][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0},
                                   {0, 0, 1}, {1, 0, 1}, {0, 1, 1}, {1, 1, 1}};
  static const int edges[12][2] = {{0, 1}, {2, 3}, {4, 5}, {6, 7}, {0, 2}, {1, 3},
                                   {4, 6}, {5, 7}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};
  for (int l = 0; l + 1 < n.z(); ++l)
    for (int j = 0; j + 1 < n.y(); ++j)
      for (int i = 0; i + 1 < n.x(); ++i) {
        double v[8];
        int inside = 0;
        for (int c = 0; c < 8; ++c) {
          v[c] = s[id(i + corner[c][0], j + corner[c][1], l + corner[c][2])];
          inside += v[c] < 0;
        }
        if (inside == 0 || inside == 8) continue;
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        int cnt = 0;
        for (const auto& e : edges) {
          const double a = v[e[0]], b = v[e[1]];
          if ((a < 0) == (b < 0)) continue;
          const double t = a / (a - b);
          const Eigen::Vector3d pa(corner[e[0]][0], corner[e[0]][1], corner[e[0]][2]);
          const Eigen::Vector3d pb(corner[e[1]][0], corner[e[1]][1], corner[e[1]][2]);
          sum += pa + t * (pb - pa);
          ++cnt;
        }
        cell_vertex[id(i, j, l)] = static_cast<int>(pts.size());
        pts.push_back(o + h * (Eigen::Vector3d(i, j, l) + sum / cnt));
      }
  // Quads across crossed edges, facing from inside to outside.
  std::vector<std::array<int, 3>> tris;
  for (int l = 1; l + 1 < n.z(); ++l)
    for (int j = 1; j + 1 < n.y(); ++j)
      for (int i = 1; i + 1 < n.x(); ++i) {
        const double a = s[id(i, j, l)];
        for (int axis = 0; axis < 3; ++axis) {
          const int di = axis == 0, dj = axis == 1, dl = axis == 2;
          const double b = s[id(i + di, j + dj, l + dl)];
          if ((a < 0) == (b < 0)) continue;
          // The four cells around the edge, in a cycle about the axis.
          int q[4];
          const int u = (axis + 1) % 3, w = (axis + 2) % 3;
          const int off[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
          bool ok = true;
          for (int c = 0; c < 4; ++c) {
            int idx[3] = {i, j, l};
            idx[u] -= off[c][0];
            idx[w] -= off[c][1];
            const auto it = cell_vertex.find(id(idx[0], idx[1], idx[2]));
            if (it == cell_vertex.end()) {
              ok = false;
              break;
            }
            q[c] = it->second;
          }
          if (!ok) continue;
          std::array<int, 3> t1{q[0], q[1], q[2]}, t2{q[0], q[2], q[3]};
          Eigen::Vector3d dir = Eigen::Vector3d::Zero();
          dir[axis] = a < 0 ? 1.0 : -1.0;
          const Eigen::Vector3d nrm = (pts[q[1]] - pts[q[0]]).cross(pts[q[2]] - pts[q[0]]);
          if (nrm.dot(dir) < 0) {
            std::swap(t1[1], t1[2]);
            std::swap(t2[1], t2[2]);
          }
          tris.push_back(t1);
          tris.push_back(t2);
        }
      }
  V.resize(static_cast<Eigen::Index>(pts.size()), 3);
  for (size_t i = 0; i < pts.size(); ++i) V.row(static_cast<Eigen::Index>(i)) = pts[i].transpose();
  F.resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (size_t f = 0; f < tris.size(); ++f)
    for (int c = 0; c < 3; ++c) F(static_cast<Eigen::Index>(f), c) = tris[f][c];
}

// A surface of revolution about the y axis through `centre` of the profile (r, y) with
// `seg` segments and a duplicated seam column (as UV-mapped assets have); rings of radius
// 0 keep all their (coincident) vertices, so the caps have zero-area triangles.
void lathe(const std::vector<Eigen::Vector2d>& profile, const Eigen::Vector3d& centre, int seg,
           CharacterPart& part) {
  const int rings = static_cast<int>(profile.size());
  part.V.resize(rings * (seg + 1), 3);
  part.UV.resize(rings * (seg + 1), 2);
  for (int r = 0; r < rings; ++r)
    for (int s = 0; s <= seg; ++s) {
      const double a = 2 * kPi * s / seg;
      part.V.row(r * (seg + 1) + s) =
          (centre + Eigen::Vector3d(profile[r].x() * std::sin(a), profile[r].y(),
                                    profile[r].x() * std::cos(a)))
              .transpose();
      part.UV.row(r * (seg + 1) + s) << double(s) / seg, double(r) / (rings - 1);
    }
  part.F.resize(2 * (rings - 1) * seg, 3);
  int f = 0;
  for (int r = 0; r + 1 < rings; ++r)
    for (int s = 0; s < seg; ++s) {
      const int a = r * (seg + 1) + s, b = a + 1, c = a + seg + 1, d = c + 1;
      part.F.row(f++) << a, b, d;
      part.F.row(f++) << a, d, c;
    }
}

void sphere(const Eigen::Vector3d& c, double radius, int seg, CharacterPart& part) {
  std::vector<Eigen::Vector2d> prof;
  const int rings = seg / 2;
  for (int r = 0; r <= rings; ++r) {
    const double t = kPi * r / rings;  // from the bottom pole up
    prof.emplace_back(radius * std::sin(t), -radius * std::cos(t));
  }
  lathe(prof, c, seg, part);
}

// Minimal PNG (RGB, 8 bit), stored (uncompressed) deflate blocks.
std::vector<unsigned char> tiny_png(int w, int h, const std::vector<unsigned char>& rgb) {
  auto crc = [](const unsigned char* p, size_t n, std::uint32_t c = 0xffffffffu) {
    for (size_t i = 0; i < n; ++i) {
      c ^= p[i];
      for (int b = 0; b < 8; ++b) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
    }
    return c;
  };
  std::vector<unsigned char> raw;
  for (int y = 0; y < h; ++y) {
    raw.push_back(0);
    raw.insert(raw.end(), rgb.begin() + size_t(y) * w * 3, rgb.begin() + size_t(y + 1) * w * 3);
  }
  std::vector<unsigned char> z = {0x78, 0x01};
  for (size_t at = 0; at < raw.size();) {
    const size_t len = std::min<size_t>(65535, raw.size() - at);
    z.push_back(at + len == raw.size() ? 1 : 0);
    z.push_back(len & 0xff);
    z.push_back(len >> 8);
    z.push_back(~len & 0xff);
    z.push_back((~len >> 8) & 0xff);
    z.insert(z.end(), raw.begin() + at, raw.begin() + at + len);
    at += len;
  }
  std::uint32_t s1 = 1, s2 = 0;
  for (unsigned char c : raw) s1 = (s1 + c) % 65521, s2 = (s2 + s1) % 65521;
  const std::uint32_t adler = (s2 << 16) | s1;
  for (int i = 3; i >= 0; --i) z.push_back((adler >> (8 * i)) & 0xff);
  std::vector<unsigned char> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  auto chunk = [&](const char* type, const std::vector<unsigned char>& data) {
    const std::uint32_t n = static_cast<std::uint32_t>(data.size());
    for (int i = 3; i >= 0; --i) png.push_back((n >> (8 * i)) & 0xff);
    std::vector<unsigned char> td(type, type + 4);
    td.insert(td.end(), data.begin(), data.end());
    png.insert(png.end(), td.begin(), td.end());
    const std::uint32_t c = crc(td.data(), td.size()) ^ 0xffffffffu;
    for (int i = 3; i >= 0; --i) png.push_back((c >> (8 * i)) & 0xff);
  };
  std::vector<unsigned char> ihdr;
  for (int v : {w, h})
    for (int i = 3; i >= 0; --i) ihdr.push_back((v >> (8 * i)) & 0xff);
  ihdr.insert(ihdr.end(), {8, 2, 0, 0, 0});
  chunk("IHDR", ihdr);
  chunk("IDAT", z);
  chunk("IEND", {});
  return png;
}

}  // namespace

Character make_character(double spacing) {
  if (!(spacing >= 0.003 && spacing <= 0.05))
    throw InvalidInput("make_character: spacing " + std::to_string(spacing) +
                       " is outside [0.003, 0.05]");
  Character ch;
  auto joint = [&](const std::string& name, int parent, const Eigen::Vector3d& head) {
    ch.joint_names.push_back(name);
    ch.joint_parent.push_back(parent);
    ch.joint_heads.conservativeResize(ch.joint_heads.rows() + 1, 3);
    ch.joint_heads.row(ch.joint_heads.rows() - 1) = head.transpose();
    return static_cast<int>(ch.joint_names.size()) - 1;
  };
  using V3 = Eigen::Vector3d;
  const int root = joint("root", -1, V3(0, 0, 0));
  const int hips = joint("Hips", root, V3(0, 0.95, 0));
  const int spine = joint("Spine", hips, V3(0, 1.08, 0));
  const int spine1 = joint("Spine1", spine, V3(0, 1.2, 0));
  const int spine2 = joint("Spine2", spine1, V3(0, 1.32, 0));
  const int neck = joint("Neck", spine2, V3(0, 1.45, 0));
  const int head = joint("Head", neck, V3(0, 1.56, 0));
  joint("HeadTop_End", head, V3(0, 1.99, 0));  // above the hat: outside the skin
  std::vector<Capsule> caps = {
      {V3(0, 0.93, 0), V3(0, 1.36, 0), 0.14, 0.16},          // torso
      {V3(-0.09, 0.92, 0), V3(0.09, 0.92, 0), 0.11, 0.11},   // pelvis
      {V3(0, 1.36, 0), V3(0, 1.6, 0), 0.055, 0.055},         // neck
      {V3(0, 1.66, 0.005), V3(0, 1.66, 0.005), 0.12, 0.12},  // head
  };
  for (int side = 0; side < 2; ++side) {
    const double sx = side == 0 ? 1.0 : -1.0;
    const std::string S = side == 0 ? "Left" : "Right";
    auto P = [&](double x, double y, double z) { return V3(sx * x, y, z); };
    const int shoulder = joint(S + "Shoulder", spine2, P(0.06, 1.40, 0));
    const int arm = joint(S + "Arm", shoulder, P(0.18, 1.42, 0));
    const int fore = joint(S + "ForeArm", arm, P(0.46, 1.42, 0));
    const int hand = joint(S + "Hand", fore, P(0.72, 1.42, 0));
    caps.push_back({P(0.02, 1.39, 0), P(0.18, 1.42, 0), 0.07, 0.065});
    caps.push_back({P(0.18, 1.42, 0), P(0.46, 1.42, 0), 0.055, 0.045});
    caps.push_back({P(0.46, 1.42, 0), P(0.72, 1.42, 0), 0.045, 0.035});
    caps.push_back({P(0.72, 1.42, 0.0), P(0.79, 1.42, 0.0), 0.04, 0.04});
    caps.push_back({P(0.72, 1.42, 0.03), P(0.79, 1.42, 0.03), 0.03, 0.03});
    caps.push_back({P(0.72, 1.42, -0.03), P(0.79, 1.42, -0.03), 0.03, 0.03});
    const char* fingers[5] = {"Thumb", "Index", "Middle", "Ring", "Pinky"};
    for (int f = 0; f < 5; ++f) {
      V3 base, dir;
      if (f == 0) {
        base = P(0.75, 1.41, 0.06);
        dir = P(0.6, -0.1, 0.8).normalized();
      } else {
        base = P(0.81, 1.42, 0.075 - 0.05 * f);
        dir = P(1, 0, 0);
      }
      const double len = f == 0 ? 0.09 : f == 2 ? 0.11 : 0.1;
      const int f1 = joint(S + "Hand" + fingers[f] + "1", hand, base);
      const int f2 = joint(S + "Hand" + fingers[f] + "2", f1, base + 0.5 * len * dir);
      // The tip joint sits beyond the finger tip, outside the skin (as in many rigs).
      joint(S + "Hand" + fingers[f] + "3_End", f2, base + (len + 0.03) * dir);
      caps.push_back({base - 0.02 * dir, base + len * dir, 0.017, 0.015});
    }
    const int upleg = joint(S + "UpLeg", hips, P(0.1, 0.9, 0));
    const int leg = joint(S + "Leg", upleg, P(0.1, 0.5, 0.01));
    const int foot = joint(S + "Foot", leg, P(0.1, 0.09, 0));
    const int toe = joint(S + "ToeBase", foot, P(0.1, 0.04, 0.12));
    joint(S + "Toe_End", toe, P(0.1, 0.04, 0.25));  // beyond the toes
    caps.push_back({P(0.1, 0.92, 0), P(0.1, 0.5, 0.01), 0.085, 0.06});
    caps.push_back({P(0.1, 0.5, 0.01), P(0.1, 0.09, 0), 0.06, 0.045});
    caps.push_back({P(0.1, 0.05, -0.04), P(0.1, 0.045, 0.18), 0.045, 0.04});
    (void)arm;
    (void)leg;
  }

  // Body: the smooth union of the capsules, cylindrical UVs.
  CharacterPart body;
  body.name = "Body";
  body.material = "Skin";
  surface_nets(caps, spacing, 0.02, body.V, body.F);
  body.UV.resize(body.V.rows(), 2);
  for (Eigen::Index v = 0; v < body.V.rows(); ++v)
    body.UV.row(v) << std::atan2(body.V(v, 0), body.V(v, 2)) / (2 * kPi) + 0.5,
        1.0 - body.V(v, 1) / 2.0;
  ch.parts.push_back(std::move(body));

  // Teeth: a box inside the mouth, one quad per face with its own corners (duplicates).
  {
    CharacterPart t;
    t.name = "Teeth";
    t.material = "Teeth";
    const V3 c(0, 1.61, 0.085), e(0.035, 0.008, 0.012);
    t.V.resize(24, 3);
    t.UV.resize(24, 2);
    t.F.resize(12, 3);
    int v = 0, f = 0;
    for (int axis = 0; axis < 3; ++axis)
      for (int sgn = -1; sgn <= 1; sgn += 2) {
        const int u = (axis + 1) % 3, w = (axis + 2) % 3;
        const double cu[4] = {-1, 1, 1, -1}, cw[4] = {-1, -1, 1, 1};
        for (int q = 0; q < 4; ++q) {
          V3 p = V3::Zero();
          p[axis] = sgn;
          p[u] = cu[q];
          p[w] = cw[q];
          t.V.row(v + q) = (c + p.cwiseProduct(e)).transpose();
          t.UV.row(v + q) << (cu[q] + 1) / 2, (cw[q] + 1) / 2;
        }
        if (sgn > 0) {
          t.F.row(f++) << v, v + 1, v + 2;
          t.F.row(f++) << v, v + 2, v + 3;
        } else {
          t.F.row(f++) << v, v + 2, v + 1;
          t.F.row(f++) << v, v + 3, v + 2;
        }
        v += 4;
      }
    ch.parts.push_back(std::move(t));
  }
  // Eyes: UV spheres half sunk in the head (seam and pole duplicates).
  for (int side = 0; side < 2; ++side) {
    CharacterPart e;
    e.name = side == 0 ? "Eye_L" : "Eye_R";
    e.material = "Eye";
    sphere(V3(side == 0 ? 0.045 : -0.045, 1.69, 0.105), 0.025, 16, e);
    ch.parts.push_back(std::move(e));
  }
  // Hat: floats 1 cm above the head top; textured.
  {
    CharacterPart hat;
    hat.name = "Hat";
    hat.material = "Hat";
    lathe({{0, 0}, {0.16, 0}, {0.16, 0.012}, {0.09, 0.012}, {0.09, 0.14}, {0, 0.14}},
          V3(0, 1.795, 0.005), 32, hat);
    ch.parts.push_back(std::move(hat));
  }
  // Hair cards: open double-sided quads behind the head, stored without indices.
  {
    CharacterPart hair;
    hair.name = "Hair";
    hair.material = "Hair";
    hair.indexed = false;
    const int cards = 6;
    hair.V.resize(cards * 6, 3);
    hair.UV.resize(cards * 6, 2);
    hair.F.resize(cards * 2, 3);
    for (int c = 0; c < cards; ++c) {
      const double a = -0.6 + 1.2 * c / (cards - 1);
      const V3 top(0.11 * std::sin(a), 1.76, -0.1 * std::cos(a) - 0.03);
      const V3 side(0.03 * std::cos(a), 0, 0.03 * std::sin(a));
      const V3 down(0, -0.24, -0.04);
      const V3 q[4] = {top - side, top + side, top + side + down, top - side + down};
      const double uv[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
      const int order[6] = {0, 1, 2, 0, 2, 3};
      for (int i = 0; i < 6; ++i) {
        hair.V.row(c * 6 + i) = q[order[i]].transpose();
        hair.UV.row(c * 6 + i) << uv[order[i]][0], uv[order[i]][1];
      }
      hair.F.row(2 * c) << c * 6, c * 6 + 1, c * 6 + 2;
      hair.F.row(2 * c + 1) << c * 6 + 3, c * 6 + 4, c * 6 + 5;
    }
    ch.parts.push_back(std::move(hair));
  }
  // Belt: a torus overlapping the waist, its faces pointing inward (flipped).
  {
    CharacterPart belt;
    belt.name = "Belt";
    belt.material = "Belt";
    const int nu = 48, nv = 12;
    const double R = 0.15, r = 0.022;
    belt.V.resize((nu + 1) * (nv + 1), 3);
    belt.UV.resize((nu + 1) * (nv + 1), 2);
    for (int i = 0; i <= nu; ++i)
      for (int j = 0; j <= nv; ++j) {
        const double u = 2 * kPi * i / nu, w = 2 * kPi * j / nv;
        belt.V.row(i * (nv + 1) + j) << (R + r * std::cos(w)) * std::sin(u), 1.0 + r * std::sin(w),
            (R + r * std::cos(w)) * std::cos(u);
        belt.UV.row(i * (nv + 1) + j) << double(i) / nu, double(j) / nv;
      }
    belt.F.resize(2 * nu * nv, 3);
    int f = 0;
    for (int i = 0; i < nu; ++i)
      for (int j = 0; j < nv; ++j) {
        const int a = i * (nv + 1) + j, b = a + 1, c = a + nv + 1, d = c + 1;
        // Outward would be (a, c, d), (a, d, b): written the other way round.
        belt.F.row(f++) << a, d, c;
        belt.F.row(f++) << a, b, d;
      }
    ch.parts.push_back(std::move(belt));
  }
  (void)spine;
  return ch;
}

CharacterGltfReport write_character_gltf(const std::string& path, const Character& ch,
                                         const Eigen::Affine3d& mesh_node) {
  namespace fs = std::filesystem;
  using nlohmann::ordered_json;
  std::string ext = fs::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext != ".glb" && ext != ".gltf")
    throw InvalidInput(path + ": unknown glTF extension '" + ext + "' (use .glb or .gltf)");
  const int nj = static_cast<int>(ch.joint_names.size());
  std::vector<unsigned char> bin;
  ordered_json views = ordered_json::array(), accs = ordered_json::array();
  auto view = [&](const void* data, size_t bytes, int target) {
    while (bin.size() % 4) bin.push_back(0);
    ordered_json v = {{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", bytes}};
    if (target) v["target"] = target;
    const auto* p = static_cast<const unsigned char*>(data);
    bin.insert(bin.end(), p, p + bytes);
    views.push_back(v);
    return static_cast<int>(views.size()) - 1;
  };
  auto floats = [&](const Eigen::MatrixXd& M, const char* type, int target, bool minmax) {
    std::vector<float> f(size_t(M.rows()) * M.cols());
    for (Eigen::Index r = 0; r < M.rows(); ++r)
      for (Eigen::Index c = 0; c < M.cols(); ++c) f[size_t(r) * M.cols() + c] = float(M(r, c));
    ordered_json a = {{"bufferView", view(f.data(), f.size() * 4, target)},
                      {"componentType", 5126},
                      {"count", M.rows()},
                      {"type", type}};
    if (minmax) {
      ordered_json lo = ordered_json::array(), hi = ordered_json::array();
      for (Eigen::Index c = 0; c < M.cols(); ++c) {
        float l = INFINITY, h = -INFINITY;
        for (Eigen::Index r = 0; r < M.rows(); ++r) {
          l = std::min(l, f[size_t(r) * M.cols() + c]);
          h = std::max(h, f[size_t(r) * M.cols() + c]);
        }
        lo.push_back(l);
        hi.push_back(h);
      }
      a["min"] = lo;
      a["max"] = hi;
    }
    accs.push_back(a);
    return static_cast<int>(accs.size()) - 1;
  };

  // The mesh node's transform M (ignored by skinning): vertices stored in M^-1 space and
  // inverse bind matrices IBM_j = G_j^-1 M, so the bind pose is unchanged.
  const Eigen::Matrix4d M = mesh_node.matrix(), Minv = mesh_node.inverse().matrix();
  auto to_local = [&](const Eigen::MatrixXd& V) {
    Eigen::MatrixXd L(V.rows(), 3);
    for (Eigen::Index v = 0; v < V.rows(); ++v)
      L.row(v) = (Minv * V.row(v).transpose().homogeneous()).head<3>().transpose();
    return L;
  };

  // Bones for the input's rigid weights: each vertex to the nearest segment from a joint
  // to a child (owned by the joint); end joints and the root own nothing.
  struct Seg {
    Eigen::Vector3d a, b;
    int joint;
  };
  std::vector<Seg> segs;
  for (int j = 0; j < nj; ++j) {
    const int p = ch.joint_parent[j];
    if (p > 0) segs.push_back({ch.joint_heads.row(p), ch.joint_heads.row(j), p});
  }
  auto nearest_joint = [&](const Eigen::Vector3d& x) {
    double best = INFINITY;
    int bj = 1;
    for (const Seg& s : segs) {
      const Eigen::Vector3d d = s.b - s.a;
      const double t = std::clamp((x - s.a).dot(d) / d.squaredNorm(), 0.0, 1.0);
      const double dist = (s.a + t * d - x).norm();
      if (dist < best) best = dist, bj = s.joint;
    }
    return bj;
  };

  ordered_json meshes = ordered_json::array(), nodes = ordered_json::array();
  ordered_json materials = ordered_json::array();
  std::vector<std::string> mat_names;
  auto material = [&](const std::string& name) {
    for (size_t i = 0; i < mat_names.size(); ++i)
      if (mat_names[i] == name) return static_cast<int>(i);
    ordered_json m = {{"name", name}};
    if (name == "Skin")
      m["pbrMetallicRoughness"] = {{"baseColorFactor", {0.9, 0.7, 0.6, 1.0}},
                                   {"metallicFactor", 0.0}};
    else if (name == "Eye")
      m["pbrMetallicRoughness"] = {{"baseColorFactor", {1.0, 1.0, 1.0, 1.0}}};
    else if (name == "Teeth")
      m["pbrMetallicRoughness"] = {{"baseColorFactor", {0.95, 0.95, 0.9, 1.0}}};
    else if (name == "Hat")
      m["pbrMetallicRoughness"] = {{"baseColorTexture", {{"index", 0}}}, {"metallicFactor", 0.0}};
    else if (name == "Hair") {
      m["pbrMetallicRoughness"] = {{"baseColorFactor", {0.3, 0.2, 0.1, 1.0}}};
      m["alphaMode"] = "MASK";
      m["doubleSided"] = true;
    } else
      m["pbrMetallicRoughness"] = {{"baseColorFactor", {0.3, 0.2, 0.1, 1.0}},
                                   {"roughnessFactor", 0.4}};
    materials.push_back(m);
    mat_names.push_back(name);
    return static_cast<int>(mat_names.size()) - 1;
  };

  CharacterGltfReport rep;
  rep.joints = nj;
  // Meshes: Body (body + teeth primitives), Eyes (two primitives sharing one vertex set),
  // Hat, Hair (no indices), Belt (with a morph target).
  struct Group {
    std::string mesh;
    std::vector<int> parts;
    bool shared;
  };
  auto part_index = [&](const std::string& n) {
    for (size_t i = 0; i < ch.parts.size(); ++i)
      if (ch.parts[i].name == n) return static_cast<int>(i);
    throw InvalidInput("write_character_gltf: no part '" + n + "'");
  };
  const std::vector<Group> groups = {{"Body", {part_index("Body"), part_index("Teeth")}, false},
                                     {"Eyes", {part_index("Eye_L"), part_index("Eye_R")}, true},
                                     {"Hat", {part_index("Hat")}, false},
                                     {"Hair", {part_index("Hair")}, false},
                                     {"Belt", {part_index("Belt")}, false}};
  for (const Group& g : groups) {
    // The group's vertex sets: one per part, or one for all (shared).
    std::vector<std::vector<int>> sets;
    if (g.shared)
      sets.push_back(g.parts);
    else
      for (int p : g.parts) sets.push_back({p});
    ordered_json prims = ordered_json::array();
    for (const auto& set : sets) {
      Eigen::Index nv = 0;
      for (int p : set) nv += ch.parts[p].V.rows();
      Eigen::MatrixXd V(nv, 3), UV(nv, 2), N = Eigen::MatrixXd::Zero(nv, 3);
      std::vector<Eigen::MatrixXi> Fs;
      Eigen::Index at = 0;
      for (int p : set) {
        const CharacterPart& part = ch.parts[p];
        V.middleRows(at, part.V.rows()) = part.V;
        UV.middleRows(at, part.V.rows()) = part.UV;
        Fs.push_back(part.F.array() + static_cast<int>(at));
        at += part.V.rows();
      }
      for (const auto& F : Fs)
        for (Eigen::Index f = 0; f < F.rows(); ++f) {
          const Eigen::Vector3d e1 = (V.row(F(f, 1)) - V.row(F(f, 0))).transpose();
          const Eigen::Vector3d e2 = (V.row(F(f, 2)) - V.row(F(f, 0))).transpose();
          const Eigen::Vector3d n = e1.cross(e2);
          for (int c = 0; c < 3; ++c) N.row(F(f, c)) += n.transpose();
        }
      for (Eigen::Index v = 0; v < nv; ++v) {
        const double l = N.row(v).norm();
        if (l > 0)
          N.row(v) /= l;
        else
          N.row(v) << 0, 1, 0;
      }
      const Eigen::MatrixXd L = to_local(V);
      Eigen::MatrixXd NL(nv, 3);
      const Eigen::Matrix3d R = Minv.topLeftCorner<3, 3>().inverse().transpose();
      for (Eigen::Index v = 0; v < nv; ++v)
        NL.row(v) = (R * N.row(v).transpose()).normalized().transpose();
      ordered_json attrs;
      attrs["POSITION"] = floats(L, "VEC3", 34962, true);
      attrs["NORMAL"] = floats(NL, "VEC3", 34962, false);
      attrs["TEXCOORD_0"] = floats(UV, "VEC2", 34962, false);
      std::vector<std::uint8_t> jb(size_t(nv) * 4, 0), wb(size_t(nv) * 4, 0);
      for (Eigen::Index v = 0; v < nv; ++v) {
        jb[size_t(v) * 4] = static_cast<std::uint8_t>(nearest_joint(V.row(v).transpose()));
        wb[size_t(v) * 4] = 255;
      }
      accs.push_back({{"bufferView", view(jb.data(), jb.size(), 34962)},
                      {"componentType", 5121},
                      {"count", nv},
                      {"type", "VEC4"}});
      attrs["JOINTS_0"] = static_cast<int>(accs.size()) - 1;
      accs.push_back({{"bufferView", view(wb.data(), wb.size(), 34962)},
                      {"componentType", 5121},
                      {"normalized", true},
                      {"count", nv},
                      {"type", "VEC4"}});
      attrs["WEIGHTS_0"] = static_cast<int>(accs.size()) - 1;
      rep.vertices += nv;
      for (size_t i = 0; i < set.size(); ++i) {
        const CharacterPart& part = ch.parts[set[i]];
        ordered_json prim = {{"attributes", attrs}, {"material", material(part.material)}};
        rep.triangles += part.F.rows();
        if (part.indexed) {
          std::vector<std::uint32_t> idx;
          for (Eigen::Index f = 0; f < Fs[i].rows(); ++f)
            for (int c = 0; c < 3; ++c) idx.push_back(static_cast<std::uint32_t>(Fs[i](f, c)));
          accs.push_back({{"bufferView", view(idx.data(), idx.size() * 4, 34963)},
                          {"componentType", 5125},
                          {"count", idx.size()},
                          {"type", "SCALAR"}});
          prim["indices"] = static_cast<int>(accs.size()) - 1;
        }
        if (part.name == "Belt") {
          // A morph target loosening the belt (radial displacement).
          Eigen::MatrixXd D = Eigen::MatrixXd::Zero(nv, 3);
          for (Eigen::Index v = 0; v < nv; ++v) {
            Eigen::Vector3d d(L(v, 0), 0, L(v, 2));
            D.row(v) = 0.02 * d.normalized().transpose();
          }
          prim["targets"] = ordered_json::array({{{"POSITION", floats(D, "VEC3", 34962, true)}}});
        }
        prims.push_back(prim);
      }
    }
    ordered_json mesh = {{"name", g.mesh}, {"primitives", prims}};
    if (g.mesh == "Belt") {
      mesh["weights"] = {0.0};
      mesh["extras"] = {{"targetNames", {"loosen"}}};
    }
    if (g.mesh == "Hat") mesh["extras"] = {{"note", "floats 1 cm above the head"}};
    meshes.push_back(mesh);
  }

  // Nodes: the joints (0 .. nj-1, translations relative to their parents), then one node
  // per mesh.
  for (int j = 0; j < nj; ++j) {
    const int p = ch.joint_parent[j];
    const Eigen::Vector3d t =
        ch.joint_heads.row(j).transpose() -
        (p >= 0 ? Eigen::Vector3d(ch.joint_heads.row(p).transpose()) : Eigen::Vector3d::Zero());
    ordered_json n = {{"name", ch.joint_names[j]}};
    if (!t.isZero(0)) n["translation"] = {t.x(), t.y(), t.z()};
    std::vector<int> kids;
    for (int c = 0; c < nj; ++c)
      if (ch.joint_parent[c] == j) kids.push_back(c);
    if (!kids.empty()) n["children"] = kids;
    if (ch.joint_names[j] == "Hips") n["extras"] = {{"bbw_test", "node extras come through"}};
    nodes.push_back(n);
  }
  std::vector<int> scene_nodes;
  for (int j = 0; j < nj; ++j)
    if (ch.joint_parent[j] < 0) scene_nodes.push_back(j);
  const bool moved = !mesh_node.matrix().isIdentity(0);
  for (size_t m = 0; m < meshes.size(); ++m) {
    ordered_json n = {{"name", meshes[m]["name"]}, {"mesh", m}, {"skin", 0}};
    if (moved) {
      std::vector<double> mm(16);
      for (int i = 0; i < 16; ++i) mm[i] = M(i % 4, i / 4);
      n["matrix"] = mm;
    }
    scene_nodes.push_back(static_cast<int>(nodes.size()));
    nodes.push_back(n);
  }
  // Inverse bind matrices: G_j^-1 M (joints carry translations only).
  Eigen::MatrixXd ibm(nj, 16);
  for (int j = 0; j < nj; ++j) {
    Eigen::Matrix4d G = Eigen::Matrix4d::Identity();
    G.block<3, 1>(0, 3) = ch.joint_heads.row(j).transpose();
    const Eigen::Matrix4d B = G.inverse() * M;
    for (int i = 0; i < 16; ++i) ibm(j, i) = B(i % 4, i / 4);
  }
  const int ibm_acc = floats(ibm, "MAT4", 0, false);
  std::vector<int> joint_list(nj);
  for (int j = 0; j < nj; ++j) joint_list[j] = j;

  // A small animation: the left arm waves, the head turns, the spine bends.
  ordered_json anim_samplers = ordered_json::array(), anim_channels = ordered_json::array();
  {
    Eigen::MatrixXd times(3, 1);
    times << 0.0, 0.5, 1.0;
    const int input = floats(times, "SCALAR", 0, true);
    const std::vector<std::pair<std::string, Eigen::Vector3d>> moves = {
        {"LeftArm", Eigen::Vector3d(0, 0, 1)},
        {"Head", Eigen::Vector3d(0, 1, 0)},
        {"Spine1", Eigen::Vector3d(1, 0, 0)}};
    for (const auto& [name, axis] : moves) {
      int j = -1;
      for (int i = 0; i < nj; ++i)
        if (ch.joint_names[i] == name) j = i;
      if (j < 0) continue;
      Eigen::MatrixXd q(3, 4);
      for (int k = 0; k < 3; ++k) {
        const Eigen::Quaterniond r(Eigen::AngleAxisd(k == 1 ? 0.6 : 0.0, axis));
        q.row(k) << r.x(), r.y(), r.z(), r.w();
      }
      anim_samplers.push_back(
          {{"input", input}, {"output", floats(q, "VEC4", 0, false)}, {"interpolation", "LINEAR"}});
      anim_channels.push_back(
          {{"sampler", anim_samplers.size() - 1}, {"target", {{"node", j}, {"path", "rotation"}}}});
    }
  }
  // The hat's texture: a small checker PNG in the buffer.
  std::vector<unsigned char> rgb(16 * 16 * 3);
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 16; ++x) {
      const bool on = ((x / 4) + (y / 4)) % 2;
      unsigned char* p = &rgb[size_t(y * 16 + x) * 3];
      p[0] = on ? 200 : 40;
      p[1] = on ? 40 : 40;
      p[2] = on ? 40 : 160;
    }
  const std::vector<unsigned char> png = tiny_png(16, 16, rgb);
  const int png_view = view(png.data(), png.size(), 0);
  while (bin.size() % 4) bin.push_back(0);

  ordered_json g;
  g["asset"] = {{"version", "2.0"},
                {"generator", "bbw examples: procedural character"},
                {"extras", {{"description", "messy test humanoid (docs/gltf-rig.md)"}}}};
  g["scene"] = 0;
  g["scenes"] = ordered_json::array({{{"name", "Scene"}, {"nodes", scene_nodes}}});
  g["nodes"] = nodes;
  g["meshes"] = meshes;
  g["materials"] = materials;
  g["textures"] = ordered_json::array({{{"sampler", 0}, {"source", 0}}});
  g["images"] = ordered_json::array(
      {{{"name", "checker"}, {"bufferView", png_view}, {"mimeType", "image/png"}}});
  g["samplers"] = ordered_json::array({{{"magFilter", 9728}, {"minFilter", 9728}}});
  g["skins"] = ordered_json::array({{{"name", "Armature"},
                                     {"inverseBindMatrices", ibm_acc},
                                     {"skeleton", 0},
                                     {"joints", joint_list}}});
  g["animations"] = ordered_json::array(
      {{{"name", "wave"}, {"samplers", anim_samplers}, {"channels", anim_channels}}});
  g["accessors"] = accs;
  g["bufferViews"] = views;
  ordered_json buffer = {{"byteLength", bin.size()}};
  if (ext == ".gltf")
    buffer["uri"] = "data:application/octet-stream;base64," + gltf_detail::base64(bin);
  g["buffers"] = ordered_json::array({buffer});
  if (ext == ".glb")
    write_file_atomic(path, gltf_detail::glb(g.dump(), bin));
  else
    write_file_atomic(path, g.dump(1) + "\n");
  rep.parts = static_cast<int>(ch.parts.size());
  return rep;
}

}  // namespace bbw
