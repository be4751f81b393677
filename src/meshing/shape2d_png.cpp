// read_png_shape: the opaque pixels of an image as loops. Contours are traced by marching
// squares on the pixel centres of a padded mask, so each loop runs along the pixel
// boundaries (through the midpoints of boundary pixel edges, corners cut at 45 degrees)
// and loops never touch; Douglas-Peucker then simplifies them without letting two
// segments meet.
#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <unordered_map>
#include <vector>

#include "bbw/error.hpp"
#include "bbw/meshing.hpp"
#include "meshing/segment_distance.hpp"

// Static linkage keeps stb's symbols private to this file.
#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#define STBI_ONLY_PNG
#define STBI_NO_STDIO_WARNINGS
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wsign-compare"
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wunused-but-set-variable"
#include <stb_image.h>
#pragma GCC diagnostic pop

namespace bbw {
namespace {

struct Pt {
  double x, y;
};

// Loops of the mask's boundary (mask w by h, row-major, y down) in pixel coordinates.
std::vector<std::vector<Pt>> trace(const std::vector<char>& mask, int w, int h) {
  const long W = w + 2, H = h + 2;  // padded sample grid, sample (i, j) at pixel (i-1, j-1)
  auto in = [&](long i, long j) {
    return i >= 1 && j >= 1 && i <= w && j <= h && mask[(j - 1) * static_cast<long>(w) + (i - 1)];
  };
  // Nodes: midpoints of sample-grid edges with a sign change; every one lies on exactly
  // two cells' segments, so the graph is a union of cycles.
  auto hid = [&](long i, long j) { return 2 * (j * W + i); };      // (i,j)-(i+1,j)
  auto vid = [&](long i, long j) { return 2 * (j * W + i) + 1; };  // (i,j)-(i,j+1)
  std::unordered_map<long, std::array<long, 2>> adj;
  auto link = [&](long a, long b) {
    for (auto [u, v] : {std::pair{a, b}, std::pair{b, a}}) {
      auto it = adj.try_emplace(u, std::array<long, 2>{-1, -1}).first;
      (it->second[0] < 0 ? it->second[0] : it->second[1]) = v;
    }
  };
  // Segments per case (bits: tl 1, tr 2, br 4, bl 8; edges T R B L = 0 1 2 3). Saddles
  // join the inside corners (opaque pixels touching at a corner are one shape).
  static const int kSeg[16][4] = {
      {-1, -1, -1, -1}, {3, 0, -1, -1}, {0, 1, -1, -1}, {3, 1, -1, -1},
      {1, 2, -1, -1},   {0, 1, 2, 3},   {0, 2, -1, -1}, {3, 2, -1, -1},
      {2, 3, -1, -1},   {0, 2, -1, -1}, {3, 0, 1, 2},   {1, 2, -1, -1},
      {3, 1, -1, -1},   {0, 1, -1, -1}, {3, 0, -1, -1}, {-1, -1, -1, -1}};
  for (long j = 0; j + 1 < H; ++j)
    for (long i = 0; i + 1 < W; ++i) {
      const int c = in(i, j) | in(i + 1, j) << 1 | in(i + 1, j + 1) << 2 | in(i, j + 1) << 3;
      if (c == 0 || c == 15) continue;
      const long e[4] = {hid(i, j), vid(i + 1, j), hid(i, j + 1), vid(i, j)};
      for (int s = 0; s < 4 && kSeg[c][s] >= 0; s += 2) link(e[kSeg[c][s]], e[kSeg[c][s + 1]]);
    }
  auto pos = [&](long id) {
    const long k = id / 2, i = k % W, j = k / W;
    return (id % 2 == 0) ? Pt{static_cast<double>(i), j - 0.5}
                         : Pt{i - 0.5, static_cast<double>(j)};
  };
  // Start loops from their smallest node id so the output does not depend on hashing.
  std::vector<long> nodes;
  nodes.reserve(adj.size());
  for (const auto& kv : adj) nodes.push_back(kv.first);
  std::sort(nodes.begin(), nodes.end());
  std::unordered_map<long, char> done;
  std::vector<std::vector<Pt>> loops;
  for (long s : nodes) {
    if (done.count(s)) continue;
    std::vector<Pt> L;
    long prev = -1, cur = s;
    while (!done.count(cur)) {
      done[cur] = 1;
      L.push_back(pos(cur));
      const auto& a = adj[cur];
      const long next = (a[0] != prev) ? a[0] : a[1];
      prev = cur;
      cur = next;
    }
    loops.push_back(std::move(L));
  }
  return loops;
}

// The point of L strictly between a and b (cyclically) farthest from segment a-b.
int farthest(const std::vector<Pt>& L, int a, int b, double* d) {
  const int n = static_cast<int>(L.size());
  int best = -1;
  *d = -1;
  for (int k = (a + 1) % n; k != b; k = (k + 1) % n) {
    const double e = detail::segment_distance(L[k], L[a], L[b]);
    if (e > *d) *d = e, best = k;
  }
  return best;
}

void douglas_peucker(const std::vector<Pt>& L, double tol, std::vector<char>& keep) {
  const int n = static_cast<int>(L.size());
  keep.assign(n, 0);
  int b = 0;
  double far = -1;
  for (int k = 1; k < n; ++k) {
    const double d = std::hypot(L[k].x - L[0].x, L[k].y - L[0].y);
    if (d > far) far = d, b = k;
  }
  keep[0] = keep[b] = 1;
  std::vector<std::pair<int, int>> stack = {{0, b}, {b, 0}};
  while (!stack.empty()) {
    const auto [s, e] = stack.back();
    stack.pop_back();
    double d;
    const int k = farthest(L, s, e, &d);
    if (k >= 0 && d > tol) {
      keep[k] = 1;
      stack.push_back({s, k});
      stack.push_back({k, e});
    }
  }
  if (std::count(keep.begin(), keep.end(), 1) < 3) {  // a loop needs three corners
    double d1, d2;
    const int k1 = farthest(L, 0, b, &d1), k2 = farthest(L, b, 0, &d2);
    keep[(d1 >= d2 && k1 >= 0) ? k1 : k2] = 1;
  }
}

struct Seg {
  int loop, a, b;  // kept indices a -> b (cyclic) of loop
};

// 2 * signed area of (a, b, c). Contour coordinates are multiples of 0.5, so exact.
double orient(Pt a, Pt b, Pt c) {
  return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
}
bool on_box(Pt a, Pt b, Pt p) {
  return std::min(a.x, b.x) <= p.x && p.x <= std::max(a.x, b.x) && std::min(a.y, b.y) <= p.y &&
         p.y <= std::max(a.y, b.y);
}
bool touch(Pt a, Pt b, Pt c, Pt d) {
  const double o1 = orient(a, b, c), o2 = orient(a, b, d), o3 = orient(c, d, a),
               o4 = orient(c, d, b);
  if (((o1 > 0 && o2 < 0) || (o1 < 0 && o2 > 0)) && ((o3 > 0 && o4 < 0) || (o3 < 0 && o4 > 0)))
    return true;
  return (o1 == 0 && on_box(a, b, c)) || (o2 == 0 && on_box(a, b, d)) ||
         (o3 == 0 && on_box(c, d, a)) || (o4 == 0 && on_box(c, d, b));
}

// Simplifies all loops; wherever two simplified segments meet (they never do in the
// traced contours), puts back the farthest dropped point of each and checks again.
std::vector<std::vector<Pt>> simplify(const std::vector<std::vector<Pt>>& loops, double tol) {
  std::vector<std::vector<char>> keep(loops.size());
  for (size_t l = 0; l < loops.size(); ++l) douglas_peucker(loops[l], tol, keep[l]);
  for (int round = 0; round < 64; ++round) {
    std::vector<Seg> segs;
    for (size_t l = 0; l < loops.size(); ++l) {
      std::vector<int> idx;
      for (size_t k = 0; k < keep[l].size(); ++k)
        if (keep[l][k]) idx.push_back(static_cast<int>(k));
      for (size_t k = 0; k < idx.size(); ++k)
        segs.push_back({static_cast<int>(l), idx[k], idx[(k + 1) % idx.size()]});
    }
    // Uniform grid over segment bounding boxes.
    const double cell = std::max(2.0, 4.0 * tol);
    std::unordered_map<long long, std::vector<int>> grid;
    auto key = [](long long i, long long j) { return (i << 32) ^ (j & 0xffffffffLL); };
    for (size_t s = 0; s < segs.size(); ++s) {
      const Pt a = loops[segs[s].loop][segs[s].a], b = loops[segs[s].loop][segs[s].b];
      const long long i0 = static_cast<long long>(std::floor(std::min(a.x, b.x) / cell));
      const long long i1 = static_cast<long long>(std::floor(std::max(a.x, b.x) / cell));
      const long long j0 = static_cast<long long>(std::floor(std::min(a.y, b.y) / cell));
      const long long j1 = static_cast<long long>(std::floor(std::max(a.y, b.y) / cell));
      for (long long i = i0; i <= i1; ++i)
        for (long long j = j0; j <= j1; ++j) grid[key(i, j)].push_back(static_cast<int>(s));
    }
    std::vector<char> bad(segs.size(), 0);
    for (const auto& kv : grid) {
      const auto& c = kv.second;
      for (size_t x = 0; x < c.size(); ++x)
        for (size_t y = x + 1; y < c.size(); ++y) {
          const Seg &s = segs[c[x]], &t = segs[c[y]];
          if (s.loop == t.loop && (s.b == t.a || t.b == s.a)) {
            // Neighbours share one endpoint; they only fail if they fold back.
            const Seg& f = (s.b == t.a) ? s : t;
            const Seg& g = (s.b == t.a) ? t : s;
            const auto& L = loops[s.loop];
            if (f.a != g.b && orient(L[f.a], L[f.b], L[g.b]) == 0 &&
                (L[g.b].x - L[f.b].x) * (L[f.a].x - L[f.b].x) +
                        (L[g.b].y - L[f.b].y) * (L[f.a].y - L[f.b].y) >
                    0)
              bad[c[x]] = bad[c[y]] = 1;
            continue;
          }
          const auto &A = loops[s.loop], &B = loops[t.loop];
          if (touch(A[s.a], A[s.b], B[t.a], B[t.b])) bad[c[x]] = bad[c[y]] = 1;
        }
    }
    bool changed = false;
    for (size_t s = 0; s < segs.size(); ++s) {
      if (!bad[s]) continue;
      double d;
      const int k = farthest(loops[segs[s].loop], segs[s].a, segs[s].b, &d);
      if (k >= 0 && !keep[segs[s].loop][k]) keep[segs[s].loop][k] = 1, changed = true;
    }
    if (!changed) break;
  }
  std::vector<std::vector<Pt>> out(loops.size());
  for (size_t l = 0; l < loops.size(); ++l)
    for (size_t k = 0; k < loops[l].size(); ++k)
      if (keep[l][k]) out[l].push_back(loops[l][k]);
  return out;
}

// The file's bytes, after checking the PNG chunk structure: stb_image allocates what a
// chunk's length field claims before reading it, so a 100-byte file could ask for
// gigabytes (found by fuzzing: tests/corpus/png/). Every chunk must fit in the file.
std::vector<unsigned char> read_png_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ParseError(path, 0, "cannot open file");
  std::vector<unsigned char> b((std::istreambuf_iterator<char>(in)),
                               std::istreambuf_iterator<char>());
  static const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (b.size() < 8 || !std::equal(sig, sig + 8, b.begin()))
    throw ParseError(path, 0, "not a PNG file (bad signature)");
  if (b.size() > static_cast<size_t>(std::numeric_limits<int>::max()))
    throw ParseError(path, 0, "file too large");
  size_t at = 8;
  // stb reads a chunk's length and type (8 bytes) and allocates before reading its data:
  // check every header that fits, even a last, truncated one.
  while (at + 8 <= b.size()) {
    const size_t len = (size_t(b[at]) << 24) | (size_t(b[at + 1]) << 16) |
                       (size_t(b[at + 2]) << 8) | size_t(b[at + 3]);
    if (len > b.size() - at - 8)
      throw ParseError(path, 0,
                       "PNG chunk at byte " + std::to_string(at) + " claims " +
                           std::to_string(len) + " bytes, more than the file holds");
    if (std::equal(b.begin() + at + 4, b.begin() + at + 8, "IEND")) break;
    // stb copies an empty IDAT from a null buffer (undefined behaviour): refuse it.
    if (len == 0 && std::equal(b.begin() + at + 4, b.begin() + at + 8, "IDAT"))
      throw ParseError(path, 0, "empty PNG IDAT chunk at byte " + std::to_string(at));
    at += 12 + len;
  }
  return b;
}

}  // namespace

Shape2D read_png_shape(const std::string& path, double simplify_tol) {
  if (!(simplify_tol >= 0)) throw InvalidInput("read_png_shape: simplify_tol must be >= 0");
  const std::vector<unsigned char> bytes = read_png_bytes(path);
  const auto* data = bytes.data();
  const int size = static_cast<int>(bytes.size());
  int w = 0, h = 0, n = 0;
  // The header's size first: a small file may claim gigapixels.
  constexpr long kMaxPixels = 64L * 1024 * 1024;
  if (stbi_info_from_memory(data, size, &w, &h, &n) && static_cast<long>(w) * h > kMaxPixels)
    throw ParseError(path, 0,
                     "image is " + std::to_string(w) + " x " + std::to_string(h) +
                         " pixels, more than the limit of " + std::to_string(kMaxPixels) +
                         " pixels");
  stbi_uc* px = stbi_load_from_memory(data, size, &w, &h, &n, 4);
  if (!px) throw ParseError(path, 0, std::string("cannot read PNG: ") + stbi_failure_reason());
  const long np = static_cast<long>(w) * h;
  std::vector<char> mask(static_cast<size_t>(np));
  bool transparent = false;
  if (n == 2 || n == 4)
    for (long i = 0; i < np && !transparent; ++i) transparent = px[4 * i + 3] < 128;
  for (long i = 0; i < np; ++i)
    mask[i] = transparent
                  ? px[4 * i + 3] >= 128
                  : (px[4 * i] != px[0] || px[4 * i + 1] != px[1] || px[4 * i + 2] != px[2]);
  stbi_image_free(px);
  if (std::find(mask.begin(), mask.end(), 1) == mask.end())
    throw InvalidInput(path + ": no shape pixels (" +
                       (transparent ? std::string("none with alpha >= 128")
                                    : std::string("every pixel has the top-left pixel's colour")) +
                       ")");
  const auto loops = simplify(trace(mask, w, h), simplify_tol);
  Shape2D s;
  s.source = path;
  for (const auto& L : loops) {
    Eigen::MatrixXd M(static_cast<Eigen::Index>(L.size()), 2);
    for (size_t k = 0; k < L.size(); ++k) M(k, 0) = L[k].x, M(k, 1) = L[k].y;
    s.loops.push_back(std::move(M));
  }
  return s;
}

}  // namespace bbw
